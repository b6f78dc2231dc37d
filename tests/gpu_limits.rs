//! The GPU engines under a browser's limits: WebGPU in Chrome gives a
//! shader stage 10 storage buffers (8 on some devices), where native
//! drivers give far more. On a device opened with the adapter's limits but
//! 10 storage buffers per stage, both engines build (wgpu validates every
//! pipeline layout against the device's limits) and run the same steps as
//! on the full device, under `none` and under the full DEM model with
//! contact history; at 8 they are refused with the figures, before
//! anything is allocated.

mod common;

use std::sync::Arc;

use jostle::engines::EngineKind;
use jostle::gpu::GpuContext;
use jostle::sim::{Response, SimParams, Tolerance, compare_states};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn capped(storage_buffers: u32) -> Arc<GpuContext> {
    let _shared = common::gpu(); // fails with the usual message if there is no adapter
    Arc::new(
        GpuContext::with_limits(true, |l| {
            l.max_storage_buffers_per_shader_stage = storage_buffers;
        })
        .unwrap(),
    )
}

#[test]
fn both_gpu_engines_run_within_ten_storage_buffers_per_stage() {
    let full_device = common::gpu();
    let ctx = capped(10);
    assert_eq!(ctx.limits().max_storage_buffers_per_shader_stage, 10);
    let seed = common::fresh_seed("ten storage buffers");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gas = common::random_state(&mut rng, 900, 1.2, 0.02..0.06);
    let full = common::full_model(seed as u32);
    let pressed = common::dense_heap(&mut rng, 512, &full, 1.98);
    let steps = 40;
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        for (response, params, start) in [
            (Response::None, SimParams::default(), &gas),
            (Response::Dem, full, &pressed),
        ] {
            let label = format!("{} {response:?}", kind.name());
            kind.check(Some(&ctx), &params, start.len() as u32)
                .unwrap_or_else(|e| panic!("{label}: refused at 10: {e}"));
            let mut capped = kind.build(Some(&ctx), params, start).unwrap();
            let mut reference = kind.build(Some(&full_device), params, start).unwrap();
            let got = capped.run(steps).unwrap();
            let want = reference.run(steps).unwrap();
            let state = capped.read_state().unwrap();
            let want_state = reference.read_state().unwrap();
            assert!(
                got.iter().all(|s| s.colliding > 0),
                "{label}: a step with no contacts proves little: {got:?}"
            );
            // The last step's counter and the flags the state carries back
            // (under `dem` through the forces' w and the integration).
            assert_eq!(
                got.last().unwrap().colliding,
                state.colliding_count(),
                "{label}: counter vs flags"
            );
            let counts =
                |s: &[jostle::sim::StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
            if kind == EngineKind::GpuGrid && response == Response::Dem {
                // Atomics place spheres within a bucket in any order, so the
                // force sums' order and last bits may differ between runs.
                let cmp = compare_states(
                    &want_state,
                    &state,
                    Tolerance::for_response(steps, response),
                );
                assert!(cmp.agrees(), "{label}: {cmp:?}");
                for (k, (a, b)) in counts(&got).iter().zip(counts(&want)).enumerate() {
                    assert!(a.abs_diff(b) <= 2, "{label}: step {k}: {a} vs {b}");
                }
            } else {
                assert_eq!(counts(&got), counts(&want), "{label}: colliding per step");
                assert_eq!(state.positions, want_state.positions, "{label}");
                assert_eq!(state.velocities, want_state.velocities, "{label}");
                assert_eq!(state.omegas, want_state.omegas, "{label}");
                assert_eq!(state.colours, want_state.colours, "{label}: flags");
            }
        }
    }
}

