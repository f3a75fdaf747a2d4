//! The metallic-roughness lighting slots (`lighting.metallic_roughness`,
//! `lighting.occlusion.texture`, `lighting.emissive_texture`) name graph nodes as `albedo` does:
//! their outputs are in the key, lowered to WGSL and interpreted on the CPU, share fetches and
//! bindings with the other slots, count as reads for the unused-node warning, and a node of the
//! wrong type is a positioned error. (Their renders, GPU against CPU, are
//! `materials/graph/pbr_slots.ron`'s, in the data-driven render tests.)

use std::path::Path;

use glam::{Vec2, Vec4};
use relief::graph::{self, Expr, Output};
use relief::material::{DebugOutput, ErrorKind, parse_material};
use relief::plan::{ParamName, ParamValue, SceneNeeds, TextureRole};

fn compile(source: &str) -> relief::Compiled {
    match relief::compile_str(source, "slots.ron", Path::new("."), SceneNeeds::default()) {
        Ok(c) => c,
        Err(e) => panic!("{}", relief::material::report(&e)),
    }
}

fn errors(source: &str) -> Vec<relief::material::MaterialError> {
    match parse_material(source, "slots.ron", Path::new(".")) {
        Ok(_) => panic!("accepted:\n{source}"),
        Err(d) => d.errors,
    }
}

fn graph_values(c: &relief::Compiled) -> Vec<[f32; 4]> {
    c.plan
        .params
        .iter()
        .filter_map(|p| match (p.name, p.value) {
            (ParamName::Graph(_), ParamValue::Vec4(v)) => Some(v),
            _ => None,
        })
        .collect()
}

const PBR_SLOTS: &str = "materials/graph/pbr_slots.ron";

/// A PBR material whose three lighting slots are graph nodes over one texture `t`, read
/// through one uv node: `LIGHTING` is substituted with extra lighting fields.
fn shared(ember: f32) -> String {
    format!(
        r#"(
    mode: TextureOnly,
    textures: {{ "t": Procedural(pattern: Bricks, output: Albedo) }},
    graph: {{
        "tile": Uv(scale: (2.0, 2.0)),
        "rgb": Texture(texture: "t", uv: "tile"),
        "red": Texture(texture: "t", channel: R, uv: "tile"),
        "packed": Multiply(a: "rgb", b: "red"),
        "ao": OneMinus(input: "red"),
        "ember": Param(name: "ember", value: Color({ember}, 0.2, 0.1)),
        "glow": Multiply(a: "rgb", b: "ember"),
    }},
    albedo: "rgb",
    lighting: (
        model: MetallicRoughness,
        metallic_roughness: "packed",
        occlusion: (texture: "ao", strength: 0.5),
        emissive: (1.0, 1.0, 1.0),
        emissive_texture: "glow",
    ),
)"#
    )
}

#[test]
fn lighting_slots_are_graph_outputs_of_the_key() {
    let c = compile(&shared(0.8));
    let g = c.key().graph.as_ref().expect("a graph");
    for output in [Output::MetallicRoughness, Output::Occlusion, Output::Emissive] {
        assert!(g.root(output).is_some(), "{output:?} is a graph output");
    }
    assert_eq!(
        (c.key().metallic_roughness, c.key().occlusion, c.key().emissive),
        (None, None, None),
        "a slot computed by the graph has no texture slot of its own"
    );
    let key = c.key().to_string();
    for tag in ["-mr", "-ao", "-em"] {
        assert!(key.contains(tag), "{key} names {tag}");
    }
    for function in ["fn graph_metallic_roughness", "fn graph_occlusion", "fn graph_emissive"] {
        assert!(c.wgsl.contains(function), "{function} in the module");
    }
    // The occlusion's strength is a field (the shader reads it for a graph occlusion too).
    assert!(c.key().params().contains(&ParamName::OcclusionStrength));
}

