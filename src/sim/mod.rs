//! The simulation core: particle state, parameters, scenes, the per-sphere
//! physics and the [`Engine`] trait.
//!
//! This module runs no GPU work and knows nothing of how spheres are drawn;
//! the [`Engine`] trait only lets an engine that keeps its state on the GPU
//! hand out those buffers.

pub mod analytic;
pub mod case;
mod compare;
pub mod contact;
mod engine;
pub mod geometry;
pub mod history;
pub mod integrate;
mod material;
pub mod mixture;
mod model;
mod params;
pub mod physics;
pub mod pour;
mod scene;
pub mod settings;
mod state;
pub mod summary;
pub mod summing;

pub use compare::{Comparison, Tolerance, compare_states};
pub use contact::{
    CohesionModel, ContactModel, DampingForm, DampingMode, NormalModel, PairCoeffs, PairTable,
    TangentialModel,
};
pub use engine::{
    Engine, ListResume, OutletResume, PourResume, Resume, StateView, StepStats, StreamAt, TimerKind,
};
pub use material::{Material, Materials, PairOverride, WALL, WallMaterial};
pub use mixture::{FractionBy, Mixture, RadiusDistribution};
pub use model::Physics;
pub use params::{MAX_CONTACT_SLOTS, PERIODIC_X, PERIODIC_Z, Response, SimParams};
pub use scene::{DEFAULT_VOLUME_FRACTION, SceneBuilder, SceneKind, SceneSpec};
pub use settings::{Axis, Settings};
pub use state::ParticleState;
pub use summary::{RunSummary, Spread};
