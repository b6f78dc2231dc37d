//! `jostle run` and `jostle verify`.

use std::time::Instant;

use jostle::Error;
use jostle::engines::EngineKind;
use std::path::{Path, PathBuf};

use jostle::io::{Checkpoint, read_frame};
use jostle::measure::Thermo;

use super::measure::{check_columns, check_contacts, check_thermo, sphere_columns, start_thermo};
use jostle::sim::{ParticleState, RunSummary, StepStats, Tolerance, compare_states};
use jostle::sim::{Physics, SimParams};

use super::common::{
    Choice, check_steps, choose_engine, device_line, drive, final_state, ms, progress,
};
use super::interrupt::{Interrupt, signal_name};
use super::output::Output;
use super::wall_forces::WallForces;
use super::wall_surfaces::WallSurfaces;
use super::{EngineChoice, InitArgs, OutArgs, RunArgs, SimArgs};

/// The start state from `--init`: a frame of a file, radii and velocities
/// from it where it has them.
pub(super) fn initial_state(
    init: &InitArgs,
    sim: &super::SimArgs,
    params: &SimParams,
) -> Result<Option<ParticleState>, Error> {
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
    let materials = sim.settings().materials()?;
    frame
        .to_state_with(params, &materials)
        .map(Some)
        .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))
}

/// `run`'s checkpoint options, as parsed.
pub struct Checkpointing<'a> {
    /// `--checkpoint FILE`.
    pub path: Option<&'a std::path::Path>,
    /// `--checkpoint-every K`.
    pub every: Option<u32>,
    /// `--restart FILE`.
    pub restart: Option<&'a std::path::Path>,
    /// Scene and physics options given on the command line (which a
    /// restart refuses: it takes them from the checkpoint).
    pub given: Vec<String>,
}

impl<'a> Checkpointing<'a> {
    /// The checkpoint `--restart` names (refused with scene or physics
    /// options, which it takes from the checkpoint), after checking
    /// `--checkpoint-every` and, where this process writes the checkpoint
    /// (`writes`), that `--checkpoint`'s folder is writable: before any work
    /// is done.
    pub fn restart_and_checks(
        &self,
        writes: bool,
    ) -> Result<Option<(&'a std::path::Path, Checkpoint)>, Error> {
        match self.restart_checks(writes)? {
            Some(path) => Ok(Some((path, Checkpoint::read(path)?))),
            None => Ok(None),
        }
    }

    /// [`Checkpointing::restart_and_checks`] without reading the
    /// checkpoint: its path, once the options are checked.
    pub fn restart_checks(&self, writes: bool) -> Result<Option<&'a std::path::Path>, Error> {
        if self.every == Some(0) {
            return Err(Error::invalid(
                "--checkpoint-every 0: give the steps between checkpoints, at least 1",
            ));
        }
        if let (true, Some(p)) = (writes, self.path) {
            drop(jostle::io::temp_beside(p)?);
        }
        let Some(path) = self.restart else {
            return Ok(None);
        };
        if !self.given.is_empty() {
            let given: Vec<String> = self.given.iter().map(|g| format!("--{g}")).collect();
            return Err(Error::invalid(format!(
                "--restart goes on with the checkpoint's scene and parameters, so {} cannot be \
                 given with it (to change them, start a new run from a frame of this one with \
                 --init)",
                given.join(", ")
            )));
        }
        Ok(Some(path))
    }
}

