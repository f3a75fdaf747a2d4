//! Heightfields: bilinear sampling, height-derived normals (Blinn 1978) and the ray-intersection ground truth.
//!
//! Everything here follows ARCHITECTURE.md "Conventions": the displaced surface is
//! `z(uv) = scale * h(uv) + bias` in uv units, and the eye ray through `uv0` with tangent-space
//! view vector `V` is at `uv0 + z * (V.x, -V.y) / V.z` when it is at height `z`.

use glam::{Vec2, Vec3};
use thiserror::Error;

use super::normal_map::encode_unorm8;
use super::texture::{Texture, bilinear};

/// Smallest `V.z` used in any division by it, so grazing and edge-on views stay finite. The
/// shaders clamp with the same constant; the ground truth must too, or it would measure the
/// clamp rather than the technique.
pub const MIN_VIEW_COS: f32 = 0.01;

/// Ground-truth march step: at most this fraction of a texel of uv travel per step.
const MARCH_STEP_TEXELS: f32 = 1.0 / 8.0;
/// Bisection stops when the bracket is this small in z.
const BISECTION_TOLERANCE_Z: f64 = 1e-6;

/// Heights in [0, 1], row-major from the top row (`v = 0`), white = high.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightfield {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Heights in [0, 1], row by row from the top.
    pub heights: Vec<f32>,
}

