//! Composition: WGSL text assembled from the `templates/` snippets that a permutation [`Key`]
//! needs, and from nothing else.
//!
//! Templates use a tiny preprocessor: `#if A`, `#if A && B`, `#if A || B`, `#if !A`, `#else`,
//! `#endif`, `#repeat COUNT` / `#endrepeat` (the body once per index, as `{{I}}`) on their own
//! lines, and `{{NAME}}` substitutions. Feature names are the [`Feature`] enum: an unknown one
//! is an error. The table in [`flags`] is the one place that maps key choices to features (as
//! Bevy's `MeshPipelineKey` does), so every permutation axis is visible there.

mod preprocess;

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use crate::material::{DebugOutput, GreenAxis, NormalFormat, NormalSpace};
use crate::plan::{HeightRead, Key, NormalSource, Space, UvSearch};
use crate::technique::{self, Stage, Template, template};

pub use preprocess::{PreprocessError, preprocess};

macro_rules! features {
    ($($variant:ident = $name:literal: $doc:literal,)*) => {
        /// A shader feature: the names `#if` lines in `templates/` test. The preprocessor
        /// rejects a name that is not one of these.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Feature {
            $(#[doc = $doc] $variant,)*
        }

        impl Feature {
            /// Every feature.
            pub const ALL: &'static [Feature] = &[$(Feature::$variant,)*];

            /// The name templates use.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Feature::$variant => $name,)*
                }
            }

            /// The feature a template names, if it is one.
            pub fn from_name(name: &str) -> Option<Feature> {
                match name {
                    $($name => Some(Feature::$variant),)*
                    _ => None,
                }
            }
        }
    };
}

