//! The acceleration builders against the bilinear field they bound: the max pyramid never
//! under-bounds what the sampler returns, and the cone map is never wider than the cones a
//! brute-force scan of the surface allows (bilinear filtering, repeat wrap).

use glam::Vec2;
use relief::surface::accel::{CONE_RATIO_MAX, ConeMap, MaxPyramid, f16_round_down, f16_round_up};
use relief::surface::{Heightfield, Pattern, ProceduralOutput};

/// A deterministic rough field (an LCG), with a tall wall on the wrap seam.
fn rough(w: u32, h: u32, seed: u32) -> Heightfield {
    Heightfield::from_fn(w, h, |x, y| {
        let mut state = seed ^ (y * w + x).wrapping_mul(2_654_435_761);
        for _ in 0..3 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        }
        let noise = (state >> 8) as f32 / (1u32 << 24) as f32;
        if x == w - 1 { 1.0 } else { 0.4 * noise }
    })
    .unwrap()
}

#[test]
fn f16_rounding_is_directed_and_exact_on_f16_values() {
    for v in [0.0f32, 1.0, 0.5, 1.0 / 255.0, 0.123_456, 3.999, 1e-6, 7e-5] {
        let (down, up) = (f16_round_down(v), f16_round_up(v));
        assert!(down <= v && v <= up, "{v}: {down} {up}");
        assert_eq!(f16_round_down(down), down);
        assert_eq!(f16_round_up(up), up);
        assert!(up - down <= v.abs() * 1e-3 + 6e-8, "{v}: one f16 step apart");
    }
}

#[test]
fn pyramid_bounds_every_filtered_sample_of_its_nodes() {
    // Non-power-of-two sizes on purpose: the last node of a row is narrower.
    for (w, h) in [(13, 7), (16, 16), (5, 1)] {
        let field = rough(w, h, w * 31 + h);
        let pyramid = MaxPyramid::build(&field);
        let top = pyramid.top();
        assert_eq!((pyramid.levels[top].width, pyramid.levels[top].height), (1, 1));
        assert!(pyramid.get(top, 0, 0) >= field.max_height());
        for k in 0..=top {
            assert_eq!(pyramid.levels[k].width, w.div_ceil(1 << k));
        }
        // Sample each cell on a 9x9 grid, edges included (the last cell wraps to texel 0).
        for j in 0..h {
            for i in 0..w {
                let mut highest = f32::NEG_INFINITY;
                for a in 0..=8 {
                    for b in 0..=8 {
                        let cell = Vec2::new(i as f32 + a as f32 / 8.0, j as f32 + b as f32 / 8.0);
                        let uv = (cell + 0.5) / Vec2::new(w as f32, h as f32);
                        highest = highest.max(field.sample(uv));
                    }
                }
                for k in 0..=top {
                    let node = pyramid.get(k, i >> k, j >> k);
                    assert!(
                        node >= highest - 1e-6,
                        "{w}x{h} cell ({i}, {j}) level {k}: {node} < {highest}"
                    );
                }
                // Level 0 is tight: the patch reaches its highest corner.
                assert!(pyramid.get(0, i, j) - highest < 1e-3, "{w}x{h} ({i}, {j})");
            }
        }
    }
}

#[test]
fn pyramid_atlas_holds_every_level_at_its_closed_form_row() {
    let field = rough(13, 7, 5);
    let pyramid = MaxPyramid::build(&field);
    let atlas = pyramid.atlas();
    assert_eq!((atlas.width, atlas.height), (7, 16));
    // Each texel of level k holds its node's four children (level k - 1) as R, G, B, A.
    for k in 1..=pyramid.top() {
        let (level, child) = (&pyramid.levels[k], &pyramid.levels[k - 1]);
        for y in 0..level.height {
            for x in 0..level.width {
                let texel = atlas.fetch(x as i32, (pyramid.atlas_row(k) + y) as i32).to_array();
                for (c, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                    let (cx, cy) = (2 * x + dx, 2 * y + dy);
                    if cx < child.width && cy < child.height {
                        assert_eq!(texel[c], child.get(cx, cy), "level {k} ({x}, {y}) child {c}");
                    }
                }
                assert_eq!(texel.iter().copied().fold(f32::MIN, f32::max), level.get(x, y));
            }
        }
    }
}

