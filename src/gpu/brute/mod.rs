//! `gpu-brute`: the paper's parallel version. Integration and the ground
//! plane in one pass, then sphere–sphere detection of every pair, tiled
//! through workgroup memory (`detect.wgsl`).

use std::sync::Arc;

use super::batch::{BatchStats, COUNTER_BYTES, GpuStages};
use super::contact::GpuContactTables;
use super::integrate::IntegrateStage;
use super::pipeline::{
    bind_numbered, compute_pipeline_with, dynamic_storage_entry, storage_buffers, storage_entry,
    uniform_entry,
};
use super::split::{Array, Split};
use super::{Dispatch, GpuContext, StateBuffers};
use crate::Error;
use crate::sim::history::ContactHistory;
use crate::sim::{ParticleState, Physics, Response};

/// The detection stage's bindings (group 0 of `detect.wgsl`; group 2 is
/// the contact tables') under `split`.
fn detect_entries(split: Split) -> Vec<wgpu::BindGroupLayoutEntry> {
    split.expand(
        vec![
            uniform_entry(0),
            storage_entry(1, true),
            storage_entry(2, false),
            dynamic_storage_entry(3, COUNTER_BYTES),
            uniform_entry(4),
            storage_entry(5, true),
            storage_entry(6, false),
            storage_entry(8, true),
            storage_entry(9, false),
        ],
        &DETECT_ARRAYS.map(|a| a.binding),
    )
}

/// The per-sphere arrays of `detect.wgsl` (group 0).
const DETECT_ARRAYS: [Array; 6] = [
    Array::read("positions", 0, 1),
    Array::write("colours", 0, 2),
    Array::read("velocities", 0, 5),
    Array::write("forces", 0, 6),
    Array::read("omegas", 0, 8),
    Array::write("torques", 0, 9),
];

/// The detection module as the device gets it under `split`.
pub fn detect_source(split: Split) -> String {
    format!("{DETECT_SHADER}{}", split.wgsl(&DETECT_ARRAYS))
}

/// Storage buffers the engine's largest pipeline binds in its stage under
/// `split` (see [`super::check_storage_buffers`]).
pub fn storage_buffers_per_stage(split: Split) -> u32 {
    storage_buffers(&[&super::integrate::layout_entries(split)]).max(storage_buffers(&[
        &detect_entries(split),
        &super::contact::layout_entries(),
    ]))
}

pub const DETECT_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("../contact.wgsl"),
    "\n",
    include_str!("detect.wgsl")
);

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
    stats: BatchStats,
    /// `dem` response: detection (forces) runs before integration.
    dem: bool,
    /// Contact tables (stubs without history) and which copy is current.
    tables: GpuContactTables,
    current: usize,
}

impl GpuBruteEngine {
    /// Windows its contact tables are bound in (1 unless they outgrow one
    /// storage binding; see `gpu::contact`).
    pub fn table_windows(&self) -> usize {
        self.tables.windows.len()
    }

    /// Checks the device's limits, uploads `state` and builds the
    /// pipelines.
    pub fn new(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let limit = ctx.limits().max_compute_workgroups_per_dimension;
        Self::with_max_groups_per_dim(ctx, params.into(), state, limit)
    }

    /// As [`GpuBruteEngine::new`], with at most `max_per_dim` workgroups per
    /// dispatch dimension (capped at the device's limit). A small value
    /// forces the 2D dispatch that only millions of spheres need otherwise,
    /// so tests can check it on small N.
    pub fn with_max_groups_per_dim(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
        max_per_dim: u32,
    ) -> Result<Self, Error> {
        Self::build(ctx, params.into(), state, max_per_dim, None)
    }

    /// As [`GpuBruteEngine::new`], going on from `history` (original order).
    pub fn with_history(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let limit = ctx.limits().max_compute_workgroups_per_dimension;
        Self::build(ctx, params.into(), state, limit, history)
    }

