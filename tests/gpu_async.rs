//! The GPU paths that never wait, as the browser page uses them:
//! `GpuResident::record_steps_async` / `request_stats` / `take_stats`
//! give the same per-step statistics and the same state as `Engine::run`,
//! on both GPU engines, under `none` and `dem` (with contact history);
//! and `OffscreenTarget::record_read` gives the image `read_image` does;
//! `request_snapshot` gives what `read_state`/`read_history` give, and a
//! pour driven through it (as the page drives one) is the pour `run` gives.

mod common;

use std::sync::Arc;

use jostle::engines::EngineKind;
use jostle::gpu::GpuContext;
use jostle::sim::{ParticleState, Response, SimParams, StepStats, Tolerance, compare_states};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Lets wgpu run the map callbacks (natively they run inside `poll`).
fn pump(ctx: &GpuContext) {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
}

/// Runs `batches` through the non-blocking path, with as many reads in
/// flight as the ring holds before any is taken; returns every step's
/// statistics and the final state.
fn run_async(
    ctx: &Arc<GpuContext>,
    kind: EngineKind,
    params: SimParams,
    start: &ParticleState,
    batches: &[u32],
) -> (Vec<StepStats>, ParticleState) {
    let mut engine = kind.build(Some(ctx), params, start).unwrap();
    let mut out = Vec::new();
    let mut queued = 0;
    for &steps in batches {
        let g = engine.gpu_mut().expect("a GPU engine");
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        if !g.record_steps_async(&mut encoder, steps) {
            // The ring is full: nothing was recorded; take what is back.
            assert_eq!(
                queued,
                jostle::gpu::ASYNC_READS,
                "refused before the ring was full"
            );
            drop(encoder);
            pump(ctx);
            let back = g.take_stats().unwrap();
            assert!(
                !back.is_empty(),
                "a full ring gave nothing back after a wait"
            );
            out.extend(back);
            queued = 0;
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            assert!(g.record_steps_async(&mut encoder, steps));
            ctx.queue.submit([encoder.finish()]);
        } else {
            ctx.queue.submit([encoder.finish()]);
        }
        g.request_stats();
        queued += 1;
    }
    while out.len() < batches.iter().sum::<u32>() as usize {
        pump(ctx);
        out.extend(engine.gpu_mut().unwrap().take_stats().unwrap());
    }
    (out, engine.read_state().unwrap())
}

#[test]
fn steps_recorded_without_waiting_match_run_on_both_gpu_engines() {
    let ctx = common::gpu();
    let seed = common::fresh_seed("steps_recorded_without_waiting");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gas = common::random_state(&mut rng, 700, 1.2, 0.02..0.06);
    let full = common::full_model(seed as u32);
    // A pressed lattice (spacing under two radii): every sphere in contact.
    let pressed = common::dense_heap(&mut rng, 512, &full, 1.98);
    // 11 batches: more than the ring's 8, of uneven sizes up to a whole one.
    let batches = [3, 1, 64, 7, 2, 5, 9, 1, 4, 6, 2];
    let total: u32 = batches.iter().sum();
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        for (response, params, start) in [
            (Response::None, SimParams::default(), &gas),
            (Response::Dem, full, &pressed),
        ] {
            let label = format!("{} {response:?}", kind.name());
            let mut reference = kind.build(Some(&ctx), params, start).unwrap();
            let want = reference.run(total).unwrap();
            let want_state = reference.read_state().unwrap();
            let (got, state) = run_async(&ctx, kind, params, start, &batches);
            let counts = |s: &[StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
            assert!(
                want.iter().any(|s| s.colliding > 0),
                "{label}: a test with no contacts proves nothing"
            );
            assert_eq!(got.len(), want.len(), "{label}: steps");
            if kind == EngineKind::GpuGrid && response == Response::Dem {
                // gpu-grid places spheres within a cell with atomics, so the
                // order of each force sum, and the last bits, may differ from
                // run to run (as tests/checkpoint.rs says): within the
                // cross-engine tolerance, and the counts within a contact or
                // two that is within rounding of touching.
                let cmp = compare_states(
                    &want_state,
                    &state,
                    Tolerance::for_response(total, response),
                );
                assert!(cmp.agrees(), "{label}: {cmp:?}");
                for (k, (a, b)) in counts(&got).iter().zip(counts(&want)).enumerate() {
                    assert!(
                        a.abs_diff(b) <= 2,
                        "{label}: step {k}: {a} vs {b} colliding"
                    );
                }
            } else {
                // The same kernels on the same device, in a fixed order: the
                // same bits.
                assert_eq!(counts(&got), counts(&want), "{label}: colliding per step");
                assert_eq!(state.positions, want_state.positions, "{label}: positions");
                assert_eq!(
                    state.velocities, want_state.velocities,
                    "{label}: velocities"
                );
                assert_eq!(state.omegas, want_state.omegas, "{label}: spins");
            }
        }
    }
}

