//! The page's simulation and drawing, driven by the page's
//! `requestAnimationFrame` loop (`www/main.js`).
//!
//! The same engines and renderer as `jostle view`; what differs is at this
//! edge: the device is awaited, nothing waits for the GPU (each frame's
//! steps are recorded with `GpuResident::record_steps_async`, their
//! statistics picked up by a later frame, and a frame is skipped while two
//! are still on the GPU), screenshots are drawn offscreen and read back,
//! the state a `per-draw` frame or a pour's insertion needs comes back
//! through `GpuResident::request_snapshot` a frame or more later, and the
//! controls are the page's HTML rather than egui.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

use jostle::engines::{AnyEngine, EngineKind};
use jostle::gpu::{GpuContext, GpuResident, StateReadback};
use jostle::render::ColorBy;
use jostle::render::data::{self, DataStyle, domain_edges, sim_bounds};
use jostle::render::{
    OFFSCREEN_FORMAT, OffscreenTarget, OrbitCamera, Pace, Pacer, PendingImage, RenderMode,
    Renderer, SphereBuffers, Style, TargetViews, UploadedSpheres, depth_view, surface_config,
};
use jostle::sim::{ParticleState, SimParams, StepStats};
use wasm_bindgen::prelude::*;
use web_sys::HtmlCanvasElement;

use crate::files::FileFrame;
use crate::js;
use crate::query::PageSettings;

/// What to do where the browser gives no WebGPU adapter.
pub const NO_WEBGPU_HELP: &str = "this browser gave the page no WebGPU adapter. WebGPU is in \
     Chrome and Edge 113+, Safari 26 and Firefox 141+ (Windows); on Linux start Chromium with \
     --enable-unsafe-webgpu --enable-features=Vulkan, or enable chrome://flags/#enable-unsafe-webgpu. \
     Without a browser GPU, `jostle view` runs the same simulation natively";

/// The running page: device, canvas surface, engine, renderer, camera.
#[wasm_bindgen]
pub struct App {
    gpu: Arc<GpuContext>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    scene_format: wgpu::TextureFormat,
    depth: wgpu::TextureView,
    renderer: Renderer,
    engine: Box<dyn AnyEngine>,
    page: PageSettings,
    params: SimParams,
    camera: OrbitCamera,
    style: Style,
    paused: bool,
    step_once: bool,
    /// Steps recorded (those in flight included).
    recorded: u64,
    /// Steps whose statistics have come back.
    steps: u64,
    last: Option<StepStats>,
    frames: u64,
    last_frame_ms: Option<f64>,
    /// How many steps each frame records ([`PageSettings::pace`]).
    pacer: Pacer,
    fps: f64,
    error: Option<String>,
    /// The box or domain edges drawn, kept for the screenshot's renderer.
    lines: Option<Vec<[glam::Vec3; 2]>>,
    /// The screenshot's renderer (the offscreen format differs from the
    /// canvas's), made at the first screenshot.
    shot_renderer: Option<Renderer>,
    /// A screenshot on its way back from the GPU.
    shot: Option<PendingImage>,
    /// Frames submitted whose GPU work is not done. The browser calls the
    /// frame loop at the display's rate whatever the GPU keeps up with; a
    /// frame is skipped while [`FRAMES_IN_FLIGHT`] are, or the queue (and
    /// everything behind it: statistics, screenshots) would fall ever
    /// further behind on a slow adapter.
    in_flight: Arc<AtomicU32>,
    /// A file's frame shown instead of the simulation (which waits).
    file: Option<FileView>,
    /// The colormap ranges of the start state, per colouring that uses
    /// one (the state stays on the GPU after).
    sim_ranges: Vec<(ColorBy, (f32, f32))>,
    /// `per-draw`: the latest copy of the simulation's state back on the
    /// CPU (each sphere is one draw call with its own uniforms).
    cpu_state: Option<ParticleState>,
    /// Where a pour's next insertion stands.
    pour: PourPhase,
    /// The mode the last frame was drawn in (see [`drawn_as`]).
    drawn_mode: RenderMode,
}

/// A pour inserts spheres every few steps from the state and contact
/// history read back at that step, which a page cannot wait for: steps
/// stop at the insertion step, the state comes back over later frames,
/// and once every earlier step's statistics are in, the spheres are
/// inserted and stepping goes on.
enum PourPhase {
    Stepping,
    /// The insertion step is recorded; the copy is to be asked for.
    Want,
    /// The copy is on its way.
    Awaiting,
    /// The copy is back.
    Ready(StateReadback),
}

