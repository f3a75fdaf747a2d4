//! The material graph (`relief::graph`): constants are runtime values and structure is the key,
//! the caps at cap and cap + 1, shared fetches and bindings, the warnings, the uv transform's
//! order against `KHR_texture_transform`'s worked example, and the CPU interpreter's maths.

use std::path::Path;

use glam::{Vec2, Vec3, Vec4};
use relief::graph::{self, Expr, NormalBlend, Output};
use relief::material::{ErrorKind, MAX_GRAPH_DEPTH, MAX_GRAPH_NODES, parse_material};
use relief::plan::{ParamName, ParamValue, SceneNeeds};

fn compile(source: &str) -> relief::Compiled {
    match relief::compile_str(source, "graph.ron", Path::new("."), SceneNeeds::default()) {
        Ok(c) => c,
        Err(e) => panic!("{}", relief::material::report(&e)),
    }
}

fn errors(source: &str) -> Vec<relief::material::MaterialError> {
    match parse_material(source, "graph.ron", Path::new(".")) {
        Ok(_) => panic!("accepted:\n{source}"),
        Err(d) => d.errors,
    }
}

/// A tinted, tiled albedo whose numbers are `scale`, `tint` and `weight`.
fn tinted(scale: f32, tint: f32, weight: f32) -> String {
    format!(
        r#"(
    mode: NormalMap,
    textures: {{
        "bricks": Procedural(pattern: Bricks, output: Albedo),
        "normals": Procedural(pattern: Bricks, output: Normal),
    }},
    graph: {{
        "tile": Uv(scale: ({scale}, {scale}), rotation: 0.25),
        "color": Texture(texture: "bricks", uv: "tile"),
        "tint": Param(name: "tint", value: Color({tint}, 0.5, 0.5)),
        "w": Scalar({weight}),
        "tinted": Multiply(a: "color", b: "tint"),
        "out": Mix(a: "color", b: "tinted", mask: "w"),
    }},
    albedo: "out",
    normal_map: (texture: "normals"),
)"#
    )
}

#[test]
fn changing_a_constant_never_makes_a_new_permutation() {
    let a = compile(&tinted(2.0, 0.9, 0.5));
    let b = compile(&tinted(3.0, 0.1, 0.75));
    assert_eq!(a.key(), b.key(), "constants are not structure");
    assert_eq!(a.wgsl, b.wgsl, "one key, one module");
    assert_ne!(
        a.plan.params, b.plan.params,
        "the constants are runtime values, and they differ"
    );
    assert_ne!(a.material_params_bytes(), b.material_params_bytes());
    // The tint is a uniform vec4 holding the constant.
    assert!(
        a.plan
            .params
            .iter()
            .any(|p| p.value == ParamValue::Vec4([0.9, 0.5, 0.5, 0.0]))
    );
    assert!(
        a.key().to_string().contains(".g["),
        "the key shows its graph: {}",
        a.key()
    );
}

#[test]
fn changing_the_structure_makes_a_new_permutation() {
    let mix = tinted(2.0, 0.9, 0.5);
    let add = mix.replace(
        "Mix(a: \"color\", b: \"tinted\", mask: \"w\")",
        "Add(a: \"color\", b: \"w\")",
    );
    let (a, b) = (compile(&mix), compile(&add));
    assert_ne!(a.key(), b.key());
    assert_ne!(a.wgsl, b.wgsl);
}

