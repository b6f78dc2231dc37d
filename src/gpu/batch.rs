//! What every GPU engine shares about running steps: batches of up to 64
//! steps in one submission, a colliding-sphere counter and a status word
//! per step (a slot of one buffer, chosen by dynamic offset), timestamps
//! per stage, and one staging buffer through which a batch's counts and
//! timestamps come back; the reads that never wait (statistics and state
//! snapshots, for the browser page). An engine supplies its two stages
//! through [`GpuStages`].

use std::time::{Duration, Instant};

use super::grid::walls::LoadReadout;
use super::timestamps::PassTimer;
use super::{GpuContext, MapInFlight};
use crate::Error;
use crate::sim::geometry::WallLoad;
use crate::sim::{StepStats, TimerKind};

/// Steps recorded into one submission before the per-step colliding counts
/// and timestamps are read back.
pub const BATCH: u32 = 64;

/// Bytes of one step's counters: the colliding count, the status word and
/// the overflowing sphere's id (`StepCounters` in `common.wgsl`); `gpu-grid`
/// adds the walls' loads after them (`gpu::grid::walls::counter_bytes`).
pub const COUNTER_BYTES: u64 = 12;

/// The walls' loads and the servos' (shift, speed) of a batch's last step,
/// when the engine has walls.
type BatchLoads = Option<(Vec<WallLoad>, Vec<(f32, f32)>)>;

/// The first step of a batch (0-based) whose status word is set, the word,
/// and the step's overflow id word (meaningful when the word has
/// [`OVERFLOW`]).
type StatusWord = (u32, u32, u32);

/// Per-step counters, timestamps and their staging buffer.
pub struct BatchStats {
    /// One slot per step of a batch, `count_stride` bytes apart (the
    /// device's storage offset alignment): the colliding count, the status
    /// word and the overflow id (`StepCounters` in `common.wgsl`).
    counts: wgpu::Buffer,
    count_stride: u32,
    /// Bytes of one step's counters (the binding's size).
    counter_bytes: u64,
    /// How the walls' loads are read from them (`gpu-grid` with walls).
    readout: Option<LoadReadout>,
    /// The loads on each wall in the last step read back, and the servos'
    /// (shift, speed) then.
    pub loads: Vec<WallLoad>,
    pub servo_words: Vec<(f32, f32)>,
    timer: Option<PassTimer>,
    /// Where a batch's counts (at 0) and timestamps (at
    /// `timestamps_offset`) are copied for mapping.
    staging: wgpu::Buffer,
    timestamps_offset: u64,
    /// Steps recorded by `GpuStages::record_steps` not yet read back.
    pub recorded: u32,
    /// Steps run so far.
    pub steps_done: u64,
    /// Keep a copy of the state at the start of each `run`.
    pub keep: bool,
    /// That copy, with the number of steps it had run.
    pub last_good: Option<(u64, crate::sim::ParticleState)>,
    /// Slots of each contact table, for the overflow message.
    pub contact_slots: u32,
    /// Staging buffers of the reads that never block
    /// ([`GpuResident::record_steps_async`]), each free or holding one
    /// batch's statistics; `in_flight` lists the busy ones in step order.
    ring: Vec<AsyncRead>,
    in_flight: std::collections::VecDeque<usize>,
    /// A read of the state (with the tables when the flag is set) on its
    /// way back ([`GpuResident::request_snapshot`]).
    snapshot: Option<(super::PendingReads, bool)>,
}

/// Batches whose statistics may be on their way back at once, without
/// blocking (a browser's map latency is a frame or more).
pub const ASYNC_READS: usize = 8;

/// One staging buffer of the non-blocking reads.
struct AsyncRead {
    buffer: wgpu::Buffer,
    /// Steps whose statistics it was given (0: free).
    steps: u32,
    /// Set by `request_stats` once the batch is submitted.
    mapping: Option<MapInFlight>,
}

impl BatchStats {
    pub fn new(ctx: &GpuContext) -> Self {
        Self::with_counters(ctx, COUNTER_BYTES, None)
    }