/// Why a heightfield could not be made.
#[derive(Debug, Error, PartialEq)]
pub enum HeightfieldError {
    /// The image has no such channel.
    #[error("texture has {channels} channel(s); channel {channel} does not exist")]
    NoSuchChannel {
        /// The channel asked for (0-based).
        channel: usize,
        /// The channels the image has.
        channels: u8,
    },
    /// The heights do not fill width x height.
    #[error("heightfield of {width}x{height} needs {expected} heights, got {got}")]
    WrongLength {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// How many were expected.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// Width or height is zero.
    #[error("heightfield must not be empty ({width}x{height})")]
    Empty {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// A height is NaN or infinite.
    #[error("height {index} is not finite")]
    NonFinite {
        /// Index of the first bad value.
        index: usize,
    },
}

/// A height function `h(uv)` the ground truth intersects: a [`Heightfield`], or a material
/// graph's height (`measure::GraphHeight`), which combines several filtered reads.
pub trait HeightFunction: Sync {
    /// `h(uv)`, white = high, as the GPU's filtered reads give it (repeat addressing).
    fn height(&self, uv: Vec2) -> f32;
    /// A lower and an upper bound of `h` over every uv (they need not be tight: the search
    /// starts at the upper one).
    fn bounds(&self) -> (f32, f32);
    /// Texels per uv unit along u and v of the finest texture `h` reads: the search steps 1/8
    /// of the finer spacing, and the measurements count errors in these units.
    fn texels(&self) -> Vec2;
}

impl HeightFunction for Heightfield {
    fn height(&self, uv: Vec2) -> f32 {
        self.sample(uv)
    }
    fn bounds(&self) -> (f32, f32) {
        (self.min_height(), self.max_height())
    }
    fn texels(&self) -> Vec2 {
        Vec2::new(self.width as f32, self.height as f32)
    }
}

/// Ground truth: the first intersection, coming from the eye, of the ray
/// `uv(z) = uv0 + z * (V.x, -V.y) / V.z` with the surface `z(uv) = scale * h(uv) + bias`.
///
/// The ray starts at the top of the field (its upper bound) and marches down, at most 1/8
/// texel (of the finest [`HeightFunction::texels`]) of uv travel per step, to the bottom of
/// the field; the first step that ends on or below the surface is refined by bisection to
/// 1e-6 in z. `V.z` is clamped to [`MIN_VIEW_COS`]. A straight-down view returns `uv0` exactly
/// and `scale = 0` returns `uv0 + bias * offset` exactly. Returns `None` only for non-finite
/// input or a zero view vector.
pub fn first_intersection<H: HeightFunction + ?Sized>(
    field: &H,
    uv0: Vec2,
    view_ts: Vec3,
    scale: f32,
    bias: f32,
) -> Option<Vec2> {
    if !(uv0.is_finite() && view_ts.is_finite() && scale.is_finite() && bias.is_finite()) {
        return None;
    }
    let v = view_ts.try_normalize()?;
    let vz = v.z.max(MIN_VIEW_COS);
    // uv travel per unit of height (in f64: the march accumulates many small steps).
    let dir = (v.x as f64 / vz as f64, -v.y as f64 / vz as f64);
    let travel = (dir.0 * dir.0 + dir.1 * dir.1).sqrt();
    let at = |z: f64| Vec2::new((uv0.x as f64 + z * dir.0) as f32, (uv0.y as f64 + z * dir.1) as f32);
    if travel == 0.0 {
        return Some(uv0);
    }
    if scale == 0.0 {
        return Some(at(bias as f64));
    }
    let (hmin, hmax) = field.bounds();
    let (hmin, hmax) = (hmin as f64, hmax as f64);
    let (s, b) = (scale as f64, bias as f64);
    let z_top = (s * hmin).max(s * hmax) + b;
    let z_bottom = (s * hmin).min(s * hmax) + b;
    // Signed gap between the ray and the surface: > 0 while the ray is above it.
    let gap = |z: f64| z - (s * field.height(at(z)) as f64 + b);
    let texel = 1.0 / field.texels().max_element().max(1.0) as f64;
    let dz = MARCH_STEP_TEXELS as f64 * texel / travel;
    let steps = ((z_top - z_bottom) / dz).ceil().max(1.0) as u64;
    let mut above = z_top;
    if gap(above) <= 0.0 {
        return Some(at(above));
    }
    for i in 1..=steps {
        let z = (z_top - i as f64 * dz).max(z_bottom);
        if gap(z) <= 0.0 {
            let mut below = z;
            while above - below > BISECTION_TOLERANCE_Z {
                let mid = 0.5 * (above + below);
                if gap(mid) > 0.0 { above = mid } else { below = mid }
            }
            return Some(at(0.5 * (above + below)));
        }
        above = z;
    }
    // At z_bottom the surface is never below the ray, so the loop returns; this only guards
    // against rounding in `height`.
    Some(at(z_bottom))
}

impl Heightfield {
    /// A heightfield from raw heights (checked: size and finiteness).
    pub fn new(width: u32, height: u32, heights: Vec<f32>) -> Result<Self, HeightfieldError> {
        if width == 0 || height == 0 {
            return Err(HeightfieldError::Empty { width, height });
        }
        let expected = width as usize * height as usize;
        if heights.len() != expected {
            return Err(HeightfieldError::WrongLength {
                width,
                height,
                expected,
                got: heights.len(),
            });
        }
        if let Some(index) = heights.iter().position(|h| !h.is_finite()) {
            return Err(HeightfieldError::NonFinite { index });
        }
        Ok(Heightfield { width, height, heights })
    }

    /// A heightfield whose texel `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> Result<Self, HeightfieldError> {
        let heights = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Self::new(width, height, heights)
    }

    /// Heights from one channel of a texture. `channel` counts the file's channels: for grey+alpha
    /// 0 is grey and 1 is alpha; for RGB(A) 0..=3 are r, g, b, a. A depth map (white = low) is
    /// converted with `h = 1 - d`, so everything downstream sees white = high.
    pub fn from_texture(texture: &Texture, channel: usize, depth_map: bool) -> Result<Self, HeightfieldError> {
        let slot = match (texture.channels, channel) {
            (1, 0) => 0,
            (2, 0) => 0,
            (2, 1) => 3,
            (3, c @ 0..=2) => c,
            (4, c @ 0..=3) => c,
            _ => {
                return Err(HeightfieldError::NoSuchChannel {
                    channel,
                    channels: texture.channels,
                });
            }
        };
        let heights = texture
            .texels
            .iter()
            .map(|t| if depth_map { 1.0 - t[slot] } else { t[slot] })
            .collect();
        Self::new(texture.width, texture.height, heights)
    }

    /// The heights a shader reads from `texture`: component `index` (0..=3) of the expanded
    /// RGBA texel (grey is (l, l, l, 1)), as textures.wgsl `height_at` swizzles it; `1 - d` for a
    /// depth map.
    pub fn from_rgba_component(texture: &Texture, index: usize, depth_map: bool) -> Result<Self, HeightfieldError> {
        if index > 3 {
            return Err(HeightfieldError::NoSuchChannel {
                channel: index,
                channels: texture.channels,
            });
        }
        let heights = texture
            .texels
            .iter()
            .map(|t| if depth_map { 1.0 - t[index] } else { t[index] })
            .collect();
        Self::new(texture.width, texture.height, heights)
    }

    /// The height of texel `(x, y)`, wrapped (repeat).
    pub fn fetch(&self, x: i32, y: i32) -> f32 {
        let xi = (x as i64).rem_euclid(self.width as i64) as usize;
        let yi = (y as i64).rem_euclid(self.height as i64) as usize;
        self.heights[yi * self.width as usize + xi]
    }

    /// Bilinear sample with repeat, texel centres at `(i + 0.5) / n` (the GPU linear sampler).
    pub fn sample(&self, uv: Vec2) -> f32 {
        bilinear(uv, self.width, self.height, |x, y| self.fetch(x, y))
    }

    /// The highest height sample.
    pub fn max_height(&self) -> f32 {
        self.heights.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    }

    /// The lowest height sample.
    pub fn min_height(&self) -> f32 {
        self.heights.iter().copied().fold(f32::INFINITY, f32::min)
    }

    /// The slope of `z = scale * h` in uv units: `(dz/du, dz/dv')` with `v' = 1 - v` pointing up
    /// the image. Central differences of the bilinear field one texel apart (Blinn 1978,
    /// "Simulation of Wrinkled Surfaces": `a * (h(i+1) - h(i-1))` with `a = scale * size / 2`).
    pub fn slope(&self, uv: Vec2, scale: f32) -> Vec2 {
        let du = 1.0 / self.width as f32;
        let dv = 1.0 / self.height as f32;
        let dz_du = scale * (self.sample(uv + Vec2::new(du, 0.0)) - self.sample(uv - Vec2::new(du, 0.0))) / (2.0 * du);
        let dz_dv = scale * (self.sample(uv + Vec2::new(0.0, dv)) - self.sample(uv - Vec2::new(0.0, dv))) / (2.0 * dv);
        // v' = 1 - v, so d/dv' = -d/dv.
        Vec2::new(dz_du, -dz_dv)
    }

    /// Tangent-space normal of the surface `z = scale * h(uv)` (T = +u, B = +v' up the image):
    /// `normalize(-dz/du, -dz/dv', 1)`, the cross product of the surface's partial derivatives
    /// `(1, 0, dz/du) x (0, 1, dz/dv')`. Its y is `+dz/dv` in image-down `v`, which is what
    /// makes the encoded map green-up (glTF/OpenGL).
    pub fn normal_from_heights(&self, uv: Vec2, scale: f32) -> Vec3 {
        let s = self.slope(uv, scale);
        Vec3::new(-s.x, -s.y, 1.0).normalize()
    }

    /// Blinn's height-field normals at each texel centre, encoded `0.5 * n + 0.5` in 8-bit RGB.
    pub fn blinn_normal_map(&self, scale: f32) -> Texture {
        self.per_texel(|uv| {
            let e = encode_unorm8(self.normal_from_heights(uv, scale));
            [e[0] as f32 / 255.0, e[1] as f32 / 255.0, e[2] as f32 / 255.0, 1.0]
        })
    }

    /// Blinn's offset vectors `(bu, bv)` with `N' = normalize(N + bu T + bv B)`, so they equal the
    /// x and y of the unnormalised height normal: `bu = -dz/du`, `bv = -dz/dv'`. Clamped to
    /// [-1, 1] and encoded `0.5 * b + 0.5` in 8-bit R and G, B = 0.
    pub fn offset_map(&self, scale: f32) -> Texture {
        self.per_texel(|uv| {
            let s = self.slope(uv, scale);
            let enc = |b: f32| ((b.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() / 255.0;
            [enc(-s.x), enc(-s.y), 0.0, 1.0]
        })
    }

    fn per_texel(&self, f: impl Fn(Vec2) -> [f32; 4]) -> Texture {
        let (w, h) = (self.width, self.height);
        let texels = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32)))
            .collect();
        Texture {
            width: w,
            height: h,
            channels: 3,
            bits: 8,
            texels,
        }
    }

