//! Contact tables on the GPU (`contact.wgsl`): the mirror of
//! `sim::history::ContactTables`, kept in GPU buffers and never read back
//! per step. Two copies ping-pong: a step's detection reads one and writes
//! the other. Tables are indexed by the sphere's original id.
//!
//! A slot is 32 bytes, two `vec4<u32>`: (tangential.xyz, twist) and
//! (rolling.xyz, partner id), the floats as bits. Keeping the partner ids
//! inside the entries makes each copy one storage binding: browsers allow a
//! shader stage 8 or 10 (`gpu-brute`'s detection needs 10 with them).
//!
//! One storage binding may hold less than the tables (lavapipe: 128 MiB, so
//! 262,144 spheres of 16 slots): the ids are then cut into windows of
//! whole tables, each bound as a range of a buffer, and the engines
//! dispatch detection once per window (`contact.wgsl`). Each copy is as
//! many buffers as the device's largest buffer needs (lavapipe: 2 GiB,
//! 4,194,304 spheres of 16 slots a buffer), each holding whole windows, so
//! the tables are bounded by GPU memory alone.

use wgpu::util::DeviceExt;

use super::GpuContext;
use super::pipeline::storage_entry;
use crate::Error;
use crate::sim::Physics;
use crate::sim::history::ContactHistory;

/// A window of sphere ids whose tables one bind group binds (mirrors
/// `TableWindow` in `contact.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TableWindow {
    pub first: u32,
    pub count: u32,
    pub _pad: [u32; 2],
}

/// The tables' buffers and their bind groups (group 2 of the detection
/// shaders): `groups[k][w]` reads copy k and writes copy 1 − k, for the
/// spheres of window w.
pub struct GpuContactTables {
    pub layout: wgpu::BindGroupLayout,
    pub groups: [Vec<wgpu::BindGroup>; 2],
    /// The windows, in order; one that spans every sphere when the tables
    /// fit one binding.
    pub windows: Vec<TableWindow>,
    /// Each copy's buffers: buffer b holds windows `b·per_buffer..`.
    tables: [Vec<wgpu::Buffer>; 2],
    per_buffer: usize,
    slots: u32,
}

/// Slots per sphere a run with `params` keeps (0 without history).
pub fn slots_for(params: &Physics) -> u32 {
    if params.needs_history() {
        params.contact_slots
    } else {
        0
    }
}

/// Checks, before anything is allocated, that one sphere's table fits a
/// window (the tables of any N are then bound window by window, in as many
/// buffers as they need).
pub fn check_table_limits(ctx: &GpuContext, params: &Physics) -> Result<(), Error> {
    window_spheres(ctx, slots_for(params))?;
    Ok(())
}

/// Spheres whose tables one binding holds: as many as the storage-binding
/// limit allows (`JOSTLE_TABLE_WINDOW` lowers it, for the tests of many
/// windows), a multiple of what keeps each window's offsets aligned.
fn window_spheres(ctx: &GpuContext, slots: u32) -> Result<u32, Error> {
    if slots == 0 {
        return Ok(u32::MAX);
    }
    let l = ctx.limits();
    let align = u64::from(l.min_storage_buffer_offset_alignment.max(4));
    let per = u64::from(slots) * 32;
    let step = align / gcd(align, per);
    let mut fit = ctx.max_storage_bytes() / (u64::from(slots) * 32);
    if let Some(w) = std::env::var("JOSTLE_TABLE_WINDOW")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        fit = fit.min(w.max(1));
    }
    let spheres = fit / step * step;
    if spheres == 0 {
        return Err(Error::invalid(format!(
            "{slots} contact slots a sphere do not fit this adapter's storage binding of {} \
             bytes in windows of {step} spheres: use fewer --contact-slots",
            ctx.max_storage_bytes()
        )));
    }
    Ok(spheres.min(u64::from(u32::MAX)) as u32)
}

/// Each table buffer's first sphere and sphere count: buffer b holds
/// windows `b·per_buffer..(b + 1)·per_buffer`.
fn buffer_spans(
    windows: &[TableWindow],
    per_buffer: usize,
) -> impl Iterator<Item = (u64, u64)> + '_ {
    windows.chunks(per_buffer).map(|ws| {
        let spheres = ws.iter().map(|w| u64::from(w.count)).sum();
        (u64::from(ws[0].first), spheres)
    })
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

