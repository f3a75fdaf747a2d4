//! The permutation key: every structural choice of one shader module, as types.
//!
//! A [`Key`] is the only input of [`crate::compose::compose`]: nothing reaches a module that the
//! key does not hold, so equal keys give byte-identical modules, and the key is canonical (two
//! materials that compile to the same module have equal keys; `tests/permutations.rs` checks
//! both directions over every structural permutation). Runtime values (scales, colours) and
//! names (the material's, its textures') are not in it.
//!
//! # String form
//!
//! [`Key`]'s `Display` is the readable name used for module files, manifests and snapshots.
//! It is derived from the fields and nothing else, one `.`-separated part per axis:
//!
//! ```text
//! TECHNIQUE[-sMIN-MAX][-rSTEPS]   the uv search (technique record key; sample counts; refinement)
//! .nSOURCE[@SLOT][-SPACE][-rg][-gd]  shading normal: geo, off, hgt or map; map space ts/os/ws
//! [.hSLOTCHANNEL[-depth] | .hconst]  where heights are read
//! [.aSLOT]                        albedo texture slot
//! .texN[+DERIVED@SLOT...]         texture slots (derived ones named)
//! .lt|.lwLIGHTS                   lighting space and light count
//! [.pbr[-mrSLOT][-aoSLOT][-emSLOT]] metallic-roughness lighting; its texture slots
//! [.refl] [.dbg-uv|.dbg-normal|.dbg-samples]
//! [.shSAMPLES[-soft]] [.zoff] [.clip|.curved]  self-shadowing, depth offset, silhouettes
//! [.g[EXPR,...][-aN][-hN][-nN][-mrN][-aoN][-emN]]  the material graph (`crate::graph::GraphKey`)
//! [.tm-neutral | .tm-aces]         tone map of the lit colour (Khronos PBR Neutral, ACES fit)
//! [.fade]                         distance fade to normal mapping (fade.wgsl)
//! ```
//!
//! With a graph, the normal part is `.ngraph` and the height part `.hgraph`.
//!
//! For example `parallax.nmap@1-ts.h1a.a0.tex2.lt1`: parallax mapping, a tangent-space normal
//! map in slot 1, heights from the alpha of slot 1, albedo in slot 0, one light in tangent space.

use std::fmt;

use crate::material::{Channel, DebugOutput, GreenAxis, LightingModel, NormalFormat, NormalSpace, Silhouette, ToneMap};
use crate::technique;

/// How the texture coordinate is found (the technique's search and its loop bounds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UvSearch {
    /// The interpolated uv.
    None,
    /// One height fetch, `uv + h v.xy / v.z` (Kaneko et al. 2001).
    Parallax,
    /// One height fetch, `uv + h v.xy` (Welsh 2004).
    ParallaxLimited,
    /// A layer march (McGuire and McGuire 2005).
    Steep {
        /// Fewest layers (seen head-on).
        min: u32,
        /// Most layers (seen edge-on), and the loop bound.
        max: u32,
    },
    /// A layer march and a secant (Tatarchuk 2006).
    Occlusion {
        /// Fewest layers (seen head-on).
        min: u32,
        /// Most layers (seen edge-on), and the loop bound.
        max: u32,
    },
    /// A layer march and a binary search (Policarpo et al. 2005).
    Relief {
        /// Fewest layers (seen head-on).
        min: u32,
        /// Most layers (seen edge-on), and the loop bound.
        max: u32,
        /// Binary-search steps after the march.
        refine_steps: u32,
    },
    /// Cone steps on a derived cone map, then a binary search of the last bracket (Dummer 2006;
    /// Policarpo and Oliveira 2007).
    ConeStep {
        /// Fewest steps (seen head-on).
        min: u32,
        /// Most steps (seen edge-on), and the loop bound.
        max: u32,
        /// Binary-search steps after the cone steps.
        refine_steps: u32,
    },
    /// A max-pyramid traversal with an exact cell hit (Tevs et al. 2008).
    MaxMip {
        /// Fewest iterations (seen head-on).
        min: u32,
        /// Most iterations, and the loop bound.
        max: u32,
    },
}