#[test]
fn a_texture_name_is_the_one_node_graph() {
    let plain =
        compile(r#"(mode: TextureOnly, textures: { "t": Procedural(pattern: Bricks, output: Albedo) }, albedo: "t")"#);
    assert!(
        plain.key().graph.is_none(),
        "no graph, so the key and module are as before"
    );
    assert_eq!(plain.key().albedo, Some(0));
}

#[test]
fn reads_of_one_texture_through_one_uv_share_a_fetch_and_a_binding() {
    let c = compile(
        r#"(
    mode: TextureOnly,
    textures: { "t": Procedural(pattern: Bricks, output: Albedo) },
    graph: {
        "tile": Uv(scale: (2.0, 2.0)),
        "other": Uv(scale: (2.0, 2.0)),
        "rgb": Texture(texture: "t", uv: "tile"),
        "alpha": Texture(texture: "t", channel: A, uv: "tile"),
        "far": Texture(texture: "t", channel: R, uv: "other"),
        "a": Multiply(a: "rgb", b: "alpha"),
        "out": Add(a: "a", b: "far"),
    },
    albedo: "out",
)"#,
    );
    let g = c.key().graph.as_ref().expect("a graph");
    let fetches = g.exprs.iter().filter(|e| matches!(e, Expr::Fetch { .. })).count();
    assert_eq!(
        fetches, 2,
        "rgb and alpha through `tile` share one fetch; `other` is its own"
    );
    assert_eq!(c.plan.textures.len(), 1, "one image, one binding");
    assert_eq!(c.wgsl.matches("textureSampleGrad").count(), 2);
}

#[test]
fn unused_nodes_are_warnings_not_errors() {
    let source = r#"(
    mode: TextureOnly,
    textures: { "t": Procedural(pattern: Bricks, output: Albedo) },
    graph: {
        "used": Texture(texture: "t"),
        "spare": Scalar(0.5),
    },
    albedo: "used",
)"#;
    let checked = parse_material(source, "graph.ron", Path::new(".")).expect("warnings do not reject");
    assert_eq!(checked.warnings.len(), 1, "{:?}", checked.warnings);
    let w = &checked.warnings[0];
    assert_eq!(w.kind, ErrorKind::UnusedInput);
    assert!(w.message.contains("\"spare\""));
    assert_eq!(&source[w.span.clone()], "\"spare\"", "the warning points at the node");
    let c = compile(source);
    assert_eq!(
        c.key().graph.as_ref().unwrap().uniforms,
        0,
        "an unused constant is no uniform"
    );
}

#[test]
fn a_height_graph_that_can_leave_zero_to_one_is_a_warning() {
    // Two layers weighted 1 and 0.25 reach 1.25: the marches search [0, 1], so the top is cut
    // flat (the README material once did this). Weights summing to 1 warn nothing.
    let material = |weight: f32| {
        format!(
            r#"(
    mode: Occlusion,
    textures: {{
        "a": Procedural(pattern: Bricks, output: Height),
        "b": Procedural(pattern: Bumps, output: Height),
    }},
    graph: {{
        "ha": Texture(texture: "a", channel: R),
        "hb": Texture(texture: "b", channel: R),
        "w": Scalar({weight}),
        "fine": Multiply(a: "hb", b: "w"),
        "h": Add(a: "ha", b: "fine"),
    }},
    height: (source: Texture(texture: "h"), scale: 0.04),
)"#
        )
    };
    let source = material(0.25);
    let checked = parse_material(&source, "graph.ron", Path::new(".")).expect("a warning does not reject");
    assert_eq!(checked.warnings.len(), 1, "{:?}", checked.warnings);
    let w = &checked.warnings[0];
    assert_eq!(w.kind, ErrorKind::OutOfRange);
    assert!(w.message.contains("1.250"), "{}", w.message);
    assert_eq!(
        &source[w.span.clone()],
        "texture",
        "the warning points at the height's source"
    );
    let checked = parse_material(&material(0.0), "graph.ron", Path::new(".")).unwrap();
    assert!(checked.warnings.is_empty(), "{:?}", checked.warnings);
}

/// A chain of `n` OneMinus nodes over a texture read (depth `n + 1`).
fn chain(n: usize) -> String {
    let mut nodes = String::from("\"n0\": Texture(texture: \"t\", channel: R),\n");
    for i in 1..=n {
        nodes += &format!("\"n{i}\": OneMinus(input: \"n{}\"),\n", i - 1);
    }
    format!(
        r#"(mode: Parallax, textures: {{ "t": Procedural(pattern: Bricks, output: Height) }},
        graph: {{ {nodes} }}, height: (source: Texture(texture: "n{n}")))"#
    )
}

