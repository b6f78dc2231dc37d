//! A heap poured onto the ground and its angle of repose: the bulk check
//! of `jostle verify physics` (and `tests/heap.rs`).
//!
//! Spheres (r = 5 cm, 2500 kg/m³, hooke k = 2·10⁵ N/m so a 20-layer heap
//! presses in by ~2.5 % of a radius, e = 0.3) are poured from a region
//! 10 radii across, 20 radii up, onto the bare ground, then left to settle.
//! The angle is measured on the heap's flank: the top of the heap in rings
//! around its axis, a straight line fitted through the rings whose top
//! stands between 20 % and 80 % of the heap's height.
//!
//! Reference: Zhou, Wright, Yang, Xu & Yu, Physica A 269 (1999) 536 and
//! Zhou et al., Phys. Rev. E 64, 021301 (2001): mono-sized spheres with
//! sliding friction ≈ 0.4–0.5 and rolling resistance form heaps of about
//! 25°–35°, and the angle falls towards 20° and below without rolling
//! resistance. The test holds the full model to 20°–40°.

use std::sync::Arc;

use glam::Vec3;

use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::sim::{
    DampingMode, ParticleState, Physics, SceneKind, SceneSpec, SimParams, TangentialModel,
};

/// One poured heap.
#[derive(Clone, Debug, PartialEq)]
pub struct Heap {
    /// Which contact model.
    pub model: String,
    pub engine: String,
    pub spheres: usize,
    /// Angle of repose after pouring and settling, degrees.
    pub angle: f64,
    /// The angle after a further `extra_s` seconds.
    pub angle_later: f64,
    pub extra_s: f64,
    /// Heap height and base radius, m.
    pub height: f64,
    pub radius: f64,
}

/// The heap's parameters: `full` is hooke + tangential history (μ = 0.5)
/// + rolling resistance μr = 0.1; otherwise the viscous model the `dem`
///   response had before (μ = 0.5, no rolling resistance).
pub fn heap_params(full: bool) -> SimParams {
    let mut p = SimParams {
        response: 1,
        radius: 0.05,
        density: 2500.0,
        stiffness: 2e5,
        tangential_stiffness: 2e5 * 2.0 / 7.0,
        friction: 0.5,
        dt: 2.5e-4,
        damping_mode: DampingMode::NoTension.code(),
        ..Default::default()
    };
    if full {
        p.tangential_model = TangentialModel::History.code();
        p.rolling_friction = 0.1;
    }
    p.set_restitution_coeff(0.3).expect("0.3 is a restitution");
    p
}

/// The angle of repose of `state`'s heap (degrees), its height and base
/// radius: rings 1 diameter wide around the vertical axis through the
/// spheres' mean, the highest sphere top per ring, a least-squares line
/// through the rings inside the base whose top lies between 20 % and 80 %
/// of the height (the base: the last ring whose top stands above two
/// diameters).
pub fn angle_of_repose(state: &ParticleState, ground: f32) -> Option<(f64, f64, f64)> {
    let n = state.len();
    if n < 50 {
        return None;
    }
    let centre = state.positions.iter().map(|p| p.truncate()).sum::<Vec3>() / n as f32;
    let d = 2.0 * state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
    let rings = 200usize;
    let mut top = vec![f64::NEG_INFINITY; rings];
    for p in &state.positions {
        let rho = ((p.x - centre.x).powi(2) + (p.z - centre.z).powi(2)).sqrt();
        let k = (rho / d) as usize;
        if k < rings {
            top[k] = top[k].max(f64::from(p.y + p.w - ground));
        }
    }
    let base = (0..rings).rev().find(|&k| top[k] > f64::from(2.0 * d))?;
    let height = top.iter().copied().fold(0.0, f64::max);
    // The flank: rings whose top lies between 20 % and 80 % of the
    // height, inside the base (a skirt of spheres that bounced off is
    // lower than that and left out).
    let pts: Vec<(f64, f64)> = (0..=base)
        .filter(|&k| top[k] >= 0.2 * height && top[k] <= 0.8 * height)
        .map(|k| ((k as f64 + 0.5) * f64::from(d), top[k]))
        .collect();
    if std::env::var_os("JOSTLE_HEAP_PROFILE").is_some() {
        eprintln!("heap profile (ring, top): {:?}", &top[..=base]);
    }
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(x, y), p| (x + p.0, y + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2))
    });
    let slope = sxy / sxx;
    Some((
        (-slope).atan().to_degrees(),
        height,
        (base as f64 + 1.0) * f64::from(d),
    ))
}

/// Pours `n` spheres on `kind`, lets them settle `settle_s` seconds after
/// the last insertion, measures, runs `extra_s` more, measures again.
pub fn pour_heap(
    kind: EngineKind,
    gpu: Option<&Arc<GpuContext>>,
    full: bool,
    n: u32,
    settle_s: f64,
    extra_s: f64,
) -> Result<Heap, Error> {
    let spec = SceneSpec {
        pour_rate: Some(300.0),
        pour_width: Some(0.7),
        ..SceneSpec::new(SceneKind::Pour, n)
    };
    let model = if full {
        "hooke + history + rolling μr = 0.1"
    } else {
        "viscous (the earlier dem model)"
    };
    let physics = Physics::single(heap_params(full));
    pour_physics(kind, gpu, physics, &spec, settle_s, extra_s, model).map(|(h, _)| h)
}

/// Pours the pour scene `spec` under `physics` on `kind`, lets it settle
/// `settle_s` seconds after the last insertion, measures, runs `extra_s`
/// more, measures again: the heap (its model called `model`) and the
/// state at the first measurement.
pub fn pour_physics(
    kind: EngineKind,
    gpu: Option<&Arc<GpuContext>>,
    physics: Physics,
    spec: &SceneSpec,
    settle_s: f64,
    extra_s: f64,
    model: &str,
) -> Result<(Heap, ParticleState), Error> {
    let dt = f64::from(physics.dt);
    let ground = physics.ground_height;
    let rate = f64::from(spec.pour_rate.unwrap_or(300.0));
    let (mut engine, _) = kind.build_scene(gpu, physics, spec)?;
    let pour_s = f64::from(spec.count) / rate;
    let steps = |s: f64| (s / dt).round() as u32;
    engine.run(steps(pour_s + settle_s))?;
    let first = engine.read_state()?;
    // Spheres that spread into a layer under two diameters high stand at
    // no angle: 0°, their height, and the layer's radius.
    let measure = |s: &ParticleState| {
        angle_of_repose(s, ground).unwrap_or_else(|| {
            let centre = s.positions.iter().map(|p| p.truncate()).sum::<Vec3>() / s.len() as f32;
            let (mut h, mut r) = (0f64, 0f64);
            for p in &s.positions {
                h = h.max(f64::from(p.y + p.w - ground));
                r = r.max(f64::from((p.truncate() - centre).with_y(0.0).length()));
            }
            (0.0, h, r)
        })
    };
    let (angle, height, radius) = measure(&first);
    engine.run(steps(extra_s))?;
    let (angle_later, _, _) = measure(&engine.read_state()?);
    Ok((
        Heap {
            model: model.into(),
            engine: kind.name().into(),
            spheres: first.len(),
            angle,
            angle_later,
            extra_s,
            height,
            radius,
        },
        first,
    ))
}
