// relief "uber" shader: every structural choice of the permutations (uv search, normal source,
// normal-map space and format, height source, albedo, light count, reflections, debug view) is
// a branch on a uniform field, every texture is bound, the tangent is always read, and loops
// run to fixed caps (256 layers, 16 refine steps, 16 lights). It exists only to measure what
// minimal permutations save (docs/permutations.md); it computes the same maths as the templates.
// Lighting is always world space: the tangent-space path needs a per-light varying count,
// which a single module cannot switch at run time.

const MIN_VIEW_COS: f32 = 0.01;
const MAX_SAMPLES: u32 = 256u;
const MAX_REFINE_STEPS: u32 = 16u;
const MAX_LIGHTS: u32 = 16u;

// material.uv_search
const UV_PARALLAX: u32 = 1u;
const UV_LIMITED: u32 = 2u;
const UV_STEEP: u32 = 3u;
const UV_OCCLUSION: u32 = 4u;
const UV_RELIEF: u32 = 5u;
// material.normal_source
const NORMAL_OFFSET: u32 = 1u;
const NORMAL_HEIGHT: u32 = 2u;
const NORMAL_MAP: u32 = 3u;
// material.normal_space
const SPACE_TANGENT: u32 = 0u;
const SPACE_OBJECT: u32 = 1u;
// material.debug
const DEBUG_UV: u32 = 1u;
const DEBUG_NORMAL: u32 = 2u;
const DEBUG_SAMPLES: u32 = 3u;

struct Light {
    position: vec4<f32>,
    color: vec4<f32>,
}

struct Frame {
    view_proj: mat4x4<f32>,
    camera_position: vec4<f32>,
    light_count: u32,
    reflections: u32,
    lights: array<Light, 16>,
}

struct Object {
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
}

struct MaterialParams {
    base_color: vec4<f32>,
    ambient: f32,
    specular: f32,
    shininess: f32,
    reflectivity: f32,
    height_scale: f32,
    height_bias: f32,
    height_constant: f32,
    offset_strength: f32,
    uv_search: u32,
    min_samples: u32,
    max_samples: u32,
    refine_steps: u32,
    normal_source: u32,
    normal_space: u32,
    normal_rg: u32,
    green_down: u32,
    height_from_texture: u32,
    height_channel: u32,
    height_depth: u32,
    albedo_texture: u32,
    debug: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var t_environment: texture_cube<f32>;
@group(0) @binding(2) var s_environment: sampler;
@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var<uniform> material: MaterialParams;
@group(2) @binding(1) var s_material: sampler;
@group(2) @binding(2) var t_albedo: texture_2d<f32>;
@group(2) @binding(3) var t_height: texture_2d<f32>;
@group(2) @binding(4) var t_normal: texture_2d<f32>;
@group(2) @binding(5) var t_offset: texture_2d<f32>;

var<private> uv_ddx: vec2<f32>;
var<private> uv_ddy: vec2<f32>;
var<private> height_fetches: u32;

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) world_position: vec3<f32>,
    @location(2) world_normal: vec3<f32>,
    @location(3) world_tangent: vec4<f32>,
}

