//! The material graph: slot inputs that are expressions (tiled textures, masks, blended normal
//! maps, combined heights), as a small typed IR that lowers to WGSL and that the CPU reference
//! interprets, so the maths has one description.
//!
//! A material names its nodes in `graph: { "name": Node, ... }`; a slot that takes a texture
//! name (`albedo`, `height.source.texture`, `normal_map.texture`, and under metallic-roughness
//! lighting `lighting.metallic_roughness`, `lighting.occlusion.texture`,
//! `lighting.emissive_texture`) may name a node instead, and a
//! plain texture name stays what it always was (the one-node graph), so existing materials
//! compile to byte-identical modules. Stages:
//!
//! - [`Node`] is the RON schema (serde); inputs are node names, so a graph is a DAG.
//! - [`check`] (called by material validation) resolves names, rejects cycles, checks types
//!   (`Scalar`, `Color`, `Normal`, `Uv`), caps node count and depth (`material::caps`), and
//!   warns about nodes no slot reads; every error points at the node's text.
//! - [`build`] (called by planning) turns the nodes a permutation reads into a [`GraphKey`]:
//!   an arena of [`Expr`] with [`Handle`]s, as naga's, in post order. It holds the structure
//!   only (texture slots, channels, which ops); the constants are [`Graph::values`], runtime
//!   `MaterialParams` fields `g0, g1, ...` (so changing a constant never makes a permutation).
//!   Nodes that read the same texture through the same uv node share one [`Expr::Fetch`].
//! - [`lower::body`] writes the graph's functions' bodies as lists of calls of the operations
//!   in `templates/graph.wgsl`; [`eval`](mod@eval) is the CPU interpreter `render::reference` runs.

mod check;
pub mod eval;
pub mod lower;

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::material::{Channel, GreenAxis, NormalFormat};

pub use check::check;
pub(crate) use check::textures as node_textures;
pub use eval::eval;

/// One node of a material graph, as the RON file writes it. Inputs name other nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Node {
    /// A uv transform in `KHR_texture_transform`'s order: `uv' = T(offset) R(rotation)
    /// S(scale) uv` (type `Uv`; Texture and NormalMap nodes read through it).
    Uv {
        /// Scale of u and v (default 1, 1).
        #[serde(default = "one2")]
        scale: [f32; 2],
        /// Offset, added last (default 0, 0).
        #[serde(default)]
        offset: [f32; 2],
        /// Radians; the glTF extension's sense (its worked example is a test).
        #[serde(default)]
        rotation: f32,
    },
    /// A texture read: one channel (`Scalar`) or, without `channel`, its RGB (`Color`).
    Texture {
        /// A texture in `textures`.
        texture: String,
        /// The channel read; none reads RGB.
        #[serde(default)]
        channel: Option<Channel>,
        /// A `Uv` node; none reads the mesh's (searched) uv.
        #[serde(default)]
        uv: Option<String>,
    },
    /// A tangent-space normal map read and decoded (`Normal`), as `normal_map` decodes one.
    NormalMap {
        /// A texture in `textures`.
        texture: String,
        /// A `Uv` node.
        #[serde(default)]
        uv: Option<String>,
        /// Three channels or two (default three).
        #[serde(default)]
        format: NormalFormat,
        /// Which way green points (default up).
        #[serde(default)]
        green: GreenAxis,
    },
    /// A constant scalar (a runtime value).
    Scalar(f32),
    /// A constant linear RGB colour (a runtime value), written `Color(r, g, b)`.
    Color([f32; 3]),
    /// A named runtime parameter (its field is listed under this name in the layout file).
    Param {
        /// The name engines set it by.
        name: String,
        /// Its default value.
        value: ParamDefault,
    },
    /// `a + b` (scalars and colours; a scalar with a colour is broadcast).
    Add {
        /// First input.
        a: String,
        /// Second input.
        b: String,
    },
    /// `a * b` (scalars and colours; a scalar with a colour is broadcast).
    Multiply {
        /// First input.
        a: String,
        /// Second input.
        b: String,
    },
    /// `max(a, b)` (the height combination "max"; scalars and colours).
    Max {
        /// First input.
        a: String,
        /// Second input.
        b: String,
    },
    /// `mix(a, b, mask)`: `a` where the mask is 0, `b` where it is 1.
    Mix {
        /// Where the mask is 0.
        a: String,
        /// Where the mask is 1.
        b: String,
        /// A scalar.
        mask: String,
    },
    /// `clamp(input, min, max)` (bounds are runtime values).
    Clamp {
        /// The input.
        input: String,
        /// Lower bound.
        #[serde(default)]
        min: f32,
        /// Upper bound.
        #[serde(default = "one")]
        max: f32,
    },
    /// `1 - input`.
    OneMinus {
        /// The input.
        input: String,
    },
    /// Linear remap of `from` onto `to` (runtime values).
    Remap {
        /// The input.
        input: String,
        /// The input range (its ends must differ).
        from: [f32; 2],
        /// The output range.
        to: [f32; 2],
    },
    /// Height blending of two height layers by a mask (Mishkinis 2013, "Advanced Terrain
    /// Texture Splatting"): the higher layer wins near the mask's transition.
    HeightBlend {
        /// Layer where the mask is 0.
        a: String,
        /// Layer where the mask is 1.
        b: String,
        /// A scalar.
        mask: String,
        /// Width of the transition in height units, in (0, 1] (a runtime value).
        #[serde(default = "default_blend_depth")]
        depth: f32,
    },
    /// A detail normal map over a base one.
    BlendNormals {
        /// The base normal.
        base: String,
        /// The detail normal.
        detail: String,
        /// How (default reoriented normal mapping).
        #[serde(default)]
        method: NormalBlend,
    },
}

