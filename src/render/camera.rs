//! An orbit camera: yaw and pitch around a target, at a distance.

use glam::{Mat4, Vec3};

/// Looks at `target` from `distance` away, `yaw` around the vertical axis
/// and `pitch` above the horizon (radians). Perspective with `fov_y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::ZERO,
            distance: 5.0,
            yaw: 0.6,
            pitch: 0.45,
            fov_y: 45f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// A camera that frames the sphere around `lo`..`hi` (a bounding box of
    /// the scene) with a little margin, from the default direction.
    pub fn framing(lo: Vec3, hi: Vec3) -> Self {
        let fov_y = OrbitCamera::default().fov_y;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        OrbitCamera {
            target: (lo + hi) * 0.5,
            distance: radius / (fov_y * 0.5).sin() * 1.05,
            ..Default::default()
        }
    }

    /// Eye position, world space.
    pub fn eye(&self) -> Vec3 {
        let dir = Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        self.target + dir * self.distance
    }

    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye(), self.target, Vec3::Y)
    }

    /// Perspective projection (wgpu's 0..1 depth), with near and far planes
    /// placed around the target so depth precision follows the scene.
    pub fn proj(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 100.0 + 1000.0;
        Mat4::perspective_rh(self.fov_y, aspect, near, far)
    }

    /// Turns by `dx`, `dy` radians; pitch stays short of the poles.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx;
        self.pitch = (self.pitch + dy).clamp(-1.5, 1.5);
    }

    /// Scales the distance by `factor` (< 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(1e-3, 1e6);
    }

    /// Moves the target in the view plane by fractions of the distance.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let view = self.view();
        let right = view.row(0).truncate();
        let up = view.row(1).truncate();
        self.target += (-right * dx + up * dy) * self.distance;
    }
}
