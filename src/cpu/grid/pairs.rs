//! `cpu-grid`'s pair list: each sphere–sphere contact computed once.
//!
//! At every rebuild the Verlet lists are split into pairs: the pair of
//! slots i < j (both own spheres) is held by i's entry of the lists, an
//! own sphere's pair with a ghost by the own sphere (its process computes
//! it from its side; the ghost's process computes it again from the
//! other). Each [`PairChunk`] holds the pairs of one list chunk's spheres,
//! with their history in the order the step walks them (from the holding
//! sphere a's side), and every entry of an own sphere's list names its
//! pair ([`CpuGridEngine::refs`]: an index into its own chunk's pairs, or
//! with [`MIRROR`] into the partner's chunk, where the sphere is the
//! pair's b).
//!
//! A step first computes every pair once ([`CpuGridEngine::pair_pass`]:
//! the force on a, the torques on a and b, [`pair_force`]), then each
//! sphere sums its pairs' results along its own list, in list order
//! (`dem.rs`): the same sums, in the same order, with the same bits as
//! when each sphere computed its own side (the contact law is exactly
//! antisymmetric), without the second half of the arithmetic and without
//! searching a table for the partner's id. Each sphere writes only its own
//! sum, so the step is the same for every thread count.
//!
//! History leaves the pairs only at a rebuild, for the handover
//! (`handover.rs`: before the sort, each sphere's contacts by partner id;
//! the new pairs take it back, once per rebuild, from the holding sphere's
//! row), and when the engine's history is read (every engine's
//! [`ContactTables`] layout, both sides). The boundaries' contacts keep
//! their own small tables.

use super::*;
use crate::sim::contact::cohesion::holds;
use crate::sim::contact::{
    Contact, History, PairCoeffs, contact_offset, pair_force, sphere_pair_at,
};

/// An entry of the lists whose pair is held by the partner's chunk (the
/// entry's sphere is the pair's b).
pub(super) const MIRROR: u32 = 1 << 31;

/// A list entry that names no pair: a ghost's, or (never, as the lists are
/// symmetric) an entry whose partner's list lacks the sphere.
pub(super) const NO_PAIR: u32 = u32::MAX;

/// A pair's result this step (`out[q][0].w`): not a contact.
pub(super) const APART: f32 = 0.0;
/// A pair's result this step: the spheres touch (detection's flag).
pub(super) const TOUCHING: f32 = 1.0;
/// A pair's result this step: a JKR contact held in tension.
pub(super) const HELD: f32 = 2.0;

/// The pairs held by the spheres of one list chunk (slots
/// `c·LIST_CHUNK ..`).
#[derive(Clone, Debug, Default)]
pub(super) struct PairChunk {
    /// Sphere k's pairs are `start[k]..start[k + 1]`.
    pub(super) start: Vec<u32>,
    /// The `k`s (ascending) of the spheres that hold a pair: the others
    /// (most of a sparse cloud) cost the step nothing here.
    pub(super) holders: Vec<u32>,
    /// Each pair's other sphere (slot), in list order.
    pub(super) b: Vec<u32>,
    /// Each pair's history from a's side: tangential displacement and
    /// twist, rolling displacement (empty without history).
    pub(super) hist: Vec<[Vec4; 2]>,
    /// Whether each pair was a contact at the last step (empty without
    /// history).
    pub(super) live: Vec<bool>,
    /// This step's result of each pair: the force on a with the flag in
    /// `w` ([`APART`], [`TOUCHING`], [`HELD`]), the torque on a, the
    /// torque on b.
    pub(super) out: Vec<[Vec4; 3]>,
}

/// Whether a contact in tension holds ([`holds`]): out of line, off the
/// hot path (only JKR contacts are ever in tension).
#[cold]
#[inline(never)]
fn held(c: &Contact, p: &SimParams, k: &PairCoeffs, existed: bool) -> bool {
    holds(c, p, k, existed)
}

impl CpuGridEngine {
    /// The id slot `slot`'s sphere has in the contact tables.
    pub(super) fn table_key(ids: &[u32], keys: Option<&[u32]>, slot: usize) -> u32 {
        let i = ids[slot];
        keys.map_or(i, |k| k[i as usize])
    }

