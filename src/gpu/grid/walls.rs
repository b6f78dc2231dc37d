//! Walls of any analytic shape on `gpu-grid` (`walls.wgsl`): the walls'
//! shapes in a uniform ([`WallSet`]), each step's poses in a uniform by
//! dynamic offset ([`WallPose`]: computed here from the step's time in f64,
//! as the CPU engines place them, and written before each batch), the
//! per-wall loads summed into the step's counters as 64-bit fixed point
//! and read back with the batch's statistics ([`LoadReadout`]), and the
//! servo pass that moves servo walls on from each step's loads.
//!
//! Triangle meshes (`walls_mesh.wgsl`, in the module only when the run has
//! one) go into one more storage buffer ([`pack_mesh`]): their triangles,
//! edges and bins as `TriMesh` keeps them, queried as it queries them.

use glam::{DVec3, Vec3};
use wgpu::util::DeviceExt;

use crate::Error;
use crate::gpu::GpuContext;
use crate::gpu::pipeline::{
    bind_numbered, compute_pipeline_with, dynamic_storage_entry, dynamic_uniform_entry,
    storage_entry, uniform_entry,
};
use crate::sim::geometry::mesh::CREASE_DEGREES;
use crate::sim::geometry::{MAX_WALLS, Placed, Servos, Shape, Side, TriMesh, WallLoad, Walls};
use crate::sim::{ParticleState, Physics};

/// Words of one wall's load in a step's counters (`LOAD_WORDS` in
/// `walls.wgsl`): force and torque, each component a (low, high) pair of
/// a 64-bit two's-complement fixed-point sum; the contact count; the
/// servo's shift and speed (f32 bits); one spare.
pub const LOAD_WORDS: u32 = 16;

/// Bytes of a step's counters on `gpu-grid` with `walls` walls: the three
/// words of `StepCounters`, a pad, and the loads (one wall's worth at
/// least: the binding holds a runtime-sized array).
pub fn counter_bytes(walls: usize) -> u64 {
    16 + 4 * u64::from(LOAD_WORDS) * walls.max(1) as u64
}

/// Rows (16 bytes) of one `WallRecord` and one `WallPose` (`walls.wgsl`).
pub const RECORD_ROWS: usize = 6;
pub const POSE_ROWS: usize = 5;
/// Bytes of `WallPoses` (one step's poses) and of `WallSet`.
pub const POSES_BYTES: u64 = (MAX_WALLS * POSE_ROWS * 16) as u64;
pub const SET_BYTES: u64 =
    (SERVO_OFFSET as usize + MAX_WALLS * 16 + MAX_WALLS * RECORD_ROWS * 16) as u64;
/// Where `WallSet::servo` starts (`walls` follows it).
pub const SERVO_OFFSET: u64 = 32;

/// A 16-byte row of a uniform, floats as their bits.
type Row = [u32; 4];

fn row(v: Vec3, w: f32) -> Row {
    [v.x, v.y, v.z, w].map(f32::to_bits)
}

/// Finite stand-ins for an endless tube's ends: comparisons with them are
/// those with ±∞ (a WGSL compiler may assume no infinities).
fn finite_end(x: f32) -> f32 {
    x.clamp(-3.0e38, 3.0e38)
}

