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
//! A step computes every pair once ([`CpuGridEngine::pair_pass`]: the
//! force on a, the torques on a and b, [`pair_force`](crate::sim::contact::pair_force)) and adds it at once
//! to both spheres' sums (`acc`; minus the force on b), in pair groups
//! that no two tasks share, then each sphere adds its boundaries and moves
//! (`dem.rs`): half the contact arithmetic of computing each side, no
//! search for the partner's id, no second pass over the pairs. The order
//! of every sum is fixed by the lists, so the step is the same for every
//! thread count. The lists' entries still name their pairs (`refs`), for
//! reading the history out (`handover.rs`).
//!
//! History leaves the pairs only at a rebuild, for the handover
//! (`handover.rs`: before the sort, each sphere's contacts by partner id;
//! the new pairs take it back, once per rebuild, from the holding sphere's
//! row), and when the engine's history is read (every engine's
//! [`ContactTables`] layout, both sides). The boundaries' contacts keep
//! their own small tables.

use super::lanes::{Batch, LANES, Law};
use super::*;
use crate::sim::contact::cohesion::holds;
use crate::sim::contact::{
    Contact, History, PairCoeffs, contact_offset, pair_force_spent, sphere_pair_at,
};

/// An entry of the lists whose pair is held by the partner's chunk (the
/// entry's sphere is the pair's b).
pub(super) const MIRROR: u32 = 1 << 31;

/// A list entry that names no pair: a ghost's, or (never, as the lists are
/// symmetric) an entry whose partner's list lacks the sphere.
pub(super) const NO_PAIR: u32 = u32::MAX;

/// A pair's b that is a ghost ([`PairChunk::b`]): its own process sums
/// it.
pub(super) const GHOST: u32 = 1 << 31;

