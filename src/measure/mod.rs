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
pub mod ground_truth;
pub mod lighting_cost;
pub mod permutation_cost;
pub mod scene;
pub mod sweep;
pub mod tune;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::material::{Channel, DebugOutput, Mode, TextureSource};
use crate::surface::heightfield::Heightfield;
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
        if let Some(height) = &checked.material.height
            && let crate::material::HeightSource::Texture(tc) = &height.source
            && !checked.material.textures.contains_key(&tc.texture)
        {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let at = crate::material::diagnostic::locate(&text, &["height", "source", "texture"]);
            let (line, column) = crate::material::line_column(&text, at.start);
            return Err(format!(
                "{}:{line}:{column}: this material's height is the graph node \"{}\"; the ground truth measures one height texture\n  \
                 help: measure a material whose height names a texture (a graph height is checked GPU against CPU by the render tests)",
                path.display(),
                tc.texture
            ));
        }
        Ok(Surface::from_checked(&checked).expect("the material has a height texture"))
    }

    /// The height input of a checked material (`None` if it has none, or if its height is a
    /// material-graph node: the ground truth measures one height texture).
    pub fn from_checked(checked: &crate::material::CheckedMaterial) -> Option<Surface> {
        let m = &checked.material;
        let height = m.height.as_ref()?;
        if let crate::material::HeightSource::Texture(tc) = &height.source
            && !m.textures.contains_key(&tc.texture)
        {
            return None;
        }
        let source = match &height.source {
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
            HeightSource::Texture { name, .. } => name.clone(),
        }
    }

    /// How far below the polygon the field can reach, in uv units (for framing).
    pub fn depth(&self) -> f32 {
        self.scale.abs() + self.bias.abs()
    }

    /// The heights the GPU samples, as the CPU ground truth sees them: 8-bit values k / 255,
    /// deeper PNGs rounded to the half floats the renderer uploads them as.
    pub fn heightfield(&self) -> Result<Heightfield, String> {
        let (texture, channel, depth) = match &self.source {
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
            HeightSource::Texture { base_dir, .. } => base_dir,
            _ => Path::new("."),
        }
    }

    /// RON of the height texture entry, the channel and the kind (`None` for a constant).
    fn height_texture(&self) -> Option<(String, Channel, bool)> {
        match &self.source {
            HeightSource::Pattern(p) => {
                Some((format!("Procedural(pattern: {p:?}, output: Height)"), Channel::R, false))
            }
            HeightSource::Constant(_) => None,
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
    let albedo = matches!(surface.source, HeightSource::Pattern(_)).then(|| surface.albedo());
    let technique = config.technique;
    let shaded = output == Output::Shaded;
    let mut s = format!(
        "(\n    name: Some({:?}),\n    mode: {},\n    textures: {{\n",
        config.label(),
        technique.mode()
    );
    if technique == Technique::Normal {
        let _ = writeln!(s, "        \"normals\": {normals},");
    } else if let Some((t, _, _)) = &height_texture {
        let _ = writeln!(s, "        \"heights\": {t},");
    }
    if let (Some(a), true) = (&albedo, shaded) {
        let _ = writeln!(s, "        \"albedo\": {a},");
    }
    s.push_str("    },\n");
    if let (Some(_), true) = (&albedo, shaded) {
        s.push_str("    albedo: \"albedo\",\n");
    }
    if technique == Technique::Normal {
        s.push_str("    normal_map: (texture: \"normals\"),\n");
    } else {
        let (source, kind) = match &height_texture {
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
        let normal = if height_texture.is_some() && shaded {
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