#[test]
fn below_what_an_engine_binds_it_is_refused_with_the_figures() {
    let ctx = capped(8);
    let start = common::random_state(&mut ChaCha8Rng::seed_from_u64(1), 100, 1.0, 0.02..0.05);
    for (kind, need) in [(EngineKind::GpuBrute, 9), (EngineKind::GpuGrid, 10)] {
        let params = SimParams::default();
        let checked = kind
            .check(Some(&ctx), &params, 100)
            .expect_err("refused")
            .to_string();
        let built = kind
            .build(Some(&ctx), params, &start)
            .err()
            .expect("refused")
            .to_string();
        for msg in [&checked, &built] {
            assert!(
                msg.contains(&format!("binds {need} storage buffers"))
                    && msg.contains("allows 8")
                    && msg.contains("cpu-grid"),
                "{}: {msg}",
                kind.name()
            );
        }
    }
}

/// The state arrays past one storage binding (`gpu::Split`): on a device
/// whose bindings are capped at 16 KiB (1024 spheres of 16 bytes), 2100
/// spheres are bound in three parts an array — what 8,388,608 spheres and
/// more are on lavapipe's real 128 MiB — and both engines step as on the
/// full device, where one binding holds them all: gpu-brute bit for bit,
/// gpu-grid within tolerance (atomics order its buckets), under the full
/// DEM model with contact history (its tables in windows too) and under
/// `none`. wgpu validates every binding against the cap, so an array bound
/// whole would be refused.
#[test]
fn state_arrays_past_one_storage_binding_are_bound_in_parts() {
    let full_device = common::gpu();
    let ctx = Arc::new(
        GpuContext::with_limits(true, |l| {
            l.max_storage_buffer_binding_size = 16 << 10;
        })
        .unwrap(),
    );
    let seed = common::fresh_seed("split state arrays");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = 2100;
    let split = jostle::gpu::Split::for_spheres(&ctx.limits(), n as u32);
    assert_eq!((split.parts, split.per_part()), (3, 1024));
    let full = common::full_model(seed as u32);
    let pressed = common::dense_heap(&mut rng, n, &full, 1.98);
    let gas = common::random_state(&mut rng, n, 2.0, 0.02..0.05);
    let steps = 10;
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        for (response, params, start) in [
            (Response::Dem, full, &pressed),
            (Response::None, SimParams::default(), &gas),
        ] {
            let label = format!("{} {response:?}", kind.name());
            kind.check(Some(&ctx), &params, n as u32)
                .unwrap_or_else(|e| panic!("{label}: refused: {e}"));
            let mut split = kind.build(Some(&ctx), params, start).unwrap();
            let mut whole = kind.build(Some(&full_device), params, start).unwrap();
            let got = split.run(steps).unwrap();
            let want = whole.run(steps).unwrap();
            let (a, b) = (split.read_state().unwrap(), whole.read_state().unwrap());
            assert!(
                got.iter().all(|s| s.colliding > 100),
                "{label}: too few contacts to prove much: {got:?}"
            );
            // Spheres of every part moved.
            for part in 0..3 {
                let i = part * 1024 + 7;
                assert_ne!(a.positions[i], start.positions[i], "{label}: sphere {i}");
            }
            let counts =
                |s: &[jostle::sim::StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
            if kind == EngineKind::GpuBrute {
                assert_eq!(counts(&got), counts(&want), "{label}: colliding per step");
                assert_eq!(a, b, "{label}: state");
                if response == Response::Dem {
                    // Bit for bit (empty slots hold NaN, which == refuses).
                    let (x, y) = (split.read_history().unwrap(), whole.read_history().unwrap());
                    assert_eq!(x.ids, y.ids, "{label}: contact partners");
                    let bits = |h: &jostle::sim::history::ContactHistory| -> Vec<u32> {
                        bytemuck::cast_slice(&h.hist).to_vec()
                    };
                    assert_eq!(bits(&x), bits(&y), "{label}: contact history");
                    assert!(x.ids.iter().filter(|&&i| i != u32::MAX).count() > 2500);
                }
            } else {
                let cmp = compare_states(&b, &a, Tolerance::for_response(steps, response));
                assert!(cmp.agrees(), "{label}: {cmp:?}");
                for (k, (x, y)) in counts(&got).iter().zip(counts(&want)).enumerate() {
                    assert!(x.abs_diff(y) <= 2, "{label}: step {k}: {x} vs {y}");
                }
            }
        }
    }
}

