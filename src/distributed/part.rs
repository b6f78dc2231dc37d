//! `Part`: a process's own spheres outside any engine, with their global
//! ids and contact tables: what is scattered at the start, migrates at a
//! rebuild and is gathered for output, and its wire format (`to_bytes`,
//! `from_bytes`: little-endian counts, then the arrays as they are in
//! memory).

use glam::Vec4;

use super::comm::Comm;
use crate::Error;
use crate::sim::ParticleState;
use crate::sim::history::{ContactHistory, retain_spheres};

/// What reads the spheres of a range of ids and their contact tables
/// (`Part::scatter_ranges_from_root`).
pub type RangeReader<'a> =
    dyn FnMut(std::ops::Range<usize>) -> Result<(ParticleState, ContactHistory), Error> + 'a;

/// A process's own spheres, outside any engine: what migrates.
#[derive(Clone, Debug, Default)]
pub struct Part {
    pub state: ParticleState,
    /// Each sphere's global id (its index in the whole run's order).
    pub ids: Vec<u32>,
    /// Their contact tables (K = 0 without history).
    pub history: ContactHistory,
}

impl Part {
    /// The spheres of `state` (the whole run, as every process built it)
    /// that process `rank` of `size` starts with: every `size`-th one. A
    /// start, not a decomposition: [`Distributed::new`] sends each sphere
    /// to its owner.
    pub fn strided(
        state: &ParticleState,
        history: &ContactHistory,
        rank: usize,
        size: usize,
    ) -> Self {
        let ids: Vec<u32> = (rank..state.len())
            .step_by(size.max(1))
            .map(|i| i as u32)
            .collect();
        let history = if history.slots > 0 {
            history.gathered(&ids)
        } else {
            history.clone()
        };
        Part {
            state: state.gathered(&ids),
            ids,
            history,
        }
    }

    /// Rank 0's start (`whole`: state and contact tables, in original
    /// order) cut as [`Part::strided`] and sent to each process, so that
    /// only rank 0 reads or builds it: no other process ever holds all of
    /// it. Collective; the other processes pass `None`.
    pub fn scatter_from_root<C: Comm>(
        comm: &C,
        whole: Option<(&ParticleState, &ContactHistory)>,
    ) -> Part {
        let (rank, size) = (comm.rank(), comm.size());
        if rank != 0 {
            let got = comm.exchange(&[], &[0]);
            return Part::from_bytes(&got[0]);
        }
        let empty = (ParticleState::default(), ContactHistory::default());
        let (state, history) = whole.unwrap_or((&empty.0, &empty.1));
        // One process's part at a time, so rank 0 holds at most one more
        // part than the start.
        for r in 1..size {
            comm.exchange(
                &[(r, Part::strided(state, history, r, size).to_bytes())],
                &[],
            );
        }
        Part::strided(state, history, 0, size)
    }

    /// Rank 0's start read a range of ids at a time (`read`: the spheres
    /// of ids `range`, with their tables, as a checkpoint or a scene
    /// builder gives them; `None` on the other processes), process r
    /// getting ids [r·⌈n/P⌉, (r+1)·⌈n/P⌉), asked for in that order (rank
    /// 0's own first): rank 0 holds its own range and one other at a time,
    /// never the whole start. A failed read on rank 0 is its error (the
    /// caller ends the run: the others wait for their range). Collective:
    /// the others receive as in [`Part::scatter_from_root`].
    pub fn scatter_ranges_from_root<C: Comm>(
        comm: &C,
        n: usize,
        read: Option<&mut RangeReader<'_>>,
    ) -> Result<Part, Error> {
        let (rank, size) = (comm.rank(), comm.size());
        let Some(read) = read.filter(|_| rank == 0) else {
            let got = comm.exchange(&[], &[0]);
            return Ok(Part::from_bytes(&got[0]));
        };
        let per = n.div_ceil(size).max(1);
        let mut part = |r: usize| -> Result<Part, Error> {
            let range = (r * per).min(n)..((r + 1) * per).min(n);
            let ids = (range.start as u32..range.end as u32).collect();
            let (state, history) = read(range)?;
            Ok(Part {
                state,
                ids,
                history,
            })
        };
        let own = part(0)?;
        for r in 1..size {
            let p = part(r)?;
            comm.exchange(&[(r, p.to_bytes())], &[]);
        }
        Ok(own)
    }

    pub(super) fn len(&self) -> usize {
        self.ids.len()
    }

    /// The spheres at `indices`, with their tables if `history` (ghosts
    /// go without).
    pub(super) fn pick(&self, indices: &[u32], history: bool) -> Part {
        Part {
            state: self.state.gathered(indices),
            ids: indices.iter().map(|&i| self.ids[i as usize]).collect(),
            history: if history && self.history.slots > 0 {
                self.history.gathered(indices)
            } else {
                ContactHistory::default()
            },
        }
    }

    /// Keeps the spheres whose flag is set, in order, in place.
    pub(super) fn retain(&mut self, keep: &[bool]) {
        retain_spheres(&mut self.state, &mut self.ids, &mut self.history, |r| {
            keep[r]
        });
    }

    /// Appends `other`'s spheres.
    pub(super) fn append(&mut self, other: Part) {
        let s = &mut self.state;
        s.positions.extend(other.state.positions);
        s.velocities.extend(other.state.velocities);
        s.colours.extend(other.state.colours);
        s.omegas.extend(other.state.omegas);
        self.ids.extend(other.ids);
        self.history.slots = self.history.slots.max(other.history.slots);
        self.history.ids.extend(other.history.ids);
        self.history.hist.extend(other.history.hist);
    }

    /// The bytes that carry it to another process.
    pub(super) fn to_bytes(&self) -> Vec<u8> {
        let s = &self.state;
        let mut out = Vec::new();
        out.extend_from_slice(&(self.len() as u64).to_le_bytes());
        out.extend_from_slice(&(self.history.slots as u64).to_le_bytes());
        out.extend_from_slice(bytemuck::cast_slice(&self.ids));
        for v in [&s.positions, &s.velocities, &s.colours, &s.omegas] {
            out.extend_from_slice(bytemuck::cast_slice(v));
        }
        out.extend_from_slice(bytemuck::cast_slice(&self.history.ids));
        out.extend_from_slice(bytemuck::cast_slice(&self.history.hist));
        out
    }

    pub(super) fn from_bytes(bytes: &[u8]) -> Part {
        let word =
            |k: usize| u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8")) as usize;
        let (n, slots) = (word(0), word(1));
        let mut at = 16;
        let mut take = |len: usize| {
            let b = &bytes[at..at + len];
            at += len;
            b
        };
        let ids: Vec<u32> = bytemuck::pod_collect_to_vec(take(4 * n));
        let mut rows = || -> Vec<Vec4> { bytemuck::pod_collect_to_vec(take(16 * n)) };
        let state = ParticleState {
            positions: rows(),
            velocities: rows(),
            colours: rows(),
            omegas: rows(),
        };
        let history = ContactHistory {
            slots,
            ids: bytemuck::pod_collect_to_vec(take(4 * n * slots)),
            hist: bytemuck::pod_collect_to_vec(take(32 * n * slots)),
        };
        Part {
            state,
            ids,
            history,
        }
    }
}
