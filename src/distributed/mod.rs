//! One run over many processes: spatial domain decomposition
//! (`engine.rs`) of `cpu-grid` or `gpu-grid`, one per process
//! (`local.rs`), the boxes and how they are cut
//! (`decomp.rs`), a pour's insertions around it (`pour.rs`), and the
//! transport it needs (`comm.rs`; MPI in `mpi.rs`, behind the `mpi` cargo
//! feature). Without the feature, [`Solo`] runs the
//! same code as one process, which the tests use.

pub mod comm;
pub mod decomp;
pub mod engine;
pub mod local;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod part;
pub mod pour;
pub mod traffic;

pub use comm::{Comm, Solo, broadcast};
pub use decomp::{Aabb, Cuts, Decomposition};
pub use engine::Distributed;
pub use local::{GpuLocal, Local};
pub use part::{Part, RangeReader};
pub use pour::Pour;
pub use traffic::Traffic;

/// Whether an MPI launcher (`mpirun`, `mpiexec`, `srun` with PMI/PMIx)
/// started this process: the variables Open MPI, MPICH and Slurm set for
/// every rank. Checked in builds without MPI too, to refuse such a start.
pub fn launched_by_mpi() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// This process's index among those of the run on its node (its local
/// rank), from what Open MPI, MPICH and Slurm set; 0 when none is set.
/// Picks the GPU of a distributed `gpu-grid` run.
pub fn local_rank() -> usize {
    [
        "OMPI_COMM_WORLD_LOCAL_RANK",
        "MPI_LOCALRANKID",
        "PMI_LOCAL_RANK",
        "SLURM_LOCALID",
    ]
    .iter()
    .find_map(|v| std::env::var(v).ok()?.parse().ok())
    .unwrap_or(0)
}
