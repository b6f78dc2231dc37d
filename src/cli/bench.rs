//! `jostle bench …`: benchmarks that print a table and write a CSV. No
//! benchmark is a test and none asserts a timing. What each one runs, skips
//! and writes is `jostle::experiments`'; here are its arguments, its
//! progress and its table.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use jostle::Error;
use jostle::experiments::sweep::{
    ChuteBench, ChuteResult, FallBench, ScaleBench, Sweep, chute_csv, fall_csv, gpu_for,
};
use jostle::experiments::{FallRow, Meta, RenderBenchConfig, bench_render, per_draw_ratio};
use jostle::gpu::GpuContext;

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
    /// One measured run of `bench mpi` (started by it: alone, or under
    /// mpirun); prints one JSON line.
    #[command(hide = true)]
    MpiRank(MpiRankArgs),
}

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

#[derive(Args, Debug)]
pub struct IoArgs {
    /// 20 000 particles, a 24 MB trajectory, the viewer at 20 000 (for CI).
    #[arg(long)]
    quick: bool,

    /// Particles per file (default 1000000).
    #[arg(long)]
    particles: Option<usize>,

    /// Size of the trajectory made for the index rows, GB (default 2).
    #[arg(long, value_name = "GB")]
    index_gb: Option<f64>,

    /// Sphere counts for the viewer rows, comma-separated (default
    /// 1000000,10000000).
    #[arg(long, value_delimiter = ',')]
    view_counts: Option<Vec<usize>>,

    /// Skip the viewer rows (no GPU adapter needed).
    #[arg(long)]
    no_view: bool,

    /// Folder for the benchmark's files (removed as it goes). Default:
    /// the system's temporary folder.
    #[arg(long)]
    scratch: Option<PathBuf>,

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-io.csv")]
    out: PathBuf,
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

#[derive(Args, Debug)]
pub struct FallArgs {
    #[command(flatten)]
    sweep: SweepArgs,

    /// The contact model: `current` (what the workload has always timed)
    /// or `full` (hertz + Mindlin history + rolling resistance + rotation).
    #[arg(long, value_enum, default_value_t = jostle::experiments::FallModel::Current)]
    model: jostle::experiments::FallModel,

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

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-chute.csv")]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct SoakArgs {
    /// Engine to run.
    #[arg(long, value_enum, default_value = "cpu-grid")]
    engine: jostle::engines::EngineKind,

    /// About this many spheres (the bed rounds to whole columns).
    #[arg(long, short = 'n', default_value_t = 1 << 20)]
    spheres: u32,

    /// Steps in all, counted from the soak's start (through resumes).
    #[arg(long, short = 's', default_value_t = 100_000)]
    steps: u64,

    /// Steps between checkpoints.
    #[arg(long, default_value_t = 10_000)]
    checkpoint_every: u64,

    /// Steps between trajectory frames.
    #[arg(long, default_value_t = 10_000)]
    save_every: u64,

    /// Stop after this many minutes of wall time even if steps remain.
    #[arg(long)]
    minutes: Option<f64>,

    /// Seconds between memory samples.
    #[arg(long, default_value_t = 5.0)]
    sample_seconds: f64,

    /// Where the checkpoint (`soak.ckpt`) and trajectory (`soak.dump`) go
    /// (default: a temporary folder beside --out, removed at the end).
    #[arg(long)]
    dir: Option<PathBuf>,

    /// Go on from `--dir`'s checkpoint (a soak that was stopped or
    /// killed), bit for bit, up to --steps in all: a new segment in the
    /// CSV, with its own warm-up; --out's samples up to the checkpoint's
    /// step are kept. The checkpoint's spheres are used, not -n.
    #[arg(long, requires = "dir")]
    resume: bool,

    /// Where to write the CSV of memory samples (atomically, after every
    /// sample, so a soak that is killed leaves them).
    #[arg(long, short, default_value = "bench-soak.csv")]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ScaleArgs {
    /// N = 4096 and 8192, 16 timed steps (for CI).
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

#[derive(Args, Debug)]
pub struct PaperBenchArgs {
    /// A reduced grid (N ≤ 2048, 3 timed steps) that runs in under a minute.
    #[arg(long)]
    quick: bool,