pub fn run(a: &RunArgs, ckpt: &Checkpointing) -> Result<(), Error> {
    let (sim, out, init) = (&a.sim, &a.out, &a.init);
    let (count, steps, choice) = (a.spheres, a.steps, a.engine);
    let step_log = a.step_log.as_deref();
    let interrupt = Interrupt::install()?;
    if let Some(p) = step_log {
        drop(jostle::io::temp_beside(p)?);
    }
    let restart = ckpt.restart_and_checks(true)?;
    let params: Physics = match &restart {
        Some((_, c)) => c.params.clone(),
        None => sim.physics()?,
    };
    let wall_forces = check_walls(a, &params, true)?;
    let thermo_every = check_thermo(a)?;
    let contacts_every = check_contacts(a)?;
    let columns = check_columns(a, &params)?;
    let mut contacts = a
        .contacts_out
        .as_deref()
        .map(super::contacts_out::ContactsOut::create)
        .transpose()?;
    let outlets = check_outlets(a, restart.as_ref().map(|(_, c)| c))?;
    let outlets_at = restart.as_ref().and_then(|(_, c)| c.resume.outlets.clone());
    let mut walls_log = WallForces::new(&params.walls);
    check_steps(steps)?;
    // What checkpoints record: a restart's own case, else this run's.
    let case = match &restart {
        Some((_, c)) => c.case.clone(),
        None => Some(case_text(a)?),
    };
    if let (Some(path), Some(text)) = (&a.write_case, &case) {
        jostle::io::write_atomic(path, text.as_bytes())?;
        eprintln!("jostle: wrote the case to {}", path.display());
    }
    let mut output = Output::create(out)?;
    let mut surfaces = WallSurfaces::create(
        a.walls_out.as_deref(),
        &params,
        &out.out,
        output.frames_format(),
        output.every().is_some(),
    )?;
    let choice = match (&restart, choice) {
        (Some((_, c)), EngineChoice::Auto) => EngineChoice::of_kind(engine_named(&c.engine)?),
        _ => choice,
    };
    let Choice { kind, gpu, note } = choose_engine(choice, None)?;
    if let Some(note) = &note {
        eprintln!("jostle: note: {note}");
    }
    // The checkpoint is moved in: its history goes once the engine holds
    // it, and its state becomes the start's.
    let mut books = None;
    let (engine, state, origin, base, start_line, estimate) = match restart {
        Some((path, c)) => {
            books = c.resume.ledger;
            let (engine, estimate) = kind.restart(gpu.as_ref(), &c)?;
            let how = if kind.name() == c.engine {
                "the same engine".to_string()
            } else {
                format!(
                    "written by {}: same state and history, not bit for bit",
                    c.engine
                )
            };
            let line = format!(
                "{} after step {} ({how}), N = {}; first started from {}",
                path.display(),
                c.steps,
                c.state.len(),
                c.origin
            );
            (engine, c.state, c.origin, c.steps, line, estimate)
        }
        None => {
            let spec = sim.scene(count)?;
            // The checks first: a scene too large is refused before it is made.
            let estimate = if init.init.is_none() {
                kind.check(gpu.as_deref(), &params, count)?;
                Some(kind.check_memory(
                    gpu.as_deref(),
                    &params,
                    u64::from(count),
                    ckpt.path.is_some(),
                )?)
            } else {
                None
            };
            let from_file = initial_state(init, sim, &params)?;
            let count = from_file.as_ref().map_or(count, |s| s.len() as u32);
            kind.check(gpu.as_deref(), &params, count)?;
            let estimate = match estimate {
                Some(e) => e,
                None => kind.check_memory(
                    gpu.as_deref(),
                    &params,
                    u64::from(count),
                    ckpt.path.is_some(),
                )?,
            };
            let origin = match &init.init {
                Some(f) => format!("{} frame {}", f.display(), init.init_frame),
                None => spec.describe(&params),
            };
            let (engine, state) = match from_file {
                Some(s) => {
                    let s = clear_of_walls(s, &params, a.wall_overlaps)?;
                    (kind.build(gpu.as_ref(), &params, &s)?, s)
                }
                None => {
                    let (engine, s) = kind.build_scene(gpu.as_ref(), &params, &spec)?;
                    let n = s.len();
                    let s = clear_of_walls(s, &params, a.wall_overlaps)?;
                    if s.len() == n {
                        (engine, s)
                    } else {
                        (kind.build(gpu.as_ref(), &params, &s)?, s)
                    }
                }
            };
            let line = match &init.init {
                Some(_) => format!("{origin}, N = {}", state.len()),
                None => origin.clone(),
            };
            (engine, state, origin, 0, line, estimate)
        }
    };
    sim.check_dt(&params, &state)?;
    check_disk(out, ckpt, &params, engine.len() as u64, steps)?;
    // A restart's looks go on where its checkpoint left them.
    let mut engine = jostle::engines::OutletEngine::wrap(
        kind,
        gpu.as_ref(),
        &params,
        engine,
        &outlets,
        a.outlet_every,
        outlets_at.as_ref(),
    )?;

    engine.keep_last_good(true);
    let mut thermo = match thermo_every {
        Some(_) => Some(start_thermo(
            engine.as_mut(),
            &params,
            (base, books),
            out.quiet,
        )?),
        None => None,
    };
    if let Some(c) = &mut contacts {
        c.sample(engine.as_mut(), &params, base)?;
    }
    let t0 = Instant::now();
    let every = output.every();
    if every.is_some() {
        // Frame 0 is the start; then one every `every` steps.
        let extra = sphere_columns(engine.as_mut(), &state, (base, &params), &columns)?;
        output.frame_with(&state, base, &params, extra)?;
        if let Some(w) = &mut surfaces {
            w.frame(&state, base, &params, engine.servos())?;
        }
    }
    let bar = progress(steps, out.quiet, engine.name());
    // About a hundred progress updates, at most 64 steps (one GPU batch)
    // between looks at the interrupt flag.
    let chunk = steps.div_ceil(100).clamp(1, 64);
    let mut stats = Vec::with_capacity(steps as usize);
    let mut done = 0u32;
    let mut failed = None;
    let mut stopped = None;
    let mut checkpoints = 0u32;
    while done < steps {
        let mut k = chunk.min(steps - done);
        for e in [every, ckpt.every, wall_forces, thermo_every, contacts_every]
            .into_iter()
            .flatten()
        {
            k = k.min(e - done % e);
        }
        match engine.run(k) {
            Ok(s) => stats.extend(s),
            Err(e) => {
                failed = Some(e);
                break;
            }
        }
        done += k;
        bar.set_position(u64::from(done));
        let step = base + u64::from(done);
        if wall_forces.is_some_and(|e| done.is_multiple_of(e)) {
            walls_log.sample(step, params.time_of_run_step(step), engine.wall_loads());
        }
        if let (Some(t), Some(e)) = (&mut thermo, thermo_every)
            && done.is_multiple_of(e)
        {
            let row = t.sample(engine.as_mut(), &params, step)?;
            if !out.quiet {
                bar.suspend(|| println!("{}", Thermo::line(row)));
            }
        }
        if let (Some(c), Some(e)) = (&mut contacts, contacts_every)
            && done.is_multiple_of(e)
        {
            c.sample(engine.as_mut(), &params, step)?;
        }
        if every.is_some_and(|e| done.is_multiple_of(e)) {
            let state = final_state(engine.as_mut(), step)?;
            let extra = sphere_columns(engine.as_mut(), &state, (step, &params), &columns)?;
            output.frame_with(&state, step, &params, extra)?;
            if let Some(w) = &mut surfaces {
                w.frame(&state, step, &params, engine.servos())?;
            }
        }
        if let (Some(p), Some(c)) = (ckpt.path, ckpt.every)
            && done.is_multiple_of(c)
            && done < steps
        {
            Checkpoint::of(engine.as_mut(), &params, step, &origin)?
                .with_case(case.clone())
                .write(p)?;
            checkpoints += 1;
        }
        if let Some(sig) = interrupt.signal() {
            stopped = Some(sig);
            break;
        }
    }
    bar.finish_and_clear();
    let last_ckpt = ckpt.path.filter(|_| checkpoints > 0);
    match failed {
        Some(Error::Diverged {
            step,
            sphere,
            position,
            velocity,
        }) => {
            let kept = keep_last_good(output, engine.last_good(), base, &params, last_ckpt)?;
            return Err(Error::NonFinite(format!(
                "sphere {sphere} became non-finite at step {} (position {position}, velocity \
                 {velocity}): try a smaller --dt{kept}",
                base + step
            )));
        }
        Some(Error::GpuFault { message }) => {
            let kept = keep_last_good(output, engine.last_good(), base, &params, last_ckpt)?;
            return Err(Error::Gpu(format!(
                "{message} (the run stopped after step {}){kept}",
                base + u64::from(done)
            )));
        }
        Some(e) => return Err(e),
        None => {}
    }
    let step = base + u64::from(done);
    if let Some(p) = step_log {
        write_step_log(p, &stats, base)?;
    }
    if let Some(p) = &a.wall_forces {
        walls_log.write(p)?;
    }
    if let (Some(p), Some(t)) = (&a.thermo_out, &thermo) {
        t.write_csv(p)?;
    }
    let contacts_line = match contacts {
        Some(c) => {
            let line = c.summary(a.contacts_every);
            c.finish()?;
            Some(line)
        }
        None => None,
    };
    if let (Some(p), Some(o)) = (&a.outlet_log, engine.with_outlets()) {
        super::outlet_log::write(p, o.looks(), o.outlets(), &params)?;
    }
    if let Some(sig) = stopped {
        let state = final_state(engine.as_mut(), step)?;
        let mut wrote = Vec::new();
        if let Some(p) = ckpt.path {
            Checkpoint::of(engine.as_mut(), &params, step, &origin)?
                .with_case(case.clone())
                .write(p)?;
            wrote.push(format!(
                "checkpoint {} (go on with --restart {})",
                p.display(),
                p.display()
            ));
        }
        if let Some(w) = &mut surfaces {
            w.frame(&state, step, &params, engine.servos())?;
            wrote.push(format!("walls in {}", w.path().display()));
        }
        if let Some(p) = &a.contacts_out {
            wrote.push(format!("contacts in {}", p.display()));
        }
        let extra = sphere_columns(engine.as_mut(), &state, (step, &params), &columns)?;
        let path = output.finish_with(&state, step, &params, extra)?;
        wrote.push(format!("state in {}", path.display()));
        if let Some(c) = record_case(&path, case.as_deref())? {
            wrote.push(format!("its case in {}", c.display()));
        }
        if ckpt.path.is_none() {
            wrote.push("no checkpoint: run with --checkpoint FILE to go on exactly".into());
        }
        return Err(Error::Interrupted {
            signal: sig,
            message: format!(
                "interrupted by {} after {done} of {steps} steps (step {step} of the run): {}",
                signal_name(sig),
                wrote.join("; ")
            ),
        });
    }
    let wall = t0.elapsed();
    let state = final_state(engine.as_mut(), step)?;
    let written = match ckpt.path {
        Some(p) => Some((
            p,
            Checkpoint::of(engine.as_mut(), &params, step, &origin)?
                .with_case(case.clone())
                .write(p)?,
        )),
        None => None,
    };
    if let Some(w) = &mut surfaces {
        w.frame(&state, step, &params, engine.servos())?;
    }
    let extra = sphere_columns(engine.as_mut(), &state, (step, &params), &columns)?;
    let path = output.finish_with(&state, step, &params, extra)?;
    let case_path = record_case(&path, case.as_deref())?;

    println!("jostle run");
    print_start(ckpt, init, &start_line);
    println!(
        "  engine       {}",
        device_line(engine.as_ref(), gpu.as_deref())
    );
    if kind.needs_gpu() {
        println!(
            "  workgroups   {} of {} invocations",
            (engine.len() as u32).div_ceil(params.workgroup_size),
            params.workgroup_size
        );
    }
    print_steps(&params, &stats, base, engine.timer().describe());
    walls_log.print_last(&engine.wall_loads());
    if let Some(o) = engine.with_outlets() {
        super::outlet_log::print(o.looks(), o.outlets(), &params);
    }
    if let Some(p) = &a.outlet_log {
        println!(
            "  outlet log   {} (every {} steps)",
            p.display(),
            a.outlet_every
        );
    }
    if let Some(p) = &a.wall_forces {
        println!(
            "  wall forces  {} (every {} steps)",
            p.display(),
            a.wall_forces_every
        );
    }
    if let Some(line) = &contacts_line {
        println!("{line}");
    }
    if let Some(p) = &a.thermo_out {
        println!("  thermo       {}", p.display());
    }
    println!("  wall time    {:.2} s", wall.as_secs_f64());
    if let Some(peak) = jostle::resources::peak_rss() {
        println!(
            "  memory       {} peak resident (estimated {} before the run)",
            jostle::resources::human_bytes(peak),
            jostle::resources::human_bytes(estimate.host)
        );
    }
    match every {
        Some(e) => println!(
            "  trajectory   {} (every {e} steps, flushed frame by frame)",
            path.display(),
        ),
        None => println!("  final state  {}", path.display()),
    }
    if let Some(w) = &surfaces {
        w.print();
    }
    if let Some(c) = &case_path {
        println!(
            "  case         {} (jostle run {} runs it again)",
            c.display(),
            c.display()
        );
    }
    if let Some((p, bytes)) = written {
        let cadence = match ckpt.every {
            Some(k) => format!("every {k} steps and at the end"),
            None => "at the end".into(),
        };
        println!(
            "  checkpoint   {} ({cadence}; {:.1} MB, after step {step})",
            p.display(),
            bytes as f64 / 1e6
        );
    }
    Ok(())
}

