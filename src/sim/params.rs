//! The simulation parameters, shared with the shaders as a uniform.

use bytemuck::{Pod, Zeroable};

use crate::Error;

/// Physical parameters of a step, and the few settings that shape a run.
///
/// This struct is `#[repr(C)]` and [`Pod`]: the GPU engines upload it as is,
/// and `src/gpu/common.wgsl` declares `struct SimParams` field for field
/// (a test checks the two stay in step). Units are SI.
///
/// | field | default |
/// |---|---|
/// | `gravity` | (0, −9.81, 0) m/s² |
/// | `dt` | 0.005 s |
/// | `ground_height` | 0 m |
/// | `restitution` | 0.8 |
/// | `radius` | 0.05 m |
/// | `workgroup_size` | 128 |
/// | `seed` | 1 |
/// | `response` | 0 (`none`: detection only, as in the paper) |
/// | `stiffness` | 8000 N/m |
/// | `damping` | 2 N·s/m |
/// | `tangential_damping` | 1 N·s/m |
/// | `friction` | 0.5 |
/// | `density` | 3.7302 kg/m³ (a 0.1 m sphere weighs 1/64 kg, as in `bench fall`) |
/// | `wall_half_extent` | 0 (no walls) |
///
/// ## Choosing dt for `dem`
///
/// A contact between spheres of mass m lasts about t_c = π·√(m_eff/k), with
/// m_eff = m/2 for two equal spheres (m for a sphere on the ground).
/// Symplectic Euler needs many steps per contact to be accurate and blows
/// up beyond dt ≈ t_c/1.6; jostle asks for dt ≤ t_c/10
/// ([`SimParams::dem_dt_bound`]) and warns above it. The bench-fall spheres
/// (r = 0.1 m, m = 1/64 kg, k = 8000 N/m) have t_c ≈ 3.1 ms, so dt = 1e-4 s.
/// The dashpots are explicit too: with γ N·s/m per contact and a dozen
/// contacts, dt must stay under m_eff/(12·γ) (3.3e-4 s there).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SimParams {
    /// Gravitational acceleration, m/s². Default (0, −9.81, 0).
    pub gravity: [f32; 3],
    /// Time step of the explicit Euler integration, s. Default 0.005.
    pub dt: f32,
    /// Height h of the ground plane y = h, m. Default 0.
    pub ground_height: f32,
    /// Coefficient of restitution of the ground bounce: the normal velocity
    /// is reversed and scaled by this. 1 is perfectly elastic, 0 stops the
    /// sphere dead. Default 0.8.
    pub restitution: f32,
    /// Radius given to every sphere by the built-in scenes, m. The state
    /// keeps a radius per sphere (`position.w`), so loaded or later
    /// polydisperse scenes may differ. Default 0.05.
    pub radius: f32,
    /// Invocations per workgroup (n in the paper's m×n) for the GPU engines,
    /// a power of two; also how the `aligned` scene groups its spheres.
    /// Default 128.
    pub workgroup_size: u32,
    /// Seed of the scene generator: the same seed gives the same scene on
    /// every engine. Default 1.
    pub seed: u32,
    /// Sphere–sphere response: [`Response::None`] (0, the paper's
    /// detection only, ground bounce by restitution) or [`Response::Dem`]
    /// (1, spring–dashpot contact forces for spheres, ground and walls).
    pub response: u32,
    /// `dem`: normal spring stiffness k, N/m. Default 8000.
    pub stiffness: f32,
    /// `dem`: normal dashpot γn, N·s/m, acting while the contact closes
    /// (so a contact never pulls). Default 2.
    pub damping: f32,
    /// `dem`: tangential viscous coefficient γt, N·s/m, the tangential
    /// force capped by Coulomb friction μ·|Fn|. Default 1.
    pub tangential_damping: f32,
    /// `dem`: Coulomb friction coefficient μ. Default 0.5.
    pub friction: f32,
    /// Density the scenes give spheres their mass from (velocity.w =
    /// ρ·4/3·π·r³), kg/m³. Default 3.7302.
    pub density: f32,
    /// `dem`: half-width of optional box walls at |x| = |z| = L around the
    /// origin, m; 0 means open sides. Default 0.
    pub wall_half_extent: f32,
}

/// Sphere–sphere response.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Response {
    /// Detection only, as in the paper; the ground bounces by restitution.
    None,
    /// Linear spring–dashpot contact forces (sphere–sphere, ground, walls),
    /// semi-implicit Euler.
    Dem,
}

impl Response {
    pub fn code(self) -> u32 {
        match self {
            Response::None => 0,
            Response::Dem => 1,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Response::None => "none",
            Response::Dem => "dem",
        }
    }
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            gravity: [0.0, -9.81, 0.0],
            dt: 0.005,
            ground_height: 0.0,
            restitution: 0.8,
            radius: 0.05,
            workgroup_size: 128,
            seed: 1,
            response: 0,
            stiffness: 8000.0,
            damping: 2.0,
            tangential_damping: 1.0,
            friction: 0.5,
            density: 3.7302,
            wall_half_extent: 0.0,
        }
    }
}

