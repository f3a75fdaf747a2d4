//! GPU against CPU: materials drawn on the adapter into `Rgba32Float` and shaded by
//! `relief::render::reference` with the templates' equations, compared on the pixels both
//! cover (`relief::render::diff_covered`) under the per-technique bounds of `tests/common`.
//!
//! - every material under `materials/` (subfolders included) at 0 and 60 degrees, identity
//!   model matrix, one light, in both lighting spaces where the material allows;
//! - transformed cases: a rotated, translated, non-uniformly scaled quad, three lights (two
//!   directional, one point), tangent-, object- and world-space normal maps, green-down maps,
//!   reflections of the procedural sky, and parallax searches, at 35, 85 and 89 degrees
//!   (perspective), and at 89.7 degrees orthographic, where every pixel sees the surface below
//!   `MIN_VIEW_COS` and the clamp decides every uv offset (in a perspective view from 89
//!   degrees the clamped part of the quad is under half a pixel row: it is never sampled).
//!   Under that model matrix object space, world space and tangent space draw differently, so
//!   the normal matrix and the world tangent are checked.

mod common;

use glam::{Mat4, Quat, Vec3};
use relief::material::{LightingSpace, NormalSpace, load_material};
use relief::plan::NormalSource;
use relief::render::sky::SKY_FACE_SIZE;
use relief::render::{self, Camera, CoveredDiff, Gpu, Light, PreparedDraw, Projection, TargetFormat, View, reference};
use relief::scene::Sky;
use relief::surface::heightfield::MIN_VIEW_COS;
use relief::{Compiled, SceneNeeds, compile_checked, compile_str};

const SIZE: u32 = 96;
const VIEWS_DEG: [f32; 2] = [0.0, 60.0];

/// Draws `compiled` on the quad on both sides and judges the difference; a failure is pushed
/// to `failures`. Returns the difference.
fn check(
    gpu: &Gpu,
    compiled: &Compiled,
    model: Mat4,
    view: &View,
    label: &str,
    grazing: bool,
    failures: &mut Vec<String>,
) -> CoveredDiff {
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    let textures = render::material::load_textures(compiled).unwrap_or_else(|e| panic!("{e}"));
    let draw = PreparedDraw::new(compiled, &textures, &quad, model, view, None).unwrap_or_else(|e| panic!("{e}"));
    let frame = render::render(gpu, &draw.spec(compiled, view)).unwrap_or_else(|e| panic!("{e}"));
    let cpu = reference::render_quad(&compiled.plan, &textures, model, view, None);
    let class = common::class(&compiled.plan);
    let tol = common::tolerance(&compiled.plan, grazing);
    let diff = render::diff_covered(&frame, &cpu.frame, tol.cluster_threshold);
    let cpu_covered = cpu.covered.iter().filter(|&&c| c).count();
    eprintln!(
        "{label:<44} {class:?}: mean {:.2e} p99 {:.2e} max {:.2e} bias {:.2e} clusters {} ({} px, {} mismatched)",
        diff.mean, diff.p99, diff.max, diff.tile_bias, diff.clusters, diff.covered, diff.coverage_mismatch
    );
    // The frame must show the surface: a blank or clipped draw would pass every bound.
    // At 89 degrees the quad is a band of ~750 pixels from close by.
    let least = if grazing { 4 * SIZE } else { SIZE * SIZE / 8 };
    if diff.covered < least as usize || diff.covered + diff.coverage_mismatch < cpu_covered {
        failures.push(format!(
            "{label}: only {} pixels covered ({cpu_covered} on the CPU)",
            diff.covered
        ));
    }
    if !tol.accepts(&diff) {
        failures.push(format!(
            "{label}: {} out of bounds: {diff:?}",
            tol.exceeded(&diff).join(", ")
        ));
    }
    diff
}

