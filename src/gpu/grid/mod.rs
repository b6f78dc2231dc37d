//! `gpu-grid`: uniform-grid collision detection in compute shaders, with a
//! hashed grid (any domain), a counting sort by bucket through a parallel
//! prefix scan, and the particle data reordered by cell every step
//! (`grid.wgsl`, `scan.wgsl`). The state ping-pongs between two buffer sets;
//! `ids` tracks each slot's original sphere, so `read_state` returns the
//! original order.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

mod ghost;

pub use ghost::{GHOST_SHADER, GhostParams};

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

/// The passes of a step in `grid.wgsl`, each its own entry point with a
/// pipeline layout of only the bindings it uses (so that none binds more
/// storage buffers than a browser allows).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pass {
    Bin,
    Place,
    Move,
    DetectNone,
    DetectDem,
}

impl Pass {
    const ALL: [Pass; 5] = [
        Pass::Bin,
        Pass::Place,
        Pass::Move,
        Pass::DetectNone,
        Pass::DetectDem,
    ];

    /// The passes of a step under `dem` or `none`, in order (the
    /// engine builds only these).
    fn step(dem: bool) -> [Pass; 4] {
        let detect = if dem {
            Pass::DetectDem
        } else {
            Pass::DetectNone
        };
        [Pass::Bin, Pass::Place, Pass::Move, detect]
    }

    fn entry_point(self) -> &'static str {
        match self {
            Pass::Bin => "bin",
            Pass::Place => "place",
            Pass::Move => "move_state",
            Pass::DetectNone => "detect_none",
            Pass::DetectDem => "detect_dem",
        }
    }

    /// The group-0 bindings of `grid.wgsl` the entry point uses: 0–2 the
    /// uniforms, 3–6 and 15 the current set, 7–10 and 16 the sorted set,
    /// 11 the keys, 12–14 the buckets' counts, starts and cursors.
    fn bindings(self) -> &'static [u32] {
        match self {
            Pass::Bin => &[0, 1, 2, 3, 11, 12],
            Pass::Place => &[0, 5, 6, 9, 10, 11, 13, 14],
            Pass::Move => &[0, 1, 3, 4, 7, 8, 11, 15, 16],
            Pass::DetectNone => &[0, 1, 2, 7, 8, 9, 10, 13, 16],
            Pass::DetectDem => &[0, 1, 2, 7, 8, 10, 13, 16],
        }
    }

    /// Group 0's layout under `split` (the `vec4` arrays' parts after
    /// each).
    fn group0(self, split: Split) -> Vec<wgpu::BindGroupLayoutEntry> {
        let entries = self
            .bindings()
            .iter()
            .map(|&b| match b {
                0..=2 => uniform_entry(b),
                3..=6 | 13 | 15 => storage_entry(b, true),
                _ => storage_entry(b, false),
            })
            .collect();
        split.expand(entries, &ARRAYS_GROUP0)
    }

    /// Group 1: the detection passes' outputs (forces, counters, torques;
    /// `none` only the counters). Group 2, the contact tables, is
    /// [`super::contact::layout_entries`].
    fn group1(self, split: Split) -> Vec<wgpu::BindGroupLayoutEntry> {
        let entries = match self {
            Pass::DetectDem => vec![
                storage_entry(0, false),
                dynamic_storage_entry(1, COUNTER_BYTES),
                storage_entry(3, false),
            ],
            Pass::DetectNone => vec![dynamic_storage_entry(1, COUNTER_BYTES)],
            _ => Vec::new(),
        };
        split.expand(entries, &[0, 3])
    }

    fn detects(self) -> bool {
        matches!(self, Pass::DetectNone | Pass::DetectDem)
    }
}

/// The `vec4` arrays of `grid.wgsl`: group 0's current and sorted sets,
/// group 1's forces and torques.
const ARRAYS: [Array; 10] = [
    Array::read("positions", 0, 3),
    Array::read("velocities", 0, 4),
    Array::read("colours", 0, 5),
    Array::write("sorted_positions", 0, 7),
    Array::write("sorted_velocities", 0, 8),
    Array::write("sorted_colours", 0, 9),
    Array::read("omegas", 0, 15),
    Array::write("sorted_omegas", 0, 16),
    Array::write("forces", 1, 0),
    Array::write("torques", 1, 3),
];

/// Group 0's bindings among [`ARRAYS`].
const ARRAYS_GROUP0: [u32; 8] = [3, 4, 5, 7, 8, 9, 15, 16];

/// The grid module as the device gets it under `split`.
pub fn grid_source(split: Split) -> String {
    format!("{GRID_SHADER}{}", split.wgsl(&ARRAYS))
}