/// Writes the run's case beside its output `path`, as `<path>.case.toml`
/// (atomically), so that every output says how it was made; returns where.
pub(super) fn record_case(path: &Path, case: Option<&str>) -> Result<Option<PathBuf>, Error> {
    let Some(text) = case else { return Ok(None) };
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".case.toml");
    let beside = path.with_file_name(name);
    jostle::io::write_atomic(&beside, text.as_bytes())?;
    Ok(Some(beside))
}

/// The summary's line on how the run started.
pub(super) fn print_start(ckpt: &Checkpointing, init: &InitArgs, line: &str) {
    if ckpt.restart.is_some() {
        println!("  restart      {line}");
    } else if init.init.is_some() {
        println!("  start        {line}");
    } else {
        println!("  scene        {line}");
    }
}

/// `p` as an absolute path.
fn absolute(p: &Path) -> Result<PathBuf, Error> {
    std::path::absolute(p)
        .map_err(|e| Error::invalid(format!("{}: cannot make it absolute: {e}", p.display())))
}

/// The run's full case file: every setting, its `[run]` what this run is
/// asked to do (`--write-case`, and what checkpoints record).
pub(super) fn case_text(a: &RunArgs) -> Result<String, Error> {
    let mut settings = a.sim.settings();
    // Absolute, as the paths below: the case is read from beside the output.
    for w in &mut settings.walls {
        if let Some(f) = &mut w.file {
            *f = absolute(f)?;
        }
        if let Some(t) = &mut w.table {
            t.file = absolute(&t.file)?;
        }
    }
    settings.run = jostle::sim::settings::RunSection {
        engine: Some(a.engine.name().to_string()),
        spheres: Some(a.spheres),
        steps: Some(a.steps),
        // Absolute: the case may be read from beside the output.
        init: a.init.init.as_deref().map(absolute).transpose()?,
        init_frame: a.init.init.as_ref().map(|_| a.init.init_frame),
        out: Some(absolute(&a.out.out)?),
        save_every: a.out.save_every,
        wall_forces: a.wall_forces.as_deref().map(absolute).transpose()?,
        wall_forces_every: a.wall_forces.as_ref().map(|_| a.wall_forces_every),
        walls_out: match a.walls_out.as_deref() {
            Some(p) if p == Path::new("none") => Some(p.to_path_buf()),
            p => p.map(absolute).transpose()?,
        },
        outlet_log: a.outlet_log.as_deref().map(absolute).transpose()?,
        outlet_every: (!a.sim.settings().outlets.is_empty()).then_some(a.outlet_every),
        thermo: a.thermo,
        thermo_out: a.thermo_out.as_deref().map(absolute).transpose()?,
        contacts_out: a.contacts_out.as_deref().map(absolute).transpose()?,
        contacts_every: a.contacts_out.as_ref().map(|_| a.contacts_every),
        columns: (!a.columns.is_empty()).then(|| a.columns.clone()),
    };
    jostle::sim::case::Case::to_toml(&settings)
}

