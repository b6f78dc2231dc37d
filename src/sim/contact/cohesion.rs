//! Cohesion: JKR, DMT or the simplified JKR (SJKR) of LIGGGHTS, on top of
//! the normal force. A run has one [`CohesionModel`]; each pair its own
//! strength (a pair of strength 0 is not cohesive, and its contacts are
//! exactly those of the run without cohesion).
//!
//! γ is the pair's **surface energy** (J/m², LAMMPS' `jkr`/`dmt`
//! coefficient; the work of adhesion is w = 2γ), E* and R* the pair's.
//!
//! - **JKR** (needs `hertz`): the contact radius a solves
//!   δ = a²/R* − √(4πγa/E*), and the elastic force is
//!   4E*a³/(3R*) − √(16πγE*a³); its minimum, the pull-off force under a
//!   controlled load, is −3πγR*. A contact forms at δ = 0 and then holds
//!   in tension (δ < 0) until δ reaches the end of the JKR curve,
//!   δc = −¾·(4π²γ²R*/E*²)^{1/3}, where it snaps (the hysteresis): the
//!   engines look that far beyond touching ([`jkr_reach`]) and keep a
//!   contact at δ < 0 only if it was one the step before (its history
//!   entry). LAMMPS breaks it earlier, at the force minimum.
//! - **DMT** (needs `hertz`): the Hertz force minus 4πγR* while δ ≥ 0.
//! - **SJKR** (LIGGGHTS `cohesion sjkr`): minus k·A while δ ≥ 0, k the
//!   pair's cohesion energy density (J/m³), A = 2πR*δ the area of the two
//!   spheres' intersection to first order in δ (LIGGGHTS takes the exact
//!   lens; they differ by a fraction of order δ/R).
//!
//! Friction, rolling and twisting are capped at μ times the pair's
//! **load**: |Fe + 2Fc| under JKR and DMT (Fe the elastic force, Fc the
//! pull-off force, as LAMMPS), the normal force without cohesion under
//! SJKR (LIGGGHTS' default), |Fn| without cohesion.
//!
//! `src/gpu/common.wgsl` mirrors every function here.

use std::f32::consts::PI;

use super::{Contact, PairCoeffs};
use crate::sim::SimParams;

model_enum! {
    /// Cohesion of `dem` contacts.
    CohesionModel {
        /// No cohesion.
        None = 0, "none";
        /// Johnson–Kendall–Roberts: needs `hertz`; contacts hold in tension
        /// to the end of the JKR curve.
        Jkr = 1, "jkr";
        /// Derjaguin–Muller–Toporov: needs `hertz`; −4πγR* while touching.
        Dmt = 2, "dmt";
        /// LIGGGHTS' simplified JKR: −k·A while touching.
        Sjkr = 3, "sjkr";
    }
}

/// Newton steps of the JKR contact radius: from an upper bound of at most
/// 1.26 times the root, 5 reach f32 precision; the rest cover the slow
/// convergence at the end of the curve, where the root is double.
const JKR_STEPS: u32 = 16;

/// Whether a contact of `k` keeps history for cohesion: a JKR contact in
/// tension must know it was a contact the step before.
pub fn needs_history(model: CohesionModel, k: &PairCoeffs) -> bool {
    model == CohesionModel::Jkr && k.surface_energy > 0.0
}

/// √(4πγ/E*): δ = a²/R* − c·√a on the JKR curve.
#[inline]
fn jkr_c(k: &PairCoeffs) -> f32 {
    (4.0 * PI * k.surface_energy / k.e_star).sqrt()
}

/// x^{1/3} for x ≥ 0, as `pow(x, 1/3)` in WGSL.
#[inline]
fn cube_root(x: f32) -> f32 {
    x.powf(1.0 / 3.0)
}

/// √a at the end of the JKR curve, where dδ/da = 0: (c·R*/4)^{1/3}.
#[inline]
fn jkr_root_min(c: f32, r_eff: f32) -> f32 {
    cube_root(0.25 * c * r_eff)
}

/// The overlap at which a JKR contact of effective radius `r_eff` snaps:
/// δc = −¾·c·√a_min = −¾·(4π²γ²R*/E*²)^{1/3} (0 without cohesion).
#[inline]
pub fn jkr_break(r_eff: f32, k: &PairCoeffs) -> f32 {
    if k.surface_energy <= 0.0 {
        return 0.0;
    }
    let c = jkr_c(k);
    -0.75 * c * jkr_root_min(c, r_eff)
}

/// The contact radius a of a JKR contact at overlap `delta` (≥ δc): the
/// larger root of δ = s⁴/R* − c·s in s = √a, by Newton's method from
/// above, max((2R*δ)^{1/4}, 2·√a_min), where the quartic is convex and
/// positive, so every step stays above the root.
#[inline]
pub fn jkr_radius(delta: f32, r_eff: f32, k: &PairCoeffs) -> f32 {
    let c = jkr_c(k);
    let mut s = (2.0 * r_eff * delta.max(0.0)).sqrt().sqrt();
    s = s.max(2.0 * jkr_root_min(c, r_eff));
    for _ in 0..JKR_STEPS {
        let s3 = s * s * s;
        let f = s3 * s / r_eff - c * s - delta;
        let slope = 4.0 * s3 / r_eff - c;
        if slope > 0.0 {
            s -= f / slope;
        }
    }
    s * s
}

