// Tone map of the lit colour, in linear light, before the target's sRGB encode: only in modules
// whose material asks for one (`lighting.tone_map`). Input is non-negative linear Rec. 709.
#if TONE_MAP_PBR_NEUTRAL
// Khronos PBR Neutral (Khronos Group 2024, PBR_Neutral/README.md, "PBR Neutral
// Specification"): F90 = 0.04, Ks = 0.8 - F90 (where highlight compression starts),
// Kd = 0.15 (how fast compressed colours desaturate toward white).
fn tone_map_pbr_neutral(c: vec3<f32>) -> vec3<f32> {
    let f90 = 0.04;
    let ks = 0.8 - f90;
    let kd = 0.15;
    let x = min(c.r, min(c.g, c.b));
    // The toe: a small offset that keeps blacks black (x - x^2 / (4 F90) below 2 F90).
    let f = select(f90, x - x * x / (4.0 * f90), x <= 2.0 * f90);
    let shifted = c - vec3<f32>(f);
    let p = max(shifted.r, max(shifted.g, shifted.b));
    if p <= ks {
        return shifted;
    }
    let pn = 1.0 - (1.0 - ks) * (1.0 - ks) / (p + 1.0 - 2.0 * ks);
    let g = 1.0 / (kd * (p - pn) + 1.0);
    return shifted * (pn / p) * g + vec3<f32>(pn) * (1.0 - g);
}
#endif
#if TONE_MAP_ACES
// Narkowicz, "ACES Filmic Tone Mapping Curve" (2016): a rational fit of ACES's RRT + ODT,
// per channel, pre-exposed as published (1 maps to about 0.8; max fit error 0.0138).
fn tone_map_aces(c: vec3<f32>) -> vec3<f32> {
    let a = 2.51;
    let b = 0.03;
    let d = 2.43;
    let e = 0.59;
    let f = 0.14;
    return saturate((c * (a * c + b)) / (c * (d * c + e) + f));
}
#endif