/// The summary's response, steps (numbered in the whole run after a
/// restart from step `base`), colliding counts and stage times (measured
/// by `timer`).
pub(super) fn print_steps(params: &SimParams, stats: &[StepStats], base: u64, timer: &str) {
    let summary = RunSummary::of(stats).expect("at least one step");
    let steps = stats.len() as u64;
    println!("  response     {}", params.response().name());
    let of_run = if base > 0 {
        format!(" (steps {}…{} of the run)", base + 1, base + steps)
    } else {
        String::new()
    };
    println!(
        "  steps        {steps} × dt {} s = {:.3} s simulated{of_run}",
        params.dt,
        steps as f64 * f64::from(params.dt)
    );
    println!(
        "  colliding    min {:.0} / mean {:.1} / max {:.0} spheres per step",
        summary.colliding.min, summary.colliding.mean, summary.colliding.max
    );
    println!("  stage times  median per step, by {timer}");
    if summary.median_integrate.is_zero() && !summary.median_detect.is_zero() {
        // The engine moves the spheres in its detection pass.
        println!(
            "    sphere–sphere detection     {} (the spheres move in the same pass)",
            ms(summary.median_detect)
        );
    } else {
        println!(
            "    integration + ground plane  {}",
            ms(summary.median_integrate)
        );
        println!(
            "    sphere–sphere detection     {}",
            ms(summary.median_detect)
        );
    }
}

