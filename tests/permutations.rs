//! Every structural permutation of `relief::plan::permutations` plans, composes and validates,
//! and the permutation key is exact: equal keys give byte-identical modules, different keys
//! different ones.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;
use std::time::Instant;

use relief::material::Silhouette;
use relief::plan::Key;

/// Key -> (WGSL, who first had it), and WGSL -> key: both directions of "the key is exact".
#[derive(Default)]
struct KeyIndex {
    by_key: HashMap<Key, (String, String)>,
    by_wgsl: HashMap<String, (Key, String)>,
    problems: Vec<String>,
}

impl KeyIndex {
    fn add(&mut self, compiled: &relief::Compiled, who: &str) {
        let key = compiled.key().clone();
        match self.by_key.get(&key) {
            Some((wgsl, first)) if *wgsl != compiled.wgsl => self
                .problems
                .push(format!("key {key} gives two different modules: {first} and {who}")),
            Some(_) => {}
            None => {
                self.by_key
                    .insert(key.clone(), (compiled.wgsl.clone(), who.to_string()));
            }
        }
        match self.by_wgsl.get(&compiled.wgsl) {
            Some((other, first)) if *other != key => self
                .problems
                .push(format!("one module has two keys: {other} ({first}) and {key} ({who})")),
            Some(_) => {}
            None => {
                self.by_wgsl.insert(compiled.wgsl.clone(), (key, who.to_string()));
            }
        }
    }

    fn check(&self) {
        assert!(
            self.problems.is_empty(),
            "{} key problems:\n{}",
            self.problems.len(),
            self.problems.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
        );
    }
}

