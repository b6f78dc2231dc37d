//! `jostle bench soak`: a long run that must lose nothing and leak
//! nothing. The chute bed (dense, contact-heavy, the full model) runs for
//! many steps with periodic checkpoints and trajectory frames, as a
//! production run does; the resident memory is sampled as it goes and must
//! stay flat once warmed up (growth ≤ 2 %): after the first minute *and*
//! the first two checkpoint and frame cycles, since the first checkpoints
//! and frames set the buffers' high-water marks (with the default cadence
//! of 10⁴ steps, the first checkpoint comes long after the first minute).
//! Minutes to hours: a benchmark, not a test.
//!
//! A soak of hours may be stopped (a machine's session ends, a node is
//! reclaimed): [`SoakConfig::resume`] goes on from the checkpoint in its
//! folder, bit for bit as if it had not stopped, as a *segment* of its own
//! with its own warm-up (a new process sets new high-water marks).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::io::{Checkpoint, Commit, Frame, TrajectoryWriter, WriteOptions};
use crate::sim::{Engine, Physics};

/// What the soak's checkpoints say they are (`jostle info` prints it, and
/// a resume refuses a checkpoint that says otherwise).
pub const ORIGIN: &str = "bench soak: the chute bed";

/// What to run.
#[derive(Clone, Debug)]
pub struct SoakConfig {
    pub engine: EngineKind,
    /// About this many spheres (the bed rounds to whole columns; a resume
    /// takes the checkpoint's).
    pub spheres: u32,
    /// Steps in all, counted from the soak's start (through resumes).
    pub steps: u64,
    pub checkpoint_every: u64,
    pub save_every: u64,
    /// Stop earlier after this many seconds of wall time, if set.
    pub max_seconds: Option<f64>,
    /// Seconds between memory samples.
    pub sample_seconds: f64,
    /// Where the checkpoint (`soak.ckpt`) and the trajectory go: `soak.dump`
    /// from the start, `soak-from-STEP.dump` from a resume.
    pub dir: PathBuf,
    /// Go on from `dir`'s checkpoint instead of starting the bed.
    pub resume: bool,
}

impl SoakConfig {
    /// The soak's checkpoint.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("soak.ckpt")
    }
}

/// One memory sample.
#[derive(Clone, Copy, Debug)]
pub struct SoakSample {
    /// Wall seconds since this segment started.
    pub seconds: f64,
    /// Steps done since the soak's start.
    pub step: u64,
    pub rss: u64,
}

/// What one segment of the soak found (so far, while it runs).
#[derive(Clone, Debug)]
pub struct SoakReport {
    pub spheres: usize,
    /// The step it started from (0, or the checkpoint's on a resume).
    pub first_step: u64,
    /// The step it reached.
    pub steps: u64,
    pub seconds: f64,
    pub checkpoints: u32,
    pub frames: usize,
    pub samples: Vec<SoakSample>,
    /// Steps after `first_step` before it counts as warmed up (two
    /// checkpoint and frame cycles).
    pub warm_steps: u64,
}

impl SoakReport {
    /// Resident memory at the first sample once warmed up (after a minute
    /// and two checkpoint and frame cycles), and the largest after it
    /// (None while the segment has not got there).
    pub fn after_warmup(&self) -> Option<(u64, u64)> {
        let mut after = self
            .samples
            .iter()
            .filter(|s| s.seconds >= 60.0 && s.step >= self.first_step + self.warm_steps);
        let first = after.next()?;
        Some((
            first.rss,
            after.map(|s| s.rss).max().unwrap_or(0).max(first.rss),
        ))
    }

    /// Growth once warmed up, in %.
    pub fn growth_percent(&self) -> Option<f64> {
        self.after_warmup()
            .map(|(at, max)| 100.0 * (max as f64 - at as f64) / at as f64)
    }
}

