//! Composition: WGSL text assembled from the `templates/` snippets that a [`Plan`] needs.
//!
//! Templates use a tiny preprocessor: `#if A`, `#if A && B`, `#if A || B`, `#if !A`, `#else`,
//! `#endif` on their own lines, and `{{NAME}}` substitutions. The flags table in
//! [`flags`] is the one place that maps plan choices to shader features (as Bevy's
//! `MeshPipelineKey` does), so every permutation axis is visible there.

mod preprocess;

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use crate::material::{DebugOutput, GreenAxis, LightingSpace, NormalFormat, NormalSpace};
use crate::plan::{HeightRead, NormalSource, ParamValue, Plan, TextureRole, UvSearch};

pub use preprocess::{PreprocessError, preprocess};

/// The snippets, in the order they are concatenated. Each is included at build time so the
/// library needs no files at run time.
const TEMPLATES: &[(&str, &str, Option<&str>)] = &[
    ("header.wgsl", include_str!("../../templates/header.wgsl"), None),
    ("common.wgsl", include_str!("../../templates/common.wgsl"), None),
    ("textures.wgsl", include_str!("../../templates/textures.wgsl"), None),
    (
        "parallax.wgsl",
        include_str!("../../templates/parallax.wgsl"),
        Some("UV_PARALLAX"),
    ),
    (
        "parallax_limited.wgsl",
        include_str!("../../templates/parallax_limited.wgsl"),
        Some("UV_LIMITED"),
    ),
    ("march.wgsl", include_str!("../../templates/march.wgsl"), Some("MARCH")),
    (
        "steep.wgsl",
        include_str!("../../templates/steep.wgsl"),
        Some("UV_STEEP"),
    ),
    (
        "occlusion.wgsl",
        include_str!("../../templates/occlusion.wgsl"),
        Some("UV_OCCLUSION"),
    ),
    (
        "relief.wgsl",
        include_str!("../../templates/relief.wgsl"),
        Some("UV_RELIEF"),
    ),
    (
        "normal_map.wgsl",
        include_str!("../../templates/normal_map.wgsl"),
        Some("NORMAL_MAP"),
    ),
    (
        "height_normal.wgsl",
        include_str!("../../templates/height_normal.wgsl"),
        Some("NORMAL_HEIGHT"),
    ),
    (
        "offset_vector.wgsl",
        include_str!("../../templates/offset_vector.wgsl"),
        Some("NORMAL_OFFSET"),
    ),
    (
        "lighting.wgsl",
        include_str!("../../templates/lighting.wgsl"),
        Some("LIT"),
    ),
    ("vertex.wgsl", include_str!("../../templates/vertex.wgsl"), None),
    ("fragment.wgsl", include_str!("../../templates/fragment.wgsl"), None),
];

