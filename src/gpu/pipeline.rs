//! Small helpers for building compute pipelines and their layouts.

use std::borrow::Cow;
use std::num::NonZeroU64;

use super::GpuContext;
use crate::Error;

/// A compute-visible uniform buffer binding.
pub fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(binding, wgpu::BufferBindingType::Uniform, false, None)
}

/// A uniform binding of `size` bytes whose offset is given at
/// `set_bind_group` time.
pub fn dynamic_uniform_entry(binding: u32, size: u64) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Uniform,
        true,
        NonZeroU64::new(size),
    )
}

/// A compute-visible storage buffer binding.
pub fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Storage { read_only },
        false,
        None,
    )
}

/// A read-write storage binding of `size` bytes whose offset is given at
/// `set_bind_group` time.
pub fn dynamic_storage_entry(binding: u32, size: u64) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Storage { read_only: false },
        true,
        NonZeroU64::new(size),
    )
}

fn buffer_entry(
    binding: u32,
    ty: wgpu::BufferBindingType,
    has_dynamic_offset: bool,
    min_binding_size: Option<NonZeroU64>,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size,
        },
        count: None,
    }
}

/// What a compute pipeline is built from: the composed source, the entry
/// point, the workgroup size and each bind group's entries.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct PipelineKey {
    source: String,
    entry_point: String,
    workgroup_size: u32,
    layouts: Vec<Option<Vec<wgpu::BindGroupLayoutEntry>>>,
}

/// A bind group layout and the entries it was made from.
pub type Layout<'a> = (&'a wgpu::BindGroupLayout, &'a [wgpu::BindGroupLayoutEntry]);

/// The pipelines built on one device ([`GpuContext`]'s).
pub type PipelineCache = std::collections::HashMap<PipelineKey, wgpu::ComputePipeline>;

/// The compute pipeline of `entry_point` in `source` with workgroup size
/// `workgroup_size` (the `WORKGROUP_SIZE` override) over bind groups 0, 1,
/// … of `layouts` (each with the entries it was made from; `None` for a
/// group the shader does not use), built once per device: an engine
/// built again on the same device (a distributed run's rebuilds, the
/// viewer switching engines, the tests' many engines) compiles nothing
/// again. A kept pipeline serves another engine's bind groups because
/// layouts with the same entries are compatible (WebGPU's
/// group-equivalence; wgpu deduplicates them, the kept pipeline holding the
/// first alive). A failed build is not kept.
pub fn compute_pipeline_with(
    ctx: &GpuContext,
    label: &str,
    source: &str,
    entry_point: &str,
    layouts: &[Option<Layout<'_>>],
    workgroup_size: u32,
) -> Result<wgpu::ComputePipeline, Error> {
    let key = PipelineKey {
        source: source.to_owned(),
        entry_point: entry_point.to_owned(),
        workgroup_size,
        layouts: layouts.iter().map(|l| l.map(|(_, e)| e.to_vec())).collect(),
    };
    let cache = || ctx.pipelines.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(pipeline) = cache().get(&key).cloned() {
        return Ok(pipeline);
    }
    let module = ctx
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(source)),
        });
    let groups: Vec<Option<&wgpu::BindGroupLayout>> =
        layouts.iter().map(|l| l.map(|(l, _)| l)).collect();
    let pipeline_layout = ctx
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &groups,
            immediate_size: 0,
        });
    let pipeline = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(entry_point),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[("WORKGROUP_SIZE", f64::from(workgroup_size))],
                ..Default::default()
            },
            cache: None,
        });
    ctx.check()
        .map_err(|e| Error::Gpu(format!("building the {label} pipeline: {e}")))?;
    cache().insert(key, pipeline.clone());
    Ok(pipeline)
}

/// Binds whole buffers, in binding order 0, 1, 2, ….
pub fn bind_buffers(
    ctx: &GpuContext,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffers: &[wgpu::BindingResource<'_>],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
        .iter()
        .enumerate()
        .map(|(i, resource)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: resource.clone(),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A bind group of `layout` (made from `entries`), binding each entry's
/// number to `resource(number)`: for layouts whose numbers are not 0, 1, 2, …
/// (one module's entry points each binding a subset of its variables).
pub fn bind_numbered<'a>(
    ctx: &GpuContext,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    entries: &[wgpu::BindGroupLayoutEntry],
    resource: impl Fn(u32) -> wgpu::BindingResource<'a>,
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'a>> = entries
        .iter()
        .map(|e| wgpu::BindGroupEntry {
            binding: e.binding,
            resource: resource(e.binding),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// Storage buffers a pipeline whose bind groups have these layouts binds
/// in its (compute) stage: what WebGPU's `maxStorageBuffersPerShaderStage`
/// limits (10 in most browsers, 8 on some devices).
pub fn storage_buffers(groups: &[&[wgpu::BindGroupLayoutEntry]]) -> u32 {
    groups
        .iter()
        .flat_map(|g| g.iter())
        .filter(|e| {
            matches!(
                e.ty,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { .. },
                    ..
                }
            )
        })
        .count() as u32
}
