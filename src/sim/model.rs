//! What an engine steps by: [`Physics`], the [`SimParams`] uniform and the
//! [`PairTable`] of the run's materials, built together so that they
//! agree (the table's history flag follows the uniform's model).

use std::ops::Deref;
use std::sync::Arc;

use super::geometry::{Servos, Walls};
use super::{PairTable, SimParams};
use crate::Error;

/// A run's physics: the uniform (stepping, boundaries, the contact model's
/// codes) and the pair coefficients. Every engine takes one; a bare
/// [`SimParams`] converts into one material ([`PairTable::of`]), so
/// single-material code passes `SimParams` as it is. Derefs to the
/// uniform.
#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    pub params: SimParams,
    pub pairs: Arc<PairTable>,
    /// The walls of any shape (`[[walls]]`); none by default.
    pub walls: Arc<Walls>,
    /// The run's step at which the engine's first step is (the walls move
    /// with the run's time, `step · dt`): 0 for a fresh run; a pour's
    /// rebuild and a restart set it.
    pub first_step: u64,
    /// Where the servo walls start: `None` where the case puts them (a
    /// fresh run), a restart's where its checkpoint left them.
    pub servos: Option<Servos>,
}

impl Physics {
    /// `params` with the table `pairs` (its history flag set from
    /// `params`' model), checked.
    pub fn new(params: SimParams, pairs: PairTable) -> Result<Self, Error> {
        params.validate()?;
        let pairs = pairs.for_params(&params);
        pairs.validate()?;
        Ok(Physics {
            params,
            pairs: Arc::new(pairs),
            walls: Arc::default(),
            first_step: 0,
            servos: None,
        })
    }

    /// One material: `params`' own coefficients.
    pub fn single(params: SimParams) -> Self {
        Physics {
            pairs: Arc::new(PairTable::of(&params)),
            params,
            walls: Arc::default(),
            first_step: 0,
            servos: None,
        }
    }

    /// Checks every sphere's type (its `omega.w`) is one of the table's:
    /// a whole number below the number of types.
    pub fn check_types(&self, state: &super::ParticleState) -> Result<(), Error> {
        let types = self.pairs.types;
        match state
            .omegas
            .iter()
            .position(|w| !(w.w >= 0.0 && w.w.fract() == 0.0 && w.w < types as f32))
        {
            None => Ok(()),
            Some(i) => Err(Error::invalid(format!(
                "sphere {i} is of type {} (its omega.w), but the run has {types} material{}: \
                 types are 0 to {}",
                state.omegas[i].w,
                if types == 1 { "" } else { "s" },
                types - 1
            ))),
        }
    }

    /// This physics for spheres of radius at most `r_max`: the detection
    /// reach beyond touching that JKR contacts in tension need
    /// ([`SimParams::cohesion_reach`], 0 without JKR). Every engine calls
    /// it on its spheres.
    pub fn for_radius(mut self, r_max: f32) -> Self {
        self.params.cohesion_reach =
            super::contact::cohesion::jkr_reach(&self.params, &self.pairs.entries, r_max);
        self
    }

    /// [`Physics::for_radius`] of the largest sphere of `state`.
    pub fn for_state(self, state: &super::ParticleState) -> Self {
        let r_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
        self.for_radius(r_max)
    }

    /// This physics with `walls` (their pair-table columns set, which the
    /// table must have: [`Walls::with_bodies`] gives the materials the
    /// table needs beyond the ground's), checked.
    pub fn with_walls(mut self, walls: Walls) -> Result<Self, Error> {
        walls.validate().map_err(Error::invalid)?;
        if self.params.response() != super::Response::Dem && !walls.is_empty() {
            return Err(Error::invalid(
                "walls ([[walls]]) need the dem response: they push with contact forces",
            ));
        }
        if let Some(w) = walls.list.iter().find(|w| w.body >= self.pairs.bodies) {
            return Err(Error::invalid(format!(
                "wall {} is made of body {}, but the pair table has {} bodies",
                w.name, w.body, self.pairs.bodies
            )));
        }
        self.walls = Arc::new(walls);
        Ok(self)
    }

    /// Where the engine's servo walls start ([`Physics::servos`]).
    pub fn start_servos(&self) -> Servos {
        self.servos
            .clone()
            .unwrap_or_else(|| Servos::new(&self.walls))
    }

    /// The time at the run's step `step`, counted from the run's start
    /// whatever step the engine began at (a restart's), s.
    #[inline]
    pub fn time_of_run_step(&self, step: u64) -> f64 {
        step as f64 * self.params.dt as f64
    }

    /// The run's time at the engine's step `step` (steps it has done), s.
    #[inline]
    pub fn time_at(&self, step: u64) -> f64 {
        (self.first_step + step) as f64 * self.params.dt as f64
    }

    /// Whether contacts keep history (a tangential spring, or some pair
    /// with rolling or twisting resistance).
    pub fn needs_history(&self) -> bool {
        self.pairs.history != 0
    }
}

impl From<SimParams> for Physics {
    fn from(params: SimParams) -> Self {
        Physics::single(params)
    }
}

impl From<&Physics> for Physics {
    fn from(p: &Physics) -> Self {
        p.clone()
    }
}

impl Deref for Physics {
    type Target = SimParams;

    fn deref(&self) -> &SimParams {
        &self.params
    }
}