/// A `Param` node's default value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ParamDefault {
    /// A scalar parameter.
    Scalar(f32),
    /// A linear RGB parameter, written `Color(r, g, b)`.
    Color([f32; 3]),
}

fn one() -> f32 {
    1.0
}
fn one2() -> [f32; 2] {
    [1.0, 1.0]
}
fn default_blend_depth() -> f32 {
    0.2
}

/// How a detail normal is blended over a base normal (both unit, tangent space). The formulas
/// are those of Barre-Brisebois and Hill 2012, "Blending in Detail" (templates/graph.wgsl).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum NormalBlend {
    /// Reoriented normal mapping: the detail rotated onto the base normal,
    /// `t = base + (0,0,1)`, `u = detail * (-1,-1,1)`, `n = t dot(t,u) / t.z - u`.
    #[default]
    Rnm,
    /// Unreal's "UDN" blend: `n = (base.xy + detail.xy, base.z)`.
    Udn,
    /// Whiteout blend: `n = (base.xy + detail.xy, base.z detail.z)`.
    Whiteout,
}

/// A graph value's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Ty {
    /// One number (`f32`).
    Scalar,
    /// Linear RGB (`vec3<f32>`).
    Color,
    /// A unit tangent-space normal (`vec3<f32>`).
    Normal,
    /// A uv transform (only Texture and NormalMap nodes read one).
    Uv,
    /// A texture's RGBA (internal: what a fetch returns).
    Texel,
}

impl Ty {
    /// How errors name it.
    pub const fn describe(self) -> &'static str {
        match self {
            Ty::Scalar => "a scalar",
            Ty::Color => "a colour",
            Ty::Normal => "a normal",
            Ty::Uv => "a uv transform",
            Ty::Texel => "a texel",
        }
    }
}

/// An index into [`GraphKey::exprs`] (the arena), always of an earlier expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Handle(pub u16);

