//! Particle state: four linear arrays of `vec4<f32>`, laid out exactly as
//! the GPU buffers are.

use glam::Vec4;

use crate::Error;

/// The state of N spheres, structure of arrays, one `Vec4` per sphere in
/// each array:
///
/// - `omegas[i]` = (ωx, ωy, ωz, 0): angular velocity in rad/s (`dem`
///   turns spheres through their contacts' torques; w is unused, 0).
///
/// - `positions[i]` = (x, y, z, r): centre in metres and radius in metres.
///   On the GPU this same buffer is the instance buffer that is drawn.
/// - `velocities[i]` = (vx, vy, vz, m): velocity in m/s and mass in kg (the
///   mass matters only to the `dem` response).
/// - `colours[i]` = (r, g, b, collided): the sphere's colour in [0, 1], and
///   `collided` = 1 when the sphere overlapped another in the last step,
///   else 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleState {
    pub positions: Vec<Vec4>,
    pub velocities: Vec<Vec4>,
    pub colours: Vec<Vec4>,
    pub omegas: Vec<Vec4>,
}

impl ParticleState {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no spheres.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Radius of sphere `i`.
    pub fn radius(&self, i: usize) -> f32 {
        self.positions[i].w
    }

    /// Whether sphere `i` overlapped another sphere in the last step.
    pub fn collided(&self, i: usize) -> bool {
        self.colours[i].w != 0.0
    }

    /// Number of spheres flagged as colliding in the last step.
    pub fn colliding_count(&self) -> u32 {
        self.colours.iter().filter(|c| c.w != 0.0).count() as u32
    }

    /// Checks the state is usable: arrays of equal, non-zero length, every
    /// number finite, every radius positive. The message names the first
    /// offending sphere.
    pub fn validate(&self) -> Result<(), Error> {
        let n = self.positions.len();
        if n == 0 {
            return Err(Error::invalid(
                "the state has no spheres (N = 0): give at least one sphere (-n 1 or more)",
            ));
        }
        if self.velocities.len() != n || self.colours.len() != n || self.omegas.len() != n {
            return Err(Error::invalid(format!(
                "state arrays differ in length: {} positions, {} velocities, {} colours, {} angular velocities",
                n,
                self.velocities.len(),
                self.colours.len(),
                self.omegas.len()
            )));
        }
        if let Some(i) = self.first_non_finite() {
            return Err(Error::NonFinite(format!(
                "sphere {i} has a non-finite value (position {}, velocity {}, angular velocity {})",
                self.positions[i], self.velocities[i], self.omegas[i]
            )));
        }
        if let Some(i) = (0..n).find(|&i| self.positions[i].w <= 0.0) {
            return Err(Error::invalid(format!(
                "sphere {i} has radius {} ≤ 0: every radius must be positive",
                self.positions[i].w
            )));
        }
        Ok(())
    }

    /// Checks `params` and this state together, as every engine does before
    /// it starts: valid parameters, a valid state, and under `dem` positive
    /// masses.
    pub fn validate_for(&self, params: &super::SimParams) -> Result<(), Error> {
        params.validate()?;
        self.validate()?;
        if params.response() == super::Response::Dem {
            self.validate_masses()?;
            params.validate_period(self.positions.iter().map(|p| p.w).fold(0.0, f32::max))?;
        } else if params.periodic != 0 {
            return Err(Error::invalid(
                "periodic boundaries act on contacts: use them with --response dem",
            ));
        }
        Ok(())
    }

    /// Checks every mass is positive, as the `dem` response divides by it.
    pub fn validate_masses(&self) -> Result<(), Error> {
        match self
            .velocities
            .iter()
            .position(|v| !(v.w > 0.0 && v.w.is_finite()))
        {
            Some(i) => Err(Error::invalid(format!(
                "sphere {i} has mass {} (velocity.w): the dem response needs positive masses",
                self.velocities[i].w
            ))),
            None => Ok(()),
        }
    }

    /// A state of `n` spheres with every array zero.
    pub fn zeroed(n: usize) -> Self {
        ParticleState {
            positions: vec![Vec4::ZERO; n],
            velocities: vec![Vec4::ZERO; n],
            colours: vec![Vec4::ZERO; n],
            omegas: vec![Vec4::ZERO; n],
        }
    }

    /// The state with its spheres in another order: sphere `k` of the
    /// result is sphere `order[k]` of this one.
    pub fn gathered(&self, order: &[u32]) -> Self {
        let g = |v: &[Vec4]| -> Vec<Vec4> { order.iter().map(|&i| v[i as usize]).collect() };
        ParticleState {
            positions: g(&self.positions),
            velocities: g(&self.velocities),
            colours: g(&self.colours),
            omegas: g(&self.omegas),
        }
    }

    /// The inverse of [`gathered`](Self::gathered): slot `k` of this state
    /// holds sphere `ids[k]` of the result.
    pub fn scattered(&self, ids: &[u32]) -> Self {
        let mut out = ParticleState::zeroed(self.len());
        for (slot, &id) in ids.iter().enumerate() {
            let id = id as usize;
            out.positions[id] = self.positions[slot];
            out.velocities[id] = self.velocities[slot];
            out.colours[id] = self.colours[slot];
            out.omegas[id] = self.omegas[slot];
        }
        out
    }

    /// Wraps every position into the periodic domain of `params` (a no-op
    /// without periodic axes); engines do this to their start state.
    pub fn wrap_into(&mut self, params: &super::SimParams) {
        if params.periodic != 0 {
            for p in &mut self.positions {
                *p = super::physics::wrap(p.truncate(), params).extend(p.w);
            }
        }
    }

    /// The smallest radius.
    pub fn min_radius(&self) -> f32 {
        self.positions
            .iter()
            .map(|p| p.w)
            .fold(f32::INFINITY, f32::min)
    }

    /// The smallest mass.
    pub fn min_mass(&self) -> f32 {
        self.velocities
            .iter()
            .map(|v| v.w)
            .fold(f32::INFINITY, f32::min)
    }

    /// [`Error::Diverged`] for sphere `i` at `step`.
    pub fn diverged(&self, i: usize, step: u64) -> Error {
        Error::Diverged {
            step,
            sphere: i,
            position: self.positions[i],
            velocity: self.velocities[i],
        }
    }

    /// Index of the first sphere with a non-finite position, velocity or
    /// angular velocity.
    pub fn first_non_finite(&self) -> Option<usize> {
        (0..self.len()).find(|&i| {
            !self.positions[i].is_finite()
                || !self.velocities[i].is_finite()
                || !self.omegas[i].is_finite()
        })
    }
}
