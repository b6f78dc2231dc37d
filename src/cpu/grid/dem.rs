//! One `dem` step of `cpu-grid` for every sphere at once: each block of
//! slots moves its free spheres, sums the contacts of its busy ones along
//! their Verlet lists (history read from last step's tables, written to
//! this step's), integrates them and checks the moves, into the spare
//! arrays that then become the state.

use super::*;

/// What one `dem` step reads ([`CpuGridEngine::contacts_and_moves`]),
/// shared by the threads: the state before the step, the lists, and the
/// contact tables of the step before.
pub(super) struct DemPass<'a> {
    pub(super) params: &'a SimParams,
    pub(super) pairs: &'a crate::sim::PairTable,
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
    pub(super) old: TableSet<'a>,
}

/// One block's rows of the state after the step.
pub(super) struct Rows<'a> {
    pub(super) hits: &'a mut [u8],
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
        let i = self.ids[slot];
        self.keys.map_or(i, |k| k[i as usize])
    }

    /// Steps the spheres of slots `first..first + rows.len()` (one list
    /// chunk), writing their tables into `tables` (`None`: a run without
    /// history), in three loops over the block: every own sphere moves as
    /// if it touched nothing
    /// ([`DemPass::free_moves`]; ghosts keep their rows); each busy one
    /// ([`ListChunk::busy`]) is tested against its list and the
    /// boundaries, and the ones in contact are moved again from their
    /// rows before the step ([`DemPass::touching`]); then the moves are
    /// checked ([`DemPass::check_moves`]). Most of a falling or flying
    /// cloud is never busy, and a busy sphere touching nothing costs its
    /// list's test.
    pub(super) fn block(
        &self,
        first: usize,
        rows: Rows<'_>,
        mut tables: Option<TableSetMut<'_>>,
    ) -> PassOut {
        let params = self.params;
        let Rows {
            hits,
            pos,
            vel,
            omg,
        } = rows;
        let len = hits.len();
        let chunk = &self.lists[first / LIST_CHUNK];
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
            let list = &chunk.list[chunk.start[k] as usize..chunk.start[k + 1] as usize];
            // A sphere in contact a step ago most likely still is (a bed,
            // a heap): summed at once (with nothing to sum, `touching`
            // gives the free move's bits). The others are tested first,
            // without an early exit: one branch a sphere, not one a
            // neighbour (the lists of a cloud hold neighbours within the
            // skin, rarely touching).
            let was_touching = self.old.used.get(i).is_some_and(|&u| u > 0);
            if !was_touching {
                let touches = list.iter().fold(false, |any, &j| {
                    any | contact_offset(p0, self.pos[j as usize], params).is_some()
                });
                if !touches && !touches_boundary(p0, params) {
                    continue;
                }
            }
            let table = match &mut tables {
                Some(t) => t.writer(k),
                None => no_table(),
            };
            let (p, v, w) = (&mut pos[k], &mut vel[k], &mut omg[k]);
            (*p, *v, *w) = (p0, self.vel[i], self.omg[i]);
            let (h, count) = self.touching(i, list, (p, v, w), table);
            hits[k] = u8::from(h);
            out.0 += u32::from(h);
            let slots = self.old.slots;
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

    /// Sums the contacts of slot `i` (listed neighbours `list`, the
    /// boundaries), writes its table and moves it; returns whether it
    /// touches another sphere and how many contacts it has. Kept out of
    /// line so that [`DemPass::block`]'s loop stays small.
    #[inline(never)]
    pub(super) fn touching(
        &self,
        i: usize,
        list: &[u32],
        (p, v, w): (&mut Vec4, &mut Vec4, &mut Vec4),
        table: TableWrite<'_>,
    ) -> (bool, u32) {
        let params = self.params;
        let mut c = SphereContacts::new(self.pairs, *p, *v, *w, self.old.get(i), table);
        for &j in list {
            let j = j as usize;
            c.add_sphere(self.key(j), self.pos[j], self.vel[j], self.omg[j], params);
        }
        c.add_boundaries(params);
        let (f, t, h, count) = c.finish();
        integrate_dem(p, v, w, f, t, params);
        (h, count)
    }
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
        self.refresh()?;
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
        let pass = DemPass {
            params: &self.params,
            pairs: &self.params.pairs,
            pos: &self.state.positions,
            vel: &self.state.velocities,
            omg: &self.state.omegas,
            lists: &self.lists,
            ids: &self.ids,
            keys: self.keys.as_deref(),
            anchor: &self.anchor,
            limit: 0.25 * self.skin * self.skin,
            old,
        };
        let blocks = self
            .hits
            .par_chunks_mut(LIST_CHUNK)
            .zip(spare.positions.par_chunks_mut(LIST_CHUNK))
            .zip(spare.velocities.par_chunks_mut(LIST_CHUNK))
            .zip(spare.omegas.par_chunks_mut(LIST_CHUNK))
            .enumerate();
        let rows = |(((hits, pos), vel), omg)| Rows {
            hits,
            pos,
            vel,
            omg,
        };
        let none: PassOut = (0, None, false, true);
        let (colliding, over, moved_far, finite) = if slots > 0 {
            blocks
                .zip(new.par_blocks(LIST_CHUNK))
                .map(|((b, r), t)| pass.block(b * LIST_CHUNK, rows(r), Some(t)))
                .reduce(|| none, merge)
        } else {
            blocks
                .map(|(b, r)| pass.block(b * LIST_CHUNK, rows(r), None))
                .reduce(|| none, merge)
        };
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
