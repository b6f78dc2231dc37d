//! Particle files on the command line: `jostle convert`, and the options
//! `render FILE` and `view FILE` share.

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use jostle::Error;
use jostle::io::{Commit, Format, Trajectory, TrajectoryWriter, WriteOptions};
use jostle::render::data::{DataStyle, RadiusFrom, UpAxis};

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The file to read.
    input: PathBuf,

    /// The file to write (its extension picks the format).
    output: PathBuf,

    /// Format of the input when its extension does not say.
    #[arg(long, value_enum)]
    from: Option<Format>,

    /// Format of the output when its extension does not say.
    #[arg(long, value_enum)]
    to: Option<Format>,

    /// Convert only this frame (frames count from 0). Needed when a
    /// trajectory goes to a one-frame format (PLY, VTK, VTU, CSV).
    #[arg(long, value_name = "K")]
    frame: Option<usize>,

    /// Write PLY, VTK, VTU and VTP as ASCII text (default: binary).
    #[arg(long)]
    ascii: bool,

    /// LAMMPS dumps: start each frame with `ITEM: TIME` (its simulated
    /// time), as LAMMPS' `dump_modify time yes` does. Off by default:
    /// MDAnalysis cannot read dumps with that item.
    #[arg(long)]
    dump_time: bool,

    /// No progress bars.
    #[arg(long, short)]
    quiet: bool,
}

pub fn convert(args: &ConvertArgs) -> Result<(), Error> {
    let to = Format::for_output(&args.output, args.to)?;
    let same = |a: &std::path::Path, b: &std::path::Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
    if same(&args.input, &args.output) {
        return Err(Error::invalid(format!(
            "{} is both input and output: write to another file",
            args.input.display()
        )));
    }
    let input = Trajectory::open(&args.input, args.from)?;
    let total = input.wait_indexed(args.quiet);
    if let Some(p) = input.problem() {
        eprintln!("jostle: warning: {p}");
    }
    let frames: Vec<usize> = match args.frame {
        Some(k) if k >= total => {
            return Err(Error::invalid(format!(
                "{} has {total} frames: frame {k} does not exist (frames count from 0)",
                args.input.display()
            )));
        }
        Some(k) => vec![k],
        None => (0..total).collect(),
    };
    if frames.len() > 1 && !to.is_trajectory() {
        return Err(Error::invalid(format!(
            "{} has {} frames but a {} file holds one: choose one with --frame K, or write a \
             trajectory (.dump, .xyz or .pvd)",
            args.input.display(),
            frames.len(),
            to.name()
        )));
    }
    let mut writer = TrajectoryWriter::create(
        &args.output,
        Some(to),
        Commit::AtEnd,
        WriteOptions {
            ascii: args.ascii,
            dump_time: args.dump_time,
        },
    )?;
    let bar = if args.quiet || frames.len() < 2 {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(frames.len() as u64);
        b.set_style(
            ProgressStyle::with_template("converting [{bar:40}] {pos}/{len} frames, ~{eta} left")
                .expect("static template")
                .progress_chars("=> "),
        );
        b
    };
    let mut particles = 0;
    for &k in &frames {
        let frame = input.read(k)?;
        particles = particles.max(frame.len());
        writer.write(&frame)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let path = writer.finish()?;
    println!(
        "jostle convert: {} frame{} (up to {particles} particles) from {} to {}: {}",
        frames.len(),
        if frames.len() == 1 { "" } else { "s" },
        input.format().name(),
        to.name(),
        path.display()
    );
    if to == Format::Pvd {
        println!(
            "  frame files in {}",
            TrajectoryWriter::series_dir(&path).display()
        );
    }
    Ok(())
}

/// How `render FILE` and `view FILE` read and draw a file.
#[derive(Args, Debug, Clone)]
pub struct DataArgs {
    /// Format of FILE when its extension does not say.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub format: Option<Format>,

    /// The frame of FILE to draw first (frames count from 0).
    #[arg(long, default_value_t = 0, value_name = "K")]
    pub frame: usize,

    /// Sphere radii for FILE: a column's name, or a radius in the file's
    /// length unit. Default: the file's radius (or half its diameter)
    /// column, else a third of the mean particle spacing.
    #[arg(long, value_name = "COLUMN|R")]
    pub radius_from: Option<String>,

    /// Do not draw FILE's box (the box from the file, else the data's
    /// bounds).
    #[arg(long)]
    pub no_box: bool,

    /// Which of FILE's axes points up on screen (z for most DEM and MD
    /// codes, whose gravity is along −z).
    #[arg(long, value_enum, default_value_t = UpAxis::Y)]
    pub up: UpAxis,

    /// Draw these walls with FILE's spheres, half transparent: a .pvd
    /// series of surfaces (each frame gets the one nearest its time, else
    /// the one of its number) or one .vtp, as `run --walls-out` writes
    /// them. By default NAME-walls.pvd (or .vtp) beside FILE NAME.…, if
    /// there is one; `none` draws none.
    #[arg(long, value_name = "WALLS")]
    pub wall_surfaces: Option<PathBuf>,
}

impl DataArgs {
    /// The walls to draw with `file`: `--wall-surfaces` (`none` for none),
    /// else `NAME-walls.pvd` or `NAME-walls.vtp` beside it, if there is one.
    pub fn wall_surfaces(
        &self,
        file: &std::path::Path,
    ) -> Result<Option<jostle::io::vtk::SurfaceSeries>, Error> {
        let path = match &self.wall_surfaces {
            Some(p) if p == std::path::Path::new("none") => return Ok(None),
            Some(p) => p.clone(),
            None => {
                let stem = file.file_stem().unwrap_or_default().to_string_lossy();
                let beside = ["pvd", "vtp"]
                    .map(|ext| file.with_file_name(format!("{stem}-walls.{ext}")))
                    .into_iter()
                    .find(|p| p.is_file());
                let Some(p) = beside else { return Ok(None) };
                eprintln!(
                    "jostle: drawing the walls of {} (--wall-surfaces none leaves them out)",
                    p.display()
                );
                p
            }
        };
        if !path.exists() {
            return Err(Error::invalid(format!(
                "--wall-surfaces {}: no such file",
                path.display()
            )));
        }
        jostle::io::vtk::SurfaceSeries::open(&path).map(Some)
    }

    /// The draw style: colour column (`own` for none), range, radius, box.
    pub fn style(&self, color_by: &str, range: Option<(f32, f32)>) -> Result<DataStyle, Error> {
        let radius = match &self.radius_from {
            None => RadiusFrom::Auto,
            Some(s) => match s.parse::<f32>() {
                Ok(r) if r.is_finite() && r > 0.0 => RadiusFrom::Fixed(r),
                Ok(r) => {
                    return Err(Error::invalid(format!(
                        "--radius-from {r}: a radius must be positive"
                    )));
                }
                Err(_) => RadiusFrom::Column(s.clone()),
            },
        };
        Ok(DataStyle {
            color_by: (color_by != "own").then(|| color_by.to_string()),
            range,
            radius,
            draw_box: !self.no_box,
            up: self.up,
        })
    }
}
