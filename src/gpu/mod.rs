//! GPU engines on wgpu, and what they share: the device context, the
//! dispatch layout, the integration stage and timestamp timing.
//!
//! Shaders sit beside the Rust that dispatches them. `common.wgsl` is
//! prepended to every one (WGSL has no includes); [`shaders`] lists each
//! composed module so a test can validate them all without an adapter.

mod batch;
pub mod brute;
mod contact;
mod context;
mod dispatch;
pub mod grid;
mod integrate;
mod pipeline;
pub mod split;
mod state;
mod timestamps;

pub use batch::{ASYNC_READS, GpuResident, StateReadback};
pub use brute::GpuBruteEngine;
#[cfg(not(target_arch = "wasm32"))]
pub use context::list_adapters;
pub use context::{
    GpuContext, MapInFlight, NO_ADAPTER_HELP, PendingReads, describe_adapter, is_software_adapter,
};
pub use dispatch::Dispatch;
pub use grid::GpuGridEngine;
pub use split::Split;
pub use state::StateBuffers;

/// Declarations shared by every shader: `SimParams`, `Dispatch`,
/// `WORKGROUP_SIZE`, `integrate_sphere`.
pub const COMMON_WGSL: &str = include_str!("common.wgsl");

/// Every shader module as the device receives it (`common.wgsl` first,
/// the per-sphere arrays' accessors for `split` last), by name.
pub fn shaders(split: Split) -> Vec<(&'static str, String)> {
    vec![
        ("integrate", integrate::source(split)),
        ("brute/detect", brute::detect_source(split)),
        ("grid/grid", grid::grid_source(split)),
        ("grid/grid with meshes", grid::grid_source_with(split, true)),
        ("grid/scan", grid::SCAN_SHADER.to_string()),
        ("grid/ghost", grid::GHOST_SHADER.to_string()),
    ]
}

/// Size in bytes of one `vec4<f32>` per sphere: every state buffer is N of
/// these.
pub const BYTES_PER_SPHERE_BUFFER: u64 = 16;

/// Checks what every GPU engine needs of the device for N spheres in
/// workgroups of `workgroup_size`, before anything is allocated. Each error
/// names the value, the device's limit and what to do.
pub fn check_limits(ctx: &GpuContext, count: u32, workgroup_size: u32) -> Result<(), crate::Error> {
    let limits = ctx.limits();
    let max_wg = limits
        .max_compute_invocations_per_workgroup
        .min(limits.max_compute_workgroup_size_x);
    if workgroup_size > max_wg {
        return Err(crate::Error::invalid(format!(
            "workgroup size {workgroup_size} exceeds this adapter's limit of {max_wg} invocations \
             per workgroup ({}): use --workgroup-size {} or less",
            ctx.info.name, max_wg
        )));
    }
    // The brute-force tiles: three vec4s per invocation (position,
    // velocity, spin), plus two counters.
    let shared = u64::from(workgroup_size) * 48 + 8;
    if shared > u64::from(limits.max_compute_workgroup_storage_size) {
        return Err(crate::Error::invalid(format!(
            "workgroup size {workgroup_size} needs {shared} bytes of workgroup memory, over this \
             adapter's limit of {} bytes: use a smaller --workgroup-size",
            limits.max_compute_workgroup_storage_size
        )));
    }
    let max = max_spheres(&limits);
    if u64::from(count) > max {
        return Err(crate::Error::invalid(format!(
            "N = {count} spheres needs {} bytes per state buffer, over this adapter's limits \
             (buffers of {} bytes, storage bindings of {}: the state arrays are bound in parts, \
             the 4-byte id arrays whole), at most {max} spheres: use a smaller -n",
            u64::from(count) * BYTES_PER_SPHERE_BUFFER,
            limits.max_buffer_size,
            limits.max_storage_buffer_binding_size
        )));
    }
    Dispatch::new(
        count,
        workgroup_size,
        limits.max_compute_workgroups_per_dimension,
    )
    .map(|_| ())
}

/// The most spheres the GPU engines take under `limits`: each state array
/// one buffer (bound in parts where it outgrows one storage binding,
/// `Split`), the 4-byte-a-sphere arrays (ids, sort keys) one binding each,
/// and every part's binding number within the group's limit.
pub fn max_spheres(limits: &wgpu::Limits) -> u64 {
    let binding = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    let by_buffer = limits.max_buffer_size / BYTES_PER_SPHERE_BUFFER;
    let by_ids = binding / 4;
    // Group 0 of gpu-grid numbers its last array's parts 16 + 32 k.
    let parts = u64::from(
        limits.max_bindings_per_bind_group.saturating_sub(17) / split::BINDING_STRIDE + 1,
    );
    let by_parts = parts * (1u64 << Split::for_spheres(limits, u32::MAX).shift);
    by_buffer.min(by_ids).min(by_parts).min(u64::from(u32::MAX))
}

/// Checks that the device lets one shader stage bind the `need` storage
/// buffers of the engine's largest pipeline (`storage_buffers_per_stage` of
/// each engine; WebGPU in a browser gives 8 or 10, native drivers far
/// more).
pub fn check_storage_buffers(
    ctx: &GpuContext,
    engine: &str,
    need: u32,
    split: Split,
) -> Result<(), crate::Error> {
    let have = ctx.limits().max_storage_buffers_per_shader_stage;
    if need > have {
        return Err(crate::Error::NoGpu(format!(
            "{engine} binds {need} storage buffers in one shader stage and this adapter ({}) \
             allows {have}: use {}",
            ctx.describe(),
            if engine == "gpu-grid" && brute::storage_buffers_per_stage(split) <= have {
                "gpu-brute, or cpu-grid natively"
            } else {
                "cpu-grid natively"
            }
        )));
    }
    Ok(())
}

/// What every GPU engine checks before it allocates: parameters and state
/// (`ParticleState::validate_for`), N within u32, and the device's limits
/// ([`check_limits`]). Returns N.
pub(crate) fn check_engine(
    ctx: &GpuContext,
    params: &crate::sim::SimParams,
    state: &crate::sim::ParticleState,
) -> Result<u32, crate::Error> {
    state.validate_for(params)?;
    let n = u32::try_from(state.len())
        .map_err(|_| crate::Error::invalid(format!("N = {} is over 2^32 spheres", state.len())))?;
    check_limits(ctx, n, params.workgroup_size)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// WebGPU in browsers gives a shader stage 10 storage buffers (8 on
    /// some devices): both engines must stay within 10 to run in the page
    /// (`tests/gpu_limits.rs` builds them on a device capped at 10).
    #[test]
    fn both_engines_fit_a_browsers_storage_buffers() {
        assert_eq!(brute::storage_buffers_per_stage(Split::ONE), 9);
        assert_eq!(grid::storage_buffers_per_stage(Split::ONE), 10);
    }
}
