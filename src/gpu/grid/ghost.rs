//! The ghost exchange of a `gpu-grid` engine that is one process's part of
//! a distributed run (`dist`): its first `owned` spheres (original order)
//! are its own, the rest ghosts of its neighbours' spheres. After each step
//! `ghost.wgsl` finds every sphere's slot in the freshly sorted state,
//! raises a flag when an own sphere has moved half the skin since the
//! ghosts were chosen, and gathers the rows the neighbours hold as ghosts;
//! those come back to the host in one read (surface-sized, never the whole
//! state), and the ghosts' new rows from their owners go up in one write
//! and a scatter pass. Detection counts only own spheres as colliding
//! (`GridParams::owned`).

use glam::Vec4;
use wgpu::util::DeviceExt;

use super::super::pipeline::{bind_numbered, compute_pipeline_with, storage_entry, uniform_entry};
use super::super::{Dispatch, GpuContext};
use super::{GpuGridEngine, GridParams};
use crate::Error;

pub const GHOST_SHADER: &str = include_str!("ghost.wgsl");

/// Invocations per workgroup of the ghost passes.
const WG: u32 = 64;

/// Mirrors `GhostParams` in `ghost.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GhostParams {
    /// Spheres held (own and ghosts), and the own ones.
    pub n: u32,
    pub owned: u32,
    /// Rows gathered for the neighbours.
    pub sends: u32,
    /// Workgroups per row of the dispatch grid.
    pub groups_x: u32,
    /// (Half the skin)².
    pub limit: f32,
    pub _pad: [u32; 3],
}

/// The passes of `ghost.wgsl` and the bindings each uses.
const PASSES: [(&str, &[u32]); 3] = [
    ("index", &[0, 1, 2, 5, 6, 10]),
    ("gather", &[0, 2, 3, 4, 5, 7, 8]),
    ("scatter", &[0, 2, 3, 4, 5, 9]),
];

/// What [`GpuGridEngine::set_ghosts`] adds to the engine.
pub(super) struct GhostStage {
    pipelines: Vec<wgpu::ComputePipeline>,
    /// Per state set, each pass's bind group.
    groups: [Vec<wgpu::BindGroup>; 2],
    grid: (u32, u32),
    owned: usize,
    n: usize,
    /// Rows per neighbour, in the order of the sends given.
    segments: Vec<usize>,
    ghost_rows: wgpu::Buffer,
    packed: wgpu::Buffer,
    moved: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// The last step's gathered rows and flag, and the ghosts' rows on
    /// their way up.
    rows: Vec<Vec4>,
    moved_far: bool,
    incoming: Vec<Vec4>,
    _keep: Vec<wgpu::Buffer>,
}

fn storage(ctx: &GpuContext, label: &str, bytes: &[u8], extra: wgpu::BufferUsages) -> wgpu::Buffer {
    let contents: Vec<u8> = if bytes.is_empty() {
        vec![0; 16]
    } else {
        bytes.to_vec()
    };
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: &contents,
            usage: wgpu::BufferUsages::STORAGE | extra,
        })
}