impl Handle {
    /// The index.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// One expression of the lowered graph: structure only (constants are uniform indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Expr {
    /// A uv transform in uniforms `uniform` and `uniform + 1` (the rows of its 2x3 matrix).
    Uv {
        /// First uniform.
        uniform: u16,
    },
    /// One texture read (RGBA): image `image` of [`GraphKey::slots`], through a uv transform.
    Fetch {
        /// Index into [`GraphKey::slots`].
        image: u16,
        /// A [`Expr::Uv`], or the mesh's uv.
        uv: Option<Handle>,
    },
    /// One channel of a fetch.
    Channel {
        /// The fetch.
        fetch: Handle,
        /// The channel.
        channel: Channel,
    },
    /// The RGB of a fetch.
    Rgb {
        /// The fetch.
        fetch: Handle,
    },
    /// A normal-map decode of a fetch.
    DecodeNormal {
        /// The fetch.
        fetch: Handle,
        /// Three channels or two.
        format: NormalFormat,
        /// Which way green points.
        green: GreenAxis,
    },
    /// A runtime value of type `ty` (scalar or colour).
    Constant {
        /// Scalar or colour.
        ty: Ty,
        /// Its uniform.
        uniform: u16,
    },
    /// `a + b`.
    Add(Handle, Handle),
    /// `a * b`.
    Multiply(Handle, Handle),
    /// `max(a, b)`.
    Max(Handle, Handle),
    /// `mix(a, b, mask)`.
    Mix(Handle, Handle, Handle),
    /// `clamp(input, u.x, u.y)`.
    Clamp {
        /// The input.
        input: Handle,
        /// Its bounds' uniform.
        uniform: u16,
    },
    /// `1 - input`.
    OneMinus(Handle),
    /// `u.z + (input - u.x) (u.w - u.z) / (u.y - u.x)`.
    Remap {
        /// The input.
        input: Handle,
        /// Its ranges' uniform.
        uniform: u16,
    },
    /// Height blend of `a` and `b` by `mask`, transition depth in `u.x`.
    HeightBlend {
        /// Layer at mask 0.
        a: Handle,
        /// Layer at mask 1.
        b: Handle,
        /// The mask.
        mask: Handle,
        /// The depth's uniform.
        uniform: u16,
    },
    /// A detail normal over a base one.
    BlendNormals {
        /// Base normal.
        base: Handle,
        /// Detail normal.
        detail: Handle,
        /// The formula.
        method: NormalBlend,
    },
}

/// The structural part of a material graph, as the permutation key holds it: the expressions
/// the module's graph functions evaluate, in post order, and which expression each slot reads.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GraphKey {
    /// The arena; every handle points at an earlier entry.
    pub exprs: Vec<Expr>,
    /// The texture slot of each image the graph fetches (the material's slot order).
    pub slots: Vec<usize>,
    /// The albedo's expression (a colour or a scalar).
    pub albedo: Option<Handle>,
    /// The height's expression (a scalar, `h` before `scale * h + bias`).
    pub height: Option<Handle>,
    /// The tangent-space shading normal's expression.
    pub normal: Option<Handle>,
    /// The metallic-roughness colour's expression (glTF's packing: G roughness, B metallic).
    pub metallic_roughness: Option<Handle>,
    /// The occlusion's expression (a scalar, or a colour whose R is read, as glTF's).
    pub occlusion: Option<Handle>,
    /// The emissive colour's expression (a colour or a scalar; it scales `emissive`).
    pub emissive: Option<Handle>,
    /// How many `vec4<f32>` uniforms (`g0, g1, ...`) the constants take.
    pub uniforms: u16,
}

/// Which slot a graph function computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Output {
    /// `graph_albedo(uv) -> vec3<f32>` (sampled with the uv derivatives).
    Albedo,
    /// `graph_height(uv) -> f32` (sampled at level 0, as every height read).
    Height,
    /// `graph_normal(uv) -> vec3<f32>` (sampled with the uv derivatives).
    Normal,
    /// `graph_metallic_roughness(uv) -> vec3<f32>`: G scales roughness, B metallic (sampled
    /// with the uv derivatives).
    MetallicRoughness,
    /// `graph_occlusion(uv) -> f32` (before the strength; sampled with the uv derivatives).
    Occlusion,
    /// `graph_emissive(uv) -> vec3<f32>` (scales `emissive`; sampled with the uv derivatives).
    Emissive,
}

impl Output {
    /// Every output, in build (and key) order.
    pub const ALL: [Output; 6] = [
        Output::Albedo,
        Output::Height,
        Output::Normal,
        Output::MetallicRoughness,
        Output::Occlusion,
        Output::Emissive,
    ];

