//! `mpirun -np P jostle run …`: one run split over the P processes
//! (`jostle::dist`), built with `--features mpi`.
//!
//! Rank 0 alone reads or builds the start (`--init`'s frame, a
//! `--restart` checkpoint, or the scene from its seed) and sends every
//! process its every-P-th sphere of a frame (`Part::scatter_from_root`),
//! or for a checkpoint or a scene its range of ids, read from the file or
//! built (`SceneBuilder`) one process's range at a time
//! (`Part::scatter_ranges_from_root`), so that not even rank 0 holds the
//! whole of it, with a checkpoint's parameters;
//! `Distributed::new` then sends each sphere to the owner of its box. No
//! other process ever holds the whole start. A
//! pour's batches are placed by rank 0 too (`distributed::Pour`).
//! Rank 0 alone prints and writes: trajectories come to it a process at
//! a time (a `.pvd` in pieces), the final state CSV a range of ids at a
//! time, other single-frame files gathered. An error on any process is printed by
//! that process (with its rank) and ends the whole run through
//! `MPI_Abort`, so no process is left waiting.

use std::sync::Arc;
use std::time::Instant;

use jostle::Error;
use jostle::cpu::CpuGridEngine;
use jostle::distributed::mpi::Mpi;
use jostle::distributed::{
    Comm, Cuts, Distributed, GpuLocal, Local, Part, Pour, Traffic, broadcast,
};
use jostle::engines::EngineKind;
use jostle::gpu::GpuContext;
use jostle::io::{
    CheckpointHead, CheckpointReader, Format, Frame, SimBox, TrajectoryWriter, Values,
};
use jostle::sim::SimParams;
use jostle::sim::history::ContactHistory;
use jostle::sim::{ParticleState, PourResume, Resume, SceneBuilder, SceneKind};

use super::common::{check_steps, progress};
use super::interrupt::{Interrupt, signal_name};
use super::output::Output;
use super::run::{
    Checkpointing, check_disk, initial_state, print_start, print_steps, write_step_log,
};
use super::wall_forces::WallForces;
use super::{EngineChoice, OutArgs, RunArgs};

/// `run` over MPI; never returns on a failure of one process alone.
pub fn run(a: &RunArgs, ckpt: &Checkpointing) -> Result<(), Error> {
    let Some((universe, comm)) = jostle::distributed::mpi::init() else {
        return Err(Error::invalid("MPI was initialised twice"));
    };
    let (rank, size) = (comm.rank(), comm.size());
    // A panic must end the whole run: unwinding would finalise MPI, which
    // waits for the other processes, and they wait for this one.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // Servo walls run on cpu-grid processes: `auto` picks it for a case
        // with them (the same case on every process).
        let walls = a.sim.settings().walls.iter().any(|w| w.servo.is_some());
        if on_gpus(&comm, a.engine, walls) {
            run_ranks::<GpuLocal>(&comm, a, ckpt, gpu_local)
        } else {
            run_ranks::<CpuGridEngine>(&comm, a, ckpt, cpu_local)
        }
    }));
    let Ok(result) = result else {
        eprintln!("jostle: error: rank {rank} of {size} panicked (a bug: please report it)");
        comm.abort(101)
    };
    match result {
        Ok(()) => Ok(()),
        // Every process refused the same input: rank 0 says why, once,
        // before any process exits (mpirun ends the others at the first
        // non-zero exit).
        Err(Failure::Everywhere(e)) => {
            if rank == 0 {
                eprintln!("jostle: error: {e}");
            }
            comm.barrier();
            let code = e.exit_code();
            drop(comm);
            drop(universe);
            std::process::exit(code)
        }
        // Rank 0's report of the whole run (an interrupt).
        Err(Failure::Root(e)) => Err(e),
        Err(Failure::Here(e)) if size > 1 => {
            eprintln!("jostle: error: rank {rank} of {size}: {e}");
            comm.abort(e.exit_code())
        }
        Err(Failure::Here(e)) => Err(e),
        Err(Failure::Quiet(code)) => {
            comm.barrier();
            drop(comm);
            drop(universe);
            std::process::exit(code)
        }
    }
}