/// The pairs held by the spheres of one list chunk (slots
/// `c·LIST_CHUNK ..`).
#[derive(Clone, Debug, Default)]
pub(super) struct PairChunk {
    /// Sphere k's pairs are `start[k]..start[k + 1]`.
    pub(super) start: Vec<u32>,
    /// The `k`s (ascending) of the spheres that hold a pair: the others
    /// (most of a sparse cloud) cost the step nothing here.
    pub(super) holders: Vec<u32>,
    /// Each pair's other sphere (slot), in list order; with [`GHOST`] set
    /// when it is a ghost.
    pub(super) b: Vec<u32>,
    /// Each pair's history from a's side: tangential displacement and
    /// twist, rolling displacement (empty without history).
    pub(super) hist: Vec<[Vec4; 2]>,
    /// Whether each pair was a contact at the last step (empty without
    /// history).
    pub(super) live: Vec<bool>,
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
                                pc.b.push(if own(j) { j as u32 } else { j as u32 | GHOST });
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
        self.group = self.group_of_pairs();
        self.acc.clear();
        self.acc.resize(self.state.len(), [Vec4::ZERO; 2]);
        self.pairs_current = true;
    }

    /// Every pair of the lists once, its result added straight to both
    /// spheres' sums (`acc`): whether its spheres touch (or, under JKR,
    /// hold in tension), and if so the force on a, minus it on b, and the
    /// torques on both ([`pair_force`](crate::sim::contact::pair_force)), its history updated (dropped when
    /// the contact has opened).
    ///
    /// The chunks are taken in groups of [`CpuGridEngine::group`] chunks,
    /// so that almost every pair held in group g has its b in group g or
    /// g + 1 (slots are in cell order, the longer of y and z slowest, and
    /// a pair is held by its lower slot: b is at most a layer of cells
    /// up). The even groups run in parallel, then the odd ones: no two
    /// tasks write the same sums at once, so no atomics. A pair whose b
    /// lies further (the first layer's with the last across a periodic z,
    /// a sparse cloud's long reach) sends b's share back as a record,
    /// added after its phase in group order. Each sphere's sums
    /// are thus made in an order fixed by the lists alone: the same for
    /// every thread count.
    pub(super) fn pair_pass(&mut self) {
        let n = self.state.len();
        let m = self.group.max(1);
        self.far_pairs = 0;
        let span = m * LIST_CHUNK;
        let metered = self.ledger.is_some();
        let pass = PairPass {
            params: &self.params,
            table: &self.params.pairs,
            pos: &self.state.positions,
            vel: &self.state.velocities,
            omg: &self.state.omegas,
            history: self.tables.slots > 0,
            law: self.law,
        };
        let mut spent = Ledger::default();
        for phase in 0..2 {
            let first = phase * span;
            if first >= n {
                break;
            }
            let tasks: Vec<(Vec<(u32, Acc)>, Ledger)> = self.pairs[phase * m..]
                .par_chunks_mut(2 * m)
                .zip(self.acc[first..].par_chunks_mut(2 * span))
                .enumerate()
                .map(|(t, (pcs, acc))| {
                    let base = first + 2 * t * span;
                    let mut far = Vec::new();
                    let mut spent = Ledger::default();
                    let held = pcs.len().min(m);
                    for (k, pc) in pcs[..held].iter_mut().enumerate() {
                        let chunk_first = base + k * LIST_CHUNK;
                        let sums = (base, &mut *acc);
                        let out = (&mut far, &mut spent);
                        match metered {
                            true => pass.chunk_any::<true>(chunk_first, pc, sums, out),
                            false => pass.chunk_any::<false>(chunk_first, pc, sums, out),
                        }
                    }
                    (far, spent)
                })
                .collect();
            self.far_pairs += tasks.iter().map(|t| t.0.len()).sum::<usize>();
            for (far, task_spent) in &tasks {
                for (b, [f, t]) in far {
                    let row = &mut self.acc[*b as usize];
                    row[0] += *f;
                    row[1] += *t;
                }
                // In task order: the same sums for every thread count.
                spent.merge(task_spent);
            }
        }
        if let Some(l) = &mut self.ledger {
            l.merge(&spent);
        }
    }

    /// The chunks a pair group holds ([`CpuGridEngine::pair_pass`]): the
    /// fewest whose groups keep all but [`FAR_SHARE`] of the pairs within
    /// their own group and the next, from the pairs' reach in chunks
    /// (counted in quarter octaves, each bin with the longest reach in it:
    /// integer arithmetic, at every rebuild).
    pub(super) fn group_of_pairs(&self) -> usize {
        const BINS: usize = 4 * 32;
        // x ≥ 1: its octave and the two bits below the leading one.
        let bin = |x: u32| {
            let o = 31 - x.leading_zeros();
            let frac = if o >= 2 { x >> (o - 2) } else { x << (2 - o) } & 3;
            (4 * o + frac) as usize
        };
        let add = |mut x: [(u64, u32); BINS], y: [(u64, u32); BINS]| {
            for (x, y) in x.iter_mut().zip(y) {
                *x = (x.0 + y.0, x.1.max(y.1));
            }
            x
        };
        let hist = self
            .pairs
            .par_iter()
            .enumerate()
            .map(|(c, pc)| {
                let mut h = [(0u64, 0u32); BINS];
                for &k in &pc.holders {
                    let (k, a) = (k as usize, c * LIST_CHUNK + k as usize);
                    for &b in &pc.b[pc.start[k] as usize..pc.start[k + 1] as usize] {
                        if b & GHOST == 0 {
                            let d = (b as usize / LIST_CHUNK - a / LIST_CHUNK) as u32;
                            let e = &mut h[bin(d + 1)];
                            *e = (e.0 + 1, e.1.max(d));
                        }
                    }
                }
                h
            })
            .reduce(|| [(0u64, 0u32); BINS], add);
        let total: u64 = hist.iter().map(|h| h.0).sum();
        let keep = total - (total as f64 * FAR_SHARE) as u64;
        let mut seen = 0;
        for &(count, reach) in &hist {
            seen += count;
            if count > 0 && seen >= keep {
                return (reach as usize).clamp(1, self.pairs.len().max(1));
            }
        }
        1
    }
}

/// The share of the pairs that may send b's part as a record
/// ([`CpuGridEngine::group_of_pairs`]).
const FAR_SHARE: f64 = 0.15;

/// One sphere's sums over its pairs in a step: the force with the number
/// of its contacts with spheres in `w`, the torque with the number of
/// those that touch (not held in tension) in `w` (small whole numbers,
/// exact in f32).
pub(super) type Acc = [Vec4; 2];

/// What the pair pass reads, shared by its tasks.
struct PairPass<'a> {
    params: &'a SimParams,
    table: &'a crate::sim::PairTable,
    pos: &'a [Vec4],
    vel: &'a [Vec4],
    omg: &'a [Vec4],
    history: bool,
    /// The law four contacts at a time, when the run's fits
    /// ([`lanes::fits`]).
    law: Option<Law>,
}

/// Where a lane's result goes: its pair, a's slot, b's (with [`GHOST`]).
#[derive(Clone, Copy, Debug, Default)]
struct Dest {
    q: u32,
    a: u32,
    b: u32,
}

