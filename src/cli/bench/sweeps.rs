//! The sweeping benchmarks: `bench fall`, `bench chute`, `bench scale`
//! (what each runs is `jostle::experiments::sweep`).

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::sweep::{
    ChuteBench, ChuteResult, FallBench, ScaleBench, chute_csv, fall_csv, gpu_for,
};
use jostle::experiments::{FallRow, Meta};
use jostle::gpu::GpuContext;

use super::{SweepArgs, write_atomic};

#[derive(Args, Debug)]
pub struct FallArgs {
    #[command(flatten)]
    sweep: SweepArgs,

    /// The contact model: `current` (what the workload has always timed)
    /// or `full` (hertz + Mindlin history + rolling resistance + rotation).
    #[arg(long, value_enum, default_value_t = jostle::experiments::FallModel::Current)]
    model: jostle::experiments::FallModel,

    /// Materials the spheres are of, in turn (sphere i of type i mod
    /// TYPES), each with slightly different coefficients, so every contact
    /// looks its pair up in a table of TYPES² pairs: what a mixture costs.
    /// 1 is the workload's own single material.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=30))]
    types: u32,

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-fall.csv")]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ChuteArgs {
    /// Engines and sizes; cpu-seq (O(N²)) only runs up to 8192 spheres,
    /// other rows say it was skipped.
    #[command(flatten)]
    sweep: SweepArgs,

    /// Timed steps per run (after 32 warm-up steps).
    #[arg(long, default_value_t = 256)]
    steps: u32,

    /// Materials the bed's spheres are of, in turn (sphere i of type
    /// i mod TYPES), each with slightly different coefficients, so every
    /// contact looks its pair up in a table of TYPES² pairs: what a
    /// mixture costs. 1 is the chute's own single material.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=30))]
    types: u32,

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-chute.csv")]
    out: PathBuf,

