//! Accuracy and cost measurement: ground truth, error metrics and GPU timings.
//!
//! Every heightfield technique approximates one surface (ARCHITECTURE.md, "The displaced
//! surface"): `z(uv) = scale * h(uv) + bias`, seen along the ray `uv(z) = uv0 + z (V.x, -V.y) / V.z`.
//! This module builds one material per technique and sample count ([`material_source`]),
//! renders its `debug: Uv` output on the built-in quad under an orthographic camera
//! ([`scene`]), and compares each pixel with [`Heightfield::first_intersection`], the CPU ground
//! truth ([`ground_truth`]). [`sweep`] runs the whole grid and adds image error against
//! displaced geometry, GPU time and height fetches. [`permutation_cost`] times minimal modules
//! against the uber shader, [`lighting_cost`] tangent- against world-space lighting.

pub mod budget;
mod graph_height;
pub mod ground_truth;
pub mod lighting_cost;
pub mod permutation_cost;
pub mod scene;
pub mod sweep;
pub mod tune;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec2;

pub use graph_height::GraphHeight;

use crate::graph::Node;
use crate::material::{Channel, DebugOutput, Mode, TextureSource};
use crate::surface::heightfield::{HeightFunction, Heightfield};
use crate::surface::procedural::{self, Pattern};
use crate::surface::texture::load_png;

/// The techniques compared, by their CSV name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Technique {
    /// Normal mapping: no uv shift at all, the zero-cost baseline of the uv error.
    Normal,
    /// Kaneko et al. 2001: one shift by `h v.xy / v.z`.
    Parallax,
    /// Welsh 2004: one shift by `h v.xy`.
    ParallaxLimited,
    /// McGuire and McGuire 2005: a layer march.
    Steep,
    /// Tatarchuk 2006: a layer march and the last segment intersected.
    Occlusion,
    /// Policarpo et al. 2005: a layer march and a binary search.
    Relief,
    /// Dummer 2006 cones read per bilinear cell, then a binary search of the last bracket.
    ConeStep,
    /// Tevs, Ihrke and Seidel 2008: a max-pyramid traversal that never misses.
    MaxMip,
}

impl Technique {
    /// Every technique, in the CSV's order.
    pub const ALL: [Technique; 8] = [
        Technique::Normal,
        Technique::Parallax,
        Technique::ParallaxLimited,
        Technique::Steep,
        Technique::Occlusion,
        Technique::Relief,
        Technique::ConeStep,
        Technique::MaxMip,
    ];

    /// The material mode it measures; its name and knobs come from that mode's record.
    pub const fn material_mode(self) -> Mode {
        match self {
            Technique::Normal => Mode::NormalMap,
            Technique::Parallax => Mode::Parallax,
            Technique::ParallaxLimited => Mode::ParallaxLimited,
            Technique::Steep => Mode::Steep,
            Technique::Occlusion => Mode::Occlusion,
            Technique::Relief => Mode::Relief,
            Technique::ConeStep => Mode::ConeStep,
            Technique::MaxMip => Mode::MaxMip,
        }
    }

    /// The technique measuring `mode`, if the sweep measures it (every uv search does).
    pub fn of_mode(mode: Mode) -> Option<Technique> {
        Technique::ALL.into_iter().find(|t| t.material_mode() == mode)
    }

    /// The name in CSV files and tables (the technique record's key).
    pub fn name(self) -> &'static str {
        crate::technique::of_mode(self.material_mode()).key
    }

    /// The `mode:` of the material text the sweep writes.
    fn mode(self) -> String {
        format!("{:?}", self.material_mode())
    }

    /// Whether the technique marches layers (and so takes a sample count).
    pub fn marches(self) -> bool {
        crate::technique::of_mode(self.material_mode()).knobs.samples
    }

    /// Whether the technique takes `refine_steps` (relief and cone stepping).
    pub fn refines(self) -> bool {
        crate::technique::of_mode(self.material_mode()).knobs.refine_steps
    }
}

/// One permutation of the sweep: a technique, its layer counts and refinement steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TechniqueConfig {
    /// Which technique.
    pub technique: Technique,
    /// Most layers (seen edge-on); ignored unless the technique marches.
    pub samples: u32,
    /// Fewest layers (seen head-on), `n = mix(max, min, |v.z|)`; 0 means `samples` (a fixed
    /// count). Bevy's default is 1 to 16.
    pub min_samples: u32,
    /// Binary-search steps; techniques that refine only ([`Technique::refines`]).
    pub refine_steps: u32,
}

