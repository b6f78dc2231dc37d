//! Finding an adapter, opening a device, and the few helpers every GPU
//! engine needs (waiting, reading a buffer back, catching wgpu errors).

use std::sync::{Arc, Mutex};

use crate::Error;

/// What to tell a user who has no adapter.
pub const NO_ADAPTER_HELP: &str = "install a Vulkan driver: on Debian or Ubuntu without a GPU, \
     `apt-get install mesa-vulkan-drivers libvulkan1` gives Mesa's lavapipe software driver \
     (scripts/setup.sh does this), or run on the CPU with --engine cpu-grid";

/// Whether this thread may wait for the GPU: not in a browser (wasm32),
/// where a wait would never end.
fn may_block() -> Result<(), Error> {
    if cfg!(target_arch = "wasm32") {
        return Err(Error::Gpu(
            "waiting for the GPU is not possible in a browser: read results \
             asynchronously (GpuResident::record_steps_async, MapInFlight)"
                .into(),
        ));
    }
    Ok(())
}

/// An adapter and the device opened on it.
pub struct GpuContext {
    /// The instance the adapter came from: a window's surface must be made
    /// from it.
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Whether timestamp queries were enabled on the device.
    pub timestamps: bool,
    /// Errors wgpu reported that no error scope caught. wgpu's default is
    /// to panic on these; jostle collects them and returns them as
    /// [`Error::Gpu`] at the next [`GpuContext::check`].
    errors: Arc<Mutex<Vec<String>>>,
    /// Every compute pipeline built on the device, kept for its life
    /// (`gpu::pipeline::compute_pipeline_with`).
    pub(super) pipelines: Mutex<super::pipeline::PipelineCache>,
}

#[cfg(not(target_arch = "wasm32"))]
fn adapters_on(backends: wgpu::Backends) -> (wgpu::Instance, Vec<wgpu::Adapter>) {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    // `with_env` lets WGPU_BACKEND (vulkan, gl, …) override the backends.
    let instance = wgpu::Instance::new(desc.with_env());
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    (instance, adapters)
}

/// Whether an adapter is a software rasterizer (lavapipe, llvmpipe,
/// SwiftShader): its "GPU" work runs on the CPU.
pub fn is_software_adapter(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu
}

/// Every adapter wgpu can see, in the order [`GpuContext::new`] prefers
/// them (hardware GPUs before software ones). The primary backends
/// (Vulkan, Metal, DX12) are asked first and GL only when they have no
/// adapter: on Linux, probing EGL without a display prints warnings and
/// adds nothing Vulkan does not have. `WGPU_BACKEND` overrides both.
#[cfg(not(target_arch = "wasm32"))]
pub fn list_adapters() -> Vec<wgpu::Adapter> {
    instance_and_adapters().1
}

#[cfg(not(target_arch = "wasm32"))]
fn instance_and_adapters() -> (wgpu::Instance, Vec<wgpu::Adapter>) {
    let (mut instance, mut adapters) = adapters_on(wgpu::Backends::PRIMARY);
    if adapters.is_empty() {
        (instance, adapters) = adapters_on(wgpu::Backends::SECONDARY);
    }
    adapters.sort_by_key(|a| preference(&a.get_info()));
    (instance, adapters)
}

/// Lower is better.
#[cfg(not(target_arch = "wasm32"))]
fn preference(info: &wgpu::AdapterInfo) -> u8 {
    match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// One line naming an adapter: name, backend, device type.
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    // Browsers keep the name to themselves.
    let name = if info.name.is_empty() {
        "an unnamed adapter"
    } else {
        &info.name
    };
    format!("{name} ({:?}, {:?})", info.backend, info.device_type)
}

