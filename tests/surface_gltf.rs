//! Real data: the Khronos NormalTangentTest and NormalTangentMirrorTest models (tests/assets/gltf, CC-BY 4.0).

use std::path::PathBuf;

use glam::Vec4;
use relief::surface::{GltfPrimitive, Mesh, TangentMethod, generate_tangents, load_gltf};

fn asset(model: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/assets/gltf/{model}/glTF/{model}.gltf"))
}

/// Loads a model and checks what every primitive must have.
fn check_load(model: &str) -> Vec<GltfPrimitive> {
    let prims = load_gltf(&asset(model)).unwrap_or_else(|e| panic!("{e}"));
    assert!(!prims.is_empty(), "{model}: no primitives");
    for p in &prims {
        let m = &p.mesh;
        assert!(!m.indices.is_empty() && m.indices.len() % 3 == 0, "{}", p.name);
        assert_eq!(m.normals.len(), m.positions.len());
        assert_eq!(m.uvs.len(), m.positions.len());
        assert!(p.base_color.is_some(), "{}: base colour texture", p.name);
        assert!(p.normal_map.is_some(), "{}: normal map", p.name);
    }
    prims
}

/// Agreement of generated tangents with the supplied ones: for each original vertex, the
/// output copy (original index or split copy) that the same triangles use. Returns (fraction
/// within 1e-3 with equal w, worst max-abs xyz difference, worst vertex).
fn agreement(mesh: &Mesh, method: TangentMethod) -> (f64, f32, usize) {
    let supplied = mesh.tangents.as_ref().expect("model supplies tangents");
    let out = generate_tangents(mesh, method).unwrap();
    let generated = out.mesh.tangents.as_ref().unwrap();
    // Each corner maps an original vertex to the output vertex its triangle uses.
    let mut worst = (0.0f32, 0usize);
    let mut good = 0usize;
    let mut total = 0usize;
    let mut seen = vec![false; out.mesh.positions.len()];
    for (orig, new) in mesh.indices.iter().zip(&out.mesh.indices) {
        let (o, g) = (*orig as usize, *new as usize);
        if std::mem::replace(&mut seen[g], true) {
            continue;
        }
        let (s, t): (Vec4, Vec4) = (supplied[o], generated[g]);
        let diff = (s.truncate() - t.truncate()).abs().max_element();
        let ok = diff <= 1e-3 && s.w.signum() == t.w.signum();
        let score = if s.w.signum() == t.w.signum() {
            diff
        } else {
            f32::INFINITY
        };
        if score > worst.0 {
            worst = (score, o);
        }
        good += ok as usize;
        total += 1;
    }
    (good as f64 / total as f64, worst.0, worst.1)
}

#[test]
fn normal_tangent_test_loads_and_gets_sound_tangents() {
    let prims = check_load("NormalTangentTest");
    for p in &prims {
        assert!(
            p.mesh.tangents.is_none(),
            "NormalTangentTest carries no TANGENT attribute"
        );
        for method in [TangentMethod::Lengyel, TangentMethod::MikkTSpace] {
            let out = generate_tangents(&p.mesh, method).unwrap();
            let m = &out.mesh;
            for (i, (t, n)) in m.tangents.as_ref().unwrap().iter().zip(&m.normals).enumerate() {
                let n = n.normalize();
                assert!(
                    t.is_finite() && (t.truncate().length() - 1.0).abs() < 1e-5,
                    "{method:?} vertex {i}: {t}"
                );
                assert!(
                    t.truncate().dot(n).abs() < 1e-5 && t.w.abs() == 1.0,
                    "{method:?} vertex {i}: {t}"
                );
            }
        }
    }
}

#[test]
fn mirror_test_mikktspace_reproduces_supplied_tangents() {
    let prims = check_load("NormalTangentMirrorTest");
    for p in &prims {
        let (fraction, worst, vertex) = agreement(&p.mesh, TangentMethod::MikkTSpace);
        println!(
            "{}: MikkTSpace vs supplied: {:.4} of {} vertices within 1e-3 (equal w); worst vertex {vertex}: {worst:e}",
            p.name,
            fraction,
            p.mesh.positions.len()
        );
        let (fraction_l, worst_l, vertex_l) = agreement(&p.mesh, TangentMethod::Lengyel);
        println!(
            "{}: Lengyel vs supplied: {fraction_l:.4} within 1e-3; worst vertex {vertex_l}: {worst_l:e}",
            p.name
        );
        // Measured: 1.0000 (all 2770 vertices; worst 4.4e-5) when MikkTSpace is fed v' = 1 - v,
        // and 0.0000 (every w flipped) when fed v. The margin (0.995, ~14 vertices) only absorbs
        // float reordering in a future bevy_mikktspace; a convention error fails it outright.
        assert!(fraction >= 0.995, "{}: only {fraction} of vertices agree", p.name);
        assert!(worst < 1e-2, "{}: worst vertex {vertex} differs by {worst}", p.name);
        // Lengyel is a different frame (no MikkTSpace welding/angle rules); measured 0.90 within
        // 1e-3 and no w mismatch, so only require that handedness always agrees.
        assert!(
            worst_l.is_finite(),
            "{}: Lengyel disagrees on w at vertex {vertex_l}",
            p.name
        );
    }
}

