//! Normal-map codec: unorm8 encode/decode and the shader's decode (3- or 2-channel, green up or down), in f32 like the GPU.

use glam::Vec3;

/// Encodes a unit vector as `round((n * 0.5 + 0.5) * 255)` per component (clamped to [0, 255]).
pub fn encode_unorm8(n: Vec3) -> [u8; 3] {
    let e = |c: f32| ((c * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8;
    [e(n.x), e(n.y), e(n.z)]
}

/// One unorm8 component to [-1, 1]: `k / 255 * 2 - 1`, so 0 is exactly -1 and 255 exactly +1
/// (what a GPU's unorm fetch followed by `2 * x - 1` gives).
pub fn unorm8_to_signed(k: u8) -> f32 {
    k as f32 / 255.0 * 2.0 - 1.0
}

/// Decodes an 8-bit RGB normal: component-wise [`unorm8_to_signed`], then renormalised (the
/// encoding rounds, so the decoded vector is not unit). 127.5 is not an integer, so no
/// component decodes to 0 and the vector is never zero.
pub fn decode_unorm8(rgb: [u8; 3]) -> Vec3 {
    Vec3::new(
        unorm8_to_signed(rgb[0]),
        unorm8_to_signed(rgb[1]),
        unorm8_to_signed(rgb[2]),
    )
    .normalize()
}

/// The shader's decode of a sampled normal-map value `rgb` in [0, 1] (step by step, in f32,
/// so the GPU and the CPU reference agree):
/// 1. `n = 2 * rgb - 1`.
/// 2. Two-channel maps store only x and y: `z = sqrt(max(0, 1 - x^2 - y^2))` (the max keeps
///    filtered or rounded values with `x^2 + y^2 > 1` from producing NaN).
/// 3. Green down (DirectX) maps store `-y`: flip it, so the result is in the convention's
///    green-up tangent space (B points up the image).
/// 4. Renormalise. A zero vector (a mid-grey texel in a 3-channel map) decodes to +Z, the
///    unperturbed normal; the shader does the same with a `select` on the length.
pub fn decode(rgb: Vec3, two_channel: bool, green_down: bool) -> Vec3 {
    let mut n = rgb * 2.0 - Vec3::ONE;
    if two_channel {
        n.z = (1.0 - n.x * n.x - n.y * n.y).max(0.0).sqrt();
    }
    if green_down {
        n.y = -n.y;
    }
    let len2 = n.length_squared();
    if len2 > 0.0 { n / len2.sqrt() } else { Vec3::Z }
}
