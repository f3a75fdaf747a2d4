//! GPU against CPU: every material in `materials/` drawn on the adapter into `Rgba32Float` and
//! shaded by `relief::render::reference` with the templates' equations, compared per pixel.

use std::path::Path;

use glam::{Mat4, Vec3};
use relief::material::{LightingSpace, NormalSpace, load_material};
use relief::plan::{NormalSource, UvSearch};
use relief::render::material::load_textures;
use relief::render::{self, Camera, Light, PreparedDraw, Projection, TargetFormat, View, reference};
use relief::{SceneNeeds, compile_checked};

const SIZE: u32 = 96;
const VIEWS_DEG: [f32; 2] = [0.0, 60.0];

/// Per-pixel statistics of `max over channels |gpu - cpu|` over pixels both sides cover.
#[derive(Debug, Default)]
struct Stats {
    mean: f32,
    p99: f32,
    max: f32,
    covered: usize,
    coverage_mismatch: usize,
}

fn compare(gpu: &render::Frame, cpu: &reference::ReferenceFrame) -> Stats {
    let mut d = Vec::new();
    let mut mismatch = 0;
    for ((g, c), &cov) in gpu.pixels.iter().zip(&cpu.frame.pixels).zip(&cpu.covered) {
        // The GPU target is cleared to alpha 0 and every shaded pixel writes alpha 1.
        let gpu_cov = g[3] > 0.5;
        if gpu_cov != cov {
            mismatch += 1;
            continue;
        }
        if cov {
            d.push((0..4).map(|i| (g[i] - c[i]).abs()).fold(0.0f32, f32::max));
        }
    }
    d.sort_by(f32::total_cmp);
    if d.is_empty() {
        return Stats {
            coverage_mismatch: mismatch,
            ..Stats::default()
        };
    }
    let rank = ((0.99 * d.len() as f64).ceil() as usize).clamp(1, d.len());
    Stats {
        mean: d.iter().sum::<f32>() / d.len() as f32,
        p99: d[rank - 1],
        max: d[d.len() - 1],
        covered: d.len(),
        coverage_mismatch: mismatch,
    }
}

/// Bounds on the GPU-vs-CPU difference, by technique class (measured on lavapipe, LLVM 15;
/// the figures this test prints are in docs/rendering.md). Inclusive; (mean, p99, max).
/// - lavapipe filters unorm8 textures in 8-bit fixed point: weights to 1/256 and the filtered
///   value rounded to 1/255, so every sample may be off by ~2e-3 (texture_only measures max
///   1.8e-3, half of 1/255 plus rounding). Closed-form techniques (texture, normal, offset
///   maps) stay at that level, a little more where a specular lobe (shininess 32) amplifies a
///   normal error: mean 1e-3, p99 0.01, max 0.03 (measured max 6.3e-3).
/// - Height-derived normals difference two samples one texel apart and multiply by
///   `scale * size / 2` (0.04 * 256 / 2 = 5 for height_field), so the 1/255 rounding becomes
///   ~0.01-0.02 in the normal: mean 0.01, p99 0.04, max 0.06 (measured 5.1e-3 / 2.0e-2 / 3.8e-2).
/// - Single-step parallax (Kaneko, Welsh) moves uv by `h(uv0)` times the view offset; a height
///   off by 1/255 moves the albedo lookup across a brick edge on a few pixels: mean 3e-3,
///   p99 0.05, max 0.1 (measured at 60 degrees 1.3e-3 / 3.1e-2 / 5.4e-2).
/// - Marching techniques (steep, occlusion, relief) compare the ray with the surface at each
///   layer; the same 1/255 flips `gap <= 0` where the ray grazes a step, and the answer jumps
///   by a whole layer (mortar instead of brick, max ~0.45). That is a discontinuity of the
///   technique, not noise in the maths, so those modes are bounded by mean 0.01 and p99 0.1
///   and not by the max (measured mean <= 1.6e-3, p99 <= 7.2e-3).
/// - Debug `Samples` output counts (integers), so a flipped layer changes a value by >= 1:
///   mean 0.05, p99 1 in count units.
fn tolerance(plan: &relief::plan::Plan) -> (f32, f32, Option<f32>) {
    let marching = plan.key.uv_search.samples().is_some();
    let single_step = matches!(plan.key.uv_search, UvSearch::Parallax | UvSearch::ParallaxLimited);
    if plan.key.debug == Some(relief::material::DebugOutput::Samples) {
        return (0.05, 1.0, None);
    }
    if marching {
        return (0.01, 0.1, None);
    }
    if single_step {
        return (3e-3, 0.05, Some(0.1));
    }
    if plan.key.normal == NormalSource::Height {
        return (0.01, 0.04, Some(0.06));
    }
    (1e-3, 0.01, Some(0.03))
}

#[test]
fn every_material_matches_the_cpu_reference() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    let files =
        relief::material::ron_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("materials")).expect("materials/");
    assert!(!files.is_empty());
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    // A raking light from the upper right, so normal perturbations change the shading.
    let lights = vec![Light::directional(Vec3::new(0.6, 0.5, 0.6), Vec3::ONE)];
    let mut failures = Vec::new();
    let mut checks = 0;
    for file in &files {
        let mut checked = load_material(file).unwrap_or_else(|e| panic!("{e}"));
        for space in [LightingSpace::World, LightingSpace::Tangent] {
            checked.material.lighting.space = space;
            let Ok(compiled) = compile_checked(&checked, SceneNeeds::default(), &file.display().to_string()) else {
                continue;
            };
            // Object- and world-space maps are lit in world space only (the validator refuses
            // them with tangent-space lighting).
            if space == LightingSpace::Tangent
                && matches!(
                    compiled.plan.key.normal,
                    NormalSource::Map {
                        space: NormalSpace::Object | NormalSpace::World,
                        ..
                    }
                )
            {
                continue;
            }
            let textures = load_textures(&compiled).unwrap_or_else(|e| panic!("{e}"));
            for view_deg in VIEWS_DEG {
                let camera = Camera::tilted(view_deg, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
                let mut view = View::new(camera, lights.clone(), SIZE, SIZE, TargetFormat::Rgba32Float);
                view.clear = [0.0; 4];
                let draw = PreparedDraw::new(&compiled, &textures, &quad, Mat4::IDENTITY, &view, None)
                    .unwrap_or_else(|e| panic!("{e}"));
                let frame = render::render(gpu, &draw.spec(&compiled, &view)).unwrap_or_else(|e| panic!("{e}"));
                let cpu = reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
                let stats = compare(&frame, &cpu);
                let (mean, p99, max) = tolerance(&compiled.plan);
                eprintln!(
                    "{:<28} {:<7} {:>4} deg  mean {:.2e}  p99 {:.2e}  max {:.2e}  ({} px, {} coverage mismatches)",
                    checked.name,
                    format!("{:?}", compiled.plan.key.lighting),
                    view_deg,
                    stats.mean,
                    stats.p99,
                    stats.max,
                    stats.covered,
                    stats.coverage_mismatch
                );
                checks += 1;
                // Pixel centres exactly on the quad's edge may round either way.
                let ok = stats.covered > (SIZE * SIZE / 8) as usize
                    && stats.coverage_mismatch <= 4 * SIZE as usize / 10
                    && stats.mean <= mean
                    && stats.p99 <= p99
                    && max.is_none_or(|m| stats.max <= m);
                if !ok {
                    failures.push(format!(
                        "{} {:?} {view_deg} deg: {stats:?}",
                        checked.name, compiled.plan.key.lighting
                    ));
                }
            }
        }
    }
    eprintln!("{checks} GPU/CPU comparisons");
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));
}
