//! `jostle bench paper`: the paper's experiments (Table 1, Figure 5) on
//! this machine, measured as the paper did them and reported beside the
//! paper's own figures (`reference.rs`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Serialize;

use super::render_bench::time_frames;
use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::render::{
    OFFSCREEN_FORMAT, OffscreenTarget, OrbitCamera, RenderMode, Renderer, UploadedSpheres,
};
use crate::sim::{SceneKind, SceneSpec, SimParams, StepStats, summary::median};

/// What to measure.
#[derive(Clone, Debug)]
pub struct PaperConfig {
    pub scenes: Vec<SceneKind>,
    /// N measured on every engine.
    pub counts: Vec<u32>,
    /// N measured on `gpu-brute` only (the paper ran its parallel version
    /// to 32768).
    pub gpu_only_counts: Vec<u32>,
    /// Workgroup size of the main comparison.
    pub workgroup_size: u32,
    /// Workgroup sizes timed at every N (the paper's shape study).
    pub shape_sizes: Vec<u32>,
    /// The paper's m×n shapes: (m groups, n invocations each), N = m·n.
    pub paper_shapes: Vec<(u32, u32)>,
    /// Steps run before timing, then steps timed (median, min, max).
    pub warmup: u32,
    pub steps: u32,
    /// Draw timing: N, frames, image size; empty `draw_counts` skips it.
    pub draw_counts: Vec<u32>,
    pub draw_frames: u32,
    pub draw_size: (u32, u32),
    /// Side of the random scene's cube: the paper kept a fixed box, so its
    /// colliding count grows with N. 2 m with 0.05 m spheres gives the
    /// paper's counts (about 120 of 512 colliding).
    pub box_side: f32,
    pub radius: f32,
}

impl PaperConfig {
    /// The whole study: N = 64 … 16384 (and 32768 on the GPU), both scenes.
    pub fn full() -> Self {
        PaperConfig {
            scenes: vec![SceneKind::Random, SceneKind::Aligned],
            counts: (6..=14).map(|k| 1 << k).collect(),
            gpu_only_counts: vec![32768],
            workgroup_size: 128,
            shape_sizes: vec![32, 64, 128, 256],
            paper_shapes: vec![
                (8, 16),
                (16, 8),
                (8, 32),
                (16, 16),
                (32, 8),
                (8, 64),
                (16, 32),
                (64, 8),
            ],
            warmup: 3,
            steps: 10,
            draw_counts: (6..=15).map(|k| 1 << k).collect(),
            draw_frames: 3,
            draw_size: (1280, 720),
            box_side: 2.0,
            radius: 0.05,
        }
    }

    /// A reduced grid for CI: well under a minute on lavapipe.
    pub fn quick() -> Self {
        PaperConfig {
            counts: vec![64, 256, 1024],
            gpu_only_counts: vec![2048],
            warmup: 1,
            steps: 3,
            draw_counts: vec![64, 512],
            draw_frames: 1,
            draw_size: (320, 240),
            ..Self::full()
        }
    }

    /// Checks the grid before any work: positive N, workgroup sizes powers
    /// of two within the device's limit.
    pub fn validate(&self, ctx: &GpuContext) -> Result<(), Error> {
        if self.scenes.is_empty() {
            return Err(Error::invalid("no scene to measure"));
        }
        if self.steps == 0 {
            return Err(Error::invalid("steps = 0: time at least one step"));
        }
        for &n in self
            .counts
            .iter()
            .chain(&self.gpu_only_counts)
            .chain(&self.draw_counts)
        {
            if n == 0 {
                return Err(Error::invalid(
                    "N = 0 in the list: every N must be a positive integer",
                ));
            }
        }
        let wgs = std::iter::once(self.workgroup_size)
            .chain(self.shape_sizes.iter().copied())
            .chain(self.paper_shapes.iter().map(|s| s.1));
        for wg in wgs {
            SimParams {
                workgroup_size: wg,
                ..Default::default()
            }
            .validate()?;
            crate::gpu::check_limits(ctx, 1, wg)?;
        }
        Ok(())
    }

    fn params(&self, workgroup_size: u32) -> SimParams {
        SimParams {
            workgroup_size,
            radius: self.radius,
            ..Default::default()
        }
    }