    /// The output's tag in the key string (`-aN`, `-hN`, ...).
    pub const fn tag(self) -> &'static str {
        match self {
            Output::Albedo => "a",
            Output::Height => "h",
            Output::Normal => "n",
            Output::MetallicRoughness => "mr",
            Output::Occlusion => "ao",
            Output::Emissive => "em",
        }
    }
}

impl GraphKey {
    /// The root of `output`, if the key computes it.
    pub const fn root(&self, output: Output) -> Option<Handle> {
        match output {
            Output::Albedo => self.albedo,
            Output::Height => self.height,
            Output::Normal => self.normal,
            Output::MetallicRoughness => self.metallic_roughness,
            Output::Occlusion => self.occlusion,
            Output::Emissive => self.emissive,
        }
    }

    /// The type of expression `h`.
    pub fn ty(&self, h: Handle) -> Ty {
        match self.exprs[h.index()] {
            Expr::Uv { .. } => Ty::Uv,
            Expr::Fetch { .. } => Ty::Texel,
            Expr::Channel { .. } => Ty::Scalar,
            Expr::Rgb { .. } => Ty::Color,
            Expr::DecodeNormal { .. } | Expr::BlendNormals { .. } => Ty::Normal,
            Expr::Constant { ty, .. } => ty,
            Expr::Add(a, b) | Expr::Multiply(a, b) | Expr::Max(a, b) | Expr::Mix(a, b, _) => {
                if self.ty(a) == Ty::Color || self.ty(b) == Ty::Color {
                    Ty::Color
                } else {
                    Ty::Scalar
                }
            }
            Expr::Clamp { input, .. } | Expr::OneMinus(input) | Expr::Remap { input, .. } => self.ty(input),
            Expr::HeightBlend { .. } => Ty::Scalar,
        }
    }

    /// The inputs of expression `h`.
    pub fn inputs(&self, h: Handle) -> Vec<Handle> {
        match self.exprs[h.index()] {
            Expr::Uv { .. } | Expr::Constant { .. } => vec![],
            Expr::Fetch { uv, .. } => uv.into_iter().collect(),
            Expr::Channel { fetch, .. } | Expr::Rgb { fetch } | Expr::DecodeNormal { fetch, .. } => vec![fetch],
            Expr::Add(a, b) | Expr::Multiply(a, b) | Expr::Max(a, b) => vec![a, b],
            Expr::Mix(a, b, m) => vec![a, b, m],
            Expr::Clamp { input, .. } | Expr::OneMinus(input) | Expr::Remap { input, .. } => vec![input],
            Expr::HeightBlend { a, b, mask, .. } => vec![a, b, mask],
            Expr::BlendNormals { base, detail, .. } => vec![base, detail],
        }
    }

    /// Which expressions `output` reads (indexed by handle).
    pub fn reachable(&self, output: Output) -> Vec<bool> {
        let mut seen = vec![false; self.exprs.len()];
        let mut stack: Vec<Handle> = self.root(output).into_iter().collect();
        while let Some(h) = stack.pop() {
            if !std::mem::replace(&mut seen[h.index()], true) {
                stack.extend(self.inputs(h));
            }
        }
        seen
    }

    /// The texture slots `output` fetches, in fetch order (each once).
    pub fn fetched_slots(&self, output: Output) -> Vec<usize> {
        let seen = self.reachable(output);
        let mut slots = Vec::new();
        for (i, e) in self.exprs.iter().enumerate() {
            if let (true, Expr::Fetch { image, .. }) = (seen[i], e) {
                let slot = self.slots[*image as usize];
                if !slots.contains(&slot) {
                    slots.push(slot);
                }
            }
        }
        slots
    }

    /// Texture fetches one evaluation of `output` makes (shared fetches count once): what a
    /// graph height adds to the samples view per `height_at`.
    pub fn fetches(&self, output: Output) -> u32 {
        let seen = self.reachable(output);
        self.exprs
            .iter()
            .enumerate()
            .filter(|(i, e)| seen[*i] && matches!(e, Expr::Fetch { .. }))
            .count() as u32
    }