/// How a run over MPI failed: on every process at set-up (the same input
/// refused everywhere), on this one (the others must be ended), or as rank
/// 0 reports for all (an interrupt every process stopped at).
enum Failure {
    Everywhere(Error),
    Here(Error),
    Root(Error),
    /// Rank 0 could not read or build the start and says why; the others
    /// exit with its code.
    Quiet(i32),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Here(e)
    }
}

/// What a process has once its options are checked and its start is
/// built, before the first collective call.
struct Setup {
    interrupt: Interrupt,
    params: jostle::sim::Physics,
    output: Option<Output>,
}

/// The start, on rank 0 only: state and contact tables (or the checkpoint
/// they are read from, a range at a time), the step it is at, a
/// description for checkpoints and one for the summary, the parameters (a
/// checkpoint's, else the command line's), and where a pour stands (after
/// its first batch, or as checkpointed).
struct Start {
    spheres: Spheres,
    base: u64,
    origin: String,
    line: String,
    params: jostle::sim::Physics,
    pour: Option<PourResume>,
    /// A restart's case file (its walls), as its checkpoint recorded it.
    case: Option<String>,
}

/// Whether every process runs `gpu-grid`: asked for, or under `auto` when
/// every process finds a hardware GPU (as `auto` chooses in one process;
/// a software adapter runs compute shaders slower than `cpu-grid`).
/// Collective. Not under `auto` for a case with servo `walls`.
fn on_gpus(comm: &Mpi, choice: EngineChoice, walls: bool) -> bool {
    match choice {
        EngineChoice::GpuGrid => true,
        EngineChoice::Auto if !walls => {
            let hardware = jostle::gpu::list_adapters()
                .iter()
                .any(|a| !jostle::gpu::is_software_adapter(&a.get_info()));
            let mut with = [u64::from(hardware)];
            comm.sum_u64(&mut with);
            with[0] == comm.size() as u64
        }
        _ => false,
    }
}

/// `cpu-grid` on each process, and the summary's line for it.
fn cpu_local() -> Result<((), String), Error> {
    Ok(((), format!("{} thread(s) each", CpuGridEngine::threads())))
}

/// `gpu-grid` on each process, on the GPU of its node its local rank
/// picks ([`GpuContext::for_local_rank`]), and the summary's line (rank
/// 0's GPU).
fn gpu_local() -> Result<(Arc<GpuContext>, String), Error> {
    let (ctx, index, count) = GpuContext::for_local_rank(jostle::distributed::local_rank())?;
    let line = format!(
        "each on a GPU of its node (local rank modulo {count}); rank 0: {}, adapter {index}",
        ctx.describe()
    );
    Ok((Arc::new(ctx), line))
}

/// Every process's `result`: the value if all succeeded; else the error
/// as every process, this one alone, or another one saw it.
fn agree<T>(comm: &Mpi, result: Result<T, Error>) -> Result<T, Failure> {
    let mut failed = [u64::from(result.is_err())];
    comm.sum_u64(&mut failed);
    match result {
        Err(e) if failed[0] == comm.size() as u64 => Err(Failure::Everywhere(e)),
        Err(e) => Err(Failure::Here(e)),
        Ok(_) if failed[0] > 0 => {
            // Another process failed alone: its MPI_Abort ends this one.
            comm.barrier();
            Err(Failure::Here(Error::invalid(
                "another process could not set up the run",
            )))
        }
        Ok(v) => Ok(v),
    }
}

/// Builds what each process's engine needs, and says it for the summary.
type MakeLocal<L> = fn() -> Result<(<L as Local>::Setup, String), Error>;