/// `count` nodes, each adding the first to the previous (depth stays 2 through a fan).
fn wide(count: usize) -> String {
    let mut nodes = String::from("\"n0\": Texture(texture: \"t\", channel: R),\n");
    for i in 1..count {
        nodes += &format!(
            "\"n{i}\": Max(a: \"n0\", b: \"n{}\"),\n",
            if i == 1 { 0 } else { i - 1 }
        );
    }
    format!(
        r#"(mode: Parallax, textures: {{ "t": Procedural(pattern: Bricks, output: Height) }},
        graph: {{ {nodes} }}, height: (source: Texture(texture: "n{}")))"#,
        count - 1
    )
}

#[test]
fn depth_is_capped_at_the_cap_and_rejected_one_past_it() {
    let at_cap = compile(&chain(MAX_GRAPH_DEPTH - 1));
    assert!(at_cap.key().graph.is_some());
    let errs = errors(&chain(MAX_GRAPH_DEPTH));
    assert!(
        errs.iter()
            .any(|e| e.kind == ErrorKind::TooLarge && e.message.contains(&MAX_GRAPH_DEPTH.to_string())),
        "{errs:?}"
    );
}

#[test]
fn node_count_is_capped_at_the_cap_and_rejected_one_past_it() {
    // A texture read and `count - 1` unused scalars: the cap counts every node, used or not.
    let wide_source = |count: usize| {
        let mut nodes = String::from("\"n0\": Texture(texture: \"t\", channel: R),\n");
        for i in 1..count {
            nodes += &format!("\"n{i}\": Scalar({i}.0),\n");
        }
        format!(
            r#"(mode: Parallax, textures: {{ "t": Procedural(pattern: Bricks, output: Height) }},
            graph: {{ {nodes} }}, height: (source: Texture(texture: "n0")))"#
        )
    };
    assert!(compile(&wide_source(MAX_GRAPH_NODES)).key().graph.is_some());
    let errs = errors(&wide_source(MAX_GRAPH_NODES + 1));
    assert!(
        errs.iter()
            .any(|e| e.kind == ErrorKind::TooLarge && e.message.contains(&MAX_GRAPH_NODES.to_string())),
        "{errs:?}"
    );
    // A long fan within both caps compiles, and its module validates (every node used).
    let fan = compile(&wide(MAX_GRAPH_DEPTH));
    assert_eq!(fan.key().graph.as_ref().unwrap().exprs.len(), MAX_GRAPH_DEPTH + 1);
}

#[test]
fn the_uv_transform_follows_khr_texture_transform() {
    // The extension's example: offset (0, 1), rotation 90 degrees, scale 0.5 "utilizes only
    // the lower left quadrant of the source image, rotated clockwise 90 degrees".
    let [m0, m1] = graph::uv_rows([0.5, 0.5], [0.0, 1.0], std::f32::consts::FRAC_PI_2);
    let at = |u: f32, v: f32| graph::eval::uv(Vec2::new(u, v), Vec4::from_array(m0), Vec4::from_array(m1));
    for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)] {
        let p = at(u, v);
        assert!(
            (-1e-6..=0.5 + 1e-6).contains(&p.x) && (0.5 - 1e-6..=1.0 + 1e-6).contains(&p.y),
            "({u}, {v}) -> {p}: outside the lower left quadrant"
        );
    }
    // Scale, then rotate, then translate (not another order): (1, 0) lands on (0, 0.5).
    assert!((at(1.0, 0.0) - Vec2::new(0.0, 0.5)).length() < 1e-6);
    // With a non-uniform scale the order shows: T R S uv is the rotation (alone) of the
    // scaled uv, plus the offset; R S differs from S R by far more than rounding here.
    let (scale, offset, rotation) = ([3.0, 0.5], [0.25, -0.5], 0.7);
    let [m0, m1] = graph::uv_rows(scale, offset, rotation);
    let [r0, r1] = graph::uv_rows([1.0, 1.0], [0.0, 0.0], rotation);
    let rotate = |p: Vec2| graph::eval::uv(p, Vec4::from_array(r0), Vec4::from_array(r1));
    for (u, v) in [(1.0, 0.0), (0.0, 1.0), (0.3, 0.8)] {
        let trs = rotate(Vec2::new(u, v) * Vec2::from_array(scale)) + Vec2::from_array(offset);
        let srt = rotate(Vec2::new(u, v)) * Vec2::from_array(scale) + Vec2::from_array(offset);
        let got = graph::eval::uv(Vec2::new(u, v), Vec4::from_array(m0), Vec4::from_array(m1));
        assert!((got - trs).length() < 1e-5, "({u}, {v}) -> {got}, T R S gives {trs}");
        assert!((trs - srt).length() > 0.1, "the case tells the orders apart");
    }
    // Identity.
    let [i0, i1] = graph::uv_rows([1.0, 1.0], [0.0, 0.0], 0.0);
    assert_eq!(
        graph::eval::uv(Vec2::new(0.3, 0.7), Vec4::from_array(i0), Vec4::from_array(i1)),
        Vec2::new(0.3, 0.7)
    );
}

