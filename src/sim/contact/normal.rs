//! The normal force: the elastic part of the normal model (hooke or
//! hertz), then the dashpot of [`super::damping`].

use super::damping::{damping_coefficient, normal_dashpot};
use super::{Contact, PairCoeffs};
use crate::sim::SimParams;

model_enum! {
    /// Normal force model of `dem` contacts.
    NormalModel {
        /// Linear spring k·δ (N/m), k the pair's stiffness.
        Hooke = 0, "hooke";
        /// Hertz: 4/3·E*·√R*·δ^{3/2}, E* of the pair from the two
        /// materials' Young's moduli and Poisson's ratios.
        Hertz = 1, "hertz";
    }
}

/// The normal part of a contact force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normal {
    /// Total normal force along n (elastic and dashpot), N; negative only
    /// under [`super::DampingMode::Always`].
    pub force: f32,
    /// Secant stiffness Fe/δ, N/m (for the EPSD rolling stiffness).
    pub stiffness: f32,
    /// Contact radius a = √(R*δ), m.
    pub radius: f32,
}

/// Elastic force, secant stiffness and dashpot stiffness of the normal
/// model.
#[inline]
pub fn normal_elastic(c: &Contact, p: &SimParams, k: &PairCoeffs) -> (f32, f32, f32) {
    match p.normal_model() {
        NormalModel::Hooke => (k.stiffness * c.overlap, k.stiffness, k.stiffness),
        NormalModel::Hertz => {
            let a = (c.r_eff * c.overlap).sqrt();
            let kn = 4.0 / 3.0 * k.e_star * a;
            (kn * c.overlap, kn, 5.0 / 3.0 * k.e_star * a)
        }
    }
}

/// The normal force: elastic part and dashpot as the damping mode says.
#[inline]
pub fn normal_force(c: &Contact, p: &SimParams, k: &PairCoeffs) -> Normal {
    let (elastic, kn, kd) = normal_elastic(c, p, k);
    let gamma = damping_coefficient(k.damping, p, kd, c.m_eff);
    let vn = c.v_rel.dot(c.n);
    Normal {
        force: normal_dashpot(elastic, gamma, vn, p),
        stiffness: kn,
        radius: (c.r_eff * c.overlap).sqrt(),
    }
}
