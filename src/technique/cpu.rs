//! The CPU reference of each technique's WGSL: the same steps in Rust (glam, f32), in the same
//! order, so the GPU output can be checked pixel by pixel (`render::reference` draws with them).
//! Every function names the template it mirrors; change both together.

use glam::{IVec2, Vec2, Vec3};

use crate::plan::{ShadowKey, UvSearch};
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
    /// The texel reads of the searches that use acceleration data (`None` for the others).
    pub accel: Option<Accel<'a>>,
}

/// What the acceleration searches read besides `height_at`, as the shader reads it:
/// `textureLoad` of the height texture and of the derived texture of the key (the pyramid
/// atlas of [`crate::surface::MaxPyramid::atlas`] or the ratios of
/// [`crate::surface::ConeMap::texture`]).
pub struct Accel<'a> {
    /// Size of the height texture in texels (= cells).
    pub size: IVec2,
    /// Normalised height `h` (depth maps converted) of texel `(x, y)`, `0 <= x < size.x`.
    pub texel: &'a dyn Fn(i32, i32) -> f32,
    /// The RGBA texel of the derived texture at `(x, y)`.
    pub derived: &'a dyn Fn(i32, i32) -> [f32; 4],
    /// Called once per counted fetch (a `textureLoad` of a node's texel or a cone, or the
    /// `textureGather` of a cell's four texels).
    pub fetched: &'a dyn Fn(),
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
    let below = if found.gap_above > 0.0 {
        bisect(uv0, dir, found.z_above, found.z_below, refine_steps, field)
    } else {
        found.z_below
    };
    uv0 + below * dir
}

/// curved.wgsl `curved_gap`: the ray's height over the curved surface minus the field's.
fn curved_gap(uv0: Vec2, dir: Vec2, c: f32, z: f32, field: &Field) -> f32 {
    z + c * z * z - (field.height_at)(uv0 + z * dir)
}

/// curved.wgsl `search_uv_curved` (Oliveira and Policarpo 2005): the layer march of a Steep,
/// Occlusion or Relief `search` over the field laid on the quadric `z = -(a u^2 + b v^2)`,
/// `curvature = (a, b)` in uv units, then that mode's refinement on the curved gap. `None`
/// where the ray leaves the curved field without meeting it (the fragment discards).
pub fn curved(search: UvSearch, uv0: Vec2, view_ts: Vec3, curvature: Vec2, field: &Field) -> Option<Vec2> {
    let (min, max) = search.samples().expect("a marching search has sample counts");
    let dir = view_offset(view_ts);
    let c = curvature.x * dir.x * dir.x + curvature.y * dir.y * dir.y;
    let top = field.scale + field.bias;
    let bottom = field.bias;
    let disc = 1.0 + 4.0 * c * bottom;
    let (end, reaches_bottom) = if disc >= 0.0 {
        (2.0 * bottom / (1.0 + disc.sqrt()), true)
    } else if c > 0.0 {
        ((-1.0 - (1.0 + 4.0 * c * top).max(0.0).sqrt()) / (2.0 * c), false)
    } else {
        (top, true)
    };
    let layers = layer_count(view_ts, min, max);
    let dz = (top - end) / layers as f32;
    let mut z = top;
    let mut gap = curved_gap(uv0, dir, c, z, field);
    let (mut z_above, mut gap_above) = (z, gap);
    for i in 0..max {
        if i >= layers || gap <= 0.0 {
            break;
        }
        z_above = z;
        gap_above = gap;
        z -= dz;
        gap = curved_gap(uv0, dir, c, z, field);
    }
    let hit = gap <= 0.0 || reaches_bottom;
    let mut found = z;
    match search {
        UvSearch::Occlusion { .. } => {
            let span = gap_above - gap;
            if span > 0.0 {
                found = mix(z_above, z, gap_above / span);
            }
        }
        UvSearch::Relief { refine_steps, .. } => {
            if gap_above > 0.0 {
                let mut above = z_above;
                for _ in 0..refine_steps {
                    let middle = 0.5 * (above + found);
                    if curved_gap(uv0, dir, c, middle, field) > 0.0 {
                        above = middle;
                    } else {
                        found = middle;
                    }
                }
            }
        }
        _ => {}
    }
    hit.then_some(uv0 + found * dir)
}