impl TechniqueConfig {
    /// A technique that takes no sample count.
    pub const fn plain(technique: Technique) -> TechniqueConfig {
        TechniqueConfig {
            technique,
            samples: 0,
            min_samples: 0,
            refine_steps: 0,
        }
    }

    /// A technique with a fixed layer count (min = max) and `refine_steps`.
    pub const fn fixed(technique: Technique, samples: u32, refine_steps: u32) -> TechniqueConfig {
        TechniqueConfig {
            technique,
            samples,
            min_samples: 0,
            refine_steps,
        }
    }

    /// Layer count as the CSV writes it (the most layers): 0 for techniques that do not march.
    pub(crate) fn samples_column(&self) -> u32 {
        if self.technique.marches() { self.samples } else { 0 }
    }

    /// Fewest layers as the CSV writes it: equal to `samples` for a fixed count.
    pub(crate) fn min_samples_column(&self) -> u32 {
        match (self.technique.marches(), self.min_samples) {
            (false, _) => 0,
            (true, 0) => self.samples,
            (true, min) => min.min(self.samples),
        }
    }

    /// Refinement steps as the CSV writes it: 0 for techniques that do not refine.
    pub(crate) fn refine_column(&self) -> u32 {
        if self.technique.refines() { self.refine_steps } else { 0 }
    }

    /// A short unique label, e.g. `relief-s32-r5`, `occlusion-s1-16`, `cone-s16-r5`.
    pub fn label(&self) -> String {
        let samples = match self.min_samples_column() {
            min if min != self.samples => format!("s{min}-{}", self.samples),
            _ => format!("s{}", self.samples),
        };
        match self.technique {
            t if t.refines() => format!("{}-{samples}-r{}", t.name(), self.refine_steps),
            t if t.marches() => format!("{}-{samples}", t.name()),
            t => t.name().to_string(),
        }
    }
}

/// Where the heights come from.
#[derive(Clone, Debug, PartialEq)]
pub enum HeightSource {
    /// A procedural pattern at [`procedural::DEFAULT_SIZE`] texels, with its albedo and normals.
    Pattern(Pattern),
    /// One height everywhere (a flat field at `scale * value + bias`).
    Constant(f32),
    /// The R (or grey) channel of a PNG (8 or 16 bits).
    File(PathBuf),
    /// A material's height input: its image, channel and kind.
    Texture {
        /// The name in CSV files (the material's).
        name: String,
        /// The image.
        source: TextureSource,
        /// The channel read.
        channel: Channel,
        /// A depth map (white = low).
        depth: bool,
        /// The folder the image's file is relative to.
        base_dir: PathBuf,
    },
    /// A material's height that is a graph node ([`GraphHeight`]).
    Graph {
        /// The name in CSV files (the material's).
        name: String,
        /// The node the height names.
        node: String,
        /// The material's graph.
        nodes: BTreeMap<String, Node>,
        /// The textures the graph's nodes read.
        textures: BTreeMap<String, TextureSource>,
        /// The folder their files are relative to.
        base_dir: PathBuf,
    },
}

/// The height function a measurement intersects: one texture's heights or a graph's.
#[derive(Clone, Debug)]
pub enum Height {
    /// A pattern, a file, a material's height texture or a constant (1x1).
    Field(Heightfield),
    /// A material graph's height.
    Graph(GraphHeight),
}

impl HeightFunction for Height {
    fn height(&self, uv: Vec2) -> f32 {
        match self {
            Height::Field(f) => f.sample(uv),
            Height::Graph(g) => g.height(uv),
        }
    }
    fn bounds(&self) -> (f32, f32) {
        match self {
            Height::Field(f) => f.bounds(),
            Height::Graph(g) => g.bounds(),
        }
    }
    fn texels(&self) -> Vec2 {
        match self {
            Height::Field(f) => f.texels(),
            Height::Graph(g) => g.texels(),
        }
    }
}

/// Texels per uv unit of every uv error: a map's size (a constant, 1x1 field counts 256), a
/// graph's finest read ([`GraphHeight`]'s rule).
pub fn error_texels(height: &dyn HeightFunction) -> Vec2 {
    match height.texels() {
        t if t == Vec2::ONE => Vec2::splat(256.0),
        t => t,
    }
}

