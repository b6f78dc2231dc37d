//! The engine each process of a distributed run steps its part with
//! ([`Local`]): `cpu-grid` on the process's cores, or `gpu-grid` on its
//! own GPU ([`GpuLocal`]). Both hold the process's own spheres (original
//! indices `0..owned`) then the ghosts, name contact partners by the
//! spheres' global ids outside, and move only what they own.

use std::collections::HashMap;
use std::sync::Arc;

use glam::Vec4;

use crate::Error;
use crate::cpu::{CpuGridEngine, Ghosted};
use crate::gpu::{GpuContext, GpuGridEngine};
use crate::sim::geometry::{Servos, WallLoad};
use crate::sim::history::{ContactHistory, EMPTY, MAX_SPHERE_ID};
use crate::sim::{Engine, ParticleState, Physics, StateView};

/// What [`super::Distributed`] asks of the engine on each process.
pub trait Local: Sized {
    /// What building one needs besides its spheres.
    type Setup;
    /// The engine's name, as `--engine` gives it.
    const NAME: &'static str;

    /// The engine over `state`: own spheres then ghosts
    /// ([`Ghosted`]), with the tables of `history` (partners named by
    /// global ids); `sends` per neighbouring process the own spheres it
    /// holds as ghosts; `skin` the run's Verlet skin.
    fn ghosted(
        setup: &Self::Setup,
        params: Physics,
        state: ParticleState,
        history: ContactHistory,
        ghosted: Ghosted,
        sends: &[Vec<u32>],
        skin: f32,
    ) -> Result<Self, Error>;

    /// The own spheres (in the engine's order), their original indices,
    /// and their tables (partners named by global ids).
    fn into_owned(self) -> Result<(ParticleState, Vec<u32>, ContactHistory), Error>;

    /// Every sphere's state, in original order.
    fn read_state(&mut self) -> Result<ParticleState, Error>;

