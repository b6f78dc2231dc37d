//! `jostle bench chute`: the dense, contact-heavy workload a granular code
//! is judged on, after LAMMPS' `bench/in.chute`: a bed of spheres, periodic
//! in x and z, on the ground, under gravity tilted 26° towards +x, so it
//! flows down the chute.
//!
//! The bed is a simple cubic packing pressed 1 % into its neighbours
//! (spacing 1.98 r: six contacts per sphere from the first step, as a
//! settled bed has), 2 % jitter, `layers` deep; the domain is a square of
//! side `columns · 1.98 r`. Spheres r = 0.05 m, 2500 kg/m³, the full
//! model: hooke k = 2·10⁵ N/m with tangential history (μ = 0.5), rolling
//! resistance μr = 0.1, e = 0.3, dt = 2.5·10⁻⁴ s.

use std::sync::Arc;

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::io::{Frame, Values};
use crate::sim::{Materials, PERIODIC_X, PERIODIC_Z, ParticleState, Physics, Settings, SimParams};

/// The chute's parameters (periodic domain of side `side`).
pub fn chute_params(side: f32) -> SimParams {
    let tilt = 26f32.to_radians();
    SimParams {
        gravity: [9.81 * tilt.sin(), -9.81 * tilt.cos(), 0.0],
        periodic: PERIODIC_X | PERIODIC_Z,
        period: [side, side],
        seed: 2026,
        ..super::heap::heap_params(true)
    }
}

/// The chute's materials for `types` > 1 (`None` for 1: the chute's own
/// one): [`super::varied_materials`].
pub fn chute_materials(side: f32, types: u32) -> Option<Materials> {
    super::varied_materials(&chute_params(side), types)
}

/// The chute's physics with `types` materials ([`chute_materials`]).
pub fn chute_physics(side: f32, types: u32) -> Result<Physics, Error> {
    let params = chute_params(side);
    match chute_materials(side, types) {
        None => Ok(Physics::single(params)),
        Some(m) => Physics::new(params, m.table(&params)?),
    }
}

/// `chute_bed`'s spheres given `materials` in turn (sphere i is of type
/// i mod their number), their masses from the materials' densities.
pub fn mix_bed(state: &mut ParticleState, materials: Option<&Materials>) {
    let Some(m) = materials else { return };
    let types = m.list.len();
    for (i, (w, v)) in state
        .omegas
        .iter_mut()
        .zip(&mut state.velocities)
        .enumerate()
    {
        let t = i % types;
        w.w = t as f32;
        v.w = m.list[t].mass_of(state.positions[i].w);
    }
}

/// The chute of [`run_chute`] as a case: the settings whose physics is
/// [`chute_physics`]'s (`[[materials]]` for `types` > 1) and the bed as a
/// frame for the case's `init` file (a `type` column for `types` > 1):
/// `jostle run` on the two reproduces the bench's run bit for bit.
pub fn chute_case(n: u32, types: u32) -> (Settings, Frame) {
    let (mut start, side) = chute_bed(n, 2026);
    let materials = chute_materials(side, types);
    mix_bed(&mut start, materials.as_ref());
    let mut settings = Settings::of_params(&chute_params(side));
    let mut frame = Frame::from_state(&start, Some(0), Some(0.0));
    if let Some(m) = materials {
        settings.material = Default::default();
        settings.materials = m.list;
        let types = start
            .omegas
            .iter()
            .map(|w| i64::from(w.w as u32) + 1)
            .collect();
        frame.set_attribute("type", Values::Int(types));
    }
    (settings, frame)
}

/// The bed for about `n` spheres: `layers` = 16 deep (fewer for small
/// N), columns² per layer; returns the state and its domain side.
pub fn chute_bed(n: u32, params_seed: u32) -> (ParticleState, f32) {
    let r = 0.05f32;
    let spacing = 1.98 * r;
    let layers = 16u32.min(n.max(1));
    let columns = ((f64::from(n) / f64::from(layers)).sqrt().round() as u32).max(2);
    let side = columns as f32 * spacing;
    let params = chute_params(side);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(u64::from(params_seed));
    let mut s = ParticleState::default();
    for y in 0..layers {
        for z in 0..columns {
            for x in 0..columns {
                let c = Vec3::new(
                    -0.5 * side + (x as f32 + 0.5) * spacing,
                    0.99 * r + y as f32 * spacing,
                    -0.5 * side + (z as f32 + 0.5) * spacing,
                ) + Vec3::new(
                    rng.random_range(-0.02..0.02),
                    rng.random_range(-0.02..0.0),
                    rng.random_range(-0.02..0.02),
                ) * r;
                s.positions.push(c.extend(r));
                s.velocities
                    .push(Vec4::new(0.0, 0.0, 0.0, params.mass_of(r)));
                s.colours.push(Vec4::new(0.4, 0.55, 0.8, 0.0));
                s.omegas.push(Vec4::ZERO);
            }
        }
    }
    (s, side)
}

/// One timed chute run.
#[derive(Clone, Debug, Serialize)]
pub struct ChuteRow {
    pub engine: &'static str,
    pub n: u32,
    pub warmup: u32,
    pub steps: u32,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    /// Spheres touching another, as a fraction, averaged over the timed
    /// steps.
    pub colliding_fraction: f64,
    /// Contacts per sphere at the end (ground included), from the
    /// contact tables: how contact-heavy the run was.
    pub contacts_per_sphere: f64,
    /// Mean flow speed along x at the end, m/s.
    pub mean_vx: f64,
    /// Materials the spheres are of, in turn (1: the chute's one).
    pub types: u32,
    pub status: String,
}

/// Runs the chute for about `n` spheres on `engine`.
pub fn run_chute(
    gpu: Option<&Arc<GpuContext>>,
    engine: EngineKind,
    n: u32,
    warmup: u32,
    steps: u32,
    types: u32,
) -> Result<ChuteRow, Error> {
    let (mut start, side) = chute_bed(n, 2026);
    let n = start.len() as u32;
    let params = chute_physics(side, types)?;
    mix_bed(&mut start, chute_materials(side, types).as_ref());
    engine.check(gpu.map(|g| g.as_ref()), &params, n)?;
    let mut e = engine.build(gpu, &params, &start)?;
    drop(start);
    e.run(warmup)?;
    let (seconds, stats) = super::timed(steps, |k| e.run(k))?;
    let colliding: u64 = stats.iter().map(|s| u64::from(s.colliding)).sum();
    let held = e.read_history()?.occupied();
    let state = e.read_state()?;
    let finite = state.first_non_finite().is_none();
    let mean_vx = state.velocities.iter().map(|v| f64::from(v.x)).sum::<f64>() / f64::from(n);
    Ok(ChuteRow {
        engine: engine.name(),
        n,
        warmup,
        steps,
        seconds,
        particle_steps_per_s: f64::from(steps) * f64::from(n) / seconds,
        colliding_fraction: colliding as f64 / (f64::from(steps) * f64::from(n)),
        contacts_per_sphere: held as f64 / f64::from(n),
        mean_vx,
        types: types.max(1),
        status: if finite {
            "ok".into()
        } else {
            "non-finite state".into()
        },
    })
}