impl UvSearch {
    /// `(min, max)` layer counts of a marching search.
    pub const fn samples(self) -> Option<(u32, u32)> {
        match self {
            UvSearch::Steep { min, max }
            | UvSearch::Occlusion { min, max }
            | UvSearch::Relief { min, max, .. }
            | UvSearch::ConeStep { min, max, .. }
            | UvSearch::MaxMip { min, max } => Some((min, max)),
            _ => None,
        }
    }

    /// Binary-search steps of a search that refines its last bracket.
    pub const fn refine_steps(self) -> Option<u32> {
        match self {
            UvSearch::Relief { refine_steps, .. } | UvSearch::ConeStep { refine_steps, .. } => Some(refine_steps),
            _ => None,
        }
    }

    /// The acceleration texture the search reads, derived from the height texture.
    pub const fn derived(self) -> Option<DerivedKind> {
        match self {
            UvSearch::ConeStep { .. } => Some(DerivedKind::ConeMap),
            UvSearch::MaxMip { .. } => Some(DerivedKind::MaxPyramid),
            _ => None,
        }
    }
}

/// Self-shadowing of the height field: the loop bound and the code path (hard or soft).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShadowKey {
    /// Height samples along each light ray (the loop bound).
    pub samples: u32,
    /// Soft penumbrae (Tatarchuk 2006) instead of hard shadows (Policarpo et al. 2005).
    pub soft: bool,
}

/// Where the shading normal comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NormalSource {
    /// The interpolated vertex normal.
    Geometric,
    /// Blinn's offset-vector map in texture slot `slot`.
    Offset {
        /// The texture slot of the map.
        slot: usize,
    },
    /// Central differences of the height field.
    Height,
    /// A normal map in texture slot `slot`.
    Map {
        /// The texture slot of the map.
        slot: usize,
        /// The space its vectors are in.
        space: NormalSpace,
        /// Three channels, or two with z reconstructed.
        format: NormalFormat,
        /// Which way its green points.
        green: GreenAxis,
    },
    /// The material graph's normal (`Key::graph`'s `normal`, tangent space).
    Graph,
}

impl NormalSource {
    /// Whether the normal is expressed in tangent space (and so needs a tangent frame).
    pub const fn in_tangent_space(self) -> bool {
        matches!(
            self,
            NormalSource::Offset { .. }
                | NormalSource::Height
                | NormalSource::Graph
                | NormalSource::Map {
                    space: NormalSpace::Tangent,
                    ..
                }
        )
    }
}

/// Where heights are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HeightRead {
    /// A channel of texture slot `slot`; `depth` maps store `1 - h`.
    Texture {
        /// The texture slot read.
        slot: usize,
        /// The channel read.
        channel: Channel,
        /// A depth map (white = low).
        depth: bool,
    },
    /// `MaterialParams::height_constant`.
    Constant,
    /// The material graph's height (`Key::graph`'s `height`).
    Graph,
}

/// The space lighting is evaluated in, once `Auto` is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Space {
    /// L and V move to tangent space per vertex and are interpolated.
    Tangent,
    /// The shading normal moves to world space per pixel.
    World,
}

/// A texture that relief computes from another slot's image before rendering (acceleration
/// data for the search modes, `surface::accel`), built from the height channel the key reads
/// (depth maps converted). Each gets a binding, a key part, a layout entry and a manifest line
/// like any declared image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DerivedKind {
    /// Conservative cone ratios per bilinear cell ([`crate::surface::ConeMap::texture`]).
    ConeMap,
    /// Levels 1 and up of the max pyramid in one atlas ([`crate::surface::MaxPyramid::atlas`]).
    MaxPyramid,
}

impl DerivedKind {
    /// The name in keys and manifests (and of the WGSL variable, `t_<name>`).
    pub const fn name(self) -> &'static str {
        match self {
            DerivedKind::ConeMap => "cone",
            DerivedKind::MaxPyramid => "maxmip",
        }
    }
}

/// What one texture binding holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SlotKind {
    /// An image the material declares.
    Image,
    /// An image computed from the declared image of slot `from`.
    Derived {
        /// What is computed.
        kind: DerivedKind,
        /// The slot whose image it is computed from.
        from: usize,
    },
}