    /// The pairs of the lists just built, each one's history carried from
    /// the handover (the holding sphere's entry for the partner; zero for
    /// a new pair), which is then done with.
    pub(super) fn build_pairs(&mut self) {
        let chunks = self.lists.len();
        self.pairs.resize_with(chunks, PairChunk::default);
        self.refs.resize_with(chunks, Vec::new);
        let (lists, ids, owned, keys) = (&self.lists, &self.ids, self.owned, self.keys.as_deref());
        let history = self.tables.slots > 0;
        let handover = &self.handover;
        let own = |slot: usize| (ids[slot] as usize) < owned;
        self.pairs
            .par_iter_mut()
            .zip(self.refs.par_iter_mut())
            .enumerate()
            .for_each(|(c, (pc, refs))| {
                let chunk = &lists[c];
                let first = c * LIST_CHUNK;
                pc.start.clear();
                pc.holders.clear();
                pc.b.clear();
                pc.hist.clear();
                pc.live.clear();
                refs.clear();
                refs.resize(chunk.list.len(), NO_PAIR);
                pc.start.push(0);
                for k in 0..chunk.start.len() - 1 {
                    let i = first + k;
                    if own(i) {
                        let entries = chunk.start[k] as usize..chunk.start[k + 1] as usize;
                        for (&j, r) in chunk.list[entries.clone()].iter().zip(&mut refs[entries]) {
                            let j = j as usize;
                            if !own(j) || j > i {
                                *r = pc.b.len() as u32;
                                pc.b.push(j as u32);
                                if history {
                                    let key = Self::table_key(ids, keys, j);
                                    let found = handover.find(ids[i] as usize, key);
                                    pc.hist.push(found.unwrap_or([Vec4::ZERO; 2]));
                                    pc.live.push(found.is_some());
                                }
                            }
                        }
                    }
                    if pc.b.len() as u32 > *pc.start.last().unwrap_or(&0) {
                        pc.holders.push(k as u32);
                    }
                    pc.start.push(pc.b.len() as u32);
                }
                pc.out.clear();
                pc.out.resize(pc.b.len(), [Vec4::ZERO; 3]);
            });
        // The other entries of own spheres: the pair is j's, at the place
        // of i among the pairs j holds.
        let pairs = &self.pairs;
        self.refs.par_iter_mut().enumerate().for_each(|(c, refs)| {
            let chunk = &lists[c];
            for k in 0..chunk.start.len() - 1 {
                let i = c * LIST_CHUNK + k;
                if !own(i) {
                    continue;
                }
                let entries = chunk.start[k] as usize..chunk.start[k + 1] as usize;
                for (&j, r) in chunk.list[entries.clone()].iter().zip(&mut refs[entries]) {
                    let j = j as usize;
                    if *r != NO_PAIR || !own(j) {
                        continue;
                    }
                    let (jc, jk) = (j / LIST_CHUNK, j % LIST_CHUNK);
                    let lj = &lists[jc];
                    let list_j = &lj.list[lj.start[jk] as usize..lj.start[jk + 1] as usize];
                    let Some(at) = list_j.iter().position(|&x| x as usize == i) else {
                        debug_assert!(false, "slot {i} lists {j}, which does not list it");
                        continue;
                    };
                    let before = list_j[..at]
                        .iter()
                        .filter(|&&x| !own(x as usize) || x as usize > j)
                        .count();
                    *r = MIRROR | (pairs[jc].start[jk] + before as u32);
                }
            }
        });
        self.handover.done();
        self.touched.clear();
        self.touched
            .resize_with(self.state.len(), || AtomicBool::new(false));
        self.pairs_current = true;
    }

    /// Every pair of the lists once, in parallel by chunk: whether its
    /// spheres touch (or, under JKR, hold in tension), and if so the force
    /// on a and the torques on both ([`pair_force`]), its history updated
    /// (dropped when the contact has opened).
    pub(super) fn pair_pass(&mut self) {
        let history = self.tables.slots > 0;
        let params: &SimParams = &self.params;
        let table = &self.params.pairs;
        let s = &self.state;
        let (pos, vel, omg) = (&s.positions, &s.velocities, &s.omegas);
        let touched = &self.touched;
        self.pairs.par_iter_mut().enumerate().for_each(|(c, pc)| {
            let first = c * LIST_CHUNK;
            let PairChunk {
                start,
                holders,
                b,
                hist,
                live,
                out,
            } = pc;
            for &k in holders.iter() {
                let k = k as usize;
                let a = first + k;
                let (pa, va, wa) = (pos[a], vel[a], omg[a]);
                let ty = table.type_of(wa.w);
                for q in start[k] as usize..start[k + 1] as usize {
                    let j = b[q] as usize;
                    // The distance first: b's other rows only for a contact.
                    let pb = pos[j];
                    let contact = contact_offset(pa, pb, params).and_then(|(d, d2)| {
                        let (vb, wb) = (vel[j], omg[j]);
                        let (c, lb) = sphere_pair_at(d, d2, pa, va, wa, pb, vb, wb);
                        let k = table.get(ty, table.type_of(wb.w));
                        let existed = history && live[q];
                        (c.overlap >= 0.0 || held(&c, params, k, existed)).then_some((c, lb, k))
                    });
                    let Some((c, lb, k)) = contact else {
                        out[q][0].w = APART;
                        if history && live[q] {
                            live[q] = false;
                            hist[q] = [Vec4::ZERO; 2];
                        }
                        continue;
                    };
                    let mut h = if history {
                        let [t, r] = hist[q];
                        History {
                            tangential: t.xyz(),
                            rolling: r.xyz(),
                            twist: t.w,
                        }
                    } else {
                        History::default()
                    };
                    let (f, ta, tb) = pair_force(&c, lb, params, k, &mut h);
                    if history {
                        hist[q] = [h.tangential.extend(h.twist), h.rolling.extend(0.0)];
                        live[q] = true;
                    }
                    touched[a].store(true, Relaxed);
                    touched[j].store(true, Relaxed);
                    let flag = if c.overlap >= 0.0 { TOUCHING } else { HELD };
                    out[q] = [f.extend(flag), ta.extend(0.0), tb.extend(0.0)];
                }
            }
        });
    }
}
