//! What the commands share: choosing an engine, driving it with a progress
//! bar, reading the final state back, formatting.

use std::sync::Arc;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use jostle::Error;
use jostle::engines::EngineKind;
use jostle::gpu::GpuContext;
use jostle::sim::{Engine, ParticleState, StepStats};

use super::EngineChoice;

pub use jostle::engines::Chosen as Choice;

/// Picks the engine for `choice` ([`EngineKind::choose`]; `all` opens the
/// GPU as gpu-brute does), unless the caller already has a context
/// (`have`).
pub fn choose_engine(choice: EngineChoice, have: Option<Arc<GpuContext>>) -> Result<Choice, Error> {
    let want = match choice {
        EngineChoice::Auto => None,
        EngineChoice::CpuSeq => Some(EngineKind::CpuSeq),
        EngineChoice::CpuGrid => Some(EngineKind::CpuGrid),
        EngineChoice::GpuBrute | EngineChoice::All => Some(EngineKind::GpuBrute),
        EngineChoice::GpuGrid => Some(EngineKind::GpuGrid),
    };
    EngineKind::choose(want, have)
}

pub fn check_steps(steps: u32) -> Result<(), Error> {
    if steps == 0 {
        return Err(Error::invalid(
            "steps = 0: give at least one step (--steps 1 or more)",
        ));
    }
    Ok(())
}

/// A progress bar over `steps` steps on stderr (hidden when `quiet`).
pub fn progress(steps: u32, quiet: bool, prefix: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(u64::from(steps)), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:40}] {pos}/{len} steps, {elapsed} elapsed, ~{eta} left",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

/// Runs `steps` steps in chunks, with a progress bar on a terminal.
pub fn drive(engine: &mut dyn Engine, steps: u32, quiet: bool) -> Result<Vec<StepStats>, Error> {
    let bar = progress(steps, quiet, engine.name());
    // About a hundred progress updates, at most 64 steps per call.
    let chunk = steps.div_ceil(100).clamp(1, 64);
    let mut stats = Vec::with_capacity(steps as usize);
    let mut done = 0;
    while done < steps {
        let k = chunk.min(steps - done);
        stats.extend(engine.run(k)?);
        done += k;
        bar.set_position(u64::from(done));
    }
    bar.finish_and_clear();
    Ok(stats)
}

/// Reads the final state back and stops with the first non-finite sphere.
pub fn final_state(engine: &mut dyn Engine, steps: u64) -> Result<ParticleState, Error> {
    let state = engine.read_state()?;
    if let Some(i) = state.first_non_finite() {
        return Err(Error::NonFinite(format!(
            "{}: sphere {i} is not finite after {steps} steps (position {}, velocity {}): \
             try a smaller --dt",
            engine.name(),
            state.positions[i],
            state.velocities[i]
        )));
    }
    Ok(state)
}

pub fn ms(d: Duration) -> String {
    let ms = d.as_secs_f64() * 1e3;
    if ms >= 100.0 {
        format!("{ms:.0} ms")
    } else if ms >= 1.0 {
        format!("{ms:.2} ms")
    } else {
        format!("{ms:.4} ms")
    }
}

pub fn device_line(engine: &dyn Engine, gpu: Option<&GpuContext>) -> String {
    let mut line = format!("{} on {}", engine.name(), engine.device());
    if gpu.is_some_and(GpuContext::is_software) && engine.name().starts_with("gpu") {
        line += " [software adapter: its timings are CPU figures, not GPU ones]";
    }
    line
}
