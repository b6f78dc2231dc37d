//! `bench mpi` and the hidden `bench mpi-rank` it starts.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::Meta;

use super::write_atomic;

#[derive(Args, Debug)]
pub struct MpiArgs {
    /// Spheres in the chute bed (about; whole columns).
    #[arg(long, default_value_t = 1_048_576)]
    n: u32,
    /// Spheres in the heap.
    #[arg(long, default_value_t = 262_144)]
    heap_n: u32,
    /// Processes (and the single process's threads).
    #[arg(long, default_value_t = 2)]
    processes: usize,
    /// Warm-up and timed steps of every run.
    #[arg(long, default_value_t = 32)]
    warmup: u32,
    #[arg(long, default_value_t = 200)]
    steps: u32,
    /// 20 000 spheres, a few steps (for CI).
    #[arg(long)]
    quick: bool,
    /// Where to write the CSV (atomically); the Markdown and the plot go
    /// beside it (`.md`, `.png`, `.svg`).
    #[arg(long, short, default_value = "bench-mpi.csv")]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct MpiRankArgs {
    #[arg(long, value_enum)]
    workload: jostle::experiments::mpi_bench::MpiWorkload,
    #[arg(long)]
    n: u32,
    #[arg(long)]
    warmup: u32,
    #[arg(long)]
    steps: u32,
    #[arg(long, value_enum)]
    cuts: jostle::distributed::Cuts,
}

/// `bench mpi-rank`: one measured run, alone or as one of mpirun's
/// processes; rank 0 (or the lone process) prints its JSON line.
pub(super) fn mpi_rank(a: &MpiRankArgs) -> Result<(), Error> {
    let run = jostle::experiments::mpi_bench::run_rank(a.workload, a.n, a.warmup, a.steps, a.cuts)?;
    if let Some(run) = run {
        println!(
            "{}",
            serde_json::to_string(&run).map_err(|e| Error::invalid(e.to_string()))?
        );
    }
    Ok(())
}

/// `bench mpi`: the runs (as child processes), the report and the plot.
pub(super) fn mpi(a: &MpiArgs) -> Result<(), Error> {
    use jostle::experiments::mpi_bench::{BenchMpi, MpiRun, bench_mpi, plot_projection};
    if !cfg!(feature = "mpi") {
        return Err(Error::invalid(
            "bench mpi starts runs over MPI: build jostle with --features mpi \
             (scripts/setup.sh --mpi installs Open MPI)",
        ));
    }
    let stem = a.out.with_extension("");
    drop(jostle::io::temp_beside(&a.out)?);
    let exe = std::env::current_exe().map_err(|e| Error::invalid(e.to_string()))?;
    let (n, heap_n, warmup, steps) = if a.quick {
        (20_000, 20_000, 4, 16)
    } else {
        (a.n, a.heap_n, a.warmup, a.steps)
    };
    let meta = Meta::of(None);
    println!(
        "jostle bench mpi on {}, commit {}: {} processes × 1 thread against 1 × {} threads",
        meta.cpu, meta.commit, a.processes, a.processes
    );
    println!(
        "{:<6} {:>8} {:>5} {:>7} {:>6} {:>14} {:>9} {:>9}",
        "scene", "N", "procs", "threads", "cuts", "particle-st/s", "colliding", "imbalance"
    );
    let o = BenchMpi {
        exe: &exe,
        n,
        heap_n,
        warmup,
        steps,
        processes: a.processes,
    };
    let runs = bench_mpi(&o, |r: &MpiRun| {
        let c = r.cells();
        println!(
            "{:<6} {:>8} {:>5} {:>7} {:>6} {:>14} {:>9} {:>9}",
            c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
        );
    })?;
    let png = stem
        .file_name()
        .map_or(String::new(), |f| f.to_string_lossy().into_owned());
    let report = jostle::experiments::mpi_bench::Report::of(&runs, &meta, &png);
    plot_projection(&runs[1], &stem)?;
    let csv = report.csv;
    let md = report.markdown;
    write_atomic(&a.out, &csv)?;
    write_atomic(&stem.with_extension("md"), &md)?;
    println!("{}", report.headline);
    println!(
        "wrote {}, {}.md, {}.png, {}.svg",
        a.out.display(),
        stem.display(),
        stem.display(),
        stem.display()
    );
    Ok(())
}
