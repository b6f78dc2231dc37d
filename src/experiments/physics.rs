//! `jostle verify physics`: single-contact cases with closed forms, run on
//! every engine, each measured value beside the analytic one with its
//! relative error and tolerance. The same cases run as `cargo test`
//! (`tests/physics.rs`).
//!
//! Cases (formulas and sources in [`crate::sim::analytic`]):
//! - Hertz impacts of Chung & Ooi (2011) tests 1 and 2: δmax, Fmax and the
//!   contact time, sphere–sphere (glass) and sphere–wall (Al alloy);
//! - their test 3: output restitution against the requested one, with the
//!   linear-theory mapping beside it;
//! - their test 4: oblique impact with friction in gross sliding;
//! - sliding → rolling on the ground: final speed and time to roll;
//! - twisting resistance: the spin about the normal decays linearly;
//! - rolling resistance: the spin's linear decay, rolling and spinning in
//!   place;
//! - the linear spring–dashpot's restitution and contact time for each
//!   damping mode, and with per-mass damping (ζ = γ'·√m*/(2√k));
//! - two materials head on: the elastic Hertz impact with the mixed E*
//!   and unequal masses, and the restitution of the pair, √(eᵢ·eⱼ);
//! - Chung & Ooi tests 5–8 in gross sliding, an impact that sticks
//!   (linear springs, where the result depends on kt), a sphere rolling
//!   off a fixed one (the normal turning through 45° in one contact):
//!   [`super::impacts`];
//! - cohesion ([`super::cohesion`]): a sphere pulled off a wall, JKR (the
//!   pull-off force, the force–overlap curve, the snap) and DMT (the
//!   pull-off force).
//!
//! The report of the rows (CSV, Markdown, plots) is `physics_report.rs`.

use std::sync::Arc;

use glam::{Vec3, Vec4};

pub use super::physics_report::{physics_csv, physics_markdown, plot_report, plot_slide_to_roll};
use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::sim::analytic;
use crate::sim::{
    DampingMode, Engine, Material, Materials, NormalModel, ParticleState, Physics, SimParams,
};

/// One measured quantity of one case.
#[derive(Clone, Debug)]
pub struct PhysicsRow {
    pub test: String,
    pub quantity: String,
    pub analytic: f64,
    /// (engine, measured value); engines that could not run are absent.
    pub values: Vec<(String, f64)>,
    /// Allowed relative error.
    pub tolerance: f64,
}

impl PhysicsRow {
    /// Relative error of `v`.
    pub fn error(&self, v: f64) -> f64 {
        ((v - self.analytic) / self.analytic).abs()
    }

    /// Whether every engine is within tolerance.
    pub fn passes(&self) -> bool {
        !self.values.is_empty()
            && self
                .values
                .iter()
                .all(|(_, v)| self.error(*v) <= self.tolerance)
    }
}

/// A state of spheres given as (centre, radius, velocity, spin), of one
/// density.
pub fn spheres(params: &SimParams, s: &[(Vec3, f32, Vec3, Vec3)]) -> ParticleState {
    let mut out = ParticleState::default();
    for &(c, r, v, w) in s {
        out.positions.push(c.extend(r));
        out.velocities.push(v.extend(params.mass_of(r)));
        out.colours.push(Vec4::new(0.5, 0.5, 0.5, 0.0));
        out.omegas.push(w.extend(0.0));
    }
    out
}

/// One sphere of radius `r` just above the ground (0.1 µm), with
/// velocity `v` and spin `w`: an impact about to begin.
pub(crate) fn on_ground(params: &SimParams, r: f32, v: Vec3, w: Vec3) -> ParticleState {
    spheres(params, &[(Vec3::new(0.0, r + 1e-7, 0.0), r, v, w)])
}

/// Runs up to `steps` steps one at a time, calling `probe` with each
/// state until it returns false; returns the steps run.
pub(crate) fn trace(
    engine: &mut dyn Engine,
    steps: u32,
    mut probe: impl FnMut(u32, &ParticleState) -> bool,
) -> Result<u32, Error> {
    for k in 0..steps {
        engine.run(1)?;
        if !probe(k + 1, &engine.read_state()?) {
            return Ok(k + 1);
        }
    }
    Ok(steps)
}