/// A run that failed writes its last good state (if it kept one) to
/// --out; returns what to add to its error: where that state is, and its
/// last checkpoint.
fn keep_last_good(
    output: Output,
    last_good: Option<(u64, ParticleState)>,
    base: u64,
    params: &SimParams,
    last_checkpoint: Option<&std::path::Path>,
) -> Result<String, Error> {
    let mut note = String::new();
    if let Some((good_step, state)) = last_good {
        let path = output.finish(&state, base + good_step, params)?;
        note = format!(
            "; the last good state (after step {}) is in {}",
            base + good_step,
            path.display()
        );
    }
    if let Some(p) = last_checkpoint {
        note += &format!("; the last checkpoint is {}", p.display());
    }
    Ok(note)
}

/// Refuses, before the run, a trajectory or checkpoint that cannot fit on
/// its disk: `--save-every 1` of a large N fills disks fast. Frames are
/// taken at about 130 B per sphere (every format jostle writes takes at
/// least that for its 12 numbers), a checkpoint at 64 B per sphere plus its
/// history, twice (the new one is complete before the old one goes).
pub(super) fn check_disk(
    out: &OutArgs,
    ckpt: &Checkpointing,
    params: &SimParams,
    n: u64,
    steps: u32,
) -> Result<(), Error> {
    use jostle::resources::{free_disk, human_bytes};
    let frames = match out.save_every {
        Some(k) => u64::from(steps / k) + 2,
        None => 1,
    };
    let frame = n * 130;
    let traj = frames.saturating_mul(frame);
    let ck = ckpt.path.map_or(0, |_| {
        let history = if params.needs_history() { 6 * 44 } else { 0 };
        2 * n * (64 + history)
    });
    let mut needs: Vec<(PathBuf, u64, String)> = vec![(
        jostle::io::folder_of(&out.out),
        traj,
        format!("{frames} frames of about {}", human_bytes(frame)),
    )];
    if let Some(p) = ckpt.path {
        let d = jostle::io::folder_of(p);
        match needs.iter_mut().find(|(x, ..)| *x == d) {
            Some(e) => e.1 += ck,
            None => needs.push((d, ck, "the checkpoint, twice".into())),
        }
    }
    for (dir, bytes, what) in needs {
        if let Some(free) = free_disk(&dir)
            && bytes > free
        {
            return Err(Error::invalid(format!(
                "the output would take about {} ({what}), and the disk holding {} has {} free: \
                 save less often (--save-every), run fewer steps or fewer spheres, or write \
                 elsewhere",
                human_bytes(bytes),
                dir.display(),
                human_bytes(free)
            )));
        }
    }
    Ok(())
}