    /// Folder for paper.csv, paper.json, report.md and the plots (made if
    /// missing). Rows are also appended to paper.partial.csv as they
    /// finish, so an interrupted run keeps what it measured.
    #[arg(long, default_value = "bench-paper")]
    out_dir: PathBuf,

    /// Start scenes, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    scenes: Option<Vec<jostle::sim::SceneKind>>,

    /// N measured on every engine, comma-separated.
    #[arg(long, value_delimiter = ',')]
    counts: Option<Vec<u32>>,

    /// N measured on gpu-brute only, comma-separated.
    #[arg(long, value_delimiter = ',')]
    gpu_counts: Option<Vec<u32>>,

    /// Workgroup size of the main comparison.
    #[arg(long, short = 'w')]
    workgroup_size: Option<u32>,

    /// Workgroup sizes timed at every N, comma-separated.
    #[arg(long, value_delimiter = ',')]
    shape_sizes: Option<Vec<u32>>,

    /// Steps before timing.
    #[arg(long)]
    warmup: Option<u32>,

    /// Steps timed (median, min, max reported).
    #[arg(long)]
    steps: Option<u32>,

    /// Skip the drawing measurements.
    #[arg(long)]
    no_draw: bool,
}

#[derive(Args, Debug)]
pub struct RenderBenchArgs {
    /// A small grid (N ≤ 4096, 320×240, 2 frames) that runs in seconds.
    #[arg(long)]
    quick: bool,

    /// Timed frames per case (the median is reported).
    #[arg(long)]
    frames: Option<u32>,

