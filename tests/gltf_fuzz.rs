//! Structural glTF fuzzing: mutations of the Khronos test models' JSON, binary buffer and GLB container must load or fail with an error, never panic.
//!
//! Each case applies one to three mutations (numbers set to boundary values, keys deleted,
//! strings swapped for hostile URIs, node cycles, sparse accessors, modes, component and element
//! types, strides, required extensions, truncated or corrupted buffers, GLB headers) to one of
//! the two models, writes it to a scratch directory and loads it with `load_gltf`; a primitive
//! that loads must also get tangents or a `TangentError`. 5000 cases took 19 s in the debug
//! test profile on this shared 2-core machine (load average ~9). Deterministic (fixed seeds): a panic
//! prints the case and writes it to `target/gltf-fuzz-failures/`, and such files are kept in
//! `tests/regressions/gltf/` (each loaded by `regressions_load_or_fail_cleanly`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use relief::surface::{TangentMethod, ensure_tangents, load_gltf};
use serde_json::{Value, json};

const CASES: usize = 5000;

const MODELS: [(&str, &str); 2] = [
    ("NormalTangentTest", "NormalTangentTest0.bin"),
    ("NormalTangentMirrorTest", "NormalTangentMirrorTest.bin"),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// xorshift64: the same cases every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn pick(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.pick(one_in) == 0
    }
}

/// Paths (object keys / array indices) to every leaf satisfying `want`.
fn leaves(v: &Value, want: &dyn Fn(&Value) -> bool, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                path.push(json!(k));
                leaves(c, want, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                path.push(json!(i));
                leaves(c, want, path, out);
                path.pop();
            }
        }
        _ if want(v) => out.push(path.clone()),
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match k {
        Value::String(k) => &mut v[k.as_str()],
        k => &mut v[k.as_u64().unwrap() as usize],
    })
}

fn len(v: &Value, key: &str) -> usize {
    v[key].as_array().map_or(0, Vec::len)
}

const NUMBERS: [f64; 18] = [
    0.0,
    1.0,
    -1.0,
    2.0,
    3.0,
    4.0,
    7.0,
    255.0,
    256.0,
    65535.0,
    2147483648.0,
    4294967295.0,
    4294967296.0,
    9007199254740992.0,
    1e300,
    1.5,
    -4096.0,
    252.0,
];

const STRINGS: [&str; 10] = [
    "",
    "../NormalTangentTest0.bin",
    "/etc/passwd",
    "http://example.com/a.bin",
    "file:///etc/passwd",
    "data:application/octet-stream;base64,AAAA",
    "data:application/octet-stream;base64,!!!",
    "missing.bin",
    "%zz%",
    "C:\\a.bin",
];

const PRIMITIVE: &str = "/meshes/0/primitives/0";

/// Sets `key` in the object at JSON pointer `parent`, where there is one (earlier mutations may
/// have deleted it).
fn set(doc: &mut Value, parent: &str, key: &str, value: Value) {
    if let Some(Value::Object(m)) = doc.pointer_mut(parent) {
        m.insert(key.into(), value);
    }
}