/// What a texture slot is read for; a slot serves one or more roles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TextureRole {
    /// The base colour.
    Albedo,
    /// The height (or depth) field.
    Height,
    /// A normal map.
    Normal,
    /// Blinn's offset-vector map.
    Offset,
    /// glTF's metallic-roughness texture (G roughness, B metallic).
    MetallicRoughness,
    /// glTF's occlusion texture (R).
    Occlusion,
    /// glTF's emissive texture (RGB colour, scales `emissive`).
    Emissive,
}

impl TextureRole {
    /// In the order slots are planned (and so the first role names the WGSL variable).
    pub const ALL: [TextureRole; 7] = [
        TextureRole::Albedo,
        TextureRole::Height,
        TextureRole::Normal,
        TextureRole::Offset,
        TextureRole::MetallicRoughness,
        TextureRole::Occlusion,
        TextureRole::Emissive,
    ];

    /// The role's name (`t_<name>` is the WGSL variable of the slot it comes first in).
    pub const fn name(self) -> &'static str {
        match self {
            TextureRole::Albedo => "albedo",
            TextureRole::Height => "height",
            TextureRole::Normal => "normal",
            TextureRole::Offset => "offset",
            TextureRole::MetallicRoughness => "metallic_roughness",
            TextureRole::Occlusion => "occlusion",
            TextureRole::Emissive => "emissive",
        }
    }
}

/// A field of the `MaterialParams` uniform.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ParamName {
    /// Linear RGB multiplier of the albedo (`vec4`, w = 1).
    BaseColor,
    /// Ambient light, as a fraction of the albedo.
    Ambient,
    /// Blinn-Phong specular weight.
    Specular,
    /// Blinn-Phong exponent.
    Shininess,
    /// Weight of the environment reflection.
    Reflectivity,
    /// Height of white, in uv units.
    HeightScale,
    /// Offset of the whole field, in uv units.
    HeightBias,
    /// The height of a constant field.
    HeightConstant,
    /// Multiplier of Blinn's offsets.
    OffsetStrength,
    /// How fast a soft shadow darkens with the occluder's height excess.
    ShadowSoftness,
    /// Metalness factor (metallic-roughness lighting).
    Metallic,
    /// Perceptual roughness factor (metallic-roughness lighting).
    Roughness,
    /// Emitted linear RGB (`vec4`, w = 0; metallic-roughness lighting).
    Emissive,
    /// Strength of the occlusion texture.
    OcclusionStrength,
    /// Uniform `gN` of the material graph (`vec4`: a constant, a parameter, a uv-transform row).
    Graph(u8),
}

/// The field names of the graph's uniforms (`ParamName::Graph`), as many as the node cap
/// allows (a uv transform takes two).
const GRAPH_FIELDS: [&str; 2 * crate::material::MAX_GRAPH_NODES] = [
    "g0", "g1", "g2", "g3", "g4", "g5", "g6", "g7", "g8", "g9", "g10", "g11", "g12", "g13", "g14", "g15", "g16", "g17",
    "g18", "g19", "g20", "g21", "g22", "g23", "g24", "g25", "g26", "g27", "g28", "g29", "g30", "g31", "g32", "g33",
    "g34", "g35", "g36", "g37", "g38", "g39", "g40", "g41", "g42", "g43", "g44", "g45", "g46", "g47", "g48", "g49",
    "g50", "g51", "g52", "g53", "g54", "g55", "g56", "g57", "g58", "g59", "g60", "g61", "g62", "g63",
];

impl ParamName {
    /// Every field, in declaration order.
    pub const ALL: [ParamName; 14] = [
        ParamName::BaseColor,
        ParamName::Ambient,
        ParamName::Specular,
        ParamName::Shininess,
        ParamName::Reflectivity,
        ParamName::HeightScale,
        ParamName::HeightBias,
        ParamName::HeightConstant,
        ParamName::OffsetStrength,
        ParamName::ShadowSoftness,
        ParamName::Metallic,
        ParamName::Roughness,
        ParamName::Emissive,
        ParamName::OcclusionStrength,
    ];