/// The binary search of relief.wgsl and cone_step.wgsl: `steps` halvings of the bracket
/// (`above` over the surface, `below` at or under it); the ray height under the surface.
fn bisect(uv0: Vec2, dir: Vec2, mut above: f32, mut below: f32, steps: u32, field: &Field) -> f32 {
    for _ in 0..steps {
        let middle = 0.5 * (above + below);
        if middle - (field.height_at)(uv0 + middle * dir) > 0.0 {
            above = middle;
        } else {
            below = middle;
        }
    }
    below
}

/// cone_step.wgsl: cone steps (Dummer 2006, "Cone step mapping") on the relaxed per-cell cones
/// of [`crate::surface::ConeMap::build_relaxed`] (Policarpo and Oliveira 2007, GPU Gems 3
/// ch. 18): a step to the cone's wall crosses the surface at most once, so a binary search
/// refines only the last bracket. A step is at least [`CONE_MIN_STEP_TEXELS`] of travel (Ban et
/// al. 2024 enforce a minimum step too); such a step is the one place a sliver thinner than it
/// can be stepped over. The conservative map ([`crate::surface::ConeMap::build`]) works too.
pub fn cone_step(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    let UvSearch::ConeStep { min, max, refine_steps } = search else {
        unreachable!("the cone-step record is only called for UvSearch::ConeStep")
    };
    let accel = field.accel.as_ref().expect("a cone-step search reads a cone map");
    let dir = view_offset(view_ts);
    let travel = dir.length();
    let size = accel.size.as_vec2();
    let steps = layer_count(view_ts, min, max);
    // Cone ratios are uv per unit of h; per unit of z they are ratio / scale.
    let inv_scale = 1.0 / field.scale.max(1e-6);
    let min_dz = CONE_MIN_STEP_TEXELS / (size.max_element() * travel.max(1e-6));
    let mut z = field.scale + field.bias;
    let mut above = z;
    let mut hit = false;
    for i in 0..max {
        if i >= steps {
            break;
        }
        let uv = uv0 + z * dir;
        let gap = z - (field.height_at)(uv);
        if gap <= 0.0 {
            hit = true;
            break;
        }
        above = z;
        let cell = cell_of(uv, accel.size);
        (accel.fetched)();
        let cone = (accel.derived)(cell.x, cell.y)[0] * inv_scale;
        // The ray reaches the cone's wall after descending gap * c / (c + travel).
        let dz = gap * cone / (cone + travel);
        z = (z - dz.max(min_dz)).max(field.bias);
    }
    let below = if hit && above > z {
        bisect(uv0, dir, above, z, refine_steps, field)
    } else {
        z
    };
    uv0 + below * dir
}

/// Shortest cone step, in texels of uv travel (cone_step.wgsl): a conservative cone shrinks to
/// nothing as the ray nears the surface; a quarter texel can only skip a sliver of surface.
pub const CONE_MIN_STEP_TEXELS: f32 = 0.25;

/// Level at which max_mip.wgsl starts (clamped below the root): measured (DESIGN.md, "Beyond
/// the textbook") 25% fewer fetches than starting at the root on Bevy's depth map.
pub const MAX_MIP_START_LEVEL: u32 = 4;

/// The bilinear cell holding `uv`: `floor(uv * size - 0.5)` wrapped into `[0, size)`.
pub fn cell_of(uv: Vec2, size: IVec2) -> IVec2 {
    let p = (uv * size.as_vec2() - 0.5).floor().as_ivec2();
    IVec2::new(p.x.rem_euclid(size.x), p.y.rem_euclid(size.y))
}

/// The top level of a max pyramid over `size` cells: `ceil(log2(max(w, h)))`.
pub fn pyramid_top(size: IVec2) -> u32 {
    let m = size.max_element().max(1) as u32;
    32 - (m - 1).leading_zeros()
}

