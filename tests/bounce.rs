//! A sphere dropped on the ground never ends a step below y = h + r and
//! rebounds with the stated restitution, on every engine.

mod common;

use glam::Vec4;
use jostle::engines::EngineKind;
use jostle::sim::{ParticleState, SimParams};

fn one_sphere(y: f32, r: f32) -> ParticleState {
    ParticleState {
        positions: vec![Vec4::new(0.3, y, -0.2, r)],
        velocities: vec![Vec4::new(0.5, 0.0, 0.0, 0.0)],
        colours: vec![Vec4::new(1.0, 1.0, 1.0, 0.0)],
        omegas: vec![Vec4::ZERO],
    }
}

#[test]
fn dropped_sphere_stays_above_ground_and_rebounds_with_restitution() {
    let ctx = common::gpu();
    for (restitution, ground) in [(0.8, 0.0), (0.5, -1.25), (1.0, 2.0)] {
        let r = 0.05;
        let params = SimParams {
            restitution,
            ground_height: ground,
            ..Default::default()
        };
        for kind in EngineKind::ALL {
            let mut engine = kind
                .build(Some(&ctx), params, &one_sphere(ground + 1.0, r))
                .unwrap();
            let mut prev = engine.read_state().unwrap();
            let mut bounces = 0;
            for step in 0..400 {
                engine.run(1).unwrap();
                let now = engine.read_state().unwrap();
                let (p, v) = (now.positions[0], now.velocities[0]);
                assert!(
                    p.y >= ground + r,
                    "{}: step {step} ends at y = {} < h + r",
                    kind.name(),
                    p.y
                );
                assert_eq!(p.w, r, "radius changed");
                assert_eq!(v.x, 0.5, "the bounce must not touch tangential velocity");
                let v_in = prev.velocities[0].y + params.gravity[1] * params.dt;
                if prev.velocities[0].y <= 0.0 && v.y > 0.0 {
                    // This step hit the ground: the normal velocity the
                    // sphere arrived with, reversed and scaled.
                    bounces += 1;
                    assert_eq!(p.y, ground + r, "{}: put back on the plane", kind.name());
                    let expected = -v_in * restitution;
                    assert!(
                        (v.y - expected).abs() <= 1e-6 * expected.abs(),
                        "{}: rebound {} ≠ {restitution} × {}",
                        kind.name(),
                        v.y,
                        -v_in
                    );
                }
                prev = now;
            }
            assert!(
                bounces >= 2,
                "{}: only {bounces} bounces in 2 s",
                kind.name()
            );
        }
    }
}

#[test]
fn restitution_one_returns_to_the_drop_height_within_euler_error() {
    let ctx = common::gpu();
    let params = SimParams {
        restitution: 1.0,
        dt: 0.001,
        ..Default::default()
    };
    for kind in EngineKind::ALL {
        let mut engine = kind
            .build(Some(&ctx), params, &one_sphere(1.05, 0.05))
            .unwrap();
        let mut highest_after_bounce = 0.0f32;
        let mut bounced = false;
        for _ in 0..20 {
            engine.run(50).unwrap();
            let s = engine.read_state().unwrap();
            bounced |= s.velocities[0].y > 0.0;
            if bounced {
                highest_after_bounce = highest_after_bounce.max(s.positions[0].y);
            }
        }
        assert!(bounced, "{}", kind.name());
        // Sampled every 50 steps (0.05 s), so the apex may be missed by
        // ≤ ½ g (0.025 s)² ≈ 3 mm; explicit Euler loses a little more.
        assert!(
            (highest_after_bounce - 1.05).abs() < 0.02,
            "{}: apex {highest_after_bounce} after an elastic bounce from 1.05",
            kind.name()
        );
    }
}
