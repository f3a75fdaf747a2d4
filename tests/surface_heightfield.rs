//! Heightfields, the normal-map codec and procedural patterns: sampling, Blinn normals, ground-truth intersections.

use glam::{Vec2, Vec3};
use relief::surface::heightfield::Heightfield;
use relief::surface::normal_map::{decode, decode_unorm8, encode_unorm8, unorm8_to_signed};
use relief::surface::procedural::{self, DEFAULT_NORMAL_SCALE, Pattern, ProceduralOutput};
use relief::surface::{MIN_VIEW_COS, displaced_grid};

/// Ground truth against an expected uv, within `tol` (max abs component).
fn check(field: &Heightfield, uv0: Vec2, view: Vec3, scale: f32, bias: f32, expected: Vec2, tol: f32) {
    let got = field
        .first_intersection(uv0, view, scale, bias)
        .expect("an intersection");
    let err = (got - expected).abs().max_element();
    assert!(
        err <= tol,
        "uv0 {uv0} view {view} scale {scale} bias {bias}: got {got}, expected {expected} (error {err:e})"
    );
}

/// `offset per unit height` of the convention: (V.x, -V.y) / max(V.z, MIN_VIEW_COS).
fn offset(view: Vec3) -> Vec2 {
    let v = view.normalize();
    Vec2::new(v.x, -v.y) / v.z.max(MIN_VIEW_COS)
}

/// A field linear along u: h(texel i) = a + k * (i + 0.5) / width, so the bilinear field is
/// exactly `a + k * u` between the first and last texel centres.
fn ramp_u(width: u32, a: f32, k: f32) -> Heightfield {
    Heightfield::from_fn(width, 4, |x, _| a + k * (x as f32 + 0.5) / width as f32).unwrap()
}

#[test]
fn bilinear_sampling_matches_hand_computed_values_and_wraps() {
    // 3 x 2 texels:   0 1 2
    //                 3 4 5   (divided by 10)
    let f = Heightfield::new(3, 2, (0..6).map(|k| k as f32 / 10.0).collect()).unwrap();
    let centre = |x: f32, y: f32| Vec2::new((x + 0.5) / 3.0, (y + 0.5) / 2.0);
    assert_eq!(f.sample(centre(1.0, 1.0)), 0.4);
    // Halfway between texels (0,0), (1,0), (0,1), (1,1): mean of 0, 0.1, 0.3, 0.4.
    assert!((f.sample(centre(0.5, 0.5)) - 0.2).abs() < 1e-6);
    // u = 0 is halfway between texel 2 (wrapped from the left) and texel 0, on row 0's centre.
    assert!((f.sample(Vec2::new(0.0, 0.25)) - 0.1).abs() < 1e-6);
    // v = 0 is halfway between row 1 (wrapped from above) and row 0, on column 1's centre.
    assert!((f.sample(Vec2::new(0.5, 0.0)) - 0.25).abs() < 1e-6);
    // A quarter texel right of (1, 0)'s centre: 0.1 + 0.25 * (0.2 - 0.1).
    assert!((f.sample(centre(1.25, 0.0)) - 0.125).abs() < 1e-6);
    for uv in [Vec2::new(0.1, 0.7), Vec2::new(0.93, 0.02)] {
        for shift in [Vec2::new(1.0, 0.0), Vec2::new(-3.0, 2.0), Vec2::new(0.0, -1.0)] {
            assert!((f.sample(uv + shift) - f.sample(uv)).abs() < 1e-5, "{uv} + {shift}");
        }
    }
    assert_eq!(f.fetch(-1, -1), 0.5);
    assert_eq!(f.max_height(), 0.5);
}

#[test]
fn height_normals_of_flat_and_tilted_planes_are_exact() {
    let flat = Heightfield::from_fn(16, 16, |_, _| 0.7).unwrap();
    assert_eq!(flat.normal_from_heights(Vec2::new(0.3, 0.6), 0.1), Vec3::Z);
    // z = scale * (0.1 + 0.8 u): dz/du = 0.8 * scale.
    let (scale, k) = (0.05f32, 0.8f32);
    let field = ramp_u(64, 0.1, k);
    for uv in [Vec2::new(0.3, 0.5), Vec2::new(0.71, 0.13)] {
        let n = field.normal_from_heights(uv, scale);
        let expected = Vec3::new(-k * scale, 0.0, 1.0).normalize();
        assert!((n - expected).abs().max_element() < 1e-6, "{uv}: {n} vs {expected}");
    }
    // Heights growing down the image (with v) fall toward v' (up): n.y = -dz/dv' = +dz/dv > 0,
    // i.e. the normal leans up the image, which is what green-up maps store.
    let down = Heightfield::from_fn(4, 64, |_, y| (y as f32 + 0.5) / 64.0).unwrap();
    let n = down.normal_from_heights(Vec2::new(0.5, 0.5), scale);
    assert!(
        (n - Vec3::new(0.0, scale, 1.0).normalize()).abs().max_element() < 1e-6,
        "{n}"
    );
}