/// max_mip.wgsl: a hierarchical traversal of the max pyramid (Tevs, Ihrke and Seidel 2008,
/// "Maximum mipmaps"; Drobot 2009, "Quadtree displacement mapping"). Each atlas texel holds the
/// maxima of a node's four children ([`crate::surface::MaxPyramid::atlas`]), so one fetch
/// tests all four and a move to a sibling costs none. Above a node's maximum the ray jumps to
/// the node's exit wall (into a new parent: one fetch, climbing to that parent when the ray is
/// over the old parent's maximum); below it, it descends (one fetch of the node's texel); at level 0, below
/// the cell's maximum, it intersects the cell's bilinear patch exactly (one `textureGather` of
/// its corners; a quadratic in the ray parameter), so it never misses the first intersection.
/// Budget `layer_count` fetches, loop bound `4 MAX_SAMPLES` moves (a ray crosses at most three
/// siblings between fetches); a ray out of budget returns where it got to (above the surface).
pub fn max_mip(search: UvSearch, uv0: Vec2, view_ts: Vec3, field: &Field) -> Vec2 {
    let UvSearch::MaxMip { min, max } = search else {
        unreachable!("the max-mip record is only called for UvSearch::MaxMip")
    };
    let accel = field.accel.as_ref().expect("a max-mip search reads a max pyramid");
    let (scale, bias) = (field.scale, field.bias);
    let dir = view_offset(view_ts);
    let size = accel.size;
    let sizef = size.as_vec2();
    let top = pyramid_top(size);
    let span = 1i32 << top;
    let budget = layer_count(view_ts, min, max);
    // The ray in cell coordinates: p(t) = p_top + t e, at height z(t) = z_top - t.
    let z_top = scale + bias;
    let p_top = (uv0 + z_top * dir) * sizef - 0.5;
    let e = -dir * sizef;
    let nodes = |level: u32| {
        IVec2::new(
            (size.x + (1 << level) - 1) >> level,
            (size.y + (1 << level) - 1) >> level,
        )
    };
    // The children maxima of node `n` of level `level >= 1`: one fetch.
    let spent = std::cell::Cell::new(0u32);
    let children = |level: u32, n: IVec2| -> [f32; 4] {
        (accel.fetched)();
        spent.set(spent.get() + 1);
        let atlas_row = span - (span >> (level - 1));
        (accel.derived)(n.x, atlas_row + n.y)
    };
    // `offset`: the period (a multiple of the size) the ray is in; `node`: its node there;
    // `siblings`: the maxima of the node and its siblings (its parent's texel).
    let mut offset = (p_top / sizef).floor() * sizef;
    let mut level = MAX_MIP_START_LEVEL.min(top.max(1) - 1);
    let mut node = ((p_top - offset).floor().as_ivec2() >> level as i32).clamp(IVec2::ZERO, nodes(level) - 1);
    let mut siblings = if top > 0 {
        children(level + 1, node >> 1)
    } else {
        [FAR; 4]
    };
    let mut t = 0.0f32;
    for _ in 0..4 * max {
        if spent.get() >= budget {
            break;
        }
        let lo = (node << level as i32).as_vec2() + offset;
        let hi = ((node + 1) << level as i32).min(size).as_vec2() + offset;
        let exit_x = if e.x > 0.0 {
            (hi.x - p_top.x) / e.x
        } else if e.x < 0.0 {
            (lo.x - p_top.x) / e.x
        } else {
            FAR
        };
        let exit_y = if e.y > 0.0 {
            (hi.y - p_top.y) / e.y
        } else if e.y < 0.0 {
            (lo.y - p_top.y) / e.y
        } else {
            FAR
        };
        let t_exit = exit_x.min(exit_y).max(t);
        let node_max = scale * siblings[((node.x & 1) + 2 * (node.y & 1)) as usize] + bias;
        if z_top - t_exit <= node_max {
            // The ray gets below this node's maximum inside it.
            if level == 0 {
                (accel.fetched)();
                spent.set(spent.get() + 1);
                let next = IVec2::new(
                    if node.x + 1 == size.x { 0 } else { node.x + 1 },
                    if node.y + 1 == size.y { 0 } else { node.y + 1 },
                );
                let h00 = (accel.texel)(node.x, node.y);
                let h10 = (accel.texel)(next.x, node.y);
                let h01 = (accel.texel)(node.x, next.y);
                let h11 = (accel.texel)(next.x, next.y);
                let f0 = p_top + t * e - lo;
                if let Some(tau) = cell_hit(f0, e, z_top - t, t_exit - t, [h00, h10, h01, h11], scale, bias) {
                    return uv0 + (z_top - t - tau) * dir;
                }
            } else {
                // Go down to where it does, reading the four children at once.
                t = t.max(z_top - node_max);
                siblings = children(level, node);
                level -= 1;
                let p = p_top + t * e - offset;
                let child = p.floor().as_ivec2() >> level as i32;
                node = child.clamp(node * 2, (node * 2 + 1).min(nodes(level) - 1));
                continue;
            }
        }
        // Step into the neighbour through the exit wall; a sibling is free, a new parent means
        // climbing to it (its maximum is in the grandparent's texel).
        t = t_exit;
        let old = node;
        let count = nodes(level);
        if exit_x <= exit_y {
            node.x += if e.x > 0.0 { 1 } else { -1 };
            if node.x >= count.x {
                node.x = 0;
                offset.x += sizef.x;
            } else if node.x < 0 {
                node.x = count.x - 1;
                offset.x -= sizef.x;
            }
        } else {
            node.y += if e.y > 0.0 { 1 } else { -1 };
            if node.y >= count.y {
                node.y = 0;
                offset.y += sizef.y;
            } else if node.y < 0 {
                node.y = count.y - 1;
                offset.y -= sizef.y;
            }
        }
        if z_top - t < bias {
            break;
        }
        if (node >> 1) != (old >> 1) {
            // A new parent. Below the top's children the parent never changes (one parent, the
            // root), so level + 2 <= top here. Over the old parent's maximum the ray is in open
            // space: climb to the new parent (its maximum is in the grandparent's texel); under
            // it, near the surface, stay and read the new parent's texel (the neighbour and its
            // siblings). Measured on Bevy's depth map: 10% fewer fetches than always climbing.
            let parent_max = scale * siblings[0].max(siblings[1]).max(siblings[2].max(siblings[3])) + bias;
            if z_top - t > parent_max {
                level += 1;
                node >>= 1;
            }
            siblings = children(level + 1, node >> 1);
        }
    }
    uv0 + (z_top - t) * dir
}