/// Runs one segment of the soak: from the start, or from `cfg.dir`'s
/// checkpoint when `cfg.resume`. `progress` sees the report after every
/// memory sample and every checkpoint (to write it out as it goes, so a
/// soak that is killed leaves its samples).
pub fn run_soak(
    cfg: &SoakConfig,
    gpu: Option<&Arc<GpuContext>>,
    progress: &mut dyn FnMut(&SoakReport) -> Result<(), Error>,
) -> Result<SoakReport, Error> {
    if cfg.steps == 0 || cfg.checkpoint_every == 0 || cfg.save_every == 0 {
        return Err(Error::invalid(
            "bench soak needs --steps, --checkpoint-every and --save-every above 0",
        ));
    }
    let ckpt = cfg.checkpoint();
    let (mut engine, params, first_step) = if cfg.resume {
        if !ckpt.exists() {
            return Err(Error::invalid(format!(
                "{}: no checkpoint to go on from (a soak writes one there every \
                 --checkpoint-every steps): start the soak without --resume",
                ckpt.display()
            )));
        }
        let c = Checkpoint::read(&ckpt)?;
        if c.origin != ORIGIN || c.engine != cfg.engine.name() {
            return Err(Error::invalid(format!(
                "{} was written by {} for \"{}\", not by bench soak on {}: resume a soak with \
                 the engine that wrote it (--engine {})",
                ckpt.display(),
                c.engine,
                c.origin,
                cfg.engine.name(),
                c.engine
            )));
        }
        if c.steps >= cfg.steps {
            return Err(Error::invalid(format!(
                "{} is already at step {}: ask for more --steps than that to go on",
                ckpt.display(),
                c.steps
            )));
        }
        let (engine, _) = cfg.engine.restart(gpu, &c)?;
        (engine, c.params, c.steps)
    } else {
        let (start, side) = super::chute::chute_bed(cfg.spheres, 7);
        let params = super::chute::chute_params(side);
        cfg.engine
            .check(gpu.map(|g| g.as_ref()), &params, start.len() as u32)?;
        cfg.engine
            .check_memory(gpu.map(|g| g.as_ref()), &params, start.len() as u64, true)?;
        (
            cfg.engine.build(gpu, params, &start)?,
            Physics::from(params),
            0,
        )
    };
    let dump = if first_step == 0 {
        "soak.dump".to_string()
    } else {
        format!("soak-from-{first_step}.dump")
    };
    let mut traj = TrajectoryWriter::create(
        &cfg.dir.join(dump),
        None,
        Commit::PerFrame,
        WriteOptions::default(),
    )?;
    let rss = || crate::resources::current_rss().unwrap_or(0);
    let t0 = Instant::now();
    let mut r = SoakReport {
        spheres: engine.len(),
        first_step,
        steps: first_step,
        seconds: 0.0,
        checkpoints: 0,
        frames: 0,
        samples: vec![SoakSample {
            seconds: 0.0,
            step: first_step,
            rss: rss(),
        }],
        warm_steps: 2 * cfg.checkpoint_every.max(cfg.save_every),
    };
    let mut next_sample = cfg.sample_seconds;
    let frame = |e: &mut dyn Engine, step: u64| -> Result<Frame, Error> {
        let s = e.read_state()?;
        let time = step as f64 * f64::from(params.dt);
        let mut f = Frame::from_state(&s, Some(step as i64), Some(time));
        f.set_run_box(&params);
        Ok(f)
    };
    if first_step == 0 {
        traj.write(&frame(engine.as_mut(), 0)?)?;
    }
    while r.steps < cfg.steps {
        if cfg
            .max_seconds
            .is_some_and(|m| t0.elapsed().as_secs_f64() >= m)
        {
            break;
        }
        let done = r.steps;
        let to = |k: u64| k - done % k;
        let chunk = 64
            .min(cfg.steps - done)
            .min(to(cfg.checkpoint_every))
            .min(to(cfg.save_every));
        engine.run(chunk as u32)?;
        r.steps += chunk;
        if r.steps.is_multiple_of(cfg.save_every) {
            traj.write(&frame(engine.as_mut(), r.steps)?)?;
        }
        let checkpointed = r.steps.is_multiple_of(cfg.checkpoint_every);
        if checkpointed {
            Checkpoint::of(engine.as_mut(), &params, r.steps, ORIGIN)?.write(&ckpt)?;
            r.checkpoints += 1;
        }
        let now = t0.elapsed().as_secs_f64();
        if now >= next_sample || checkpointed {
            r.samples.push(SoakSample {
                seconds: now,
                step: r.steps,
                rss: rss(),
            });
            if now >= next_sample {
                next_sample = now + cfg.sample_seconds;
            }
            r.seconds = now;
            r.frames = traj.frames();
            progress(&r)?;
        }
    }
    r.frames = traj.frames();
    traj.finish()?;
    r.seconds = t0.elapsed().as_secs_f64();
    if r.samples.last().is_none_or(|s| s.step < r.steps) {
        r.samples.push(SoakSample {
            seconds: r.seconds,
            step: r.steps,
            rss: rss(),
        });
    }
    progress(&r)?;
    Ok(r)
}

