//! One `dem` step of `cpu-grid` for every sphere at once: every pair
//! computed once (`pairs.rs`), then each block of slots moves its free
//! spheres, sums the pairs and boundary contacts of its busy ones along
//! their Verlet lists (the boundaries' history read from last step's
//! tables, written to this step's), integrates them and checks the moves,
//! into the spare arrays that then become the state.

use super::pairs::Acc;
use super::*;
use crate::sim::contact::Ledger;
use crate::sim::geometry::{Placed, WallLoad, sum_loads};

/// What one `dem` step reads ([`CpuGridEngine::contacts_and_moves`]),
/// shared by the threads: the state before the step, the lists, and the
/// contact tables of the step before.
pub(super) struct DemPass<'a> {
    pub(super) params: &'a SimParams,
    pub(super) pairs_table: &'a crate::sim::PairTable,
    pub(super) pos: &'a [Vec4],
    pub(super) vel: &'a [Vec4],
    pub(super) omg: &'a [Vec4],
    pub(super) lists: &'a [ListChunk],
    pub(super) ids: &'a [u32],
    pub(super) keys: Option<&'a [u32]>,
    /// Where each slot was when the lists were built (the pass runs after
    /// they are).
    pub(super) anchor: &'a [Vec3A],
    /// (Half the skin)², the move that makes the lists stale.
    pub(super) limit: f32,
    /// Contacts a sphere may have (K; 0 without history).
    pub(super) contact_slots: usize,
    /// Last step's tables of the boundaries' contacts.
    pub(super) old: TableSet<'a>,
    /// The walls of any shape at this step's time.
    pub(super) walls: &'a [Placed<'a>],
    /// Whether the energy books are kept.
    pub(super) metered: bool,
}

/// One block's rows of the state after the step, and its spheres' sums
/// over their pairs this step (read and cleared).
pub(super) struct Rows<'a> {
    pub(super) hits: &'a mut [u8],
    pub(super) acc: &'a mut [Acc],
    pub(super) pos: &'a mut [Vec4],
    pub(super) vel: &'a mut [Vec4],
    pub(super) omg: &'a mut [Vec4],
}

/// What a block of a `dem` step reports: how many collide, the first
/// overflowing table, whether a sphere moved half the skin, whether every
/// row is finite.
pub(super) type PassOut = (u32, Overflow, bool, bool);

/// Two blocks' reports as one (the overflow of the lowest id).
pub(super) fn merge(a: PassOut, b: PassOut) -> PassOut {
    let over = match (a.1, b.1) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, y) => x.or(y),
    };
    (a.0 + b.0, over, a.2 || b.2, a.3 && b.3)
}

