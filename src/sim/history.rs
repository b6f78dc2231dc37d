//! Contact history storage: the per-sphere contact tables that carry
//! history from step to step ([`ContactTables`], read and written through
//! [`TableRead`] / [`TableWrite`]), and [`ContactHistory`], the same tables
//! in the spheres' original order, which moves between engines and into
//! checkpoints.
//!
//! With history (a tangential spring, or rolling resistance), each sphere
//! owns a table of `contact_slots` slots: the partner's id (a sphere's
//! original index, or one of the wall ids below) and two `vec4`s, tangential
//! and rolling displacement (the first's `w` the twist; the second's the
//! tangential spring's energy while the energy books are kept,
//! `sim::contact::energy`, else 0). Tables are double-buffered: a step reads the
//! previous step's table ([`TableRead`]), finds each current contact's
//! history by partner id (zero for a new contact) and writes the updated
//! entries, packed, into the other table ([`TableWrite`]); a contact that
//! has opened is simply not written, so its history is dropped. A sphere
//! with more contacts than slots is counted, never silently cut: the
//! engines stop with an error naming it.
//!
//! A table's contacts are its first `used` slots; the slots after them are
//! ignored inside [`ContactTables`] (a step writes only its contacts, so a
//! sphere without any costs a 4-byte count, not its whole table), and are
//! `EMPTY`, with zero history, in what leaves it ([`ContactHistory`]), so
//! every engine hands over the same tables.

use glam::Vec4;

use super::ParticleState;
use super::Physics;
use super::summing::{TableRead, TableWrite};

/// A free slot of a contact table.
pub const EMPTY: u32 = u32::MAX;
/// Partner id of the ground plane.
pub const GROUND: u32 = u32::MAX - 1;
/// Partner ids of the walls at x = +L, x = −L, z = +L, z = −L.
pub const WALLS: [u32; 4] = [u32::MAX - 2, u32::MAX - 3, u32::MAX - 4, u32::MAX - 5];

/// The largest sphere id a table can name (the ground's, the box walls'
/// and the `[[walls]]`' facets' ids, `sim::geometry::wall_id`, sit above
/// it).
/// 2²⁴ ids are kept for them: meshes take one id per patch (4 each).
pub const MAX_SPHERE_ID: u32 = u32::MAX - (1 << 24);

/// The contact history of N spheres in their original order, K slots a
/// sphere laid out as one buffer of [`ContactTables`]: what moves between
/// engines (insertion rebuilds an engine; checkpoints keep it). Empty
/// (K = 0) for runs without history.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactHistory {
    pub slots: usize,
    pub ids: Vec<u32>,
    pub hist: Vec<Vec4>,
}

impl ContactHistory {
    /// Occupied slots: contacts held (a sphere–sphere contact twice, once
    /// per side; walls and the ground once).
    pub fn occupied(&self) -> usize {
        self.ids.iter().filter(|&&id| id != EMPTY).count()
    }

    /// Spheres it holds tables for (0 without history).
    pub fn spheres(&self) -> usize {
        self.ids.len().checked_div(self.slots).unwrap_or(0)
    }

    /// Ends each table at its first `EMPTY` slot: every slot after it
    /// becomes `EMPTY` too, with zero history (the GPU engines' tables end
    /// there and leave stale slots after it).
    pub fn end_at_first_empty(&mut self) {
        self.free_past(|_, ids| ids.iter().position(|&id| id == EMPTY).unwrap_or(ids.len()));
    }

