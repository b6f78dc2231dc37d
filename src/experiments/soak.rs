//! `jostle bench soak`: a long run that must lose nothing and leak
//! nothing. The chute bed (dense, contact-heavy, the full model) runs for
//! many steps with periodic checkpoints and trajectory frames, as a
//! production run does; the resident memory is sampled as it goes and must
//! stay flat once warmed up (growth ≤ 2 %): after the first minute *and*
//! the first two checkpoint and frame cycles, since the first checkpoints
//! and frames set the buffers' high-water marks (with the default cadence
//! of 10⁴ steps, the first checkpoint comes long after the first minute).
//! Minutes to hours: a benchmark, not a test.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::io::{Checkpoint, Commit, Frame, TrajectoryWriter, WriteOptions};
use crate::sim::Engine;

/// What to run.
#[derive(Clone, Debug)]
pub struct SoakConfig {
    pub engine: EngineKind,
    /// About this many spheres (the bed rounds to whole columns).
    pub spheres: u32,
    pub steps: u64,
    pub checkpoint_every: u64,
    pub save_every: u64,
    /// Stop earlier after this many seconds of wall time, if set.
    pub max_seconds: Option<f64>,
    /// Seconds between memory samples.
    pub sample_seconds: f64,
    /// Where the checkpoint and the trajectory go.
    pub dir: PathBuf,
}

/// One memory sample.
#[derive(Clone, Copy, Debug)]
pub struct SoakSample {
    pub seconds: f64,
    pub step: u64,
    pub rss: u64,
}

/// What the soak found.
#[derive(Clone, Debug)]
pub struct SoakReport {
    pub spheres: usize,
    pub steps: u64,
    pub seconds: f64,
    pub checkpoints: u32,
    pub frames: usize,
    pub samples: Vec<SoakSample>,
    /// Resident memory at the first sample once warmed up (after a minute
    /// and two checkpoint and frame cycles), and the largest after it
    /// (None when the run ended before).
    pub after_warmup: Option<(u64, u64)>,
}

impl SoakReport {
    /// Growth once warmed up, in %.
    pub fn growth_percent(&self) -> Option<f64> {
        self.after_warmup
            .map(|(at, max)| 100.0 * (max as f64 - at as f64) / at as f64)
    }

    /// The samples as CSV.
    pub fn csv(&self) -> String {
        let mut s = String::from("seconds,step,rss_bytes\n");
        for x in &self.samples {
            s.push_str(&format!("{:.1},{},{}\n", x.seconds, x.step, x.rss));
        }
        s
    }
}

/// Runs the soak.
pub fn run_soak(cfg: &SoakConfig, gpu: Option<&Arc<GpuContext>>) -> Result<SoakReport, Error> {
    if cfg.steps == 0 || cfg.checkpoint_every == 0 || cfg.save_every == 0 {
        return Err(Error::invalid(
            "bench soak needs --steps, --checkpoint-every and --save-every above 0",
        ));
    }
    let (start, side) = super::chute::chute_bed(cfg.spheres, 7);
    let params = super::chute::chute_params(side);
    cfg.engine
        .check(gpu.map(|g| g.as_ref()), &params, start.len() as u32)?;
    cfg.engine
        .check_memory(gpu.map(|g| g.as_ref()), &params, start.len() as u64, true)?;
    let mut engine = cfg.engine.build(gpu, params, &start)?;
    let ckpt = cfg.dir.join("soak.ckpt");
    let mut traj = TrajectoryWriter::create(
        &cfg.dir.join("soak.dump"),
        None,
        Commit::PerFrame,
        WriteOptions::default(),
    )?;
    let rss = || crate::resources::current_rss().unwrap_or(0);
    let t0 = Instant::now();
    let mut samples = vec![SoakSample {
        seconds: 0.0,
        step: 0,
        rss: rss(),
    }];
    let mut next_sample = cfg.sample_seconds;
    let mut done = 0u64;
    let mut checkpoints = 0;
    let frame = |e: &mut dyn Engine, step: u64| -> Result<Frame, Error> {
        let s = e.read_state()?;
        Ok(Frame::from_state(
            &s,
            Some(step as i64),
            Some(step as f64 * f64::from(params.dt)),
        ))
    };
    traj.write(&frame(engine.as_mut(), 0)?)?;
    while done < cfg.steps {
        if cfg
            .max_seconds
            .is_some_and(|m| t0.elapsed().as_secs_f64() >= m)
        {
            break;
        }
        let to = |k: u64| k - done % k;
        let chunk = 64
            .min(cfg.steps - done)
            .min(to(cfg.checkpoint_every))
            .min(to(cfg.save_every));
        engine.run(chunk as u32)?;
        done += chunk;
        if done.is_multiple_of(cfg.save_every) {
            traj.write(&frame(engine.as_mut(), done)?)?;
        }
        if done.is_multiple_of(cfg.checkpoint_every) {
            Checkpoint::of(engine.as_mut(), params, done, "bench soak: the chute bed")?
                .write(&ckpt)?;
            checkpoints += 1;
        }
        let now = t0.elapsed().as_secs_f64();
        if now >= next_sample {
            samples.push(SoakSample {
                seconds: now,
                step: done,
                rss: rss(),
            });
            next_sample = now + cfg.sample_seconds;
        }
    }
    let frames = traj.frames();
    traj.finish()?;
    let seconds = t0.elapsed().as_secs_f64();
    samples.push(SoakSample {
        seconds,
        step: done,
        rss: rss(),
    });
    let warm_step = 2 * cfg.checkpoint_every.max(cfg.save_every);
    let after: Vec<&SoakSample> = samples
        .iter()
        .filter(|s| s.seconds >= 60.0 && s.step >= warm_step)
        .collect();
    let after_warmup = after.first().map(|first| {
        (
            first.rss,
            after.iter().map(|s| s.rss).max().unwrap_or(first.rss),
        )
    });
    Ok(SoakReport {
        spheres: start.len(),
        steps: done,
        seconds,
        checkpoints,
        frames,
        samples,
        after_warmup,
    })
}
