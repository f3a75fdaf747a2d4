// Depth offset (Unity HDRP's pixel displacement, `LitDataDisplacement.hlsl`): the found point
// is on the view ray, -z / V.z uv units beyond the polygon point; it moves there in world space
// and is projected with the same view-projection. Inward only: a point above the polygon keeps
// the polygon's depth, so depth only grows and other geometry is never hidden by a point that
// the polygon itself would not have hidden.
fn offset_depth(world_position: vec3<f32>, polygon_depth: f32, z: f32, view_ts: vec3<f32>, world_dx: vec3<f32>, world_dy: vec3<f32>, uv_dx: vec2<f32>, uv_dy: vec2<f32>) -> f32 {
    // World units per uv unit: the square root of the area ratio of the pixel's footprint.
    // World position and uv are both affine on a planar polygon, so the ratio is exact there.
    let uv_area = abs(uv_dx.x * uv_dy.y - uv_dx.y * uv_dy.x);
    let world_area = length(cross(world_dx, world_dy));
    if z >= 0.0 || uv_area <= 0.0 {
        return polygon_depth;
    }
    let units = sqrt(world_area / uv_area);
    let to_eye = safe_normalize(frame.camera_position.xyz - world_position);
    let p = world_position - to_eye * (units * -z / max(view_ts.z, MIN_VIEW_COS));
    let clip = frame.view_proj * vec4<f32>(p, 1.0);
    return max(clip.z / clip.w, polygon_depth);
}
