// The glTF 2.0 metallic-roughness BRDF (glTF 2.0 specification, Appendix B "BRDF
// Implementation"): Lambert diffuse, the GGX / Trowbridge-Reitz distribution with
// alpha = roughness^2, the height-correlated Smith visibility term, Schlick's Fresnel with
// f0 = 0.04 for dielectrics and the base colour for metals, mixed by `metallic`.
// Roughness is clamped to MIN_ROUGHNESS: at alpha = 0 the distribution is a delta (0 / 0 at
// N.H = 1). N.V is made positive as Filament does (|N.V| + 1e-5): a perturbed normal may face
// away from the viewer. The light colour is the brightness of a white Lambertian surface
// facing the light (as in blinn_phong), so the BRDF is multiplied by pi.
const MIN_ROUGHNESS: f32 = {{MIN_ROUGHNESS}};
const PI: f32 = 3.14159265358979;

// The surface at one pixel: base colour (linear), metalness and perceptual roughness.
struct PbrSurface {
    base: vec3<f32>,
    metallic: f32,
    roughness: f32,
}

#if METALLIC_ROUGHNESS_TEXTURE
// glTF packs roughness in G and metallic in B (linear data); they scale the factors.
fn sample_metallic_roughness(uv: vec2<f32>) -> vec2<f32> {
    return textureSampleGrad({{METALLIC_ROUGHNESS_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy).gb;
}
#endif
#if METALLIC_ROUGHNESS_GRAPH
// The material graph's colour, packed as the texture is.
fn sample_metallic_roughness(uv: vec2<f32>) -> vec2<f32> {
    return graph_metallic_roughness(uv).gb;
}
#endif

#if OCCLUSION_TEXTURE
// glTF's occlusion: 1 + strength * (R - 1), applied to the ambient term.
fn sample_occlusion(uv: vec2<f32>) -> f32 {
    let ao = textureSampleGrad({{OCCLUSION_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy).r;
    return 1.0 + material.occlusion_strength * (ao - 1.0);
}
#endif
#if OCCLUSION_GRAPH
// The same, of the material graph's occlusion.
fn sample_occlusion(uv: vec2<f32>) -> f32 {
    return 1.0 + material.occlusion_strength * (graph_occlusion(uv) - 1.0);
}
#endif

#if EMISSIVE_TEXTURE
// glTF's emissive: emissiveFactor * emissiveTexture.rgb (colour: an sRGB slot is decoded by
// the GPU before filtering, so this is linear light).
fn sample_emissive(uv: vec2<f32>) -> vec3<f32> {
    return material.emissive.rgb * textureSampleGrad({{EMISSIVE_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy).rgb;
}
#endif
#if EMISSIVE_GRAPH
// The same, of the material graph's emissive colour.
fn sample_emissive(uv: vec2<f32>) -> vec3<f32> {
    return material.emissive.rgb * graph_emissive(uv);
}
#endif

fn pbr_surface(uv: vec2<f32>, base: vec3<f32>) -> PbrSurface {
#if METALLIC_ROUGHNESS_TEXTURE || METALLIC_ROUGHNESS_GRAPH
    let rm = sample_metallic_roughness(uv);
    return PbrSurface(base, material.metallic * rm.y, material.roughness * rm.x);
#else
    return PbrSurface(base, material.metallic, material.roughness);
#endif
}

// `geometric_cos` as in blinn_phong: bumps do not glow on the side the surface faces away from.
fn metallic_roughness(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, geometric_cos: f32, s: PbrSurface, radiance: vec3<f32>) -> vec3<f32> {
    let n_dot_l = dot(n, l);
    if n_dot_l <= 0.0 {
        return vec3<f32>(0.0);
    }
    let self_shadow = saturate(4.0 * geometric_cos);
    let h = safe_normalize(l + v);
    let n_dot_v = abs(dot(n, v)) + 1e-5;
    let n_dot_h = max(dot(n, h), 0.0);
    let v_dot_h = max(dot(v, h), 0.0);
    let roughness = max(s.roughness, MIN_ROUGHNESS);
    let alpha = roughness * roughness;
    let alpha2 = alpha * alpha;
    // D: GGX.
    let d_denominator = n_dot_h * n_dot_h * (alpha2 - 1.0) + 1.0;
    let d = alpha2 / (PI * d_denominator * d_denominator);
    // V: height-correlated Smith, G / (4 N.L N.V).
    let vis_l = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - alpha2) + alpha2);
    let vis_v = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - alpha2) + alpha2);
    let vis = 0.5 / (vis_l + vis_v);
    // F: Schlick.
    let f0 = mix(vec3<f32>(0.04), s.base, s.metallic);
    let fresnel = f0 + (vec3<f32>(1.0) - f0) * pow(1.0 - v_dot_h, 5.0);
    let c_diff = mix(s.base, vec3<f32>(0.0), s.metallic);
    let diffuse = (vec3<f32>(1.0) - fresnel) * c_diff / PI;
    let specular = fresnel * d * vis;
    return radiance * self_shadow * PI * (diffuse + specular) * n_dot_l;
}
