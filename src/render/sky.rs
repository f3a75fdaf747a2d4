//! The built-in procedural skies (`Sky(Day|Sunset|Studio)` in a scene) as small cube maps:
//! a zenith-to-horizon gradient, a darker ground, and a sun disc. Deterministic, no files.

use glam::Vec3;

use super::texture::GpuImage;
use crate::scene::Sky;

/// Edge of each face of a built-in sky, in texels: reflections of bumpy surfaces blur the
/// environment anyway, so 64 is plenty and keeps the upload small.
pub const SKY_FACE_SIZE: u32 = 64;

struct Palette {
    zenith: Vec3,
    horizon: Vec3,
    ground: Vec3,
    /// Direction toward the sun.
    sun: Vec3,
    sun_color: Vec3,
    /// Cosine of the disc's angular radius.
    sun_cos: f32,
}

fn palette(sky: Sky) -> Palette {
    match sky {
        Sky::Day => Palette {
            zenith: Vec3::new(0.22, 0.42, 0.85),
            horizon: Vec3::new(0.75, 0.85, 0.95),
            ground: Vec3::new(0.32, 0.28, 0.22),
            sun: Vec3::new(0.4, 0.7, 0.3).normalize(),
            sun_color: Vec3::new(4.0, 3.8, 3.4),
            sun_cos: 0.995,
        },
        Sky::Sunset => Palette {
            zenith: Vec3::new(0.18, 0.16, 0.40),
            horizon: Vec3::new(1.0, 0.45, 0.18),
            ground: Vec3::new(0.16, 0.10, 0.08),
            sun: Vec3::new(-0.6, 0.08, -0.8).normalize(),
            sun_color: Vec3::new(4.0, 2.0, 0.8),
            sun_cos: 0.993,
        },
        // A grey studio cyclorama with one large soft box overhead instead of a sun.
        Sky::Studio => Palette {
            zenith: Vec3::splat(0.85),
            horizon: Vec3::splat(0.45),
            ground: Vec3::splat(0.12),
            sun: Vec3::new(0.0, 1.0, 0.2).normalize(),
            sun_color: Vec3::splat(2.5),
            sun_cos: 0.9,
        },
    }
}

/// Radiance of `sky` in direction `d` (unit, world space, Y up).
pub(crate) fn sky_radiance(sky: Sky, d: Vec3) -> Vec3 {
    let p = palette(sky);
    let base = if d.y >= 0.0 {
        // sqrt spreads the horizon colour over the lower sky, as haze does.
        p.horizon.lerp(p.zenith, d.y.sqrt())
    } else {
        p.horizon.lerp(p.ground, (-d.y * 4.0).min(1.0))
    };
    if d.dot(p.sun) >= p.sun_cos { p.sun_color } else { base }
}

/// The world direction through texel (`x`, `y`) of cube face `face` (+X, -X, +Y, -Y, +Z, -Z),
/// in the WebGPU / Vulkan cube-map convention (face rows top to bottom).
pub(crate) fn cube_direction(face: u32, x: u32, y: u32, size: u32) -> Vec3 {
    face_direction(face, x as i32, y as i32, size).normalize()
}

/// [`cube_direction`] unnormalised, for any integer texel (off the face too: the seamless
/// filtering of the CPU reference reads neighbours through it).
pub(crate) fn face_direction(face: u32, x: i32, y: i32, size: u32) -> Vec3 {
    let s = (x as f32 + 0.5) / size as f32 * 2.0 - 1.0;
    let t = (y as f32 + 0.5) / size as f32 * 2.0 - 1.0;
    match face {
        0 => Vec3::new(1.0, -t, -s),
        1 => Vec3::new(-1.0, -t, s),
        2 => Vec3::new(s, 1.0, t),
        3 => Vec3::new(s, -1.0, -t),
        4 => Vec3::new(s, -t, 1.0),
        _ => Vec3::new(-s, -t, -1.0),
    }
}

/// `sky` as a cube map of six `size x size` float faces (stacked +X, -X, +Y, -Y, +Z, -Z); the
/// sun is brighter than 1, so it goes up as half floats, not 8 bits.
pub fn sky_cube(sky: Sky, size: u32) -> GpuImage {
    let mut texels = Vec::with_capacity((6 * size * size) as usize);
    for face in 0..6 {
        for y in 0..size {
            for x in 0..size {
                texels.push(
                    sky_radiance(sky, cube_direction(face, x, y, size))
                        .extend(1.0)
                        .to_array(),
                );
            }
        }
    }
    GpuImage::rgba_f32(size, size, &texels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_centres_point_along_their_axes() {
        let axes = [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z];
        for (face, axis) in axes.iter().enumerate() {
            // Size 1: the one texel is the face centre.
            assert!(
                cube_direction(face as u32, 0, 0, 1).distance(*axis) < 1e-6,
                "face {face}"
            );
        }
        // Top row of a side face looks up.
        assert!(cube_direction(4, 8, 0, 16).y > 0.5);
    }

    #[test]
    fn skies_differ_and_have_a_sun() {
        for sky in [Sky::Day, Sky::Sunset, Sky::Studio] {
            let p = palette(sky);
            assert!(sky_radiance(sky, p.sun).max_element() > 1.0, "{sky:?} sun");
            assert!(
                sky_radiance(sky, Vec3::NEG_Y).max_element() < sky_radiance(sky, Vec3::Y).max_element(),
                "{sky:?} ground darker"
            );
        }
        assert_ne!(sky_cube(Sky::Day, 4), sky_cube(Sky::Sunset, 4));
        assert_eq!(sky_cube(Sky::Day, 4), sky_cube(Sky::Day, 4));
    }
}
