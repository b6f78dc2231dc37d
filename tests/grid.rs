//! `cpu-grid` against the brute-force references: the same colliding
//! spheres on fresh random states — dense clusters, mixed radii, spheres
//! exactly on cell boundaries, spheres far outside the rest — and the same
//! trajectories within tolerance under both responses.

mod common;

use glam::{Vec3, Vec4};
use jostle::cpu::{CpuGridEngine, CpuSeqEngine};
use jostle::sim::{Engine, ParticleState, Response, SimParams, Tolerance, compare_states};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Lockstep: each step both engines start from the grid engine's state, so
/// every step's flags are checked on their own.
fn lockstep(params: SimParams, start: &ParticleState, steps: u32) -> usize {
    let mut grid = CpuGridEngine::new(params, start.clone()).unwrap();
    let mut state = start.clone();
    let mut checked = 0;
    for step in 0..steps {
        let mut seq = CpuSeqEngine::new(params, state).unwrap();
        let s = seq.run(1).unwrap()[0];
        let g = grid.run(1).unwrap()[0];
        state = grid.read_state().unwrap();
        let c = compare_states(
            seq.state(),
            &state,
            Tolerance::for_response(1, params.response()),
        );
        assert!(c.agrees(), "N = {}, step {step}: {c:?}", start.len());
        assert_eq!(s.colliding, g.colliding, "step {step}");
        checked += c.len - c.ambiguous;
    }
    checked
}

fn with_masses(mut s: ParticleState, params: &SimParams) -> ParticleState {
    for (p, v) in s.positions.iter().zip(&mut s.velocities) {
        v.w = params.mass_of(p.w);
    }
    s
}

#[test]
fn grid_finds_the_same_contacts_as_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("grid contacts"));
    let params = SimParams::default();
    let mut checked = 0;
    for n in [1, 2, 50, 999, 3000] {
        let side = (n as f32).cbrt() * 0.15;
        let s = common::random_state(&mut rng, n, side, 0.02..0.09);
        checked += lockstep(params, &s, 3);
    }
    // A dense cluster: most spheres touch several others.
    let dense = common::random_state(&mut rng, 1500, 0.6, 0.03..0.06);
    checked += lockstep(params, &dense, 2);
    assert!(checked > 15_000);
}

#[test]
fn spheres_on_cell_boundaries_and_far_outside_are_found() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("grid boundaries"));
    let r = 0.05;
    let mut s = ParticleState::default();
    // Pairs straddling the planes x, y, z = k·(2r), touching or just apart.
    for k in 0..300 {
        let plane = (rng.random_range(1..20) as f32) * 2.0 * r;
        let axis = [Vec3::X, Vec3::Y, Vec3::Z][k % 3];
        let base = Vec3::new(
            rng.random_range(0.0..2.0),
            1.0 + rng.random_range(0.0..2.0),
            rng.random_range(0.0..2.0),
        );
        let on_plane = base - axis * base.dot(axis) + axis * plane;
        let gap = if k % 2 == 0 { 1.999 * r } else { 2.001 * r };
        for c in [on_plane - axis * gap / 2.0, on_plane + axis * gap / 2.0] {
            s.positions.push(c.extend(r));
            s.velocities.push(Vec4::ZERO);
            s.colours.push(Vec4::ONE);
            s.omegas.push(Vec4::ZERO);
        }
    }
    // And a few clusters far from everything else (the grid's box grows to
    // 1e5 m; its cells grow with it rather than dropping anyone).
    for far in [Vec3::new(1e5, 5.0, 0.0), Vec3::new(-3e4, 1e4, 7e4)] {
        for k in 0..5 {
            s.positions
                .push((far + Vec3::X * (k as f32 * 1.5 * r)).extend(r));
            s.velocities.push(Vec4::ZERO);
            s.colours.push(Vec4::ONE);
            s.omegas.push(Vec4::ZERO);
        }
    }
    let params = SimParams {
        gravity: [0.0; 3],
        ..Default::default()
    };
    let mut seq = CpuSeqEngine::new(params, s.clone()).unwrap();
    let mut grid = CpuGridEngine::new(params, s).unwrap();
    let (a, b) = (seq.run(1).unwrap()[0], grid.run(1).unwrap()[0]);
    assert_eq!(a.colliding, b.colliding);
    let c = compare_states(
        seq.state(),
        &grid.read_state().unwrap(),
        Tolerance::after_steps(1),
    );
    assert!(c.agrees(), "{c:?}");
    assert!(
        a.colliding >= 300 + 10,
        "every touching pair and far cluster counted: {}",
        a.colliding
    );
}

