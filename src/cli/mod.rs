//! Argument definitions and the subcommands.

mod bench;
mod common;
mod data;
mod info;
mod interrupt;
mod physics;
mod reference;
mod render;
mod run;
#[cfg(feature = "mpi")]
mod run_mpi;
mod view;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use jostle::Error;
use jostle::io::Format;
use jostle::sim::{
    DampingForm, DampingMode, NormalModel, Response, SceneKind, SceneSpec, Settings, SimParams,
    TangentialModel,
};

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

/// The scene and physics, shared by `run` and `verify`.
#[derive(Args, Debug, Clone)]
struct SimArgs {
    /// Start scene.
    #[arg(long, value_enum, default_value_t = SceneKind::Random)]
    scene: SceneKind,

    /// Side of the random scene's cube, in metres. Default: sized so the
    /// spheres fill 5% of it whatever N is. The paper kept a fixed box,
    /// so its colliding count grows with N.
    #[arg(long = "box", value_name = "METRES", allow_negative_numbers = true)]
    box_size: Option<f32>,

    /// Time step in seconds. Default 0.005 with `--response none`, 1e-4
    /// with `dem` (see --help of SimParams' dt rule: a tenth of the contact
    /// time; jostle warns above it).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f32>,

    /// Sphere–sphere response: `none` (the paper: detection only, ground
    /// bounce by restitution) or `dem` (spring–dashpot contact forces, so
    /// piles form).
    #[arg(long, value_enum, default_value_t = Response::None)]
    response: Response,

    /// `dem`: normal force model: `hooke` (linear spring --stiffness) or
    /// `hertz` (from --youngs and --poisson, LAMMPS `hertz/material`).
    #[arg(long = "normal", value_enum, default_value_t = NormalModel::Hooke)]
    normal_model: NormalModel,

    /// `dem`: tangential model: `viscous` (−γt·vt capped by friction,
    /// LAMMPS `linear_nohistory`) or `history` (a spring on the tangential
    /// displacement kept per contact: Cundall–Strack for hooke, Mindlin
    /// 8G*a for hertz; rescaled to the Coulomb limit on slip).
    #[arg(long = "tangential", value_enum, default_value_t = TangentialModel::Viscous)]
    tangential_model: TangentialModel,

    /// `dem`: normal stiffness k, N/m (hooke).
    #[arg(long, default_value_t = SimParams::default().stiffness, allow_negative_numbers = true)]
    stiffness: f32,

    /// `dem` + hooke + history: tangential stiffness kt, N/m. Default
    /// 2/7 of --stiffness (LAMMPS `gran/hooke/history` with kt NULL).
    #[arg(long, allow_negative_numbers = true)]
    tangential_stiffness: Option<f32>,

    /// `dem` + hertz: Young's modulus E, Pa (walls are rigid).
    #[arg(long, default_value_t = SimParams::default().youngs, allow_negative_numbers = true)]
    youngs: f32,

    /// `dem` + hertz: Poisson's ratio ν, in (−1, 0.5).
    #[arg(long, default_value_t = SimParams::default().poisson, allow_negative_numbers = true)]
    poisson: f32,