/// The widest cone the surface allows at cell (i, j), by brute force: the largest slope
/// `(h(y) - h(q)) / |y - q|` from points q of the cell to points y of the whole (wrapped) field.
fn brute_force_cone(field: &Heightfield, i: u32, j: u32) -> f32 {
    let size = Vec2::new(field.width as f32, field.height as f32);
    let cell_uv = |c: Vec2| (c + 0.5) / size;
    let mut steepest = 0.0f32;
    const Q: u32 = 4;
    const Y: u32 = 4;
    for a in 0..=Q {
        for b in 0..=Q {
            let q = cell_uv(Vec2::new(
                i as f32 + a as f32 / Q as f32,
                j as f32 + b as f32 / Q as f32,
            ));
            let hq = field.sample(q);
            for yj in 0..field.height * Y {
                for yi in 0..field.width * Y {
                    let y = cell_uv(Vec2::new(yi as f32 / Y as f32, yj as f32 / Y as f32));
                    let rise = field.sample(y) - hq;
                    if rise <= 0.0 {
                        continue;
                    }
                    // Nearest image on the torus: the sampler repeats.
                    let mut d = y - q;
                    d -= d.round();
                    let dist = d.length();
                    if dist > 0.0 {
                        steepest = steepest.max(rise / dist);
                    }
                }
            }
        }
    }
    if steepest > 0.0 {
        (1.0 / steepest).min(CONE_RATIO_MAX)
    } else {
        CONE_RATIO_MAX
    }
}

#[test]
fn cone_map_is_conservative_against_brute_force() {
    let bumps = relief::surface::procedural::generate(Pattern::Bumps, ProceduralOutput::Height, 16);
    let fields = [
        ("rough 16x12", rough(16, 12, 7)),
        ("bumps 16x16", Heightfield::from_texture(&bumps, 0, false).unwrap()),
    ];
    for (name, field) in fields {
        let pyramid = MaxPyramid::build(&field);
        let cones = ConeMap::build(&field, &pyramid);
        let (mut built, mut brute) = (0.0, 0.0);
        for j in 0..field.height {
            for i in 0..field.width {
                let safe = brute_force_cone(&field, i, j);
                let c = cones.get(i as i32, j as i32);
                assert!(
                    c <= safe * (1.0 + 1e-4),
                    "{name} cell ({i}, {j}): cone {c} wider than {safe}"
                );
                built += c;
                brute += safe;
            }
        }
        eprintln!("{name}: built / brute force = {:.2}", built / brute);
        // Conservative is easy with zeros; the cones must also be useful (measured: 0.71 and 0.51 of
        // the brute-force width).
        assert!(
            built > 0.25 * brute,
            "{name}: cones {built} against brute force {brute}"
        );
    }
}

/// The widest relaxed cone the surface allows at cell (i, j), by brute force over the property
/// `ConeMap::build_relaxed` states: the largest `(h(y) - h(q)) / |y - q|` over points q of the
/// cell and exit points y seen from q (cell interiors where the bilinear gradient points
/// against y - q), on the nearest image and its neighbours (the sampler repeats).
fn brute_force_relaxed_cone(field: &Heightfield, i: u32, j: u32) -> f32 {
    let size = Vec2::new(field.width as f32, field.height as f32);
    let cell_uv = |c: Vec2| (c + 0.5) / size;
    let mut steepest = 0.0f32;
    const Q: u32 = 4;
    const Y: u32 = 4;
    // Points y (strictly inside their cells), with h and the gradient in h per uv.
    let mut points = Vec::new();
    for yj in 0..field.height * Y {
        for yi in 0..field.width * Y {
            let c = Vec2::new((yi as f32 + 0.5) / Y as f32, (yj as f32 + 0.5) / Y as f32);
            let (cx, cy) = (c.x.floor() as i32, c.y.floor() as i32);
            let (fx, fy) = (c.x - cx as f32, c.y - cy as f32);
            let (h00, h10) = (field.fetch(cx, cy), field.fetch(cx + 1, cy));
            let (h01, h11) = (field.fetch(cx, cy + 1), field.fetch(cx + 1, cy + 1));
            let gx = (h10 - h00) + (h00 - h10 - h01 + h11) * fy;
            let gy = (h01 - h00) + (h00 - h10 - h01 + h11) * fx;
            points.push((cell_uv(c), field.sample(cell_uv(c)), Vec2::new(gx, gy) * size));
        }
    }
    for a in 0..=Q {
        for b in 0..=Q {
            let q = cell_uv(Vec2::new(
                i as f32 + a as f32 / Q as f32,
                j as f32 + b as f32 / Q as f32,
            ));
            let hq = field.sample(q);
            for &(y, hy, grad) in &points {
                let rise = hy - hq;
                if rise <= 0.0 {
                    continue;
                }
                let mut d = y - q;
                d -= d.round();
                for kx in -1..=1 {
                    for ky in -1..=1 {
                        let d = d + Vec2::new(kx as f32, ky as f32);
                        let dist = d.length();
                        if dist > 0.0 && grad.dot(d) < 0.0 {
                            steepest = steepest.max(rise / dist);
                        }
                    }
                }
            }
        }
    }
    if steepest > 0.0 {
        (1.0 / steepest).min(CONE_RATIO_MAX)
    } else {
        CONE_RATIO_MAX
    }
}

