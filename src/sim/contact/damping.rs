//! The dashpots: what a damping coefficient holds ([`DampingForm`]) and
//! when the normal dashpot acts ([`DampingMode`]).

use crate::sim::SimParams;

model_enum! {
    /// When the normal dashpot acts.
    DampingMode {
        /// Only while the contact closes: the force never pulls.
        Closing = 0, "closing";
        /// Always: the force may pull as the spheres separate.
        Always = 1, "always";
        /// Always, the total normal force clamped at ≥ 0.
        NoTension = 2, "no-tension";
    }
}

model_enum! {
    /// What the damping coefficients hold.
    DampingForm {
        /// γ in N·s/m.
        Absolute = 0, "absolute";
        /// γ per unit effective mass, 1/s (LAMMPS' gamma_n, gamma_t).
        PerMass = 1, "per-mass";
        /// A dimensionless ratio ζ: γ = 2ζ·√(k·m*).
        Ratio = 2, "ratio";
    }
}

/// The dashpot coefficient, N·s/m, for `value` in `p`'s damping form, a
/// dashpot stiffness `k` and effective mass `m_eff`.
#[inline]
pub fn damping_coefficient(value: f32, p: &SimParams, k: f32, m_eff: f32) -> f32 {
    match p.damping_form() {
        DampingForm::Absolute => value,
        DampingForm::PerMass => value * m_eff,
        DampingForm::Ratio => 2.0 * value * (k * m_eff).sqrt(),
    }
}

/// The normal force from its elastic part, the dashpot γ and the normal
/// velocity vn (< 0 closing), as the damping mode says.
#[inline]
pub fn normal_dashpot(elastic: f32, gamma: f32, vn: f32, p: &SimParams) -> f32 {
    match p.damping_mode() {
        DampingMode::Closing => {
            if vn < 0.0 {
                elastic - gamma * vn
            } else {
                elastic
            }
        }
        DampingMode::Always => elastic - gamma * vn,
        DampingMode::NoTension => (elastic - gamma * vn).max(0.0),
    }
}
