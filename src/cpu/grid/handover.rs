//! `cpu-grid`'s contact history where the pair pass does not hold it:
//! handed over from one set of pairs to the next across a rebuild
//! ([`Handover`]), and as it leaves the engine ([`ContactHistory`], K slots
//! a sphere, both sides of every contact).
//!
//! Between rebuilds a sphere's contacts with other spheres live in the
//! pairs (`pairs.rs`), and its boundaries' contacts in small
//! double-buffered tables of [`WALL_SLOTS`] slots (the ground and four
//! walls) plus one per facet of the run's walls of any shape
//! (`Walls::slots`): a table never overflows. No K-slot table is kept: at 1 M
//! spheres two of them were 1.15 GB. Before the sort of a rebuild each
//! pair that is a contact leaves its history in the holding sphere's row of
//! the handover, in the order the sphere's list held it; the new pairs take
//! it back by the partner's id, from the new holder's row or, with the
//! tangential displacement turned round, from the partner's. An engine
//! built from a [`ContactHistory`] starts with it as its handover (every
//! entry, both sides, as it came), so what it is asked for before its first
//! step is what it was given.

use super::pairs::{MIRROR, NO_PAIR};
use super::*;
use crate::sim::history::{EMPTY, MAX_SPHERE_ID, WALLS};

/// Slots of a sphere's boundary table: the ground and the four walls.
pub(super) const WALL_SLOTS: usize = 1 + WALLS.len();

/// Sphere–sphere history waiting for the next pairs: rows of
/// (partner id, tangential displacement and twist, rolling displacement),
/// both sides of every contact, [`LIST_CHUNK`] rows to a chunk.
#[derive(Clone, Debug, Default)]
pub(super) struct Handover {
    /// The row of each original index (a copy of `slot_of` when the rows
    /// are slots); empty: the index itself.
    at: Vec<u32>,
    /// Whether the rows came from a [`ContactHistory`], the boundaries'
    /// entries with the spheres' (otherwise the boundaries are in the
    /// tables).
    whole: bool,
    chunks: Vec<HandoverChunk>,
}

/// [`LIST_CHUNK`] rows of a [`Handover`].
#[derive(Clone, Debug, Default)]
struct HandoverChunk {
    /// Row k's entries are `start[k]..start[k + 1]`.
    start: Vec<u32>,
    keys: Vec<u32>,
    hist: Vec<[Vec4; 2]>,
}

impl HandoverChunk {
    fn clear(&mut self) {
        self.start.clear();
        self.start.push(0);
        self.keys.clear();
        self.hist.clear();
    }

    fn push(&mut self, key: u32, h: [Vec4; 2]) {
        self.keys.push(key);
        self.hist.push(h);
    }

    fn end_row(&mut self) {
        self.start.push(self.keys.len() as u32);
    }
}

impl Handover {
    /// Every entry of `history`'s tables (original order), as they are.
    pub(super) fn of_history(history: &ContactHistory) -> Self {
        let k = history.slots;
        if k == 0 {
            return Handover::default();
        }
        let chunks = history
            .ids
            .par_chunks(k * LIST_CHUNK)
            .zip(history.hist.par_chunks(2 * k * LIST_CHUNK))
            .map(|(ids, hist)| {
                let mut c = HandoverChunk::default();
                c.clear();
                for (ids, hist) in ids.chunks(k).zip(hist.chunks(2 * k)) {
                    for (q, &id) in ids.iter().enumerate() {
                        if id == EMPTY {
                            break;
                        }
                        c.push(id, [hist[2 * q], hist[2 * q + 1]]);
                    }
                    c.end_row();
                }
                c
            })
            .collect();
        Handover {
            at: Vec::new(),
            whole: true,
            chunks,
        }
    }

    /// The entries of original index `x`'s row.
    fn row(&self, x: usize) -> (&[u32], &[[Vec4; 2]]) {
        let r = if self.at.is_empty() {
            x
        } else {
            self.at[x] as usize
        };
        let Some(c) = self.chunks.get(r / LIST_CHUNK) else {
            return (&[], &[]);
        };
        let k = r % LIST_CHUNK;
        let Some(&end) = c.start.get(k + 1) else {
            return (&[], &[]);
        };
        let e = c.start[k] as usize..end as usize;
        (&c.keys[e.clone()], &c.hist[e])
    }

    /// Original index `x`'s entry for partner `key`, from x's side.
    pub(super) fn find(&self, x: usize, key: u32) -> Option<[Vec4; 2]> {
        let (keys, hist) = self.row(x);
        keys.iter().position(|&k| k == key).map(|q| hist[q])
    }

    /// Taken back by the new pairs: emptied, keeping its buffers for the
    /// next rebuild (what the engine started from is not kept).
    pub(super) fn done(&mut self) {
        if self.whole {
            *self = Handover::default();
            return;
        }
        self.at.clear();
        for c in &mut self.chunks {
            c.clear();
        }
    }
}

