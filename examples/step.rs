//! The Rust API in a few lines: build a scene, step it, read the state.
//! Also the baseline of the Python binding's overhead benchmark
//! (python/bench/overhead.py), which times the same runs through Python.
//!
//!     cargo run --release --example step -- [N] [STEPS] [ENGINE] [REPEATS] [SCENE] [RESPONSE]
//!
//! Defaults: 131072 spheres, 100 steps, cpu-grid, 1 repeat, the `lattice`
//! scene under `dem` (dt 2e-5); prints one line per repeat with the seconds
//! `run` took.

use jostle::engines::EngineKind;
use jostle::sim::{Response, SceneKind, Settings};

fn main() -> Result<(), jostle::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or(default.into());
    let n: u32 = arg(0, "131072").parse().expect("N is a number");
    let steps: u32 = arg(1, "100").parse().expect("STEPS is a number");
    let engine = EngineKind::from_name(&arg(2, "cpu-grid")).expect("an engine name");
    let repeats: u32 = arg(3, "1").parse().expect("REPEATS is a number");
    let scene = match arg(4, "lattice").as_str() {
        "random" => SceneKind::Random,
        "aligned" => SceneKind::Aligned,
        _ => SceneKind::Lattice,
    };
    let response = match arg(5, "dem").as_str() {
        "none" => Response::None,
        _ => Response::Dem,
    };

    // The settings the CLI and Python share; defaults stated on each field.
    let mut settings = Settings::default();
    settings.scene.scene = Some(scene);
    settings.model.response = Some(response);
    settings.model.dt = (response == Response::Dem).then_some(2e-5);
    let params = settings.params()?;
    let chosen = EngineKind::choose(Some(engine), None)?;
    for _ in 0..repeats {
        let (mut sim, _start) =
            chosen
                .kind
                .build_scene(chosen.gpu.as_ref(), params, &settings.scene(n)?)?;
        let t = std::time::Instant::now();
        let stats = sim.run(steps)?;
        let took = t.elapsed().as_secs_f64();
        let state = sim.read_state()?;
        let mean_y: f32 = state.positions.iter().map(|p| p.y).sum::<f32>() / state.len() as f32;
        println!(
            "{} N={n} steps={steps} seconds={took:.6} colliding={} mean_y={mean_y:.5}",
            sim.name(),
            stats.last().map_or(0, |s| s.colliding)
        );
    }
    Ok(())
}
