//! Drawing spheres with wgpu, straight from the simulation's buffers.
//!
//! Four modes ([`RenderMode`]) draw the same state; a ground plane, a
//! camera ([`OrbitCamera`]) and Lambert + specular lighting are shared.
//! [`Renderer`] records into a caller's encoder, so a viewer can simulate
//! and draw in one submission; [`OffscreenTarget`] gives PNGs headless.
//!
//! This module never steps the simulation and never reads GPU state back,
//! except `per-draw`, whose point is that the CPU supplies every sphere.

mod camera;
mod mesh;
mod offscreen;
mod overlay;
mod pace;
mod snapshot;
mod style;
mod walls;

use std::borrow::Cow;
use std::num::NonZeroU64;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec4};

pub mod data;

pub use camera::OrbitCamera;
pub use mesh::{MeshResolution, uv_sphere};
pub use offscreen::{OffscreenTarget, PendingImage, save_png};
pub use overlay::{Overlay, legend, legend_titled};
pub use pace::{CPU_MAX_STEPS_PER_FRAME, MAX_STEPS_PER_FRAME, Pace, Pacer};
pub use snapshot::{Snapshot, SnapshotView, aim, framing, wall_surface};
pub use style::{COLORMAP_ENTRIES, ColorBy, Colormap, Style, linear_to_srgb, srgb_to_linear};
pub use walls::{WALL_ALPHA, WALL_COLOUR};

use crate::Error;
use crate::gpu::GpuContext;
use crate::sim::ParticleState;

/// The render modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum RenderMode {
    /// One flat screen-space square per sphere, one instanced draw.
    Points,
    /// The sphere mesh, one draw call per sphere, each sphere's data
    /// uploaded by the CPU: the paper's slow sequential baseline.
    PerDraw,
    /// The sphere mesh, one instanced draw for all spheres, per-instance
    /// data read from the simulation's buffers.
    Instanced,
    /// A camera-facing quad per sphere, ray-cast in the fragment shader
    /// with true per-pixel depth and normal. For millions of spheres.
    Impostor,
}

impl RenderMode {
    pub const ALL: [RenderMode; 4] = [
        RenderMode::Points,
        RenderMode::PerDraw,
        RenderMode::Instanced,
        RenderMode::Impostor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            RenderMode::Points => "points",
            RenderMode::PerDraw => "per-draw",
            RenderMode::Instanced => "instanced",
            RenderMode::Impostor => "impostor",
        }
    }
}

/// The clear colour (linear RGB); `BACKGROUND` in `common.wgsl` matches.
pub const BACKGROUND: [f64; 3] = [0.09, 0.10, 0.12];

/// Colour format the 3D pass draws offscreen targets in (a view of an
/// [`OVERLAY_FORMAT`] texture).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Colour format of offscreen textures, and of the view egui draws into.
pub const OVERLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Depth format of every target.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

const COMMON_WGSL: &str = include_str!("common.wgsl");

/// Every render shader as the device receives it, by name.
pub const SHADERS: &[(&str, &str)] = &[
    (
        "render/points",
        concat!(
            include_str!("common.wgsl"),
            "\n",
            include_str!("points.wgsl")
        ),
    ),
    (
        "render/mesh",
        concat!(include_str!("common.wgsl"), "\n", include_str!("mesh.wgsl")),
    ),
    (
        "render/impostor",
        concat!(
            include_str!("common.wgsl"),
            "\n",
            include_str!("impostor.wgsl")
        ),
    ),
    (
        "render/ground",
        concat!(
            include_str!("common.wgsl"),
            "\n",
            include_str!("ground.wgsl")
        ),
    ),
    (
        "render/lines",
        concat!(
            include_str!("common.wgsl"),
            "\n",
            include_str!("lines.wgsl")
        ),
    ),
    (
        "render/walls",
        concat!(
            include_str!("common.wgsl"),
            "\n",
            include_str!("walls.wgsl")
        ),
    ),
];