    fn spec(&self, scene: SceneKind, n: u32) -> SceneSpec {
        SceneSpec {
            box_size: Some(self.box_side),
            ..SceneSpec::new(scene, n)
        }
    }

    /// Every measurement the run will make, in order (for a progress bar).
    pub fn jobs(&self) -> Vec<Job> {
        let mut jobs = Vec::new();
        for &scene in &self.scenes {
            for &n in &self.counts {
                for engine in EngineKind::ALL {
                    jobs.push(Job::Simulate {
                        scene,
                        n,
                        engine,
                        workgroup_size: self.workgroup_size,
                    });
                }
            }
            for &n in &self.gpu_only_counts {
                jobs.push(Job::Simulate {
                    scene,
                    n,
                    engine: EngineKind::GpuBrute,
                    workgroup_size: self.workgroup_size,
                });
            }
        }
        for &(m, n) in &self.paper_shapes {
            jobs.push(Job::Shape {
                n: m * n,
                workgroup_size: n,
                paper: true,
            });
        }
        for &n in self.counts.iter().chain(&self.gpu_only_counts) {
            for &wg in &self.shape_sizes {
                jobs.push(Job::Shape {
                    n,
                    workgroup_size: wg,
                    paper: false,
                });
            }
        }
        for &n in &self.draw_counts {
            for mode in RenderMode::ALL {
                jobs.push(Job::Draw { n, mode });
            }
        }
        jobs
    }
}

/// One measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Job {
    /// Both stages of a step on one engine.
    Simulate {
        scene: SceneKind,
        n: u32,
        engine: EngineKind,
        workgroup_size: u32,
    },
    /// `gpu-brute` on the random scene with one workgroup size; `paper`
    /// marks the paper's own m×n shapes.
    Shape {
        n: u32,
        workgroup_size: u32,
        paper: bool,
    },
    /// One render mode drawing the random scene.
    Draw { n: u32, mode: RenderMode },
}

/// Median, min and max of a series, in milliseconds.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Millis {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Millis {
    fn of(d: &[Duration]) -> Option<Self> {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        Some(Millis {
            median: ms(median(d.iter().copied())?),
            min: ms(*d.iter().min()?),
            max: ms(*d.iter().max()?),
        })
    }
}

/// One row of the results: every measurement has the same columns, the
/// ones that do not apply left empty.
#[derive(Clone, Debug, Serialize)]
pub struct PaperRow {
    /// `simulate`, `shape`, `paper-shape` or `draw`.
    pub experiment: &'static str,
    pub scene: &'static str,
    pub n: u32,
    /// Engine name, or render mode for `draw` rows.
    pub engine: &'static str,
    pub workgroup_size: Option<u32>,
    /// m, the workgroups holding spheres.
    pub groups: Option<u32>,
    /// Integration + ground plane per step (GPU timestamps on the GPU).
    pub integrate_ms: Option<Millis>,
    /// Sphere–sphere detection per step (GPU timestamps on the GPU).
    pub detect_ms: Option<Millis>,
    /// A whole step by wall clock, submission and wait included.
    pub step_wall_ms: Option<Millis>,
    /// Colliding spheres over the timed steps.
    pub colliding_min: Option<u32>,
    pub colliding_max: Option<u32>,
    /// Colliding spheres of each timed step.
    pub colliding: Vec<u32>,
    /// A drawn frame, recording to idle.
    pub frame_ms: Option<Millis>,
    pub fps: Option<f64>,
    /// `ok`, or why this configuration could not be measured.
    pub status: String,
}

impl PaperRow {
    fn empty(experiment: &'static str, scene: SceneKind, n: u32, engine: &'static str) -> Self {
        PaperRow {
            experiment,
            scene: scene.name(),
            n,
            engine,
            workgroup_size: None,
            groups: None,
            integrate_ms: None,
            detect_ms: None,
            step_wall_ms: None,
            colliding_min: None,
            colliding_max: None,
            colliding: Vec::new(),
            frame_ms: None,
            fps: None,
            status: "ok".into(),
        }
    }
}