    /// Frees the slots of table i from `end(i, its ids)` on: `EMPTY`, with
    /// zero history. Zeros are written only where something else is, so
    /// pages never touched stay so.
    fn free_past(&mut self, end: impl Fn(usize, &[u32]) -> usize + Sync) {
        use rayon::prelude::*;
        let k = self.slots;
        if k == 0 {
            return;
        }
        self.ids
            .par_chunks_mut(k)
            .zip(self.hist.par_chunks_mut(2 * k))
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (ids, hist))| {
                let from = end(i, ids);
                ids[from..].fill(EMPTY);
                for v in &mut hist[2 * from..] {
                    if *v != Vec4::ZERO {
                        *v = Vec4::ZERO;
                    }
                }
            });
    }

    /// `n` tables of `k` slots, table r's filled by `fill(r, ids, hist)`
    /// in parallel (its K ids and 2K history rows; the slots it leaves are
    /// free: `EMPTY`, zero).
    pub fn from_rows(
        n: usize,
        k: usize,
        fill: impl Fn(usize, &mut [u32], &mut [Vec4]) + Sync,
    ) -> Self {
        use rayon::prelude::*;
        if k == 0 {
            return ContactHistory::default();
        }
        let mut out = ContactHistory {
            slots: k,
            ids: vec![EMPTY; n * k],
            hist: bytemuck::zeroed_vec(2 * n * k),
        };
        out.ids
            .par_chunks_mut(k)
            .zip(out.hist.par_chunks_mut(2 * k))
            .enumerate()
            .with_min_len(256)
            .for_each(|(r, (ids, hist))| fill(r, ids, hist));
        out
    }

    /// The history with the spheres `out` marks taken out of the run: the
    /// others' tables without the entries naming them, each table still
    /// in its order with its free slots at the end. `remove`: their tables
    /// go too and the partners' ids are renumbered to where the spheres
    /// stand once the marked ones are gone (an outlet deleting them);
    /// else their tables are emptied and every sphere keeps its place (a
    /// sphere put back in elsewhere, with no contacts).
    pub fn without(&self, out: &[bool], remove: bool) -> Self {
        let k = self.slots;
        if k == 0 {
            return self.clone();
        }
        let mut place = Vec::with_capacity(out.len());
        let mut next = 0u32;
        for &o in out {
            place.push(next);
            next += u32::from(!(o && remove));
        }
        let rows: Vec<usize> = (0..out.len()).filter(|&r| !(out[r] && remove)).collect();
        Self::from_rows(rows.len(), k, |w, ids, hist| {
            let r = rows[w];
            if out[r] {
                return;
            }
            let mut m = 0;
            for s in 0..k {
                let id = self.ids[r * k + s];
                if id == EMPTY {
                    continue;
                }
                let id = if id <= MAX_SPHERE_ID {
                    if out[id as usize] {
                        continue;
                    }
                    place[id as usize]
                } else {
                    id
                };
                ids[m] = id;
                hist[2 * m] = self.hist[2 * (r * k + s)];
                hist[2 * m + 1] = self.hist[2 * (r * k + s) + 1];
                m += 1;
            }
        })
    }

    /// Adds empty tables for `n` more spheres.
    pub fn extend_empty(&mut self, n: usize) {
        self.ids.extend(std::iter::repeat_n(EMPTY, n * self.slots));
        self.hist
            .extend(std::iter::repeat_n(Vec4::ZERO, 2 * n * self.slots));
    }

    /// Checks it fits `n` spheres under `params` (same slots, same count).
    pub fn check_for(&self, n: usize, params: &Physics) -> Result<(), crate::Error> {
        let slots = if params.needs_history() {
            params.contact_slots as usize
        } else {
            0
        };
        if self.slots != slots
            || (slots > 0 && self.spheres() != n)
            || self.hist.len() != 2 * self.ids.len()
        {
            return Err(crate::Error::invalid(format!(
                "contact history for {} spheres of {} slots does not fit {n} spheres of {slots} \
                 slots (the run's --contact-slots or model changed)",
                self.spheres(),
                self.slots
            )));
        }
        Ok(())
    }

    /// The history with its spheres in another order: sphere k of the
    /// result is sphere `order[k]` (partner ids are left as they are).
    pub fn gathered(&self, order: &[u32]) -> Self {
        let k = self.slots;
        ContactHistory {
            slots: k,
            ids: order
                .iter()
                .flat_map(|&i| {
                    self.ids[i as usize * k..(i as usize + 1) * k]
                        .iter()
                        .copied()
                })
                .collect(),
            hist: order
                .iter()
                .flat_map(|&i| {
                    self.hist[2 * i as usize * k..2 * (i as usize + 1) * k]
                        .iter()
                        .copied()
                })
                .collect(),
        }
    }
}

