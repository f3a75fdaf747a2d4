//! Rendered-output snapshots: every material in `materials/` at fixed views, checked against
//! `snapshots/renders/NAME@VIEW.png` (written when missing and `CI` is unset).

use std::path::Path;

use glam::{Mat4, Vec3};
use relief::render::{self, Camera, Light, Projection, TargetFormat, Tolerance, View};
use relief::{SceneNeeds, compile_file};

const SIZE: u32 = 128;
/// A frontal and an oblique view: the oblique one is where the parallax modes differ.
const VIEWS_DEG: [u32; 2] = [0, 60];

/// The references are rendered on lavapipe (LLVM 15); on the same adapter a render is exact.
/// The tolerance admits another rasterizer or driver version, bounded by what the GPU-vs-CPU
/// test measures between two different filter implementations (tests/render_reference.rs):
/// closed-form techniques differ by ~2e-3 per channel (half an 8-bit step of the filtered
/// value), height-derived normals by p99 2e-2, and marching techniques flip whole layers on
/// single pixels at brick edges (max ~0.45 there, p99 < 1e-2). So: a channel counts as
/// differing above 3/255, at most 2% of channels may, the mean stays under 4e-3, the 99th
/// percentile under 0.05, and the max is unbounded because of the layer flips.
const TOLERANCE: Tolerance = Tolerance {
    channel_threshold: 3.0 / 255.0,
    max: 1.0,
    mean: 4e-3,
    p99: 0.05,
    differing_fraction: 0.02,
};

#[test]
fn every_material_renders_like_its_reference() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = relief::material::ron_files(&root.join("materials")).expect("materials/");
    assert!(!files.is_empty());
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    let lights = vec![Light::directional(Vec3::new(0.6, 0.5, 0.6), Vec3::ONE)];
    let mut failures = Vec::new();
    for file in &files {
        let compiled = compile_file(file, SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"));
        let stem = file.file_stem().expect("a file name").to_string_lossy().into_owned();
        for view_deg in VIEWS_DEG {
            let camera = Camera::tilted(view_deg as f32, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
            let view = View::new(camera, lights.clone(), SIZE, SIZE, TargetFormat::Rgba8);
            let frame = render::render_material(gpu, &compiled, &quad, Mat4::IDENTITY, &view)
                .unwrap_or_else(|e| panic!("{stem}: {e}"));
            let reference = root.join(format!("snapshots/renders/{stem}@{view_deg}.png"));
            match render::check_against_reference(&frame, &reference, TOLERANCE) {
                Ok(diff) => eprintln!(
                    "{stem}@{view_deg}: mean {:.2e} p99 {:.2e} max {:.2e}",
                    diff.mean, diff.p99, diff.max
                ),
                Err(message) => failures.push(message),
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
