//! Textures on the CPU: PNG load/save and a sampler that behaves exactly like a GPU linear sampler with repeat.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec4};
use image::{DynamicImage, ImageDecoder};
use thiserror::Error;

/// Largest accepted edge length in texels. Anything larger is refused before decoding, so a
/// hostile PNG header cannot make us allocate gigabytes.
pub const MAX_TEXTURE_SIZE: u32 = 4096;

/// A decoded texture, values in [0, 1] (unorm), never sRGB-decoded: colour management is the
/// renderer's business, the maths here works on stored values.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// 1 grey, 2 grey+alpha, 3 rgb, 4 rgba (what the file had, kept so a save round-trips).
    pub channels: u8,
    /// 8 or 16: stored values are exactly `k / 255` or `k / 65535`.
    pub bits: u8,
    /// Row-major from the top row (row 0 is `v = 0`, the top-left origin of ARCHITECTURE.md
    /// "Conventions"). Grey expands to (l, l, l, 1), grey+alpha to (l, l, l, a), rgb to (r, g, b, 1).
    pub texels: Vec<[f32; 4]>,
}

/// Why a texture could not be read or written. Every message names the file.
#[derive(Debug, Error)]
pub enum TextureError {
    /// The file does not exist.
    #[error("texture file {path} does not exist")]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// The file could not be read.
    #[error("cannot read texture file {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The file is not a valid PNG.
    #[error("texture file {path} is not a valid PNG: {message}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The PNG is in a form relief does not read.
    #[error("texture file {path} has an unsupported format: {what} (only 8- and 16-bit PNG is read)")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is unsupported.
        what: String,
    },
    /// The image has no texels.
    #[error("texture file {path} has zero size ({width}x{height})")]
    ZeroSize {
        /// The file.
        path: PathBuf,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// The image is larger than `MAX_TEXTURE_SIZE`.
    #[error("texture file {path} is {width}x{height}, larger than the maximum {MAX_TEXTURE_SIZE}x{MAX_TEXTURE_SIZE}")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// The file could not be written.
    #[error("cannot write texture file {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The texels do not make a valid image.
    #[error("invalid texture for {path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

const PNG_SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

/// Reads a PNG file (see [`load_png_bytes`]).
pub fn load_png(path: &Path) -> Result<Texture, TextureError> {
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            TextureError::Missing {
                path: path.to_path_buf(),
            }
        } else {
            TextureError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        }
    })?;
    load_png_bytes(&bytes, path)
}

/// Decodes PNG bytes; `name` is only used in error messages (a file path, or "model.glb#image 2").
pub fn load_png_bytes(bytes: &[u8], name: &Path) -> Result<Texture, TextureError> {
    let path = || name.to_path_buf();
    if !bytes.starts_with(PNG_SIGNATURE) {
        // Tell "this is a JPEG" apart from "this is garbage": the fixes differ.
        return Err(match image::guess_format(bytes) {
            Ok(format) => TextureError::Unsupported {
                path: path(),
                what: format!("{format:?}"),
            },
            Err(_) => TextureError::Corrupt {
                path: path(),
                message: "missing PNG signature".into(),
            },
        });
    }
    let decoder = image::codecs::png::PngDecoder::new(Cursor::new(bytes)).map_err(|e| TextureError::Corrupt {
        path: path(),
        message: e.to_string(),
    })?;
    let (width, height) = decoder.dimensions();
    check_size(width, height, name)?;
    let image = DynamicImage::from_decoder(decoder).map_err(|e| TextureError::Corrupt {
        path: path(),
        message: e.to_string(),
    })?;
    let n = (width * height) as usize;
    let (channels, bits, texels): (u8, u8, Vec<[f32; 4]>) = match &image {
        DynamicImage::ImageLuma8(b) => (1, 8, b.pixels().map(|p| grey(u8n(p[0]), 1.0)).collect()),
        DynamicImage::ImageLumaA8(b) => (2, 8, b.pixels().map(|p| grey(u8n(p[0]), u8n(p[1]))).collect()),
        DynamicImage::ImageRgb8(b) => (
            3,
            8,
            b.pixels().map(|p| [u8n(p[0]), u8n(p[1]), u8n(p[2]), 1.0]).collect(),
        ),
        DynamicImage::ImageRgba8(b) => (
            4,
            8,
            b.pixels()
                .map(|p| [u8n(p[0]), u8n(p[1]), u8n(p[2]), u8n(p[3])])
                .collect(),
        ),
        DynamicImage::ImageLuma16(b) => (1, 16, b.pixels().map(|p| grey(u16n(p[0]), 1.0)).collect()),
        DynamicImage::ImageLumaA16(b) => (2, 16, b.pixels().map(|p| grey(u16n(p[0]), u16n(p[1]))).collect()),
        DynamicImage::ImageRgb16(b) => (
            3,
            16,
            b.pixels().map(|p| [u16n(p[0]), u16n(p[1]), u16n(p[2]), 1.0]).collect(),
        ),
        DynamicImage::ImageRgba16(b) => (
            4,
            16,
            b.pixels()
                .map(|p| [u16n(p[0]), u16n(p[1]), u16n(p[2]), u16n(p[3])])
                .collect(),
        ),
        other => {
            return Err(TextureError::Unsupported {
                path: path(),
                what: format!("{:?}", other.color()),
            });
        }
    };
    debug_assert_eq!(texels.len(), n);
    Ok(Texture {
        width,
        height,
        channels,
        bits,
        texels,
    })
}

