//! The viewer's file mode: a trajectory played back frame by frame, with a
//! timeline (play, pause, scrub, speed), colour by any numeric column and
//! radius from a column or a fixed value.

use std::path::PathBuf;
use std::time::Duration;

use crate::Error;
use crate::gpu::GpuContext;
use crate::io::{Format, Frame, Trajectory};
use crate::render::data::{self, DataStyle, RadiusFrom};
use crate::render::{Colormap, Renderer, Style, UploadedSpheres};
use crate::sim::ParticleState;

/// A file to view and how to draw it.
#[derive(Clone, Debug)]
pub struct FileSource {
    pub path: PathBuf,
    /// `None`: from the extension or content.
    pub format: Option<Format>,
    pub style: DataStyle,
    /// First frame shown.
    pub frame: usize,
    /// Playback speed, frames per second. Default 10.
    pub fps: f32,
    /// Watch the file for frames still being appended (a running
    /// simulation's trajectory).
    pub follow: bool,
    /// Walls to draw with the spheres, one surface a frame (a run's
    /// `--walls-out`); none by default.
    pub walls: Option<crate::io::vtk::SurfaceSeries>,
}

/// A trajectory being shown.
pub struct Playback {
    pub trajectory: Trajectory,
    pub source: FileSource,
    /// The frame on screen and its data.
    pub index: usize,
    pub frame: Frame,
    pub state: ParticleState,
    pub uploaded: UploadedSpheres,
    /// The renderer's style for this data (colour mode, range).
    pub style: Style,
    pub playing: bool,
    /// Time owed to the next frame while playing.
    carry: f32,
    /// The last error reading a frame (shown on the panel; playback stops).
    pub notice: Option<String>,
    /// Time the last frame took to read and upload.
    pub load_time: Duration,
    /// The frame last announced on stdout (`--announce-frames`).
    pub announced: Option<usize>,
    /// The frame being read ahead, on its own thread.
    pending: Option<(usize, ReadAhead)>,
}

/// A frame read on another thread, and how long the read took.
type ReadAhead = std::thread::JoinHandle<Result<(Frame, Duration), Error>>;

impl Playback {
    /// Opens the file and loads its first frame.
    pub fn open(
        gpu: &GpuContext,
        renderer: &mut Renderer,
        source: FileSource,
        base: &Style,
    ) -> Result<Self, Error> {
        let t0 = std::time::Instant::now();
        let trajectory = if source.follow {
            Trajectory::open_following(&source.path, source.format)?
        } else {
            Trajectory::open(&source.path, source.format)?
        };
        let index = source.frame;
        let frame = trajectory.read(index)?;
        let (state, style) = data::spheres(&frame, &source.style, base)?;
        UploadedSpheres::check_fits(gpu, state.len())?;
        let uploaded = UploadedSpheres::new(gpu, &state);
        renderer.set_lines(
            gpu,
            source
                .style
                .draw_box
                .then(|| data::box_edges(&frame, source.style.up))
                .as_deref(),
        );
        let mut source = source;
        set_walls(gpu, renderer, &mut source, &frame, index)?;
        Ok(Playback {
            trajectory,
            source,
            index,
            frame,
            state,
            uploaded,
            style,
            playing: false,
            carry: 0.0,
            notice: None,
            load_time: t0.elapsed(),
            announced: None,
            pending: None,
        })
    }

    /// Frames known (the index may still be growing).
    pub fn frames(&self) -> usize {
        self.trajectory.frames_known()
    }

    /// Shows frame `k` now (read on this thread), keeping the colour range
    /// of the first frame drawn unless the range is unset.
    pub fn show(&mut self, gpu: &GpuContext, renderer: &mut Renderer, k: usize) {
        let t = std::time::Instant::now();
        let result = self
            .trajectory
            .read(k)
            .and_then(|frame| self.apply(gpu, renderer, frame, k));
        self.load_time = t.elapsed();
        self.report(result);
    }

    fn report(&mut self, result: Result<(), Error>) {
        match result {
            Ok(()) => self.notice = None,
            Err(e) => {
                self.playing = false;
                self.notice = Some(e.to_string());
            }
        }
    }

    /// Puts `frame` (frame `k`) on screen.
    fn apply(
        &mut self,
        gpu: &GpuContext,
        renderer: &mut Renderer,
        frame: Frame,
        k: usize,
    ) -> Result<(), Error> {
        let mut style = self.source.style.clone();
        if style.color_by.is_some() && style.range.is_none() {
            style.range = Some(self.style.range);
        }
        let (state, out) = data::spheres(&frame, &style, &self.style)?;
        UploadedSpheres::check_fits(gpu, state.len())?;
        if state.len() > self.uploaded.capacity() {
            self.uploaded = UploadedSpheres::new(gpu, &state);
        } else {
            self.uploaded.update(gpu, &state);
        }
        renderer.set_lines(
            gpu,
            style
                .draw_box
                .then(|| data::box_edges(&frame, style.up))
                .as_deref(),
        );
        set_walls(gpu, renderer, &mut self.source, &frame, k)?;
        self.style = out;
        self.index = k;
        self.frame = frame;
        self.state = state;
        Ok(())
    }