fn run_ranks<L: Local>(
    comm: &Mpi,
    a: &RunArgs,
    ckpt: &Checkpointing,
    local: MakeLocal<L>,
) -> Result<(), Failure> {
    let (out, init) = (&a.out, &a.init);
    let steps = a.steps;
    let (balance_every, step_log) = (a.balance_every, a.step_log.as_deref());
    let (rank, size) = (comm.rank(), comm.size());
    let root = rank == 0;
    let Setup {
        interrupt,
        params,
        mut output,
    } = agree(comm, setup(comm, a, ckpt))?;
    let setup_walls = params.walls.clone();
    let wall_forces = a.wall_forces.as_ref().map(|_| a.wall_forces_every);
    let (local, engine_line) = agree(comm, local())?;
    // Rank 0 reads or builds the start; a failure there (a malformed
    // file) is reported by it alone and ends every process with its code.
    let start = if root {
        read_start(a, ckpt, params.clone()).map(Some)
    } else {
        Ok(None)
    };
    let mut code = [match &start {
        Err(e) => e.exit_code() as u64,
        Ok(_) => 0,
    }];
    comm.sum_u64(&mut code);
    let start = match start {
        Err(e) => return Err(Failure::Everywhere(e)),
        Ok(_) if code[0] != 0 => return Err(Failure::Quiet(code[0] as i32)),
        Ok(s) => s,
    };
    // The others learn rank 0's parameters and pair table (a
    // checkpoint's) and step: the uniform, the step, the table's shape
    // and its entries.
    let chosen = start.as_ref().map_or(&params, |s| &s.params);
    let mut shared = bytemuck::bytes_of(&chosen.params).to_vec();
    shared.extend_from_slice(&start.as_ref().map_or(0, |s| s.base).to_le_bytes());
    shared.extend_from_slice(&chosen.pairs.types.to_le_bytes());
    shared.extend_from_slice(bytemuck::cast_slice(&chosen.pairs.entries));
    let shared = broadcast(comm, shared);
    let at = std::mem::size_of::<jostle::sim::SimParams>();
    let uniform: jostle::sim::SimParams = bytemuck::pod_read_unaligned(&shared[..at]);
    let base = u64::from_le_bytes(shared[at..at + 8].try_into().expect("8 bytes"));
    let types = u32::from_le_bytes(shared[at + 8..at + 12].try_into().expect("4 bytes"));
    let entries: Vec<jostle::sim::PairCoeffs> = bytemuck::pod_collect_to_vec(&shared[at + 12..]);
    let mut params = jostle::sim::Physics::new(
        uniform,
        jostle::sim::PairTable::new(&uniform, types, entries),
    )?;
    // The walls: a fresh run's from the case every process read, a
    // restart's from its checkpoint's case (rank 0 sends it; each process
    // reads the meshes it names), with the servos where it left them.
    if ckpt.restart.is_some() {
        let case = start
            .as_ref()
            .and_then(|s| s.case.clone())
            .unwrap_or_default();
        let case = String::from_utf8(broadcast(comm, case.into_bytes())).unwrap_or_default();
        params = agree(
            comm,
            jostle::io::checkpoint::with_case_walls(params, &case)
                .map_err(|e| Error::invalid(format!("the checkpoint could not be used: {e}"))),
        )?;
        let servos = start.as_ref().and_then(|s| s.params.servos.clone());
        let bytes: Vec<u8> = servos
            .iter()
            .flat_map(|s| s.shift.iter().chain(&s.speed))
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let got: Vec<f64> = broadcast(comm, bytes)
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect();
        if !got.is_empty() {
            let (shift, speed) = got.split_at(got.len() / 2);
            params.servos = Some(jostle::sim::geometry::Servos {
                shift: shift.to_vec(),
                speed: speed.to_vec(),
            });
        }
    } else if !setup_walls.is_empty() {
        params = params.with_walls((*setup_walls).clone())?;
    }
    params.first_step = base;
    if ckpt.restart.is_some() {
        agree(comm, super::run::check_walls(a, &params, root))?;
    }
    let mut walls_log = WallForces::new(&params.walls);
    let mut pour = Pour::broadcast(comm, *params, start.as_ref().and_then(|s| s.pour.as_ref()));
    let (part, n, origin, start_line) = match start {
        Some(Start {
            spheres: Spheres::InMemory(state, history),
            origin,
            line,
            ..
        }) => {
            let part = Part::scatter_from_root(comm, Some((&state, &history)));
            (part, state.len(), origin, line)
        }
        Some(Start {
            spheres: Spheres::Checkpoint(mut file),
            origin,
            line,
            ..
        }) => {
            let n = file.spheres();
            let part = Part::scatter_ranges_from_root(comm, n, Some(&mut |r| file.read_range(r)))?;
            (part, n, origin, line)
        }
        Some(Start {
            spheres: Spheres::Scene(mut scene),
            origin,
            line,
            ..
        }) => {
            let n = scene.len();
            let mut build =
                |r: std::ops::Range<usize>| Ok((scene.take(r.len())?, ContactHistory::default()));
            let part = Part::scatter_ranges_from_root(comm, n, Some(&mut build))?;
            (part, n, origin, line)
        }
        None => (
            // The other processes receive their part (the same for both
            // ways rank 0 sends it).
            Part::scatter_from_root(comm, None),
            0,
            String::new(),
            String::new(),
        ),
    };

    let t0 = Instant::now();
    let mut engine =
        Distributed::<_, L>::with_engine(local, comm, &params, part, balance_every, Cuts::Count)?;
    // The same on every process (rank 0's Output checked it).
    let every = out.save_every;
    // `--out x.pvtp` / `x.pvtu`: the final frame in pieces, one a process.
    let pieces = out
        .format
        .is_none()
        .then(|| jostle::io::parallel_output(&out.out))
        .flatten();
    let format = match pieces {
        Some(f) => f,
        None => Format::for_output(&out.out, out.format)?,
    };

    let mut frames = Frames {
        format,
        written: 0,
        last: None,
    };
    if every.is_some() {
        frames.save(&mut engine, &mut output, out, base, &params)?;
    }
    // What checkpoints record: this run's case (a restart's is its
    // checkpoint's, which rank 0 streams without keeping; not recorded).
    let case = match ckpt.restart {
        Some(_) => None,
        None => Some(super::run::case_text(a)?),
    };
    let write_checkpoint =
        |engine: &mut Distributed<&Mpi, L>, pour: Option<&Pour>, step: u64| -> Result<u64, Error> {
            let Some(path) = ckpt.path else {
                return Ok(0);
            };
            let device = format!("{size} processes over MPI, {engine_line}");
            let resume = Resume {
                pour: pour.map(Pour::resume),
                servos: engine.servos(),
                ..Resume::default()
            };
            // Streamed to rank 0 a range of ids at a time; the counts are
            // the run's, filled in by the engine.
            let head = CheckpointHead {
                engine: L::NAME,
                device: &device,
                steps: step,
                time: step as f64 * f64::from(params.dt),
                origin: &origin,
                params: &params,
                spheres: 0,
                history_slots: 0,
                history_entries: 0,
                resume: &resume,
                case: case.as_deref(),
            };
            engine.write_checkpoint(path, head)
        };
    let mut checkpoints = 0u32;
    let bar = progress(steps, out.quiet || !root, L::NAME);
    let chunk = steps.div_ceil(100).clamp(1, 64);
    let mut stats = Vec::with_capacity(steps as usize);
    let mut done = 0u32;
    let mut stopped = None;
    while done < steps {
        let mut k = chunk.min(steps - done);
        for e in [every, ckpt.every, wall_forces].into_iter().flatten() {
            k = k.min(e - done % e);
        }
        stats.extend(match pour.as_mut() {
            Some(p) => p.run(&mut engine, k)?,
            None => engine.run(k)?,
        });
        done += k;
        bar.set_position(u64::from(done));
        let step = base + u64::from(done);
        if root && wall_forces.is_some_and(|e| done.is_multiple_of(e)) {
            // The whole run's loads, the same on every process.
            let loads = engine.wall_loads().to_vec();
            walls_log.sample(step, params.time_of_run_step(step), loads);
        }
        if every.is_some_and(|e| done.is_multiple_of(e)) {
            frames.save(&mut engine, &mut output, out, step, &params)?;
        }
        if ckpt.every.is_some_and(|c| done.is_multiple_of(c)) && done < steps {
            write_checkpoint(&mut engine, pour.as_ref(), step)?;
            checkpoints += 1;
        }
        // A signal reaches some processes (a terminal's Ctrl-C reaches
        // mpirun, which passes it on): all stop at the same step.
        let sig = interrupt.signal();
        let mut seen = [SIGINT, SIGTERM].map(|s| u64::from(sig == Some(s)));
        comm.sum_u64(&mut seen);
        if seen != [0, 0] {
            stopped = Some(if seen[1] > 0 { SIGTERM } else { SIGINT });
            break;
        }
    }
    bar.finish_and_clear();
    let wall = t0.elapsed();
    let step = base + u64::from(done);
    let ckpt_bytes = write_checkpoint(&mut engine, pour.as_ref(), step)?;
    // The last frame: in pieces, the state CSV a range of ids at a time
    // (rank 0 never holds the whole state), or gathered (every step
    // already checked that each process's spheres are finite).
    let state = if format.is_trajectory() {
        frames.save(&mut engine, &mut output, out, step, &params)?;
        Some(ParticleState::default())
    } else if pieces.is_some() {
        let piece = own_frame(&mut engine, step, Some(step as f64 * f64::from(params.dt)))?;
        let wrote = jostle::io::write_parallel_piece(&out.out, engine.rank(), &piece);
        // Every piece must exist before rank 0 lists them.
        let mut failed = [u64::from(wrote.is_err())];
        engine.comm().sum_u64(&mut failed);
        wrote?;
        if failed[0] > 0 {
            return Err(Failure::Here(Error::invalid(format!(
                "another process could not write its piece of {}",
                out.out.display()
            ))));
        }
        if let Some(o) = output.as_mut() {
            o.parallel(&piece, engine.size())?;
        }
        Some(ParticleState::default())
    } else if Output::is_state_csv(out, format) {
        engine.gather_ranges(&mut |range| match output.as_mut() {
            Some(o) => o.append_rows(&range),
            None => Ok(()),
        })?;
        Some(ParticleState::default())
    } else {
        engine.gather()?
    };
    let traffic = engine.gather_traffic(&Traffic::default());
    let (Some(output), Some(state), Some(traffic)) = (output, state, traffic) else {
        return Ok(());
    };
    let path = output.finish(&state, step, &params)?;
    if let Some(p) = step_log {
        write_step_log(p, &stats, base)?;
    }
    if let Some(p) = &a.wall_forces {
        walls_log.write(p)?;
    }
    if let Some(sig) = stopped {
        let kept = match ckpt.path {
            Some(p) => format!(
                "; checkpoint {} (go on with mpirun … jostle run --restart {})",
                p.display(),
                p.display()
            ),
            None => "; no checkpoint: run with --checkpoint FILE to go on".into(),
        };
        // Every process stopped at the same step; rank 0 reports it.
        return Err(Failure::Root(Error::Interrupted {
            signal: sig,
            message: format!(
                "interrupted by {} after {done} of {steps} steps (step {step} of the run): \
                 state in {}{kept}",
                signal_name(sig),
                path.display()
            ),
        }));
    }
    println!("jostle run");
    print_start(ckpt, init, &start_line);
    println!(
        "  engine       {} over MPI: {size} processes, {engine_line}",
        L::NAME
    );
    let timer = format!("{} on rank 0", jostle::sim::TimerKind::CpuClock.describe());
    print_steps(&params, &stats, base, &timer);
    if let Some(p) = &pour {
        println!(
            "  pour         {} of {} spheres inserted (from N = {n}; each batch placed by rank 0)",
            engine.total(),
            p.total()
        );
    }
    walls_log.print_last(engine.wall_loads());
    if let Some(p) = &a.wall_forces {
        println!(
            "  wall forces  {} (every {} steps, summed over the processes)",
            p.display(),
            a.wall_forces_every
        );
    }
    print_traffic(&traffic, engine.total() as usize, steps);
    println!("  wall time    {:.2} s", wall.as_secs_f64());
    match every {
        Some(e) => println!(
            "  trajectory   {} (every {e} steps, {})",
            path.display(),
            if format == Format::Pvd {
                "each frame a .vtp a process"
            } else {
                "each frame's rows from every process in turn"
            }
        ),
        None if pieces.is_some() => println!(
            "  final state  {} (in pieces, one a process: {})",
            path.display(),
            jostle::io::parallel_piece_path(&path, 0)
                .parent()
                .map_or_else(String::new, |d| format!("{}/", d.display()))
        ),
        None => println!("  final state  {}", path.display()),
    }
    if let Some(p) = ckpt.path {
        let cadence = match ckpt.every {
            Some(k) => format!("every {k} steps ({checkpoints} so far) and at the end"),
            None => "at the end".into(),
        };
        println!(
            "  checkpoint   {} ({cadence}; {:.1} MB, after step {step}, streamed to rank 0)",
            p.display(),
            ckpt_bytes as f64 / 1e6
        );
    }
    Ok(())
}

