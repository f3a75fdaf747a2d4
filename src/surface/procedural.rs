//! Procedural textures (bricks, cobbles, tiles, bumps) so that relief runs with nothing downloaded.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::heightfield::Heightfield;
use super::texture::{MAX_TEXTURE_SIZE, Texture};

/// A built-in height pattern. Every pattern yields all of its [`ProceduralOutput`]s from one
/// height field, so a material's albedo, heights and normals always line up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Pattern {
    /// Running-bond bricks with sharp mortar edges (a step discontinuity: the hard case).
    Bricks,
    /// Rounded cobbles or rocks of varying size.
    Cobbles,
    /// Square tiles with bevelled edges.
    Tiles,
    /// A smooth sum of sinusoidal bumps (everything differentiable: the easy case).
    Bumps,
}

/// Which image of a pattern to make. The channel counts are part of the material contract:
/// the compiler checks a material's channel choices against [`ProceduralOutput::channels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ProceduralOutput {
    /// RGBA base colour (sRGB-looking values, stored linear) with the height map in alpha.
    Albedo,
    /// One channel, white = high.
    Height,
    /// One channel, white = low (1 - height).
    Depth,
    /// RGB tangent-space normal map, green up, encoded `0.5 * n + 0.5`.
    Normal,
    /// RGB with only R and G meaningful (x, y of the normal; B = 0): a two-channel normal map.
    NormalRg,
    /// RG offset vectors (Blinn's bu, bv), encoded `0.5 * b + 0.5`, B = 0.
    Offset,
    /// glTF's packed occlusion (R), roughness (G) and metallic (B), linear data: the raised
    /// part of the pattern is a smoother metal, the grooves a rough, occluded dielectric.
    Orm,
}

impl ProceduralOutput {
    /// Number of channels the generated image has (1 = grey, 3 = RGB, 4 = RGBA).
    pub const fn channels(self) -> u8 {
        match self {
            ProceduralOutput::Albedo => 4,
            ProceduralOutput::Height | ProceduralOutput::Depth => 1,
            ProceduralOutput::Normal
            | ProceduralOutput::NormalRg
            | ProceduralOutput::Offset
            | ProceduralOutput::Orm => 3,
        }
    }

    /// The colour space the image is authored in. Every output is linear: heights, normals
    /// and offsets are data, and the albedo's colours are linear reflectances, mixed per
    /// brick and per height in linear arithmetic (`colour`), stored as `k / 255` with no
    /// transfer curve. (It also keeps the sweep's shaded figures, which use these albedos,
    /// where they were measured.)
    pub const fn authored_space(self) -> crate::material::ColorSpace {
        crate::material::ColorSpace::Linear
    }
}

/// Default edge length, in texels, of a procedural texture.
pub const DEFAULT_SIZE: u32 = 256;

/// Height scale, in uv units, of the normal and offset maps a pattern generates: they are the
/// normals of `z = DEFAULT_NORMAL_SCALE * h(uv)` computed by
/// [`Heightfield::normal_from_heights`], so a material that pairs the height map with
/// `scale = DEFAULT_NORMAL_SCALE` sees normals consistent with its displaced surface.
pub const DEFAULT_NORMAL_SCALE: f32 = 0.05;

/// Smallest generated edge length: [`generate`] and [`heightfield`] clamp `size` to `MIN_SIZE..=MAX_TEXTURE_SIZE`.
pub const MIN_SIZE: u32 = 8;

