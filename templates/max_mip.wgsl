// Maximum mipmaps (Tevs, Ihrke and Seidel 2008, "Maximum mipmaps for fast, accurate, and
// scalable dynamic height field rendering"; Drobot 2009, "Quadtree displacement mapping with
// height blending"). The ray walks a pyramid of cell maxima (surface::accel): above a node's
// maximum it jumps to the node's exit wall (climbing to the new parent when it leaves its parent
// over the old parent's maximum); when it gets below the maximum it descends; at level 0 it intersects the cell's bilinear patch
// exactly. Nothing is skipped, so it never misses the first intersection. Each atlas texel holds
// the maxima of a node's four children (Drobot's packing): one fetch tests four nodes, and a move
// between siblings costs none. The budget is layer_count fetches, the loop 4 MAX_SAMPLES moves
// (a ray crosses at most three siblings between fetches); a ray out of budget returns where it
// got to. Levels 1 and up are packed in one texture, level k starting at row P - (P >> (k - 1)),
// P = next_power_of_two(max(w, h)), the atlas height (ARCHITECTURE.md).
const MAX_MIP_START_LEVEL: u32 = {{MAX_MIP_START_LEVEL}}u;
// Stands for "never" in exit distances.
const FAR: f32 = 1e30;

// The normalised heights h of the four texels around cell `cell` (h00, h10, h01, h11), as
// height_at reads them: one gather at the cell's centre (the sampler repeats, as the pyramid
// was built). Gather order is (i, j+1), (i+1, j+1), (i+1, j), (i, j).
fn cell_corners(cell: vec2<i32>, size: vec2<f32>) -> vec4<f32> {
#if COUNT_FETCHES
    height_fetches = height_fetches + 1u;
#endif
    let g = textureGather({{HEIGHT_GATHER_COMPONENT}}, {{HEIGHT_TEXTURE}}, {{HEIGHT_SAMPLER}}, (vec2<f32>(cell) + 1.0) / size);
#if HEIGHT_DEPTH
    return 1.0 - g.wzxy;
#else
    return g.wzxy;
#endif
}

// The maxima of the four children of node `node` of level `level >= 1` (see surface::accel).
fn pyramid_children(level: u32, node: vec2<i32>, span: i32) -> vec4<f32> {
#if COUNT_FETCHES
    height_fetches = height_fetches + 1u;
#endif
    let row = span - (span >> (level - 1u));
    return textureLoad({{MAX_PYRAMID_TEXTURE}}, vec2<i32>(node.x, row + node.y), 0);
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
    // `offset`: the period (a multiple of the size) the ray is in; `node`: its node there;
    // `siblings`: the maxima of the node and its siblings (its parent's texel).
    var offset = floor(p_top / sizef) * sizef;
    var level = min(MAX_MIP_START_LEVEL, max(top, 1u) - 1u);
    var node = clamp(vec2<i32>(floor(p_top - offset)) >> vec2<u32>(level), vec2<i32>(0), nodes_at(size, level) - 1);
    var spent = 0u;
    var siblings = vec4<f32>(FAR);
    if top > 0u {
        siblings = pyramid_children(level + 1u, node >> vec2<u32>(1u), span);
        spent = spent + 1u;
    }
    var t = 0.0;
    for (var i = 0u; i < 4u * MAX_SAMPLES; i = i + 1u) {
        if spent >= budget {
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
        let node_max = scale * siblings[(node.x & 1) + 2 * (node.y & 1)] + bias;
        if z_top - t_exit <= node_max {
            // The ray gets below this node's maximum inside it.
            if level == 0u {
                let h = cell_corners(node, sizef);
                spent = spent + 1u;
                let f0 = p_top + t * e - lo;
                let tau = cell_hit(f0, e, z_top - t, t_exit - t, h, scale, bias);
                if tau >= 0.0 {
                    return uv0 + (z_top - t - tau) * dir;
                }
            } else {
                // Go down to where it does, reading the four children at once.
                t = max(t, z_top - node_max);
                siblings = pyramid_children(level, node, span);
                spent = spent + 1u;
                level = level - 1u;
                let p = p_top + t * e - offset;
                let child = vec2<i32>(floor(p)) >> vec2<u32>(level);
                node = clamp(child, node * 2, min(node * 2 + 1, nodes_at(size, level) - 1));
                continue;
            }
        }
        // Step into the neighbour through the exit wall; a sibling is free, a new parent means
        // climbing to it (its maximum is in the grandparent's texel).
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
        if z_top - t < bias {
            break;
        }
        if any((node >> vec2<u32>(1u)) != (old >> vec2<u32>(1u))) {
            // A new parent (below the top's children the parent never changes, so level + 2 <=
            // top here). Over the old parent's maximum, climb to the new parent; under it, stay
            // and read the new parent's texel.
            let parent_max = scale * max(max(siblings.x, siblings.y), max(siblings.z, siblings.w)) + bias;
            if z_top - t > parent_max {
                level = level + 1u;
                node = node >> vec2<u32>(1u);
            }
            siblings = pyramid_children(level + 1u, node >> vec2<u32>(1u), span);
            spent = spent + 1u;
        }
    }
    return uv0 + (z_top - t) * dir;
}
