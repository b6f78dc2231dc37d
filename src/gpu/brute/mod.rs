//! `gpu-brute`: the paper's parallel version. Integration and the ground
//! plane in one pass, then sphere–sphere detection of every pair, tiled
//! through workgroup memory (`detect.wgsl`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use super::integrate::IntegrateStage;
use super::pipeline::{
    bind_buffers, compute_pipeline, dynamic_storage_entry, storage_entry, uniform_entry,
};
use super::timestamps::PassTimer;
use super::{Dispatch, GpuContext, StateBuffers, check_limits, describe_adapter};
use crate::Error;
use crate::sim::{Engine, ParticleState, SimParams, StepStats, TimerKind};

pub const DETECT_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("detect.wgsl")
);

/// Steps recorded into one submission before the per-step colliding counts
/// and timestamps are read back.
const BATCH: u32 = 64;

/// The brute-force GPU engine. The state lives in GPU buffers between
/// steps; only the per-step colliding counts (4 bytes a step) and
/// timestamps come back, once per batch of up to 64 steps.
pub struct GpuBruteEngine {
    ctx: Arc<GpuContext>,
    state: StateBuffers,
    grid: (u32, u32),
    integrate: IntegrateStage,
    detect: wgpu::ComputePipeline,
    detect_bind_group: wgpu::BindGroup,
    /// One counter slot per step of a batch, `count_stride` bytes apart
    /// (the device's storage offset alignment).
    counts: wgpu::Buffer,
    count_stride: u32,
    timer: Option<PassTimer>,
    /// Where a batch's counts (at 0) and timestamps (at
    /// `timestamps_offset`) are copied for mapping.
    staging: wgpu::Buffer,
    timestamps_offset: u64,
    /// Steps recorded by `record_steps` whose stats are not yet read.
    recorded: u32,
    /// `dem` response: detection (forces) runs before integration.
    dem: bool,
}

impl GpuBruteEngine {
    /// Checks the device's limits, uploads `state` and builds the
    /// pipelines.
    pub fn new(
        ctx: Arc<GpuContext>,
        params: SimParams,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let limit = ctx.limits().max_compute_workgroups_per_dimension;
        Self::with_max_groups_per_dim(ctx, params, state, limit)
    }