/// The most spheres `per-draw` draws (one draw call each), in a file's
/// frame or the simulation; a copy of a file's frame is kept on the CPU up
/// to this size.
const PER_DRAW_MAX: usize = 1 << 18;

/// A frame of a particle file on screen.
struct FileView {
    name: String,
    index: usize,
    uploaded: UploadedSpheres,
    particles: usize,
    color_by: Option<String>,
    /// The colour range, kept from the first frame drawn with this colour.
    range: Option<(f32, f32)>,
    /// The frame on the CPU for `per-draw`, up to [`PER_DRAW_MAX`] spheres.
    state: Option<ParticleState>,
}

/// Frames the page lets the GPU queue hold.
const FRAMES_IN_FLIGHT: u32 = 2;

#[wasm_bindgen]
impl App {
    /// Opens WebGPU on `canvas` and builds the scene that `query` (the
    /// address's `?…`) describes. Rejects with a message a person can act
    /// on: a bad setting, no WebGPU, a size over the adapter's limits.
    pub async fn start(canvas: HtmlCanvasElement, query: String) -> Result<App, JsValue> {
        let page = PageSettings::parse(&query).map_err(js)?;
        let params = page.params().map_err(js)?;
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::BROWSER_WEBGPU;
        let instance = wgpu::Instance::new(desc);
        let (width, height) = (canvas.width().max(1), canvas.height().max(1));
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| js(format!("{NO_WEBGPU_HELP} ({e})")))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| js(format!("{NO_WEBGPU_HELP} ({e})")))?;
        let gpu = Arc::new(
            GpuContext::open(instance, adapter, true)
                .await
                .map_err(js)?,
        );
        let caps = surface.get_capabilities(&gpu.adapter);
        if caps.formats.is_empty() {
            return Err(js("the WebGPU adapter cannot draw into this canvas"));
        }
        let (config, scene_format) = surface_config(&caps, width, height, wgpu::PresentMode::Fifo);
        surface.configure(&gpu.device, &config);
        let renderer = Renderer::new(&gpu, scene_format, Default::default()).map_err(js)?;
        check_per_draw(page.mode, page.n as usize)?;
        let (engine, start) = build(&gpu, &page, params).map_err(js)?;
        let pacer = Pacer::new(page.pace(), params.dt);
        let mut app = App {
            depth: depth_view(&gpu, width, height),
            gpu,
            surface,
            config,
            scene_format,
            renderer,
            engine,
            paused: page.paused,
            page,
            params,
            camera: OrbitCamera::default(),
            style: Style::default(),
            step_once: false,
            recorded: 0,
            steps: 0,
            last: None,
            frames: 0,
            last_frame_ms: None,
            pacer,
            fps: 0.0,
            error: None,
            lines: None,
            shot_renderer: None,
            shot: None,
            in_flight: Arc::new(AtomicU32::new(0)),
            file: None,
            sim_ranges: Vec::new(),
            cpu_state: None,
            pour: PourPhase::Stepping,
            drawn_mode: RenderMode::Impostor,
        };
        app.frame_scene(&start);
        app.gpu.check().map_err(js)?;
        Ok(app)
    }

    /// One animation frame at `now_ms` (`performance.now()`): pick up the
    /// statistics of earlier steps that are back, then, unless the GPU is
    /// still busy with the frames before, record this frame's steps (unless
    /// paused), draw, submit, present.
    pub fn frame(&mut self, now_ms: f64) -> Result<(), JsValue> {
        self.collect();
        self.insert_when_ready();
        if self.in_flight.load(Ordering::Acquire) >= FRAMES_IN_FLIGHT {
            return Ok(());
        }
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        let frame_seconds = self
            .last_frame_ms
            .map_or(0.0, |p| (now_ms - p).max(0.0) / 1e3);
        let (mut steps, once) = match self.file {
            Some(_) => (0, false),
            None => self.steps_to_record(frame_seconds),
        };
        if let Some(p) = self.engine.pouring_mut() {
            steps = match self.pour {
                PourPhase::Stepping => steps.min(p.steps_to_insertion()),
                _ => 0,
            };
        }
        let recorded = steps > 0
            && resident(self.engine.as_mut())
                .is_some_and(|g| g.record_steps_async(&mut encoder, steps));
        // GPU step times come back later: the budget is the batch limit
        // and the frames in flight.
        self.pacer
            .record(if recorded { steps } else { 0 }, None, frame_seconds);
        if recorded {
            self.recorded += u64::from(steps);
            if let Some(p) = self.engine.pouring_mut()
                && p.advance(steps)
            {
                self.pour = PourPhase::Want;
            }
        } else if once {
            // Every read is still on its way: step at the next frame.
            self.step_once = true;
        }
        let colour = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(self.scene_format),
            ..Default::default()
        });
        let buffers = spheres(self.engine.as_ref(), self.file.as_ref())?;
        let (mode, cpu_state) = drawn_as(self.page.mode, &buffers, &self.file, &self.cpu_state);
        self.drawn_mode = mode;
        self.renderer
            .draw(
                &self.gpu,
                &mut encoder,
                &TargetViews {
                    colour: &colour,
                    depth: &self.depth,
                    size: (self.config.width, self.config.height),
                },
                &self.camera,
                &self.style,
                mode,
                &buffers,
                cpu_state,
            )
            .map_err(js)?;
        self.gpu.queue.submit([encoder.finish()]);
        self.in_flight.fetch_add(1, Ordering::AcqRel);
        let done = self.in_flight.clone();
        self.gpu.queue.on_submitted_work_done(move || {
            done.fetch_sub(1, Ordering::AcqRel);
        });
        let per_draw = self.page.mode == RenderMode::PerDraw && self.file.is_none();
        if let Some(g) = resident(self.engine.as_mut()) {
            if recorded {
                g.request_stats();
            }
            // One copy at a time: the pour's (with the contact history)
            // first.
            if matches!(self.pour, PourPhase::Want) {
                if g.request_snapshot(true) {
                    self.pour = PourPhase::Awaiting;
                }
            } else if per_draw {
                g.request_snapshot(false);
            }
        }
        self.gpu.queue.present(frame);
        if let Err(e) = self.gpu.check() {
            self.fail(e.to_string());
        }
        if let Some(prev) = self.last_frame_ms {
            let fps = 1000.0 / (now_ms - prev).max(1e-3);
            self.fps = if self.frames > 1 {
                self.fps * 0.9 + fps * 0.1
            } else {
                fps
            };
        }
        self.last_frame_ms = Some(now_ms);
        self.frames += 1;
        Ok(())
    }

    /// The page's state as JSON, for `#status`: steps, colliding, n,
    /// engine, fps and the rest.
    pub fn status(&self) -> String {
        let ms = |d: Option<std::time::Duration>| d.map(|d| d.as_secs_f64() * 1e3);
        serde_json::json!({
            "steps": self.steps,
            "colliding": self.last.map(|s| s.colliding),
            "n": self.engine.len(),
            "engine": self.engine.name(),
            "scene": crate::query::name(self.page.settings.scene.scene.unwrap_or(jostle::sim::SceneKind::Random)),
            "response": format!("{:?}", self.page.settings.model.response.unwrap_or(jostle::sim::Response::None)).to_lowercase(),
            "mode": self.page.mode.name(),
            "drawn_mode": self.drawn_mode.name(),
            "fps": (self.fps * 10.0).round() / 10.0,
            "sim_speed": self.pacer.achieved(),
            "pace": self.pacer.describe(),
            "frames": self.frames,
            "paused": self.paused,
            "integrate_ms": ms(self.last.map(|s| s.integrate)),
            "detect_ms": ms(self.last.map(|s| s.detect)),
            "timer": self.engine.timer().describe(),
            "adapter": self.gpu.describe(),
            "done": self.page.steps.is_some_and(|s| self.steps >= s),
            "error": self.error,
            "color_by": match &self.file {
                Some(f) => f.color_by.clone(),
                None => Some(crate::query::name(self.style.color_by)),
            },
            "range": self.style.color_by.uses_colormap().then_some(self.style.range),
            "file": self.file.as_ref().map(|f| serde_json::json!({
                "name": f.name,
                "frame": f.index,
                "particles": f.particles,
            })),
        })
        .to_string()
    }

    pub fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
    }

    /// The panel's speed: `steps_per_frame` steps a frame when above 0,
    /// else `speed` simulated seconds per second.
    pub fn set_pace(&mut self, steps_per_frame: u32, speed: f64) -> Result<(), JsValue> {
        let pace = if steps_per_frame > 0 {
            Pace::StepsPerFrame(steps_per_frame)
        } else {
            Pace::Speed(speed)
        };
        self.pacer.pace = pace.check().map_err(js)?;
        Ok(())
    }

    /// Runs one frame's steps while paused.
    pub fn step(&mut self) {
        self.step_once = true;
    }

    /// Starts the scene again (with `n` spheres on `engine`, when given).
    pub fn reset(&mut self, n: Option<u32>, engine: Option<String>) -> Result<(), JsValue> {
        let mut page = self.page.clone();
        if let Some(n) = n {
            page.n = n;
        }
        if let Some(name) = engine {
            page.engine = match EngineKind::from_name(&name) {
                Some(k) if k.needs_gpu() => k,
                _ => {
                    return Err(js(format!(
                        "engine {name:?}: the page runs gpu-grid or gpu-brute"
                    )));
                }
            };
        }
        page.scene().map_err(js)?;
        if self.file.is_none() {
            check_per_draw(page.mode, page.n as usize)?;
        }
        let (engine, start) = build(&self.gpu, &page, self.params).map_err(js)?;
        self.engine = engine;
        self.page = page;
        self.recorded = 0;
        self.steps = 0;
        self.last = None;
        self.error = None;
        self.cpu_state = None;
        self.pour = PourPhase::Stepping;
        self.frame_scene(&start);
        Ok(())
    }

    /// Starts a screenshot: the current view drawn offscreen at the
    /// canvas's size and read back (a browser's canvas cannot always be
    /// read: headless Chromium gives a blank one). `take_screenshot` gives
    /// the PNG when it is back.
    pub fn request_screenshot(&mut self) -> Result<(), JsValue> {
        let (w, h) = (self.config.width, self.config.height);
        let target = OffscreenTarget::new(&self.gpu, w, h).map_err(js)?;
        if self.shot_renderer.is_none() {
            let mut r =
                Renderer::new(&self.gpu, OFFSCREEN_FORMAT, Default::default()).map_err(js)?;
            r.set_lines(&self.gpu, self.lines.as_deref());
            self.shot_renderer = Some(r);
        }
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        let buffers = spheres(self.engine.as_ref(), self.file.as_ref())?;
        let (mode, cpu_state) = drawn_as(self.page.mode, &buffers, &self.file, &self.cpu_state);
        let renderer = self.shot_renderer.as_mut().expect("made above");
        renderer
            .draw(
                &self.gpu,
                &mut encoder,
                &target.views(),
                &self.camera,
                &self.style,
                mode,
                &buffers,
                cpu_state,
            )
            .map_err(js)?;
        let pending = target.record_read(&self.gpu, &mut encoder);
        self.gpu.queue.submit([encoder.finish()]);
        self.shot = Some(pending);
        Ok(())
    }

    /// The screenshot `request_screenshot` asked for, as PNG bytes, once
    /// it is back (`undefined` before, and when none was asked for).
    pub fn take_screenshot(&mut self) -> Result<Option<Vec<u8>>, JsValue> {
        let Some(pending) = &mut self.shot else {
            return Ok(None);
        };
        let Some(image) = pending.try_take().map_err(js)? else {
            return Ok(None);
        };
        self.shot = None;
        let mut png = std::io::Cursor::new(Vec::new());
        image
            .write_to(&mut png, image::ImageFormat::Png)
            .map_err(|e| js(format!("encoding the screenshot: {e}")))?;
        Ok(Some(png.into_inner()))
    }

    /// Shows `frame` of the file `name` instead of the simulation, coloured
    /// by the numeric column `color_by` (none: the file's own colours, or
    /// one per type). The first frame of a file aims the camera at it.
    pub fn show_frame(
        &mut self,
        frame: &FileFrame,
        name: String,
        color_by: Option<String>,
    ) -> Result<(), JsValue> {
        let same_file = self.file.as_ref().filter(|f| f.name == name);
        let keep_range = same_file
            .filter(|f| f.color_by == color_by)
            .and_then(|f| f.range);
        let look = DataStyle {
            color_by: color_by.clone(),
            range: keep_range,
            up: self.page.up,
            ..Default::default()
        };
        let (state, style) = data::spheres(&frame.frame, &look, &Style::default()).map_err(js)?;
        UploadedSpheres::check_fits(&self.gpu, state.len()).map_err(js)?;
        if self.page.mode == RenderMode::PerDraw && state.len() > PER_DRAW_MAX {
            return Err(js(per_draw_too_many(state.len())));
        }
        let aim = same_file.is_none();
        let uploaded = match self.file.take() {
            Some(mut f) if f.uploaded.capacity() >= state.len() => {
                f.uploaded.update(&self.gpu, &state);
                f.uploaded
            }
            _ => UploadedSpheres::new(&self.gpu, &state),
        };
        if aim {
            let (lo, hi) = data::bounds(&frame.frame, &state, look.up);
            self.camera = OrbitCamera::framing(lo, hi);
        }
        self.set_lines(Some(data::box_edges(&frame.frame, look.up)));
        self.style = style;
        self.file = Some(FileView {
            name,
            index: frame.index,
            uploaded,
            particles: state.len(),
            range: color_by.is_some().then_some(style.range),
            color_by,
            state: (state.len() <= PER_DRAW_MAX).then_some(state),
        });
        Ok(())
    }

    /// Back from a file to the simulation.
    pub fn close_file(&mut self) -> Result<(), JsValue> {
        if self.file.take().is_some() {
            self.reset(None, None)?;
        }
        Ok(())
    }

    /// Render mode by its CLI name (points, instanced, per-draw,
    /// impostor).
    pub fn set_mode(&mut self, name: &str) -> Result<(), JsValue> {
        let query = format!("mode={name}");
        let mode = PageSettings::parse(&query).map_err(js)?.mode;
        match &self.file {
            Some(f) if mode == RenderMode::PerDraw && f.state.is_none() => {
                return Err(js(per_draw_too_many(f.particles)));
            }
            Some(_) => {}
            None => check_per_draw(mode, self.engine.len())?,
        }
        self.page.mode = mode;
        Ok(())
    }

    /// Colouring by its CLI name (own, collided, speed, height, collisions).
    pub fn set_color_by(&mut self, name: &str) -> Result<(), JsValue> {
        let query = format!("color-by={name}");
        let by = PageSettings::parse(&query).map_err(js)?.color_by;
        self.page.color_by = by;
        if self.file.is_none() {
            self.sim_style();
        }
        Ok(())
    }

    /// A drag of `dx`, `dy` in fractions of the canvas height: orbit
    /// (as the desktop viewer's left button) or pan.
    pub fn drag(&mut self, dx: f32, dy: f32, pan: bool) {
        if pan {
            self.camera.pan(dx, dy);
        } else {
            self.camera.orbit(dx * 3.0, dy * 3.0);
        }
    }

    /// Wheel `lines` (positive: closer), as the desktop viewer.
    pub fn zoom(&mut self, lines: f32) {
        self.camera.zoom(0.9f32.powf(lines));
    }

    /// The canvas's drawing buffer changed size.
    pub fn resize(&mut self, width: u32, height: u32) {
        let limit = self.gpu.limits().max_texture_dimension_2d;
        self.config.width = width.clamp(1, limit);
        self.config.height = height.clamp(1, limit);
        self.surface.configure(&self.gpu.device, &self.config);
        self.depth = depth_view(&self.gpu, self.config.width, self.config.height);
    }
}

