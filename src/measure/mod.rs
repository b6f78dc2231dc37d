//! What a run measures beyond its state: the time series of energies,
//! energy books and contacts (`thermo.rs`), from the census of a state's
//! contacts (`census.rs`, which also walks them one by one), and the
//! contacts themselves with their forces (`contacts.rs`). Works from what any engine reads back (state,
//! history, energy books, wall loads), so every engine gives the same
//! columns.

pub mod census;
pub mod contacts;
pub mod spheres;
pub mod thermo;

pub use census::{Census, census};

use crate::Error;
use crate::sim::geometry::Placed;
use crate::sim::history::ContactHistory;
use crate::sim::{Engine, ParticleState, Physics};

/// What a measurement reads from `engine` after step `step` of the run:
/// its state and contact history (copied back) and the walls of `physics`
/// placed where they stand then (the servos where the engine has them).
pub fn read_back<'p>(
    engine: &mut dyn Engine,
    physics: &'p Physics,
    step: u64,
) -> Result<(ParticleState, ContactHistory, Vec<Placed<'p>>), Error> {
    let state = engine.read_state()?;
    let history = engine.read_history()?;
    Ok((state, history, walls_at(engine, physics, step)))
}

/// The walls of `physics` after step `step` of the run, where `engine`'s
/// servos put them.
pub fn walls_at<'p>(engine: &dyn Engine, physics: &'p Physics, step: u64) -> Vec<Placed<'p>> {
    let mut walls = physics.walls.at(physics.time_of_run_step(step));
    if let Some(s) = engine.servos() {
        s.apply(&mut walls);
    }
    walls
}
pub use contacts::{ContactRecord, contact_list};
pub use thermo::{Thermo, ThermoRow};
