//! Contact tables on the GPU (`contact.wgsl`): the mirror of
//! `sim::contact::ContactTables`, kept in GPU buffers and never read back
//! per step. Two copies ping-pong: a step's detection reads one and writes
//! the other. Tables are indexed by the sphere's original id.

use wgpu::util::DeviceExt;

use super::GpuContext;
use super::pipeline::storage_entry;
use crate::Error;
use crate::sim::SimParams;
use crate::sim::contact::ContactHistory;

/// The tables' buffers and the two bind groups (group 2 of the detection
/// shaders): `groups[k]` reads copy k and writes copy 1 − k.
pub struct GpuContactTables {
    pub layout: wgpu::BindGroupLayout,
    pub groups: [wgpu::BindGroup; 2],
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

/// Checks the tables for N spheres fit the device's storage-binding limit
/// before anything is allocated.
pub fn check_table_limits(ctx: &GpuContext, count: u32, params: &SimParams) -> Result<(), Error> {
    let slots = u64::from(slots_for(params));
    let bytes = u64::from(count) * slots * 32;
    let max = ctx.max_storage_bytes();
    if bytes > max {
        return Err(Error::invalid(format!(
            "N = {count} spheres with {slots} contact slots each needs {bytes} bytes of contact \
             history in one buffer, over this adapter's storage-buffer limit of {max} bytes: \
             use at most {} spheres, or fewer --contact-slots",
            max / (slots * 32)
        )));
    }
    Ok(())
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
                ],
            });
        let groups = [0usize, 1].map(|k| {
            super::pipeline::bind_buffers(
                ctx,
                "contact tables",
                &layout,
                &[
                    ids[k].as_entire_binding(),
                    hist[k].as_entire_binding(),
                    ids[1 - k].as_entire_binding(),
                    hist[1 - k].as_entire_binding(),
                ],
            )
        });
        ctx.check().map_err(|e| {
            Error::Gpu(format!(
                "allocating contact tables for {count} spheres: {e}"
            ))
        })?;
        Ok(GpuContactTables {
            layout,
            groups,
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
