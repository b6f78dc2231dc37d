//! `jostle run` and `jostle verify`.

use std::time::Instant;

use jostle::Error;
use jostle::engines::EngineKind;
use jostle::io::StateCsvWriter;
use jostle::sim::{ParticleState, RunSummary, StepStats, Tolerance, compare_states};

use super::common::{
    Choice, check_steps, choose_engine, device_line, drive, final_state, ms, scene_line,
};
use super::{EngineChoice, OutArgs, SimArgs};

pub fn run(
    sim: &SimArgs,
    out: &OutArgs,
    count: u32,
    steps: u32,
    choice: EngineChoice,
) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    let writer = StateCsvWriter::create(&out.out)?;
    let Choice { kind, gpu, note } = choose_engine(choice, None)?;
    if let Some(note) = &note {
        eprintln!("jostle: note: {note}");
    }
    kind.check(gpu.as_deref(), &params, count)?;
    let state = spec.build(&params)?;
    sim.check_dt(&params, &state)?;
    let mut engine = kind.build(gpu.as_ref(), params, &state)?;

    engine.keep_last_good(true);
    let t0 = Instant::now();
    let stats = match drive(engine.as_mut(), steps, out.quiet) {
        Err(Error::Diverged {
            step,
            sphere,
            position,
            velocity,
            last_good,
        }) => {
            // Stop at that step, keeping the last good state on disk.
            let kept = match last_good {
                Some(b) => {
                    let (good_step, state) = *b;
                    let path = writer.write(&state)?;
                    format!(
                        "; the last good state (after step {good_step}) is in {}",
                        path.display()
                    )
                }
                None => String::new(),
            };
            return Err(Error::NonFinite(format!(
                "sphere {sphere} became non-finite at step {step} (position {position}, velocity \
                 {velocity}): try a smaller --dt{kept}"
            )));
        }
        other => other?,
    };
    let wall = t0.elapsed();
    let state = final_state(engine.as_mut(), steps)?;
    let path = writer.write(&state)?;

    let summary = RunSummary::of(&stats).expect("at least one step");
    println!("jostle run");
    println!("  scene        {}", scene_line(&spec, &params));
    println!(
        "  engine       {}",
        device_line(engine.as_ref(), gpu.as_deref())
    );
    if kind.needs_gpu() {
        println!(
            "  workgroups   {} of {} invocations",
            count.div_ceil(params.workgroup_size),
            params.workgroup_size
        );
    }
    println!("  response     {}", params.response().name());
    println!(
        "  steps        {steps} × dt {} s = {:.3} s simulated",
        params.dt,
        f64::from(steps) * f64::from(params.dt)
    );
    println!(
        "  colliding    min {:.0} / mean {:.1} / max {:.0} spheres per step",
        summary.colliding.min, summary.colliding.mean, summary.colliding.max
    );
    println!(
        "  stage times  median per step, by {}",
        engine.timer().describe()
    );
    println!(
        "    integration + ground plane  {}",
        ms(summary.median_integrate)
    );
    println!(
        "    sphere–sphere detection     {}",
        ms(summary.median_detect)
    );
    println!("  wall time    {:.2} s", wall.as_secs_f64());
    println!("  final state  {}", path.display());
    Ok(())
}

pub fn verify(sim: &SimArgs, out: &OutArgs, count: u32, steps: u32) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    let writer = StateCsvWriter::create(&out.out)?;
    let gpu = choose_engine(EngineChoice::All, None)?.gpu;
    for kind in EngineKind::ALL {
        kind.check(gpu.as_deref(), &params, count)?;
    }
    let start = spec.build(&params)?;
    sim.check_dt(&params, &start)?;

    println!("jostle verify");
    println!("  scene        {}", scene_line(&spec, &params));
    println!(
        "  steps        {steps}, workgroup size {}",
        params.workgroup_size
    );
    let tol = Tolerance::for_response(steps, params.response());
    println!(
        "  tolerance    |Δ| ≤ {:.1e} + {:.1e}·|x| per component; contacts within {:.1e} of touching are ambiguous",
        tol.abs, tol.rel, tol.contact_epsilon
    );
    let mut reference: Option<(ParticleState, Vec<StepStats>)> = None;
    let mut all_agree = true;
    for kind in EngineKind::ALL {
        let mut engine = kind.build(gpu.as_ref(), params, &start)?;
        let stats = drive(engine.as_mut(), steps, out.quiet)?;
        let state = final_state(engine.as_mut(), steps)?;
        let s = RunSummary::of(&stats).expect("at least one step");
        println!(
            "  {:<10}  colliding {:.0} / {:.1} / {:.0} (min / mean / max), detection median {}, on {}",
            kind.name(),
            s.colliding.min,
            s.colliding.mean,
            s.colliding.max,
            ms(s.median_detect),
            device_line(engine.as_ref(), gpu.as_deref())
        );
        match &reference {
            None => reference = Some((state, stats)),
            Some((ref_state, ref_stats)) => {
                let c = compare_states(ref_state, &state, tol);
                let equal_steps = ref_stats
                    .iter()
                    .zip(&stats)
                    .filter(|(a, b)| a.colliding == b.colliding)
                    .count();
                let worst = ref_stats
                    .iter()
                    .zip(&stats)
                    .map(|(a, b)| a.colliding.abs_diff(b.colliding))
                    .max()
                    .unwrap_or(0);
                println!(
                    "  {:<10}  vs {}: {} — max |Δposition| {:.2e} m, max |Δvelocity| {:.2e} m/s, {} out of tolerance; \
                     final flags: {} mismatched, {} ambiguous; colliding count equal in {equal_steps}/{steps} steps (largest difference {worst})",
                    "",
                    EngineKind::ALL[0].name(),
                    if c.agrees() { "AGREES" } else { "DISAGREES" },
                    c.max_position_diff,
                    c.max_velocity_diff,
                    c.out_of_tolerance.len(),
                    c.flag_mismatches.len(),
                    c.ambiguous,
                );
                all_agree &= c.agrees();
            }
        }
    }
    let (ref_state, _) = reference.expect("at least one engine");
    let path = writer.write(&ref_state)?;
    println!(
        "  final state  {} (from {})",
        path.display(),
        EngineKind::ALL[0].name()
    );
    if all_agree {
        println!("verdict: all engines agree");
        Ok(())
    } else {
        Err(Error::Gpu(
            "engines disagree (see above); please report this with the command line you used"
                .into(),
        ))
    }
}