/// `state` with no sphere overlapping a wall by more than a tenth of its
/// radius at the start: refused (`refuse`, naming the first and the
/// count) or those spheres removed (`remove`, saying how many).
pub(super) fn clear_of_walls(
    state: ParticleState,
    params: &Physics,
    what: super::WallOverlaps,
) -> Result<ParticleState, Error> {
    if params.walls.is_empty() {
        return Ok(state);
    }
    let bad = params.walls.overlapping(&state, params.time_at(0));
    let Some(&(i, w, depth)) = bad.first() else {
        return Ok(state);
    };
    let name = &params.walls.list[w as usize].name;
    match what {
        super::WallOverlaps::Refuse => Err(Error::invalid(format!(
            "{} start{} overlapping a wall by more than a tenth of the radius (the first: \
             sphere {i}, {:.2} r into {name}): place them clear of the walls, or give \
             --wall-overlaps remove to drop them",
            if bad.len() == 1 {
                "1 sphere".to_string()
            } else {
                format!("{} spheres", bad.len())
            },
            if bad.len() == 1 { "s" } else { "" },
            depth
        ))),
        super::WallOverlaps::Remove => {
            eprintln!(
                "jostle: removed {} of {} spheres that started overlapping a wall (the first: \
                 sphere {i}, {depth:.2} r into {name})",
                bad.len(),
                state.len()
            );
            let mut drop = vec![false; state.len()];
            for &(k, _, _) in &bad {
                drop[k] = true;
            }
            let keep: Vec<u32> = (0..state.len() as u32)
                .filter(|&k| !drop[k as usize])
                .collect();
            if keep.is_empty() {
                return Err(Error::invalid(format!(
                    "every sphere starts overlapping a wall (the first: sphere {i} into {name}): \
                     nothing is left to run"
                )));
            }
            Ok(state.gathered(&keep))
        }
    }
}

