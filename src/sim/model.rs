//! What an engine steps by: [`Physics`], the [`SimParams`] uniform and the
//! [`PairTable`] of the run's materials, built together so that they
//! agree (the table's history flag follows the uniform's model).

use std::ops::Deref;
use std::sync::Arc;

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
        })
    }

    /// One material: `params`' own coefficients.
    pub fn single(params: SimParams) -> Self {
        Physics {
            pairs: Arc::new(PairTable::of(&params)),
            params,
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