features! {
    Textures = "TEXTURES": "Any texture: the material sampler and the texture bindings.",
    UvDerivatives = "UV_DERIVATIVES": "Screen-space uv derivatives for `textureSampleGrad` (colour, normal and offset reads; heights read level 0).",
    HasParams = "HAS_PARAMS": "The `MaterialParams` uniform (some code reads a runtime value).",
    AlbedoTexture = "ALBEDO_TEXTURE": "The albedo is read from a texture.",
    NeedsHeight = "NEEDS_HEIGHT": "`height_at` exists.",
    HeightTexture = "HEIGHT_TEXTURE": "Heights come from a texture channel.",
    HeightDepth = "HEIGHT_DEPTH": "The height texture is a depth map (1 - h).",
    HeightSampler = "HEIGHT_SAMPLER": "Heights are read through `s_height`, a sampler of their own (no anisotropy), because shading reads of other images share the module.",
    CountFetches = "COUNT_FETCHES": "Height fetches are counted for the samples view.",
    UvSearch = "UV_SEARCH": "The uv is searched along the view ray.",
    UvParallax = "UV_PARALLAX": "Parallax mapping.",
    UvLimited = "UV_LIMITED": "Parallax mapping with offset limiting.",
    UvSteep = "UV_STEEP": "Steep parallax mapping.",
    UvOcclusion = "UV_OCCLUSION": "Parallax occlusion mapping.",
    UvRelief = "UV_RELIEF": "Relief mapping.",
    UvConeStep = "UV_CONE_STEP": "Cone step mapping on a derived cone map.",
    UvMaxMip = "UV_MAX_MIP": "Maximum-mipmap traversal of a derived max pyramid.",
    Refine = "REFINE": "A binary search of the last bracket (`REFINE_STEPS`).",
    March = "MARCH": "The layer march shared by the marching modes.",
    NeedsViewOffset = "NEEDS_VIEW_OFFSET": "`view_offset` (uv travel per unit height, v.z clamped).",
    NormalMap = "NORMAL_MAP": "A normal map.",
    NormalMapRg = "NORMAL_MAP_RG": "A two-channel normal map.",
    NormalMapGreenDown = "NORMAL_MAP_GREEN_DOWN": "A normal map whose green points down.",
    NormalObjectMap = "NORMAL_OBJECT_MAP": "An object-space normal map.",
    NormalWorldMap = "NORMAL_WORLD_MAP": "A world-space normal map.",
    NormalHeight = "NORMAL_HEIGHT": "The normal from height differences.",
    NormalOffset = "NORMAL_OFFSET": "The normal from Blinn's offset map.",
    NormalGeometric = "NORMAL_GEOMETRIC": "The geometric normal.",
    NormalTangentSource = "NORMAL_TANGENT_SOURCE": "The normal is found in tangent space.",
    NeedsNormal = "NEEDS_NORMAL": "A shading normal is computed (lit, or the normal view).",
    TangentFrame = "TANGENT_FRAME": "The vertex tangent attribute and a TBN frame.",
    LightingWorld = "LIGHTING_WORLD": "Lighting (and the view) in world space.",
    LightingTangent = "LIGHTING_TANGENT": "Lighting (and the view) in tangent space.",
    Lit = "LIT": "Shaded output (not a debug view).",
    OneLight = "ONE_LIGHT": "Exactly one light: `frame.light`, no array.",
    LightArray = "LIGHT_ARRAY": "Several lights: `frame.lights`.",
    Reflections = "REFLECTIONS": "The environment reflection.",
    NeedsCamera = "NEEDS_CAMERA": "The camera position.",
    NeedsViewTs = "NEEDS_VIEW_TS": "The interpolated tangent-space view vector.",
    NeedsWorldPosition = "NEEDS_WORLD_POSITION": "The world-position varying.",
    WorldNormalVarying = "WORLD_NORMAL_VARYING": "The world-normal varying.",
    WorldTangentVarying = "WORLD_TANGENT_VARYING": "The world-tangent varying.",
    NeedsWorldNormal = "NEEDS_WORLD_NORMAL": "The vertex stage computes the world normal.",
    DebugUv = "DEBUG_UV": "The uv view.",
    DebugNormal = "DEBUG_NORMAL": "The normal view.",
    DebugSamples = "DEBUG_SAMPLES": "The fetch-count view.",
    Shadows = "SHADOWS": "Self-shadowing of the height field per light (`SHADOW_SAMPLES`).",
    ShadowsSoft = "SHADOWS_SOFT": "Soft self-shadowing (Tatarchuk 2006) instead of hard.",
    FoundHeight = "FOUND_HEIGHT": "The surface height at the found uv (shadows, depth offset).",
    DepthOffset = "DEPTH_OFFSET": "The fragment writes the found point's depth (`frag_depth`).",
    SilhouetteClip = "SILHOUETTE_CLIP": "Discard where the found uv leaves the [0, 1] tile.",
    SilhouetteCurved = "SILHOUETTE_CURVED": "The march follows the per-vertex quadric (`curvature` attribute); a ray that leaves it is discarded.",
    LightingMetallicRoughness = "LIGHTING_METALLIC_ROUGHNESS": "The glTF 2.0 metallic-roughness BRDF instead of Blinn-Phong.",
    MetallicRoughnessTexture = "METALLIC_ROUGHNESS_TEXTURE": "Metallic (B) and roughness (G) scaled by a texture.",
    OcclusionTexture = "OCCLUSION_TEXTURE": "An occlusion texture darkens the ambient term.",
    EmissiveTexture = "EMISSIVE_TEXTURE": "An emissive texture (RGB) scales the emissive colour.",
    AlbedoGraph = "ALBEDO_GRAPH": "The albedo is the material graph's `graph_albedo`.",
    HeightGraph = "HEIGHT_GRAPH": "Heights are the material graph's `graph_height`.",
    NormalGraph = "NORMAL_GRAPH": "The shading normal is the material graph's `graph_normal`.",
    MetallicRoughnessGraph = "METALLIC_ROUGHNESS_GRAPH": "Metallic (B) and roughness (G) scaled by the material graph's `graph_metallic_roughness`.",
    OcclusionGraph = "OCCLUSION_GRAPH": "The material graph's `graph_occlusion` darkens the ambient term.",
    EmissiveGraph = "EMISSIVE_GRAPH": "The material graph's `graph_emissive` scales the emissive colour.",
    GraphUv = "GRAPH_UV": "A graph node reads through a uv transform.",
    GraphDecodeRgb = "GRAPH_DECODE_RGB": "A graph node decodes a three-channel normal map.",
    GraphDecodeRg = "GRAPH_DECODE_RG": "A graph node decodes a two-channel normal map.",
    GraphRemap = "GRAPH_REMAP": "A graph Remap node.",
    GraphHeightBlend = "GRAPH_HEIGHT_BLEND": "A graph HeightBlend node.",
    GraphRnm = "GRAPH_RNM": "Reoriented normal mapping of two graph normals.",
    GraphUdn = "GRAPH_UDN": "UDN blending of two graph normals.",
    GraphWhiteout = "GRAPH_WHITEOUT": "Whiteout blending of two graph normals.",
    ToneMap = "TONE_MAP": "The lit colour is tone mapped before it is written (tone_map.wgsl).",
    ToneMapPbrNeutral = "TONE_MAP_PBR_NEUTRAL": "The tone map is Khronos PBR Neutral.",
    ToneMapAces = "TONE_MAP_ACES": "The tone map is Narkowicz's ACES fit.",
    Fade = "FADE": "Layer counts follow the height texture's mip level; far fragments fade to normal mapping (Tatarchuk 2006).",
}