#[test]
fn height_normals_agree_with_the_displaced_geometry() {
    // The same surface two ways: Blinn's differences, and the normals of the real displaced
    // grid (one vertex per texel centre's neighbourhood). The quad's frame is T = X, B = Y, N = Z.
    let field = procedural::heightfield(Pattern::Bumps, 64);
    let mesh = displaced_grid(64, &field, DEFAULT_NORMAL_SCALE, 0.0);
    let mut worst = 1.0f32;
    for (uv, n) in mesh.uvs.iter().zip(&mesh.normals) {
        if uv.min_element() <= 0.0 || uv.max_element() >= 1.0 {
            continue; // one-sided at the grid's border
        }
        worst = worst.min(field.normal_from_heights(*uv, DEFAULT_NORMAL_SCALE).dot(*n));
    }
    println!("worst cosine between height normal and displaced-geometry normal: {worst}");
    // Both approximate the same slopes; 8-bit heights and the two stencils differ by < 2 degrees.
    assert!(worst > 0.9994, "worst cosine {worst}");
}

#[test]
fn displaced_grid_positions_follow_the_surface() {
    let field = ramp_u(8, 0.0, 1.0);
    let mesh = displaced_grid(4, &field, 0.1, 0.02);
    assert_eq!(mesh.positions.len(), 25);
    for (p, uv) in mesh.positions.iter().zip(&mesh.uvs) {
        assert_eq!(p.truncate(), Vec2::new(-1.0 + 2.0 * uv.x, 1.0 - 2.0 * uv.y));
        assert!((p.z - 2.0 * (0.1 * field.sample(*uv) + 0.02)).abs() < 1e-6);
    }
    assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-6));
}

#[test]
fn first_intersection_on_a_flat_plane_is_the_ray_plane_intersection() {
    let field = Heightfield::from_fn(8, 8, |_, _| 0.6).unwrap();
    let uv0 = Vec2::new(0.4, 0.55);
    for view in [
        Vec3::new(0.3, 0.2, 1.0),
        Vec3::new(-0.7, 0.4, 0.3),
        Vec3::new(0.0, -1.0, 0.2),
    ] {
        for (scale, bias) in [(0.1, -0.05), (0.04, 0.0), (0.2, -0.2)] {
            let z = scale * 0.6 + bias;
            check(&field, uv0, view, scale, bias, uv0 + z * offset(view), 1e-5);
        }
    }
    // Edge-on: V.z = 0 is clamped to MIN_VIEW_COS, the answer stays finite.
    check(&field, uv0, Vec3::X, 0.01, -0.006, uv0 + 0.0 * offset(Vec3::X), 1e-5);
    check(
        &field,
        uv0,
        Vec3::X,
        0.01,
        -0.005,
        uv0 + Vec2::new(0.001 / MIN_VIEW_COS, 0.0),
        1e-5,
    );
}

#[test]
fn first_intersection_special_cases_are_exact() {
    let field = procedural::heightfield(Pattern::Bricks, 64);
    let uv0 = Vec2::new(0.3, 0.7);
    // Straight down: the ray's uv never moves.
    assert_eq!(field.first_intersection(uv0, Vec3::Z, 0.1, -0.05), Some(uv0));
    // scale = 0: the surface is the plane z = bias.
    let view = Vec3::new(0.5, 0.5, 0.7);
    assert_eq!(
        field.first_intersection(uv0, view, 0.0, -0.03),
        Some(uv0 + (-0.03 * offset(view).as_dvec2()).as_vec2())
    );
    assert_eq!(field.first_intersection(Vec2::NAN, view, 0.1, 0.0), None);
    assert_eq!(field.first_intersection(uv0, Vec3::ZERO, 0.1, 0.0), None);
}

#[test]
fn first_intersection_on_a_tilted_plane_is_the_ray_plane_intersection() {
    // z(u) = s (a + k u) + b on the interior; the ray u(z) = u0 + z dx meets it at
    // z = (s a + s k u0 + b) / (1 - s k dx).
    let (a, k) = (0.1f32, 0.8f32);
    let field = ramp_u(128, a, k);
    for view in [
        Vec3::new(0.3, 0.2, 1.0),
        Vec3::new(-0.5, 0.1, 0.6),
        Vec3::new(0.2, -0.6, 0.5),
    ] {
        for (s, b) in [(0.1f32, -0.05f32), (0.05, 0.0)] {
            let uv0 = Vec2::new(0.5, 0.5);
            let d = offset(view);
            let z = (s * a + s * k * uv0.x + b) / (1.0 - s * k * d.x);
            check(&field, uv0, view, s, b, uv0 + z * d, 1e-5);
        }
    }
}

