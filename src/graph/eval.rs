//! The CPU interpreter of a lowered graph: `templates/graph.wgsl` and `lower::body` in Rust,
//! step by step in f32, for `render::reference`. Values are `Vec4`s; a scalar is held in all
//! four lanes (so a broadcast is free and the lane-wise operations match the GPU's).

use glam::{Vec2, Vec3, Vec4, Vec4Swizzles};

use super::{Expr, GraphKey, Handle, NormalBlend, Output};
use crate::material::{GreenAxis, NormalFormat};
use crate::technique::cpu::safe_normalize;

/// graph.wgsl `graph_uv`.
pub fn uv(uv: Vec2, m0: Vec4, m1: Vec4) -> Vec2 {
    Vec2::new(m0.xy().dot(uv) + m0.z, m1.xy().dot(uv) + m1.z)
}

/// graph.wgsl `graph_rnm`, `graph_udn`, `graph_whiteout`.
pub fn blend_normals(method: NormalBlend, base: Vec3, detail: Vec3) -> Vec3 {
    match method {
        NormalBlend::Rnm => {
            let t = base + Vec3::Z;
            let u = detail * Vec3::new(-1.0, -1.0, 1.0);
            safe_normalize(t * (t.dot(u) / t.z.max(1e-4)) - u)
        }
        NormalBlend::Udn => safe_normalize(Vec3::new(base.x + detail.x, base.y + detail.y, base.z)),
        NormalBlend::Whiteout => safe_normalize(Vec3::new(base.x + detail.x, base.y + detail.y, base.z * detail.z)),
    }
}

/// graph.wgsl `graph_height_blend`.
pub fn height_blend(a: f32, b: f32, mask: f32, depth: f32) -> f32 {
    let ha = a + (1.0 - mask);
    let hb = b + mask;
    let top = ha.max(hb) - depth;
    let wa = (ha - top).max(0.0);
    let wb = (hb - top).max(0.0);
    (a * wa + b * wb) / (wa + wb)
}

/// `output` of `g` at `uv`: `uniforms` are the values of `g0, g1, ...`, `sample(slot, uv)`
/// the bilinear read of a texture slot. The albedo and the normal come back in `xyz`, the
/// height in every lane.
pub fn eval(
    g: &GraphKey,
    output: Output,
    at: Vec2,
    uniforms: &[[f32; 4]],
    sample: &dyn Fn(usize, Vec2) -> Vec4,
) -> Vec4 {
    let Some(root) = g.root(output) else {
        return Vec4::ZERO;
    };
    let seen = g.reachable(output);
    let u = |i: u16| Vec4::from_array(uniforms.get(i as usize).copied().unwrap_or_default());
    let mut values = vec![Vec4::ZERO; g.exprs.len()];
    // The uv each Uv expression maps `at` to (its value, as the shader's `let eN`).
    let mut uvs = vec![at; g.exprs.len()];
    for (i, expr) in g.exprs.iter().enumerate() {
        if !seen[i] {
            continue;
        }
        let v = |h: Handle| values[h.index()];
        let value = match *expr {
            Expr::Uv { uniform } => {
                uvs[i] = uv(at, u(uniform), u(uniform + 1));
                Vec4::ZERO
            }
            Expr::Fetch { image, uv } => sample(g.slots[image as usize], uv.map_or(at, |h| uvs[h.index()])),
            Expr::Channel { fetch, channel } => Vec4::splat(v(fetch)[channel.index()]),
            Expr::Rgb { fetch } => v(fetch).xyz().extend(0.0),
            Expr::DecodeNormal { fetch, format, green } => {
                let texel = v(fetch);
                let sign = if green == GreenAxis::Down { -1.0 } else { 1.0 };
                let n = if format == NormalFormat::Rg {
                    let xy = (texel.xy() * 2.0 - Vec2::ONE) * Vec2::new(1.0, sign);
                    Vec3::new(xy.x, xy.y, (1.0 - xy.dot(xy)).max(0.0).sqrt())
                } else {
                    (texel.xyz() * 2.0 - Vec3::ONE) * Vec3::new(1.0, sign, 1.0)
                };
                safe_normalize(n).extend(0.0)
            }
            Expr::Constant { ty, uniform } => {
                let c = u(uniform);
                if ty == super::Ty::Color {
                    c.xyz().extend(0.0)
                } else {
                    Vec4::splat(c.x)
                }
            }
            Expr::Add(a, b) => v(a) + v(b),
            Expr::Multiply(a, b) => v(a) * v(b),
            Expr::Max(a, b) => v(a).max(v(b)),
            // WGSL's mix: a (1 - t) + b t (common.wgsl's CPU twin is technique::cpu::mix).
            Expr::Mix(a, b, m) => v(a) * (Vec4::ONE - v(m)) + v(b) * v(m),
            Expr::Clamp { input, uniform } => v(input).max(Vec4::splat(u(uniform).x)).min(Vec4::splat(u(uniform).y)),
            Expr::OneMinus(input) => Vec4::ONE - v(input),
            Expr::Remap { input, uniform } => {
                let r = u(uniform);
                Vec4::splat(r.z) + (v(input) - Vec4::splat(r.x)) * ((r.w - r.z) / (r.y - r.x))
            }
            Expr::HeightBlend { a, b, mask, uniform } => {
                Vec4::splat(height_blend(v(a).x, v(b).x, v(mask).x, u(uniform).x))
            }
            Expr::BlendNormals { base, detail, method } => {
                blend_normals(method, v(base).xyz(), v(detail).xyz()).extend(0.0)
            }
        };
        values[i] = value;
    }
    values[root.index()]
}

