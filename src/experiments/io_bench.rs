//! `jostle bench io`: read and write throughput per format, the time to
//! index a multi-GB trajectory (and to show its first frame), and the
//! viewer's frame time for large impostor data sets.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::Error;
use crate::gpu::GpuContext;
use crate::io::{Attribute, Commit, Format, Frame, Trajectory, TrajectoryWriter, Values};
use crate::render::data::{self, DataStyle};
use crate::render::{
    OFFSCREEN_FORMAT, OffscreenTarget, OrbitCamera, RenderMode, Renderer, Style, UploadedSpheres,
};
use crate::sim::summary::median;

/// What to measure.
#[derive(Clone, Debug)]
pub struct IoBenchConfig {
    /// Particles per file for the read/write rows.
    pub particles: usize,
    /// Formats timed.
    pub formats: Vec<Format>,
    /// Size of the trajectory made for the index rows, bytes.
    pub index_bytes: u64,
    /// Particle counts drawn for the viewer rows (empty: none).
    pub view_counts: Vec<usize>,
    pub width: u32,
    pub height: u32,
    /// Frames timed per viewer row (after one warm-up frame).
    pub frames: u32,
}

impl IoBenchConfig {
    /// 1 M particles in every format, a 2 GiB LAMMPS trajectory, the viewer
    /// at 1 M and 10 M spheres, 1280×720, 3 frames.
    pub fn standard() -> Self {
        IoBenchConfig {
            particles: 1_000_000,
            formats: Format::ALL.to_vec(),
            index_bytes: 2 << 30,
            view_counts: vec![1_000_000, 10_000_000],
            width: 1280,
            height: 720,
            frames: 3,
        }
    }

    /// Small enough for CI: 20 000 particles, a 24 MB trajectory, the
    /// viewer at 20 000 spheres, 320×240, one frame.
    pub fn quick() -> Self {
        IoBenchConfig {
            particles: 20_000,
            formats: Format::ALL.to_vec(),
            index_bytes: 24 << 20,
            view_counts: vec![20_000],
            width: 320,
            height: 240,
            frames: 1,
        }
    }
}

/// One measurement.
#[derive(Clone, Debug)]
pub struct IoRow {
    /// `write`, `read`, `first-frame`, `index` or `view`.
    pub what: &'static str,
    pub format: String,
    pub particles: usize,
    pub frames: usize,
    pub bytes: u64,
    pub seconds: f64,
    pub note: String,
}

impl IoRow {
    pub fn particles_per_s(&self) -> f64 {
        (self.particles * self.frames.max(1)) as f64 / self.seconds.max(1e-12)
    }

    pub fn mb_per_s(&self) -> f64 {
        self.bytes as f64 / 1e6 / self.seconds.max(1e-12)
    }
}

/// A frame like a DEM code's dump: ids, types, radii, velocities and one
/// per-particle scalar, on a jittered lattice.
pub fn bench_frame(n: usize) -> Frame {
    let side = (n as f64).cbrt().ceil().max(1.0) as usize;
    let jitter = |i: usize, k: u64| ((i as u64 * 2_654_435_761 + k * 40_503) % 1000) as f64 * 1e-4;
    let positions = (0..n)
        .map(|i| {
            let (x, y, z) = (i % side, i / side % side, i / (side * side));
            [
                x as f64 * 0.2 + jitter(i, 1),
                y as f64 * 0.2 + jitter(i, 2),
                z as f64 * 0.2 + jitter(i, 3),
            ]
        })
        .collect();
    Frame {
        timestep: Some(0),
        time: Some(0.0),
        bbox: None,
        positions,
        radii: Some((0..n).map(|i| 0.09 + jitter(i, 4) * 0.1).collect()),
        velocities: Some(
            (0..n)
                .map(|i| [jitter(i, 5) - 0.05, jitter(i, 6) - 0.05, jitter(i, 7)])
                .collect(),
        ),
        attributes: vec![
            Attribute {
                name: "id".into(),
                values: Values::Int((1..=n as i64).collect()),
            },
            Attribute {
                name: "type".into(),
                values: Values::Int((0..n).map(|i| 1 + (i % 3) as i64).collect()),
            },
            Attribute {
                name: "c_ke".into(),
                values: Values::Float((0..n).map(|i| jitter(i, 8) * 3.0).collect()),
            },
        ],
    }
}