    /// Counters of `counter_bytes` a step, with the walls' loads read by
    /// `readout` when there are walls.
    pub fn with_counters(
        ctx: &GpuContext,
        counter_bytes: u64,
        readout: Option<LoadReadout>,
    ) -> Self {
        let count_stride = (counter_bytes as u32)
            .next_multiple_of(ctx.limits().min_storage_buffer_offset_alignment);
        let counts = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("step counters"),
            size: u64::from(count_stride) * u64::from(BATCH),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let timestamps_offset = (u64::from(count_stride) * u64::from(BATCH)).next_multiple_of(8);
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("stats staging"),
            size: timestamps_offset + u64::from(2 * BATCH) * 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let walls = readout.map_or(0, |r| r.walls);
        BatchStats {
            counts,
            count_stride,
            counter_bytes,
            readout,
            loads: vec![WallLoad::default(); walls],
            servo_words: Vec::new(),
            timer: PassTimer::new(ctx, 2 * BATCH),
            staging,
            timestamps_offset,
            recorded: 0,
            steps_done: 0,
            keep: false,
            last_good: None,
            contact_slots: 0,
            ring: Vec::new(),
            in_flight: Default::default(),
            snapshot: None,
        }
    }

    /// The counters' binding ([`COUNTER_BYTES`] at a dynamic offset): one
    /// binding for the three words, since browsers allow a shader stage as few
    /// as 8 or 10 storage buffers.
    pub fn counter_binding(&self) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &self.counts,
            offset: 0,
            size: wgpu::BufferSize::new(self.counter_bytes),
        })
    }

    /// Bytes of one step's counters.
    pub fn counter_bytes(&self) -> u64 {
        self.counter_bytes
    }

    /// Keeps a batch's last loads ([`BatchStats::parse`]'s).
    fn keep_loads(&mut self, loads: BatchLoads) {
        if let Some((loads, servos)) = loads {
            self.loads = loads;
            self.servo_words = servos;
        }
    }

    /// The dynamic offset of step `slot`'s counters.
    pub fn offset(&self, slot: u32) -> u32 {
        slot * self.count_stride
    }

    pub fn timer_kind(&self) -> TimerKind {
        if self.timer.is_some() {
            TimerKind::GpuTimestamps
        } else {
            TimerKind::WallClock
        }
    }

    /// Timestamp writes for timed pass `pass`, when timing by timestamps.
    pub fn writes(&self, pass: Option<u32>) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        self.timer.as_ref().zip(pass).map(|(t, i)| t.writes(i))
    }

    fn record_copy(&self, encoder: &mut wgpu::CommandEncoder, steps: u32) {
        self.record_copy_to(encoder, steps, &self.staging);
    }

    /// Copies a batch's counters and timestamps into `staging`.
    fn record_copy_to(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        steps: u32,
        staging: &wgpu::Buffer,
    ) {
        let bytes = u64::from(self.count_stride) * u64::from(BATCH);
        encoder.copy_buffer_to_buffer(&self.counts, 0, staging, 0, bytes);
        if let Some(timer) = &self.timer {
            timer.resolve(encoder, 2 * steps);
            timer.copy_to(encoder, 2 * steps, staging, self.timestamps_offset);
        }
    }

    /// Maps the staging buffer (after the batch's submission): the counts,
    /// with times from the timestamps, or `wall` (one pair per step), or 0;
    /// and the first step (0-based) whose status word is set, with the word.
    fn read(
        &self,
        ctx: &GpuContext,
        steps: u32,
        wall: &[(Duration, Duration)],
    ) -> Result<(Vec<StepStats>, Option<StatusWord>, BatchLoads), Error> {
        let bytes = ctx.map_read(&self.staging)?;
        Ok(self.parse(&bytes, steps, wall))
    }

    /// The counts, times and first status word of `steps` steps, and the
    /// last step's loads, from the staging buffer's bytes (see
    /// [`BatchStats::read`]).
    fn parse(
        &self,
        bytes: &[u8],
        steps: u32,
        wall: &[(Duration, Duration)],
    ) -> (Vec<StepStats>, Option<StatusWord>, BatchLoads) {
        let stride = self.count_stride as usize;
        let times: Vec<(Duration, Duration)> = match &self.timer {
            Some(timer) => {
                let start = self.timestamps_offset as usize;
                timer
                    .durations(&bytes[start..start + steps as usize * 32])
                    .chunks_exact(2)
                    .map(|p| (p[0], p[1]))
                    .collect()
            }
            None if !wall.is_empty() => wall.to_vec(),
            None => vec![(Duration::ZERO, Duration::ZERO); steps as usize],
        };
        // Word `k` (0: colliding, 1: status, 2: overflow id) of step `slot`.
        let word = |slot: usize, k: usize| {
            let at = slot * stride + 4 * k;
            u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"))
        };
        let stats = (0..steps as usize)
            .map(|s| StepStats {
                colliding: word(s, 0),
                integrate: times[s].0,
                detect: times[s].1,
            })
            .collect();
        let bad = (0..steps)
            .map(|s| (s, word(s as usize, 1), word(s as usize, 2)))
            .find(|&(_, w, _)| w != 0);
        let loads = self.readout.filter(|_| steps > 0).map(|r| {
            let at = (steps as usize - 1) * stride;
            r.read(&bytes[at..at + self.counter_bytes as usize])
        });
        (stats, bad, loads)
    }
}

