//! Accuracy per fetch of the acceleration searches on Bevy's parallax depth map (scale 0.1,
//! bias -0.1), averaged over azimuths, against relief mapping: the benchmark row of issue #12.
//!
//! `cargo run --release --example accel_bevy [DEPTH.png]`. Errors are in texels against
//! `Heightfield::first_intersection`; fetches are counted as the samples view counts them (a
//! height sample, a pyramid texel of four nodes, a cone, or the gather of a cell's four
//! texels: one each).

use glam::{Vec2, Vec3};
use relief::plan::UvSearch;
use relief::surface::{Accel, ConeMap, Heightfield, Texture, load_png};
use relief::technique::cpu::search_heightfield;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "tests/assets/textures/bevy_parallax_example/cube_depth.png".into());
    let texture = load_png(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    let field = Heightfield::from_texture(&texture, 0, true).expect("a grey depth map");
    let (scale, bias) = (0.1f32, -0.1f32);
    let accel = Accel::build(&field);
    let atlas = accel.pyramid.atlas();
    // What ConeStep reads (relaxed), and the conservative map for comparison.
    let cones = accel.cones.texture();
    let conservative = ConeMap::build(&field, &accel.pyramid).texture();
    let size = field.width.max(field.height) as f32;
    let mut configs: Vec<(String, UvSearch, Option<&Texture>)> = vec![
        (
            "relief 16+5".into(),
            UvSearch::Relief {
                min: 16,
                max: 16,
                refine_steps: 5,
            },
            None,
        ),
        (
            "relief 32+6".into(),
            UvSearch::Relief {
                min: 32,
                max: 32,
                refine_steps: 6,
            },
            None,
        ),
        (
            "conservative cone 16+5".into(),
            UvSearch::ConeStep {
                min: 16,
                max: 16,
                refine_steps: 5,
            },
            Some(&conservative),
        ),
    ];
    for (steps, refine) in [(4u32, 4u32), (6, 4), (8, 4), (8, 5), (12, 5), (16, 5)] {
        configs.push((
            format!("relaxed cone {steps}+{refine}"),
            UvSearch::ConeStep {
                min: steps,
                max: steps,
                refine_steps: refine,
            },
            Some(&cones),
        ));
    }
    configs.extend([
        ("maxmip 8".into(), UvSearch::MaxMip { min: 8, max: 8 }, Some(&atlas)),
        ("maxmip 12".into(), UvSearch::MaxMip { min: 12, max: 12 }, Some(&atlas)),
        ("maxmip 16".into(), UvSearch::MaxMip { min: 16, max: 16 }, Some(&atlas)),
        ("maxmip 24".into(), UvSearch::MaxMip { min: 24, max: 24 }, Some(&atlas)),
        ("maxmip 64".into(), UvSearch::MaxMip { min: 64, max: 64 }, Some(&atlas)),
    ]);
    println!(
        "{}x{} depth map {path}, scale {scale}, bias {bias}",
        field.width, field.height
    );
    println!("| view | search | mean err (texels) | p95 | max | mean fetches | p95 fetches | hits before truth |");
    println!("|---|---|---|---|---|---|---|---|");
    for view_deg in [60.0f32, 75.0, 85.0] {
        // 16 azimuths x a 24x24 grid of uv0 over the tile.
        let mut rays = Vec::new();
        for k in 0..16 {
            let azimuth = (k as f32 * 22.5 + 7.0).to_radians();
            let (s, c) = view_deg.to_radians().sin_cos();
            let view = Vec3::new(s * azimuth.cos(), s * azimuth.sin(), c);
            for j in 0..24 {
                for i in 0..24 {
                    let uv0 = Vec2::new((i as f32 + 0.5) / 24.0, (j as f32 + 0.5) / 24.0);
                    let truth = field.first_intersection(uv0, view, scale, bias).expect("finite");
                    rays.push((uv0, view, truth));
                }
            }
        }
        for (name, search, derived) in &configs {
            let mut errors = Vec::with_capacity(rays.len());
            let mut fetches = Vec::with_capacity(rays.len());
            let mut earlier = 0;
            for (uv0, view, truth) in &rays {
                let (uv, n) = search_heightfield(*search, &field, *derived, scale, bias, *uv0, *view);
                let error = (uv - *truth).length() * size;
                // A hit before the truth's, on the surface: the truth's 1/8-texel march stepped
                // over a sliver (counted, and still in the error).
                let dir = Vec2::new(view.x, -view.y) / view.z;
                let z = (uv - *uv0).dot(dir) / dir.length_squared();
                let on_surface = (z - (scale * field.sample(uv) + bias)).abs() < 1e-4;
                if error > 0.01 && on_surface && (uv - *uv0).length() < (*truth - *uv0).length() {
                    earlier += 1;
                }
                errors.push(error);
                fetches.push(n as f32);
            }
            let (e_mean, e_p95, e_max) = stats(&mut errors);
            let (f_mean, f_p95, _) = stats(&mut fetches);
            println!(
                "| {view_deg} | {name} | {e_mean:.3} | {e_p95:.3} | {e_max:.1} | {f_mean:.1} | {f_p95:.0} | {earlier} |"
            );
        }
    }
}

fn stats(v: &mut [f32]) -> (f32, f32, f32) {
    v.sort_by(f32::total_cmp);
    let mean = v.iter().sum::<f32>() / v.len() as f32;
    let p95 = v[((v.len() as f32 * 0.95).ceil() as usize).clamp(1, v.len()) - 1];
    (mean, p95, v[v.len() - 1])
}