/// The preprocessor flags of a plan: every feature the shader has, by name.
pub fn flags(plan: &Plan) -> BTreeSet<&'static str> {
    let mut f = BTreeSet::new();
    let mut set = |name: &'static str, on: bool| {
        if on {
            f.insert(name);
        }
    };
    let world = plan.lighting != LightingSpace::Tangent;
    let lit = plan.debug.is_none();
    let uv_search = plan.uv_search != UvSearch::None;
    let tangent_source = matches!(
        plan.normal,
        NormalSource::Offset
            | NormalSource::Height
            | NormalSource::Map {
                space: NormalSpace::Tangent,
                ..
            }
    );
    let debug_normal = plan.debug == Some(DebugOutput::Normal);

    set("TEXTURES", !plan.textures.is_empty());
    // An unlit view that reads no runtime value has no `MaterialParams` at all (WGSL has no
    // empty structs, and an unused binding would be one more thing to bind).
    set("HAS_PARAMS", !plan.params.is_empty());
    set("ALBEDO_TEXTURE", plan.albedo.is_some());
    set("NEEDS_HEIGHT", plan.height.is_some());
    set(
        "HEIGHT_TEXTURE",
        matches!(plan.height, Some(HeightRead::Texture { .. })),
    );
    set(
        "HEIGHT_DEPTH",
        matches!(plan.height, Some(HeightRead::Texture { depth: true, .. })),
    );
    // Declared whenever the samples view is: `fragment.wgsl` reads it, and modes that read no
    // heights report 0 fetches (found by tests/permutations.rs: TextureOnly + debug Samples).
    set("COUNT_FETCHES", plan.debug == Some(DebugOutput::Samples));

    set("UV_SEARCH", uv_search);
    set("UV_PARALLAX", plan.uv_search == UvSearch::Parallax);
    set("UV_LIMITED", plan.uv_search == UvSearch::ParallaxLimited);
    set("UV_STEEP", matches!(plan.uv_search, UvSearch::Steep { .. }));
    set("UV_OCCLUSION", matches!(plan.uv_search, UvSearch::Occlusion { .. }));
    set("UV_RELIEF", matches!(plan.uv_search, UvSearch::Relief { .. }));
    set(
        "MARCH",
        matches!(
            plan.uv_search,
            UvSearch::Steep { .. } | UvSearch::Occlusion { .. } | UvSearch::Relief { .. }
        ),
    );
    set(
        "NEEDS_VIEW_OFFSET",
        uv_search && plan.uv_search != UvSearch::ParallaxLimited,
    );

    if let NormalSource::Map { space, format, green } = plan.normal {
        set("NORMAL_MAP", true);
        set("NORMAL_MAP_RG", format == NormalFormat::Rg);
        set("NORMAL_MAP_GREEN_DOWN", green == GreenAxis::Down);
        set("NORMAL_OBJECT_MAP", space == NormalSpace::Object);
        set("NORMAL_WORLD_MAP", space == NormalSpace::World);
    }
    set("NORMAL_HEIGHT", plan.normal == NormalSource::Height);
    set("NORMAL_OFFSET", plan.normal == NormalSource::Offset);
    set("NORMAL_GEOMETRIC", plan.normal == NormalSource::Geometric);
    set("NORMAL_TANGENT_SOURCE", tangent_source);
    set("NEEDS_NORMAL", lit || debug_normal);

    set("TANGENT_FRAME", plan.tangent_frame);
    set("LIGHTING_WORLD", world);
    set("LIGHTING_TANGENT", !world);
    set("LIT", lit);
    set("ONE_LIGHT", lit && plan.lights == 1);
    set("LIGHT_ARRAY", lit && plan.lights > 1);
    set("REFLECTIONS", plan.reflections);
    set("NEEDS_CAMERA", lit || uv_search);
    set("NEEDS_VIEW_TS", !world && (lit || uv_search));
    set("NEEDS_WORLD_POSITION", world && (lit || uv_search));
    let world_normal_varying = world && (lit || plan.tangent_frame || debug_normal);
    set("WORLD_NORMAL_VARYING", world_normal_varying);
    set(
        "NEEDS_WORLD_NORMAL",
        world_normal_varying || (!world && plan.tangent_frame),
    );
    set("DEBUG_UV", plan.debug == Some(DebugOutput::Uv));
    set("DEBUG_NORMAL", debug_normal);
    set("DEBUG_SAMPLES", plan.debug == Some(DebugOutput::Samples));
    f
}

/// The WGSL source of a plan's module.
pub fn compose(plan: &Plan) -> Result<String, PreprocessError> {
    let flags = flags(plan);
    let vars = variables(plan, &flags);
    let mut out = String::new();
    for (file, text, only_if) in TEMPLATES {
        if let Some(flag) = only_if
            && !flags.contains(flag)
        {
            continue;
        }
        out.push_str(&preprocess(file, text, &flags, &vars)?);
        out.push('\n');
    }
    Ok(out)
}