/// Checks the options and builds this process's start; no collective call.
fn setup(comm: &Mpi, a: &RunArgs, ckpt: &Checkpointing) -> Result<Setup, Error> {
    let (sim, out, init) = (&a.sim, &a.out, &a.init);
    let (count, steps, choice) = (a.spheres, a.steps, a.engine);
    let step_log = a.step_log.as_deref();
    let root = comm.rank() == 0;
    match choice {
        EngineChoice::Auto | EngineChoice::CpuGrid | EngineChoice::GpuGrid => {}
        other => {
            let name = clap::ValueEnum::to_possible_value(&other)
                .map(|v| v.get_name().to_string())
                .unwrap_or_default();
            return Err(Error::invalid(format!(
                "over MPI each process runs cpu-grid or gpu-grid on its part of the domain; \
                 --engine {name} is not distributed (give --engine cpu-grid or gpu-grid, or leave \
                 it out to choose as in one process)"
            )));
        }
    }
    if a.thermo.is_some()
        || a.thermo_out.is_some()
        || a.contacts_out.is_some()
        || !a.columns.is_empty()
    {
        return Err(Error::invalid(
            "--thermo, --thermo-out, --contacts-out and --columns do not run over MPI yet: run \
             the case in one process (cpu-grid uses every core) for its time series and contacts",
        ));
    }
    let interrupt = Interrupt::install()?;
    // The checks of the checkpoint options on every process; the file is
    // read by rank 0 alone (`read_start`).
    let restart = ckpt.restart_checks(root)?;
    let params = sim.physics()?;
    // Checked on every process alike (each reads the same case); rank 0
    // alone warns.
    // (A restart's walls are its checkpoint's: checked once they are read.)
    if ckpt.restart.is_none() {
        super::run::check_walls(a, &params, root)?;
    }
    if a.walls_out.is_some() {
        return Err(Error::invalid(
            "--walls-out does not run over MPI yet: run on one process to write the walls' \
             surfaces",
        ));
    }
    if !sim.settings().outlets.is_empty() {
        return Err(Error::invalid(
            "outlets ([[outlets]]) do not run over MPI yet: run on one process",
        ));
    }
    check_steps(steps)?;
    let spec = sim.scene(count)?;
    if restart.is_none() && init.init.is_none() && spec.kind == SceneKind::Pour {
        // Refused on every process alike; rank 0 places the first batch.
        let pour = spec.pour(&params);
        pour.validate()?;
        pour.check_capacity(&params)?;
    }
    let output = if root {
        Some(Output::create(out)?)
    } else {
        None
    };
    if let (true, Some(p)) = (root, step_log) {
        drop(jostle::io::temp_beside(p)?);
    }
    Ok(Setup {
        interrupt,
        params,
        output,
    })
}

