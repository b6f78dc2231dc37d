//! `bench soak`: a long run whose resident memory must stay flat.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::Meta;
use jostle::experiments::sweep::gpu_for;

use super::write_atomic;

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

pub(super) fn soak(args: &SoakArgs) -> Result<(), Error> {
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
    let bar =
        crate::cli::common::progress(u32::try_from(args.steps).unwrap_or(u32::MAX), false, "soak");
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
