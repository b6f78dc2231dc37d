//! Frame time per render mode and sphere count.

use std::time::{Duration, Instant};

use glam::Vec3;

use crate::Error;
use crate::gpu::GpuContext;
use crate::render::{
    OFFSCREEN_FORMAT, OffscreenTarget, OrbitCamera, RenderMode, Renderer, Style, UploadedSpheres,
};
use crate::sim::{SceneKind, SceneSpec, SimParams, summary::median};

/// What to measure.
#[derive(Clone, Debug)]
pub struct RenderBenchConfig {
    /// Sphere counts measured for every mode.
    pub counts: Vec<u32>,
    /// Further counts measured only for `instanced` and `impostor` (the
    /// modes meant for large N).
    pub large_counts: Vec<u32>,
    pub width: u32,
    pub height: u32,
    /// Frames drawn and thrown away first (pipeline warm-up).
    pub warmup: u32,
    /// Frames timed; the median is reported with min and max.
    pub frames: u32,
}

impl RenderBenchConfig {
    /// N = 64 … 32768 for every mode, then up to 1 M for the fast modes,
    /// 1280×720, 2 warm-up and 5 timed frames.
    pub fn standard() -> Self {
        RenderBenchConfig {
            counts: (6..=15).map(|k| 1 << k).collect(),
            large_counts: (16..=20).map(|k| 1 << k).collect(),
            width: 1280,
            height: 720,
            warmup: 2,
            frames: 5,
        }
    }

    /// A small grid that runs in seconds (for CI).
    pub fn quick() -> Self {
        RenderBenchConfig {
            counts: vec![64, 512],
            large_counts: vec![4096],
            width: 320,
            height: 240,
            warmup: 1,
            frames: 2,
        }
    }

    /// Every (mode, N) the run will measure, in order.
    pub fn cases(&self) -> Vec<(RenderMode, u32)> {
        let mut cases = Vec::new();
        for &n in &self.counts {
            cases.extend(RenderMode::ALL.map(|m| (m, n)));
        }
        for &n in &self.large_counts {
            cases.extend([RenderMode::Instanced, RenderMode::Impostor].map(|m| (m, n)));
        }
        cases
    }
}

/// One measured (mode, N).
#[derive(Clone, Debug)]
pub struct RenderBenchRow {
    pub mode: RenderMode,
    pub count: u32,
    /// Wall time from the start of recording to the GPU being idle: it
    /// includes the CPU work per frame (all of `per-draw`'s uploads and draw
    /// calls), which is what the paper compares.
    pub median: Duration,
    pub min: Duration,
    pub max: Duration,
}

impl RenderBenchRow {
    pub fn fps(&self) -> f64 {
        1.0 / self.median.as_secs_f64().max(1e-9)
    }
}

/// Measures every case of `cfg`, calling `progress` after each.
pub fn bench_render(
    ctx: &GpuContext,
    cfg: &RenderBenchConfig,
    mut progress: impl FnMut(&RenderBenchRow),
) -> Result<Vec<RenderBenchRow>, Error> {
    if cfg.frames == 0 {
        return Err(Error::invalid("frames = 0: time at least one frame"));
    }
    let target = OffscreenTarget::new(ctx, cfg.width, cfg.height)?;
    let mut renderer = Renderer::new(ctx, OFFSCREEN_FORMAT, Default::default())?;
    let mut rows = Vec::new();
    let mut scene: Option<(u32, crate::sim::ParticleState, UploadedSpheres, OrbitCamera)> = None;
    for (mode, n) in cfg.cases() {
        if scene.as_ref().is_none_or(|s| s.0 != n) {
            let params = SimParams::default();
            let state = SceneSpec::new(SceneKind::Random, n).build(&params)?;
            let side = SceneSpec::new(SceneKind::Random, n).random_box_side(&params);
            let camera = OrbitCamera::framing(
                Vec3::new(-side / 2.0, 0.0, -side / 2.0),
                Vec3::new(side / 2.0, side, side / 2.0),
            );
            let uploaded = UploadedSpheres::new(ctx, &state);
            scene = Some((n, state, uploaded, camera));
        }
        let (_, state, uploaded, camera) = scene.as_ref().expect("just built");
        let times = time_frames(
            ctx,
            &mut renderer,
            &target,
            camera,
            mode,
            &uploaded.buffers(),
            state,
            cfg.warmup,
            cfg.frames,
        )?;
        let row = RenderBenchRow {
            mode,
            count: n,
            median: median(times.iter().copied()).expect("frames > 0"),
            min: *times.iter().min().expect("frames > 0"),
            max: *times.iter().max().expect("frames > 0"),
        };
        progress(&row);
        rows.push(row);
    }
    Ok(rows)
}

/// Draws `warmup` frames, then times `frames` more, each from the start of
/// recording until the GPU is idle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn time_frames(
    ctx: &GpuContext,
    renderer: &mut Renderer,
    target: &OffscreenTarget,
    camera: &OrbitCamera,
    mode: RenderMode,
    spheres: &crate::render::SphereBuffers<'_>,
    state: &crate::sim::ParticleState,
    warmup: u32,
    frames: u32,
) -> Result<Vec<Duration>, Error> {
    let mut times = Vec::new();
    for i in 0..warmup + frames {
        let t0 = Instant::now();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        renderer.draw(
            ctx,
            &mut encoder,
            &target.views(),
            camera,
            &Style::default(),
            mode,
            spheres,
            Some(state),
        )?;
        ctx.queue.submit([encoder.finish()]);
        ctx.wait()?;
        if i >= warmup {
            times.push(t0.elapsed());
        }
    }
    Ok(times)
}

/// The CSV of `bench render`.
pub fn render_csv(
    rows: &[RenderBenchRow],
    cfg: &RenderBenchConfig,
    ctx: &crate::gpu::GpuContext,
) -> String {
    let header = [
        "mode",
        "n",
        "width",
        "height",
        "frames",
        "median_ms",
        "min_ms",
        "max_ms",
        "fps",
        "adapter",
        "device_type",
        "cpu_figures",
        "commit",
    ];
    let commit = super::current_commit();
    super::sweep::csv_text(
        &header,
        rows.iter().map(|r| {
            vec![
                r.mode.name().to_string(),
                r.count.to_string(),
                cfg.width.to_string(),
                cfg.height.to_string(),
                cfg.frames.to_string(),
                format!("{:.4}", r.median.as_secs_f64() * 1e3),
                format!("{:.4}", r.min.as_secs_f64() * 1e3),
                format!("{:.4}", r.max.as_secs_f64() * 1e3),
                format!("{:.2}", r.fps()),
                ctx.info.name.clone(),
                format!("{:?}", ctx.info.device_type),
                ctx.is_software().to_string(),
                commit.clone(),
            ]
        }),
    )
}

/// The paper's headline ratio: per-draw over instanced frame time at N =
/// 16384, or at the largest N both were measured at. `(N, per-draw row,
/// instanced row)`.
pub fn per_draw_ratio(rows: &[RenderBenchRow]) -> Option<(u32, &RenderBenchRow, &RenderBenchRow)> {
    let at = |mode, n| rows.iter().find(|r| r.mode == mode && r.count == n);
    let n = if rows.iter().any(|r| r.count == 16384) {
        16384
    } else {
        rows.iter()
            .map(|r| r.count)
            .filter(|&n| at(RenderMode::PerDraw, n).is_some())
            .max()?
    };
    Some((
        n,
        at(RenderMode::PerDraw, n)?,
        at(RenderMode::Instanced, n)?,
    ))
}