#[test]
fn an_offscreen_image_read_without_waiting_is_the_blocking_one() {
    use jostle::render::{OFFSCREEN_FORMAT, OffscreenTarget, OrbitCamera, RenderMode, Renderer};
    use jostle::render::{Style, UploadedSpheres};
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let state = common::random_state(&mut rng, 300, 1.0, 0.03..0.05);
    let uploaded = UploadedSpheres::new(&ctx, &state);
    let mut renderer = Renderer::new(&ctx, OFFSCREEN_FORMAT, Default::default()).unwrap();
    let target = OffscreenTarget::new(&ctx, 96, 64).unwrap();
    let camera = OrbitCamera::framing(glam::Vec3::splat(-0.6), glam::Vec3::splat(1.2));
    let draw = |renderer: &mut Renderer, encoder: &mut wgpu::CommandEncoder| {
        let style = Style::default();
        let buffers = uploaded.buffers();
        renderer
            .draw(
                &ctx,
                encoder,
                &target.views(),
                &camera,
                &style,
                RenderMode::Impostor,
                &buffers,
                None,
            )
            .unwrap();
    };
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    draw(&mut renderer, &mut encoder);
    ctx.queue.submit([encoder.finish()]);
    let blocking = target.read_image(&ctx).unwrap();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    draw(&mut renderer, &mut encoder);
    let mut pending = target.record_read(&ctx, &mut encoder);
    ctx.queue.submit([encoder.finish()]);
    let image = loop {
        if let Some(image) = pending.try_take().unwrap() {
            break image;
        }
        pump(&ctx);
    };
    assert_eq!(image.dimensions(), (96, 64));
    assert!(
        image.pixels().any(|p| p.0 != blocking.get_pixel(0, 0).0),
        "a flat image"
    );
    assert_eq!(image, blocking);
}

/// The snapshot `g` asked for, once back.
fn wait_snapshot(
    ctx: &GpuContext,
    g: &mut dyn jostle::gpu::GpuResident,
) -> jostle::gpu::StateReadback {
    loop {
        pump(ctx);
        if let Some(s) = g.take_snapshot().unwrap() {
            return s;
        }
    }
}

