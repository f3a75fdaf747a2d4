// Parallax mapping with scale and bias (Kaneko et al. 2001, "Detailed shape representation with
// parallax mapping"): one height fetch, then step to where a ray at that height would be.
// Exact for a flat field; the error grows with slope and with 1 / v.z at grazing angles.
fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    return uv0 + height_at(uv0) * view_offset(view_ts);
}