#[test]
fn every_structural_permutation_compiles() {
    let start = Instant::now();
    let enumeration = relief::plan::permutations::enumerate();
    assert!(
        !enumeration.rejected.is_empty(),
        "the enumeration must exercise the rules that reject by design"
    );
    let permutations = relief::all_structural_permutations();
    assert_eq!(permutations.len(), enumeration.accepted.len());
    let mut keys = BTreeSet::new();
    let mut index = KeyIndex::default();
    let mut failures = Vec::new();
    for (description, checked, needs) in &permutations {
        match relief::compile_checked(checked, *needs, "permutation.ron") {
            Ok(compiled) => {
                index.add(&compiled, description);
                keys.insert(compiled.key().to_string());
                // The extras exist in the validated module exactly where the key asks for them
                // (naga's output: a module without depth offset never writes depth, so the
                // early depth test stays on).
                let key = compiled.key();
                for (wanted, needle) in [
                    (key.shadows.is_some(), "fn light_visibility("),
                    (key.depth_offset, "@builtin(frag_depth)"),
                    (key.silhouette.is_some(), "discard;"),
                    // Curved silhouettes: the curvature attribute and varying, nowhere else.
                    (key.silhouette == Some(Silhouette::Curved), "curvature"),
                    // A module without a tone map has none of its code.
                    (key.tone_map.is_some(), "fn tone_map_"),
                    (
                        key.tone_map == Some(relief::material::ToneMap::PbrNeutral),
                        "fn tone_map_pbr_neutral(",
                    ),
                    (
                        key.tone_map == Some(relief::material::ToneMap::Aces),
                        "fn tone_map_aces(",
                    ),
                    // Heights get a sampler of their own (no anisotropy) exactly where shading
                    // reads of other images share the module; elsewhere there is one sampler
                    // (GLSL combines each image with one sampler).
                    (
                        matches!(key.height, Some(relief::plan::HeightRead::Texture { slot, .. }) if key.roles(slot).len() == 1)
                            && (key.albedo.is_some()
                                || key.metallic_roughness.is_some()
                                || key.occlusion.is_some()
                                || key.emissive.is_some()
                                || matches!(
                                    key.normal,
                                    relief::plan::NormalSource::Map { .. } | relief::plan::NormalSource::Offset { .. }
                                )),
                        "var s_height: sampler;",
                    ),
                    // The distance fade: its level, its blend and its layer halving.
                    (key.fade, "fn faded_search_uv("),
                    (key.fade, "fade_level"),
                ] {
                    if wanted != compiled.wgsl.contains(needle) {
                        failures.push(format!("{description}: key {key} but `{needle}` present: {}", !wanted));
                    }
                }
                // The vertex layout an engine builds: location 4 and the longer stride only there.
                let curved = key.silhouette == Some(Silhouette::Curved);
                let location_4 = compiled.layout.vertex_attributes.iter().any(|a| a.location == 4);
                let long_stride = compiled.layout.vertex_stride != 48;
                if curved != location_4 || curved != long_stride {
                    failures.push(format!(
                        "{description}: key {key} but vertex location 4 {location_4}, stride {}",
                        compiled.layout.vertex_stride
                    ));
                }
            }
            Err(error) => failures.push(format!("{description}: {error}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} permutations failed:\n{}",
        failures.len(),
        permutations.len(),
        failures.join("\n")
    );
    // The materials shipped in materials/ (every folder) under each kind of scene join the index.
    for path in material_files(Path::new("materials")) {
        for needs in [
            relief::SceneNeeds::default(),
            relief::SceneNeeds {
                lights: 3,
                reflections: false,
            },
            relief::SceneNeeds {
                lights: 2,
                reflections: true,
            },
        ] {
            if let Ok(compiled) = relief::compile_file(&path, needs) {
                index.add(&compiled, &format!("{}/{needs:?}", path.display()));
            }
        }
    }
    index.check();
    // Every axis must reach the plan: far fewer keys than permutations would mean a lost axis.
    for needle in [
        "-os-rg-gd",
        "-ws",
        ".hconst",
        "-depth",
        ".lt",
        ".lw3",
        ".refl",
        ".dbg-uv",
        ".dbg-normal",
        ".dbg-samples",
        "relief-",
        "offset.",
        ".nmap@0-ts",
        ".sh8.",
        ".sh8-soft",
        ".zoff",
        ".clip",
        "dbg-uv.zoff",
        ".tm-neutral",
        ".tm-aces",
        ".pbr.tm-aces",
    ] {
        assert!(
            keys.iter().any(|k| k.contains(needle)),
            "no permutation key contains {needle}"
        );
    }
    println!(
        "covered {} permutations ({} distinct keys), {} rejected by design, in {:.1?}",
        permutations.len(),
        keys.len(),
        enumeration.rejected.len(),
        start.elapsed()
    );
}

fn material_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).expect("materials/ exists") {
        let path = entry.expect("a readable entry").path();
        if path.is_dir() {
            files.extend(material_files(&path));
        } else if path.extension().is_some_and(|e| e == "ron") {
            files.push(path);
        }
    }
    files.sort();
    files
}

/// The regression of issue 10: a parallax material whose normal map is the image that holds its
/// heights, and the same material whose normal map is the albedo image, once shared one key
/// (`Plan::key` left out the normal map's slot) although their modules read different textures,
/// so a scene built one module for both and an engine read one object's normals from the wrong
/// image.
#[test]
fn the_normal_map_slot_is_part_of_the_key() {
    let material = |normal_texture: &str| {
        format!(
            r#"(
    mode: Parallax,
    textures: {{
        "x": Procedural(pattern: Bricks, output: Normal),
        "y": Procedural(pattern: Bricks, output: Albedo),
    }},
    albedo: "x",
    height: (source: Texture(texture: "y", channel: A)),
    normal_map: (texture: "{normal_texture}"),
)"#
        )
    };
    let compile = |text: &str| {
        relief::compile_str(text, "pair.ron", Path::new("."), relief::SceneNeeds::default()).expect("compiles")
    };
    let from_y = compile(&material("y"));
    let from_x = compile(&material("x"));
    assert_ne!(from_y.key(), from_x.key());
    assert_ne!(from_y.wgsl, from_x.wgsl);
    assert_eq!(from_y.key().to_string(), "parallax.nmap@1-ts.h1a.a0.tex2.lt1");
    assert_eq!(from_x.key().to_string(), "parallax.nmap@0-ts.h1a.a0.tex2.lt1");
    // Which image each role reads is in the key, and the composed text agrees.
    for (compiled, normal_variable) in [(&from_y, "t_height"), (&from_x, "t_albedo")] {
        assert!(
            compiled.composed.contains(&format!(
                "textureSampleGrad({normal_variable}, s_material, uv, uv_ddx, uv_ddy);\n"
            )),
            "{}: the normal map is not read from {normal_variable}",
            compiled.key()
        );
    }

    // A scene with both objects builds two modules, one per object.
    let scene = format!(
        r#"(
    camera: (position: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0), fov: 45.0),
    objects: [
        (name: "a", mesh: "quad", material: "a.ron"),
        (name: "b", mesh: "quad", material: "b.ron"),
    ],
    lights: [Directional(name: "sun", direction: (0.0, 0.0, -1.0))],
)"#
    );
    let dir = std::env::temp_dir().join(format!("relief-key-pair-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("a.ron"), material("y")).unwrap();
    std::fs::write(dir.join("b.ron"), material("x")).unwrap();
    std::fs::write(dir.join("pair.scene.ron"), scene).unwrap();
    let loaded = relief::scene::load_scene(&dir.join("pair.scene.ron")).expect("the scene loads");
    let plan = relief::scene::plan_scene(&loaded).expect("the scene plans");
    assert_eq!(plan.permutations.len(), 2, "one module per distinct key");
    assert_ne!(plan.objects[0].permutation, plan.objects[1].permutation);
    let _ = std::fs::remove_dir_all(&dir);
}
