//! `jostle run` and `jostle verify`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use jostle::Error;
use jostle::engines::EngineKind;
use jostle::gpu::GpuContext;
use jostle::io::StateCsvWriter;
use jostle::sim::{
    Engine, ParticleState, RunSummary, SceneKind, SceneSpec, SimParams, StepStats, Tolerance,
    compare_states,
};

use super::{EngineChoice, SimArgs};

/// The engine `run` settled on.
struct Choice {
    kind: EngineKind,
    gpu: Option<Arc<GpuContext>>,
    /// Why `auto` chose what it chose, when that needs saying.
    note: Option<String>,
}

/// Picks the engine for `choice`, opening a GPU context when one is needed
/// or worth trying.
fn choose_engine(choice: EngineChoice) -> Result<Choice, Error> {
    let cpu = |note| Choice {
        kind: EngineKind::CpuSeq,
        gpu: None,
        note,
    };
    let gpu = |ctx| Choice {
        kind: EngineKind::GpuBrute,
        gpu: Some(Arc::new(ctx)),
        note: None,
    };
    match choice {
        EngineChoice::CpuSeq => Ok(cpu(None)),
        EngineChoice::GpuBrute | EngineChoice::All => GpuContext::new()
            .map(gpu)
            .map_err(|e| Error::NoGpu(format!("engine gpu-brute needs a GPU adapter: {e}"))),
        EngineChoice::Auto => Ok(match GpuContext::new() {
            Ok(ctx) if !ctx.is_software() => gpu(ctx),
            Ok(ctx) => cpu(Some(format!(
                "the only adapter, {}, is a software rasterizer: compute shaders run on the \
                 CPU there, slower than cpu-seq, so auto chose cpu-seq (--engine gpu-brute \
                 runs it anyway)",
                ctx.info.name
            ))),
            Err(e) => cpu(Some(format!("{e}; falling back to cpu-seq"))),
        }),
    }
}

fn check_steps(steps: u32) -> Result<(), Error> {
    if steps == 0 {
        return Err(Error::invalid(
            "steps = 0: give at least one step (--steps 1 or more)",
        ));
    }
    Ok(())
}

/// Runs `steps` steps in chunks, with a progress bar on a terminal.
fn drive(engine: &mut dyn Engine, steps: u32, quiet: bool) -> Result<Vec<StepStats>, Error> {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let bar =
            ProgressBar::with_draw_target(Some(u64::from(steps)), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>10} [{bar:40}] {pos}/{len} steps, {elapsed} elapsed, ~{eta} left",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        bar.set_prefix(engine.name());
        bar
    };
    // About a hundred progress updates, at most 64 steps per call.
    let chunk = steps.div_ceil(100).clamp(1, 64);
    let mut stats = Vec::with_capacity(steps as usize);
    let mut done = 0;
    while done < steps {
        let k = chunk.min(steps - done);
        stats.extend(engine.run(k)?);
        done += k;
        bar.set_position(u64::from(done));
    }
    bar.finish_and_clear();
    Ok(stats)
}

/// Reads the final state back and stops with the first non-finite sphere.
fn final_state(engine: &mut dyn Engine, steps: u32) -> Result<ParticleState, Error> {
    let state = engine.read_state()?;
    if let Some(i) = state.first_non_finite() {
        return Err(Error::NonFinite(format!(
            "{}: sphere {i} is not finite after {steps} steps (position {}, velocity {}): \
             try a smaller --dt",
            engine.name(),
            state.positions[i],
            state.velocities[i]
        )));
    }
    Ok(state)
}

fn ms(d: Duration) -> String {
    let ms = d.as_secs_f64() * 1e3;
    if ms >= 100.0 {
        format!("{ms:.0} ms")
    } else if ms >= 1.0 {
        format!("{ms:.2} ms")
    } else {
        format!("{ms:.4} ms")
    }
}

fn scene_line(spec: &SceneSpec, params: &SimParams) -> String {
    let mut line = format!(
        "{}, N = {}, seed {}, radius {} m",
        spec.kind.name(),
        spec.count,
        params.seed,
        params.radius
    );
    if spec.kind == SceneKind::Random {
        line += &format!(", box {:.3} m", spec.random_box_side(params));
    }
    line
}

fn device_line(engine: &dyn Engine, gpu: Option<&GpuContext>) -> String {
    let mut line = format!("{} on {}", engine.name(), engine.device());
    if gpu.is_some_and(GpuContext::is_software) && engine.name().starts_with("gpu") {
        line += " [software adapter: its timings are CPU figures, not GPU ones]";
    }
    line
}

pub fn run(sim: &SimArgs, count: u32, steps: u32, choice: EngineChoice) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    let out = StateCsvWriter::create(&sim.out)?;
    let Choice { kind, gpu, note } = choose_engine(choice)?;
    if let Some(note) = &note {
        eprintln!("jostle: note: {note}");
    }
    kind.check(gpu.as_deref(), &params, count)?;
    let state = spec.build(&params)?;
    let mut engine = kind.build(gpu.as_ref(), params, &state)?;

    let t0 = Instant::now();
    let stats = drive(engine.as_mut(), steps, sim.quiet)?;
    let wall = t0.elapsed();
    let state = final_state(engine.as_mut(), steps)?;
    let path = out.write(&state)?;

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

pub fn verify(sim: &SimArgs, count: u32, steps: u32) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    let out = StateCsvWriter::create(&sim.out)?;
    let gpu = choose_engine(EngineChoice::All)?.gpu;
    for kind in EngineKind::ALL {
        kind.check(gpu.as_deref(), &params, count)?;
    }
    let start = spec.build(&params)?;

    println!("jostle verify");
    println!("  scene        {}", scene_line(&spec, &params));
    println!(
        "  steps        {steps}, workgroup size {}",
        params.workgroup_size
    );
    let tol = Tolerance::after_steps(steps);
    println!(
        "  tolerance    |Δ| ≤ {:.1e} + {:.1e}·|x| per component; contacts within {:.1e} of touching are ambiguous",
        tol.abs, tol.rel, tol.contact_epsilon
    );
    let mut reference: Option<(ParticleState, Vec<StepStats>)> = None;
    let mut all_agree = true;
    for kind in EngineKind::ALL {
        let mut engine = kind.build(gpu.as_ref(), params, &start)?;
        let stats = drive(engine.as_mut(), steps, sim.quiet)?;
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
    let path = out.write(&ref_state)?;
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