/// The case's outlets (a restart's: its checkpoint's case's, when it
/// kept their looks), checked; refuses `--outlet-log` without them. Makes
/// sure the file can be written.
fn check_outlets(
    a: &RunArgs,
    restart: Option<&Checkpoint>,
) -> Result<Vec<jostle::sim::geometry::Outlet>, Error> {
    let outlets = match restart {
        None => a.sim.settings().outlets()?,
        Some(c) => c.outlets()?,
    };
    if a.outlet_every == 0 {
        return Err(Error::invalid("--outlet-every must be at least 1"));
    }
    if let Some(p) = &a.outlet_log {
        if outlets.is_empty() {
            return Err(Error::invalid(
                "--outlet-log needs outlets: the case file's [[outlets]] has none",
            ));
        }
        drop(jostle::io::temp_beside(p)?);
    }
    Ok(outlets)
}

/// Refuses `--wall-forces` without walls; says what the walls' meshes
/// left out; returns the steps between wall-force rows, if they are
/// wanted. Makes sure the file can be written.
pub(super) fn check_walls(a: &RunArgs, params: &Physics, warn: bool) -> Result<Option<u32>, Error> {
    for w in params.walls.warnings().into_iter().filter(|_| warn) {
        eprintln!("jostle: warning: {w}");
    }
    let Some(p) = &a.wall_forces else {
        return Ok(None);
    };
    if params.walls.is_empty() {
        return Err(Error::invalid(
            "--wall-forces needs walls: the case file's [[walls]] has none",
        ));
    }
    if a.wall_forces_every == 0 {
        return Err(Error::invalid("--wall-forces-every must be at least 1"));
    }
    drop(jostle::io::temp_beside(p)?);
    Ok(Some(a.wall_forces_every))
}

/// `--step-log`: one row per step after `base` (atomically).
pub(super) fn write_step_log(
    path: &std::path::Path,
    stats: &[StepStats],
    base: u64,
) -> Result<(), Error> {
    use std::io::Write;
    let temp = jostle::io::temp_beside(path)?;
    let mut w = std::io::BufWriter::new(temp.as_file());
    let io = |e| jostle::io::text::io_error(path, e);
    writeln!(w, "step,colliding,integrate_s,detect_s").map_err(io)?;
    for (k, s) in stats.iter().enumerate() {
        writeln!(
            w,
            "{},{},{:.9},{:.9}",
            base + k as u64 + 1,
            s.colliding,
            s.integrate.as_secs_f64(),
            s.detect.as_secs_f64()
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)?;
    drop(w);
    jostle::io::persist(temp, path)
}

/// The engine a checkpoint names.
fn engine_named(name: &str) -> Result<EngineKind, Error> {
    EngineKind::from_name(name)
        .ok_or_else(|| Error::invalid(format!("the checkpoint names an unknown engine {name:?}")))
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
    println!("  scene        {}", spec.describe(&params));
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
        let state = final_state(engine.as_mut(), u64::from(steps))?;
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
    let path = output.finish(&ref_state, u64::from(steps), &params)?;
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