#[test]
fn normal_blends_match_their_formulas() {
    let flat = Vec3::Z;
    let tilted = Vec3::new(0.3, -0.2, 1.0).normalize();
    for method in [NormalBlend::Rnm, NormalBlend::Udn, NormalBlend::Whiteout] {
        // A flat detail leaves the base unchanged, and a flat base gives the detail.
        let n = graph::eval::blend_normals(method, tilted, flat);
        assert!((n - tilted).length() < 1e-5, "{method:?}: flat detail -> {n}");
        let n = graph::eval::blend_normals(method, flat, tilted);
        if method == NormalBlend::Udn {
            // UDN keeps the base's z, so the detail is flattened: (x, y, 1) renormalised.
            let want = Vec3::new(tilted.x, tilted.y, 1.0).normalize();
            assert!((n - want).length() < 1e-5, "UDN: {n} vs {want}");
        } else if method == NormalBlend::Whiteout {
            let want = Vec3::new(tilted.x, tilted.y, tilted.z).normalize();
            assert!((n - want).length() < 1e-5, "whiteout: {n} vs {want}");
        } else {
            assert!((n - tilted).length() < 1e-5, "RNM: flat base -> {n}");
        }
    }
    // RNM rotates the detail by the rotation taking +Z onto the base: two equal tilts
    // compose to a bigger tilt in the same plane (about twice the angle).
    let base = Vec3::new(0.0, (0.3f32).sin(), (0.3f32).cos());
    let n = graph::eval::blend_normals(NormalBlend::Rnm, base, base);
    assert!(
        (n - Vec3::new(0.0, (0.6f32).sin(), (0.6f32).cos())).length() < 1e-5,
        "{n}"
    );
}

#[test]
fn height_blend_is_each_layer_where_its_mask_wins() {
    let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
    assert!(
        close(graph::eval::height_blend(0.3, 0.8, 0.0, 0.2), 0.3),
        "mask 0: layer a"
    );
    assert!(
        close(graph::eval::height_blend(0.3, 0.8, 1.0, 0.2), 0.8),
        "mask 1: layer b"
    );
    // At mask 0.5 the higher layer (b) wins outright once it is `depth` above a.
    assert!(close(graph::eval::height_blend(0.3, 0.8, 0.5, 0.2), 0.8));
    let near = graph::eval::height_blend(0.5, 0.55, 0.5, 0.2);
    assert!(near > 0.5 && near < 0.55, "close layers blend: {near}");
}

#[test]
fn a_graph_height_counts_each_of_its_fetches_and_its_params_are_fields() {
    // The example in its samples view (debug output counts height fetches).
    let source = std::fs::read_to_string("materials/graph/height_max.ron").unwrap();
    let c = compile(&source.replace(
        "shading_normal: FromHeight,",
        "shading_normal: FromHeight, debug: Samples,",
    ));
    let g = c.key().graph.as_ref().unwrap();
    assert_eq!(g.fetches(Output::Height), 2);
    assert!(
        c.composed.contains("height_fetches + 2u"),
        "the samples view counts both layers"
    );
    for i in 0..g.uniforms {
        let name = ParamName::Graph(i as u8);
        assert_eq!(ParamName::from_name(name.name()), Some(name));
        assert!(c.material_block().unwrap().field(name.name()).is_some());
    }
}
