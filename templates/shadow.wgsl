// Self-shadowing of the height field, per light: from the found point (uv, z) toward the unit
// tangent-space light direction `l`. The light ray rises by `s` at uv + s * (l.x, -l.y) / l.z
// (ARCHITECTURE.md, "The displaced surface", with the light in the place of the eye; l.z is
// clamped like the view's) and enters the field at its top, s = scale + bias - z. A light at or
// below the horizon shadows fully; a light at the zenith samples the point itself, which is
// never above itself, so it never shadows.
#if SHADOWS_SOFT
// Soft (Tatarchuk 2006, "Dynamic parallax occlusion mapping with approximate soft shadows"):
// the shadow is the largest height excess of the surface over the light ray, weighted toward
// occluders near the point (1 - t) and times the softness, relative to the height scale.
#else
// Hard (Policarpo, Oliveira and Comba 2005, "Real-time relief mapping on arbitrary polygonal
// surfaces"): march from where the light ray enters the field down toward the point; the point
// is in shadow when the ray is under the surface before it reaches the point. (Their binary
// search then locates that crossing; where it is does not change in-or-out, so it is not run.)
#endif
fn light_visibility(uv: vec2<f32>, z: f32, l: vec3<f32>) -> f32 {
    if l.z <= 0.0 {
        return 0.0;
    }
    let dir = vec2<f32>(l.x, -l.y) / max(l.z, MIN_VIEW_COS);
    let rise = material.height_scale + material.height_bias - z;
#if SHADOWS_SOFT
    var excess = 0.0;
#endif
    // Sample i is at the middle of the (SHADOW_SAMPLES - i)-th of SHADOW_SAMPLES equal parts of
    // the rise: the first next to the entry, the last next to the point. A compile-time bound.
    for (var i = 0u; i < SHADOW_SAMPLES; i = i + 1u) {
        let t = (f32(SHADOW_SAMPLES - i) - 0.5) / f32(SHADOW_SAMPLES);
        let s = t * rise;
        let gap = z + s - height_at(uv + s * dir);
#if SHADOWS_SOFT
        excess = max(excess, -gap * (1.0 - t));
#else
        if gap < 0.0 {
            return 0.0;
        }
#endif
    }
#if SHADOWS_SOFT
    return 1.0 - saturate(material.shadow_softness * excess / max(abs(material.height_scale), 1e-6));
#else
    return 1.0;
#endif
}