impl CpuGridEngine {
    /// The boundary tables of `n` spheres under `params` (the boundaries'
    /// entries of `history`, original order) and the handover (all of
    /// `history`). Checked to fit.
    pub(super) fn history_parts(
        n: usize,
        params: &Physics,
        history: Option<&ContactHistory>,
    ) -> Result<(ContactTables, Handover), Error> {
        let slots = if params.needs_history() {
            WALL_SLOTS + params.walls.slots()
        } else {
            0
        };
        let mut tables = ContactTables::with_slots(n, slots);
        let Some(h) = history.filter(|_| slots > 0) else {
            return Ok((tables, Handover::default()));
        };
        h.check_for(n, params)?;
        let k = h.slots;
        let boundary = |id: u32| id != EMPTY && id > MAX_SPHERE_ID;
        // A slot for each boundary facet: more entries can only be repeats.
        if let Some(i) = h
            .ids
            .chunks(k)
            .position(|t| t.iter().filter(|&&id| boundary(id)).count() > slots)
        {
            return Err(Error::invalid(format!(
                "the contact history of sphere {i} names more than {slots} boundaries (the \
                 ground, four walls and the facets of the run's walls): it is not a jostle \
                 engine's"
            )));
        }
        tables.rewrite_latest(|i, ids, hist, used| {
            let mut u = 0;
            for (q, &id) in h.ids[i * k..(i + 1) * k].iter().enumerate() {
                if id == EMPTY {
                    break;
                }
                if boundary(id) {
                    ids[u] = id;
                    hist[2 * u] = h.hist[2 * (i * k + q)];
                    hist[2 * u + 1] = h.hist[2 * (i * k + q) + 1];
                    u += 1;
                }
            }
            *used = u as u32;
        });
        Ok((tables, Handover::of_history(h)))
    }

    /// Calls `put(partner id, history from its side)` for each contact of
    /// slot `i`'s sphere with another sphere, in list order (none for a
    /// ghost).
    fn sphere_entries(&self, i: usize, mut put: impl FnMut(u32, [Vec4; 2])) {
        let (ids, keys) = (&self.ids, self.keys.as_deref());
        if ids[i] as usize >= self.owned {
            return;
        }
        let (c, q) = (i / LIST_CHUNK, i % LIST_CHUNK);
        let chunk = &self.lists[c];
        for e in chunk.start[q] as usize..chunk.start[q + 1] as usize {
            let (j, r) = (chunk.list[e] as usize, self.refs[c][e]);
            if r == NO_PAIR {
                continue;
            }
            let (pc, p) = if r & MIRROR == 0 {
                (&self.pairs[c], r as usize)
            } else {
                (&self.pairs[j / LIST_CHUNK], (r ^ MIRROR) as usize)
            };
            if !pc.live[p] {
                continue;
            }
            let [t, rolling] = pc.hist[p];
            // Seen from b, the tangential displacement turns round; the
            // twist and the rolling displacement do not.
            let t = if r & MIRROR == 0 {
                t
            } else {
                (-t.xyz()).extend(t.w)
            };
            put(Self::table_key(ids, keys, j), [t, rolling]);
        }
    }

    /// Before a rebuild's sort: each sphere's contacts with spheres into
    /// its row of the handover (rows by slot), both sides. Nothing to do
    /// without history or before the pairs are built (the handover then
    /// holds what the engine started from).
    pub(super) fn hand_over(&mut self) {
        if self.tables.slots == 0 || !self.pairs_current {
            return;
        }
        let mut h = std::mem::take(&mut self.handover);
        let n = self.state.len();
        let chunks = n.div_ceil(LIST_CHUNK);
        h.chunks.resize_with(chunks, HandoverChunk::default);
        h.chunks.truncate(chunks);
        h.chunks.par_iter_mut().enumerate().for_each(|(c, hc)| {
            hc.clear();
            for i in c * LIST_CHUNK..((c + 1) * LIST_CHUNK).min(n) {
                self.sphere_entries(i, |id, e| hc.push(id, e));
                hc.end_row();
            }
        });
        h.at.clone_from(&self.slot_of);
        h.whole = false;
        self.handover = h;
        self.pairs_current = false;
    }