/// Runs chunks of `chunk` steps (at most `max` in all) until sphere 0 has
/// left the ground's contact (its bottom above the ground and moving
/// up), and returns the state then: a rebound is read without running the
/// whole flight after it.
pub(crate) fn run_until_rebound(
    engine: &mut dyn Engine,
    chunk: u32,
    max: u32,
) -> Result<ParticleState, Error> {
    let mut done = 0;
    loop {
        engine.run(chunk)?;
        done += chunk;
        let s = engine.read_state()?;
        let (p, v) = (s.positions[0], s.velocities[0]);
        if (p.y > p.w && v.y > 0.0) || done >= max {
            return Ok(s);
        }
    }
}

/// Who runs the cases: the engines and the GPU context they need.
pub struct Runner<'a> {
    pub engines: Vec<EngineKind>,
    pub gpu: Option<&'a Arc<GpuContext>>,
}

impl Runner<'_> {
    pub(crate) fn each(
        &self,
        params: impl Into<Physics>,
        state: &ParticleState,
        mut measure: impl FnMut(&mut dyn Engine) -> Result<Vec<f64>, Error>,
    ) -> Result<Vec<(String, Vec<f64>)>, Error> {
        let params: Physics = params.into();
        let mut out = Vec::new();
        for kind in &self.engines {
            let mut engine = kind.build(self.gpu, &params, state)?;
            out.push((kind.name().to_string(), measure(engine.as_mut())?));
        }
        Ok(out)
    }
}

pub(crate) fn rows(
    test: &str,
    quantities: &[(&str, f64, f64)],
    measured: &[(String, Vec<f64>)],
) -> Vec<PhysicsRow> {
    quantities
        .iter()
        .enumerate()
        .map(|(q, &(name, analytic, tolerance))| PhysicsRow {
            test: test.into(),
            quantity: name.into(),
            analytic,
            values: measured.iter().map(|(e, v)| (e.clone(), v[q])).collect(),
            tolerance,
        })
        .collect()
}

/// Parameters of a Hertz case: material, no gravity, dashpot off.
pub(crate) fn hertz(youngs: f32, poisson: f32, density: f32, dt: f32) -> SimParams {
    SimParams {
        response: 1,
        normal_model: NormalModel::Hertz.code(),
        youngs,
        poisson,
        density,
        damping: 0.0,
        tangential_damping: 0.0,
        friction: 0.0,
        gravity: [0.0; 3],
        dt,
        ground_height: -1e3,
        ..Default::default()
    }
}

/// Chung & Ooi test 1: two glass spheres head on at ±10 m/s.
pub fn hertz_sphere_sphere(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, v) = (0.01f32, 10.0f32);
    let p = hertz(48e9, 0.2, 2800.0, 1e-7);
    let m = f64::from(p.mass_of(r));
    let (d, f, t) = analytic::hertz_impact(
        0.5 * m,
        0.5 * f64::from(r),
        analytic::e_star(48e9, 0.2, false),
        2.0 * f64::from(v),
    );
    let gap = 1e-6;
    let start = spheres(
        &p,
        &[
            (Vec3::new(-r - gap, 0.0, 0.0), r, Vec3::X * v, Vec3::ZERO),
            (Vec3::new(r + gap, 0.0, 0.0), r, -Vec3::X * v, Vec3::ZERO),
        ],
    );
    let measured = run.each(p, &start, |e| {
        impact_probe(e, 1200, p.dt, |s| {
            let dist = (s.positions[1] - s.positions[0]).truncate().length();
            (f64::from(2.0 * r - dist), f64::from(s.velocities[0].x), m)
        })
    })?;
    Ok(rows(
        "Hertz sphere–sphere (Chung & Ooi 1, glass, ±10 m/s)",
        &[
            ("δmax (m)", d, 0.01),
            ("Fmax (N)", f, 0.01),
            ("contact time (s)", t, 0.01),
        ],
        &measured,
    ))
}

/// Chung & Ooi test 2: an Al-alloy sphere onto the rigid ground at 0.2 m/s.
pub fn hertz_sphere_wall(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, v) = (0.1f32, 0.2f32);
    let p = SimParams {
        ground_height: 0.0,
        ..hertz(70e9, 0.3, 2699.0, 2e-6)
    };
    let m = f64::from(p.mass_of(r));
    let (d, f, t) = analytic::hertz_impact(
        m,
        f64::from(r),
        analytic::e_star(70e9, 0.3, true),
        f64::from(v),
    );
    let start = spheres(
        &p,
        &[(Vec3::new(0.0, r + 1e-6, 0.0), r, -Vec3::Y * v, Vec3::ZERO)],
    );
    let measured = run.each(p, &start, |e| {
        impact_probe(e, 1000, p.dt, |s| {
            (
                f64::from(r - s.positions[0].y),
                f64::from(s.velocities[0].y),
                m,
            )
        })
    })?;
    Ok(rows(
        "Hertz sphere–wall (Chung & Ooi 2, Al alloy, 0.2 m/s)",
        &[
            ("δmax (m)", d, 0.01),
            ("Fmax (N)", f, 0.01),
            ("contact time (s)", t, 0.01),
        ],
        &measured,
    ))
}

