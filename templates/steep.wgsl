// Steep parallax mapping (McGuire and McGuire 2005, "Steep parallax mapping"): the first layer
// under the surface. The answer is quantised to the layer thickness.
fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let dir = view_offset(view_ts);
    let found = march(uv0, dir, layer_count(view_ts));
    return uv0 + found.z_below * dir;
}