impl DemPass<'_> {
    /// The id slot `slot`'s sphere has in the contact tables.
    pub(super) fn key(&self, slot: usize) -> u32 {
        CpuGridEngine::table_key(self.ids, self.keys, slot)
    }

    /// Steps the spheres of slots `first..first + rows.len()` (one list
    /// chunk), writing their boundaries' tables into `tables` (`None`: a
    /// run without history), in three loops over the block: every own
    /// sphere moves as if it touched nothing ([`DemPass::free_moves`];
    /// ghosts keep their rows); each busy one ([`ListChunk::busy`]) that
    /// has a contact this step — a pair of its list, the ground or a wall
    /// — is moved again from its row before the step
    /// ([`DemPass::touching`]); then the moves are checked
    /// ([`DemPass::check_moves`]). Most of a falling or flying cloud is
    /// never busy, and a busy sphere touching nothing costs a look at its
    /// pairs' flags.
    pub(super) fn block(
        &self,
        first: usize,
        rows: Rows<'_>,
        mut tables: Option<TableSetMut<'_>>,
        (loads, spent): (&mut [WallLoad], &mut Ledger),
    ) -> PassOut {
        let params = self.params;
        let Rows {
            hits,
            acc,
            pos,
            vel,
            omg,
        } = rows;
        let len = hits.len();
        let c = first / LIST_CHUNK;
        let chunk = &self.lists[c];
        // A run without history writes its tables' slots in use here, so
        // that the free loop stays one loop.
        let mut no_used = [0u32; LIST_CHUNK];
        let used = match &mut tables {
            Some(t) => &mut *t.used,
            None => &mut no_used[..len],
        };
        self.free_moves(first, &chunk.ghosts, (hits, used), (pos, vel, omg));
        let mut out: PassOut = (0, None, false, true);
        for &k in &chunk.busy {
            let (k, i) = (k as usize, first + k as usize);
            let p0 = self.pos[i];
            // Most busy spheres of a cloud touch nothing: their sums are
            // left as they are, zero.
            let [f, t] = acc[k];
            if f.w != 0.0 {
                acc[k] = [Vec4::ZERO; 2];
            }
            let walls = chunk.walls.get(k).copied().unwrap_or(0);
            if f.w == 0.0 && !touches_boundary(p0, params) && !self.near_walls(p0, walls) {
                if self.metered {
                    // Its boundary contacts of last step, if any, opened.
                    let old = self.old.get(i);
                    for k in 0..old.ids.len() {
                        spent.opened(old.hist[2 * k + 1].w, 1.0);
                    }
                }
                continue;
            }
            let sum = PairSum {
                force: f.xyz(),
                torque: t.xyz(),
                hit: t.w > 0.0,
                count: f.w as u32,
            };
            let table = match &mut tables {
                Some(t) => t.writer(k),
                None => no_table(),
            };
            let (p, v, w) = (&mut pos[k], &mut vel[k], &mut omg[k]);
            (*p, *v, *w) = (p0, self.vel[i], self.omg[i]);
            let (h, count) = self.touching(i, sum, (p, v, w), table, (walls, loads, spent));
            hits[k] = u8::from(h);
            out.0 += u32::from(h);
            let slots = self.contact_slots;
            if slots > 0 && count as usize > slots {
                out = merge(out, (0, Some((self.key(i) as usize, count)), false, true));
            }
        }
        (out.2, out.3) = self.check_moves(first, &chunk.ghosts, (pos, vel, omg));
        out
    }

    /// The runs of a block of `len` slots between its ghosts (`ghosts`:
    /// their places, ascending), each followed by the ghost that ends it
    /// (`None` for the last).
    pub(super) fn runs(
        ghosts: &[u32],
        len: usize,
    ) -> impl Iterator<Item = (Range<usize>, Option<usize>)> {
        let ends = ghosts.iter().map(|&k| Some(k as usize)).chain([None]);
        ends.scan(0, move |k0, g| {
            let run = *k0..g.unwrap_or(len);
            *k0 = run.end + 1;
            Some((run, g))
        })
    }

    /// Moves the spheres of slots `first..first + p.len()` as if none
    /// touched anything ([`FreeMove`]: the same bits as [`integrate_dem`]
    /// with no force) into `(p, v, w)`, and clears their flags and tables
    /// (`hits`, `used`); ghosts (`ghosts`, places in the block) keep their
    /// rows. Loops that do nothing else (the clearing is part of them, not
    /// a call to `memset`).
    pub(super) fn free_moves(
        &self,
        first: usize,
        ghosts: &[u32],
        (hits, used): (&mut [u8], &mut [u32]),
        (p, v, w): (&mut [Vec4], &mut [Vec4], &mut [Vec4]),
    ) {
        let free_move = FreeMove::new(self.params);
        for (run, ghost) in Self::runs(ghosts, p.len()) {
            let slots = first + run.start..first + run.end;
            let before = self.pos[slots.clone()]
                .iter()
                .zip(&self.vel[slots.clone()])
                .zip(&self.omg[slots]);
            let rows = p[run.clone()]
                .iter_mut()
                .zip(&mut v[run.clone()])
                .zip(&mut w[run.clone()])
                .zip(hits[run.clone()].iter_mut().zip(&mut used[run]));
            for ((((p, v), w), (hit, used)), ((&p0, &v0), &w0)) in rows.zip(before) {
                (*hit, *used) = (0, 0);
                (*p, *v, *w) = (p0, v0, w0);
                free_move.apply(p, v, w, self.params);
            }
            if let Some(k) = ghost {
                let i = first + k;
                (p[k], v[k], w[k]) = (self.pos[i], self.vel[i], self.omg[i]);
                (hits[k], used[k]) = (0, 0);
            }
        }
    }

    /// Whether one of the moved spheres of slots `first..first + p.len()`
    /// (ghosts excepted) is half the skin from where the lists were built,
    /// and whether all are finite.
    pub(super) fn check_moves(
        &self,
        first: usize,
        ghosts: &[u32],
        (p, v, w): (&[Vec4], &[Vec4], &[Vec4]),
    ) -> (bool, bool) {
        let mut moved = false;
        // 0·x is ±0 for every finite x and NaN for ±inf and NaN, and a
        // NaN stays in a sum: the rows are all finite iff this stays 0.
        let mut probe = Vec4::ZERO;
        for (run, _) in Self::runs(ghosts, p.len()) {
            let anchors = &self.anchor[first + run.start..first + run.end];
            let rows = p[run.clone()].iter().zip(&v[run.clone()]).zip(&w[run]);
            for (((&p, &v), &w), &a) in rows.zip(anchors) {
                moved |= (Vec3A::from_vec4(p) - a).length_squared() > self.limit;
                probe += p * 0.0 + v * 0.0 + w * 0.0;
            }
        }
        (moved, probe == Vec4::ZERO)
    }

    /// The walls of any shape whose bits `mask` sets (a sphere's
    /// [`ListChunk::walls`]).
    #[inline]
    fn walls_of(&self, mask: u64) -> impl Iterator<Item = &Placed<'_>> {
        let mut bits = mask;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let w = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                &self.walls[w]
            })
        })
    }

    /// Whether a sphere at `p` is within reach of one of the walls `mask`
    /// names.
    #[inline]
    pub(super) fn near_walls(&self, p: Vec4, mask: u64) -> bool {
        let near = -self.params.cohesion_reach;
        mask != 0 && self.walls_of(mask).any(|w| w.near(p, near))
    }

    /// Adds the boundaries to slot `i`'s pair sum `sum`, writes its
    /// boundaries' table and moves it; returns whether it touches another
    /// sphere and how many contacts it has. Kept out of line so that
    /// [`DemPass::block`]'s loop stays small.
    #[inline(never)]
    pub(super) fn touching(
        &self,
        i: usize,
        sum: PairSum,
        (p, v, w): (&mut Vec4, &mut Vec4, &mut Vec4),
        table: TableWrite<'_>,
        (walls, loads, spent): (u64, &mut [WallLoad], &mut Ledger),
    ) -> (bool, u32) {
        let params = self.params;
        let mut c = SphereContacts::new(self.pairs_table, *p, *v, *w, self.old.get(i), table);
        if self.metered {
            c.ledger = Some(spent);
        }
        (c.force, c.torque, c.hit) = (sum.force, sum.torque, sum.hit);
        c.add_boundaries(params);
        if walls != 0 {
            c.add_walls(self.walls_of(walls), params, Some(loads));
        }
        if self.metered {
            c.close_books();
        }
        let (f, t, h, count) = c.finish();
        integrate_dem(p, v, w, f, t, params);
        (h, count + sum.count)
    }
}