    /// The field a WGSL name stands for.
    pub fn from_name(name: &str) -> Option<ParamName> {
        if let Some(i) = GRAPH_FIELDS.iter().position(|f| *f == name) {
            return Some(ParamName::Graph(i as u8));
        }
        ParamName::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The WGSL field name.
    pub const fn name(self) -> &'static str {
        match self {
            ParamName::BaseColor => "base_color",
            ParamName::Ambient => "ambient",
            ParamName::Specular => "specular",
            ParamName::Shininess => "shininess",
            ParamName::Reflectivity => "reflectivity",
            ParamName::HeightScale => "height_scale",
            ParamName::HeightBias => "height_bias",
            ParamName::HeightConstant => "height_constant",
            ParamName::OffsetStrength => "offset_strength",
            ParamName::ShadowSoftness => "shadow_softness",
            ParamName::Metallic => "metallic",
            ParamName::Roughness => "roughness",
            ParamName::Emissive => "emissive",
            ParamName::OcclusionStrength => "occlusion_strength",
            ParamName::Graph(i) => GRAPH_FIELDS[i as usize],
        }
    }

    /// The WGSL field type.
    pub const fn wgsl_type(self) -> &'static str {
        match self {
            ParamName::BaseColor | ParamName::Emissive | ParamName::Graph(_) => "vec4<f32>",
            _ => "f32",
        }
    }
}

/// Every structural choice of one module. See the module docs for the string form.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Key {
    /// How the texture coordinate is found.
    pub uv_search: UvSearch,
    /// Where the shading normal comes from.
    pub normal: NormalSource,
    /// Where heights are read, if any code reads them.
    pub height: Option<HeightRead>,
    /// Texture slot of the albedo (only when the output is shaded).
    pub albedo: Option<usize>,
    /// One entry per texture binding, in binding order (binding `2 + index` of group 2).
    pub slots: Vec<SlotKind>,
    /// Resolved lighting space.
    pub lighting: Space,
    /// Lights the module loops over; 0 when unlit (debug outputs).
    pub lights: u32,
    /// Whether the environment reflection is added.
    pub reflections: bool,
    /// A debug quantity written instead of shaded colour (unlit).
    pub debug: Option<DebugOutput>,
    /// Self-shadowing per light (lit marching modes only).
    pub shadows: Option<ShadowKey>,
    /// The fragment writes the found point's depth.
    pub depth_offset: bool,
    /// Silhouette handling of the uv search.
    pub silhouette: Option<Silhouette>,
    /// The layer count follows the height texture's mip level and the search fades to normal
    /// mapping far away (Tatarchuk 2006; layer marches with a height texture only).
    pub fade: bool,
    /// The lighting model (`BlinnPhong` whenever unlit, so the key stays canonical).
    pub model: LightingModel,
    /// Texture slot of the metallic-roughness texture (metallic-roughness lighting only).
    pub metallic_roughness: Option<usize>,
    /// Texture slot of the occlusion texture (metallic-roughness lighting only).
    pub occlusion: Option<usize>,
    /// Texture slot of the emissive texture (metallic-roughness lighting only).
    pub emissive: Option<usize>,
    /// The material graph's structure, where a slot reads one (its albedo, with `albedo`
    /// `None`; `HeightRead::Graph`; `NormalSource::Graph`; a lighting texture, with its slot
    /// here `None`).
    pub graph: Option<crate::graph::GraphKey>,
    /// The tone map applied to the lit colour before it is written (lit only).
    pub tone_map: Option<ToneMap>,
}

impl Key {
    /// Whether the output is shaded (not a debug view).
    pub const fn lit(&self) -> bool {
        self.debug.is_none()
    }

    /// Whether the vertex stage reads a tangent and builds a TBN frame.
    pub fn tangent_frame(&self) -> bool {
        self.uv_search != UvSearch::None
            || self.normal.in_tangent_space()
            || (self.lighting == Space::Tangent && self.lit())
    }

