//! CPU engines. `cpu-seq` is the reference every other engine is checked
//! against: one thread, the paper's plain loops, nothing clever. `cpu-grid`
//! is the fast one: a uniform grid on every core.
//!
//! This module never touches the GPU.

mod grid;
mod seq;

pub use grid::{CellGrid, CpuGridEngine, Ghosted};
pub use seq::CpuSeqEngine;