    /// Whether any expression satisfies `f` (for the template features).
    pub fn any(&self, f: impl Fn(&Expr) -> bool) -> bool {
        self.exprs.iter().any(f)
    }
}

/// The key's string part: `g[EXPR,...]` then `-aN`, `-hN`, `-nN`, `-mrN`, `-aoN`, `-emN` (the
/// slots' roots). Each
/// expression names its inputs by index: `uv` (a transform), `t1@0` (slot 1 through uv 0),
/// `2r` / `2rgb` (a channel / the RGB of fetch 2), `nm2[-rg][-gd]`, `k` / `kc` (a scalar / colour
/// runtime value), `add0-1`, `mul`, `max`, `mix0-1-2`, `clamp3`, `inv3`, `remap3`,
/// `hblend0-1-2`, `rnm0-1` / `udn` / `wo`.
impl fmt::Display for GraphKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("g[")?;
        for (i, e) in self.exprs.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            match *e {
                Expr::Uv { .. } => f.write_str("uv")?,
                Expr::Fetch { image, uv } => {
                    write!(f, "t{}", self.slots[image as usize])?;
                    if let Some(uv) = uv {
                        write!(f, "@{}", uv.0)?;
                    }
                }
                Expr::Channel { fetch, channel } => write!(f, "{}{}", fetch.0, channel.swizzle())?,
                Expr::Rgb { fetch } => write!(f, "{}rgb", fetch.0)?,
                Expr::DecodeNormal { fetch, format, green } => {
                    write!(f, "nm{}", fetch.0)?;
                    if format == NormalFormat::Rg {
                        f.write_str("-rg")?;
                    }
                    if green == GreenAxis::Down {
                        f.write_str("-gd")?;
                    }
                }
                Expr::Constant { ty, .. } => f.write_str(if ty == Ty::Color { "kc" } else { "k" })?,
                Expr::Add(a, b) => write!(f, "add{}-{}", a.0, b.0)?,
                Expr::Multiply(a, b) => write!(f, "mul{}-{}", a.0, b.0)?,
                Expr::Max(a, b) => write!(f, "max{}-{}", a.0, b.0)?,
                Expr::Mix(a, b, m) => write!(f, "mix{}-{}-{}", a.0, b.0, m.0)?,
                Expr::Clamp { input, .. } => write!(f, "clamp{}", input.0)?,
                Expr::OneMinus(input) => write!(f, "inv{}", input.0)?,
                Expr::Remap { input, .. } => write!(f, "remap{}", input.0)?,
                Expr::HeightBlend { a, b, mask, .. } => write!(f, "hblend{}-{}-{}", a.0, b.0, mask.0)?,
                Expr::BlendNormals { base, detail, method } => {
                    let name = match method {
                        NormalBlend::Rnm => "rnm",
                        NormalBlend::Udn => "udn",
                        NormalBlend::Whiteout => "wo",
                    };
                    write!(f, "{name}{}-{}", base.0, detail.0)?
                }
            }
        }
        f.write_str("]")?;
        for output in Output::ALL {
            if let Some(root) = self.root(output) {
                write!(f, "-{}{}", output.tag(), root.0)?;
            }
        }
        Ok(())
    }
}

/// A graph lowered for one permutation: its key and the runtime values of its uniforms.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    /// The structure (its `slots` are image indices until planning assigns texture slots).
    pub key: GraphKey,
    /// The texture name of each image (`key.slots` order).
    pub images: Vec<String>,
    /// The value of each uniform `g0, g1, ...`.
    pub values: Vec<[f32; 4]>,
    /// The name of each uniform: the node it comes from (`Param` nodes: their name), with
    /// `.row0` / `.row1` for a uv transform's two.
    pub names: Vec<String>,
}

/// The uv transform's two uniform rows, `KHR_texture_transform`'s `T * R * S` folded:
/// `u' = cos sx u + sin sy v + ox`, `v' = -sin sx u + cos sy v + oy` (the extension's worked
/// example, rotation 90 degrees, scale 0.5, offset (0, 1), maps the tile onto its lower left
/// quadrant; `tests/graph.rs` checks it).
pub fn uv_rows(scale: [f32; 2], offset: [f32; 2], rotation: f32) -> [[f32; 4]; 2] {
    let (s, c) = rotation.sin_cos();
    [
        [c * scale[0], s * scale[1], offset[0], 0.0],
        [-s * scale[0], c * scale[1], offset[1], 0.0],
    ]
}