    /// `dem`: normal damping γn, in the --damping-form's unit (default
    /// N·s/m). Default 2.
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "restitution_coeff"
    )]
    damping: Option<f32>,

    /// `dem`: tangential damping γt, in the --damping-form's unit (default
    /// N·s/m). Default 1.
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "restitution_coeff"
    )]
    tangential_damping: Option<f32>,

    /// `dem`: what --damping and --tangential-damping hold: `absolute`
    /// (N·s/m), `per-mass` (1/s, times the contact's effective mass:
    /// LAMMPS' gamma_n and gamma_t), or `ratio` (ζ: γ = 2ζ√(k·m*)).
    #[arg(long, value_enum, default_value_t = DampingForm::Absolute)]
    damping_form: DampingForm,

    /// `dem`: when the normal dashpot acts: `closing` (only while the
    /// contact closes, so it never pulls), `always` (LAMMPS' default; may
    /// pull as the spheres part), `no-tension` (always, the normal force
    /// clamped at ≥ 0: LAMMPS `limit_damping`).
    #[arg(long, value_enum, default_value_t = DampingMode::Closing)]
    damping_mode: DampingMode,

    /// `dem`: coefficient of restitution e ∈ [0, 1] of a normal impact,
    /// instead of --damping: jostle finds the dashpot ratio ζ whose contact
    /// rebounds with exactly e for the chosen --normal model and
    /// --damping-mode (by integrating the contact, so it also holds for
    /// Hertz, where the usual ln e formula misses), and uses the same ζ
    /// tangentially.
    #[arg(long, allow_negative_numbers = true)]
    restitution_coeff: Option<f32>,

    /// `dem`: rolling friction μr ≥ 0: a torque opposing relative rolling,
    /// capped at μr·R*·|Fn| (spring–dashpot–slider, EPSD stiffness).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rolling_friction: f32,

    /// `dem`: rolling spring stiffness, N/m; 0 takes the EPSD value
    /// 2.25·μr²·kn.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rolling_stiffness: f32,

    /// `dem`: rolling dashpot, N·s/m.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rolling_damping: f32,

    /// `dem`: twisting friction μtw ≥ 0: a torque about the contact normal
    /// opposing relative spin about it, capped at μtw·a·|Fn| (a the contact
    /// radius; spring–dashpot–slider, LAMMPS `twisting sds`; Marshall's
    /// model is μtw = 2/3·μ with the default stiffness and damping).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    twisting_friction: f32,

    /// `dem`: twisting spring stiffness, N·m/rad; 0 takes Marshall's
    /// 0.5·kt·a².
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    twisting_stiffness: f32,

    /// `dem`: twisting dashpot, N·m·s/rad; 0 takes Marshall's 0.5·γt·a².
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    twisting_damping: f32,

    /// `dem`: periodic horizontal axes, `x`, `z` or `x,z`: positions wrap
    /// into the --domain, contacts use the minimum image, walls along
    /// those axes are off.
    #[arg(long, value_enum, value_delimiter = ',', requires = "domain")]
    periodic: Vec<Axis>,

    /// Lengths of the periodic domain, `L` (both axes) or `Lx,Lz`, metres,
    /// centred on the origin; each at least two diameters.
    #[arg(long, value_name = "LX,LZ", value_parser = parse_domain, requires = "periodic")]
    domain: Option<[f32; 2]>,

    /// `dem` with history: contacts each sphere's table holds (a sphere
    /// touching more stops the run with an error naming it). Default 16,
    /// or with --radius-range enough for the size ratio (12·((q+1)/2)² + 4).
    #[arg(long)]
    contact_slots: Option<u32>,

    /// `--scene pour`: spheres inserted per second (default: N a second).
    #[arg(long, allow_negative_numbers = true)]
    pour_rate: Option<f32>,

    /// `--scene pour`: width (x and z) of the insertion region, metres
    /// (default 10 largest diameters; the whole domain along periodic
    /// axes). It sits 20 radii above the ground, 10 radii deep.
    #[arg(long, allow_negative_numbers = true)]
    pour_width: Option<f32>,

    /// Polydisperse built-in scenes: radii uniform in [MIN, MAX] metres
    /// (instead of --radius); masses follow from --density.
    #[arg(long, value_name = "MIN,MAX", value_parser = parse_range)]
    radius_range: Option<(f32, f32)>,

    /// `dem`: Coulomb friction coefficient.
    #[arg(long, default_value_t = SimParams::default().friction, allow_negative_numbers = true)]
    friction: f32,

    /// Density giving the spheres their mass, kg/m³.
    #[arg(long, default_value_t = SimParams::default().density, allow_negative_numbers = true)]
    density: f32,

    /// `dem`: box walls at |x| = |z| = L metres (0: open sides).
    #[arg(
        long = "walls",
        value_name = "L",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    wall_half_extent: f32,

    /// Make a `dem` dt above the stability bound an error, not a warning.
    #[arg(long)]
    strict: bool,

    /// Radius of every sphere in metres.
    #[arg(long, default_value_t = SimParams::default().radius, allow_negative_numbers = true)]
    radius: f32,

    /// Restitution of the ground bounce, in [0, 1].
    #[arg(long, default_value_t = SimParams::default().restitution, allow_negative_numbers = true)]
    restitution: f32,

    /// Gravity vector in m/s², as X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", default_value = "0,-9.81,0", value_parser = parse_vec3,
          allow_hyphen_values = true)]
    gravity: [f32; 3],

    /// Height of the ground plane y = h, in metres.
    #[arg(long = "ground", default_value_t = SimParams::default().ground_height,
          allow_negative_numbers = true, value_name = "H")]
    ground_height: f32,

    /// Invocations per workgroup on the GPU (a power of two up to the
    /// adapter's limit, see `jostle info`); also how `aligned` groups
    /// its spheres.
    #[arg(long, short = 'w', default_value_t = SimParams::default().workgroup_size)]
    workgroup_size: u32,

    /// Seed of the scene generator: the same seed gives the same scene.
    #[arg(long, default_value_t = SimParams::default().seed)]
    seed: u32,
}