impl Height {
    /// How the sweep's notes state the error unit.
    pub fn unit_note(&self) -> String {
        let t = error_texels(self);
        match self {
            Height::Field(_) => format!("texels of the {}x{} height map", t.x, t.y),
            Height::Graph(g) => format!(
                "{}x{} texels per uv unit (a graph height of {} fetches: the finest texel spacing among its reads, texture size x uv scale)",
                t.x,
                t.y,
                g.fetches()
            ),
        }
    }
}

/// The displaced surface `z(uv) = scale * h(uv) + bias` a measurement looks at.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Where the heights come from.
    pub source: HeightSource,
    /// Height of white, uv units.
    pub scale: f32,
    /// Offset of the field, uv units.
    pub bias: f32,
}

/// Height scale of the sweep: the scale the procedural normal maps are made for, so normal
/// mapping and the height-derived normals describe the same surface.
pub const SWEEP_SCALE: f32 = procedural::DEFAULT_NORMAL_SCALE;

impl Surface {
    /// A procedural pattern at the sweep's scale, pushed down so its top is the polygon
    /// (bias = -scale, Policarpo's convention: rays enter the field at the polygon).
    pub fn pattern(pattern: Pattern) -> Surface {
        Surface {
            source: HeightSource::Pattern(pattern),
            scale: SWEEP_SCALE,
            bias: -SWEEP_SCALE,
        }
    }

    /// The height input of a material file: its texture, channel, height or depth kind, scale
    /// and bias. Errors name the file (and, for a material without heights, its `mode` line).
    pub fn from_material(path: &Path) -> Result<Surface, String> {
        let checked = crate::material::load_material(path).map_err(|e| crate::material::report(&e))?;
        if checked.material.height.is_none() {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let at = crate::material::diagnostic::locate(&text, &["mode"]);
            let (line, column) = crate::material::line_column(&text, at.start);
            return Err(format!(
                "{}:{line}:{column}: this material has no `height:` input, so there is no height map to measure\n  \
                 help: measure a material with `height: (source: Texture(texture: \"...\"), ...)`",
                path.display()
            ));
        }
        Ok(Surface::of_material(&checked).expect("the material has a height input"))
    }

    /// The height input of a checked material when it reads one texture or is a constant
    /// (`None` if it has none, or if its height is a material-graph node: callers that need a
    /// single [`Heightfield`] take this; [`Surface::of_material`] takes graphs too).
    pub fn from_checked(checked: &crate::material::CheckedMaterial) -> Option<Surface> {
        Surface::of_material(checked).filter(|s| !matches!(s.source, HeightSource::Graph { .. }))
    }

    /// The height input of a checked material: a texture, a constant or a graph node (`None`
    /// if it has none).
    pub fn of_material(checked: &crate::material::CheckedMaterial) -> Option<Surface> {
        let m = &checked.material;
        let height = m.height.as_ref()?;
        let source = match &height.source {
            crate::material::HeightSource::Texture(tc) if !m.textures.contains_key(&tc.texture) => {
                let textures = crate::graph::node_textures(m)
                    .filter_map(|t| Some((t.to_string(), m.textures.get(t)?.clone())))
                    .collect();
                HeightSource::Graph {
                    name: checked.name.clone(),
                    node: tc.texture.clone(),
                    nodes: m.graph.clone(),
                    textures,
                    base_dir: checked.base_dir.clone(),
                }
            }
            crate::material::HeightSource::Texture(tc) => HeightSource::Texture {
                name: checked.name.clone(),
                source: m.textures[&tc.texture].clone(),
                channel: tc.channel,
                depth: height.kind == crate::material::HeightMapKind::Depth,
                base_dir: checked.base_dir.clone(),
            },
            crate::material::HeightSource::Constant(value) => HeightSource::Constant(*value),
        };
        Some(Surface {
            source,
            scale: height.scale,
            bias: height.bias,
        })
    }

    /// The short name used in CSV files: `bumps`, `bricks`, `const0.50`, the file stem, or the
    /// material's name.
    pub fn name(&self) -> String {
        match &self.source {
            HeightSource::Pattern(p) => format!("{p:?}").to_lowercase(),
            HeightSource::Constant(c) => format!("const{c:.2}"),
            HeightSource::File(path) => path
                .file_stem()
                .map_or("file".into(), |s| s.to_string_lossy().into_owned()),
            HeightSource::Texture { name, .. } | HeightSource::Graph { name, .. } => name.clone(),
        }
    }

    /// Whether the sweep and `relief tune` measure `technique` on this surface: every one but
    /// the modes that build acceleration data from one texture (cone stepping, max-mip), which
    /// a graph height cannot take.
    pub fn measures(&self, technique: Technique) -> bool {
        !(matches!(self.source, HeightSource::Graph { .. }) && technique.material_mode().derives())
    }