/// Contact tables past the device's largest buffer: on a device whose
/// buffers are capped at 64 KiB, 1000 spheres' tables of 16 slots (512 KiB
/// a copy) are spread over 8 buffers a copy, a window each, and both
/// engines step as on the full device, where one buffer holds them:
/// gpu-brute bit for bit (state and history, and from its history uploaded
/// over the buffers again), gpu-grid within tolerance.
#[test]
fn contact_tables_past_the_largest_buffer_are_spread_over_buffers() {
    use jostle::gpu::{GpuBruteEngine, GpuGridEngine};
    use jostle::sim::Engine;
    let full_device = common::gpu();
    let ctx = Arc::new(
        GpuContext::with_limits(true, |l| {
            l.max_buffer_size = 64 << 10;
            l.max_storage_buffer_binding_size = 64 << 10;
        })
        .unwrap(),
    );
    let seed = common::fresh_seed("tables over buffers");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let params = common::full_model(seed as u32);
    assert_eq!(params.contact_slots, 16);
    let start = common::dense_heap(&mut rng, 1000, &params, 1.98);
    let steps = 10;
    let bits = common::history_bits;
    let mut spread = GpuBruteEngine::new(Arc::clone(&ctx), params, &start).unwrap();
    assert_eq!(spread.table_windows(), 8);
    let mut whole = GpuBruteEngine::new(Arc::clone(&full_device), params, &start).unwrap();
    let (a, b) = (spread.run(steps).unwrap(), whole.run(steps).unwrap());
    let counts = |s: &[jostle::sim::StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
    assert_eq!(counts(&a), counts(&b), "gpu-brute: colliding per step");
    assert!(a.iter().all(|s| s.colliding > 500), "{a:?}");
    assert_eq!(spread.read_state().unwrap(), whole.read_state().unwrap());
    let (x, y) = (
        spread.read_history().unwrap(),
        whole.read_history().unwrap(),
    );
    assert_eq!(x.ids, y.ids, "gpu-brute: contact partners");
    assert_eq!(bits(&x), bits(&y), "gpu-brute: contact history");
    assert!(x.ids.iter().filter(|&&i| i != u32::MAX).count() > 3000);
    // Uploaded over the 8 buffers, the history goes on as the engine's own.
    let state = spread.read_state().unwrap();
    let mut again =
        GpuBruteEngine::with_history(Arc::clone(&ctx), params, &state, Some(&x)).unwrap();
    let (a, b) = (again.run(5).unwrap(), whole.run(5).unwrap());
    assert_eq!(counts(&a), counts(&b), "gpu-brute from its history");
    assert_eq!(again.read_state().unwrap(), whole.read_state().unwrap());
    let mut spread = GpuGridEngine::new(Arc::clone(&ctx), params, &start).unwrap();
    assert_eq!(spread.table_windows(), 8);
    let mut whole = GpuGridEngine::new(full_device, params, &start).unwrap();
    let (a, b) = (spread.run(steps).unwrap(), whole.run(steps).unwrap());
    for (k, (x, y)) in counts(&a).iter().zip(counts(&b)).enumerate() {
        assert!(x.abs_diff(y) <= 2, "gpu-grid: step {k}: {x} vs {y}");
    }
    let cmp = compare_states(
        &whole.read_state().unwrap(),
        &spread.read_state().unwrap(),
        Tolerance::for_response(steps, Response::Dem),
    );
    assert!(cmp.agrees(), "gpu-grid: {cmp:?}");
    // The history read back whole from its buffers: every sphere's table.
    assert_eq!(spread.read_history().unwrap().spheres(), 1000);
}