    /// The roles slot `slot` serves, in [`TextureRole::ALL`] order.
    pub fn roles(&self, slot: usize) -> Vec<TextureRole> {
        TextureRole::ALL
            .into_iter()
            .filter(|&role| self.slot_of(role) == Some(slot) || self.graph_reads(role, slot))
            .collect()
    }

    /// Whether the material graph reads slot `slot` for `role`.
    fn graph_reads(&self, role: TextureRole, slot: usize) -> bool {
        use crate::graph::Output;
        let output = match role {
            TextureRole::Albedo => Output::Albedo,
            TextureRole::Height => Output::Height,
            TextureRole::Normal => Output::Normal,
            TextureRole::MetallicRoughness => Output::MetallicRoughness,
            TextureRole::Occlusion => Output::Occlusion,
            TextureRole::Emissive => Output::Emissive,
            TextureRole::Offset => return false,
        };
        self.graph
            .as_ref()
            .is_some_and(|g| g.fetched_slots(output).contains(&slot))
    }

    /// The slot read for `role`, if any.
    pub fn slot_of(&self, role: TextureRole) -> Option<usize> {
        match role {
            TextureRole::Albedo => self.albedo,
            TextureRole::Height => match self.height {
                Some(HeightRead::Texture { slot, .. }) => Some(slot),
                // The first slot a graph height reads: its texel size is the one
                // `normal_from_height` steps by.
                Some(HeightRead::Graph) => self
                    .graph
                    .as_ref()
                    .and_then(|g| g.fetched_slots(crate::graph::Output::Height).into_iter().min()),
                _ => None,
            },
            TextureRole::Normal => match self.normal {
                NormalSource::Map { slot, .. } => Some(slot),
                _ => None,
            },
            TextureRole::Offset => match self.normal {
                NormalSource::Offset { slot } => Some(slot),
                _ => None,
            },
            TextureRole::MetallicRoughness => self.metallic_roughness,
            TextureRole::Occlusion => self.occlusion,
            TextureRole::Emissive => self.emissive,
        }
    }

    /// The WGSL variable of slot `slot`: `t_` and its first role (a derived slot: its kind).
    pub fn slot_variable(&self, slot: usize) -> String {
        if let Some(SlotKind::Derived { kind, .. }) = self.slots.get(slot) {
            return format!("t_{}", kind.name());
        }
        match self.roles(slot).first() {
            // A graph may read several images for one role: the later ones are numbered.
            Some(role) if (0..slot).any(|s| self.roles(s).first() == Some(role)) => {
                format!("t_{}{slot}", role.name())
            }
            Some(role) => format!("t_{}", role.name()),
            None => format!("t_slot{slot}"),
        }
    }

    /// The slot holding the derived texture of kind `kind`, if any.
    pub fn derived_slot(&self, kind: DerivedKind) -> Option<usize> {
        self.slots
            .iter()
            .position(|s| matches!(s, SlotKind::Derived { kind: k, .. } if *k == kind))
    }

    /// The `MaterialParams` fields this module reads, in declaration order: only those some
    /// code reads (a debug view reads no colour).
    pub fn params(&self) -> Vec<ParamName> {
        let mut params = Vec::new();
        if self.lit() {
            params.extend([ParamName::BaseColor, ParamName::Ambient]);
            match self.model {
                LightingModel::BlinnPhong => params.extend([ParamName::Specular, ParamName::Shininess]),
                LightingModel::MetallicRoughness => {
                    params.extend([ParamName::Metallic, ParamName::Roughness, ParamName::Emissive]);
                    if self.occlusion.is_some() || self.graph.as_ref().is_some_and(|g| g.occlusion.is_some()) {
                        params.push(ParamName::OcclusionStrength);
                    }
                }
            }
            if self.reflections {
                params.push(ParamName::Reflectivity);
            }
        }
        if let Some(read) = self.height {
            params.extend([ParamName::HeightScale, ParamName::HeightBias]);
            if read == HeightRead::Constant {
                params.push(ParamName::HeightConstant);
            }
        }
        if let NormalSource::Offset { .. } = self.normal {
            params.push(ParamName::OffsetStrength);
        }
        if self.shadows.is_some_and(|s| s.soft) {
            params.push(ParamName::ShadowSoftness);
        }
        if let Some(graph) = &self.graph {
            params.extend((0..graph.uniforms).map(|i| ParamName::Graph(i as u8)));
        }
        params
    }

