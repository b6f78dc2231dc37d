//! `jostle render`: simulate, then draw offscreen to PNG files (and an MP4
//! through ffmpeg when it is installed).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use clap::Args;
use jostle::Error;
use jostle::gpu::GpuContext;
use jostle::render::{
    ColorBy, Colormap, MeshResolution, OFFSCREEN_FORMAT, OVERLAY_FORMAT, OffscreenTarget,
    OrbitCamera, Overlay, RenderMode, Renderer, Snapshot, SnapshotView, Style, UploadedSpheres,
    aim, draw_to_image, framing, save_png,
};

use super::common::{choose_engine, drive, final_state};
use super::data::DataArgs;
use super::{EngineChoice, SimArgs};
use clap::ValueEnum;
use jostle::io::Trajectory;
use jostle::render::data;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Draw this particle file (LAMMPS dump, XYZ, PLY, VTK, VTU, PVD, CSV)
    /// instead of simulating: frame --frame, or --frames / --all-frames of
    /// a trajectory as an image sequence.
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,

    /// Number of spheres N.
    #[arg(long, short = 'n', default_value_t = 4096)]
    spheres: u32,

    /// Steps to simulate before the first frame (0 draws the start state).
    #[arg(long, short = 's', default_value_t = 100)]
    steps: u32,

    /// Engine that simulates.
    #[arg(long, short, value_enum, default_value_t = EngineChoice::Auto)]
    engine: EngineChoice,

    /// How spheres are drawn.
    #[arg(long, short, value_enum, default_value_t = RenderMode::Impostor)]
    mode: RenderMode,

    /// Image width, pixels.
    #[arg(long, default_value_t = 1280)]
    width: u32,

    /// Image height, pixels.
    #[arg(long, default_value_t = 720)]
    height: u32,

    /// What colours a sphere. Simulations: own, collided, speed, height or
    /// collisions. Files: own (the file's colours, else one per type or
    /// species) or any numeric column (x, speed, c_pe, …).
    #[arg(long, default_value = "own", value_name = "WHAT")]
    color_by: String,

    /// Colormap for --color-by speed, height or collisions.
    #[arg(long, value_enum, default_value_t = Colormap::Viridis)]
    colormap: Colormap,

    /// Range mapped onto the colormap, as MIN,MAX. Default: the
    /// attribute's range in the first frame, kept for the whole sequence.
    #[arg(long, value_name = "MIN,MAX", value_parser = super::parse_range, allow_hyphen_values = true)]
    range: Option<(f32, f32)>,

    /// Side of a sprite in `points` mode, pixels.
    #[arg(long, default_value_t = 3.0)]
    point_size: f32,

    /// Sphere mesh slices (around) for `instanced` and `per-draw`; the
    /// default 8 × 6 is the paper's 240-vertex, 80-triangle mesh.
    #[arg(long, default_value_t = MeshResolution::default().slices)]
    mesh_slices: u32,

    /// Sphere mesh stacks (pole to pole).
    #[arg(long, default_value_t = MeshResolution::default().stacks)]
    mesh_stacks: u32,

    /// Camera direction around the vertical axis, degrees. Default 34.
    #[arg(long, allow_negative_numbers = true)]
    yaw: Option<f32>,

    /// Zoom in by this factor from the framing of everything (e.g. 3 to
    /// look at a heap when a few spheres bounced far off).
    #[arg(long)]
    zoom: Option<f32>,

    /// Camera elevation above the horizon, degrees. Default 26.
    #[arg(long, allow_negative_numbers = true)]
    pitch: Option<f32>,

    /// Number of frames. With more than one, `--out x.png` becomes
    /// x_0000.png, x_0001.png, …
    #[arg(long, default_value_t = 1)]
    frames: u32,

    /// Steps between frames (default 10); for FILE, frames between images
    /// (default 1).
    #[arg(long)]
    every: Option<u32>,

    /// FILE: one image for every frame from --frame on (every --every).
    #[arg(long)]
    all_frames: bool,

    /// Also encode the frames as this MP4 (needs ffmpeg; without it the
    /// PNGs are still written and jostle says so).
    #[arg(long, value_name = "FILE")]
    mp4: Option<PathBuf>,

    /// The PNG to write (atomically; the folder must exist).
    #[arg(long, short, default_value = "jostle.png")]
    out: PathBuf,

    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,

    #[command(flatten)]
    data: DataArgs,

    #[command(flatten)]
    sim: SimArgs,
}

