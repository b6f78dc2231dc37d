//! Impact and rolling cases of `jostle verify physics` beyond Chung & Ooi
//! tests 1–4 ([`super::physics`]):
//!
//! - **tests 5–8 in gross sliding**: a sphere on the plane at a fixed
//!   normal speed with tangential velocities (5) and with spins (6), two
//!   equal spheres with spins (7), two unequal ones with tangential
//!   velocities (8): each velocity and spin after the impact against the
//!   rigid-body impulse (normal (1 + e)·m*·vn, tangential μ times it,
//!   [`analytic::sliding_impact`]), the slip far above the sliding limit;
//! - **an impact that sticks** (below the sliding limit of test 4, where
//!   the result depends on kt): linear springs, μ large, the contact
//!   point's tangential velocity returns multiplied by
//!   cos(π·√(3.5·kt/kn)) ([`analytic::sticking_tangential_restitution`]);
//! - **a sphere rolling off a fixed one** from rest at 10°: the normal
//!   turns through 45° within one contact, so the tangential spring is
//!   rotated with it every step; it leaves at cos θ = cos 10°/1.7
//!   ([`analytic::rolling_off_angle`]).

use glam::Vec3;

use super::physics::{PhysicsRow, Runner, hertz, on_ground, rows, run_until_rebound, spheres};
use crate::Error;
use crate::sim::analytic;
use crate::sim::{
    DampingMode, Engine, Material, Materials, PairOverride, ParticleState, Physics, SimParams,
    TangentialModel,
};

/// Chung & Ooi's test-4 material (Al2O3, r = 2.5 mm, μ = 0.092, e = 0.98,
/// Mindlin history), no gravity.
fn alumina(ground: f32) -> Result<SimParams, Error> {
    let mut p = SimParams {
        ground_height: ground,
        gravity: [0.0; 3],
        friction: 0.092,
        tangential_model: TangentialModel::History.code(),
        damping_mode: DampingMode::NoTension.code(),
        ..hertz(380e9, 0.23, 4000.0, 2e-8)
    };
    p.set_restitution_coeff(0.98)?;
    Ok(p)
}

/// Runs until spheres 0 and 1 have parted (apart and separating), in
/// chunks of `chunk` steps, at most `max`.
fn run_until_apart(e: &mut dyn Engine, chunk: u32, max: u32) -> Result<ParticleState, Error> {
    let mut done = 0;
    loop {
        e.run(chunk)?;
        done += chunk;
        let s = e.read_state()?;
        let d = (s.positions[0] - s.positions[1]).truncate();
        let closing = d.dot((s.velocities[0] - s.velocities[1]).truncate());
        if (d.length() > s.positions[0].w + s.positions[1].w && closing > 0.0) || done >= max {
            return Ok(s);
        }
    }
}

