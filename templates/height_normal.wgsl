// Height-field bump mapping (Blinn 1978, "Simulation of wrinkled surfaces"): the normal of
// the displaced surface by central differences one texel apart, n = (-dz/du, -dz/dv', 1).
// v' = 1 - v points up the image, so dz/dv' is the row above minus the row below.
fn normal_from_height(uv: vec2<f32>) -> vec3<f32> {
    let texel = 1.0 / height_texture_size();
    let du = vec2<f32>(texel.x, 0.0);
    let dv = vec2<f32>(0.0, texel.y);
    let dz_du = (height_at(uv + du) - height_at(uv - du)) / (2.0 * texel.x);
    let dz_dv_up = (height_at(uv - dv) - height_at(uv + dv)) / (2.0 * texel.y);
    return safe_normalize(vec3<f32>(-dz_du, -dz_dv_up, 1.0));
}
