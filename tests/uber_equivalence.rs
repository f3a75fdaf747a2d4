//! The uber shader switched to a material's technique (what `relief permutation-cost` times)
//! renders what the material's minimal module renders: the cost comparison compares like with like.

use std::path::PathBuf;

use glam::Mat4;
use relief::measure::permutation_cost::{Uber, cost_view, uber_spec};
use relief::render::{self, Frame, PreparedDraw};

fn materials() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("materials")
        .expect("materials/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

fn mean_abs(a: &Frame, b: &Frame) -> f32 {
    let sum: f32 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs()).sum::<f32>())
        .sum();
    sum / (3 * a.pixels.len()) as f32
}

#[test]
fn uber_renders_each_material_like_its_minimal_module() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let uber = Uber::new().expect("the uber shader validates");
    let view = cost_view(64);
    let quad = relief::surface::builtin("quad").expect("quad");
    let (vertices, indices) = render::material::vertex_bytes(&quad, true).expect("vertices");
    let needs = relief::SceneNeeds {
        lights: 1,
        reflections: false,
    };
    let mut differences = Vec::new();
    for path in materials() {
        let compiled = relief::compile_file(&path, needs).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if compiled.plan.key.uv_search.derived().is_some() {
            // The uber shader has no search that reads acceleration data (its cost binding
            // refuses them: cli::permutation_cost).
            continue;
        }
        let key = &compiled.plan.key;
        if key.shadows.is_some() || key.depth_offset || key.silhouette.is_some() || key.fade {
            // The uber shader has none of the extras (shadows, depth offset, clipping, fade).
            continue;
        }
        if key.tone_map.is_some() {
            // Nor a tone map.
            continue;
        }
        if key.model != relief::material::LightingModel::BlinnPhong {
            // Nor the metallic-roughness lighting model: it lights with Blinn-Phong only.
            continue;
        }
        let textures = render::material::load_textures(&compiled).expect("textures");
        let minimal =
            PreparedDraw::new(&compiled, &textures, &quad, Mat4::IDENTITY, &view, None).expect("minimal draw");
        let a = render::render(gpu, &minimal.spec(&compiled, &view)).expect("minimal renders");
        let groups = uber
            .bind_groups(&compiled, &textures, Mat4::IDENTITY, &view)
            .expect("uber bindings");
        let b = render::render(gpu, &uber_spec(&uber, &vertices, &indices, groups, &view)).expect("uber renders");
        let d = mean_abs(&a, &b);
        println!(
            "{}: mean |minimal - uber| = {d:.5} centre {:?} {:?}",
            path.display(),
            a.pixel(32, 32),
            b.pixel(32, 32)
        );
        differences.push((
            path,
            d,
            mean_abs(
                &a,
                &Frame {
                    pixels: vec![[0.0; 4]; a.pixels.len()],
                    ..a.clone()
                },
            ),
        ));
    }
    for (path, d, brightness) in &differences {
        // Same maths; only the lighting space may differ (uber is always world space), which
        // 8-bit rounding mostly hides.
        assert!(
            *d < 0.005,
            "{}: uber differs from the minimal module by {d} on average",
            path.display()
        );
        // Not a black frame on both sides, which would agree trivially.
        assert!(
            *brightness > 0.05,
            "{}: the minimal module renders something ({brightness})",
            path.display()
        );
    }
}