#[test]
fn grid_trajectories_match_the_reference_under_both_responses() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("grid trajectories"));
    for response in [Response::None, Response::Dem] {
        // Heavy spheres (1000 kg/m³) packed a little tighter than touching:
        // contacts everywhere, mild forces, so 150 steps stay far from the
        // chaos in which summation order alone would part the runs.
        let params = SimParams {
            response: response.code(),
            dt: 1e-4,
            wall_half_extent: 0.6,
            density: 1000.0,
            seed: rng.random(),
            ..Default::default()
        };
        let mut start = jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Lattice, 1200)
            .build(&params)
            .unwrap();
        for p in &mut start.positions {
            let c = p.truncate() * Vec3::new(1.0 / 1.1, 1.0, 1.0 / 1.1);
            *p = Vec3::new(c.x, (c.y - 2.0 * p.w) / 1.1 + 1.0 * p.w, c.z).extend(p.w);
        }
        let start = with_masses(start, &params);
        let steps = 150;
        let mut seq = CpuSeqEngine::new(params, start.clone()).unwrap();
        let mut grid = CpuGridEngine::new(params, start).unwrap();
        seq.run(steps).unwrap();
        grid.run(steps).unwrap();
        let c = compare_states(
            seq.state(),
            &grid.read_state().unwrap(),
            Tolerance::for_response(steps, response),
        );
        assert!(c.agrees(), "{}: {c:?}", response.name());
        assert!(c.colliding.0 > 200, "{c:?}");
        // The Verlet lists were reused between rebuilds, and rebuilt too.
        assert!(
            grid.rebuilds() > 1 && grid.rebuilds() < u64::from(steps) / 2,
            "{} rebuilds",
            grid.rebuilds()
        );
    }
}

#[test]
fn a_pile_of_two_thousand_spheres_comes_to_rest() {
    // Soft, damped spheres (r = 0.1 m, 1/64 kg) dropped between walls:
    // contact time π·√(m/2k) = 17.6 ms; dt = 2.5e-4 s is under the dashpot
    // bound m_eff/(12·γ) = 3.3e-4 s.
    let params = SimParams {
        response: 1,
        radius: 0.1,
        stiffness: 250.0,
        damping: 2.0,
        dt: 2.5e-4,
        wall_half_extent: 1.6,
        ..Default::default()
    };
    assert!(params.dt <= params.dem_dt_bound(1.0 / 64.0, 0.1));
    let start = jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Lattice, 2000)
        .build(&params)
        .unwrap();
    let potential: f64 = start
        .positions
        .iter()
        .zip(&start.velocities)
        .map(|(p, v)| f64::from(v.w) * 9.81 * f64::from(p.y))
        .sum();
    let mut engine = CpuGridEngine::new(params, start).unwrap();
    let ke = |s: &ParticleState| -> f64 {
        s.velocities
            .iter()
            .map(|v| 0.5 * f64::from(v.w) * f64::from(v.truncate().length_squared()))
            .sum()
    };
    engine.run(8000).unwrap(); // 2 s
    let ke_2s = ke(&engine.read_state().unwrap());
    engine.run(8000).unwrap(); // 4 s
    let s = engine.read_state().unwrap();
    assert!(s.first_non_finite().is_none());
    let ke_4s = ke(&s);
    // At rest: the kinetic energy is under 1e-4 of the potential energy the
    // pile started with, and still falling (the tangential force is
    // viscous, so the last spheres creep into place rather than stop dead).
    assert!(
        ke_4s < 1e-4 * potential,
        "kinetic energy {ke_4s:.3e} J, start potential {potential:.3e} J"
    );
    assert!(
        ke_4s < ke_2s / 4.0,
        "kinetic energy {ke_2s:.3e} J at 2 s, {ke_4s:.3e} J at 4 s"
    );
    for p in &s.positions {
        // No sphere below the ground. These soft spheres rest on it with an
        // overlap of (load)/k: a few mm under a column of the pile.
        assert!(p.y > 0.8 * p.w, "a sphere sank into the ground: {p}");
        assert!(
            p.x.abs() < 1.6 && p.z.abs() < 1.6,
            "a sphere left the walls: {p}"
        );
    }
    let top = s.positions.iter().map(|p| p.y).fold(0.0, f32::max);
    assert!(top > 0.5, "a pile, not a carpet: the top is at {top} m");
}

mod gpu_grid {
    use super::*;
    use jostle::gpu::GpuGridEngine;

    /// Lockstep against cpu-seq, as for cpu-grid.
    fn lockstep_gpu(params: SimParams, start: &ParticleState, steps: u32) -> usize {
        let ctx = common::gpu();
        let mut gpu = GpuGridEngine::new(ctx, params, start).unwrap();
        let mut state = start.clone();
        let mut checked = 0;
        for step in 0..steps {
            let mut seq = CpuSeqEngine::new(params, state).unwrap();
            let s = seq.run(1).unwrap()[0];
            let g = gpu.run(1).unwrap()[0];
            state = gpu.read_state().unwrap();
            let c = compare_states(
                seq.state(),
                &state,
                Tolerance::for_response(1, params.response()),
            );
            assert!(
                c.agrees(),
                "N = {}, workgroup {}, step {step}: {c:?}",
                start.len(),
                params.workgroup_size
            );
            if c.ambiguous == 0 {
                assert_eq!(s.colliding, g.colliding, "step {step}");
            }
            checked += c.len - c.ambiguous;
        }
        checked
    }

