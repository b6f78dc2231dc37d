//! `gpu-grid`: uniform-grid collision detection in compute shaders, with a
//! hashed grid (any domain), a counting sort by bucket through a parallel
//! prefix scan, and the particle data reordered by cell every step
//! (`grid.wgsl`, `scan.wgsl`). The state ping-pongs between two buffer sets;
//! `ids` tracks each slot's original sphere, so `read_state` returns the
//! original order.
//!
//! Here: the engine, its buffers and how a step is recorded; `passes.rs`
//! the passes of a step and what each binds, `scan.rs` the prefix scan,
//! `walls.rs` the walls of any shape (`[[walls]]`), `ghost.rs` a
//! distributed run's ghost exchange.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

mod ghost;
mod passes;
mod scan;
pub mod walls;

pub use ghost::{GHOST_SHADER, GhostParams};
pub use scan::{PrefixScan, SCAN_SHADER};

use passes::{ARRAYS, GridBuffers, Pass, group0_resource};

use super::batch::{BatchStats, GpuStages};
use super::contact::GpuContactTables;
use super::integrate::IntegrateStage;
use super::pipeline::{bind_numbered, compute_pipeline_with, storage_buffers};
use super::split::Split;
use super::{Dispatch, GpuContext, StateBuffers};
use crate::Error;
use crate::sim::history::ContactHistory;
use crate::sim::{ParticleState, Physics, Response, SimParams};

pub const GRID_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("../contact.wgsl"),
    "\n",
    include_str!("walls.wgsl"),
    "\n",
    include_str!("grid.wgsl")
);

/// The grid module as the device gets it under `split`, for a run without
/// mesh walls.
pub fn grid_source(split: Split) -> String {
    grid_source_with(split, false)
}

/// The grid module under `split`, with the mesh walls' query when `meshes`
/// (`walls_mesh.wgsl`, which binds one more storage buffer).
pub fn grid_source_with(split: Split, meshes: bool) -> String {
    let mesh = if meshes {
        include_str!("walls_mesh.wgsl")
    } else {
        include_str!("walls_no_mesh.wgsl")
    };
    format!("{GRID_SHADER}\n{mesh}{}", split.wgsl(&ARRAYS))
}

/// Storage buffers the engine's largest pipeline binds in its stage under
/// `split` (see [`super::check_storage_buffers`]).
pub fn storage_buffers_per_stage(split: Split) -> u32 {
    let tables = super::contact::layout_entries();
    Pass::ALL
        .iter()
        .map(|p| {
            let (g0, g1) = (p.group0(split), p.group1(split, walls::counter_bytes(0)));
            if p.detects() {
                storage_buffers(&[&g0, &g1, &tables])
            } else {
                storage_buffers(&[&g0])
            }
        })
        .chain([
            storage_buffers(&[&super::integrate::layout_entries(split)]),
            storage_buffers(&[&PrefixScan::layout_entries()]),
        ])
        .max()
        .unwrap_or(0)
}

/// Mirrors `GridParams` in `grid.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GridParams {
    /// Cell edges along x, y, z: the largest diameter, or along a periodic
    /// axis the period divided into whole cells of at least that.
    pub cell: [f32; 3],
    pub buckets: u32,
    /// Cells along x and z when that axis is periodic, else 0.
    pub wrap_x: u32,
    pub wrap_z: u32,
    /// Spheres with an original index below it count as colliding (all
    /// but a distributed run's ghosts: `u32::MAX` unless
    /// [`GpuGridEngine::set_ghosts`] says otherwise).
    pub owned: u32,
    pub _pad1: u32,
}

impl GridParams {
    /// The grid for spheres of largest radius `r_max` under `params`:
    /// cells of a largest diameter and the cohesion reach.
    pub fn new(r_max: f32, buckets: u32, params: &SimParams) -> Self {
        let edge = 2.0 * r_max + params.cohesion_reach;
        let mut cell = [edge; 3];
        let mut wraps = [0u32; 2];
        for (k, axis) in [0usize, 2].into_iter().enumerate() {
            if let Some(l) = params.period_of(axis) {
                let cells = ((l / edge).floor() as u32).max(1);
                cell[axis] = l / cells as f32;
                wraps[k] = cells;
            }
        }
        GridParams {
            cell,
            buckets,
            wrap_x: wraps[0],
            wrap_z: wraps[1],
            owned: u32::MAX,
            _pad1: 0,
        }
    }
}

