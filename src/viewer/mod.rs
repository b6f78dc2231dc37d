//! `jostle view`: a window (winit) that simulates and draws every frame,
//! with an egui panel. Simulation and drawing share the GPU buffers and go
//! out in one submission per frame (GPU engines record their steps into
//! the frame's encoder; CPU engines step on the CPU and their state is
//! uploaded into the same submission).
//!
//! Mouse: left-drag orbits, right- or middle-drag pans, the wheel zooms.
//! Keys: Space pause, S single step, R reset, M next render mode, V vsync,
//! Esc or Q quit.
//!
//! With a file (`ViewerOptions::file`) the window plays it back instead
//! (`playback.rs`): Space plays and pauses, ← → step a frame, R goes back
//! to frame 0, and the panel holds the timeline and the data style.

mod playback;

use std::sync::Arc;
use std::time::{Duration, Instant};

pub use playback::FileSource;
use playback::{PanelChange, Playback};

use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::Error;
use crate::engines::{AnyEngine, EngineKind};
use crate::gpu::GpuContext;
use crate::io::Trajectory;
use crate::render::{
    CPU_MAX_STEPS_PER_FRAME, ColorBy, MAX_STEPS_PER_FRAME, OrbitCamera, Overlay, Pace, Pacer,
    RenderMode, Renderer, SphereBuffers, Style, TargetViews, UploadedSpheres, legend,
    legend_titled,
};
use crate::sim::{ParticleState, SceneSpec, SimParams, StepStats};

/// What the viewer starts with; everything but the adapter can be changed
/// from its panel.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    pub params: crate::sim::Physics,
    pub scene: SceneSpec,
    /// `None` chooses as [`EngineKind::auto`] does.
    pub engine: Option<EngineKind>,
    pub mode: RenderMode,
    pub style: Style,
    pub vsync: bool,
    /// How fast the simulation runs: steps per drawn frame, or a target
    /// of simulated seconds per second ([`Pace::default_for`]).
    pub pace: Pace,
    /// Window size, logical pixels.
    pub size: (u32, u32),
    /// Print `jostle view: frame N drawn` to stdout after the first frame
    /// and then every 60 (for scripts and tests that wait for the window).
    pub announce_frames: bool,
    /// A file to play back instead of a simulation.
    pub file: Option<FileSource>,
    /// Write a CSV line of GPU and host memory twice a second to this file
    /// (`view --stats`), flushed line by line.
    pub stats: Option<std::path::PathBuf>,
}

/// `view --stats`: time, frame, window size, N, mode, the GPU memory
/// wgpu's counters hold (buffers, textures) and the resident memory.
struct StatsLog {
    out: std::io::BufWriter<std::fs::File>,
    path: std::path::PathBuf,
    start: Instant,
    next: f64,
}

impl StatsLog {
    fn create(path: &std::path::Path) -> Result<Self, Error> {
        use std::io::Write;
        let io = |e| crate::io::text::io_error(path, e);
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        writeln!(
            out,
            "seconds,frame,width,height,n,mode,gpu_buffer_bytes,gpu_texture_bytes,rss_bytes,sim_seconds"
        )
        .and_then(|()| out.flush())
        .map_err(io)?;
        Ok(StatsLog {
            out,
            path: path.to_path_buf(),
            start: Instant::now(),
            next: 0.0,
        })
    }

    /// A line, when half a second has passed since the last.
    fn sample(
        &mut self,
        gpu: &GpuContext,
        view: &View,
        n: usize,
        mode: RenderMode,
    ) -> Result<(), Error> {
        use std::io::Write;
        let t = self.start.elapsed().as_secs_f64();
        if t < self.next {
            return Ok(());
        }
        self.next = t + 0.5;
        let (buffers, textures) = gpu.memory_in_use();
        writeln!(
            self.out,
            "{t:.2},{},{},{},{n},{},{buffers},{textures},{},{:.6}",
            view.frames,
            view.config.width,
            view.config.height,
            mode.name(),
            crate::resources::current_rss().unwrap_or(0),
            view.sim_seconds
        )
        .and_then(|()| self.out.flush())
        .map_err(|e| crate::io::text::io_error(&self.path, e))
    }
}