    /// How far below the polygon the field can reach, in uv units (for framing).
    pub fn depth(&self) -> f32 {
        self.scale.abs() + self.bias.abs()
    }

    /// The height function the ground truth intersects: [`Surface::heightfield`], or a graph
    /// height's [`GraphHeight`] (its textures read as the CPU reference reads them).
    pub fn height(&self) -> Result<Height, String> {
        match &self.source {
            HeightSource::Graph {
                node,
                nodes,
                textures,
                base_dir,
                name,
            } => GraphHeight::new(nodes, node, textures, base_dir)
                .map(Height::Graph)
                .map_err(|e| format!("{name}: {e}")),
            _ => self.heightfield().map(Height::Field),
        }
    }

    /// The heights the GPU samples, as the CPU ground truth sees them: 8-bit values k / 255,
    /// deeper PNGs rounded to the half floats the renderer uploads them as. A graph height is
    /// not one map: it errors (take [`Surface::height`]).
    pub fn heightfield(&self) -> Result<Heightfield, String> {
        let (texture, channel, depth) = match &self.source {
            HeightSource::Graph { name, node, .. } => {
                return Err(format!(
                    "{name}: the height is the graph node \"{node}\", a function of several reads, not one height map"
                ));
            }
            HeightSource::Pattern(p) => return Ok(procedural::heightfield(*p, procedural::DEFAULT_SIZE)),
            HeightSource::Constant(c) => return Heightfield::new(1, 1, vec![*c]).map_err(|e| e.to_string()),
            HeightSource::File(path) => (load_png(path).map_err(|e| e.to_string())?, Channel::R, false),
            HeightSource::Texture {
                source,
                channel,
                depth,
                base_dir,
                ..
            } => (
                crate::render::material::load_source(source, base_dir).map_err(|e| e.to_string())?,
                *channel,
                *depth,
            ),
        };
        crate::render::material::height_field(&texture, channel, depth).map_err(|e| format!("{}: {e}", self.name()))
    }

    /// Folder the material's texture files are relative to.
    pub fn base_dir(&self) -> &Path {
        match &self.source {
            HeightSource::File(path) => path.parent().unwrap_or(Path::new(".")),
            HeightSource::Texture { base_dir, .. } | HeightSource::Graph { base_dir, .. } => base_dir,
            _ => Path::new("."),
        }
    }

    /// RON of the height texture entry, the channel and the kind (`None` for a constant).
    fn height_texture(&self) -> Option<(String, Channel, bool)> {
        match &self.source {
            HeightSource::Pattern(p) => {
                Some((format!("Procedural(pattern: {p:?}, output: Height)"), Channel::R, false))
            }
            HeightSource::Constant(_) | HeightSource::Graph { .. } => None,
            HeightSource::File(path) => {
                let file = path
                    .file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into_owned());
                Some((format!("File({file:?})"), Channel::R, false))
            }
            HeightSource::Texture {
                source, channel, depth, ..
            } => Some((texture_source_ron(source), *channel, *depth)),
        }
    }

    /// RON of an albedo for shaded renders and the texture-only baseline: the pattern's own, or
    /// a procedural one for other surfaces (so the baseline always samples one texture).
    fn albedo(&self) -> String {
        match &self.source {
            HeightSource::Pattern(p) => format!("Procedural(pattern: {p:?}, output: Albedo)"),
            _ => "Procedural(pattern: Bumps, output: Albedo)".to_string(),
        }
    }
}

/// A texture source as material RON.
fn texture_source_ron(source: &TextureSource) -> String {
    match source {
        TextureSource::File(file) => format!("File({file:?})"),
        TextureSource::Procedural(p) => match p.size {
            Some(size) => format!(
                "Procedural(pattern: {:?}, output: {:?}, size: Some({size}))",
                p.pattern, p.output
            ),
            None => format!("Procedural(pattern: {:?}, output: {:?})", p.pattern, p.output),
        },
    }
}

/// What a measurement material outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// Shaded colour with normals from the same heights (`shading_normal: FromHeight`; normal
    /// mapping reads the pattern's normal map, made from those heights at [`SWEEP_SCALE`]).
    Shaded,
    /// A `debug:` quantity instead of colour.
    Debug(DebugOutput),
}