/// A GPU engine's two stages, for the shared batch driver below. Every
/// `GpuStages` is an [`Engine`](crate::sim::Engine) through the blanket
/// impl at the end of this file.
pub trait GpuStages {
    /// The engine's command-line name.
    fn engine_name(&self) -> &'static str;
    /// The buffers holding the current state.
    fn current(&self) -> &super::StateBuffers;
    /// The buffers a read of the current state copies back, with sizes:
    /// the state buffers, the engine's own (`gpu-grid`: its ids) and, with
    /// `history`, the latest contact tables last.
    fn read_parts(&self, history: bool) -> Vec<(&wgpu::Buffer, u64)>;
    /// The state, in the spheres' original order, and with `history` the
    /// contact tables, from the bytes of [`GpuStages::read_parts`].
    fn assemble_parts(
        &self,
        parts: Vec<Vec<u8>>,
        history: bool,
    ) -> (
        crate::sim::ParticleState,
        Option<crate::sim::history::ContactHistory>,
    );
    /// Copies the current state back, in the spheres' original order.
    fn download(&mut self) -> Result<crate::sim::ParticleState, Error> {
        let parts = self.ctx().read_buffers(&self.read_parts(false))?;
        Ok(self.assemble_parts(parts, false).0)
    }
    /// Copies the latest contact tables back (original order).
    fn download_history(&mut self) -> Result<crate::sim::history::ContactHistory, Error>;
    fn ctx(&self) -> &GpuContext;
    fn stats(&self) -> &BatchStats;
    fn stats_mut(&mut self) -> &mut BatchStats;
    /// Records integration + ground (`none`) or semi-implicit Euler (`dem`).
    fn record_integrate(&self, encoder: &mut wgpu::CommandEncoder, timed_pass: Option<u32>);
    /// Records detection (and `dem` forces), counting into step `slot` and
    /// flagging a non-finite sphere in its status word.
    fn record_detect(&self, encoder: &mut wgpu::CommandEncoder, slot: u32, timed_pass: Option<u32>);
    /// `dem`: detection (forces) comes before integration.
    fn detect_first(&self) -> bool;
    /// Called after each recorded step (engines that ping-pong buffers
    /// switch here).
    fn after_step(&mut self) {}
    /// Called before the next `steps` steps are recorded (`gpu-grid`
    /// writes its walls' poses for them).
    fn prepare_batch(&mut self, _steps: u32) {}
    /// Where the servo walls stand after the last step read back.
    fn servos(&self) -> Option<crate::sim::geometry::Servos> {
        None
    }
}

