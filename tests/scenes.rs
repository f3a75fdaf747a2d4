//! Scenes: manifests of every `scenes/*.ron`, minimality of every module they need (asserted by
//! absence in the validated naga module and its layout), caps, error snapshots, and the size table.

use std::path::{Path, PathBuf};

use naga::{Block, Statement};
use relief::Compiled;
use relief::material::MAX_LIGHTS;
use relief::plan::{AUTO_TANGENT_SPACE_MAX_LIGHTS, HeightRead, Space};
use relief::scene::{self, MAX_OBJECTS, MAX_SCENE_BYTES, ScenePlan};

fn ron_files(dir: &str) -> Vec<PathBuf> {
    relief::material::ron_files(dir.as_ref()).unwrap_or_else(|e| panic!("{dir}: {e}"))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .expect("file stem")
        .to_string()
}

/// Plans scene text as if it were a file in `scenes/` (material paths `../materials/..`).
fn plan_text(text: &str) -> ScenePlan {
    let scene =
        scene::parse_scene(text, Path::new("scenes/inline.ron"), Path::new("scenes")).unwrap_or_else(|e| panic!("{e}"));
    scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{e}"))
}

fn plan_file(path: &Path) -> (scene::Scene, ScenePlan) {
    let scene = scene::load_scene(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let plan = scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (scene, plan)
}

fn has_loop(block: &Block) -> bool {
    block.iter().any(|s| match s {
        Statement::Loop { .. } => true,
        Statement::Block(b) => has_loop(b),
        Statement::If { accept, reject, .. } => has_loop(accept) || has_loop(reject),
        Statement::Switch { cases, .. } => cases.iter().any(|c| has_loop(&c.body)),
        _ => false,
    })
}

fn module_loops(c: &Compiled) -> bool {
    c.module.functions.iter().any(|(_, f)| has_loop(&f.body))
        || c.module.entry_points.iter().any(|e| has_loop(&e.function.body))
}

fn texture_names(c: &Compiled) -> Vec<&str> {
    c.layout.textures.iter().map(|t| t.variable.as_str()).collect()
}

fn varyings(c: &Compiled) -> Vec<String> {
    c.layout
        .varyings
        .iter()
        .map(|v| v.split(": ").nth(1).expect("location: name").to_string())
        .collect()
}

fn frame_fields(c: &Compiled) -> Vec<&str> {
    c.layout
        .uniforms
        .iter()
        .find(|u| u.variable == "frame")
        .expect("frame block")
        .fields
        .iter()
        .map(|f| f.name.as_str())
        .collect()
}

fn material_fields(c: &Compiled) -> Vec<&str> {
    c.material_block()
        .map(|b| b.fields.iter().map(|f| f.name.as_str()).collect())
        .unwrap_or_default()
}

/// Every module a scene needs has exactly what its plan asks for: each feature's code,
/// bindings, uniform fields and varyings are absent when the plan does not have it.
fn assert_minimal(key: &str, c: &Compiled) {
    let plan = &c.plan;
    let textures = texture_names(c);
    let has_height_texture = matches!(plan.key.height, Some(HeightRead::Texture { .. }));
    assert_eq!(
        textures.contains(&"t_height"),
        has_height_texture,
        "{key}: height binding"
    );
    assert_eq!(
        textures.contains(&"t_environment"),
        plan.key.reflections,
        "{key}: environment binding"
    );
    assert_eq!(
        c.wgsl.contains("reflect("),
        plan.key.reflections,
        "{key}: reflection code"
    );
    assert_eq!(
        material_fields(c).contains(&"reflectivity"),
        plan.key.reflections,
        "{key}: reflectivity field"
    );
    assert_eq!(
        textures.contains(&"t_albedo"),
        // A graph albedo reads its images through bindings named for the albedo too.
        plan.key.albedo.is_some() || plan.key.graph.as_ref().is_some_and(|g| g.albedo.is_some()),
        "{key}: albedo binding"
    );
    assert_eq!(
        c.layout.samplers.iter().any(|s| s.variable == "s_material"),
        !plan.key.slots.is_empty(),
        "{key}: material sampler"
    );
    let marches = plan.key.uv_search.samples().is_some();
    let light_loop = plan.key.lighting == Space::World && plan.key.lights > 1;
    assert_eq!(module_loops(c), marches || light_loop, "{key}: loops");
    let has_tangent = c.layout.vertex_attributes.iter().any(|a| a.name == "tangent");
    assert_eq!(has_tangent, plan.key.tangent_frame(), "{key}: tangent attribute");
    let v = varyings(c);
    assert_eq!(
        v.iter().any(|n| n == "world_tangent"),
        plan.key.tangent_frame() && plan.key.lighting == Space::World,
        "{key}: tangent varying"
    );
    let light_ts = v.iter().filter(|n| n.starts_with("light_ts_")).count() as u32;
    assert_eq!(
        light_ts,
        if plan.key.lighting == Space::Tangent {
            plan.key.lights
        } else {
            0
        },
        "{key}: light varyings"
    );
    let frame = frame_fields(c);
    assert_eq!(
        frame.iter().any(|f| f.starts_with("lights[")),
        plan.key.lights > 1,
        "{key}: light array"
    );
    assert_eq!(
        frame.iter().any(|f| f.starts_with("light.")),
        plan.key.lights == 1,
        "{key}: single light"
    );
    assert_eq!(
        c.wgsl.contains("fn tone_map_"),
        plan.key.tone_map.is_some(),
        "{key}: tone-map code"
    );
    // Every surviving material field is a planned parameter: nothing unplanned is bound.
    for field in material_fields(c) {
        assert!(
            plan.key.params().iter().any(|p| p.name() == field),
            "{key}: unplanned material field {field}"
        );
    }
}

#[test]
fn every_scene_manifest_and_minimal_modules() {
    let files = ron_files("scenes");
    assert!(files.len() >= 3, "expected the example scenes");
    for path in files {
        let (scene, plan) = plan_file(&path);
        for (key, compiled) in &plan.permutations {
            assert_eq!(key, compiled.key());
            assert_minimal(&key.to_string(), compiled);
        }
        for object in &plan.objects {
            let (_, compiled) = &plan.permutations[object.permutation];
            let size = compiled.material_block().map_or(0, |b| b.size as usize);
            assert_eq!(
                object.params_bytes.len(),
                size,
                "{}: params bytes fill the block",
                object.name
            );
        }
        let manifest = relief::scene::manifest_text(&scene, &plan, "ron").expect("manifest");
        insta::with_settings!({snapshot_path => "../snapshots/scenes", prepend_module_to_snapshot => false}, {
            insta::assert_snapshot!(stem(&path), manifest);
        });
    }
}

#[test]
fn bad_scenes_report_positions() {
    let files = ron_files("tests/bad_scenes");
    assert!(!files.is_empty());
    for path in files {
        let error = match scene::load_scene(&path) {
            Ok(scene) => match scene::plan_scene(&scene) {
                Ok(_) => panic!("{} should fail", path.display()),
                Err(e) => e,
            },
            Err(e) => e,
        };
        let text = relief::material::report(&error);
        assert!(text.contains(&format!("{}:", path.display())), "{text}");
        assert!(text.contains("help:"), "{text}");
        insta::with_settings!({snapshot_path => "../snapshots/scenes/errors", prepend_module_to_snapshot => false}, {
            insta::assert_snapshot!(stem(&path), text);
        });
    }
}

const WALL: &str = r#"(
    camera: (position: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0)),
    objects: [ (name: "wall", mesh: "quad", material: "../materials/normal_map.ron" OVERRIDES) ],
    lights: [ LIGHTS ],
    EFFECTS
)"#;

