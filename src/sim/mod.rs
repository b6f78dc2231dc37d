//! The simulation core: particle state, parameters, scenes, the per-sphere
//! physics and the [`Engine`] trait.
//!
//! This module never touches the GPU and knows nothing of how spheres are
//! drawn.

mod compare;
mod engine;
mod params;
pub mod physics;
mod scene;
mod state;
mod summary;

pub use compare::{Comparison, Tolerance, compare_states};
pub use engine::{Engine, StepStats, TimerKind};
pub use params::SimParams;
pub use scene::{DEFAULT_VOLUME_FRACTION, SceneKind, SceneSpec};
pub use state::ParticleState;
pub use summary::{RunSummary, Spread};
