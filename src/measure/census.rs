//! The contacts of a state, counted from the state and its contact history
//! alone (any engine's, read back): how many there are, the largest
//! overlap, the elastic energy their springs hold. Sphere pairs are found
//! through cells two largest radii (plus the cohesion reach) wide, sorted
//! by cell, each pair once; the ground, the box walls and the walls of any
//! shape through the same tests the engines use.

use glam::{IVec3, Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::sim::contact::energy::{Stored, stored};
use crate::sim::contact::{
    Contact, History, PairCoeffs, contact_offset, moving_wall_contact, sphere_pair_at, wall_contact,
};
use crate::sim::geometry::Placed;
use crate::sim::history::ContactHistory;
use crate::sim::summing::{TableRead, for_each_boundary};
use crate::sim::{ParticleState, Physics};

/// What the contacts of a state add up to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Census {
    /// Sphere–sphere contacts (touching: overlap ≥ 0), each once.
    pub pairs: u64,
    /// Contacts with the ground, the box walls and the walls of any shape.
    pub walls: u64,
    /// The largest overlap over the smaller radius of a contact (a wall's:
    /// over the sphere's radius); 0 without contacts.
    pub max_overlap: f32,
    /// The elastic energy the contacts hold, J.
    pub stored: Stored,
}

impl Census {
    fn add(&mut self, o: &Census) {
        self.pairs += o.pairs;
        self.walls += o.walls;
        self.max_overlap = self.max_overlap.max(o.max_overlap);
        self.stored.add(&o.stored);
    }
}

/// Spheres counted per task: fixed, so the sums do not depend on the
/// threads.
const CHUNK: usize = 4096;

/// What a contact of a state touches besides its sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    /// Another sphere (its index, above the first's: each pair once).
    Sphere(usize),
    /// The ground (0) or a box wall (1..=4, `history::WALLS`' order).
    Boundary(u32),
    /// The wall of `[[walls]]` with this index.
    Wall(u32),
}

/// One contact of a state: sphere `i`'s side of it ([`Contact`]: n from the
/// other body into sphere i), its pair's coefficients and its history as
/// the tables hold it.
pub struct Seen<'s> {
    pub i: usize,
    pub other: Other,
    pub contact: Contact,
    /// The other sphere's lever (the distance from its centre to the
    /// contact point), for its torque; 0 for a boundary or wall.
    pub lever_b: f32,
    pub pair: &'s PairCoeffs,
    pub history: History,
}

