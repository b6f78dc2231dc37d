//! The spatial domain decomposition: recursive coordinate bisection (RCB,
//! as LAMMPS `balance rcb` and Zoltan do). The ranks are halved again and
//! again; each time the region's spheres are cut across their longest
//! extent at the quantile that gives each half its share of the spheres,
//! so every rank owns a box with about N/P spheres whatever the scene (a
//! heap, a pour, a bed). Boxes are half-open, `[lo, hi)`, and unbounded
//! (±∞) on their outer sides, except along periodic axes, where the
//! domain is the period `[-L/2, L/2)`: no sphere is ever outside every
//! box. Cuts are found from histograms summed over every process (no
//! process needs all the positions).

use glam::Vec3;

use super::comm::Comm;
use crate::sim::SimParams;

/// Bins of the histogram a cut is placed from: the cut falls within
/// 1/`BINS` of the region's extent of the exact quantile.
const BINS: usize = 4096;

/// An axis-aligned box `[lo, hi)`; sides may be infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Aabb {
    /// The whole domain: the period along periodic axes, all of space
    /// along the others.
    pub fn domain(params: &SimParams) -> Self {
        let mut b = Aabb {
            lo: Vec3::NEG_INFINITY,
            hi: Vec3::INFINITY,
        };
        for axis in [0, 2] {
            if let Some(l) = params.period_of(axis) {
                b.lo[axis] = -0.5 * l;
                b.hi[axis] = 0.5 * l;
            }
        }
        b
    }

    /// Whether `p` is in the box (lower sides closed, upper sides open).
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|a| p[a] >= self.lo[a] && p[a] < self.hi[a])
    }
}

/// The distance along one axis between the intervals `[alo, ahi)` and
/// `[blo, bhi)` (a point is an interval of no length), through the period
/// `l` when the axis is periodic.
fn gap(alo: f32, ahi: f32, blo: f32, bhi: f32, l: Option<f32>) -> f32 {
    match l {
        Some(l) => {
            let (ca, cb) = (0.5 * (alo + ahi), 0.5 * (blo + bhi));
            let mut d = ca - cb;
            d -= l * (d / l + 0.5).floor();
            (d.abs() - 0.5 * (ahi - alo) - 0.5 * (bhi - blo)).max(0.0)
        }
        None => (blo - ahi).max(alo - bhi).max(0.0),
    }
}

/// The shortest distance from point `p` to box `b` (0 inside), through
/// the minimum image along periodic axes.
pub fn point_distance(p: Vec3, b: &Aabb, params: &SimParams) -> f32 {
    box_distance(&Aabb { lo: p, hi: p }, b, params)
}

/// The shortest distance between two boxes (0 when they touch or
/// overlap), through the minimum image along periodic axes.
pub fn box_distance(a: &Aabb, b: &Aabb, params: &SimParams) -> f32 {
    let d = Vec3::from_array(std::array::from_fn(|axis| {
        gap(
            a.lo[axis],
            a.hi[axis],
            b.lo[axis],
            b.hi[axis],
            params.period_of(axis),
        )
    }));
    d.length()
}

/// How far `p`, inside `b`, is from the nearest side of `b` beyond which
/// another rank's box may lie: infinite sides and sides of an axis whose
/// whole period `b` spans do not count.
pub fn depth_inside(p: Vec3, b: &Aabb, params: &SimParams) -> f32 {
    let mut depth = f32::INFINITY;
    for axis in 0..3 {
        if let Some(l) = params.period_of(axis)
            && b.hi[axis] - b.lo[axis] >= l
        {
            continue;
        }
        depth = depth.min(p[axis] - b.lo[axis]).min(b.hi[axis] - p[axis]);
    }
    depth
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Node {
    Leaf(u32),
    Split {
        axis: u8,
        cut: f32,
        /// Node indices of the halves below and at-or-above the cut.
        below: u32,
        above: u32,
    },
}

/// The ranks' boxes and the tree that finds the rank of a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Decomposition {
    nodes: Vec<Node>,
    /// Rank r owns the spheres whose centres are in `boxes[r]`.
    pub boxes: Vec<Aabb>,
}

/// A region still to be cut: its box, its ranks, its tree node.
struct Region {
    bounds: Aabb,
    ranks: std::ops::Range<usize>,
    node: usize,
}

impl Decomposition {
    /// The rank whose box holds `p` (a wrapped position).
    pub fn rank_of(&self, p: Vec3) -> usize {
        let mut n = 0;
        loop {
            match self.nodes[n] {
                Node::Leaf(r) => return r as usize,
                Node::Split {
                    axis,
                    cut,
                    below,
                    above,
                } => n = if p[axis as usize] < cut { below } else { above } as usize,
            }
        }
    }

    /// The ranks other than `me` whose boxes come within `reach` of its
    /// own (a symmetric relation: `me` is in each one's list).
    pub fn neighbours(&self, me: usize, reach: f32, params: &SimParams) -> Vec<usize> {
        (0..self.boxes.len())
            .filter(|&r| r != me && box_distance(&self.boxes[me], &self.boxes[r], params) <= reach)
            .collect()
    }

