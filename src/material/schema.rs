//! The material schema: what a `.ron` material file may say, as serde types.
//!
//! Structural choices (the mode, which inputs exist, sample counts, lighting space, debug output)
//! decide the shader permutation; runtime values (scales, colours, shininess) only fill the
//! `MaterialParams` uniform and never make a new permutation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::surface::procedural::{Pattern, ProceduralOutput};

/// A whole material file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Output name; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    /// Which technique of the bump-mapping family the fragment stage runs.
    pub mode: Mode,
    /// Named images the inputs below refer to.
    #[serde(default)]
    pub textures: BTreeMap<String, TextureSource>,
    /// The colour space of a texture whose default is wrong for it: colour inputs (the albedo)
    /// of files default to `Srgb`, data inputs and procedural textures to `Linear`
    /// (`plan::TextureSlot::color_space` has the rule).
    #[serde(default)]
    pub color_spaces: BTreeMap<String, ColorSpace>,
    /// Named nodes of the material graph (`crate::graph`): a slot below that takes a texture
    /// name may name one of these instead.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub graph: BTreeMap<String, crate::graph::Node>,
    /// Base colour: a texture's RGB (times `base_color`), a graph node, or `base_color` alone.
    #[serde(default)]
    pub albedo: Option<String>,
    /// Linear RGB multiplier of the albedo (runtime value).
    #[serde(default = "white")]
    pub base_color: [f32; 3],
    /// The height field that heightfield modes read.
    #[serde(default)]
    pub height: Option<HeightInput>,
    /// A normal map.
    #[serde(default)]
    pub normal_map: Option<NormalMapInput>,
    /// Blinn's offset-vector map, for `mode: OffsetVector`.
    #[serde(default)]
    pub offset_map: Option<OffsetMapInput>,
    /// Where heightfield modes take the shading normal from (default: the normal map if there
    /// is one, else the height field).
    #[serde(default)]
    pub shading_normal: Option<ShadingNormal>,
    /// Sample counts of the marching modes (steep, occlusion, relief).
    #[serde(default)]
    pub samples: Option<Samples>,
    /// Binary-search steps after the march (relief only).
    #[serde(default)]
    pub refine_steps: Option<u32>,
    /// The lighting model and the space it is evaluated in.
    #[serde(default)]
    pub lighting: Lighting,
    /// Write a debug quantity instead of shaded colour.
    #[serde(default)]
    pub debug: Option<DebugOutput>,
    /// Self-shadowing of the height field, per light (marching modes).
    #[serde(default)]
    pub shadows: Option<Shadows>,
    /// Write the depth of the found point (`@builtin(frag_depth)`, inward only).
    #[serde(default)]
    pub depth_offset: bool,
    /// What happens where the search leaves the texture's tile.
    #[serde(default)]
    pub silhouette: Option<Silhouette>,
    /// Fade the search to plain normal mapping where a height texel is far below a pixel, with
    /// fewer layers as the footprint shrinks (Tatarchuk 2006; Steep, Occlusion and Relief).
    /// Scenes with a quality budget turn it on per object (`scene::quality`).
    #[serde(default)]
    pub distance_fade: bool,
}

/// Self-shadowing: from the found point, a march toward each light through the height field.
/// `samples` and `soft` are structural (a loop bound, a code path); `softness` is a runtime value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shadows {
    /// Height samples along each light ray (a compile-time loop bound).
    pub samples: u32,
    /// Soft penumbrae (Tatarchuk 2006) instead of hard shadows (Policarpo et al. 2005).
    #[serde(default)]
    pub soft: bool,
    /// How fast a soft shadow darkens with the occluder's height excess (runtime value).
    #[serde(default = "default_softness")]
    pub softness: f32,
}

fn default_softness() -> f32 {
    4.0
}

/// Silhouette handling of a uv search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Silhouette {
    /// Discard the fragment where the found uv leaves the [0, 1] tile (three.js PR #33953,
    /// "bounds clipping"), so a displaced box shows notches at its edges.
    Clip,
    /// Oliveira and Policarpo 2005 ("An efficient representation for surface details"): the
    /// search walks a field laid on a quadric `z = -(a u^2 + b v^2)` fitted per vertex
    /// (`surface::curvature`), and a ray that leaves the curved depth range misses and is
    /// discarded, so a displaced sphere's outline is bumpy. Layer-march modes only (Steep,
    /// Occlusion, Relief).
    Curved,
}