/// max_mip.wgsl `cell_hit`: the first `tau` in `[0, tau_max]` where the ray, at cell fraction
/// `f0 + tau e` and height `z0 - tau`, meets the bilinear patch of corners `h` (h00, h10, h01,
/// h11). The gap is a quadratic in `tau`; its smallest root in range is the first hit.
pub fn cell_hit(f0: Vec2, e: Vec2, z0: f32, tau_max: f32, h: [f32; 4], scale: f32, bias: f32) -> Option<f32> {
    let a_x = h[1] - h[0];
    let a_y = h[2] - h[0];
    let c = h[0] - h[1] - h[2] + h[3];
    let h0 = h[0] + a_x * f0.x + a_y * f0.y + c * f0.x * f0.y;
    let k1 = a_x * e.x + a_y * e.y + c * (f0.x * e.y + f0.y * e.x);
    let k2 = c * e.x * e.y;
    // gap(tau) = g0 + b tau + a tau^2
    let g0 = z0 - (scale * h0 + bias);
    if g0 <= 0.0 {
        return Some(0.0);
    }
    let b = -(1.0 + scale * k1);
    let a = -scale * k2;
    let mut root = inf_root();
    if a.abs() <= 1e-6 * b.abs() {
        if b < 0.0 {
            root = -g0 / b;
        }
    } else {
        let disc = b * b - 4.0 * a * g0;
        if disc >= 0.0 {
            // The stable pair of roots (no cancellation between b and the square root).
            let sign = if b >= 0.0 { 1.0 } else { -1.0 };
            let q = -0.5 * (b + sign * disc.sqrt());
            let (r1, r2) = (q / a, if q != 0.0 { g0 / q } else { inf_root() });
            for r in [r1, r2] {
                if r >= 0.0 && r < root {
                    root = r;
                }
            }
        }
    }
    if root <= tau_max {
        return Some(root);
    }
    // Rounding can push a root that ends the segment just past it; the end's gap decides.
    let g_end = g0 + b * tau_max + a * tau_max * tau_max;
    (g_end <= 0.0).then_some(tau_max)
}

fn inf_root() -> f32 {
    FAR
}

/// max_mip.wgsl `FAR`: "never" in exit distances (WGSL has no infinity literal).
const FAR: f32 = 1e30;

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

/// fade.wgsl: the mip level of the height texture's footprint where the found uv starts to
/// blend back to the unshifted one (a texel a quarter of a pixel wide)...
pub const FADE_START_LEVEL: f32 = 2.0;
/// ...and where the search is skipped (an eighth of a pixel): plain normal mapping.
pub const FADE_END_LEVEL: f32 = 3.0;

/// fade.wgsl `texel_level`: 0.5 log2 of the larger squared footprint axis, in texels of a
/// `size` texture, of the unshifted uv's screen derivatives.
pub fn texel_level(uv_dx: Vec2, uv_dy: Vec2, size: Vec2) -> f32 {
    let (dx, dy) = (uv_dx * size, uv_dy * size);
    0.5 * dx.dot(dx).max(dy.dot(dy)).max(1e-20).log2()
}

/// fade.wgsl `fade_layers`: `n` halved once per whole level above 0, at least 1.
pub fn fade_layers(n: u32, level: f32) -> u32 {
    let levels = level.floor().clamp(0.0, 31.0) as u32;
    (n >> levels).max(1)
}

