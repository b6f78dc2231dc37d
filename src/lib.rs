//! jostle: a GPU particle simulator.
//!
//! Spheres move under gravity, bounce on a ground plane and are tested for
//! sphere–sphere overlap every step, on the CPU (the sequential reference)
//! or in wgpu compute shaders. The crate is laid out by pipeline stage; see
//! `ARCHITECTURE.md` for the code map.
//!
//! - [`sim`]: state, parameters, scenes, the per-sphere physics and the
//!   [`Engine`](sim::Engine) trait every engine implements. Never touches
//!   the GPU.
//! - [`cpu`]: CPU engines (`cpu-seq`, the reference).
//! - [`gpu`]: adapter/device set-up and the GPU engines (`gpu-brute`).
//! - [`engines`]: every engine by name, and how to build one.
//! - [`colour`]: sRGB transfer functions, below both `io` and `render`.
//! - [`io`]: particle files (LAMMPS, XYZ, PLY, VTK, CSV) in and out,
//!   trajectories indexed and read frame by frame; checkpoints; atomic
//!   writes.
//! - [`resources`]: the memory this machine can give a run.

pub mod colour;
pub mod cpu;
pub mod distributed;
pub mod engines;
pub mod error;
/// Benchmarks and reports: native only (plotters' fonts, threads, clocks).
#[cfg(not(target_arch = "wasm32"))]
pub mod experiments;
pub mod gpu;
pub mod io;
pub mod render;
pub mod resources;
pub mod sim;
/// The desktop window (winit); the browser has its own shell, `web/`.
#[cfg(not(target_arch = "wasm32"))]
pub mod viewer;

pub use error::Error;