/// Calls `visit(acc, contact)` for every touching contact of `state` (each
/// sphere pair once, then each sphere's boundaries and walls), with one
/// accumulator per fixed chunk of spheres; returns the accumulators in
/// sphere order, so what they hold does not depend on the threads.
pub fn each_contact<T: Default + Send>(
    state: &ParticleState,
    history: &ContactHistory,
    physics: &Physics,
    walls: &[Placed<'_>],
    visit: impl Fn(&mut T, Seen<'_>) + Sync,
) -> Vec<T> {
    let p = &physics.params;
    let table = &physics.pairs;
    let n = state.len();
    if n == 0 {
        return Vec::new();
    }
    let cells = Cells::of(&state.positions, physics);
    let slots = history.slots;
    let row = |i: usize| TableRead {
        ids: if slots > 0 {
            &history.ids[i * slots..(i + 1) * slots]
        } else {
            &[]
        },
        hist: if slots > 0 {
            &history.hist[2 * i * slots..2 * (i + 1) * slots]
        } else {
            &[]
        },
    };
    let wall_body = table.wall_body();
    (0..n)
        .into_par_iter()
        .chunks(CHUNK)
        .map(|spheres| {
            let mut out = T::default();
            for i in spheres {
                let (pa, va, wa) = (state.positions[i], state.velocities[i], state.omegas[i]);
                let ty = table.type_of(wa.w);
                let old = row(i);
                cells.near(pa.xyz(), |j| {
                    if j <= i {
                        return;
                    }
                    let pb = state.positions[j];
                    let Some((d, d2)) = contact_offset(pa, pb, p) else {
                        return;
                    };
                    let (vb, wb) = (state.velocities[j], state.omegas[j]);
                    let (c, lever_b) = sphere_pair_at(d, d2, pa, va, wa, pb, vb, wb);
                    if c.overlap < 0.0 {
                        return;
                    }
                    let seen = Seen {
                        i,
                        other: Other::Sphere(j),
                        contact: c,
                        lever_b,
                        pair: table.get(ty, table.type_of(wb.w)),
                        history: old.find(j as u32),
                    };
                    visit(&mut out, seen);
                });
                let k = table.get(ty, wall_body);
                for_each_boundary(pa, p, |id, normal, overlap| {
                    if overlap >= 0.0 {
                        let seen = Seen {
                            i,
                            other: Other::Boundary(u32::MAX - 1 - id),
                            contact: wall_contact(pa, va, wa, normal, overlap),
                            lever_b: 0.0,
                            pair: k,
                            history: old.find(id),
                        };
                        visit(&mut out, seen);
                    }
                });
                for placed in walls {
                    let k = table.get(ty, placed.wall.body);
                    placed.touches(pa, 0.0, |id, t| {
                        if t.overlap >= 0.0 {
                            let moving = (placed.pose.velocity_at(t.point), placed.pose.spin);
                            let seen = Seen {
                                i,
                                other: Other::Wall(placed.index),
                                contact: moving_wall_contact(
                                    pa, va, wa, t.normal, t.overlap, moving,
                                ),
                                lever_b: 0.0,
                                pair: k,
                                history: old.find(id),
                            };
                            visit(&mut out, seen);
                        }
                    });
                }
            }
            out
        })
        .collect()
}

/// The census of `state` with its contact `history` (original order; empty
/// without history) under `physics`, with the walls `walls` placed where
/// they stand.
pub fn census(
    state: &ParticleState,
    history: &ContactHistory,
    physics: &Physics,
    walls: &[Placed<'_>],
) -> Census {
    let p = &physics.params;
    let parts = each_contact(state, history, physics, walls, |out: &mut Census, s| {
        let c = &s.contact;
        let r = match s.other {
            Other::Sphere(j) => state.positions[s.i].w.min(state.positions[j].w),
            _ => state.positions[s.i].w,
        };
        match s.other {
            Other::Sphere(_) => out.pairs += 1,
            _ => out.walls += 1,
        }
        out.max_overlap = out.max_overlap.max(c.overlap / r);
        out.stored.add(&stored(c, p, s.pair, &s.history));
    });
    let mut total = Census::default();
    for c in &parts {
        total.add(c);
    }
    total
}

/// The spheres sorted by cell, for finding each one's neighbours.
struct Cells {
    origin: Vec3,
    /// A cell's edges: at least the contact reach; along a periodic axis
    /// the period divided into whole cells.
    edge: Vec3,
    /// Cells along each periodic axis (wrapped: fewer than three become
    /// one, every sphere then a neighbour along it); `None` elsewhere.
    wrap: [Option<i32>; 3],
    /// (cell key, sphere), sorted.
    sorted: Vec<(u64, u32)>,
}

impl Cells {
    fn of(positions: &[Vec4], physics: &Physics) -> Self {
        let p = &physics.params;
        let r_max = positions.iter().map(|x| x.w).fold(0.0f32, f32::max);
        let reach = (2.0 * r_max + p.cohesion_reach).max(f32::MIN_POSITIVE);
        let mut origin = positions
            .iter()
            .fold(Vec3::INFINITY, |lo, x| lo.min(x.xyz()));
        let mut edge = Vec3::splat(reach);
        let mut wrap = [None; 3];
        for axis in [0, 2] {
            if let Some(l) = p.period_of(axis) {
                let cells = ((l / reach).floor() as i32).max(1);
                let cells = if cells < 3 { 1 } else { cells };
                edge[axis] = l / cells as f32;
                origin[axis] = -0.5 * l;
                wrap[axis] = Some(cells);
            }
        }
        let mut cells = Cells {
            origin,
            edge,
            wrap,
            sorted: Vec::new(),
        };
        let mut sorted: Vec<(u64, u32)> = positions
            .par_iter()
            .enumerate()
            .map(|(i, x)| (cells.key(cells.coords(x.xyz())), i as u32))
            .collect();
        sorted.par_sort_unstable();
        cells.sorted = sorted;
        cells
    }

    fn coords(&self, x: Vec3) -> IVec3 {
        let q = ((x - self.origin) / self.edge).floor();
        let mut c = q.as_ivec3();
        for axis in 0..3 {
            if let Some(n) = self.wrap[axis] {
                c[axis] = c[axis].rem_euclid(n);
            }
        }
        c
    }

    /// A cell's key: its coordinates, each biased into 21 bits.
    fn key(&self, c: IVec3) -> u64 {
        let b = |v: i32| (v as i64 + (1 << 20)).clamp(0, (1 << 21) - 1) as u64;
        (b(c.z) << 42) | (b(c.y) << 21) | b(c.x)
    }

    /// Calls `f` with every sphere in the cells around `x` (each once).
    fn near(&self, x: Vec3, mut f: impl FnMut(usize)) {
        let c = self.coords(x);
        let mut seen = [u64::MAX; 27];
        let mut count = 0;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let mut q = c + IVec3::new(dx, dy, dz);
                    for axis in 0..3 {
                        if let Some(n) = self.wrap[axis] {
                            q[axis] = q[axis].rem_euclid(n);
                        }
                    }
                    let key = self.key(q);
                    if seen[..count].contains(&key) {
                        continue;
                    }
                    seen[count] = key;
                    count += 1;
                    let from = self.sorted.partition_point(|e| e.0 < key);
                    for e in self.sorted[from..].iter().take_while(|e| e.0 == key) {
                        f(e.1 as usize);
                    }
                }
            }
        }
    }
}
