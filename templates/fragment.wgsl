#if DEPTH_OFFSET
// The found point's device depth, which the entry point below writes.
var<private> found_depth: f32;

fn shade(in: VertexOutput) -> vec4<f32> {
#else
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
#endif
#if UV_DERIVATIVES
    uv_ddx = dpdx(in.uv);
    uv_ddy = dpdy(in.uv);
#endif
#if DEPTH_OFFSET
    // Derivatives in uniform control flow, before the search (depth_offset.wgsl).
    let world_dx = dpdx(in.world_position);
    let world_dy = dpdy(in.world_position);
    let uv_dx = dpdx(in.uv);
    let uv_dy = dpdy(in.uv);
#endif
#if FADE
    // The footprint's level in uniform control flow, before the search (fade.wgsl).
    fade_level = texel_level(dpdx(in.uv), dpdy(in.uv));
#endif
    // ---- frame and view ----
#if LIGHTING_WORLD && WORLD_NORMAL_VARYING
    let ng = safe_normalize(in.world_normal);
#endif
#if LIGHTING_WORLD && TANGENT_FRAME
    let t = safe_normalize(in.world_tangent.xyz - ng * dot(ng, in.world_tangent.xyz));
    let b = sign_not_zero(in.world_tangent.w) * cross(ng, t);
#endif
#if LIGHTING_WORLD && NEEDS_CAMERA
    let v = safe_normalize(frame.camera_position.xyz - in.world_position);
#endif
#if LIGHTING_WORLD && UV_SEARCH
    let view_ts = vec3<f32>(dot(v, t), dot(v, b), dot(v, ng));
#endif
#if LIGHTING_TANGENT && NEEDS_VIEW_TS
    let view_ts = safe_normalize(in.view_ts);
    let v = view_ts;
#endif

    // ---- texture coordinate ----
#if SILHOUETTE_CURVED
    // Curved silhouettes (Oliveira and Policarpo 2005): a ray that leaves the curved field
    // without meeting it passed beside the displaced surface, so the polygon shows nothing.
    let curved = search_uv_curved(in.uv, view_ts, in.curvature);
    if !curved.hit {
        discard;
    }
    let uv = curved.uv;
#else
#if UV_SEARCH
#if FADE
    let uv = faded_search_uv(in.uv, view_ts);
#else
    let uv = search_uv(in.uv, view_ts);
#endif
#else
    let uv = in.uv;
#endif
#endif
#if SILHOUETTE_CLIP
    // Bounds clipping (three.js PR #33953): a search that leaves the tile saw past the edge of
    // the displaced surface, so the polygon shows nothing there.
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) {
        discard;
    }
#endif
#if FOUND_HEIGHT
    // The surface height at the found uv: where light rays start and the depth offset ends.
    let found_z = height_at(uv);
#endif
#if DEPTH_OFFSET
    found_depth = offset_depth(in.world_position, in.clip_position.z, found_z, view_ts, world_dx, world_dy, uv_dx, uv_dy);
#endif

    // ---- shading normal ----
#if NEEDS_NORMAL
#if NORMAL_TANGENT_SOURCE
    let n_ts = {{TANGENT_NORMAL_EXPR}};
#endif
#if LIGHTING_WORLD
#if NORMAL_TANGENT_SOURCE
    let n = safe_normalize(t * n_ts.x + b * n_ts.y + ng * n_ts.z);
#endif
#if NORMAL_OBJECT_MAP
    let n = safe_normalize((object.normal_matrix * vec4<f32>(decode_normal_map(uv), 0.0)).xyz);
#endif
#if NORMAL_WORLD_MAP
    let n = decode_normal_map(uv);
#endif
#if NORMAL_GEOMETRIC && WORLD_NORMAL_VARYING
    let n = ng;
#endif
#endif
#if LIGHTING_TANGENT
#if NORMAL_TANGENT_SOURCE
    let n = n_ts;
#else
    let n = vec3<f32>(0.0, 0.0, 1.0);
#endif
#endif
#endif

    // ---- output ----
#if DEBUG_UV
    return vec4<f32>(uv, 0.0, 1.0);
#endif
#if DEBUG_NORMAL
    return vec4<f32>(n, 1.0);
#endif
#if DEBUG_SAMPLES
#if COUNT_FETCHES
    return vec4<f32>(f32(height_fetches), {{LAYERS_EXPR}}, 0.0, 1.0);
