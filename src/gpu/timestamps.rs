//! Timing compute passes with timestamp queries: two queries per pass
//! (start, end), resolved and read back once per batch of steps.

use std::time::Duration;

use super::GpuContext;

/// A query set and the buffer its results are resolved into.
pub struct PassTimer {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    capacity: u32,
    period_ns: f64,
}

impl PassTimer {
    /// Room for `passes` timed passes. `None` when the device has no
    /// timestamp queries.
    pub fn new(ctx: &GpuContext, passes: u32) -> Option<Self> {
        if !ctx.timestamps {
            return None;
        }
        let capacity = passes * 2;
        let query_set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: capacity,
        });
        let resolve = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamp resolve"),
            size: u64::from(capacity) * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(PassTimer {
            query_set,
            resolve,
            capacity,
            period_ns: f64::from(ctx.queue.get_timestamp_period()),
        })
    }

    /// Timestamp writes for pass number `pass` (0-based).
    pub fn writes(&self, pass: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        debug_assert!(pass * 2 + 1 < self.capacity);
        wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(pass * 2),
            end_of_pass_write_index: Some(pass * 2 + 1),
        }
    }

    /// Records the resolve of the first `passes` passes' queries.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder, passes: u32) {
        encoder.resolve_query_set(&self.query_set, 0..passes * 2, &self.resolve, 0);
    }

    /// Records a copy of the first `passes` passes' resolved timestamps
    /// into `dst` at `offset` (after [`PassTimer::resolve`]).
    pub fn copy_to(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        passes: u32,
        dst: &wgpu::Buffer,
        offset: u64,
    ) {
        encoder.copy_buffer_to_buffer(&self.resolve, 0, dst, offset, u64::from(passes) * 16);
    }

    /// Durations of the passes whose (start, end) ticks are in `bytes`.
    pub fn durations(&self, bytes: &[u8]) -> Vec<Duration> {
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(bytes);
        ticks
            .chunks_exact(2)
            .map(|t| {
                Duration::from_nanos((t[1].saturating_sub(t[0]) as f64 * self.period_ns) as u64)
            })
            .collect()
    }
}