/// Rank 0's start: the checkpoint's, `--init`'s frame, or the scene built
/// from its seed; checked against the step and the free disk.
fn read_start(
    a: &RunArgs,
    ckpt: &Checkpointing,
    params: jostle::sim::Physics,
) -> Result<Start, Error> {
    let (sim, out, init) = (&a.sim, &a.out, &a.init);
    let start = match ckpt.restart_checks(false)? {
        Some(path) => {
            // Checked whole (its checksum, in one pass), then read a
            // process's range at a time: rank 0 never holds all of it.
            let mut file = CheckpointReader::open(path)?;
            if file.has_outlets() {
                return Err(Error::invalid(format!(
                    "{} holds a run with outlets ([[outlets]]), which do not run over MPI yet: \
                     restart it on one process",
                    path.display()
                )));
            }
            let (mass, radius) = file.smallest()?;
            sim.check_dt_for(file.params(), mass, radius)?;
            let line = format!(
                "{} after step {} (written by {}: same state and history, not bit for bit), \
                 N = {}; first started from {}",
                path.display(),
                file.steps(),
                file.engine(),
                file.spheres(),
                file.origin()
            );
            Start {
                base: file.steps(),
                origin: file.origin().to_string(),
                line,
                params: file.params().clone(),
                pour: file.pour()?,
                case: file.case().map(str::to_string),
                spheres: Spheres::Checkpoint(Box::new(file)),
            }
        }
        None => {
            let spec = sim.scene(a.spheres)?;
            let mut pour = None;
            // A scene is built one process's range at a time as it is
            // sent (`SceneBuilder`): rank 0 never holds the whole of it.
            let spheres = match initial_state(init, sim, &params)? {
                Some(s) => {
                    sim.check_dt(&params, &s)?;
                    let s = super::run::clear_of_walls(s, &params, a.wall_overlaps)?;
                    Spheres::InMemory(s, ContactHistory::default())
                }
                None if spec.kind == SceneKind::Pour => {
                    EngineKind::CpuGrid.check(None, &params, a.spheres)?;
                    let p = spec.pour(&params);
                    let (first, rng) = p.first_batch(&params)?;
                    pour = Some(PourResume::new(p, 0, &rng));
                    sim.check_dt(&params, &first)?;
                    Spheres::InMemory(first, ContactHistory::default())
                }
                None => {
                    EngineKind::CpuGrid.check(None, &params, a.spheres)?;
                    let scene = spec.builder(&params)?;
                    let (mass, radius) = scene.smallest();
                    sim.check_dt_for(&params, mass, radius)?;
                    Spheres::Scene(Box::new(scene))
                }
            };
            let origin = match &init.init {
                Some(f) => format!("{} frame {}", f.display(), init.init_frame),
                None => spec.describe(&params),
            };
            let line = match &init.init {
                Some(_) => format!("{origin}, N = {}", spheres.len()),
                None => origin.clone(),
            };
            Start {
                spheres,
                base: 0,
                origin,
                line,
                params,
                pour,
                case: None,
            }
        }
    };
    // A pour's frames grow to its total.
    let n = start
        .pour
        .map_or(0, |p| p.spec.total as usize)
        .max(start.spheres.len());
    check_disk(out, ckpt, &start.params, n as u64, a.steps)?;
    Ok(start)
}