/// One image of a pattern, `size x size` texels (clamped to [`MIN_SIZE`]..=[`MAX_TEXTURE_SIZE`]),
/// 8-bit, deterministic, and tileable: every pattern is periodic over the unit square and is
/// evaluated at texel centres, so repeat addressing shows no seam.
pub fn generate(pattern: Pattern, output: ProceduralOutput, size: u32) -> Texture {
    let field = heightfield(pattern, size);
    let size = field.width;
    let mut texture = match output {
        ProceduralOutput::Height => grey(&field, |h| h),
        ProceduralOutput::Depth => grey(&field, |h| 1.0 - h),
        ProceduralOutput::Normal => field.blinn_normal_map(DEFAULT_NORMAL_SCALE),
        ProceduralOutput::NormalRg => {
            let mut t = field.blinn_normal_map(DEFAULT_NORMAL_SCALE);
            t.texels.iter_mut().for_each(|c| c[2] = 0.0);
            t
        }
        ProceduralOutput::Offset => field.offset_map(DEFAULT_NORMAL_SCALE),
        ProceduralOutput::Orm => {
            let texels = field.heights.iter().map(|&h| {
                // A ramp, not a step: a step in metalness swaps diffuse for specular colour
                // within one texel, where a search's sub-texel uv difference shows as a jump.
                let metallic = ((h - 0.25) * 2.0).clamp(0.0, 1.0);
                [q8(0.3 + 0.7 * h), q8(0.9 - 0.4 * h), q8(metallic), 1.0]
            });
            Texture {
                width: size,
                height: size,
                channels: 3,
                bits: 8,
                texels: texels.collect(),
            }
        }
        ProceduralOutput::Albedo => {
            let texels = (0..size * size)
                .map(|k| {
                    let (x, y) = (k % size, k / size);
                    let uv = texel_centre(x, y, size);
                    let rgb = colour(pattern, uv, field.heights[k as usize]);
                    [q8(rgb[0]), q8(rgb[1]), q8(rgb[2]), field.heights[k as usize]]
                })
                .collect();
            Texture {
                width: size,
                height: size,
                channels: 4,
                bits: 8,
                texels,
            }
        }
    };
    texture.channels = output.channels();
    texture
}

/// The pattern's heights, quantised to 8 bits exactly as [`generate`] stores them, so the
/// ground truth and the renderer (which samples the texture) see the same surface.
pub fn heightfield(pattern: Pattern, size: u32) -> Heightfield {
    let size = size.clamp(MIN_SIZE, MAX_TEXTURE_SIZE);
    let heights = (0..size * size)
        .map(|k| q8(height(pattern, texel_centre(k % size, k / size, size)).clamp(0.0, 1.0)))
        .collect();
    Heightfield {
        width: size,
        height: size,
        heights,
    }
}

fn texel_centre(x: u32, y: u32, size: u32) -> Vec2 {
    Vec2::new((x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32)
}

/// Quantise to the nearest k / 255.
fn q8(v: f32) -> f32 {
    (v.clamp(0.0, 1.0) * 255.0).round() / 255.0
}

fn grey(field: &Heightfield, f: impl Fn(f32) -> f32) -> Texture {
    let texels = field.heights.iter().map(|&h| {
        let l = q8(f(h));
        [l, l, l, 1.0]
    });
    Texture {
        width: field.width,
        height: field.height,
        channels: 1,
        bits: 8,
        texels: texels.collect(),
    }
}

/// A deterministic hash of integer cell coordinates to [0, 1) (no global RNG: the same texture
/// on every machine and every run).
fn hash(x: i32, y: i32, salt: u32) -> f32 {
    let mut h =
        (x as u32).wrapping_mul(0x8da6_b343) ^ (y as u32).wrapping_mul(0xd816_3841) ^ salt.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0x00ff_ffff) as f32 / 16_777_216.0
}

/// Height in [0, 1] of a pattern at `uv` in [0, 1)^2; each is periodic with period 1.
fn height(pattern: Pattern, uv: Vec2) -> f32 {
    match pattern {
        Pattern::Bricks => {
            let b = brick(uv);
            // Mortar at 0.25, bricks at 0.8..1.0: a step between neighbouring texels (no ramp),
            // which is what makes bricks the hard case for every heightfield technique.
            if b.mortar {
                0.25
            } else {
                0.8 + 0.2 * hash(b.cell.0, b.cell.1, 1)
            }
        }
        Pattern::Cobbles => {
            let (d1, d2, cell) = worley(uv, COBBLE_CELLS);
            // Distance to the cell border, in cells; a quarter-circle profile over 0.3 cells
            // gives rounded stones that meet the gaps at a steep but continuous slope.
            let edge = ((d2 - d1) * 0.5 / 0.3).clamp(0.0, 1.0);
            let dome = (1.0 - (1.0 - edge) * (1.0 - edge)).sqrt();
            0.1 + dome * (0.65 + 0.25 * hash(cell.0, cell.1, 2))
        }
        Pattern::Tiles => {
            let p = uv * TILE_CELLS as f32;
            let f = p - p.floor();
            // Distance to the nearest tile edge, in tiles.
            let d = f.x.min(1.0 - f.x).min(f.y).min(1.0 - f.y);
            let (grout, bevel) = (0.03, 0.08);
            0.2 + 0.75 * ((d - grout) / bevel).clamp(0.0, 1.0)
        }
        Pattern::Bumps => {
            let (x, y) = (std::f32::consts::TAU * uv.x, std::f32::consts::TAU * uv.y);
            // Integer frequencies keep the sum periodic over the unit square.
            let s = 0.6 * (4.0 * x).sin() * (4.0 * y).sin() + 0.4 * (2.0 * x + 6.0 * y).cos();
            0.5 + 0.5 * s
        }
    }
}

