//! Stability in pixels: no NaN or Inf from any technique at extreme views, heights, sample
//! counts and lights, and a flat field (scale 0, bias 0) turns every parallax mode into plain
//! normal mapping.

use glam::{Mat4, Vec3};
use relief::material::MAX_HEIGHT_SCALE;
use relief::render::{self, Camera, Frame, Light, Projection, TargetFormat, View};
use relief::{Compiled, SceneNeeds, compile_str};

const SIZE: u32 = 48;
const UV_MODES: [&str; 5] = ["Parallax", "ParallaxLimited", "Steep", "Occlusion", "Relief"];

/// A bricks material of `mode` with the given height scale/bias, samples and extra fields.
fn material(mode: &str, scale: f32, bias: f32, samples: (u32, u32), extra: &str) -> String {
    let marching = matches!(mode, "Steep" | "Occlusion" | "Relief");
    let samples = if marching {
        format!("samples: (min: {}, max: {}),", samples.0, samples.1)
    } else {
        String::new()
    };
    let refine = if mode == "Relief" { "refine_steps: 16," } else { "" };
    format!(
        r#"(
            mode: {mode},
            textures: {{
                "bricks": Procedural(pattern: Bricks, output: Albedo),
                "heights": Procedural(pattern: Bricks, output: Height),
                "normals": Procedural(pattern: Bricks, output: Normal),
            }},
            albedo: "bricks",
            height: (source: Texture(texture: "heights"), scale: {scale:?}, bias: {bias:?}),
            normal_map: (texture: "normals"),
            {samples} {refine} {extra}
        )"#
    )
}

fn compile(text: &str, lights: u32) -> Compiled {
    compile_str(
        text,
        "stability.ron",
        std::path::Path::new("."),
        SceneNeeds {
            lights,
            reflections: false,
        },
    )
    .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn draw(compiled: &Compiled, view_deg: f32, light: Vec3) -> Frame {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    // Near grazing the quad is a sliver from afar; from close by its near edge fills rows.
    let distance = if view_deg > 80.0 { 1.2 } else { 3.0 };
    let camera = Camera::tilted(view_deg, distance, Projection::Perspective { fov_y_deg: 45.0 });
    let mut view = View::new(
        camera,
        vec![Light::directional(light, Vec3::ONE)],
        SIZE,
        SIZE,
        TargetFormat::Rgba32Float,
    );
    // Alpha 0 outside the quad, 1 where the shader wrote: coverage is visible in the frame.
    view.clear = [0.0; 4];
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    render::render_material(gpu, compiled, &quad, Mat4::IDENTITY, &view).unwrap_or_else(|e| panic!("{e}"))
}

/// Number of non-finite channels.
fn non_finite(frame: &Frame) -> usize {
    frame.pixels.iter().flatten().filter(|c| !c.is_finite()).count()
}

#[test]
fn extreme_inputs_render_finite_pixels() {
    // Toward the light: grazing from the side, exactly in the plane, and from behind.
    let grazing = [
        Vec3::new(1.0, 0.0, 1e-3),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.3, 0.2, -1.0),
    ];
    let scales = [(0.0, 0.0), (1e-6, -1e-6), (MAX_HEIGHT_SCALE, -MAX_HEIGHT_SCALE)];
    let mut failures = Vec::new();
    let mut draws = 0;
    let mut check = |what: String, frame: Frame| {
        draws += 1;
        let bad = non_finite(&frame);
        let covered = frame.pixels.iter().filter(|p| p[3] == 1.0).count();
        if covered < SIZE as usize {
            failures.push(format!("{what}: only {covered} pixels covered"));
        }
        if bad > 0 {
            failures.push(format!("{what}: {bad} non-finite channels"));
        }
    };
    for mode in UV_MODES {
        for space in ["World", "Tangent"] {
            let lighting = format!("lighting: (space: {space}),");
            for (scale, bias) in scales {
                let compiled = compile(&material(mode, scale, bias, (8, 32), &lighting), 1);
                for (view_deg, light) in [
                    (0.0, grazing[0]),
                    (80.0, grazing[1]),
                    (89.5, grazing[2]),
                    (89.5, grazing[0]),
                ] {
                    check(
                        format!("{mode} {space} scale {scale} at {view_deg} deg, light {light}"),
                        draw(&compiled, view_deg, light),
                    );
                }
            }
        }
        if matches!(mode, "Steep" | "Occlusion" | "Relief") {
            // The sample-count extremes: one layer, and the cap (256) at both ends.
            for samples in [(1, 1), (1, 256), (256, 256)] {
                let compiled = compile(&material(mode, MAX_HEIGHT_SCALE, -MAX_HEIGHT_SCALE, samples, ""), 1);
                for view_deg in [0.0, 89.5] {
                    check(
                        format!("{mode} samples {samples:?} at {view_deg} deg"),
                        draw(&compiled, view_deg, grazing[0]),
                    );
                }
            }
        }
        // Debug outputs: the raw uv, normal and fetch counts at the most extreme settings.
        for debug in ["Uv", "Normal", "Samples"] {
            let compiled = compile(
                &material(
                    mode,
                    MAX_HEIGHT_SCALE,
                    -MAX_HEIGHT_SCALE,
                    (1, 256),
                    &format!("debug: {debug},"),
                ),
                0,
            );
            for view_deg in [0.0, 89.5] {
                let frame = draw(&compiled, view_deg, grazing[0]);
                if debug == "Samples" && mode != "Parallax" && mode != "ParallaxLimited" {
                    // Every covered pixel counts at least one fetch and at most the loop bound
                    // plus the refinement: 1 + 256 + 16.
                    let counts: Vec<f32> = frame.pixels.iter().filter(|p| p[3] > 0.5).map(|p| p[0]).collect();
                    assert!(!counts.is_empty(), "{mode} {debug} drew nothing at {view_deg} deg");
                    assert!(
                        counts.iter().all(|&c| (1.0..=273.0).contains(&c)),
                        "{mode}: fetch counts out of range at {view_deg} deg"
                    );
                }
                check(format!("{mode} debug {debug} at {view_deg} deg"), frame);
            }
        }
    }
    eprintln!("{draws} draws checked for NaN/Inf");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn flat_field_parallax_is_normal_mapping() {
    let normal_map = compile(
        r#"(
            mode: NormalMap,
            textures: {
                "bricks": Procedural(pattern: Bricks, output: Albedo),
                "normals": Procedural(pattern: Bricks, output: Normal),
            },
            albedo: "bricks",
            normal_map: (texture: "normals"),
        )"#,
        1,
    );
    let light = Vec3::new(0.6, 0.5, 0.6);
    for view_deg in [0.0, 60.0, 85.0] {
        let expected = draw(&normal_map, view_deg, light);
        for mode in UV_MODES {
            for samples in [(1, 1), (8, 32)] {
                let compiled = compile(&material(mode, 0.0, 0.0, samples, ""), 1);
                let diff = render::diff(&draw(&compiled, view_deg, light), &expected);
                eprintln!("{mode} {samples:?} at {view_deg} deg vs normal mapping: {diff:?}");
                // With z = 0 everywhere every search returns uv0 exactly, so only the sampler
                // could differ: bounded by one 8-bit filtering step (lavapipe rounds filtered
                // unorm8 values to 1/255).
                assert!(
                    diff.max <= 1.0 / 255.0,
                    "{mode} {samples:?} at {view_deg} deg: {diff:?}"
                );
            }
        }
    }
}