impl GpuContext {
    /// Opens the preferred adapter, or the first whose name contains
    /// `WGPU_ADAPTER_NAME` (case-insensitive) when that is set. The device
    /// gets the adapter's own limits (wgpu's defaults are tighter than most
    /// hardware) and timestamp queries when the adapter has them.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn new() -> Result<Self, Error> {
        Self::with_timestamps(true)
    }

    /// As [`GpuContext::new`]; with `timestamps` false the device is opened
    /// without timestamp queries even where the adapter has them, so the
    /// engines fall back to wall-clock timing (for drivers whose timestamps
    /// are broken, and to test that path).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn with_timestamps(timestamps: bool) -> Result<Self, Error> {
        Self::with_limits(timestamps, |_| {})
    }

    /// For process `local` of those on one node (a distributed run's local
    /// rank): the adapters of the kind [`GpuContext::new`] would choose
    /// (discrete GPUs where there are any), the `local`-th of them modulo
    /// their count, so that P processes on a node of G GPUs spread over
    /// them; with `WGPU_ADAPTER_NAME` set, that adapter, as for `new`.
    /// Returns the context, its index among those adapters and their
    /// count.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn for_local_rank(local: usize) -> Result<(Self, usize, usize), Error> {
        if std::env::var_os("WGPU_ADAPTER_NAME").is_some() {
            return Ok((Self::new()?, 0, 1));
        }
        let (instance, adapters) = instance_and_adapters();
        let Some(best) = adapters.first().map(|a| preference(&a.get_info())) else {
            return Err(Error::NoGpu(format!(
                "no GPU adapter found: {NO_ADAPTER_HELP}"
            )));
        };
        let mut alike: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| preference(&a.get_info()) == best)
            .collect();
        let (count, index) = (alike.len(), local % alike.len());
        let adapter = alike.swap_remove(index);
        let limits = adapter.limits();
        let ctx = pollster::block_on(Self::open_with(instance, adapter, true, limits))?;
        Ok((ctx, index, count))
    }

    /// As [`GpuContext::with_timestamps`], the device opened with the
    /// adapter's limits as `tighten` leaves them (lowered only: a device
    /// cannot get more than its adapter has). Tests use it to run the
    /// engines under a browser's limits (10 storage buffers per stage).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn with_limits(
        timestamps: bool,
        tighten: impl FnOnce(&mut wgpu::Limits),
    ) -> Result<Self, Error> {
        let (instance, adapters) = instance_and_adapters();
        let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(want) => {
                let want = want.to_lowercase();
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&want))
                    .ok_or_else(|| {
                        Error::NoGpu(format!(
                            "WGPU_ADAPTER_NAME={want:?} matches no adapter (found: {}); \
                             unset it or pick one that `jostle info` lists",
                            if names.is_empty() {
                                "none".into()
                            } else {
                                names.join(", ")
                            }
                        ))
                    })?
            }
            Err(_) => adapters
                .into_iter()
                .next()
                .ok_or_else(|| Error::NoGpu(format!("no GPU adapter found: {NO_ADAPTER_HELP}")))?,
        };
        let mut limits = adapter.limits();
        tighten(&mut limits);
        pollster::block_on(Self::open_with(instance, adapter, timestamps, limits))
    }

    /// Opens a device on `adapter` (from `instance`) with the adapter's own
    /// limits, and timestamp queries when `timestamps` is set and the
    /// adapter has them. Async because a browser cannot block on it: the
    /// web build (`web/`) awaits it, [`GpuContext::with_timestamps`] blocks
    /// on it.
    pub async fn open(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        timestamps: bool,
    ) -> Result<Self, Error> {
        let limits = adapter.limits();
        Self::open_with(instance, adapter, timestamps, limits).await
    }

    /// As [`GpuContext::open`], with the device's limits given.
    pub async fn open_with(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        timestamps: bool,
        limits: wgpu::Limits,
    ) -> Result<Self, Error> {
        let info = adapter.get_info();
        let timestamps = timestamps && adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let required_features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("jostle"),
                required_features,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| {
                Error::NoGpu(format!(
                    "could not open a device on {}: {e}",
                    describe_adapter(&info)
                ))
            })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            sink.lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(e.to_string());
        }));
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
            timestamps,
            errors,
            pipelines: Mutex::default(),
        })
    }

    /// Name, backend and type of the adapter.
    pub fn describe(&self) -> String {
        describe_adapter(&self.info)
    }

    /// True for a software adapter (lavapipe, llvmpipe, WARP): its timings
    /// are CPU timings, not GPU ones.
    pub fn is_software(&self) -> bool {
        is_software_adapter(&self.info)
    }

    /// The device's limits.
    pub fn limits(&self) -> wgpu::Limits {
        self.device.limits()
    }

    /// GPU memory this device has allocated now, (buffers, textures), in
    /// bytes, as wgpu's internal counters keep it (the `counters` feature;
    /// zero where a backend does not count).
    pub fn memory_in_use(&self) -> (u64, u64) {
        let c = self.device.get_internal_counters();
        let read = |x: isize| x.max(0) as u64;
        (
            read(c.hal.buffer_memory.read()),
            read(c.hal.texture_memory.read()),
        )
    }

    /// Largest buffer a shader may bind as storage, in bytes.
    pub fn max_storage_bytes(&self) -> u64 {
        let l = self.limits();
        l.max_storage_buffer_binding_size.min(l.max_buffer_size)
    }

    /// Returns the errors wgpu reported since the last check, if any.
    pub fn check(&self) -> Result<(), Error> {
        let mut errors = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        if errors.is_empty() {
            return Ok(());
        }
        let msg = errors.join("; ");
        errors.clear();
        Err(Error::Gpu(msg))
    }

    /// Blocks until all submitted work is done. In a browser (wasm32)
    /// nothing may block on the GPU: there this is an error, and the page
    /// reads results through [`GpuResident::record_steps_async`](super::GpuResident::record_steps_async).
    pub fn wait(&self) -> Result<(), Error> {
        may_block()?;
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the device failed: {e}")))?;
        self.check()
    }

    /// Copies `size` bytes from the start of `buffer` (which needs
    /// `COPY_SRC`) into host memory, through a staging buffer.
    pub fn read_buffer(&self, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, Error> {
        Ok(self.read_buffers(&[(buffer, size)])?.remove(0))
    }

    /// As [`read_buffer`](Self::read_buffer) for several buffers at once:
    /// one staging buffer, one submission, one wait (each wait costs a
    /// round trip, which dominates small read-backs).
    pub fn read_buffers(&self, parts: &[(&wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>, Error> {
        let mut encoder = self.device.create_command_encoder(&Default::default());
        let reads = self.record_reads(&mut encoder, parts);
        self.queue.submit([encoder.finish()]);
        let mut out = Vec::with_capacity(parts.len());
        for stage in &reads.stages {
            let bytes = self.map_read(&stage.staging)?;
            stage.split(&bytes, &mut out);
        }
        Ok(out)
    }

    /// Records copies of `parts` (each buffer's first bytes; `COPY_SRC`)
    /// into staging buffers (as few as the device's largest buffer allows),
    /// for a caller that reads them back without waiting:
    /// [`PendingReads::start`] after the submission, then
    /// [`PendingReads::try_take`].
    pub fn record_reads(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        parts: &[(&wgpu::Buffer, u64)],
    ) -> PendingReads {
        let max = self.limits().max_buffer_size;
        // Parts packed into stages: (first part, offsets and lengths).
        let mut plan: Vec<Vec<(u64, u64)>> = vec![Vec::new()];
        let mut total = 0u64;
        for (_, size) in parts {
            let padded = size.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
            if total > 0 && total + padded > max {
                plan.push(Vec::new());
                total = 0;
            }
            plan.last_mut().expect("one stage").push((total, *size));
            total += padded;
        }
        let mut next = parts.iter();
        let stages = plan
            .into_iter()
            .map(|spans| {
                let size = spans.last().map_or(0, |&(at, len)| {
                    at + len.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT)
                });
                let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: size.max(4),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                for &(at, len) in &spans {
                    let (buffer, _) = next.next().expect("a part per span");
                    if len > 0 {
                        encoder.copy_buffer_to_buffer(buffer, 0, &staging, at, len);
                    }
                }
                Stage {
                    staging,
                    spans,
                    map: None,
                    bytes: Mutex::new(None),
                }
            })
            .collect();
        PendingReads { stages }
    }

    /// Waits for the GPU, maps all of `buffer` (which needs `MAP_READ`),
    /// copies it out and unmaps it.
    pub fn map_read(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>, Error> {
        // First, so that in a browser this fails before mapping anything.
        may_block()?;
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|_| Error::Gpu("buffer mapping was dropped".into()))?
            .map_err(|e| Error::Gpu(format!("mapping a buffer for reading failed: {e}")))?;
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("reading a mapped buffer failed: {e}")))?
            .to_vec();
        buffer.unmap();
        Ok(bytes)
    }
}

