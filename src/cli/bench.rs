//! `jostle bench …`: benchmarks that print a table and write a CSV. No
//! benchmark is a test and none asserts a timing.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use jostle::Error;
use jostle::experiments::{RenderBenchConfig, RenderBenchRow, bench_render, current_commit};
use jostle::gpu::GpuContext;
use jostle::render::RenderMode;

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Frame time per render mode: N = 64 … 32768 for every mode, and up
    /// to 1,048,576 for `instanced` and `impostor`; reports the ratio
    /// per-draw / instanced at N = 16384 (the paper: 120 ms vs under 1 ms).
    Render(RenderBenchArgs),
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
    }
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
    let mut temp = jostle::io::temp_beside(&args.out)?;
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
    let cases = cfg.cases();
    let bar = ProgressBar::new(cases.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("[{bar:40}] {pos}/{len} {msg}")
            .expect("static")
            .progress_chars("=> "),
    );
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
    let at = |mode, n| {
        rows.iter()
            .find(|r: &&RenderBenchRow| r.mode == mode && r.count == n)
    };
    let ratio_n = if rows.iter().any(|r| r.count == 16384) {
        16384
    } else {
        rows.iter()
            .map(|r| r.count)
            .filter(|&n| at(RenderMode::PerDraw, n).is_some())
            .max()
            .unwrap_or(0)
    };
    if let (Some(p), Some(i)) = (
        at(RenderMode::PerDraw, ratio_n),
        at(RenderMode::Instanced, ratio_n),
    ) {
        println!(
            "per-draw / instanced at N = {ratio_n}: {:.1}× ({:.3} ms / {:.3} ms){}",
            p.median.as_secs_f64() / i.median.as_secs_f64(),
            p.median.as_secs_f64() * 1e3,
            i.median.as_secs_f64() * 1e3,
            if cpu_figures { ", CPU figures" } else { "" }
        );
    }

    let commit = current_commit();
    let io = |source| Error::Io {
        path: args.out.clone(),
        source,
    };
    {
        let mut w = std::io::BufWriter::new(temp.as_file_mut());
        writeln!(w, "mode,n,width,height,frames,median_ms,min_ms,max_ms,fps,adapter,device_type,cpu_figures,commit").map_err(io)?;
        for r in &rows {
            writeln!(
                w,
                "{},{},{},{},{},{:.4},{:.4},{:.4},{:.2},\"{}\",{:?},{},{}",
                r.mode.name(),
                r.count,
                cfg.width,
                cfg.height,
                cfg.frames,
                r.median.as_secs_f64() * 1e3,
                r.min.as_secs_f64() * 1e3,
                r.max.as_secs_f64() * 1e3,
                r.fps(),
                ctx.info.name.replace('"', "'"),
                ctx.info.device_type,
                cpu_figures,
                commit
            )
            .map_err(io)?;
        }
        w.flush().map_err(io)?;
    }
    jostle::io::persist(temp, &args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}