    /// The latest history, K slots a sphere, row r of the result the
    /// sphere of slot `slot(r)`: its contacts with spheres in list order
    /// (the partner's id, the history from its side), then its
    /// boundaries', as the tables of an engine that computes each side
    /// would hold them.
    pub(super) fn export(
        &self,
        rows: usize,
        slot: impl Fn(usize) -> usize + Sync,
    ) -> ContactHistory {
        let k = if self.tables.slots > 0 {
            self.params.contact_slots as usize
        } else {
            0
        };
        ContactHistory::from_rows(rows, k, |r, t_ids, t_hist| {
            let i = slot(r);
            let mut u = 0;
            let mut put = |id: u32, h: [Vec4; 2]| {
                if u < k {
                    t_ids[u] = id;
                    t_hist[2 * u] = h[0];
                    t_hist[2 * u + 1] = h[1];
                }
                u += 1;
            };
            if self.pairs_current {
                self.sphere_entries(i, &mut put);
            } else {
                let (keys, hist) = self.handover.row(self.ids[i] as usize);
                for (&id, &h) in keys.iter().zip(hist) {
                    put(id, h);
                }
                if self.handover.whole {
                    return;
                }
            }
            let w = self.tables.read(i);
            for (q, &id) in w.ids.iter().enumerate() {
                put(id, [w.hist[2 * q], w.hist[2 * q + 1]]);
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::sim::contact::tests::history_params;
    use crate::sim::history::GROUND;

    /// A packed 4 × 4 × 4 block of spheres on the ground, slightly
    /// overlapping, with random velocities and spins.
    fn pile() -> (SimParams, ParticleState) {
        let params = SimParams {
            rolling_friction: 0.1,
            density: 2500.0,
            ..history_params()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let (r, gap) = (0.05f32, 0.097f32);
        let mut s = ParticleState::default();
        for x in 0..4 {
            for y in 0..4 {
                for z in 0..4 {
                    let c =
                        Vec3::new(x as f32, y as f32, z as f32) * gap + Vec3::new(0.0, 0.047, 0.0);
                    s.positions.push(c.extend(r));
                    let v =
                        Vec3::from_array(std::array::from_fn(|_| rng.random_range(-0.02..0.02)));
                    s.velocities.push(v.extend(params.mass_of(r)));
                    s.colours.push(Vec4::ONE);
                    let w = Vec3::from_array(std::array::from_fn(|_| rng.random_range(-0.5..0.5)));
                    s.omegas.push(w.extend(0.0));
                }
            }
        }
        (params, s)
    }

    /// Each sphere's (partner → history) of a history, whatever the order
    /// of its table.
    fn by_partner(h: &ContactHistory) -> Vec<BTreeMap<u32, [[u32; 4]; 2]>> {
        let k = h.slots;
        (0..h.spheres())
            .map(|i| {
                (0..k)
                    .filter(|&q| h.ids[i * k + q] != EMPTY)
                    .map(|q| {
                        let bits = |v: Vec4| v.to_array().map(f32::to_bits);
                        let e = 2 * (i * k + q);
                        (h.ids[i * k + q], [bits(h.hist[e]), bits(h.hist[e + 1])])
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn history_crosses_a_rebuild_and_leaves_as_it_came() {
        let (params, start) = pile();
        let mut e = CpuGridEngine::new(params, start).unwrap();
        e.run(40).unwrap();
        let before = e.read_history().unwrap();
        let contacts = by_partner(&before);
        let spheres: usize = contacts
            .iter()
            .map(|c| c.keys().filter(|&&id| id <= MAX_SPHERE_ID).count())
            .sum();
        let ground = contacts.iter().filter(|c| c.contains_key(&GROUND)).count();
        assert!(
            spheres > 100 && ground > 8,
            "{spheres} sphere contacts, {ground} on the ground"
        );
        // Both sides of every contact, the tangential displacement turned
        // round, the rest the same.
        for (i, c) in contacts.iter().enumerate() {
            for (&j, h) in c.iter().filter(|(j, _)| **j <= MAX_SPHERE_ID) {
                let other = contacts[j as usize][&(i as u32)];
                let t = |b: [u32; 4]| Vec4::from_array(b.map(f32::from_bits));
                assert_eq!(t(other[0]).xyz(), -t(h[0]).xyz(), "{i}–{j}");
                assert_eq!(other[0][3], h[0][3], "{i}–{j}: twist");
                assert_eq!(other[1], h[1], "{i}–{j}: rolling");
            }
        }
        // A rebuild hands every contact over to the new pairs: the same
        // history after it, bit for bit.
        e.stale = true;
        e.refresh().unwrap();
        assert_eq!(by_partner(&e.read_history().unwrap()), contacts);
        // Built from it, with each table's entries the other way round:
        // read before a step, the engine gives it back as it came.
        let mut reversed = before.clone();
        let k = reversed.slots;
        for i in 0..reversed.spheres() {
            let u = reversed.ids[i * k..(i + 1) * k]
                .iter()
                .take_while(|&&id| id != EMPTY)
                .count();
            reversed.ids[i * k..i * k + u].reverse();
            let rows: Vec<[Vec4; 2]> = (0..u)
                .rev()
                .map(|q| {
                    [
                        reversed.hist[2 * (i * k + q)],
                        reversed.hist[2 * (i * k + q) + 1],
                    ]
                })
                .collect();
            for (q, r) in rows.into_iter().enumerate() {
                reversed.hist[2 * (i * k + q)] = r[0];
                reversed.hist[2 * (i * k + q) + 1] = r[1];
            }
        }
        let state = e.read_state().unwrap();
        let mut a = CpuGridEngine::with_history(params, state.clone(), Some(&before)).unwrap();
        let mut b = CpuGridEngine::with_history(params, state, Some(&reversed)).unwrap();
        assert_eq!(b.read_history().unwrap(), reversed);
        // And steps on from it as from the same history in any order.
        a.run(20).unwrap();
        b.run(20).unwrap();
        assert_eq!(a.read_state().unwrap(), b.read_state().unwrap());
        assert_eq!(a.read_history().unwrap(), b.read_history().unwrap());
    }
}
