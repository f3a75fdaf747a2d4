// The linear search shared by steep parallax, parallax occlusion and relief mapping.

// More layers toward grazing angles, where the ray crosses more texels per layer:
// n = mix(max, min, |v.z|), clamped to [min, max].
fn layer_count(view_ts: vec3<f32>) -> u32 {
#if FADE
    // Both bounds follow the footprint (fade.wgsl); MAX_SAMPLES still bounds the loop.
    let lo = fade_layers(MIN_SAMPLES);
    let hi = max(fade_layers(MAX_SAMPLES), lo);
    let n = mix(f32(hi), f32(lo), abs(view_ts.z));
    return clamp(u32(round(n)), lo, hi);
#else
    let n = mix(f32(MAX_SAMPLES), f32(MIN_SAMPLES), abs(view_ts.z));
    return clamp(u32(round(n)), MIN_SAMPLES, MAX_SAMPLES);
#endif
}

// The two ray samples that bracket the first intersection: ray height z and the gap
// (ray height minus surface height), >= 0 above the surface and <= 0 at or below it.
struct March {
    z_above: f32,
    gap_above: f32,
    z_below: f32,
    gap_below: f32,
}

// Walk down from the top of the field (z = scale + bias) to its bottom (z = bias) in
// `layers` equal steps, and stop at the first sample at or under the surface.
fn march(uv0: vec2<f32>, dir: vec2<f32>, layers: u32) -> March {
    let dz = material.height_scale / f32(layers);
    var z = material.height_scale + material.height_bias;
    var gap = z - height_at(uv0 + z * dir);
    var z_above = z;
    var gap_above = gap;
    // The bound is a compile-time constant, so no material can hang the GPU.
    for (var i = 0u; i < MAX_SAMPLES; i = i + 1u) {
        if i >= layers || gap <= 0.0 {
            break;
        }
        z_above = z;
        gap_above = gap;
        z = z - dz;
        gap = z - height_at(uv0 + z * dir);
    }
    return March(z_above, gap_above, z, gap);
}