    /// Largest N for the fast modes (default 1048576).
    #[arg(long)]
    max_n: Option<u32>,

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-render.csv")]
    out: PathBuf,
}

pub fn bench(cmd: &BenchCommand) -> Result<(), Error> {
    match cmd {
        BenchCommand::Render(a) => render(a),
        BenchCommand::Paper(a) => paper(a),
        BenchCommand::Fall(a) => fall(a),
        BenchCommand::Chute(a) => chute(a),
        BenchCommand::Mpi(a) => mpi(a),
        BenchCommand::MpiRank(a) => mpi_rank(a),
        BenchCommand::Scale(a) => scale(a),
        BenchCommand::Io(a) => io(a),
        BenchCommand::Soak(a) => soak(a),
    }
}

fn write_atomic(path: &std::path::Path, text: &str) -> Result<(), Error> {
    jostle::io::write_atomic(path, text.as_bytes())
}

fn io(args: &IoArgs) -> Result<(), Error> {
    use jostle::experiments::{IoBenchConfig, bench_io, io_csv};
    let mut cfg = if args.quick {
        IoBenchConfig::quick()
    } else {
        IoBenchConfig::standard()
    };
    if let Some(p) = args.particles {
        cfg.particles = p;
    }
    if let Some(gb) = args.index_gb {
        if !(gb.is_finite() && gb >= 0.0) {
            return Err(Error::invalid(format!("--index-gb {gb}: give 0 or more")));
        }
        cfg.index_bytes = (gb * 1e9) as u64;
    }
    if let Some(v) = &args.view_counts {
        cfg.view_counts = v.clone();
    }
    if args.no_view {
        cfg.view_counts.clear();
    }
    drop(jostle::io::temp_beside(&args.out)?);
    let scratch_root = args.scratch.clone().unwrap_or_else(std::env::temp_dir);
    let scratch = tempfile::Builder::new()
        .prefix("jostle-bench-io-")
        .tempdir_in(&scratch_root)
        .map_err(|source| Error::Io {
            path: scratch_root.clone(),
            source,
        })?;
    let gpu = if cfg.view_counts.is_empty() {
        None
    } else {
        Some(GpuContext::new().map_err(|e| {
            Error::NoGpu(format!(
                "the viewer rows need a GPU adapter ({e}); --no-view skips them"
            ))
        })?)
    };
    let meta = Meta::of(gpu.as_ref());
    println!(
        "jostle bench io: {} particles, {:.2} GB trajectory, viewer at {:?}",
        cfg.particles,
        cfg.index_bytes as f64 / 1e9,
        cfg.view_counts
    );
    println!(
        "  CPU: {}   (figures on this machine; page cache warm)",
        meta.cpu
    );
    println!(
        "{:>12} {:>10} {:>10} {:>7} {:>10} {:>10} {:>14} {:>10}  note",
        "what", "format", "particles", "frames", "MB", "seconds", "particles/s", "MB/s"
    );
    let rows = bench_io(&cfg, scratch.path(), gpu.as_ref(), |r| {
        println!(
            "{:>12} {:>10} {:>10} {:>7} {:>10.1} {:>10.4} {:>14.3e} {:>10.1}  {}",
            r.what,
            r.format,
            r.particles,
            r.frames,
            r.bytes as f64 / 1e6,
            r.seconds,
            r.particles_per_s(),
            r.mb_per_s(),
            r.note
        );
    })?;
    write_atomic(&args.out, &io_csv(&rows, &meta))?;
    println!("  wrote {}", args.out.display());
    Ok(())
}

fn soak(args: &SoakArgs) -> Result<(), Error> {
    use jostle::experiments::soak::{SoakConfig, SoakCsv, run_soak};
    use jostle::resources::human_bytes;
    drop(jostle::io::temp_beside(&args.out)?);
    if args.sample_seconds <= 0.0 || !args.sample_seconds.is_finite() {
        return Err(Error::invalid("--sample-seconds must be a positive number"));
    }
    let gpu = gpu_for(&[args.engine])?;
    let meta = Meta::of(gpu.as_deref());
    let scratch;
    let dir = match &args.dir {
        Some(d) => {
            if !args.resume {
                std::fs::create_dir_all(d).map_err(|e| jostle::io::text::io_error(d, e))?;
            }
            d.clone()
        }
        None => {
            scratch = tempfile::Builder::new()
                .prefix(".jostle-soak-")
                .tempdir_in(jostle::io::folder_of(&args.out))
                .map_err(|e| jostle::io::text::io_error(&args.out, e))?;
            scratch.path().to_path_buf()
        }
    };
    let earlier = if args.resume && args.out.exists() {
        SoakCsv::read(&args.out)?
    } else {
        SoakCsv::default()
    };
    let cfg = SoakConfig {
        engine: args.engine,
        spheres: args.spheres,
        steps: args.steps,
        checkpoint_every: args.checkpoint_every,
        save_every: args.save_every,
        max_seconds: args.minutes.map(|m| m * 60.0),
        sample_seconds: args.sample_seconds,
        dir,
        resume: args.resume,
    };
    println!(
        "jostle bench soak on {} ({}), commit {}: {}, {} steps in all, {}",
        meta.cpu,
        meta.adapter,
        meta.commit,
        if args.resume {
            format!("going on from {}", cfg.checkpoint().display())
        } else {
            format!("{} spheres", args.spheres)
        },
        args.steps,
        args.engine.name(),
    );
    let bar = super::common::progress(u32::try_from(args.steps).unwrap_or(u32::MAX), false, "soak");
    let mut write = |r: &jostle::experiments::soak::SoakReport| {
        if bar.position() == 0 {
            // A resume starts where its checkpoint was: the rate from here.
            bar.set_position(r.steps);
            bar.reset_eta();
        }
        bar.set_position(r.steps);
        write_atomic(&args.out, &earlier.with(r, &cfg, &meta))
    };
    let r = run_soak(&cfg, gpu.as_ref(), &mut write);
    bar.finish_and_clear();
    let r = r?;
    let peak = r.samples.iter().map(|s| s.rss).max().unwrap_or(0);
    println!(
        "  ran steps {}–{} in {:.0} s ({:.2e} particle-steps/s), {} checkpoints, {} frames",
        r.first_step,
        r.steps,
        r.seconds,
        r.spheres as f64 * (r.steps - r.first_step) as f64 / r.seconds,
        r.checkpoints,
        r.frames
    );
    println!("  resident memory peak {}", human_bytes(peak));
    println!("  samples      {}", args.out.display());
    match (r.after_warmup(), r.growth_percent()) {
        (Some((at, max)), Some(g)) => {
            println!(
                "  after the first minute and two checkpoint and frame cycles: {} then at \
                 most {} ({g:+.2} %): {}",
                human_bytes(at),
                human_bytes(max),
                if g <= 2.0 { "flat" } else { "GROWS" }
            );
            if g > 2.0 {
                return Err(Error::Verification(format!(
                    "resident memory grew {g:.2} % once warmed up (limit 2 %)"
                )));
            }
        }
        _ => println!(
            "  (ended before a minute and two checkpoint and frame cycles: no growth figure)"
        ),
    }
    if r.steps < args.steps {
        println!(
            "  stopped at step {} of {}: go on with --resume --dir {}",
            r.steps,
            args.steps,
            cfg.dir.display()
        );
    }
    Ok(())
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

fn render(args: &RenderBenchArgs) -> Result<(), Error> {
    let mut cfg = if args.quick {
        RenderBenchConfig::quick()
    } else {
        RenderBenchConfig::standard()
    };
    if let Some(f) = args.frames {
        if f == 0 {
            return Err(Error::invalid("--frames 0: time at least one frame"));
        }
        cfg.frames = f;
    }
    if let Some(max) = args.max_n {
        cfg.counts.retain(|&n| n <= max);
        cfg.large_counts.retain(|&n| n <= max);
        if cfg.counts.is_empty() {
            return Err(Error::invalid(format!(
                "--max-n {max} leaves nothing to measure (the smallest N is 64)"
            )));
        }
    }
    drop(jostle::io::temp_beside(&args.out)?);
    let ctx = GpuContext::new()
        .map_err(|e| Error::NoGpu(format!("bench render needs a GPU adapter: {e}")))?;
    let cpu_figures = ctx.is_software();
    println!(
        "jostle bench render on {}, {}×{}, median of {} frames",
        ctx.describe(),
        cfg.width,
        cfg.height,
        cfg.frames
    );
    if cpu_figures {
        println!("  (a software adapter: these are CPU figures, not GPU ones)");
    }
    let bar = bar(cfg.cases().len());
    let rows = bench_render(&ctx, &cfg, |row| {
        bar.set_message(format!("{} N={}", row.mode.name(), row.count));
        bar.inc(1);
    })?;
    bar.finish_and_clear();

    println!(
        "{:>10} {:>9} {:>12} {:>10} {:>10} {:>8}",
        "mode", "N", "median ms", "min ms", "max ms", "fps"
    );
    for r in &rows {
        println!(
            "{:>10} {:>9} {:>12.3} {:>10.3} {:>10.3} {:>8.1}",
            r.mode.name(),
            r.count,
            r.median.as_secs_f64() * 1e3,
            r.min.as_secs_f64() * 1e3,
            r.max.as_secs_f64() * 1e3,
            r.fps()
        );
    }
    if let Some((n, p, i)) = per_draw_ratio(&rows) {
        println!(
            "per-draw / instanced at N = {n}: {:.1}× ({:.3} ms / {:.3} ms){}",
            p.median.as_secs_f64() / i.median.as_secs_f64(),
            p.median.as_secs_f64() * 1e3,
            i.median.as_secs_f64() * 1e3,
            if cpu_figures { ", CPU figures" } else { "" }
        );
    }
    write_atomic(
        &args.out,
        &jostle::experiments::render_csv(&rows, &cfg, &ctx),
    )?;
    println!("wrote {}", args.out.display());
    Ok(())
}

fn paper(args: &PaperBenchArgs) -> Result<(), Error> {
    use jostle::experiments::{PaperConfig, PartialCsv, prepare_out_dir, run_paper, write_outputs};
    let mut cfg = if args.quick {
        PaperConfig::quick()
    } else {
        PaperConfig::full()
    };
    if let Some(s) = &args.scenes {
        cfg.scenes = s.clone();
    }
    if let Some(c) = &args.counts {
        cfg.counts = c.clone();
        cfg.draw_counts.retain(|n| c.contains(n));
    }
    if let Some(c) = &args.gpu_counts {
        cfg.gpu_only_counts = c.clone();
    }
    if let Some(w) = args.workgroup_size {
        cfg.workgroup_size = w;
    }
    if let Some(s) = &args.shape_sizes {
        cfg.shape_sizes = s.clone();
    }
    if let Some(w) = args.warmup {
        cfg.warmup = w;
    }
    if let Some(s) = args.steps {
        cfg.steps = s;
    }
    if args.no_draw {
        cfg.draw_counts.clear();
    }
    let ctx = std::sync::Arc::new(GpuContext::new().map_err(|e| {
        Error::NoGpu(format!(
            "bench paper compares CPU and GPU and needs a GPU adapter: {e}"
        ))
    })?);
    cfg.validate(&ctx)?;
    prepare_out_dir(&args.out_dir)?;
    let meta = Meta::of(Some(&ctx));
    println!(
        "jostle bench paper on {} ({}), commit {}",
        ctx.describe(),
        meta.cpu,
        meta.commit
    );
    if meta.cpu_figures {
        println!("  (a software adapter: the GPU figures are CPU figures)");
    }
    let mut partial = PartialCsv::create(&args.out_dir)?;
    let jobs = cfg.jobs();
    let bar = bar(jobs.len());
    let rows = run_paper(&ctx, &cfg, &jobs, |row| {
        bar.set_message(format!(
            "{} {} N={} {}",
            row.experiment, row.scene, row.n, row.engine
        ));
        bar.inc(1);
        partial.push(row, &meta)
    })?;
    bar.finish_and_clear();
    let report = write_outputs(&args.out_dir, &cfg, &rows, &meta, partial)?;
    let failed = rows.iter().filter(|r| r.status != "ok").count();
    println!("{report}");
    println!(
        "measured {} configurations ({failed} could not be); wrote {}/{{paper.csv, paper.json, report.md, fig5-detection.png/.svg{}}}",
        rows.len(),
        args.out_dir.display(),
        if cfg.draw_counts.is_empty() {
            ""
        } else {
            ", fig-drawing.png/.svg"
        }
    );
    Ok(())
}

const FALL_HEADER: &str = "    engine        N      lattice  steps    steps/s  particle-st/s threads      peak finite    min y   mean y";

fn print_fall_row(r: &FallRow) {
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
fn print_start(what: &str, meta: &Meta, engines: &[jostle::engines::EngineKind]) {
    println!(
        "jostle bench {what} on {} ({}), commit {}",
        meta.cpu, meta.adapter, meta.commit
    );
    if meta.cpu_figures && engines.iter().any(|e| e.needs_gpu()) {
        println!("  (a software adapter: GPU engine figures are CPU figures)");
    }
}

fn chute(args: &ChuteArgs) -> Result<(), Error> {
    let bench = ChuteBench {
        sweep: args.sweep.sweep(),
        steps: args.steps,
    };
    bench.sizes()?;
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

fn fall(args: &FallArgs) -> Result<(), Error> {
    let bench = FallBench {
        sweep: args.sweep.sweep(),
        model: args.model,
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

fn scale(args: &ScaleArgs) -> Result<(), Error> {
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

/// `bench mpi-rank`: one measured run, alone or as one of mpirun's
/// processes; rank 0 (or the lone process) prints its JSON line.
fn mpi_rank(a: &MpiRankArgs) -> Result<(), Error> {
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
fn mpi(a: &MpiArgs) -> Result<(), Error> {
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
