//! The distributed engine (`jostle::dist`) in one process, without MPI
//! (`Solo`): the same steps as `cpu-grid` — colliding counts every step,
//! positions and spins within the cross-engine tolerance — under both
//! responses, with history and periodic boundaries. The runs over several
//! processes are in `tests/mpi.rs` (the `mpi` feature).

mod common;

use glam::Vec4;
use jostle::cpu::CpuGridEngine;
use jostle::dist::{Cuts, Distributed, Part, Solo};
use jostle::sim::contact::ContactHistory;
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
