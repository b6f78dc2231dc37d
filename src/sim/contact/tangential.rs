//! The tangential force: viscous, or a spring on the displacement kept in
//! the contact's history (Cundall–Strack for hooke, Mindlin for hertz),
//! both capped by Coulomb friction.

use glam::Vec3;

use super::damping::damping_coefficient;
use super::{Contact, PairCoeffs};
use crate::sim::{NormalModel, SimParams};

model_enum! {
    /// Tangential force model of `dem` contacts.
    TangentialModel {
        /// −γt·vt capped by Coulomb friction (LAMMPS `linear_nohistory`).
        Viscous = 0, "viscous";
        /// A spring on the tangential displacement kept per contact
        /// (Cundall–Strack for hooke, Mindlin kt = 8G*a for hertz), plus
        /// the dashpot, rescaled to the Coulomb limit on slip.
        History = 1, "history";
    }
}

/// Whether the tangential model keeps history.
pub fn needs_history(model: TangentialModel) -> bool {
    model == TangentialModel::History
}

/// Rotates `h` into the plane normal to `n`, keeping its length; zero when
/// the projection collapses (h along n). Unchanged when already in plane.
#[inline]
pub fn rotate_into_plane(h: Vec3, n: Vec3) -> Vec3 {
    let hn = h.dot(n);
    if hn == 0.0 {
        return h;
    }
    let old2 = h.dot(h);
    let projected = h - n * hn;
    let new2 = projected.dot(projected);
    if new2 > 0.0 {
        projected * (old2 / new2).sqrt()
    } else {
        Vec3::ZERO
    }
}

/// Scales `f` down to length `cap` when longer; whether it was.
#[inline]
pub fn cap_force(f: Vec3, cap: f32) -> (Vec3, bool) {
    let f2 = f.dot(f);
    if f2 > cap * cap {
        (f * (cap / f2.sqrt()), true)
    } else {
        (f, false)
    }
}

/// The spring displacement that holds the capped force `force` with
/// dashpot force γ·v beside it: −(F + γ·v)/k, or zero for a spring
/// without stiffness (a hertz contact at δ = 0). The slip back-solve of
/// the tangential and rolling springs.
#[inline]
pub fn back_solve(force: Vec3, v: Vec3, gamma: f32, k: f32) -> Vec3 {
    if k > 0.0 {
        (force + v * gamma) * (-1.0 / k)
    } else {
        Vec3::ZERO
    }
}

/// Tangential stiffness and dashpot coefficient of a contact with contact
/// radius `a`.
#[inline]
pub fn tangential_coefficients(c: &Contact, p: &SimParams, k: &PairCoeffs, a: f32) -> (f32, f32) {
    let (kt, kd) = match p.normal_model() {
        NormalModel::Hooke => (k.tangential_stiffness, k.tangential_stiffness),
        NormalModel::Hertz => {
            let kt = 8.0 * k.g_star * a;
            (kt, 5.0 / 6.0 * kt)
        }
    };
    (
        kt,
        damping_coefficient(k.tangential_damping, p, kd, c.m_eff),
    )
}

/// Viscous tangential force −γt·vt, capped at μ·|Fn|.
#[inline]
pub fn tangential_viscous(vt: Vec3, fn_abs: f32, gamma_t: f32, k: &PairCoeffs) -> Vec3 {
    cap_force(vt * -gamma_t, k.friction * fn_abs).0
}

/// [`tangential_viscous`] and the energy it took out in a step of `dt`,
/// J, as (damping, slip, held, stiffening): the work −Ft·v̄t·dt, the
/// dashpot's while the cap does not hold, the slider's when it does; no
/// spring holds any.
/// v̄t = vt + `kick`·Ft is the slip velocity half way through the step,
/// as far as this force changes it ([`super::energy`]).
#[inline(always)]
pub fn tangential_viscous_spent(
    vt: Vec3,
    fn_abs: f32,
    gamma_t: f32,
    k: &PairCoeffs,
    (dt, kick): (f32, f32),
) -> (Vec3, [f32; 4]) {
    let (force, slipped) = cap_force(vt * -gamma_t, k.friction * fn_abs);
    let work = -force.dot(vt + force * kick) * dt;
    (
        force,
        if slipped {
            [0.0, work, 0.0, 0.0]
        } else {
            [work, 0.0, 0.0, 0.0]
        },
    )
}

/// The tangential spring with history `h` (updated in place): rotate,
/// accumulate vt·dt, Ft = −kt·h − γt·vt, cap at μ·|Fn| and back-solve h on
/// slip.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn tangential_history(
    n: Vec3,
    vt: Vec3,
    fn_abs: f32,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut Vec3,
) -> Vec3 {
    tangential_history_spent(n, vt, fn_abs, kt, gamma_t, p, k, h, (0.0, 0.0)).0
}

