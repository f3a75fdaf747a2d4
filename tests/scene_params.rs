//! Named parameters set by scenes: an object's `params: {"tint": Color(..)}` sets its material's
//! `Param` nodes. They are runtime values, so objects sharing a material share one permutation
//! and differ only in their `MaterialParams` bytes; each renders with its own values (GPU, with
//! the scene's bytes, against the CPU reference shading the object's values); an unknown name
//! or a wrong type is a positioned error.

mod common;

use std::path::Path;

use glam::{Vec3, Vec4};
use relief::plan::{ParamName, ParamValue};
use relief::render::{self, Camera, PreparedDraw, Projection, TargetFormat, View, reference};
use relief::scene::{self, ScenePlan};

const SCENE: &str = "scenes/graph_params.ron";
const SIZE: u32 = 96;

fn plan() -> (scene::Scene, ScenePlan) {
    let scene = scene::load_scene(Path::new(SCENE)).unwrap_or_else(|e| panic!("{e}"));
    let plan = scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{e}"));
    (scene, plan)
}

/// The value of graph uniform `name` among an object's params.
fn graph_value(plan: &ScenePlan, object: usize, name: &str) -> [f32; 4] {
    let o = &plan.objects[object];
    let compiled = &plan.permutations[o.permutation].1;
    let index = compiled
        .plan
        .graph_names
        .iter()
        .position(|n| n == name)
        .expect("a uniform");
    o.params
        .iter()
        .find_map(|p| match (p.name, p.value) {
            (ParamName::Graph(i), ParamValue::Vec4(v)) if i as usize == index => Some(v),
            _ => None,
        })
        .expect("the uniform's value")
}

#[test]
fn objects_with_different_params_share_one_permutation() {
    let (_, plan) = plan();
    assert_eq!(plan.objects.len(), 2);
    assert_eq!(
        plan.permutations.len(),
        1,
        "one material, two tints: one module ({:?})",
        plan.permutations.iter().map(|(k, _)| k.to_string()).collect::<Vec<_>>()
    );
    assert_eq!(plan.objects[0].permutation, plan.objects[1].permutation);
    assert_ne!(plan.objects[0].params_bytes, plan.objects[1].params_bytes);
    assert_eq!(graph_value(&plan, 0, "tint"), [0.2, 0.4, 0.9, 0.0]);
    assert_eq!(graph_value(&plan, 1, "tint"), [0.9, 0.2, 0.1, 0.0]);
    // Only the tint differs: every other field is the material's.
    let differing: Vec<ParamName> = plan.objects[0]
        .params
        .iter()
        .zip(&plan.objects[1].params)
        .filter(|(a, b)| a.value != b.value)
        .map(|(a, _)| a.name)
        .collect();
    assert_eq!(differing.len(), 1, "{differing:?}");
    // The bytes the scene binds are the object's values laid out by the module's block.
    for o in &plan.objects {
        let mut compiled = plan.permutations[o.permutation].1.clone();
        compiled.plan.params = o.params.clone();
        assert_eq!(compiled.material_params_bytes(), o.params_bytes);
    }
    // The permutation report lists both objects under the one key.
    let text = scene::permutations_text(&plan);
    assert!(text.contains("objects: blue, red"), "{text}");
}

