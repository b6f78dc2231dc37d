//! Experiments and benchmarks: measured runs whose figures go into reports.
//! Nothing here is a test; nothing here asserts a timing. What a benchmark
//! *is* lives here (its sizes and steps, what it skips and why, its rows
//! and files), so the CLI (`jostle bench`) only parses, prints and calls.
//!
//! Figures from a software adapter (lavapipe) are CPU figures and every
//! report says so.

pub mod chute;
pub mod cohesion;
mod fall;
pub mod heap;
mod io_bench;
pub mod mpi_bench;
mod paper;
pub mod physics;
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
