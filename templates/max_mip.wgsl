// Maximum mipmaps (Tevs, Ihrke and Seidel 2008, "Maximum mipmaps for fast, accurate, and
// scalable dynamic height field rendering"; Drobot 2009, "Quadtree displacement mapping with
// height blending"). The ray walks a pyramid of cell maxima (surface::accel): above a node's
// maximum it jumps to the node's exit wall and climbs a level when it leaves the parent; when
// it gets below the maximum it descends; at level 0 it intersects the cell's bilinear patch
// exactly. Nothing is skipped, so it never misses the first intersection; the loop is bounded
// by MAX_SAMPLES and the budget by layer_count (a ray out of budget returns where it got to).
// Levels 1 and up are packed in one texture, level k starting at row P - (P >> (k - 1)),
// P = next_power_of_two(max(w, h)), the atlas height (ARCHITECTURE.md).
const MAX_MIP_START_LEVEL: u32 = {{MAX_MIP_START_LEVEL}}u;
// Stands for "never" in exit distances.
const FAR: f32 = 1e30;

// Normalised height h of texel p (0 <= p < size), as height_at reads it.
fn height_texel(p: vec2<i32>) -> f32 {
    let sample = textureLoad({{HEIGHT_TEXTURE}}, p, 0).{{HEIGHT_CHANNEL}};
#if HEIGHT_DEPTH
    return 1.0 - sample;
#else
    return sample;
#endif
}

// The maximum of node `node` of level `level >= 1`.
fn pyramid_node(level: u32, node: vec2<i32>, span: i32) -> f32 {
#if COUNT_FETCHES
    height_fetches = height_fetches + 1u;
#endif
    let row = span - (span >> (level - 1u));
    return textureLoad({{MAX_PYRAMID_TEXTURE}}, vec2<i32>(node.x, row + node.y), 0).r;
}

// Nodes per row and column at `level`: ceil(size / 2^level).
fn nodes_at(size: vec2<i32>, level: u32) -> vec2<i32> {
    return (size + vec2<i32>((1 << level) - 1)) >> vec2<u32>(level);
}

// The first tau in [0, tau_max] where the ray (cell fraction f0 + tau e, height z0 - tau) meets
// the bilinear patch with corners h = (h00, h10, h01, h11); -1 for none. The gap is a quadratic
// in tau; its smallest root in range is the first hit.
fn cell_hit(f0: vec2<f32>, e: vec2<f32>, z0: f32, tau_max: f32, h: vec4<f32>, scale: f32, bias: f32) -> f32 {
    let a_x = h.y - h.x;
    let a_y = h.z - h.x;
    let c = h.x - h.y - h.z + h.w;
    let h0 = h.x + a_x * f0.x + a_y * f0.y + c * f0.x * f0.y;
    let k1 = a_x * e.x + a_y * e.y + c * (f0.x * e.y + f0.y * e.x);
    let k2 = c * e.x * e.y;
    // gap(tau) = g0 + b tau + a tau^2
    let g0 = z0 - (scale * h0 + bias);
    if g0 <= 0.0 {
        return 0.0;
    }
    let b = -(1.0 + scale * k1);
    let a = -scale * k2;
    var root = FAR;
    if abs(a) <= 1e-6 * abs(b) {
        if b < 0.0 {
            root = -g0 / b;
        }
    } else {
        let disc = b * b - 4.0 * a * g0;
        if disc >= 0.0 {
            // The stable pair of roots (no cancellation between b and the square root).
            let q = -0.5 * (b + select(-1.0, 1.0, b >= 0.0) * sqrt(disc));
            let r1 = q / a;
            var r2 = FAR;
            if q != 0.0 {
                r2 = g0 / q;
            }
            if r1 >= 0.0 && r1 < root {
                root = r1;
            }
            if r2 >= 0.0 && r2 < root {
                root = r2;
            }
        }
    }
    if root <= tau_max {
        return root;
    }
    // Rounding can push a root that ends the segment just past it; the end's gap decides.
    let g_end = g0 + b * tau_max + a * tau_max * tau_max;
    return select(-1.0, tau_max, g_end <= 0.0);
}

fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let scale = material.height_scale;
    let bias = material.height_bias;
    let dir = view_offset(view_ts);
    let size = vec2<i32>(textureDimensions({{HEIGHT_TEXTURE}}));
    let sizef = vec2<f32>(size);
    let top = 32u - countLeadingZeros(u32(max(size.x, size.y)) - 1u);
    let span = 1 << top;
    let budget = layer_count(view_ts);
    // The ray in cell coordinates: p(t) = p_top + t e, at height z(t) = z_top - t.
    let z_top = scale + bias;
    let p_top = (uv0 + z_top * dir) * sizef - 0.5;
    let e = -dir * sizef;
    // `offset`: the period (a multiple of the size) the ray is in; `node`: its node there.
    var offset = floor(p_top / sizef) * sizef;
    var level = min(MAX_MIP_START_LEVEL, top);
    var node = clamp(vec2<i32>(floor(p_top - offset)) >> vec2<u32>(level), vec2<i32>(0), nodes_at(size, level) - 1);
    var t = 0.0;
    for (var i = 0u; i < MAX_SAMPLES; i = i + 1u) {
        if i >= budget {
            break;
        }
        let lo = vec2<f32>(node << vec2<u32>(level)) + offset;
        let hi = vec2<f32>(min((node + 1) << vec2<u32>(level), size)) + offset;
        var exit_x = FAR;
        if e.x > 0.0 {
            exit_x = (hi.x - p_top.x) / e.x;
        } else if e.x < 0.0 {
            exit_x = (lo.x - p_top.x) / e.x;
        }
        var exit_y = FAR;
        if e.y > 0.0 {
            exit_y = (hi.y - p_top.y) / e.y;
        } else if e.y < 0.0 {
            exit_y = (lo.y - p_top.y) / e.y;
        }
        let t_exit = max(min(exit_x, exit_y), t);
        if level == 0u {
#if COUNT_FETCHES
            height_fetches = height_fetches + 1u;
#endif
            let next = select(node + 1, vec2<i32>(0), node + 1 == size);
            let h = vec4<f32>(
                height_texel(node),
                height_texel(vec2<i32>(next.x, node.y)),
                height_texel(vec2<i32>(node.x, next.y)),
                height_texel(next),
            );
            let f0 = p_top + t * e - lo;
            let tau = cell_hit(f0, e, z_top - t, t_exit - t, h, scale, bias);
            if tau >= 0.0 {
                return uv0 + (z_top - t - tau) * dir;
            }
        } else {
            let node_max = scale * pyramid_node(level, node, span) + bias;
            if z_top - t_exit <= node_max {
                // The ray gets below this node's maximum inside it: go down to where it does.
                t = max(t, z_top - node_max);
                level = level - 1u;
                let p = p_top + t * e - offset;
                let child = vec2<i32>(floor(p)) >> vec2<u32>(level);
                node = clamp(child, node * 2, min(node * 2 + 1, nodes_at(size, level) - 1));
                continue;
            }
        }
        // Step into the neighbour through the exit wall; climb when the parent changes.
        t = t_exit;
        let old = node;
        let count = nodes_at(size, level);
        if exit_x <= exit_y {
            node.x = node.x + select(-1, 1, e.x > 0.0);
            if node.x >= count.x {
                node.x = 0;
                offset.x = offset.x + sizef.x;
            } else if node.x < 0 {
                node.x = count.x - 1;
                offset.x = offset.x - sizef.x;
            }
        } else {
            node.y = node.y + select(-1, 1, e.y > 0.0);
            if node.y >= count.y {
                node.y = 0;
                offset.y = offset.y + sizef.y;
            } else if node.y < 0 {
                node.y = count.y - 1;
                offset.y = offset.y - sizef.y;
            }
        }
        if level < top && any((node >> vec2<u32>(1u)) != (old >> vec2<u32>(1u))) {
            level = level + 1u;
            node = node >> vec2<u32>(1u);
        }
        if z_top - t < bias {
            break;
        }
    }
    return uv0 + (z_top - t) * dir;
}
