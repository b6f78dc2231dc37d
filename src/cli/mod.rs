//! Argument definitions and the subcommands.

mod bench;
mod common;
mod contacts_out;
mod data;
mod info;
mod interrupt;
mod measure;
mod outlet_log;
mod output;
mod physics;
mod reference;
mod render;
mod run;
#[cfg(feature = "mpi")]
mod run_mpi;
mod view;
mod wall_forces;
mod wall_surfaces;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use jostle::Error;
use jostle::io::Format;
use jostle::sim::{SceneSpec, Settings, SimParams};

/// jostle: spheres under gravity, bouncing on the ground and colliding,
/// simulated on the CPU and on the GPU (wgpu compute shaders).
///
/// Exit codes: 0 success, 1 run-time failure (or engines that disagree,
/// or a write that failed: a full disk, a read-only folder), 2 invalid
/// input (including a corrupted checkpoint), 3 no usable GPU adapter,
/// 130 / 143 a run stopped by Ctrl-C / SIGTERM (after writing its
/// checkpoint and state).
#[derive(Parser, Debug)]
#[command(version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a scene (or a file's frame, --init) and print a summary;
    /// writes the final state (CSV, or any format by --out's extension),
    /// or a trajectory with --save-every.
    ///
    /// With no options: the `random` scene, 16384 spheres, 200 steps, on
    /// the best engine available. `--engine all` runs every engine on the
    /// same scene and checks that they agree (as `jostle verify` does).
    ///
    /// Long runs: `--checkpoint FILE --checkpoint-every K` keeps a
    /// checkpoint of everything the next step depends on; `--restart FILE
    /// -s MORE` goes on from it, bit for bit on the CPU engines and
    /// gpu-brute. Ctrl-C or SIGTERM stops after the current step (or GPU
    /// batch of up to 64), writes the checkpoint and --out, and exits 130 /
    /// 143; a second Ctrl-C exits at once, every file still valid (each is
    /// written atomically, or frame by frame).
    ///
    /// Exit codes: 0 done; 1 a failure while running (a non-finite state,
    /// a contact table overflow, a GPU error, a write that failed: the
    /// message names the file, and the previous checkpoint stays); 2 invalid
    /// input (options, files, a checkpoint that is corrupted or cut short);
    /// 3 no GPU for a GPU engine; 130 Ctrl-C; 143 SIGTERM.
    Run(RunArgs),
    /// Run every engine on the same scene and check that they agree: the
    /// same colliding spheres each step, positions within tolerance.
    ///
    /// Defaults to a smaller job than `run` (4096 spheres, 100 steps),
    /// since the sequential reference is O(N²).
    Verify(VerifyArgs),
    /// List the GPU adapters wgpu finds, the one jostle would choose, and
    /// the limits that bound N and the workgroup size. With a FILE: its
    /// format, frames, particles, box and columns.
    Info(InfoArgs),
    /// Simulate a scene and draw it offscreen to a PNG (or an image
    /// sequence, and an MP4 through ffmpeg); or, given a FILE, draw its
    /// frames (`render traj.dump --frame 10`, `--all-frames`). Works
    /// headless.
    Render(render::RenderArgs),
    /// Open a window that simulates and draws live: orbit, zoom and pan with
    /// the mouse; Space pause, S step, R reset, M render mode, V vsync, ] and
    /// [ double and halve N, Esc quit; a panel with fps, stage times and
    /// colliding spheres. Given a
    /// FILE, plays it back instead: a timeline (Space play/pause, ← → step,
    /// a slider), colour by any column, the box drawn.
    View(view::ViewArgs),
    /// Benchmarks: print a table, write a CSV.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Convert a particle file between formats: LAMMPS dump, (extended)
    /// XYZ, PLY, VTK (.vtk, .vtu, .vtp, .pvd series) and CSV, chosen by
    /// extension (or --from / --to). Trajectories keep every frame when
    /// the output format holds many (.dump, .xyz, .pvd); pick one with
    /// --frame otherwise. Written atomically.
    Convert(data::ConvertArgs),
    /// Write the command-line reference (a Markdown page per subcommand
    /// for the user guide, and man pages) from the CLI's own help: what
    /// `docs/src/reference/` and `docs/man/` hold. For maintainers.
    #[command(hide = true)]
    Reference(ReferenceArgs),
}

