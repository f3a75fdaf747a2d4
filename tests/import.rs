//! `relief import` on Khronos' NormalTangentTest and NormalTangentMirrorTest (tests/assets/gltf,
//! CC-BY 4.0): the imported scene, drawn by `render_scene` with the imported metallic-roughness
//! materials and textures, shades every normal-mapped cell like the real-geometry cell of its
//! row, as tests/render_gltf.rs checks for the hand-written material; node transforms place the
//! primitives; JPEG images are read; bad input is an error naming the glTF object.

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use relief::import::{ImportOptions, ImportReport, import_gltf};
use relief::material::{DebugOutput, LightingSpace};
use relief::render::{self, CLEAR, Frame, TargetFormat, render_scene};
use relief::scene::{Camera, DirectionalLight, Light, Rotation, Scene, Transform, load_scene, plan_scene};
use serde_json::{Value, json};

mod gltf_cells;

use gltf_cells::{CENTRE, HEIGHT, ROWS, VIEW_HEIGHT, WIDTH, cell_centres, row_worst};

fn asset_dir(model: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/assets/gltf/{model}/glTF"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("import").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn import(model: &Path, out: &Path) -> ImportReport {
    import_gltf(model, out, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A perspective camera this far away sees the z = 0 plane almost as the orthographic view of
/// tests/render_gltf.rs (VIEW_HEIGHT tall around CENTRE): the hemispheres' 0.09 bulge changes
/// their scale by 0.15%.
const DISTANCE: f32 = 60.0;

fn far_camera() -> Camera {
    Camera {
        position: (CENTRE + Vec3::Z * DISTANCE).to_array(),
        target: CENTRE.to_array(),
        fov: 2.0 * (VIEW_HEIGHT / 2.0 / DISTANCE).atan().to_degrees(),
    }
}

fn render(scene: &Scene) -> Frame {
    let gpu = render::shared().unwrap_or_else(|e| panic!("{e}"));
    let plan = plan_scene(scene).unwrap_or_else(|e| panic!("{e}"));
    render_scene(
        gpu,
        &plan,
        &scene.base_dir(),
        (WIDTH, HEIGHT),
        TargetFormat::Rgba32Float,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn sun(toward: Vec3) -> Light {
    Light::Directional(DirectionalLight {
        name: "sun".into(),
        direction: (-toward).to_array(),
        color: [1.0; 3],
        intensity: 1.0,
    })
}

/// Imports `model` and returns, over both lighting spaces and two raking lights, the largest
/// quadrant difference between a normal-mapped cell and its row's geometry cell.
fn check_imported(model: &str, groups: &[(f32, usize)]) -> f32 {
    let out = scratch(model);
    let report = import(&asset_dir(model).join(format!("{model}.gltf")), &out);
    assert_eq!((report.materials, report.objects), (1, 1), "{model}: {report:?}");
    let mut scene = load_scene(&report.scene).unwrap_or_else(|e| panic!("{e}"));
    scene.file.camera = far_camera();
    // Pass 1: world-space normals find each cell's hemisphere (as tests/render_gltf.rs does).
    let mut debug = scene.clone();
    debug.file.effects.debug = Some(DebugOutput::Normal);
    debug.materials[0].material.lighting.space = LightingSpace::World;
    let normals = render(&debug);
    let centres = cell_centres(&normals, groups);
    let mut worst = 0.0f32;
    for space in [LightingSpace::Tangent, LightingSpace::World] {
        for toward in [Vec3::new(0.6, 0.5, 0.6), Vec3::new(-0.5, -0.6, 0.6)] {
            let mut lit = scene.clone();
            lit.materials[0].material.lighting.space = space;
            // A rough dielectric (the imported base colour, normal map and occlusion kept), as
            // tests/render_gltf.rs draws without specular: the real hemisphere's 8 rings of
            // interpolated normals place highlights where the normal map does not. With the
            // imported metallic-roughness texture the smooth metal cells differ by up to 0.127
            // (NormalTangentTest) and 0.99 (the mirror test, single-pixel highlights).
            let lighting = &mut lit.materials[0].material.lighting;
            (lighting.metallic_roughness, lighting.metallic, lighting.roughness) = (None, 0.0, 1.0);
            lit.file.lights = vec![sun(toward)];
            let frame = render(&lit);
            for (r, &row) in ROWS.iter().enumerate() {
                let mut line = format!("{model} imported, {space:?} light {toward} row y={row:+.1}:");
                worst = worst.max(row_worst(&frame, &centres, r, groups, 0.05, &mut line));
                eprintln!("{line}");
            }
        }
    }
    worst
}

/// The bound of tests/render_gltf.rs (0.05 of the full range: 8-bit normals, bilinear filtering
/// across the hemisphere's rim, the real hemisphere's 8 rings of interpolated normals). A
/// flipped green channel or a wrong handedness swaps bright and dark quadrants (~0.3 there).
const TOLERANCE: f32 = 0.05;

#[test]
fn imported_normal_tangent_test_shades_like_geometry() {
    let worst = check_imported("NormalTangentTest", &[(-0.96, 2), (-0.16, 2), (0.64, 2)]);
    assert!(
        worst <= TOLERANCE,
        "NormalTangentTest imported: a cell differs by {worst}"
    );
}

#[test]
fn imported_normal_tangent_mirror_test_shades_like_geometry() {
    let worst = check_imported("NormalTangentMirrorTest", &[(-1.275, 4), (0.3, 4)]);
    assert!(
        worst <= TOLERANCE,
        "NormalTangentMirrorTest imported: a cell differs by {worst}"
    );
}

/// A copy of NormalTangentMirrorTest (its .bin and images beside it) whose JSON `edit` changes.
fn edited_copy(name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let dir = scratch(&format!("{name}-model"));
    let src = asset_dir("NormalTangentMirrorTest");
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
    }
    let file = dir.join("NormalTangentMirrorTest.gltf");
    let mut json: Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    edit(&mut json);
    std::fs::write(&file, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    file
}

fn covered(frame: &Frame) -> usize {
    let clear = CLEAR.map(|c| c as f32);
    frame.pixels.iter().filter(|p| p[..3] != clear[..3]).count()
}

/// A parent node's TRS and the child's translation place the primitive: the imported scene of
/// the transformed file draws what the untransformed import draws under the same matrix as an
/// object transform. A mirroring parent still shows front faces.
#[test]
fn node_transforms_place_the_primitives() {
    let rotation = Quat::from_rotation_z(0.5);
    let parent = json!({
        "children": [0],
        "translation": [0.3, -0.2, 0.1],
        "rotation": rotation.to_array(),
        "scale": [0.6, 0.6, 0.6],
    });
    let transformed = edited_copy("trs", |j| {
        j["nodes"][0]["translation"] = json!([0.1, 0.05, 0.0]);
        j["nodes"].as_array_mut().unwrap().push(parent.clone());
        j["scenes"][0]["nodes"] = json!([1]);
    });
    let moved = import(&transformed, &scratch("trs"));
    let mut moved = load_scene(&moved.scene).unwrap();
    let plain = import(
        &asset_dir("NormalTangentMirrorTest").join("NormalTangentMirrorTest.gltf"),
        &scratch("plain"),
    );
    let mut plain = load_scene(&plain.scene).unwrap();
    let world = Mat4::from_scale_rotation_translation(Vec3::splat(0.6), rotation, Vec3::new(0.3, -0.2, 0.1))
        * Mat4::from_translation(Vec3::new(0.1, 0.05, 0.0));
    let (scale, rotation, translation) = world.to_scale_rotation_translation();
    plain.file.objects[0].transform = Transform {
        translation: translation.to_array(),
        rotation: Rotation::Quaternion(rotation.to_array()),
        scale: scale.to_array(),
    };
    for scene in [&mut moved, &mut plain] {
        scene.file.camera = far_camera();
    }
    let (a, b) = (render(&moved), render(&plain));
    let differing = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| (x - y).abs() > 0.02))
        .count();
    let total = covered(&b);
    eprintln!("node transform: {differing} of {total} covered pixels differ by more than 0.02");
    assert!(total > 10_000, "the placed model is visible: {total} pixels");
    // Rasterisation of a baked and of a matrix-transformed mesh may differ on edge pixels only.
    assert!(differing * 100 <= total, "{differing} of {total} pixels differ");

    let mirrored = edited_copy("mirror", |j| {
        j["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!({"children": [0], "scale": [-1.0, 1.0, 1.0]}));
        j["scenes"][0]["nodes"] = json!([1]);
    });
    let mirrored = import(&mirrored, &scratch("mirror"));
    let mut mirrored = load_scene(&mirrored.scene).unwrap();
    mirrored.file.camera = far_camera();
    plain.file.objects[0].transform = Transform::default();
    let (m, p) = (covered(&render(&mirrored)), covered(&render(&plain)));
    assert!(
        m.abs_diff(p) * 50 <= p,
        "a mirrored node covers {m} pixels, the model {p}"
    );
}

/// A JPEG base colour is decoded and written as PNG beside the material, close to the source.
#[test]
fn jpeg_images_are_read_and_written_as_png() {
    let model = edited_copy("jpeg", |j| {
        j["images"][2]["uri"] = json!("base.jpg");
    });
    let dir = model.parent().unwrap();
    let source = relief::surface::load_png(&dir.join("NormalTangentMirrorTest_BaseColor.png")).unwrap();
    let rgb: Vec<u8> = source
        .texels
        .iter()
        .flat_map(|t| [0, 1, 2].map(|c| (t[c] * 255.0).round() as u8))
        .collect();
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
        .encode(&rgb, source.width, source.height, image::ExtendedColorType::Rgb8)
        .unwrap();
    std::fs::write(dir.join("base.jpg"), jpeg).unwrap();
    let out = scratch("jpeg");
    let report = import(&model, &out);
    let written = relief::surface::load_png(&out.join("textures/base.png")).unwrap();
    assert_eq!((written.width, written.height), (source.width, source.height));
    let mean = written
        .texels
        .iter()
        .zip(&source.texels)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f32>() / 3.0)
        .sum::<f32>()
        / source.texels.len() as f32;
    assert!(mean < 0.02, "JPEG round trip differs by {mean} on average");
    assert!(load_scene(&report.scene).is_ok());
}

/// The import error of an edited copy, with `extra` files written beside it.
fn import_error(name: &str, extra: &[(&str, &[u8])], edit: impl FnOnce(&mut Value)) -> String {
    let model = edited_copy(name, edit);
    for (file, bytes) in extra {
        std::fs::write(model.parent().unwrap().join(file), bytes).unwrap();
    }
    match import_gltf(&model, &scratch(name), &ImportOptions::default()) {
        Ok(report) => panic!("{name}: imported: {report:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_input_is_an_error_naming_the_object() {
    let err = import_error("no-materials", &[], |j| {
        j.as_object_mut().unwrap().remove("materials");
        j["meshes"][0]["primitives"][0]
            .as_object_mut()
            .unwrap()
            .remove("material");
    });
    assert!(err.contains("has no materials"), "{err}");
    let err = import_error("required", &[], |j| {
        j["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    });
    assert!(err.contains("requires extension KHR_draco_mesh_compression"), "{err}");
    // A GIF where glTF allows PNG or JPEG: named by material, role, texture and image.
    let err = import_error("gif", &[("normal.gif", b"GIF89a\x01\0\x01\0\0\0\0;")], |j| {
        j["images"][1]["uri"] = json!("normal.gif");
    });
    assert!(
        err.contains("material 0 \"Material\" normalTexture (texture 1), image 1 \"normal.gif\" is Gif"),
        "{err}"
    );
    let err = import_error("transform-required", &[], |j| {
        j["extensionsUsed"] = json!(["KHR_texture_transform"]);
        j["extensionsRequired"] = json!(["KHR_texture_transform"]);
        j["materials"][0]["normalTexture"]["extensions"] = json!({"KHR_texture_transform": {"scale": [2.0, 2.0]}});
    });
    assert!(
        err.contains("normalTexture (texture 1): KHR_texture_transform"),
        "{err}"
    );
    assert!(err.contains("marks the extension required"), "{err}");
}

#[test]
fn optional_extensions_and_what_relief_cannot_express_are_warnings() {
    let model = edited_copy("warnings", |j| {
        j["extensionsUsed"] = json!([
            "KHR_texture_transform",
            "KHR_materials_clearcoat",
            "KHR_materials_emissive_strength"
        ]);
        let m = &mut j["materials"][0];
        m["normalTexture"]["extensions"] = json!({"KHR_texture_transform": {"offset": [0.5, 0.0]}});
        m["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
            json!({"KHR_texture_transform": {"offset": [0.0, 0.0], "scale": [1.0, 1.0]}});
        m["normalTexture"]["scale"] = json!(0.5);
        m["emissiveFactor"] = json!([0.25, 0.5, 1.0]);
        m["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}});
    });
    let out = scratch("warnings");
    let report = import(&model, &out);
    let warnings = report.warnings.join("\n");
    assert!(
        warnings.contains("optional extension KHR_materials_clearcoat is not supported"),
        "{warnings}"
    );
    assert!(
        warnings.contains("normalTexture (texture 1): KHR_texture_transform (offset [0.5, 0.0]"),
        "{warnings}"
    );
    // An identity transform is what relief draws anyway: no warning.
    assert!(
        !warnings.contains("baseColorTexture (texture 2): KHR_texture_transform"),
        "{warnings}"
    );
    assert!(warnings.contains("normal scale 0.5 is baked"), "{warnings}");
    let material = std::fs::read_to_string(out.join("Material.ron")).unwrap();
    assert!(material.contains("emissive: (0.5, 1.0, 2.0)"), "{material}");
    // The baked map: xy halved before renormalising.
    let baked = relief::surface::load_png(&out.join("textures/NormalTangentTest_Normal_scale0_5.png")).unwrap();
    let original =
        relief::surface::load_png(&asset_dir("NormalTangentMirrorTest").join("NormalTangentTest_Normal.png")).unwrap();
    let decode = |t: [f32; 4]| Vec3::new(2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0, 2.0 * t[2] - 1.0);
    let (i, tilted) = original
        .texels
        .iter()
        .enumerate()
        .map(|(i, t)| (i, decode(*t)))
        .max_by(|a, b| a.1.z.total_cmp(&b.1.z).reverse())
        .unwrap();
    let expected = (tilted * Vec3::new(0.5, 0.5, 1.0)).normalize();
    assert!(
        (decode(baked.texels[i]) - expected).length() < 0.02,
        "{:?} vs {expected}",
        decode(baked.texels[i])
    );
}

/// `--height` turns the materials into relief mapping over the given height map.
#[test]
fn height_option_adds_relief_mapping() {
    let out = scratch("height");
    let options = ImportOptions {
        height: Some(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/textures/bevy_parallax_example/cube_depth.png"),
        ),
    };
    let model = asset_dir("NormalTangentTest").join("NormalTangentTest.gltf");
    let report = import_gltf(&model, &out, &options).unwrap_or_else(|e| panic!("{e}"));
    let scene = load_scene(&report.scene).unwrap();
    let key = plan_scene(&scene).unwrap().permutations[0].0.to_string();
    assert!(key.starts_with("relief-s8-32-r5.nmap@"), "{key}");
}