fn wall(lights: usize, overrides: &str, effects: &str) -> String {
    let lights: Vec<String> = (0..lights)
        .map(|i| format!("Point(name: \"l{i}\", position: ({i}.0, 1.0, 2.0))"))
        .collect();
    WALL.replace("OVERRIDES", overrides)
        .replace("LIGHTS", &lights.join(", "))
        .replace("EFFECTS", effects)
}

#[test]
fn normal_map_only_module_has_no_height_and_no_loop() {
    let (_, plan) = plan_file(Path::new("scenes/wall.ron"));
    assert_eq!(plan.permutations.len(), 1);
    let (_, c) = &plan.permutations[0];
    assert!(!texture_names(c).contains(&"t_height"));
    assert!(!module_loops(c));
    assert!(!c.wgsl.contains("loop"), "{}", c.wgsl);
    assert!(!c.wgsl.contains("height"));
    assert!(!material_fields(c).iter().any(|f| f.starts_with("height")));
}

#[test]
fn one_light_scene_has_no_light_array() {
    let plan = plan_text(&wall(1, "", ""));
    let (_, c) = &plan.permutations[0];
    assert!(frame_fields(c).contains(&"light.position"));
    assert!(!frame_fields(c).iter().any(|f| f.starts_with("lights[")));
    assert!(!c.wgsl.contains("LIGHT_COUNT") && !c.wgsl.contains("array<Light"));
    // The same material under two lights does get an array: the check above can fail.
    let plan = plan_text(&wall(2, "", ""));
    assert!(
        frame_fields(&plan.permutations[0].1)
            .iter()
            .any(|f| f.starts_with("lights[1]"))
    );
}

