//! Closed forms of single contacts, for the verification suite, and the
//! mapping from a coefficient of restitution to a dashpot ratio.
//!
//! Sources: Hertz impact and the gross-sliding oblique impact as in Chung &
//! Ooi, Granular Matter 13:643–656 (2011); the linear spring–dashpot
//! variants as in Schwager & Pöschel, Phys. Rev. E 75, 051304 (2007) (the
//! no-tension case) and the elementary damped oscillator (the others).
//!
//! ## Restitution → damping
//!
//! Both normal models have a dashpot γ = 2ζ·√(kd·m*) (hooke kd = k; hertz
//! kd = 5/3·E*·a, the Tsuji form whose restitution does not depend on the
//! impact speed). In units where the spring and the impact speed are 1 the
//! contact obeys
//!
//! - hooke: u″ = −(u + 2ζ·u′),
//! - hertz: u″ = −(u^{3/2} + √5·ζ·u^{1/4}·u′),
//!
//! with the dashpot term switched as the [`DampingMode`] says, so e depends
//! on ζ and the mode alone. [`restitution_of`] integrates that equation
//! (RK4, f64); [`damping_ratio_for`] inverts it by bisection, so the e a
//! user asks for is the e the contact gives (to the integrator's accuracy,
//! checked against the closed forms of the linear cases). The linear-theory
//! mapping ζ = −ln e/√(π² + ln² e) that DEM-Engine and LAMMPS'
//! `coeff_restitution` use for Hertz too ([`linear_theory_ratio`]) is exact
//! only for hooke with the dashpot always on; the verification report shows
//! what it gives for Hertz.

use super::{DampingMode, NormalModel};
use std::f64::consts::PI;

/// Restitution of the hooke contact with dashpot ratio ζ < 1, closed form.
pub fn linear_restitution(mode: DampingMode, zeta: f64) -> f64 {
    let s = (1.0 - zeta * zeta).sqrt();
    match mode {
        DampingMode::Always => (-std::f64::consts::PI * zeta / s).exp(),
        DampingMode::NoTension => (-zeta * linear_contact_time(mode, zeta, 1.0)).exp(),
        DampingMode::Closing => (-(zeta / s) * (s / zeta).atan()).exp(),
    }
}

/// Contact time of the hooke contact with dashpot ratio ζ < 1 and
/// undamped angular frequency ω₀ = √(k/m*), closed form.
pub fn linear_contact_time(mode: DampingMode, zeta: f64, omega0: f64) -> f64 {
    let beta = zeta * omega0;
    let omega = omega0 * (1.0 - zeta * zeta).sqrt();
    let pi = std::f64::consts::PI;
    match mode {
        DampingMode::Always => pi / omega,
        DampingMode::NoTension => {
            (pi - (2.0 * beta * omega).atan2(omega * omega - beta * beta)) / omega
        }
        DampingMode::Closing => (omega / beta).atan() / omega + pi / (2.0 * omega0),
    }
}

