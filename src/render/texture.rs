//! Texture data for draws: 8-bit RGBA (linear `Rgba8Unorm` or decoded-on-sampling
//! `Rgba8UnormSrgb`) or float RGBA uploaded as `Rgba16Float`, with an optional mip chain.
//!
//! Float data goes to the GPU as `Rgba16Float`, not `Rgba32Float`, because `Rgba16Float` is
//! filterable on every adapter while filtering `Rgba32Float` needs `FLOAT32_FILTERABLE`. The
//! f32 -> f16 conversion is done here (round to nearest even), so no `half` dependency.

use super::{Gpu, RenderError};

/// The texels of a [`GpuImage`], row 0 at the top (`v = 0`), rows packed without padding.
#[derive(Clone, Debug, PartialEq)]
pub enum Texels {
    /// `Rgba8Unorm`, 4 bytes per texel.
    Rgba8(Vec<u8>),
    /// `Rgba16Float`, 4 f16 bit patterns per texel (see `f32_to_f16`).
    Rgba16Float(Vec<u16>),
}

/// An image to upload: one 2D texture, or six cube faces of `width x height` stored one after
/// the other in the order +X, -X, +Y, -Y, +Z, -Z.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels (of one face, for a cube map).
    pub height: u32,
    /// The texels (level 0).
    pub texels: Texels,
    /// 8-bit texels are sRGB-encoded colour: uploaded as `Rgba8UnormSrgb`, which the GPU decodes
    /// to linear light on sampling, before filtering.
    pub srgb: bool,
    /// Levels 1 and up, each half the size of the one above (`Texture::mip_chain`), same
    /// texel kind as level 0; empty: the texture has one level.
    pub mips: Vec<Texels>,
}

impl GpuImage {
    /// An 8-bit RGBA image (`bytes.len()` is `4 * width * height`, times 6 for a cube).
    pub fn rgba8(width: u32, height: u32, bytes: Vec<u8>) -> GpuImage {
        GpuImage {
            width,
            height,
            texels: Texels::Rgba8(bytes),
            srgb: false,
            mips: Vec::new(),
        }
    }

    /// A float image, converted to `Rgba16Float`.
    pub fn rgba_f32(width: u32, height: u32, texels: &[[f32; 4]]) -> GpuImage {
        GpuImage {
            width,
            height,
            texels: Texels::Rgba16Float(texels.iter().flatten().map(|&v| f32_to_f16(v)).collect()),
            srgb: false,
            mips: Vec::new(),
        }
    }

    /// The 8-bit image as it is.
    pub fn from_rgba8_image(image: &image::RgbaImage) -> GpuImage {
        GpuImage::rgba8(image.width(), image.height(), image.as_raw().clone())
    }

    /// Number of mip levels.
    pub fn mip_level_count(&self) -> u32 {
        1 + self.mips.len() as u32
    }

    fn format(&self) -> wgpu::TextureFormat {
        match self.texels {
            Texels::Rgba8(_) if self.srgb => wgpu::TextureFormat::Rgba8UnormSrgb,
            Texels::Rgba8(_) => wgpu::TextureFormat::Rgba8Unorm,
            Texels::Rgba16Float(_) => wgpu::TextureFormat::Rgba16Float,
        }
    }

    fn bytes(&self) -> &[u8] {
        texel_bytes(&self.texels)
    }

    fn bytes_per_texel(&self) -> u32 {
        match self.texels {
            Texels::Rgba8(_) => 4,
            Texels::Rgba16Float(_) => 8,
        }
    }
}

fn texel_bytes(texels: &Texels) -> &[u8] {
    match texels {
        Texels::Rgba8(bytes) => bytes,
        Texels::Rgba16Float(halves) => bytemuck::cast_slice(halves),
    }
}