/// Packs `mesh` after `rows` (the mesh buffer's, `walls_mesh.wgsl`):
/// two header rows, five rows a triangle, then the bin starts, the bin
/// items and the edges' corner ids, a word each. Returns its record's `c`
/// row: the first row, and where the starts, items and edge ends begin
/// (word indices).
pub fn pack_mesh(mesh: &TriMesh, rows: &mut Vec<Row>) -> Row {
    let p = mesh.parts();
    let head = rows.len() as u32;
    let lo = p.bins_lo;
    rows.push([lo.x, lo.y, lo.z, p.bin_size].map(f32::to_bits));
    let [dx, dy, dz] = p.bin_dims;
    rows.push([dx, dy, dz, p.triangles.len() as u32]);
    for ([a, b, c], n, corners, edges, patch) in &p.triangles {
        rows.push(row(*a, n.x));
        rows.push(row(*b, n.y));
        rows.push(row(*c, n.z));
        rows.push([corners[0], corners[1], corners[2], *patch]);
        rows.push([edges[0], edges[1], edges[2], 0]);
    }
    let mut words: Vec<u32> = Vec::new();
    let first = rows.len() as u32 * 4;
    words.extend_from_slice(p.bin_start);
    let items = first + words.len() as u32;
    words.extend_from_slice(p.bin_items);
    let edges = first + words.len() as u32;
    words.extend(p.edge_ends.iter().flatten());
    words.resize(words.len().next_multiple_of(4), 0);
    rows.extend(words.chunks_exact(4).map(|w| [w[0], w[1], w[2], w[3]]));
    [head, first, items, edges]
}

/// The `WallRecord` rows of one wall (mirrors `walls.wgsl`); a mesh is
/// packed into `mesh_rows`.
fn record(
    shape: &Shape,
    side: Side,
    body: u32,
    first_id: u32,
    about: Vec3,
    servo: Option<crate::sim::geometry::Servo>,
    mesh_rows: &mut Vec<Row>,
) -> Result<[Row; RECORD_ROWS], Error> {
    let zero = row(Vec3::ZERO, 0.0);
    let (kind, flags, a, b, c) = match *shape {
        Shape::Plane { point, normal } => (0, 0, row(point, 0.0), row(normal, 0.0), zero),
        Shape::Block { lo, hi } => (1, 0, row(lo, 0.0), row(hi, 0.0), zero),
        Shape::Sphere { centre, radius } => (2, 0, row(centre, radius), zero, zero),
        Shape::Axisymmetric(f) => {
            let flags = u32::from(f.caps)
                | u32::from(f.is_cylinder()) << 1
                | u32::from(f.lo.is_finite()) << 2
                | u32::from(f.hi.is_finite()) << 3;
            (
                3,
                flags,
                row(f.centre, finite_end(f.lo)),
                row(f.axis, finite_end(f.hi)),
                row(Vec3::new(f.radius_lo, f.radius_hi, 0.0), 0.0),
            )
        }
        Shape::Mesh(ref m) => (4, 0, zero, zero, pack_mesh(m, mesh_rows)),
    };
    let side = u32::from(side == Side::Out);
    let info = [
        kind | side << 4 | flags << 8,
        body,
        first_id,
        u32::from(servo.is_some()),
    ];
    let servo = servo.map_or(zero, |s| {
        [s.force as f32, s.max_speed, s.gain as f32, 0.0].map(f32::to_bits)
    });
    Ok([info, a, b, c, row(about, 0.0), servo])
}

/// The `WallPose` rows of a placed wall (servo shifts are added on the
/// GPU).
fn pose_rows(p: &Placed<'_>) -> [Row; POSE_ROWS] {
    let q = p.pose.rotation;
    [
        [q.x, q.y, q.z, q.w].map(f32::to_bits),
        row(p.pose.centre, if p.present { 1.0 } else { 0.0 }),
        row(p.pose.offset, 0.0),
        row(p.pose.velocity, 0.0),
        row(p.pose.spin, 0.0),
    ]
}

/// The largest power of two at or below `x` (2^±120 at most).
fn power_of_two_below(x: f64) -> f64 {
    2f64.powi(x.log2().floor().clamp(-120.0, 120.0) as i32)
}

/// How the loads in a step's counters are read: the walls, and the
/// fixed-point scales of the force and torque sums (powers of two).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadReadout {
    pub walls: usize,
    pub force_scale: f64,
    pub torque_scale: f64,
}