/// Keeps, in place and in order, the spheres `r` of `state` for which
/// `keep(r)` holds, with their entries of `ids` (one per sphere) and their
/// tables in `history` (if it has slots): a compaction without copies of
/// what stays where it is.
pub fn retain_spheres(
    state: &mut ParticleState,
    ids: &mut Vec<u32>,
    history: &mut ContactHistory,
    mut keep: impl FnMut(usize) -> bool,
) {
    let k = history.slots;
    let mut w = 0;
    for r in 0..ids.len() {
        if keep(r) {
            if w != r {
                state.positions[w] = state.positions[r];
                state.velocities[w] = state.velocities[r];
                state.colours[w] = state.colours[r];
                state.omegas[w] = state.omegas[r];
                ids[w] = ids[r];
                history.ids.copy_within(r * k..(r + 1) * k, w * k);
                history
                    .hist
                    .copy_within(2 * r * k..2 * (r + 1) * k, 2 * w * k);
            }
            w += 1;
        }
    }
    for v in [
        &mut state.positions,
        &mut state.velocities,
        &mut state.colours,
        &mut state.omegas,
    ] {
        v.truncate(w);
    }
    ids.truncate(w);
    history.ids.truncate(w * k);
    history.hist.truncate(2 * w * k);
}

/// The contact tables of N spheres, double-buffered (see the module docs).
/// Slot k of sphere i is `ids[i·K + k]`, `hist[2(i·K + k)]` and `+1`; sphere
/// i's contacts are its first `used[i]` slots, and the slots after them are
/// ignored (they may hold stale entries: a step writes only its contacts and
/// a sort moves only those, so a sphere without contacts costs 4 bytes a
/// step, not its whole table). What leaves the tables ([`ContactHistory`])
/// has every slot past the contacts `EMPTY` with zero history. Empty (K =
/// 0) when the run keeps no history.
#[derive(Clone, Debug, Default)]
pub struct ContactTables {
    /// Slots per sphere, K.
    pub slots: usize,
    pub ids: [Vec<u32>; 2],
    pub hist: [Vec<Vec4>; 2],
    /// Slots in use per sphere.
    pub used: [Vec<u32>; 2],
    /// Which of the two holds the latest tables.
    pub current: usize,
}

impl ContactTables {
    /// Tables for `n` spheres starting from `history` (checked to fit).
    pub fn with_history(
        n: usize,
        params: &Physics,
        history: Option<&ContactHistory>,
    ) -> Result<Self, crate::Error> {
        use rayon::prelude::*;
        let mut t = ContactTables::new(n, params);
        let Some(h) = history else {
            return Ok(t);
        };
        h.check_for(n, params)?;
        let k = t.slots;
        if k == 0 {
            return Ok(t);
        }
        // Only each table's contacts are copied (up to its first EMPTY):
        // the free slots' pages stay untouched.
        t.ids[0]
            .par_chunks_mut(k)
            .zip(t.hist[0].par_chunks_mut(2 * k))
            .zip(t.used[0].par_iter_mut())
            .zip(h.ids.par_chunks(k).zip(h.hist.par_chunks(2 * k)))
            .with_min_len(256)
            .for_each(|(((ids, hist), used), (from_ids, from_hist))| {
                let u = from_ids.iter().take_while(|&&id| id != EMPTY).count();
                ids[..u].copy_from_slice(&from_ids[..u]);
                hist[..2 * u].copy_from_slice(&from_hist[..2 * u]);
                *used = u as u32;
            });
        Ok(t)
    }

    /// The latest tables, as they leave (free slots `EMPTY` and zero), in
    /// the engine's own slot order. One copy; the free slots' pages are
    /// never written.
    pub fn history(&self) -> ContactHistory {
        let n = self.used[self.current].len();
        ContactHistory::from_rows(n, self.slots, |slot, ids, hist| {
            let from = self.read(slot);
            ids[..from.ids.len()].copy_from_slice(from.ids);
            hist[..from.hist.len()].copy_from_slice(from.hist);
        })
    }

    /// Tables for `n` spheres under `params` (none without history).
    pub fn new(n: usize, params: &Physics) -> Self {
        let slots = if params.needs_history() {
            params.contact_slots as usize
        } else {
            0
        };
        Self::with_slots(n, slots)
    }