    /// Re-applies the data style to the frame on screen (after the panel
    /// changed it); `reset_range` takes the colour range afresh.
    pub fn restyle(&mut self, gpu: &GpuContext, renderer: &mut Renderer, reset_range: bool) {
        if reset_range {
            self.source.style.range = None;
            let (_, out) = match data::spheres(&self.frame, &self.source.style, &self.style) {
                Ok(x) => x,
                Err(e) => {
                    self.notice = Some(e.to_string());
                    return;
                }
            };
            self.style.range = out.range;
        }
        let frame = std::mem::take(&mut self.frame);
        let result = self.apply(gpu, renderer, frame, self.index);
        self.report(result);
    }

    /// The frame after `k` in playback order: the next one, back to 0 after
    /// the last once the index is complete.
    fn following(&self, k: usize) -> usize {
        let n = self.frames();
        if k + 1 < n {
            k + 1
        } else if self.trajectory.is_indexed() {
            0
        } else {
            k
        }
    }

    /// Starts reading frame `k` on another thread, unless it is under way.
    fn prefetch(&mut self, k: usize) {
        if self.pending.as_ref().is_some_and(|(p, _)| *p == k) {
            return;
        }
        let t = self.trajectory.clone();
        self.pending = Some((
            k,
            std::thread::spawn(move || {
                let t0 = std::time::Instant::now();
                t.read(k).map(|f| (f, t0.elapsed()))
            }),
        ));
    }

    /// Advances playback by `dt` of wall time: one frame each 1/fps, read
    /// ahead on another thread so drawing never waits for the disk. When
    /// reading is slower than the rate, playback slows to it (no frame is
    /// skipped).
    pub fn tick(&mut self, gpu: &GpuContext, renderer: &mut Renderer, dt: Duration) {
        if !self.playing {
            return;
        }
        self.carry += dt.as_secs_f32() * self.source.fps.max(0.01);
        if self.carry < 1.0 {
            return;
        }
        let next = self.following(self.index);
        if next == self.index {
            self.carry = 0.0;
            return;
        }
        self.prefetch(next);
        if !self.pending.as_ref().is_some_and(|(_, h)| h.is_finished()) {
            self.carry = self.carry.min(1.0);
            return;
        }
        let (_, handle) = self.pending.take().expect("checked above");
        let result = match handle.join() {
            Ok(Ok((frame, took))) => {
                self.load_time = took;
                self.apply(gpu, renderer, frame, next)
            }
            Ok(Err(e)) => Err(e),
            Err(_) => Err(Error::Io {
                path: self.trajectory.path().to_path_buf(),
                source: std::io::Error::other(format!(
                    "reading frame {next} failed (the reader thread stopped)"
                )),
            }),
        };
        let ok = result.is_ok();
        self.report(result);
        self.carry = (self.carry - 1.0).min(1.0);
        if ok {
            let after = self.following(next);
            self.prefetch(after);
        }
    }