/// The snippets every module is built from, around the technique's own (see [`templates`]).
const HEADER: [Template; 3] = [
    template!("header.wgsl"),
    template!("common.wgsl"),
    template!("textures.wgsl"),
];
/// The material graph's operations and functions, in the modules whose key has a graph.
const GRAPH: Template = template!("graph.wgsl");
/// Self-shadowing (`light_visibility`), in the modules that ask for it.
const SHADOW: Template = template!("shadow.wgsl");
/// The depth of the found point (`offset_depth`), in the modules that write depth.
const DEPTH_OFFSET: Template = template!("depth_offset.wgsl");
/// The layer march over a curved surface (`search_uv_curved`), in the modules of curved silhouettes.
const CURVED: Template = template!("curved.wgsl");
/// The tone map (`tone_map`), in the modules whose material asks for one.
const TONE_MAP: Template = template!("tone_map.wgsl");
/// The distance fade (`faded_search_uv`), in the modules whose key asks for it.
const FADE: Template = template!("fade.wgsl");
const STAGES: [Template; 2] = [template!("vertex.wgsl"), template!("fragment.wgsl")];

/// The snippets of a key's module, in order: header, the uv search's technique record, the
/// normal source's, the lighting model's (when lit), then the two stages.
pub fn templates(key: &Key) -> Vec<Template> {
    let mut out = HEADER.to_vec();
    if key.graph.is_some() {
        out.push(GRAPH);
    }
    if let Some(mode) = technique::search_mode(key.uv_search) {
        out.extend_from_slice(technique::of_mode(mode).templates);
    }
    // A graph normal's code is the graph's (`graph_normal`), not the normal-map record's.
    if key.normal != NormalSource::Graph {
        out.extend_from_slice(technique::of_normal(key.normal).templates);
    }
    if key.silhouette == Some(crate::material::Silhouette::Curved) {
        out.push(CURVED);
    }
    if key.shadows.is_some() {
        out.push(SHADOW);
    }
    if key.depth_offset {
        out.push(DEPTH_OFFSET);
    }
    if key.fade {
        out.push(FADE);
    }
    if key.lit() {
        out.extend_from_slice(technique::lighting_model(key.model).templates);
    }
    if key.tone_map.is_some() {
        out.push(TONE_MAP);
    }
    out.extend_from_slice(&STAGES);
    out
}