/// Fails with a clear message when there is no display to open a window on.
pub fn check_display() -> Result<(), Error> {
    #[cfg(target_os = "linux")]
    {
        let set = |v| std::env::var_os(v).is_some_and(|s| !s.is_empty());
        if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
            return Err(Error::NoGpu(
                "no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so `jostle view` cannot \
                 open a window; use `jostle render` to draw images headless (or run under \
                 `xvfb-run`)"
                    .into(),
            ));
        }
    }
    Ok(())
}

/// Opens the window and runs until it is closed.
pub fn run(options: ViewerOptions) -> Result<(), Error> {
    check_display()?;
    options.params.validate()?;
    options.scene.validate()?;
    if let Some(f) = &options.file {
        // Fail before opening a window when the file cannot be read.
        Trajectory::open(&f.path, f.format)?.read(f.frame)?;
    }
    let gpu = Arc::new(
        GpuContext::new().map_err(|e| Error::NoGpu(format!("view needs a GPU adapter: {e}")))?,
    );
    let engine = options.engine.unwrap_or_else(|| {
        let (kind, note) = EngineKind::auto(Some(&gpu));
        if let Some(note) = note
            && options.file.is_none()
        {
            eprintln!("jostle: note: {note}");
        }
        kind
    });
    if options.file.is_none() {
        engine.check(Some(&gpu), &options.params, options.scene.count)?;
    }
    let event_loop = EventLoop::new().map_err(|e| {
        Error::NoGpu(format!(
            "cannot open a window ({e}); use `jostle render` to draw headless"
        ))
    })?;
    let stats = options.stats.as_deref().map(StatsLog::create).transpose()?;
    let mut app = App {
        gpu,
        engine,
        options,
        view: None,
        error: None,
        stats,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| Error::Gpu(format!("the window's event loop failed: {e}")))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    gpu: Arc<GpuContext>,
    engine: EngineKind,
    options: ViewerOptions,
    view: Option<View>,
    /// The first error; the loop exits and `run` returns it.
    error: Option<Error>,
    stats: Option<StatsLog>,
}

/// Everything that exists while the window does.
struct View {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    /// The sRGB view format the 3D pass draws in.
    scene_format: wgpu::TextureFormat,
    depth: wgpu::TextureView,
    renderer: Renderer,
    overlay: Overlay,
    egui_state: egui_winit::State,
    source: Source,
    camera: OrbitCamera,
    paused: bool,
    step_once: bool,
    drag: Option<(MouseButton, (f64, f64))>,
    cursor: (f64, f64),
    held: Vec<MouseButton>,
    /// Keys down now (physical), so a held key's repeats are told from
    /// presses.
    keys_down: Vec<PhysicalKey>,
    frames: u64,
    fps: Smoothed,
    frame_ms: Smoothed,
    sim_ms: Smoothed,
    /// How many steps each frame runs, and the speed reached.
    pacer: Pacer,
    /// Simulated time since the simulation started (or was reset), s.
    sim_seconds: f64,
    last_frame: Instant,
    last_stats: Option<StepStats>,
    /// Panel edits applied at the end of the frame.
    pending_n: u32,
    pending_engine: EngineKind,
    /// Why the last reset was refused, shown on the panel.
    notice: Option<String>,
}

/// What the window shows: a live simulation or a file played back.
enum Source {
    Sim(Box<Sim>),
    File(Box<Playback>),
}

/// A simulation and, for CPU engines, the buffers its state is uploaded to.
struct Sim {
    engine: Box<dyn AnyEngine>,
    uploaded: Option<UploadedSpheres>,
    state: Option<ParticleState>,
}

