//! `jostle verify physics`: the analytic verification suite.

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::engines::EngineKind;
use jostle::experiments::physics::{Runner, physics_csv, physics_markdown, run_all};
use jostle::experiments::{Meta, current_commit};

use super::EngineChoice;
use super::common::choose_engine;

#[derive(Args, Debug)]
pub struct PhysicsArgs {
    /// Folder for physics.csv and physics.md (made if missing).
    #[arg(long, short, default_value = "results/physics")]
    out: PathBuf,

    /// Only the CPU engines (no GPU adapter needed).
    #[arg(long)]
    cpu_only: bool,

    /// Leave out the poured heaps (the bulk checks: the heap, with and
    /// without cohesion, of two sizes; a few minutes).
    #[arg(long)]
    no_heap: bool,
}

pub fn verify_physics(args: &PhysicsArgs) -> Result<(), Error> {
    let gpu = if args.cpu_only {
        None
    } else {
        choose_engine(EngineChoice::All, None)?.gpu
    };
    let engines: Vec<EngineKind> = EngineKind::ALL
        .into_iter()
        .filter(|k| !(args.cpu_only && k.needs_gpu()))
        .collect();
    std::fs::create_dir_all(&args.out).map_err(|source| Error::Io {
        path: args.out.clone(),
        source,
    })?;
    let adapter = gpu
        .as_ref()
        .map(|g| jostle::gpu::describe_adapter(&g.info))
        .unwrap_or_else(|| "none".into());
    println!(
        "jostle verify physics: engines {}",
        names(&engines).join(", ")
    );
    let run = Runner {
        engines: engines.clone(),
        gpu: gpu.as_ref(),
    };
    let (rows, naive) = run_all(&run)?;
    let mut heaps = Vec::new();
    let mut segregation = None;
    if !args.no_heap {
        for full in [true, false] {
            let h = jostle::experiments::heap::pour_heap(
                EngineKind::CpuGrid,
                None,
                full,
                1500,
                2.0,
                2.0,
            )?;
            println!(
                "  heap ({}): {:.1}° (after 2 s more {:.1}°)",
                h.model, h.angle, h.angle_later
            );
            heaps.push(h);
        }
        // Cohesion and mixtures in bulk: their heaps join the table, their
        // states go beside the report for `jostle render`.
        for (h, state) in
            jostle::experiments::bulk::cohesive_heaps(EngineKind::CpuGrid, None, 1500)?
        {
            println!("  heap ({}): {:.1}°", h.model, h.angle);
            let name = if h.model.contains("JKR") {
                "heap-jkr.csv"
            } else {
                "heap-hertz.csv"
            };
            write_state(&args.out.join(name), &state)?;
            heaps.push(h);
        }
        let (h, ratio, state) =
            jostle::experiments::bulk::segregated_heap(EngineKind::CpuGrid, None, 3000)?;
        println!(
            "  heap ({}): {:.1}°, large spheres {ratio:.2}× as far from the axis as small ones",
            h.model, h.angle
        );
        write_state(&args.out.join("heap-two-sizes.csv"), &state)?;
        heaps.push(h);
        segregation = Some(ratio);
    }
    let names = names(&engines);
    let meta = format!(
        "Engines: {}. GPU adapter: {adapter}. CPU: {}. Commit {}, {}.",
        names.join(", "),
        Meta::cpu_model(),
        current_commit(),
        jiff::Timestamp::now(),
    );
    jostle::io::write_atomic(
        &args.out.join("physics.csv"),
        physics_csv(&rows, &names).as_bytes(),
    )?;
    let mut md = physics_markdown(&rows, &naive, &heaps, &names, &meta);
    if let Some(ratio) = segregation {
        md.push_str(&format!(
            "\nSegregation of the two-size heap: the large spheres' mean distance from the \
             heap's axis is **{ratio:.2}×** the small ones' (1 for a mixed heap; above 1, the \
             large spheres gather at the toe; `src/experiments/bulk.rs`).\n\n\
             ![two sizes](heap-two-sizes.png)\n\n![without cohesion](heap-hertz.png) \
             ![with JKR](heap-jkr.png)\n"
        ));
    }
    jostle::io::write_atomic(&args.out.join("physics.md"), md.as_bytes())?;
    jostle::experiments::physics::plot_report(&rows, &naive, &names, &args.out)?;
    jostle::experiments::physics::plot_slide_to_roll(&args.out)?;
    let failed: Vec<_> = rows.iter().filter(|r| !r.passes()).collect();
    for r in &rows {
        let worst = r
            .values
            .iter()
            .map(|(_, v)| r.error(*v))
            .fold(0.0, f64::max);
        println!(
            "  {:4} {:>7.3} %  {} — {}",
            if r.passes() { "ok" } else { "FAIL" },
            100.0 * worst,
            r.test,
            r.quantity
        );
    }
    println!(
        "wrote {}/physics.csv, physics.md and the plots (restitution, oblique-*; PNG and SVG): \
         {} of {} quantities within tolerance",
        args.out.display(),
        rows.len() - failed.len(),
        rows.len()
    );
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::Verification(format!(
            "{} quantities outside their tolerance (see physics.md)",
            failed.len()
        )))
    }
}

/// `state` as a particle CSV (radius and type columns) at `path`.
fn write_state(path: &std::path::Path, state: &jostle::sim::ParticleState) -> Result<(), Error> {
    let mut frame = jostle::io::Frame::from_state(state, None, None);
    let types = state.omegas.iter().map(|w| w.w as i64 + 1).collect();
    frame.set_attribute("type", jostle::io::Values::Int(types));
    let mut bytes = Vec::new();
    jostle::io::csv_frame::write(&frame, &mut bytes)
        .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
    jostle::io::write_atomic(path, &bytes)
}

fn names(engines: &[EngineKind]) -> Vec<String> {
    engines.iter().map(|k| k.name().to_string()).collect()
}