impl App {
    /// Steps to record this frame, and whether they are a paused step.
    fn steps_to_record(&mut self, frame_seconds: f64) -> (u32, bool) {
        if self.error.is_some() {
            return (0, false);
        }
        let once = self.paused && std::mem::take(&mut self.step_once);
        if self.paused && !once {
            return (0, false);
        }
        let mut steps = u64::from(self.pacer.steps(frame_seconds));
        if let Some(limit) = self.page.steps {
            steps = steps.min(limit.saturating_sub(self.recorded));
        }
        (steps as u32, once)
    }

    /// The simulation's style: the page's colouring, with the start
    /// state's range where it uses the colormap.
    fn sim_style(&mut self) {
        self.style = Style {
            color_by: self.page.color_by,
            ground_height: self.params.ground_height,
            ..Style::default()
        };
        if let Some((_, range)) = self
            .sim_ranges
            .iter()
            .find(|(by, _)| *by == self.style.color_by)
        {
            self.style.range = *range;
        }
    }

    /// The edges drawn (a box, a domain), in both renderers.
    fn set_lines(&mut self, lines: Option<Vec<[glam::Vec3; 2]>>) {
        self.lines = lines;
        self.renderer.set_lines(&self.gpu, self.lines.as_deref());
        if let Some(r) = &mut self.shot_renderer {
            r.set_lines(&self.gpu, self.lines.as_deref());
        }
    }

