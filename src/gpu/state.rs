//! The particle state on the GPU: four linear `vec4<f32>` buffers (and two
//! scratch ones for forces and torques) and the two uniforms every stage
//! reads.

use wgpu::util::DeviceExt;

use super::{Dispatch, GpuContext};
use crate::Error;
use crate::sim::{ParticleState, SimParams};

/// GPU-resident state. The three state buffers are also vertex (instance)
/// buffers, so a renderer draws them without a copy to the CPU.
pub struct StateBuffers {
    pub positions: wgpu::Buffer,
    pub velocities: wgpu::Buffer,
    pub colours: wgpu::Buffer,
    /// Angular velocities (ωx, ωy, ωz, 0).
    pub omegas: wgpu::Buffer,
    /// `dem`: the contact force on each sphere (xyz), written by the
    /// detection stage and read by the integration stage.
    pub forces: wgpu::Buffer,
    /// `dem`: the contact torque on each sphere (xyz), likewise.
    pub torques: wgpu::Buffer,
    /// `SimParams` uniform.
    pub params: wgpu::Buffer,
    /// `Dispatch` uniform.
    pub dispatch: wgpu::Buffer,
    pub len: u32,
    /// How the shaders bind these arrays (in parts past one storage
    /// binding).
    pub split: super::Split,
}

impl StateBuffers {
    /// Uploads `state` (checked beforehand against the device's limits by
    /// [`super::check_limits`]).
    pub fn upload(
        ctx: &GpuContext,
        params: &SimParams,
        dispatch: &Dispatch,
        state: &ParticleState,
    ) -> Result<Self, Error> {
        let wrapped;
        let state = if params.periodic != 0 {
            let mut s = state.clone();
            s.wrap_into(params);
            wrapped = s;
            &wrapped
        } else {
            state
        };
        let storage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let init = |label, contents: &[u8], usage| {
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        let scratch = |label| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (state.len() as u64 * super::BYTES_PER_SPHERE_BUFFER).max(16),
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let buffers = StateBuffers {
            positions: init(
                "positions",
                bytemuck::cast_slice(&state.positions),
                storage | wgpu::BufferUsages::VERTEX,
            ),
            // Vertex too: the renderer reads speeds from it (`--color-by speed`).
            velocities: init(
                "velocities",
                bytemuck::cast_slice(&state.velocities),
                storage | wgpu::BufferUsages::VERTEX,
            ),
            colours: init(
                "colours",
                bytemuck::cast_slice(&state.colours),
                storage | wgpu::BufferUsages::VERTEX,
            ),
            omegas: init("omegas", bytemuck::cast_slice(&state.omegas), storage),
            forces: scratch("forces"),
            torques: scratch("torques"),
            params: init(
                "params",
                bytemuck::bytes_of(params),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            dispatch: init(
                "dispatch",
                bytemuck::bytes_of(dispatch),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            len: state.len() as u32,
            split: super::Split::for_spheres(&ctx.limits(), state.len() as u32),
        };
        ctx.check()
            .map_err(|e| Error::Gpu(format!("uploading {} spheres: {e}", state.len())))?;
        Ok(buffers)
    }

    /// Copies the whole state back to the CPU.
    pub fn download(&self, ctx: &GpuContext) -> Result<ParticleState, Error> {
        let mut bytes = ctx.read_buffers(&self.parts())?.into_iter();
        Ok(Self::state_from(&mut bytes))
    }

    /// The state buffers and their sizes, in the order
    /// [`StateBuffers::state_from`] takes their bytes.
    pub fn parts(&self) -> [(&wgpu::Buffer, u64); 4] {
        let size = u64::from(self.len) * super::BYTES_PER_SPHERE_BUFFER;
        [
            (&self.positions, size),
            (&self.velocities, size),
            (&self.colours, size),
            (&self.omegas, size),
        ]
    }

    /// The state from the next four parts' bytes (see
    /// [`StateBuffers::parts`]).
    pub fn state_from(bytes: &mut impl Iterator<Item = Vec<u8>>) -> ParticleState {
        let mut next = || -> Vec<glam::Vec4> {
            bytemuck::pod_collect_to_vec(&bytes.next().unwrap_or_default())
        };
        ParticleState {
            positions: next(),
            velocities: next(),
            colours: next(),
            omegas: next(),
        }
    }
}
