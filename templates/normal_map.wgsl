// Normal-map decoding: 8-bit unorm k/255 maps to 2k/255 - 1 (0 -> -1, 255 -> +1), then
// renormalise, since quantisation and filtering shorten the vector.
fn decode_normal_map(uv: vec2<f32>) -> vec3<f32> {
    let texel = textureSampleGrad({{NORMAL_TEXTURE}}, s_material, uv, uv_ddx, uv_ddy);
#if NORMAL_MAP_RG
    // Two-channel maps store x and y; z is the positive root of x^2 + y^2 + z^2 = 1.
    var xy = texel.rg * 2.0 - 1.0;
#if NORMAL_MAP_GREEN_DOWN
    // DirectX convention: green points down the image.
    xy.y = -xy.y;
#endif
    let n = vec3<f32>(xy, sqrt(max(0.0, 1.0 - dot(xy, xy))));
#else
    var n = texel.rgb * 2.0 - 1.0;
#if NORMAL_MAP_GREEN_DOWN
    // DirectX convention: green points down the image.
    n.y = -n.y;
#endif
#endif
    return safe_normalize(n);
}
