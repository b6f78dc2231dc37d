//! `cpu-grid` as one process's part of a distributed run: built over its
//! own spheres and its neighbours' ghosts, taken apart at a rebuild, and
//! the rows that carry ghosts' new states between processes.

use super::*;

/// What makes a [`CpuGridEngine`] one process's part of a distributed run
/// (`distributed::Distributed`): its first `owned` spheres (original order) are
/// its own, the rest ghosts of its neighbours' spheres within contact
/// reach; `keys` are every sphere's global id (partners in the contact
/// tables are named by them, so tables mean the same on every process);
/// `r_max` is the largest radius of the whole run, so the skin and the
/// cells are those of the whole run.
#[derive(Clone, Debug)]
pub struct Ghosted {
    pub owned: usize,
    pub keys: Vec<u32>,
    pub r_max: f32,
}

impl CpuGridEngine {
    /// One process's part of a distributed run ([`Ghosted`]): `state` and
    /// `history` (original order, taken over) hold its own spheres first,
    /// then the ghosts (whose tables are never read).
    pub fn ghosted(
        params: impl Into<Physics>,
        state: ParticleState,
        history: ContactHistory,
        ghosted: Ghosted,
    ) -> Result<Self, Error> {
        let params: Physics = params.into();
        if ghosted.keys.len() != state.len() || ghosted.owned > state.len() {
            return Err(Error::invalid(format!(
                "{} spheres with {} ids, {} of them owned",
                state.len(),
                ghosted.keys.len(),
                ghosted.owned
            )));
        }
        let parts = Self::history_parts(state.len(), &params, Some(&history))?;
        Self::build(params, state, parts, Some(ghosted))
    }

    /// A distributed run's rebuild ([`Ghosted`]): the engine taken apart
    /// into its own spheres (ghosts dropped) in its slot order, each one's
    /// original index, and their latest contact history (K slots a
    /// sphere, as `read_history` gives it, then compacted in place to the
    /// own spheres).
    pub fn into_owned(mut self) -> (ParticleState, Vec<u32>, ContactHistory) {
        self.sync_flags();
        let mut history = self.export(self.ids.len(), |slot| slot);
        let (mut state, mut ids, owned) = (self.state, self.ids, self.owned);
        let own: Vec<bool> = ids.iter().map(|&i| (i as usize) < owned).collect();
        retain_spheres(&mut state, &mut ids, &mut history, |r| own[r]);
        (state, ids, history)
    }

    /// Appends position, velocity and angular velocity (three `vec4`s) of
    /// each sphere named by original index.
    pub fn pack(&self, originals: &[u32], out: &mut Vec<Vec4>) {
        let s = &self.state;
        for &i in originals {
            let k = self.slot_of[i as usize] as usize;
            out.extend([s.positions[k], s.velocities[k], s.omegas[k]]);
        }
    }

    /// Overwrites spheres `first..` (original order) from rows laid out as
    /// [`CpuGridEngine::pack`] writes them: a distributed run's ghosts,
    /// updated by their own processes.
    pub fn unpack(&mut self, first: usize, rows: &[Vec4]) {
        let s = &mut self.state;
        for (i, r) in rows.chunks_exact(3).enumerate() {
            let k = self.slot_of[first + i] as usize;
            (s.positions[k], s.velocities[k], s.omegas[k]) = (r[0], r[1], r[2]);
        }
    }
}