#[test]
fn relaxed_cone_map_keeps_every_exit_point_outside_against_brute_force() {
    let bumps = relief::surface::procedural::generate(Pattern::Bumps, ProceduralOutput::Height, 16);
    let bricks = relief::surface::procedural::generate(Pattern::Bricks, ProceduralOutput::Height, 16);
    let fields = [
        ("rough 16x12", rough(16, 12, 7)),
        ("bumps 16x16", Heightfield::from_texture(&bumps, 0, false).unwrap()),
        ("bricks 16x16", Heightfield::from_texture(&bricks, 0, false).unwrap()),
        (
            "block 13x9",
            Heightfield::from_fn(13, 9, |x, y| {
                if (3..8).contains(&x) && (2..6).contains(&y) {
                    0.9
                } else {
                    0.1
                }
            })
            .unwrap(),
        ),
    ];
    for (name, field) in fields {
        let pyramid = MaxPyramid::build(&field);
        let relaxed = ConeMap::build_relaxed(&field, &pyramid);
        let conservative = ConeMap::build(&field, &pyramid);
        let (mut built, mut brute, mut narrow) = (0.0, 0.0, 0.0);
        for j in 0..field.height {
            for i in 0..field.width {
                let safe = brute_force_relaxed_cone(&field, i, j);
                let c = relaxed.get(i as i32, j as i32);
                assert!(
                    c <= safe * (1.0 + 1e-4),
                    "{name} cell ({i}, {j}): relaxed cone {c} wider than {safe}"
                );
                built += c;
                brute += safe;
                narrow += conservative.get(i as i32, j as i32);
            }
        }
        eprintln!(
            "{name}: relaxed / brute force = {:.2}, relaxed / conservative = {:.2}",
            built / brute,
            built / narrow
        );
        assert!(
            built > 0.25 * brute,
            "{name}: cones {built} against brute force {brute}"
        );
    }
}

#[test]
fn relaxed_cones_open_past_a_rising_face_to_the_falling_edge() {
    // A ridge 0.9 high on a 0.1 floor: beside the rising face the conservative cone is capped by
    // the face itself (2 cells away); the relaxed one only by the far, falling side (12 cells).
    let field = Heightfield::from_fn(32, 32, |x, _| if (10..20).contains(&x) { 0.9 } else { 0.1 }).unwrap();
    let pyramid = MaxPyramid::build(&field);
    let (relaxed, conservative) = (
        ConeMap::build_relaxed(&field, &pyramid),
        ConeMap::build(&field, &pyramid),
    );
    let (r, c) = (relaxed.get(6, 14), conservative.get(6, 14));
    assert!(r > 3.0 * c, "relaxed {r} against conservative {c}");
    // The ridge's top never falls above itself: its cells are capped only by CONE_RATIO_MAX.
    assert_eq!(relaxed.get(14, 14), CONE_RATIO_MAX);
}

#[test]
fn flat_field_has_the_widest_cones_and_a_spike_narrows_them_with_distance() {
    let flat = Heightfield::from_fn(8, 8, |_, _| 0.3).unwrap();
    let cones = ConeMap::build(&flat, &MaxPyramid::build(&flat));
    assert!(cones.ratios.iter().all(|&c| c == CONE_RATIO_MAX));
    let spike = Heightfield::from_fn(32, 32, |x, y| if (x, y) == (16, 16) { 1.0 } else { 0.0 }).unwrap();
    let cones = ConeMap::build(&spike, &MaxPyramid::build(&spike));
    // Cells touching the spike texel slope up to it; farther cells see it farther away.
    assert!(cones.get(16, 16) < cones.get(20, 16));
    assert!(cones.get(20, 16) < cones.get(28, 16));
    // Across the wrap seam, the spike is 16 cells away either side.
    assert_eq!(cones.get(0, 16), cones.get(31, 16));
}
