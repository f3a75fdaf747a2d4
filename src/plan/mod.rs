//! Planning: decide which features one material needs in one scene, and nothing more.
//!
//! A [`Plan`] holds only structural choices. Two materials with equal plans compile to the same
//! module; runtime values (scales, colours, shininess) live in [`Plan::params`] and never in the
//! [`Plan::key`]. Planning never touches the GPU or the file system.

mod key;
pub mod permutations;

pub use key::{
    DerivedKind, HeightRead, Key, NormalSource, ParamName, ShadowKey, SlotKind, Space, TextureRole, UvSearch,
};

use crate::material::*;

/// Lights up to this count are lit in tangent space by `LightingSpace::Auto` (when there are no
/// reflections): each light costs one interpolated vector and one 3x3 transform per vertex,
/// against per-pixel TBN and light-vector work for world space. 7 is where `relief
/// lighting-cost` found tangent space faster on both a sparse and a dense mesh, on lavapipe;
/// at 8 the dense mesh was slower (`docs/lighting-space.md`). A GPU may put the line lower.
pub const AUTO_TANGENT_SPACE_MAX_LIGHTS: u32 = 7;

/// What a scene asks of a material beyond the material itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SceneNeeds {
    /// Number of lights the module loops over (0 for debug outputs, which are unlit).
    pub lights: u32,
    /// Whether an environment reflection is added.
    pub reflections: bool,
}

impl Default for SceneNeeds {
    fn default() -> Self {
        SceneNeeds {
            lights: 1,
            reflections: false,
        }
    }
}

/// One texture binding: one distinct image (or an image derived from one), possibly serving
/// several roles. `plan.textures[i]` is the image of `plan.key.slots[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureSlot {
    /// The material's name for the image (for a derived slot: the image it is built from).
    pub texture: String,
    /// Where the image comes from.
    pub source: TextureSource,
    /// Binding index in group 2.
    pub binding: u32,
    /// What the slot is read for (from the key).
    pub roles: Vec<TextureRole>,
    /// A declared image or a derived one (as the key has it).
    pub kind: SlotKind,
    /// How its RGB relates to light: `Srgb` slots are uploaded in an sRGB format, which the
    /// GPU decodes on sampling (no shader code, so not in the key). See [`color_space`].
    pub color_space: ColorSpace,
}

/// The colour space of a slot: the material's `color_spaces` entry for the image if it has
/// one; otherwise a procedural texture's authored space
/// ([`crate::surface::procedural::ProceduralOutput::authored_space`]), and for a file `Srgb`
/// exactly when the slot is read as colour (albedo) and nothing reads its RGB as data (a
/// normal or offset map, or heights from r, g or b; heights in alpha are fine: sRGB formats
/// leave alpha linear). Derived slots (acceleration data) are `Linear`.
pub fn color_space(key: &Key, slot: usize, m: &Material, image: &str) -> ColorSpace {
    if matches!(key.slots.get(slot), Some(SlotKind::Derived { .. })) {
        return ColorSpace::Linear;
    }
    if let Some(space) = m.color_spaces.get(image) {
        return *space;
    }
    match m.textures.get(image) {
        Some(TextureSource::Procedural(p)) => p.output.authored_space(),
        _ => {
            let roles = key.roles(slot);
            let data_in_rgb = roles.iter().any(|role| match role {
                TextureRole::Albedo | TextureRole::Emissive => false,
                TextureRole::Height => !matches!(
                    key.height,
                    Some(HeightRead::Texture {
                        channel: Channel::A,
                        ..
                    })
                ),
                TextureRole::Normal | TextureRole::Offset | TextureRole::MetallicRoughness | TextureRole::Occlusion => {
                    true
                }
            });
            let colour = roles.contains(&TextureRole::Albedo) || roles.contains(&TextureRole::Emissive);
            if colour && !data_in_rgb {
                ColorSpace::Srgb
            } else {
                ColorSpace::Linear
            }
        }
    }
}

