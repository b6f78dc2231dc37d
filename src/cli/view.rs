//! `jostle view`: the interactive viewer.

use clap::Args;
use jostle::Error;
use jostle::render::{ColorBy, Colormap, Pace, RenderMode, Style};
use jostle::viewer::{ViewerOptions, run};

use super::data::DataArgs;
use super::{EngineChoice, SimArgs};
use clap::ValueEnum;
use jostle::engines::EngineKind;
use jostle::viewer::FileSource;

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// Play back this particle file (LAMMPS dump, XYZ, PLY, VTK, VTU, PVD,
    /// CSV) instead of simulating: impostor spheres, a timeline (Space
    /// plays, ← → step), colour by any column, the box drawn.
    #[arg(value_name = "FILE")]
    file: Option<std::path::PathBuf>,

    /// Number of spheres N (changeable in the window).
    #[arg(long, short = 'n', default_value_t = 4096)]
    spheres: u32,

    /// Engine that simulates (changeable in the window).
    #[arg(long, short, value_enum, default_value_t = EngineChoice::Auto)]
    engine: EngineChoice,

    /// How spheres are drawn (M cycles in the window).
    #[arg(long, short, value_enum, default_value_t = RenderMode::Impostor)]
    mode: RenderMode,

    /// What colours a sphere. Simulations: own, collided, speed, height or
    /// collisions. Files: own (the file's colours, else one per type or
    /// species) or any numeric column (changeable in the window).
    #[arg(long, default_value = "own", value_name = "WHAT")]
    color_by: String,

    /// FILE: range mapped onto the colormap, as MIN,MAX (default: the
    /// column's range in the first frame).
    #[arg(long, value_name = "MIN,MAX", value_parser = super::parse_range, allow_hyphen_values = true)]
    range: Option<(f32, f32)>,

    /// FILE: playback speed, frames per second.
    #[arg(long, default_value_t = 10.0)]
    fps: f32,

    /// FILE: keep watching it for frames still being appended (a running
    /// LAMMPS job's dump, or `jostle run --save-every`); playing reaches
    /// each new frame as it is written.
    #[arg(long)]
    follow: bool,

    /// Colormap for --color-by speed, height or collisions.
    #[arg(long, value_enum, default_value_t = Colormap::Viridis)]
    colormap: Colormap,

    /// Simulation steps per drawn frame, 1 to 64 (the panel changes it).
    /// Default: 1 under `--response none`; under `dem`, --speed 0.25.
    #[arg(long, conflicts_with = "speed")]
    steps_per_frame: Option<u32>,

    /// Simulated seconds per second of wall time that the window aims at,
    /// as far as the engine allows (about 40 ms of simulation a frame at
    /// most; on a GPU engine one batch of 64 steps); shown beside the fps.
    /// Default under `--response dem`: 0.25, a quarter of real time, so a
    /// pile is seen falling.
    #[arg(long, value_name = "SIM_S_PER_S")]
    speed: Option<f64>,

    /// Start with vsync off (V toggles).
    #[arg(long)]
    no_vsync: bool,

    /// Window width, logical pixels.
    #[arg(long, default_value_t = 1280)]
    width: u32,

    /// Window height, logical pixels.
    #[arg(long, default_value_t = 720)]
    height: u32,

    /// Print a line to stdout when frames are drawn (the first, then every
    /// 60th), for scripts that wait for the window.
    #[arg(long)]
    announce_frames: bool,

    /// Write a CSV line twice a second to FILE: time, frame, window size,
    /// N, mode, the GPU memory in use (buffers and textures, from wgpu's
    /// counters) and the resident host memory, for watching a long session
    /// (or the viewer soak, scripts/viewer-soak.sh).
    #[arg(long, value_name = "FILE")]
    stats: Option<std::path::PathBuf>,

    #[command(flatten)]
    data: DataArgs,

    #[command(flatten)]
    sim: SimArgs,
}

pub fn view(args: &ViewArgs) -> Result<(), Error> {
    let params = args.sim.physics()?;
    let scene = args.sim.scene(args.spheres)?;
    if args.width == 0 || args.height == 0 {
        return Err(Error::invalid(format!(
            "window size {}×{}: both sides must be at least 1",
            args.width, args.height
        )));
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(Error::invalid(format!(
            "--fps {}: give a positive rate",
            args.fps
        )));
    }
    let pace = match (args.steps_per_frame, args.speed) {
        (Some(n), _) => Pace::StepsPerFrame(n),
        (None, Some(s)) => Pace::Speed(s),
        (None, None) => Pace::default_for(params.response() == jostle::sim::Response::Dem),
    };
    let pace = pace.check().map_err(|e| {
        Error::invalid(format!(
            "{e} (--steps-per-frame 1 to 64, or --speed above 0)"
        ))
    })?;
    let (file, color_by) = match &args.file {
        Some(path) => (
            Some(FileSource {
                path: path.clone(),
                format: args.data.format,
                style: args.data.style(&args.color_by, args.range)?,
                frame: args.data.frame,
                fps: args.fps,
                follow: args.follow,
                walls: args.data.wall_surfaces(path)?,
            }),
            ColorBy::Own,
        ),
        None => (
            None,
            ColorBy::from_str(&args.color_by, true).map_err(|_| {
                Error::invalid(format!(
                    "--color-by {:?}: a simulation is coloured by own, collided, speed, height \
                     or collisions (columns are for files)",
                    args.color_by
                ))
            })?,
        ),
    };
    let engine = match args.engine {
        EngineChoice::Auto => None,
        EngineChoice::CpuSeq => Some(EngineKind::CpuSeq),
        EngineChoice::CpuGrid => Some(EngineKind::CpuGrid),
        EngineChoice::GpuBrute => Some(EngineKind::GpuBrute),
        EngineChoice::GpuGrid => Some(EngineKind::GpuGrid),
        EngineChoice::All => {
            return Err(Error::invalid(
                "view runs one engine: choose one --engine, not all",
            ));
        }
    };
    let ground_height = params.ground_height;
    run(ViewerOptions {
        params,
        scene,
        engine,
        mode: args.mode,
        style: Style {
            color_by,
            colormap: args.colormap,
            ground_height,
            ..Style::default()
        },
        vsync: !args.no_vsync,
        pace,
        size: (args.width, args.height),
        announce_frames: args.announce_frames,
        file,
        stats: args.stats.clone(),
    })
}