impl SimArgs {
    /// The options as the library's [`Settings`] (which fills in the
    /// defaults and checks them, for the CLI and Python alike).
    fn settings(&self) -> Settings {
        Settings {
            scene: self.scene,
            box_size: self.box_size,
            dt: self.dt,
            response: self.response,
            normal_model: self.normal_model,
            tangential_model: self.tangential_model,
            stiffness: self.stiffness,
            tangential_stiffness: self.tangential_stiffness,
            youngs: self.youngs,
            poisson: self.poisson,
            damping: self.damping,
            tangential_damping: self.tangential_damping,
            damping_form: self.damping_form,
            damping_mode: self.damping_mode,
            restitution_coeff: self.restitution_coeff,
            rolling_friction: self.rolling_friction,
            rolling_stiffness: self.rolling_stiffness,
            rolling_damping: self.rolling_damping,
            twisting_friction: self.twisting_friction,
            twisting_stiffness: self.twisting_stiffness,
            twisting_damping: self.twisting_damping,
            periodic: self.periodic.iter().map(|a| a.bit()).fold(0, |m, b| m | b),
            domain: self.domain,
            contact_slots: self.contact_slots,
            pour_rate: self.pour_rate,
            pour_width: self.pour_width,
            radius_range: self.radius_range,
            friction: self.friction,
            density: self.density,
            wall_half_extent: self.wall_half_extent,
            strict: self.strict,
            radius: self.radius,
            restitution: self.restitution,
            gravity: self.gravity,
            ground_height: self.ground_height,
            workgroup_size: self.workgroup_size,
            seed: self.seed,
        }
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

#[derive(Args, Debug)]
struct RunArgs {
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
    sim: SimArgs,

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
    sim: SimArgs,

    #[command(flatten)]
    out: OutArgs,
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
            Some(f) => info::file_info(f, a.format),
            None => info::info(),
        },
    }
}

/// Parses comma-separated numbers.
fn parse_numbers(s: &str) -> Result<Vec<f32>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .map_err(|_| format!("{x:?} is not a number"))
        })
        .collect()
}

/// Parses `X,Y,Z` (three numbers; non-finite ones are caught later by
/// `SimParams::validate`, which names the field).
fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let v = parse_numbers(s)?;
    <[f32; 3]>::try_from(v.as_slice())
        .map_err(|_| format!("give three numbers X,Y,Z, not {}", v.len()))
}

/// A horizontal axis that can be periodic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Axis {
    X,
    Z,
}

impl Axis {
    fn bit(self) -> u32 {
        match self {
            Axis::X => jostle::sim::PERIODIC_X,
            Axis::Z => jostle::sim::PERIODIC_Z,
        }
    }
}

/// Parses `L` or `LX,LZ`.
fn parse_domain(s: &str) -> Result<[f32; 2], String> {
    let v = parse_numbers(s)?;
    match v.as_slice() {
        [l] => Ok([*l, *l]),
        [lx, lz] => Ok([*lx, *lz]),
        _ => Err(format!("give L or LX,LZ, not {} numbers", v.len())),
    }
}

/// Parses `MIN,MAX`.
fn parse_range(s: &str) -> Result<(f32, f32), String> {
    match parse_vec3(&format!("{s},0"))? {
        [lo, hi, _] => Ok((lo, hi)),
    }
}
