//! `jostle bench …`: benchmarks that print a table and write a CSV. No
//! benchmark is a test and none asserts a timing. What each one runs, skips
//! and writes is `jostle::experiments`'; here are its arguments, its
//! progress and its table.

mod drum;
mod io;
mod mpi;
mod paper;
mod plot;
mod render;
mod soak;
mod sweeps;

pub use io::IoArgs;
pub use mpi::{MpiArgs, MpiRankArgs};
pub use paper::PaperBenchArgs;
pub use plot::PlotArgs;
pub use render::RenderBenchArgs;
pub use soak::SoakArgs;
pub use sweeps::{ChuteArgs, FallArgs, ScaleArgs};
use sweeps::{chute, fall, scale};
use {io::io, mpi::mpi, mpi::mpi_rank, paper::paper, plot::plot, render::render, soak::soak};

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use jostle::Error;
use jostle::experiments::sweep::Sweep;

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Frame time per render mode: N = 64 … 32768 for every mode, and up
    /// to 1,048,576 for `instanced` and `impostor`; reports the ratio
    /// per-draw / instanced at N = 16384 (the paper: 120 ms vs under 1 ms).
    Render(RenderBenchArgs),
    /// The paper's experiments: detection and sphere–plane times of cpu-seq
    /// and gpu-brute for both start scenes and N = 64 … 16384 (32768 on the
    /// GPU), colliding counts, workgroup shapes, drawing times; writes a
    /// CSV, a JSON, a Markdown report beside the paper's Table 1 and plots
    /// like its Figure 5 (PNG and SVG).
    Paper(PaperBenchArgs),
    /// The standard DEM workload: a jittered lattice of r = 0.1 m, 1/64 kg
    /// spheres falling onto the ground (dt 1e-4 s, k 8000 N/m), N = 16384,
    /// 131072, 1048576; 64 warm-up steps, then 1024 / 512 / 256 timed.
    /// Reports steps/s, particle-steps/s, threads, peak memory, a state check.
    Fall(FallArgs),
    /// A dense flowing bed (LAMMPS bench/in.chute-like: periodic in x and
    /// z, gravity tilted 26°, six contacts per sphere) under the full
    /// model (hooke + history + rolling), per engine; CSV.
    Chute(ChuteArgs),
    /// What walls cost: the chute's dense bed (full model) on cpu-grid in a
    /// periodic box, in a rotating analytic drum and in the same drum as a
    /// mesh of about 100 K triangles, N = 131072 and 1048576; particle-steps/s
    /// and each one's cost over the box's. CSV.
    Drum(drum::DrumArgs),
    /// Particle-steps/s against N (16 K … 1 M, doubling) for every engine on
    /// the fall workload; CSV and a log–log plot (PNG, SVG).
    Scale(ScaleArgs),
    /// A long run that must lose nothing and leak nothing: the chute bed
    /// (full model, 1 M spheres by default) for 10⁵ steps with periodic
    /// checkpoints and trajectory frames; resident memory sampled as it
    /// goes must stay flat (≤ 2 % growth) after the first minute and the
    /// first two checkpoint and frame cycles. Minutes to hours; not run in
    /// CI. CSV of the samples, rewritten as it goes; a soak that stopped
    /// goes on from its checkpoint with `--resume --dir DIR`.
    Soak(SoakArgs),
    /// File I/O: write and read throughput (particles/s, MB/s) of 1 M
    /// particles in every format; the time to open a multi-GB LAMMPS
    /// trajectory and show its first frame, and to index all of it; the
    /// viewer's frame time for 1 M and 10 M impostor spheres.
    Io(IoArgs),
    /// MPI (a build with `--features mpi`, Open MPI's mpirun on PATH):
    /// the chute bed (full model) on P processes of one thread against one
    /// process of P threads; a heap (uneven) with the boxes cut by sphere
    /// counts and by volume, the slowest process against the mean; halo
    /// bytes and messages per step per process; a weak-scaling projection
    /// to 1024 processes for two networks (a model, stated in the report).
    /// Writes CSV, Markdown and a plot (PNG, SVG).
    Mpi(MpiArgs),
    /// Plot a benchmark CSV: a column against another (default
    /// particle-steps/s against N, log–log), one line per series, the
    /// median of repeated runs joined and the fastest and slowest run
    /// drawn beside it; PNG and SVG.
    Plot(PlotArgs),
    /// One measured run of `bench mpi` (started by it: alone, or under
    /// mpirun); prints one JSON line.
    #[command(hide = true)]
    MpiRank(MpiRankArgs),
}

/// The engines and sizes a sweeping benchmark runs (`bench fall`, `bench
/// chute`).
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// A quick run for CI: about 4096 spheres, 8 warm-up and 32 timed
    /// steps.
    #[arg(long)]
    quick: bool,

    /// Engines to time, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "cpu-grid")]
    engines: Vec<jostle::engines::EngineKind>,

    /// Sphere counts, comma-separated (bench fall: powers of two; bench
    /// chute: about, the bed rounds to whole columns). Default: the
    /// workload's standard sizes.
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<u32>>,
}

impl SweepArgs {
    fn sweep(&self) -> Sweep {
        Sweep {
            engines: self.engines.clone(),
            sizes: self.sizes.clone(),
            quick: self.quick,
        }
    }
}

pub fn bench(cmd: &BenchCommand) -> Result<(), Error> {
    match cmd {
        BenchCommand::Render(a) => render(a),
        BenchCommand::Paper(a) => paper(a),
        BenchCommand::Fall(a) => fall(a),
        BenchCommand::Chute(a) => chute(a),
        BenchCommand::Drum(a) => drum::drum(a),
        BenchCommand::Mpi(a) => mpi(a),
        BenchCommand::MpiRank(a) => mpi_rank(a),
        BenchCommand::Scale(a) => scale(a),
        BenchCommand::Io(a) => io(a),
        BenchCommand::Soak(a) => soak(a),
        BenchCommand::Plot(a) => plot(a),
    }
}

/// Writes a benchmark's text output atomically.
fn write_atomic(path: &std::path::Path, text: &str) -> Result<(), Error> {
    jostle::io::write_atomic(path, text.as_bytes())
}

/// A progress bar of `len` steps, `pos/len`, the elapsed time and `msg`.
fn bar(len: usize) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("[{bar:40}] {pos}/{len} {elapsed} {msg}")
            .expect("static")
            .progress_chars("=> "),
    );
    bar
}