/// File name of frame `k` of `frames`.
fn frame_path(out: &Path, k: u32, frames: u32) -> PathBuf {
    if frames == 1 {
        return out.to_path_buf();
    }
    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
    let ext = out
        .extension()
        .map_or("png".into(), |e| e.to_string_lossy());
    out.with_file_name(format!("{stem}_{k:04}.{ext}"))
}

fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

pub fn render(args: &RenderArgs) -> Result<(), Error> {
    let params = args.sim.params()?;
    let spec = args.sim.scene(args.spheres)?;
    let every = args
        .every
        .unwrap_or(if args.file.is_some() { 1 } else { 10 });
    if args.frames == 0 {
        return Err(Error::invalid("--frames 0: give at least one frame"));
    }
    if args.frames > 1 && every == 0 {
        return Err(Error::invalid(
            "--every 0 would draw the same state every frame: give 1 or more",
        ));
    }
    if !(args.point_size.is_finite() && args.point_size > 0.0) {
        return Err(Error::invalid(format!(
            "--point-size {} must be positive",
            args.point_size
        )));
    }
    if args.engine == EngineChoice::All {
        return Err(Error::invalid(
            "render draws one engine's state: choose one --engine, not all",
        ));
    }
    if let Some((lo, hi)) = args.range
        && !(lo.is_finite() && hi.is_finite() && lo < hi)
    {
        return Err(Error::invalid(format!(
            "--range {lo},{hi}: give finite MIN < MAX"
        )));
    }
    if let Some(file) = &args.file {
        return render_file(args, file, every);
    }
    if args.all_frames {
        return Err(Error::invalid(
            "--all-frames draws the frames of a FILE: give one",
        ));
    }
    let color_by = ColorBy::from_str(&args.color_by, true).map_err(|_| {
        Error::invalid(format!(
            "--color-by {:?}: a simulation is coloured by own, collided, speed, height or \
             collisions (columns are for files)",
            args.color_by
        ))
    })?;
    let mp4 = check_outputs(args, args.frames)?;
    let gpu = Arc::new(
        GpuContext::new().map_err(|e| Error::NoGpu(format!("render needs a GPU adapter: {e}")))?,
    );
    let choice = choose_engine(args.engine, Some(gpu.clone()))?;
    if let Some(note) = &choice.note {
        eprintln!("jostle: note: {note}");
    }
    choice.kind.check(Some(&gpu), &params, args.spheres)?;
    let mesh = MeshResolution {
        slices: args.mesh_slices,
        stacks: args.mesh_stacks,
    };
    let mut snapshot = Snapshot::new(&gpu, mesh)?;

    let (mut engine, _start) = choice.kind.build_scene(Some(&gpu), params, &spec)?;
    if args.steps > 0 {
        drive(engine.as_mut(), args.steps, args.quiet)?;
    }
    let mut view: Option<SnapshotView> = None;
    let mut written = Vec::new();
    for k in 0..args.frames {
        if k > 0 {
            drive(engine.as_mut(), every, true)?;
        }
        let state = final_state(engine.as_mut(), u64::from(args.steps + k * every))?;
        // The camera and colour range of the first frame hold for all.
        let view = *view.get_or_insert_with(|| SnapshotView {
            mode: args.mode,
            style: Style {
                color_by,
                colormap: args.colormap,
                point_size: args.point_size,
                ground_height: params.ground_height,
                range: args.range.unwrap_or_else(|| color_by.range_of(&state)),
                ..Style::default()
            },
            camera: framing(&params, &state, None, args.yaw, args.pitch, args.zoom),
            size: (args.width, args.height),
            legend: true,
        });
        let on_gpu = engine.gpu().map(|g| g.state_buffers());
        let image = snapshot.draw(&gpu, &params, &state, on_gpu, None, &view)?;
        let path = frame_path(&args.out, k, args.frames);
        save_png(&image, &path)?;
        written.push(path);
    }
    println!(
        "jostle render: {} spheres, {} mode, {}×{}, {} after {} steps on {}",
        args.spheres,
        args.mode.name(),
        args.width,
        args.height,
        if args.frames == 1 {
            "1 frame".to_string()
        } else {
            format!("{} frames every {every} steps", args.frames)
        },
        args.steps,
        engine.name()
    );
    if gpu.is_software() {
        println!(
            "  drawn on {} (a software adapter: on the CPU)",
            gpu.describe()
        );
    }
    match written.as_slice() {
        [one] => println!("  wrote {}", one.display()),
        [first, .., last] => println!("  wrote {} … {}", first.display(), last.display()),
        [] => {}
    }
    if let Some(mp4) = mp4 {
        encode_mp4(&args.out, args.frames, mp4)?;
        println!("  wrote {}", mp4.display());
    }
    Ok(())
}

