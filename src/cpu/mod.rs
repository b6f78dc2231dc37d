//! CPU engines. `cpu-seq` is the reference every other engine is checked
//! against: one thread, the paper's plain loops, nothing clever.
//!
//! This module never touches the GPU.

mod seq;

pub use seq::CpuSeqEngine;