/// The linear-theory ratio ζ = −ln e/√(π² + ln² e) (exact for hooke with
/// the dashpot always on).
pub fn linear_theory_ratio(e: f64) -> f64 {
    if e <= 0.0 {
        return 1.0;
    }
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Restitution and contact time (in the scaled units of the module docs)
/// of one contact, by RK4 on the scaled equation.
pub fn restitution_of(model: NormalModel, mode: DampingMode, zeta: f64) -> (f64, f64) {
    let force = |u: f64, du: f64| -> f64 {
        let u = u.max(0.0);
        let (elastic, damp) = match model {
            NormalModel::Hooke => (u, 2.0 * zeta * du),
            NormalModel::Hertz => (u * u.sqrt(), 5f64.sqrt() * zeta * u.sqrt().sqrt() * du),
        };
        match mode {
            DampingMode::Closing if du > 0.0 => elastic + damp,
            DampingMode::Closing => elastic,
            DampingMode::Always => elastic + damp,
            DampingMode::NoTension => (elastic + damp).max(0.0),
        }
    };
    let h = 2e-5;
    let (mut u, mut du, mut t) = (0.0f64, 1.0f64, 0.0f64);
    // Under no-tension damping the force ends before the overlap does: the
    // contact time is the force's.
    let mut force_end = None;
    while t < 200.0 {
        let a = |u: f64, du: f64| -force(u, du);
        let (k1u, k1v) = (du, a(u, du));
        let (k2u, k2v) = (du + 0.5 * h * k1v, a(u + 0.5 * h * k1u, du + 0.5 * h * k1v));
        let (k3u, k3v) = (du + 0.5 * h * k2v, a(u + 0.5 * h * k2u, du + 0.5 * h * k2v));
        let (k4u, k4v) = (du + h * k3v, a(u + h * k3u, du + h * k3v));
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        let dun = du + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if un < 0.0 && t > 0.0 {
            let f = u / (u - un);
            return (-(du + f * (dun - du)), force_end.unwrap_or(t + f * h));
        }
        if force_end.is_none() && t > 0.0 && force(un, dun) == 0.0 {
            force_end = Some(t + h);
        }
        (u, du, t) = (un, dun, t + h);
    }
    (0.0, f64::INFINITY)
}

/// The dashpot ratio ζ for which the contact's restitution is `e` ∈ [0, 1]
/// (bisection on [`restitution_of`]; e = 1 gives 0, e = 0 the smallest ζ
/// that stops the rebound, at most 20).
pub fn damping_ratio_for(model: NormalModel, mode: DampingMode, e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    // Each inversion integrates 40 impacts (a few tenths of a second):
    // kept for the process, as tests, benchmarks and the verification
    // suite ask for the same few e again and again.
    type Key = (NormalModel, DampingMode, u64);
    static KNOWN: std::sync::Mutex<Vec<(Key, f64)>> = std::sync::Mutex::new(Vec::new());
    let key = (model, mode, e.to_bits());
    let known = |k: &Vec<(Key, f64)>| k.iter().find(|(q, _)| *q == key).map(|&(_, z)| z);
    if let Some(z) = KNOWN.lock().ok().as_deref().and_then(known) {
        return z;
    }
    let (mut lo, mut hi) = (0.0f64, 20.0f64);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if restitution_of(model, mode, mid).0 > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let zeta = 0.5 * (lo + hi);
    if let Ok(mut k) = KNOWN.lock() {
        k.push((key, zeta));
    }
    zeta
}

/// Elastic Hertz impact of effective mass m*, radius R*, modulus E* at
/// normal speed v: (δmax, Fmax, contact time).
pub fn hertz_impact(m_eff: f64, r_eff: f64, e_star: f64, v: f64) -> (f64, f64, f64) {
    let d = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    let f = 4.0 / 3.0 * e_star * r_eff.sqrt() * d.powf(1.5);
    (d, f, 2.9433 * d / v)
}

/// E* of two spheres of one material (or a sphere on a rigid wall).
pub fn e_star(youngs: f64, poisson: f64, wall: bool) -> f64 {
    let e = youngs / (1.0 - poisson * poisson);
    if wall { e } else { 0.5 * e }
}

/// Gross-sliding oblique impact of a solid sphere on a plane, incidence θ
/// from the normal: (tangential restitution v_t'/v_t, spin ω·R/v_n, rebound
/// angle tan θ'), valid while the contact slides throughout.
pub fn oblique_sliding(mu: f64, e: f64, theta: f64) -> (f64, f64, f64) {
    let t = theta.tan();
    (
        1.0 - mu * (1.0 + e) / t,
        2.5 * mu * (1.0 + e),
        (t - 3.5 * mu * (1.0 + e)) / e,
    )
}

/// Smallest incidence angle (from the normal) with gross sliding: tan θ >
/// 3.5·μ·(1 + e).
pub fn oblique_sliding_limit(mu: f64, e: f64) -> f64 {
    (3.5 * mu * (1.0 + e)).atan()
}

/// A solid sphere launched along a plane at v₀ with spin ω₀ (rolling
/// sense), friction μ: (final speed, time to pure rolling).
pub fn slide_to_roll(v0: f64, omega0_r: f64, mu: f64, g: f64) -> (f64, f64) {
    (
        (5.0 * v0 + 2.0 * omega0_r) / 7.0,
        2.0 * (v0 - omega0_r).abs() / (7.0 * mu * g),
    )
}

/// Angular deceleration of a solid sphere of radius r on a plane under a
/// constant rolling-resistance torque μr·R*·m·g: 5μr·g/(7r) while it rolls
/// without slipping, 5μr·g/(2r) on a frictionless plane (spin alone).
pub fn rolling_deceleration(mu_r: f64, g: f64, r: f64, rolls: bool) -> f64 {
    if rolls {
        5.0 * mu_r * g / (7.0 * r)
    } else {
        5.0 * mu_r * g / (2.0 * r)
    }
}

/// Angular deceleration of a sphere spinning about the normal of its
/// resting contact with the ground, under twisting friction μtw in slip:
/// the torque μtw·a·m·g over I = 2/5·m·r², with the contact radius
/// a = √(r·δ) of the resting hooke overlap δ = m·g/k.
pub fn twisting_deceleration(mu_tw: f64, g: f64, r: f64, m: f64, k: f64) -> f64 {
    let a = (r * m * g / k).sqrt();
    mu_tw * a * g / (0.4 * r * r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_integrator_matches_the_linear_closed_forms() {
        for mode in [
            DampingMode::Always,
            DampingMode::NoTension,
            DampingMode::Closing,
        ] {
            for zeta in [0.0, 0.05, 0.2, 0.5, 0.8] {
                let (e, t) = restitution_of(NormalModel::Hooke, mode, zeta);
                let want = if zeta == 0.0 {
                    1.0
                } else {
                    linear_restitution(mode, zeta)
                };
                let tw = if zeta == 0.0 {
                    std::f64::consts::PI
                } else {
                    linear_contact_time(mode, zeta, 1.0)
                };
                assert!(
                    (e - want).abs() < 1e-5,
                    "{mode:?} ζ {zeta}: e {e} vs {want}"
                );
                assert!((t - tw).abs() < 1e-4, "{mode:?} ζ {zeta}: t {t} vs {tw}");
            }
        }
    }

    #[test]
    fn elastic_hertz_contact_time_matches_the_closed_form() {
        // Scaled units: m* = 1, K = 4/3 E*√R* = 1, v = 1.
        let (_, t) = restitution_of(NormalModel::Hertz, DampingMode::Always, 0.0);
        let d = (15.0f64 / 16.0 * 4.0 / 3.0).powf(0.4);
        assert!((t - 2.9433 * d).abs() < 1e-3, "{t}");
    }

    #[test]
    fn the_mapping_inverts_and_the_linear_theory_misses_hertz() {
        for e in [0.05, 0.3, 0.5, 0.9, 0.99] {
            for model in [NormalModel::Hooke, NormalModel::Hertz] {
                let zeta = damping_ratio_for(model, DampingMode::NoTension, e);
                let got = restitution_of(model, DampingMode::NoTension, zeta).0;
                assert!((got - e).abs() < 1e-6, "{model:?} e {e}: {got}");
            }
        }
        let naive = linear_theory_ratio(0.5);
        let got = restitution_of(NormalModel::Hertz, DampingMode::NoTension, naive).0;
        assert!(
            (got - 0.5).abs() > 0.02,
            "the naive mapping should miss: {got}"
        );
        assert_eq!(
            damping_ratio_for(NormalModel::Hertz, DampingMode::Closing, 1.0),
            0.0
        );
    }

    #[test]
    fn chung_ooi_test_one_values() {
        // Glass, R 10 mm, ±10 m/s: δmax ≈ 274.1 µm, Fmax ≈ 10.70 kN, 40.3 µs.
        let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.01f64.powi(3);
        let (d, f, t) = hertz_impact(0.5 * m, 0.005, e_star(48e9, 0.2, false), 20.0);
        assert!((d - 274.1e-6).abs() < 0.5e-6, "{d}");
        assert!((f - 10.70e3).abs() < 20.0, "{f}");
        assert!((t - 40.3e-6).abs() < 0.1e-6, "{t}");
    }
}

/// JKR contact of surface energy γ (work of adhesion 2γ), effective
/// radius R* and modulus E*, in f64: lengths from the zero-load radius
/// a₀ = (9πγR*²/E*)^{1/3}.
#[derive(Clone, Copy, Debug)]
pub struct Jkr {
    pub gamma: f64,
    pub r_eff: f64,
    pub e_star: f64,
}

impl Jkr {
    /// δ(a) = a²/R* − √(4πγa/E*).
    pub fn overlap(&self, a: f64) -> f64 {
        a * a / self.r_eff - (4.0 * PI * self.gamma * a / self.e_star).sqrt()
    }

    /// F(a) = 4E*a³/(3R*) − √(16πγE*a³), repulsive positive.
    pub fn force(&self, a: f64) -> f64 {
        4.0 * self.e_star * a.powi(3) / (3.0 * self.r_eff)
            - (16.0 * PI * self.gamma * self.e_star * a.powi(3)).sqrt()
    }

    /// The pull-off force under a controlled load, 3πγR* (the curve's
    /// least force, at a₀/4^{1/3}).
    pub fn pulloff(&self) -> f64 {
        3.0 * PI * self.gamma * self.r_eff
    }

    /// The zero-load contact radius a₀.
    pub fn zero_load_radius(&self) -> f64 {
        (9.0 * PI * self.gamma * self.r_eff * self.r_eff / self.e_star).cbrt()
    }

    /// Where the curve ends (the snap under a controlled displacement):
    /// a₀/6^{2/3}, δc = −¾·(4π²γ²R*/E*²)^{1/3}.
    pub fn snap_overlap(&self) -> f64 {
        self.overlap(self.zero_load_radius() / 6f64.powf(2.0 / 3.0))
    }

    /// The contact radius at overlap δ ≥ δc on the stable branch (a above
    /// the snap's), by bisection.
    pub fn radius_at(&self, delta: f64) -> f64 {
        let mut lo = self.zero_load_radius() / 6f64.powf(2.0 / 3.0);
        let mut hi = lo.max((2.0 * self.r_eff * delta.abs()).sqrt()) * 4.0;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.overlap(mid) < delta {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// The force at overlap δ on the curve.
    pub fn force_at(&self, delta: f64) -> f64 {
        self.force(self.radius_at(delta))
    }
}

/// Rigid-body impact in gross sliding (Coulomb friction throughout, the
/// contact points never sticking) of sphere 1 (mass `m1`, radius `r1`) on
/// sphere 2 (`Some((m2, r2))`) or a rigid plane (`None`): the normal
/// from 2 into 1 is +y, the tangent x, spins about z; `vn` > 0 is the
/// normal approach speed, `slip` the contact points' relative tangential
/// velocity along x before the impact, (v₁ₓ + ω₁·r₁) − (v₂ₓ − ω₂·r₂).
/// The normal impulse is (1 + e)·m*·vn, the tangential one μ times it
/// against the slip. Returns the changes (Δv₁ₓ, Δω₁, Δv₂ₓ, Δω₂) (I =
/// 2/5·m·r²), valid while |slip| > 3.5·μ·(1 + e)·vn.
pub fn sliding_impact(
    m1: f64,
    r1: f64,
    other: Option<(f64, f64)>,
    vn: f64,
    slip: f64,
    mu: f64,
    e: f64,
) -> [f64; 4] {
    let m_eff = other.map_or(m1, |(m2, _)| m1 * m2 / (m1 + m2));
    let jt = -mu * (1.0 + e) * m_eff * vn * slip.signum();
    let inertia = |m: f64, r: f64| 0.4 * m * r * r;
    let (dv2, dw2) = other.map_or((0.0, 0.0), |(m2, r2)| (-jt / m2, r2 * jt / inertia(m2, r2)));
    [jt / m1, r1 * jt / inertia(m1, r1), dv2, dw2]
}

/// The sliding limit of [`sliding_impact`]: the slip the impact removes
/// when it stays in gross sliding, 3.5·μ·(1 + e)·vn.
pub fn sliding_limit(vn: f64, mu: f64, e: f64) -> f64 {
    3.5 * mu * (1.0 + e) * vn
}

/// A sphere striking a plane without slipping (μ large), linear normal
/// (kn) and tangential (kt) springs, no damping: the contact point's
/// tangential velocity comes back multiplied by cos(π·√(3.5·kt/kn)) (the
/// tangential spring oscillates against the effective mass 2/7·m at
/// √(3.5·kt/kn) times the normal frequency, for the normal contact time
/// π·√(m/kn)).
pub fn sticking_tangential_restitution(kt_over_kn: f64) -> f64 {
    (PI * (3.5 * kt_over_kn).sqrt()).cos()
}

/// A sphere rolling without slipping off the top of a fixed sphere, from
/// rest at angle θ₀ from the vertical: it leaves at cos θ = cos θ₀/1.7
/// (energy 0.7·m·v², the normal force zero where g·cos θ = v²/(R + r)).
pub fn rolling_off_angle(theta0: f64) -> f64 {
    (theta0.cos() / 1.7).acos()
}