/// The render prelude, for tests.
pub fn common_wgsl() -> &'static str {
    COMMON_WGSL
}

/// Mirrors `struct Frame` in `common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniform {
    pub view: Mat4,
    pub proj: Mat4,
    pub view_proj: Mat4,
    pub eye: Vec4,
    pub light: Vec4,
    pub viewport: [f32; 2],
    pub point_size: f32,
    pub ground_height: f32,
    pub color_by: u32,
    pub range_min: f32,
    pub range_max: f32,
    pub _pad0: u32,
    pub highlight: Vec4,
    pub colormap: [[f32; 4]; COLORMAP_ENTRIES],
}

impl FrameUniform {
    pub fn new(camera: &OrbitCamera, size: (u32, u32), style: &Style) -> Self {
        let view = camera.view();
        let proj = camera.proj(size.0 as f32 / size.1.max(1) as f32);
        FrameUniform {
            view,
            proj,
            view_proj: proj * view,
            eye: camera.eye().extend(1.0),
            light: glam::Vec3::new(0.35, 1.0, 0.25).normalize().extend(0.0),
            viewport: [size.0 as f32, size.1 as f32],
            point_size: style.point_size,
            ground_height: style.ground_height,
            color_by: style.color_by.code(),
            range_min: style.range.0,
            range_max: style.range.1,
            _pad0: 0,
            highlight: style.highlight.extend(1.0),
            colormap: style.colormap.linear_table(),
        }
    }
}

/// Mirrors `struct Sphere` in `mesh.wgsl`: one `per-draw` slot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct PerDrawSlot {
    position: Vec4,
    colour: Vec4,
    velocity: Vec4,
}

/// The spheres to draw: the simulation's own GPU buffers (or buffers the
/// caller filled from a CPU state), `count` spheres each.
#[derive(Clone, Copy)]
pub struct SphereBuffers<'a> {
    pub positions: &'a wgpu::Buffer,
    pub colours: &'a wgpu::Buffer,
    pub velocities: &'a wgpu::Buffer,
    pub count: u32,
}

impl<'a> SphereBuffers<'a> {
    /// The buffers of a GPU engine's state.
    pub fn of(state: &'a crate::gpu::StateBuffers) -> Self {
        SphereBuffers {
            positions: &state.positions,
            colours: &state.colours,
            velocities: &state.velocities,
            count: state.len,
        }
    }
}

/// Vertex buffers filled from a CPU state, for engines that keep their
/// state on the CPU (and for data read from files).
pub struct UploadedSpheres {
    positions: wgpu::Buffer,
    colours: wgpu::Buffer,
    velocities: wgpu::Buffer,
    capacity: usize,
    count: u32,
}

impl UploadedSpheres {
    pub fn new(ctx: &GpuContext, state: &ParticleState) -> Self {
        let make = |label| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (state.len().max(1) * 16) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let mut s = UploadedSpheres {
            positions: make("uploaded positions"),
            colours: make("uploaded colours"),
            velocities: make("uploaded velocities"),
            capacity: state.len().max(1),
            count: 0,
        };
        s.update(ctx, state);
        s
    }

    /// Fails, naming the limit, when `n` spheres need buffers larger than
    /// the device allows.
    pub fn check_fits(ctx: &GpuContext, n: usize) -> Result<(), Error> {
        let bytes = n as u64 * 16;
        let max = ctx.limits().max_buffer_size;
        if bytes > max {
            return Err(Error::invalid(format!(
                "{n} spheres need {bytes}-byte vertex buffers, over this device's {max}-byte limit (see `jostle info`)"
            )));
        }
        Ok(())
    }

