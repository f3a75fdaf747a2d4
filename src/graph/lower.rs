//! Lowering: the body of one graph function (`graph_albedo`, `graph_height`, `graph_normal`,
//! `graph_metallic_roughness`, `graph_occlusion`, `graph_emissive`) as a list of `let` statements, one per expression the function reads, each a texture read,
//! a swizzle, a WGSL builtin (`+`, `*`, `max`, `mix`, `clamp`, `1 -`) or a call of an operation
//! that `templates/graph.wgsl` defines (uv transforms, normal decoding and blending, remap,
//! height blending): the maths of those lives there, and `eval` mirrors them line by line.

use std::fmt::Write as _;

use super::{Expr, GraphKey, NormalBlend, Output, Ty};
use crate::material::{GreenAxis, NormalFormat};

/// The statements of `output`'s function (indented, ending with its `return`). `variable`
/// names the WGSL texture of a slot.
pub fn body(g: &GraphKey, output: Output, variable: &dyn Fn(usize) -> String) -> String {
    let Some(root) = g.root(output) else {
        return String::new();
    };
    // Colour and normal reads take the uv derivatives (textures.wgsl explains why); heights
    // read level 0.
    let grad = output != Output::Height;
    let seen = g.reachable(output);
    let u = |i: u16| format!("material.g{i}");
    let e = |h: super::Handle| format!("e{}", h.0);
    // A scalar where a colour is computed is broadcast.
    let as_ty = |h: super::Handle, ty: Ty| {
        if ty == Ty::Color && g.ty(h) == Ty::Scalar {
            format!("vec3<f32>({})", e(h))
        } else {
            e(h)
        }
    };
    let mut out = String::new();
    for (i, expr) in g.exprs.iter().enumerate() {
        if !seen[i] {
            continue;
        }
        let h = super::Handle(i as u16);
        let ty = g.ty(h);
        let value = match *expr {
            Expr::Uv { uniform } => {
                let rows = format!("{}, {}", u(uniform), u(uniform + 1));
                if grad {
                    let _ = writeln!(out, "    let e{i}_dx = graph_uv_dir(uv_ddx, {rows});");
                    let _ = writeln!(out, "    let e{i}_dy = graph_uv_dir(uv_ddy, {rows});");
                }
                format!("graph_uv(uv, {rows})")
            }
            Expr::Fetch { image, uv } => {
                let texture = variable(g.slots[image as usize]);
                let (at, dx, dy) = match uv {
                    Some(uv) => (e(uv), format!("{}_dx", e(uv)), format!("{}_dy", e(uv))),
                    None => ("uv".into(), "uv_ddx".into(), "uv_ddy".into()),
                };
                if grad {
                    format!("textureSampleGrad({texture}, s_material, {at}, {dx}, {dy})")
                } else {
                    format!("textureSampleLevel({texture}, s_material, {at}, 0.0)")
                }
            }
            Expr::Channel { fetch, channel } => format!("{}.{}", e(fetch), channel.swizzle()),
            Expr::Rgb { fetch } => format!("{}.rgb", e(fetch)),
            Expr::DecodeNormal { fetch, format, green } => format!(
                "graph_decode_{}({}, {})",
                if format == NormalFormat::Rg { "rg" } else { "rgb" },
                e(fetch),
                if green == GreenAxis::Down { "-1.0" } else { "1.0" }
            ),
            Expr::Constant { ty: Ty::Color, uniform } => format!("{}.xyz", u(uniform)),
            Expr::Constant { uniform, .. } => format!("{}.x", u(uniform)),
            Expr::Add(a, b) => format!("{} + {}", as_ty(a, ty), as_ty(b, ty)),
            Expr::Multiply(a, b) => format!("{} * {}", as_ty(a, ty), as_ty(b, ty)),
            Expr::Max(a, b) => format!("max({}, {})", as_ty(a, ty), as_ty(b, ty)),
            Expr::Mix(a, b, m) => format!("mix({}, {}, {})", as_ty(a, ty), as_ty(b, ty), e(m)),
            Expr::Clamp { input, uniform } if ty == Ty::Color => format!(
                "clamp({}, vec3<f32>({u}.x), vec3<f32>({u}.y))",
                e(input),
                u = u(uniform)
            ),
            Expr::Clamp { input, uniform } => format!("clamp({}, {u}.x, {u}.y)", e(input), u = u(uniform)),
            Expr::OneMinus(input) if ty == Ty::Color => format!("vec3<f32>(1.0) - {}", e(input)),
            Expr::OneMinus(input) => format!("1.0 - {}", e(input)),
            Expr::Remap { input, uniform } if ty == Ty::Color => format!("graph_remap({}, {})", e(input), u(uniform)),
            Expr::Remap { input, uniform } => format!("graph_remap(vec3<f32>({}), {}).x", e(input), u(uniform)),
            Expr::HeightBlend { a, b, mask, uniform } => {
                format!("graph_height_blend({}, {}, {}, {}.x)", e(a), e(b), e(mask), u(uniform))
            }
            Expr::BlendNormals { base, detail, method } => format!(
                "graph_{}({}, {})",
                match method {
                    NormalBlend::Rnm => "rnm",
                    NormalBlend::Udn => "udn",
                    NormalBlend::Whiteout => "whiteout",
                },
                e(base),
                e(detail)
            ),
        };
        let _ = writeln!(out, "    let e{i} = {value};");
    }
    // Colour slots broadcast a scalar; occlusion reads a colour's R, as glTF reads its texture.
    let value = match output {
        Output::Albedo | Output::MetallicRoughness | Output::Emissive => as_ty(root, Ty::Color),
        Output::Occlusion if g.ty(root) == Ty::Color => format!("{}.x", e(root)),
        Output::Height | Output::Normal | Output::Occlusion => e(root),
    };
    let _ = write!(out, "    return {value};");
    out
}