impl SimParams {
    /// Checks every field, so that no engine ever sees a value it cannot
    /// handle. The message names the value, the allowed range and the flag
    /// that sets it.
    pub fn validate(&self) -> Result<(), Error> {
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return Err(Error::invalid(format!(
                "gravity {:?} is not finite: give three finite numbers (--gravity X,Y,Z)",
                self.gravity
            )));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::invalid(format!(
                "dt = {} is not a positive finite time step: use e.g. --dt 0.005",
                self.dt
            )));
        }
        if !self.ground_height.is_finite() {
            return Err(Error::invalid(format!(
                "ground height {} is not finite (--ground)",
                self.ground_height
            )));
        }
        if !(self.restitution.is_finite() && (0.0..=1.0).contains(&self.restitution)) {
            return Err(Error::invalid(format!(
                "restitution = {} is outside [0, 1]: use e.g. --restitution 0.8",
                self.restitution
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::invalid(format!(
                "radius = {} must be a positive finite length in metres: use e.g. --radius 0.05",
                self.radius
            )));
        }
        if !self.workgroup_size.is_power_of_two() {
            return Err(Error::invalid(format!(
                "workgroup size {} is not a power of two: use one of 8, 16, 32, 64, 128, 256 (--workgroup-size)",
                self.workgroup_size
            )));
        }
        if self.response > 1 {
            return Err(Error::invalid(format!(
                "response code {} is not none (0) or dem (1)",
                self.response
            )));
        }
        let positive = [
            ("stiffness", self.stiffness, "--stiffness"),
            ("density", self.density, "--density"),
        ];
        for (name, v, flag) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must be positive and finite ({flag})"
                )));
            }
        }
        let non_negative = [
            ("damping", self.damping, "--damping"),
            (
                "tangential damping",
                self.tangential_damping,
                "--tangential-damping",
            ),
            ("friction", self.friction, "--friction"),
            ("wall half-extent", self.wall_half_extent, "--walls"),
        ];
        for (name, v, flag) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must be zero or positive and finite ({flag})"
                )));
            }
        }
        Ok(())
    }

    /// The response mode.
    pub fn response(&self) -> Response {
        if self.response == 1 {
            Response::Dem
        } else {
            Response::None
        }
    }

    /// Mass of a sphere of radius `r` at this density, kg.
    pub fn mass_of(&self, r: f32) -> f32 {
        self.density * 4.0 / 3.0 * std::f32::consts::PI * r * r * r
    }

    /// The largest dt `dem` accepts without a warning for spheres whose
    /// smallest mass is `min_mass`: a tenth of the shortest contact time
    /// π·√(m_eff/k), m_eff = m/2 for two equal spheres, and small enough
    /// that the explicit dashpots stay stable for a sphere with a dozen
    /// contacts (12·γ·dt ≤ m_eff, γ the larger of γn and γt).
    pub fn dem_dt_bound(&self, min_mass: f32) -> f32 {
        let m_eff = 0.5 * min_mass;
        let contact = std::f32::consts::PI * (m_eff / self.stiffness).sqrt() / 10.0;
        let gamma = self.damping.max(self.tangential_damping);
        if gamma > 0.0 {
            contact.min(m_eff / (12.0 * gamma))
        } else {
            contact
        }
    }

    /// Gravity as a vector.
    pub fn gravity(&self) -> glam::Vec3 {
        glam::Vec3::from_array(self.gravity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_as_documented() {
        let p = SimParams::default();
        p.validate().unwrap();
        assert_eq!(p.gravity, [0.0, -9.81, 0.0]);
        assert_eq!(p.dt, 0.005);
        assert_eq!(p.workgroup_size, 128);
        assert_eq!(std::mem::size_of::<SimParams>() % 16, 0);
    }

    #[test]
    fn each_bad_value_is_rejected_with_its_name() {
        let cases: Vec<(SimParams, &str)> = vec![
            (
                SimParams {
                    dt: 0.0,
                    ..Default::default()
                },
                "dt = 0",
            ),
            (
                SimParams {
                    dt: -1.0,
                    ..Default::default()
                },
                "dt = -1",
            ),
            (
                SimParams {
                    dt: f32::NAN,
                    ..Default::default()
                },
                "dt = NaN",
            ),
            (
                SimParams {
                    radius: 0.0,
                    ..Default::default()
                },
                "radius = 0",
            ),
            (
                SimParams {
                    radius: f32::INFINITY,
                    ..Default::default()
                },
                "radius = inf",
            ),
            (
                SimParams {
                    restitution: 1.5,
                    ..Default::default()
                },
                "restitution = 1.5",
            ),
            (
                SimParams {
                    workgroup_size: 96,
                    ..Default::default()
                },
                "workgroup size 96",
            ),
            (
                SimParams {
                    gravity: [0.0, f32::NAN, 0.0],
                    ..Default::default()
                },
                "gravity",
            ),
        ];
        for (p, needle) in cases {
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} should mention {needle:?}");
        }
    }
}