/// Bounds of `output` of `g` over every uv, by interval arithmetic on the expressions:
/// `range(slot)` bounds a slot's texels lane by lane (a bilinear read stays inside them). The
/// bounds hold but need not be tight (a product of two reads of one texture is bounded as if
/// they were independent); the ground truth starts its search at the upper one.
pub fn bounds(
    g: &GraphKey,
    output: Output,
    uniforms: &[[f32; 4]],
    range: &dyn Fn(usize) -> (Vec4, Vec4),
) -> (Vec4, Vec4) {
    let Some(root) = g.root(output) else {
        return (Vec4::ZERO, Vec4::ZERO);
    };
    let seen = g.reachable(output);
    let u = |i: u16| Vec4::from_array(uniforms.get(i as usize).copied().unwrap_or_default());
    let hull = |values: [Vec4; 4]| {
        let lo = values.iter().copied().fold(Vec4::INFINITY, Vec4::min);
        let hi = values.iter().copied().fold(Vec4::NEG_INFINITY, Vec4::max);
        (lo, hi)
    };
    let mul = |(alo, ahi): (Vec4, Vec4), (blo, bhi): (Vec4, Vec4)| hull([alo * blo, alo * bhi, ahi * blo, ahi * bhi]);
    let add = |(alo, ahi): (Vec4, Vec4), (blo, bhi): (Vec4, Vec4)| (alo + blo, ahi + bhi);
    let unit = (-Vec4::ONE, Vec4::ONE);
    let mut values = vec![(Vec4::ZERO, Vec4::ZERO); g.exprs.len()];
    for (i, expr) in g.exprs.iter().enumerate() {
        if !seen[i] {
            continue;
        }
        let v = |h: Handle| values[h.index()];
        values[i] = match *expr {
            Expr::Uv { .. } => (Vec4::ZERO, Vec4::ZERO),
            Expr::Fetch { image, .. } => range(g.slots[image as usize]),
            Expr::Channel { fetch, channel } => {
                let (lo, hi) = v(fetch);
                (Vec4::splat(lo[channel.index()]), Vec4::splat(hi[channel.index()]))
            }
            Expr::Rgb { fetch } => (v(fetch).0.xyz().extend(0.0), v(fetch).1.xyz().extend(0.0)),
            Expr::DecodeNormal { .. } | Expr::BlendNormals { .. } => unit,
            Expr::Constant { ty, uniform } => {
                let c = u(uniform);
                let c = if ty == super::Ty::Color {
                    c.xyz().extend(0.0)
                } else {
                    Vec4::splat(c.x)
                };
                (c, c)
            }
            Expr::Add(a, b) => add(v(a), v(b)),
            Expr::Multiply(a, b) => mul(v(a), v(b)),
            Expr::Max(a, b) => (v(a).0.max(v(b).0), v(a).1.max(v(b).1)),
            Expr::Mix(a, b, m) => {
                let (mlo, mhi) = v(m);
                add(mul(v(a), (Vec4::ONE - mhi, Vec4::ONE - mlo)), mul(v(b), v(m)))
            }
            Expr::Clamp { input, uniform } => {
                let (lo, hi) = (Vec4::splat(u(uniform).x), Vec4::splat(u(uniform).y));
                (v(input).0.max(lo).min(hi), v(input).1.max(lo).min(hi))
            }
            Expr::OneMinus(input) => (Vec4::ONE - v(input).1, Vec4::ONE - v(input).0),
            Expr::Remap { input, uniform } => {
                let r = u(uniform);
                let k = Vec4::splat((r.w - r.z) / (r.y - r.x));
                let at = |x: Vec4| Vec4::splat(r.z) + (x - Vec4::splat(r.x)) * k;
                hull([at(v(input).0), at(v(input).1), at(v(input).0), at(v(input).1)])
            }
            // A weighted mean of the two layers (the winner's weight is `depth` > 0).
            Expr::HeightBlend { a, b, .. } => (v(a).0.min(v(b).0), v(a).1.max(v(b).1)),
        };
    }
    values[root.index()]
}
