//! Colour management on the CPU: the sRGB transfer functions exactly as GPUs apply them to sRGB
//! texture formats and targets (IEC 61966-2-1; the Vulkan and WebGPU specs use the same
//! piecewise curve), for the CPU reference and for building mip levels in linear light.

/// sRGB-encoded value (0..1) to linear light: the decode an sRGB texture format applies when
/// it is sampled, before filtering.
pub fn srgb_to_linear(encoded: f32) -> f32 {
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light (clamped to 0..1) to its sRGB encoding: what an sRGB render target stores.
pub fn linear_to_srgb(linear: f32) -> f32 {
    let linear = linear.clamp(0.0, 1.0);
    if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// [`srgb_to_linear`] of the RGB of a texel; alpha is linear in sRGB formats and kept.
pub fn decode_texel(texel: [f32; 4]) -> [f32; 4] {
    [
        srgb_to_linear(texel[0]),
        srgb_to_linear(texel[1]),
        srgb_to_linear(texel[2]),
        texel[3],
    ]
}

/// [`linear_to_srgb`] of the RGB of a texel; alpha kept.
pub fn encode_texel(texel: [f32; 4]) -> [f32; 4] {
    [
        linear_to_srgb(texel[0]),
        linear_to_srgb(texel[1]),
        linear_to_srgb(texel[2]),
        texel[3],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transfer_functions_invert_each_other_on_every_8_bit_code() {
        for k in 0..=255u32 {
            let encoded = k as f32 / 255.0;
            let round_trip = (linear_to_srgb(srgb_to_linear(encoded)) * 255.0).round() as u32;
            assert_eq!(round_trip, k);
        }
        // Mid grey: code 128 is 21.6% of the light, and half the light is code 188.
        assert!((srgb_to_linear(128.0 / 255.0) - 0.2158605).abs() < 1e-6);
        assert_eq!((linear_to_srgb(0.5) * 255.0).round(), 188.0);
    }
}
