//! `gpu-grid`: uniform-grid collision detection in compute shaders, with a
//! hashed grid (any domain), a counting sort by bucket through a parallel
//! prefix scan, and the particle data reordered by cell every step
//! (`grid.wgsl`, `scan.wgsl`). The state ping-pongs between two buffer sets;
//! `ids` tracks each slot's original sphere, so `read_state` returns the
//! original order.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::batch::{BatchStats, GpuStages};
use super::contact::GpuContactTables;
use super::integrate::IntegrateStage;
use super::pipeline::{compute_pipeline_with, dynamic_storage_entry, storage_entry, uniform_entry};
use super::{Dispatch, GpuContext, StateBuffers};
use crate::Error;
use crate::sim::contact::ContactHistory;
use crate::sim::{ParticleState, Response, SimParams};

pub const GRID_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("../contact.wgsl"),
    "\n",
    include_str!("grid.wgsl")
);
pub const SCAN_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("scan.wgsl")
);

/// The modules whose pipelines the engine builds, for
/// [`super::check_storage_buffers`].
pub const SHADERS_USED: &[&str] = &[super::integrate::SHADER, GRID_SHADER, SCAN_SHADER];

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
    pub _pad0: u32,
    pub _pad1: u32,
}

impl GridParams {
    /// The grid for spheres of largest radius `r_max` under `params`.
    pub fn new(r_max: f32, buckets: u32, params: &SimParams) -> Self {
        let edge = 2.0 * r_max;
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
            _pad0: 0,
            _pad1: 0,
        }
    }
}

/// Mirrors `ScanParams` in `scan.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ScanParams {
    n: u32,
    groups_x: u32,
    _pad0: u32,
    _pad1: u32,
}

/// One of the two state sets.
struct Set {
    state: StateBuffers,
    ids: wgpu::Buffer,
    integrate: IntegrateStage,
}

/// One level of the prefix scan.
struct ScanLevel {
    grid: (u32, u32),
    scan: wgpu::BindGroup,
    /// Adds the next level's scanned totals back (none on the top level).
    add: Option<wgpu::BindGroup>,
}

