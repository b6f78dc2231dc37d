//! The distributed engine (`jostle::dist`) in one process, without MPI
//! (`Solo`): the same steps as `cpu-grid` — colliding counts every step,
//! positions and spins within the cross-engine tolerance — under both
//! responses, with history and periodic boundaries. The runs over several
//! processes are in `tests/mpi.rs` (the `mpi` feature).

mod common;

use glam::Vec4;
use jostle::cpu::CpuGridEngine;
use jostle::distributed::{Cuts, Distributed, Part, Solo};
use jostle::sim::history::ContactHistory;
use jostle::sim::{Engine, Response, SimParams, Tolerance, compare_states};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn one_process_steps_as_cpu_grid() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("dist solo"));
    for response in [Response::None, Response::Dem] {
        let params = SimParams {
            response: response.code(),
            dt: 2e-5,
            tangential_model: jostle::sim::TangentialModel::History.code(),
            rolling_friction: 0.1,
            periodic: jostle::sim::PERIODIC_X | jostle::sim::PERIODIC_Z,
            period: [1.0, 1.0],
            density: 1000.0,
            seed: rng.random(),
            ..SimParams::default()
        };
        let params = if response == Response::None {
            SimParams {
                periodic: 0,
                dt: 1e-3,
                ..params
            }
        } else {
            params
        };
        let mut start = common::random_state(&mut rng, 1500, 0.9, 0.02..0.04);
        for (p, v) in start.positions.iter().zip(&mut start.velocities) {
            v.w = params.mass_of(p.w);
            if response == Response::Dem {
                // Slow, so 200 steps stay clear of chaos.
                *v = Vec4::new(0.1 * v.x, 0.1 * v.y, 0.1 * v.z, v.w);
            }
        }
        let mut grid = CpuGridEngine::new(params, start.clone()).unwrap();
        let part = Part::strided(&start, &ContactHistory::default(), 0, 1);
        let mut dist = Distributed::new(Solo, params, part, 50, Cuts::Count).unwrap();
        for step in 0..200 {
            let (a, b) = (grid.run(1).unwrap()[0], dist.run(1).unwrap()[0]);
            assert_eq!(a.colliding, b.colliding, "{}: step {step}", response.name());
        }
        let tol = Tolerance::for_response(200, response).with_period(&params);
        let c = compare_states(
            &grid.read_state().unwrap(),
            &dist.gather().unwrap().unwrap(),
            tol,
        );
        assert!(c.agrees(), "{}: {c:?}", response.name());
        assert!(c.colliding.0 > 50, "{c:?}");
    }
}

/// A pour through `distributed::Pour` on one process inserts what the pouring
/// engine does: the same spheres after every batch, and (the full model:
/// Hertz, history, rolling resistance) the same steps as `cpu-grid` within
/// the cross-engine tolerance over the first four intervals (2556
/// steps). Past them the heap's contacts are chaotic (`cpu-grid` and the
/// distributed engine sum in different orders; a contact at the threshold
/// went either way near step 3600 and the difference grew), so later
/// batches are checked by count alone: the pour inserts what is due, wherever the heap lies.
#[test]
fn a_pour_on_one_process_inserts_as_the_pouring_engine() {
    use jostle::distributed::Pour;
    use jostle::engines::EngineKind;
    use jostle::sim::PourResume;
    let (params, scene) = common::small_pour();
    // 800 spheres at 150/s: a batch of 48 every 639 steps.
    let scene = jostle::sim::SceneSpec {
        count: 800,
        pour_rate: Some(150.0),
        ..scene
    };
    let spec = scene.pour(&params);
    let (mut one, _) = EngineKind::CpuGrid
        .build_scene(None, params, &scene)
        .unwrap();
    let (first, rng) = spec.first_batch(&params).unwrap();
    let mut pour = Pour::new(params, &PourResume::new(spec, 0, &rng));
    let part = Part::strided(&first, &ContactHistory::default(), 0, 1);
    let mut many = Distributed::new(Solo, params, part, 100, Cuts::Count).unwrap();
    let every = spec.every(&params);
    let mut steps = 0;
    let mut counts = vec![many.total()];
    for batch in 0..6 {
        let (a, b) = (one.run(every).unwrap(), pour.run(&mut many, every).unwrap());
        steps += every;
        assert_eq!(one.len() as u64, many.total(), "after {steps} steps");
        counts.push(many.total());
        if batch >= 4 {
            continue;
        }
        let colliding =
            |s: &[jostle::sim::StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
        assert_eq!(
            colliding(&a),
            colliding(&b),
            "colliding, steps {} to {steps}",
            steps - every
        );
        let tol = Tolerance::for_response(steps, Response::Dem).with_period(&params);
        let c = compare_states(
            &one.read_state().unwrap(),
            &many.gather().unwrap().unwrap(),
            tol,
        );
        assert!(c.agrees(), "after {steps} steps: {c:?}");
        // The spheres are in contact by the last compared batch.
        assert!(
            batch < 3 || c.colliding.0 > 10,
            "after {steps} steps: {c:?}"
        );
    }
    // Every interval brought its batch.
    assert!(counts.windows(2).all(|w| w[1] > w[0]), "{counts:?}");
}

/// The distributed checkpoint (streamed to rank 0 a range of ids at a
/// time) holds exactly the gathered state and the engine's contact
/// history; over several processes `tests/mpi.rs` restarts from one.
#[test]
fn a_streamed_checkpoint_holds_the_whole_state_and_history() {
    use jostle::io::{Checkpoint, CheckpointHead};
    use jostle::sim::Resume;
    let (params, _) = common::small_pour();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("dist checkpoint"));
    let start = common::dense_heap(&mut rng, 1000, &params, 1.98);
    let part = Part::strided(&start, &ContactHistory::default(), 0, 1);
    let mut dist = Distributed::new(Solo, params, part, 50, Cuts::Count).unwrap();
    dist.run(30).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.ckpt");
    let resume = Resume::default();
    let head = CheckpointHead {
        engine: "cpu-grid",
        device: "test",
        steps: 30,
        time: 30.0 * f64::from(params.dt),
        origin: "a dense heap",
        params: &params.into(),
        spheres: 0,
        history_slots: 0,
        history_entries: 0,
        resume: &resume,
        case: None,
    };
    let bytes = dist.write_checkpoint(&path, head).unwrap();
    assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
    let c = Checkpoint::read(&path).unwrap();
    assert_eq!(c.steps, 30);
    let (state, history) = dist.gather_with_history().unwrap().unwrap();
    assert_eq!(c.state, state);
    // The history as the engine holds it: the same partners, the same
    // bits in each slot (empty slots hold NaN, so bits, not ==).
    assert_eq!(c.history.slots, params.contact_slots as usize);
    assert_eq!(c.history.ids, history.ids);
    let bits = common::history_bits;
    assert_eq!(bits(&c.history), bits(&history));
    let contacts = history.ids.iter().filter(|&&i| i != u32::MAX).count();
    assert!(contacts > 2000, "{contacts} contacts");
}