    /// Cuts the domain for `comm.size()` ranks so each owns about as many
    /// of the spheres as the others. `points` are this process's sphere
    /// centres (wrapped); together the processes' points are the whole
    /// run. Collective.
    pub fn bisect(points: &[Vec3], params: &SimParams, comm: &dyn Comm) -> Self {
        let size = comm.size();
        let mut nodes = vec![Node::Leaf(0)];
        let mut boxes = vec![Aabb::domain(params); size];
        let mut regions = vec![Region {
            bounds: Aabb::domain(params),
            ranks: 0..size,
            node: 0,
        }];
        // Which region of `regions` each point is in.
        let mut region_of = vec![0u32; points.len()];
        loop {
            let open: Vec<usize> = (0..regions.len())
                .filter(|&k| regions[k].ranks.len() > 1)
                .collect();
            for r in &regions {
                if r.ranks.len() == 1 {
                    nodes[r.node] = Node::Leaf(r.ranks.start as u32);
                    boxes[r.ranks.start] = r.bounds;
                }
            }
            if open.is_empty() {
                break;
            }
            // Slot of each region among the open ones (u32::MAX: done).
            let mut slot = vec![u32::MAX; regions.len()];
            for (s, &k) in open.iter().enumerate() {
                slot[k] = s as u32;
            }
            // The extent of the points in each open region.
            let m = open.len();
            let mut lo = vec![f32::INFINITY; 3 * m];
            let mut hi = vec![f32::NEG_INFINITY; 3 * m];
            for (p, &k) in points.iter().zip(&region_of) {
                let s = slot[k as usize];
                if s != u32::MAX {
                    for a in 0..3 {
                        lo[3 * s as usize + a] = lo[3 * s as usize + a].min(p[a]);
                        hi[3 * s as usize + a] = hi[3 * s as usize + a].max(p[a]);
                    }
                }
            }
            comm.min_f32(&mut lo);
            comm.max_f32(&mut hi);
            // Cut each across its points' longest extent.
            let axes: Vec<usize> = (0..m)
                .map(|s| {
                    (0..3)
                        .max_by(|&a, &b| {
                            let (ea, eb) =
                                (hi[3 * s + a] - lo[3 * s + a], hi[3 * s + b] - lo[3 * s + b]);
                            ea.partial_cmp(&eb).unwrap_or(std::cmp::Ordering::Equal)
                        })
                        .expect("three axes")
                })
                .collect();
            let mut counts = vec![0u64; m * BINS];
            for (p, &k) in points.iter().zip(&region_of) {
                let s = slot[k as usize];
                if s != u32::MAX {
                    let s = s as usize;
                    let (a, l, h) = (axes[s], lo[3 * s + axes[s]], hi[3 * s + axes[s]]);
                    let f = if h > l { (p[a] - l) / (h - l) } else { 0.0 };
                    let bin = ((f * BINS as f32) as usize).min(BINS - 1);
                    counts[s * BINS + bin] += 1;
                }
            }
            comm.sum_u64(&mut counts);
            let mut next = Vec::with_capacity(regions.len() + m);
            let mut child = vec![[0u32; 2]; regions.len()];
            let mut cuts: Vec<Option<(usize, f32)>> = vec![None; regions.len()];
            for (k, r) in regions.into_iter().enumerate() {
                let s = slot[k];
                if s == u32::MAX {
                    child[k] = [next.len() as u32; 2];
                    next.push(r);
                    continue;
                }
                let s = s as usize;
                let a = axes[s];
                let (l, h) = (lo[3 * s + a], hi[3 * s + a]);
                let half = r.ranks.len() / 2;
                let hist = &counts[s * BINS..(s + 1) * BINS];
                let total: u64 = hist.iter().sum();
                let cut = if total == 0 || h <= l {
                    // No points, or all at one coordinate: halve the box
                    // where it is finite, else cut at the points.
                    let (bl, bh) = (r.bounds.lo[a], r.bounds.hi[a]);
                    if bl.is_finite() && bh.is_finite() {
                        0.5 * (bl + bh)
                    } else if l.is_finite() {
                        l
                    } else {
                        0.0
                    }
                } else {
                    let target = total as f64 * half as f64 / r.ranks.len() as f64;
                    let mut below = 0.0f64;
                    let mut cut = h;
                    for (b, &c) in hist.iter().enumerate() {
                        if below + c as f64 >= target {
                            let within = if c > 0 {
                                (target - below) / c as f64
                            } else {
                                0.0
                            };
                            let width = (h - l) / BINS as f32;
                            cut = l + width * (b as f32 + within as f32);
                            break;
                        }
                        below += c as f64;
                    }
                    cut.clamp(r.bounds.lo[a], r.bounds.hi[a])
                };
                cuts[k] = Some((a, cut));
                let (below_node, above_node) = (nodes.len(), nodes.len() + 1);
                nodes.push(Node::Leaf(0));
                nodes.push(Node::Leaf(0));
                nodes[r.node] = Node::Split {
                    axis: a as u8,
                    cut,
                    below: below_node as u32,
                    above: above_node as u32,
                };
                let (mut bl, mut bh) = (r.bounds, r.bounds);
                bl.hi[a] = cut;
                bh.lo[a] = cut;
                let mid = r.ranks.start + half;
                child[k] = [next.len() as u32, next.len() as u32 + 1];
                next.push(Region {
                    bounds: bl,
                    ranks: r.ranks.start..mid,
                    node: below_node,
                });
                next.push(Region {
                    bounds: bh,
                    ranks: mid..r.ranks.end,
                    node: above_node,
                });
            }
            for (p, k) in points.iter().zip(&mut region_of) {
                let [b, a] = child[*k as usize];
                *k = match cuts[*k as usize] {
                    Some((axis, cut)) if p[axis] >= cut => a,
                    _ => b,
                };
            }
            regions = next;
        }
        Decomposition { nodes, boxes }
    }
}