/// Uploads `image` as a sampled texture (level 0 and its `mips`) and returns it with its view
/// (`D2`, or `Cube` over six layers when `cube`).
pub(crate) fn upload_texture(
    gpu: &Gpu,
    image: &GpuImage,
    cube: bool,
) -> Result<(wgpu::Texture, wgpu::TextureView), RenderError> {
    let layers = if cube { 6 } else { 1 };
    let expected = u64::from(image.width) * u64::from(image.height) * u64::from(image.bytes_per_texel()) * layers;
    if image.width == 0 || image.height == 0 || image.bytes().len() as u64 != expected {
        return Err(RenderError::InvalidSpec(format!(
            "texture of {}x{}{} needs {expected} bytes of texels, got {}",
            image.width,
            image.height,
            if cube { "x6 faces" } else { "" },
            image.bytes().len()
        )));
    }
    let mut level_size = (image.width, image.height);
    for (level, mip) in image.mips.iter().enumerate() {
        level_size = ((level_size.0 / 2).max(1), (level_size.1 / 2).max(1));
        let wanted = u64::from(level_size.0) * u64::from(level_size.1) * u64::from(image.bytes_per_texel()) * layers;
        let same_kind = std::mem::discriminant(mip) == std::mem::discriminant(&image.texels);
        if cube || !same_kind || texel_bytes(mip).len() as u64 != wanted {
            return Err(RenderError::InvalidSpec(format!(
                "mip level {} of a {}x{} texture needs {wanted} bytes of level-0 kind texels{}",
                level + 1,
                image.width,
                image.height,
                if cube { " (cube maps take no mips)" } else { "" }
            )));
        }
    }
    if cube && image.width != image.height {
        return Err(RenderError::InvalidSpec(format!(
            "cube faces must be square, got {}x{}",
            image.width, image.height
        )));
    }
    let size = wgpu::Extent3d {
        width: image.width,
        height: image.height,
        depth_or_array_layers: layers as u32,
    };
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("relief sampled texture"),
        size,
        mip_level_count: image.mip_level_count(),
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: image.format(),
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut level_size = size;
    for (level, texels) in std::iter::once(&image.texels).chain(&image.mips).enumerate() {
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            texel_bytes(texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(level_size.width * image.bytes_per_texel()),
                rows_per_image: Some(level_size.height),
            },
            level_size,
        );
        level_size.width = (level_size.width / 2).max(1);
        level_size.height = (level_size.height / 2).max(1);
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(if cube {
            wgpu::TextureViewDimension::Cube
        } else {
            wgpu::TextureViewDimension::D2
        }),
        ..Default::default()
    });
    Ok((texture, view))
}

/// IEEE binary16 bits of `value`, rounded to nearest even; overflow gives infinity, NaN stays NaN.
pub(crate) fn f32_to_f16(value: f32) -> u16 {
    let bits = value.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exponent = ((bits >> 23) & 0xff) as i32;
    let mantissa = bits & 0x007f_ffff;
    if exponent == 0xff {
        return sign | 0x7c00 | if mantissa != 0 { 0x0200 } else { 0 };
    }
    let half_exponent = exponent - 127 + 15;
    if half_exponent >= 31 {
        return sign | 0x7c00;
    }
    if half_exponent <= 0 {
        // Subnormal half (or zero): units of 2^-24.
        if half_exponent < -10 {
            return sign;
        }
        let full = mantissa | 0x0080_0000;
        let shift = (14 - half_exponent) as u32;
        return sign | round_shift(full, shift) as u16;
    }
    // A carry out of the mantissa rounds up into the exponent, as it should.
    sign | ((half_exponent as u32) << 10 | mantissa >> 13).wrapping_add(round_bit(mantissa, 13)) as u16
}

/// The f32 value of IEEE binary16 bits (exact: every half is an f32).
pub fn f16_to_f32(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1f);
    let mantissa = f32::from(bits & 0x03ff);
    match exponent {
        0 => sign * mantissa * 2f32.powi(-24),
        31 if mantissa == 0.0 => sign * f32::INFINITY,
        31 => f32::NAN,
        _ => sign * (1.0 + mantissa / 1024.0) * 2f32.powi(exponent - 15),
    }
}

fn round_shift(value: u32, shift: u32) -> u32 {
    (value >> shift) + round_bit(value, shift)
}

/// 1 when dropping the low `shift` bits of `value` must round up (nearest, ties to even).
fn round_bit(value: u32, shift: u32) -> u32 {
    let remainder = value & ((1 << shift) - 1);
    let halfway = 1 << (shift - 1);
    let kept_is_odd = (value >> shift) & 1 == 1;
    u32::from(remainder > halfway || (remainder == halfway && kept_is_odd))
}

#[cfg(test)]
mod tests {
    use super::{f16_to_f32, f32_to_f16};

    #[test]
    fn f32_to_f16_matches_binary16() {
        let cases = [
            (0.0, 0x0000),
            (-0.0, 0x8000),
            (1.0, 0x3c00),
            (0.5, 0x3800),
            (-2.0, 0xc000),
            (65504.0, 0x7bff),
            (65520.0, 0x7c00),
            (2f32.powi(-14), 0x0400),
            (2f32.powi(-24), 0x0001),
            (2f32.powi(-26), 0x0000),
            (1.0 + 2f32.powi(-11), 0x3c00),
            (1.0 + 3.0 * 2f32.powi(-11), 0x3c02),
            (f32::INFINITY, 0x7c00),
        ];
        for (value, bits) in cases {
            assert_eq!(f32_to_f16(value), bits, "{value}");
        }
        assert_eq!(f32_to_f16(f32::NAN) & 0x7c00, 0x7c00);
        assert_ne!(f32_to_f16(f32::NAN) & 0x03ff, 0);
    }

    #[test]
    fn f16_to_f32_inverts_f32_to_f16() {
        for bits in (0u16..0x7c00)
            .step_by(7)
            .chain([0x0001, 0x03ff, 0x0400, 0x3c00, 0x7bff])
        {
            for sign in [0, 0x8000] {
                assert_eq!(f32_to_f16(f16_to_f32(bits | sign)), bits | sign, "{bits:#06x}");
            }
        }
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