impl GpuContactTables {
    /// Tables for `count` spheres, copy 0 starting from `history` (original
    /// order, checked to fit) or empty, and `params`' pair table as their
    /// uniform.
    pub fn new(
        ctx: &GpuContext,
        count: u32,
        params: &Physics,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        check_table_limits(ctx, params)?;
        let pairs = &params.pairs;
        pairs.validate()?;
        let slots = slots_for(params);
        let make =
            |label: &str, bytes: u64, fill: u8| filled_buffer(&ctx.device, label, bytes, fill);
        let upload = |label: &str, bytes: &[u8]| {
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                })
        };
        let given = match history {
            Some(h) => {
                h.check_for(count as usize, params)?;
                (slots > 0).then_some(h)
            }
            None => None,
        };
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("contact tables"),
                entries: &layout_entries(),
            });
        let per = window_spheres(ctx, slots)?.min(count.max(1));
        let windows: Vec<TableWindow> = (0..count.max(1).div_ceil(per))
            .map(|w| TableWindow {
                first: w * per,
                count: per.min(count.max(1) - w * per),
                _pad: [0; 2],
            })
            .collect();
        // Whole windows a buffer: as many as the largest buffer holds.
        let sphere_bytes = u64::from(slots.max(1)) * 32;
        let window_bytes = u64::from(per) * sphere_bytes;
        let per_buffer = if slots == 0 {
            windows.len()
        } else {
            ((ctx.limits().max_buffer_size / window_bytes) as usize).max(1)
        };
        // Every byte 0xff: every slot's id is EMPTY (its floats are never
        // read before a step writes them). Without history the tables are
        // never indexed: one entry each, so that they bind whatever N is.
        let packed = given.map(pack);
        let copy = |k: usize| -> Vec<wgpu::Buffer> {
            let label = if k == 0 {
                "contact table a"
            } else {
                "contact table b"
            };
            buffer_spans(&windows, per_buffer)
                .map(|(first, spheres)| {
                    if slots == 0 {
                        return make(label, 32, 0xff);
                    }
                    // In slots; a slot is 32 bytes, two words of `pack`.
                    let first = first * u64::from(slots);
                    let len = spheres * u64::from(slots);
                    match (&packed, k) {
                        (Some(words), 0) => upload(
                            label,
                            bytemuck::cast_slice(
                                &words[2 * first as usize..2 * (first + len) as usize],
                            ),
                        ),
                        _ => make(label, len * 32, 0xff),
                    }
                })
                .collect()
        };
        let tables = [copy(0), copy(1)];
        let uniforms: Vec<wgpu::Buffer> = windows
            .iter()
            .map(|w| {
                ctx.device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("contact table window"),
                        contents: bytemuck::bytes_of(w),
                        usage: wgpu::BufferUsages::UNIFORM,
                    })
            })
            .collect();
        let pair_uniform = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("pair table"),
                contents: &pairs.uniform_bytes(),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        // Window w: a range of its buffer (without history the
        // placeholders, whole).
        let range = |k: usize, w: usize| -> wgpu::BindingResource<'_> {
            let b = &tables[k][w / per_buffer];
            if slots == 0 {
                return b.as_entire_binding();
            }
            let window = &windows[w];
            let first = u64::from(windows[w / per_buffer * per_buffer].first);
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: b,
                offset: (u64::from(window.first) - first) * sphere_bytes,
                size: std::num::NonZeroU64::new(u64::from(window.count) * sphere_bytes),
            })
        };
        let groups = [0usize, 1].map(|k| {
            (0..windows.len())
                .map(|w| {
                    super::pipeline::bind_buffers(
                        ctx,
                        "contact tables",
                        &layout,
                        &[
                            range(k, w),
                            range(1 - k, w),
                            uniforms[w].as_entire_binding(),
                            pair_uniform.as_entire_binding(),
                        ],
                    )
                })
                .collect()
        });
        ctx.check().map_err(|e| {
            Error::Gpu(format!(
                "allocating contact tables for {count} spheres: {e}"
            ))
        })?;
        Ok(GpuContactTables {
            layout,
            groups,
            windows,
            tables,
            per_buffer,
            slots,
        })
    }

    /// Copies copy `current` back (the tables the last step wrote).
    pub fn download(&self, ctx: &GpuContext, current: usize) -> Result<ContactHistory, Error> {
        let mut bytes = ctx.read_buffers(&self.parts(current))?.into_iter();
        Ok(self.history_from(&mut bytes))
    }

    /// Copy `current` of the tables, buffer by buffer with the bytes each
    /// holds, for a read back (none without history).
    pub fn parts(&self, current: usize) -> Vec<(&wgpu::Buffer, u64)> {
        if self.slots == 0 {
            return Vec::new();
        }
        let per_sphere = u64::from(self.slots) * 32;
        buffer_spans(&self.windows, self.per_buffer)
            .zip(&self.tables[current])
            .map(|((_, spheres), b)| (b, spheres * per_sphere))
            .collect()
    }

    /// The tables from the next items of `bytes`, one a buffer of
    /// [`GpuContactTables::parts`].
    pub fn history_from(&self, bytes: &mut impl Iterator<Item = Vec<u8>>) -> ContactHistory {
        let mut words: Vec<[u32; 4]> = Vec::new();
        if self.slots > 0 {
            for _ in 0..self.tables[0].len() {
                let b = bytes.next().unwrap_or_default();
                words.extend(bytemuck::pod_collect_to_vec::<u8, [u32; 4]>(&b));
            }
        }
        unpack(&words, self.slots as usize)
    }
}

