// Parallax mapping with offset limiting (Welsh 2004, "Parallax mapping with offset limiting:
// a per-pixel approximation of uneven surfaces"): dropping the division by v.z bounds the
// offset by the height itself, which trades accuracy for no swimming at grazing angles.
fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    return uv0 + height_at(uv0) * vec2<f32>(view_ts.x, -view_ts.y);
}
