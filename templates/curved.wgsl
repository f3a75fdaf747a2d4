// Curved silhouettes (Oliveira and Policarpo 2005, "An efficient representation for surface
// details"): the height field lies on the quadric z = -(a u^2 + b v^2) that approximates the
// mesh around the vertex (a, b fitted on the CPU per vertex, in uv units, and interpolated).
// At ray height z the ray is z * dir from the polygon point, where the curved surface has
// fallen by c z^2, c = a dir.x^2 + b dir.y^2; its height over the curved surface is z + c z^2.
// On a convex surface a grazing ray turns back up before it reaches the bottom of the field
// and leaves it: it missed the displaced surface.
struct CurvedHit {
    uv: vec2<f32>,
    hit: bool,
}

// The ray's height over the curved surface minus the field's height, at ray height z.
fn curved_gap(uv0: vec2<f32>, dir: vec2<f32>, c: f32, z: f32) -> f32 {
    return z + c * z * z - height_at(uv0 + z * dir);
}

fn search_uv_curved(uv0: vec2<f32>, view_ts: vec3<f32>, curvature: vec2<f32>) -> CurvedHit {
    let dir = view_offset(view_ts);
    let c = curvature.x * dir.x * dir.x + curvature.y * dir.y * dir.y;
    let top = material.height_scale + material.height_bias;
    let bottom = material.height_bias;
    // Where the march ends: the first ray height where z + c z^2 = bottom (the stable root;
    // z = bottom when c = 0), or, where the ray turns back first (c > 0), where it leaves
    // through the top again. The march is then as long as that, in as many layers.
    let disc = 1.0 + 4.0 * c * bottom;
    var end = top;
    var reaches_bottom = true;
    if disc >= 0.0 {
        end = 2.0 * bottom / (1.0 + sqrt(disc));
    } else if c > 0.0 {
        end = (-1.0 - sqrt(max(1.0 + 4.0 * c * top, 0.0))) / (2.0 * c);
        reaches_bottom = false;
    }
    let layers = layer_count(view_ts);
    let dz = (top - end) / f32(layers);
    var z = top;
    var gap = curved_gap(uv0, dir, c, z);
    var z_above = z;
    var gap_above = gap;
    // The bound is a compile-time constant, as in march.wgsl.
    for (var i = 0u; i < MAX_SAMPLES; i = i + 1u) {
        if i >= layers || gap <= 0.0 {
            break;
        }
        z_above = z;
        gap_above = gap;
        z = z - dz;
        gap = curved_gap(uv0, dir, c, z);
    }
    // A ray that reaches the bottom meets the field there at the latest (rounding aside).
    let hit = gap <= 0.0 || reaches_bottom;
    var found = z;
#if UV_OCCLUSION
    // Parallax occlusion's secant between the last two samples (occlusion.wgsl).
    let span = gap_above - gap;
    if span > 0.0 {
        found = mix(z_above, z, gap_above / span);
    }
#endif
#if UV_RELIEF
    // Relief mapping's binary search (relief.wgsl), on the curved gap.
    if gap_above > 0.0 {
        var above = z_above;
        for (var i = 0u; i < REFINE_STEPS; i = i + 1u) {
            let middle = 0.5 * (above + found);
            if curved_gap(uv0, dir, c, middle) > 0.0 {
                above = middle;
            } else {
                found = middle;
            }
        }
    }
#endif
    return CurvedHit(uv0 + found * dir, hit);
}
