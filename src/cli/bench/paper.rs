//! `bench paper`: the paper's experiments, their report and plots.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::Meta;
use jostle::gpu::GpuContext;

use super::bar;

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

pub(super) fn paper(args: &PaperBenchArgs) -> Result<(), Error> {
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