/// One JSON mutation.
fn mutate_json(doc: &mut Value, rng: &mut Rng) {
    match rng.pick(12) {
        0 | 1 | 2 => {
            let mut out = Vec::new();
            leaves(doc, &|v| v.is_number(), &mut Vec::new(), &mut out);
            if out.is_empty() {
                return;
            }
            let path = &out[rng.pick(out.len())];
            let leaf = at(doc, path);
            let old = leaf.as_f64().unwrap_or(0.0);
            *leaf = match rng.pick(4) {
                0 => json!(old + 1.0),
                1 => json!(old - 1.0),
                2 => json!((old * 2.0).round()),
                _ => json!(NUMBERS[rng.pick(NUMBERS.len())]),
            };
            // Integers stay integers where the value is integral.
            if let Some(f) = leaf.as_f64()
                && f.fract() == 0.0
                && f.abs() < 1.8e19
            {
                *leaf = if f < 0.0 { json!(f as i64) } else { json!(f as u64) };
            }
        }
        3 => {
            // Delete a key somewhere.
            let mut out = Vec::new();
            leaves(doc, &|_| true, &mut Vec::new(), &mut out);
            if let Some(path) = out.get(rng.pick(out.len())) {
                let cut = 1 + rng.pick(path.len());
                let (parent, key) = (&path[..cut - 1], &path[cut - 1]);
                match (at(doc, parent), key) {
                    (Value::Object(m), Value::String(k)) => {
                        m.remove(k);
                    }
                    (Value::Array(a), k) => {
                        a.remove(k.as_u64().unwrap() as usize);
                    }
                    _ => {}
                }
            }
        }
        4 => {
            let mut out = Vec::new();
            leaves(doc, &|v| v.is_string(), &mut Vec::new(), &mut out);
            if let Some(path) = out.get(rng.pick(out.len())) {
                *at(doc, path) = json!(STRINGS[rng.pick(STRINGS.len())]);
            }
        }
        5 => {
            // Node hierarchy: a child pointing anywhere (itself, an ancestor, a scene root).
            let nodes = len(doc, "nodes");
            if nodes > 0 {
                let (a, b) = (rng.pick(nodes), rng.pick(nodes));
                set(doc, &format!("/nodes/{a}"), "children", json!([b]));
                if rng.chance(2) {
                    set(doc, "/scenes/0", "nodes", json!([a, b]));
                }
                if rng.chance(3)
                    && let Some(Value::Array(list)) = doc.pointer_mut("/nodes")
                {
                    // A long chain: deep but legal.
                    let base = list.len();
                    for k in 0..2000 {
                        list.push(json!({"children": [base + k + 1]}));
                    }
                    list.push(json!({"mesh": 0}));
                    set(doc, "/scenes/0", "nodes", json!([base]));
                }
            }
        }
        6 => {
            // A sparse accessor with arbitrary parts.
            let (accessors, views) = (len(doc, "accessors"), len(doc, "bufferViews"));
            if accessors > 0 && views > 0 {
                let a = rng.pick(accessors);
                let count = [1u64, 2, 3, 100, 5000, 1 << 30][rng.pick(6)];
                let index_offset = [0u64, 2, 4, 1 << 20][rng.pick(4)];
                let index_type = [5121u64, 5123, 5125, 5126][rng.pick(4)];
                let value_offset = [0u64, 4, 12][rng.pick(3)];
                let (index_view, value_view) = (rng.pick(views), rng.pick(views));
                let sparse = json!({
                    "count": count,
                    "indices": {"bufferView": index_view, "byteOffset": index_offset, "componentType": index_type},
                    "values": {"bufferView": value_view, "byteOffset": value_offset},
                });
                set(doc, &format!("/accessors/{a}"), "sparse", sparse);
                if rng.chance(2)
                    && let Some(Value::Object(m)) = doc.pointer_mut(&format!("/accessors/{a}"))
                {
                    m.remove("bufferView");
                }
            }
        }
        7 => {
            if len(doc, "meshes") > 0 {
                set(doc, PRIMITIVE, "mode", json!(rng.pick(8)));
            }
        }
        8 => {
            let accessors = len(doc, "accessors");
            if accessors > 0 {
                let a = rng.pick(accessors);
                let accessor = format!("/accessors/{a}");
                if rng.chance(2) {
                    let ty = [5120u64, 5121, 5122, 5123, 5125, 5126, 5124, 0][rng.pick(8)];
                    set(doc, &accessor, "componentType", json!(ty));
                } else {
                    let ty = ["SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT4", "FOO"][rng.pick(7)];
                    set(doc, &accessor, "type", json!(ty));
                }
                if rng.chance(3) {
                    set(doc, &accessor, "normalized", json!(true));
                }
            }
        }
        9 => {
            let views = len(doc, "bufferViews");
            if views > 0 {
                let stride = [0u64, 1, 4, 6, 8, 12, 16, 252, 256][rng.pick(9)];
                set(
                    doc,
                    &format!("/bufferViews/{}", rng.pick(views)),
                    "byteStride",
                    json!(stride),
                );
            }
        }
        10 => {
            let ext = [
                "KHR_mesh_quantization",
                "EXT_meshopt_compression",
                "KHR_texture_transform",
            ][rng.pick(3)];
            doc["extensionsRequired"] = json!([ext]);
        }
        _ => {
            // Attributes pointing at other accessors (wrong types, counts).
            let accessors = len(doc, "accessors");
            if len(doc, "meshes") > 0 && accessors > 0 {
                let attr = ["POSITION", "NORMAL", "TEXCOORD_0", "TANGENT"][rng.pick(4)];
                set(
                    doc,
                    &format!("{PRIMITIVE}/attributes"),
                    attr,
                    json!(rng.pick(accessors + 1)),
                );
                if rng.chance(2) {
                    set(doc, PRIMITIVE, "indices", json!(rng.pick(accessors + 1)));
                }
            }
        }
    }
}

