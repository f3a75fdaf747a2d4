// The material graph's operations (src/graph): the graph functions below are lists of calls of
// these, written by graph::lower, and graph::eval is their CPU reference, line by line.
#if GRAPH_UV
// KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, folded on the CPU into two
// rows of a 2x3 matrix (graph::uv_rows): u' = dot(m0.xy, uv) + m0.z, v' = dot(m1.xy, uv) + m1.z.
fn graph_uv(uv: vec2<f32>, m0: vec4<f32>, m1: vec4<f32>) -> vec2<f32> {
    return vec2<f32>(dot(m0.xy, uv) + m0.z, dot(m1.xy, uv) + m1.z);
}

// A uv derivative moves with the linear part only, so a tiled read picks its mip level.
fn graph_uv_dir(d: vec2<f32>, m0: vec4<f32>, m1: vec4<f32>) -> vec2<f32> {
    return vec2<f32>(dot(m0.xy, d), dot(m1.xy, d));
}
#endif
#if GRAPH_DECODE_RGB
// normal_map.wgsl's decode: n = 2 rgb - 1, green flipped for DirectX maps, renormalised.
fn graph_decode_rgb(texel: vec4<f32>, green: f32) -> vec3<f32> {
    var n = texel.rgb * 2.0 - 1.0;
    n.y = n.y * green;
    return safe_normalize(n);
}
#endif
#if GRAPH_DECODE_RG
// Two-channel maps store x and y; z is the positive root of x^2 + y^2 + z^2 = 1.
fn graph_decode_rg(texel: vec4<f32>, green: f32) -> vec3<f32> {
    var xy = texel.rg * 2.0 - 1.0;
    xy.y = xy.y * green;
    return safe_normalize(vec3<f32>(xy, sqrt(max(0.0, 1.0 - dot(xy, xy)))));
}
#endif
#if GRAPH_REMAP
// Linear remap of [r.x, r.y] onto [r.z, r.w] (validation keeps r.x != r.y).
fn graph_remap(x: vec3<f32>, r: vec4<f32>) -> vec3<f32> {
    return r.z + (x - r.x) * ((r.w - r.z) / (r.y - r.x));
}
#endif
#if GRAPH_HEIGHT_BLEND
// Height blending (Mishkinis 2013, "Advanced Terrain Texture Splatting"): each layer's height
// plus its mask weight; only layers within `depth` of the highest contribute, weighted by how
// far above that line they are, so the higher layer wins at the transition.
fn graph_height_blend(a: f32, b: f32, mask: f32, depth: f32) -> f32 {
    let ha = a + (1.0 - mask);
    let hb = b + mask;
    let top = max(ha, hb) - depth;
    let wa = max(ha - top, 0.0);
    let wb = max(hb - top, 0.0);
    return (a * wa + b * wb) / (wa + wb);
}
#endif
#if GRAPH_RNM
// Reoriented normal mapping (Barre-Brisebois and Hill 2012, "Blending in Detail"): the detail
// normal rotated by the rotation taking +Z onto the base normal, t = base + (0,0,1),
// u = detail * (-1,-1,1), n = t dot(t, u) / t.z - u. t.z is kept off zero for a base that
// points below the surface (where the formula's rotation is undefined).
fn graph_rnm(base: vec3<f32>, detail: vec3<f32>) -> vec3<f32> {
    let t = base + vec3<f32>(0.0, 0.0, 1.0);
    let u = detail * vec3<f32>(-1.0, -1.0, 1.0);
    return safe_normalize(t * (dot(t, u) / max(t.z, 1e-4)) - u);
}
#endif
#if GRAPH_UDN
// UDN blending (Barre-Brisebois and Hill 2012, section "UDN"): n = (base.xy + detail.xy, base.z).
fn graph_udn(base: vec3<f32>, detail: vec3<f32>) -> vec3<f32> {
    return safe_normalize(vec3<f32>(base.xy + detail.xy, base.z));
}
#endif
#if GRAPH_WHITEOUT
// Whiteout blending (Barre-Brisebois and Hill 2012, section "Whiteout"):
// n = (base.xy + detail.xy, base.z detail.z).
fn graph_whiteout(base: vec3<f32>, detail: vec3<f32>) -> vec3<f32> {
    return safe_normalize(vec3<f32>(base.xy + detail.xy, base.z * detail.z));
}
#endif
#if ALBEDO_GRAPH

// The albedo's graph (before base_color).
fn graph_albedo(uv: vec2<f32>) -> vec3<f32> {
{{GRAPH_ALBEDO}}
}
#endif
#if HEIGHT_GRAPH

// The height's graph: h(uv), before scale and bias (textures.wgsl height_at).
fn graph_height(uv: vec2<f32>) -> f32 {
{{GRAPH_HEIGHT}}
}
#endif
#if NORMAL_GRAPH

// The tangent-space shading normal's graph.
fn graph_normal(uv: vec2<f32>) -> vec3<f32> {
{{GRAPH_NORMAL}}
}
#endif
#if METALLIC_ROUGHNESS_GRAPH

// The metallic-roughness graph, packed as glTF packs its texture: G roughness, B metallic.
fn graph_metallic_roughness(uv: vec2<f32>) -> vec3<f32> {
{{GRAPH_METALLIC_ROUGHNESS}}
}
#endif
#if OCCLUSION_GRAPH

// The occlusion graph (before the strength).
fn graph_occlusion(uv: vec2<f32>) -> f32 {
{{GRAPH_OCCLUSION}}
}
#endif
#if EMISSIVE_GRAPH

// The emissive graph (before the emissive factor).
fn graph_emissive(uv: vec2<f32>) -> vec3<f32> {
{{GRAPH_EMISSIVE}}
}
#endif