/// Decodes a PNG or a baseline/progressive JPEG (8-bit grey or RGB; what glTF allows for
/// images), told apart by their signatures; anything else is [`TextureError::Unsupported`]
/// naming the format it looks like. `name` is only used in error messages.
pub fn load_image_bytes(bytes: &[u8], name: &Path) -> Result<Texture, TextureError> {
    if !bytes.starts_with(b"\xff\xd8\xff") {
        return load_png_bytes(bytes, name);
    }
    let path = || name.to_path_buf();
    let corrupt = |e: image::ImageError| TextureError::Corrupt {
        path: path(),
        message: format!("JPEG: {e}"),
    };
    let decoder = image::codecs::jpeg::JpegDecoder::new(Cursor::new(bytes)).map_err(corrupt)?;
    let (width, height) = decoder.dimensions();
    check_size(width, height, name)?;
    let (channels, texels): (u8, Vec<[f32; 4]>) = match DynamicImage::from_decoder(decoder).map_err(corrupt)? {
        DynamicImage::ImageLuma8(b) => (1, b.pixels().map(|p| grey(u8n(p[0]), 1.0)).collect()),
        DynamicImage::ImageRgb8(b) => (3, b.pixels().map(|p| [u8n(p[0]), u8n(p[1]), u8n(p[2]), 1.0]).collect()),
        other => {
            return Err(TextureError::Unsupported {
                path: path(),
                what: format!("JPEG {:?}", other.color()),
            });
        }
    };
    Ok(Texture {
        width,
        height,
        channels,
        bits: 8,
        texels,
    })
}

/// Refuses an empty image or one over `MAX_TEXTURE_SIZE`, from the header, before any pixel
/// is decoded.
fn check_size(width: u32, height: u32, name: &Path) -> Result<(), TextureError> {
    let path = name.to_path_buf();
    if width == 0 || height == 0 {
        return Err(TextureError::ZeroSize { path, width, height });
    }
    if width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
        return Err(TextureError::TooLarge { path, width, height });
    }
    Ok(())
}

fn u8n(k: u8) -> f32 {
    k as f32 / 255.0
}
fn u16n(k: u16) -> f32 {
    k as f32 / 65535.0
}
fn grey(l: f32, a: f32) -> [f32; 4] {
    [l, l, l, a]
}

/// What a mip level averages ([`Texture::mip_chain`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MipFilter {
    /// The values as they are (data, and linear colour).
    Linear,
    /// sRGB colour: decoded to linear light, averaged, encoded again (averaging the encoded
    /// values would darken every level).
    Srgb,
    /// A normal map (`2k - 1` per channel, z reconstructed for two-channel `rg` maps):
    /// vectors averaged, renormalised, encoded again.
    NormalMap {
        /// Two channels, z reconstructed (blue written as 0, as relief's RG maps have it).
        rg: bool,
    },
}

/// Index of a texel after repeat wrapping (GPU `repeat` address mode).
fn wrap(i: i64, n: u32) -> usize {
    i.rem_euclid(n as i64) as usize
}