/// The soak's CSV: a title line, one `# segment` line for each run of the
/// process (a resume starts a new one), the column names, the samples.
#[derive(Default)]
pub struct SoakCsv {
    /// The earlier segments' lines.
    segments: Vec<String>,
    /// Their samples: seconds (since their segment's start), step, bytes,
    /// segment.
    rows: Vec<(f64, u64, u64, usize)>,
}

impl SoakCsv {
    const COLUMNS: &str = "seconds,step,rss_bytes,segment";

    /// The CSV that `bench soak` wrote at `path`, for a resume to add to.
    pub fn read(path: &std::path::Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::io::text::io_error(path, e))?;
        let bad = |line: u64, why: &str| {
            Error::invalid(format!(
                "{} line {line}: {why}; --resume adds to a CSV that bench soak wrote (move this \
                 one away, or name another with --out)",
                path.display()
            ))
        };
        // The title is written anew with the totals; the segment lines stay.
        let segments = text
            .lines()
            .filter(|l| l.starts_with("# segment "))
            .map(str::to_string)
            .collect();
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let at = |e: &csv::Error| e.position().map_or(0, csv::Position::line);
        let columns = reader.headers().map_err(|e| bad(at(&e), &e.to_string()))?;
        if !columns.iter().eq(Self::COLUMNS.split(',')) {
            let line = columns.position().map_or(0, csv::Position::line);
            return Err(bad(
                line,
                &format!("expected the columns {}", Self::COLUMNS),
            ));
        }
        let rows = reader
            .deserialize()
            .collect::<Result<_, _>>()
            .map_err(|e| bad(at(&e), "not a sample (seconds,step,bytes,segment)"))?;
        Ok(SoakCsv { segments, rows })
    }

    /// The CSV with segment `r` after the earlier ones (their samples past
    /// `r`'s first step are dropped: those steps are run again).
    pub fn with(&self, r: &SoakReport, cfg: &SoakConfig, meta: &super::Meta) -> String {
        let seg = self.segments.len();
        let growth = match r.growth_percent() {
            Some(g) => format!("{g:+.2} % once warmed up"),
            None => "not yet warmed up".into(),
        };
        let mut s = format!(
            "# bench soak: {} spheres (chute bed, full model), {} of {} steps on {}, {} \
             segment(s); {} ({})\n",
            r.spheres,
            r.steps,
            cfg.steps,
            cfg.engine.name(),
            seg + 1,
            meta.cpu,
            meta.adapter,
        );
        for line in &self.segments {
            s.push_str(line);
            s.push('\n');
        }
        s.push_str(&format!(
            "# segment {seg}: steps {}–{} in {:.0} s, {} checkpoints, {} frames, {growth}; \
             commit {}, started {}{}\n",
            r.first_step,
            r.steps,
            r.seconds,
            r.checkpoints,
            r.frames,
            meta.commit,
            meta.date,
            if seg > 0 {
                " (resumed from the checkpoint)"
            } else {
                ""
            }
        ));
        s.push_str(Self::COLUMNS);
        s.push('\n');
        for &(t, step, rss, k) in self.rows.iter().filter(|x| x.1 <= r.first_step) {
            s.push_str(&format!("{t:.1},{step},{rss},{k}\n"));
        }
        for x in &r.samples {
            s.push_str(&format!("{:.1},{},{},{seg}\n", x.seconds, x.step, x.rss));
        }
        s
    }
}