#[test]
fn lighting_slots_share_one_fetch_and_one_binding_with_the_albedo() {
    let c = compile(&shared(0.8));
    let g = c.key().graph.as_ref().unwrap();
    let fetches = g.exprs.iter().filter(|e| matches!(e, Expr::Fetch { .. })).count();
    assert_eq!(fetches, 1, "every read is of `t` through `tile`: one fetch");
    assert_eq!(c.plan.textures.len(), 1, "one image, one binding");
    let roles = &c.plan.textures[0].roles;
    for role in [
        TextureRole::Albedo,
        TextureRole::MetallicRoughness,
        TextureRole::Occlusion,
        TextureRole::Emissive,
    ] {
        assert!(roles.contains(&role), "the slot serves {role:?}: {roles:?}");
    }
    // One read per graph function: albedo, metallic-roughness, occlusion, emissive.
    assert_eq!(c.wgsl.matches("textureSampleGrad").count(), 4, "{}", c.wgsl);

    // A plain texture slot and a graph read of the same image share the binding too.
    let pbr = relief::compile_file(Path::new(PBR_SLOTS), SceneNeeds::default()).unwrap();
    let height = pbr.key().slot_of(TextureRole::Height).expect("a height slot");
    let roles = &pbr.plan.textures[height].roles;
    assert!(
        roles.contains(&TextureRole::MetallicRoughness),
        "the roughness reads the height's image through its binding: {roles:?}"
    );
    assert_eq!(pbr.plan.textures.len(), 4, "four images, four bindings");
}

#[test]
fn a_lighting_constant_is_a_runtime_value_and_structure_is_the_key() {
    let (a, b) = (compile(&shared(0.8)), compile(&shared(0.3)));
    assert_eq!(a.key(), b.key());
    assert_eq!(a.wgsl, b.wgsl);
    assert_ne!(a.material_params_bytes(), b.material_params_bytes());
    let other = shared(0.8).replace(
        r#""ao": OneMinus(input: "red")"#,
        r#""ao": Texture(texture: "t", channel: G)"#,
    );
    assert_ne!(
        compile(&other).key(),
        a.key(),
        "a different occlusion graph is a new key"
    );
}

#[test]
fn the_cpu_interpreter_evaluates_the_lighting_outputs() {
    let c = compile(&shared(0.8));
    let g = c.key().graph.as_ref().unwrap();
    let uniforms = graph_values(&c);
    let texel = Vec4::new(0.6, 0.3, 0.2, 1.0);
    let sample = |_: usize, _: Vec2| texel;
    let at = Vec2::new(0.3, 0.7);
    let mr = graph::eval(g, Output::MetallicRoughness, at, &uniforms, &sample);
    assert!(
        (mr.truncate() - texel.truncate() * 0.6).abs().max_element() < 1e-6,
        "{mr}"
    );
    let ao = graph::eval(g, Output::Occlusion, at, &uniforms, &sample);
    assert!((ao.x - 0.4).abs() < 1e-6, "{ao}");
    let glow = graph::eval(g, Output::Emissive, at, &uniforms, &sample);
    let want = texel.truncate() * glam::Vec3::new(0.8, 0.2, 0.1);
    assert!((glow.truncate() - want).abs().max_element() < 1e-6, "{glow}");

    // pbr_slots.ron: G is the height remapped onto (0.9, 0.4), B one (metallic = the factor).
    let pbr = relief::compile_file(Path::new(PBR_SLOTS), SceneNeeds::default()).unwrap();
    let g = pbr.key().graph.as_ref().unwrap();
    let h = 0.4;
    let sample = |_: usize, _: Vec2| Vec4::splat(h);
    let mr = graph::eval(g, Output::MetallicRoughness, at, &graph_values(&pbr), &sample);
    assert!((mr.y - (0.9 + h * (0.4 - 0.9))).abs() < 1e-6, "{mr}");
    assert!((mr.z - 1.0).abs() < 1e-6 && mr.x.abs() < 1e-6, "{mr}");
    let ao = graph::eval(g, Output::Occlusion, at, &graph_values(&pbr), &sample);
    assert!((ao.x - (1.0 - h)).abs() < 1e-6, "one minus the mask: {ao}");
}

