// Shared helpers. `safe_normalize` never divides by zero: interpolated vectors can vanish
// (a light exactly at a vertex, a camera in the surface), and a NaN would spread to the pixel.
fn safe_normalize(v: vec3<f32>) -> vec3<f32> {
    let length_squared = dot(v, v);
    if length_squared > 1e-24 {
        return v * inverseSqrt(length_squared);
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

#if NEEDS_VIEW_OFFSET
// Texture-coordinate travel per unit of height along the view ray (ARCHITECTURE.md,
// "The displaced surface"): B points toward decreasing v, hence -y. Clamping v.z keeps grazing
// and edge-on views finite; the CPU reference clamps the same way.
fn view_offset(view_ts: vec3<f32>) -> vec2<f32> {
    return vec2<f32>(view_ts.x, -view_ts.y) / max(view_ts.z, MIN_VIEW_COS);
}
#endif

#if TANGENT_FRAME
// Handedness is +1 or -1 per vertex; interpolation across a (split) seam never mixes them, but
// a sign of exactly 0 from bad input must not erase the bitangent.
fn sign_not_zero(w: f32) -> f32 {
    return select(-1.0, 1.0, w >= 0.0);
}
#endif
