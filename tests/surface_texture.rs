//! Textures: PNG round trips for every channel count and bit depth, GPU-exact sampling, and errors that name the file.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec4};
use relief::surface::texture::{MAX_TEXTURE_SIZE, Texture, TextureError, load_png};

fn temp_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("surface_texture");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Saves `texture` at `bits`, loads it back and compares exactly (values are k / (2^bits - 1)).
fn check(name: &str, texture: &Texture, bits: u8) {
    let path = temp_dir().join(format!("{name}.png"));
    texture.save_png(&path, bits).unwrap_or_else(|e| panic!("{e}"));
    let back = load_png(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        (back.width, back.height, back.channels, back.bits),
        (texture.width, texture.height, texture.channels, bits)
    );
    assert_eq!(back.texels, texture.texels, "{name}");
}

/// A texture whose values are exact at `bits`, with the expansions of `channels` applied.
fn pattern(channels: u8, bits: u8) -> Texture {
    let max = if bits == 8 { 255.0 } else { 65535.0 };
    let (w, h) = (5u32, 3u32);
    let texels = (0..w * h)
        .map(|k| {
            let c = |salt: u32| ((k * 7919 + salt * 104_729) % (max as u32 + 1)) as f32 / max;
            let (r, g, b, a) = (c(1), c(2), c(3), c(4));
            match channels {
                1 => [r, r, r, 1.0],
                2 => [r, r, r, a],
                3 => [r, g, b, 1.0],
                _ => [r, g, b, a],
            }
        })
        .collect();
    Texture::new(w, h, channels, bits, texels).unwrap()
}

#[test]
fn png_round_trips_for_every_channel_count_and_bit_depth() {
    for bits in [8u8, 16] {
        for channels in 1..=4u8 {
            check(&format!("c{channels}_b{bits}"), &pattern(channels, bits), bits);
        }
    }
}

#[test]
fn eight_bit_values_are_exactly_k_over_255() {
    let path = temp_dir().join("levels.png");
    let img = image::GrayImage::from_fn(256, 1, |x, _| image::Luma([x as u8]));
    img.save(&path).unwrap();
    let t = load_png(&path).unwrap();
    assert_eq!((t.channels, t.bits), (1, 8));
    for (k, texel) in t.texels.iter().enumerate() {
        assert_eq!(*texel, [k as f32 / 255.0, k as f32 / 255.0, k as f32 / 255.0, 1.0]);
    }
    assert_eq!(&t.to_rgba8()[..8], &[0, 0, 0, 255, 1, 1, 1, 255]);
}

#[test]
fn bilinear_sampling_is_the_gpu_linear_repeat_sampler() {
    let texels = vec![
        [0.0, 0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 0.0],
    ];
    let t = Texture::new(2, 2, 4, 8, texels).unwrap();
    // Texel centres return the texel.
    assert_eq!(t.sample_bilinear(Vec2::new(0.75, 0.25)), Vec4::new(1.0, 0.0, 0.0, 1.0));
    // The image centre is the mean of all four.
    assert_eq!(
        t.sample_bilinear(Vec2::new(0.5, 0.5)),
        Vec4::new(0.25, 0.25, 0.25, 0.75)
    );
    // uv (0, 0) lies between the four corner texels through the wrap: also the mean.
    assert_eq!(t.sample_bilinear(Vec2::ZERO), Vec4::new(0.25, 0.25, 0.25, 0.75));
    assert_eq!(
        t.sample_bilinear(Vec2::new(-1.25, 3.25)),
        t.sample_bilinear(Vec2::new(0.75, 0.25))
    );
    assert_eq!(t.fetch(-1, 2), Vec4::new(1.0, 0.0, 0.0, 1.0));
}

/// The error for `path` must name it.
fn check_error(path: &Path, expected: fn(&TextureError) -> bool) {
    let err = load_png(path).unwrap_err();
    assert!(expected(&err), "{path:?}: unexpected {err:?}");
    assert!(
        err.to_string().contains(&path.display().to_string()),
        "message must name the file: {err}"
    );
}

#[test]
fn missing_corrupt_unsupported_and_oversize_files_are_errors_naming_the_file() {
    let dir = temp_dir();
    check_error(&dir.join("does_not_exist.png"), |e| {
        matches!(e, TextureError::Missing { .. })
    });
    let corrupt = dir.join("corrupt.png");
    let mut bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/textures/bevy_parallax_example/cube_depth.png"),
    )
    .unwrap();
    bytes.truncate(200);
    std::fs::write(&corrupt, &bytes).unwrap();
    check_error(&corrupt, |e| matches!(e, TextureError::Corrupt { .. }));
    let garbage = dir.join("garbage.png");
    std::fs::write(&garbage, b"not an image at all").unwrap();
    check_error(&garbage, |e| matches!(e, TextureError::Corrupt { .. }));
    // An oversize image is refused from its header (a 1-row image keeps the file small).
    let big = dir.join("oversize.png");
    image::GrayImage::new(MAX_TEXTURE_SIZE + 1, 1).save(&big).unwrap();
    check_error(
        &big,
        |e| matches!(e, TextureError::TooLarge { width, .. } if *width == MAX_TEXTURE_SIZE + 1),
    );
}

#[test]
fn the_real_parallax_textures_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/textures/bevy_parallax_example");
    let depth = load_png(&dir.join("cube_depth.png")).unwrap();
    assert_eq!((depth.width, depth.height), (348, 348));
    let normal = load_png(&dir.join("cube_normal.png")).unwrap();
    assert_eq!((normal.width, normal.height), (348, 348));
    assert!(normal.channels >= 3);
    let color = load_png(&dir.join("cube_color.png")).unwrap();
    assert_eq!((color.width, color.height), (640, 640));
}
