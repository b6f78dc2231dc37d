//! Contact tables larger than one storage binding: the GPU engines bind
//! them in windows of sphere ids and detect once per window
//! (`gpu::contact`). Past this adapter's real binding limit (`gpu-grid`,
//! 128 slots a sphere so the case stays small), and in many small windows
//! (`JOSTLE_TABLE_WINDOW`, on both GPU engines), a run under the full model
//! (Hertz, Mindlin history, rolling) must equal the CPU engines' within the
//! cross-engine tolerance. One test, so the variable it sets is seen by
//! nothing else.

mod common;

use std::sync::Arc;

use jostle::cpu::{CpuGridEngine, CpuSeqEngine};
use jostle::gpu::{GpuBruteEngine, GpuGridEngine};
use jostle::sim::{Engine, Response, SimParams, Tolerance, compare_states};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn contact_tables_in_windows_give_the_same_run() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("table windows"));

    // Past the binding limit: 128 slots of 32 B a sphere.
    let params = SimParams {
        contact_slots: 128,
        ..common::full_model(rng.random())
    };
    let per_binding = ctx.max_storage_bytes() / (128 * 32);
    let n = (per_binding + per_binding / 4) as usize;
    let start = common::dense_heap(&mut rng, n, &params, 1.95);
    let mut gpu = GpuGridEngine::new(Arc::clone(&ctx), params, &start).unwrap();
    assert!(gpu.table_windows() >= 2, "{} windows", gpu.table_windows());
    let mut cpu = CpuGridEngine::new(params, start).unwrap();
    let steps = 12;
    let (a, b) = (gpu.run(steps).unwrap(), cpu.run(steps).unwrap());
    let touching: u32 = a.iter().map(|s| s.colliding).sum();
    assert!(
        touching > 10 * n as u32,
        "a poor contact-heavy case: {touching}"
    );
    let c = compare_states(
        &cpu.read_state().unwrap(),
        &gpu.read_state().unwrap(),
        Tolerance::for_response(steps, Response::Dem),
    );
    assert!(c.agrees(), "N = {n} past one binding: {c:?}");
    for (x, y) in a.iter().zip(&b) {
        assert!(x.colliding.abs_diff(y.colliding) <= 2, "{x:?} {y:?}");
    }
    // The history came through the windows whole.
    let (hg, hc) = (gpu.read_history().unwrap(), cpu.read_history().unwrap());
    let held =
        |h: &jostle::sim::history::ContactHistory| h.ids.iter().filter(|&&i| i != u32::MAX).count();
    assert!(
        held(&hg) > n && held(&hg).abs_diff(held(&hc)) <= 8,
        "{} vs {}",
        held(&hg),
        held(&hc)
    );
    drop(gpu);

    // Many small windows, both GPU engines, against cpu-seq.
    // SAFETY: this binary runs this one test; no other thread reads the
    // environment while it is set.
    unsafe { std::env::set_var("JOSTLE_TABLE_WINDOW", "64") };
    let params = common::full_model(rng.random());
    let start = common::dense_heap(&mut rng, 700, &params, 1.95);
    let steps = 100;
    let mut reference = CpuSeqEngine::new(params, start.clone()).unwrap();
    reference.run(steps).unwrap();
    let mut grid = GpuGridEngine::new(Arc::clone(&ctx), params, &start).unwrap();
    let mut brute = GpuBruteEngine::new(Arc::clone(&ctx), params, &start).unwrap();
    assert_eq!((grid.table_windows(), brute.table_windows()), (11, 11));
    for (name, e) in [
        ("gpu-grid", &mut grid as &mut dyn Engine),
        ("gpu-brute", &mut brute),
    ] {
        let stats = e.run(steps).unwrap();
        assert!(
            stats.iter().map(|s| s.colliding).sum::<u32>() > 1000,
            "{name}"
        );
        let c = compare_states(
            reference.state(),
            &e.read_state().unwrap(),
            Tolerance::for_response(steps, Response::Dem),
        );
        assert!(c.agrees(), "{name} in 11 windows: {c:?}");
    }
    unsafe { std::env::remove_var("JOSTLE_TABLE_WINDOW") };
}