/// The non-blocking state copy (`request_snapshot` / `take_snapshot`)
/// gives what `read_state` and `read_history` give, one copy at a time.
#[test]
fn a_snapshot_read_without_waiting_is_the_blocking_read() {
    let ctx = common::gpu();
    let seed = common::fresh_seed("snapshot");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let full = common::full_model(seed as u32);
    let pressed = common::dense_heap(&mut rng, 400, &full, 1.98);
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        let mut e = kind.build(Some(&ctx), full, &pressed).unwrap();
        e.run(30).unwrap();
        let g = e.gpu_mut().unwrap();
        assert!(
            g.request_snapshot(true),
            "{}: the first request",
            kind.name()
        );
        assert!(
            !g.request_snapshot(false),
            "{}: a second while one is out",
            kind.name()
        );
        let snap = wait_snapshot(&ctx, e.gpu_mut().unwrap());
        let history = snap.history.expect("asked for the tables");
        assert!(
            history.ids.iter().any(|&id| (id as usize) < pressed.len()),
            "{}: no sphere contact in the history",
            kind.name()
        );
        assert_eq!(
            snap.state,
            e.read_state().unwrap(),
            "{}: state",
            kind.name()
        );
        // Empty slots hold NaN (the tables' fill), so compare bits.
        let bits = |h: &jostle::sim::history::ContactHistory| {
            let words: Vec<[u32; 4]> = h
                .hist
                .iter()
                .map(|v| v.to_array().map(f32::to_bits))
                .collect();
            (h.slots, h.ids.clone(), words)
        };
        assert_eq!(
            bits(&history),
            bits(&e.read_history().unwrap()),
            "{}: history",
            kind.name()
        );
        // Without the tables.
        let g = e.gpu_mut().unwrap();
        assert!(g.request_snapshot(false));
        let snap = wait_snapshot(&ctx, e.gpu_mut().unwrap());
        assert!(snap.history.is_none());
        assert_eq!(
            snap.state,
            e.read_state().unwrap(),
            "{}: state",
            kind.name()
        );
    }
}

/// A pour driven as the browser page drives it (steps recorded on the inner
/// engine up to each insertion, the state and history read back without
/// waiting, `insert_with`) is the pour `run` gives, on both GPU engines.
#[test]
fn a_pour_driven_without_waiting_is_the_pour_run_gives() {
    let ctx = common::gpu();
    let (params, spec) = common::small_pour();
    let steps = 1300;
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        let (mut reference, _) = kind.build_scene(Some(&ctx), params, &spec).unwrap();
        let want = reference.run(steps).unwrap();
        let (mut e, start) = kind.build_scene(Some(&ctx), params, &spec).unwrap();
        let mut got: Vec<StepStats> = Vec::new();
        let (mut recorded, mut insertions) = (0, 0);
        while recorded < steps {
            let p = e.pouring_mut().expect("a pour");
            let chunk = p.steps_to_insertion().min(64).min(steps - recorded);
            let g = p.inner_gpu_mut().expect("a GPU engine inside");
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            assert!(g.record_steps_async(&mut encoder, chunk));
            ctx.queue.submit([encoder.finish()]);
            g.request_stats();
            recorded += chunk;
            while e
                .pouring_mut()
                .unwrap()
                .inner_gpu_mut()
                .unwrap()
                .stats_in_flight()
                > 0
            {
                pump(&ctx);
                got.extend(
                    e.pouring_mut()
                        .unwrap()
                        .inner_gpu_mut()
                        .unwrap()
                        .take_stats()
                        .unwrap(),
                );
            }
            let p = e.pouring_mut().unwrap();
            if p.advance(chunk) {
                let g = p.inner_gpu_mut().unwrap();
                assert!(g.request_snapshot(true));
                let snap = wait_snapshot(&ctx, p.inner_gpu_mut().unwrap());
                p.insert_with(snap.state, snap.history.unwrap()).unwrap();
                insertions += 1;
            }
        }
        let label = kind.name();
        assert!(insertions >= 2, "{label}: {insertions} insertions");
        assert!(e.len() > start.len(), "{label}: the pour did not grow");
        assert_eq!(e.len(), reference.len(), "{label}: spheres");
        assert_eq!(got.len(), want.len(), "{label}: steps");
        let (a, b) = (e.read_state().unwrap(), reference.read_state().unwrap());
        if kind == EngineKind::GpuBrute {
            // Fixed order on one device: the same bits.
            assert_eq!(a, b, "{label}: state");
            let counts = |s: &[StepStats]| s.iter().map(|x| x.colliding).collect::<Vec<_>>();
            assert_eq!(counts(&got), counts(&want), "{label}: colliding per step");
        } else {
            let cmp = compare_states(&b, &a, Tolerance::for_response(steps, Response::Dem));
            assert!(cmp.agrees(), "{label}: {cmp:?}");
        }
    }
}