/// The features of a key: every shader feature its module has. This is the one table from
/// permutation choices to shader features (as Bevy's `MeshPipelineKey` is).
pub fn flags(key: &Key) -> BTreeSet<Feature> {
    use Feature as F;
    let mut f = BTreeSet::new();
    let mut set = |feature: Feature, on: bool| {
        if on {
            f.insert(feature);
        }
    };
    let world = key.lighting == Space::World;
    let lit = key.lit();
    let uv_search = key.uv_search != UvSearch::None;
    let tangent_frame = key.tangent_frame();
    let debug_normal = key.debug == Some(DebugOutput::Normal);

    set(F::Textures, !key.slots.is_empty());
    set(F::UvDerivatives, uv_derivatives(key));
    // An unlit view that reads no runtime value has no `MaterialParams` at all (WGSL has no
    // empty structs, and an unused binding would be one more thing to bind).
    set(F::HasParams, !key.params().is_empty());
    set(F::AlbedoTexture, key.albedo.is_some());
    set(F::NeedsHeight, key.height.is_some());
    set(F::HeightTexture, matches!(key.height, Some(HeightRead::Texture { .. })));
    // Height reads get a sampler of their own where shading reads (textureSampleGrad,
    // anisotropic in pictures) share the module: anisotropy takes several taps even at an
    // explicit level 0, which would move the searches' intersections. Not where the height
    // image is itself read for shading (heights in the albedo's alpha): GLSL combines each
    // image with one sampler, so that image keeps `s_material`, drawn with anisotropy 1.
    let own_height_image = match key.height {
        Some(HeightRead::Texture { slot, .. }) => key.roles(slot).len() == 1,
        _ => false,
    };
    set(F::HeightSampler, own_height_image && uv_derivatives(key));
    set(
        F::HeightDepth,
        matches!(key.height, Some(HeightRead::Texture { depth: true, .. })),
    );
    // Declared whenever the samples view is: `fragment.wgsl` reads it, and modes that read no
    // heights report 0 fetches (found by tests/permutations.rs: TextureOnly + debug Samples).
    set(F::CountFetches, key.debug == Some(DebugOutput::Samples));

    set(F::UvSearch, uv_search);
    if let Some(mode) = technique::search_mode(key.uv_search)
        && let Stage::UvSearch { feature, .. } = technique::of_mode(mode).stage
    {
        set(feature, true);
    }
    set(F::March, key.uv_search.samples().is_some());
    set(F::Refine, key.uv_search.refine_steps().is_some());
    set(
        F::NeedsViewOffset,
        uv_search && key.uv_search != UvSearch::ParallaxLimited,
    );

    if let Stage::Normal { feature: Some(feature) } = technique::of_normal(key.normal).stage
        && key.normal != NormalSource::Graph
    {
        set(feature, true);
    }
    if let NormalSource::Map {
        space, format, green, ..
    } = key.normal
    {
        set(F::NormalMapRg, format == NormalFormat::Rg);
        set(F::NormalMapGreenDown, green == GreenAxis::Down);
        set(F::NormalObjectMap, space == NormalSpace::Object);
        set(F::NormalWorldMap, space == NormalSpace::World);
    }
    set(F::NormalGeometric, key.normal == NormalSource::Geometric);
    set(F::NormalTangentSource, key.normal.in_tangent_space());
    set(F::NeedsNormal, lit || debug_normal);

    set(F::TangentFrame, tangent_frame);
    set(F::LightingWorld, world);
    set(F::LightingTangent, !world);
    set(F::Lit, lit);
    set(F::OneLight, lit && key.lights == 1);
    set(F::LightArray, lit && key.lights > 1);
    set(F::Reflections, key.reflections);
    set(F::NeedsCamera, lit || uv_search);
    set(F::NeedsViewTs, !world && (lit || uv_search));
    // Depth offset moves the world position along the view ray, in either lighting space.
    set(F::NeedsWorldPosition, (world && (lit || uv_search)) || key.depth_offset);
    let world_normal_varying = world && (lit || tangent_frame || debug_normal);
    set(F::WorldNormalVarying, world_normal_varying);
    set(F::WorldTangentVarying, world && tangent_frame);
    set(F::NeedsWorldNormal, world_normal_varying || (!world && tangent_frame));
    set(F::DebugUv, key.debug == Some(DebugOutput::Uv));
    set(F::DebugNormal, debug_normal);
    set(F::DebugSamples, key.debug == Some(DebugOutput::Samples));
    set(F::Shadows, key.shadows.is_some());
    set(F::ShadowsSoft, key.shadows.is_some_and(|s| s.soft));
    set(F::FoundHeight, key.shadows.is_some() || key.depth_offset);
    set(F::DepthOffset, key.depth_offset);
    set(
        F::SilhouetteClip,
        key.silhouette == Some(crate::material::Silhouette::Clip),
    );
    set(
        F::SilhouetteCurved,
        key.silhouette == Some(crate::material::Silhouette::Curved),
    );
    set(
        F::LightingMetallicRoughness,
        lit && key.model == crate::material::LightingModel::MetallicRoughness,
    );
    set(F::MetallicRoughnessTexture, key.metallic_roughness.is_some());
    set(F::OcclusionTexture, key.occlusion.is_some());
    set(F::EmissiveTexture, key.emissive.is_some());
    if let Some(g) = key.graph.as_ref() {
        use crate::graph::{Expr, NormalBlend};
        use crate::material::NormalFormat as Nf;
        set(F::AlbedoGraph, g.albedo.is_some());
        set(F::HeightGraph, g.height.is_some());
        set(F::NormalGraph, g.normal.is_some());
        // The lighting slots' graphs are read only by the metallic-roughness model (planning
        // leaves them out otherwise).
        set(F::MetallicRoughnessGraph, g.metallic_roughness.is_some());
        set(F::OcclusionGraph, g.occlusion.is_some());
        set(F::EmissiveGraph, g.emissive.is_some());
        set(F::GraphUv, g.any(|e| matches!(e, Expr::Uv { .. })));
        set(
            F::GraphDecodeRgb,
            g.any(|e| matches!(e, Expr::DecodeNormal { format: Nf::Rgb, .. })),
        );
        set(
            F::GraphDecodeRg,
            g.any(|e| matches!(e, Expr::DecodeNormal { format: Nf::Rg, .. })),
        );
        set(F::GraphRemap, g.any(|e| matches!(e, Expr::Remap { .. })));
        set(F::GraphHeightBlend, g.any(|e| matches!(e, Expr::HeightBlend { .. })));
        for (feature, method) in [
            (F::GraphRnm, NormalBlend::Rnm),
            (F::GraphUdn, NormalBlend::Udn),
            (F::GraphWhiteout, NormalBlend::Whiteout),
        ] {
            set(
                feature,
                g.any(|e| matches!(e, Expr::BlendNormals { method: m, .. } if *m == method)),
            );
        }
    }
    set(F::ToneMap, key.tone_map.is_some());
    set(
        F::ToneMapPbrNeutral,
        key.tone_map == Some(crate::material::ToneMap::PbrNeutral),
    );
    set(F::ToneMapAces, key.tone_map == Some(crate::material::ToneMap::Aces));
    set(F::Fade, key.fade);
    f
}