#[test]
fn runtime_values_reuse_the_permutation() {
    let (_, plan) = plan_file(Path::new("scenes/runtime_variants.ron"));
    assert_eq!(plan.permutations.len(), 1);
    assert_eq!(plan.objects.len(), 5);
    let bytes: Vec<&Vec<u8>> = plan.objects.iter().map(|o| &o.params_bytes).collect();
    for (i, a) in bytes.iter().enumerate() {
        for b in &bytes[i + 1..] {
            assert_ne!(a, b, "every object differs in its uniforms");
        }
    }
    let plain = plan_text(&wall(1, "", ""));
    let tinted = plan_text(&wall(
        1,
        ", overrides: (base_color: (0.2, 0.4, 0.6), shininess: 8.0, specular: 0.9)",
        "",
    ));
    assert_eq!(plain.permutations[0].0, tinted.permutations[0].0);
    assert_eq!(plain.permutations[0].1.wgsl, tinted.permutations[0].1.wgsl);
    let block = tinted.permutations[0]
        .1
        .material_block()
        .expect("lit modules read the material");
    let field = block.field("shininess").expect("shininess");
    let at = field.offset as usize;
    let shininess = f32::from_le_bytes(tinted.objects[0].params_bytes[at..at + 4].try_into().expect("4 bytes"));
    assert_eq!(shininess, 8.0);
    assert_ne!(plain.objects[0].params_bytes, tinted.objects[0].params_bytes);
}

#[test]
fn reflections_switch_auto_to_world_space() {
    let without = plan_text(&wall(1, "", ""));
    let with = plan_text(&wall(1, "", "effects: (reflections: true, environment: Sky(Day)),"));
    assert_eq!(without.permutations[0].1.plan.key.lighting, Space::Tangent);
    let c = &with.permutations[0].1;
    assert_eq!(c.plan.key.lighting, Space::World);
    assert!(c.key().to_string().ends_with(".lw1.refl"), "{}", c.key());
    assert!(texture_names(c).contains(&"t_environment"));
    assert!(!texture_names(&without.permutations[0].1).contains(&"t_environment"));
}

#[test]
fn more_lights_than_the_auto_limit_go_to_world_space() {
    for lights in 1..=AUTO_TANGENT_SPACE_MAX_LIGHTS as usize + 1 {
        let plan = plan_text(&wall(lights, "", ""));
        let c = &plan.permutations[0].1;
        let expected = if lights as u32 > AUTO_TANGENT_SPACE_MAX_LIGHTS {
            Space::World
        } else {
            Space::Tangent
        };
        assert_eq!(c.plan.key.lighting, expected, "{lights} lights");
        let light_varyings = varyings(c).iter().filter(|v| v.starts_with("light_ts_")).count();
        assert_eq!(light_varyings, if expected == Space::Tangent { lights } else { 0 });
    }
}