impl GpuGridEngine {
    /// Makes this engine one process's part of a distributed run: spheres
    /// `0..owned` (original order) its own, the rest ghosts; `sends` per
    /// neighbour the own spheres it holds as ghosts; `skin` the run's
    /// Verlet skin (a rebuild is due once an own sphere has moved half of
    /// it from `anchors`, the positions in original order the engine was
    /// just built from, so nothing is read back). Needs the state in one
    /// storage binding per array.
    pub fn set_ghosts(
        &mut self,
        owned: usize,
        sends: &[Vec<u32>],
        skin: f32,
        anchors: &[Vec4],
    ) -> Result<(), Error> {
        let ctx = self.ctx.clone();
        let n = self.sets[0].state.len as usize;
        if anchors.len() != n {
            return Err(Error::invalid(format!(
                "ghosts of {n} spheres with {} anchors",
                anchors.len()
            )));
        }
        if owned > n || sends.iter().flatten().any(|&i| i as usize >= owned) {
            return Err(Error::invalid(format!(
                "ghosts of {n} spheres: {owned} owned, and only own spheres can be sent"
            )));
        }
        if self.sets[0].state.split.parts != 1 {
            return Err(Error::invalid(format!(
                "{n} spheres on one process outgrow one storage binding of this GPU \
                 ({} bytes): run on more processes",
                ctx.max_storage_bytes()
            )));
        }
        let flat: Vec<u32> = sends.iter().flatten().copied().collect();
        let limits = ctx.limits();
        let dispatch = Dispatch::new(
            n.max(flat.len()).max(1) as u32,
            WG,
            limits.max_compute_workgroups_per_dimension,
        )?;
        let params = GhostParams {
            n: n as u32,
            owned: owned as u32,
            sends: flat.len() as u32,
            groups_x: dispatch.groups_x,
            limit: 0.25 * skin * skin,
            _pad: [0; 3],
        };
        let uniforms = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("ghost params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let none = wgpu::BufferUsages::empty();
        let anchors = storage(&ctx, "ghost anchors", bytemuck::cast_slice(anchors), none);
        let slot_of = storage(&ctx, "slot of", &vec![0u8; 4 * n], none);
        let send_buffer = storage(&ctx, "ghost sends", bytemuck::cast_slice(&flat), none);
        let packed = storage(
            &ctx,
            "ghost packed",
            &vec![0u8; 48 * flat.len()],
            wgpu::BufferUsages::COPY_SRC,
        );
        let ghost_rows = storage(
            &ctx,
            "ghost rows",
            &vec![0u8; 48 * (n - owned)],
            wgpu::BufferUsages::COPY_DST,
        );
        let moved = storage(
            &ctx,
            "ghost moved",
            &[0u8; 4],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        );
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ghost staging"),
            size: (48 * flat.len() as u64) + 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut pipelines = Vec::new();
        let mut groups: [Vec<wgpu::BindGroup>; 2] = [Vec::new(), Vec::new()];
        for (entry, bindings) in PASSES {
            let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
                .iter()
                .map(|&b| match b {
                    0 => uniform_entry(b),
                    1 | 6 | 7 | 9 => storage_entry(b, true),
                    _ => storage_entry(b, false),
                })
                .collect();
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(entry),
                    entries: &entries,
                });
            pipelines.push(compute_pipeline_with(
                &ctx,
                entry,
                GHOST_SHADER,
                entry,
                &[Some((&layout, &entries))],
                WG,
            )?);
            for (k, bound) in groups.iter_mut().enumerate() {
                let set = &self.sets[k];
                bound.push(bind_numbered(&ctx, entry, &layout, &entries, |b| {
                    match b {
                        0 => &uniforms,
                        1 => &set.ids,
                        2 => &set.state.positions,
                        3 => &set.state.velocities,
                        4 => &set.state.omegas,
                        5 => &slot_of,
                        6 => &anchors,
                        7 => &send_buffer,
                        8 => &packed,
                        9 => &ghost_rows,
                        10 => &moved,
                        _ => unreachable!("ghost.wgsl has no binding {b}"),
                    }
                    .as_entire_binding()
                }));
            }
        }
        // Only own spheres count as colliding.
        self.grid_values.owned = owned as u32;
        ctx.queue.write_buffer(
            &self.grid_params,
            0,
            bytemuck::bytes_of::<GridParams>(&self.grid_values),
        );
        ctx.check()?;
        self.ghosts = Some(GhostStage {
            pipelines,
            groups,
            grid: dispatch.grid(),
            owned,
            n,
            segments: sends.iter().map(Vec::len).collect(),
            ghost_rows,
            packed,
            moved,
            staging,
            rows: Vec::new(),
            moved_far: false,
            incoming: vec![Vec4::ZERO; 3 * (n - owned)],
            _keep: vec![uniforms, anchors, slot_of, send_buffer],
        });
        Ok(())
    }

    /// After a step: finds each sphere's slot, whether an own sphere has
    /// moved half the skin, and reads back the rows the neighbours hold as
    /// ghosts ([`GpuGridEngine::sent_rows`], [`GpuGridEngine::moved_far`]).
    pub fn gather_ghost_rows(&mut self) -> Result<(), Error> {
        let Some(g) = self.ghosts.as_mut() else {
            return Ok(());
        };
        let ctx = &self.ctx;
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        encoder.clear_buffer(&g.moved, 0, None);
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            let groups = &g.groups[self.current];
            let sends: usize = g.segments.iter().sum();
            for (p, _) in PASSES
                .iter()
                .enumerate()
                .take(if sends > 0 { 2 } else { 1 })
            {
                pass.set_pipeline(&g.pipelines[p]);
                pass.set_bind_group(0, &groups[p], &[]);
                pass.dispatch_workgroups(g.grid.0, g.grid.1, 1);
            }
        }
        let rows = 48 * g.segments.iter().sum::<usize>() as u64;
        if rows > 0 {
            encoder.copy_buffer_to_buffer(&g.packed, 0, &g.staging, 0, rows);
        }
        encoder.copy_buffer_to_buffer(&g.moved, 0, &g.staging, rows, 4);
        ctx.queue.submit([encoder.finish()]);
        let bytes = ctx.map_read(&g.staging)?;
        let rows = rows as usize;
        g.rows = bytemuck::pod_collect_to_vec(&bytes[..rows]);
        g.moved_far = bytes[rows..rows + 4] != [0; 4];
        Ok(())
    }

    /// The rows (position, velocity, spin of each sphere) of the `k`-th
    /// neighbour's ghosts, as of the last [`GpuGridEngine::gather_ghost_rows`].
    pub fn sent_rows(&self, k: usize) -> &[Vec4] {
        let Some(g) = &self.ghosts else {
            return &[];
        };
        let start: usize = g.segments[..k].iter().sum();
        &g.rows[3 * start..3 * (start + g.segments[k])]
    }

    /// Whether an own sphere had moved half the skin at the last
    /// [`GpuGridEngine::gather_ghost_rows`].
    pub fn moved_far(&self) -> bool {
        self.ghosts.as_ref().is_some_and(|g| g.moved_far)
    }

    /// Stages the new rows of ghosts `first..` (original indices, three
    /// rows a ghost) for [`GpuGridEngine::write_ghost_rows`].
    pub fn set_ghost_rows(&mut self, first: usize, rows: &[Vec4]) {
        if let Some(g) = self.ghosts.as_mut() {
            let at = 3 * (first - g.owned);
            g.incoming[at..at + rows.len()].copy_from_slice(rows);
        }
    }

    /// Writes the staged ghost rows into their slots.
    pub fn write_ghost_rows(&mut self) -> Result<(), Error> {
        let Some(g) = self.ghosts.as_ref() else {
            return Ok(());
        };
        if g.n == g.owned {
            return Ok(());
        }
        let ctx = &self.ctx;
        ctx.queue
            .write_buffer(&g.ghost_rows, 0, bytemuck::cast_slice(&g.incoming));
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&g.pipelines[2]);
            pass.set_bind_group(0, &g.groups[self.current][2], &[]);
            pass.dispatch_workgroups(g.grid.0, g.grid.1, 1);
        }
        ctx.queue.submit([encoder.finish()]);
        ctx.check()
    }
}