const BRICK_ROWS: u32 = 8;
const BRICKS_PER_ROW: u32 = 4;
const COBBLE_CELLS: u32 = 6;
const TILE_CELLS: u32 = 4;

struct Brick {
    mortar: bool,
    cell: (i32, i32),
}

/// Running bond: odd rows shifted by half a brick; mortar is the first 6% of each brick's width
/// and 12% of its height (about the same thickness in texels both ways).
fn brick(uv: Vec2) -> Brick {
    let row_f = uv.y * BRICK_ROWS as f32;
    let row = row_f.floor();
    let shift = if (row as i32).rem_euclid(2) == 1 { 0.5 } else { 0.0 };
    let col_f = uv.x * BRICKS_PER_ROW as f32 + shift;
    let col = col_f.floor();
    let (fx, fy) = (col_f - col, row_f - row);
    let cell = ((col as i32).rem_euclid(BRICKS_PER_ROW as i32), row as i32);
    Brick {
        mortar: fx < 0.06 || fy < 0.12,
        cell,
    }
}

/// Worley noise on an `n x n` periodic grid of jittered points: distances (in cells) to the
/// nearest and second-nearest point, and the nearest point's cell.
fn worley(uv: Vec2, n: u32) -> (f32, f32, (i32, i32)) {
    let p = uv * n as f32;
    let base = p.floor();
    let (mut d1, mut d2, mut best) = (f32::MAX, f32::MAX, (0, 0));
    for dy in -2..=2 {
        for dx in -2..=2 {
            let c = (base.x as i32 + dx, base.y as i32 + dy);
            let wrapped = (c.0.rem_euclid(n as i32), c.1.rem_euclid(n as i32));
            let jitter = Vec2::new(hash(wrapped.0, wrapped.1, 3), hash(wrapped.0, wrapped.1, 4));
            let point = Vec2::new(c.0 as f32, c.1 as f32) + Vec2::splat(0.15) + jitter * 0.7;
            let d = p.distance(point);
            if d < d1 {
                (d2, d1, best) = (d1, d, wrapped);
            } else if d < d2 {
                d2 = d;
            }
        }
    }
    (d1, d2, best)
}

/// Base colour: brick red and grey mortar, grey-brown stones, cream tiles with dark grout,
/// a green-to-sand ramp for bumps. Shaded slightly by height so the albedo is not flat.
fn colour(pattern: Pattern, uv: Vec2, h: f32) -> [f32; 3] {
    let mix = |a: [f32; 3], b: [f32; 3], t: f32| [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t.clamp(0.0, 1.0));
    match pattern {
        Pattern::Bricks => {
            let b = brick(uv);
            if b.mortar {
                [0.55, 0.53, 0.5]
            } else {
                let v = hash(b.cell.0, b.cell.1, 5);
                mix([0.55, 0.2, 0.12], [0.7, 0.32, 0.2], v)
            }
        }
        Pattern::Cobbles => mix([0.25, 0.23, 0.2], [0.6, 0.57, 0.52], h),
        Pattern::Tiles => mix([0.2, 0.2, 0.22], [0.9, 0.86, 0.78], (h - 0.2) / 0.75),
        Pattern::Bumps => mix([0.2, 0.45, 0.25], [0.85, 0.78, 0.55], h),
    }
}
