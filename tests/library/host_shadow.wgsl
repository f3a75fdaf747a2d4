// A second hand-written host of relief's surface-function library (tests/library.rs), for a
// material with self-shadowing and normals from its height field: its own bindings and
// Lambert lighting, with the library's light visibility. The test puts the importer's import
// line above this text.

struct Host {
    view_proj: mat4x4<f32>,
    camera: vec4<f32>,
    // Direction toward a directional light (w = 0), for the Lambert term.
    light: vec4<f32>,
    ambient: f32,
    height_scale: f32,
    height_bias: f32,
    // The direction the host hands `relief_shadow` (the test passes a wrong one to see the
    // check fail; a correct host passes `light`).
    shadow_light: vec4<f32>,
}

@group(0) @binding(0) var<uniform> host: Host;
@group(0) @binding(1) var host_sampler: sampler;
@group(0) @binding(2) var albedo_map: texture_2d<f32>;
@group(0) @binding(3) var height_map: texture_2d<f32>;

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

// The mesh is drawn at the origin, unscaled: object space is world space.
@vertex
fn vs(in: Vertex) -> Varyings {
    var out: Varyings;
    out.clip = host.view_proj * vec4<f32>(in.position, 1.0);
    out.world = in.position;
    out.normal = in.normal;
    out.uv = in.uv;
    out.tangent = in.tangent;
    return out;
}

// Lambert and an ambient term in world space with the host's own frame; the direct term
// scaled by the fraction of the light the height field lets through.
@fragment
fn fs_shadowed(in: Varyings) -> @location(0) vec4<f32> {
    let uv_dx = dpdx(in.uv);
    let uv_dy = dpdy(in.uv);
    let view_ts = view_to_tangent(host.camera.xyz - in.world, in.normal, in.tangent);
    let uv = relief_uv(height_map, host_sampler, host.height_scale, host.height_bias, in.uv, view_ts);
    let normal_ts = relief_normal_ts(height_map, host_sampler, host.height_scale, host.height_bias, uv);
    let albedo = sample_albedo(albedo_map, host_sampler, uv_dx, uv_dy, uv);
    let light_ts = view_to_tangent(host.shadow_light.xyz, in.normal, in.tangent);
    let lit = relief_shadow(height_map, host_sampler, host.height_scale, host.height_bias, uv, light_ts);
    let n = normalize(in.normal);
    let t = normalize(in.tangent.xyz - n * dot(n, in.tangent.xyz));
    let b = select(-1.0, 1.0, in.tangent.w >= 0.0) * cross(n, t);
    let world_normal = normalize(t * normal_ts.x + b * normal_ts.y + n * normal_ts.z);
    let l = normalize(host.light.xyz);
    let color = albedo * (host.ambient + lit * max(dot(world_normal, l), 0.0));
    return vec4<f32>(color, 1.0);
}
