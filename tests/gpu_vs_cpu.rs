//! `gpu-brute` against `cpu-seq` on fresh random states: the same colliding
//! spheres and counts every step, positions within a stated tolerance.
//!
//! Flags are compared where the answer is clear. A pair whose squared
//! distance lies within a relative epsilon of (rᵢ + rⱼ)² may be decided
//! either way by engines that round differently — the GPU may fuse a
//! multiply-add or sum `dot` in another order, which moves d² by an ulp or
//! two — so spheres whose only contacts are that close are left out of the
//! flag check (`Tolerance::contact_epsilon`, 1e-5 for states that start
//! equal). Every such exclusion is counted and bounded below, so the check
//! cannot quietly turn into no check.

mod common;

use std::sync::Arc;

use jostle::cpu::CpuSeqEngine;
use jostle::gpu::{GpuBruteEngine, GpuContext};
use jostle::sim::{
    Engine, ParticleState, SceneKind, SceneSpec, SimParams, Tolerance, compare_states,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Workgroup sizes to test: every power of two from 8 to 256 (the range
/// the issue names) and beyond, as far as the adapter's limits allow.
fn workgroup_sizes(ctx: &GpuContext) -> Vec<u32> {
    let sizes: Vec<u32> = (3..=10)
        .map(|k| 1u32 << k)
        .filter(|&w| jostle::gpu::check_limits(ctx, 1, w).is_ok())
        .collect();
    assert!(
        sizes.contains(&256),
        "the adapter takes no workgroup of 256: {sizes:?}"
    );
    sizes
}

/// Steps both engines from the same state in lockstep: before each step
/// the CPU takes the GPU's state, so every step is checked on its own, with
/// no drift. Returns (sphere-steps checked, left out as ambiguous, found
/// colliding).
fn lockstep(
    ctx: &Arc<GpuContext>,
    params: SimParams,
    start: &ParticleState,
    steps: u32,
) -> (usize, usize, usize) {
    let mut gpu = GpuBruteEngine::new(ctx.clone(), params, start).unwrap();
    let mut state = start.clone();
    let (mut checked, mut ambiguous, mut colliding) = (0, 0, 0);
    for step in 0..steps {
        let mut cpu = CpuSeqEngine::new(params, state).unwrap();
        let cpu_stats = cpu.run(1).unwrap();
        let gpu_stats = gpu.run(1).unwrap();
        state = gpu.read_state().unwrap();
        let c = compare_states(cpu.state(), &state, Tolerance::after_steps(1));
        let ctx_msg = format!(
            "N = {}, workgroup {}, step {step}: {c:?}",
            start.len(),
            params.workgroup_size
        );
        assert!(c.agrees(), "{ctx_msg}");
        assert_eq!(
            gpu_stats[0].colliding,
            state.colliding_count(),
            "GPU counter vs its own flags: {ctx_msg}"
        );
        if c.ambiguous == 0 {
            assert_eq!(cpu_stats[0].colliding, gpu_stats[0].colliding, "{ctx_msg}");
        } else {
            assert!(
                cpu_stats[0].colliding.abs_diff(gpu_stats[0].colliding) as usize <= c.ambiguous,
                "{ctx_msg}"
            );
        }
        checked += c.len - c.ambiguous;
        ambiguous += c.ambiguous;
        colliding += c.colliding.0 as usize;
    }
    (checked, ambiguous, colliding)
}

#[test]
fn same_flags_and_counts_every_step_for_every_n_and_workgroup_size() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("lockstep"));
    let (mut checked, mut ambiguous, mut colliding_seen) = (0, 0, 0);
    for wg in workgroup_sizes(&ctx) {
        // N = 1, N below, at and past a multiple of the workgroup size.
        for n in [1, 2, wg as usize - 1, wg as usize, 3 * wg as usize + 5, 777] {
            let n = n.max(1);
            // A cube sized for a few contacts per sphere; radii 0.02–0.08.
            let side = (n as f32).cbrt() * 0.16;
            let start = common::random_state(&mut rng, n, side, 0.02..0.08);
            let params = SimParams {
                workgroup_size: wg,
                ..Default::default()
            };
            let (c, a, hits) = lockstep(&ctx, params, &start, 3);
            checked += c;
            ambiguous += a;
            colliding_seen += hits;
        }
    }
    // Both answers are well represented.
    assert!(
        colliding_seen > checked / 10 && colliding_seen < checked * 9 / 10,
        "{colliding_seen} of {checked}"
    );
    assert!(checked > 10_000, "only {checked} sphere-steps checked");
    assert!(
        ambiguous * 1000 <= checked,
        "{ambiguous} ambiguous of {checked}: epsilon too loose?"
    );
}

#[test]
fn dense_clusters_and_the_paper_scenes_agree() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("clusters"));
    let params = SimParams {
        workgroup_size: 64,
        seed: rand::Rng::random(&mut rng),
        ..Default::default()
    };
    // A tight cluster where nearly every sphere touches several others.
    let dense = common::random_state(&mut rng, 500, 0.5, 0.03..0.06);
    let (checked, _, hits) = lockstep(&ctx, params, &dense, 2);
    assert!(
        checked >= 900 && hits > checked / 2,
        "{checked} checked, {hits} colliding"
    );
    for kind in [SceneKind::Random, SceneKind::Aligned, SceneKind::Lattice] {
        let start = SceneSpec::new(kind, 1000).build(&params).unwrap();
        lockstep(&ctx, params, &start, 2);
    }
}

