//! Cohesion cases of `jostle verify physics`: a sphere held to the ground
//! by cohesion is pulled off it by a constant force (gravity pointing up)
//! of 1.1 times the pull-off force, from rest at its zero-load overlap, no
//! dashpot, no friction. The contact force is read off the motion, step
//! by step: F(xₖ) = m·((vₖ₊₁ − vₖ)/dt − g) under semi-implicit Euler.
//!
//! - JKR: the pull moves the sphere along the whole JKR curve (the net
//!   force is up everywhere, as the contact never pulls harder than 3πγR*)
//!   until it snaps: the tensile peak is the pull-off force 3πγR*, the
//!   force at δ = 0 is 8/9 of it, the force at half the zero-load overlap
//!   and at half the snap's is F(δ) of the parametric curve, and the last
//!   overlap held is the snap's δc = −¾·(4π²γ²R*/E*²)^{1/3};
//! - DMT: the tensile peak, just before the contact opens at δ = 0, is
//!   4πγR*.

use glam::Vec3;

use super::physics::{PhysicsRow, Runner, rows, spheres, trace};
use crate::Error;
use crate::sim::analytic::Jkr;
use crate::sim::{CohesionModel, NormalModel, SimParams};

/// The sphere (r = 1 cm, 1000 kg/m³; the ground at y = −r) and the wall's material (E = 1 MPa,
/// ν = 0.3: E* = E/(1−ν²) against the rigid ground), γ = 0.1 J/m².
fn params(cohesion: CohesionModel) -> SimParams {
    SimParams {
        response: 1,
        normal_model: NormalModel::Hertz.code(),
        cohesion_model: cohesion.code(),
        youngs: 1e6,
        poisson: 0.3,
        density: 1000.0,
        surface_energy: 0.1,
        damping: 0.0,
        tangential_damping: 0.0,
        friction: 0.0,
        dt: 5e-6,
        // The sphere's centre near 0, where f32 resolves overlaps of
        // 1e-5 m to 1e-12 m.
        ground_height: -R,
        ..Default::default()
    }
}

const R: f32 = 0.01;

/// (overlap, contact force) at each step of a pull.
type Path = Vec<(f64, f64)>;

/// One sphere pulled off the ground from overlap `rest` by `pull` N:
/// each engine's (overlap, contact force) at every step until the
/// contact is gone (a free step: no force) or `max` steps.
fn pull(
    run: &Runner,
    p: SimParams,
    rest: f64,
    pull: f64,
    max: u32,
) -> Result<Vec<(String, Path)>, Error> {
    let m = f64::from(p.mass_of(R));
    let g = pull / m;
    let p = SimParams {
        gravity: [0.0, g as f32, 0.0],
        ..p
    };
    let start = spheres(
        &p,
        &[(Vec3::new(0.0, -rest as f32, 0.0), R, Vec3::ZERO, Vec3::ZERO)],
    );
    let dt = f64::from(p.dt);
    let mut paths = Vec::new();
    let names = run.each(p, &start, |e| {
        let mut path = Vec::new();
        let (mut y, mut v) = (-rest, 0.0);
        trace(e, max, |_, s| {
            let (y1, v1) = (f64::from(s.positions[0].y), f64::from(s.velocities[0].y));
            let force = m * ((v1 - v) / dt - g);
            // Free flight (only the rounding of v, 1e-7 of it a step),
            // apart from the ground: the contact is gone. (The start, at
            // zero load, is force-free too.)
            let free = force.abs() < 1e-3 * pull && -y < 0.0;
            if !free {
                path.push((-y, force));
            }
            (y, v) = (y1, v1);
            !free
        })?;
        paths.push(path);
        Ok(Vec::new())
    })?;
    Ok(names.into_iter().map(|(n, _)| n).zip(paths).collect())
}

/// The force of a path at overlap `delta`, interpolated between the two
/// steps around it (the path runs from the start to negative overlaps).
fn force_at(path: &[(f64, f64)], delta: f64) -> f64 {
    path.windows(2)
        .find(|w| (w[0].0 - delta) * (w[1].0 - delta) <= 0.0 && w[0].0 != w[1].0)
        .map_or(f64::NAN, |w| {
            let t = (delta - w[0].0) / (w[1].0 - w[0].0);
            w[0].1 + t * (w[1].1 - w[0].1)
        })
}

/// JKR: the pull-off force, the curve, the snap.
pub fn jkr_pull_off(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let p = params(CohesionModel::Jkr);
    let nu = f64::from(p.poisson);
    let jkr = Jkr {
        gamma: f64::from(p.surface_energy),
        r_eff: f64::from(R),
        e_star: f64::from(p.youngs) / (1.0 - nu * nu),
    };
    let a0 = jkr.zero_load_radius();
    let rest = jkr.overlap(a0);
    let snap = jkr.snap_overlap();
    let fc = jkr.pulloff();
    let paths = pull(run, p, rest, 1.1 * fc, 100_000)?;
    let measured: Vec<(String, Vec<f64>)> = paths
        .into_iter()
        .map(|(name, path)| {
            let peak = path.iter().map(|&(_, f)| -f).fold(f64::NAN, f64::max);
            let last = path.last().map_or(f64::NAN, |&(d, _)| d);
            let values = vec![
                peak,
                -force_at(&path, 0.0),
                force_at(&path, 0.5 * rest),
                -force_at(&path, 0.5 * snap),
                last,
            ];
            (name, values)
        })
        .collect();
    Ok(rows(
        &format!(
            "JKR: a sphere (r = 1 cm) pulled off the ground by 1.1 × 3πγR* (γ = {} J/m², E* = \
             {:.3e} Pa)",
            p.surface_energy, jkr.e_star
        ),
        &[
            ("pull-off force 3πγR* (N)", fc, 0.01),
            ("tension at δ = 0, 8/9 of it (N)", 8.0 / 9.0 * fc, 0.01),
            (
                "force at δ = δ₀/2 on the curve (N)",
                jkr.force_at(0.5 * rest),
                0.01,
            ),
            (
                "tension at δ = δc/2 on the curve (N)",
                -jkr.force_at(0.5 * snap),
                0.01,
            ),
            ("last overlap held, the snap δc (m)", snap, 0.01),
        ],
        &measured,
    ))
}

/// DMT: the pull-off force.
pub fn dmt_pull_off(run: &Runner) -> Result<Vec<PhysicsRow>, Error> {
    let p = params(CohesionModel::Dmt);
    let nu = f64::from(p.poisson);
    let e_star = f64::from(p.youngs) / (1.0 - nu * nu);
    let (gamma, r) = (f64::from(p.surface_energy), f64::from(R));
    let fc = 4.0 * std::f64::consts::PI * gamma * r;
    // Zero load: 4/3·E*·√R·δ^{3/2} = 4πγR.
    let rest = (fc * 3.0 / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let paths = pull(run, p, rest, 1.1 * fc, 100_000)?;
    let measured: Vec<(String, Vec<f64>)> = paths
        .into_iter()
        .map(|(name, path)| {
            let peak = path.iter().map(|&(_, f)| -f).fold(f64::NAN, f64::max);
            (name, vec![peak])
        })
        .collect();
    Ok(rows(
        &format!(
            "DMT: a sphere (r = 1 cm) pulled off the ground by 1.1 × 4πγR* (γ = {} J/m²)",
            p.surface_energy
        ),
        &[("pull-off force 4πγR* (N)", fc, 0.01)],
        &measured,
    ))
}
