//! `jostle view`: the interactive viewer.

use clap::Args;
use jostle::Error;
use jostle::render::{ColorBy, Colormap, RenderMode, Style};
use jostle::viewer::{ViewerOptions, run};

use super::{EngineChoice, SimArgs};
use jostle::engines::EngineKind;

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// Number of spheres N (changeable in the window).
    #[arg(long, short = 'n', default_value_t = 4096)]
    spheres: u32,

    /// Engine that simulates (changeable in the window).
    #[arg(long, short, value_enum, default_value_t = EngineChoice::Auto)]
    engine: EngineChoice,

    /// How spheres are drawn (M cycles in the window).
    #[arg(long, short, value_enum, default_value_t = RenderMode::Impostor)]
    mode: RenderMode,

    /// What colours a sphere.
    #[arg(long, value_enum, default_value_t = ColorBy::Own)]
    color_by: ColorBy,

    /// Colormap for --color-by speed, height or collisions.
    #[arg(long, value_enum, default_value_t = Colormap::Viridis)]
    colormap: Colormap,

    /// Simulation steps per drawn frame.
    #[arg(long, default_value_t = 1)]
    steps_per_frame: u32,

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

    #[command(flatten)]
    sim: SimArgs,
}

pub fn view(args: &ViewArgs) -> Result<(), Error> {
    let params = args.sim.params()?;
    let scene = args.sim.scene(args.spheres)?;
    if args.width == 0 || args.height == 0 {
        return Err(Error::invalid(format!(
            "window size {}×{}: both sides must be at least 1",
            args.width, args.height
        )));
    }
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
    run(ViewerOptions {
        params,
        scene,
        engine,
        mode: args.mode,
        style: Style {
            color_by: args.color_by,
            colormap: args.colormap,
            ground_height: params.ground_height,
            ..Style::default()
        },
        vsync: !args.no_vsync,
        steps_per_frame: args.steps_per_frame,
        size: (args.width, args.height),
        announce_frames: args.announce_frames,
    })
}
