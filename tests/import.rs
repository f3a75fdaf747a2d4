//! `relief import` on Khronos' NormalTangentTest and NormalTangentMirrorTest (tests/assets/gltf,
//! CC-BY 4.0): the imported scene, drawn by `render_scene` with the imported metallic-roughness
//! materials and textures, shades every normal-mapped cell like the real-geometry cell of its
//! row, as tests/render_gltf.rs checks for the hand-written material; node transforms place the
//! primitives; JPEG images are read; `KHR_texture_transform` renders as the extension maps uvs
//! (against a CPU bake); embedded `data:` buffers and images import like the files; bad input is
//! an error naming the glTF object.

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
    // KHR_texture_transform is supported, so it may be required (it once was an error here).
    for slot in ["normalTexture", "occlusionTexture"] {
        let required = edited_copy(&format!("transform-required-{slot}"), |j| {
            j["extensionsUsed"] = json!(["KHR_texture_transform"]);
            j["extensionsRequired"] = json!(["KHR_texture_transform"]);
            j["materials"][0][slot]["extensions"] = json!({"KHR_texture_transform": {"scale": [2.0, 2.0]}});
        });
        let report = import(&required, &scratch(&format!("transform-required-{slot}")));
        assert!(
            report.warnings.iter().all(|w| !w.contains("KHR_texture_transform")),
            "{report:?}"
        );
    }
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
    // The normal texture's transform is carried as graph nodes, not warned about.
    assert!(!warnings.contains("KHR_texture_transform"), "{warnings}");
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

// ---- KHR_texture_transform ----

/// A smooth texture, periodic in u and v (so repeat wrapping is seamless) and with no
/// symmetry a rotation's sense or a swapped order could hide: R varies along u, G along v,
/// B along the diagonal u - v.
fn periodic_texture(size: u32) -> relief::surface::Texture {
    use std::f32::consts::TAU;
    let texels = (0..size * size)
        .map(|i| {
            let (u, v) = (
                ((i % size) as f32 + 0.5) / size as f32,
                ((i / size) as f32 + 0.5) / size as f32,
            );
            [
                0.5 + 0.4 * (TAU * u).cos(),
                0.5 + 0.4 * (TAU * v).sin(),
                0.5 + 0.3 * (TAU * (u - v)).cos(),
                1.0,
            ]
        })
        .collect();
    relief::surface::Texture::new(size, size, 3, 8, texels).unwrap()
}

/// Which texture of the quad's material reads the test texture.
#[derive(Clone, Copy, Debug)]
enum Read {
    BaseColor,
    /// The emissive texture, over a black base colour (the lighting is then the same small
    /// specular term in both renders compared).
    Emissive,
}