/// Runs `jobs` (from [`PaperConfig::jobs`]), handing each row to `on_row`
/// as soon as it is measured. A configuration that fails (a buffer over
/// the device's limit, say) gives a row whose status says why, and the
/// run goes on; only an error from `on_row` itself stops it.
pub fn run_paper(
    ctx: &Arc<GpuContext>,
    cfg: &PaperConfig,
    jobs: &[Job],
    mut on_row: impl FnMut(&PaperRow) -> Result<(), Error>,
) -> Result<Vec<PaperRow>, Error> {
    let mut rows = Vec::new();
    let mut drawing: Option<(Renderer, OffscreenTarget)> = None;
    for &job in jobs {
        let row = match measure(ctx, cfg, job, &mut drawing) {
            Ok(row) => row,
            Err(e) => failed_row(cfg, job, &e),
        };
        on_row(&row)?;
        rows.push(row);
    }
    Ok(rows)
}

fn failed_row(cfg: &PaperConfig, job: Job, e: &Error) -> PaperRow {
    let mut row = match job {
        Job::Simulate {
            scene,
            n,
            engine,
            workgroup_size,
        } => {
            let mut r = PaperRow::empty("simulate", scene, n, engine.name());
            r.workgroup_size = Some(workgroup_size);
            r
        }
        Job::Shape {
            n,
            workgroup_size,
            paper,
        } => {
            let mut r = PaperRow::empty(
                if paper { "paper-shape" } else { "shape" },
                SceneKind::Random,
                n,
                "gpu-brute",
            );
            r.workgroup_size = Some(workgroup_size);
            r
        }
        Job::Draw { n, mode } => PaperRow::empty("draw", SceneKind::Random, n, mode.name()),
    };
    let _ = cfg;
    row.status = format!("failed: {e}");
    row
}

fn measure(
    ctx: &Arc<GpuContext>,
    cfg: &PaperConfig,
    job: Job,
    drawing: &mut Option<(Renderer, OffscreenTarget)>,
) -> Result<PaperRow, Error> {
    match job {
        Job::Simulate {
            scene,
            n,
            engine,
            workgroup_size,
        } => {
            let mut row = PaperRow::empty("simulate", scene, n, engine.name());
            simulate(ctx, cfg, scene, n, engine, workgroup_size, &mut row)?;
            Ok(row)
        }
        Job::Shape {
            n,
            workgroup_size,
            paper,
        } => {
            let mut row = PaperRow::empty(
                if paper { "paper-shape" } else { "shape" },
                SceneKind::Random,
                n,
                "gpu-brute",
            );
            simulate(
                ctx,
                cfg,
                SceneKind::Random,
                n,
                EngineKind::GpuBrute,
                workgroup_size,
                &mut row,
            )?;
            Ok(row)
        }
        Job::Draw { n, mode } => {
            let mut row = PaperRow::empty("draw", SceneKind::Random, n, mode.name());
            if drawing.is_none() {
                *drawing = Some((
                    Renderer::new(ctx, OFFSCREEN_FORMAT, Default::default())?,
                    OffscreenTarget::new(ctx, cfg.draw_size.0, cfg.draw_size.1)?,
                ));
            }
            let (renderer, target) = drawing.as_mut().expect("just made");
            let params = cfg.params(cfg.workgroup_size);
            let spec = cfg.spec(SceneKind::Random, n);
            let state = spec.build(&params)?;
            let half = cfg.box_side / 2.0;
            let camera = OrbitCamera::framing(
                glam::Vec3::new(-half, 0.0, -half),
                glam::Vec3::new(half, cfg.box_side, half),
            );
            let uploaded = UploadedSpheres::new(ctx, &state);
            let times = time_frames(
                ctx,
                renderer,
                target,
                &camera,
                mode,
                &uploaded.buffers(),
                &state,
                1,
                cfg.draw_frames,
            )?;
            let frame = Millis::of(&times).expect("frames > 0");
            row.fps = Some(1e3 / frame.median.max(1e-9));
            row.frame_ms = Some(frame);
            Ok(row)
        }
    }
}

