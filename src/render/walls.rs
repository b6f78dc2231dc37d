//! Walls drawn with the spheres (`render` and `view` of a run with
//! `[[walls]]`): the triangles of a [`Surface`], each vertex with its
//! triangle's normal, in one draw after the spheres, alpha-blended
//! ([`WALL_ALPHA`]) and lit on the side that faces the camera
//! (`walls.wgsl`). Uploaded again whenever the walls move.

use crate::gpu::GpuContext;
use crate::sim::geometry::Surface;

/// The walls' colour (linear RGB) and opacity; `walls.wgsl` holds the same.
pub const WALL_COLOUR: [f32; 3] = [0.62, 0.68, 0.78];
pub const WALL_ALPHA: f32 = 0.35;

/// The pipeline and the triangles last set.
pub(super) struct WallsPass {
    pipeline: wgpu::RenderPipeline,
    triangles: Option<(wgpu::Buffer, u32)>,
}

impl WallsPass {
    /// The pipeline for targets of `format`, with the frame uniform
    /// (`layout`) and the walls shader (`module`).
    pub(super) fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        module: &wgpu::ShaderModule,
        format: wgpu::TextureFormat,
    ) -> Self {
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("walls"),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_walls"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: super::DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_walls"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        WallsPass {
            pipeline,
            triangles: None,
        }
    }

    /// The walls to draw from now on; `None` (or an empty surface) draws
    /// none.
    pub(super) fn set(&mut self, ctx: &GpuContext, surface: Option<&Surface>) {
        self.triangles = surface.filter(|s| !s.triangles.is_empty()).map(|s| {
            use wgpu::util::DeviceExt;
            let mut vertices: Vec<f32> = Vec::with_capacity(s.triangles.len() * 18);
            for t in &s.triangles {
                let [a, b, c] = t.map(|k| s.points[k as usize]);
                let n = (b - a).cross(c - a).normalize_or_zero();
                for p in [a, b, c] {
                    vertices.extend(p.to_array());
                    vertices.extend(n.to_array());
                }
            }
            let buffer = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("walls"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                });
            (buffer, 3 * s.triangles.len() as u32)
        });
    }

    /// Records the walls' draw into `pass` (after the spheres).
    pub(super) fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some((buffer, vertices)) = &self.triangles {
            pass.set_pipeline(&self.pipeline);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..*vertices, 0..1);
        }
    }
}
