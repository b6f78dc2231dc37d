//! The integration + ground-plane stage, shared by every GPU engine.

use super::pipeline::{bind_numbered, compute_pipeline_with, storage_entry, uniform_entry};
use super::split::{Array, Split};
use super::{GpuContext, StateBuffers};
use crate::Error;

pub const SHADER: &str = concat!(
    include_str!("common.wgsl"),
    "\n",
    include_str!("integrate.wgsl")
);

/// The per-sphere arrays of `integrate.wgsl` (group 0).
const ARRAYS: [Array; 6] = [
    Array::write("positions", 0, 2),
    Array::write("velocities", 0, 3),
    Array::read("forces", 0, 4),
    Array::write("omegas", 0, 5),
    Array::read("torques", 0, 6),
    Array::write("colours", 0, 7),
];

/// The module as the device gets it under `split`.
pub fn source(split: Split) -> String {
    format!("{SHADER}{}", split.wgsl(&ARRAYS))
}

/// The stage's bindings (`integrate.wgsl`) under `split`.
pub fn layout_entries(split: Split) -> Vec<wgpu::BindGroupLayoutEntry> {
    split.expand(
        vec![
            uniform_entry(0),
            uniform_entry(1),
            storage_entry(2, false),
            storage_entry(3, false),
            storage_entry(4, true),
            storage_entry(5, false),
            storage_entry(6, true),
            storage_entry(7, false),
        ],
        &[2, 3, 4, 5, 6, 7],
    )
}

/// One invocation per sphere, in place: Euler step and ground bounce
/// (`none`), or semi-implicit Euler under the stored contact forces (`dem`).
pub struct IntegrateStage {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
}

impl IntegrateStage {
    /// The stage for `dem` (semi-implicit Euler under the stored forces)
    /// or `none` (the Euler step and ground bounce): one entry point each.
    pub fn new(
        ctx: &GpuContext,
        state: &StateBuffers,
        workgroup_size: u32,
        dem: bool,
    ) -> Result<Self, Error> {
        let split = state.split;
        let entries = layout_entries(split);
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("integrate"),
                entries: &entries,
            });
        let entry = if dem {
            "integrate_dem_step"
        } else {
            "integrate_none"
        };
        let pipeline = compute_pipeline_with(
            ctx,
            "integrate",
            &source(split),
            entry,
            &[Some((&layout, &entries))],
            workgroup_size,
        )?;
        let bind_group = bind_numbered(ctx, "integrate", &layout, &entries, |b| {
            let (base, k) = Split::part_of(b);
            let array = match base {
                0 => return state.params.as_entire_binding(),
                1 => return state.dispatch.as_entire_binding(),
                2 => &state.positions,
                3 => &state.velocities,
                4 => &state.forces,
                5 => &state.omegas,
                6 => &state.torques,
                7 => &state.colours,
                _ => unreachable!("integrate.wgsl has no binding {b}"),
            };
            split.part(array, k, state.len)
        });
        Ok(IntegrateStage {
            pipeline,
            bind_group,
        })
    }

    /// Records the stage into `pass`.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>, grid: (u32, u32)) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(grid.0, grid.1, 1);
    }
}