/// Writes `quad.gltf` (+ `quad.bin`, `base.png`, `flat.png`) into `dir`: a 2x2 quad in z = 0
/// facing +Z, uv (0, 0) at its top left, one material reading `texture` as `read` (and, if
/// `normal`, a flat normal map) with `transform` as its `KHR_texture_transform`.
fn write_quad(
    dir: &Path,
    texture: &relief::surface::Texture,
    transform: Option<Value>,
    normal: bool,
    read: Read,
) -> PathBuf {
    let positions: [[f32; 3]; 4] = [[-1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, -1.0, 0.0]];
    let uvs: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let indices: [u16; 6] = [0, 3, 2, 0, 2, 1];
    let mut bin = Vec::new();
    for p in positions {
        bin.extend(p.iter().flat_map(|x| x.to_le_bytes()));
    }
    for _ in 0..4 {
        bin.extend([0.0f32, 0.0, 1.0].iter().flat_map(|x| x.to_le_bytes()));
    }
    for t in uvs {
        bin.extend(t.iter().flat_map(|x| x.to_le_bytes()));
    }
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    texture.save_png(&dir.join("base.png"), 8).unwrap();
    let flat = relief::surface::Texture::new(4, 4, 3, 8, vec![[0.5, 0.5, 1.0, 1.0]; 16]).unwrap();
    flat.save_png(&dir.join("flat.png"), 8).unwrap();
    let info = |index: u32| {
        let mut info = json!({"index": index});
        if let Some(t) = &transform {
            info["extensions"] = json!({"KHR_texture_transform": t});
        }
        info
    };
    let mut material = json!({
        "name": "quad",
        "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0},
    });
    match read {
        Read::BaseColor => material["pbrMetallicRoughness"]["baseColorTexture"] = info(0),
        Read::Emissive => {
            material["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.0, 0.0, 0.0, 1.0]);
            material["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
            material["emissiveTexture"] = info(0);
        }
    }
    if normal {
        material["normalTexture"] = info(1);
    }
    let gltf = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_texture_transform"],
        "extensionsRequired": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [material],
        "textures": [{"source": 0}, {"source": 1}],
        "images": [{"uri": "base.png"}, {"uri": "flat.png"}],
        "buffers": [{"uri": "quad.bin", "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    });
    let file = dir.join("quad.gltf");
    std::fs::write(&file, serde_json::to_vec_pretty(&gltf).unwrap()).unwrap();
    file
}

/// The extension's formula, `uv' = T(offset) * R(rotation) * S(scale) * uv`, as 3x3 matrices
/// (columns). R is the rotation the extension's worked example fixes: offset (0, 1), rotation
/// 90 degrees, scale 0.5 "utilizes only the lower left quadrant of the source image", which
/// needs `u' = cos u + sin v`, `v' = -sin u + cos v` (glTF's v points down). Reading the
/// README's GLSL `mat3(cos, sin, 0, -sin, cos, 0, ...)` column-major gives the transpose, which
/// maps that example onto the upper right quadrant; three.js and Babylon.js follow the example.
fn khr_matrix(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> glam::Mat3 {
    let (s, c) = rotation.sin_cos();
    let t = glam::Mat3::from_translation(glam::Vec2::from(offset));
    let r = glam::Mat3::from_cols(Vec3::new(c, -s, 0.0), Vec3::new(s, c, 0.0), Vec3::Z);
    let s = glam::Mat3::from_scale(glam::Vec2::from(scale));
    t * r * s
}

/// `texture` resampled on the CPU through `m`: texel (i, j) of a `size` square holds
/// `texture(m * uv)` at its centre's uv (bilinear, repeat, as the GPU samples).
fn baked(texture: &relief::surface::Texture, m: glam::Mat3, size: u32) -> relief::surface::Texture {
    let texels = (0..size * size)
        .map(|i| {
            let uv = glam::Vec2::new(
                ((i % size) as f32 + 0.5) / size as f32,
                ((i / size) as f32 + 0.5) / size as f32,
            );
            texture.sample_bilinear(m.transform_point2(uv)).to_array()
        })
        .collect();
    relief::surface::Texture::new(size, size, 3, 8, texels).unwrap()
}

/// The quad seen straight on, filling most of a 128 x 128 frame.
fn quad_frame(model: &Path, out: &Path) -> Frame {
    let report = import(model, out);
    let mut scene = load_scene(&report.scene).unwrap_or_else(|e| panic!("{e}"));
    scene.file.camera = Camera {
        position: [0.0, 0.0, 3.0],
        target: [0.0; 3],
        fov: 2.0 * (1.0f32 / 2.7).atan().to_degrees(),
    };
    let gpu = render::shared().unwrap_or_else(|e| panic!("{e}"));
    let plan = plan_scene(&scene).unwrap_or_else(|e| panic!("{e}"));
    render_scene(
        gpu,
        &plan,
        &scene.base_dir(),
        (128, 128),
        TargetFormat::Rgba32Float,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The largest channel difference over the pixels whose 7 x 7 neighbourhood is all quad in
/// both frames (the baked texture's border texels wrap onto the opposite edge), and how many.
fn interior_difference(a: &Frame, b: &Frame) -> (f32, usize) {
    let clear = CLEAR.map(|c| c as f32);
    let (w, h) = (a.width as i32, a.height as i32);
    let quad = |f: &Frame, x: i32, y: i32| {
        (0..w).contains(&x) && (0..h).contains(&y) && f.pixels[(y * w + x) as usize][..3] != clear[..3]
    };
    let (mut worst, mut count) = (0.0f32, 0);
    for y in 0..h {
        for x in 0..w {
            let inside = (-3..=3).all(|dy| (-3..=3).all(|dx| quad(a, x + dx, y + dy) && quad(b, x + dx, y + dy)));
            if inside {
                let (p, q) = (a.pixels[(y * w + x) as usize], b.pixels[(y * w + x) as usize]);
                worst = (0..3).map(|c| (p[c] - q[c]).abs()).fold(worst, f32::max);
                count += 1;
            }
        }
    }
    (worst, count)
}

/// Bound of the transformed read against the CPU bake: 8-bit texels quantised twice (the bake
/// is written as 8-bit PNG), bilinear filtering of a bilinear resample (the bake's 64 texels
/// per unit; the pattern's curvature makes that under 0.002), the GPU filtering sRGB texels
/// after decoding where the bake interpolates the stored values, and the trilinear level blend
/// where the bake is slightly minified; all of it grows up to ~2x through the sRGB decode and
/// the lighting. lavapipe: 0.0149 (base colour) and 0.0129 (emissive) with the extension's
/// order, 0.89 and 0.77 with either wrong one.
const TRANSFORM_TOLERANCE: f32 = 0.02;

#[test]
fn khr_texture_transform_renders_as_the_extension_maps_uvs() {
    let (offset, rotation, scale) = ([0.3f32, -0.2], 0.6f32, [2.0f32, 0.5]);
    // The CPU formula meets the extension's worked example before it judges the GPU.
    let example = khr_matrix([0.0, 1.0], std::f32::consts::FRAC_PI_2, [0.5, 0.5]);
    for uv in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let p = example.transform_point2(glam::Vec2::from(uv));
        assert!(
            (-1e-5..=0.5 + 1e-5).contains(&p.x) && (0.5 - 1e-5..=1.0 + 1e-5).contains(&p.y),
            "{uv:?} -> {p}: outside the lower left quadrant"
        );
    }
    let source = periodic_texture(32);
    let (c, s) = (rotation.cos(), rotation.sin());
    let spec = khr_matrix(offset, rotation, scale);
    let wrong_order = glam::Mat3::from_scale(glam::Vec2::from(scale))
        * glam::Mat3::from_cols(Vec3::new(c, -s, 0.0), Vec3::new(s, c, 0.0), Vec3::Z)
        * glam::Mat3::from_translation(glam::Vec2::from(offset));
    let column_major_glsl = khr_matrix(offset, -rotation, scale);
    for read in [Read::BaseColor, Read::Emissive] {
        let transform = json!({"offset": offset, "rotation": rotation, "scale": scale});
        let dir = scratch(&format!("transform-{read:?}-model"));
        let model = write_quad(&dir, &source, Some(transform), false, read);
        let out = scratch(&format!("transform-{read:?}"));
        let transformed = quad_frame(&model, &out);
        let material = std::fs::read_to_string(out.join("quad.ron")).unwrap();
        assert!(
            material.contains("Uv(scale: (2.0, 0.5), offset: (0.3, -0.2), rotation: 0.6)"),
            "{material}"
        );
        let mut differences = Vec::new();
        for (name, m) in [
            ("T R S", spec),
            ("S R T", wrong_order),
            ("R transposed", column_major_glsl),
        ] {
            let dir = scratch(&format!("transform-{read:?}-bake-{name}"));
            let model = write_quad(&dir, &baked(&source, m, 64), None, false, read);
            let expected = quad_frame(&model, &scratch(&format!("transform-{read:?}-bake-{name}-out")));
            let (worst, count) = interior_difference(&transformed, &expected);
            eprintln!("{read:?} KHR_texture_transform vs CPU bake with {name}: worst {worst} over {count} pixels");
            assert!(count > 5000, "{read:?} {name}: only {count} interior pixels");
            differences.push(worst);
        }
        assert!(
            differences[0] <= TRANSFORM_TOLERANCE,
            "{read:?}: the transformed read differs from the extension's formula by {}",
            differences[0]
        );
        // The bound tells the orders apart: each wrong one misses it by far.
        for (name, d) in ["S R T", "R transposed"].iter().zip(&differences[1..]) {
            assert!(
                *d > 5.0 * TRANSFORM_TOLERANCE,
                "{read:?}: a bake with {name} passes too: {d}"
            );
        }
    }
}

/// Reads through the same transform share one Uv node (and, of one texture, one fetch): base
/// colour and normal here, metallic-roughness and occlusion of one packed texture below; every
/// slot takes the transform, none warns.
#[test]
fn transformed_reads_share_a_uv_node() {
    let dir = scratch("transform-shared-model");
    let transform = json!({"offset": [0.5, 0.0], "rotation": 0.25, "scale": [3.0, 3.0]});
    let model = write_quad(&dir, &periodic_texture(8), Some(transform), true, Read::BaseColor);
    let mut json: Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    let packed = json!({"index": 0, "extensions": {"KHR_texture_transform": {"scale": [2.0, 2.0]}}});
    json["materials"][0]["occlusionTexture"] = packed.clone();
    json["materials"][0]["pbrMetallicRoughness"]["metallicRoughnessTexture"] = packed;
    std::fs::write(&model, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = scratch("transform-shared");
    let report = import(&model, &out);
    assert!(
        report.warnings.iter().all(|w| !w.contains("KHR_texture_transform")),
        "{:?}",
        report.warnings
    );
    let material = std::fs::read_to_string(out.join("quad.ron")).unwrap();
    assert_eq!(material.matches("Uv(").count(), 2, "{material}");
    for line in [
        "\"uv0\": Uv(scale: (3.0, 3.0), offset: (0.5, 0.0), rotation: 0.25)",
        "\"base_color\": Texture(texture: \"base\", uv: \"uv0\")",
        "\"normal\": NormalMap(texture: \"flat\", uv: \"uv0\")",
        "\"uv1\": Uv(scale: (2.0, 2.0), offset: (0.0, 0.0), rotation: 0.0)",
        "\"metallic_roughness\": Texture(texture: \"base\", uv: \"uv1\")",
        "\"occlusion\": Texture(texture: \"base\", channel: R, uv: \"uv1\")",
        "albedo: \"base_color\"",
        "normal_map: (texture: \"normal\")",
        "metallic_roughness: \"metallic_roughness\"",
        "occlusion: (texture: \"occlusion\"",
    ] {
        assert!(material.contains(line), "{line} in\n{material}");
    }
    // One image, read through two transforms: two fetches of one binding.
    let scene = load_scene(&report.scene).unwrap();
    let plan = plan_scene(&scene).unwrap();
    let graph = plan.permutations[0].0.graph.clone().expect("a graph");
    let fetches = graph
        .exprs
        .iter()
        .filter(|e| matches!(e, relief::graph::Expr::Fetch { .. }))
        .count();
    assert_eq!(
        fetches, 3,
        "base colour + normal through uv0, the packed texture through uv1: {graph:?}"
    );
}

// ---- data: URIs ----

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                s.push(A[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Every non-comment line of a written file, with `from` replaced by `to` (the model's path).
fn text_of(path: &Path, from: &str, to: &str) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(|l| l.replace(from, to))
        .collect()
}

#[test]
fn data_uris_import_like_the_files_they_embed() {
    let src = asset_dir("NormalTangentMirrorTest");
    // Both copies name the base colour image as its file is named (an embedded image has no
    // file name for the written texture), so their imports may be compared file for file.
    let files = edited_copy("data-uri-files", |j| {
        j["images"][2]["name"] = json!("NormalTangentMirrorTest_BaseColor");
    });
    let bin = std::fs::read(src.join("NormalTangentMirrorTest.bin")).unwrap();
    let png = std::fs::read(src.join("NormalTangentMirrorTest_BaseColor.png")).unwrap();
    let embedded = edited_copy("data-uri", |j| {
        j["images"][2] = json!({
            "name": "NormalTangentMirrorTest_BaseColor",
            "uri": format!("data:image/png;base64,{}", base64(&png)),
        });
        j["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(&bin)));
    });
    let embedded_dir = embedded.parent().unwrap();
    std::fs::remove_file(embedded_dir.join("NormalTangentMirrorTest.bin")).unwrap();
    std::fs::remove_file(embedded_dir.join("NormalTangentMirrorTest_BaseColor.png")).unwrap();

    let (a, b) = (scratch("data-uri-files-out"), scratch("data-uri-out"));
    let (ra, rb) = (import(&files, &a), import(&embedded, &b));
    assert_eq!((ra.materials, ra.objects), (rb.materials, rb.objects));
    let names = |r: &ImportReport, dir: &Path| -> Vec<PathBuf> {
        let mut v: Vec<_> = r
            .written
            .iter()
            .map(|p| p.strip_prefix(dir).unwrap().to_path_buf())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&ra, &a), names(&rb, &b));
    let (fa, fb) = (files.display().to_string(), embedded.display().to_string());
    let (ma, mb) = (
        files.strip_prefix(a.parent().unwrap()).unwrap().display().to_string(),
        embedded
            .strip_prefix(b.parent().unwrap())
            .unwrap()
            .display()
            .to_string(),
    );
    for file in names(&ra, &a) {
        if file.extension().is_some_and(|e| e == "png") {
            assert_eq!(
                relief::surface::load_png(&a.join(&file)).unwrap().texels,
                relief::surface::load_png(&b.join(&file)).unwrap().texels,
                "{}",
                file.display()
            );
        } else {
            // The scene names its mesh by the model's path relative to the output folder.
            assert_eq!(
                text_of(&a.join(&file), &fa, "MODEL")
                    .iter()
                    .map(|l| l.replace(&ma, "MODEL"))
                    .collect::<Vec<_>>(),
                text_of(&b.join(&file), &fb, "MODEL")
                    .iter()
                    .map(|l| l.replace(&mb, "MODEL"))
                    .collect::<Vec<_>>(),
                "{}",
                file.display()
            );
        }
    }
    // The meshes read from the embedded buffer are the file's.
    let (pa, pb) = (
        relief::surface::load_gltf(&files).unwrap(),
        relief::surface::load_gltf(&embedded).unwrap(),
    );
    assert_eq!(pa.len(), pb.len());
    for (p, q) in pa.iter().zip(&pb) {
        assert_eq!(
            (&p.mesh, p.transform, &p.base_color),
            (&q.mesh, q.transform, &q.base_color)
        );
    }
    assert!(load_scene(&rb.scene).is_ok());
}

#[test]
fn bad_data_uris_are_errors_naming_the_object_and_position() {
    let err = import_error("data-uri-bad-char", &[], |j| {
        j["images"][2]["uri"] = json!("data:image/png;base64,iVBO*w0K");
    });
    assert!(
        err.contains("baseColorTexture (texture 2), image 2: data: URI has '*' at character 26"),
        "{err}"
    );
    let err = import_error("data-uri-media", &[], |j| {
        j["images"][1]["uri"] = json!("data:image/gif;base64,R0lGODlh");
    });
    assert!(
        err.contains(
            "normalTexture (texture 1), image 1: data: URI has media type image/gif; expected image/png or image/jpeg"
        ),
        "{err}"
    );
    let err = import_error("data-uri-buffer", &[], |j| {
        j["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,AAAA$AAA");
    });
    assert!(err.contains("buffer 0"), "{err}");
    assert!(err.contains("'$' at character 41"), "{err}");
    let err = import_error("data-uri-buffer-short", &[], |j| {
        j["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,AAAA");
    });
    assert!(
        err.contains("byteLength 164400 but its data: URI holds only 3 bytes"),
        "{err}"
    );
}