/// [`tangential_history`] and the energy it took out this step, J, as
/// (damping, slip, held, stiffening): while the contact sticks the
/// dashpot's γt·vt·v̄t·dt; when it slips the work of the capped force on
/// the slip, −Ft·v̄t·dt, plus what the spring gave up since the last step,
/// `held` − ½·kt·|h'|² (`held`: what it held after the last step, as the
/// books recorded it); what the spring holds after the step, ½·kt·|h'|²;
/// and while it sticks, what the spring's stiffness changing with the
/// overlap (hertz: kt = 8G*a) gave it since the last step, ½·kt·|h|² −
/// `held` (zero for hooke, whose kt is constant: Mindlin's spring is not
/// conservative). v̄t = vt + `kick`·Ft is the slip velocity half way
/// through the step, as far as this force changes it ([`super::energy`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn tangential_history_spent(
    n: Vec3,
    vt: Vec3,
    fn_abs: f32,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut Vec3,
    (held, kick): (f32, f32),
) -> (Vec3, [f32; 4]) {
    let spring = rotate_into_plane(*h, n) + vt * p.dt;
    let trial = spring * -kt - vt * gamma_t;
    let (force, slipped) = cap_force(trial, k.friction * fn_abs);
    let before = 0.5 * kt * h.dot(*h);
    *h = if slipped {
        back_solve(force, vt, gamma_t, kt)
    } else {
        spring
    };
    let after = 0.5 * kt * h.dot(*h);
    let mid = vt + force * kick;
    let spent = if slipped {
        [0.0, -force.dot(mid) * p.dt + held - after, 0.0]
    } else {
        [gamma_t * vt.dot(mid) * p.dt, 0.0, before - held]
    };
    (force, [spent[0], spent[1], after, spent[2]])
}

/// The energy a spring–dashpot–slider takes out in a step of `dt` in which
/// it slips: the work of its capped force on the slip, −F·v·dt (`force_dot_v`
/// = F·v), plus what
/// the spring of stiffness `k` gave up, ½k·(|h|² − |h'|²) (`h2`, `h2_after`
/// the squared displacements before and after). Shared by the tangential,
/// rolling and twisting springs.
#[inline(always)]
pub fn slip_loss(force_dot_v: f32, k: f32, h2: f32, h2_after: f32, dt: f32) -> f32 {
    -force_dot_v * dt + 0.5 * k * (h2 - h2_after)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::tests::history_params;

    fn pair(p: &SimParams) -> PairCoeffs {
        crate::sim::PairTable::of(p).sphere(0, 0)
    }

    #[test]
    fn rotation_keeps_length_and_collapses_to_zero_along_n() {
        let n = Vec3::Y;
        let h = Vec3::new(3.0, 4.0, 0.0);
        let r = rotate_into_plane(h, n);
        assert!(r.dot(n).abs() < 1e-6);
        assert!((r.length() - 5.0).abs() < 1e-5);
        assert_eq!(rotate_into_plane(Vec3::new(0.0, 2.0, 0.0), n), Vec3::ZERO);
        let flat = Vec3::new(1.0, 0.0, 2.0);
        assert_eq!(rotate_into_plane(flat, n), flat);
    }

    #[test]
    fn history_spring_caps_at_coulomb_and_back_solves() {
        let p = history_params();
        let k = pair(&p);
        let mut h = Vec3::new(1.0, 0.0, 0.0); // far past the limit
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 10.0, 1000.0, 0.0, &p, &k, &mut h);
        assert!((f.length() - p.friction * 10.0).abs() < 1e-4, "{f}");
        // Back-solved: kt·h gives exactly the capped force.
        assert!((h * -1000.0 - f).length() < 1e-4);
        // Below the limit the spring is linear.
        let mut h = Vec3::new(1e-4, 0.0, 0.0);
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 10.0, 1000.0, 0.0, &p, &k, &mut h);
        assert!((f.x + 0.1).abs() < 1e-6 && h.x == 1e-4);
    }

    #[test]
    fn zero_history_zero_slip_gives_no_tangential_force() {
        let p = history_params();
        let k = pair(&p);
        let mut h = Vec3::ZERO;
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 5.0, 1000.0, 2.0, &p, &k, &mut h);
        assert_eq!(f, Vec3::ZERO);
        assert_eq!(h, Vec3::ZERO);
    }

    #[test]
    fn a_spring_without_stiffness_back_solves_to_zero() {
        let p = history_params();
        let k = pair(&p);
        let mut h = Vec3::new(1e-3, 0.0, 0.0);
        let vt = Vec3::new(0.2, 0.0, 0.0);
        let f = tangential_history(Vec3::Y, vt, 0.0, 0.0, 1.0, &p, &k, &mut h);
        assert_eq!(f, Vec3::ZERO);
        assert_eq!(h, Vec3::ZERO);
    }
}