/// Storage buffers the engine's largest pipeline binds in its stage under
/// `split` (see [`super::check_storage_buffers`]).
pub fn storage_buffers_per_stage(split: Split) -> u32 {
    let tables = super::contact::layout_entries();
    Pass::ALL
        .iter()
        .map(|p| {
            let (g0, g1) = (p.group0(split), p.group1(split));
            if p.detects() {
                storage_buffers(&[&g0, &g1, &tables])
            } else {
                storage_buffers(&[&g0])
            }
        })
        .chain([
            storage_buffers(&[&super::integrate::layout_entries(split)]),
            storage_buffers(&[&scan_entries()]),
        ])
        .max()
        .unwrap_or(0)
}

fn scan_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![
        uniform_entry(0),
        storage_entry(1, true),
        storage_entry(2, false),
        storage_entry(3, false),
    ]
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
            owned: u32::MAX,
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
    /// One pipeline per pass of [`Pass::step`], in its order.
    passes: Vec<wgpu::ComputePipeline>,
    scan_blocks: wgpu::ComputePipeline,
    add_sums: wgpu::ComputePipeline,
    /// Per set k, each pass's group 0 reading set k and writing set 1 − k.
    groups: [Vec<wgpu::BindGroup>; 2],
    /// Group 1 of the detection pass per set k: the counters and, under
    /// `dem`, the forces and torques of set 1 − k.
    outputs: Vec<wgpu::BindGroup>,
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
    /// The grid's uniforms and their values.
    grid_params: wgpu::Buffer,
    grid_values: GridParams,
    /// The ghost exchange, when this engine is one process's part of a
    /// distributed run.
    ghosts: Option<ghost::GhostStage>,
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
        params: SimParams,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let buckets = default_buckets(&ctx, state.len());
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
        let buckets = default_buckets(&ctx, state.len());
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
        super::contact::check_table_limits(&ctx, &params)?;
        let wg = params.workgroup_size;
        let limits = ctx.limits();
        let split = Split::for_spheres(&limits, n);
        super::check_storage_buffers(&ctx, "gpu-grid", storage_buffers_per_stage(split), split)?;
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
        let mut passes = Vec::new();
        let mut groups: [Vec<wgpu::BindGroup>; 2] = [Vec::new(), Vec::new()];
        let mut outputs = Vec::new();
        let dem = params.response() == Response::Dem;
        let source = grid_source(split);
        let table_entries = super::contact::layout_entries();
        for pass in Pass::step(dem) {
            let label = pass.entry_point();
            let (e0, e1) = (pass.group0(split), pass.group1(split));
            let l0 = layout(label, &e0);
            let l1 = layout(label, &e1);
            let layouts = if pass.detects() {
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
                    let (base, k) = Split::part_of(b);
                    let array = match base {
                        0 => return from.state.dispatch.as_entire_binding(),
                        1 => return from.state.params.as_entire_binding(),
                        2 => return grid_params.as_entire_binding(),
                        6 => return from.ids.as_entire_binding(),
                        10 => return to.ids.as_entire_binding(),
                        11 => return key.as_entire_binding(),
                        12 => return counts.as_entire_binding(),
                        13 => return starts.as_entire_binding(),
                        14 => return cursor.as_entire_binding(),
                        3 => &from.state.positions,
                        4 => &from.state.velocities,
                        5 => &from.state.colours,
                        7 => &to.state.positions,
                        8 => &to.state.velocities,
                        9 => &to.state.colours,
                        15 => &from.state.omegas,
                        16 => &to.state.omegas,
                        _ => unreachable!("grid.wgsl has no group-0 binding {b}"),
                    };
                    split.part(array, k, n)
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

        // The scan: level 0 reads the counts and writes the starts; each
        // further level scans the block totals of the one below.
        let scan_entries = scan_entries();
        let scan_layout = layout("scan", &scan_entries);
        let scan_blocks = compute_pipeline_with(
            &ctx,
            "scan",
            SCAN_SHADER,
            "scan_blocks",
            &[Some((&scan_layout, &scan_entries))],
            256,
        )?;
        let add_sums = compute_pipeline_with(
            &ctx,
            "scan",
            SCAN_SHADER,
            "add_sums",
            &[Some((&scan_layout, &scan_entries))],
            256,
        )?;
        let max_dim = limits.max_compute_workgroups_per_dimension;
        let mut spec: Vec<(u32, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer)> =
            Vec::new(); // n, params, in, out, sums
        let (mut len, mut input, mut output) = (buckets + 1, counts.clone(), starts.clone());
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
        let mut keep: Vec<wgpu::Buffer> = vec![key, starts];
        for (_, sp, i, o, s) in spec {
            keep.extend([sp, i, o, s]);
        }
        ctx.check()?;
        Ok(GpuGridEngine {
            grid: dispatch.grid(),
            ctx,
            sets,
            current: 0,
            passes,
            scan_blocks,
            add_sums,
            groups,
            outputs,
            counts,
            cursor,
            levels,
            buckets,
            _scan_buffers: keep,
            stats,
            dem,
            tables,
            grid_params,
            grid_values,
            ghosts: None,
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
        for group in windows {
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