/// Steps until the contact has opened; from `probe` (overlap, velocity of
/// sphere 0 along the normal, its mass): [max overlap, max force from
/// m·Δv/dt, contact time: the steps whose force is not zero (under
/// no-tension damping the force ends before the overlap does)].
fn impact_probe(
    e: &mut dyn Engine,
    max_steps: u32,
    dt: f32,
    probe: impl Fn(&ParticleState) -> (f64, f64, f64),
) -> Result<Vec<f64>, Error> {
    let (mut dmax, mut fmax, mut steps_in, mut was_in) = (0f64, 0f64, 0u32, false);
    let mut v_prev = probe(&e.read_state()?).1;
    trace(e, max_steps, |_, s| {
        let (overlap, v, m) = probe(s);
        // Nothing but the contact acts (no gravity): the velocity changes
        // exactly in the steps with a contact force.
        let force = m * (v - v_prev).abs() / f64::from(dt);
        v_prev = v;
        fmax = fmax.max(force);
        dmax = dmax.max(overlap);
        if force > 0.0 {
            steps_in += 1;
            was_in = true;
        }
        // Done once the contact has opened.
        !(was_in && force == 0.0 && overlap <= 0.0)
    })?;
    Ok(vec![dmax, fmax, f64::from(steps_in) * f64::from(dt)])
}

/// The restitution a sphere rebounds from the ground with, dropped at
/// `speed` under `p` (no gravity): velocity out / velocity in.
fn rebound(
    run: &Runner,
    p: SimParams,
    r: f32,
    speed: f32,
    steps: u32,
) -> Result<Vec<(String, Vec<f64>)>, Error> {
    let start = on_ground(&p, r, -Vec3::Y * speed, Vec3::ZERO);
    run.each(p, &start, |e| {
        // Looked at every 50 steps: once the sphere is off the ground
        // nothing acts on it, so the velocity read is the same whenever
        // it is read (fewer steps past the rebound, the same figures).
        let s = run_until_rebound(e, 50, steps)?;
        Ok(vec![f64::from(s.velocities[0].y / speed)])
    })
}

/// Chung & Ooi test 3: Al2O3 onto the ground at 3.9 m/s, e swept; output e
/// against input e, for jostle's mapping and the linear-theory one.
pub fn restitution_sweep(run: &Runner) -> Result<(Vec<PhysicsRow>, Vec<PhysicsRow>), Error> {
    restitution_sweep_at(
        run,
        &[0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0],
    )
}

/// [`restitution_sweep`] at the input restitutions `sweep` only.
pub fn restitution_sweep_at(
    run: &Runner,
    sweep: &[f32],
) -> Result<(Vec<PhysicsRow>, Vec<PhysicsRow>), Error> {
    let (r, v) = (0.0025f32, 3.9f32);
    let base = SimParams {
        ground_height: 0.0,
        damping_mode: DampingMode::NoTension.code(),
        damping_form: crate::sim::DampingForm::Ratio.code(),
        ..hertz(380e9, 0.23, 4000.0, 1e-8)
    };
    let (mut ours, mut naive) = (Vec::new(), Vec::new());
    for &e in sweep {
        let mut p = base;
        p.set_restitution_coeff(e)?;
        // 6.1 µs of contact at e = 1 (600 steps): 4000 cover it with room.
        let m = rebound(run, p, r, v, 4000)?;
        ours.extend(rows(
            "restitution sweep (Chung & Ooi 3, Al2O3, 3.9 m/s), jostle's mapping",
            &[(&format!("e out at e = {e}"), f64::from(e), 0.01)],
            &m,
        ));
        let zeta = analytic::linear_theory_ratio(f64::from(e)) as f32;
        let p = SimParams {
            damping: zeta,
            tangential_damping: zeta,
            ..base
        };
        let m = rebound(run, p, r, v, 4000)?;
        naive.extend(rows(
            "restitution sweep, linear-theory mapping ζ = −ln e/√(π² + ln² e)",
            &[(&format!("e out at e = {e}"), f64::from(e), 0.01)],
            &m,
        ));
    }
    Ok((ours, naive))
}