impl TextureSlot {
    /// The WGSL variable name: `t_` and the first role (a derived slot: its kind's name).
    pub fn variable(&self) -> String {
        match (self.kind, self.roles.first()) {
            (SlotKind::Derived { kind, .. }, _) => format!("t_{}", kind.name()),
            (SlotKind::Image, Some(role)) => format!("t_{}", role.name()),
            (SlotKind::Image, None) => format!("t_slot{}", self.binding - 2),
        }
    }
}

/// One runtime value of the `MaterialParams` uniform.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The field.
    pub name: ParamName,
    /// Its value.
    pub value: ParamValue,
}

/// A runtime value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    /// An `f32` field.
    F32(f32),
    /// A `vec4<f32>` field.
    Vec4([f32; 4]),
}

/// One material planned for one scene: the permutation [`Key`] (all that reaches the module)
/// and what fills the module's bindings (images, runtime values).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The material's name (outputs are named after it; the module never sees it).
    pub name: String,
    /// Every structural choice: the only input of composition.
    pub key: Key,
    /// The image of each key slot, same order.
    pub textures: Vec<TextureSlot>,
    /// The values of `key.params()`, same order.
    pub params: Vec<Param>,
    /// What each material-graph uniform `gN` holds: the node (a `Param` node's name; `.row0` /
    /// `.row1` of a uv transform), so an engine can set it by name. Names never reach the key.
    pub graph_names: Vec<String>,
}

/// A planning error: the scene asks for something the material cannot do.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanError {
    /// The material field the error is about.
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
    /// What would be right.
    pub help: String,
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} (help: {})", self.field, self.message, self.help)
    }
}