    /// Takes the statistics that have come back.
    fn collect(&mut self) {
        let Some(g) = resident(self.engine.as_mut()) else {
            return;
        };
        let (stats, snapshot) = (g.take_stats(), g.take_snapshot());
        match stats {
            Ok(stats) => {
                self.steps += stats.len() as u64;
                if let Some(s) = stats.last() {
                    self.last = Some(*s);
                }
            }
            Err(e) => self.fail(e.to_string()),
        }
        match snapshot {
            Ok(Some(snap)) if snap.history.is_some() => self.pour = PourPhase::Ready(snap),
            Ok(Some(snap)) => self.cpu_state = Some(snap.state),
            Ok(None) => {}
            Err(e) => self.fail(e.to_string()),
        }
    }

    /// A pour's insertion, once its copy is back and the statistics of
    /// every step before it are in (they belong to the engine it replaces).
    fn insert_when_ready(&mut self) {
        if !matches!(self.pour, PourPhase::Ready(_))
            || resident(self.engine.as_mut()).is_some_and(|g| g.stats_in_flight() > 0)
        {
            return;
        }
        let PourPhase::Ready(snap) = std::mem::replace(&mut self.pour, PourPhase::Stepping) else {
            return;
        };
        if let Some(p) = self.engine.pouring_mut()
            && let Err(e) = p.insert_with(snap.state, snap.history.unwrap_or_default())
        {
            self.fail(e.to_string());
        }
    }

