//! The CPU reference is deterministic: the state after a fixed number of
//! steps of a fixed scene hashes, bit for bit, to a committed digest. A
//! change to the scene generator, the integrator or the detection that
//! alters any bit shows up here; update the digest only for a change that
//! means to alter the physics, and say so in the commit.

use jostle::cpu::CpuSeqEngine;
use jostle::sim::{Engine, ParticleState, SceneKind, SceneSpec, SimParams};
use sha2::{Digest, Sha256};

/// SHA-256 of positions, velocities and colours (and, for `dem`, which
/// turns the spheres, the angular velocities).
fn digest(state: &ParticleState, with_spin: bool) -> String {
    let mut h = Sha256::new();
    let spin: &[glam::Vec4] = if with_spin { &state.omegas } else { &[] };
    for v in state
        .positions
        .iter()
        .chain(&state.velocities)
        .chain(&state.colours)
        .chain(spin)
    {
        for x in v.to_array() {
            h.update(x.to_bits().to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn run(kind: SceneKind, steps: u32) -> (ParticleState, u32) {
    let params = SimParams {
        seed: 7,
        workgroup_size: 32,
        ..Default::default()
    };
    run_with(kind, steps, params)
}

fn run_with(kind: SceneKind, steps: u32, params: SimParams) -> (ParticleState, u32) {
    let start = SceneSpec::new(kind, 600).build(&params).unwrap();
    let mut engine = CpuSeqEngine::new(params, start).unwrap();
    let colliding: u32 = engine.run(steps).unwrap().iter().map(|s| s.colliding).sum();
    (engine.state().clone(), colliding)
}

#[test]
fn cpu_state_after_200_steps_matches_the_committed_digest() {
    let expected = [
        (
            SceneKind::Random,
            "a775488b541db9a3dcd553904c5e262fefd2e6341cbc160e8631b3973ded0c97",
        ),
        (
            SceneKind::Aligned,
            "08c2d73b32a231cf55100864c68ead12f11dc1bb50f41992a2c0a7b96ea48796",
        ),
        (
            SceneKind::Lattice,
            "b1b42da2028643623983bc500f09272fbf22d98ad0066df08bf8708d893adc25",
        ),
    ];
    for (kind, want) in expected {
        let (state, colliding) = run(kind, 200);
        assert!(
            colliding > 0,
            "{kind:?}: no collisions, a poor digest scene"
        );
        assert_eq!(
            digest(&state, false),
            want,
            "{kind:?}: the CPU state drifted"
        );
    }
}

/// The `dem` response on a lattice that falls into contact with the ground.
/// (Digest changed when spheres began to turn: rotation and the spin in the
/// slip velocity.)
#[test]
fn dem_state_after_300_steps_matches_the_committed_digest() {
    let params = SimParams {
        seed: 7,
        response: 1,
        dt: 1e-4,
        radius: 0.1,
        ..Default::default()
    };
    let (state, colliding) = run_with(SceneKind::Lattice, 300, params);
    assert!(colliding > 0, "no contacts, a poor digest scene");
    assert_eq!(
        digest(&state, true),
        "48be0c0851a3d966c253916008e1e3b46811ee68afd8f539e86e4eea17d0c425",
        "the dem CPU state drifted"
    );
}

/// The full model (Hertz, Mindlin history, rolling resistance) on the same
/// lattice: the contact tables' path.
#[test]
fn full_dem_model_state_matches_the_committed_digest() {
    let params = SimParams {
        seed: 7,
        response: 1,
        dt: 1e-4,
        radius: 0.1,
        normal_model: 1,
        youngs: 1e5,
        tangential_model: 1,
        rolling_friction: 0.1,
        ..Default::default()
    };
    let (state, colliding) = run_with(SceneKind::Lattice, 300, params);
    assert!(colliding > 0, "no contacts, a poor digest scene");
    assert!(
        state.omegas.iter().any(|w| w.length() > 0.0),
        "nothing turned"
    );
    assert_eq!(
        digest(&state, true),
        "1b7c5514f4cc0e38fd948cd0971fb5137646138014212aeab059d9cbe4556538",
        "the full-model dem CPU state drifted"
    );
}

#[test]
fn two_runs_are_bit_identical() {
    assert_eq!(run(SceneKind::Random, 50), run(SceneKind::Random, 50));
}