fn simulate(
    ctx: &Arc<GpuContext>,
    cfg: &PaperConfig,
    scene: SceneKind,
    n: u32,
    engine: EngineKind,
    workgroup_size: u32,
    row: &mut PaperRow,
) -> Result<(), Error> {
    let params = cfg.params(workgroup_size);
    row.workgroup_size = Some(workgroup_size);
    if engine.needs_gpu() {
        row.groups = Some(n.div_ceil(workgroup_size));
    }
    engine.check(Some(ctx), &params, n)?;
    let start = cfg.spec(scene, n).build(&params)?;
    let mut e = engine.build(Some(ctx), params, &start)?;
    e.run(cfg.warmup)?;
    let mut stats: Vec<StepStats> = Vec::new();
    let mut wall = Vec::new();
    for _ in 0..cfg.steps {
        let t0 = Instant::now();
        stats.extend(e.run(1)?);
        wall.push(t0.elapsed());
    }
    row.integrate_ms = Millis::of(&stats.iter().map(|s| s.integrate).collect::<Vec<_>>());
    row.detect_ms = Millis::of(&stats.iter().map(|s| s.detect).collect::<Vec<_>>());
    row.step_wall_ms = Millis::of(&wall);
    row.colliding = stats.iter().map(|s| s.colliding).collect();
    row.colliding_min = row.colliding.iter().copied().min();
    row.colliding_max = row.colliding.iter().copied().max();
    Ok(())
}

/// Where `bench paper` writes: `dir`, made if missing, and every output in
/// it checked writable before the first measurement.
pub fn prepare_out_dir(dir: &std::path::Path) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::invalid(format!(
            "--out-dir {} is a file, not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for name in [
        "paper.csv",
        "paper.json",
        "report.md",
        "fig5-detection.png",
        "fig-drawing.png",
    ] {
        drop(crate::io::temp_beside(&dir.join(name))?);
    }
    Ok(())
}

/// `paper.partial.csv` in the output folder: each row appended and
/// flushed as it is measured, so an interrupted study keeps them; removed
/// once the whole study is written ([`write_outputs`]).
pub struct PartialCsv {
    path: std::path::PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl PartialCsv {
    pub fn create(dir: &std::path::Path) -> Result<Self, Error> {
        use std::io::Write as _;
        let path = dir.join("paper.partial.csv");
        let io = |source| Error::Io {
            path: path.clone(),
            source,
        };
        let mut file = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io)?);
        writeln!(file, "{}", super::csv_header()).map_err(io)?;
        Ok(PartialCsv { path, file })
    }

    pub fn push(&mut self, row: &PaperRow, meta: &super::Meta) -> Result<(), Error> {
        use std::io::Write as _;
        writeln!(self.file, "{}", super::csv_line(row, meta))
            .and_then(|_| self.file.flush())
            .map_err(|source| Error::Io {
                path: self.path.clone(),
                source,
            })
    }
}

/// Writes the study into `dir` (atomically, each file): `paper.csv`,
/// `paper.json`, `report.md`, `fig5-detection.png/.svg` and, when drawing
/// was measured, `fig-drawing.png/.svg`; removes the partial CSV. Returns
/// the report.
pub fn write_outputs(
    dir: &std::path::Path,
    cfg: &PaperConfig,
    rows: &[PaperRow],
    meta: &super::Meta,
    partial: PartialCsv,
) -> Result<String, Error> {
    let write = |name: &str, text: &str| crate::io::write_atomic(&dir.join(name), text.as_bytes());
    let csv: String = std::iter::once(super::csv_header())
        .chain(rows.iter().map(|r| super::csv_line(r, meta)))
        .map(|l| l + "\n")
        .collect();
    write("paper.csv", &csv)?;
    let json = serde_json::to_string_pretty(&serde_json::json!({ "meta": meta, "rows": rows }))
        .map_err(|e| Error::Io {
            path: dir.join("paper.json"),
            source: std::io::Error::other(e),
        })?;
    write("paper.json", &json)?;
    let scenes: Vec<&str> = cfg.scenes.iter().map(|s| s.name()).collect();
    let report = super::markdown_report(rows, meta, &scenes);
    write("report.md", &report)?;
    super::plot_detection(rows, meta, &dir.join("fig5-detection"))?;
    if rows
        .iter()
        .any(|r| r.experiment == "draw" && r.status == "ok")
    {
        super::plot_drawing(rows, meta, &dir.join("fig-drawing"))?;
    }
    let PartialCsv { path, file } = partial;
    drop(file);
    let _ = std::fs::remove_file(path);
    Ok(report)
}