/// The start's spheres on rank 0: read whole (an `--init` frame, a pour's
/// first batch), or a checkpoint read, or a scene built, a range at a
/// time.
enum Spheres {
    InMemory(ParticleState, ContactHistory),
    Checkpoint(Box<CheckpointReader<std::io::BufReader<std::fs::File>>>),
    /// A built-in scene, built one process's range at a time.
    Scene(Box<SceneBuilder>),
}

impl Spheres {
    fn len(&self) -> usize {
        match self {
            Spheres::InMemory(s, _) => s.len(),
            Spheres::Checkpoint(f) => f.spheres(),
            Spheres::Scene(b) => b.len(),
        }
    }
}

/// How frames leave the processes: a `.pvd` in pieces, one a process
/// (ParaView's convention for data written in parallel: each frame a
/// `.pvtp` over the pieces); a LAMMPS dump or XYZ frame by frame as one
/// file, rank 0 writing the header and its rows, then each other
/// process's rows in turn (so rank 0 never holds more than its own part
/// and one other's); a single-frame format gathered to rank 0.
struct Frames {
    format: Format,
    /// Frames written so far, and the step of the last.
    written: usize,
    last: Option<u64>,
}

impl Frames {
    /// Writes the frame of `step` (once). Collective.
    fn save<L: Local>(
        &mut self,
        engine: &mut Distributed<&Mpi, L>,
        output: &mut Option<Output>,
        out: &OutArgs,
        step: u64,
        params: &SimParams,
    ) -> Result<(), Error> {
        if self.last == Some(step) {
            return Ok(());
        }
        let time = Some(step as f64 * f64::from(params.dt));
        if matches!(self.format, Format::Lammps | Format::Xyz) {
            let piece = own_frame(engine, step, time)?;
            // The box LAMMPS writes: the bounds of every piece.
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            if !piece.is_empty() {
                let b = piece.box_or_bounds();
                for d in 0..3 {
                    (lo[d], hi[d]) = (b.origin[d], b.origin[d] + b.cell[d][d]);
                }
            }
            engine.comm().min_f64(&mut lo);
            engine.comm().max_f64(&mut hi);
            let bounds = if lo[0].is_finite() {
                SimBox::orthogonal(lo, hi, [false; 3])
            } else {
                SimBox::orthogonal([0.0; 3], [1.0; 3], [false; 3])
            };
            let bounds = if SimBox::run_has_cell(params) {
                SimBox::of_run(bounds, params)
            } else {
                bounds
            };
            let total = engine.total() as usize;
            let comm = engine.comm();
            match output.as_mut() {
                Some(o) => o.spread(step, |w| {
                    w.begin_frame(&piece, total, bounds)?;
                    comm.gather_each(&[], &mut |rows| w.append_rows(&rows))?;
                    w.end_frame()
                })?,
                None => {
                    let rows = TrajectoryWriter::piece_rows(self.format, &piece)?;
                    comm.gather_each(&rows, &mut |_| Ok(()))?;
                }
            }
        } else if self.format == Format::Pvd {
            let piece = own_frame(engine, step, time)?;
            let (rank, size) = (engine.rank(), engine.size());
            let wrote = TrajectoryWriter::write_piece(&out.out, self.written, rank, &piece);
            // Every piece must exist before rank 0 lists them.
            let mut failed = [u64::from(wrote.is_err())];
            engine.comm().sum_u64(&mut failed);
            wrote?;
            if failed[0] > 0 {
                return Err(Error::invalid(format!(
                    "another process could not write its piece of frame {} of {}",
                    self.written,
                    out.out.display()
                )));
            }
            if let Some(o) = output.as_mut() {
                o.pieces(&piece, size, step)?;
            }
        } else {
            let state = engine.gather()?;
            if let (Some(o), Some(s)) = (output.as_mut(), state) {
                o.frame(&s, step, params)?;
            }
        }
        self.written += 1;
        self.last = Some(step);
        Ok(())
    }
}