#[test]
fn first_intersection_hits_the_face_of_a_single_step() {
    // h = 1 on texels 0..16 and 0 on 16..32: the bilinear field ramps from 1 at u_a (centre of
    // texel 15) to 0 at u_b (centre of texel 16). The ray descends from the low side toward the
    // wall and must hit the ramp, not the floor behind it or the plateau.
    let field = Heightfield::from_fn(32, 4, |x, _| if x < 16 { 1.0 } else { 0.0 }).unwrap();
    let (u_a, u_b) = (15.5f32 / 32.0, 16.5f32 / 32.0);
    let (scale, bias) = (0.1f32, 0.0f32);
    let slope = scale / (u_b - u_a); // surface z = slope * (u_b - u) on the ramp
    for (view, du0) in [(Vec3::new(1.0, 0.0, 1.0), -0.02f32), (Vec3::new(0.6, 0.3, 0.5), -0.05)] {
        let uv0 = Vec2::new(u_a + du0, 0.5);
        let d = offset(view);
        let z = slope * (u_b - uv0.x) / (1.0 + slope * d.x);
        let hit = uv0 + z * d;
        assert!(
            hit.x > u_a && hit.x < u_b && z < scale,
            "fixture must hit the ramp: {hit} z {z}"
        );
        check(&field, uv0, view, scale, bias, hit, 1e-4);
    }
}

#[test]
fn normal_codec_round_trips_within_one_level() {
    assert_eq!(unorm8_to_signed(0), -1.0);
    assert_eq!(unorm8_to_signed(255), 1.0);
    assert_eq!(encode_unorm8(Vec3::new(-1.0, 1.0, 0.0)), [0, 255, 128]);
    let mid = decode_unorm8([128, 128, 255]);
    assert!(
        (mid - Vec3::new(1.0 / 255.0, 1.0 / 255.0, 1.0).normalize())
            .abs()
            .max_element()
            < 1e-6,
        "{mid}"
    );
    let mut worst = 0.0f32;
    for i in 0..40 {
        for j in 0..20 {
            let (phi, theta) = (i as f32 * 0.157, j as f32 * 0.078);
            let n = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            worst = worst.max((decode_unorm8(encode_unorm8(n)) - n).abs().max_element());
        }
    }
    println!("worst round-trip component error: {worst} ({} levels)", worst * 127.5);
    // One 8-bit level is 2/255 in [-1, 1]; rounding is half a level, renormalising adds a little
    // (measured 0.61 levels).
    assert!(worst <= 2.0 / 255.0, "{worst}");
}

#[test]
fn shader_decode_reconstructs_two_channel_and_flips_green() {
    let n = Vec3::new(0.3, -0.4, 0.866_025_4);
    let rgb = n * 0.5 + Vec3::splat(0.5);
    assert!((decode(rgb, false, false) - n.normalize()).abs().max_element() < 1e-6);
    // Two-channel: b is ignored, z = sqrt(1 - x^2 - y^2).
    let rg = Vec3::new(rgb.x, rgb.y, 0.0);
    let two = decode(rg, true, false);
    assert!((two - n.normalize()).abs().max_element() < 1e-6, "{two}");
    // x^2 + y^2 > 1 (rounding or filtering) clamps z to 0 instead of NaN.
    assert_eq!(
        decode(Vec3::new(1.0, 1.0, 0.0), true, false),
        Vec3::new(1.0, 1.0, 0.0).normalize()
    );
    let flipped = decode(rgb, false, true);
    assert!((flipped - Vec3::new(n.x, -n.y, n.z).normalize()).abs().max_element() < 1e-6);
    assert_eq!(decode(Vec3::splat(0.5), false, false), Vec3::Z);
}

