//! Argument definitions and the subcommands.

mod bench;
mod common;
mod info;
mod render;
mod run;
mod view;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use jostle::Error;
use jostle::sim::{SceneKind, SceneSpec, SimParams};

/// jostle: spheres under gravity, bouncing on the ground and colliding,
/// simulated on the CPU and on the GPU (wgpu compute shaders).
///
/// Exit codes: 0 success, 1 run-time failure (or engines that disagree),
/// 2 invalid input, 3 no usable GPU adapter.
#[derive(Parser, Debug)]
#[command(version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a scene and print a summary; writes the final state as CSV.
    ///
    /// With no options: the `random` scene, 16384 spheres, 200 steps, on
    /// the best engine available. `--engine all` runs every engine on the
    /// same scene and checks that they agree (as `jostle verify` does).
    Run(RunArgs),
    /// Run every engine on the same scene and check that they agree: the
    /// same colliding spheres each step, positions within tolerance.
    ///
    /// Defaults to a smaller job than `run` (4096 spheres, 100 steps),
    /// since the sequential reference is O(N²).
    Verify(VerifyArgs),
    /// List the GPU adapters wgpu finds, the one jostle would choose, and
    /// the limits that bound N and the workgroup size.
    Info,
    /// Simulate a scene and draw it offscreen to a PNG (or an image
    /// sequence, and an MP4 through ffmpeg). Works headless.
    Render(render::RenderArgs),
    /// Open a window that simulates and draws live: orbit, zoom and pan with
    /// the mouse; Space pause, S step, R reset, M render mode, V vsync, Esc
    /// quit; a panel with fps, stage times and colliding spheres.
    View(view::ViewArgs),
    /// Benchmarks: print a table, write a CSV.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Which engine `run` uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EngineChoice {
    /// gpu-brute on a hardware GPU; cpu-seq when there is no adapter or
    /// only a software one (lavapipe runs compute shaders on the CPU,
    /// slower than the native loop).
    Auto,
    /// The sequential CPU reference.
    CpuSeq,
    /// Brute force in compute shaders, tiled through workgroup memory.
    GpuBrute,
    /// Every engine on the same scene, checked against each other.
    All,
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

    /// Time step in seconds.
    #[arg(long, default_value_t = SimParams::default().dt, allow_negative_numbers = true)]
    dt: f32,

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
    fn params(&self) -> Result<SimParams, Error> {
        let params = SimParams {
            gravity: self.gravity,
            dt: self.dt,
            ground_height: self.ground_height,
            restitution: self.restitution,
            radius: self.radius,
            workgroup_size: self.workgroup_size,
            seed: self.seed,
            ..SimParams::default()
        };
        params.validate()?;
        Ok(params)
    }

    fn scene(&self, count: u32) -> Result<SceneSpec, Error> {
        let spec = SceneSpec {
            box_size: self.box_size,
            ..SceneSpec::new(self.scene, count)
        };
        spec.validate()?;
        Ok(spec)
    }
}

/// Where the final state goes.
#[derive(Args, Debug, Clone)]
struct OutArgs {
    /// Where to write the final state (CSV: x,y,z,r,vx,vy,vz,collided).
    /// Written atomically; the folder must exist.
    #[arg(long, short, default_value = "jostle-final-state.csv")]
    out: PathBuf,

    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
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
    out: OutArgs,
}

#[derive(Args, Debug)]
struct VerifyArgs {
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

pub fn dispatch(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Run(a) if a.engine == EngineChoice::All => {
            run::verify(&a.sim, &a.out, a.spheres, a.steps)
        }
        Command::Run(a) => run::run(&a.sim, &a.out, a.spheres, a.steps, a.engine),
        Command::Verify(a) => run::verify(&a.sim, &a.out, a.spheres, a.steps),
        Command::Render(a) => render::render(&a),
        Command::Bench(b) => bench::bench(&b),
        Command::View(a) => view::view(&a),
        Command::Info => info::info(),
    }
}

/// Parses `X,Y,Z` (three numbers; non-finite ones are caught later by
/// `SimParams::validate`, which names the field).
fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .map_err(|_| format!("{x:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    <[f32; 3]>::try_from(v.as_slice())
        .map_err(|_| format!("give three numbers X,Y,Z, not {}", v.len()))
}

/// Parses `MIN,MAX`.
fn parse_range(s: &str) -> Result<(f32, f32), String> {
    match parse_vec3(&format!("{s},0"))? {
        [lo, hi, _] => Ok((lo, hi)),
    }
}
