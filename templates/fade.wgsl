// Distance fade (Tatarchuk 2006, "Dynamic parallax occlusion mapping with approximate soft
// shadows"): the mip level of the height texture's footprint, from the unshifted uv's
// derivatives as the sampler would pick it, decides how much searching a fragment gets. Each
// level above 0 (a texel smaller than a pixel) halves the march's layers, since a uv error of
// e texels moves the pixel half as far; between FADE_START_LEVEL and FADE_END_LEVEL the found
// uv blends to the unshifted one, and past it the search is skipped: plain normal mapping.

const FADE_START_LEVEL: f32 = {{FADE_START_LEVEL}};
const FADE_END_LEVEL: f32 = {{FADE_END_LEVEL}};

// Set by fs_main in uniform control flow, before the search (derivatives need it).
var<private> fade_level: f32;

// 0.5 log2 of the larger squared footprint axis, in texels (the sampler's level of detail).
fn texel_level(uv_dx: vec2<f32>, uv_dy: vec2<f32>) -> f32 {
    let size = height_texture_size();
    let dx = uv_dx * size;
    let dy = uv_dy * size;
    return 0.5 * log2(max(max(dot(dx, dx), dot(dy, dy)), 1e-20));
}

// A layer count halved once per whole level above 0, never below one layer.
fn fade_layers(n: u32) -> u32 {
    let levels = u32(clamp(floor(fade_level), 0.0, 31.0));
    return max(n >> levels, 1u);
}

// How far the found uv has faded back to the unshifted one: 0 near, 1 far.
fn fade_weight() -> f32 {
    return clamp((fade_level - FADE_START_LEVEL) / (FADE_END_LEVEL - FADE_START_LEVEL), 0.0, 1.0);
}

fn faded_search_uv(uv0: vec2<f32>, view_ts: vec3<f32>) -> vec2<f32> {
    let w = fade_weight();
    if w >= 1.0 {
        return uv0;
    }
    return mix(search_uv(uv0, view_ts), uv0, w);
}