/// The search whose `layer_count` is fade.wgsl's at `level`: march.wgsl with `FADE` computes
/// `mix(hi, lo, |v.z|)` clamped to `[lo, hi]` (the faded bounds), which is this search's plain
/// `layer_count`; the loop bound only breaks earlier than the layer count, so it can shrink too.
pub fn faded_search(search: UvSearch, level: f32) -> UvSearch {
    let bounds = |min: u32, max: u32| {
        let lo = fade_layers(min, level);
        (lo, fade_layers(max, level).max(lo))
    };
    match search {
        UvSearch::Steep { min, max } => {
            let (min, max) = bounds(min, max);
            UvSearch::Steep { min, max }
        }
        UvSearch::Occlusion { min, max } => {
            let (min, max) = bounds(min, max);
            UvSearch::Occlusion { min, max }
        }
        UvSearch::Relief { min, max, refine_steps } => {
            let (min, max) = bounds(min, max);
            UvSearch::Relief { min, max, refine_steps }
        }
        other => other,
    }
}

/// fade.wgsl `fade_weight`: 0 near, 1 far.
pub fn fade_weight(level: f32) -> f32 {
    ((level - FADE_START_LEVEL) / (FADE_END_LEVEL - FADE_START_LEVEL)).clamp(0.0, 1.0)
}