    /// Spheres the buffers hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Copies `state` in; it must not hold more spheres than the first.
    pub fn update(&mut self, ctx: &GpuContext, state: &ParticleState) {
        assert!(
            state.len() <= self.capacity,
            "UploadedSpheres grew: make a new one"
        );
        ctx.queue
            .write_buffer(&self.positions, 0, bytemuck::cast_slice(&state.positions));
        ctx.queue
            .write_buffer(&self.colours, 0, bytemuck::cast_slice(&state.colours));
        ctx.queue
            .write_buffer(&self.velocities, 0, bytemuck::cast_slice(&state.velocities));
        self.count = state.len() as u32;
    }

    pub fn buffers(&self) -> SphereBuffers<'_> {
        SphereBuffers {
            positions: &self.positions,
            colours: &self.colours,
            velocities: &self.velocities,
            count: self.count,
        }
    }
}

/// A colour and a depth view of the same size.
pub struct TargetViews<'a> {
    pub colour: &'a wgpu::TextureView,
    pub depth: &'a wgpu::TextureView,
    pub size: (u32, u32),
}

/// Pipelines and buffers for every mode, for one colour format.
pub struct Renderer {
    frame: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    points: wgpu::RenderPipeline,
    instanced: wgpu::RenderPipeline,
    per_draw: wgpu::RenderPipeline,
    impostor: wgpu::RenderPipeline,
    ground: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    /// Box edges to draw (two vertices a segment), when set.
    box_lines: Option<(wgpu::Buffer, u32)>,
    /// Walls to draw over the spheres, when set.
    walls: walls::WallsPass,
    mesh: wgpu::Buffer,
    mesh_vertices: u32,
    slot_layout: wgpu::BindGroupLayout,
    slot_stride: u32,
    /// `per-draw` slots, grown on demand.
    slots: Option<(wgpu::Buffer, wgpu::BindGroup, u32)>,
}

fn instance_layouts(first_location: u32) -> [wgpu::VertexAttribute; 3] {
    std::array::from_fn(|i| wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x4,
        offset: 0,
        shader_location: first_location + i as u32,
    })
}

/// One instance-stepped vertex buffer per attribute (positions, colours,
/// velocities live in separate buffers).
fn instance_buffers(
    attrs: &[wgpu::VertexAttribute; 3],
) -> Vec<Option<wgpu::VertexBufferLayout<'_>>> {
    attrs
        .iter()
        .map(|a| {
            Some(wgpu::VertexBufferLayout {
                array_stride: 16,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: std::slice::from_ref(a),
            })
        })
        .collect()
}