impl Texture {
    /// A texture from its parts, checked: size, channel count, bit depth and texel count must agree.
    pub fn new(width: u32, height: u32, channels: u8, bits: u8, texels: Vec<[f32; 4]>) -> Result<Self, TextureError> {
        let invalid = |message: String| TextureError::Invalid {
            path: PathBuf::from("<memory>"),
            message,
        };
        if width == 0 || height == 0 || width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
            return Err(invalid(format!("size {width}x{height} outside 1..={MAX_TEXTURE_SIZE}")));
        }
        if !(1..=4).contains(&channels) {
            return Err(invalid(format!("{channels} channels (1 to 4 allowed)")));
        }
        if bits != 8 && bits != 16 {
            return Err(invalid(format!("{bits} bits per channel (8 or 16 allowed)")));
        }
        if texels.len() != (width * height) as usize {
            return Err(invalid(format!("{} texels for a {width}x{height} image", texels.len())));
        }
        Ok(Texture {
            width,
            height,
            channels,
            bits,
            texels,
        })
    }

    /// The texel at integer coordinates, wrapped (repeat). `y = 0` is the top row.
    pub fn fetch(&self, x: i32, y: i32) -> Vec4 {
        let xi = wrap(x as i64, self.width);
        let yi = wrap(y as i64, self.height);
        Vec4::from_array(self.texels[yi * self.width as usize + xi])
    }

    /// Bilinear sample with repeat addressing, exactly as a GPU linear sampler: texel `i` has its
    /// centre at `(i + 0.5) / width`, so `uv = (0.5 / w, 0.5 / h)` returns texel (0, 0) exactly.
    pub fn sample_bilinear(&self, uv: Vec2) -> Vec4 {
        bilinear(uv, self.width, self.height, |x, y| self.fetch(x, y))
    }

    /// The mip chain below this texture (levels 1 and up, down to 1x1), each level half the
    /// size of the one above (rounded down, at least 1, as GPUs size levels) and each texel the
    /// box average of the 2x2 texels above it (the last row or column of an odd size is left
    /// out, as a 2x2 box of wgpu's level sizes has to). `filter` says what is averaged.
    /// Values stay unquantised: the upload quantises each level like level 0.
    pub fn mip_chain(&self, filter: MipFilter) -> Vec<Texture> {
        use crate::surface::color::{decode_texel, encode_texel};
        let to_filtered = |t: [f32; 4]| -> [f32; 4] {
            match filter {
                MipFilter::Linear => t,
                MipFilter::Srgb => decode_texel(t),
                MipFilter::NormalMap { rg } => {
                    let (x, y) = (2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0);
                    let z = if rg {
                        (1.0 - x * x - y * y).max(0.0).sqrt()
                    } else {
                        2.0 * t[2] - 1.0
                    };
                    [x, y, z, t[3]]
                }
            }
        };
        let from_filtered = |t: [f32; 4]| -> [f32; 4] {
            match filter {
                MipFilter::Linear => t,
                MipFilter::Srgb => encode_texel(t),
                MipFilter::NormalMap { rg } => {
                    // Renormalised per level: an average of unit vectors is shorter than unit.
                    let n = glam::Vec3::new(t[0], t[1], t[2]).normalize_or(glam::Vec3::Z);
                    let b = if rg { 0.0 } else { n.z * 0.5 + 0.5 };
                    [n.x * 0.5 + 0.5, n.y * 0.5 + 0.5, b, t[3]]
                }
            }
        };
        let mut levels = Vec::new();
        let (mut w, mut h) = (self.width, self.height);
        let mut above: Vec<[f32; 4]> = self.texels.iter().map(|&t| to_filtered(t)).collect();
        while w > 1 || h > 1 {
            let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
            let mut texels = Vec::with_capacity((nw * nh) as usize);
            for y in 0..nh {
                for x in 0..nw {
                    let mut sum = [0.0f32; 4];
                    let (xs, ys) = ([2 * x, (2 * x + 1).min(w - 1)], [2 * y, (2 * y + 1).min(h - 1)]);
                    for yy in ys {
                        for xx in xs {
                            let t = above[(yy * w + xx) as usize];
                            (0..4).for_each(|c| sum[c] += 0.25 * t[c]);
                        }
                    }
                    texels.push(sum);
                }
            }
            levels.push(Texture {
                width: nw,
                height: nh,
                channels: self.channels,
                bits: self.bits,
                texels: texels.iter().map(|&t| from_filtered(t)).collect(),
            });
            above = texels;
            (w, h) = (nw, nh);
        }
        levels
    }

    /// Quantises every texel to 8-bit RGBA, row-major from the top row (for image comparisons).
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.texels.iter().flat_map(|t| t.map(to_u8)).collect()
    }

    /// Writes a PNG with this texture's channel count at `bits` (8 or 16) per channel.
    pub fn save_png(&self, path: &Path, bits: u8) -> Result<(), TextureError> {
        let err = |message: String| TextureError::Write {
            path: path.to_path_buf(),
            message,
        };
        if bits != 8 && bits != 16 {
            return Err(err(format!("{bits} bits per channel requested (8 or 16 allowed)")));
        }
        if self.texels.len() != (self.width * self.height) as usize {
            return Err(err("texel count does not match the size".into()));
        }
        let (w, h) = (self.width, self.height);
        let pick = |t: &[f32; 4]| -> Vec<f32> {
            match self.channels {
                1 => vec![t[0]],
                2 => vec![t[0], t[3]],
                3 => vec![t[0], t[1], t[2]],
                _ => t.to_vec(),
            }
        };
        let image = if bits == 8 {
            let data: Vec<u8> = self
                .texels
                .iter()
                .flat_map(|t| pick(t).into_iter().map(to_u8))
                .collect();
            match self.channels {
                1 => image::GrayImage::from_raw(w, h, data).map(DynamicImage::ImageLuma8),
                2 => image::GrayAlphaImage::from_raw(w, h, data).map(DynamicImage::ImageLumaA8),
                3 => image::RgbImage::from_raw(w, h, data).map(DynamicImage::ImageRgb8),
                _ => image::RgbaImage::from_raw(w, h, data).map(DynamicImage::ImageRgba8),
            }
        } else {
            let data: Vec<u16> = self
                .texels
                .iter()
                .flat_map(|t| pick(t).into_iter().map(to_u16))
                .collect();
            match self.channels {
                1 => image::ImageBuffer::from_raw(w, h, data).map(DynamicImage::ImageLuma16),
                2 => image::ImageBuffer::from_raw(w, h, data).map(DynamicImage::ImageLumaA16),
                3 => image::ImageBuffer::from_raw(w, h, data).map(DynamicImage::ImageRgb16),
                _ => image::ImageBuffer::from_raw(w, h, data).map(DynamicImage::ImageRgba16),
            }
        }
        .ok_or_else(|| err("buffer size mismatch".into()))?;
        image
            .save_with_format(path, image::ImageFormat::Png)
            .map_err(|e| err(e.to_string()))
    }
}