/// One binary mutation of the buffer: truncation, random bytes, or a NaN/huge float.
fn mutate_bin(bin: &mut Vec<u8>, rng: &mut Rng) {
    match rng.pick(3) {
        0 => bin.truncate(rng.pick(bin.len())),
        1 => {
            for _ in 0..1 + rng.pick(16) {
                let i = rng.pick(bin.len());
                bin[i] = rng.next() as u8;
            }
        }
        _ => {
            let i = rng.pick(bin.len() / 4) * 4;
            let v = [f32::NAN, f32::INFINITY, 1e38, -0.0][rng.pick(4)];
            bin[i..i + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
}

/// A GLB: JSON chunk (padded with spaces) and BIN chunk (padded with zeros).
fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Loads a file, and tangents for whatever loads; a panic is the failure.
fn load_without_panic(path: &Path) -> Result<bool, String> {
    catch_unwind(AssertUnwindSafe(|| match load_gltf(path) {
        Ok(prims) => {
            for p in prims {
                // Lengyel, the fast generator: the input checks are shared by both methods.
                let _ = ensure_tangents(p.mesh, Some(TangentMethod::Lengyel));
            }
            true
        }
        Err(e) => {
            // Errors name the file and say something.
            let text = e.to_string();
            assert!(text.contains("glTF") && text.len() > 20, "vague error: {text}");
            false
        }
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}

/// Tiny stand-ins for the models' textures, so each case decodes 2x2 PNGs, not 1024x1024 ones.
fn write_textures(dir: &Path, doc: &Value) {
    for image in doc["images"].as_array().into_iter().flatten() {
        if let Some(uri) = image["uri"].as_str() {
            image::RgbaImage::from_pixel(2, 2, image::Rgba([128, 128, 255, 255]))
                .save(dir.join(uri))
                .unwrap();
        }
    }
}

#[test]
fn mutated_models_load_or_fail_cleanly() {
    let dir = std::env::temp_dir().join(format!("relief-gltf-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let failures = root().join("target/gltf-fuzz-failures");
    let models: Vec<(Value, Vec<u8>, &str)> = MODELS
        .iter()
        .map(|(model, bin)| {
            let base = root().join(format!("tests/assets/gltf/{model}/glTF"));
            let doc: Value =
                serde_json::from_slice(&std::fs::read(base.join(format!("{model}.gltf"))).unwrap()).unwrap();
            let data = std::fs::read(base.join(bin)).unwrap();
            std::fs::write(dir.join(bin), &data).unwrap();
            write_textures(&dir, &doc);
            (doc, data, *bin)
        })
        .collect();
    // The unmutated models load: the fuzzer starts from valid files.
    for ((model, _), (doc, data, _)) in MODELS.iter().zip(&models) {
        std::fs::write(dir.join("valid.gltf"), serde_json::to_vec(doc).unwrap()).unwrap();
        assert_eq!(load_without_panic(&dir.join("valid.gltf")), Ok(true), "{model}");
        let mut embedded = doc.clone();
        embedded["buffers"][0].as_object_mut().unwrap().remove("uri");
        std::fs::write(dir.join("valid.glb"), glb(&embedded, data)).unwrap();
        assert_eq!(load_without_panic(&dir.join("valid.glb")), Ok(true), "{model} as .glb");
    }
    let start = std::time::Instant::now();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut loaded, mut rejected) = (0usize, 0usize);
    for case in 0..CASES {
        let (doc, data, bin_name) = &models[case % models.len()];
        let mut doc = doc.clone();
        let as_glb = rng.chance(3);
        if as_glb {
            doc["buffers"][0].as_object_mut().unwrap().remove("uri");
        }
        let mut bin = None;
        for _ in 0..1 + rng.pick(3) {
            if rng.chance(5) {
                mutate_bin(bin.get_or_insert_with(|| data.clone()), &mut rng);
            } else {
                mutate_json(&mut doc, &mut rng);
            }
        }
        let path = if as_glb {
            let mut bytes = glb(&doc, bin.as_deref().unwrap_or(data));
            if rng.chance(4) {
                // The container itself: magic, version, total and chunk lengths, chunk types.
                let i = [0usize, 4, 8, 12, 16, 20][rng.pick(6)];
                let v = [0u32, 1, 3, 0xffff_ffff, bytes.len() as u32 + 4, 0x4e4f_534a][rng.pick(6)];
                bytes[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
            if rng.chance(8) {
                bytes.truncate(rng.pick(bytes.len()));
            }
            std::fs::write(dir.join("case.glb"), bytes).unwrap();
            dir.join("case.glb")
        } else {
            if let Some(bin) = &bin {
                std::fs::write(dir.join("case.bin"), bin).unwrap();
                if doc["buffers"][0]["uri"].as_str() == Some(bin_name) {
                    doc["buffers"][0]["uri"] = json!("case.bin");
                }
            }
            std::fs::write(dir.join("case.gltf"), serde_json::to_vec(&doc).unwrap()).unwrap();
            dir.join("case.gltf")
        };
        match load_without_panic(&path) {
            Ok(true) => loaded += 1,
            Ok(false) => rejected += 1,
            Err(message) => {
                std::fs::create_dir_all(&failures).unwrap();
                let ext = path.extension().unwrap().to_str().unwrap();
                let kept = failures.join(format!("case{case}.{ext}"));
                std::fs::copy(&path, &kept).unwrap();
                if let Some(bin) = &bin {
                    std::fs::write(failures.join("case.bin"), bin).unwrap();
                }
                panic!("case {case} panicked: {message}; input kept at {}", kept.display());
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    eprintln!(
        "{CASES} cases in {:.1} s: {loaded} loaded, {rejected} rejected",
        start.elapsed().as_secs_f64()
    );
    // Both outcomes must be exercised, or the mutations are not reaching the checks.
    assert!(
        loaded > CASES / 20 && rejected > CASES / 4,
        "loaded {loaded}, rejected {rejected}"
    );
}

#[test]
fn regressions_load_or_fail_cleanly() {
    let dir = root().join("tests/regressions/gltf");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gltf" || e == "glb"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for path in files {
        // `valid_*` is the control the others were derived from: it loads.
        let valid = path.file_name().unwrap().to_str().unwrap().starts_with("valid_");
        assert_eq!(load_without_panic(&path), Ok(valid), "{}", path.display());
    }
}
