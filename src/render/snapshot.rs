//! A simulation state drawn offscreen to an image, frame after frame:
//! what `jostle render` and the Python package's `Simulation.render` share.

use glam::Vec3;

use crate::Error;
use crate::gpu::{GpuContext, StateBuffers};
use crate::sim::geometry::{Servos, Surface};
use crate::sim::{ParticleState, Physics, SimParams};

use super::{
    MeshResolution, OFFSCREEN_FORMAT, OVERLAY_FORMAT, OffscreenTarget, OrbitCamera, Overlay,
    RenderMode, Renderer, SphereBuffers, Style, UploadedSpheres, data, draw_to_image,
};

/// How a snapshot is drawn and from where.
#[derive(Clone, Copy, Debug)]
pub struct SnapshotView {
    pub mode: RenderMode,
    pub style: Style,
    pub camera: OrbitCamera,
    /// Image width and height, pixels.
    pub size: (u32, u32),
    /// Whether the colour legend is drawn (it is only for colormaps).
    pub legend: bool,
}

/// A renderer, its offscreen target and, for CPU states, the vertex
/// buffers they are uploaded to, kept from one snapshot to the next.
pub struct Snapshot {
    renderer: Renderer,
    overlay: Overlay,
    target: Option<OffscreenTarget>,
    uploaded: Option<UploadedSpheres>,
}

impl Snapshot {
    pub fn new(ctx: &GpuContext, mesh: MeshResolution) -> Result<Self, Error> {
        Ok(Snapshot {
            renderer: Renderer::new(ctx, OFFSCREEN_FORMAT, mesh)?,
            overlay: Overlay::new(ctx, OVERLAY_FORMAT),
            target: None,
            uploaded: None,
        })
    }

    /// Draws `state` and reads the image back. The spheres come from
    /// `on_gpu` (a GPU engine's buffers on this device) when given, else
    /// from `state`, uploaded. A periodic domain is drawn as its box.
    pub fn draw(
        &mut self,
        ctx: &GpuContext,
        params: &SimParams,
        state: &ParticleState,
        on_gpu: Option<&StateBuffers>,
        walls: Option<&Surface>,
        view: &SnapshotView,
    ) -> Result<image::RgbaImage, Error> {
        if self.target.as_ref().map(|t| t.size()) != Some(view.size) {
            self.target = Some(OffscreenTarget::new(ctx, view.size.0, view.size.1)?);
        }
        self.renderer
            .set_lines(ctx, data::domain_edges(params, state).as_deref());
        self.renderer.set_walls(ctx, walls);
        let spheres = match on_gpu {
            Some(buffers) => SphereBuffers::of(buffers),
            None => {
                match &mut self.uploaded {
                    Some(u) if u.capacity() >= state.len() => u.update(ctx, state),
                    _ => {
                        UploadedSpheres::check_fits(ctx, state.len())?;
                        self.uploaded = Some(UploadedSpheres::new(ctx, state));
                    }
                }
                self.uploaded.as_ref().expect("just set").buffers()
            }
        };
        draw_to_image(
            ctx,
            &mut self.renderer,
            view.legend.then_some(&mut self.overlay),
            self.target.as_ref().expect("just set"),
            &view.camera,
            &view.style,
            view.mode,
            &spheres,
            Some(state),
            None,
        )
    }
}

/// The camera that frames `state` and the ground beneath it (and a
/// periodic domain), turned to `yaw` and `pitch` (degrees) when given and
/// zoomed in by `zoom`.
pub fn framing(
    params: &SimParams,
    state: &ParticleState,
    walls: Option<&Surface>,
    yaw: Option<f32>,
    pitch: Option<f32>,
    zoom: Option<f32>,
) -> OrbitCamera {
    let (mut lo, mut hi) = data::sim_bounds(params, state);
    // The walls are framed too (a drum, not only its bed).
    for p in walls.iter().flat_map(|s| &s.points) {
        (lo, hi) = (lo.min(*p), hi.max(*p));
    }
    aim(OrbitCamera::framing(lo, hi), yaw, pitch, zoom)
}

/// The walls of `physics` (`[[walls]]`) where they stand at `time`, moved
/// by `servos`: a surface whose endless planes and tubes are cut to cover
/// `state`'s spheres, as `run --walls-out` writes it. `None` without
/// walls.
pub fn wall_surface(
    physics: &Physics,
    state: &ParticleState,
    time: f64,
    servos: Option<&Servos>,
) -> Option<Surface> {
    if physics.walls.is_empty() {
        return None;
    }
    let mut placed = physics.walls.at(time);
    if let Some(s) = servos {
        s.apply(&mut placed);
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in &state.positions {
        (lo, hi) = (lo.min(p.truncate() - p.w), hi.max(p.truncate() + p.w));
    }
    if state.is_empty() {
        (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
    }
    Some(Surface::of_walls(&placed, lo, hi))
}

/// `camera` turned to `yaw` and `pitch` (degrees) and zoomed in by `zoom`
/// where they are given.
pub fn aim(
    mut camera: OrbitCamera,
    yaw: Option<f32>,
    pitch: Option<f32>,
    zoom: Option<f32>,
) -> OrbitCamera {
    if let Some(y) = yaw {
        camera.yaw = y.to_radians();
    }
    if let Some(p) = pitch {
        camera.pitch = p.to_radians().clamp(-1.5, 1.5);
    }
    if let Some(z) = zoom.filter(|z| z.is_finite() && *z > 0.0) {
        camera.distance /= z;
    }
    camera
}