    /// The playback controls.
    pub fn panel(&mut self, ui: &mut egui::Ui, changed: &mut PanelChange) {
        let n = self.frames();
        ui.label(format!(
            "{}  ({} frame{}{})",
            self.trajectory
                .path()
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default(),
            n,
            if n == 1 { "" } else { "s" },
            match (self.trajectory.is_indexed(), self.source.follow) {
                (true, _) => "",
                (false, true) => ", following",
                (false, false) => ", indexing…",
            }
        ));
        if !self.trajectory.is_indexed() && !self.source.follow {
            let (done, total) = self.trajectory.index_progress();
            ui.add(egui::ProgressBar::new(done as f32 / total.max(1) as f32).desired_width(220.0));
        }
        let mut info = format!("{} particles", self.frame.len());
        if let Some(t) = self.frame.timestep {
            info += &format!("   step {t}");
        }
        if let Some(t) = self.frame.time {
            info += &format!("   t = {t:.4}");
        }
        ui.label(info);
        ui.label(
            egui::RichText::new(format!(
                "frame read in {:.1} ms",
                self.load_time.as_secs_f64() * 1e3
            ))
            .small(),
        );
        ui.horizontal(|ui| {
            let label = if self.playing {
                "pause (Space)"
            } else {
                "play (Space)"
            };
            if ui.button(label).clicked() {
                self.playing = !self.playing;
            }
            if ui.button("< prev").clicked() && self.index > 0 {
                changed.seek = Some(self.index - 1);
            }
            if ui.button("next >").clicked() && self.index + 1 < n {
                changed.seek = Some(self.index + 1);
            }
        });
        let mut k = self.index;
        if ui
            .add(egui::Slider::new(&mut k, 0..=n.saturating_sub(1)).text("frame"))
            .changed()
        {
            changed.seek = Some(k);
        }
        ui.add(
            egui::Slider::new(&mut self.source.fps, 0.25..=120.0)
                .logarithmic(true)
                .text("frames/s"),
        );
        ui.separator();
        let mut color = self.source.style.color_by.clone();
        egui::ComboBox::from_label("colour by")
            .selected_text(color.clone().unwrap_or_else(|| "own / type".into()))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut color, None, "own / type");
                for c in self.frame.numeric_columns() {
                    ui.selectable_value(&mut color, Some(c.clone()), c);
                }
            });
        if color != self.source.style.color_by {
            self.source.style.color_by = color;
            changed.restyle = true;
            changed.reset_range = true;
        }
        let mut cmap = self.style.colormap;
        egui::ComboBox::from_label("colormap")
            .selected_text(format!("{cmap:?}").to_lowercase())
            .show_ui(ui, |ui| {
                for c in [
                    Colormap::Viridis,
                    Colormap::Magma,
                    Colormap::Inferno,
                    Colormap::Plasma,
                    Colormap::Cividis,
                    Colormap::Turbo,
                ] {
                    ui.selectable_value(&mut cmap, c, format!("{c:?}").to_lowercase());
                }
            });
        self.style.colormap = cmap;
        if self.source.style.color_by.is_some() {
            ui.horizontal(|ui| {
                let (mut lo, mut hi) = self.style.range;
                let a = ui.add(egui::DragValue::new(&mut lo).speed(0.01).prefix("min "));
                let b = ui.add(egui::DragValue::new(&mut hi).speed(0.01).prefix("max "));
                if (a.changed() || b.changed()) && lo < hi {
                    self.style.range = (lo, hi);
                }
                if ui.button("fit").clicked() {
                    changed.restyle = true;
                    changed.reset_range = true;
                }
            });
        }
        // Radius: the file's (or a guess), a column, or one fixed value.
        let mut radius = self.source.style.radius.clone();
        let label = match &radius {
            RadiusFrom::Auto => "file / auto".to_string(),
            RadiusFrom::Fixed(_) => "fixed".to_string(),
            RadiusFrom::Column(c) => c.clone(),
        };
        let shown = self.state.positions.first().map_or(1.0, |p| p.w);
        egui::ComboBox::from_label("radius")
            .selected_text(label)
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut radius, RadiusFrom::Auto, "file / auto");
                ui.selectable_value(&mut radius, RadiusFrom::Fixed(shown), "fixed");
                for c in self.frame.numeric_columns() {
                    ui.selectable_value(&mut radius, RadiusFrom::Column(c.clone()), c);
                }
            });
        if let RadiusFrom::Fixed(r) = &mut radius {
            let speed = r.max(1e-6) * 0.01;
            ui.add(
                egui::DragValue::new(r)
                    .speed(speed)
                    .range(1e-6..=1e6)
                    .prefix("r = "),
            );
        }
        if radius != self.source.style.radius {
            self.source.style.radius = radius;
            changed.restyle = true;
        }
        if ui
            .checkbox(&mut self.source.style.draw_box, "box")
            .changed()
        {
            changed.restyle = true;
        }
        if let Some(p) = self.trajectory.problem() {
            ui.colored_label(egui::Color32::from_rgb(255, 190, 90), p);
        }
        if let Some(n) = &self.notice {
            ui.colored_label(egui::Color32::from_rgb(255, 120, 100), n);
        }
    }

    /// The legend's title: the colour column.
    pub fn legend_title(&self) -> String {
        self.source.style.color_by.clone().unwrap_or_default()
    }
}

/// What the playback panel asked for this frame.
#[derive(Default)]
pub struct PanelChange {
    pub seek: Option<usize>,
    pub restyle: bool,
    pub reset_range: bool,
}

/// Draws the walls of `source` for `frame` (frame `k`), in the world its
/// up axis makes; none without walls.
fn set_walls(
    gpu: &GpuContext,
    renderer: &mut Renderer,
    source: &mut FileSource,
    frame: &Frame,
    k: usize,
) -> Result<(), Error> {
    let up = source.style.up;
    let surface = match &mut source.walls {
        Some(w) => Some(data::surface_to_world(w.surface_for(k, frame.time)?, up)),
        None => None,
    };
    renderer.set_walls(gpu, surface.as_ref());
    Ok(())
}