#[test]
fn unused_features_cost_no_varying() {
    // Tangent-space normal map, one light: uv, the view and one light vector, nothing else.
    let plan = plan_text(&wall(1, "", ""));
    assert_eq!(varyings(&plan.permutations[0].1), ["uv", "view_ts", "light_ts_0"]);
    // A geometric normal needs no tangent frame: world space, and no tangent attribute at all.
    let text = wall(1, "", "").replace("normal_map.ron", "texture_only.ron");
    let c = &plan_text(&text).permutations[0].1;
    assert_eq!(varyings(c), ["uv", "world_position", "world_normal"]);
    assert!(c.layout.vertex_attributes.iter().all(|a| a.name != "tangent"));
    // A debug uv view of a plain normal map reads nothing but the uv.
    let c = &plan_text(&wall(3, "", "effects: (debug: Uv),")).permutations[0].1;
    assert_eq!(varyings(c), ["uv"]);
    assert!(c.layout.textures.is_empty());
    assert!(c.layout.vertex_attributes.iter().all(|a| a.name != "tangent"));
}

#[test]
fn debug_effect_renders_every_object_unlit() {
    let (_, plan) = plan_file(Path::new("scenes/debug_normals.ron"));
    for (key, c) in &plan.permutations {
        assert!(key.to_string().ends_with(".dbg-normal"), "{key}");
        assert!(!frame_fields(c).iter().any(|f| f.starts_with("light")), "{key}");
        assert!(!texture_names(c).contains(&"t_albedo"), "{key}");
    }
    // Debug sample counts on a material without heights compile (no fetch counter to read).
    let plan = plan_text(&wall(1, "", "effects: (debug: Samples),"));
    assert!(!texture_names(&plan.permutations[0].1).contains(&"t_height"));
}

#[test]
fn tone_map_effect_replaces_every_lit_objects_own() {
    // The wall's material has no tone map; the scene's applies to it.
    let plan = plan_text(&wall(1, "", "effects: (tone_map: Some(Aces)),"));
    let key = plan.permutations[0].0.to_string();
    assert!(key.ends_with(".tm-aces"), "{key}");
    assert!(plan.permutations[0].1.wgsl.contains("fn tone_map_aces("));
    let report = scene::permutations_text(&plan);
    assert!(
        report.contains("tone map: Aces") && report.contains("effects.tone_map"),
        "{report}"
    );
    // A material's own tone map gives way to the scene's.
    let (_, plan) = plan_file(Path::new("scenes/pbr_tone_mapped.ron"));
    assert!(
        plan.permutations
            .iter()
            .all(|(k, _)| k.to_string().ends_with(".tm-neutral")),
        "{:?}",
        plan.permutations.iter().map(|(k, _)| k.to_string()).collect::<Vec<_>>()
    );
    // A debug view has nothing to tone map.
    let plan = plan_text(&wall(1, "", "effects: (debug: Normal, tone_map: Some(PbrNeutral)),"));
    assert!(plan.permutations[0].1.plan.key.tone_map.is_none());
}

fn objects_scene(objects: usize, lights: usize) -> String {
    let objects: Vec<String> = (0..objects)
        .map(|i| format!("(name: \"o{i}\", mesh: \"cube\", material: \"../materials/normal_map.ron\", transform: (translation: ({i}.0, 0.0, 0.0)))"))
        .collect();
    let lights: Vec<String> = (0..lights)
        .map(|i| format!("Point(name: \"l{i}\", position: ({i}.0, 1.0, 2.0))"))
        .collect();
    format!(
        "(camera: (position: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0)), objects: [{}], lights: [{}])",
        objects.join(",\n"),
        lights.join(",\n")
    )
}

