// Offset-vector bump mapping (Blinn 1978): N' = normalize(N + bu T + bv B), with the signed
// offsets (bu, bv) stored as 0.5 * b + 0.5 in R and G. In tangent space that is (bu, bv, 1).
fn normal_from_offsets(uv: vec2<f32>) -> vec3<f32> {
    let texel = textureSampleGrad({{OFFSET_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy);
    let offsets = (texel.rg * 2.0 - 1.0) * material.offset_strength;
    return safe_normalize(vec3<f32>(offsets, 1.0));
}