    /// As [`GpuBruteEngine::new`], with at most `max_per_dim` workgroups per
    /// dispatch dimension (capped at the device's limit). A small value
    /// forces the 2D dispatch that only millions of spheres need otherwise,
    /// so tests can check it on small N.
    pub fn with_max_groups_per_dim(
        ctx: Arc<GpuContext>,
        params: SimParams,
        state: &ParticleState,
        max_per_dim: u32,
    ) -> Result<Self, Error> {
        params.validate()?;
        state.validate()?;
        if params.response() == crate::sim::Response::Dem {
            state.validate_masses()?;
        }
        let n = u32::try_from(state.len())
            .map_err(|_| Error::invalid(format!("N = {} is over 2^32 spheres", state.len())))?;
        let wg = params.workgroup_size;
        check_limits(&ctx, n, wg)?;
        let max_per_dim = max_per_dim.min(ctx.limits().max_compute_workgroups_per_dimension);
        let dispatch = Dispatch::new(n, wg, max_per_dim)?;
        let buffers = StateBuffers::upload(&ctx, &params, &dispatch, state)?;
        let integrate = IntegrateStage::new(&ctx, &buffers, wg)?;

        let count_stride = ctx.limits().min_storage_buffer_offset_alignment.max(4);
        let counts = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("colliding counts"),
            size: u64::from(count_stride) * u64::from(BATCH),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("brute detect"),
                entries: &[
                    uniform_entry(0),
                    storage_entry(1, true),
                    storage_entry(2, false),
                    dynamic_storage_entry(3, 4),
                    uniform_entry(4),
                    storage_entry(5, true),
                    storage_entry(6, false),
                ],
            });
        let detect = compute_pipeline(&ctx, "brute detect", DETECT_SHADER, "detect", &layout, wg)?;
        let detect_bind_group = bind_buffers(
            &ctx,
            "brute detect",
            &layout,
            &[
                buffers.dispatch.as_entire_binding(),
                buffers.positions.as_entire_binding(),
                buffers.colours.as_entire_binding(),
                wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &counts,
                    offset: 0,
                    size: wgpu::BufferSize::new(4),
                }),
                buffers.params.as_entire_binding(),
                buffers.velocities.as_entire_binding(),
                buffers.forces.as_entire_binding(),
            ],
        );
        let timer = PassTimer::new(&ctx, 2 * BATCH);
        let timestamps_offset = (u64::from(count_stride) * u64::from(BATCH)).next_multiple_of(8);
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("brute stats staging"),
            size: timestamps_offset + u64::from(2 * BATCH) * 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.check()?;
        Ok(GpuBruteEngine {
            grid: dispatch.grid(),
            ctx,
            state: buffers,
            integrate,
            detect,
            detect_bind_group,
            counts,
            count_stride,
            timer,
            staging,
            timestamps_offset,
            recorded: 0,
            dem: params.response() == crate::sim::Response::Dem,
        })
    }

    /// The (x, y) workgroup grid each pass dispatches.
    pub fn grid(&self) -> (u32, u32) {
        self.grid
    }

    fn record_integrate(&self, encoder: &mut wgpu::CommandEncoder, timed_pass: Option<u32>) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("integrate"),
            timestamp_writes: self
                .timer
                .as_ref()
                .zip(timed_pass)
                .map(|(t, i)| t.writes(i)),
        });
        self.integrate.record(&mut pass, self.grid);
    }

    fn record_detect(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: u32,
        timed_pass: Option<u32>,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("brute detect"),
            timestamp_writes: self
                .timer
                .as_ref()
                .zip(timed_pass)
                .map(|(t, i)| t.writes(i)),
        });
        pass.set_pipeline(&self.detect);
        pass.set_bind_group(0, &self.detect_bind_group, &[slot * self.count_stride]);
        pass.dispatch_workgroups(self.grid.0, self.grid.1, 1);
    }

    /// One step: integrate then detect (`none`), or detect (forces) then
    /// integrate (`dem`), each pass with its timestamp slot if given.
    fn record_step(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: u32,
        t_integrate: Option<u32>,
        t_detect: Option<u32>,
    ) {
        if self.dem {
            self.record_detect(encoder, slot, t_detect);
            self.record_integrate(encoder, t_integrate);
        } else {
            self.record_integrate(encoder, t_integrate);
            self.record_detect(encoder, slot, t_detect);
        }
    }

    fn submit_and_wait(&self, encoder: wgpu::CommandEncoder) -> Result<Duration, Error> {
        let t0 = Instant::now();
        self.ctx.queue.submit([encoder.finish()]);
        self.ctx.wait()?;
        Ok(t0.elapsed())
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx.device.create_command_encoder(&Default::default())
    }

    /// Records `steps` ≤ [`BATCH`] steps, timed by timestamps where the
    /// device has them, and the copy of their counts and timestamps into
    /// the staging buffer that [`GpuBruteEngine::read_stats`] maps.
    fn record_batch(&self, encoder: &mut wgpu::CommandEncoder, steps: u32) {
        debug_assert!(steps <= BATCH);
        encoder.clear_buffer(&self.counts, 0, None);
        for s in 0..steps {
            let timed = self.timer.is_some();
            self.record_step(
                encoder,
                s,
                timed.then_some(2 * s),
                timed.then_some(2 * s + 1),
            );
        }
        self.record_stats_copy(encoder, steps);
    }

    fn record_stats_copy(&self, encoder: &mut wgpu::CommandEncoder, steps: u32) {
        let counts_bytes = u64::from(self.count_stride) * u64::from(steps);
        encoder.copy_buffer_to_buffer(&self.counts, 0, &self.staging, 0, counts_bytes);
        if let Some(timer) = &self.timer {
            timer.resolve(encoder, 2 * steps);
            timer.copy_to(encoder, 2 * steps, &self.staging, self.timestamps_offset);
        }
    }

    /// Maps the staging buffer (after the batch's submission) and returns
    /// the counts, with times from the timestamps or `wall` (one pair per
    /// step) or zero.
    fn read_stats(
        &self,
        steps: u32,
        wall: &[(Duration, Duration)],
    ) -> Result<Vec<StepStats>, Error> {
        let slice = self.staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.ctx.wait()?;
        rx.recv()
            .map_err(|_| Error::Gpu("stats mapping was dropped".into()))?
            .map_err(|e| Error::Gpu(format!("mapping the stats buffer failed: {e}")))?;
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("reading the stats buffer failed: {e}")))?
            .to_vec();
        self.staging.unmap();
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
        Ok((0..steps as usize)
            .map(|s| StepStats {
                colliding: u32::from_le_bytes(
                    bytes[s * stride..s * stride + 4]
                        .try_into()
                        .expect("4 bytes"),
                ),
                integrate: times[s].0,
                detect: times[s].1,
            })
            .collect())
    }

    /// Runs `steps` ≤ [`BATCH`] steps.
    fn run_batch(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        if self.timer.is_some() {
            // Everything in one submission; the timestamps time each pass.
            let mut encoder = self.encoder();
            self.record_batch(&mut encoder, steps);
            self.submit_and_wait(encoder)?;
            return self.read_stats(steps, &[]);
        }
        // No timestamps: submit each pass on its own and time the wait.
        let mut encoder = self.encoder();
        encoder.clear_buffer(&self.counts, 0, None);
        self.submit_and_wait(encoder)?;
        let mut wall = Vec::new();
        for s in 0..steps {
            let (mut a, mut b) = (self.encoder(), self.encoder());
            self.record_integrate(&mut a, None);
            self.record_detect(&mut b, s, None);
            // Each stage alone, in the step's order, timed by its wait.
            let (integrate, detect) = if self.dem {
                let d = self.submit_and_wait(b)?;
                (self.submit_and_wait(a)?, d)
            } else {
                let i = self.submit_and_wait(a)?;
                (i, self.submit_and_wait(b)?)
            };
            wall.push((integrate, detect));
        }
        let mut encoder = self.encoder();
        self.record_stats_copy(&mut encoder, steps);
        self.submit_and_wait(encoder)?;
        self.read_stats(steps, &wall)
    }
}