/// The tables' bind group (group 2 of the detecting shaders): the old and
/// the new copy of a window, the window, and the pair table.
pub fn layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![
        storage_entry(0, true),
        storage_entry(1, false),
        super::pipeline::uniform_entry(2),
        super::pipeline::uniform_entry(3),
    ]
}

/// `history` in the GPU's slot layout: per slot (tangential.xyz, twist) and
/// (rolling.xyz, partner id), as bits. The second word's w of `history`
/// is always 0 (`TableWrite`), so nothing is lost.
fn pack(history: &ContactHistory) -> Vec<[u32; 4]> {
    history
        .hist
        .chunks_exact(2)
        .zip(&history.ids)
        .flat_map(|(pair, &id)| {
            let [a, b] = [pair[0], pair[1]].map(|v| v.to_array().map(f32::to_bits));
            [a, [b[0], b[1], b[2], id]]
        })
        .collect()
}

/// The inverse of [`pack`].
fn unpack(words: &[[u32; 4]], slots: usize) -> ContactHistory {
    let float = |w: [u32; 4]| glam::Vec4::from_array(w.map(f32::from_bits));
    let mut ids = Vec::with_capacity(words.len() / 2);
    let mut hist = Vec::with_capacity(words.len());
    for pair in words.chunks_exact(2) {
        ids.push(pair[1][3]);
        hist.push(float(pair[0]));
        hist.push(float([pair[1][0], pair[1][1], pair[1][2], 0f32.to_bits()]));
    }
    let mut history = ContactHistory { slots, ids, hist };
    // The shaders end a table with one EMPTY; what follows it is stale.
    history.end_at_first_empty();
    history
}

/// A storage buffer of `bytes` (at least 16), every byte `fill` (wgpu
/// zeroes new buffers, so zero needs no upload).
fn filled_buffer(device: &wgpu::Device, label: &str, bytes: u64, fill: u8) -> wgpu::Buffer {
    let size = bytes.max(16);
    let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
    if fill == 0 {
        return device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        });
    }
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &vec![fill; size as usize],
        usage,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gpu_slot_layout_keeps_every_id_and_float_bit() {
        let history = ContactHistory {
            slots: 2,
            ids: vec![7, u32::MAX, u32::MAX - 1, 0],
            hist: (0..8)
                .map(|i| {
                    let f = i as f32;
                    let w = if i % 2 == 0 { -f - 0.5 } else { 0.0 };
                    // The free slot (sphere 0's second) holds zeros.
                    if (2..4).contains(&i) {
                        glam::Vec4::ZERO
                    } else {
                        glam::Vec4::new(f, -f * 1e-30, f32::MIN_POSITIVE * f, w)
                    }
                })
                .collect(),
        };
        let words = pack(&history);
        assert_eq!(words.len(), 8);
        assert_eq!(words[1][3], 7);
        assert_eq!(words[3][3], u32::MAX);
        let back = unpack(&words, 2);
        assert_eq!(back.ids, history.ids);
        let bits = |h: &ContactHistory| -> Vec<[u32; 4]> {
            h.hist
                .iter()
                .map(|v| v.to_array().map(f32::to_bits))
                .collect()
        };
        assert_eq!(bits(&back), bits(&history));
        // What a shader leaves after a table's EMPTY is stale: freed.
        let mut stale = words.clone();
        stale[1][3] = u32::MAX;
        let back = unpack(&stale, 2);
        assert_eq!(back.ids, [u32::MAX, u32::MAX, u32::MAX - 1, 0]);
        assert!(back.hist[..4].iter().all(|v| *v == glam::Vec4::ZERO));
        assert_eq!(bits(&back)[4..], bits(&history)[4..]);
    }
}