/// The GPU grid engine.
pub struct GpuGridEngine {
    ctx: Arc<GpuContext>,
    sets: [Set; 2],
    /// The set holding the current state.
    current: usize,
    grid: (u32, u32),
    bin: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    detect: wgpu::ComputePipeline,
    scan_blocks: wgpu::ComputePipeline,
    add_sums: wgpu::ComputePipeline,
    /// Group 0 reading set k and writing set 1 − k; group 1 the forces of
    /// set 1 − k and the step counter.
    groups: [(wgpu::BindGroup, wgpu::BindGroup); 2],
    counts: wgpu::Buffer,
    cursor: wgpu::Buffer,
    levels: Vec<ScanLevel>,
    buckets: u32,
    /// Keeps the scan's buffers alive.
    _scan_buffers: Vec<wgpu::Buffer>,
    stats: BatchStats,
    dem: bool,
    /// Contact tables, indexed by original id; copy `current` is the latest
    /// (they ping-pong with the sets).
    tables: GpuContactTables,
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
        params: SimParams,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let buckets = (state.len() as u32).next_power_of_two().max(256);
        Self::with_buckets(ctx, params, state, buckets)
    }

    /// As [`GpuGridEngine::new`] with `buckets` hash buckets (a power of
    /// two). Few buckets make many cells share one: slower, still correct,
    /// which is what tests use it to show.
    pub fn with_buckets(
        ctx: Arc<GpuContext>,
        params: SimParams,
        state: &ParticleState,
        buckets: u32,
    ) -> Result<Self, Error> {
        Self::build(ctx, params, state, buckets, None)
    }

    /// As [`GpuGridEngine::new`], going on from `history` (original order).
    pub fn with_history(
        ctx: Arc<GpuContext>,
        params: SimParams,
        state: &ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let buckets = (state.len() as u32).next_power_of_two().max(256);
        Self::build(ctx, params, state, buckets, history)
    }

    fn build(
        ctx: Arc<GpuContext>,
        params: SimParams,
        state: &ParticleState,
        buckets: u32,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        if !buckets.is_power_of_two() {
            return Err(Error::invalid(format!(
                "{buckets} buckets: a power of two is needed"
            )));
        }
        let n = super::check_engine(&ctx, &params, state)?;
        super::contact::check_table_limits(&ctx, n, &params)?;
        let wg = params.workgroup_size;
        let limits = ctx.limits();
        super::check_storage_buffers(&ctx, "gpu-grid", SHADERS_USED)?;
        let dispatch = Dispatch::new(n, wg, limits.max_compute_workgroups_per_dimension)?;
        let r_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
        let ids: Vec<u32> = (0..n).collect();
        let mut stats = BatchStats::new(&ctx);
        stats.contact_slots = params.contact_slots;
        let make_set = |label: &str| -> Result<Set, Error> {
            let buffers = StateBuffers::upload(&ctx, &params, &dispatch, state)?;
            let integrate = IntegrateStage::new(&ctx, &buffers, wg)?;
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
        let grid_params = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("grid params"),
                contents: bytemuck::bytes_of(&GridParams::new(r_max, buckets, &params)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bucket_of = u32_buffer(&ctx, "bucket of", u64::from(n), wgpu::BufferUsages::empty());
        let counts = u32_buffer(
            &ctx,
            "bucket counts",
            u64::from(buckets),
            wgpu::BufferUsages::COPY_DST,
        );
        let starts = u32_buffer(
            &ctx,
            "bucket starts",
            u64::from(buckets),
            wgpu::BufferUsages::empty(),
        );
        let cursor = u32_buffer(
            &ctx,
            "bucket cursors",
            u64::from(buckets),
            wgpu::BufferUsages::COPY_DST,
        );

        let mut g0: Vec<wgpu::BindGroupLayoutEntry> =
            vec![uniform_entry(0), uniform_entry(1), uniform_entry(2)];
        g0.extend((3..7).map(|b| storage_entry(b, true)));
        g0.extend((7..13).map(|b| storage_entry(b, false)));
        g0.push(storage_entry(13, true));
        g0.push(storage_entry(14, false));
        g0.push(storage_entry(15, true));
        g0.push(storage_entry(16, false));
        let layout0 = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("grid"),
                entries: &g0,
            });
        let layout1 = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("grid forces"),
                entries: &[
                    storage_entry(0, false),
                    dynamic_storage_entry(1, 4),
                    dynamic_storage_entry(2, 4),
                    storage_entry(3, false),
                ],
            });
        let tables = GpuContactTables::new(&ctx, n, &params, history)?;
        let layouts = [Some(&layout0), Some(&layout1), Some(&tables.layout)];
        let pipeline =
            |entry: &str| compute_pipeline_with(&ctx, "grid", GRID_SHADER, entry, &layouts, wg);
        let (bin, scatter, detect) = (pipeline("bin")?, pipeline("scatter")?, pipeline("detect")?);
        let bind = |layout: &wgpu::BindGroupLayout, resources: Vec<wgpu::BindingResource<'_>>| {
            let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
                .into_iter()
                .enumerate()
                .map(|(i, resource)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource,
                })
                .collect();
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("grid"),
                layout,
                entries: &entries,
            })
        };
        let groups = [0usize, 1].map(|k| {
            let (from, to) = (&sets[k], &sets[1 - k]);
            let g0 = bind(
                &layout0,
                vec![
                    from.state.dispatch.as_entire_binding(),
                    from.state.params.as_entire_binding(),
                    grid_params.as_entire_binding(),
                    from.state.positions.as_entire_binding(),
                    from.state.velocities.as_entire_binding(),
                    from.state.colours.as_entire_binding(),
                    from.ids.as_entire_binding(),
                    to.state.positions.as_entire_binding(),
                    to.state.velocities.as_entire_binding(),
                    to.state.colours.as_entire_binding(),
                    to.ids.as_entire_binding(),
                    bucket_of.as_entire_binding(),
                    counts.as_entire_binding(),
                    starts.as_entire_binding(),
                    cursor.as_entire_binding(),
                    from.state.omegas.as_entire_binding(),
                    to.state.omegas.as_entire_binding(),
                ],
            );
            let g1 = bind(
                &layout1,
                vec![
                    to.state.forces.as_entire_binding(),
                    stats.counter_binding(),
                    stats.counter_binding(),
                    to.state.torques.as_entire_binding(),
                ],
            );
            (g0, g1)
        });

        // The scan: level 0 reads the counts and writes the starts; each
        // further level scans the block totals of the one below.
        let scan_layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("scan"),
                entries: &[
                    uniform_entry(0),
                    storage_entry(1, true),
                    storage_entry(2, false),
                    storage_entry(3, false),
                ],
            });
        let scan_blocks = compute_pipeline_with(
            &ctx,
            "scan",
            SCAN_SHADER,
            "scan_blocks",
            &[Some(&scan_layout)],
            256,
        )?;
        let add_sums = compute_pipeline_with(
            &ctx,
            "scan",
            SCAN_SHADER,
            "add_sums",
            &[Some(&scan_layout)],
            256,
        )?;
        let max_dim = limits.max_compute_workgroups_per_dimension;
        let mut spec: Vec<(u32, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer)> =
            Vec::new(); // n, params, in, out, sums
        let (mut len, mut input, mut output) = (buckets, counts.clone(), starts.clone());
        loop {
            let blocks = len.div_ceil(256);
            let d = Dispatch::new(blocks, 1, max_dim)?;
            let sp = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("scan params"),
                    contents: bytemuck::bytes_of(&ScanParams {
                        n: len,
                        groups_x: d.groups_x,
                        _pad0: 0,
                        _pad1: 0,
                    }),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let sums = u32_buffer(
                &ctx,
                "scan totals",
                u64::from(blocks),
                wgpu::BufferUsages::empty(),
            );
            spec.push((len, sp, input.clone(), output.clone(), sums.clone()));
            if blocks == 1 {
                break;
            }
            input = sums;
            output = u32_buffer(
                &ctx,
                "scanned totals",
                u64::from(blocks),
                wgpu::BufferUsages::empty(),
            );
            len = blocks;
        }
        let levels: Vec<ScanLevel> = (0..spec.len())
            .map(|l| {
                let (len, sp, input, output, sums) = &spec[l];
                let d = Dispatch::new(len.div_ceil(256), 1, max_dim).expect("checked above");
                let scan = bind(
                    &scan_layout,
                    vec![
                        sp.as_entire_binding(),
                        input.as_entire_binding(),
                        output.as_entire_binding(),
                        sums.as_entire_binding(),
                    ],
                );
                let add = spec.get(l + 1).map(|above| {
                    bind(
                        &scan_layout,
                        vec![
                            sp.as_entire_binding(),
                            above.3.as_entire_binding(),
                            output.as_entire_binding(),
                            sums.as_entire_binding(),
                        ],
                    )
                });
                ScanLevel {
                    grid: d.grid(),
                    scan,
                    add,
                }
            })
            .collect();
        let mut keep: Vec<wgpu::Buffer> = vec![grid_params, bucket_of, starts];
        for (_, sp, i, o, s) in spec {
            keep.extend([sp, i, o, s]);
        }
        ctx.check()?;
        Ok(GpuGridEngine {
            grid: dispatch.grid(),
            ctx,
            sets,
            current: 0,
            bin,
            scatter,
            detect,
            scan_blocks,
            add_sums,
            groups,
            counts,
            cursor,
            levels,
            buckets,
            _scan_buffers: keep,
            stats,
            dem: params.response() == Response::Dem,
            tables,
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

    fn download(&mut self) -> Result<ParticleState, Error> {
        let set = &self.sets[self.current];
        let (sorted, extra) = set
            .state
            .download_with(&self.ctx, &[(&set.ids, u64::from(set.state.len) * 4)])?;
        let ids: Vec<u32> = bytemuck::pod_collect_to_vec(&extra[0]);
        Ok(sorted.scattered(&ids))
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
        let (g0, g1) = &self.groups[self.current];
        let offset = [self.stats.offset(slot), self.stats.status_offset(slot)];
        let (x, y) = self.grid;
        pass.set_pipeline(&self.bin);
        pass.set_bind_group(0, g0, &[]);
        pass.set_bind_group(1, g1, &offset);
        pass.set_bind_group(2, &self.tables.groups[self.current][0], &[]);
        pass.dispatch_workgroups(x, y, 1);
        for level in &self.levels {
            pass.set_pipeline(&self.scan_blocks);
            pass.set_bind_group(0, &level.scan, &[]);
            pass.dispatch_workgroups(level.grid.0, level.grid.1, 1);
        }
        for level in self.levels.iter().rev() {
            if let Some(add) = &level.add {
                pass.set_pipeline(&self.add_sums);
                pass.set_bind_group(0, add, &[]);
                pass.dispatch_workgroups(level.grid.0, level.grid.1, 1);
            }
        }
        pass.set_pipeline(&self.scatter);
        pass.set_bind_group(0, g0, &[]);
        pass.set_bind_group(1, g1, &offset);
        pass.set_bind_group(2, &self.tables.groups[self.current][0], &[]);
        pass.dispatch_workgroups(x, y, 1);
        // Detection once per window of contact tables (one, unless the
        // tables outgrow a storage binding).
        pass.set_pipeline(&self.detect);
        for group in &self.tables.groups[self.current] {
            pass.set_bind_group(2, group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
    }

    fn detect_first(&self) -> bool {
        self.dem
    }

    fn after_step(&mut self) {
        self.current = 1 - self.current;
    }
}