#[test]
fn a_colour_occlusion_reads_its_red_channel() {
    let source = shared(0.8).replace(
        r#"occlusion: (texture: "ao", strength: 0.5)"#,
        r#"occlusion: (texture: "rgb", strength: 0.5)"#,
    );
    let source = source.replace(r#"        "ao": OneMinus(input: "red"),"#, "");
    let c = compile(&source);
    let body = c.wgsl.split("fn graph_occlusion").nth(1).expect("the function");
    let body = &body[..body.find("\n}").unwrap()];
    assert!(body.contains(".x;"), "returns the colour's R:{body}");
}

#[test]
fn lighting_graphs_are_left_out_where_nothing_reads_them() {
    let mut source = shared(0.8);
    source = source.replace("    albedo: \"rgb\",", "    albedo: \"rgb\",\n    debug: Uv,");
    let checked = parse_material(&source, "slots.ron", Path::new(".")).unwrap();
    assert_eq!(checked.material.debug, Some(DebugOutput::Uv));
    let c = relief::compile_checked(&checked, SceneNeeds::default(), "slots.ron").unwrap();
    assert!(c.key().graph.is_none(), "an unlit view computes no lighting graph");
    assert!(!c.wgsl.contains("graph_"), "{}", c.wgsl);
}

#[test]
fn nodes_read_only_by_lighting_slots_are_used() {
    let checked = parse_material(&shared(0.8), "slots.ron", Path::new(".")).expect("valid");
    assert!(checked.warnings.is_empty(), "{:?}", checked.warnings);
    let spare = shared(0.8).replace(
        r#""glow": Multiply(a: "rgb", b: "ember"),"#,
        r#""glow": Multiply(a: "rgb", b: "ember"),
        "spare": OneMinus(input: "ao"),"#,
    );
    let checked = parse_material(&spare, "slots.ron", Path::new(".")).expect("warnings do not reject");
    assert_eq!(checked.warnings.len(), 1, "{:?}", checked.warnings);
    assert!(checked.warnings[0].message.contains("\"spare\""));
}

#[test]
fn a_wrong_type_in_a_lighting_slot_points_at_the_slot() {
    for (slot, field, replace) in [
        (
            "metallic_roughness",
            "lighting.metallic_roughness",
            r#"metallic_roughness: "red""#,
        ),
        (
            "occlusion",
            "lighting.occlusion.texture",
            r#"occlusion: (texture: "tile")"#,
        ),
        (
            "emissive_texture",
            "lighting.emissive_texture",
            r#"emissive_texture: "tile""#,
        ),
    ] {
        let source = shared(0.8);
        let start = source.find(&format!("{slot}:")).unwrap();
        let end = start + source[start..].find('\n').unwrap() - 1;
        let source = format!("{}{}{}", &source[..start], replace, &source[end..]);
        let errors = errors(&source);
        let e = errors
            .iter()
            .find(|e| e.kind == ErrorKind::Type)
            .unwrap_or_else(|| panic!("{slot}: {errors:?}"));
        assert_eq!(e.field, field);
        let at = &source[e.span.clone()];
        assert!(field.ends_with(at), "{slot}: the error points at `{at}`");
    }
}

#[test]
fn a_lighting_graph_under_blinn_phong_is_an_error() {
    let source = shared(0.8).replace("model: MetallicRoughness,", "");
    let errors = errors(&source);
    assert!(
        errors
            .iter()
            .any(|e| e.field == "lighting.metallic_roughness" && e.message.contains("BlinnPhong")),
        "{errors:?}"
    );
}