fn record_step<E: GpuStages>(
    e: &mut E,
    encoder: &mut wgpu::CommandEncoder,
    slot: u32,
    timed: bool,
) {
    let (ti, td) = (timed.then_some(2 * slot), timed.then_some(2 * slot + 1));
    if e.detect_first() {
        e.record_detect(encoder, slot, td);
        e.record_integrate(encoder, ti);
    } else {
        e.record_integrate(encoder, ti);
        e.record_detect(encoder, slot, td);
    }
    e.after_step();
}

/// Records `steps` ≤ [`BATCH`] steps and the copy of their statistics.
pub fn record_batch<E: GpuStages>(e: &mut E, encoder: &mut wgpu::CommandEncoder, steps: u32) {
    let steps = record_steps_only(e, encoder, steps);
    e.stats().record_copy(encoder, steps);
}

/// Records up to [`BATCH`] steps (counters cleared first), not their copy.
fn record_steps_only<E: GpuStages>(
    e: &mut E,
    encoder: &mut wgpu::CommandEncoder,
    steps: u32,
) -> u32 {
    let steps = steps.min(BATCH);
    encoder.clear_buffer(&e.stats().counts, 0, None);
    e.prepare_batch(steps);
    let timed = e.stats().timer.is_some();
    for s in 0..steps {
        record_step(e, encoder, s, timed);
    }
    steps
}

fn submit_and_wait(ctx: &GpuContext, encoder: wgpu::CommandEncoder) -> Result<Duration, Error> {
    let t0 = Instant::now();
    ctx.queue.submit([encoder.finish()]);
    ctx.wait()?;
    Ok(t0.elapsed())
}

/// Runs `steps` steps in batches of up to [`BATCH`]. With timestamps, one
/// submission a batch; without, each stage on its own, timed by its wait.
/// A GPU failure on the way (device lost, out of memory) comes back as
/// [`Error::GpuFault`]; the last good state, when the engine keeps one,
/// stays in its [`BatchStats`] for `Engine::last_good`.
pub fn run<E: GpuStages>(e: &mut E, steps: u32) -> Result<Vec<StepStats>, Error> {
    if cfg!(target_arch = "wasm32") {
        // `run` waits for every batch (and `Instant` panics there).
        return Err(Error::Gpu(
            "Engine::run blocks on the GPU, which a browser cannot: record steps \
             with GpuResident::record_steps_async and read them with take_stats"
                .into(),
        ));
    }
    match run_batches(e, steps) {
        Err(Error::Gpu(message)) => Err(Error::GpuFault { message }),
        other => other,
    }
}

fn run_batches<E: GpuStages>(e: &mut E, steps: u32) -> Result<Vec<StepStats>, Error> {
    if e.stats().keep {
        // Keep this state as the last good one, unless it is not good: under
        // `dem` a step's non-finite result is only seen by the next step's
        // detection, so it can surface here, at the start of a run.
        let now = e.download()?;
        let done = e.stats().steps_done;
        if let Some(i) = now.first_non_finite() {
            return Err(now.diverged(i, done));
        }
        e.stats_mut().last_good = Some((done, now));
    }
    batches(e, steps)
}

fn batches<E: GpuStages>(e: &mut E, steps: u32) -> Result<Vec<StepStats>, Error> {
    let mut out = Vec::with_capacity(steps as usize);
    let mut left = steps;
    while left > 0 {
        let b = left.min(BATCH);
        left -= b;
        let encoder = |e: &E| e.ctx().device.create_command_encoder(&Default::default());
        if e.stats().timer.is_some() {
            let mut enc = encoder(e);
            record_batch(e, &mut enc, b);
            submit_and_wait(e.ctx(), enc)?;
            let (stats, bad, loads) = e.stats().read(e.ctx(), b, &[])?;
            e.stats_mut().keep_loads(loads);
            finish_batch(e, &mut out, stats, bad, b)?;
            continue;
        }
        let mut enc = encoder(e);
        enc.clear_buffer(&e.stats().counts, 0, None);
        submit_and_wait(e.ctx(), enc)?;
        e.prepare_batch(b);
        let mut wall = Vec::new();
        for s in 0..b {
            let (mut a, mut d) = (encoder(e), encoder(e));
            e.record_integrate(&mut a, None);
            e.record_detect(&mut d, s, None);
            let (ti, td) = if e.detect_first() {
                let td = submit_and_wait(e.ctx(), d)?;
                (submit_and_wait(e.ctx(), a)?, td)
            } else {
                let ti = submit_and_wait(e.ctx(), a)?;
                (ti, submit_and_wait(e.ctx(), d)?)
            };
            e.after_step();
            wall.push((ti, td));
        }
        let mut enc = encoder(e);
        e.stats().record_copy(&mut enc, b);
        submit_and_wait(e.ctx(), enc)?;
        let (stats, bad, loads) = e.stats().read(e.ctx(), b, &wall)?;
        e.stats_mut().keep_loads(loads);
        finish_batch(e, &mut out, stats, bad, b)?;
    }
    Ok(out)
}