#[derive(Args, Debug)]
struct ReferenceArgs {
    /// The guide's folder: pages go to DOCS/src/reference, man pages to
    /// DOCS/man, their list into DOCS/src/SUMMARY.md.
    #[arg(long, default_value = "docs")]
    docs: PathBuf,
}

/// Which engine `run` uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EngineChoice {
    /// gpu-grid on a hardware GPU; cpu-grid when there is no adapter or
    /// only a software one (lavapipe runs compute shaders on the CPU,
    /// slower than native code). Over MPI: gpu-grid on every process when
    /// each finds a hardware GPU, else cpu-grid on every process.
    Auto,
    /// The sequential CPU reference (O(N²), one thread).
    CpuSeq,
    /// A uniform grid on every CPU core (over MPI: on each process's
    /// threads).
    CpuGrid,
    /// Brute force in compute shaders, tiled through workgroup memory.
    GpuBrute,
    /// A hashed uniform grid in compute shaders. Over MPI each process
    /// runs it on a GPU of its node, picked by its local rank.
    GpuGrid,
    /// Every engine on the same scene, checked against each other.
    All,
}

impl EngineChoice {
    /// The name `--engine` takes.
    pub fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
    }

    /// The choice that names `kind`.
    pub fn of_kind(kind: jostle::engines::EngineKind) -> Self {
        use jostle::engines::EngineKind;
        match kind {
            EngineKind::CpuSeq => EngineChoice::CpuSeq,
            EngineKind::CpuGrid => EngineChoice::CpuGrid,
            EngineKind::GpuBrute => EngineChoice::GpuBrute,
            EngineKind::GpuGrid => EngineChoice::GpuGrid,
        }
    }
}

/// The scene and physics, shared by `run`, `view`, `render` and
/// `verify`: the library's [`Settings`], declared once for the command
/// line, case files, Python and the page.
#[derive(Args, Debug, Clone)]
struct SimArgs {
    #[command(flatten)]
    settings: Settings,
}

impl SimArgs {
    /// The options as the library's [`Settings`] (which fills in the
    /// defaults and checks them, for the CLI and Python alike).
    fn settings(&self) -> Settings {
        self.settings.clone()
    }

    fn params(&self) -> Result<SimParams, Error> {
        self.settings().params()
    }

    /// The uniform and the pair table the options give.
    fn physics(&self) -> Result<jostle::sim::Physics, Error> {
        self.settings().physics()
    }

    /// Under `dem`, compares dt with the stability bound for `state`'s
    /// lightest sphere: a warning above it, an error with --strict.
    fn check_dt(
        &self,
        params: &SimParams,
        state: &jostle::sim::ParticleState,
    ) -> Result<(), Error> {
        if let Some(msg) = self.settings().check_dt(params, state)? {
            eprintln!("jostle: warning: {msg}");
        }
        Ok(())
    }

    /// [`SimArgs::check_dt`] from the smallest mass and radius.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    fn check_dt_for(
        &self,
        params: &SimParams,
        min_mass: f32,
        min_radius: f32,
    ) -> Result<(), Error> {
        if let Some(msg) = self.settings().check_dt_for(params, min_mass, min_radius)? {
            eprintln!("jostle: warning: {msg}");
        }
        Ok(())
    }

    fn scene(&self, count: u32) -> Result<SceneSpec, Error> {
        self.settings().scene(count)
    }
}

/// Where the final state goes.
#[derive(Args, Debug, Clone)]
struct OutArgs {
    /// Where to write the final state. `.csv`: x,y,z,r,vx,vy,vz,collided,omegax,omegay,omegaz,
    /// written atomically. Any other format by its extension (.dump,
    /// .xyz, .ply, .vtk, .vtu, .vtp, .pvd): the final frame, or with
    /// --save-every the whole trajectory. .pvtu / .pvtp: the final frame
    /// in pieces (ParaView's parallel files), one a process over MPI, in
    /// the folder named after the file. The folder must exist.
    #[arg(long, short, default_value = "jostle-final-state.csv")]
    out: PathBuf,

    /// Format of --out when its extension does not say.
    #[arg(long = "out-format", value_enum, value_name = "FORMAT")]
    format: Option<Format>,

    /// Write a frame every K steps (and the start and the end) to --out,
    /// which must be a trajectory (.dump, .xyz or .pvd). Each frame is
    /// flushed as it is written, so an interrupted run keeps every
    /// finished frame.
    #[arg(long, value_name = "K")]
    save_every: Option<u32>,

