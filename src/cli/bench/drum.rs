//! `jostle bench drum`: what walls cost (`jostle::experiments::drum`).

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::engines::EngineKind;
use jostle::experiments::Meta;
use jostle::experiments::drum::{Holder, drum_csv, relative_costs, run_drum};

use super::write_atomic;

#[derive(Args, Debug)]
pub struct DrumArgs {
    /// A quick run for CI: about 4096 spheres, 8 warm-up and 16 timed
    /// steps.
    #[arg(long)]
    quick: bool,

    /// Sphere counts, comma-separated (about: the beds round to whole
    /// layers). Default 131072,1048576.
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<u32>>,

    /// Timed steps per run (after --warmup steps).
    #[arg(long, default_value_t = 128)]
    steps: u32,

    /// Steps run before timing: the bed starts pressed into its
    /// neighbours, the drum starts turning.
    #[arg(long, default_value_t = 32)]
    warmup: u32,

    /// The engine: cpu-grid or gpu-grid.
    #[arg(long, short, default_value = "cpu-grid")]
    engine: EngineKind,

    /// Where to write the CSV (atomically).
    #[arg(long, short, default_value = "bench-drum.csv")]
    out: PathBuf,
}

pub(super) fn drum(args: &DrumArgs) -> Result<(), Error> {
    let (sizes, warmup, steps) = match (args.quick, &args.sizes) {
        (true, _) => (vec![4096], 8, 16),
        (false, Some(s)) => (s.clone(), args.warmup, args.steps),
        (false, None) => (vec![131_072, 1_048_576], args.warmup, args.steps),
    };
    if let Some(&n) = sizes.iter().find(|&&n| n < 64) {
        return Err(Error::invalid(format!(
            "--sizes {n}: a drum's bed needs at least 64 spheres"
        )));
    }
    if steps == 0 {
        return Err(Error::invalid("--steps 0: time at least one step"));
    }
    let engine = args.engine;
    if !matches!(engine, EngineKind::CpuGrid | EngineKind::GpuGrid) {
        return Err(Error::invalid(format!(
            "--engine {}: bench drum times cpu-grid or gpu-grid",
            engine.name()
        )));
    }
    drop(jostle::io::temp_beside(&args.out)?);
    let gpu = jostle::experiments::sweep::gpu_for(&[engine])?;
    let meta = Meta::of(gpu.as_deref());
    println!(
        "jostle bench drum on {}, {}, {}, commit {}",
        meta.cpu,
        meta.adapter,
        engine.name(),
        meta.commit
    );
    println!(
        "{:>14} {:>9} {:>10} {:>14} {:>9} {:>8}  status",
        "holder", "N", "triangles", "particle-st/s", "contacts", "vs box"
    );
    let mut rows = Vec::new();
    for &n in &sizes {
        for holder in Holder::ALL {
            let row = run_drum(engine, gpu.as_ref(), holder, n, warmup, steps)?;
            rows.push(row);
            relative_costs(&mut rows);
            let r = rows.last().expect("just pushed");
            println!(
                "{:>14} {:>9} {:>10} {:>14.4e} {:>9.2} {:>7.2}×  {}",
                r.holder,
                r.n,
                r.triangles,
                r.particle_steps_per_s,
                r.contacts_per_sphere,
                r.cost_vs_box,
                r.status
            );
        }
    }
    write_atomic(&args.out, &drum_csv(&rows, &meta))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