/// RON text of one technique's material on `surface`.
pub fn material_source(config: &TechniqueConfig, surface: &Surface, output: Output) -> String {
    let height_texture = surface.height_texture();
    let normals = match &surface.source {
        HeightSource::Pattern(p) => format!("Procedural(pattern: {p:?}, output: Normal)"),
        _ => "Procedural(pattern: Bumps, output: Normal)".to_string(),
    };
    let technique = config.technique;
    let shaded = output == Output::Shaded;
    // The albedo texture_only_source draws the image reference with, so the image error
    // compares shading and not two colourings.
    let albedo = shaded.then(|| surface.albedo());
    let mut s = format!(
        "(\n    name: Some({:?}),\n    mode: {},\n    textures: {{\n",
        config.label(),
        technique.mode()
    );
    // A graph height brings its textures and nodes (the normal-mapped baseline reads neither).
    let graph = match &surface.source {
        HeightSource::Graph {
            node, nodes, textures, ..
        } if technique != Technique::Normal => Some((node, nodes, textures)),
        _ => None,
    };
    if technique == Technique::Normal {
        let _ = writeln!(s, "        \"normals\": {normals},");
    } else if let Some((t, _, _)) = &height_texture {
        let _ = writeln!(s, "        \"heights\": {t},");
    }
    for (name, source) in graph.iter().flat_map(|g| g.2) {
        let _ = writeln!(s, "        {name:?}: {},", texture_source_ron(source));
    }
    // A name no graph texture or node has.
    let mut albedo_name = String::from("albedo");
    while graph
        .is_some_and(|(_, nodes, textures)| nodes.contains_key(&albedo_name) || textures.contains_key(&albedo_name))
    {
        albedo_name.insert(0, '_');
    }
    if let Some(a) = &albedo {
        let _ = writeln!(s, "        {albedo_name:?}: {a},");
    }
    s.push_str("    },\n");
    if let Some((_, nodes, _)) = graph {
        s.push_str("    graph: {\n");
        for (name, node) in nodes {
            let node = crate::material::ron_options()
                .to_string(node)
                .expect("a graph node serialises");
            let _ = writeln!(s, "        {name:?}: {node},");
        }
        s.push_str("    },\n");
    }
    if albedo.is_some() {
        let _ = writeln!(s, "    albedo: {albedo_name:?},");
    }
    if technique == Technique::Normal {
        s.push_str("    normal_map: (texture: \"normals\"),\n");
    } else {
        let (source, kind) = match &height_texture {
            None if graph.is_some() => (format!("Texture(texture: {:?})", graph.expect("matched").0), "Height"),
            None => (
                format!(
                    "Constant({:?})",
                    match surface.source {
                        HeightSource::Constant(c) => c,
                        _ => 0.0,
                    }
                ),
                "Height",
            ),
            Some((_, channel, depth)) => (
                format!("Texture(texture: \"heights\", channel: {channel:?})"),
                if *depth { "Depth" } else { "Height" },
            ),
        };
        let _ = writeln!(
            s,
            "    height: (source: {source}, kind: {kind}, scale: {:?}, bias: {:?}),",
            surface.scale, surface.bias
        );
        // A constant field has no slope to shade with.
        let normal = if (height_texture.is_some() || graph.is_some()) && shaded {
            "FromHeight"
        } else {
            "Geometric"
        };
        let _ = writeln!(s, "    shading_normal: {normal},");
    }
    if technique.marches() {
        let _ = writeln!(
            s,
            "    samples: (min: {}, max: {}),",
            config.min_samples_column(),
            config.samples
        );
    }
    if technique.refines() {
        let _ = writeln!(s, "    refine_steps: {},", config.refine_steps);
    }
    if let Output::Debug(d) = output {
        let _ = writeln!(s, "    debug: {d:?},");
    }
    s.push(')');
    s
}

/// RON text of the texture-only material (albedo, geometric normal): the timing baseline and the
/// shading of the displaced-geometry reference.
pub(crate) fn texture_only_source(surface: &Surface) -> String {
    format!(
        "(\n    name: Some(\"texture_only\"),\n    mode: TextureOnly,\n    textures: {{ \"albedo\": {} }},\n    albedo: \"albedo\",\n)",
        surface.albedo()
    )
}

/// Compiles a measurement material (one light when shaded, none for debug outputs).
pub fn compile(source: &str, surface: &Surface) -> Result<crate::Compiled, crate::Error> {
    let name = format!("<measure {}>", surface.name());
    crate::compile_str(source, &name, surface.base_dir(), crate::SceneNeeds::default())
}