impl PairPass<'_> {
    /// The pairs of chunk `pc` four at a time where the law fits
    /// ([`PairPass::chunk_lanes`]), else one at a time
    /// ([`PairPass::chunk`]), the books kept with `METER`.
    #[inline(always)]
    fn chunk_any<const METER: bool>(
        &self,
        first: usize,
        pc: &mut PairChunk,
        sums: (usize, &mut [Acc]),
        (far, spent): (&mut Vec<(u32, Acc)>, &mut Ledger),
    ) {
        match &self.law {
            Some(law) => self.chunk_lanes::<METER>(law, first, pc, sums, far, spent),
            None => self.chunk::<METER>(first, pc, sums, far, spent),
        }
    }

    /// The pairs of the chunk of slots `first..` (`pc`), into the sums of
    /// slots `base..base + acc.len()`, b's share as a record in `far` when
    /// its slot is outside them; with `METER` each contact's spent energy
    /// into `spent`.
    #[inline]
    fn chunk<const METER: bool>(
        &self,
        first: usize,
        pc: &mut PairChunk,
        (base, acc): (usize, &mut [Acc]),
        far: &mut Vec<(u32, Acc)>,
        spent: &mut Ledger,
    ) {
        let (params, table, history) = (self.params, self.table, self.history);
        let (pos, vel, omg) = (self.pos, self.vel, self.omg);
        let PairChunk {
            start,
            holders,
            b,
            hist,
            live,
        } = pc;
        for &k in holders.iter() {
            let k = k as usize;
            let a = first + k;
            let (pa, va, wa) = (pos[a], vel[a], omg[a]);
            let ty = table.type_of(wa.w);
            for q in start[k] as usize..start[k + 1] as usize {
                let bq = b[q];
                let j = (bq & !GHOST) as usize;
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
                    if METER && history && live[q] {
                        spent.opened(hist[q][1].w, 1.0);
                    }
                    opened(history, (hist, live), q);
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
                let held = if METER { hist[q][1].w } else { 0.0 };
                let (f, ta, tb, used) = pair_force_spent(&c, lb, params, k, &mut h, held);
                if METER {
                    spent.add(&used, 1.0);
                }
                if history {
                    let held = if METER { used.held } else { 0.0 };
                    hist[q] = [h.tangential.extend(h.twist), h.rolling.extend(held)];
                    live[q] = true;
                }
                let touching = f32::from(u8::from(c.overlap >= 0.0));
                add_pair((a, bq), (f, ta, tb), touching, (base, acc), far);
            }
        }
    }

    /// [`PairPass::chunk`] with the contacts found by the distance test
    /// gathered four at a time and the law applied to the four at once
    /// ([`Law::apply_with`]); their results are added in the pairs' order, as
    /// `chunk` adds them, so the sums are the same bit for bit.
    /// With `METER` each contact's spent energy goes into `spent`, as
    /// [`PairPass::chunk`] books it.
    #[inline(never)]
    fn chunk_lanes<const METER: bool>(
        &self,
        law: &Law,
        first: usize,
        pc: &mut PairChunk,
        (base, acc): (usize, &mut [Acc]),
        far: &mut Vec<(u32, Acc)>,
        spent: &mut Ledger,
    ) {
        let (params, table, history) = (self.params, self.table, self.history);
        let (pos, vel, omg) = (self.pos, self.vel, self.omg);
        let PairChunk {
            start,
            holders,
            b,
            hist,
            live,
        } = pc;
        let mut batch = Batch::default();
        let mut dest = [Dest::default(); LANES];
        let mut len = 0;
        let mut sums = (base, &mut *acc, &mut *far);
        for &k in holders.iter() {
            let k = k as usize;
            let a = first + k;
            let row_a = [pos[a], vel[a], omg[a]];
            let ty = table.type_of(row_a[2].w);
            for q in start[k] as usize..start[k + 1] as usize {
                let bq = b[q];
                let j = (bq & !GHOST) as usize;
                let pb = pos[j];
                // No cohesion: every pair within reach touches.
                let Some((d, d2)) = contact_offset(row_a[0], pb, params) else {
                    if METER && history && live[q] {
                        spent.opened(hist[q][1].w, 1.0);
                    }
                    opened(history, (hist, live), q);
                    continue;
                };
                let wb = omg[j];
                let k = table.get(ty, table.type_of(wb.w));
                let springs = if history {
                    let [t, r] = hist[q];
                    (t.xyz(), r.xyz(), if METER { r.w } else { 0.0 })
                } else {
                    (Vec3::ZERO, Vec3::ZERO, 0.0)
                };
                batch.set(len, (d, d2), row_a, [pb, vel[j], wb], k, springs);
                dest[len] = Dest {
                    q: q as u32,
                    a: a as u32,
                    b: bq,
                };
                len += 1;
                if len == LANES {
                    land::<METER>(
                        law,
                        (&mut batch, &dest, LANES),
                        history,
                        (hist, live),
                        (&mut sums, &mut *spent),
                    );
                    len = 0;
                }
            }
        }
        if len > 0 {
            land::<METER>(
                law,
                (&mut batch, &dest, len),
                history,
                (hist, live),
                (&mut sums, spent),
            );
        }
    }
}

