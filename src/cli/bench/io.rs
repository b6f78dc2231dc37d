//! `bench io`: file read and write throughput, the index, the viewer.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::Meta;
use jostle::gpu::GpuContext;

use super::write_atomic;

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

pub(super) fn io(args: &IoArgs) -> Result<(), Error> {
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