impl Sim {
    fn new(
        gpu: &Arc<GpuContext>,
        kind: EngineKind,
        params: &crate::sim::Physics,
        scene: &SceneSpec,
    ) -> Result<Self, Error> {
        kind.check(Some(gpu), params, scene.count)?;
        let (engine, start) = kind.build_scene(Some(gpu), params, scene)?;
        let uploaded = engine
            .gpu()
            .is_none()
            .then(|| UploadedSpheres::new(gpu, &start));
        Ok(Sim {
            engine,
            uploaded,
            state: Some(start),
        })
    }
}

/// An exponential moving average, for readable numbers on the panel.
#[derive(Default)]
struct Smoothed(Option<f64>);

impl Smoothed {
    fn add(&mut self, x: f64) {
        self.0 = Some(self.0.map_or(x, |s| s * 0.9 + x * 0.1));
    }
    fn get(&self) -> f64 {
        self.0.unwrap_or(0.0)
    }
}

fn camera_for(state: &ParticleState, params: &SimParams) -> OrbitCamera {
    let (lo, hi) = crate::render::data::sim_bounds(params, state);
    OrbitCamera::framing(lo, hi)
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<View, Error> {
        let (w, h) = self.options.size;
        let attrs = Window::default_attributes()
            .with_title("jostle")
            .with_inner_size(winit::dpi::LogicalSize::new(w, h));
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| {
            Error::NoGpu(format!("cannot open a window ({e}); use `jostle render`"))
        })?);
        let surface = self
            .gpu
            .instance
            .create_surface(window.clone())
            .map_err(|e| Error::Gpu(format!("cannot draw into the window: {e}")))?;
        if !self.gpu.adapter.is_surface_supported(&surface) {
            return Err(Error::NoGpu(format!(
                "the adapter {} cannot present to this window; use `jostle render`",
                self.gpu.describe()
            )));
        }
        let caps = surface.get_capabilities(&self.gpu.adapter);
        let size = window.inner_size();
        let present = if self.options.vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        };
        let (config, scene_format) =
            crate::render::surface_config(&caps, size.width, size.height, present);
        let format = config.format;
        surface.configure(&self.gpu.device, &config);
        let mut renderer = Renderer::new(&self.gpu, scene_format, Default::default())?;
        let overlay = Overlay::new(&self.gpu, format);
        let egui_state = egui_winit::State::new(
            overlay.egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(self.gpu.limits().max_texture_dimension_2d as usize),
        );
        let (source, camera) = match &self.options.file {
            Some(file) => {
                let pb =
                    Playback::open(&self.gpu, &mut renderer, file.clone(), &self.options.style)?;
                let (lo, hi) = crate::render::data::bounds(&pb.frame, &pb.state, file.style.up);
                window.set_title(&format!("jostle — {}", file.path.display()));
                (Source::File(Box::new(pb)), OrbitCamera::framing(lo, hi))
            }
            None => {
                let sim = Sim::new(
                    &self.gpu,
                    self.engine,
                    &self.options.params,
                    &self.options.scene,
                )?;
                let camera = camera_for(
                    sim.state.as_ref().expect("start state"),
                    &self.options.params,
                );
                renderer.set_lines(
                    &self.gpu,
                    crate::render::data::domain_edges(
                        &self.options.params,
                        sim.state.as_ref().expect("start state"),
                    )
                    .as_deref(),
                );
                if self.options.style.color_by.uses_colormap() {
                    self.options.style.range = self
                        .options
                        .style
                        .color_by
                        .range_of(sim.state.as_ref().expect("start"));
                }
                (Source::Sim(Box::new(sim)), camera)
            }
        };
        Ok(View {
            depth: crate::render::depth_view(&self.gpu, config.width, config.height),
            window,
            surface,
            config,
            scene_format,
            renderer,
            overlay,
            egui_state,
            source,
            camera,
            paused: false,
            step_once: false,
            drag: None,
            cursor: (0.0, 0.0),
            held: Vec::new(),
            keys_down: Vec::new(),
            frames: 0,
            fps: Smoothed::default(),
            frame_ms: Smoothed::default(),
            sim_ms: Smoothed::default(),
            pacer: Pacer::new(self.options.pace, self.options.params.dt),
            sim_seconds: 0.0,
            last_frame: Instant::now(),
            last_stats: None,
            pending_n: self.options.scene.count,
            pending_engine: self.engine,
            notice: None,
        })
    }

    /// Rebuilds the simulation with the panel's engine and N. A choice the
    /// device cannot take (N over its limits, say) keeps the running
    /// simulation and shows why on the panel.
    fn reset(&mut self) {
        let view = self.view.as_mut().expect("open");
        if let Source::File(pb) = &mut view.source {
            pb.index = 0;
            pb.show(&self.gpu, &mut view.renderer, 0);
            return;
        }
        let scene = SceneSpec {
            count: view.pending_n,
            ..self.options.scene
        };
        match Sim::new(&self.gpu, view.pending_engine, &self.options.params, &scene) {
            Ok(sim) => {
                view.source = Source::Sim(Box::new(sim));
                view.sim_seconds = 0.0;
                self.options.scene = scene;
                self.engine = view.pending_engine;
                view.last_stats = None;
                view.notice = None;
            }
            Err(e) => view.notice = Some(e.to_string()),
        }
    }

    /// One frame: simulate (unless paused), draw, overlay, one submit.
    fn frame(&mut self) -> Result<bool, Error> {
        let gpu = self.gpu.clone();
        let view = self.view.as_mut().expect("open");
        let frame = match view.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                view.surface.configure(&gpu.device, &view.config);
                return Ok(false);
            }
            _ => return Ok(false),
        };
        let t0 = Instant::now();
        // Frame start to frame start: what playback and the fps count.
        let dt = view.last_frame.elapsed().max(Duration::from_micros(1));
        view.last_frame = t0;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let mode = self.options.mode;
        let mut recorded = false;
        let mut cpu_sim_time = None;
        if let Source::Sim(sim) = &view.source {
            // A GPU engine records one batch a frame; a CPU one has none.
            view.pacer.set_max_steps(match sim.engine.gpu() {
                Some(_) => MAX_STEPS_PER_FRAME,
                None => CPU_MAX_STEPS_PER_FRAME,
            });
        }
        let steps = view.pacer.steps(dt.as_secs_f64());
        let mut stepped = 0;
        let mut style = self.options.style;
        let mut legend_title = None;
        match &mut view.source {
            Source::File(pb) => {
                pb.tick(&gpu, &mut view.renderer, dt);
                style = Style {
                    colormap: pb.style.colormap,
                    point_size: style.point_size,
                    ..pb.style
                };
                legend_title = Some(pb.legend_title());
            }
            Source::Sim(sim) => {
                let simulate = !view.paused || std::mem::take(&mut view.step_once);
                if simulate {
                    stepped = steps;
                    recorded = match sim.engine.gpu_mut() {
                        Some(g) => {
                            g.record_steps(&mut encoder, steps);
                            true
                        }
                        None => false,
                    };
                    if !recorded {
                        let t = Instant::now();
                        let stats = sim.engine.run(steps)?;
                        let state = sim.engine.read_state()?;
                        match &mut sim.uploaded {
                            // A pour grows: the buffers grow with it.
                            Some(u) if u.capacity() >= state.len() => u.update(&gpu, &state),
                            Some(u) => *u = UploadedSpheres::new(&gpu, &state),
                            None => {}
                        }
                        sim.state = Some(state);
                        view.last_stats = stats.last().copied();
                        cpu_sim_time = Some(t.elapsed());
                    }
                }
                if mode == RenderMode::PerDraw && sim.engine.gpu().is_some() {
                    // per-draw is the CPU baseline: it needs the state on the CPU.
                    sim.state = Some(sim.engine.read_state()?);
                }
            }
        }
        let (spheres, cpu_state) = match &view.source {
            Source::File(pb) => (pb.uploaded.buffers(), Some(&pb.state)),
            Source::Sim(sim) => (
                match (sim.engine.gpu().map(|g| g.state_buffers()), &sim.uploaded) {
                    (Some(b), _) => SphereBuffers::of(b),
                    (None, Some(u)) => u.buffers(),
                    (None, None) => unreachable!("CPU engines always upload"),
                },
                sim.state.as_ref(),
            ),
        };
        let colour_view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(view.scene_format),
            ..Default::default()
        });
        let plain_view = frame.texture.create_view(&Default::default());
        let size = (view.config.width, view.config.height);
        view.renderer.draw(
            &gpu,
            &mut encoder,
            &TargetViews {
                colour: &colour_view,
                depth: &view.depth,
                size,
            },
            &view.camera,
            &style,
            mode,
            &spheres,
            cpu_state,
        )?;
        let input = view.egui_state.take_egui_input(&view.window);
        let mut panel = Panel {
            paused: view.paused,
            step: false,
            reset: false,
            vsync: self.options.vsync,
            mode,
            color_by: style.color_by,
            n: view.pending_n,
            engine: view.pending_engine,
            pace: view.pacer.pace,
        };
        let mut change = PanelChange::default();
        let output = match &mut view.source {
            Source::Sim(sim) => {
                let info = PanelInfo {
                    adapter: gpu.describe(),
                    engine: sim.engine.name(),
                    n: sim.engine.len(),
                    fps: view.fps.get(),
                    frame_ms: view.frame_ms.get(),
                    sim_ms: view.sim_ms.get(),
                    stats: view.last_stats,
                    timer: sim.engine.timer().describe(),
                    notice: view.notice.clone(),
                    pace: view.pacer.describe(),
                };
                view.overlay
                    .draw(&gpu, &mut encoder, &plain_view, size, input, |c| {
                        panel.show(c, &info);
                        legend(c, &style);
                    })
            }
            Source::File(pb) => {
                let (fps, frame_ms) = (view.fps.get(), view.frame_ms.get());
                let adapter = gpu.describe();
                let title = legend_title.unwrap_or_default();
                view.overlay
                    .draw(&gpu, &mut encoder, &plain_view, size, input, |c| {
                        egui::Window::new("jostle")
                            .default_pos([10.0, 10.0])
                            .resizable(false)
                            .show(c, |ui| {
                                ui.label(format!("{fps:.1} fps   frame {frame_ms:.2} ms"));
                                ui.label(egui::RichText::new(&adapter).small());
                                ui.separator();
                                pb.panel(ui, &mut change);
                                ui.separator();
                                panel.view_controls(ui);
                            });
                        legend_titled(c, &style, &title);
                    })
            }
        };
        view.egui_state.handle_platform_output(&view.window, output);
        gpu.queue.submit([encoder.finish()]);
        if recorded && let Source::Sim(sim) = &mut view.source {
            let stats = match sim.engine.gpu_mut() {
                Some(g) => g.recorded_stats()?,
                None => Vec::new(),
            };
            view.last_stats = stats.last().copied();
            let step_seconds = view
                .last_stats
                .map(|s| (s.integrate + s.detect).as_secs_f64() * f64::from(steps));
            if let Some(t) = step_seconds {
                view.sim_ms.add(t * 1e3);
            }
            view.pacer.record(stepped, step_seconds, dt.as_secs_f64());
        } else if let Some(t) = cpu_sim_time {
            view.sim_ms.add(t.as_secs_f64() * 1e3);
            view.pacer
                .record(stepped, Some(t.as_secs_f64()), dt.as_secs_f64());
        } else {
            view.pacer.record(0, None, dt.as_secs_f64());
        }
        view.sim_seconds += f64::from(stepped) * f64::from(self.options.params.dt);
        view.window.pre_present_notify();
        gpu.queue.present(frame);
        gpu.check()?;
        view.frame_ms.add(t0.elapsed().as_secs_f64() * 1e3);
        if view.frames > 0 {
            // The first frame has no frame before it to measure from.
            view.fps.add(1.0 / dt.as_secs_f64());
        }
        view.frames += 1;
        if let Some(log) = &mut self.stats {
            let n = match &view.source {
                Source::Sim(sim) => sim.engine.len(),
                Source::File(pb) => pb.frame.len(),
            };
            log.sample(&gpu, view, n, self.options.mode)?;
        }
        if self.options.announce_frames && (view.frames == 1 || view.frames.is_multiple_of(60)) {
            println!("jostle view: frame {} drawn", view.frames);
        }
        if self.options.announce_frames
            && let Source::File(pb) = &mut view.source
            && pb.announced != Some(pb.index)
        {
            println!("jostle view: file frame {} shown", pb.index);
            pb.announced = Some(pb.index);
        }

        // Apply what the panel changed.
        self.options.mode = panel.mode;
        if panel.vsync != self.options.vsync {
            self.set_vsync(panel.vsync);
        }
        let view = self.view.as_mut().expect("open");
        if let Source::File(pb) = &mut view.source {
            if let Some(k) = change.seek {
                pb.show(&gpu, &mut view.renderer, k);
            }
            if change.restyle {
                pb.restyle(&gpu, &mut view.renderer, change.reset_range);
            }
            return Ok(false);
        }
        view.paused = panel.paused;
        view.step_once |= panel.step;
        self.options.style.color_by = panel.color_by;
        if panel.color_by != style.color_by
            && panel.color_by.uses_colormap()
            && let Source::Sim(sim) = &mut view.source
        {
            let state = sim.engine.read_state()?;
            self.options.style.range = panel.color_by.range_of(&state);
        }
        view.pending_n = panel.n;
        view.pending_engine = panel.engine;
        view.pacer.pace = panel.pace;
        self.options.pace = panel.pace;
        Ok(panel.reset)
    }

    fn set_vsync(&mut self, on: bool) {
        self.options.vsync = on;
        let view = self.view.as_mut().expect("open");
        view.config.present_mode = if on {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        };
        view.surface.configure(&self.gpu.device, &view.config);
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        event_loop.exit();
    }
}