/// Pair `q` is no contact this step: its history, if it had one, is
/// dropped.
#[inline(always)]
fn opened(history: bool, (hist, live): (&mut [[Vec4; 2]], &mut [bool]), q: usize) {
    if history && live[q] {
        live[q] = false;
        hist[q] = [Vec4::ZERO; 2];
    }
}

/// Where a batch's results go: the sums of the slots from `base`, and the
/// far pairs' records.
type Sums<'a> = (usize, &'a mut [Acc], &'a mut Vec<(u32, Acc)>);

/// The law applied to a batch of `len` lanes (the rest padded with copies
/// of the first), each result added in order: its pair's history (with
/// `history`), then [`add_pair`]; with `METER` its spent energy into the
/// books and the tangential spring's energy into its history.
#[inline(always)]
fn land<const METER: bool>(
    law: &Law,
    (batch, dest, len): (&mut Batch, &[Dest; LANES], usize),
    history: bool,
    (hist, live): (&mut [[Vec4; 2]], &mut [bool]),
    ((base, acc, far), spent): (&mut Sums<'_>, &mut Ledger),
) {
    batch.pad(len);
    let out = law.apply_with::<METER>(batch);
    for (i, d) in dest[..len].iter().enumerate() {
        if history {
            let q = d.q as usize;
            let twist = hist[q][0].w;
            let mut rolling = out.rolling[i];
            if METER {
                rolling.w = out.spent[i].held;
            }
            hist[q] = [out.spring[i].truncate().extend(twist), rolling];
            live[q] = true;
        }
        if METER {
            spent.add(&out.spent[i], 1.0);
        }
        let row = |r: &[Vec4; LANES]| r[i].truncate();
        let forces = (row(&out.force), row(&out.torque_a), row(&out.torque_b));
        add_pair((d.a as usize, d.b), forces, 1.0, (*base, acc), far);
    }
}

/// Adds a pair's result to its spheres' sums: the force on a and a's
/// torque to a's (`acc`, slots from `base`), minus the force and b's
/// torque to b's, or as a record into `far` when b's are not among them
/// (none for a ghost b: its own process sums it). `touching`: 1 when the
/// spheres touch, 0 for a contact held in tension.
#[inline(always)]
fn add_pair(
    (a, bq): (usize, u32),
    (f, ta, tb): (Vec3, Vec3, Vec3),
    touching: f32,
    (base, acc): (usize, &mut [Acc]),
    far: &mut Vec<(u32, Acc)>,
) {
    let row = &mut acc[a - base];
    row[0] += f.extend(1.0);
    row[1] += ta.extend(touching);
    if bq & GHOST == 0 {
        let j = bq as usize;
        let share = [(-f).extend(1.0), tb.extend(touching)];
        match acc.get_mut(j.wrapping_sub(base)) {
            Some(row) => {
                row[0] += share[0];
                row[1] += share[1];
            }
            None => far.push((j as u32, share)),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::cpu::CpuSeqEngine;
    use crate::sim::contact::tests::history_params;
    use crate::sim::{PERIODIC_X, PERIODIC_Z};

    /// A packed bed 8 × 4 × 96 spheres, slightly overlapping, periodic in
    /// x and z (z the long, slowest axis: pairs across its period reach
    /// from the first chunk to the last), random velocities and spins.
    fn bed() -> (SimParams, ParticleState) {
        let (r, gap) = (0.05f32, 0.097f32);
        let dims = [8, 4, 96];
        let params = SimParams {
            rolling_friction: 0.1,
            density: 2500.0,
            periodic: PERIODIC_X | PERIODIC_Z,
            period: [dims[0] as f32 * gap, dims[2] as f32 * gap],
            ..history_params()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut s = ParticleState::default();
        for y in 0..dims[1] {
            for z in 0..dims[2] {
                for x in 0..dims[0] {
                    let c = Vec3::new(
                        (x as f32 + 0.5) * gap - 0.5 * params.period[0],
                        0.047 + y as f32 * gap,
                        (z as f32 + 0.5) * gap - 0.5 * params.period[1],
                    );
                    let jitter =
                        Vec3::from_array(std::array::from_fn(|_| rng.random_range(-0.002..0.002)));
                    s.positions.push((c + jitter).extend(r));
                    let v =
                        Vec3::from_array(std::array::from_fn(|_| rng.random_range(-0.05..0.05)));
                    s.velocities.push(v.extend(params.mass_of(r)));
                    s.colours.push(Vec4::ONE);
                    let w = Vec3::from_array(std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
                    s.omegas.push(w.extend(0.0));
                }
            }
        }
        (params, s)
    }

    /// 30 steps on `threads` threads; `lanes` `Some(false)`: the law one
    /// contact at a time even where it fits four lanes.
    fn run_with(
        threads: usize,
        params: SimParams,
        start: &ParticleState,
        lanes: Option<bool>,
    ) -> CpuGridEngine {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut e = CpuGridEngine::new(params, start.clone()).unwrap();
            if lanes == Some(false) {
                e.law = None;
            }
            e.run(30).unwrap();
            e
        })
    }

    /// The law four contacts at a time gives the engine the same bits as
    /// one at a time, for every normal and tangential model (the lanes'
    /// own test checks the law contact by contact; this one the batches,
    /// their padding, the history written back and the sums' order).
    #[test]
    fn the_law_in_lanes_steps_the_bed_as_the_law_one_at_a_time() {
        let (bed_params, start) = bed();
        for (normal_model, tangential_model, rolling_friction) in
            [(0, 1, 0.1), (0, 1, 0.0), (1, 1, 0.1), (1, 0, 0.0)]
        {
            let params = SimParams {
                rolling_friction,
                normal_model,
                tangential_model,
                youngs: 5e6,
                ..bed_params
            };
            let mut lanes = run_with(2, params, &start, None);
            assert!(lanes.law.is_some(), "the law fits four lanes");
            let mut one = run_with(2, params, &start, Some(false));
            let state = lanes.read_state().unwrap();
            assert_eq!(
                state,
                one.read_state().unwrap(),
                "{normal_model}, {tangential_model}"
            );
            assert_eq!(lanes.read_history().unwrap(), one.read_history().unwrap());
            assert!(state.positions != start.positions);
        }
        // Twisting resistance keeps the law one contact at a time.
        let twisting = SimParams {
            twisting_friction: 0.1,
            ..bed_params
        };
        assert!(run_with(1, twisting, &start, None).law.is_none());
    }

    #[test]
    fn pairs_summed_in_groups_agree_with_the_reference_for_any_thread_count() {
        let (params, start) = bed();
        let mut one = run_with(1, params, &start, None);
        let groups = one.pairs.len().div_ceil(one.group);
        assert!(
            groups >= 3 && one.far_pairs > 0,
            "{groups} groups of {} chunks, {} far pairs: not the case meant",
            one.group,
            one.far_pairs
        );
        // The sums' order is the lists': the same bits on any threads.
        let mut three = run_with(3, params, &start, None);
        let state = one.read_state().unwrap();
        assert_eq!(state, three.read_state().unwrap());
        assert_eq!(one.read_history().unwrap(), three.read_history().unwrap());
        // And the same physics as the reference, both sides of every
        // pair computed, to rounding (30 steps of a dense bed).
        let mut seq = CpuSeqEngine::new(params, start.clone()).unwrap();
        let stats = seq.run(30).unwrap();
        assert!(stats.iter().all(|s| s.colliding > 3000), "a dense bed");
        let reference = seq.read_state().unwrap();
        let worst = state
            .positions
            .iter()
            .zip(&reference.positions)
            .map(|(a, b)| (a.xyz() - b.xyz()).length())
            .fold(0.0, f32::max);
        let worst_v = state
            .velocities
            .iter()
            .zip(&reference.velocities)
            .map(|(a, b)| (a.xyz() - b.xyz()).length())
            .fold(0.0, f32::max);
        assert!(worst < 1e-6 && worst_v < 1e-4, "{worst} m, {worst_v} m/s");
    }
}