/// This process's spheres as a frame, with their ids (global, from 1).
fn own_frame<L: Local>(
    engine: &mut Distributed<&Mpi, L>,
    step: u64,
    time: Option<f64>,
) -> Result<Frame, Error> {
    let (state, ids) = engine.own_spheres()?;
    let mut piece = Frame::from_state(&state, Some(step as i64), time);
    piece.set_attribute(
        "id",
        Values::Int(ids.iter().map(|&i| i64::from(i) + 1).collect()),
    );
    Ok(piece)
}

/// The per-process table of the summary.
fn print_traffic(traffic: &[Traffic], n: usize, steps: u32) {
    let mean = n as f64 / traffic.len() as f64;
    let max = traffic.iter().map(|t| t.owned).max().unwrap_or(0) as f64;
    println!(
        "  processes    spheres max/mean {:.3}; per step: bytes sent, messages; time in \
         computation / communication",
        max / mean.max(1.0)
    );
    for (r, t) in traffic.iter().enumerate() {
        let per = |x: u64| x as f64 / f64::from(steps);
        println!(
            "    rank {r:<4} {:>10} spheres {:>9} ghosts {:>10.0} B {:>6.1} msgs  {:>8.2} s / \
             {:>6.2} s  {} rebuilds, {} cuts, {} migrated",
            t.owned,
            t.ghosts,
            per(t.bytes),
            per(t.messages),
            t.compute.as_secs_f64(),
            t.comm.as_secs_f64(),
            t.rebuilds,
            t.balances,
            t.migrated
        );
    }
}

const SIGINT: i32 = 2;
const SIGTERM: i32 = 15;