    #[test]
    fn gpu_grid_finds_the_same_contacts_as_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("gpu grid contacts"));
        let mut checked = 0;
        for (n, wg) in [(1, 64), (2, 8), (300, 32), (1000, 64), (2500, 256)] {
            let params = SimParams {
                workgroup_size: wg,
                ..Default::default()
            };
            let side = (n as f32).cbrt() * 0.15;
            let s = common::random_state(&mut rng, n, side, 0.02..0.09);
            checked += lockstep_gpu(params, &s, 3);
        }
        let dense = common::random_state(&mut rng, 1500, 0.6, 0.03..0.06);
        checked += lockstep_gpu(SimParams::default(), &dense, 2);
        assert!(checked > 10_000);
    }

    #[test]
    fn gpu_grid_handles_spheres_far_outside_any_domain() {
        let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("gpu grid far"));
        let mut s = common::random_state(&mut rng, 800, 1.2, 0.03..0.06);
        // Clusters thousands of km apart and at negative coordinates: the
        // hash maps them somewhere; nothing is dropped.
        for (k, far) in [Vec3::new(3e6, 10.0, -2e6), Vec3::new(-5e5, 4e5, 1e6)]
            .into_iter()
            .enumerate()
        {
            for i in 0..6 {
                s.positions
                    .push((far + Vec3::X * (i as f32 * 0.06)).extend(0.04));
                s.velocities.push(Vec4::ZERO);
                s.colours.push(Vec4::splat(k as f32));
                s.omegas.push(Vec4::ZERO);
            }
        }
        let params = SimParams {
            gravity: [0.0; 3],
            ..Default::default()
        };
        lockstep_gpu(params, &s, 2);
    }

    #[test]
    fn colliding_hash_buckets_are_visited_once() {
        // With 4 buckets the 27 cells around a sphere share them many times
        // over; each must still be walked once, or dem forces would count
        // twice.
        let ctx = common::gpu();
        let params = SimParams {
            response: 1,
            dt: 1e-4,
            density: 1000.0,
            ..Default::default()
        };
        let start = jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Lattice, 300)
            .build(&params)
            .unwrap();
        let mut start = start;
        for p in &mut start.positions {
            *p = (p.truncate() / 1.1).extend(p.w);
        }
        let mut seq = CpuSeqEngine::new(params, start.clone()).unwrap();
        let mut gpu = GpuGridEngine::with_buckets(ctx, params, &start, 4).unwrap();
        seq.run(20).unwrap();
        gpu.run(20).unwrap();
        let c = compare_states(
            seq.state(),
            &gpu.read_state().unwrap(),
            Tolerance::for_response(20, Response::Dem),
        );
        assert!(c.agrees() && c.colliding.0 > 100, "{c:?}");
    }

    #[test]
    fn gpu_grid_trajectories_match_the_reference_under_dem() {
        let ctx = common::gpu();
        let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("gpu grid dem"));
        let params = SimParams {
            response: 1,
            dt: 1e-4,
            density: 1000.0,
            wall_half_extent: 0.6,
            seed: rng.random(),
            workgroup_size: 64,
            ..Default::default()
        };
        let mut start = jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Lattice, 1000)
            .build(&params)
            .unwrap();
        for p in &mut start.positions {
            let c = p.truncate() * Vec3::new(1.0 / 1.1, 1.0, 1.0 / 1.1);
            *p = Vec3::new(c.x, (c.y - 2.0 * p.w) / 1.1 + p.w, c.z).extend(p.w);
        }
        let steps = 120;
        let mut seq = CpuSeqEngine::new(params, start.clone()).unwrap();
        let mut gpu = GpuGridEngine::new(ctx, params, &start).unwrap();
        seq.run(steps).unwrap();
        gpu.run(steps).unwrap();
        let c = compare_states(
            seq.state(),
            &gpu.read_state().unwrap(),
            Tolerance::for_response(steps, Response::Dem),
        );
        assert!(c.agrees(), "{c:?}");
        assert!(c.colliding.0 > 200, "{c:?}");
    }
}

#[test]
fn flags_stay_right_when_spheres_change_cells_between_list_rebuilds() {
    // A falling, spinning-free gas under `none`: the grid's box moves every
    // step and spheres cross cell planes long before they move half the
    // skin, so the slot order changes between list rebuilds.
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("grid cell changes"));
    let params = SimParams {
        dt: 1e-3,
        ..Default::default()
    };
    let mut start = common::random_state(&mut rng, 2000, 1.2, 0.02..0.05);
    for v in &mut start.velocities {
        *v = Vec4::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            v.w,
        );
    }
    let start = with_masses(start, &params);
    let mut seq = CpuSeqEngine::new(params, start.clone()).unwrap();
    let mut grid = CpuGridEngine::new(params, start).unwrap();
    for step in 0..200 {
        let (s, g) = (seq.run(1).unwrap()[0], grid.run(1).unwrap()[0]);
        assert_eq!(s.colliding, g.colliding, "step {step}");
    }
    assert!(grid.rebuilds() < 200, "{} rebuilds", grid.rebuilds());
}