/// The `{{NAME}}` substitutions of a plan: generated lists (bindings, fields, varyings, the
/// light loop) and constants.
fn variables(plan: &Plan, flags: &BTreeSet<&'static str>) -> BTreeMap<&'static str, String> {
    let mut vars = BTreeMap::new();
    let world = flags.contains("LIGHTING_WORLD");
    vars.insert("NAME", plan.name.clone());
    vars.insert("KEY", plan.key());
    let (min, max) = match plan.uv_search {
        UvSearch::Steep { min, max } | UvSearch::Occlusion { min, max } | UvSearch::Relief { min, max, .. } => {
            (min, max)
        }
        _ => (0, 0),
    };
    vars.insert("MIN_SAMPLES", min.to_string());
    vars.insert("MAX_SAMPLES", max.to_string());
    if let UvSearch::Relief { refine_steps, .. } = plan.uv_search {
        vars.insert("REFINE_STEPS", refine_steps.to_string());
    }
    vars.insert("LIGHT_COUNT", plan.lights.to_string());

    let mut fields = String::new();
    for param in &plan.params {
        let ty = match param.value {
            ParamValue::F32(_) => "f32",
            ParamValue::Vec4(_) => "vec4<f32>",
        };
        let _ = writeln!(fields, "    {}: {ty},", param.name);
    }
    vars.insert("MATERIAL_FIELDS", fields.trim_end().to_string());

    let mut bindings = String::new();
    for slot in &plan.textures {
        let roles: Vec<&str> = slot.roles.iter().map(|r| r.name()).collect();
        let _ = writeln!(
            bindings,
            "// \"{}\": {}\n@group(2) @binding({}) var {}: texture_2d<f32>;",
            slot.texture,
            roles.join(", "),
            slot.binding,
            slot.variable()
        );
    }
    vars.insert("TEXTURE_BINDINGS", bindings.trim_end().to_string());
    let role_variable = |role: TextureRole| {
        plan.textures
            .iter()
            .find(|s| s.roles.contains(&role))
            .map(|s| s.variable())
            .unwrap_or_default()
    };
    vars.insert("ALBEDO_TEXTURE", role_variable(TextureRole::Albedo));
    vars.insert("HEIGHT_TEXTURE", role_variable(TextureRole::Height));
    vars.insert("NORMAL_TEXTURE", role_variable(TextureRole::Normal));
    vars.insert("OFFSET_TEXTURE", role_variable(TextureRole::Offset));
    if let Some(HeightRead::Texture { channel, .. }) = plan.height {
        vars.insert("HEIGHT_CHANNEL", channel.swizzle().to_string());
    }
    vars.insert(
        "TANGENT_NORMAL_EXPR",
        match plan.normal {
            NormalSource::Height => "normal_from_height(uv)",
            NormalSource::Offset => "normal_from_offsets(uv)",
            _ => "decode_normal_map(uv)",
        }
        .to_string(),
    );
    vars.insert(
        "LAYERS_EXPR",
        if flags.contains("MARCH") {
            "f32(layer_count(view_ts))"
        } else {
            "0.0"
        }
        .to_string(),
    );

    // Varyings get consecutive locations, only for what the fragment stage reads.
    let mut varyings = vec![("uv", "vec2<f32>")];
    if flags.contains("NEEDS_WORLD_POSITION") {
        varyings.push(("world_position", "vec3<f32>"));
    }
    if flags.contains("WORLD_NORMAL_VARYING") {
        varyings.push(("world_normal", "vec3<f32>"));
    }
    if world && plan.tangent_frame {
        varyings.push(("world_tangent", "vec4<f32>"));
    }
    if flags.contains("NEEDS_VIEW_TS") {
        varyings.push(("view_ts", "vec3<f32>"));
    }
    let light_names: Vec<String> = (0..plan.lights).map(|i| format!("light_ts_{i}")).collect();
    if !world {
        for name in &light_names {
            varyings.push((name.as_str(), "vec3<f32>"));
        }
    }
    let mut fields = String::new();
    for (location, (name, ty)) in varyings.iter().enumerate() {
        let _ = writeln!(fields, "    @location({location}) {name}: {ty},");
    }
    vars.insert("VERTEX_OUTPUT_FIELDS", fields.trim_end().to_string());

    let light = |i: u32| {
        if plan.lights == 1 {
            "frame.light".to_string()
        } else {
            format!("frame.lights[{i}]")
        }
    };
    let mut vertex = String::new();
    let mut lights = String::new();
    if plan.debug.is_none() {
        if world {
            if plan.lights == 1 {
                lights.push_str(
                    "    let l = safe_normalize(frame.light.position.xyz - in.world_position * frame.light.position.w);\n    \
                     color = color + blinn_phong(n, l, v, dot(ng, l), albedo, frame.light.color.rgb);",
                );
            } else if plan.lights > 1 {
                lights.push_str(
                    "    for (var i = 0u; i < LIGHT_COUNT; i = i + 1u) {\n        \
                     let light = frame.lights[i];\n        \
                     let l = safe_normalize(light.position.xyz - in.world_position * light.position.w);\n        \
                     color = color + blinn_phong(n, l, v, dot(ng, l), albedo, light.color.rgb);\n    }",
                );
            }
        } else {
            for i in 0..plan.lights {
                let light = light(i);
                let _ = writeln!(
                    vertex,
                    "    let to_light_{i} = {light}.position.xyz - world_position * {light}.position.w;\n    \
                     out.light_ts_{i} = vec3<f32>(dot(to_light_{i}, t), dot(to_light_{i}, b), dot(to_light_{i}, world_normal));"
                );
                let _ = writeln!(
                    lights,
                    "    let l_{i} = safe_normalize(in.light_ts_{i});\n    \
                     color = color + blinn_phong(n, l_{i}, v, l_{i}.z, albedo, {light}.color.rgb);"
                );
            }
        }
    }
    vars.insert("LIGHT_TS_VERTEX", vertex.trim_end().to_string());
    vars.insert("LIGHT_LOOP", lights.trim_end().to_string());
    vars
}
