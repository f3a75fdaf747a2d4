// Cone step mapping (Dummer 2006, "Cone step mapping: an iterative ray-heightfield intersection
// algorithm"), relaxed as Policarpo and Oliveira 2007 ("Relaxed cone stepping for relief
// mapping", GPU Gems 3 ch. 18). The ray advances to the wall of the cone of the bilinear cell
// it is over: the relaxed cones hold for every point of their cell (surface::accel, no exit
// point inside), and are read with textureLoad, never filtered (an interpolated cone map is not
// safe: Ban et al. 2024, "Robust cone step mapping"). So a step crosses the surface at most
// once and the binary search refines only that last bracket. A step is at least
// CONE_MIN_STEP_TEXELS of travel (the one place a thinner sliver can be stepped over).
const CONE_MIN_STEP_TEXELS: f32 = {{CONE_MIN_STEP_TEXELS}};

// The cone ratio of the cell holding uv, in uv per unit of normalised height.
fn cone_at(uv: vec2<f32>) -> f32 {
#if COUNT_FETCHES
    height_fetches = height_fetches + 1u;
#endif
    let size = vec2<i32>(textureDimensions({{CONE_TEXTURE}}));
    let p = vec2<i32>(floor(uv * vec2<f32>(size) - 0.5));
    let cell = ((p % size) + size) % size;
    return textureLoad({{CONE_TEXTURE}}, cell, 0).r;
}

fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let dir = view_offset(view_ts);
    let travel = length(dir);
    let size = vec2<f32>(textureDimensions({{CONE_TEXTURE}}));
    let steps = layer_count(view_ts);
    // Cone ratios are uv per unit of h; per unit of z they are ratio / scale.
    let inv_scale = 1.0 / max(material.height_scale, 1e-6);
    let min_dz = CONE_MIN_STEP_TEXELS / (max(size.x, size.y) * max(travel, 1e-6));
    var z = material.height_scale + material.height_bias;
    var above = z;
    var hit = false;
    for (var i = 0u; i < MAX_SAMPLES; i = i + 1u) {
        if i >= steps {
            break;
        }
        let uv = uv0 + z * dir;
        let gap = z - height_at(uv);
        if gap <= 0.0 {
            hit = true;
            break;
        }
        above = z;
        let cone = cone_at(uv) * inv_scale;
        // The ray reaches the cone's wall after descending gap * c / (c + travel).
        let dz = gap * cone / max(cone + travel, 1e-12);
        z = max(z - max(dz, min_dz), material.height_bias);
    }
    var below = z;
    if hit && above > below {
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