impl Renderer {
    /// Builds every pipeline for targets of `format`, with the sphere mesh
    /// at `mesh` resolution.
    pub fn new(
        ctx: &GpuContext,
        format: wgpu::TextureFormat,
        mesh: MeshResolution,
    ) -> Result<Self, Error> {
        if mesh.slices < 3 || mesh.stacks < 2 || mesh.slices > 1024 || mesh.stacks > 1024 {
            return Err(Error::invalid(format!(
                "mesh resolution {}×{} is out of range: slices 3–1024, stacks 2–1024",
                mesh.slices, mesh.stacks
            )));
        }
        let device = &ctx.device;
        let frame = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform = |binding, dynamic: bool, size: Option<u64>| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: size.and_then(NonZeroU64::new),
            },
            count: None,
        };
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform(0, false, None)],
        });
        let slot_size = std::mem::size_of::<PerDrawSlot>() as u64;
        let slot_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("per-draw slot"),
            entries: &[uniform(0, true, Some(slot_size))],
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame.as_entire_binding(),
            }],
        });
        let layout = |groups: &[Option<&wgpu::BindGroupLayout>]| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: groups,
                immediate_size: 0,
            })
        };
        let frame_only = layout(&[Some(&frame_layout)]);
        let with_slot = layout(&[Some(&frame_layout), Some(&slot_layout)]);
        let module = |i: usize| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(SHADERS[i].0),
                source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(SHADERS[i].1)),
            })
        };
        let (points_m, mesh_m, impostor_m, ground_m, lines_m) =
            (module(0), module(1), module(2), module(3), module(4));
        let walls = walls::WallsPass::new(device, &frame_only, &module(5), format);

        let per_instance_0 = instance_layouts(0);
        let per_instance_1 = instance_layouts(1);
        let unit_attr = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 0,
            shader_location: 0,
        }];
        let mesh_layout = wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &unit_attr,
        };
        let mut instanced_buffers = vec![Some(mesh_layout.clone())];
        instanced_buffers.extend(instance_buffers(&per_instance_1));
        let sprite_buffers = instance_buffers(&per_instance_0);

        let pipeline = |label: &str,
                        layout: &wgpu::PipelineLayout,
                        module: &wgpu::ShaderModule,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        topology: wgpu::PrimitiveTopology,
                        cull: Option<wgpu::Face>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: cull,
                    front_face: wgpu::FrontFace::Ccw,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let strip = wgpu::PrimitiveTopology::TriangleStrip;
        let list = wgpu::PrimitiveTopology::TriangleList;
        let back = Some(wgpu::Face::Back);
        let renderer = Renderer {
            points: pipeline(
                "points",
                &frame_only,
                &points_m,
                "vs_points",
                "fs_points",
                &sprite_buffers,
                strip,
                None,
            ),
            instanced: pipeline(
                "instanced",
                &frame_only,
                &mesh_m,
                "vs_instanced",
                "fs_mesh",
                &instanced_buffers,
                list,
                back,
            ),
            per_draw: pipeline(
                "per-draw",
                &with_slot,
                &mesh_m,
                "vs_per_draw",
                "fs_mesh",
                &[Some(mesh_layout.clone())],
                list,
                back,
            ),
            impostor: pipeline(
                "impostor",
                &frame_only,
                &impostor_m,
                "vs_impostor",
                "fs_impostor",
                &sprite_buffers,
                strip,
                None,
            ),
            ground: pipeline(
                "ground",
                &frame_only,
                &ground_m,
                "vs_ground",
                "fs_ground",
                &[],
                strip,
                None,
            ),
            lines: pipeline(
                "box lines",
                &frame_only,
                &lines_m,
                "vs_lines",
                "fs_lines",
                &[Some(mesh_layout.clone())],
                wgpu::PrimitiveTopology::LineList,
                None,
            ),
            box_lines: None,
            walls,
            mesh: {
                use wgpu::util::DeviceExt;
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("sphere mesh"),
                    contents: bytemuck::cast_slice(&uv_sphere(mesh)),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            },
            mesh_vertices: mesh.triangles() * 3,
            frame,
            frame_group,
            slot_stride: (slot_size as u32)
                .next_multiple_of(ctx.limits().min_uniform_buffer_offset_alignment),
            slot_layout,
            slots: None,
        };
        ctx.check()
            .map_err(|e| Error::Gpu(format!("building the render pipelines: {e}")))?;
        Ok(renderer)
    }

    /// Sets the line segments drawn with the spheres (a simulation box's
    /// twelve edges, say); `None` draws none.
    pub fn set_lines(&mut self, ctx: &GpuContext, segments: Option<&[[glam::Vec3; 2]]>) {
        self.box_lines = segments.filter(|s| !s.is_empty()).map(|s| {
            use wgpu::util::DeviceExt;
            let buffer = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("box lines"),
                    contents: bytemuck::cast_slice(s),
                    usage: wgpu::BufferUsages::VERTEX,
                });
            (buffer, 2 * s.len() as u32)
        });
    }

    /// Sets the walls drawn over the spheres (half transparent, where
    /// `surface` puts them); `None` draws none.
    pub fn set_walls(&mut self, ctx: &GpuContext, surface: Option<&crate::sim::geometry::Surface>) {
        self.walls.set(ctx, surface);
    }

    /// Most spheres `per-draw` can take on this device (its uniform slots
    /// live in one buffer).
    pub fn per_draw_capacity(&self, ctx: &GpuContext) -> u64 {
        ctx.limits().max_buffer_size / u64::from(self.slot_stride)
    }

    /// Writes the `per-draw` slots from the CPU state.
    fn upload_slots(&mut self, ctx: &GpuContext, state: &ParticleState) -> Result<(), Error> {
        let n = state.len() as u32;
        if u64::from(n) > self.per_draw_capacity(ctx) {
            return Err(Error::invalid(format!(
                "per-draw can draw at most {} spheres on this device (one {}-byte uniform slot \
                 each), not {n}: use --mode instanced or impostor",
                self.per_draw_capacity(ctx),
                self.slot_stride
            )));
        }
        if self.slots.as_ref().is_none_or(|s| s.2 < n) {
            let capacity = n
                .max(64)
                .next_power_of_two()
                .min(self.per_draw_capacity(ctx) as u32);
            let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("per-draw slots"),
                size: u64::from(capacity) * u64::from(self.slot_stride),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("per-draw slots"),
                layout: &self.slot_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: NonZeroU64::new(std::mem::size_of::<PerDrawSlot>() as u64),
                    }),
                }],
            });
            self.slots = Some((buffer, group, capacity));
        }
        let stride = self.slot_stride as usize;
        let mut bytes = vec![0u8; stride * n as usize];
        for i in 0..n as usize {
            let slot = PerDrawSlot {
                position: state.positions[i],
                colour: state.colours[i],
                velocity: state.velocities[i],
            };
            bytes[i * stride..i * stride + std::mem::size_of::<PerDrawSlot>()]
                .copy_from_slice(bytemuck::bytes_of(&slot));
        }
        let (buffer, _, _) = self.slots.as_ref().expect("just made");
        ctx.queue.write_buffer(buffer, 0, &bytes);
        Ok(())
    }

    /// Records one frame into `encoder`: clear, ground, spheres, walls. `per-draw`
    /// needs `cpu_state` (it is the CPU that supplies each sphere); the
    /// other modes read `spheres` only.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        target: &TargetViews<'_>,
        camera: &OrbitCamera,
        style: &Style,
        mode: RenderMode,
        spheres: &SphereBuffers<'_>,
        cpu_state: Option<&ParticleState>,
    ) -> Result<(), Error> {
        ctx.queue.write_buffer(
            &self.frame,
            0,
            bytemuck::bytes_of(&FrameUniform::new(camera, target.size, style)),
        );
        if mode == RenderMode::PerDraw {
            let state = cpu_state
                .ok_or_else(|| Error::invalid("per-draw needs the CPU copy of the state"))?;
            if state.len() != spheres.count as usize {
                return Err(Error::invalid(format!(
                    "per-draw was given {} spheres on the CPU and {} on the GPU",
                    state.len(),
                    spheres.count
                )));
            }
            self.upload_slots(ctx, state)?;
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(mode.name()),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target.colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: BACKGROUND[0],
                        g: BACKGROUND[1],
                        b: BACKGROUND[2],
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: target.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.frame_group, &[]);
        if style.ground {
            pass.set_pipeline(&self.ground);
            pass.draw(0..4, 0..1);
        }
        if let Some((buffer, vertices)) = &self.box_lines {
            pass.set_pipeline(&self.lines);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..*vertices, 0..1);
        }
        self.draw_spheres(&mut pass, mode, spheres);
        self.walls.draw(&mut pass);
        Ok(())
    }

    /// The spheres' draw, in `mode`.
    fn draw_spheres(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        mode: RenderMode,
        spheres: &SphereBuffers<'_>,
    ) {
        let n = spheres.count;
        if n == 0 {
            return;
        }
        let set_instances = |pass: &mut wgpu::RenderPass<'_>, first_slot: u32| {
            pass.set_vertex_buffer(first_slot, spheres.positions.slice(..));
            pass.set_vertex_buffer(first_slot + 1, spheres.colours.slice(..));
            pass.set_vertex_buffer(first_slot + 2, spheres.velocities.slice(..));
        };
        match mode {
            RenderMode::Points | RenderMode::Impostor => {
                pass.set_pipeline(if mode == RenderMode::Points {
                    &self.points
                } else {
                    &self.impostor
                });
                set_instances(pass, 0);
                pass.draw(0..4, 0..n);
            }
            RenderMode::Instanced => {
                pass.set_pipeline(&self.instanced);
                pass.set_vertex_buffer(0, self.mesh.slice(..));
                set_instances(pass, 1);
                pass.draw(0..self.mesh_vertices, 0..n);
            }
            RenderMode::PerDraw => {
                let (_, group, _) = self.slots.as_ref().expect("uploaded above");
                pass.set_pipeline(&self.per_draw);
                pass.set_vertex_buffer(0, self.mesh.slice(..));
                for i in 0..n {
                    pass.set_bind_group(1, group, &[i * self.slot_stride]);
                    pass.draw(0..self.mesh_vertices, 0..1);
                }
            }
        }
    }
}