/// Chung & Ooi tests 5–8 in gross sliding.
pub fn sliding_impacts(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (mu, e, vn) = (0.092f64, 0.98f64, 1.0f32);
    let limit = analytic::sliding_limit(f64::from(vn), mu, e);
    let mut out = Vec::new();
    // Tests 5 and 6: a sphere onto the plane, tangential velocity or spin.
    let r = 0.0025f32;
    let p = alumina(0.0)?;
    let m = f64::from(p.mass_of(r));
    for (test, vt, w) in [
        (5, 1.5f32, 0.0f32),
        (5, 3.0, 0.0),
        (6, 0.0, 1.5 / r),
        (6, 0.0, -3.0 / r),
    ] {
        let slip = f64::from(vt + w * r);
        assert!(slip.abs() > 2.0 * limit);
        let start = on_ground(&p, r, Vec3::new(vt, -vn, 0.0), Vec3::Z * w);
        let measured = run.each(p, &start, |eng| {
            let s = run_until_rebound(eng, 100, 4000)?;
            Ok(vec![
                f64::from(s.velocities[0].x),
                f64::from(s.omegas[0].z * r),
            ])
        })?;
        let [dv, dw, _, _] =
            analytic::sliding_impact(m, f64::from(r), None, f64::from(vn), slip, mu, e);
        let what = if test == 5 {
            format!("vt = {vt} m/s")
        } else {
            format!("ω·r = {:.2} m/s", w * r)
        };
        out.extend(rows(
            &format!(
                "Chung & Ooi {test}: Al2O3 onto the plane at vn = {vn} m/s, {what} (gross sliding)"
            ),
            &[
                ("vt after (m/s)", f64::from(vt) + dv, 0.01),
                (
                    "ω·r after (m/s)",
                    f64::from(w * r) + dw * f64::from(r),
                    0.01,
                ),
            ],
            &measured,
        ));
    }
    // Tests 7 and 8: two spheres head on along y (sphere 0 above), with
    // spins (equal spheres) or tangential velocities (unequal ones).
    let q = alumina(-10.0)?;
    // At vn = 0.1 m/s: sliding fast along x, the upper sphere moves
    // during the contact, tilting the normal; slow enough, that moves the
    // lower sphere's vt by 0.2 % (at 1 m/s, 1.4 %).
    let vn = 0.1f32;
    let limit = analytic::sliding_limit(f64::from(vn), mu, e);
    for (test, r1, r2, v1t, w) in [
        (7, 0.0025f32, 0.0025f32, 0.0f32, 0.1f32 / 0.0025),
        (8, 0.0025, 0.00125, 0.15, 0.0),
    ] {
        let (m1, m2) = (f64::from(q.mass_of(r1)), f64::from(q.mass_of(r2)));
        // Both spheres spin the same way: their contact points slide
        // against each other at 2ω·r.
        let slip = f64::from(v1t + w * r1 + w * r2);
        assert!(slip.abs() > 2.0 * limit);
        let start = spheres(
            &q,
            &[
                (
                    Vec3::new(0.0, r1 + 1e-7, 0.0),
                    r1,
                    Vec3::new(v1t, -0.5 * vn, 0.0),
                    Vec3::Z * w,
                ),
                (
                    Vec3::new(0.0, -r2 - 1e-7, 0.0),
                    r2,
                    Vec3::new(0.0, 0.5 * vn, 0.0),
                    Vec3::Z * w,
                ),
            ],
        );
        let measured = run.each(q, &start, |eng| {
            let s = run_until_apart(eng, 100, 20000)?;
            Ok(vec![
                f64::from(s.velocities[0].x),
                f64::from(s.omegas[0].z * r1),
                f64::from(s.velocities[1].x),
                f64::from(s.omegas[1].z * r2),
            ])
        })?;
        let [dv1, dw1, dv2, dw2] = analytic::sliding_impact(
            m1,
            f64::from(r1),
            Some((m2, f64::from(r2))),
            f64::from(vn),
            slip,
            mu,
            e,
        );
        let what = if test == 7 {
            format!("equal spheres spinning at ω·r = {:.2} m/s", w * r1)
        } else {
            format!("r = {r1} and {r2} m, the upper at vt = {v1t} m/s")
        };
        out.extend(rows(
            &format!(
                "Chung & Ooi {test}: Al2O3 spheres head on at {vn} m/s, {what} (gross sliding)"
            ),
            &[
                ("upper vt after (m/s)", f64::from(v1t) + dv1, 0.01),
                (
                    "upper ω·r after (m/s)",
                    f64::from(w * r1) + dw1 * f64::from(r1),
                    0.01,
                ),
                ("lower vt after (m/s)", dv2, 0.01),
                (
                    "lower ω·r after (m/s)",
                    f64::from(w * r2) + dw2 * f64::from(r2),
                    0.01,
                ),
            ],
            &measured,
        ));
    }
    Ok(out)
}

/// Below the sliding limit: a sphere (r = 1 cm, 2500 kg/m³) strikes the
/// plane at vn = 1 m/s with a slip of 0.1 m/s, hooke kn = 1e8 N/m and a
/// Cundall–Strack spring kt, μ = 10 (it never slips), no damping.
pub fn sticking_impact(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, vn, vt) = (0.01f32, 1.0f32, 0.1f32);
    let mut out = Vec::new();
    for ratio in [0.2f32, 2.0 / 7.0, 0.5] {
        let p = SimParams {
            response: 1,
            gravity: [0.0; 3],
            stiffness: 1e8,
            tangential_stiffness: 1e8 * ratio,
            tangential_model: TangentialModel::History.code(),
            damping: 0.0,
            tangential_damping: 0.0,
            friction: 10.0,
            density: 2500.0,
            dt: 3e-8,
            ..Default::default()
        };
        let start = on_ground(&p, r, Vec3::new(vt, -vn, 0.0), Vec3::ZERO);
        let measured = run.each(p, &start, |eng| {
            let s = run_until_rebound(eng, 100, 4000)?;
            let (v, w) = (s.velocities[0], s.omegas[0]);
            Ok(vec![f64::from((v.x + w.z * r) / vt)])
        })?;
        out.extend(rows(
            &format!(
                "an impact that sticks: hooke, kt/kn = {ratio:.4}, μ = 10, vn = {vn}, slip {vt} m/s"
            ),
            &[(
                "contact point's tangential restitution",
                analytic::sticking_tangential_restitution(f64::from(ratio)),
                0.01,
            )],
            &measured,
        ));
    }
    Ok(out)
}