/// One of the two state sets.
struct Set {
    state: StateBuffers,
    ids: wgpu::Buffer,
    integrate: IntegrateStage,
}

/// The GPU grid engine.
pub struct GpuGridEngine {
    ctx: Arc<GpuContext>,
    sets: [Set; 2],
    /// The set holding the current state.
    current: usize,
    grid: (u32, u32),
    /// One pipeline per pass of [`Pass::step`], in its order.
    passes: Vec<wgpu::ComputePipeline>,
    /// Bucket counts into bucket starts.
    scan: PrefixScan,
    /// Per set k, each pass's group 0 reading set k and writing set 1 − k.
    groups: [Vec<wgpu::BindGroup>; 2],
    /// Group 1 of the detection pass per set k: the counters and, under
    /// `dem`, the forces and torques of set 1 − k.
    outputs: Vec<wgpu::BindGroup>,
    counts: wgpu::Buffer,
    cursor: wgpu::Buffer,
    buckets: u32,
    /// Keeps the sort keys and bucket starts alive.
    _buffers: [wgpu::Buffer; 2],
    stats: BatchStats,
    dem: bool,
    /// Contact tables, indexed by original id; copy `current` is the latest
    /// (they ping-pong with the sets).
    tables: GpuContactTables,
    /// The grid's uniforms and their values.
    grid_params: wgpu::Buffer,
    grid_values: GridParams,
    /// The ghost exchange, when this engine is one process's part of a
    /// distributed run.
    ghosts: Option<ghost::GhostStage>,
    /// The walls' uniforms and servo pass (bound, with no walls, as an
    /// empty set).
    walls: walls::GpuWalls,
}

/// Hash buckets for `n` spheres: the power of two at or above N (at least
/// 256), fewer where N + 1 counts would not fit one storage binding (more
/// cells then share a bucket: slower, as correct).
fn default_buckets(ctx: &GpuContext, n: usize) -> u32 {
    let fit = (ctx.max_storage_bytes() / 4).saturating_sub(1).max(256);
    let below = 1u64 << (63 - fit.leading_zeros());
    (n as u64).next_power_of_two().clamp(256, below) as u32
}

fn u32_buffer(ctx: &GpuContext, label: &str, len: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: len.max(1) * 4,
        usage: wgpu::BufferUsages::STORAGE | extra,
        mapped_at_creation: false,
    })
}

impl GpuGridEngine {
    /// Windows its contact tables are bound in (1 unless they outgrow one
    /// storage binding; see `gpu::contact`).
    pub fn table_windows(&self) -> usize {
        self.tables.windows.len()
    }

    pub fn new(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let buckets = default_buckets(&ctx, state.len());
        Self::with_buckets(ctx, params.into(), state, buckets)
    }

    /// As [`GpuGridEngine::new`] with `buckets` hash buckets (a power of
    /// two). Few buckets make many cells share one: slower, still correct,
    /// which is what tests use it to show.
    pub fn with_buckets(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
        buckets: u32,
    ) -> Result<Self, Error> {
        Self::build(ctx, params.into(), state, buckets, None)
    }

    /// As [`GpuGridEngine::new`], going on from `history` (original order).
    pub fn with_history(
        ctx: Arc<GpuContext>,
        params: impl Into<Physics>,
        state: &ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let buckets = default_buckets(&ctx, state.len());
        Self::build(ctx, params.into(), state, buckets, history)
    }