fn size_of(path: &Path) -> u64 {
    if path.is_dir() {
        std::fs::read_dir(path)
            .map(|d| d.flatten().map(|e| size_of(&e.path())).sum())
            .unwrap_or(0)
    } else {
        std::fs::metadata(path).map_or(0, |m| m.len())
    }
}

/// Runs every measurement of `cfg` with files in `scratch` (removed as it
/// goes), calling `progress` after each row. `gpu` is needed for the
/// viewer rows.
pub fn bench_io(
    cfg: &IoBenchConfig,
    scratch: &Path,
    gpu: Option<&GpuContext>,
    mut progress: impl FnMut(&IoRow),
) -> Result<Vec<IoRow>, Error> {
    if cfg.particles == 0 {
        return Err(Error::invalid("particles = 0: give at least one"));
    }
    let mut rows = Vec::new();
    let mut push = |row: IoRow, rows: &mut Vec<IoRow>| {
        progress(&row);
        rows.push(row);
    };
    let frame = bench_frame(cfg.particles);
    for &format in &cfg.formats {
        let path = scratch.join(format!("bench.{}", format.extension()));
        let t0 = Instant::now();
        let mut w =
            TrajectoryWriter::create(&path, Some(format), Commit::AtEnd, Default::default())?;
        w.write(&frame)?;
        w.finish()?;
        let write = t0.elapsed();
        let bytes = size_of(&path) + size_of(&TrajectoryWriter::series_dir(&path));
        let note = match format {
            Format::Ply | Format::Vtk | Format::Vtu | Format::Pvd => "binary",
            _ => "text",
        };
        push(
            IoRow {
                what: "write",
                format: format.name().into(),
                particles: frame.len(),
                frames: 1,
                bytes,
                seconds: write.as_secs_f64(),
                note: note.into(),
            },
            &mut rows,
        );
        let t0 = Instant::now();
        let back = Trajectory::open(&path, Some(format))?.read(0)?;
        let read = t0.elapsed();
        if back.len() != frame.len() {
            return Err(Error::Io {
                path: path.clone(),
                source: std::io::Error::other(format!(
                    "{} read back {} particles of the {} written",
                    format.name(),
                    back.len(),
                    frame.len()
                )),
            });
        }
        push(
            IoRow {
                what: "read",
                format: format.name().into(),
                particles: frame.len(),
                frames: 1,
                bytes,
                seconds: read.as_secs_f64(),
                note: format!("{note}, page cache warm"),
            },
            &mut rows,
        );
        let _ = std::fs::remove_file(&path);
        let _ = std::fs::remove_dir_all(TrajectoryWriter::series_dir(&path));
    }

    // A multi-GB trajectory: the same atoms, frame after frame.
    if cfg.index_bytes > 0 {
        let path = scratch.join("index-bench.dump");
        let mut one = Vec::new();
        crate::io::lammps::write_frame(&frame, 0, true, &mut one)?;
        let copies = cfg.index_bytes.div_ceil(one.len() as u64).max(2);
        {
            use std::io::Write;
            let file =
                std::fs::File::create(&path).map_err(|e| crate::io::text::io_error(&path, e))?;
            let mut w = std::io::BufWriter::with_capacity(8 << 20, file);
            for _ in 0..copies {
                w.write_all(&one)
                    .map_err(|e| crate::io::text::io_error(&path, e))?;
            }
            w.flush().map_err(|e| crate::io::text::io_error(&path, e))?;
        }
        let bytes = size_of(&path);
        let t0 = Instant::now();
        let t = Trajectory::open(&path, Some(Format::Lammps))?;
        let first = t.read(0)?;
        let shown = t0.elapsed();
        push(
            IoRow {
                what: "first-frame",
                format: "lammps".into(),
                particles: first.len(),
                frames: 1,
                bytes,
                seconds: shown.as_secs_f64(),
                note: format!("open + read frame 0 of a {:.2} GB file", bytes as f64 / 1e9),
            },
            &mut rows,
        );
        let total = t.wait_indexed(true);
        let indexed = t0.elapsed();
        push(
            IoRow {
                what: "index",
                format: "lammps".into(),
                particles: first.len(),
                frames: total,
                bytes,
                seconds: indexed.as_secs_f64(),
                note: format!("{total} frames found, page cache warm"),
            },
            &mut rows,
        );
        drop(t);
        let _ = std::fs::remove_file(&path);
    }

    if let Some(gpu) = gpu {
        let target = OffscreenTarget::new(gpu, cfg.width, cfg.height)?;
        let mut renderer = Renderer::new(gpu, OFFSCREEN_FORMAT, Default::default())?;
        for &n in &cfg.view_counts {
            let frame = bench_frame(n);
            let (state, style) = data::spheres(
                &frame,
                &DataStyle {
                    color_by: Some("c_ke".into()),
                    ..Default::default()
                },
                &Style::default(),
            )?;
            drop(frame);
            UploadedSpheres::check_fits(gpu, state.len())?;
            let uploaded = UploadedSpheres::new(gpu, &state);
            let (lo, hi) = state.positions.iter().fold(
                (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
                |(lo, hi), p| (lo.min(p.truncate()), hi.max(p.truncate())),
            );
            let camera = OrbitCamera::framing(lo, hi);
            let mut times = Vec::new();
            for i in 0..=cfg.frames {
                let t0 = Instant::now();
                let mut encoder = gpu.device.create_command_encoder(&Default::default());
                renderer.draw(
                    gpu,
                    &mut encoder,
                    &target.views(),
                    &camera,
                    &style,
                    RenderMode::Impostor,
                    &uploaded.buffers(),
                    None,
                )?;
                gpu.queue.submit([encoder.finish()]);
                gpu.wait()?;
                if i > 0 {
                    times.push(t0.elapsed());
                }
            }
            let frame_time = median(times.iter().copied()).unwrap_or(Duration::ZERO);
            push(
                IoRow {
                    what: "view",
                    format: "impostor".into(),
                    particles: n,
                    frames: 1,
                    bytes: 0,
                    seconds: frame_time.as_secs_f64(),
                    note: format!(
                        "{}×{}, median of {} frames, on {}{}",
                        cfg.width,
                        cfg.height,
                        cfg.frames,
                        gpu.describe(),
                        if gpu.is_software() {
                            " (CPU figures)"
                        } else {
                            ""
                        }
                    ),
                },
                &mut rows,
            );
        }
    }
    Ok(rows)
}

/// The CSV of `bench io`.
pub fn io_csv(rows: &[IoRow], meta: &super::Meta) -> String {
    let header = [
        "what",
        "format",
        "particles",
        "frames",
        "bytes",
        "seconds",
        "particles_per_s",
        "mb_per_s",
        "note",
        "cpu",
        "device",
        "date",
        "commit",
    ];
    super::sweep::csv_text(
        &header,
        rows.iter().map(|r| {
            vec![
                r.what.to_string(),
                r.format.to_string(),
                r.particles.to_string(),
                r.frames.to_string(),
                r.bytes.to_string(),
                format!("{:.6}", r.seconds),
                format!("{:.4e}", r.particles_per_s()),
                format!("{:.2}", r.mb_per_s()),
                r.note.to_string(),
                meta.cpu.clone(),
                meta.adapter.clone(),
                meta.date.clone(),
                meta.commit.clone(),
            ]
        }),
    )
}