/// Whether a key samples shading textures through `textureSampleGrad` (colour, normal, offset,
/// metallic-roughness, occlusion and emissive reads, of textures or of graphs).
fn uv_derivatives(key: &Key) -> bool {
    key.albedo.is_some()
        || key.graph.as_ref().is_some_and(|g| {
            use crate::graph::Output;
            Output::ALL.iter().any(|&o| o != Output::Height && g.root(o).is_some())
        })
        || key.metallic_roughness.is_some()
        || key.occlusion.is_some()
        || key.emissive.is_some()
        || matches!(key.normal, NormalSource::Map { .. } | NormalSource::Offset { .. })
}

/// The WGSL source of a key's module. The key is the only input: equal keys, equal text.
pub fn compose(key: &Key) -> Result<String, PreprocessError> {
    compose_templates(key, &templates(key))
}

/// The exported functions of a surface-function library.
const LIBRARY: Template = template!("library.wgsl");

/// The snippets of a key's surface-function library, in order: the header, the uv search's and
/// the normal source's records, self-shadowing where the key has it, and `library.wgsl` in the
/// place of the lighting model and the two stages.
pub fn library_templates(key: &Key) -> Vec<Template> {
    let mut out = HEADER.to_vec();
    if let Some(mode) = technique::search_mode(key.uv_search) {
        out.extend_from_slice(technique::of_mode(mode).templates);
    }
    out.extend_from_slice(technique::of_normal(key.normal).templates);
    if key.shadows.is_some() {
        out.push(SHADOW);
    }
    out.push(LIBRARY);
    out
}

/// The WGSL source of a key's surface-function library, before `emit::build_library` turns
/// the globals its functions read into their parameters. A library has no output, so it is
/// composed without the key's debug view: the surface is the same. Nor has it the distance
/// fade, whose level comes from `fs_main`'s derivatives: an engine picks its own level of detail.
pub fn compose_library(key: &Key) -> Result<String, PreprocessError> {
    let surface = Key {
        debug: None,
        fade: false,
        ..key.clone()
    };
    compose_templates(&surface, &library_templates(&surface))
}