/// Decides the permutation of `checked` under `needs`.
pub fn plan<'m>(checked: &'m CheckedMaterial, needs: SceneNeeds) -> Result<Plan, PlanError> {
    let m = &checked.material;
    if needs.lights > MAX_LIGHTS {
        return Err(PlanError {
            field: "lights",
            message: format!("{} lights requested, more than the cap of {MAX_LIGHTS}", needs.lights),
            help: format!("use at most {MAX_LIGHTS} lights"),
        });
    }
    let debug = m.debug;
    let lit = debug.is_none();
    let lights = if lit { needs.lights } else { 0 };
    let reflections = lit && needs.reflections;

    let uv_search = match m.mode {
        Mode::Parallax => UvSearch::Parallax,
        Mode::ParallaxLimited => UvSearch::ParallaxLimited,
        Mode::Steep | Mode::Occlusion | Mode::Relief | Mode::ConeStep | Mode::MaxMip => {
            let s = m.samples.expect("validated: marching modes have samples");
            match m.mode {
                Mode::Steep => UvSearch::Steep { min: s.min, max: s.max },
                Mode::Occlusion => UvSearch::Occlusion { min: s.min, max: s.max },
                Mode::MaxMip => UvSearch::MaxMip { min: s.min, max: s.max },
                Mode::ConeStep => UvSearch::ConeStep {
                    min: s.min,
                    max: s.max,
                    refine_steps: m.refine_steps.unwrap_or(0),
                },
                _ => UvSearch::Relief {
                    min: s.min,
                    max: s.max,
                    refine_steps: m.refine_steps.unwrap_or(0),
                },
            }
        }
        _ => UvSearch::None,
    };
    // The normal's kind first; its texture slot is assigned below, in role order.
    #[derive(PartialEq)]
    enum Normal {
        Geometric,
        Offset,
        Height,
        Map,
    }
    let normal = match m.mode {
        Mode::TextureOnly => Normal::Geometric,
        Mode::OffsetVector => Normal::Offset,
        Mode::HeightField => Normal::Height,
        Mode::NormalMap => Normal::Map,
        _ => match m.shading_normal.expect("validated: resolved for parallax modes") {
            ShadingNormal::NormalMap => Normal::Map,
            ShadingNormal::FromHeight => Normal::Height,
            ShadingNormal::Geometric => Normal::Geometric,
        },
    };
    // Only the debug uv and sample outputs drop the normal; the albedo is only read when shaded.
    let normal = match debug {
        Some(DebugOutput::Uv | DebugOutput::Samples) => Normal::Geometric,
        _ => normal,
    };
    let needs_height = uv_search != UvSearch::None || normal == Normal::Height;

    // The lighting model: an unlit view reads none of the metallic-roughness inputs.
    let model = if lit {
        m.lighting.model
    } else {
        LightingModel::BlinnPhong
    };
    let pbr = model == LightingModel::MetallicRoughness;

    // The material graph: the nodes the slots this permutation reads name (crate::graph).
    let nodes = crate::graph::Outputs::of(m);
    let outputs = crate::graph::Outputs {
        albedo: nodes.albedo.filter(|_| lit),
        height: nodes.height.filter(|_| needs_height),
        normal: nodes.normal.filter(|_| normal == Normal::Map),
        metallic_roughness: nodes.metallic_roughness.filter(|_| pbr),
        occlusion: nodes.occlusion.filter(|_| pbr),
        emissive: nodes.emissive.filter(|_| pbr),
    };
    let mut graph = (outputs != Default::default()).then(|| crate::graph::build(&m.graph, outputs));
    // The material's name of a graph image (validated: a declared texture).
    let texture_name = |name: &str| -> &'m str {
        m.textures
            .get_key_value(name)
            .map(|(k, _)| k.as_str())
            .expect("validated: graph nodes read declared textures")
    };
    // The images each graph slot fetches, in fetch order (image indices before slots exist).
    let graph_images = |output| -> Vec<&'m str> {
        graph.as_ref().map_or(Vec::new(), |g| {
            g.key
                .fetched_slots(output)
                .into_iter()
                .map(|image| texture_name(&g.images[image]))
                .collect()
        })
    };
    let albedo_images = graph_images(crate::graph::Output::Albedo);
    let height_images = graph_images(crate::graph::Output::Height);
    let normal_images = graph_images(crate::graph::Output::Normal);
    let metallic_roughness_images = graph_images(crate::graph::Output::MetallicRoughness);
    let occlusion_images = graph_images(crate::graph::Output::Occlusion);
    let emissive_images = graph_images(crate::graph::Output::Emissive);

    // Texture slots: one binding per distinct image, assigned in role order (albedo, height,
    // normal, offset), so the key's slot numbers say which image each role reads.
    let mut images: Vec<&str> = Vec::new();
    let mut slot_for = |name: &'m str| -> usize {
        if let Some(i) = images.iter().position(|t| *t == name) {
            return i;
        }
        images.push(name);
        images.len() - 1
    };
    albedo_images.iter().for_each(|name| _ = slot_for(name));
    let albedo = match (&m.albedo, lit) {
        (Some(_), true) if outputs.albedo.is_some() => None,
        (Some(name), true) => Some(slot_for(name)),
        _ => None,
    };
    height_images.iter().for_each(|name| _ = slot_for(name));
    let height = match (&m.height, needs_height) {
        (Some(_), true) if outputs.height.is_some() => Some(HeightRead::Graph),
        (Some(h), true) => Some(match &h.source {
            HeightSource::Texture(tc) => HeightRead::Texture {
                slot: slot_for(&tc.texture),
                channel: tc.channel,
                depth: h.kind == HeightMapKind::Depth,
            },
            HeightSource::Constant(_) => HeightRead::Constant,
        }),
        _ => None,
    };
    let normal = match normal {
        Normal::Geometric => NormalSource::Geometric,
        Normal::Height => NormalSource::Height,
        Normal::Map if outputs.normal.is_some() => {
            normal_images.iter().for_each(|name| _ = slot_for(name));
            NormalSource::Graph
        }
        Normal::Map => {
            let map = m.normal_map.as_ref().expect("validated: a normal map");
            NormalSource::Map {
                slot: slot_for(&map.texture),
                space: map.space,
                format: map.format,
                green: map.green,
            }
        }
        Normal::Offset => NormalSource::Offset {
            slot: slot_for(&m.offset_map.as_ref().expect("validated: an offset map").texture),
        },
    };
    // Metallic-roughness inputs come last in role order, so Blinn-Phong materials keep their
    // slots. A slot that names a graph node has its images here and no slot of its own.
    let metallic_roughness = match (&m.lighting.metallic_roughness, pbr) {
        (Some(_), true) if outputs.metallic_roughness.is_some() => {
            metallic_roughness_images.iter().for_each(|name| _ = slot_for(name));
            None
        }
        (Some(name), true) => Some(slot_for(name)),
        _ => None,
    };
    let occlusion = match (&m.lighting.occlusion, pbr) {
        (Some(_), true) if outputs.occlusion.is_some() => {
            occlusion_images.iter().for_each(|name| _ = slot_for(name));
            None
        }
        (Some(o), true) => Some(slot_for(&o.texture)),
        _ => None,
    };
    let emissive = match (&m.lighting.emissive_texture, pbr) {
        (Some(_), true) if outputs.emissive.is_some() => {
            emissive_images.iter().for_each(|name| _ = slot_for(name));
            None
        }
        (Some(name), true) => Some(slot_for(name)),
        _ => None,
    };
    if let Some(g) = &mut graph {
        g.key.slots = g.images.iter().map(|name| slot_for(texture_name(name))).collect();
    }
    drop(slot_for);

    let world_only_map = matches!(
        normal,
        NormalSource::Map {
            space: NormalSpace::Object | NormalSpace::World,
            ..
        }
    );
    // Tangent-space lighting only pays when a tangent frame exists anyway: with a geometric
    // normal and no uv search it would add a tangent attribute and a TBN just to light.
    let frame_for_lighting_only = lit && uv_search == UvSearch::None && !normal.in_tangent_space();
    let lighting = match m.lighting.space {
        LightingSpace::Auto => {
            if reflections || world_only_map || frame_for_lighting_only || lights > AUTO_TANGENT_SPACE_MAX_LIGHTS {
                Space::World
            } else {
                Space::Tangent
            }
        }
        LightingSpace::Tangent => Space::Tangent,
        LightingSpace::World => Space::World,
    };
    if lighting == Space::Tangent {
        if reflections {
            return Err(PlanError {
                field: "lighting.space",
                message: "reflections need world-space lighting; this material asks for tangent space".into(),
                help: "use `space: World` or `space: Auto`".into(),
            });
        }
        if lights > MAX_TANGENT_SPACE_LIGHTS {
            return Err(PlanError {
                field: "lighting.space",
                message: format!(
                    "{lights} lights do not fit tangent-space lighting (at most {MAX_TANGENT_SPACE_LIGHTS} interpolated light vectors)"
                ),
                help: "use `space: World` or `space: Auto`".into(),
            });
        }
    }
    // An unlit view with no uv search and no normal output reads nothing in either space: one
    // space for it keeps the key canonical (one module, one key; tests/permutations.rs).
    let lighting = if !lit && uv_search == UvSearch::None && debug != Some(DebugOutput::Normal) {
        Space::World
    } else {
        lighting
    };

    // Acceleration data comes last, derived from the height texture's slot (validated: these
    // searches read heights from a texture).
    let mut slots = vec![SlotKind::Image; images.len()];
    let mut sources: Vec<&str> = images.clone();
    if let (Some(kind), Some(HeightRead::Texture { slot, .. })) = (uv_search.derived(), height) {
        slots.push(SlotKind::Derived { kind, from: slot });
        sources.push(images[slot]);
    }
    let key = Key {
        uv_search,
        normal,
        height,
        albedo,
        slots,
        lighting,
        lights,
        reflections,
        debug,
        // Shadows darken lights: an unlit view (or a scene without lights) has none to darken.
        shadows: m.shadows.filter(|_| lit && lights > 0).map(|s| ShadowKey {
            samples: s.samples,
            soft: s.soft,
        }),
        depth_offset: m.depth_offset && uv_search != UvSearch::None,
        silhouette: m.silhouette.filter(|_| uv_search != UvSearch::None),
        // The level is measured on the height texture (a constant field has no footprint).
        fade: m.distance_fade
            && matches!(height, Some(HeightRead::Texture { .. }))
            && matches!(
                uv_search,
                UvSearch::Steep { .. } | UvSearch::Occlusion { .. } | UvSearch::Relief { .. }
            ),
        model,
        metallic_roughness,
        occlusion,
        emissive,
        graph: graph.as_ref().map(|g| g.key.clone()),
        // A debug view writes raw quantities: nothing to tone map.
        tone_map: m.lighting.tone_map.filter(|_| lit),
    };
    let textures = sources
        .iter()
        .enumerate()
        .map(|(slot, name)| TextureSlot {
            texture: name.to_string(),
            source: m.textures[*name].clone(),
            binding: 2 + slot as u32,
            roles: key.roles(slot),
            kind: key.slots[slot],
            color_space: color_space(&key, slot, m, name),
        })
        .collect();
    // Runtime values: exactly the fields the key declares.
    let params = key
        .params()
        .into_iter()
        .map(|name| Param {
            name,
            value: match name {
                ParamName::Graph(i) => {
                    ParamValue::Vec4(graph.as_ref().expect("the key has a graph").values[i as usize])
                }
                _ => param_value(m, name),
            },
        })
        .collect();
    Ok(Plan {
        name: checked.name.clone(),
        key,
        textures,
        params,
        graph_names: graph.map_or(Vec::new(), |g| g.names),
    })
}