fn white() -> [f32; 3] {
    [1.0, 1.0, 1.0]
}

/// The bump-mapping family (see `../templates/` for each technique's paper).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Mode {
    /// Colour from the albedo map, geometric normal.
    TextureOnly,
    /// Blinn 1978: N' = normalize(N + bu T + bv B) from an RG offset map.
    OffsetVector,
    /// Blinn 1978: the normal from central differences of a height map.
    HeightField,
    /// Normal mapping (tangent, object or world space maps).
    NormalMap,
    /// Kaneko et al. 2001: uv' = uv + h v.xy / v.z.
    Parallax,
    /// Welsh 2004: parallax with offset limiting, uv' = uv + h v.xy.
    ParallaxLimited,
    /// McGuire and McGuire 2005: march layers, stop at the first sample below the surface.
    Steep,
    /// Tatarchuk 2006: steep march, then intersect the last segment.
    Occlusion,
    /// Policarpo et al. 2005: steep march, then a binary search.
    Relief,
    /// Dummer 2006 cone steps on a cone map relief builds, relaxed as Policarpo and Oliveira
    /// 2007, then a binary search of the last bracket.
    ConeStep,
    /// Tevs et al. 2008: a traversal of a maximum-height pyramid relief builds, with an exact
    /// ray/bilinear-cell hit; never misses the first intersection.
    MaxMip,
}

impl Mode {
    /// Every mode, in the order of the README's table.
    pub const ALL: [Mode; 11] = [
        Mode::TextureOnly,
        Mode::OffsetVector,
        Mode::HeightField,
        Mode::NormalMap,
        Mode::Parallax,
        Mode::ParallaxLimited,
        Mode::Steep,
        Mode::Occlusion,
        Mode::Relief,
        Mode::ConeStep,
        Mode::MaxMip,
    ];

    /// Modes that move the texture coordinate along the view ray.
    pub const fn shifts_uv(self) -> bool {
        matches!(
            self,
            Mode::Parallax
                | Mode::ParallaxLimited
                | Mode::Steep
                | Mode::Occlusion
                | Mode::Relief
                | Mode::ConeStep
                | Mode::MaxMip
        )
    }

    /// Modes that take sample counts (layers; cone steps; max-mip iterations), bounded loops.
    pub const fn marches(self) -> bool {
        matches!(
            self,
            Mode::Steep | Mode::Occlusion | Mode::Relief | Mode::ConeStep | Mode::MaxMip
        )
    }

    /// Modes that read acceleration data relief derives from the height texture.
    pub const fn derives(self) -> bool {
        matches!(self, Mode::ConeStep | Mode::MaxMip)
    }

    /// Modes that end with a binary search and so take `refine_steps`.
    pub const fn refines(self) -> bool {
        matches!(self, Mode::Relief | Mode::ConeStep)
    }

    /// The name used in permutation keys, CSV files and the CLI (from its technique record).
    pub fn key(self) -> &'static str {
        crate::technique::of_mode(self).key
    }
}

/// Where an image comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TextureSource {
    /// A PNG file, relative to the material file: grey, grey + alpha, RGB or RGBA, 8 or 16 bits
    /// per channel (16-bit greys are the usual height maps), at most `MAX_TEXTURE_SIZE` a side.
    File(String),
    /// A built-in procedural texture.
    Procedural(ProceduralTexture),
}

/// A built-in procedural texture: `Procedural(pattern: Bricks, output: Height, size: 256)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralTexture {
    /// Which pattern.
    pub pattern: Pattern,
    /// Which quantity of it the image holds.
    pub output: ProceduralOutput,
    /// Edge of the square image in texels (default 256).
    #[serde(default)]
    pub size: Option<u32>,
}

/// One channel of an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Channel {
    /// Red.
    R,
    /// Green.
    G,
    /// Blue.
    B,
    /// Alpha.
    A,
}

impl Channel {
    /// 0 for R to 3 for A.
    pub const fn index(self) -> usize {
        self as usize
    }
    /// The WGSL swizzle letter, `r` to `a`.
    pub const fn swizzle(self) -> &'static str {
        match self {
            Channel::R => "r",
            Channel::G => "g",
            Channel::B => "b",
            Channel::A => "a",
        }
    }
}