/// Checks every output can be written before any work; returns the MP4
/// to encode, if ffmpeg is there to make it.
fn check_outputs(args: &RenderArgs, frames: u32) -> Result<Option<&PathBuf>, Error> {
    // Every frame goes in the same folder: the first and the last name
    // say whether it is writable.
    for k in [0, frames - 1] {
        drop(jostle::io::temp_beside(&frame_path(&args.out, k, frames))?);
    }
    // A PNG of these scenes takes at least about a tenth of a byte per
    // pixel: refuse a sequence that cannot fit the disk before drawing it.
    let need = u64::from(frames) * u64::from(args.width) * u64::from(args.height) / 10;
    let dir = jostle::io::folder_of(&args.out);
    if let Some(free) = jostle::resources::free_disk(&dir)
        && need > free
    {
        return Err(Error::invalid(format!(
            "{frames} frames of {}×{} would take at least {}, and the disk holding {} has {} \
             free: draw fewer frames (--frames, --every) or smaller ones, or write elsewhere",
            args.width,
            args.height,
            jostle::resources::human_bytes(need),
            dir.display(),
            jostle::resources::human_bytes(free)
        )));
    }
    let mp4 = match &args.mp4 {
        Some(path) => {
            drop(jostle::io::temp_beside(path)?);
            if ffmpeg_available() {
                Some(path)
            } else {
                eprintln!(
                    "jostle: note: ffmpeg is not installed, so no MP4 is made (the PNG frames \
                     are still written); install it with `apt-get install ffmpeg`"
                );
                None
            }
        }
        None => None,
    };

    Ok(mp4)
}