/// The material's value of a `MaterialParams` field.
fn param_value(m: &Material, name: ParamName) -> ParamValue {
    let height = || {
        m.height
            .as_ref()
            .expect("the key reads heights only when there are some")
    };
    ParamValue::F32(match name {
        ParamName::BaseColor => {
            let c = m.base_color;
            return ParamValue::Vec4([c[0], c[1], c[2], 1.0]);
        }
        ParamName::Ambient => m.lighting.ambient,
        ParamName::Specular => m.lighting.specular,
        ParamName::Shininess => m.lighting.shininess,
        ParamName::Reflectivity => m.lighting.reflectivity,
        ParamName::HeightScale => height().scale,
        ParamName::HeightBias => height().bias,
        ParamName::HeightConstant => match height().source {
            HeightSource::Constant(value) => value,
            HeightSource::Texture(_) => unreachable!("height_constant is read only for constant heights"),
        },
        ParamName::OffsetStrength => m.offset_map.as_ref().expect("validated: an offset map").strength,
        ParamName::Metallic => m.lighting.metallic,
        ParamName::Roughness => m.lighting.roughness,
        ParamName::Emissive => {
            let e = m.lighting.emissive;
            return ParamValue::Vec4([e[0], e[1], e[2], 0.0]);
        }
        ParamName::OcclusionStrength => {
            m.lighting
                .occlusion
                .as_ref()
                .expect("the key reads it only with occlusion")
                .strength
        }
        ParamName::Graph(_) => unreachable!("graph uniforms come from the lowered graph"),
        ParamName::ShadowSoftness => {
            m.shadows
                .expect("the key reads softness only for soft shadows")
                .softness
        }
    })
}

impl Plan {
    /// Value of a runtime parameter.
    pub fn param(&self, name: ParamName) -> Option<ParamValue> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }
}
