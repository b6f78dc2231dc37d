//! `PrefixScan`: an exclusive prefix sum of a `u32` buffer in compute
//! passes (`scan.wgsl`), 256 elements a workgroup, in levels: each level
//! scans its blocks and writes their totals, the totals are scanned at the
//! next level up, and on the way down each block's scanned total is added
//! back. `gpu-grid` scans its bucket counts into bucket starts with it.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::u32_buffer;
use crate::Error;
use crate::gpu::pipeline::{compute_pipeline_with, storage_entry, uniform_entry};
use crate::gpu::{Dispatch, GpuContext};

pub const SCAN_SHADER: &str = concat!(
    include_str!("../common.wgsl"),
    "\n",
    include_str!("scan.wgsl")
);

/// Elements a workgroup scans (`scan.wgsl`'s workgroup size).
const BLOCK: u32 = 256;

/// Mirrors `ScanParams` in `scan.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ScanParams {
    n: u32,
    groups_x: u32,
    _pad0: u32,
    _pad1: u32,
}

/// One level of the scan.
struct ScanLevel {
    grid: (u32, u32),
    scan: wgpu::BindGroup,
    /// Adds the next level's scanned totals back (none on the top level).
    add: Option<wgpu::BindGroup>,
}

/// The scan of one input buffer into one output buffer, its pipelines,
/// bind groups and the buffers of its upper levels, made once.
pub struct PrefixScan {
    scan_blocks: wgpu::ComputePipeline,
    add_sums: wgpu::ComputePipeline,
    levels: Vec<ScanLevel>,
    /// Keeps the levels' buffers alive.
    _buffers: Vec<wgpu::Buffer>,
}

impl PrefixScan {
    /// The bindings of `scan.wgsl`: 0 the uniforms, 1 the input, 2 the
    /// output, 3 the block totals.
    pub fn layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
        vec![
            uniform_entry(0),
            storage_entry(1, true),
            storage_entry(2, false),
            storage_entry(3, false),
        ]
    }

    /// The scan of the first `len` elements of `input` into `output`
    /// (another buffer of at least `len` elements).
    pub fn new(
        ctx: &GpuContext,
        input: &wgpu::Buffer,
        output: &wgpu::Buffer,
        len: u32,
    ) -> Result<Self, Error> {
        let entries = Self::layout_entries();
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("scan"),
                entries: &entries,
            });
        let pipeline = |entry: &str| {
            compute_pipeline_with(
                ctx,
                "scan",
                SCAN_SHADER,
                entry,
                &[Some((&layout, &entries[..]))],
                BLOCK,
            )
        };
        let (scan_blocks, add_sums) = (pipeline("scan_blocks")?, pipeline("add_sums")?);
        let max_dim = ctx.limits().max_compute_workgroups_per_dimension;
        // Each level: its length, uniforms, input, output and block totals.
        let mut spec: Vec<(u32, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer)> =
            Vec::new();
        let (mut len, mut input, mut output) = (len, input.clone(), output.clone());
        loop {
            let blocks = len.div_ceil(BLOCK);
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
                ctx,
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
                ctx,
                "scanned totals",
                u64::from(blocks),
                wgpu::BufferUsages::empty(),
            );
            len = blocks;
        }
        let bind = |resources: [wgpu::BindingResource<'_>; 4]| {
            let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
                .into_iter()
                .enumerate()
                .map(|(i, resource)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource,
                })
                .collect();
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("scan"),
                layout: &layout,
                entries: &entries,
            })
        };
        let levels: Vec<ScanLevel> = (0..spec.len())
            .map(|l| {
                let (len, sp, input, output, sums) = &spec[l];
                let d = Dispatch::new(len.div_ceil(BLOCK), 1, max_dim).expect("checked above");
                let scan = bind([
                    sp.as_entire_binding(),
                    input.as_entire_binding(),
                    output.as_entire_binding(),
                    sums.as_entire_binding(),
                ]);
                let add = spec.get(l + 1).map(|above| {
                    bind([
                        sp.as_entire_binding(),
                        above.3.as_entire_binding(),
                        output.as_entire_binding(),
                        sums.as_entire_binding(),
                    ])
                });
                ScanLevel {
                    grid: d.grid(),
                    scan,
                    add,
                }
            })
            .collect();
        let mut buffers = Vec::new();
        for (_, sp, i, o, s) in spec {
            buffers.extend([sp, i, o, s]);
        }
        Ok(PrefixScan {
            scan_blocks,
            add_sums,
            levels,
            _buffers: buffers,
        })
    }

    /// Records the scan into `pass`: up through the levels, then the
    /// totals added back down.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>) {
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
    }
}