/// Packs the .gltf + .bin into a .glb (JSON chunk + BIN chunk, images still external files
/// copied beside it) and checks it loads to the same meshes.
#[test]
fn glb_loads_like_the_gltf() {
    let src = asset("NormalTangentMirrorTest");
    let dir = src.parent().unwrap();
    let mut json: serde_json::Value = serde_json::from_slice(&std::fs::read(&src).unwrap()).unwrap();
    json["buffers"][0].as_object_mut().unwrap().remove("uri");
    let bin = std::fs::read(dir.join("NormalTangentMirrorTest.bin")).unwrap();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("surface_glb");
    std::fs::create_dir_all(&out).unwrap();
    for image in json["images"].as_array().unwrap() {
        let name = image["uri"].as_str().unwrap();
        std::fs::copy(dir.join(name), out.join(name)).unwrap();
    }
    let pad = |mut v: Vec<u8>, fill: u8| {
        while v.len() % 4 != 0 {
            v.push(fill);
        }
        v
    };
    let json_bytes = pad(serde_json::to_vec(&json).unwrap(), b' ');
    let bin = pad(bin, 0);
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json_bytes.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json_bytes);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    let path = out.join("mirror.glb");
    std::fs::write(&path, glb).unwrap();
    let from_glb = load_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
    let from_gltf = check_load("NormalTangentMirrorTest");
    assert_eq!(from_glb.len(), from_gltf.len());
    for (a, b) in from_glb.iter().zip(&from_gltf) {
        assert_eq!(a.mesh, b.mesh);
        assert_eq!(a.transform, b.transform);
        assert_eq!(a.normal_map, b.normal_map);
    }
}

#[test]
fn missing_gltf_is_an_error_naming_the_file() {
    let err = load_gltf(std::path::Path::new("no/such/model.gltf")).unwrap_err();
    assert!(err.to_string().contains("no/such/model.gltf"), "{err}");
}

/// Hostile files through the CLI: `relief tangents` exits 1 with a message naming the broken
/// object, for each structural regression under tests/regressions/gltf (the `valid_` control
/// succeeds).
#[test]
fn hostile_gltf_files_exit_1_naming_the_object() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/regressions/gltf");
    let expect = [
        ("node_cycle.gltf", "node 0 is its own ancestor"),
        ("node_own_child.gltf", "node 0 lists itself as a child"),
        ("node_two_parents.gltf", "node 2 is a child of both node 0 and node 1"),
        (
            "scene_root_is_child.gltf",
            "node 1 is a root of scene 0 but also a child of node 0",
        ),
        ("accessor_count_zero.gltf", "accessor 3 count is 0"),
        (
            "accessor_count_huge.gltf",
            "accessor 0 count 1099511627776 is over relief's cap",
        ),
        ("accessor_offset_huge.gltf", "accessor 0 data: 3 elements"),
        ("view_offset_overflow.gltf", "bufferView 0 bytes"),
        ("position_unsigned_byte.gltf", "accessor 0 used as POSITION"),
        ("normal_vec2.gltf", "accessor 1 used as NORMAL"),
        ("sparse_values_short.gltf", "accessor 0 sparse.values"),
        ("sparse_indices_not_increasing.gltf", "accessor 0 sparse index"),
        (
            "attribute_count_mismatch.gltf",
            "TEXCOORD_0 (accessor 2) has 2 elements but POSITION has 3",
        ),
        ("stride_too_small.gltf", "bufferViews[0].byteStride: Invalid value"),
        ("mode_triangle_strip.gltf", "mode TriangleStrip is not supported"),
        ("required_extension.gltf", "extensionsRequired"),
        (
            "buffer_uri_absolute.gltf",
            "buffer 0 URI \"/etc/passwd\" is not a relative path",
        ),
        (
            "buffer_length_huge.gltf",
            "buffer 0 byteLength 1099511627776 is over relief's cap",
        ),
        ("index_count_not_multiple_of_3.gltf", "count 2 is not a multiple of 3"),
        (
            "position_accessor_missing.gltf",
            "refers to accessor 4, but the file has 4 accessors",
        ),
        (
            "image_without_source.gltf",
            "image 0 must have exactly one of uri and bufferView",
        ),
        (
            "glb_length_below_header.glb",
            "GLB header declares a total length of 3 bytes",
        ),
    ];
    let listed = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(
        listed,
        expect.len() + 1,
        "every regression has an expected message here"
    );
    for (file, message) in expect {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
            .args(["tangents", dir.join(file).to_str().unwrap()])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{file}: {stderr}");
        assert!(stderr.contains(message), "{file}: expected {message:?} in {stderr}");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["tangents", dir.join("valid_triangle_control.gltf").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