#else
    // Nothing reads heights: zero fetches, and no counter is declared for them.
    return vec4<f32>(0.0, {{LAYERS_EXPR}}, 0.0, 1.0);
#endif
#endif
#if LIT
#if ALBEDO_TEXTURE
    let albedo = material.base_color.rgb * sample_albedo(uv);
#else
#if ALBEDO_GRAPH
    let albedo = material.base_color.rgb * graph_albedo(uv);
#else
    let albedo = material.base_color.rgb;
#endif
#endif
    var color = albedo * material.ambient;
#if LIGHTING_METALLIC_ROUGHNESS
    let surface = pbr_surface(uv, albedo);
#if OCCLUSION_TEXTURE || OCCLUSION_GRAPH
    color = color * sample_occlusion(uv);
#endif
#endif
#if LIGHTING_WORLD && ONE_LIGHT
    let l = safe_normalize(frame.light.position.xyz - in.world_position * frame.light.position.w);
#if SHADOWS
    let lit_fraction = light_visibility(uv, found_z, vec3<f32>(dot(l, t), dot(l, b), dot(l, ng)));
    color = color + lit_fraction * {{BRDF}}(n, l, v, dot(ng, l), {{SURFACE}}, frame.light.color.rgb);
#else
    color = color + {{BRDF}}(n, l, v, dot(ng, l), {{SURFACE}}, frame.light.color.rgb);
#endif
#endif
#if LIGHTING_WORLD && LIGHT_ARRAY
    for (var i = 0u; i < LIGHT_COUNT; i = i + 1u) {
        let light = frame.lights[i];
        let l = safe_normalize(light.position.xyz - in.world_position * light.position.w);
#if SHADOWS
        let lit_fraction = light_visibility(uv, found_z, vec3<f32>(dot(l, t), dot(l, b), dot(l, ng)));
        color = color + lit_fraction * {{BRDF}}(n, l, v, dot(ng, l), {{SURFACE}}, light.color.rgb);
#else
        color = color + {{BRDF}}(n, l, v, dot(ng, l), {{SURFACE}}, light.color.rgb);
#endif
    }
#endif
    // Tangent space: one interpolated light vector per light (vertex.wgsl); its z is the
    // cosine with the geometric normal.
#repeat TANGENT_LIGHTS
    let l_{{I}} = safe_normalize(in.light_ts_{{I}});
#if SHADOWS
    let lit_fraction_{{I}} = light_visibility(uv, found_z, l_{{I}});
#if ONE_LIGHT
    color = color + lit_fraction_{{I}} * {{BRDF}}(n, l_{{I}}, v, l_{{I}}.z, {{SURFACE}}, frame.light.color.rgb);
#else
    color = color + lit_fraction_{{I}} * {{BRDF}}(n, l_{{I}}, v, l_{{I}}.z, {{SURFACE}}, frame.lights[{{I}}].color.rgb);
#endif
#else
#if ONE_LIGHT
    color = color + {{BRDF}}(n, l_{{I}}, v, l_{{I}}.z, {{SURFACE}}, frame.light.color.rgb);
#else
    color = color + {{BRDF}}(n, l_{{I}}, v, l_{{I}}.z, {{SURFACE}}, frame.lights[{{I}}].color.rgb);
#endif
#endif
#endrepeat
#if REFLECTIONS
    // Reflections need the world-space normal: the reason world-space lighting exists.
    color = color + material.reflectivity * textureSampleLevel(t_environment, s_environment, reflect(-v, n), 0.0).rgb;
#endif
#if LIGHTING_METALLIC_ROUGHNESS
#if EMISSIVE_TEXTURE || EMISSIVE_GRAPH
    color = color + sample_emissive(uv);
#else
    color = color + material.emissive.rgb;
#endif
#endif
#if TONE_MAP
    // In linear light, before the target's sRGB encode (tone_map.wgsl).
    color = {{TONE_MAP}}(color);
#endif
    return vec4<f32>(color, 1.0);
#endif
}
#if DEPTH_OFFSET

struct FragmentOutput {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

// Writing frag_depth turns early depth testing off, so only modules that ask for it do.
@fragment
fn fs_main(in: VertexOutput) -> FragmentOutput {
    let color = shade(in);
    return FragmentOutput(color, found_depth);
}
#endif