/// The JKR elastic force at contact radius `a`: 4E*a³/(3R*) − √(16πγE*a³).
#[inline]
pub fn jkr_force(a: f32, r_eff: f32, k: &PairCoeffs) -> f32 {
    let a3 = a * a * a;
    4.0 / 3.0 * k.e_star * a3 / r_eff - (16.0 * PI * k.surface_energy * k.e_star * a3).sqrt()
}

/// Whether the JKR branch applies to this pair under `p`.
#[inline]
pub fn is_jkr(p: &SimParams, k: &PairCoeffs) -> bool {
    p.cohesion_model == 1 && k.surface_energy > 0.0
}

/// The normal force with cohesion added, and the load that caps friction,
/// rolling and twisting: `force` is the normal force (elastic part
/// `elastic`, dashpot included) of contact `c`.
#[inline]
pub fn cohesive_force(
    force: f32,
    elastic: f32,
    c: &Contact,
    p: &SimParams,
    k: &PairCoeffs,
) -> (f32, f32) {
    match p.cohesion_model {
        1 if k.surface_energy > 0.0 => {
            // The JKR curve is in `elastic` already.
            let pulloff = 3.0 * PI * k.surface_energy * c.r_eff;
            (force, (elastic + 2.0 * pulloff).abs())
        }
        2 if k.surface_energy > 0.0 => {
            let pulloff = 4.0 * PI * k.surface_energy * c.r_eff;
            (force - pulloff, (elastic + pulloff).abs())
        }
        3 => (
            force - k.cohesion_energy_density * (2.0 * PI * c.r_eff * c.overlap),
            force.abs(),
        ),
        _ => (force, force.abs()),
    }
}

/// Whether contact `c` holds: touching, or under JKR in tension short of
/// the snap and a contact the step before (`existed`).
#[inline]
pub fn holds(c: &Contact, p: &SimParams, k: &PairCoeffs, existed: bool) -> bool {
    c.overlap >= 0.0 || (existed && is_jkr(p, k) && c.overlap > jkr_break(c.r_eff, k))
}

/// How far beyond touching the engines must look for JKR contacts in
/// tension, for spheres of radius at most `r_max`: the deepest snap of
/// the table's pairs at the largest R* (r_max, a sphere on a wall), 0
/// without JKR.
pub fn jkr_reach(p: &SimParams, entries: &[PairCoeffs], r_max: f32) -> f32 {
    if p.cohesion_model != 1 || r_max.is_nan() || r_max <= 0.0 {
        return 0.0;
    }
    entries
        .iter()
        .map(|k| -jkr_break(r_max, k))
        .fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(gamma: f32) -> PairCoeffs {
        PairCoeffs {
            e_star: 1e5,
            surface_energy: gamma,
            ..Default::default()
        }
    }

    /// δ(a) on the JKR curve, in f64.
    fn delta_of(a: f64, r: f64, gamma: f64, e: f64) -> f64 {
        a * a / r - (4.0 * std::f64::consts::PI * gamma * a / e).sqrt()
    }

    #[test]
    fn the_jkr_radius_inverts_the_curve_down_to_the_snap() {
        let (r, gamma) = (0.01_f32, 0.05_f32);
        let k = pair(gamma);
        let snap = jkr_break(r, &k);
        let (r64, g64, e64) = (f64::from(r), f64::from(gamma), 1e5);
        // a₀³ = 9πγR²/E* at zero load; the snap at a₀/6^{2/3}.
        let a0 = (9.0 * std::f64::consts::PI * g64 * r64 * r64 / e64).cbrt();
        let a_snap = a0 / 6f64.powf(2.0 / 3.0);
        assert!((f64::from(snap) - delta_of(a_snap, r64, g64, e64)).abs() < 1e-5 * a0 * a0 / r64);
        for i in 0..=40 {
            // From a little past the snap to a deep overlap.
            let a = a_snap * (1.0 + 0.05 * f64::from(i));
            let delta = delta_of(a, r64, g64, e64) as f32;
            if delta <= snap {
                continue;
            }
            let got = f64::from(jkr_radius(delta, r, &k));
            assert!((got - a).abs() < 2e-3 * a, "a {a} got {got} at δ {delta}");
        }
        // Zero load at a₀, the force-controlled pull-off −3πγR* at
        // a₀/4^{1/3}.
        assert!(jkr_force(a0 as f32, r, &k).abs() < 1e-4 * (3.0 * PI * gamma * r));
        let fc = jkr_force((a0 / 4f64.cbrt()) as f32, r, &k);
        assert!((fc / (-3.0 * PI * gamma * r) - 1.0).abs() < 1e-4, "{fc}");
    }

    #[test]
    fn a_pair_without_surface_energy_is_not_cohesive() {
        let k = pair(0.0);
        assert_eq!(jkr_break(0.01, &k), 0.0);
        assert!(!needs_history(CohesionModel::Jkr, &k));
        assert!(needs_history(CohesionModel::Jkr, &pair(0.1)));
        assert!(!needs_history(CohesionModel::Dmt, &pair(0.1)));
        let p = SimParams {
            cohesion_model: 1,
            ..Default::default()
        };
        assert_eq!(jkr_reach(&p, &[k], 0.01), 0.0);
        assert!(jkr_reach(&p, &[k, pair(0.1)], 0.01) > 0.0);
    }
}
