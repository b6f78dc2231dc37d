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
    /// Padding to a multiple of 16 bytes, as uniform buffers need (WGSL
    /// cannot pad with an array in a uniform, hence three fields).
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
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
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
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
        Ok(())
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
