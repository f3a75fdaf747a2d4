//! Offscreen colour and depth targets, and reading a colour target back into a [`Frame`].

use std::path::Path;

use super::{Gpu, RenderError};

/// The format of the colour target a draw renders into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetFormat {
    /// `Rgba8Unorm`: the shader's linear output quantised as it is (measurements and timings;
    /// no transfer curve). Blendable.
    Rgba8,
    /// `Rgba8UnormSrgb`: what a display shows. The shader writes linear light and the target
    /// encodes it with the sRGB curve on store (`surface::color::linear_to_srgb`); read back,
    /// pixels are the encoded `k / 255`. Blendable (in linear light).
    Rgba8Srgb,
    /// `Rgba32Float`: exact debug outputs and measurements. Not blendable: pipelines drawing
    /// into it use no blending.
    Rgba32Float,
}

impl TargetFormat {
    /// The wgpu texture format.
    pub fn wgpu(self) -> wgpu::TextureFormat {
        match self {
            TargetFormat::Rgba8 => wgpu::TextureFormat::Rgba8Unorm,
            TargetFormat::Rgba8Srgb => wgpu::TextureFormat::Rgba8UnormSrgb,
            TargetFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        }
    }

    /// Bytes per pixel.
    pub(crate) fn bytes_per_pixel(self) -> u32 {
        match self {
            TargetFormat::Rgba8 | TargetFormat::Rgba8Srgb => 4,
            TargetFormat::Rgba32Float => 16,
        }
    }
}

/// The depth buffer format of every draw.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Pixels read back from a colour target, row 0 at the top, `width * height` entries.
/// `Rgba8` targets are converted to `k / 255`.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA per pixel, row by row from the top (`v = 0`).
    pub pixels: Vec<[f32; 4]>,
}

impl Frame {
    /// The pixel at column `x`, row `y` (row 0 at the top).
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Quantises to 8 bits per channel (clamped to [0, 1], rounded to nearest).
    pub fn to_rgba8_image(&self) -> image::RgbaImage {
        let mut bytes = Vec::with_capacity(self.pixels.len() * 4);
        for pixel in &self.pixels {
            bytes.extend(pixel.map(unorm8));
        }
        image::RgbaImage::from_raw(self.width, self.height, bytes).expect("a frame holds width * height pixels")
    }

    /// The frame of an 8-bit image, channels as `k / 255`.
    pub fn from_rgba8_image(image: &image::RgbaImage) -> Frame {
        Frame {
            width: image.width(),
            height: image.height(),
            pixels: image.pixels().map(|p| p.0.map(|k| f32::from(k) / 255.0)).collect(),
        }
    }

    /// Writes the frame as an 8-bit PNG (see [`Frame::to_rgba8_image`]).
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), image::ImageError> {
        self.to_rgba8_image().save(path)
    }
}

fn unorm8(value: f32) -> u8 {
    (value.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// A colour target and its depth buffer, both `width x height`.
pub(crate) struct Targets {
    pub format: TargetFormat,
    pub width: u32,
    pub height: u32,
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    pub depth_view: wgpu::TextureView,
}

impl Targets {
    pub fn new(gpu: &Gpu, format: TargetFormat, width: u32, height: u32) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let color = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("relief colour target"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: format.wgpu(),
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("relief depth buffer"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        Targets {
            format,
            width,
            height,
            color_view: color.create_view(&wgpu::TextureViewDescriptor::default()),
            depth_view: depth.create_view(&wgpu::TextureViewDescriptor::default()),
            color,
        }
    }

    /// Bytes per row in the readback buffer: padded to `COPY_BYTES_PER_ROW_ALIGNMENT` (256).
    fn padded_bytes_per_row(&self) -> u32 {
        let unpadded = self.width * self.format.bytes_per_pixel();
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
    }

    /// Records a copy of the colour target into a new mappable buffer.
    pub(crate) fn encode_readback(&self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder) -> wgpu::Buffer {
        let bytes_per_row = self.padded_bytes_per_row();
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("relief readback"),
            size: u64::from(bytes_per_row) * u64::from(self.height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(bytes_per_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        buffer
    }

    /// Maps a buffer filled by [`Targets::encode_readback`] (after its submission) and unpads it.
    pub(crate) fn finish_readback(&self, gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Frame, RenderError> {
        let bytes = map_read(gpu, buffer)?;
        let padded = self.padded_bytes_per_row() as usize;
        let row_bytes = (self.width * self.format.bytes_per_pixel()) as usize;
        let mut pixels = Vec::with_capacity((self.width * self.height) as usize);
        for row in bytes.chunks_exact(padded).take(self.height as usize) {
            let row = &row[..row_bytes];
            match self.format {
                TargetFormat::Rgba8 | TargetFormat::Rgba8Srgb => pixels.extend(
                    row.chunks_exact(4)
                        .map(|p| [0, 1, 2, 3].map(|c| f32::from(p[c]) / 255.0)),
                ),
                TargetFormat::Rgba32Float => pixels.extend(row.chunks_exact(16).map(|p| {
                    [0, 1, 2, 3].map(|c| f32::from_le_bytes(p[4 * c..4 * c + 4].try_into().expect("4 bytes")))
                })),
            }
        }
        Ok(Frame {
            width: self.width,
            height: self.height,
            pixels,
        })
    }
}

/// Maps a whole `MAP_READ` buffer, waits for the device, and copies its bytes out.
pub(crate) fn map_read(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<u8>, RenderError> {
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |result| {
        let _ = sender.send(result);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|err| RenderError::Wgpu(format!("waiting for the GPU: {err}")))?;
    receiver
        .recv()
        .map_err(|_| RenderError::Wgpu("buffer mapping callback never ran".into()))?
        .map_err(|err| RenderError::Wgpu(format!("mapping the readback buffer: {err}")))?;
    let bytes = buffer
        .get_mapped_range(..)
        .map_err(|err| RenderError::Wgpu(format!("reading the mapped buffer: {err}")))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}