    /// Time nothing: write the chute of the first size as a case file
    /// FILE and its bed beside it (<stem>-bed.csv), so that `jostle run
    /// FILE` runs what the bench times on its first engine (warm-up and
    /// timed steps together), bit for bit.
    #[arg(long, value_name = "FILE")]
    write_case: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ScaleArgs {
    /// N = 1024 and 2048, 16 timed steps (for CI: the O(N²) engines on a
    /// software adapter take minutes at 8192).
    #[arg(long)]
    quick: bool,

    /// Largest N for the O(N²) engines (cpu-seq, gpu-brute): beyond it their
    /// rows say they were skipped.
    #[arg(long, default_value_t = 32768)]
    brute_max_n: u32,

    /// Largest N (default 1048576).
    #[arg(long, default_value_t = 1 << 20)]
    max_n: u32,

    /// Where to write the CSV (atomically); the plot goes beside it as
    /// <stem>.png and <stem>.svg.
    #[arg(long, short, default_value = "bench-scale.csv")]
    out: PathBuf,
}

pub(super) const FALL_HEADER: &str = "    engine        N      lattice  steps    steps/s  particle-st/s threads      peak finite    min y   mean y";

pub(super) fn print_fall_row(r: &FallRow) {
    println!(
        "{:>10} {:>8} {:>12} {:>6} {:>10.1} {:>12.3e} {:>7} {:>9} {:>6} {:>8.4} {:>8.4}  {}",
        r.engine,
        r.n,
        format!("{}x{}x{}", r.lattice[0], r.lattice[1], r.lattice[2]),
        r.steps,
        r.steps_per_s,
        r.particle_steps_per_s,
        r.threads,
        r.peak_mb
            .map(|m| format!("{m:.0} MB"))
            .unwrap_or("?".into()),
        r.finite,
        r.min_y,
        r.mean_y,
        r.status
    );
}

/// The first lines of a sweep: the machine, the commit, and whether GPU
/// figures are CPU figures.
pub(super) fn print_start(what: &str, meta: &Meta, engines: &[jostle::engines::EngineKind]) {
    println!(
        "jostle bench {what} on {} ({}), commit {}",
        meta.cpu, meta.adapter, meta.commit
    );
    if meta.cpu_figures && engines.iter().any(|e| e.needs_gpu()) {
        println!("  (a software adapter: GPU engine figures are CPU figures)");
    }
}

pub(super) fn chute(args: &ChuteArgs) -> Result<(), Error> {
    let bench = ChuteBench {
        sweep: args.sweep.sweep(),
        steps: args.steps,
        types: args.types,
    };
    bench.sizes()?;
    if let Some(path) = &args.write_case {
        let bed = bench.write_case(path)?;
        println!(
            "wrote {} and {}: jostle run {} runs the chute",
            path.display(),
            bed.display(),
            path.display()
        );
        return Ok(());
    }
    drop(jostle::io::temp_beside(&args.out)?);
    let gpu = gpu_for(&bench.sweep.engines)?;
    let meta = Meta::of(gpu.as_deref());
    print_start("chute", &meta, &bench.sweep.engines);
    println!(
        "{:>10} {:>9} {:>7} {:>14} {:>9} {:>9} {:>8}  status",
        "engine", "N", "steps", "particle-st/s", "touching", "contacts", "mean vx"
    );
    let results = bench.run(gpu.as_ref(), |(engine, n, r): &ChuteResult| match r {
        Ok(r) => println!(
            "{:>10} {:>9} {:>7} {:>14.4e} {:>9.3} {:>9.2} {:>8.4}  {}",
            r.engine,
            r.n,
            r.steps,
            r.particle_steps_per_s,
            r.colliding_fraction,
            r.contacts_per_sphere,
            r.mean_vx,
            r.status
        ),
        Err(why) => println!("{:>10} {:>9}  could not run: {why}", engine.name(), n),
    })?;
    write_atomic(&args.out, &chute_csv(&results, &meta))?;
    println!("wrote {}", args.out.display());
    Ok(())
}

pub(super) fn fall(args: &FallArgs) -> Result<(), Error> {
    let bench = FallBench {
        sweep: args.sweep.sweep(),
        model: args.model,
        types: args.types,
    };
    bench.sizes()?;
    drop(jostle::io::temp_beside(&args.out)?);
    let gpu = gpu_for(&bench.sweep.engines)?;
    let meta = Meta::of(gpu.as_deref());
    print_start("fall", &meta, &bench.sweep.engines);
    println!("{FALL_HEADER}");
    let rows = bench.run(gpu.as_ref(), print_fall_row)?;
    write_atomic(&args.out, &fall_csv(&rows, &meta))?;
    println!("wrote {}", args.out.display());
    Ok(())
}

pub(super) fn scale(args: &ScaleArgs) -> Result<(), Error> {
    let bench = ScaleBench {
        quick: args.quick,
        brute_max_n: args.brute_max_n,
        max_n: args.max_n,
    };
    bench.sizes()?;
    let stem = args.out.with_extension("");
    drop(jostle::io::temp_beside(&args.out)?);
    let gpu = GpuContext::new().ok().map(std::sync::Arc::new);
    let meta = Meta::of(gpu.as_deref());
    println!(
        "jostle bench scale on {} ({}), commit {}",
        meta.cpu, meta.adapter, meta.commit
    );
    if meta.cpu_figures {
        println!("  (no hardware GPU: gpu-brute figures, if any, are CPU figures)");
    }
    println!("{FALL_HEADER}");
    let rows = bench.run(gpu.as_ref(), print_fall_row)?;
    write_atomic(&args.out, &fall_csv(&rows, &meta))?;
    let suffix = format!(
        " — {}{}",
        meta.cpu,
        if meta.cpu_figures {
            " (CPU figures)"
        } else {
            ""
        }
    );
    jostle::experiments::plot_scale(&rows, &suffix, &stem)?;
    println!(
        "wrote {}, {}.png, {}.svg",
        args.out.display(),
        stem.display(),
        stem.display()
    );
    Ok(())
}