/// The panel's controls, as edited this frame.
struct Panel {
    paused: bool,
    step: bool,
    reset: bool,
    vsync: bool,
    mode: RenderMode,
    color_by: ColorBy,
    n: u32,
    engine: EngineKind,
    pace: Pace,
}

/// What the panel shows.
struct PanelInfo {
    adapter: String,
    engine: &'static str,
    n: usize,
    fps: f64,
    frame_ms: f64,
    sim_ms: f64,
    stats: Option<StepStats>,
    timer: &'static str,
    notice: Option<String>,
    /// The simulated speed reached and the target ([`Pacer::describe`]).
    pace: String,
}

impl Panel {
    fn mode_control(&mut self, ui: &mut egui::Ui) {
        egui::ComboBox::from_label("mode (M)")
            .selected_text(self.mode.name())
            .show_ui(ui, |ui| {
                for m in RenderMode::ALL {
                    ui.selectable_value(&mut self.mode, m, m.name());
                }
            });
    }

    /// The simulation's speed: steps a frame, or simulated seconds a
    /// second (met as far as the engine allows).
    fn pace_control(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let fixed = matches!(self.pace, Pace::StepsPerFrame(_));
            if ui.radio(fixed, "steps a frame").clicked() && !fixed {
                self.pace = Pace::StepsPerFrame(1);
            }
            if ui.radio(!fixed, "sim speed").clicked() && fixed {
                self.pace = Pace::Speed(0.25);
            }
        });
        match &mut self.pace {
            Pace::StepsPerFrame(n) => {
                ui.add(egui::Slider::new(n, 1..=MAX_STEPS_PER_FRAME).text("steps a frame"));
            }
            Pace::Speed(s) => {
                ui.add(
                    egui::Slider::new(s, 1e-4..=2.0)
                        .logarithmic(true)
                        .text("× real time"),
                );
            }
        }
    }

    /// The controls the file viewer shares: render mode and vsync.
    fn view_controls(&mut self, ui: &mut egui::Ui) {
        self.mode_control(ui);
        ui.checkbox(&mut self.vsync, "vsync (V)");
    }

    fn show(&mut self, c: &egui::Context, info: &PanelInfo) {
        egui::Window::new("jostle")
            .default_pos([10.0, 10.0])
            .resizable(false)
            .show(c, |ui| {
                ui.label(format!(
                    "{:.1} fps   frame {:.2} ms",
                    info.fps, info.frame_ms
                ));
                ui.label(format!(
                    "simulation {:.2} ms/frame   drawing ~{:.2} ms",
                    info.sim_ms,
                    (info.frame_ms - info.sim_ms).max(0.0)
                ));
                ui.label(&info.pace);
                if let Some(s) = info.stats {
                    ui.label(if s.integrate.is_zero() && !s.detect.is_zero() {
                        // The engine moves the spheres in its detection pass.
                        format!(
                            "step: sphere–sphere and moves {:.3} ms",
                            s.detect.as_secs_f64() * 1e3
                        )
                    } else {
                        format!(
                            "step: integrate {:.3} ms, sphere–sphere {:.3} ms",
                            s.integrate.as_secs_f64() * 1e3,
                            s.detect.as_secs_f64() * 1e3
                        )
                    });
                    ui.label(format!("colliding spheres: {}", s.colliding));
                }
                ui.label(format!("N = {}   engine {}", info.n, info.engine));
                ui.label(egui::RichText::new(&info.adapter).small());
                ui.label(egui::RichText::new(format!("timing: {}", info.timer)).small());
                ui.separator();
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.paused, "pause (Space)");
                    self.step |= ui.button("step (S)").clicked();
                    self.reset |= ui.button("reset (R)").clicked();
                });
                self.pace_control(ui);
                self.mode_control(ui);
                egui::ComboBox::from_label("colour")
                    .selected_text(self.color_by.label())
                    .show_ui(ui, |ui| {
                        for c in [
                            ColorBy::Own,
                            ColorBy::Collided,
                            ColorBy::Speed,
                            ColorBy::Height,
                            ColorBy::Collisions,
                        ] {
                            ui.selectable_value(&mut self.color_by, c, c.label());
                        }
                    });
                ui.checkbox(&mut self.vsync, "vsync (V)");
                ui.separator();
                egui::ComboBox::from_label("engine")
                    .selected_text(self.engine.name())
                    .show_ui(ui, |ui| {
                        for e in EngineKind::ALL {
                            ui.selectable_value(&mut self.engine, e, e.name());
                        }
                    });
                ui.add(
                    egui::Slider::new(&mut self.n, 1..=1 << 20)
                        .logarithmic(true)
                        .text("N"),
                );
                ui.label(egui::RichText::new("engine and N take effect on reset").small());
                if let Some(n) = &info.notice {
                    ui.colored_label(egui::Color32::from_rgb(255, 120, 100), n);
                }
            });
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.view.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(v) => self.view = Some(v),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(view) = self.view.as_mut() else {
            return;
        };
        let egui_took = view
            .egui_state
            .on_window_event(&view.window, &event)
            .consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                view.config.width = size.width.max(1);
                view.config.height = size.height.max(1);
                view.surface.configure(&self.gpu.device, &view.config);
                view.depth =
                    crate::render::depth_view(&self.gpu, view.config.width, view.config.height);
            }
            WindowEvent::RedrawRequested => match self.frame() {
                Ok(true) => self.reset(),
                Ok(false) => {}
                Err(e) => self.fail(event_loop, e),
            },
            WindowEvent::Focused(false) => view.keys_down.clear(),
            WindowEvent::KeyboardInput { event, .. } => {
                // A held key repeats (X: after 660 ms, 25 a second); only the
                // keys that move through a trajectory or step act on repeats.
                // The others would toggle back and forth or, for `]`, double
                // N to its cap within a second (seen when a loaded machine
                // delayed a scripted key's release). winit's X11 backend
                // flags the first repeat as a fresh press, so a press of a
                // key already down counts as a repeat too.
                if event.state == ElementState::Released {
                    view.keys_down.retain(|k| *k != event.physical_key);
                    return;
                }
                let repeat = event.repeat || view.keys_down.contains(&event.physical_key);
                if !repeat {
                    view.keys_down.push(event.physical_key);
                }
                let repeats = matches!(
                    event.logical_key.as_ref(),
                    Key::Named(NamedKey::ArrowRight | NamedKey::ArrowLeft) | Key::Character("s")
                );
                if egui_took || (repeat && !repeats) {
                    return;
                }
                match event.logical_key.as_ref() {
                    Key::Named(NamedKey::Escape) | Key::Character("q") => event_loop.exit(),
                    Key::Named(NamedKey::Space) => match &mut view.source {
                        Source::File(pb) => pb.playing = !pb.playing,
                        Source::Sim(_) => view.paused = !view.paused,
                    },
                    Key::Named(NamedKey::ArrowRight) | Key::Named(NamedKey::ArrowLeft) => {
                        if let Source::File(pb) = &mut view.source {
                            let right = event.logical_key == Key::Named(NamedKey::ArrowRight);
                            let k = if right {
                                (pb.index + 1).min(pb.frames().saturating_sub(1))
                            } else {
                                pb.index.saturating_sub(1)
                            };
                            pb.show(&self.gpu, &mut view.renderer, k);
                        }
                    }
                    Key::Character("s") => view.step_once = true,
                    Key::Character("m") => {
                        let i = RenderMode::ALL
                            .iter()
                            .position(|m| *m == self.options.mode)
                            .unwrap_or(0);
                        self.options.mode = RenderMode::ALL[(i + 1) % RenderMode::ALL.len()];
                    }
                    Key::Character("v") => {
                        let on = !self.options.vsync;
                        self.set_vsync(on);
                    }
                    Key::Character("r") => self.reset(),
                    // N doubled or halved, and the simulation reset.
                    Key::Character(c @ ("]" | "[")) => {
                        if matches!(view.source, Source::Sim(_)) {
                            let up = c == "]";
                            let n = view.pending_n;
                            view.pending_n = if up {
                                n.saturating_mul(2).min(1 << 20)
                            } else {
                                (n / 2).max(1)
                            };
                            self.reset();
                        }
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                if state == ElementState::Pressed && !egui_took {
                    view.held.push(button);
                    view.drag = Some((button, view.cursor));
                } else if state == ElementState::Released {
                    view.held.retain(|b| *b != button);
                    view.drag = None;
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let Some((button, (px, py))) = view.drag {
                    let h = f64::from(view.config.height.max(1));
                    let (dx, dy) = (((x - px) / h) as f32, ((y - py) / h) as f32);
                    match button {
                        MouseButton::Left => view.camera.orbit(dx * 3.0, dy * 3.0),
                        _ => view.camera.pan(dx, dy),
                    }
                    view.drag = Some((button, (x, y)));
                }
                view.cursor = (x, y);
            }
            WindowEvent::MouseWheel { delta, .. } if !egui_took => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                view.camera.zoom(0.9f32.powf(lines));
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(view) = &self.view {
            view.window.request_redraw();
        }
    }
}