/// Copies of several buffers on their way back in staging buffers
/// ([`GpuContext::record_reads`]).
pub struct PendingReads {
    stages: Vec<Stage>,
}

/// One staging buffer: the parts it holds (offset, length), its mapping
/// once started, its bytes once mapped.
struct Stage {
    staging: wgpu::Buffer,
    spans: Vec<(u64, u64)>,
    map: Option<MapInFlight>,
    bytes: Mutex<Option<Vec<u8>>>,
}

impl Stage {
    fn split(&self, bytes: &[u8], out: &mut Vec<Vec<u8>>) {
        for &(at, len) in &self.spans {
            out.push(bytes[at as usize..(at + len) as usize].to_vec());
        }
    }
}

impl PendingReads {
    /// Starts mapping, once the encoder the copies are in is submitted.
    pub fn start(&mut self) {
        for s in &mut self.stages {
            s.map = Some(MapInFlight::start(&s.staging));
        }
    }

    /// The parts' bytes, in order, once every staging buffer is mapped;
    /// `None` before (or before [`PendingReads::start`]).
    pub fn try_take(&self) -> Result<Option<Vec<Vec<u8>>>, Error> {
        let mut ready = true;
        for s in &self.stages {
            let Some(map) = &s.map else {
                return Ok(None);
            };
            let mut bytes = s.bytes.lock().unwrap_or_else(|p| p.into_inner());
            if bytes.is_none() {
                *bytes = map.try_read(&s.staging)?;
            }
            ready &= bytes.is_some();
        }
        if !ready {
            return Ok(None);
        }
        let mut out = Vec::new();
        for s in &self.stages {
            let bytes = s.bytes.lock().unwrap_or_else(|p| p.into_inner());
            s.split(bytes.as_deref().unwrap_or_default(), &mut out);
        }
        Ok(Some(out))
    }
}

