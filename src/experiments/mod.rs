//! Experiments and benchmarks: measured runs whose figures go into reports.
//! Nothing here is a test; nothing here asserts a timing. What a benchmark
//! *is* lives here (its sizes and steps, what it skips and why, its rows
//! and files), so the CLI (`jostle bench`) only parses, prints and calls.
//!
//! Figures from a software adapter (lavapipe) are CPU figures and every
//! report says so.

pub mod bulk;
pub mod chute;
pub mod cohesion;
pub mod csv_plot;
pub mod drum;
mod fall;
pub mod heap;
pub mod impacts;
mod io_bench;
pub mod mpi_bench;
mod paper;
pub mod physics;
mod physics_report;
mod reference;
mod render_bench;
mod report;
pub mod soak;
pub mod sweep;

pub use fall::{
    FallModel, FallRow, fall_lattice, fall_params, peak_memory_mb, plot_scale, run_fall,
};
pub use io_bench::{IoBenchConfig, IoRow, bench_frame, bench_io, io_csv};
pub use paper::{
    Job, Millis, PaperConfig, PaperRow, PartialCsv, prepare_out_dir, run_paper, write_outputs,
};
pub use reference::PAPER;
pub use render_bench::{
    RenderBenchConfig, RenderBenchRow, bench_render, per_draw_ratio, render_csv,
};
pub use report::{Meta, csv_header, csv_line, markdown_report, plot_detection, plot_drawing};

/// Runs `steps` timed steps through `run`, at most 64 a call (one GPU
/// batch); returns the seconds they took and every step's statistics.
pub(crate) fn timed(
    steps: u32,
    mut run: impl FnMut(u32) -> Result<Vec<crate::sim::StepStats>, crate::Error>,
) -> Result<(f64, Vec<crate::sim::StepStats>), crate::Error> {
    let t0 = std::time::Instant::now();
    let mut stats = Vec::with_capacity(steps as usize);
    let mut left = steps;
    while left > 0 {
        let k = left.min(64);
        stats.extend(run(k)?);
        left -= k;
    }
    Ok((t0.elapsed().as_secs_f64(), stats))
}

/// The commit the figures come from: the one the binary was built from
/// (recorded by `build.rs`), else `git rev-parse --short HEAD` in the
/// current folder, else "unknown".
pub fn current_commit() -> String {
    if let Some(c) = option_env!("JOSTLE_COMMIT").filter(|c| !c.is_empty()) {
        return c.to_string();
    }
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// `types` materials for a benchmark whose one material is `params`'
/// (`None` for 1): material k has its stiffnesses and Young's modulus 3·k %
/// lower, its friction 5·k % higher and its density 2·k % higher, so that
/// every pair of types mixes to coefficients of its own (what a mixture
/// costs is then a table lookup per contact, not a change of physics).
pub fn varied_materials(
    params: &crate::sim::SimParams,
    types: u32,
) -> Option<crate::sim::Materials> {
    use crate::sim::{Material, Materials};
    if types <= 1 {
        return None;
    }
    let base = Material::of_params("", params);
    let list = (0..types)
        .map(|k| {
            let k = k as f32;
            Material {
                name: format!("m{k}"),
                stiffness: base.stiffness * (1.0 - 0.03 * k),
                tangential_stiffness: base.tangential_stiffness.map(|kt| kt * (1.0 - 0.03 * k)),
                youngs: base.youngs * (1.0 - 0.03 * k),
                friction: base.friction * (1.0 + 0.05 * k),
                density: base.density * (1.0 + 0.02 * k),
                ..base.clone()
            }
        })
        .collect();
    Some(Materials {
        list,
        ..Materials::default()
    })
}

/// `params` with [`varied_materials`] of `types`, and `state`'s spheres of
/// them in turn (sphere i of type i mod `types`, its mass from its
/// material's density).
pub fn vary_materials(
    params: crate::sim::SimParams,
    types: u32,
    state: &mut crate::sim::ParticleState,
) -> Result<crate::sim::Physics, crate::Error> {
    let Some(m) = varied_materials(&params, types) else {
        return Ok(crate::sim::Physics::single(params));
    };
    for (i, (w, v)) in state
        .omegas
        .iter_mut()
        .zip(&mut state.velocities)
        .enumerate()
    {
        let t = i % m.list.len();
        w.w = t as f32;
        v.w = m.list[t].mass_of(state.positions[i].w);
    }
    crate::sim::Physics::new(params, m.table(&params)?)
}
