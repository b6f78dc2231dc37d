//! `bench render`: frame time per render mode and N.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::{RenderBenchConfig, bench_render, per_draw_ratio};
use jostle::gpu::GpuContext;

use super::{bar, write_atomic};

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

pub(super) fn render(args: &RenderBenchArgs) -> Result<(), Error> {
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
