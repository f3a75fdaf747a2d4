//! Planning: decide which features one material needs in one scene, and nothing more.
//!
//! A [`Plan`] holds only structural choices. Two materials with equal plans compile to the same
//! module; runtime values (scales, colours, shininess) live in [`Plan::params`] and never in the
//! [`Plan::key`]. Planning never touches the GPU or the file system.

pub mod permutations;

use std::fmt::Write as _;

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

/// How the texture coordinate is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UvSearch {
    None,
    Parallax,
    ParallaxLimited,
    Steep { min: u32, max: u32 },
    Occlusion { min: u32, max: u32 },
    Relief { min: u32, max: u32, refine_steps: u32 },
}

/// Where the shading normal comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NormalSource {
    Geometric,
    Offset,
    Height,
    Map {
        space: NormalSpace,
        format: NormalFormat,
        green: GreenAxis,
    },
}

/// Where heights are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HeightRead {
    /// A channel of texture slot `slot`.
    Texture { slot: usize, channel: Channel, depth: bool },
    /// `MaterialParams::height_constant`.
    Constant,
}

/// Roles a texture slot serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TextureRole {
    Albedo,
    Height,
    Normal,
    Offset,
}

impl TextureRole {
    pub const fn name(self) -> &'static str {
        match self {
            TextureRole::Albedo => "albedo",
            TextureRole::Height => "height",
            TextureRole::Normal => "normal",
            TextureRole::Offset => "offset",
        }
    }
}

/// One texture binding: one distinct image, possibly serving several roles.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureSlot {
    /// The material's name for the image.
    pub texture: String,
    pub source: TextureSource,
    /// Binding index in group 2.
    pub binding: u32,
    pub roles: Vec<TextureRole>,
}

impl TextureSlot {
    /// The WGSL variable name: `t_` and the first role.
    pub fn variable(&self) -> String {
        format!("t_{}", self.roles[0].name())
    }
}

/// One runtime value of the `MaterialParams` uniform.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub value: ParamValue,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    F32(f32),
    Vec4([f32; 4]),
}

/// Everything structural about one shader permutation.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub name: String,
    pub mode: Mode,
    pub uv_search: UvSearch,
    pub normal: NormalSource,
    pub height: Option<HeightRead>,
    /// Texture slot of the albedo, if the albedo is a texture and the output is shaded.
    pub albedo: Option<usize>,
    pub textures: Vec<TextureSlot>,
    /// Resolved lighting space (never `Auto`).
    pub lighting: LightingSpace,
    /// Lights the module loops over; 0 when unlit (debug outputs).
    pub lights: u32,
    pub reflections: bool,
    pub debug: Option<DebugOutput>,
    /// Whether the vertex stage reads a tangent and builds a TBN frame.
    pub tangent_frame: bool,
    pub params: Vec<Param>,
}

/// A planning error: the scene asks for something the material cannot do.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanError {
    pub field: &'static str,
    pub message: String,
    pub help: String,
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} (help: {})", self.field, self.message, self.help)
    }
}

