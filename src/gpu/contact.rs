//! Contact tables on the GPU (`contact.wgsl`): the mirror of
//! `sim::contact::ContactTables`, kept in GPU buffers and never read back
//! per step. Two copies ping-pong: a step's detection reads one and writes
//! the other. Tables are indexed by the sphere's original id.
//!
//! One storage binding may hold less than the tables (lavapipe: 128 MiB, so
//! 262,144 spheres of 16 slots): the ids are then cut into windows of
//! whole tables, each bound as ranges of the same two buffers, and the
//! engines dispatch detection once per window (`contact.wgsl`). The
//! buffers themselves are bounded by the device's largest buffer.

use wgpu::util::DeviceExt;

use super::GpuContext;
use super::pipeline::storage_entry;
use crate::Error;
use crate::sim::SimParams;
use crate::sim::contact::ContactHistory;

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
    ids: [wgpu::Buffer; 2],
    hist: [wgpu::Buffer; 2],
    slots: u32,
    count: u32,
}

/// Slots per sphere a run with `params` keeps (0 without history).
pub fn slots_for(params: &SimParams) -> u32 {
    if params.needs_history() {
        params.contact_slots
    } else {
        0
    }
}

/// Checks the tables for N spheres fit the device's largest buffer (each
/// copy is one buffer, bound window by window) before anything is
/// allocated.
pub fn check_table_limits(ctx: &GpuContext, count: u32, params: &SimParams) -> Result<(), Error> {
    let slots = u64::from(slots_for(params));
    let bytes = u64::from(count) * slots * 32;
    let max = ctx.limits().max_buffer_size;
    if bytes > max {
        return Err(Error::invalid(format!(
            "N = {count} spheres with {slots} contact slots each needs {bytes} bytes of contact \
             history in one buffer, over this adapter's largest buffer of {max} bytes: use at \
             most {} spheres, or fewer --contact-slots",
            max / (slots * 32)
        )));
    }
    window_spheres(ctx, slots as u32)?;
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
    let per = u64::from(slots) * 4;
    // The ids' offsets are the stricter (4 bytes a slot against 32).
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

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

impl GpuContactTables {
    /// Tables for `count` spheres, copy 0 starting from `history` (original
    /// order, checked to fit) or empty.
    pub fn new(
        ctx: &GpuContext,
        count: u32,
        params: &SimParams,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        check_table_limits(ctx, count, params)?;
        let slots = slots_for(params);
        let entries = u64::from(count) * u64::from(slots.max(1));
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
        let (ids0, hist0) = match given {
            Some(h) => (
                upload("contact ids a", bytemuck::cast_slice(&h.ids)),
                upload("contact history a", bytemuck::cast_slice(&h.hist)),
            ),
            None => (
                make("contact ids a", entries * 4, 0xff),
                make("contact history a", entries * 32, 0),
            ),
        };
        let ids = [ids0, make("contact ids b", entries * 4, 0xff)];
        let hist = [hist0, make("contact history b", entries * 32, 0)];
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("contact tables"),
                entries: &[
                    storage_entry(0, true),
                    storage_entry(1, true),
                    storage_entry(2, false),
                    storage_entry(3, false),
                    super::pipeline::uniform_entry(4),
                ],
            });
        let per = window_spheres(ctx, slots)?.min(count.max(1));
        let windows: Vec<TableWindow> = (0..count.max(1).div_ceil(per))
            .map(|w| TableWindow {
                first: w * per,
                count: per.min(count.max(1) - w * per),
                _pad: [0; 2],
            })
            .collect();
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
        // Without history the tables are placeholders: bind them whole.
        fn range<'b>(
            b: &'b wgpu::Buffer,
            w: &TableWindow,
            slots: u32,
            bytes_per: u64,
        ) -> wgpu::BindingResource<'b> {
            if slots == 0 {
                return b.as_entire_binding();
            }
            let per = u64::from(slots) * bytes_per;
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: b,
                offset: u64::from(w.first) * per,
                size: std::num::NonZeroU64::new(u64::from(w.count) * per),
            })
        }
        let groups = [0usize, 1].map(|k| {
            windows
                .iter()
                .zip(&uniforms)
                .map(|(w, u)| {
                    super::pipeline::bind_buffers(
                        ctx,
                        "contact tables",
                        &layout,
                        &[
                            range(&ids[k], w, slots, 4),
                            range(&hist[k], w, slots, 32),
                            range(&ids[1 - k], w, slots, 4),
                            range(&hist[1 - k], w, slots, 32),
                            u.as_entire_binding(),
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
            ids,
            hist,
            slots,
            count,
        })
    }

    /// Copies copy `current` back (the tables the last step wrote).
    pub fn download(&self, ctx: &GpuContext, current: usize) -> Result<ContactHistory, Error> {
        if self.slots == 0 {
            return Ok(ContactHistory::default());
        }
        let entries = u64::from(self.count) * u64::from(self.slots);
        Ok(ContactHistory {
            slots: self.slots as usize,
            ids: bytemuck::pod_collect_to_vec(&ctx.read_buffer(&self.ids[current], entries * 4)?),
            hist: bytemuck::pod_collect_to_vec(
                &ctx.read_buffer(&self.hist[current], entries * 32)?,
            ),
        })
    }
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