/// A surface format and the format the 3D pass draws in: a plain format
/// with an sRGB view where the surface offers one (egui wants the plain
/// one, the 3D pass the sRGB one), else the first format for both.
pub fn srgb_pair(formats: &[wgpu::TextureFormat]) -> (wgpu::TextureFormat, wgpu::TextureFormat) {
    for f in formats {
        if !f.is_srgb() && f.add_srgb_suffix() != *f {
            return (*f, f.add_srgb_suffix());
        }
    }
    (formats[0], formats[0])
}

/// The configuration of a window's or a canvas's surface of `width` ×
/// `height` (at least 1 × 1) with `caps` (which must list a format), and
/// the format the 3D pass draws in ([`srgb_pair`]).
pub fn surface_config(
    caps: &wgpu::SurfaceCapabilities,
    width: u32,
    height: u32,
    present_mode: wgpu::PresentMode,
) -> (wgpu::SurfaceConfiguration, wgpu::TextureFormat) {
    let (format, scene_format) = srgb_pair(&caps.formats);
    let config = wgpu::SurfaceConfiguration {
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        format,
        width: width.max(1),
        height: height.max(1),
        present_mode,
        desired_maximum_frame_latency: 2,
        alpha_mode: caps.alpha_modes[0],
        color_space: Default::default(),
        view_formats: if scene_format != format {
            vec![scene_format]
        } else {
            vec![]
        },
    };
    (config, scene_format)
}