/// The node each graph slot reads: every slot that names one (`Outputs::of`), or the ones a
/// permutation reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outputs<'a> {
    /// The albedo's node, when the albedo is read.
    pub albedo: Option<&'a str>,
    /// The height's node, when heights are read.
    pub height: Option<&'a str>,
    /// The normal's node, when the normal map is read.
    pub normal: Option<&'a str>,
    /// The metallic-roughness node, when metallic-roughness lighting reads it.
    pub metallic_roughness: Option<&'a str>,
    /// The occlusion node, when metallic-roughness lighting reads it.
    pub occlusion: Option<&'a str>,
    /// The emissive node, when metallic-roughness lighting reads it.
    pub emissive: Option<&'a str>,
}

impl<'a> Outputs<'a> {
    /// Every slot of `m` that names a node of its graph (a permutation keeps those it reads).
    pub fn of(m: &'a crate::material::Material) -> Outputs<'a> {
        let node = |name: &'a str| m.graph.contains_key(name).then_some(name);
        Outputs {
            albedo: m.albedo.as_deref().and_then(node),
            height: match m.height.as_ref().map(|h| &h.source) {
                Some(crate::material::HeightSource::Texture(tc)) => node(&tc.texture),
                _ => None,
            },
            normal: m.normal_map.as_ref().and_then(|n| node(&n.texture)),
            metallic_roughness: m.lighting.metallic_roughness.as_deref().and_then(node),
            occlusion: m.lighting.occlusion.as_ref().and_then(|o| node(&o.texture)),
            emissive: m.lighting.emissive_texture.as_deref().and_then(node),
        }
    }

    /// Every slot's node, in build order.
    pub fn all(&self) -> [Option<&'a str>; 6] {
        [
            self.albedo,
            self.height,
            self.normal,
            self.metallic_roughness,
            self.occlusion,
            self.emissive,
        ]
    }
}

/// Lowers the nodes `outputs` read (a graph [`check`] accepted) into a [`Graph`]: post order
/// from the albedo, then the height, the normal, the metallic-roughness, the occlusion and the
/// emissive (so a material without the later ones keeps its handles); one fetch per (texture, uv node); one
/// uniform (two for a uv transform) per node holding runtime values.
pub fn build(nodes: &std::collections::BTreeMap<String, Node>, outputs: Outputs) -> Graph {
    let mut b = Builder {
        nodes,
        memo: Default::default(),
        fetches: Default::default(),
        graph: Graph {
            key: GraphKey {
                exprs: Vec::new(),
                slots: Vec::new(),
                albedo: None,
                height: None,
                normal: None,
                metallic_roughness: None,
                occlusion: None,
                emissive: None,
                uniforms: 0,
            },
            images: Vec::new(),
            values: Vec::new(),
            names: Vec::new(),
        },
    };
    b.graph.key.albedo = outputs.albedo.map(|n| b.node(n));
    b.graph.key.height = outputs.height.map(|n| b.node(n));
    b.graph.key.normal = outputs.normal.map(|n| b.node(n));
    b.graph.key.metallic_roughness = outputs.metallic_roughness.map(|n| b.node(n));
    b.graph.key.occlusion = outputs.occlusion.map(|n| b.node(n));
    b.graph.key.emissive = outputs.emissive.map(|n| b.node(n));
    b.graph.key.uniforms = b.graph.values.len() as u16;
    b.graph.key.slots = (0..b.graph.images.len()).collect();
    b.graph
}

struct Builder<'a> {
    nodes: &'a std::collections::BTreeMap<String, Node>,
    memo: std::collections::BTreeMap<&'a str, Handle>,
    fetches: std::collections::BTreeMap<(&'a str, Option<Handle>), Handle>,
    graph: Graph,
}

impl<'a> Builder<'a> {
    fn push(&mut self, e: Expr) -> Handle {
        self.graph.key.exprs.push(e);
        Handle(self.graph.key.exprs.len() as u16 - 1)
    }

