//! The optional tone map (`lighting.tone_map`): the operators' known values from their
//! definitions (Khronos PBR Neutral's specification, Narkowicz's ACES fit), and a scene brighter
//! than 1 that clips to flat white without a tone map and keeps its shading with one, on the GPU
//! and in the CPU reference alike.

use glam::{Mat4, Vec3};
use relief::material::ToneMap;
use relief::render::{self, Camera, Frame, Light, Projection, TargetFormat, View, reference};
use relief::technique::cpu::tone_map;
use relief::{SceneNeeds, compile_str};

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

#[test]
fn pbr_neutral_follows_its_specification() {
    let neutral = |c: Vec3| tone_map(ToneMap::PbrNeutral, c);
    // Below the start of compression (peak <= Ks = 0.76 after the offset) a colour only loses
    // the offset F90 = 0.04 (min channel above 2 F90): hue and differences are kept.
    assert!(close(neutral(Vec3::splat(0.5)), Vec3::splat(0.46), 1e-6));
    assert!(close(
        neutral(Vec3::new(0.7, 0.3, 0.1)),
        Vec3::new(0.66, 0.26, 0.06),
        1e-6
    ));
    // The toe: min channel x <= 2 F90 loses x - x^2 / (4 F90), so blacks stay black and a grey
    // x maps to x^2 / 0.16.
    assert_eq!(neutral(Vec3::ZERO), Vec3::ZERO);
    assert!(close(neutral(Vec3::splat(0.04)), Vec3::splat(0.01), 1e-7));
    assert!(close(neutral(Vec3::splat(0.08)), Vec3::splat(0.04), 1e-7));
    // Continuous where compression starts (input grey 0.8, peak 0.76).
    let below = neutral(Vec3::splat(0.8 - 1e-4));
    let above = neutral(Vec3::splat(0.8 + 1e-4));
    assert!((above - below).max_element() < 3e-4, "{below} {above}");
    // Large values land below 1, and stay ordered.
    for x in [1.0f32, 2.0, 10.0, 1e3, 1e6] {
        let y = neutral(Vec3::splat(x));
        assert!(y.max_element() < 1.0 && y.min_element() > 0.75, "{x} -> {y}");
    }
    // The compressed peak is p_n = 1 - (1 - Ks)^2 / (p + 1 - 2 Ks), exactly.
    let c = Vec3::new(4.0, 2.0, 1.0);
    let p = 4.0 - 0.04;
    let pn = 1.0 - 0.24f32 * 0.24 / (p + 1.0 - 1.52);
    let y = neutral(c);
    assert!((y.x - pn).abs() < 1e-6, "{y} peak {pn}");
    // Hue-preserving desaturation: channel order kept, and the colour moves toward white (the
    // smallest channel's share of the peak grows from 0.96 / 3.96).
    assert!(y.x > y.y && y.y > y.z, "{y}");
    assert!(y.z / y.x > 0.96 / 3.96 + 0.2, "{y}");
    // The desaturation weight: g = 1 / (Kd (p - p_n) + 1) of the scaled colour.
    let g = 1.0 / (0.15 * (p - pn) + 1.0);
    assert!((y.y - (1.96 * pn / p * g + pn * (1.0 - g))).abs() < 1e-6);
    monotonic(neutral);
}

