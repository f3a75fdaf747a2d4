// Blinn-Phong (Blinn 1977, "Models of light reflection for computer synthesized pictures").
// All vectors are unit and in one space (tangent or world). `geometric_cos` is the cosine of the
// light with the unperturbed normal: a perturbed normal may face a light that the surface
// itself faces away from, and this term keeps bumps from glowing on the unlit side.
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