#[test]
fn positions_agree_after_many_free_running_steps() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("free run"));
    let steps = 60;
    for (n, wg) in [(1, 8), (1000, 32), (2500, 256)] {
        let side = (n as f32).cbrt() * 0.2;
        let start = common::random_state(&mut rng, n, side, 0.03..0.05);
        let params = SimParams {
            workgroup_size: wg,
            ..Default::default()
        };
        let mut cpu = CpuSeqEngine::new(params, start.clone()).unwrap();
        let mut gpu = GpuBruteEngine::new(ctx.clone(), params, &start).unwrap();
        let cpu_stats = cpu.run(steps).unwrap();
        let gpu_stats = gpu.run(steps).unwrap();
        let c = compare_states(
            cpu.state(),
            &gpu.read_state().unwrap(),
            Tolerance::after_steps(steps),
        );
        assert!(c.agrees(), "N = {n}, workgroup {wg}: {c:?}");
        // Many spheres hit the ground in 60 steps: the bounce is exercised.
        let moved_up = cpu.state().velocities.iter().filter(|v| v.y > 0.0).count();
        assert!(
            n == 1 || moved_up > n / 10,
            "only {moved_up} spheres bounced"
        );
        let differing = cpu_stats
            .iter()
            .zip(&gpu_stats)
            .filter(|(a, b)| a.colliding != b.colliding)
            .count();
        assert!(
            differing <= steps as usize / 10,
            "colliding counts differ in {differing} of {steps} steps"
        );
    }
}

#[test]
fn two_dimensional_dispatch_covers_every_sphere() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("2d dispatch"));
    let n = 1000;
    let start = common::random_state(&mut rng, n, 1.6, 0.02..0.08);
    let params = SimParams {
        workgroup_size: 8,
        ..Default::default()
    };
    // 125 workgroups with at most 16 per row: a 16×8 grid, 3 spare groups.
    let mut gpu = GpuBruteEngine::with_max_groups_per_dim(ctx.clone(), params, &start, 16).unwrap();
    assert_eq!(gpu.grid(), (16, 8));
    let mut cpu = CpuSeqEngine::new(params, start).unwrap();
    cpu.run(2).unwrap();
    gpu.run(2).unwrap();
    let c = compare_states(
        cpu.state(),
        &gpu.read_state().unwrap(),
        Tolerance::after_steps(2),
    );
    assert!(c.agrees(), "{c:?}");
    assert!(c.colliding.0 > 50, "the scene should have contacts: {c:?}");
}

#[test]
fn without_timestamp_queries_stages_are_timed_by_wall_clock_and_still_agree() {
    use jostle::sim::TimerKind;
    let _shared = common::gpu(); // fails with the usual message if there is no adapter
    let ctx = Arc::new(GpuContext::with_timestamps(false).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("wall clock"));
    let start = common::random_state(&mut rng, 400, 1.2, 0.03..0.06);
    let params = SimParams {
        workgroup_size: 64,
        ..Default::default()
    };
    let mut gpu = GpuBruteEngine::new(ctx, params, &start).unwrap();
    assert_eq!(gpu.timer(), TimerKind::WallClock);
    let mut cpu = CpuSeqEngine::new(params, start).unwrap();
    let gpu_stats = gpu.run(70).unwrap(); // more than one batch of 64
    let cpu_stats = cpu.run(70).unwrap();
    assert!(
        gpu_stats.iter().all(
            |s| s.integrate > std::time::Duration::ZERO && s.detect > std::time::Duration::ZERO
        )
    );
    let c = compare_states(
        cpu.state(),
        &gpu.read_state().unwrap(),
        Tolerance::after_steps(70),
    );
    assert!(c.agrees(), "{c:?}");
    let same = cpu_stats
        .iter()
        .zip(&gpu_stats)
        .filter(|(a, b)| a.colliding == b.colliding)
        .count();
    assert!(same >= 63, "counts equal in only {same} of 70 steps");
}

#[test]
fn steps_recorded_into_a_callers_encoder_match_run() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("record"));
    let start = common::random_state(&mut rng, 600, 1.0, 0.03..0.06);
    let params = SimParams {
        workgroup_size: 32,
        ..Default::default()
    };
    let mut by_run = GpuBruteEngine::new(ctx.clone(), params, &start).unwrap();
    let mut by_record = GpuBruteEngine::new(ctx.clone(), params, &start).unwrap();
    let ran = by_run.run(5).unwrap();
    let mut recorded = Vec::new();
    for _ in 0..5 {
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        jostle::gpu::GpuResident::record_steps(&mut by_record, &mut encoder, 1);
        ctx.queue.submit([encoder.finish()]);
        recorded.extend(jostle::gpu::GpuResident::recorded_stats(&mut by_record).unwrap());
    }
    let counts = |s: &[jostle::sim::StepStats]| s.iter().map(|s| s.colliding).collect::<Vec<_>>();
    assert_eq!(counts(&ran), counts(&recorded));
    assert_eq!(
        by_run.read_state().unwrap(),
        by_record.read_state().unwrap()
    );
    // A CPU engine has no GPU side to record through; a GPU one has.
    let mut cpu = jostle::engines::EngineKind::CpuSeq
        .build(None, params, &start)
        .unwrap();
    assert!(cpu.gpu_mut().is_none() && cpu.gpu().is_none());
    let mut gpu = jostle::engines::EngineKind::GpuBrute
        .build(Some(&ctx), params, &start)
        .unwrap();
    assert!(gpu.gpu_mut().is_some());
}
