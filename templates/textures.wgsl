// Texture reads. Colour and normal reads use the derivatives of the unshifted uv, taken once in
// uniform control flow: inside a march the shifted uv jumps between neighbours, and implicit
// derivatives there would be garbage (Tatarchuk 2006 samples with tex2Dgrad for this reason);
// with them a mipmapped draw picks its level and anisotropic footprint.
#if ALBEDO_TEXTURE
fn sample_albedo(uv: vec2<f32>) -> vec3<f32> {
    return textureSampleGrad({{ALBEDO_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy).rgb;
}
#endif

#if HEIGHT_TEXTURE || HEIGHT_GRAPH
fn height_texture_size() -> vec2<f32> {
    return vec2<f32>(textureDimensions({{HEIGHT_TEXTURE}}));
}
#endif

#if NEEDS_HEIGHT
// The displaced surface: z(uv) = scale * h(uv) + bias, in uv units above the polygon.
fn height_at(uv: vec2<f32>) -> f32 {
#if COUNT_FETCHES
    height_fetches = height_fetches + {{HEIGHT_FETCHES}}u;
#endif
#if HEIGHT_TEXTURE
    // Level 0, always: the searches and the ground truth assume the full-resolution surface,
    // and a coarser level under a march would move its intersections (mipmapped draws give
    // the colour and normal reads their levels, not the heights). Where shading reads share
    // the module the heights have a sampler of their own (s_height, no anisotropy: lavapipe
    // takes anisotropic taps even at an explicit level).
    let sample = textureSampleLevel({{HEIGHT_TEXTURE}}, {{HEIGHT_SAMPLER}}, uv, 0.0).{{HEIGHT_CHANNEL}};
#if HEIGHT_DEPTH
    // A depth map stores white = low.
    let h = 1.0 - sample;
#else
    let h = sample;
#endif
#else
#if HEIGHT_GRAPH
    // The material graph's combined height (graph.wgsl), before scale and bias.
    let h = graph_height(uv);
#else
    let h = material.height_constant;
#endif
#endif
    return material.height_scale * h + material.height_bias;
}
#endif