#[test]
fn every_material_matches_the_cpu_reference() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    // A raking light from the upper right, so normal perturbations change the shading.
    let lights = vec![Light::directional(Vec3::new(0.6, 0.5, 0.6), Vec3::ONE)];
    let mut failures = Vec::new();
    let mut checks = 0;
    for file in common::material_files() {
        let mut checked = load_material(&file).unwrap_or_else(|e| panic!("{e}"));
        let stem = common::snapshot_stem(&file);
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
            for view_deg in VIEWS_DEG {
                let camera = Camera::tilted(view_deg, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
                let mut view = View::new(camera, lights.clone(), SIZE, SIZE, TargetFormat::Rgba32Float);
                view.clear = [0.0; 4];
                let label = format!("{stem} {space:?} {view_deg}");
                check(gpu, &compiled, Mat4::IDENTITY, &view, &label, false, &mut failures);
                checks += 1;
            }
        }
    }
    eprintln!("{checks} GPU/CPU comparisons");
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));
}

/// The quad moved, turned about a skew axis and stretched unevenly (1.3 x 0.8 in its plane,
/// 2.5 along its normal): the normal matrix is not the model matrix, and object-space normals
/// bend differently from tangent-space ones.
fn model() -> Mat4 {
    Mat4::from_scale_rotation_translation(
        Vec3::new(1.3, 0.8, 2.5),
        Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 40f32.to_radians()),
        Vec3::new(0.1, -0.2, 0.05),
    )
}

/// The world frame of the transformed quad at its centre: (centre, T, B, N).
fn surface_frame(model: Mat4) -> (Vec3, Vec3, Vec3, Vec3) {
    let n = model.inverse().transpose().transform_vector3(Vec3::Z).normalize();
    let t = model.transform_vector3(Vec3::X).normalize();
    (model.transform_point3(Vec3::ZERO), t, n.cross(t), n)
}

/// A camera `view_deg` off the surface normal, at azimuth 60 degrees from T toward B, so the
/// view vector has both tangent components. Grazing views come closer, as in
/// tests/render_stability.rs, so that the surface fills rows of the frame.
fn camera_over(model: Mat4, view_deg: f32) -> Camera {
    let (centre, t, b, n) = surface_frame(model);
    let (polar, azimuth) = (view_deg.to_radians(), 60f32.to_radians());
    let direction = t * polar.sin() * azimuth.cos() + b * polar.sin() * azimuth.sin() + n * polar.cos();
    let distance = if view_deg > 80.0 { 1.2 } else { 3.0 };
    Camera {
        eye: centre + direction * distance,
        target: centre,
        up: n,
        projection: Projection::Perspective { fov_y_deg: 45.0 },
    }
}

/// Pixels of a `SIZE`-square frame that show the quad at a view cosine below `MIN_VIEW_COS`
/// (pixel-centre rays intersected with the quad, as `reference::render_quad` does).
fn clamped_pixels(model: Mat4, camera: &Camera) -> usize {
    let (_, _, _, n) = surface_frame(model);
    let inverse = camera.view_proj(1.0).inverse();
    let model_inverse = model.inverse();
    let mut clamped = 0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let ndc_x = (x as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0;
            let ndc_y = 1.0 - (y as f32 + 0.5) / SIZE as f32 * 2.0;
            let a = model_inverse.transform_point3(inverse.project_point3(Vec3::new(ndc_x, ndc_y, 0.0)));
            let b = model_inverse.transform_point3(inverse.project_point3(Vec3::new(ndc_x, ndc_y, 1.0)));
            let s = -a.z / (b.z - a.z);
            let p = a + (b - a) * s;
            if (0.0..=1.0).contains(&s) && p.x.abs() <= 1.0 && p.y.abs() <= 1.0 {
                let to_eye = match camera.projection {
                    Projection::Perspective { .. } => camera.eye - model.transform_point3(p),
                    Projection::Orthographic { .. } | Projection::OrthographicBox { .. } => camera.eye - camera.target,
                };
                clamped += usize::from(to_eye.normalize().dot(n) < MIN_VIEW_COS);
            }
        }
    }
    clamped
}

/// A view where the clamp holds on every pixel: 89.7 degrees (cosine 0.005), orthographic so
/// that every pixel sees the surface at that angle, the view volume fitted to the sliver the
/// quad becomes (its depth along the view, 1.85, times sin 0.3 degrees is 0.0097 high).
fn clamped_camera(model: Mat4) -> Camera {
    Camera {
        projection: Projection::Orthographic { height: 0.012 },
        ..camera_over(model, 89.7)
    }
}