impl LoadReadout {
    /// Scales for `state` among `walls` under `physics`: a contact force of
    /// the lightest sphere's weight (its mass × 1 m/s² without gravity)
    /// keeps 20 bits below its integer part, so the sums hold 2⁴³ such
    /// forces; a torque's unit is the force's over the largest lever at
    /// the start (rounded up to a power of two).
    pub fn new(physics: &Physics, state: &ParticleState) -> Self {
        let g = Vec3::from(physics.params.gravity).length() as f64;
        let accel = if g > 0.0 { g } else { 1.0 };
        let lightest = state
            .velocities
            .iter()
            .map(|v| f64::from(v.w))
            .filter(|m| *m > 0.0)
            .fold(f64::INFINITY, f64::min);
        let weight = if lightest.is_finite() {
            lightest * accel
        } else {
            1.0
        };
        let force_scale = power_of_two_below(f64::from(1u32 << 20) / weight);
        let far = state
            .positions
            .iter()
            .map(|p| f64::from(p.truncate().length() + p.w))
            .fold(0.0, f64::max);
        let about = physics
            .walls
            .list
            .iter()
            .map(|w| f64::from(w.torque_about.length()))
            .fold(0.0, f64::max);
        let lever = (far + about).max(1e-9);
        let lever_unit = 2f64.powi(lever.log2().ceil().clamp(-120.0, 120.0) as i32);
        LoadReadout {
            walls: physics.walls.len(),
            force_scale,
            torque_scale: force_scale / lever_unit,
        }
    }

    /// The loads and the servos' (shift, speed) of one step, from its
    /// counters' bytes (`counters`, from the start of the step's slot).
    pub fn read(&self, counters: &[u8]) -> (Vec<WallLoad>, Vec<(f32, f32)>) {
        let word = |k: usize| {
            let at = 16 + 4 * k;
            u32::from_le_bytes(counters[at..at + 4].try_into().expect("4 bytes"))
        };
        let mut loads = Vec::with_capacity(self.walls);
        let mut servos = Vec::with_capacity(self.walls);
        for w in 0..self.walls {
            let base = w * LOAD_WORDS as usize;
            let value = |k: usize, scale: f64| {
                let (lo, hi) = (word(base + 2 * k), word(base + 2 * k + 1));
                ((u64::from(hi) << 32 | u64::from(lo)) as i64) as f64 / scale
            };
            let v = |first: usize, scale: f64| {
                DVec3::new(
                    value(first, scale),
                    value(first + 1, scale),
                    value(first + 2, scale),
                )
            };
            loads.push(WallLoad {
                force: v(0, self.force_scale),
                torque: v(3, self.torque_scale),
                contacts: word(base + 12),
            });
            servos.push((
                f32::from_bits(word(base + 13)),
                f32::from_bits(word(base + 14)),
            ));
        }
        (loads, servos)
    }
}

/// The walls' uniforms and the servo pass of one `gpu-grid` engine.
pub struct GpuWalls {
    physics: Physics,
    /// `WallSet`.
    set: wgpu::Buffer,
    /// `WallPoses` for each step of a batch, `pose_stride` bytes apart.
    poses: wgpu::Buffer,
    pose_stride: u32,
    /// Group 3 of the detection pass: the set and the poses.
    pub layout: wgpu::BindGroupLayout,
    pub group: wgpu::BindGroup,
    /// The meshes' rows (`walls_mesh.wgsl`), when there are meshes.
    _meshes: Option<wgpu::Buffer>,
    servo: Option<ServoPass>,
    pub readout: LoadReadout,
    /// Steps whose poses have been written (the engine's steps recorded).
    recorded: u64,
}

/// The servo pass: its pipeline, its group 1 (the counters) and group 3
/// (the set, the poses, `servo_state`).
struct ServoPass {
    pipeline: wgpu::ComputePipeline,
    counters: wgpu::BindGroup,
    group: wgpu::BindGroup,
    state: wgpu::Buffer,
    walls: u64,
}

