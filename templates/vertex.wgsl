@vertex
fn vs_main(in: VertexInput) -> VertexOutput {
    var out: VertexOutput;
    let world_position = (object.model * vec4<f32>(in.position, 1.0)).xyz;
    out.clip_position = frame.view_proj * vec4<f32>(world_position, 1.0);
    out.uv = in.uv;
#if SILHOUETTE_CURVED
    out.curvature = in.curvature;
#endif
#if NEEDS_WORLD_NORMAL
    let world_normal = safe_normalize((object.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz);
#endif
#if TANGENT_FRAME
    // Tangents move with the surface (the model matrix), normals with its inverse transpose.
    let world_tangent = safe_normalize((object.model * vec4<f32>(in.tangent.xyz, 0.0)).xyz);
#endif
#if LIGHTING_WORLD
#if NEEDS_WORLD_POSITION
    out.world_position = world_position;
#endif
#if WORLD_NORMAL_VARYING
    out.world_normal = world_normal;
#endif
#if TANGENT_FRAME
    out.world_tangent = vec4<f32>(world_tangent, in.tangent.w);
#endif
#endif
#if LIGHTING_TANGENT && NEEDS_WORLD_POSITION
    // Depth offset moves the world position along the view ray, in either lighting space.
    out.world_position = world_position;
#endif
#if LIGHTING_TANGENT && TANGENT_FRAME
    // Gram-Schmidt once more (a shearing model matrix tilts T off N), then B = w cross(N, T).
    let t = safe_normalize(world_tangent - world_normal * dot(world_normal, world_tangent));
    let b = sign_not_zero(in.tangent.w) * cross(world_normal, t);
#if NEEDS_VIEW_TS
    // L and V move to tangent space per vertex and are interpolated (not normalised: the
    // fragment stage normalises after interpolation).
    let to_eye = frame.camera_position.xyz - world_position;
    out.view_ts = vec3<f32>(dot(to_eye, t), dot(to_eye, b), dot(to_eye, world_normal));
#endif
#repeat TANGENT_LIGHTS
#if ONE_LIGHT
    let to_light_{{I}} = frame.light.position.xyz - world_position * frame.light.position.w;
#else
    let to_light_{{I}} = frame.lights[{{I}}].position.xyz - world_position * frame.lights[{{I}}].position.w;
#endif
    out.light_ts_{{I}} = vec3<f32>(dot(to_light_{{I}}, t), dot(to_light_{{I}}, b), dot(to_light_{{I}}, world_normal));
#endrepeat
#endif
    return out;
}