    fn fail(&mut self, message: String) {
        web_sys::console::error_1(&JsValue::from_str(&message));
        self.error = Some(message);
        self.paused = true;
    }

    /// Aims the camera at the start state, draws its domain, sets the
    /// colour range.
    fn frame_scene(&mut self, start: &ParticleState) {
        let (lo, hi) = sim_bounds(&self.params, start);
        self.camera = OrbitCamera::framing(lo, hi);
        self.set_lines(domain_edges(&self.params, start));
        self.sim_ranges = [ColorBy::Speed, ColorBy::Height, ColorBy::Collisions]
            .map(|by| (by, by.range_of(start)))
            .to_vec();
        self.sim_style();
    }
}

/// The sphere buffers drawn: a file's frame, else the engine's own.
fn spheres<'a>(
    engine: &'a dyn AnyEngine,
    file: Option<&'a FileView>,
) -> Result<SphereBuffers<'a>, JsValue> {
    if let Some(f) = file {
        return Ok(f.uploaded.buffers());
    }
    engine
        .gpu()
        .map(|g| SphereBuffers::of(g.state_buffers()))
        .ok_or_else(|| js("the page's engine has no GPU state"))
}

/// How a frame is drawn in `mode`: `per-draw` draws from a CPU copy, the
/// file's or the latest of the simulation's, and is instanced until the
/// first copy is back (or while N has just grown).
fn drawn_as<'a>(
    mode: RenderMode,
    buffers: &SphereBuffers<'_>,
    file: &'a Option<FileView>,
    cpu_state: &'a Option<ParticleState>,
) -> (RenderMode, Option<&'a ParticleState>) {
    let state = match (file, mode) {
        (Some(f), RenderMode::PerDraw) => f.state.as_ref(),
        (None, RenderMode::PerDraw) => cpu_state
            .as_ref()
            .filter(|s| s.len() == buffers.count as usize),
        _ => None,
    };
    match (mode, state) {
        (RenderMode::PerDraw, None) => (RenderMode::Instanced, None),
        _ => (mode, state),
    }
}