    /// Tables of `slots` slots for `n` spheres (none for 0 slots).
    pub fn with_slots(n: usize, slots: usize) -> Self {
        let spheres = if slots > 0 { n } else { 0 };
        // Zeroed by the allocator: pages are touched when first written.
        ContactTables {
            slots,
            ids: [vec![EMPTY; n * slots], vec![EMPTY; n * slots]],
            hist: [
                bytemuck::zeroed_vec(2 * n * slots),
                bytemuck::zeroed_vec(2 * n * slots),
            ],
            used: [vec![0; spheres], vec![0; spheres]],
            current: 0,
        }
    }

    /// The latest table of the sphere in slot `i`.
    pub fn read(&self, i: usize) -> TableRead<'_> {
        let c = self.current;
        TableSet {
            slots: self.slots,
            ids: &self.ids[c],
            hist: &self.hist[c],
            used: &self.used[c],
        }
        .get(i)
    }

    /// The latest tables and the buffers the next step writes, split.
    pub fn split(&mut self) -> (TableSet<'_>, TableSetMut<'_>) {
        let c = self.current;
        let [ids_0, ids_1] = &mut self.ids;
        let [hist_0, hist_1] = &mut self.hist;
        let [used_0, used_1] = &mut self.used;
        let ((old_ids, new_ids), (old_hist, new_hist), (old_used, new_used)) = if c == 0 {
            ((ids_0, ids_1), (hist_0, hist_1), (used_0, used_1))
        } else {
            ((ids_1, ids_0), (hist_1, hist_0), (used_1, used_0))
        };
        (
            TableSet {
                slots: self.slots,
                ids: old_ids,
                hist: old_hist,
                used: old_used,
            },
            TableSetMut {
                slots: self.slots,
                ids: new_ids,
                hist: new_hist,
                used: new_used,
            },
        )
    }

    /// Makes the tables written by the last step the latest.
    pub fn swap(&mut self) {
        self.current = 1 - self.current;
    }

    /// Reorders the latest tables: slot k gets the table of slot
    /// `order[k]` (the grid engines' sort).
    pub fn gather(&mut self, order: &[u32]) {
        use rayon::prelude::*;
        let k = self.slots;
        if k == 0 {
            return;
        }
        // Into the other buffer (the next step overwrites it anyway), in
        // parallel, without allocating; then that one is the latest. Only
        // the contacts move.
        let (old, new) = self.split();
        new.ids
            .par_chunks_mut(k)
            .zip(new.hist.par_chunks_mut(2 * k))
            .zip(new.used.par_iter_mut())
            .zip(order.par_iter())
            .with_min_len(256)
            .for_each(|(((ids, hist), used), &i)| {
                let from = old.get(i as usize);
                ids[..from.ids.len()].copy_from_slice(from.ids);
                hist[..from.hist.len()].copy_from_slice(from.hist);
                *used = from.ids.len() as u32;
            });
        self.swap();
    }

    /// Rewrites the latest tables in place, sphere by sphere in parallel:
    /// `f(slot, ids, hist, used)` gets the slot's `K` ids, `2K` history
    /// rows and its count of slots in use, to change as it likes
    /// (`cpu-grid` writes its pair history into the tables and takes it
    /// back out this way).
    pub fn rewrite_latest(&mut self, f: impl Fn(usize, &mut [u32], &mut [Vec4], &mut u32) + Sync) {
        use rayon::prelude::*;
        let (c, k) = (self.current, self.slots);
        if k == 0 {
            return;
        }
        self.ids[c]
            .par_chunks_mut(k)
            .zip(self.hist[c].par_chunks_mut(2 * k))
            .zip(self.used[c].par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, ((ids, hist), used))| f(i, ids, hist, used));
    }

    /// Contacts held in the latest tables (each sphere–sphere contact is
    /// held twice, once per side).
    pub fn held(&self) -> usize {
        self.used[self.current].iter().map(|&u| u as usize).sum()
    }
}