/// Chung & Ooi test 4: oblique impacts, Al2O3, |v| = 3.9 m/s, μ = 0.092,
/// e = 0.98, Mindlin history: tangential restitution, spin and rebound
/// angle in gross sliding (θ above the sliding limit).
pub fn oblique_impact(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, speed, mu, e) = (0.0025f32, 3.9f32, 0.092f32, 0.98f32);
    let mut p = SimParams {
        ground_height: 0.0,
        friction: mu,
        tangential_model: crate::sim::TangentialModel::History.code(),
        damping_mode: DampingMode::NoTension.code(),
        ..hertz(380e9, 0.23, 4000.0, 2e-8)
    };
    p.set_restitution_coeff(e)?;
    let limit = analytic::oblique_sliding_limit(f64::from(mu), f64::from(e)).to_degrees();
    let mut out = Vec::new();
    for deg in [40.0f32, 50.0, 60.0, 70.0, 80.0] {
        assert!(f64::from(deg) > limit);
        let th = deg.to_radians();
        let (vn, vt) = (speed * th.cos(), speed * th.sin());
        let start = on_ground(&p, r, Vec3::new(vt, -vn, 0.0), Vec3::ZERO);
        let measured = run.each(p, &start, |eng| {
            let s = run_until_rebound(eng, 100, 2000)?;
            let (v, w) = (s.velocities[0], s.omegas[0]);
            // Spin about −z rolls the sphere towards +x; the contact
            // point moves at vx + ωz·r.
            let cp = f64::from(v.x + w.z * r);
            Ok(vec![
                f64::from(v.x / vt),
                f64::from(-w.z * r / vn),
                cp / f64::from(v.y),
            ])
        })?;
        let (tr, spin, tan_out) =
            analytic::oblique_sliding(f64::from(mu), f64::from(e), f64::from(th));
        out.extend(rows(
            &format!("oblique impact (Chung & Ooi 4, Al2O3), θ = {deg}°"),
            &[
                ("tangential restitution vt'/vt", tr, 0.01),
                ("spin ω·R/vn", spin, 0.02),
                ("rebound tan θ' (contact point)", tan_out, 0.02),
            ],
            &measured,
        ));
    }
    Ok(out)
}

/// The ground cases' model: hooke with tangential history, dt = 1e-4 s,
/// and `extra` on top (friction, rolling or twisting).
fn ground_params(extra: SimParams) -> SimParams {
    SimParams {
        response: 1,
        tangential_model: crate::sim::TangentialModel::History.code(),
        dt: 1e-4,
        ..extra
    }
}

/// One sphere of radius `r` resting on the ground at its equilibrium
/// overlap m·g/k, with velocity `v` and spin `w`.
fn resting_sphere(p: &SimParams, r: f32, v: Vec3, w: Vec3) -> ParticleState {
    let rest = p.mass_of(r) * 9.81 / p.stiffness;
    spheres(p, &[(Vec3::new(0.0, r - rest, 0.0), r, v, w)])
}

/// A sphere of r = 0.1 m resting on the ground (hooke, its equilibrium
/// overlap), launched at v0 = 1 m/s along x with no spin, μ = 0.5: final
/// speed 5/7·v0 and the time until it rolls, 2v0/(7μg).
pub fn slide_to_roll(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, v0, mu, g) = (0.1f32, 1.0f32, 0.5f32, 9.81f32);
    let p = ground_params(SimParams {
        friction: mu,
        ..Default::default()
    });
    let start = resting_sphere(&p, r, Vec3::X * v0, Vec3::ZERO);
    let measured = run.each(p, &start, |e| {
        let mut t_roll = f64::NAN;
        let traced = trace(e, 1000, |k, s| {
            let slip = s.velocities[0].x + s.omegas[0].z * r;
            if slip.abs() < 1e-3 * v0 {
                t_roll = f64::from(k) * f64::from(p.dt);
                return false;
            }
            true
        })?;
        // Rolling on to 0.1 s, where the speed is read.
        e.run(1000 - traced)?;
        let s = e.read_state()?;
        Ok(vec![f64::from(s.velocities[0].x), t_roll])
    })?;
    let (v_end, t_end) = analytic::slide_to_roll(f64::from(v0), 0.0, f64::from(mu), f64::from(g));
    Ok(rows(
        "sliding → rolling on the ground (hooke + history, μ = 0.5, v0 = 1 m/s)",
        &[
            ("final speed (m/s)", v_end, 0.01),
            ("time to roll (s)", t_end, 0.01),
        ],
        &measured,
    ))
}