fn parse_error(text: &str) -> String {
    match scene::parse_scene(text, Path::new("scenes/inline.ron"), Path::new("scenes")) {
        Ok(_) => panic!("should fail"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn object_cap() {
    let plan = plan_text(&objects_scene(MAX_OBJECTS, 1));
    assert_eq!(plan.objects.len(), MAX_OBJECTS);
    assert_eq!(plan.permutations.len(), 1);
    let error = parse_error(&objects_scene(MAX_OBJECTS + 1, 1));
    assert!(error.contains("65 objects, more than the cap of 64"), "{error}");
}

#[test]
fn light_cap() {
    let plan = plan_text(&objects_scene(1, MAX_LIGHTS as usize));
    assert_eq!(plan.lights.len(), MAX_LIGHTS as usize);
    assert!(plan.permutations[0].0.to_string().contains(".lw16"));
    let error = parse_error(&objects_scene(1, MAX_LIGHTS as usize + 1));
    assert!(error.contains("17 lights, more than the cap of 16"), "{error}");
}

#[test]
fn file_size_cap() {
    let base = objects_scene(1, 1);
    let pad = |total: usize| format!("{base}\n//{}", "x".repeat(total - base.len() - 3));
    let at_cap = pad(MAX_SCENE_BYTES);
    assert_eq!(at_cap.len(), MAX_SCENE_BYTES);
    assert_eq!(plan_text(&at_cap).objects.len(), 1);
    let over = pad(MAX_SCENE_BYTES + 1);
    assert!(parse_error(&over).contains("more than the cap of 65536"));
    // load_scene checks the size before reading the file.
    let dir = std::env::temp_dir().join(format!("relief-scene-cap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("big.ron");
    std::fs::write(&file, &over).expect("write");
    let error = scene::load_scene(&file).expect_err("too large").to_string();
    assert!(error.contains("more than the cap of 65536 bytes"), "{error}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn garbage_never_panics() {
    let base = wall(2, "", "effects: (reflections: true, environment: Sky(Sunset)),");
    // Every prefix of a valid scene is an error (or, for the whole text, a scene), never a panic.
    for end in (0..base.len()).step_by(7) {
        let _ = scene::parse_scene(&base[..end], Path::new("scenes/inline.ron"), Path::new("scenes"));
    }
    let nan = wall(1, ", overrides: (shininess: NaN)", "");
    assert!(parse_error(&nan).contains("shininess"));
}

#[test]
fn size_table_is_documented() {
    let (uber, uber_wgsl) = scene::size::uber().expect("the uber shader validates");
    let uber_size = scene::size::module_size(&uber);
    let rows =
        scene::size::material_sizes(Path::new("materials"), relief::SceneNeeds::default()).expect("materials compile");
    assert!(rows.len() >= 16);
    for row in &rows {
        // The uber shader has no search that reads acceleration data: no bound for those.
        if row.material == "cone_step" || row.material == "max_mip" {
            continue;
        }
        assert!(
            row.size.expressions < uber_size.expressions,
            "{}: {:?} vs uber {:?}",
            row.material,
            row.size,
            uber_size
        );
        assert!(row.wgsl_bytes < uber_wgsl.len(), "{}", row.material);
    }
    let table = scene::size::size_table(&rows, uber_size, uber_wgsl.len());
    println!("{table}");
    let doc_path = Path::new("docs/permutations.md");
    if std::env::var_os("RELIEF_UPDATE_DOCS").is_some() {
        let doc = std::fs::read_to_string(doc_path).expect("docs/permutations.md");
        let start = doc.find("<!-- size-table -->").expect("start marker") + "<!-- size-table -->\n".len();
        let end = doc.find("<!-- /size-table -->").expect("end marker");
        std::fs::write(doc_path, format!("{}{table}{}", &doc[..start], &doc[end..])).expect("write docs");
    }
    let doc = std::fs::read_to_string(doc_path).expect("docs/permutations.md");
    assert!(
        doc.contains(&table),
        "docs/permutations.md is out of date: run with RELIEF_UPDATE_DOCS=1\n{table}"
    );
}