/// Group 3's entries in the detection pass (the meshes' rows at 3 when
/// there are meshes).
pub fn layout_entries(meshes: bool) -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut e = vec![uniform_entry(0), dynamic_uniform_entry(1, POSES_BYTES)];
    if meshes {
        e.push(storage_entry(3, true));
    }
    e
}

impl GpuWalls {
    /// The walls of `physics` for an engine on `state`; `counters` binds
    /// the step counters (`counter_bytes` at a dynamic offset), `source`
    /// is the grid module.
    pub fn new(
        ctx: &GpuContext,
        physics: &Physics,
        state: &ParticleState,
        counters: wgpu::BindingResource<'_>,
        counter_size: u64,
        source: &str,
        batch: u32,
    ) -> Result<Self, Error> {
        let walls: &Walls = &physics.walls;
        if walls.len() > MAX_WALLS {
            return Err(Error::invalid(format!(
                "{} walls: at most {MAX_WALLS} are supported",
                walls.len()
            )));
        }
        let readout = LoadReadout::new(physics, state);
        let servos = physics.start_servos();
        let mut rows: Vec<Row> = vec![[0; 4]; (SET_BYTES / 16) as usize];
        rows[0] = [walls.len() as u32, u32::from(walls.servos()), 0, 0];
        rows[1] = [
            readout.force_scale as f32,
            readout.torque_scale as f32,
            physics.params.dt,
            CREASE_DEGREES.to_radians().cos(),
        ]
        .map(f32::to_bits);
        let servo_rows: Vec<Row> = (0..walls.len())
            .map(|k| [servos.shift[k] as f32, servos.speed[k] as f32, 0.0, 0.0].map(f32::to_bits))
            .collect();
        rows[2..2 + walls.len()].copy_from_slice(&servo_rows);
        let mut mesh_rows: Vec<Row> = Vec::new();
        for ((k, w), first) in walls.list.iter().enumerate().zip(walls.first_ids()) {
            let at = 2 + MAX_WALLS + k * RECORD_ROWS;
            rows[at..at + RECORD_ROWS].copy_from_slice(&record(
                &w.shape,
                w.side,
                w.body,
                first,
                w.torque_about,
                w.servo,
                &mut mesh_rows,
            )?);
        }
        let meshes = walls.meshes();
        let mesh_bytes = mesh_rows.len() as u64 * 16;
        if mesh_bytes > ctx.max_storage_bytes() {
            return Err(Error::invalid(format!(
                "the walls' meshes take {:.1} MiB on the GPU ({} triangles) and this adapter \
                 ({}) binds at most {:.1} MiB in one buffer: use coarser meshes, or \
                 --engine cpu-grid",
                mesh_bytes as f64 / 1048576.0,
                walls
                    .list
                    .iter()
                    .map(|w| match &w.shape {
                        Shape::Mesh(m) => m.triangles(),
                        _ => 0,
                    })
                    .sum::<usize>(),
                ctx.describe(),
                ctx.max_storage_bytes() as f64 / 1048576.0
            )));
        }
        let device = &ctx.device;
        let mesh_buffer = meshes.then(|| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("wall meshes"),
                contents: bytemuck::cast_slice(&mesh_rows),
                usage: wgpu::BufferUsages::STORAGE,
            })
        });
        let set = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("walls"),
            contents: bytemuck::cast_slice(&rows),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let limits = ctx.limits();
        let pose_stride =
            (POSES_BYTES as u32).next_multiple_of(limits.min_uniform_buffer_offset_alignment);
        // A slot a step of a batch; one, never written, without walls.
        let slots = if walls.is_empty() { 1 } else { batch };
        let poses_size = u64::from(pose_stride) * u64::from(slots);
        if poses_size > limits.max_buffer_size {
            return Err(Error::invalid(format!(
                "the walls' poses take {poses_size} bytes a batch and this adapter ({}) allows \
                 buffers of {} bytes: choose --engine cpu-grid",
                ctx.describe(),
                limits.max_buffer_size
            )));
        }
        let poses = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("wall poses"),
            size: poses_size,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let pose_binding = || {
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &poses,
                offset: 0,
                size: wgpu::BufferSize::new(POSES_BYTES),
            })
        };
        let entries = layout_entries(meshes);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("walls"),
            entries: &entries,
        });
        let group = bind_numbered(ctx, "walls", &layout, &entries, |b| match b {
            0 => set.as_entire_binding(),
            1 => pose_binding(),
            _ => mesh_buffer
                .as_ref()
                .expect("bound only with meshes")
                .as_entire_binding(),
        });
        let servo = if walls.servos() {
            let state_bytes: Vec<u8> = bytemuck::cast_slice(&servo_rows).to_vec();
            let state = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("servo state"),
                contents: &state_bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            });
            let e1 = vec![dynamic_storage_entry(1, counter_size)];
            let e3 = vec![
                uniform_entry(0),
                dynamic_uniform_entry(1, POSES_BYTES),
                storage_entry(2, false),
            ];
            let l1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("servo counters"),
                entries: &e1,
            });
            let l3 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("servo walls"),
                entries: &e3,
            });
            let pipeline = compute_pipeline_with(
                ctx,
                "servo_walls",
                source,
                "servo_walls",
                &[None, Some((&l1, &e1[..])), None, Some((&l3, &e3[..]))],
                MAX_WALLS as u32,
            )?;
            let counters = bind_numbered(ctx, "servo counters", &l1, &e1, |_| counters.clone());
            let group = bind_numbered(ctx, "servo walls", &l3, &e3, |b| match b {
                0 => set.as_entire_binding(),
                1 => pose_binding(),
                _ => state.as_entire_binding(),
            });
            Some(ServoPass {
                pipeline,
                counters,
                group,
                state,
                walls: walls.len() as u64,
            })
        } else {
            None
        };
        Ok(GpuWalls {
            physics: physics.clone(),
            set,
            poses,
            pose_stride,
            layout,
            group,
            _meshes: mesh_buffer,
            servo,
            readout,
            recorded: 0,
        })
    }

    /// Writes the poses of the next `steps` steps (slots 0…steps − 1),
    /// before the batch that runs them is submitted.
    pub fn prepare(&mut self, ctx: &GpuContext, steps: u32) {
        if self.physics.walls.is_empty() {
            self.recorded += u64::from(steps);
            return;
        }
        let rows_per_slot = self.pose_stride as usize / 16;
        let mut rows: Vec<Row> = vec![[0; 4]; rows_per_slot * steps as usize];
        for s in 0..steps as usize {
            let t = self.physics.time_at(self.recorded + s as u64);
            for (k, p) in self.physics.walls.at(t).iter().enumerate() {
                let at = s * rows_per_slot + k * POSE_ROWS;
                rows[at..at + POSE_ROWS].copy_from_slice(&pose_rows(p));
            }
        }
        ctx.queue
            .write_buffer(&self.poses, 0, bytemuck::cast_slice(&rows));
        self.recorded += u64::from(steps);
    }

    /// The dynamic offset of step `slot`'s poses (0 without walls: one
    /// slot, never read).
    pub fn offset(&self, slot: u32) -> u32 {
        if self.physics.walls.is_empty() {
            0
        } else {
            slot * self.pose_stride
        }
    }

    /// Records the servo pass of step `slot` (its counters at
    /// `counter_offset`) and the copy of the servos' new state into the
    /// set, for the next step's detection. Nothing without servos.
    pub fn record_servo(&self, encoder: &mut wgpu::CommandEncoder, slot: u32, counter_offset: u32) {
        let Some(servo) = &self.servo else { return };
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("servo walls"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&servo.pipeline);
            pass.set_bind_group(1, &servo.counters, &[counter_offset]);
            pass.set_bind_group(3, &servo.group, &[self.offset(slot)]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&servo.state, 0, &self.set, SERVO_OFFSET, servo.walls * 16);
    }

    /// Where the servos stand after a step whose (shift, speed) words were
    /// `read` (f32 on the GPU); `None` without servos.
    pub fn servos(&self, read: &[(f32, f32)]) -> Option<Servos> {
        self.servo.as_ref()?;
        if read.is_empty() {
            return Some(self.physics.start_servos());
        }
        let (shift, speed) = self
            .physics
            .walls
            .list
            .iter()
            .zip(read)
            .map(|(w, s)| match w.servo {
                Some(_) => (f64::from(s.0), f64::from(s.1)),
                None => (0.0, 0.0),
            })
            .unzip();
        Some(Servos { shift, speed })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_loads_read_back_as_their_sum() {
        // Two's-complement pairs as `add_fixed` leaves them: +3.5 N and
        // −1.25 N·m at the scales given, and a count.
        let r = LoadReadout {
            walls: 1,
            force_scale: 1024.0,
            torque_scale: 64.0,
        };
        let mut words = vec![0u32; 4 + LOAD_WORDS as usize];
        let put = |w: &mut Vec<u32>, k: usize, v: i64| {
            w[4 + 2 * k] = v as u64 as u32;
            w[4 + 2 * k + 1] = ((v as u64) >> 32) as u32;
        };
        put(&mut words, 0, 3584);
        put(&mut words, 1, -(5i64 << 40));
        put(&mut words, 3, -80);
        words[4 + 12] = 7;
        words[4 + 13] = 0.5f32.to_bits();
        let bytes: Vec<u8> = bytemuck::cast_slice(&words).to_vec();
        let (loads, servos) = r.read(&bytes);
        assert_eq!(
            loads[0].force,
            DVec3::new(3.5, -(5i64 << 40) as f64 / 1024.0, 0.0)
        );
        assert_eq!(loads[0].torque.x, -1.25);
        assert_eq!(loads[0].contacts, 7);
        assert_eq!(servos[0], (0.5, 0.0));
    }

    #[test]
    fn the_mesh_query_holds_as_many_hits_as_the_cpus() {
        let want = format!(
            "const MESH_HITS: u32 = {}u;",
            crate::sim::geometry::mesh::HITS
        );
        assert!(include_str!("walls_mesh.wgsl").contains(&want), "{want}");
        let want = format!(
            "const MESH_CONTACTS: u32 = {}u;",
            crate::sim::geometry::mesh::MESH_CONTACTS
        );
        assert!(include_str!("walls_mesh.wgsl").contains(&want), "{want}");
        let want = format!("const LOAD_WORDS: u32 = {LOAD_WORDS}u;");
        assert!(include_str!("walls.wgsl").contains(&want), "{want}");
        let want = format!("const MAX_WALLS: u32 = {MAX_WALLS}u;");
        assert!(include_str!("walls.wgsl").contains(&want), "{want}");
        let want = format!(
            "const FIRST_WALL_ID: u32 = {:#010x}u;",
            crate::sim::geometry::FIRST_WALL_ID
        );
        assert!(include_str!("walls.wgsl").contains(&want), "{want}");
    }

    #[test]
    fn scales_are_powers_of_two_from_the_lightest_weight_and_the_lever() {
        let mut state = ParticleState::default();
        state.positions.push(glam::Vec4::new(3.0, 0.0, 0.0, 1.0));
        state.velocities.push(glam::Vec4::new(0.0, 0.0, 0.0, 2.0));
        let physics = Physics::single(crate::sim::SimParams::default());
        let r = LoadReadout::new(&physics, &state);
        let weight = 2.0 * 9.81;
        assert_eq!(r.force_scale.log2().fract(), 0.0);
        assert!(weight * r.force_scale <= f64::from(1u32 << 20));
        assert!(weight * r.force_scale > f64::from(1u32 << 19));
        assert_eq!(r.force_scale / r.torque_scale, 4.0);
    }
}
