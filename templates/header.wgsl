// relief permutation {{KEY}}.
// Bindings and the vertex layout follow ARCHITECTURE.md ("Conventions"); Rust reads the same
// layout back from this module, so the two cannot drift apart.

#if NEEDS_VIEW_OFFSET
// Smallest cosine of the view with the surface normal used in a division (ARCHITECTURE.md).
const MIN_VIEW_COS: f32 = {{MIN_VIEW_COS}};
#endif
#if MARCH
const MIN_SAMPLES: u32 = {{MIN_SAMPLES}}u;
const MAX_SAMPLES: u32 = {{MAX_SAMPLES}}u;
#endif
#if REFINE
const REFINE_STEPS: u32 = {{REFINE_STEPS}}u;
#endif
#if SHADOWS
const SHADOW_SAMPLES: u32 = {{SHADOW_SAMPLES}}u;
#endif
#if LIGHT_ARRAY
const LIGHT_COUNT: u32 = {{LIGHT_COUNT}}u;
#endif

#if LIT
// position.w = 0: directional, xyz points toward the light; w = 1: point light at xyz.
struct Light {
    position: vec4<f32>,
    color: vec4<f32>,
}
#endif

struct Frame {
    view_proj: mat4x4<f32>,
#if NEEDS_CAMERA
    camera_position: vec4<f32>,
#endif
#if ONE_LIGHT
    light: Light,
#endif
#if LIGHT_ARRAY
    lights: array<Light, {{LIGHT_COUNT}}>,
#endif
}

struct Object {
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
}

#if HAS_PARAMS
struct MaterialParams {
{{MATERIAL_FIELDS}}
}
#endif

@group(0) @binding(0) var<uniform> frame: Frame;
#if REFLECTIONS
@group(0) @binding(1) var t_environment: texture_cube<f32>;
@group(0) @binding(2) var s_environment: sampler;
#endif
@group(1) @binding(0) var<uniform> object: Object;
#if HAS_PARAMS
@group(2) @binding(0) var<uniform> material: MaterialParams;
#endif
#if TEXTURES
@group(2) @binding(1) var s_material: sampler;
{{TEXTURE_BINDINGS}}
#endif
#if HEIGHT_SAMPLER
// Heights: level 0, no anisotropy, while s_material filters the shading reads (textures.wgsl).
@group(2) @binding({{HEIGHT_SAMPLER_BINDING}}) var s_height: sampler;
#endif
#if UV_DERIVATIVES
var<private> uv_ddx: vec2<f32>;
var<private> uv_ddy: vec2<f32>;
#endif
#if COUNT_FETCHES
var<private> height_fetches: u32;
#endif

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
#if TANGENT_FRAME
    @location(3) tangent: vec4<f32>,
#endif
#if SILHOUETTE_CURVED
    // (a, b) of the quadric z = -(a u^2 + b v^2) under the vertex, in uv units (curved.wgsl).
    @location(4) curvature: vec2<f32>,
#endif
}

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
{{VERTEX_OUTPUT_FIELDS}}
}