    fn build(
        ctx: Arc<GpuContext>,
        params: Physics,
        state: &ParticleState,
        buckets: u32,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        if !buckets.is_power_of_two() {
            return Err(Error::invalid(format!(
                "{buckets} buckets: a power of two is needed"
            )));
        }
        let params = params.for_state(state);
        let n = super::check_engine(&ctx, &params, state)?;
        super::contact::check_table_limits(&ctx, &params)?;
        let wg = params.workgroup_size;
        let limits = ctx.limits();
        let split = Split::for_spheres(&limits, n);
        super::check_storage_buffers(&ctx, "gpu-grid", storage_buffers_per_stage(split), split)?;
        let dispatch = Dispatch::new(n, wg, limits.max_compute_workgroups_per_dimension)?;
        let r_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
        let ids: Vec<u32> = (0..n).collect();
        let readout = walls::LoadReadout::new(&params, state);
        let mut stats = BatchStats::with_counters(
            &ctx,
            walls::counter_bytes(params.walls.len()),
            (!params.walls.is_empty()).then_some(readout),
        );
        stats.contact_slots = params.contact_slots;
        let dem = params.response() == Response::Dem;
        let make_set = |label: &str| -> Result<Set, Error> {
            let buffers = StateBuffers::upload(&ctx, &params, &dispatch, state)?;
            let integrate = IntegrateStage::new(&ctx, &buffers, wg, dem)?;
            let ids = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(&ids),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                });
            Ok(Set {
                state: buffers,
                ids,
                integrate,
            })
        };
        let sets = [make_set("ids a")?, make_set("ids b")?];
        let grid_values = GridParams::new(r_max, buckets, &params);
        let grid_params = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("grid params"),
                contents: bytemuck::bytes_of(&grid_values),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        let key = u32_buffer(&ctx, "sort keys", u64::from(n), wgpu::BufferUsages::empty());
        // One more count and start than buckets: the last count stays 0, so
        // the last start is N, the end of the last bucket.
        let counts = u32_buffer(
            &ctx,
            "bucket counts",
            u64::from(buckets) + 1,
            wgpu::BufferUsages::COPY_DST,
        );
        let starts = u32_buffer(
            &ctx,
            "bucket starts",
            u64::from(buckets) + 1,
            wgpu::BufferUsages::empty(),
        );
        let cursor = u32_buffer(
            &ctx,
            "bucket cursors",
            u64::from(buckets),
            wgpu::BufferUsages::COPY_DST,
        );
        let tables = GpuContactTables::new(&ctx, n, &params, history)?;
        let layout = |label: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
            ctx.device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries,
                })
        };
        let grid = GridBuffers {
            params: &grid_params,
            key: &key,
            counts: &counts,
            starts: &starts,
            cursor: &cursor,
        };
        let mut passes = Vec::new();
        let mut groups: [Vec<wgpu::BindGroup>; 2] = [Vec::new(), Vec::new()];
        let mut outputs = Vec::new();
        let meshes = params.walls.meshes();
        if meshes {
            super::check_storage_buffers(
                &ctx,
                "gpu-grid with mesh walls",
                storage_buffers_per_stage(split) + 1,
                split,
            )?;
        }
        let source = grid_source_with(split, meshes);
        let table_entries = super::contact::layout_entries();
        let counter_bytes = stats.counter_bytes();
        let gpu_walls = walls::GpuWalls::new(
            &ctx,
            &params,
            state,
            stats.counter_binding(),
            counter_bytes,
            &source,
            super::batch::BATCH,
        )?;
        let wall_entries = walls::layout_entries(meshes);
        for pass in Pass::step(dem) {
            let label = pass.entry_point();
            let (e0, e1) = (pass.group0(split), pass.group1(split, counter_bytes));
            let l0 = layout(label, &e0);
            let l1 = layout(label, &e1);
            let layouts = if pass == Pass::DetectDem {
                vec![
                    Some((&l0, &e0[..])),
                    Some((&l1, &e1[..])),
                    Some((&tables.layout, &table_entries[..])),
                    Some((&gpu_walls.layout, &wall_entries[..])),
                ]
            } else if pass.detects() {
                vec![
                    Some((&l0, &e0[..])),
                    Some((&l1, &e1[..])),
                    Some((&tables.layout, &table_entries[..])),
                ]
            } else {
                vec![Some((&l0, &e0[..]))]
            };
            passes.push(compute_pipeline_with(
                &ctx, label, &source, label, &layouts, wg,
            )?);
            for (k, bound) in groups.iter_mut().enumerate() {
                let (from, to) = (&sets[k], &sets[1 - k]);
                bound.push(bind_numbered(&ctx, label, &l0, &e0, |b| {
                    group0_resource(b, from, to, &grid, split, n)
                }));
                if pass.detects() {
                    outputs.push(bind_numbered(&ctx, label, &l1, &e1, |b| {
                        let (base, k) = Split::part_of(b);
                        match base {
                            0 => split.part(&to.state.forces, k, n),
                            1 => stats.counter_binding(),
                            3 => split.part(&to.state.torques, k, n),
                            _ => unreachable!("grid.wgsl has no group-1 binding {b}"),
                        }
                    }));
                }
            }
        }
        // One more element than buckets: the last count stays 0, so the
        // last start is N.
        let scan = PrefixScan::new(&ctx, &counts, &starts, buckets + 1)?;
        ctx.check()?;
        Ok(GpuGridEngine {
            grid: dispatch.grid(),
            ctx,
            sets,
            current: 0,
            passes,
            scan,
            groups,
            outputs,
            counts,
            cursor,
            buckets,
            _buffers: [key, starts],
            stats,
            dem,
            tables,
            grid_params,
            grid_values,
            ghosts: None,
            walls: gpu_walls,
        })
    }

    /// Buckets of the hashed grid (a power of two, at least N).
    pub fn buckets(&self) -> u32 {
        self.buckets
    }
}

