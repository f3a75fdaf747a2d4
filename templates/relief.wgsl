// Relief mapping (Policarpo, Oliveira and Comba 2005, "Real-time relief mapping on arbitrary
// polygonal surfaces"): after the march, a binary search between the last sample above and the
// first below; each step halves the error. With 0 steps it is steep parallax mapping.
fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let dir = view_offset(view_ts);
    let found = march(uv0, dir, layer_count(view_ts));
    var above = found.z_above;
    var below = found.z_below;
    if found.gap_above > 0.0 {
        for (var i = 0u; i < REFINE_STEPS; i = i + 1u) {
            let middle = 0.5 * (above + below);
            if middle - height_at(uv0 + middle * dir) > 0.0 {
                above = middle;
            } else {
                below = middle;
            }
        }
    }
    return uv0 + below * dir;
}