impl Engine for GpuBruteEngine {
    fn name(&self) -> &'static str {
        "gpu-brute"
    }

    fn device(&self) -> String {
        describe_adapter(&self.ctx.info)
    }

    fn timer(&self) -> TimerKind {
        if self.timer.is_some() {
            TimerKind::GpuTimestamps
        } else {
            TimerKind::WallClock
        }
    }

    fn len(&self) -> usize {
        self.state.len as usize
    }

    fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        let mut stats = Vec::with_capacity(steps as usize);
        let mut left = steps;
        while left > 0 {
            let b = left.min(BATCH);
            stats.extend(self.run_batch(b)?);
            left -= b;
        }
        Ok(stats)
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        self.state.download(&self.ctx)
    }

    fn gpu_state(&self) -> Option<&StateBuffers> {
        Some(&self.state)
    }

    fn record_steps(&mut self, encoder: &mut wgpu::CommandEncoder, steps: u32) -> bool {
        let steps = steps.min(BATCH);
        self.record_batch(encoder, steps);
        self.recorded = steps;
        true
    }

    fn recorded_stats(&mut self) -> Result<Vec<StepStats>, Error> {
        let steps = std::mem::take(&mut self.recorded);
        if steps == 0 {
            return Ok(Vec::new());
        }
        self.read_stats(steps, &[])
    }
}
