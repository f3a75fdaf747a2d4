// The surface-function library (`relief compile --emit library`): the material's surface as
// functions an engine calls from its own shader, with its structural choices (search, loop
// bounds, channels, normal format) as constants. The textures, the sampler, the uv derivatives
// and the runtime values a function reads become its leading parameters (src/emit/library.rs),
// so the maths here and below is the modules' own, not a copy.

#if TANGENT_FRAME
// A world-space vector in the tangent frame the modules build (fragment.wgsl): T made
// orthogonal to N, then B = w cross(N, T). `t.w` is the handedness.
fn view_to_tangent(v: vec3<f32>, n: vec3<f32>, t: vec4<f32>) -> vec3<f32> {
    let ng = safe_normalize(n);
    let tangent = safe_normalize(t.xyz - ng * dot(ng, t.xyz));
    let bitangent = sign_not_zero(t.w) * cross(ng, tangent);
    return vec3<f32>(dot(v, tangent), dot(v, bitangent), dot(v, ng));
}
#endif

#if UV_SEARCH
// The uv where the view ray meets the displaced surface. `view_ts` points from the surface
// toward the eye in tangent space (`view_to_tangent`), of any length.
fn relief_uv(uv: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    return search_uv(uv, safe_normalize(view_ts));
}
#endif

#if NEEDS_HEIGHT
// How far the surface lies below the polygon at uv, in uv units (the surface is
// z = scale * h + bias above it): where light rays start and a depth offset ends.
fn relief_depth(uv: vec2<f32>) -> f32 {
    return -height_at(uv);
}
#endif

#if NORMAL_TANGENT_SOURCE
// The shading normal in tangent space at uv (the found uv, where the material searches).
fn relief_normal_ts(uv: vec2<f32>) -> vec3<f32> {
    return {{TANGENT_NORMAL_EXPR}};
}
#endif

#if SHADOWS
// The fraction of a light that reaches the surface at uv past the height field (shadow.wgsl);
// `light_ts` points toward the light in tangent space, of any length.
fn relief_shadow(uv: vec2<f32>, light_ts: vec3<f32>) -> f32 {
    return light_visibility(uv, height_at(uv), safe_normalize(light_ts));
}
#endif