/// Read-only view of one buffer of tables.
#[derive(Clone, Copy, Debug)]
pub struct TableSet<'a> {
    pub slots: usize,
    pub ids: &'a [u32],
    pub hist: &'a [Vec4],
    pub used: &'a [u32],
}

impl<'a> TableSet<'a> {
    /// The contacts of sphere `i` (none without history).
    #[inline]
    pub fn get(&self, i: usize) -> TableRead<'a> {
        let Some(&used) = self.used.get(i) else {
            return TableRead {
                ids: &[],
                hist: &[],
            };
        };
        let (k, u) = (self.slots, used as usize);
        TableRead {
            ids: &self.ids[i * k..i * k + u],
            hist: &self.hist[2 * i * k..2 * (i * k + u)],
        }
    }
}

/// The buffer of tables a step writes.
#[derive(Debug)]
pub struct TableSetMut<'a> {
    pub slots: usize,
    pub ids: &'a mut [u32],
    pub hist: &'a mut [Vec4],
    pub used: &'a mut [u32],
}

impl<'a> TableSetMut<'a> {
    /// One writer per sphere, in order (none without history).
    pub fn writers(self) -> impl Iterator<Item = TableWrite<'a>> {
        let k = self.slots.max(1);
        self.ids
            .chunks_mut(k)
            .zip(self.hist.chunks_mut(2 * k))
            .zip(self.used.iter_mut())
            .map(|((ids, hist), used)| TableWrite {
                ids,
                hist,
                count: 0,
                used: Some(used),
            })
    }

    /// The writer of the `k`th sphere's table.
    #[inline]
    pub fn writer(&mut self, k: usize) -> TableWrite<'_> {
        let s = self.slots;
        TableWrite {
            ids: &mut self.ids[k * s..(k + 1) * s],
            hist: &mut self.hist[2 * k * s..2 * (k + 1) * s],
            count: 0,
            used: Some(&mut self.used[k]),
        }
    }

    /// The tables of blocks of `block` spheres, for a parallel loop over
    /// blocks (each then takes its [`writers`](Self::writers)).
    pub fn par_blocks(
        self,
        block: usize,
    ) -> impl rayon::iter::IndexedParallelIterator<Item = TableSetMut<'a>> {
        use rayon::prelude::*;
        let (k, slots) = (self.slots.max(1), self.slots);
        self.ids
            .par_chunks_mut(k * block)
            .zip(self.hist.par_chunks_mut(2 * k * block))
            .zip(self.used.par_chunks_mut(block))
            .map(move |((ids, hist), used)| TableSetMut {
                slots,
                ids,
                hist,
                used,
            })
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::sim::SimParams;
    use crate::sim::contact::History;
    use crate::sim::contact::tests::history_params;

    #[test]
    fn spheres_taken_out_leave_no_entries_and_the_rest_are_renumbered() {
        // Four spheres, three slots each: 0–1, 0–3, 1–2, 2–3 in contact,
        // 2 on the ground. Taking out 1: 0 keeps 3 (now 2), 2 (now 1)
        // keeps its ground and 3, in their order. Putting 1 elsewhere
        // instead: its table empties, no one names it, no one moves.
        let h = |x: f32| Vec4::splat(x);
        let mut c = ContactHistory {
            slots: 3,
            ids: vec![EMPTY; 12],
            hist: vec![Vec4::ZERO; 24],
        };
        let mut put = |r: usize, s: usize, id: u32, x: f32| {
            c.ids[r * 3 + s] = id;
            c.hist[2 * (r * 3 + s)] = h(x);
            c.hist[2 * (r * 3 + s) + 1] = h(-x);
        };
        put(0, 0, 1, 1.0);
        put(0, 1, 3, 2.0);
        put(1, 0, 0, 3.0);
        put(1, 1, 2, 4.0);
        put(2, 0, 1, 5.0);
        put(2, 1, GROUND, 6.0);
        put(2, 2, 3, 7.0);
        put(3, 0, 0, 8.0);
        put(3, 1, 2, 9.0);
        let out = [false, true, false, false];
        let gone = c.without(&out, true);
        assert_eq!(gone.spheres(), 3);
        assert_eq!(gone.ids, [2, EMPTY, EMPTY, GROUND, 2, EMPTY, 0, 1, EMPTY]);
        assert_eq!(gone.hist[0], h(2.0));
        assert_eq!(gone.hist[1], h(-2.0));
        assert_eq!(gone.hist[2 * 3], h(6.0));
        assert_eq!(gone.hist[2 * 4], h(7.0));
        assert_eq!(gone.hist[2 * 5], Vec4::ZERO);
        let moved = c.without(&out, false);
        assert_eq!(
            moved.ids,
            [
                3, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY, GROUND, 3, EMPTY, 0, 2, EMPTY
            ]
        );
    }

    #[test]
    fn tables_find_by_id_and_drop_what_is_not_pushed() {
        let mut ids = [EMPTY; 4];
        let mut hist = [Vec4::ZERO; 8];
        let mut used = 0;
        let mut w = TableWrite {
            ids: &mut ids,
            hist: &mut hist,
            count: 0,
            used: Some(&mut used),
        };
        let h = History {
            tangential: Vec3::X,
            rolling: Vec3::Z,
            twist: 0.25,
        };
        w.push(7, &h);
        w.push(GROUND, &History::default());
        assert_eq!(w.finish(), 2);
        assert_eq!(used, 2);
        let r = TableRead {
            ids: &ids[..2],
            hist: &hist[..4],
        };
        assert_eq!(r.find(7), h);
        assert_eq!(r.find(8), History::default());
        let mut ids2 = [EMPTY; 1];
        let mut hist2 = [Vec4::ZERO; 2];
        let mut used = 0;
        let mut w = TableWrite {
            ids: &mut ids2,
            hist: &mut hist2,
            count: 0,
            used: Some(&mut used),
        };
        w.push(1, &h);
        w.push(2, &h);
        assert_eq!(w.finish(), 2, "overflow is counted, not hidden");
        assert_eq!(used, 1, "only the slots there are are in use");
    }

    #[test]
    fn slots_past_a_tables_contacts_are_ignored_and_leave_as_empty() {
        let params: crate::sim::Physics = SimParams {
            contact_slots: 3,
            ..history_params()
        }
        .into();
        let mut t = ContactTables::new(2, &params);
        let h = |x: f32| History {
            tangential: Vec3::splat(x),
            rolling: Vec3::ZERO,
            twist: 0.0,
        };
        // Step 1: sphere 0 touches 5, 6, 7; sphere 1 touches 9.
        let step = |t: &mut ContactTables, contacts: [&[u32]; 2]| {
            let (_, new) = t.split();
            for (mut w, c) in new.writers().zip(contacts) {
                for &id in c {
                    w.push(id, &h(id as f32));
                }
                w.finish();
            }
            t.swap();
        };
        step(&mut t, [&[5, 6, 7], &[9]]);
        // Steps 2 and 3: sphere 0 keeps only 6; its buffer of step 1 is
        // written again in step 3 and still holds 5, 6, 7 past slot 0.
        step(&mut t, [&[5, 6], &[]]);
        step(&mut t, [&[6], &[]]);
        assert_eq!(t.held(), 1);
        assert_eq!(t.read(0).find(6), h(6.0));
        assert_eq!(
            t.read(0).find(7),
            History::default(),
            "a stale slot was read"
        );
        let out = t.history();
        assert_eq!(out.ids, [6, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY]);
        // The sort moves the contacts; the history says the same after it,
        // and tables made from it hold the same contacts.
        t.gather(&[1, 0]);
        assert_eq!(t.history().ids, [EMPTY, EMPTY, EMPTY, 6, EMPTY, EMPTY]);
        assert_eq!(t.read(1).find(6), h(6.0));
        // In original order again: the same contacts.
        let g = t.history().gathered(&[1, 0]);
        assert_eq!(g.ids, [6, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY]);
        assert_eq!(g.hist[0], h(6.0).tangential.extend(0.0));
        let back = ContactTables::with_history(2, &params, Some(&t.history())).unwrap();
        assert_eq!(back.held(), 1);
        assert_eq!(back.read(1).find(6), h(6.0));
        assert_eq!(t.history(), back.history());
    }
}