/// Three lights that face the transformed quad: a white key light, a dim warm point light near
/// the surface, and a blue light raking in from the other side.
fn lights(model: Mat4) -> Vec<Light> {
    let (centre, t, b, n) = surface_frame(model);
    vec![
        Light::directional(n * 0.6 + t * 0.5 + b * 0.4, Vec3::new(1.0, 0.95, 0.9)),
        Light::point(centre + n * 0.7 - t * 0.6 + b * 0.3, Vec3::new(0.6, 0.5, 0.4)),
        Light::directional(n * 0.3 - t * 0.2 - b * 0.9, Vec3::new(0.25, 0.35, 0.6)),
    ]
}

/// A bricks material: `mode`, the normal map's fields, and the rest of its fields (the height
/// texture is declared where they read heights).
fn bricks(mode: &str, normal_map: &str, extra: &str) -> String {
    let heights = if extra.contains("height:") {
        r#""heights": Procedural(pattern: Bricks, output: Height),"#
    } else {
        ""
    };
    format!(
        r#"(
            mode: {mode},
            textures: {{
                "bricks": Procedural(pattern: Bricks, output: Albedo),
                {heights}
                "normals": Procedural(pattern: Bricks, output: Normal),
            }},
            albedo: "bricks",
            normal_map: (texture: "normals", {normal_map}),
            {extra}
        )"#
    )
}

const HEIGHT: &str = r#"height: (source: Texture(texture: "heights"), scale: 0.05, bias: -0.05),"#;