/// Shared by textures and heightfields: the integer texel left/above the sample point and the
/// bilinear weights, for texel centres at `(i + 0.5) / n`.
pub(crate) fn bilinear_setup(uv: Vec2, width: u32, height: u32) -> (i32, i32, f32, f32) {
    // Reduce to one period first so huge uvs keep their fractional precision.
    let u = uv.x - uv.x.floor();
    let v = uv.y - uv.y.floor();
    let x = u * width as f32 - 0.5;
    let y = v * height as f32 - 0.5;
    let x0 = x.floor();
    let y0 = y.floor();
    (x0 as i32, y0 as i32, x - x0, y - y0)
}

/// Bilinear interpolation of the four texels around `uv` (repeat addressing is `fetch`'s job),
/// in the order a GPU filters: along u, then along v.
pub(crate) fn bilinear<T>(uv: Vec2, width: u32, height: u32, fetch: impl Fn(i32, i32) -> T) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Sub<Output = T> + std::ops::Mul<f32, Output = T>,
{
    let (x0, y0, fx, fy) = bilinear_setup(uv, width, height);
    let top = fetch(x0, y0) + (fetch(x0 + 1, y0) - fetch(x0, y0)) * fx;
    let bottom = fetch(x0, y0 + 1) + (fetch(x0 + 1, y0 + 1) - fetch(x0, y0 + 1)) * fx;
    top + (bottom - top) * fy
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}
fn to_u16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0).round() as u16
}
