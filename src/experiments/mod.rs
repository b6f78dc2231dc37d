//! Experiments and benchmarks: measured runs whose figures go into reports.
//! Nothing here is a test; nothing here asserts a timing.
//!
//! Figures from a software adapter (lavapipe) are CPU figures and every
//! report says so.

mod render_bench;

pub use render_bench::{RenderBenchConfig, RenderBenchRow, bench_render};

/// The commit the figures come from: `git rev-parse --short HEAD` in the
/// current folder, or "unknown" outside a checkout.
pub fn current_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