/// A buffer being mapped for reading without anyone waiting (a browser
/// cannot): [`MapInFlight::start`] after the submission that fills it,
/// then [`MapInFlight::try_read`] until the bytes are there.
pub struct MapInFlight(Arc<Mutex<Option<Result<(), String>>>>);

impl MapInFlight {
    /// Starts mapping all of `buffer` (which needs `MAP_READ`).
    pub fn start(buffer: &wgpu::Buffer) -> Self {
        let cell = Arc::new(Mutex::new(None));
        let sink = cell.clone();
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            *sink.lock().unwrap_or_else(|p| p.into_inner()) = Some(r.map_err(|e| e.to_string()));
        });
        MapInFlight(cell)
    }

    /// `buffer`'s bytes once mapped (it is unmapped again), `None` before.
    /// Natively `device.poll` moves the mapping on; in a browser its event
    /// loop does.
    pub fn try_read(&self, buffer: &wgpu::Buffer) -> Result<Option<Vec<u8>>, Error> {
        let Some(outcome) = self.0.lock().unwrap_or_else(|p| p.into_inner()).take() else {
            return Ok(None);
        };
        outcome.map_err(|m| Error::Gpu(format!("mapping a buffer for reading failed: {m}")))?;
        let bytes = buffer
            .slice(..)
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("reading a mapped buffer failed: {e}")))?
            .to_vec();
        buffer.unmap();
        Ok(Some(bytes))
    }
}