fn safe_normalize(v: vec3<f32>) -> vec3<f32> {
    let length_squared = dot(v, v);
    if length_squared > 1e-24 {
        return v * inverseSqrt(length_squared);
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

fn sign_not_zero(w: f32) -> f32 {
    return select(-1.0, 1.0, w >= 0.0);
}

fn view_offset(view_ts: vec3<f32>) -> vec2<f32> {
    return vec2<f32>(view_ts.x, -view_ts.y) / max(view_ts.z, MIN_VIEW_COS);
}

fn height_at(uv: vec2<f32>) -> f32 {
    height_fetches = height_fetches + 1u;
    var h = material.height_constant;
    if material.height_from_texture != 0u {
        let texel = textureSampleLevel(t_height, s_material, uv, 0.0);
        h = texel[min(material.height_channel, 3u)];
        if material.height_depth != 0u {
            h = 1.0 - h;
        }
    }
    return material.height_scale * h + material.height_bias;
}

fn layer_count(view_ts: vec3<f32>) -> u32 {
    let low = min(material.min_samples, MAX_SAMPLES);
    let high = clamp(material.max_samples, low, MAX_SAMPLES);
    let n = mix(f32(high), f32(low), abs(view_ts.z));
    return clamp(u32(round(n)), max(low, 1u), max(high, 1u));
}

struct March {
    z_above: f32,
    gap_above: f32,
    z_below: f32,
    gap_below: f32,
}

fn march(uv0: vec2<f32>, dir: vec2<f32>, layers: u32) -> March {
    let dz = material.height_scale / f32(layers);
    var z = material.height_scale + material.height_bias;
    var gap = z - height_at(uv0 + z * dir);
    var z_above = z;
    var gap_above = gap;
    for (var i = 0u; i < MAX_SAMPLES; i = i + 1u) {
        if i >= layers || gap <= 0.0 {
            break;
        }
        z_above = z;
        gap_above = gap;
        z = z - dz;
        gap = z - height_at(uv0 + z * dir);
    }
    return March(z_above, gap_above, z, gap);
}

fn search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    var uv = uv0;
    switch material.uv_search {
        case UV_PARALLAX: {
            uv = uv0 + height_at(uv0) * view_offset(view_ts);
        }
        case UV_LIMITED: {
            uv = uv0 + height_at(uv0) * vec2<f32>(view_ts.x, -view_ts.y);
        }
        case UV_STEEP, UV_OCCLUSION, UV_RELIEF: {
            let dir = view_offset(view_ts);
            let found = march(uv0, dir, layer_count(view_ts));
            var z = found.z_below;
            if material.uv_search == UV_OCCLUSION {
                let span = found.gap_above - found.gap_below;
                if span > 0.0 {
                    z = mix(found.z_above, found.z_below, found.gap_above / span);
                }
            }
            if material.uv_search == UV_RELIEF && found.gap_above > 0.0 {
                var above = found.z_above;
                var below = found.z_below;
                for (var i = 0u; i < MAX_REFINE_STEPS; i = i + 1u) {
                    if i >= material.refine_steps {
                        break;
                    }
                    let middle = 0.5 * (above + below);
                    if middle - height_at(uv0 + middle * dir) > 0.0 {
                        above = middle;
                    } else {
                        below = middle;
                    }
                }
                z = below;
            }
            uv = uv0 + z * dir;
        }
        default: {}
    }
    return uv;
}

fn decode_normal_map(uv: vec2<f32>) -> vec3<f32> {
    let texel = textureSampleGrad(t_normal, s_material, uv, uv_ddx, uv_ddy);
    var n = texel.rgb * 2.0 - 1.0;
    if material.normal_rg != 0u {
        n = vec3<f32>(n.xy, sqrt(max(0.0, 1.0 - dot(n.xy, n.xy))));
    }
    if material.green_down != 0u {
        n.y = -n.y;
    }
    return safe_normalize(n);
}

fn normal_from_height(uv: vec2<f32>) -> vec3<f32> {
    let texel = 1.0 / vec2<f32>(textureDimensions(t_height));
    let du = vec2<f32>(texel.x, 0.0);
    let dv = vec2<f32>(0.0, texel.y);
    let dz_du = (height_at(uv + du) - height_at(uv - du)) / (2.0 * texel.x);
    let dz_dv_up = (height_at(uv - dv) - height_at(uv + dv)) / (2.0 * texel.y);
    return safe_normalize(vec3<f32>(-dz_du, -dz_dv_up, 1.0));
}

fn normal_from_offsets(uv: vec2<f32>) -> vec3<f32> {
    let texel = textureSampleGrad(t_offset, s_material, uv, uv_ddx, uv_ddy);
    let offsets = (texel.rg * 2.0 - 1.0) * material.offset_strength;
    return safe_normalize(vec3<f32>(offsets, 1.0));
}

fn blinn_phong(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, geometric_cos: f32, albedo: vec3<f32>, radiance: vec3<f32>) -> vec3<f32> {
    let self_shadow = saturate(4.0 * geometric_cos);
    let n_dot_l = max(dot(n, l), 0.0);
    let h = safe_normalize(l + v);
    var specular = 0.0;
    if n_dot_l > 0.0 {
        specular = pow(max(dot(n, h), 0.0), material.shininess);
    }
    return radiance * self_shadow * (albedo * n_dot_l + material.specular * specular);
}

@vertex
fn vs_main(in: VertexInput) -> VertexOutput {
    var out: VertexOutput;
    let world_position = (object.model * vec4<f32>(in.position, 1.0)).xyz;
    out.clip_position = frame.view_proj * vec4<f32>(world_position, 1.0);
    out.uv = in.uv;
    out.world_position = world_position;
    out.world_normal = safe_normalize((object.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz);
    out.world_tangent = vec4<f32>(safe_normalize((object.model * vec4<f32>(in.tangent.xyz, 0.0)).xyz), in.tangent.w);
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    uv_ddx = dpdx(in.uv);
    uv_ddy = dpdy(in.uv);
    height_fetches = 0u;
    let ng = safe_normalize(in.world_normal);
    let t = safe_normalize(in.world_tangent.xyz - ng * dot(ng, in.world_tangent.xyz));
    let b = sign_not_zero(in.world_tangent.w) * cross(ng, t);
    let v = safe_normalize(frame.camera_position.xyz - in.world_position);
    let view_ts = vec3<f32>(dot(v, t), dot(v, b), dot(v, ng));
    let uv = search_uv(in.uv, view_ts);

    var n = ng;
    switch material.normal_source {
        case NORMAL_OFFSET: {
            let n_ts = normal_from_offsets(uv);
            n = safe_normalize(t * n_ts.x + b * n_ts.y + ng * n_ts.z);
        }
        case NORMAL_HEIGHT: {
            let n_ts = normal_from_height(uv);
            n = safe_normalize(t * n_ts.x + b * n_ts.y + ng * n_ts.z);
        }
        case NORMAL_MAP: {
            let m = decode_normal_map(uv);
            if material.normal_space == SPACE_TANGENT {
                n = safe_normalize(t * m.x + b * m.y + ng * m.z);
            } else if material.normal_space == SPACE_OBJECT {
                n = safe_normalize((object.normal_matrix * vec4<f32>(m, 0.0)).xyz);
            } else {
                n = m;
            }
        }
        default: {}
    }

    if material.debug == DEBUG_UV {
        return vec4<f32>(uv, 0.0, 1.0);
    }
    if material.debug == DEBUG_NORMAL {
        return vec4<f32>(n, 1.0);
    }
    if material.debug == DEBUG_SAMPLES {
        var layers = 0.0;
        if material.uv_search >= UV_STEEP {
            layers = f32(layer_count(view_ts));
        }
        return vec4<f32>(f32(height_fetches), layers, 0.0, 1.0);
    }

    var albedo = material.base_color.rgb;
    if material.albedo_texture != 0u {
        albedo = albedo * textureSampleGrad(t_albedo, s_material, uv, uv_ddx, uv_ddy).rgb;
    }
    var color = albedo * material.ambient;
    for (var i = 0u; i < MAX_LIGHTS; i = i + 1u) {
        if i >= frame.light_count {
            break;
        }
        let light = frame.lights[i];
        let l = safe_normalize(light.position.xyz - in.world_position * light.position.w);
        color = color + blinn_phong(n, l, v, dot(ng, l), albedo, light.color.rgb);
    }
    if frame.reflections != 0u {
        color = color + material.reflectivity * textureSampleLevel(t_environment, s_environment, reflect(-v, n), 0.0).rgb;
    }
    return vec4<f32>(color, 1.0);
}