    /// LAMMPS dumps: start each frame with `ITEM: TIME` (the simulated
    /// time), as LAMMPS' `dump_modify time yes` does. Off by default:
    /// MDAnalysis cannot read dumps with that item; the timestep is always
    /// written.
    #[arg(long)]
    dump_time: bool,

    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct InfoArgs {
    /// A particle file to describe instead of the adapters.
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,

    /// Format of FILE when its extension does not say.
    #[arg(long, value_enum)]
    format: Option<Format>,

    /// FILE is a checkpoint: print the case file it recorded (the run's
    /// every setting, as `jostle run --write-case` writes it), which runs
    /// the run again from its start.
    #[arg(long, requires = "file")]
    case: bool,
}

/// A start state read from a file.
#[derive(Args, Debug, Clone)]
struct InitArgs {
    /// Start from a frame of this file (any format jostle reads) instead of
    /// a generated scene: positions, and radii and velocities where the
    /// file has them (else --radius and rest). -n and --scene are ignored.
    #[arg(long, value_name = "FILE")]
    init: Option<PathBuf>,

    /// Which frame of --init (frames count from 0).
    #[arg(long, default_value_t = 0, value_name = "K")]
    init_frame: usize,

    /// Format of --init when its extension does not say.
    #[arg(long, value_enum, value_name = "FORMAT")]
    init_format: Option<Format>,
}

/// `run --wall-overlaps`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum WallOverlaps {
    Refuse,
    Remove,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// A case file (TOML) that holds the whole run: its [run] (engine,
    /// spheres, steps, init, out, save_every), [scene], [model],
    /// [material], [boundaries], [[materials]] and [[pairs]] (the guide's
    /// chapter on materials and case files). An option given here replaces
    /// the file's key.
    #[arg(value_name = "CASE")]
    case: Option<PathBuf>,

    /// Write the run's full case to FILE before running: every setting,
    /// defaults spelled out, so that `jostle run FILE` runs it again.
    #[arg(long, value_name = "FILE")]
    write_case: Option<PathBuf>,

    /// Number of spheres N.
    #[arg(long, short = 'n', default_value_t = 16384)]
    spheres: u32,

    /// Number of steps.
    #[arg(long, short = 's', default_value_t = 200)]
    steps: u32,

    /// Engine to run.
    #[arg(long, short, value_enum, default_value_t = EngineChoice::Auto)]
    engine: EngineChoice,

    #[command(flatten)]
    init: InitArgs,

    #[command(flatten)]
    out: OutArgs,

    #[command(flatten)]
    checkpoint: CheckpointArgs,

    /// Over MPI (`mpirun -np P jostle run …`, a build with `--features
    /// mpi`): cut the domain again, so every process keeps about N/P
    /// spheres, at the first neighbour-list rebuild this many steps after
    /// the last cut (as LAMMPS `fix balance`); 0 cuts only at the start.
    #[arg(long, value_name = "K", default_value_t = 500)]
    balance_every: u32,

    /// Write one CSV row per step: step, colliding spheres, and the two
    /// stage times in seconds (cpu-grid under dem moves the spheres in its
    /// detection pass: integrate_s is 0 and detect_s the whole step;
    /// written atomically at the end, and on an interrupt).
    #[arg(long, value_name = "FILE")]
    step_log: Option<PathBuf>,

    /// Write the force and torque the spheres put on each wall of the
    /// case's [[walls]] to this CSV every --wall-forces-every steps: step,
    /// time, wall, fx, fy, fz (N), tx, ty, tz (N·m, about the wall's
    /// torque_about point, also written), contacts. Written atomically at
    /// the end, and on an interrupt. The summary gives the last step's.
    #[arg(long, value_name = "FILE")]
    wall_forces: Option<PathBuf>,

    /// Steps between rows of --wall-forces.
    #[arg(long, value_name = "K", default_value_t = 100)]
    wall_forces_every: u32,

    /// Print a line of the run's time series every K steps, as LAMMPS
    /// prints its thermo lines: step, time, N, kinetic, rotational and
    /// gravitational energy, the elastic energy the contacts hold, the
    /// energy dissipated so far, the balance (held + dissipated − the
    /// walls' work − what added or removed spheres brought: constant up to
    /// the integrator's error), contacts, mean coordination number and the
    /// largest overlap over radius. Under dem the engines cpu-seq and
    /// cpu-grid keep the energy books (a little cost on every contact;
    /// cpu-grid then computes its pairs one at a time); the others leave
    /// the dissipated and balance columns empty.
    #[arg(long, value_name = "K")]
    thermo: Option<u32>,

