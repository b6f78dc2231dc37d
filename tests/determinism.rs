//! The CPU reference is deterministic: the state after a fixed number of
//! steps of a fixed scene hashes, bit for bit, to a committed digest. A
//! change to the scene generator, the integrator or the detection that
//! alters any bit shows up here; update the digest only for a change that
//! means to alter the physics, and say so in the commit.

use jostle::cpu::CpuSeqEngine;
use jostle::sim::{Engine, ParticleState, SceneKind, SceneSpec, SimParams};
use sha2::{Digest, Sha256};

fn digest(state: &ParticleState) -> String {
    let mut h = Sha256::new();
    for v in state
        .positions
        .iter()
        .chain(&state.velocities)
        .chain(&state.colours)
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
            "a8f7aa070c874f3295dabd21d654e7eba201e58051d37a12271df377c2e647fe",
        ),
        (
            SceneKind::Aligned,
            "b8ccb8b285dcfd48f180e6eb80f3617146214bb141e0305f4e11e5c067787d11",
        ),
        (
            SceneKind::Lattice,
            "276c5073ebc755c1a105e22a1218092d6e87dd3e076347532559876df159e37f",
        ),
    ];
    for (kind, want) in expected {
        let (state, colliding) = run(kind, 200);
        assert!(
            colliding > 0,
            "{kind:?}: no collisions, a poor digest scene"
        );
        assert_eq!(digest(&state), want, "{kind:?}: the CPU state drifted");
    }
}

#[test]
fn two_runs_are_bit_identical() {
    assert_eq!(run(SceneKind::Random, 50), run(SceneKind::Random, 50));
}