#[test]
fn transformed_multi_light_reflective_views_match_the_cpu_reference() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let model = model();
    let march = format!("{HEIGHT} samples: (min: 8, max: 48),");
    // (label, material, reflections)
    let cases: Vec<(&str, String, bool)> = vec![
        (
            "tangent map, tangent lighting",
            bricks("NormalMap", "", "lighting: (space: Tangent),"),
            false,
        ),
        (
            "tangent map, world lighting",
            bricks("NormalMap", "", "lighting: (space: World),"),
            false,
        ),
        ("object-space map", bricks("NormalMap", "space: Object", ""), false),
        ("world-space map", bricks("NormalMap", "space: World", ""), false),
        (
            "green down, tangent lighting",
            bricks("NormalMap", "green: Down", "lighting: (space: Tangent),"),
            false,
        ),
        (
            "green down, two channels, world",
            bricks("NormalMap", "green: Down, format: Rg", "lighting: (space: World),"),
            false,
        ),
        (
            "tangent map, reflections",
            bricks("NormalMap", "", "lighting: (reflectivity: 0.5),"),
            true,
        ),
        (
            "object-space map, reflections",
            bricks("NormalMap", "space: Object", "lighting: (reflectivity: 0.5),"),
            true,
        ),
        (
            "world-space map, reflections",
            bricks("NormalMap", "space: World", "lighting: (reflectivity: 0.5),"),
            true,
        ),
        (
            "parallax, world lighting",
            bricks("Parallax", "", &format!("{HEIGHT} lighting: (space: World),")),
            false,
        ),
        (
            "occlusion, tangent lighting",
            bricks("Occlusion", "", &format!("{march} lighting: (space: Tangent),")),
            false,
        ),
        (
            "relief, green down, reflections",
            bricks("Relief", "green: Down", &format!("{march} refine_steps: 6,")),
            true,
        ),
        (
            "relief, height normals, world",
            bricks(
                "Relief",
                "",
                &format!("{march} refine_steps: 6, shading_normal: FromHeight, lighting: (space: World),"),
            )
            .replace(r#"normal_map: (texture: "normals", ),"#, "")
            .replace(r#""normals": Procedural(pattern: Bricks, output: Normal),"#, ""),
            false,
        ),
        (
            "height field (Blinn), tangent lighting",
            bricks("HeightField", "", &format!("{HEIGHT} lighting: (space: Tangent),"))
                .replace(r#"normal_map: (texture: "normals", ),"#, "")
                .replace(r#""normals": Procedural(pattern: Bricks, output: Normal),"#, "")
                .replace("scale: 0.05, bias: -0.05", "scale: 0.04"),
            false,
        ),
        // The interpolated uv itself (uv units): how far the rasterizer's perspective-correct
        // interpolation and the CPU's ray-plane intersection part at grazing angles.
        ("debug uv", bricks("NormalMap", "", "debug: Uv,"), false),
    ];
    let mut failures = Vec::new();
    let views = [
        ("35", camera_over(model, 35.0)),
        ("85", camera_over(model, 85.0)),
        ("89", camera_over(model, 89.0)),
        ("89.7 ortho", clamped_camera(model)),
    ];
    for (view_name, camera) in views {
        let clamped = clamped_pixels(model, &camera);
        eprintln!("{view_name} deg: {clamped} pixels see the quad below MIN_VIEW_COS");
        if view_name == "89.7 ortho" {
            assert!(
                clamped > (SIZE * SIZE / 2) as usize,
                "the clamp must hold on most of the frame ({clamped} pixels)"
            );
        }
        let mut view = View::new(camera, lights(model), SIZE, SIZE, TargetFormat::Rgba32Float);
        view.clear = [0.0; 4];
        view.environment = Some(render::sky_cube(Sky::Day, SKY_FACE_SIZE));
        for (label, text, reflections) in &cases {
            let needs = SceneNeeds {
                lights: 3,
                reflections: *reflections,
            };
            let compiled = compile_str(text, "transformed.ron", std::path::Path::new("."), needs)
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            assert_eq!(compiled.plan.key.reflections, *reflections, "{label}");
            let label = format!("{label} {view_name}");
            check(gpu, &compiled, model, &view, &label, view_name != "35", &mut failures);
        }
    }
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));
}

#[test]
fn the_transformed_spaces_differ() {
    // Under the transformed model matrix tangent-, object- and world-space readings of one map,
    // and its green-down reading, light differently on the CPU (under the identity object and
    // tangent space coincide), by far more than the GPU-vs-CPU bounds: a template reading a map
    // in the wrong space, or with the wrong matrix, fails the comparisons above. Likewise the
    // reflection term.
    let render_with = |model: Mat4, text: String, reflections: bool| {
        let mut view = View::new(
            camera_over(model, 35.0),
            lights(model),
            48,
            48,
            TargetFormat::Rgba32Float,
        );
        view.clear = [0.0; 4];
        view.environment = Some(render::sky_cube(Sky::Day, SKY_FACE_SIZE));
        let needs = SceneNeeds { lights: 3, reflections };
        let compiled =
            compile_str(&text, "spaces.ron", std::path::Path::new("."), needs).unwrap_or_else(|e| panic!("{e}"));
        let textures = render::material::load_textures(&compiled).unwrap_or_else(|e| panic!("{e}"));
        let frame = reference::render_quad(&compiled.plan, &textures, model, &view, None).frame;
        (frame, common::tolerance(&compiled.plan, false))
    };
    let render = |model: Mat4, text: String| render_with(model, text, false);
    let tangent_map = || bricks("NormalMap", "", "lighting: (space: World),");
    let (identity_tangent, _) = render(Mat4::IDENTITY, tangent_map());
    let (identity_object, _) = render(Mat4::IDENTITY, bricks("NormalMap", "space: Object", ""));
    assert_eq!(render::diff_covered(&identity_tangent, &identity_object, 0.05).max, 0.0);

    let model = model();
    let (tangent, tol) = render(model, tangent_map());
    for (name, normal_map) in [
        ("object space", "space: Object"),
        ("world space", "space: World"),
        ("green down", "green: Down"),
    ] {
        let (other, _) = render(model, bricks("NormalMap", normal_map, "lighting: (space: World),"));
        let diff = render::diff_covered(&tangent, &other, tol.cluster_threshold);
        eprintln!("tangent space vs {name}: {diff:?}");
        assert!(
            !tol.accepts(&diff),
            "tangent space and {name} are within the GPU-vs-CPU bounds: {diff:?}"
        );
    }
    let reflective = bricks("NormalMap", "", "lighting: (space: World, reflectivity: 0.5),");
    let (reflective, tol) = render_with(model, reflective, true);
    let diff = render::diff_covered(&tangent, &reflective, tol.cluster_threshold);
    eprintln!("without vs with reflections: {diff:?}");
    assert!(
        !tol.accepts(&diff) && diff.mean > 0.05,
        "reflections change little: {diff:?}"
    );
}

#[test]
fn a_green_down_map_of_the_flipped_image_draws_like_the_green_up_map() {
    // Independent of the CPU reference: an image with green flipped (g -> 255 - g) read as
    // `green: Down` holds the same normals, 2 (255 - g) / 255 - 1 = -(2 g / 255 - 1), so it must
    // draw like the green-up original (up to the GPU's filter rounding), under the transformed
    // model, in both lighting spaces, three and two channels. A template or a decoder that
    // flipped the wrong way, or not at all, draws the bumps inside out (see
    // the_transformed_spaces_differ: mean 0.046 between the two readings of one image).
    use relief::surface::procedural::{DEFAULT_SIZE, Pattern, ProceduralOutput, generate};
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let dir = std::env::temp_dir().join(format!("relief-green-down-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut flipped = generate(Pattern::Bricks, ProceduralOutput::Normal, DEFAULT_SIZE);
    for texel in &mut flipped.texels {
        texel[1] = 1.0 - texel[1];
    }
    flipped.save_png(&dir.join("normals_green_down.png"), 8).unwrap();
    let model = model();
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    let mut failures = Vec::new();
    for view_deg in [35.0, 85.0] {
        let mut view = View::new(
            camera_over(model, view_deg),
            lights(model),
            SIZE,
            SIZE,
            TargetFormat::Rgba32Float,
        );
        view.clear = [0.0; 4];
        for space in ["Tangent", "World"] {
            for format in ["Rgb", "Rg"] {
                let lighting = format!("lighting: (space: {space}),");
                let up = bricks("NormalMap", &format!("format: {format}"), &lighting);
                let down = bricks("NormalMap", &format!("format: {format}, green: Down"), &lighting).replace(
                    r#""normals": Procedural(pattern: Bricks, output: Normal),"#,
                    r#""normals": File("normals_green_down.png"),"#,
                );
                let draw = |text: &str| {
                    let needs = SceneNeeds {
                        lights: 3,
                        reflections: false,
                    };
                    let compiled = compile_str(text, "green.ron", &dir, needs).unwrap_or_else(|e| panic!("{e}"));
                    let frame =
                        render::render_material(gpu, &compiled, &quad, model, &view).unwrap_or_else(|e| panic!("{e}"));
                    (frame, common::tolerance(&compiled.plan, view_deg > 80.0))
                };
                let ((up, tol), (down, _)) = (draw(&up), draw(&down));
                let diff = render::diff_covered(&up, &down, tol.cluster_threshold);
                eprintln!("{space} {format} {view_deg}: green up vs flipped green down: {diff:?}");
                if !tol.accepts(&diff) || diff.covered < (SIZE * SIZE / 8) as usize {
                    failures.push(format!("{space} {format} {view_deg}: {diff:?}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "green-down decoding:\n{}", failures.join("\n"));
}

#[test]
fn object_and_world_space_maps_baked_from_the_tangent_map_draw_like_it() {
    // Independent of the CPU reference. On the quad (T = +X, B = +Y, N = +Z) the tangent-space
    // map is also its object-space map, and rotating every normal by the model's rotation bakes
    // its world-space map. Under a rigid model (rotation, translation, uniform scale: the normal
    // matrix is the rotation up to scale) all three must draw alike; under the stretched model
    // of the other tests object space legitimately differs (the_transformed_spaces_differ).
    use relief::surface::procedural::{DEFAULT_SIZE, Pattern, ProceduralOutput, generate};
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let rotation = Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 40f32.to_radians());
    let model = Mat4::from_scale_rotation_translation(Vec3::splat(1.2), rotation, Vec3::new(0.1, -0.2, 0.05));
    let dir = std::env::temp_dir().join(format!("relief-baked-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut world = generate(Pattern::Bricks, ProceduralOutput::Normal, DEFAULT_SIZE);
    for texel in &mut world.texels {
        let n = rotation * (Vec3::new(texel[0], texel[1], texel[2]) * 2.0 - Vec3::ONE).normalize();
        let encoded = n * 0.5 + Vec3::splat(0.5);
        texel[..3].copy_from_slice(&encoded.to_array());
    }
    // 16 bits (half floats on the GPU), so the bake adds no 8-bit rounding of its own: at 8
    // bits the rotated flat normal is off by up to 1/510 per channel over whole bricks.
    world.bits = 16;
    world.save_png(&dir.join("normals_world.png"), 16).unwrap();
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    let mut failures = Vec::new();
    for view_deg in [35.0, 85.0] {
        let mut view = View::new(
            camera_over(model, view_deg),
            lights(model),
            SIZE,
            SIZE,
            TargetFormat::Rgba32Float,
        );
        view.clear = [0.0; 4];
        let draw = |text: String| {
            let needs = SceneNeeds {
                lights: 3,
                reflections: false,
            };
            let compiled = compile_str(&text, "baked.ron", &dir, needs).unwrap_or_else(|e| panic!("{e}"));
            let frame = render::render_material(gpu, &compiled, &quad, model, &view).unwrap_or_else(|e| panic!("{e}"));
            (frame, common::tolerance(&compiled.plan, view_deg > 80.0))
        };
        let (tangent, tol) = draw(bricks("NormalMap", "", "lighting: (space: World),"));
        let (object, _) = draw(bricks("NormalMap", "space: Object", ""));
        let (world, _) = draw(bricks("NormalMap", "space: World", "").replace(
            r#""normals": Procedural(pattern: Bricks, output: Normal),"#,
            r#""normals": File("normals_world.png"),"#,
        ));
        for (name, frame) in [("object", &object), ("world", &world)] {
            let diff = render::diff_covered(&tangent, frame, tol.cluster_threshold);
            eprintln!("{view_deg} deg: tangent-space map vs baked {name}-space map: {diff:?}");
            if !tol.accepts(&diff) || diff.covered < (SIZE * SIZE / 8) as usize {
                failures.push(format!(
                    "{name} {view_deg}: {} out of bounds: {diff:?}",
                    tol.exceeded(&diff).join(", ")
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "baked maps draw differently:\n{}",
        failures.join("\n")
    );
}

/// The same comparison through an sRGB target (what pictures are drawn into): the GPU encodes
/// on store and quantises to 8 bits, the CPU reference encodes (`surface::color`). The sRGB
/// curve is steep in the darks (slope 12.92 at black), so the bounds are the linear ones
/// restated in encoded units (`common::srgb_tolerance`, measured here, docs/rendering.md).
#[test]
fn every_material_matches_the_cpu_reference_through_an_srgb_target() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let lights = vec![Light::directional(Vec3::new(0.6, 0.5, 0.6), Vec3::ONE)];
    let mut failures = Vec::new();
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    for file in common::material_files() {
        let compiled = relief::compile_file(&file, SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"));
        let stem = common::snapshot_stem(&file);
        for view_deg in VIEWS_DEG {
            let camera = Camera::tilted(view_deg, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
            let mut view = View::new(camera, lights.clone(), SIZE, SIZE, TargetFormat::Rgba8Srgb);
            view.clear = [0.0; 4];
            let textures = render::material::load_textures(&compiled).unwrap_or_else(|e| panic!("{e}"));
            let draw = PreparedDraw::new(&compiled, &textures, &quad, Mat4::IDENTITY, &view, None)
                .unwrap_or_else(|e| panic!("{e}"));
            let frame = render::render(gpu, &draw.spec(&compiled, &view)).unwrap_or_else(|e| panic!("{e}"));
            let cpu = reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
            let tol = common::srgb_tolerance(&compiled.plan, false);
            let diff = render::diff_covered(&frame, &cpu.frame, tol.cluster_threshold);
            eprintln!(
                "srgb {stem:<36} {view_deg:>2} {:?}: mean {:.2e} p99 {:.2e} max {:.2e} bias {:.2e} clusters {} ({} px)",
                common::class(&compiled.plan),
                diff.mean,
                diff.p99,
                diff.max,
                diff.tile_bias,
                diff.clusters,
                diff.covered
            );
            if diff.covered < (SIZE * SIZE / 8) as usize || !tol.accepts(&diff) {
                failures.push(format!(
                    "{stem} {view_deg}: {} out of bounds: {diff:?}",
                    tol.exceeded(&diff).join(", ")
                ));
            }
        }
    }
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));
}
