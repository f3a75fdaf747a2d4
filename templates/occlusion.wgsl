// Parallax occlusion mapping (Tatarchuk 2006, "Dynamic parallax occlusion mapping with
// approximate soft shadows"): after the march, intersect the ray with the straight segment
// between the last sample above and the first below. Exact where the field is planar
// between the two samples.
fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let dir = view_offset(view_ts);
    let found = march(uv0, dir, layer_count(view_ts));
    var z = found.z_below;
    // gap_above > gap_below whenever the march bracketed a crossing; otherwise the first
    // sample already touched the surface and there is no segment to intersect.
    let span = found.gap_above - found.gap_below;
    if span > 0.0 {
        let t = found.gap_above / span;
        z = mix(found.z_above, found.z_below, t);
    }
    return uv0 + z * dir;
}