/// Rolling resistance μr = 0.1 on a sphere of r = 0.1 m: spinning in place
/// on a frictionless ground (ω decays at 5μr·g/(2r)) and rolling without
/// slip with μ = 0.5 (5μr·g/(7r)); the slope of ω between two times.
pub fn rolling_resistance(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, g, mu_r) = (0.1f32, 9.81f32, 0.1f32);
    let mut out = Vec::new();
    for (rolls, mu) in [(false, 0.0f32), (true, 0.5)] {
        let p = ground_params(SimParams {
            friction: mu,
            rolling_friction: mu_r,
            ..Default::default()
        });
        let v = if rolls { 1.0f32 } else { 0.0 };
        let start = resting_sphere(&p, r, Vec3::X * v, Vec3::Z * -10.0);
        let measured = run.each(p, &start, |e| {
            e.run(500)?;
            let w1 = e.read_state()?.omegas[0].z;
            e.run(2000)?;
            let w2 = e.read_state()?.omegas[0].z;
            Ok(vec![f64::from(w2 - w1) / (2000.0 * f64::from(p.dt))])
        })?;
        let what = if rolls {
            "rolling without slip, μ = 0.5"
        } else {
            "spinning in place, μ = 0"
        };
        out.extend(rows(
            &format!("rolling resistance μr = 0.1 (EPSD), {what}"),
            &[(
                "dω/dt (rad/s²)",
                analytic::rolling_deceleration(f64::from(mu_r), f64::from(g), f64::from(r), rolls),
                0.01,
            )],
            &measured,
        ));
    }
    Ok(out)
}

/// Twisting resistance μtw = 0.5 (Marshall's stiffness and damping) on a
/// sphere of r = 0.1 m resting on the ground and spinning about the
/// vertical at 10 rad/s: its spin decays at μtw·a·g/(2/5·r²), a the contact
/// radius of the resting overlap; the slope of ω between two times.
pub fn twisting_resistance(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, g, mu_tw) = (0.1f32, 9.81f32, 0.5f32);
    let p = ground_params(SimParams {
        twisting_friction: mu_tw,
        ..Default::default()
    });
    let m = p.mass_of(r);
    let start = resting_sphere(&p, r, Vec3::ZERO, Vec3::Y * 10.0);
    let measured = run.each(p, &start, |e| {
        e.run(500)?;
        let w1 = e.read_state()?.omegas[0].y;
        e.run(2000)?;
        let w2 = e.read_state()?.omegas[0].y;
        Ok(vec![f64::from(w1 - w2) / (2000.0 * f64::from(p.dt))])
    })?;
    Ok(rows(
        "twisting resistance μtw = 0.5 (Marshall), spinning about the normal",
        &[(
            "−dω/dt (rad/s²)",
            analytic::twisting_deceleration(
                f64::from(mu_tw),
                f64::from(g),
                f64::from(r),
                f64::from(m),
                f64::from(p.stiffness),
            ),
            0.01,
        )],
        &measured,
    ))
}