/// A depth target of `width` × `height` (at least 1 × 1) for a window or a
/// canvas.
pub fn depth_view(ctx: &GpuContext, width: u32, height: u32) -> wgpu::TextureView {
    ctx.device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                width: width.max(1),
                height: height.max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// Draws one frame into `target` (3D scene, then the legend when `overlay`
/// is given), submits it and reads it back: the whole of an offscreen
/// render, for `jostle render`, the tests and the benchmarks.
#[allow(clippy::too_many_arguments)]
pub fn draw_to_image(
    ctx: &GpuContext,
    renderer: &mut Renderer,
    overlay: Option<&mut Overlay>,
    target: &OffscreenTarget,
    camera: &OrbitCamera,
    style: &Style,
    mode: RenderMode,
    spheres: &SphereBuffers<'_>,
    cpu_state: Option<&ParticleState>,
    legend_title: Option<&str>,
) -> Result<image::RgbaImage, Error> {
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let views = target.views();
    renderer.draw(
        ctx,
        &mut encoder,
        &views,
        camera,
        style,
        mode,
        spheres,
        cpu_state,
    )?;
    if let Some(overlay) = overlay {
        let input = Overlay::headless_input(views.size, 1.0);
        overlay.draw(
            ctx,
            &mut encoder,
            target.overlay_view(),
            views.size,
            input,
            |c| legend_titled(c, style, legend_title.unwrap_or(style.color_by.label())),
        );
    }
    ctx.queue.submit([encoder.finish()]);
    target.read_image(ctx)
}