/// Adds a batch's statistics; stops with [`Error::Diverged`] at its first
/// step that left a sphere non-finite (the sphere named is the first
/// non-finite one, in the original order, at the end of the batch), or
/// with [`Error::ContactOverflow`] at its first step where a sphere's
/// contacts overflowed its table (see [`overflow_error`]). The
/// detection pass does the check: a per-sphere global atomic in the
/// integration pass cost lavapipe 0.6 ms a pass even when never taken.
fn finish_batch<E: GpuStages>(
    e: &mut E,
    out: &mut Vec<StepStats>,
    stats: Vec<StepStats>,
    bad: Option<StatusWord>,
    steps: u32,
) -> Result<(), Error> {
    let first = e.stats().steps_done;
    e.stats_mut().steps_done += u64::from(steps);
    match bad {
        None => {
            out.extend(stats);
            Ok(())
        }
        Some((_, word, sphere)) if word & OVERFLOW != 0 => {
            Err(overflow_error(word, sphere, e.stats().contact_slots))
        }
        Some((s, _, _)) => {
            let step = failed_step(first, s, e.detect_first());
            let state = e.download()?;
            let i = state.first_non_finite().unwrap_or(0);
            Err(state.diverged(i, step))
        }
    }
}

/// For `Engine::record_steps`: records into the caller's encoder.
pub fn record_into<E: GpuStages>(e: &mut E, encoder: &mut wgpu::CommandEncoder, steps: u32) {
    let steps = steps.min(BATCH);
    record_batch(e, encoder, steps);
    e.stats_mut().recorded = steps;
}

/// Bit 31 of a status word: a sphere's contacts overflowed its table.
const OVERFLOW: u32 = 0x8000_0000;

/// The error a step's overflow reports: the highest id of a sphere whose
/// contacts overflowed its table (the counters' third word) and the most
/// contacts at one sphere in that step, up to 255 (bits 0–7 of the status
/// word). One sphere overflowing, as is usual, gives its own count; with
/// several, the count is the largest (what `--contact-slots` must hold).
fn overflow_error(word: u32, sphere: u32, slots: u32) -> Error {
    Error::contact_overflow(sphere as usize, word & 0xff, slots)
}

/// The step (counted from the run's start) whose state a batch's status
/// word `s` flagged, the batch starting after `first` steps. Detection
/// checks the state it reads: after this step's integration (`none`), or
/// after the previous step's (`dem`, where detection comes first).
fn failed_step(first: u64, s: u32, detect_first: bool) -> u64 {
    first + u64::from(s) + u64::from(!detect_first)
}

/// For `GpuResident::recorded_stats`.
pub fn recorded_stats<E: GpuStages>(e: &mut E) -> Result<Vec<StepStats>, Error> {
    let steps = std::mem::take(&mut e.stats_mut().recorded);
    if steps == 0 {
        return Ok(Vec::new());
    }
    e.stats_mut().steps_done += u64::from(steps);
    let (stats, _, loads) = e.stats().read(e.ctx(), steps, &[])?;
    e.stats_mut().keep_loads(loads);
    Ok(stats)
}

