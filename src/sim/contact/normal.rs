//! The normal force: the elastic part of the normal model (hooke or
//! hertz; under JKR cohesion the JKR curve), then the dashpot of
//! [`super::damping`], then the cohesion of [`super::cohesion`].

use super::cohesion::{cohesive_force, is_jkr, jkr_force, jkr_radius};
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
    /// Total normal force along n (elastic, dashpot, cohesion), N;
    /// negative under [`super::DampingMode::Always`] and cohesion.
    pub force: f32,
    /// Secant stiffness of the Hertz or Hooke part, N/m (for the EPSD
    /// rolling stiffness).
    pub stiffness: f32,
    /// Contact radius a, m: √(R*δ), or the JKR radius.
    pub radius: f32,
    /// What caps friction, rolling and twisting: |Fn|, or with cohesion
    /// [`super::cohesion::cohesive_force`]'s load, N.
    pub load: f32,
    /// The dashpot's part of `force`, N (what it adds to the elastic
    /// part, as the damping mode says): the energy ledger's normal
    /// damping (`super::energy`).
    pub dashpot: f32,
}

/// Elastic force, secant stiffness, dashpot stiffness and contact radius
/// of the normal model (the JKR curve for a JKR pair, which needs hertz).
#[inline(always)]
pub fn normal_elastic(c: &Contact, p: &SimParams, k: &PairCoeffs) -> (f32, f32, f32, f32) {
    match p.normal_model() {
        NormalModel::Hooke => (
            k.stiffness * c.overlap,
            k.stiffness,
            k.stiffness,
            (c.r_eff * c.overlap).sqrt(),
        ),
        NormalModel::Hertz => {
            if is_jkr(p, k) {
                return jkr_elastic(c, k);
            }
            let a = (c.r_eff * c.overlap).sqrt();
            let kn = 4.0 / 3.0 * k.e_star * a;
            (kn * c.overlap, kn, 5.0 / 3.0 * k.e_star * a, a)
        }
    }
}

/// [`normal_elastic`] of a JKR pair: out of line, so that the contacts
/// without cohesion keep a short inlined path.
#[cold]
#[inline(never)]
fn jkr_elastic(c: &Contact, k: &PairCoeffs) -> (f32, f32, f32, f32) {
    let a = jkr_radius(c.overlap, c.r_eff, k);
    let kn = 4.0 / 3.0 * k.e_star * a;
    (jkr_force(a, c.r_eff, k), kn, 5.0 / 3.0 * k.e_star * a, a)
}

/// The normal force: elastic part, dashpot as the damping mode says,
/// cohesion.
#[inline(always)]
pub fn normal_force(c: &Contact, p: &SimParams, k: &PairCoeffs) -> Normal {
    let (elastic, kn, kd, radius) = normal_elastic(c, p, k);
    let gamma = damping_coefficient(k.damping, p, kd, c.m_eff);
    let vn = c.v_rel.dot(c.n);
    let damped = normal_dashpot(elastic, gamma, vn, p);
    let (force, load) = cohesive_force(damped, elastic, c, p, k);
    Normal {
        force,
        stiffness: kn,
        radius,
        load,
        dashpot: damped - elastic,
    }
}