/// Decides the permutation of `checked` under `needs`.
pub fn plan(checked: &CheckedMaterial, needs: SceneNeeds) -> Result<Plan, PlanError> {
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
        Mode::Steep | Mode::Occlusion | Mode::Relief => {
            let s = m.samples.expect("validated: marching modes have samples");
            match m.mode {
                Mode::Steep => UvSearch::Steep { min: s.min, max: s.max },
                Mode::Occlusion => UvSearch::Occlusion { min: s.min, max: s.max },
                _ => UvSearch::Relief {
                    min: s.min,
                    max: s.max,
                    refine_steps: m.refine_steps.unwrap_or(0),
                },
            }
        }
        _ => UvSearch::None,
    };
    let map_source = |m: &Material| {
        let map = m.normal_map.as_ref().expect("validated: a normal map");
        NormalSource::Map {
            space: map.space,
            format: map.format,
            green: map.green,
        }
    };
    let normal = match m.mode {
        Mode::TextureOnly => NormalSource::Geometric,
        Mode::OffsetVector => NormalSource::Offset,
        Mode::HeightField => NormalSource::Height,
        Mode::NormalMap => map_source(m),
        _ => match m.shading_normal.expect("validated: resolved for parallax modes") {
            ShadingNormal::NormalMap => map_source(m),
            ShadingNormal::FromHeight => NormalSource::Height,
            ShadingNormal::Geometric => NormalSource::Geometric,
        },
    };
    // Only the debug uv and sample outputs drop the normal; the albedo is only read when shaded.
    let normal = match debug {
        Some(DebugOutput::Uv | DebugOutput::Samples) => NormalSource::Geometric,
        _ => normal,
    };
    let needs_height = uv_search != UvSearch::None || normal == NormalSource::Height;

    // Texture slots: one binding per distinct image, in a fixed role order.
    let mut textures: Vec<TextureSlot> = Vec::new();
    let mut slot_for = |name: &str, role: TextureRole| -> usize {
        if let Some(i) = textures.iter().position(|t| t.texture == name) {
            textures[i].roles.push(role);
            return i;
        }
        textures.push(TextureSlot {
            texture: name.to_string(),
            source: checked.material.textures[name].clone(),
            binding: 2 + textures.len() as u32,
            roles: vec![role],
        });
        textures.len() - 1
    };
    let albedo = match (&m.albedo, lit) {
        (Some(name), true) => Some(slot_for(name, TextureRole::Albedo)),
        _ => None,
    };
    let height = match (&m.height, needs_height) {
        (Some(h), true) => Some(match &h.source {
            HeightSource::Texture(tc) => HeightRead::Texture {
                slot: slot_for(&tc.texture, TextureRole::Height),
                channel: tc.channel,
                depth: h.kind == HeightMapKind::Depth,
            },
            HeightSource::Constant(_) => HeightRead::Constant,
        }),
        _ => None,
    };
    if let NormalSource::Map { .. } = normal {
        slot_for(&m.normal_map.as_ref().expect("validated").texture, TextureRole::Normal);
    }
    if normal == NormalSource::Offset {
        slot_for(&m.offset_map.as_ref().expect("validated").texture, TextureRole::Offset);
    }

    let world_only_map = matches!(
        normal,
        NormalSource::Map {
            space: NormalSpace::Object | NormalSpace::World,
            ..
        }
    );
    let tangent_normal = matches!(
        normal,
        NormalSource::Offset
            | NormalSource::Height
            | NormalSource::Map {
                space: NormalSpace::Tangent,
                ..
            }
    );
    // Tangent-space lighting only pays when a tangent frame exists anyway: with a geometric
    // normal and no uv search it would add a tangent attribute and a TBN just to light.
    let frame_for_lighting_only = lit && uv_search == UvSearch::None && !tangent_normal;
    let lighting = match m.lighting.space {
        LightingSpace::Auto => {
            if reflections || world_only_map || frame_for_lighting_only || lights > AUTO_TANGENT_SPACE_MAX_LIGHTS {
                LightingSpace::World
            } else {
                LightingSpace::Tangent
            }
        }
        space => space,
    };
    if lighting == LightingSpace::Tangent {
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
    let tangent_frame = uv_search != UvSearch::None || tangent_normal || (lighting == LightingSpace::Tangent && lit);

    // Runtime values: only those that some code reads.
    let mut params = Vec::new();
    let mut push = |name, value| params.push(Param { name, value });
    if lit {
        let c = m.base_color;
        push("base_color", ParamValue::Vec4([c[0], c[1], c[2], 1.0]));
        push("ambient", ParamValue::F32(m.lighting.ambient));
        push("specular", ParamValue::F32(m.lighting.specular));
        push("shininess", ParamValue::F32(m.lighting.shininess));
        if reflections {
            push("reflectivity", ParamValue::F32(m.lighting.reflectivity));
        }
    }
    if let (Some(h), Some(read)) = (&m.height, height) {
        push("height_scale", ParamValue::F32(h.scale));
        push("height_bias", ParamValue::F32(h.bias));
        if read == HeightRead::Constant
            && let HeightSource::Constant(value) = h.source
        {
            push("height_constant", ParamValue::F32(value));
        }
    }
    if normal == NormalSource::Offset {
        push(
            "offset_strength",
            ParamValue::F32(m.offset_map.as_ref().expect("validated").strength),
        );
    }
    drop(push);

    Ok(Plan {
        name: checked.name.clone(),
        mode: m.mode,
        uv_search,
        normal,
        height,
        albedo,
        textures,
        lighting,
        lights,
        reflections,
        debug,
        tangent_frame,
        params,
    })
}

impl Plan {
    /// The permutation key: every structural choice, no runtime value, no names. Equal keys
    /// mean equal modules.
    pub fn key(&self) -> String {
        let mut key = String::from(self.mode.key());
        match self.uv_search {
            UvSearch::Steep { min, max } | UvSearch::Occlusion { min, max } => {
                let _ = write!(key, "-s{min}-{max}");
            }
            UvSearch::Relief { min, max, refine_steps } => {
                let _ = write!(key, "-s{min}-{max}-r{refine_steps}");
            }
            _ => {}
        }
        key.push_str(match self.normal {
            NormalSource::Geometric => ".ngeo",
            NormalSource::Offset => ".noff",
            NormalSource::Height => ".nhgt",
            NormalSource::Map { .. } => ".nmap",
        });
        if let NormalSource::Map { space, format, green } = self.normal {
            let _ = write!(
                key,
                "-{}{}{}",
                match space {
                    NormalSpace::Tangent => "ts",
                    NormalSpace::Object => "os",
                    NormalSpace::World => "ws",
                },
                match format {
                    NormalFormat::Rgb => "",
                    NormalFormat::Rg => "-rg",
                },
                match green {
                    GreenAxis::Up => "",
                    GreenAxis::Down => "-gd",
                }
            );
        }
        match self.height {
            Some(HeightRead::Texture { slot, channel, depth }) => {
                let _ = write!(
                    key,
                    ".h{slot}{}{}",
                    channel.swizzle(),
                    if depth { "-depth" } else { "" }
                );
            }
            Some(HeightRead::Constant) => key.push_str(".hconst"),
            None => {}
        }
        if let Some(slot) = self.albedo {
            let _ = write!(key, ".a{slot}");
        }
        let _ = write!(key, ".tex{}", self.textures.len());
        key.push_str(match self.lighting {
            LightingSpace::Tangent => ".lt",
            _ => ".lw",
        });
        let _ = write!(key, "{}", self.lights);
        if self.reflections {
            key.push_str(".refl");
        }
        if let Some(debug) = self.debug {
            key.push_str(match debug {
                DebugOutput::Uv => ".dbg-uv",
                DebugOutput::Normal => ".dbg-normal",
                DebugOutput::Samples => ".dbg-samples",
            });
        }
        key
    }

    /// Value of a runtime parameter by name.
    pub fn param(&self, name: &str) -> Option<ParamValue> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }
}