/// A sphere (r = 5 cm, 1000 kg/m³) rolls off the top of a heavy one (R =
/// 10 cm, 10⁹ kg/m³: 4·10⁶ kg, which its neighbour moves by under a
/// micrometre) resting on the ground, from rest at θ₀ = 10°: hooke k =
/// 1e6 N/m with a Cundall–Strack spring, μ = 100, light dashpots; the
/// angle from the vertical at which the contact opens.
pub fn rolling_off_a_sphere(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, big, theta0) = (0.05f32, 0.1f32, 10f32.to_radians());
    let p = SimParams {
        response: 1,
        stiffness: 1e6,
        tangential_stiffness: 1e6 * 2.0 / 7.0,
        tangential_model: TangentialModel::History.code(),
        // Dashpots (ζ = 0.3) still the normal and tangential vibrations
        // the start excites, which would open the contact early as the
        // load vanishes; the rolling itself hardly moves them. Only while
        // the contact closes: one that pulled as the load goes would hold
        // the sphere on late.
        damping_form: crate::sim::DampingForm::Ratio.code(),
        damping_mode: DampingMode::Closing.code(),
        damping: 0.3,
        tangential_damping: 0.3,
        friction: 100.0,
        density: 1000.0,
        dt: 8e-5,
        ..Default::default()
    };
    let light = Material::of_params("light", &p);
    let heavy = Material {
        name: "heavy".into(),
        density: 1e9,
        ..light.clone()
    };
    let materials = Materials {
        list: vec![light.clone(), heavy.clone()],
        pairs: vec![PairOverride {
            materials: ["heavy".into(), "wall".into()],
            stiffness: Some(1e13),
            ..PairOverride::default()
        }],
        ..Materials::default()
    };
    let physics = Physics::new(p, materials.table(&p)?)?;
    let g = 9.81f32;
    let (m, mb) = (light.mass_of(r), heavy.mass_of(big));
    let yb = big - (mb + m) * g / 1e13;
    let reach = big + r - m * g * theta0.cos() / 1e6;
    let mut start = spheres(
        &p,
        &[
            (
                Vec3::new(reach * theta0.sin(), yb + reach * theta0.cos(), 0.0),
                r,
                Vec3::ZERO,
                Vec3::ZERO,
            ),
            (Vec3::new(0.0, yb, 0.0), big, Vec3::ZERO, Vec3::ZERO),
        ],
    );
    start.velocities[0].w = m;
    start.velocities[1].w = mb;
    start.omegas[1].w = 1.0;
    // The angle from the vertical and the gap between the surfaces.
    let angle = |s: &ParticleState| {
        let d = (s.positions[0] - s.positions[1]).truncate();
        (
            f64::from(d.x).atan2(f64::from(d.y)),
            f64::from(d.length()) - f64::from(r + big),
        )
    };
    let measured = run.each(&physics, &start, |eng| {
        // Chunks of 200 steps until 45°, then of 10 until the contact
        // opens; the angle where the gap crosses 0, interpolated between
        // the two states around it (10 steps turn it by 0.02°).
        let mut left = 30_000u32;
        let mut last = angle(&eng.read_state()?);
        while left > 0 && last.0 < 45f64.to_radians() {
            eng.run(200)?;
            left -= 200;
            last = angle(&eng.read_state()?);
        }
        while left > 0 {
            eng.run(10)?;
            left -= 10;
            let now = angle(&eng.read_state()?);
            if now.1 > 0.0 {
                let t = -last.1 / (now.1 - last.1);
                return Ok(vec![(last.0 + t * (now.0 - last.0)).to_degrees()]);
            }
            last = now;
        }
        Ok(vec![f64::NAN])
    })?;
    Ok(rows(
        "a sphere rolling off a heavy one from rest at 10° (hooke + spring, μ = 100)",
        &[(
            "angle from the vertical where it leaves (°)",
            analytic::rolling_off_angle(f64::from(theta0)).to_degrees(),
            0.01,
        )],
        &measured,
    ))
}