    fn uniform(&mut self, name: String, value: [f32; 4]) -> u16 {
        self.graph.values.push(value);
        self.graph.names.push(name);
        self.graph.values.len() as u16 - 1
    }

    fn fetch(&mut self, texture: &'a str, uv: &'a Option<String>) -> Handle {
        let uv = uv.as_deref().map(|n| self.node(n));
        if let Some(h) = self.fetches.get(&(texture, uv)) {
            return *h;
        }
        let image = match self.graph.images.iter().position(|t| t == texture) {
            Some(i) => i,
            None => {
                self.graph.images.push(texture.to_string());
                self.graph.images.len() - 1
            }
        } as u16;
        let h = self.push(Expr::Fetch { image, uv });
        self.fetches.insert((texture, uv), h);
        h
    }

    fn node(&mut self, name: &'a str) -> Handle {
        if let Some(h) = self.memo.get(name) {
            return *h;
        }
        let node = &self.nodes[name];
        let e = match node {
            Node::Uv {
                scale,
                offset,
                rotation,
            } => {
                let [r0, r1] = uv_rows(*scale, *offset, *rotation);
                let uniform = self.uniform(format!("{name}.row0"), r0);
                self.uniform(format!("{name}.row1"), r1);
                Expr::Uv { uniform }
            }
            Node::Texture { texture, channel, uv } => {
                let fetch = self.fetch(texture, uv);
                match channel {
                    Some(channel) => Expr::Channel {
                        fetch,
                        channel: *channel,
                    },
                    None => Expr::Rgb { fetch },
                }
            }
            Node::NormalMap {
                texture,
                uv,
                format,
                green,
            } => Expr::DecodeNormal {
                fetch: self.fetch(texture, uv),
                format: *format,
                green: *green,
            },
            Node::Scalar(v) => Expr::Constant {
                ty: Ty::Scalar,
                uniform: self.uniform(name.to_string(), [*v, 0.0, 0.0, 0.0]),
            },
            Node::Color(c) => Expr::Constant {
                ty: Ty::Color,
                uniform: self.uniform(name.to_string(), [c[0], c[1], c[2], 0.0]),
            },
            Node::Param { name: param, value } => {
                let (ty, v) = match value {
                    ParamDefault::Scalar(v) => (Ty::Scalar, [*v, 0.0, 0.0, 0.0]),
                    ParamDefault::Color(c) => (Ty::Color, [c[0], c[1], c[2], 0.0]),
                };
                Expr::Constant {
                    ty,
                    uniform: self.uniform(param.clone(), v),
                }
            }
            Node::Add { a, b } => Expr::Add(self.node(a), self.node(b)),
            Node::Multiply { a, b } => Expr::Multiply(self.node(a), self.node(b)),
            Node::Max { a, b } => Expr::Max(self.node(a), self.node(b)),
            Node::Mix { a, b, mask } => Expr::Mix(self.node(a), self.node(b), self.node(mask)),
            Node::Clamp { input, min, max } => Expr::Clamp {
                input: self.node(input),
                uniform: self.uniform(name.to_string(), [*min, *max, 0.0, 0.0]),
            },
            Node::OneMinus { input } => Expr::OneMinus(self.node(input)),
            Node::Remap { input, from, to } => Expr::Remap {
                input: self.node(input),
                uniform: self.uniform(name.to_string(), [from[0], from[1], to[0], to[1]]),
            },
            Node::HeightBlend { a, b, mask, depth } => {
                let (a, b, mask) = (self.node(a), self.node(b), self.node(mask));
                Expr::HeightBlend {
                    a,
                    b,
                    mask,
                    uniform: self.uniform(name.to_string(), [*depth, 0.0, 0.0, 0.0]),
                }
            }
            Node::BlendNormals { base, detail, method } => Expr::BlendNormals {
                base: self.node(base),
                detail: self.node(detail),
                method: *method,
            },
        };
        let h = self.push(e);
        self.memo.insert(name, h);
        h
    }
}

/// The named parameters of a material graph (its `Param` nodes) with their defaults.
pub fn params(nodes: &std::collections::BTreeMap<String, Node>) -> std::collections::BTreeMap<&str, ParamDefault> {
    nodes
        .values()
        .filter_map(|node| match node {
            Node::Param { name, value } => Some((name.as_str(), *value)),
            _ => None,
        })
        .collect()
}

/// Why a value cannot be given to a named parameter (a scene's `params`, `relief render
/// --param`).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    /// No `Param` node has the name; `known` are the names the material has.
    Unknown {
        /// The name given.
        name: String,
        /// The material's parameter names.
        known: Vec<String>,
    },
    /// The value is a scalar where the parameter is a colour, or the reverse.
    Type {
        /// The parameter.
        name: String,
        /// Its default (so its type).
        default: ParamDefault,
    },
    /// A value is not finite.
    NotFinite {
        /// The parameter.
        name: String,
    },
}