    /// Write the time series to this CSV (every --thermo K steps, 100 when
    /// --thermo is not given): the columns of the lines, each elastic and
    /// dissipated energy by mechanism (normal, tangential, friction,
    /// rolling, twisting), the walls' work, the momentum and the force on
    /// each wall of [[walls]] (NAME_fx, NAME_fy, NAME_fz). Written
    /// atomically at the end, and on an interrupt. See the guide's
    /// analysis chapter.
    #[arg(long, value_name = "FILE")]
    thermo_out: Option<PathBuf>,

    /// Write every contact with its forces every --contacts-every steps
    /// (and at the start): the two spheres' ids (1-based, 0 for a wall),
    /// the body (0 a sphere, 1 the ground, 2 a box wall, 3 + k the wall k
    /// of [[walls]]), the contact point, the normal, the overlap, the
    /// normal and tangential force on the first sphere and whether it
    /// slides. By the extension: .dump, a LAMMPS dump local of every sample
    /// (OVITO reads it as bonds); .pvd, a ParaView series of .vtp lines
    /// from centre to centre with the forces as cell data (force chains);
    /// .vtp, the last sample. The forces are the law's at that state with
    /// the history the tables hold (what the next step applies). See the
    /// guide's analysis chapter.
    #[arg(long, value_name = "FILE")]
    contacts_out: Option<PathBuf>,

    /// Steps between samples of --contacts-out.
    #[arg(long, value_name = "K", default_value_t = 100)]
    contacts_every: u32,

    /// Columns to add to every frame --out writes, from each sphere's
    /// contacts at that frame (dem): `force` (fx, fy, fz: the sum of its
    /// contact forces, N), `torque` (tqx, tqy, tqz, N·m), `contacts` (its
    /// contact count) and `stress` (sxx, syy, szz, sxy, sxz, syz: its
    /// Love–Weber particle stress (1/V)·Σ f ⊗ l over its contacts, l from
    /// its centre to the contact point, symmetrised, Pa, tension
    /// positive); comma-separated, or `all`. Not with the state CSV (name
    /// --out .dump, .xyz, .vtp, .pvd or another frame format).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    columns: Vec<String>,

    /// Write the walls of the case's [[walls]] as triangle surfaces for
    /// ParaView, where they are at each saved frame: a .pvd series (a
    /// .vtp a frame in the folder NAME/ beside NAME.pvd; the cell array
    /// `wall` is each triangle's wall, its index in [[walls]]), or one
    /// .vtp of where they end. By default, when the run has walls and
    /// --out writes frames (not the state CSV), beside --out as
    /// NAME-walls.pvd with --save-every, else NAME-walls.vtp; `none`
    /// writes none.
    #[arg(long, value_name = "FILE")]
    walls_out: Option<PathBuf>,

    /// Write what leaves through each outlet of the case's [[outlets]] to
    /// this CSV, one row per outlet at every look (--outlet-every): step,
    /// time, outlet, removed (spheres that entered it since the last
    /// look), mass (kg), reinserted (of them, put back in at its inlet).
    /// Written atomically at the end, and on an interrupt. The summary
    /// gives each outlet's totals and its discharge rate.
    #[arg(long, value_name = "FILE")]
    outlet_log: Option<PathBuf>,

    /// Steps between looks at the outlets: a sphere that entered one
    /// leaves (or is put back in) at the next look.
    #[arg(long, value_name = "K", default_value_t = jostle::engines::OUTLET_EVERY)]
    outlet_every: u32,

    /// What to do with spheres that start overlapping a wall of [[walls]]
    /// by more than a tenth of their radius (a bed read into a smaller
    /// box, a scene through a drum): `refuse` the run, naming the first
    /// and the count, or `remove` them, saying how many.
    #[arg(long, value_enum, value_name = "WHAT", default_value_t = WallOverlaps::Refuse)]
    wall_overlaps: WallOverlaps,

    /// The case file read into these options, if any.
    #[arg(skip)]
    case_path: Option<PathBuf>,

    // Last: its sections' help headings would take the options after it.
    #[command(flatten)]
    sim: SimArgs,
}