/// shadow.wgsl `light_visibility`: the lit fraction of a light seen from the found point
/// (`uv`, `z`) along the unit tangent-space light direction `l`; hard (Policarpo et al. 2005) or
/// soft (Tatarchuk 2006) as `shadows` says, `softness` the runtime value of soft shadows.
pub fn light_visibility(shadows: ShadowKey, uv: Vec2, z: f32, l: Vec3, field: &Field, softness: f32) -> f32 {
    if l.z <= 0.0 {
        return 0.0;
    }
    let dir = Vec2::new(l.x, -l.y) / l.z.max(MIN_VIEW_COS);
    let rise = field.scale + field.bias - z;
    let n = shadows.samples;
    let mut excess = 0.0f32;
    for i in 0..n {
        let t = ((n - i) as f32 - 0.5) / n as f32;
        let s = t * rise;
        let gap = z + s - (field.height_at)(uv + s * dir);
        if shadows.soft {
            excess = excess.max(-gap * (1.0 - t));
        } else if gap < 0.0 {
            return 0.0;
        }
    }
    if shadows.soft {
        1.0 - (softness * excess / field.scale.abs().max(1e-6)).clamp(0.0, 1.0)
    } else {
        1.0
    }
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

/// Roughness below this is clamped in the metallic-roughness BRDF: at alpha = 0 the GGX
/// distribution is a delta (0 / 0 at N.H = 1). 0.045 is Filament's bound for fp32 (its
/// `MIN_PERCEPTUAL_ROUGHNESS`), and reaches the shader through `{{MIN_ROUGHNESS}}`.
pub const MIN_ROUGHNESS: f32 = 0.045;

/// The surface at one pixel for the metallic-roughness BRDF (metallic_roughness.wgsl
/// `PbrSurface`).
#[derive(Clone, Copy, Debug)]
pub struct PbrSurface {
    /// Linear base colour.
    pub base: Vec3,
    /// Metalness in [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1] (alpha = roughness^2).
    pub roughness: f32,
}

/// The parts of the metallic-roughness BRDF at one light, before the light's radiance, the
/// self-shadow term and `pi N.L`: `(diffuse, specular)`, as glTF 2.0 Appendix B writes them.
pub fn metallic_roughness_brdf(s: PbrSurface, n: Vec3, l: Vec3, v: Vec3) -> (Vec3, Vec3) {
    let n_dot_l = n.dot(l);
    let h = safe_normalize(l + v);
    let n_dot_v = n.dot(v).abs() + 1e-5;
    let n_dot_h = n.dot(h).max(0.0);
    let v_dot_h = v.dot(h).max(0.0);
    let roughness = s.roughness.max(MIN_ROUGHNESS);
    let alpha = roughness * roughness;
    let alpha2 = alpha * alpha;
    let d_denominator = n_dot_h * n_dot_h * (alpha2 - 1.0) + 1.0;
    let d = alpha2 / (std::f32::consts::PI * d_denominator * d_denominator);
    // Height-correlated Smith (Heitz 2014), as Appendix B writes it: G / (4 N.L N.V).
    let vis_l = n_dot_v * (n_dot_l * n_dot_l * (1.0 - alpha2) + alpha2).sqrt();
    let vis_v = n_dot_l * (n_dot_v * n_dot_v * (1.0 - alpha2) + alpha2).sqrt();
    let vis = 0.5 / (vis_l + vis_v);
    let f0 = Vec3::splat(0.04).lerp(s.base, s.metallic);
    let fresnel = f0 + (Vec3::ONE - f0) * (1.0 - v_dot_h).powf(5.0);
    let c_diff = s.base.lerp(Vec3::ZERO, s.metallic);
    let diffuse = (Vec3::ONE - fresnel) * c_diff / std::f32::consts::PI;
    (diffuse, fresnel * d * vis)
}

/// metallic_roughness.wgsl `metallic_roughness`.
pub fn metallic_roughness(s: PbrSurface, n: Vec3, l: Vec3, v: Vec3, geometric_cos: f32, radiance: Vec3) -> Vec3 {
    let n_dot_l = n.dot(l);
    if n_dot_l <= 0.0 {
        return Vec3::ZERO;
    }
    let self_shadow = (4.0 * geometric_cos).clamp(0.0, 1.0);
    let (diffuse, specular) = metallic_roughness_brdf(s, n, l, v);
    radiance * self_shadow * std::f32::consts::PI * (diffuse + specular) * n_dot_l
}

/// tone_map.wgsl `tone_map`: the lit colour (non-negative linear Rec. 709) into [0, 1].
pub fn tone_map(map: crate::material::ToneMap, c: Vec3) -> Vec3 {
    match map {
        crate::material::ToneMap::PbrNeutral => {
            // Khronos PBR Neutral, as its specification writes it (PBR_Neutral/README.md).
            let f90 = 0.04;
            let ks = 0.8 - f90;
            let kd = 0.15;
            let x = c.min_element();
            let f = if x <= 2.0 * f90 { x - x * x / (4.0 * f90) } else { f90 };
            let shifted = c - Vec3::splat(f);
            let p = shifted.max_element();
            if p <= ks {
                return shifted;
            }
            let pn = 1.0 - (1.0 - ks) * (1.0 - ks) / (p + 1.0 - 2.0 * ks);
            let g = 1.0 / (kd * (p - pn) + 1.0);
            shifted * (pn / p) * g + Vec3::splat(pn) * (1.0 - g)
        }
        crate::material::ToneMap::Aces => {
            // Narkowicz 2016, per channel.
            let (a, b, d, e, f) = (2.51, 0.03, 2.43, 0.59, 0.14);
            ((c * (a * c + b)) / (c * (d * c + e) + f)).clamp(Vec3::ZERO, Vec3::ONE)
        }
    }
}

/// Runs `search` on a height field the way its shader runs on the field's texture (exact
/// bilinear sampling, repeat wrap), for measurements and tests: `derived` is the search's
/// derived texture ([`crate::surface::MaxPyramid::atlas`] or [`crate::surface::ConeMap::texture`];
/// `None` for the other searches). Returns the uv found and the fetches counted as the samples
/// view counts them (a height sample, a pyramid texel of four nodes, a cone, or the gather of
/// a cell's four texels: one each).
pub fn search_heightfield(
    search: UvSearch,
    heights: &crate::surface::Heightfield,
    derived: Option<&crate::surface::Texture>,
    scale: f32,
    bias: f32,
    uv0: Vec2,
    view_ts: Vec3,
) -> (Vec2, u32) {
    let fetches = std::cell::Cell::new(0u32);
    let height_at = |uv: Vec2| {
        fetches.set(fetches.get() + 1);
        scale * heights.sample(uv) + bias
    };
    let texel = |x: i32, y: i32| heights.fetch(x, y);
    let load = |x: i32, y: i32| derived.map_or([0.0; 4], |t| t.fetch(x, y).to_array());
    let fetched = || fetches.set(fetches.get() + 1);
    let field = Field {
        height_at: &height_at,
        scale,
        bias,
        accel: derived.map(|_| Accel {
            size: IVec2::new(heights.width as i32, heights.height as i32),
            texel: &texel,
            derived: &load,
            fetched: &fetched,
        }),
    };
    let uv = match crate::technique::search_mode(search).map(|m| crate::technique::of_mode(m).stage) {
        Some(crate::technique::Stage::UvSearch { reference, .. }) => reference(search, uv0, view_ts, &field),
        _ => uv0,
    };
    (uv, fetches.get())
}
