//! The CPU reference of each technique's WGSL: the same steps in Rust (glam, f32), in the same
//! order, so the GPU output can be checked pixel by pixel (`render::reference` draws with them).
//! Every function names the template it mirrors; change both together.

use glam::{Vec2, Vec3};

use crate::plan::UvSearch;
use crate::surface::heightfield::MIN_VIEW_COS;

/// The displaced surface a search walks: `height_at(uv) = scale * h(uv) + bias` (textures.wgsl
/// `height_at`, counting its fetches wherever the caller wants), and the runtime scale and bias.
pub struct Field<'a> {
    /// `scale * h(uv) + bias`.
    pub height_at: &'a dyn Fn(Vec2) -> f32,
    /// The height scale (the march walks it down in layers).
    pub scale: f32,
    /// The height bias (the bottom of the field).
    pub bias: f32,
}

/// A technique's `search_uv(uv0, view_ts)`; `search` carries its compile-time bounds.
pub type SearchFn = fn(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2;

/// parallax.wgsl.
pub fn parallax(_: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    uv0 + (field.height_at)(uv0) * view_offset(view_ts)
}

/// parallax_limited.wgsl.
pub fn parallax_limited(_: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    uv0 + (field.height_at)(uv0) * Vec2::new(view_ts.x, -view_ts.y)
}

/// steep.wgsl.
pub fn steep(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    let dir = view_offset(view_ts);
    let found = march_search(search, uv0, dir, view_ts, field);
    uv0 + found.z_below * dir
}

/// occlusion.wgsl.
pub fn occlusion(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    let dir = view_offset(view_ts);
    let found = march_search(search, uv0, dir, view_ts, field);
    let mut z = found.z_below;
    let span = found.gap_above - found.gap_below;
    if span > 0.0 {
        let t = found.gap_above / span;
        z = mix(found.z_above, found.z_below, t);
    }
    uv0 + z * dir
}

/// relief.wgsl.
pub fn relief(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    let UvSearch::Relief { refine_steps, .. } = search else {
        unreachable!("the relief record is only called for UvSearch::Relief")
    };
    let dir = view_offset(view_ts);
    let found = march_search(search, uv0, dir, view_ts, field);
    let (mut above, mut below) = (found.z_above, found.z_below);
    if found.gap_above > 0.0 {
        for _ in 0..refine_steps {
            let middle = 0.5 * (above + below);
            if middle - (field.height_at)(uv0 + middle * dir) > 0.0 {
                above = middle;
            } else {
                below = middle;
            }
        }
    }
    uv0 + below * dir
}

fn march_search(search: UvSearch, uv0: Vec2, dir: Vec2, view_ts: Vec3, field: &Field) -> March {
    let (min, max) = search.samples().expect("a marching search has sample counts");
    march(uv0, dir, layer_count(view_ts, min, max), max, field)
}

/// march.wgsl `March`: the ray samples that bracket the first intersection.
#[derive(Clone, Copy, Debug)]
pub struct March {
    /// Ray height of the last sample above the surface.
    pub z_above: f32,
    /// Its gap (ray minus surface height), > 0.
    pub gap_above: f32,
    /// Ray height of the first sample at or under the surface.
    pub z_below: f32,
    /// Its gap, <= 0 where the march found the surface.
    pub gap_below: f32,
}

/// march.wgsl `march`: the loop bound is `max` (MAX_SAMPLES), the layer count `layers`.
pub fn march(uv0: Vec2, dir: Vec2, layers: u32, max: u32, field: &Field) -> March {
    let dz = field.scale / layers as f32;
    let mut z = field.scale + field.bias;
    let mut gap = z - (field.height_at)(uv0 + z * dir);
    let (mut z_above, mut gap_above) = (z, gap);
    for i in 0..max {
        if i >= layers || gap <= 0.0 {
            break;
        }
        z_above = z;
        gap_above = gap;
        z -= dz;
        gap = z - (field.height_at)(uv0 + z * dir);
    }
    March {
        z_above,
        gap_above,
        z_below: z,
        gap_below: gap,
    }
}

/// march.wgsl `layer_count`: `mix(max, min, |v.z|)` rounded, clamped to [min, max].
pub fn layer_count(view_ts: Vec3, min: u32, max: u32) -> u32 {
    let n = mix(max as f32, min as f32, view_ts.z.abs());
    // WGSL `round` rounds half to even; `u32()` of a negative value is 0 in naga's output.
    (n.round_ties_even().max(0.0) as u32).clamp(min, max)
}

/// common.wgsl `view_offset`, with the shared [`MIN_VIEW_COS`] clamp.
pub fn view_offset(view_ts: Vec3) -> Vec2 {
    Vec2::new(view_ts.x, -view_ts.y) / view_ts.z.max(MIN_VIEW_COS)
}

/// WGSL `mix`.
pub fn mix(a: f32, b: f32, t: f32) -> f32 {
    a * (1.0 - t) + b * t
}

/// common.wgsl `safe_normalize`.
pub fn safe_normalize(v: Vec3) -> Vec3 {
    let length_squared = v.dot(v);
    if length_squared > 1e-24 {
        v * length_squared.sqrt().recip()
    } else {
        Vec3::Z
    }
}

/// The runtime values of Blinn-Phong.
#[derive(Clone, Copy, Debug)]
pub struct BlinnPhong {
    /// Specular weight.
    pub specular: f32,
    /// Exponent.
    pub shininess: f32,
}

/// lighting.wgsl `blinn_phong`.
pub fn blinn_phong(m: BlinnPhong, n: Vec3, l: Vec3, v: Vec3, geometric_cos: f32, albedo: Vec3, radiance: Vec3) -> Vec3 {
    let self_shadow = (4.0 * geometric_cos).clamp(0.0, 1.0);
    let n_dot_l = n.dot(l).max(0.0);
    let h = safe_normalize(l + v);
    let specular = if n_dot_l > 0.0 {
        n.dot(h).max(0.0).powf(m.shininess)
    } else {
        0.0
    };
    radiance * self_shadow * (albedo * n_dot_l + Vec3::splat(m.specular * specular))
}
