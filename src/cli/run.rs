//! `jostle run` and `jostle verify`.

use std::time::Instant;

use jostle::Error;
use jostle::engines::EngineKind;
use std::path::PathBuf;

use jostle::io::{
    Commit, Format, Frame, StateCsvWriter, TrajectoryWriter, WriteOptions, read_frame,
};
use jostle::sim::SimParams;
use jostle::sim::{ParticleState, RunSummary, StepStats, Tolerance, compare_states};

use super::common::{
    Choice, check_steps, choose_engine, device_line, drive, final_state, ms, progress, scene_line,
};
use super::{EngineChoice, InitArgs, OutArgs, SimArgs};

/// Where `run` writes: the final state as CSV (`.csv`), or frames in any
/// other format (the final one, or every `--save-every` steps).
enum Output {
    Csv(StateCsvWriter),
    Frames {
        writer: TrajectoryWriter,
        every: Option<u32>,
        /// The step of the last frame written.
        last: Option<u64>,
    },
}

impl Output {
    fn create(out: &OutArgs) -> Result<Self, Error> {
        // The folder first: its error says more than the format's.
        drop(jostle::io::temp_beside(&out.out)?);
        let format = Format::for_output(&out.out, out.format)?;
        if let Some(0) = out.save_every {
            return Err(Error::invalid(
                "--save-every 0: give a number of steps, 1 or more",
            ));
        }
        if out.save_every.is_some() && !format.is_trajectory() {
            return Err(Error::invalid(format!(
                "--save-every writes a trajectory, but {} is a {} file, which holds one frame: \
                 name it .dump, .xyz or .pvd",
                out.out.display(),
                format.name()
            )));
        }
        if format == Format::Csv && out.format.is_none() {
            return Ok(Output::Csv(StateCsvWriter::create(&out.out)?));
        }
        let writer = TrajectoryWriter::create(
            &out.out,
            Some(format),
            Commit::PerFrame,
            WriteOptions {
                dump_time: out.dump_time,
                ..WriteOptions::default()
            },
        )?;
        Ok(Output::Frames {
            writer,
            every: out.save_every,
            last: None,
        })
    }

    /// The steps between saved frames, if frames are saved as the run goes.
    fn every(&self) -> Option<u32> {
        match self {
            Output::Frames { every, .. } => *every,
            Output::Csv(_) => None,
        }
    }

    /// Writes `state` after `step` steps as a trajectory frame.
    fn frame(&mut self, state: &ParticleState, step: u64, dt: f32) -> Result<(), Error> {
        if let Output::Frames { writer, last, .. } = self
            && *last != Some(step)
        {
            let frame =
                Frame::from_state(state, Some(step as i64), Some(step as f64 * f64::from(dt)));
            writer.write(&frame)?;
            *last = Some(step);
        }
        Ok(())
    }

    /// Writes the final `state` (after `step` steps) and closes the file.
    fn finish(mut self, state: &ParticleState, step: u64, dt: f32) -> Result<PathBuf, Error> {
        self.frame(state, step, dt)?;
        match self {
            Output::Csv(w) => w.write(state),
            Output::Frames { writer, .. } => writer.finish(),
        }
    }
}

/// The start state from `--init`: a frame of a file, radii and velocities
/// from it where it has them.
fn initial_state(init: &InitArgs, params: &SimParams) -> Result<Option<ParticleState>, Error> {
    let Some(path) = &init.init else {
        return Ok(None);
    };
    let frame = read_frame(path, init.init_format, init.init_frame)?;
    if frame.is_empty() {
        return Err(Error::invalid(format!(
            "{} frame {} has no particles: nothing to simulate",
            path.display(),
            init.init_frame
        )));
    }
    Ok(Some(frame.to_state(params)))
}

pub fn run(
    sim: &SimArgs,
    out: &OutArgs,
    init: &InitArgs,
    count: u32,
    steps: u32,
    choice: EngineChoice,
) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    let mut output = Output::create(out)?;
    let from_file = initial_state(init, &params)?;
    let count = from_file.as_ref().map_or(count, |s| s.len() as u32);
    let Choice { kind, gpu, note } = choose_engine(choice, None)?;
    if let Some(note) = &note {
        eprintln!("jostle: note: {note}");
    }
    kind.check(gpu.as_deref(), &params, count)?;
    let (mut engine, state) = match from_file {
        Some(s) => (kind.build(gpu.as_ref(), params, &s)?, s),
        None => kind.build_scene(gpu.as_ref(), params, &spec)?,
    };
    sim.check_dt(&params, &state)?;

    engine.keep_last_good(true);
    let t0 = Instant::now();
    let result = match output.every() {
        None => drive(engine.as_mut(), steps, out.quiet),
        Some(every) => {
            // Frame 0 is the start; then one every `every` steps.
            output.frame(&state, 0, params.dt)?;
            let mut stats = Vec::with_capacity(steps as usize);
            let bar = progress(steps, out.quiet, engine.name());
            let mut done = 0;
            let mut failed = None;
            while done < steps {
                let k = every.min(steps - done);
                match drive(engine.as_mut(), k, true) {
                    Ok(s) => stats.extend(s),
                    Err(e) => {
                        failed = Some(e);
                        break;
                    }
                }
                done += k;
                bar.set_position(u64::from(done));
                let state = final_state(engine.as_mut(), done)?;
                output.frame(&state, u64::from(done), params.dt)?;
            }
            bar.finish_and_clear();
            match failed {
                Some(e) => Err(e),
                None => Ok(stats),
            }
        }
    };
    let stats = match result {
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
                    let path = output.finish(&state, good_step, params.dt)?;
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
    let saved = output.every().map(|_| ());
    let path = output.finish(&state, u64::from(steps), params.dt)?;

    let summary = RunSummary::of(&stats).expect("at least one step");
    println!("jostle run");
    match &init.init {
        Some(f) => println!(
            "  start        {} frame {}, N = {count}",
            f.display(),
            init.init_frame
        ),
        None => println!("  scene        {}", scene_line(&spec, &params)),
    }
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
    match saved {
        Some(()) => println!(
            "  trajectory   {} (every {} steps, flushed frame by frame)",
            path.display(),
            out.save_every.unwrap_or(0)
        ),
        None => println!("  final state  {}", path.display()),
    }
    Ok(())
}

pub fn verify(sim: &SimArgs, out: &OutArgs, count: u32, steps: u32) -> Result<(), Error> {
    let params = sim.params()?;
    let spec = sim.scene(count)?;
    check_steps(steps)?;
    if out.save_every.is_some() {
        return Err(Error::invalid(
            "verify compares engines on their final states: --save-every belongs to `run`",
        ));
    }
    let output = Output::create(out)?;
    let gpu = choose_engine(EngineChoice::All, None)?.gpu;
    for kind in EngineKind::ALL {
        kind.check(gpu.as_deref(), &params, count)?;
    }
    if spec.kind == jostle::sim::SceneKind::Pour {
        return Err(Error::invalid(
            "verify compares engines on one fixed scene; pour inserts spheres where each engine's \
             own state leaves room: use --scene lattice or random",
        ));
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
    let path = output.finish(&ref_state, u64::from(steps), params.dt)?;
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
