//! jostle: a GPU particle simulator.
//!
//! Spheres move under gravity, collide and are drawn, on the CPU or in
//! wgpu compute shaders: the paper's detection-only step, or DEM contacts
//! (Hooke or Hertz, history friction, rolling and twisting resistance).
//! One module a stage or layer; see `ARCHITECTURE.md` for the code map and
//! its invariants, and the user guide (`docs/`) for what the binary does.
//!
//! - [`error`]: the library's error type (a leaf: it names no other module).
//! - [`sim`]: state, parameters, scenes, the contact law, history
//!   storage, integration and the [`Engine`](sim::Engine) trait every
//!   engine implements. Never touches the GPU.
//! - [`cpu`]: the CPU engines, `cpu-seq` (the O(N²) reference) and
//!   `cpu-grid` (cells and Verlet lists on every core).
//! - [`gpu`]: adapter/device set-up and the GPU engines, `gpu-brute` and
//!   `gpu-grid`.
//! - [`engines`]: every engine by name, and how to build one.
//! - [`distributed`]: one run over many processes (domain decomposition,
//!   MPI behind the `mpi` feature).
//! - [`colour`]: sRGB transfer functions, below both `io` and `render`.
//! - [`io`]: particle files (LAMMPS, XYZ, PLY, VTK, CSV) in and out,
//!   trajectories indexed and read frame by frame; checkpoints; atomic
//!   writes.
//! - [`render`]: drawing offscreen and into a window's surface;
//!   [`viewer`]: the desktop window.
//! - [`experiments`]: the benchmarks and the physics verification.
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
pub mod measure;
pub mod render;
pub mod resources;
pub mod sim;
/// The desktop window (winit); the browser has its own shell, `web/`.
#[cfg(not(target_arch = "wasm32"))]
pub mod viewer;

pub use error::Error;