/// `templates` preprocessed under the flags and substitutions of `key`, concatenated.
fn compose_templates(key: &Key, templates: &[Template]) -> Result<String, PreprocessError> {
    let flags = flags(key);
    let vars = variables(key, &flags);
    let mut out = String::new();
    for template in templates {
        out.push_str(&preprocess(template.file, template.text, &flags, &vars)?);
        out.push('\n');
    }
    Ok(out)
}

/// The `{{NAME}}` substitutions of a key: generated lists (bindings, fields, varyings) and
/// constants.
fn variables(key: &Key, flags: &BTreeSet<Feature>) -> BTreeMap<&'static str, String> {
    let mut vars = BTreeMap::new();
    vars.insert("KEY", key.to_string());
    vars.insert("MIN_VIEW_COS", format!("{:?}", crate::surface::MIN_VIEW_COS));
    let (min, max) = key.uv_search.samples().unwrap_or((0, 0));
    vars.insert("MIN_SAMPLES", min.to_string());
    vars.insert("MAX_SAMPLES", max.to_string());
    if let Some(shadows) = key.shadows {
        vars.insert("SHADOW_SAMPLES", shadows.samples.to_string());
    }
    if let Some(refine_steps) = key.uv_search.refine_steps() {
        vars.insert("REFINE_STEPS", refine_steps.to_string());
    }
    vars.insert(
        "CONE_MIN_STEP_TEXELS",
        format!("{:?}", technique::cpu::CONE_MIN_STEP_TEXELS),
    );
    vars.insert("MAX_MIP_START_LEVEL", technique::cpu::MAX_MIP_START_LEVEL.to_string());
    vars.insert("FADE_START_LEVEL", format!("{:?}", technique::cpu::FADE_START_LEVEL));
    vars.insert("FADE_END_LEVEL", format!("{:?}", technique::cpu::FADE_END_LEVEL));
    use crate::plan::DerivedKind;
    for (name, kind) in [
        ("CONE_TEXTURE", DerivedKind::ConeMap),
        ("MAX_PYRAMID_TEXTURE", DerivedKind::MaxPyramid),
    ] {
        if let Some(slot) = key.derived_slot(kind) {
            vars.insert(name, key.slot_variable(slot));
        }
    }
    vars.insert("LIGHT_COUNT", key.lights.to_string());
    // `#repeat` count of the per-light tangent-space code (fragment.wgsl, vertex.wgsl).
    let tangent_lights = if flags.contains(&Feature::LightingTangent) && key.lit() {
        key.lights
    } else {
        0
    };
    vars.insert("TANGENT_LIGHTS", tangent_lights.to_string());

    let mut fields = String::new();
    for param in key.params() {
        let _ = writeln!(fields, "    {}: {},", param.name(), param.wgsl_type());
    }
    vars.insert("MATERIAL_FIELDS", fields.trim_end().to_string());

    let mut bindings = String::new();
    for slot in 0..key.slots.len() {
        let roles: Vec<&str> = key.roles(slot).iter().map(|r| r.name()).collect();
        let _ = writeln!(
            bindings,
            "// slot {slot}: {}\n@group(2) @binding({}) var {}: texture_2d<f32>;",
            roles.join(", "),
            2 + slot,
            key.slot_variable(slot)
        );
    }
    vars.insert("TEXTURE_BINDINGS", bindings.trim_end().to_string());
    let role_variable = |role| key.slot_of(role).map(|s| key.slot_variable(s)).unwrap_or_default();
    use crate::plan::TextureRole;
    vars.insert("ALBEDO_TEXTURE", role_variable(TextureRole::Albedo));
    vars.insert("HEIGHT_TEXTURE", role_variable(TextureRole::Height));
    vars.insert("NORMAL_TEXTURE", role_variable(TextureRole::Normal));
    vars.insert("OFFSET_TEXTURE", role_variable(TextureRole::Offset));
    vars.insert(
        "METALLIC_ROUGHNESS_TEXTURE",
        role_variable(TextureRole::MetallicRoughness),
    );
    vars.insert("OCCLUSION_TEXTURE", role_variable(TextureRole::Occlusion));
    vars.insert("EMISSIVE_TEXTURE", role_variable(TextureRole::Emissive));
    // The lighting model's function and the surface it takes (fragment.wgsl's light loops).
    let (brdf, surface) = match key.model {
        crate::material::LightingModel::BlinnPhong => ("blinn_phong", "albedo"),
        crate::material::LightingModel::MetallicRoughness => ("metallic_roughness", "surface"),
    };
    vars.insert("BRDF", brdf.to_string());
    vars.insert("SURFACE", surface.to_string());
    if let Some(map) = key.tone_map {
        let function = match map {
            crate::material::ToneMap::PbrNeutral => "tone_map_pbr_neutral",
            crate::material::ToneMap::Aces => "tone_map_aces",
        };
        vars.insert("TONE_MAP", function.to_string());
    }
    vars.insert("MIN_ROUGHNESS", format!("{:?}", technique::cpu::MIN_ROUGHNESS));
    // The height reads' sampler, and its binding after the texture slots.
    let height_sampler = flags.contains(&Feature::HeightSampler);
    vars.insert(
        "HEIGHT_SAMPLER",
        if height_sampler { "s_height" } else { "s_material" }.to_string(),
    );
    vars.insert("HEIGHT_SAMPLER_BINDING", (2 + key.slots.len()).to_string());
    if let Some(HeightRead::Texture { channel, .. }) = key.height {
        vars.insert("HEIGHT_CHANNEL", channel.swizzle().to_string());
        // textureGather's component: the channel's index (max_mip.wgsl gathers cell corners).
        let component = "rgba".find(channel.swizzle()).unwrap_or(0);
        vars.insert("HEIGHT_GATHER_COMPONENT", component.to_string());
    }
    // The graph functions' bodies (graph::lower) and what a graph height costs in fetches.
    if let Some(g) = &key.graph {
        use crate::graph::{Output, lower};
        let variable = |slot: usize| key.slot_variable(slot);
        vars.insert("GRAPH_ALBEDO", lower::body(g, Output::Albedo, &variable));
        vars.insert("GRAPH_HEIGHT", lower::body(g, Output::Height, &variable));
        vars.insert("GRAPH_NORMAL", lower::body(g, Output::Normal, &variable));
        vars.insert(
            "GRAPH_METALLIC_ROUGHNESS",
            lower::body(g, Output::MetallicRoughness, &variable),
        );
        vars.insert("GRAPH_OCCLUSION", lower::body(g, Output::Occlusion, &variable));
        vars.insert("GRAPH_EMISSIVE", lower::body(g, Output::Emissive, &variable));
    }
    let height_fetches = match (&key.graph, key.height) {
        (Some(g), Some(HeightRead::Graph)) => g.fetches(crate::graph::Output::Height),
        _ => 1,
    };
    vars.insert("HEIGHT_FETCHES", height_fetches.to_string());
    vars.insert(
        "TANGENT_NORMAL_EXPR",
        match key.normal {
            NormalSource::Graph => "graph_normal(uv)",
            NormalSource::Height => "normal_from_height(uv)",
            NormalSource::Offset { .. } => "normal_from_offsets(uv)",
            _ => "decode_normal_map(uv)",
        }
        .to_string(),
    );
    vars.insert(
        "LAYERS_EXPR",
        if flags.contains(&Feature::March) {
            "f32(layer_count(view_ts))"
        } else {
            "0.0"
        }
        .to_string(),
    );

    // Varyings get consecutive locations, only for what the fragment stage reads.
    let mut varyings = vec![("uv".to_string(), "vec2<f32>")];
    for (feature, name, ty) in [
        (Feature::NeedsWorldPosition, "world_position", "vec3<f32>"),
        (Feature::WorldNormalVarying, "world_normal", "vec3<f32>"),
        (Feature::WorldTangentVarying, "world_tangent", "vec4<f32>"),
        (Feature::NeedsViewTs, "view_ts", "vec3<f32>"),
        (Feature::SilhouetteCurved, "curvature", "vec2<f32>"),
    ] {
        if flags.contains(&feature) {
            varyings.push((name.to_string(), ty));
        }
    }
    for i in 0..tangent_lights {
        varyings.push((format!("light_ts_{i}"), "vec3<f32>"));
    }
    let mut fields = String::new();
    for (location, (name, ty)) in varyings.iter().enumerate() {
        let _ = writeln!(fields, "    @location({location}) {name}: {ty},");
    }
    vars.insert("VERTEX_OUTPUT_FIELDS", fields.trim_end().to_string());
    vars
}