/// Checkpoints and restarts.
#[derive(Args, Debug, Clone)]
struct CheckpointArgs {
    /// Keep a checkpoint in FILE (e.g. run.ckpt): at the end, every
    /// --checkpoint-every steps, and when interrupted. It holds everything
    /// the next step depends on (positions, velocities, angular
    /// velocities, contact history, the step count, every parameter,
    /// cpu-grid's neighbour lists, a pour's schedule), with a checksum;
    /// each is written beside FILE and renamed over it, so the previous one
    /// stays valid until the new one is complete. `jostle info FILE`
    /// describes one.
    #[arg(long, value_name = "FILE")]
    checkpoint: Option<PathBuf>,

    /// Steps between checkpoints (with --checkpoint).
    #[arg(long, value_name = "K", requires = "checkpoint")]
    checkpoint_every: Option<u32>,

    /// Go on from a checkpoint for -s more steps, with its state, history,
    /// parameters and engine (bit for bit on cpu-seq, cpu-grid and
    /// gpu-brute; gpu-grid's sort order is not deterministic). --engine
    /// picks another engine, which goes on from the same state and history.
    /// Scene and physics options cannot be given with it. Timesteps in the
    /// new --out continue the run's count.
    #[arg(long, value_name = "FILE", conflicts_with = "init")]
    restart: Option<PathBuf>,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
struct VerifyArgs {
    /// What to verify instead of cross-engine agreement on a scene.
    #[command(subcommand)]
    what: Option<VerifyWhat>,

    /// Number of spheres N.
    #[arg(long, short = 'n', default_value_t = 4096)]
    spheres: u32,

    /// Number of steps.
    #[arg(long, short = 's', default_value_t = 100)]
    steps: u32,

    #[command(flatten)]
    out: OutArgs,

    // Last: its sections' help headings would take the options after it.
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Subcommand, Debug)]
enum VerifyWhat {
    /// The analytic DEM verification suite on every engine: Hertz impacts
    /// (Chung & Ooi 2011 tests 1–4), restitution, sliding to rolling,
    /// rolling and twisting resistance, the linear spring–dashpot. Writes
    /// physics.csv and physics.md; exits 1 if any quantity is outside its
    /// tolerance.
    Physics(physics::PhysicsArgs),
}

/// The scene and physics options given on `run`'s command line (not left
/// at their defaults), by long name: a restart refuses them.
fn given_scene_options(matches: &clap::ArgMatches) -> Vec<String> {
    use clap::CommandFactory;
    let Some(("run", m)) = matches.subcommand() else {
        return Vec::new();
    };
    let ids: Vec<String> = [
        SimArgs::augment_args(clap::Command::new("sim")),
        InitArgs::augment_args(clap::Command::new("init")),
    ]
    .iter()
    .flat_map(|c| {
        c.get_arguments()
            .map(|a| a.get_id().to_string())
            .collect::<Vec<_>>()
    })
    .chain(["spheres".to_string()])
    .collect();
    let cli = Cli::command();
    let run = cli.find_subcommand("run").expect("run is a subcommand");
    run.get_arguments()
        .filter(|a| {
            ids.iter().any(|id| a.get_id() == id.as_str())
                && m.value_source(a.get_id().as_str())
                    == Some(clap::parser::ValueSource::CommandLine)
        })
        .map(|a| a.get_long().unwrap_or(a.get_id().as_str()).to_string())
        .collect()
}