#[test]
fn procedural_outputs_are_consistent_deterministic_and_tileable() {
    for pattern in [Pattern::Bricks, Pattern::Cobbles, Pattern::Tiles, Pattern::Bumps] {
        let field = procedural::heightfield(pattern, 64);
        for output in [
            ProceduralOutput::Albedo,
            ProceduralOutput::Height,
            ProceduralOutput::Depth,
            ProceduralOutput::Normal,
            ProceduralOutput::NormalRg,
            ProceduralOutput::Offset,
        ] {
            let t = procedural::generate(pattern, output, 64);
            assert_eq!(
                (t.width, t.height, t.channels, t.bits),
                (64, 64, output.channels(), 8),
                "{pattern:?} {output:?}"
            );
            assert_eq!(t, procedural::generate(pattern, output, 64), "deterministic");
            assert!(
                t.texels
                    .iter()
                    .flatten()
                    .all(|c| (c * 255.0 - (c * 255.0).round()).abs() < 1e-4),
                "8-bit values"
            );
        }
        let height = procedural::generate(pattern, ProceduralOutput::Height, 64);
        assert_eq!(
            Heightfield::from_texture(&height, 0, false).unwrap(),
            field,
            "{pattern:?}"
        );
        let depth = procedural::generate(pattern, ProceduralOutput::Depth, 64);
        let from_depth = Heightfield::from_texture(&depth, 0, true).unwrap();
        assert!(
            from_depth
                .heights
                .iter()
                .zip(&field.heights)
                .all(|(a, b)| (a - b).abs() < 1e-6)
        );
        let albedo = procedural::generate(pattern, ProceduralOutput::Albedo, 64);
        assert_eq!(
            Heightfield::from_texture(&albedo, 3, false).unwrap(),
            field,
            "height in alpha"
        );
        assert_eq!(
            procedural::generate(pattern, ProceduralOutput::Normal, 64),
            field.blinn_normal_map(DEFAULT_NORMAL_SCALE)
        );
        // Tileable: the step across the wrap is no larger than the largest step inside.
        let (inside, across) = steps(&field);
        assert!(
            across <= inside + 1e-6,
            "{pattern:?}: seam {across} > interior {inside}"
        );
    }
}

/// Largest height difference between neighbouring texels inside the image, and across its
/// wrap-around edges.
fn steps(f: &Heightfield) -> (f32, f32) {
    let (w, h) = (f.width as i32, f.height as i32);
    let mut inside = 0.0f32;
    let mut across = 0.0f32;
    for y in 0..h {
        for x in 0..w {
            let dx = (f.fetch(x + 1, y) - f.fetch(x, y)).abs();
            let dy = (f.fetch(x, y + 1) - f.fetch(x, y)).abs();
            if x == w - 1 {
                across = across.max(dx)
            } else {
                inside = inside.max(dx)
            }
            if y == h - 1 {
                across = across.max(dy)
            } else {
                inside = inside.max(dy)
            }
        }
    }
    (inside, across)
}

#[test]
fn procedural_patterns_have_their_character() {
    let bricks = procedural::heightfield(Pattern::Bricks, 256);
    // Sharp: only mortar or brick heights exist, so every edge is a one-texel step.
    assert!(
        bricks
            .heights
            .iter()
            .all(|&h| (h - 64.0 / 255.0).abs() < 1e-6 || h >= 0.79),
        "no ramps in bricks"
    );
    assert!(steps(&bricks).0 >= 0.5);
    // Smooth: the analytic steepest slope of the bumps is 0.5 * (0.6 * 4 + 0.4 * 6) * 2 pi / 256
    // = 0.059 per texel; 8-bit rounding adds at most one level.
    assert!(steps(&procedural::heightfield(Pattern::Bumps, 256)).0 < 0.059 + 1.0 / 255.0);
    // Bevelled tiles: grout, a ramp of intermediate heights, flat tops.
    let tiles = procedural::heightfield(Pattern::Tiles, 256);
    let mid = tiles.heights.iter().filter(|&&h| h > 0.3 && h < 0.85).count();
    assert!(
        mid > 1000 && steps(&tiles).0 < 0.2,
        "bevel: {mid} ramp texels, step {}",
        steps(&tiles).0
    );
    // Rounded cobbles: many distinct heights, no cliff larger than a quarter of the range.
    let cobbles = procedural::heightfield(Pattern::Cobbles, 256);
    let mut levels: Vec<u32> = cobbles.heights.iter().map(|h| (h * 255.0).round() as u32).collect();
    levels.sort_unstable();
    levels.dedup();
    assert!(
        levels.len() > 100 && steps(&cobbles).0 < 0.35,
        "{} levels, step {}",
        levels.len(),
        steps(&cobbles).0
    );
}

#[test]
fn offset_map_is_the_unnormalised_height_normal() {
    let field = procedural::heightfield(Pattern::Bumps, 32);
    let offsets = field.offset_map(0.01);
    for (k, t) in offsets.texels.iter().enumerate() {
        let uv = Vec2::new((k % 32) as f32 + 0.5, (k / 32) as f32 + 0.5) / 32.0;
        let n = field.normal_from_heights(uv, 0.01);
        let b = Vec2::new(t[0], t[1]) * 2.0 - Vec2::ONE;
        assert!(
            (b - n.truncate() / n.z).abs().max_element() <= 1.0 / 255.0 + 1e-6,
            "texel {k}"
        );
        assert_eq!(t[2], 0.0);
    }
}