/// For `GpuResident::record_steps_async`.
fn record_async<E: GpuStages>(e: &mut E, encoder: &mut wgpu::CommandEncoder, steps: u32) -> bool {
    let stats = e.stats_mut();
    let slot = match stats.ring.iter().position(|r| r.steps == 0) {
        Some(slot) => slot,
        None if stats.ring.len() < ASYNC_READS => {
            let buffer = e.ctx().device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("stats staging (async)"),
                size: e.stats().staging.size(),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let stats = e.stats_mut();
            stats.ring.push(AsyncRead {
                buffer,
                steps: 0,
                mapping: None,
            });
            stats.ring.len() - 1
        }
        None => return false,
    };
    let steps = record_steps_only(e, encoder, steps);
    let stats = e.stats_mut();
    stats.record_copy_to(encoder, steps, &stats.ring[slot].buffer);
    stats.ring[slot].steps = steps;
    stats.in_flight.push_back(slot);
    true
}

/// For `GpuResident::request_stats`.
fn request_stats<E: GpuStages>(e: &mut E) {
    for read in &mut e.stats_mut().ring {
        if read.steps == 0 || read.mapping.is_some() {
            continue;
        }
        read.mapping = Some(MapInFlight::start(&read.buffer));
    }
}

/// For `GpuResident::take_stats`.
fn take_stats<E: GpuStages>(e: &mut E) -> Result<Vec<StepStats>, Error> {
    let detect_first = e.detect_first();
    let stats = e.stats_mut();
    let mut out = Vec::new();
    while let Some(&slot) = stats.in_flight.front() {
        let read = &mut stats.ring[slot];
        let Some(map) = &read.mapping else { break };
        let Some(bytes) = map.try_read(&read.buffer)? else {
            break;
        };
        stats.in_flight.pop_front();
        read.mapping = None;
        let steps = std::mem::take(&mut read.steps);
        let first = stats.steps_done;
        stats.steps_done += u64::from(steps);
        let (batch, bad, loads) = stats.parse(&bytes, steps, &[]);
        stats.keep_loads(loads);
        match bad {
            None => out.extend(batch),
            Some((_, word, sphere)) if word & OVERFLOW != 0 => {
                return Err(overflow_error(word, sphere, stats.contact_slots));
            }
            Some((s, _, _)) => {
                return Err(Error::NonFinite(format!(
                    "a sphere became non-finite at step {}: try a smaller dt",
                    failed_step(first, s, detect_first)
                )));
            }
        }
    }
    Ok(out)
}

impl<E: GpuStages> crate::sim::Engine for E {
    fn name(&self) -> &'static str {
        self.engine_name()
    }

    fn device(&self) -> String {
        super::describe_adapter(&self.ctx().info)
    }

    fn timer(&self) -> TimerKind {
        self.stats().timer_kind()
    }

    fn len(&self) -> usize {
        self.current().len as usize
    }

    fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        run(self, steps)
    }

    fn read_state(&mut self) -> Result<crate::sim::ParticleState, Error> {
        self.download()
    }

    fn keep_last_good(&mut self, keep: bool) {
        self.stats_mut().keep = keep;
    }

    fn last_good(&mut self) -> Option<(u64, crate::sim::ParticleState)> {
        self.stats_mut().last_good.take()
    }

    fn read_history(&mut self) -> Result<crate::sim::history::ContactHistory, Error> {
        self.download_history()
    }

    fn wall_loads(&self) -> Vec<WallLoad> {
        self.stats().loads.clone()
    }

    fn servos(&self) -> Option<crate::sim::geometry::Servos> {
        GpuStages::servos(self)
    }

    fn resume_data(&mut self) -> Result<crate::sim::Resume, Error> {
        Ok(crate::sim::Resume {
            servos: GpuStages::servos(self),
            ..crate::sim::Resume::default()
        })
    }
}