pub fn dispatch(cli: Cli, matches: &clap::ArgMatches) -> Result<(), Error> {
    match cli.command {
        Command::Run(mut a) if a.case.is_some() => {
            apply_case(&mut a, matches)?;
            dispatch(
                Cli {
                    command: Command::Run(a),
                },
                matches,
            )
        }
        Command::Run(a) if a.engine == EngineChoice::All => {
            if a.init.init.is_some() {
                return Err(Error::invalid(
                    "--engine all compares engines on a generated scene: --init needs one engine",
                ));
            }
            run::verify(&a.sim, &a.out, a.spheres, a.steps)
        }
        Command::Run(a) => {
            let ckpt = run::Checkpointing {
                path: a.checkpoint.checkpoint.as_deref(),
                every: a.checkpoint.checkpoint_every,
                restart: a.checkpoint.restart.as_deref(),
                given: given_scene_options(matches),
            };
            if ckpt.restart.is_some() && a.engine == EngineChoice::All {
                return Err(Error::invalid(
                    "--restart goes on with one engine: --engine all compares engines on a new scene",
                ));
            }
            if jostle::distributed::launched_by_mpi() {
                #[cfg(feature = "mpi")]
                return run_mpi::run(&a, &ckpt);
                #[cfg(not(feature = "mpi"))]
                return Err(Error::invalid(
                    "started by an MPI launcher (mpirun, srun), but this jostle was built \
                     without MPI, so every process would run the whole simulation alone: \
                     build it with `cargo build --release --features mpi` (scripts/setup.sh \
                     --mpi installs Open MPI)",
                ));
            }
            run::run(&a, &ckpt)
        }
        Command::Convert(a) => data::convert(&a),
        Command::Reference(a) => {
            use clap::CommandFactory;
            reference::write(Cli::command(), &a.docs)
        }
        Command::Verify(VerifyArgs {
            what: Some(VerifyWhat::Physics(p)),
            ..
        }) => physics::verify_physics(&p),
        Command::Verify(a) => run::verify(&a.sim, &a.out, a.spheres, a.steps),
        Command::Render(a) => render::render(&a),
        Command::Bench(b) => bench::bench(&b),
        Command::View(a) => view::view(&a),
        Command::Info(a) => match &a.file {
            Some(f) if a.case => info::case_of(f),
            Some(f) => info::file_info(f, a.format),
            None => info::info(),
        },
    }
}

pub(crate) use jostle::sim::settings::parse_range;

/// Reads `a`'s case file into it: the file's settings under the command
/// line's (an option given there wins), and its `[run]` keys where the
/// command line did not give the option.
fn apply_case(a: &mut RunArgs, matches: &clap::ArgMatches) -> Result<(), Error> {
    let Some(path) = a.case.take() else {
        return Ok(());
    };
    let case = jostle::sim::case::Case::read(&path)?;
    a.sim.settings = case.settings.over(&a.sim.settings)?;
    let given = |id: &str| {
        matches.subcommand().is_some_and(|(_, m)| {
            m.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
        })
    };
    let run = &case.settings.run;
    if let (false, Some(e)) = (given("engine"), &run.engine) {
        a.engine = EngineChoice::from_str(e, true).map_err(|_| {
            Error::invalid(format!(
                "{}: [run] engine = {e:?} is not one of auto, cpu-seq, cpu-grid, gpu-brute, \
                 gpu-grid, all",
                path.display()
            ))
        })?;
    }
    if let (false, Some(n)) = (given("spheres"), run.spheres) {
        a.spheres = n;
    }
    if let (false, Some(s)) = (given("steps"), run.steps) {
        a.steps = s;
    }
    if let (false, Some(f)) = (given("init"), &run.init) {
        a.init.init = Some(f.clone());
    }
    if let (false, Some(k)) = (given("init_frame"), run.init_frame) {
        a.init.init_frame = k;
    }
    if let (false, Some(o)) = (given("out"), &run.out) {
        a.out.out = o.clone();
    }
    if let (false, Some(k)) = (given("save_every"), run.save_every) {
        a.out.save_every = Some(k);
    }
    if let (false, Some(f)) = (given("wall_forces"), &run.wall_forces) {
        a.wall_forces = Some(f.clone());
    }
    if let (false, Some(k)) = (given("wall_forces_every"), run.wall_forces_every) {
        a.wall_forces_every = k;
    }
    if let (false, Some(f)) = (given("walls_out"), &run.walls_out) {
        a.walls_out = Some(f.clone());
    }
    if let (false, Some(f)) = (given("outlet_log"), &run.outlet_log) {
        a.outlet_log = Some(f.clone());
    }
    if let (false, Some(k)) = (given("outlet_every"), run.outlet_every) {
        a.outlet_every = k;
    }
    if let (false, Some(k)) = (given("thermo"), run.thermo) {
        a.thermo = Some(k);
    }
    if let (false, Some(f)) = (given("thermo_out"), &run.thermo_out) {
        a.thermo_out = Some(f.clone());
    }
    if let (false, Some(f)) = (given("contacts_out"), &run.contacts_out) {
        a.contacts_out = Some(f.clone());
    }
    if let (false, Some(k)) = (given("contacts_every"), run.contacts_every) {
        a.contacts_every = k;
    }
    if let (false, Some(c)) = (given("columns"), &run.columns) {
        a.columns = c.clone();
    }
    a.case_path = Some(path);
    Ok(())
}