    /// [`Engine::view_state`].
    fn view_state(&mut self, f: &mut dyn FnMut(StateView<'_>)) -> Result<(), Error>;

    /// Every sphere's tables in original order, partners named by global
    /// ids.
    fn read_history(&mut self) -> Result<ContactHistory, Error>;

    /// Under `dem`: one step of the own spheres' contacts and moves;
    /// returns how many own spheres collide and whether one has moved
    /// half the skin since the ghosts were chosen.
    fn dem_step(&mut self) -> Result<(u32, bool), Error>;

    /// Under `none`: moves the own spheres; returns whether one has moved
    /// half the skin, and how many own spheres collide after the move if
    /// the engine detects in the same pass (`None`: [`Local::detect`]
    /// tells, once the ghosts' rows are in and the lists rebuilt).
    fn integrate(&mut self) -> Result<(bool, Option<u32>), Error>;

    /// Under `none`, after the ghosts' new rows are in: how many own
    /// spheres collide.
    fn detect(&mut self) -> Result<u32, Error>;

    /// Whether every own sphere is finite after the last step (an engine
    /// that checks in its step itself may always say so).
    fn all_finite(&self) -> bool;

    /// Appends the rows (position, velocity, spin) of the own spheres
    /// `originals` that neighbour `k` (in the order of the sends) holds as
    /// ghosts.
    fn pack(&self, k: usize, originals: &[u32], out: &mut Vec<Vec4>);

    /// Sets the rows of ghosts `first..` (three rows a ghost); the
    /// engine has them all after [`Local::unpacked`].
    fn unpack(&mut self, first: usize, rows: &[Vec4]);

    /// Every ghost's rows have been given.
    fn unpacked(&mut self) -> Result<(), Error> {
        Ok(())
    }

    /// Whether it takes servo walls over MPI, moved from the run's summed
    /// loads ([`Local::set_servos`]); one that does not is refused them.
    const SERVOS: bool;

    /// Whether its lists hold the walls where they were built (so the
    /// processes rebuild together when the walls have moved half the
    /// skin); an engine that sorts every step needs no such rebuild.
    const WALL_LISTS: bool;

    /// The force and torque the own spheres put on each wall in the last
    /// step (the process's share of each wall's load).
    fn wall_loads(&self) -> Vec<WallLoad>;

    /// Puts the servo walls where the whole run's loads moved them in the
    /// last step (the engine's own step moved them by its share alone).
    fn set_servos(&mut self, servos: &Servos) -> Result<(), Error>;
}

impl Local for CpuGridEngine {
    type Setup = ();
    const NAME: &'static str = "cpu-grid";
    const SERVOS: bool = true;
    const WALL_LISTS: bool = true;

    fn wall_loads(&self) -> Vec<WallLoad> {
        Engine::wall_loads(self)
    }

    fn set_servos(&mut self, servos: &Servos) -> Result<(), Error> {
        CpuGridEngine::set_servos(self, servos);
        Ok(())
    }

    fn ghosted(
        _: &(),
        params: Physics,
        state: ParticleState,
        history: ContactHistory,
        ghosted: Ghosted,
        _: &[Vec<u32>],
        _: f32,
    ) -> Result<Self, Error> {
        CpuGridEngine::ghosted(params, state, history, ghosted)
    }

    fn into_owned(self) -> Result<(ParticleState, Vec<u32>, ContactHistory), Error> {
        Ok(CpuGridEngine::into_owned(self))
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        Engine::read_state(self)
    }

    fn view_state(&mut self, f: &mut dyn FnMut(StateView<'_>)) -> Result<(), Error> {
        Engine::view_state(self, f)
    }

    fn read_history(&mut self) -> Result<ContactHistory, Error> {
        Engine::read_history(self)
    }

    fn dem_step(&mut self) -> Result<(u32, bool), Error> {
        let out = CpuGridEngine::dem_step(self)?;
        self.count_step();
        Ok(out)
    }

    fn integrate(&mut self) -> Result<(bool, Option<u32>), Error> {
        let moved = CpuGridEngine::integrate(self);
        self.count_step();
        Ok((moved, None))
    }

    fn detect(&mut self) -> Result<u32, Error> {
        CpuGridEngine::detect(self)
    }

    fn all_finite(&self) -> bool {
        CpuGridEngine::all_finite(self)
    }

    fn pack(&self, _: usize, originals: &[u32], out: &mut Vec<Vec4>) {
        CpuGridEngine::pack(self, originals, out)
    }

    fn unpack(&mut self, first: usize, rows: &[Vec4]) {
        CpuGridEngine::unpack(self, first, rows)
    }
}

/// `gpu-grid` as one process's part of a distributed run. Its contact
/// tables name partners by local original index (the shaders know no
/// other); they are renamed to and from global ids when the engine is
/// built and taken apart, which is when spheres migrate. A partner no
/// longer held here cannot be touching (every sphere within contact reach
/// is own or ghost), so its entry is dropped.
///
/// Under `none` the GPU moves every sphere it holds, ghosts included, and
/// detects in the same submission: a ghost's move under `none` depends on
/// its own row alone, which its owner sent, so the ghost lands where its
/// owner moves it (and is then overwritten with the owner's row).
pub struct GpuLocal {
    engine: GpuGridEngine,
    /// Global id of each original index.
    keys: Vec<u32>,
    owned: usize,
}

/// Whether a table entry names a boundary (ground, wall) or nothing,
/// which keep their names.
fn not_a_sphere(id: u32) -> bool {
    id > MAX_SPHERE_ID
}

/// Renames every partner of `history` by `rename`, dropping those it
/// gives `None` for (the table closes up; it ends at its first `EMPTY`).
fn rename_partners(history: &mut ContactHistory, rename: impl Fn(u32) -> Option<u32>) {
    let k = history.slots;
    if k == 0 {
        return;
    }
    for (ids, hist) in history
        .ids
        .chunks_exact_mut(k)
        .zip(history.hist.chunks_exact_mut(2 * k))
    {
        let mut w = 0;
        for r in 0..k {
            let id = ids[r];
            if id == EMPTY {
                break;
            }
            let Some(new) = (if not_a_sphere(id) {
                Some(id)
            } else {
                rename(id)
            }) else {
                continue;
            };
            ids[w] = new;
            hist.copy_within(2 * r..2 * r + 2, 2 * w);
            w += 1;
        }
        ids[w..].fill(EMPTY);
        hist[2 * w..].fill(Vec4::ZERO);
    }
}

impl GpuLocal {
    fn global(&self, e: Error) -> Error {
        let key = |i: usize| self.keys.get(i).map_or(i, |&k| k as usize);
        match e {
            Error::Diverged {
                step,
                sphere,
                position,
                velocity,
            } => Error::Diverged {
                step,
                sphere: key(sphere),
                position,
                velocity,
            },
            Error::ContactOverflow {
                sphere,
                contacts,
                slots,
            } => Error::ContactOverflow {
                sphere: key(sphere),
                contacts,
                slots,
            },
            other => other,
        }
    }

    /// One step and the ghost rows after it: how many own spheres collide,
    /// whether one moved half the skin.
    fn step(&mut self) -> Result<(u32, bool), Error> {
        let stats = self.engine.run(1).map_err(|e| self.global(e))?;
        self.engine.gather_ghost_rows()?;
        let hits = stats.first().map_or(0, |s| s.colliding);
        Ok((hits, self.engine.moved_far()))
    }
}

impl Local for GpuLocal {
    type Setup = Arc<GpuContext>;
    const NAME: &'static str = "gpu-grid";
    // Its servo pass moves the walls on the GPU from the process's own
    // loads, before the run's sum is known. Its walls' loads leave out
    // the ghosts (`add_load`'s share).
    const SERVOS: bool = false;
    const WALL_LISTS: bool = false;

    fn wall_loads(&self) -> Vec<WallLoad> {
        self.engine.wall_loads()
    }

    fn set_servos(&mut self, _: &Servos) -> Result<(), Error> {
        Err(Error::invalid(
            "gpu-grid does not take servo walls over MPI: give --engine cpu-grid",
        ))
    }

    fn ghosted(
        ctx: &Arc<GpuContext>,
        params: Physics,
        state: ParticleState,
        mut history: ContactHistory,
        ghosted: Ghosted,
        sends: &[Vec<u32>],
        skin: f32,
    ) -> Result<Self, Error> {
        let local: HashMap<u32, u32> = ghosted
            .keys
            .iter()
            .enumerate()
            .map(|(i, &k)| (k, i as u32))
            .collect();
        rename_partners(&mut history, |k| local.get(&k).copied());
        let tables = (history.slots > 0).then_some(&history);
        let mut engine = GpuGridEngine::with_history(ctx.clone(), params, &state, tables)?;
        engine.set_ghosts(ghosted.owned, sends, skin, &state.positions)?;
        Ok(GpuLocal {
            engine,
            keys: ghosted.keys,
            owned: ghosted.owned,
        })
    }

    fn into_owned(mut self) -> Result<(ParticleState, Vec<u32>, ContactHistory), Error> {
        let order: Vec<u32> = (0..self.owned as u32).collect();
        let state = self.engine.read_state()?.gathered(&order);
        let mut history = self.read_history()?;
        let k = history.slots;
        history.ids.truncate(self.owned * k);
        history.hist.truncate(2 * self.owned * k);
        Ok((state, order, history))
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        self.engine.read_state()
    }

    fn view_state(&mut self, f: &mut dyn FnMut(StateView<'_>)) -> Result<(), Error> {
        self.engine.view_state(f)
    }

    fn read_history(&mut self) -> Result<ContactHistory, Error> {
        let mut history = self.engine.read_history()?;
        let keys = &self.keys;
        rename_partners(&mut history, |i| keys.get(i as usize).copied());
        Ok(history)
    }

    fn dem_step(&mut self) -> Result<(u32, bool), Error> {
        self.step()
    }

    fn integrate(&mut self) -> Result<(bool, Option<u32>), Error> {
        // Detection needs no lists here (the grid is binned every step):
        // its count after the move is the step's.
        let (hits, moved) = self.step()?;
        Ok((moved, Some(hits)))
    }

    fn detect(&mut self) -> Result<u32, Error> {
        Err(Error::invalid(
            "gpu-grid detects as it moves: its count comes with the move",
        ))
    }

    fn all_finite(&self) -> bool {
        // The GPU's detection checks every row it reads; `run` reports it.
        true
    }

    fn pack(&self, k: usize, _: &[u32], out: &mut Vec<Vec4>) {
        out.extend_from_slice(self.engine.sent_rows(k));
    }

    fn unpack(&mut self, first: usize, rows: &[Vec4]) {
        self.engine.set_ghost_rows(first, rows);
    }

    fn unpacked(&mut self) -> Result<(), Error> {
        self.engine.write_ghost_rows()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::history::GROUND;

    #[test]
    fn renaming_partners_keeps_boundaries_and_closes_up_over_dropped_ones() {
        let v = |x: f32| Vec4::splat(x);
        let mut h = ContactHistory {
            slots: 4,
            ids: vec![7, GROUND, 9, EMPTY, 9, EMPTY, 7, 7],
            hist: (0..16).map(|i| v(i as f32)).collect(),
        };
        // 7 → 1, 9 is not held here (dropped).
        rename_partners(&mut h, |k| (k == 7).then_some(1));
        assert_eq!(
            h.ids,
            vec![1, GROUND, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY]
        );
        assert_eq!(&h.hist[..4], &[v(0.0), v(1.0), v(2.0), v(3.0)]);
        assert!(h.hist[4..].iter().all(|x| *x == Vec4::ZERO));
    }
}
