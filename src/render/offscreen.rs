//! Rendering without a window: a colour and a depth texture, read back
//! into an image, and PNGs written atomically.

use std::path::Path;

use super::{DEPTH_FORMAT, OFFSCREEN_FORMAT, OVERLAY_FORMAT, TargetViews};
use crate::Error;
use crate::gpu::GpuContext;

/// An offscreen colour (sRGB) + depth target of a fixed size.
pub struct OffscreenTarget {
    colour: wgpu::Texture,
    /// sRGB view, for the 3D pass (it writes linear colour).
    colour_view: wgpu::TextureView,
    /// Plain view of the same texels, for the egui overlay.
    overlay_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    size: (u32, u32),
}

impl OffscreenTarget {
    /// Checks the size against the device (0 or beyond its texture limit is
    /// an error naming the limit) and makes the textures.
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Result<Self, Error> {
        let max = ctx.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::invalid(format!(
                "image size {width}×{height} is out of range: each side must be 1 to {max} \
                 pixels on this adapter (--width, --height)"
            )));
        }
        let texture = |label, format, usage, view_formats: &[wgpu::TextureFormat]| {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        let colour = texture(
            "offscreen colour",
            OVERLAY_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            &[OFFSCREEN_FORMAT],
        );
        let depth = texture(
            "offscreen depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        ctx.check()
            .map_err(|e| Error::Gpu(format!("making a {width}×{height} target: {e}")))?;
        Ok(OffscreenTarget {
            colour_view: colour.create_view(&wgpu::TextureViewDescriptor {
                format: Some(OFFSCREEN_FORMAT),
                ..Default::default()
            }),
            overlay_view: colour.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            colour,
            size: (width, height),
        })
    }

    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The non-sRGB view for [`super::Overlay::draw`].
    pub fn overlay_view(&self) -> &wgpu::TextureView {
        &self.overlay_view
    }

    /// The views to draw the 3D scene into.
    pub fn views(&self) -> TargetViews<'_> {
        TargetViews {
            colour: &self.colour_view,
            depth: &self.depth_view,
            size: self.size,
        }
    }

    /// Records a copy of the colour texture into a new buffer and returns
    /// it with its padded row length.
    /// Records the colour texture's copy into a new buffer, mappable when
    /// `mappable` (else it is copied to a staging buffer by `read_buffer`).
    fn record_copy(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mappable: bool,
    ) -> (wgpu::Buffer, u32) {
        let (w, h) = self.size;
        let row = (w * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("offscreen readback"),
            size: u64::from(row) * u64::from(h),
            usage: wgpu::BufferUsages::COPY_DST
                | if mappable {
                    wgpu::BufferUsages::MAP_READ
                } else {
                    wgpu::BufferUsages::COPY_SRC
                },
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            self.colour.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        (buffer, row)
    }

    /// Reads the colour texture back as an sRGB image (after the frame was
    /// submitted).
    pub fn read_image(&self, ctx: &GpuContext) -> Result<image::RgbaImage, Error> {
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        let (buffer, row) = self.record_copy(ctx, &mut encoder, false);
        ctx.queue.submit([encoder.finish()]);
        let bytes = ctx.read_buffer(&buffer, buffer.size())?;
        Ok(image_from(&bytes, row, self.size))
    }

    /// As [`read_image`](Self::read_image) for a caller that may not wait
    /// (a browser): records the copy into `encoder`; after submitting it,
    /// [`PendingImage::try_take`] gives the image once it is back.
    pub fn record_read(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
    ) -> PendingImage {
        let (buffer, row) = self.record_copy(ctx, encoder, true);
        PendingImage {
            buffer,
            row,
            size: self.size,
            map: None,
        }
    }
}

/// An image on its way back from the GPU ([`OffscreenTarget::record_read`]).
pub struct PendingImage {
    buffer: wgpu::Buffer,
    row: u32,
    size: (u32, u32),
    map: Option<crate::gpu::MapInFlight>,
}

impl PendingImage {
    /// The image once the GPU is done, `None` before; the first call (after
    /// the copy's submission) starts the read.
    pub fn try_take(&mut self) -> Result<Option<image::RgbaImage>, Error> {
        let map = self
            .map
            .get_or_insert_with(|| crate::gpu::MapInFlight::start(&self.buffer));
        Ok(map
            .try_read(&self.buffer)?
            .map(|bytes| image_from(&bytes, self.row, self.size)))
    }
}

/// Rows of `row` bytes (copy-aligned) to an image of `size`.
fn image_from(bytes: &[u8], row: u32, (w, h): (u32, u32)) -> image::RgbaImage {
    let mut pixels = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h as usize {
        pixels.extend_from_slice(&bytes[y * row as usize..][..w as usize * 4]);
    }
    image::RgbaImage::from_raw(w, h, pixels).expect("size matches")
}

/// Writes `img` as a PNG at `path` atomically: to a temporary file in the
/// same folder, renamed into place.
pub fn save_png(img: &image::RgbaImage, path: &Path) -> Result<(), Error> {
    let mut temp = crate::io::temp_beside(path)?;
    img.write_to(
        &mut std::io::BufWriter::new(temp.as_file_mut()),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    crate::io::persist(temp, path)
}