/// The linear spring–dashpot, head on, ζ = 0.3, each damping mode:
/// restitution and contact time against the closed forms.
pub fn linear_spring_dashpot(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (r, v, zeta) = (0.1f32, 0.5f32, 0.3f64);
    let mut out = Vec::new();
    for mode in [
        DampingMode::Closing,
        DampingMode::Always,
        DampingMode::NoTension,
    ] {
        let p = SimParams {
            response: 1,
            gravity: [0.0; 3],
            ground_height: -10.0,
            damping_form: crate::sim::DampingForm::Ratio.code(),
            damping: zeta as f32,
            damping_mode: mode.code(),
            dt: 5e-6,
            ..Default::default()
        };
        let m = f64::from(p.mass_of(r));
        let omega0 = (f64::from(p.stiffness) / (0.5 * m)).sqrt();
        let start = spheres(
            &p,
            &[
                (Vec3::new(-r - 1e-6, 0.0, 0.0), r, Vec3::X * v, Vec3::ZERO),
                (Vec3::new(r + 1e-6, 0.0, 0.0), r, -Vec3::X * v, Vec3::ZERO),
            ],
        );
        let measured = run.each(p, &start, |e| {
            let mut res = impact_probe(e, 1500, p.dt, |s| {
                let dist = (s.positions[1] - s.positions[0]).truncate().length();
                (f64::from(2.0 * r - dist), f64::from(s.velocities[0].x), m)
            })?;
            let s = e.read_state()?;
            let e_out = f64::from(s.velocities[1].x - s.velocities[0].x) / f64::from(2.0 * v);
            res[0] = e_out;
            Ok(vec![res[0], res[2]])
        })?;
        out.extend(rows(
            &format!("linear spring–dashpot, ζ = 0.3, dashpot {}", mode.name()),
            &[
                (
                    "restitution",
                    analytic::linear_restitution(mode, zeta),
                    0.01,
                ),
                (
                    "contact time (s)",
                    analytic::linear_contact_time(mode, zeta, omega0),
                    0.01,
                ),
            ],
            &measured,
        ));
    }
    Ok(out)
}

/// The linear spring–dashpot with per-mass damping (LAMMPS' γ form:
/// γ = γ'·m*), unequal spheres head on, dashpot always: the ratio of the
/// pair is ζ = γ'·√m*/(2√k), restitution and contact time as the closed
/// forms of that ζ.
pub fn per_mass_damping(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (ra, rb, v, gamma) = (0.1f32, 0.07f32, 0.5f32, 500.0f32);
    let p = SimParams {
        response: 1,
        gravity: [0.0; 3],
        ground_height: -10.0,
        damping_form: crate::sim::DampingForm::PerMass.code(),
        damping: gamma,
        tangential_damping: 0.0,
        damping_mode: DampingMode::Always.code(),
        dt: 5e-6,
        ..Default::default()
    };
    let (ma, mb) = (f64::from(p.mass_of(ra)), f64::from(p.mass_of(rb)));
    let m_eff = ma * mb / (ma + mb);
    let k = f64::from(p.stiffness);
    let zeta = f64::from(gamma) * m_eff.sqrt() / (2.0 * k.sqrt());
    let omega0 = (k / m_eff).sqrt();
    let start = spheres(
        &p,
        &[
            (Vec3::new(-ra - 1e-6, 0.0, 0.0), ra, Vec3::X * v, Vec3::ZERO),
            (Vec3::new(rb + 1e-6, 0.0, 0.0), rb, -Vec3::X * v, Vec3::ZERO),
        ],
    );
    let measured = run.each(p, &start, |e| {
        let res = impact_probe(e, 4000, p.dt, |s| {
            let dist = (s.positions[1] - s.positions[0]).truncate().length();
            (f64::from(ra + rb - dist), f64::from(s.velocities[0].x), ma)
        })?;
        let s = e.read_state()?;
        let e_out = f64::from(s.velocities[1].x - s.velocities[0].x) / f64::from(2.0 * v);
        Ok(vec![e_out, res[2]])
    })?;
    Ok(rows(
        &format!("per-mass damping γ' = {gamma} 1/s, unequal spheres (ζ = {zeta:.4})"),
        &[
            (
                "restitution",
                analytic::linear_restitution(DampingMode::Always, zeta),
                0.01,
            ),
            (
                "contact time (s)",
                analytic::linear_contact_time(DampingMode::Always, zeta, omega0),
                0.01,
            ),
        ],
        &measured,
    ))
}