#[test]
fn each_object_renders_with_its_own_tint_gpu_against_cpu() {
    let (scene, plan) = plan();
    let gpu = render::shared().unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    let quad = relief::surface::builtin("quad").expect("built-in quad");
    let camera = Camera {
        eye: Vec3::from(plan.camera.position),
        target: Vec3::from(plan.camera.target),
        up: Vec3::Y,
        projection: Projection::Perspective {
            fov_y_deg: plan.camera.fov,
        },
    };
    let lights = plan
        .lights
        .iter()
        .map(|l| render::Light {
            position: Vec4::from_array(l.position),
            color: Vec3::new(l.color[0], l.color[1], l.color[2]),
        })
        .collect();
    let mut view = View::new(camera, lights, SIZE, SIZE, TargetFormat::Rgba32Float);
    view.clear = [0.0; 4];
    let mut failures = Vec::new();
    let mut gpu_frames = Vec::new();
    let mut cpu_frames = Vec::new();
    for o in &plan.objects {
        let mut compiled = plan.permutations[o.permutation].1.clone();
        let mut textures = render::material::load_slot_textures(&o.textures, &o.material_dir).unwrap();
        render::material::derive_slot_textures(&compiled.plan.key, &mut textures).unwrap();
        // The GPU draws with the bytes the scene binds for this object.
        let draw = PreparedDraw::new(
            &compiled,
            &textures,
            &quad,
            o.transform,
            &view,
            Some(o.params_bytes.clone()),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let frame = render::render(gpu, &draw.spec(&compiled, &view)).unwrap_or_else(|e| panic!("{e}"));
        // The CPU shades the object's values.
        compiled.plan.params = o.params.clone();
        let cpu = reference::render_quad(&compiled.plan, &textures, o.transform, &view, None);
        let tol = common::tolerance(&compiled.plan, false);
        let diff = render::diff_covered(&frame, &cpu.frame, tol.cluster_threshold);
        eprintln!(
            "{}: mean {:.2e} p99 {:.2e} max {:.2e} bias {:.2e} clusters {} ({} px, {} mismatched)",
            o.name, diff.mean, diff.p99, diff.max, diff.tile_bias, diff.clusters, diff.covered, diff.coverage_mismatch
        );
        if diff.covered < (SIZE * SIZE / 16) as usize || !tol.accepts(&diff) {
            failures.push(format!("{}: {:?} ({:?})", o.name, diff, tol.exceeded(&diff)));
        }
        gpu_frames.push(frame);
        cpu_frames.push(cpu);
    }
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));

    // Each object shows its own tint: where the bricks show, blue exceeds red on the blue
    // object and red exceeds blue on the red one.
    let balance = |frame: &render::Frame| {
        let covered: Vec<&[f32; 4]> = frame.pixels.iter().filter(|p| render::compare::is_covered(p)).collect();
        covered.iter().map(|p| p[2] - p[0]).sum::<f32>() / covered.len() as f32
    };
    let (blue, red) = (balance(&gpu_frames[0]), balance(&gpu_frames[1]));
    eprintln!("mean (B - R): blue object {blue:.4}, red object {red:.4}");
    assert!(blue > red + 0.02, "the tints show: {blue} vs {red}");
    // And the comparison can fail: the blue object's pixels are not the red values' shading.
    let tol = common::tolerance(&plan.permutations[0].1.plan, false);
    let crossed = render::diff_covered(&gpu_frames[0], &cpu_frames[1].frame, tol.cluster_threshold);
    assert!(
        !tol.accepts(&crossed),
        "the other object's tint must not pass: {crossed:?}"
    );
    let _ = scene;
}

fn scene_error(params: &str, material: &str) -> relief::material::Diagnostics {
    let text = format!(
        r#"(
    camera: (position: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0)),
    objects: [
        (name: "wall", mesh: "quad", material: "{material}",
            params: {params}),
    ],
)"#
    );
    match scene::parse_scene(&text, Path::new("scenes/inline.ron"), Path::new("scenes")) {
        Ok(_) => panic!("accepted: {text}"),
        Err(relief::Error::Material(d)) => d,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn an_unknown_parameter_is_an_error_listing_the_materials_names() {
    let d = scene_error(
        r#"{"tnit": Color(0.2, 0.4, 0.9)}"#,
        "../materials/graph/albedo_mask_mix.ron",
    );
    assert_eq!(d.errors.len(), 1, "{}", d.render());
    let e = &d.errors[0];
    assert_eq!(e.kind, relief::material::ErrorKind::UnknownNode);
    assert_eq!(&d.source[e.span.clone()], "\"tnit\"", "points at the name");
    assert!(e.help.as_deref().unwrap().contains("tint"), "lists the names: {e:?}");

    let d = scene_error(r#"{"tint": Color(0.2, 0.4, 0.9)}"#, "../materials/normal_map.ron");
    assert!(d.errors[0].message.contains("no named parameters"), "{}", d.render());
}

#[test]
fn a_parameter_of_the_wrong_type_is_an_error() {
    let d = scene_error(r#"{"tint": Scalar(0.5)}"#, "../materials/graph/albedo_mask_mix.ron");
    assert_eq!(d.errors.len(), 1, "{}", d.render());
    let e = &d.errors[0];
    assert_eq!(e.kind, relief::material::ErrorKind::Type);
    assert_eq!(&d.source[e.span.clone()], "\"tint\"");
    assert!(e.message.contains("Color") && e.message.contains("Scalar"), "{e:?}");

    let d = scene_error(
        r#"{"tint": Color(0.2, inf, 0.9)}"#,
        "../materials/graph/albedo_mask_mix.ron",
    );
    assert_eq!(
        d.errors[0].kind,
        relief::material::ErrorKind::OutOfRange,
        "{}",
        d.render()
    );
}