impl GpuStages for GpuGridEngine {
    fn engine_name(&self) -> &'static str {
        "gpu-grid"
    }

    fn current(&self) -> &StateBuffers {
        &self.sets[self.current].state
    }

    fn read_parts(&self, history: bool) -> Vec<(&wgpu::Buffer, u64)> {
        let set = &self.sets[self.current];
        let mut parts = set.state.parts().to_vec();
        parts.push((&set.ids, u64::from(set.state.len) * 4));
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
        let sorted = StateBuffers::state_from(&mut bytes);
        let ids: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes.next().unwrap_or_default());
        let tables = history.then(|| self.tables.history_from(&mut bytes));
        (sorted.scattered(&ids), tables)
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
        // `none` integrates the current set before detection; `dem` the
        // sorted set detection just filled.
        let set = if self.dem {
            1 - self.current
        } else {
            self.current
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("integrate"),
            timestamp_writes: self.stats.writes(timed_pass),
        });
        self.sets[set].integrate.record(&mut pass, self.grid);
    }

    fn record_detect(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: u32,
        timed_pass: Option<u32>,
    ) {
        encoder.clear_buffer(&self.counts, 0, None);
        encoder.clear_buffer(&self.cursor, 0, None);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("grid detect"),
            timestamp_writes: self.stats.writes(timed_pass),
        });
        let groups = &self.groups[self.current];
        // Pass `i` of `Pass::step`.
        let run = |pass: &mut wgpu::ComputePass<'_>, i: usize| {
            pass.set_pipeline(&self.passes[i]);
            pass.set_bind_group(0, &groups[i], &[]);
        };
        let (x, y) = self.grid;
        run(&mut pass, 0);
        pass.dispatch_workgroups(x, y, 1);
        self.scan.record(&mut pass);
        for sort in [1, 2] {
            run(&mut pass, sort);
            pass.dispatch_workgroups(x, y, 1);
        }
        run(&mut pass, 3);
        pass.set_bind_group(1, &self.outputs[self.current], &[self.stats.offset(slot)]);
        // `dem`: once per window of contact tables (one, unless the tables
        // outgrow a storage binding); `none` needs no tables.
        let tables = &self.tables.groups[self.current];
        let windows = if self.dem { &tables[..] } else { &tables[..1] };
        if self.dem {
            pass.set_bind_group(3, &self.walls.group, &[self.walls.offset(slot)]);
        }
        for group in windows {
            pass.set_bind_group(2, group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        drop(pass);
        self.walls
            .record_servo(encoder, slot, self.stats.offset(slot));
    }

    fn prepare_batch(&mut self, steps: u32) {
        self.walls.prepare(&self.ctx, steps);
    }

    fn servos(&self) -> Option<crate::sim::geometry::Servos> {
        self.walls.servos(&self.stats.servo_words)
    }

    fn detect_first(&self) -> bool {
        self.dem
    }

    fn after_step(&mut self) {
        self.current = 1 - self.current;
    }
}
