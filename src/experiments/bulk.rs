//! The bulk checks of cohesion and mixtures in `jostle verify physics`:
//!
//! - **a cohesive heap stands steeper**: the heap of [`super::heap`] with
//!   Hertz contacts (E = 200 MPa, ν = 0.3; the dashpot always on, e = 0.3)
//!   poured twice, without cohesion and with JKR of γ = 300 J/m² (pull-off
//!   3πγR* = 5.5 sphere weights between two spheres): the angles of repose
//!   side by side;
//! - **a two-size heap segregates**: spheres of r = 5 cm and 2.5 cm, half
//!   the mass each (eight small to one large), poured together: the large
//!   ones roll to the toe; the measure is the mean distance from the heap's
//!   axis of the large spheres over that of the small ones (1 for a mixed
//!   heap, above 1 when the large gather at the toe).
//!
//! Both on cpu-grid, as the heap is (the physics suite holds the engines
//! to the same contact law); their final states are written beside the
//! report for `jostle render`.

use std::sync::Arc;

use glam::Vec3;

use super::heap::{Heap, heap_params, pour_physics};
use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::sim::mixture::{FractionBy, Mixture, Radii};
use crate::sim::{
    CohesionModel, DampingMode, Material, Materials, NormalModel, ParticleState, Physics,
    SceneKind, SceneSpec, SimParams,
};

/// The heap's full model with Hertz contacts and, with `gamma` > 0, JKR.
fn hertz_heap_params(gamma: f32) -> Result<SimParams, Error> {
    let mut p = SimParams {
        normal_model: NormalModel::Hertz.code(),
        youngs: 2e8,
        poisson: 0.3,
        damping_mode: DampingMode::Always.code(),
        cohesion_model: if gamma > 0.0 {
            CohesionModel::Jkr.code()
        } else {
            CohesionModel::None.code()
        },
        surface_energy: gamma,
        ..heap_params(true)
    };
    p.set_restitution_coeff(0.3)?;
    Ok(p)
}

/// The surface energy of the cohesive heap, J/m².
pub const HEAP_GAMMA: f32 = 300.0;

/// The Hertz heap poured without cohesion and with JKR γ =
/// [`HEAP_GAMMA`]: the heaps and their final states, in that order.
pub fn cohesive_heaps(
    kind: EngineKind,
    gpu: Option<&Arc<GpuContext>>,
    n: u32,
) -> Result<Vec<(Heap, ParticleState)>, Error> {
    [0.0, HEAP_GAMMA]
        .into_iter()
        .map(|gamma| hertz_heap(kind, gpu, n, gamma))
        .collect()
}

/// The Hertz heap of `n` spheres with JKR of surface energy `gamma` (0:
/// none).
pub fn hertz_heap(
    kind: EngineKind,
    gpu: Option<&Arc<GpuContext>>,
    n: u32,
    gamma: f32,
) -> Result<(Heap, ParticleState), Error> {
    let p = hertz_heap_params(gamma)?;
    let spec = SceneSpec {
        pour_rate: Some(300.0),
        pour_width: Some(0.7),
        ..SceneSpec::new(SceneKind::Pour, n)
    };
    let label = if gamma > 0.0 {
        format!("hertz + history + rolling, JKR γ = {gamma} J/m²")
    } else {
        "hertz + history + rolling, no cohesion".into()
    };
    pour_physics(kind, gpu, Physics::single(p), &spec, 2.0, 1.0, &label)
}

/// A poured two-size heap: the heap, the segregation measure (large
/// spheres' mean distance from the axis over the small ones'), the final
/// state (type 0 large, 1 small).
pub fn segregated_heap(
    kind: EngineKind,
    gpu: Option<&Arc<GpuContext>>,
    n: u32,
) -> Result<(Heap, f64, ParticleState), Error> {
    let (large, small) = (0.05f32, 0.025f32);
    let p = SimParams {
        contact_slots: SimParams::contact_slots_for(large / small),
        ..heap_params(true)
    };
    let materials = Materials {
        list: vec![
            Material::of_params("large", &p),
            Material::of_params("small", &p),
        ],
        ..Materials::default()
    };
    let physics = Physics::new(p, materials.table(&p)?)?;
    let mixture = Mixture::new(
        &[
            (0.5, Radii::Uniform(large, large), p.density),
            (0.5, Radii::Uniform(small, small), p.density),
        ],
        FractionBy::Mass,
    )?;
    let spec = SceneSpec {
        pour_rate: Some(600.0),
        pour_width: Some(0.9),
        mixture: Some(mixture),
        ..SceneSpec::new(SceneKind::Pour, n)
    };
    let (heap, state) = pour_physics(
        kind,
        gpu,
        physics,
        &spec,
        2.0,
        0.5,
        "hooke + history + rolling, two sizes (r = 5 and 2.5 cm, half the mass each)",
    )?;
    let centre = state.positions.iter().map(|q| q.truncate()).sum::<Vec3>() / state.len() as f32;
    let mut sum = [0f64; 2];
    let mut count = [0usize; 2];
    for (q, w) in state.positions.iter().zip(&state.omegas) {
        let t = usize::from(w.w > 0.5);
        sum[t] += f64::from((q.truncate() - centre).with_y(0.0).length());
        count[t] += 1;
    }
    if count.contains(&0) {
        return Err(Error::invalid(
            "the two-size heap holds spheres of one size only",
        ));
    }
    let ratio = (sum[0] / count[0] as f64) / (sum[1] / count[1] as f64);
    Ok((heap, ratio, state))
}