impl ParamDefault {
    /// `Scalar` or `Color`.
    pub const fn kind(&self) -> &'static str {
        match self {
            ParamDefault::Scalar(_) => "Scalar",
            ParamDefault::Color(_) => "Color",
        }
    }
}

impl fmt::Display for ParamDefault {
    /// As RON writes it: `Scalar(0.5)`, `Color(0.2, 0.4, 0.9)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamDefault::Scalar(v) => write!(f, "Scalar({v:?})"),
            ParamDefault::Color(c) => write!(f, "Color({:?}, {:?}, {:?})", c[0], c[1], c[2]),
        }
    }
}

impl ParamError {
    /// What is wrong (`material` names the material file).
    pub fn message(&self, material: &str) -> String {
        match self {
            ParamError::Unknown { name, known } if known.is_empty() => {
                format!("material \"{material}\" has no named parameters, so none called \"{name}\"")
            }
            ParamError::Unknown { name, .. } => format!("material \"{material}\" has no parameter \"{name}\""),
            ParamError::Type { name, default } => format!(
                "parameter \"{name}\" of material \"{material}\" is a {}, and this gives a {}",
                default.kind(),
                if default.kind() == "Color" { "Scalar" } else { "Color" }
            ),
            ParamError::NotFinite { name } => format!("parameter \"{name}\" has a value that is not finite"),
        }
    }

    /// What would be right.
    pub fn help(&self) -> String {
        match self {
            ParamError::Unknown { known, .. } if known.is_empty() => {
                "remove it, or add a `Param(name: ..., value: ...)` node to the material's graph".into()
            }
            ParamError::Unknown { known, .. } => format!("its parameters are: {}", known.join(", ")),
            ParamError::Type { default, .. } => format!("give a {} such as its default, {default}", default.kind()),
            ParamError::NotFinite { .. } => "use finite numbers".into(),
        }
    }
}

/// Checks `value` for the parameter `name` of the graph `nodes`.
pub fn check_param(
    nodes: &std::collections::BTreeMap<String, Node>,
    name: &str,
    value: &ParamDefault,
) -> Result<(), ParamError> {
    let declared = params(nodes);
    let Some(default) = declared.get(name) else {
        return Err(ParamError::Unknown {
            name: name.to_string(),
            known: declared.keys().map(|k| k.to_string()).collect(),
        });
    };
    if default.kind() != value.kind() {
        return Err(ParamError::Type {
            name: name.to_string(),
            default: *default,
        });
    }
    let finite = match value {
        ParamDefault::Scalar(v) => v.is_finite(),
        ParamDefault::Color(c) => c.iter().all(|v| v.is_finite()),
    };
    if !finite {
        return Err(ParamError::NotFinite { name: name.to_string() });
    }
    Ok(())
}

/// Sets every `Param` node named `name` to `value` (a value [`check_param`] accepted). Only
/// runtime values change: the graph's key, so the permutation, stays.
pub fn set_param(nodes: &mut std::collections::BTreeMap<String, Node>, name: &str, value: ParamDefault) {
    for node in nodes.values_mut() {
        if let Node::Param { name: n, value: v } = node
            && n == name
        {
            *v = value;
        }
    }
}