/// What an engine that keeps its state on the GPU offers beyond
/// [`Engine`](crate::sim::Engine): its buffers, so a renderer draws them
/// without a copy, and recording steps into a caller's encoder, so a viewer
/// simulates and draws in one submission.
pub trait GpuResident {
    /// The buffers holding the current state.
    fn state_buffers(&self) -> &super::StateBuffers;
    /// Records `steps` ≤ [`BATCH`] steps into `encoder` instead of
    /// submitting them; after the encoder is submitted,
    /// [`GpuResident::recorded_stats`] gives their statistics (stage times
    /// only where the device has timestamps).
    fn record_steps(&mut self, encoder: &mut wgpu::CommandEncoder, steps: u32);
    /// Statistics of the steps last recorded, once their submission has
    /// been made. Blocks until the GPU is done.
    fn recorded_stats(&mut self) -> Result<Vec<StepStats>, Error>;
    /// As [`GpuResident::record_steps`], for a caller that must never wait
    /// (a browser): the statistics go to a staging buffer of their own, up
    /// to [`ASYNC_READS`] batches on their way back at once. Returns false,
    /// recording nothing, when that many are still on their way.
    fn record_steps_async(&mut self, encoder: &mut wgpu::CommandEncoder, steps: u32) -> bool;
    /// Starts reading back what `record_steps_async` recorded, once its
    /// encoder is submitted; returns at once.
    fn request_stats(&mut self);
    /// The statistics of every batch read back so far, in step order (an
    /// empty list while none is: natively `device.poll` moves the reads
    /// on, in a browser the page's event loop does). A contact-table
    /// overflow or a non-finite sphere in them is an error, as in
    /// [`Engine::run`](crate::sim::Engine::run).
    fn take_stats(&mut self) -> Result<Vec<StepStats>, Error>;
    /// Batches of statistics from `record_steps_async` still on their way.
    fn stats_in_flight(&self) -> usize;
    /// Starts copying the current state back (with `history`, the contact
    /// tables too) without waiting, after everything submitted so far:
    /// one at a time, so false (doing nothing) while one is on its way.
    fn request_snapshot(&mut self, history: bool) -> bool;
    /// That copy once it is back, `None` before.
    fn take_snapshot(&mut self) -> Result<Option<StateReadback>, Error>;
}

/// The state (in the spheres' original order) and, when asked for, the
/// contact tables, as a non-blocking read gave them back.
pub struct StateReadback {
    pub state: crate::sim::ParticleState,
    pub history: Option<crate::sim::history::ContactHistory>,
}

impl<E: GpuStages> GpuResident for E {
    fn state_buffers(&self) -> &super::StateBuffers {
        self.current()
    }

    fn record_steps(&mut self, encoder: &mut wgpu::CommandEncoder, steps: u32) {
        record_into(self, encoder, steps);
    }

    fn recorded_stats(&mut self) -> Result<Vec<StepStats>, Error> {
        recorded_stats(self)
    }

    fn record_steps_async(&mut self, encoder: &mut wgpu::CommandEncoder, steps: u32) -> bool {
        record_async(self, encoder, steps)
    }

    fn request_stats(&mut self) {
        request_stats(self)
    }

    fn take_stats(&mut self) -> Result<Vec<StepStats>, Error> {
        take_stats(self)
    }

    fn stats_in_flight(&self) -> usize {
        self.stats().in_flight.len()
    }

    fn request_snapshot(&mut self, history: bool) -> bool {
        if self.stats().snapshot.is_some() {
            return false;
        }
        let ctx = self.ctx();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let mut reads = ctx.record_reads(&mut encoder, &self.read_parts(history));
        ctx.queue.submit([encoder.finish()]);
        reads.start();
        self.stats_mut().snapshot = Some((reads, history));
        true
    }

    fn take_snapshot(&mut self) -> Result<Option<StateReadback>, Error> {
        let Some((reads, history)) = &self.stats().snapshot else {
            return Ok(None);
        };
        let history = *history;
        let parts = match reads.try_take() {
            Ok(Some(parts)) => parts,
            Ok(None) => return Ok(None),
            Err(e) => {
                self.stats_mut().snapshot = None;
                return Err(e);
            }
        };
        self.stats_mut().snapshot = None;
        let (state, history) = self.assemble_parts(parts, history);
        Ok(Some(StateReadback { state, history }))
    }
}