#[test]
fn aces_fit_follows_narkowicz() {
    let aces = |c: Vec3| tone_map(ToneMap::Aces, c);
    let f = |x: f32| (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    assert_eq!(aces(Vec3::ZERO), Vec3::ZERO);
    // "Data was pre-exposed, so 1 on input maps to ~0.8 on output".
    let one = aces(Vec3::ONE).x;
    assert!((one - 0.8038).abs() < 1e-3, "{one}");
    // Per channel, not hue-preserving: each channel on its own curve.
    let c = Vec3::new(2.0, 0.5, 0.1);
    assert!(close(aces(c), Vec3::new(f(2.0), f(0.5), f(0.1)), 1e-6));
    // Saturates to 1 where the rational passes 1 (x = 7.24) and beyond.
    assert_eq!(aces(Vec3::splat(8.0)), Vec3::ONE);
    assert_eq!(aces(Vec3::splat(1e6)), Vec3::ONE);
    assert!(aces(Vec3::splat(7.0)).x < 1.0);
    monotonic(aces);
}

/// Non-decreasing along greys and along a coloured ray, from 0 to 20.
fn monotonic(map: impl Fn(Vec3) -> Vec3) {
    for direction in [Vec3::ONE, Vec3::new(1.0, 0.4, 0.1)] {
        let mut last = Vec3::ZERO;
        for i in 0..=4000 {
            let y = map(direction * (i as f32 * 0.005));
            assert!(
                y.cmpge(last - Vec3::splat(1e-6)).all(),
                "not monotonic at {i}: {last} -> {y}"
            );
            last = y;
        }
    }
}

/// A texture-only brick wall, lit by a point light of radiance 4 close above its centre (the
/// cosine falls from 1 to 0.2 at the corners): most of it is brighter than 1 in linear light.
fn bright_wall(tone_map: &str) -> relief::Compiled {
    let text = format!(
        "(mode: TextureOnly, textures: {{ \"bricks\": Procedural(pattern: Bricks, output: Albedo) }},
          albedo: \"bricks\", lighting: (ambient: 0.1, specular: 0.3, shininess: 16.0 {tone_map}))"
    );
    compile_str(&text, "bright.ron", std::path::Path::new("."), SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn codes(frame: &Frame) -> Vec<[u8; 3]> {
    frame
        .pixels
        .iter()
        .map(|p| [0, 1, 2].map(|c| (p[c] * 255.0).round() as u8))
        .collect()
}

#[test]
fn a_scene_brighter_than_one_clips_without_a_tone_map_and_not_with_one() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let quad = relief::surface::builtin("quad").expect("quad");
    let camera = Camera::tilted(0.0, 3.0, Projection::Orthographic { height: 1.9 });
    let light = Light::point(Vec3::new(0.0, 0.0, 0.4), Vec3::splat(4.0));
    let view = View::new(camera, vec![light], 64, 64, TargetFormat::Rgba8Srgb);
    let render = |compiled: &relief::Compiled| {
        let frame = render::render_material(gpu, compiled, &quad, Mat4::IDENTITY, &view).expect("render");
        // GPU against CPU holds with the tone map as without (the sRGB encode's one code).
        let textures = render::material::load_textures(compiled).expect("textures");
        let cpu = reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
        let diff = render::diff_covered(&frame, &cpu.frame, 1.0);
        assert!(diff.covered == 64 * 64, "{diff:?}");
        assert!(diff.max <= 2.0 / 255.0, "{}: GPU against CPU {diff:?}", compiled.key());
        frame
    };
    let plain = codes(&render(&bright_wall("")));
    let clipped = plain.iter().filter(|c| c.contains(&255)).count();
    // Without a tone map the bright bricks are one flat white.
    assert!(clipped > plain.len() / 2, "{clipped} of {} clipped", plain.len());
    for map in ["PbrNeutral", "Aces"] {
        let compiled = bright_wall(&format!(", tone_map: Some({map})"));
        assert!(compiled.key().to_string().contains(".tm-"), "{}", compiled.key());
        let mapped = codes(&render(&compiled));
        let at_white = mapped.iter().filter(|c| c.contains(&255)).count();
        assert_eq!(at_white, 0, "{map}: {at_white} pixels still clip");
        // Where a channel clipped to one flat 255, the tone-mapped channel still shows the
        // bricks' shading: many distinct codes.
        for c in 0..3 {
            let where_clipped: Vec<usize> = (0..plain.len()).filter(|&i| plain[i][c] == 255).collect();
            if where_clipped.len() < 100 {
                continue;
            }
            let kept: std::collections::BTreeSet<u8> = where_clipped.iter().map(|&i| mapped[i][c]).collect();
            println!(
                "{map}: channel {c} clipped at {} pixels without it; {} distinct codes there with it",
                where_clipped.len(),
                kept.len()
            );
            assert!(kept.len() >= 10, "{map}: channel {c} keeps {} codes", kept.len());
        }
    }
}