    fn build(
        ctx: Arc<GpuContext>,
        params: Physics,
        state: &ParticleState,
        max_per_dim: u32,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let params = params.for_state(state);
        let n = super::check_engine(&ctx, &params, state)?;
        super::contact::check_table_limits(&ctx, &params)?;
        let split = Split::for_spheres(&ctx.limits(), n);
        super::check_storage_buffers(&ctx, "gpu-brute", storage_buffers_per_stage(split), split)?;
        let wg = params.workgroup_size;
        let max_per_dim = max_per_dim.min(ctx.limits().max_compute_workgroups_per_dimension);
        let dispatch = Dispatch::new(n, wg, max_per_dim)?;
        let buffers = StateBuffers::upload(&ctx, &params, &dispatch, state)?;
        let mut stats = BatchStats::new(&ctx);
        stats.contact_slots = params.contact_slots;
        let integrate =
            IntegrateStage::new(&ctx, &buffers, wg, params.response() == Response::Dem)?;
        let entries = detect_entries(split);
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("brute detect"),
                entries: &entries,
            });
        let tables = GpuContactTables::new(&ctx, n, &params, history)?;
        let table_entries = super::contact::layout_entries();
        let detect = compute_pipeline_with(
            &ctx,
            "brute detect",
            &detect_source(split),
            "detect",
            &[
                Some((&layout, &entries)),
                None,
                Some((&tables.layout, &table_entries)),
            ],
            wg,
        )?;
        let detect_bind_group = bind_numbered(&ctx, "brute detect", &layout, &entries, |b| {
            let (base, k) = Split::part_of(b);
            let array = match base {
                0 => return buffers.dispatch.as_entire_binding(),
                3 => return stats.counter_binding(),
                4 => return buffers.params.as_entire_binding(),
                1 => &buffers.positions,
                2 => &buffers.colours,
                5 => &buffers.velocities,
                6 => &buffers.forces,
                8 => &buffers.omegas,
                9 => &buffers.torques,
                _ => unreachable!("detect.wgsl has no binding {b}"),
            };
            split.part(array, k, n)
        });
        ctx.check()?;
        Ok(GpuBruteEngine {
            grid: dispatch.grid(),
            ctx,
            state: buffers,
            integrate,
            detect,
            detect_bind_group,
            stats,
            dem: params.response() == Response::Dem,
            tables,
            current: 0,
        })
    }

    /// The (x, y) workgroup grid each pass dispatches.
    pub fn grid(&self) -> (u32, u32) {
        self.grid
    }
}

impl GpuStages for GpuBruteEngine {
    fn engine_name(&self) -> &'static str {
        "gpu-brute"
    }

    fn current(&self) -> &StateBuffers {
        &self.state
    }

    fn read_parts(&self, history: bool) -> Vec<(&wgpu::Buffer, u64)> {
        let mut parts = self.state.parts().to_vec();
        if history {
            parts.extend(self.tables.parts(self.current));
        }
        parts
    }

    fn assemble_parts(
        &self,
        parts: Vec<Vec<u8>>,
        history: bool,
    ) -> (ParticleState, Option<ContactHistory>) {
        let mut bytes = parts.into_iter();
        let state = StateBuffers::state_from(&mut bytes);
        let tables = history.then(|| self.tables.history_from(&mut bytes));
        (state, tables)
    }

    fn download_history(&mut self) -> Result<ContactHistory, Error> {
        self.tables.download(&self.ctx, self.current)
    }

    fn ctx(&self) -> &GpuContext {
        &self.ctx
    }

    fn stats(&self) -> &BatchStats {
        &self.stats
    }

    fn stats_mut(&mut self) -> &mut BatchStats {
        &mut self.stats
    }

    fn record_integrate(&self, encoder: &mut wgpu::CommandEncoder, timed_pass: Option<u32>) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("integrate"),
            timestamp_writes: self.stats.writes(timed_pass),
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
            timestamp_writes: self.stats.writes(timed_pass),
        });
        pass.set_pipeline(&self.detect);
        pass.set_bind_group(0, &self.detect_bind_group, &[self.stats.offset(slot)]);
        // Once per window of contact tables (one, unless the tables outgrow
        // a storage binding); workgroups outside the window return at once.
        for group in &self.tables.groups[self.current] {
            pass.set_bind_group(2, group, &[]);
            pass.dispatch_workgroups(self.grid.0, self.grid.1, 1);
        }
    }

    fn detect_first(&self) -> bool {
        self.dem
    }

    fn after_step(&mut self) {
        if self.dem {
            self.current = 1 - self.current;
        }
    }
}