/// Where heights come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum HeightSource {
    /// One channel of a named texture: `Texture(texture: "bricks", channel: A)`.
    Texture(TextureChannel),
    /// The same height everywhere (a flat field at `scale * value + bias`).
    Constant(f32),
}

/// One channel of a named texture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureChannel {
    /// The texture's name in `textures`.
    pub texture: String,
    /// The channel (default R).
    #[serde(default = "channel_r")]
    pub channel: Channel,
}

fn channel_r() -> Channel {
    Channel::R
}

/// Which way a grey map points. Never guessed: a depth map is white = low.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum HeightMapKind {
    /// White = high.
    #[default]
    Height,
    /// White = low (the map stores 1 - height).
    Depth,
}

/// The height field: `z(uv) = scale * h(uv) + bias`, in uv units above the polygon.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightInput {
    /// Where the heights come from.
    pub source: HeightSource,
    /// Whether white is high or low.
    #[serde(default)]
    pub kind: HeightMapKind,
    /// Height of white, in uv units (runtime value).
    #[serde(default = "default_scale")]
    pub scale: f32,
    /// Offset of the whole field ("sea level"), in uv units (runtime value).
    #[serde(default)]
    pub bias: f32,
}

fn default_scale() -> f32 {
    0.05
}

/// The space a normal map's vectors are expressed in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum NormalSpace {
    /// Relative to the surface's tangent frame (T, B, N).
    #[default]
    Tangent,
    /// In the mesh's own coordinates.
    Object,
    /// In world coordinates.
    World,
}

/// How many channels a normal map stores.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum NormalFormat {
    /// x, y, z in R, G, B.
    #[default]
    Rgb,
    /// x, y in R, G; z = sqrt(max(0, 1 - x^2 - y^2)).
    Rg,
}

/// Which way green points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum GreenAxis {
    /// OpenGL and glTF convention.
    #[default]
    Up,
    /// DirectX convention.
    Down,
}

/// A normal map and how to decode it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalMapInput {
    /// The texture's name in `textures`.
    pub texture: String,
    /// The space its vectors are in (default tangent).
    #[serde(default)]
    pub space: NormalSpace,
    /// Two or three channels (default three).
    #[serde(default)]
    pub format: NormalFormat,
    /// Which way green points (default up).
    #[serde(default)]
    pub green: GreenAxis,
}

/// Blinn's offset map: (bu, bv) in R and G.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffsetMapInput {
    /// The texture's name in `textures`.
    pub texture: String,
    /// Multiplies the decoded (bu, bv) (runtime value).
    #[serde(default = "one")]
    pub strength: f32,
}

fn one() -> f32 {
    1.0
}

/// Where a heightfield mode takes its shading normal from (always at the shifted uv).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ShadingNormal {
    /// The normal map, read at the shifted uv.
    NormalMap,
    /// Central differences of the heights at the shifted uv.
    FromHeight,
    /// The mesh's interpolated normal.
    Geometric,
}

/// Layer counts of a march: n = mix(max, min, |v.z|), clamped to [min, max].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Samples {
    /// Layers at normal incidence.
    pub min: u32,
    /// Layers at grazing incidence (a compile-time loop bound).
    pub max: u32,
}

/// The space lighting is evaluated in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LightingSpace {
    /// L and V move to tangent space per vertex and are interpolated.
    Tangent,
    /// The perturbed normal moves to world space per pixel.
    World,
    /// The lecture's rule: tangent space for few lights and no reflections, when a tangent frame
    /// exists anyway (a normal, offset or height map, or a uv search).
    #[default]
    Auto,
}

/// A tone map: how lit colour brighter than 1 is brought into [0, 1] before the display encode,
/// in linear light (structural: `templates/tone_map.wgsl`, only in modules that ask).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ToneMap {
    /// The Khronos PBR Neutral tone mapper (Khronos Group 2024,
    /// <https://github.com/KhronosGroup/ToneMapping/blob/main/PBR_Neutral/README.md>): colours
    /// whose peak is below 0.76 keep their hue and ratios (less a small black offset), brighter
    /// ones are compressed toward 1 and desaturated toward white.
    PbrNeutral,
    /// Narkowicz's fit of the ACES RRT + sRGB ODT filmic curve ("ACES Filmic Tone Mapping
    /// Curve", 2016), per channel, pre-exposed as published (1 maps to about 0.8).
    Aces,
}

