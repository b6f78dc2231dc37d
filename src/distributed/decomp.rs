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

/// Where [`Decomposition::bisect`] cuts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Cuts {
    /// At the quantile that gives each half its share of the spheres: each
    /// rank owns about N/P (RCB, as LAMMPS `balance rcb`).
    #[default]
    Count,
    /// Halfway across the spheres' extent: equal volumes, whatever they
    /// hold (the unbalanced baseline of `bench mpi`).
    Volume,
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
    /// of the spheres as the others ([`Cuts::Count`]; [`Cuts::Volume`]
    /// halves the spheres' extent instead, whatever it holds). `points`
    /// are this process's sphere centres (wrapped); together the
    /// processes' points are the whole run. Collective.
    pub fn bisect(points: &[Vec3], params: &SimParams, comm: &dyn Comm, cuts_by: Cuts) -> Self {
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
            // The cut of each, from histograms of its points along its
            // axis: the second over the first's bin that holds the
            // quantile, so the cut is within 1/BINS² of the extent of it.
            let mut window: Vec<(f32, f32)> = (0..m)
                .map(|s| (lo[3 * s + axes[s]], hi[3 * s + axes[s]]))
                .collect();
            let mut total = vec![0u64; m];
            let mut cut_at = vec![f32::NAN; m];
            let rounds = match cuts_by {
                Cuts::Count => 2,
                Cuts::Volume => {
                    for s in 0..m {
                        let (l, h) = window[s];
                        cut_at[s] = 0.5 * (l + h);
                    }
                    0
                }
            };
            for round in 0..rounds {
                // Per region: BINS bins over its window, then the count
                // below the window.
                let mut counts = vec![0u64; m * (BINS + 1)];
                for (p, &k) in points.iter().zip(&region_of) {
                    let s = slot[k as usize];
                    if s == u32::MAX {
                        continue;
                    }
                    let s = s as usize;
                    let (x, (wl, wh)) = (p[axes[s]], window[s]);
                    let row = &mut counts[s * (BINS + 1)..(s + 1) * (BINS + 1)];
                    if x < wl {
                        row[BINS] += 1;
                    } else if x <= wh {
                        let f = if wh > wl { (x - wl) / (wh - wl) } else { 0.0 };
                        row[((f * BINS as f32) as usize).min(BINS - 1)] += 1;
                    }
                }
                comm.sum_u64(&mut counts);
                for s in 0..m {
                    let row = &counts[s * (BINS + 1)..(s + 1) * (BINS + 1)];
                    if round == 0 {
                        total[s] = row.iter().sum();
                    }
                    let k = open[s];
                    let ranks = &regions[k].ranks;
                    let target = total[s] as f64 * (ranks.len() / 2) as f64 / ranks.len() as f64;
                    let (wl, wh) = window[s];
                    let width = (wh - wl) / BINS as f32;
                    let mut below = row[BINS] as f64;
                    let mut chosen = (BINS - 1, 1.0);
                    for (b, &c) in row[..BINS].iter().enumerate() {
                        if below + c as f64 >= target {
                            let within = if c > 0 {
                                (target - below) / c as f64
                            } else {
                                0.0
                            };
                            chosen = (b, within as f32);
                            break;
                        }
                        below += c as f64;
                    }
                    let (b, within) = chosen;
                    window[s] = (wl + width * b as f32, wl + width * (b + 1) as f32);
                    cut_at[s] = wl + width * (b as f32 + within);
                }
            }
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
                let cut = if h <= l {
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
                    cut_at[s].clamp(r.bounds.lo[a], r.bounds.hi[a])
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributed::Comm;
    use rand::{Rng, SeedableRng};

    /// P ranks, every point on this one: the sums are the points' own, so
    /// the cuts are those of a real run of P processes.
    struct AllHere(usize);

    impl Comm for AllHere {
        fn rank(&self) -> usize {
            0
        }
        fn size(&self) -> usize {
            self.0
        }
        fn sum_u64(&self, _: &mut [u64]) {}
        fn min_f32(&self, _: &mut [f32]) {}
        fn max_f32(&self, _: &mut [f32]) {}
        fn min_f64(&self, _: &mut [f64]) {}
        fn max_f64(&self, _: &mut [f64]) {}
        fn gather_each(
            &self,
            _: &[u8],
            _: &mut dyn FnMut(Vec<u8>) -> Result<(), crate::Error>,
        ) -> Result<(), crate::Error> {
            unreachable!()
        }
        fn exchange(&self, _: &[(usize, Vec<u8>)], _: &[usize]) -> Vec<Vec<u8>> {
            unreachable!()
        }
        fn gather(&self, _: &[u8]) -> Option<Vec<Vec<u8>>> {
            unreachable!()
        }
    }

    fn heap(n: usize, seed: u64) -> Vec<Vec3> {
        // Uneven: a cone, dense at the centre, as a poured heap.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let r: f32 = rng.random::<f32>().powi(2);
                let a: f32 = rng.random_range(0.0..std::f32::consts::TAU);
                Vec3::new(r * a.cos(), rng.random::<f32>() * (1.0 - r), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn every_rank_gets_its_share_of_an_uneven_scene() {
        let points = heap(20_000, 7);
        let params = SimParams::default();
        for p in 1..=9 {
            let d = Decomposition::bisect(&points, &params, &AllHere(p), Cuts::Count);
            let mut counts = vec![0usize; p];
            for &q in &points {
                let r = d.rank_of(q);
                assert!(
                    d.boxes[r].contains(q),
                    "P = {p}: {q} not in the box of rank {r}"
                );
                // No other box holds it: the boxes do not overlap.
                let holders = d.boxes.iter().filter(|b| b.contains(q)).count();
                assert_eq!(holders, 1, "P = {p}: {q}");
                counts[r] += 1;
            }
            let mean = points.len() as f64 / p as f64;
            let worst = counts
                .iter()
                .map(|&c| (c as f64 / mean - 1.0).abs())
                .fold(0.0, f64::max);
            assert!(worst < 0.01, "P = {p}: counts {counts:?}");
        }
    }

    #[test]
    fn neighbours_are_the_boxes_within_reach_both_ways() {
        let points = heap(5000, 3);
        let mut params = SimParams {
            periodic: crate::sim::PERIODIC_X,
            period: [2.0, 0.0],
            ..SimParams::default()
        };
        let d = Decomposition::bisect(&points, &params, &AllHere(6), Cuts::Count);
        for me in 0..6 {
            for &r in &d.neighbours(me, 0.05, &params) {
                assert!(d.neighbours(r, 0.05, &params).contains(&me));
            }
        }
        // Across the period: x = −1 and x = +0.999 are 0.001 apart.
        let b = |lo: Vec3, hi: Vec3| Aabb { lo, hi };
        let left = b(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(-0.5, 1.0, 1.0));
        let right = b(Vec3::new(0.5, 0.0, 0.0), Vec3::new(1.0, 1.0, 1.0));
        assert!(box_distance(&left, &right, &params) < 1e-6);
        assert!((point_distance(Vec3::new(0.0, 0.5, 0.5), &right, &params) - 0.5).abs() < 1e-6);
        assert!((point_distance(Vec3::new(0.9, 3.0, 0.5), &right, &params) - 2.0).abs() < 1e-6);
        params.periodic = 0;
        assert!((box_distance(&left, &right, &params) - 1.0).abs() < 1e-6);
        // A box spanning the whole period has no side along it.
        params.periodic = crate::sim::PERIODIC_X;
        let whole = b(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 1.0));
        assert!((depth_inside(Vec3::new(-0.99, 0.5, 0.3), &whole, &params) - 0.3).abs() < 1e-6);
    }

    #[test]
    fn volume_cuts_halve_the_extent_and_count_cuts_the_spheres() {
        // Nine in ten points at x < 0.1, the rest at x > 0.9.
        let points: Vec<Vec3> = (0..1000)
            .map(|i| {
                let x = if i % 10 == 0 { 0.9 } else { 0.0 } + (i % 97) as f32 * 1e-3;
                Vec3::new(x, 0.0, 0.0)
            })
            .collect();
        let params = SimParams::default();
        let count = |cuts| {
            let d = Decomposition::bisect(&points, &params, &AllHere(2), cuts);
            points.iter().filter(|&&p| d.rank_of(p) == 0).count()
        };
        // Points share coordinates (97 values a cluster): within one of them.
        assert!(
            count(Cuts::Count).abs_diff(500) <= 10,
            "{}",
            count(Cuts::Count)
        );
        assert_eq!(count(Cuts::Volume), 900);
    }

    #[test]
    fn one_rank_owns_everything_and_points_at_one_spot_still_cut() {
        let params = SimParams::default();
        let d = Decomposition::bisect(&[Vec3::ONE; 10], &params, &AllHere(1), Cuts::Count);
        assert_eq!(d.boxes, vec![Aabb::domain(&params)]);
        let d = Decomposition::bisect(&[Vec3::ONE; 10], &params, &AllHere(4), Cuts::Volume);
        for q in [Vec3::ONE, Vec3::splat(-1e9), Vec3::splat(1e9)] {
            assert!(d.rank_of(q) < 4);
        }
    }
}