/// `per-draw` of `n` spheres: refused past [`PER_DRAW_MAX`] (a pour is
/// checked at its full N).
fn check_per_draw(mode: RenderMode, n: usize) -> Result<(), JsValue> {
    if mode == RenderMode::PerDraw && n > PER_DRAW_MAX {
        return Err(js(per_draw_too_many(n)));
    }
    Ok(())
}

fn per_draw_too_many(n: usize) -> String {
    format!(
        "per-draw draws one sphere per draw call, up to {PER_DRAW_MAX} in the page, and there \
         are {n}: use points, instanced or impostor"
    )
}

/// The engine's GPU side to record steps through: its own, or a pour's
/// inner engine's.
fn resident(engine: &mut dyn AnyEngine) -> Option<&mut dyn GpuResident> {
    if engine.pouring_mut().is_some() {
        return engine.pouring_mut().and_then(|p| p.inner_gpu_mut());
    }
    engine.gpu_mut()
}

/// The engine and its start state for `page`.
fn build(
    gpu: &Arc<GpuContext>,
    page: &PageSettings,
    params: SimParams,
) -> Result<(Box<dyn AnyEngine>, ParticleState), jostle::Error> {
    let spec = page.scene()?;
    page.engine.build_scene(Some(gpu), params, &spec)
}