/// `render FILE`: frames of a particle file, drawn as they are.
fn render_file(args: &RenderArgs, file: &Path, every: u32) -> Result<(), Error> {
    let style_in = args.data.style(&args.color_by, args.range)?;
    let trajectory = Trajectory::open(file, args.data.format)?;
    let first = args.data.frame;
    let indices: Vec<usize> = if args.all_frames {
        let total = trajectory.wait_indexed(args.quiet);
        if first >= total {
            return Err(Error::invalid(format!(
                "{} has {total} frames: --frame {first} does not exist (frames count from 0)",
                file.display()
            )));
        }
        (first..total).step_by(every.max(1) as usize).collect()
    } else {
        (0..args.frames as usize)
            .map(|i| first + i * every as usize)
            .collect()
    };
    if let Some(p) = trajectory.problem() {
        eprintln!("jostle: warning: {p}");
    }
    let count = indices.len() as u32;
    let mut walls = args.data.wall_surfaces(file)?;
    let mp4 = check_outputs(args, count)?;
    let gpu =
        GpuContext::new().map_err(|e| Error::NoGpu(format!("render needs a GPU adapter: {e}")))?;
    let mesh = MeshResolution {
        slices: args.mesh_slices,
        stacks: args.mesh_stacks,
    };
    let mut renderer = Renderer::new(&gpu, OFFSCREEN_FORMAT, mesh)?;
    let target = OffscreenTarget::new(&gpu, args.width, args.height)?;
    let mut overlay = Overlay::new(&gpu, OVERLAY_FORMAT);
    let base = Style {
        colormap: args.colormap,
        point_size: args.point_size,
        ..Style::default()
    };
    let mut data_style = style_in;
    let mut camera = None;
    let mut uploaded: Option<UploadedSpheres> = None;
    let mut written = Vec::new();
    let bar = if args.quiet || count < 2 {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(u64::from(count));
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "drawing [{bar:40}] {pos}/{len} frames, ~{eta} left",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b
    };
    let mut particles = 0;
    for (i, &k) in indices.iter().enumerate() {
        let frame = trajectory.read(k)?;
        let (state, style) = data::spheres(&frame, &data_style, &base)?;
        particles = particles.max(state.len());
        // The colour range of the first frame holds for the whole sequence.
        data_style.range = data_style.range.or(Some(style.range));
        UploadedSpheres::check_fits(&gpu, state.len())?;
        match &mut uploaded {
            Some(u) if u.capacity() >= state.len() => u.update(&gpu, &state),
            _ => uploaded = Some(UploadedSpheres::new(&gpu, &state)),
        }
        renderer.set_lines(
            &gpu,
            data_style
                .draw_box
                .then(|| data::box_edges(&frame, data_style.up))
                .as_deref(),
        );
        let surface = match &mut walls {
            Some(w) => Some(data::surface_to_world(
                w.surface_for(k, frame.time)?,
                data_style.up,
            )),
            None => None,
        };
        renderer.set_walls(&gpu, surface.as_ref());
        let camera = *camera.get_or_insert_with(|| {
            let (mut lo, mut hi) = data::bounds(&frame, &state, data_style.up);
            // The walls are framed too (a drum, not only its bed).
            for p in surface.iter().flat_map(|s| &s.points) {
                (lo, hi) = (lo.min(*p), hi.max(*p));
            }
            aim(
                OrbitCamera::framing(lo, hi),
                args.yaw,
                args.pitch,
                args.zoom,
            )
        });
        let title = data_style.color_by.clone().unwrap_or_default();
        let image = draw_to_image(
            &gpu,
            &mut renderer,
            Some(&mut overlay),
            &target,
            &camera,
            &style,
            args.mode,
            &uploaded.as_ref().expect("just set").buffers(),
            Some(&state),
            Some(&title),
        )?;
        let path = frame_path(&args.out, i as u32, count);
        save_png(&image, &path)?;
        written.push(path);
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "jostle render: {} ({}), {} frame{} from {first}, up to {particles} particles, {} mode, {}×{}",
        file.display(),
        trajectory.format().name(),
        count,
        if count == 1 { "" } else { "s" },
        args.mode.name(),
        args.width,
        args.height
    );
    match written.as_slice() {
        [one] => println!("  wrote {}", one.display()),
        [first, .., last] => println!("  wrote {} … {}", first.display(), last.display()),
        [] => {}
    }
    if let Some(mp4) = mp4 {
        encode_mp4(&args.out, count, mp4)?;
        println!("  wrote {}", mp4.display());
    }
    Ok(())
}

/// Encodes the frames with ffmpeg into a temporary file, renamed into place.
fn encode_mp4(out: &Path, frames: u32, mp4: &Path) -> Result<(), Error> {
    let temp = jostle::io::temp_beside(mp4)?;
    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
    let ext = out
        .extension()
        .map_or("png".into(), |e| e.to_string_lossy());
    let pattern = if frames == 1 {
        out.to_path_buf()
    } else {
        out.with_file_name(format!("{stem}_%04d.{ext}"))
    };
    let status = Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate", "30", "-i"])
        .arg(&pattern)
        .args([
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-f",
            "mp4",
        ])
        .arg(temp.path())
        .status()
        .map_err(|source| Error::Io {
            path: mp4.to_path_buf(),
            source,
        })?;
    if !status.success() {
        return Err(Error::Io {
            path: mp4.to_path_buf(),
            source: std::io::Error::other(format!(
                "ffmpeg failed ({status}); the PNG frames are kept"
            )),
        });
    }
    jostle::io::persist(temp, mp4)
}