    /// The technique record of this key's search (or, without one, of its normal source).
    pub fn technique(&self) -> &'static technique::Technique {
        technique::of_key(self)
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.technique().key)?;
        match self.uv_search {
            UvSearch::Steep { min, max } | UvSearch::Occlusion { min, max } => write!(f, "-s{min}-{max}")?,
            UvSearch::Relief { min, max, refine_steps } | UvSearch::ConeStep { min, max, refine_steps } => {
                write!(f, "-s{min}-{max}-r{refine_steps}")?
            }
            UvSearch::MaxMip { min, max } => write!(f, "-s{min}-{max}")?,
            _ => {}
        }
        match self.normal {
            NormalSource::Geometric => f.write_str(".ngeo")?,
            NormalSource::Offset { slot } => write!(f, ".noff@{slot}")?,
            NormalSource::Height => f.write_str(".nhgt")?,
            NormalSource::Graph => f.write_str(".ngraph")?,
            NormalSource::Map {
                slot,
                space,
                format,
                green,
            } => {
                let space = match space {
                    NormalSpace::Tangent => "ts",
                    NormalSpace::Object => "os",
                    NormalSpace::World => "ws",
                };
                write!(f, ".nmap@{slot}-{space}")?;
                if format == NormalFormat::Rg {
                    f.write_str("-rg")?;
                }
                if green == GreenAxis::Down {
                    f.write_str("-gd")?;
                }
            }
        }
        match self.height {
            Some(HeightRead::Texture { slot, channel, depth }) => {
                write!(f, ".h{slot}{}{}", channel.swizzle(), if depth { "-depth" } else { "" })?
            }
            Some(HeightRead::Constant) => f.write_str(".hconst")?,
            Some(HeightRead::Graph) => f.write_str(".hgraph")?,
            None => {}
        }
        if let Some(slot) = self.albedo {
            write!(f, ".a{slot}")?;
        }
        write!(f, ".tex{}", self.slots.len())?;
        for slot in &self.slots {
            if let SlotKind::Derived { kind, from } = slot {
                write!(f, "+{}@{from}", kind.name())?;
            }
        }
        let space = match self.lighting {
            Space::Tangent => "lt",
            Space::World => "lw",
        };
        write!(f, ".{space}{}", self.lights)?;
        if self.model == LightingModel::MetallicRoughness {
            f.write_str(".pbr")?;
            if let Some(slot) = self.metallic_roughness {
                write!(f, "-mr{slot}")?;
            }
            if let Some(slot) = self.occlusion {
                write!(f, "-ao{slot}")?;
            }
            if let Some(slot) = self.emissive {
                write!(f, "-em{slot}")?;
            }
        }
        if self.reflections {
            f.write_str(".refl")?;
        }
        match self.debug {
            Some(DebugOutput::Uv) => f.write_str(".dbg-uv")?,
            Some(DebugOutput::Normal) => f.write_str(".dbg-normal")?,
            Some(DebugOutput::Samples) => f.write_str(".dbg-samples")?,
            None => {}
        }
        if let Some(shadows) = self.shadows {
            write!(f, ".sh{}{}", shadows.samples, if shadows.soft { "-soft" } else { "" })?;
        }
        if self.depth_offset {
            f.write_str(".zoff")?;
        }
        match self.silhouette {
            Some(Silhouette::Clip) => f.write_str(".clip")?,
            Some(Silhouette::Curved) => f.write_str(".curved")?,
            None => {}
        }
        if let Some(graph) = &self.graph {
            write!(f, ".{graph}")?;
        }
        match self.tone_map {
            Some(ToneMap::PbrNeutral) => f.write_str(".tm-neutral")?,
            Some(ToneMap::Aces) => f.write_str(".tm-aces")?,
            None => {}
        }
        if self.fade {
            f.write_str(".fade")?;
        }
        Ok(())
    }
}
