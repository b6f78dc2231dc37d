//! The integration + ground-plane stage, shared by every GPU engine.

use super::pipeline::{bind_buffers, compute_pipeline, storage_entry, uniform_entry};
use super::{GpuContext, StateBuffers};
use crate::Error;

pub const SHADER: &str = concat!(
    include_str!("common.wgsl"),
    "\n",
    include_str!("integrate.wgsl")
);

/// The stage's bindings (`integrate.wgsl`).
pub fn layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![
        uniform_entry(0),
        uniform_entry(1),
        storage_entry(2, false),
        storage_entry(3, false),
        storage_entry(4, true),
        storage_entry(5, false),
        storage_entry(6, true),
        storage_entry(7, false),
    ]
}

/// One invocation per sphere, in place: Euler step and ground bounce
/// (`none`), or semi-implicit Euler under the stored contact forces (`dem`).
pub struct IntegrateStage {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
}

impl IntegrateStage {
    pub fn new(ctx: &GpuContext, state: &StateBuffers, workgroup_size: u32) -> Result<Self, Error> {
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("integrate"),
                entries: &layout_entries(),
            });
        let pipeline = compute_pipeline(
            ctx,
            "integrate",
            SHADER,
            "integrate",
            &layout,
            workgroup_size,
        )?;
        let bind_group = bind_buffers(
            ctx,
            "integrate",
            &layout,
            &[
                state.params.as_entire_binding(),
                state.dispatch.as_entire_binding(),
                state.positions.as_entire_binding(),
                state.velocities.as_entire_binding(),
                state.forces.as_entire_binding(),
                state.omegas.as_entire_binding(),
                state.torques.as_entire_binding(),
                state.colours.as_entire_binding(),
            ],
        );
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