/// A sphere's sum over its pairs this step (from the pair pass's `acc`).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairSum {
    pub(super) force: Vec3,
    pub(super) torque: Vec3,
    pub(super) hit: bool,
    pub(super) count: u32,
}

impl CpuGridEngine {
    /// One `dem` step for every sphere (but ghosts) at once: its contacts
    /// walking its Verlet list (force, torque, flag into `hits`; partners
    /// named by original id in the contact tables), then its integration,
    /// written to the spare arrays, which then become the state — the
    /// neighbours are read at their old values, as when every force is
    /// summed before any sphere moves, so the result is the same bit for
    /// bit, in one pass over the state instead of two. Marks the lists
    /// stale when a sphere has moved more than half the skin since they
    /// were built. Returns how many collide, the first sphere (original
    /// index) whose contacts overflow its table, and whether one moved
    /// that far.
    pub(super) fn contacts_and_moves(&mut self) -> Result<(u32, Overflow, bool), Error> {
        self.now = self.params.time_at(self.steps_done);
        self.stale |= self.params.walls.lists_stale(
            (self.lists_time, self.now),
            &self.servos,
            &self.servos_at_build,
            self.skin,
        );
        self.refresh()?;
        self.pair_pass();
        let n = self.state.len();
        let spare = &mut self.spare;
        for v in [
            &mut spare.positions,
            &mut spare.velocities,
            &mut spare.omegas,
        ] {
            v.resize(n, Vec4::ZERO);
        }
        let (old, new) = self.tables.split();
        let slots = old.slots;
        let mut walls = self.params.walls.at(self.now);
        self.servos.apply(&mut walls);
        let pass = DemPass {
            params: &self.params,
            pairs_table: &self.params.pairs,
            pos: &self.state.positions,
            vel: &self.state.velocities,
            omg: &self.state.omegas,
            lists: &self.lists,
            ids: &self.ids,
            keys: self.keys.as_deref(),
            anchor: &self.anchor,
            limit: 0.25 * self.skin * self.skin,
            contact_slots: if slots > 0 {
                self.params.contact_slots as usize
            } else {
                0
            },
            old,
            walls: &walls,
            metered: self.ledger.is_some(),
        };
        let blocks = self
            .hits
            .par_chunks_mut(LIST_CHUNK)
            .zip(self.acc.par_chunks_mut(LIST_CHUNK))
            .zip(spare.positions.par_chunks_mut(LIST_CHUNK))
            .zip(spare.velocities.par_chunks_mut(LIST_CHUNK))
            .zip(spare.omegas.par_chunks_mut(LIST_CHUNK))
            .enumerate();
        let rows = |((((hits, acc), pos), vel), omg)| Rows {
            hits,
            acc,
            pos,
            vel,
            omg,
        };
        let none: PassOut = (0, None, false, true);
        // With walls or the energy books each block sums its own walls'
        // loads and spent energy, added up in block order after the pass,
        // so the sums do not depend on the threads; without, nothing is
        // collected (a step of a few spheres is a microsecond: an
        // allocation would show).
        let wall_count = walls.len();
        let metered = pass.metered;
        let block = |b: usize, r, t, sums: (&mut [WallLoad], &mut Ledger)| {
            pass.block(b * LIST_CHUNK, rows(r), t, sums)
        };
        let with_sums = |b: usize, r, t| {
            let mut loads = vec![WallLoad::default(); wall_count];
            let mut spent = Ledger::default();
            (block(b, r, t, (&mut loads, &mut spent)), loads, spent)
        };
        let mut spent = Ledger::default();
        let (colliding, over, moved_far, finite) = match (slots > 0, wall_count > 0 || metered) {
            (true, false) => blocks
                .zip(new.par_blocks(LIST_CHUNK))
                .map(|((b, r), t)| block(b, r, Some(t), (&mut [], &mut Ledger::default())))
                .reduce(|| none, merge),
            (false, false) => blocks
                .map(|(b, r)| block(b, r, None, (&mut [], &mut Ledger::default())))
                .reduce(|| none, merge),
            (history, true) => {
                type Out = (PassOut, Vec<WallLoad>, Ledger);
                let outs: Vec<Out> = if history {
                    blocks
                        .zip(new.par_blocks(LIST_CHUNK))
                        .map(|((b, r), t)| with_sums(b, r, Some(t)))
                        .collect()
                } else {
                    blocks.map(|(b, r)| with_sums(b, r, None)).collect()
                };
                sum_loads(&mut self.loads, outs.iter().map(|o| &o.1[..]));
                for o in &outs {
                    spent.merge(&o.2);
                }
                outs.iter().map(|o| o.0).fold(none, merge)
            }
        };
        if let Some(l) = &mut self.ledger {
            l.merge(&spent);
        }
        self.servos
            .update(&walls, &self.loads, f64::from(self.params.dt));
        self.tables.swap();
        let s = &mut self.state;
        std::mem::swap(&mut s.positions, &mut spare.positions);
        std::mem::swap(&mut s.velocities, &mut spare.velocities);
        std::mem::swap(&mut s.omegas, &mut spare.omegas);
        self.hits_pending = true;
        self.stale |= moved_far;
        self.finite = finite;
        Ok((colliding, over, moved_far))
    }
}