/// The lighting model (structural: it changes the module).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LightingModel {
    /// Blinn 1977: Lambert diffuse and a Blinn-Phong lobe (`specular`, `shininess`).
    #[default]
    BlinnPhong,
    /// The glTF 2.0 metallic-roughness BRDF (specification, Appendix B): GGX, height-correlated
    /// Smith visibility, Schlick Fresnel, Lambert diffuse (`metallic`, `roughness`).
    MetallicRoughness,
}

/// An occlusion texture (glTF `occlusionTexture`): R darkens the ambient term.
/// `texture` may name a node of `graph` instead: a scalar, or a colour whose R is read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OcclusionInput {
    /// A texture in `textures` (linear data, R read).
    pub texture: String,
    /// `1 + strength * (R - 1)` (runtime value; glTF's `strength`, default 1).
    #[serde(default = "one")]
    pub strength: f32,
}

/// Lighting: the model and the space are structural, every other value is a runtime value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// The lighting model (default `BlinnPhong`).
    #[serde(default)]
    pub model: LightingModel,
    /// Where lighting is computed (default `Auto`).
    #[serde(default)]
    pub space: LightingSpace,
    /// Ambient term (runtime value).
    #[serde(default = "default_ambient")]
    pub ambient: f32,
    /// Specular weight (runtime value).
    #[serde(default = "default_specular")]
    pub specular: f32,
    /// Blinn-Phong exponent (runtime value).
    #[serde(default = "default_shininess")]
    pub shininess: f32,
    /// Weight of the environment reflection, where a scene turns reflections on.
    #[serde(default = "default_reflectivity")]
    pub reflectivity: f32,
    /// Metalness factor in [0, 1] (`MetallicRoughness`; glTF's default 1; runtime value).
    #[serde(default = "one")]
    pub metallic: f32,
    /// Perceptual roughness factor in [0, 1], alpha = roughness^2 (`MetallicRoughness`; glTF's
    /// default 1; runtime value).
    #[serde(default = "one")]
    pub roughness: f32,
    /// A texture in `textures` whose G scales `roughness` and B `metallic` (glTF's packing,
    /// linear data; `MetallicRoughness`), or a colour node of `graph` packed the same way.
    #[serde(default)]
    pub metallic_roughness: Option<String>,
    /// An occlusion texture (`MetallicRoughness`).
    #[serde(default)]
    pub occlusion: Option<OcclusionInput>,
    /// Emitted linear RGB, added to the shaded colour (`MetallicRoughness`; runtime value).
    #[serde(default)]
    pub emissive: [f32; 3],
    /// A texture in `textures` whose RGB multiplies `emissive` (glTF's `emissiveTexture`;
    /// colour, so an sRGB file unless `color_spaces` says otherwise; `MetallicRoughness`), or a
    /// colour (or scalar) node of `graph`.
    #[serde(default)]
    pub emissive_texture: Option<String>,
    /// Tone map of the lit colour before it is written (default none: values above 1 clip).
    #[serde(default)]
    pub tone_map: Option<ToneMap>,
}

fn default_ambient() -> f32 {
    0.1
}
fn default_specular() -> f32 {
    0.3
}
fn default_shininess() -> f32 {
    32.0
}
fn default_reflectivity() -> f32 {
    0.25
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            space: LightingSpace::Auto,
            ambient: default_ambient(),
            specular: default_specular(),
            shininess: default_shininess(),
            reflectivity: default_reflectivity(),
            model: LightingModel::BlinnPhong,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness: None,
            occlusion: None,
            emissive: [0.0; 3],
            emissive_texture: None,
            tone_map: None,
        }
    }
}

/// How a texture's RGB values relate to light (alpha is always linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ColorSpace {
    /// sRGB-encoded (IEC 61966-2-1): the GPU decodes to linear light on sampling (an sRGB
    /// texture format), before filtering. What painted and photographed colour images are.
    Srgb,
    /// Values are used as they are: data (heights, normals, offsets) and linear colour.
    Linear,
}

/// A debug quantity written (raw, as floats) instead of shaded colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum DebugOutput {
    /// The texture coordinate the technique found: (u, v, 0, 1).
    Uv,
    /// The shading normal in the lighting space: (x, y, z, 1).
    Normal,
    /// Height fetches and march layers: (fetches, layers, 0, 1).
    Samples,
}