    /// Ground truth: the first intersection of the eye ray with `scale * h + bias`
    /// ([`first_intersection`] of this field).
    pub fn first_intersection(&self, uv0: Vec2, view_ts: Vec3, scale: f32, bias: f32) -> Option<Vec2> {
        first_intersection(self, uv0, view_ts, scale, bias)
    }

    /// Ground truth of self-shadowing: where the light ray from the surface point at `uv`
    /// (height `z = scale * h(uv) + bias`) toward the tangent-space light direction `light_ts`
    /// first goes under the surface, as the rise in height above `z` at which it does; `None`
    /// when it reaches the top of the field unblocked (the light is visible).
    ///
    /// A light at or below the horizon (`light_ts.z <= 0`) is blocked at once (`Some(0.0)`).
    /// The ray's uv travel per unit of rise is `(l.x, -l.y) / max(l.z, MIN_VIEW_COS)`, the
    /// shaders' formula. Rises of a step / 2^k (k = 24 down to 1) are probed first, for a ray
    /// that dips under a curved surface right next to the point; then it marches up at most 1/8
    /// texel of uv travel per step, and the first step under the surface is refined by
    /// bisection to 1e-6 in height.
    pub fn light_occlusion(&self, uv: Vec2, light_ts: Vec3, scale: f32, bias: f32) -> Option<f64> {
        let l = light_ts.try_normalize()?;
        if l.z <= 0.0 {
            return Some(0.0);
        }
        let lz = l.z.max(MIN_VIEW_COS) as f64;
        let dir = (l.x as f64 / lz, -l.y as f64 / lz);
        let travel = (dir.0 * dir.0 + dir.1 * dir.1).sqrt();
        let (s, b) = (scale as f64, bias as f64);
        let z = s * self.sample(uv) as f64 + b;
        let top = (s * self.min_height() as f64).max(s * self.max_height() as f64) + b;
        if travel == 0.0 || top <= z {
            return None;
        }
        let at = |rise: f64| Vec2::new((uv.x as f64 + rise * dir.0) as f32, (uv.y as f64 + rise * dir.1) as f32);
        // > 0 while the ray is above the surface.
        let gap = |rise: f64| z + rise - (s * self.sample(at(rise)) as f64 + b);
        let texel = 1.0 / self.width.max(self.height) as f64;
        let step = MARCH_STEP_TEXELS as f64 * texel / travel;
        let steps = ((top - z) / step).ceil().max(1.0) as u64;
        // Next to the point the ray may dip under a curved surface for less than a step: probe
        // rises of step / 2^k first (nearest last), so such a sliver is not stepped over.
        for k in (1..=24).rev() {
            let rise = step / f64::from(1u32 << k);
            if rise < top - z && gap(rise) < 0.0 {
                return Some(rise);
            }
        }
        let mut clear = 0.0;
        for i in 1..=steps {
            let rise = (i as f64 * step).min(top - z);
            if gap(rise) < 0.0 {
                let mut under = rise;
                while under - clear > BISECTION_TOLERANCE_Z {
                    let mid = 0.5 * (clear + under);
                    if gap(mid) < 0.0 { under = mid } else { clear = mid }
                }
                return Some(0.5 * (clear + under));
            }
            clear = rise;
        }
        None
    }

    /// Whether the light `light_ts` is visible from the surface point at `uv`
    /// ([`Heightfield::light_occlusion`] finds nothing in the way).
    pub fn light_visible(&self, uv: Vec2, light_ts: Vec3, scale: f32, bias: f32) -> bool {
        self.light_occlusion(uv, light_ts, scale, bias).is_none()
    }
}
