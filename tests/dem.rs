//! The `dem` response: the spring–dashpot gives the restitution and the
//! resting overlap its formulas predict, and the GPU engine agrees with
//! the CPU reference (the pile test is in `grid.rs`, on the fast engine).

mod common;

use glam::{Vec3, Vec4};
use jostle::engines::EngineKind;
use jostle::sim::DampingMode;
use jostle::sim::analytic::linear_restitution;
use jostle::sim::{ParticleState, SimParams, Tolerance, compare_states};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const MASS: f32 = 1.0 / 64.0;

fn dem(params: SimParams) -> SimParams {
    SimParams {
        response: 1,
        ..params
    }
}

fn state(spheres: &[(Vec3, f32, Vec3)]) -> ParticleState {
    ParticleState {
        positions: spheres.iter().map(|(c, r, _)| c.extend(*r)).collect(),
        velocities: spheres.iter().map(|(_, _, v)| v.extend(MASS)).collect(),
        colours: vec![Vec4::ONE; spheres.len()],
        omegas: vec![Vec4::ZERO; spheres.len()],
    }
}

#[test]
fn head_on_collision_restitution_matches_the_spring_dashpot_formula() {
    let ctx = common::gpu();
    // No gravity, no ground contact: two equal spheres meet head on.
    let params = dem(SimParams {
        gravity: [0.0; 3],
        dt: 1e-5,
        ground_height: -10.0,
        ..Default::default()
    });
    let zeta = f64::from(params.damping)
        / (2.0 * (f64::from(params.stiffness) * f64::from(MASS) / 2.0).sqrt());
    let predicted = linear_restitution(DampingMode::Closing, zeta);
    assert!(predicted > 0.5 && predicted < 0.95, "{predicted}");
    for kind in EngineKind::ALL {
        let start = state(&[
            (Vec3::new(-0.1005, 1.0, 0.0), 0.1, Vec3::new(0.5, 0.0, 0.0)),
            (Vec3::new(0.1005, 1.0, 0.0), 0.1, Vec3::new(-0.5, 0.0, 0.0)),
        ]);
        let mut engine = kind.build(Some(&ctx), params, &start).unwrap();
        // 1 ms to meet, about 3 ms in contact, then apart: 8 ms.
        engine.run(800).unwrap();
        let s = engine.read_state().unwrap();
        let gap = s.positions[1].x - s.positions[0].x - 0.2;
        assert!(gap > 0.0, "{}: still in contact", kind.name());
        let e = f64::from(s.velocities[1].x - s.velocities[0].x) / 1.0;
        assert!(
            (e - predicted).abs() <= 0.02 * predicted,
            "{}: restitution {e:.4}, formula {predicted:.4}",
            kind.name()
        );
    }
}

#[test]
fn a_sphere_resting_on_the_ground_settles_at_overlap_mg_over_k() {
    let ctx = common::gpu();
    let params = dem(SimParams {
        dt: 1e-4,
        damping: 1.0,
        ..Default::default()
    });
    let expected = MASS * 9.81 / params.stiffness;
    for kind in EngineKind::ALL {
        let start = state(&[(Vec3::new(0.0, 0.1, 0.0), 0.1, Vec3::ZERO)]);
        let mut engine = kind.build(Some(&ctx), params, &start).unwrap();
        // The dashpot (ζ ≈ 0.045 of critical, acting while the contact
        // closes) damps the bounce e-fold every ~60 ms: after 0.4 s the
        // overlap is within 0.2 % of mg/k, ten times inside the check.
        engine.run(4_000).unwrap();
        let s = engine.read_state().unwrap();
        let overlap = 0.1 - s.positions[0].y;
        assert!(
            (overlap - expected).abs() <= 0.02 * expected,
            "{}: overlap {overlap:e}, mg/k = {expected:e}",
            kind.name()
        );
        assert!(
            s.velocities[0].y.abs() < 1e-3,
            "{}: still moving",
            kind.name()
        );
    }
}

#[test]
fn gpu_brute_agrees_with_cpu_seq_under_dem() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("dem agreement"));
    let mut start = common::random_state(&mut rng, 800, 0.9, 0.04..0.07);
    let params = dem(SimParams {
        dt: 1e-4,
        workgroup_size: 64,
        wall_half_extent: 0.5,
        ..Default::default()
    });
    for (p, v) in start.positions.iter().zip(&mut start.velocities) {
        v.w = params.mass_of(p.w);
    }
    let steps = 100;
    let mut cpu = EngineKind::CpuSeq.build(None, params, &start).unwrap();
    let mut gpu = EngineKind::GpuBrute
        .build(Some(&ctx), params, &start)
        .unwrap();
    cpu.run(steps).unwrap();
    gpu.run(steps).unwrap();
    let (a, b) = (cpu.read_state().unwrap(), gpu.read_state().unwrap());
    let c = compare_states(
        &a,
        &b,
        Tolerance::for_response(steps, jostle::sim::Response::Dem),
    );
    assert!(c.agrees(), "{c:?}");
    assert!(c.colliding.0 > 100, "the state should be in contact: {c:?}");
    // The forces did something: the states moved apart from a free fall.
    let moved = a
        .velocities
        .iter()
        .zip(&start.velocities)
        .filter(|(x, y)| (x.x - y.x).abs() > 1e-3)
        .count();
    assert!(moved > 50, "only {moved} spheres were pushed sideways");
}