/// Two materials head on, Hertz: a glass sphere and a steel one (unequal
/// radii and masses). Elastic (e = 1 for both): δmax, Fmax and the
/// contact time of the Hertz impact with the mixed E* (1/E* = (1−νᵢ²)/Eᵢ +
/// (1−νⱼ²)/Eⱼ), R* and m*. Damped (e = 0.9 and 0.6): the pair rebounds
/// with √(0.9·0.6), the mixing rule's restitution.
pub fn two_material_impact(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let (ra, rb, v) = (0.01f32, 0.006f32, 2.0f32);
    let base = SimParams {
        damping_form: crate::sim::DampingForm::Ratio.code(),
        damping_mode: DampingMode::NoTension.code(),
        ..hertz(63e9, 0.24, 2500.0, 2e-8)
    };
    let material = |name: &str, density, youngs, poisson, e| Material {
        name: String::from(name),
        density,
        youngs,
        poisson,
        restitution: Some(e),
        damping: None,
        tangential_damping: None,
        friction: 0.0,
        ..Material::of_params("", &base)
    };
    let (ea, eb) = (0.9f32, 0.6f32);
    let mut out = Vec::new();
    for elastic in [true, false] {
        let (e1, e2) = if elastic { (1.0, 1.0) } else { (ea, eb) };
        let materials = Materials {
            list: vec![
                material("glass", 2500.0, 63e9, 0.24, e1),
                material("steel", 7800.0, 200e9, 0.3, e2),
            ],
            ..Materials::default()
        };
        let physics = Physics::new(base, materials.table(&base)?)?;
        let mut start = spheres(
            &base,
            &[
                (Vec3::new(-ra - 1e-7, 0.0, 0.0), ra, Vec3::X * v, Vec3::ZERO),
                (Vec3::new(rb + 1e-7, 0.0, 0.0), rb, -Vec3::X * v, Vec3::ZERO),
            ],
        );
        start.omegas[1].w = 1.0;
        for (i, m) in materials.list.iter().enumerate() {
            start.velocities[i].w = m.mass_of(start.positions[i].w);
        }
        let (ma, mb) = (
            f64::from(start.velocities[0].w),
            f64::from(start.velocities[1].w),
        );
        let m_eff = ma * mb / (ma + mb);
        let r_eff = f64::from(ra) * f64::from(rb) / f64::from(ra + rb);
        let e_star = 1.0 / ((1.0 - 0.24f64 * 0.24) / 63e9 + (1.0 - 0.3f64 * 0.3) / 200e9);
        let measured = run.each(&physics, &start, |e| {
            let mut res = impact_probe(e, 20000, base.dt, |s| {
                let dist = (s.positions[1] - s.positions[0]).truncate().length();
                (f64::from(ra + rb - dist), f64::from(s.velocities[0].x), ma)
            })?;
            let s = e.read_state()?;
            res.push(f64::from(s.velocities[1].x - s.velocities[0].x) / f64::from(2.0 * v));
            Ok(res)
        })?;
        if elastic {
            let (d, f, t) = analytic::hertz_impact(m_eff, r_eff, e_star, 2.0 * f64::from(v));
            let measured: Vec<(String, Vec<f64>)> = measured
                .into_iter()
                .map(|(k, v)| (k, v[..3].to_vec()))
                .collect();
            out.extend(rows(
                "two materials head on, elastic (glass 1 cm on steel 6 mm, ±2 m/s; mixed E*)",
                &[
                    ("δmax (m)", d, 0.01),
                    ("Fmax (N)", f, 0.01),
                    ("contact time (s)", t, 0.01),
                ],
                &measured,
            ));
        } else {
            let measured: Vec<(String, Vec<f64>)> =
                measured.into_iter().map(|(k, v)| (k, vec![v[3]])).collect();
            out.extend(rows(
                "two materials head on, e = 0.9 and 0.6: the pair's √(eᵢ·eⱼ)",
                &[("restitution", (f64::from(ea) * f64::from(eb)).sqrt(), 0.01)],
                &measured,
            ));
        }
    }
    Ok(out)
}

/// Every case, in report order. The linear-theory sweep is returned apart:
/// it is shown, not held to the tolerance.
pub fn run_all(run: &Runner) -> Result<(Vec<PhysicsRow>, Vec<PhysicsRow>), Error> {
    let mut rows = Vec::new();
    rows.extend(hertz_sphere_sphere(run)?);
    rows.extend(hertz_sphere_wall(run)?);
    let (ours, naive) = restitution_sweep(run)?;
    rows.extend(ours);
    rows.extend(oblique_impact(run)?);
    rows.extend(slide_to_roll(run)?);
    rows.extend(rolling_resistance(run)?);
    rows.extend(twisting_resistance(run)?);
    rows.extend(linear_spring_dashpot(run)?);
    rows.extend(per_mass_damping(run)?);
    rows.extend(two_material_impact(run)?);
    rows.extend(super::impacts::sliding_impacts(run)?);
    rows.extend(super::impacts::sticking_impact(run)?);
    rows.extend(super::impacts::rolling_off_a_sphere(run)?);
    rows.extend(super::cohesion::jkr_pull_off(run)?);
    rows.extend(super::cohesion::dmt_pull_off(run)?);
    Ok((rows, naive))
}
