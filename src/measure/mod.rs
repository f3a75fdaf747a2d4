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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::material::{DebugOutput, Mode};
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
}

impl Technique {
    /// Every technique, in the CSV's order.
    pub const ALL: [Technique; 6] = [
        Technique::Normal,
        Technique::Parallax,
        Technique::ParallaxLimited,
        Technique::Steep,
        Technique::Occlusion,
        Technique::Relief,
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
        }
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
}

/// One permutation of the sweep. `samples` is the exact layer count (`samples: (min: n, max: n)`)
/// and is ignored unless the technique marches; `refine_steps` only matters for relief.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TechniqueConfig {
    /// Which technique.
    pub technique: Technique,
    /// Layers (min = max); ignored unless the technique marches.
    pub samples: u32,
    /// Binary-search steps; relief only.
    pub refine_steps: u32,
}

impl TechniqueConfig {
    /// A technique that takes no sample count.
    pub const fn plain(technique: Technique) -> TechniqueConfig {
        TechniqueConfig {
            technique,
            samples: 0,
            refine_steps: 0,
        }
    }

    /// Layer count as the CSV writes it: 0 for techniques that do not march.
    pub(crate) fn samples_column(&self) -> u32 {
        if self.technique.marches() { self.samples } else { 0 }
    }

    /// Refinement steps as the CSV writes it: 0 except for relief.
    pub(crate) fn refine_column(&self) -> u32 {
        if self.technique == Technique::Relief {
            self.refine_steps
        } else {
            0
        }
    }

    /// A short unique label, e.g. `relief-s32-r5`.
    pub fn label(&self) -> String {
        match self.technique {
            Technique::Relief => format!("relief-s{}-r{}", self.samples, self.refine_steps),
            t if t.marches() => format!("{}-s{}", t.name(), self.samples),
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
    /// The R (or grey) channel of an 8-bit PNG.
    File(PathBuf),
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

    /// The short name used in CSV files: `bumps`, `bricks`, `const0.50`, or the file stem.
    pub fn name(&self) -> String {
        match &self.source {
            HeightSource::Pattern(p) => format!("{p:?}").to_lowercase(),
            HeightSource::Constant(c) => format!("const{c:.2}"),
            HeightSource::File(path) => path
                .file_stem()
                .map_or("file".into(), |s| s.to_string_lossy().into_owned()),
        }
    }

    /// The heights the GPU samples, as the CPU ground truth sees them: 8-bit values k / 255.
    pub fn heightfield(&self) -> Result<Heightfield, String> {
        match &self.source {
            HeightSource::Pattern(p) => Ok(procedural::heightfield(*p, procedural::DEFAULT_SIZE)),
            HeightSource::Constant(c) => Heightfield::new(1, 1, vec![*c]).map_err(|e| e.to_string()),
            HeightSource::File(path) => {
                let texture = load_png(path).map_err(|e| e.to_string())?;
                if texture.bits > 8 {
                    // The renderer uploads deeper PNGs as half floats: the truth would not be k / 255.
                    return Err(format!(
                        "{}: measurements need an 8-bit height PNG, this one has {} bits",
                        path.display(),
                        texture.bits
                    ));
                }
                Heightfield::from_texture(&texture, 0, false).map_err(|e| format!("{}: {e}", path.display()))
            }
        }
    }

    /// Folder the material's texture files are relative to.
    pub fn base_dir(&self) -> &Path {
        match &self.source {
            HeightSource::File(path) => path.parent().unwrap_or(Path::new(".")),
            _ => Path::new("."),
        }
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
    let (height_texture, albedo, normals) = match &surface.source {
        HeightSource::Pattern(p) => (
            Some(format!("Procedural(pattern: {p:?}, output: Height)")),
            Some(format!("Procedural(pattern: {p:?}, output: Albedo)")),
            format!("Procedural(pattern: {p:?}, output: Normal)"),
        ),
        HeightSource::Constant(_) => (None, None, "Procedural(pattern: Bumps, output: Normal)".to_string()),
        HeightSource::File(path) => {
            let file = path
                .file_name()
                .map_or(String::new(), |f| f.to_string_lossy().into_owned());
            (
                Some(format!("File({file:?})")),
                None,
                "Procedural(pattern: Bumps, output: Normal)".to_string(),
            )
        }
    };
    let technique = config.technique;
    let shaded = output == Output::Shaded;
    let mut s = format!(
        "(\n    name: Some({:?}),\n    mode: {},\n    textures: {{\n",
        config.label(),
        technique.mode()
    );
    if technique == Technique::Normal {
        let _ = writeln!(s, "        \"normals\": {normals},");
    } else if let Some(t) = &height_texture {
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
        let source = match &surface.source {
            HeightSource::Constant(c) => format!("Constant({c:?})"),
            _ => "Texture(texture: \"heights\")".to_string(),
        };
        let _ = writeln!(
            s,
            "    height: (source: {source}, scale: {:?}, bias: {:?}),",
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
        let _ = writeln!(s, "    samples: (min: {n}, max: {n}),", n = config.samples);
    }
    if technique == Technique::Relief {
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
    match &surface.source {
        HeightSource::Pattern(p) => format!(
            "(\n    name: Some(\"texture_only\"),\n    mode: TextureOnly,\n    textures: {{ \"albedo\": Procedural(pattern: {p:?}, output: Albedo) }},\n    albedo: \"albedo\",\n)"
        ),
        _ => "(\n    name: Some(\"texture_only\"),\n    mode: TextureOnly,\n)".to_string(),
    }
}

/// Compiles a measurement material (one light when shaded, none for debug outputs).
pub fn compile(source: &str, surface: &Surface) -> Result<crate::Compiled, crate::Error> {
    let name = format!("<measure {}>", surface.name());
    crate::compile_str(source, &name, surface.base_dir(), crate::SceneNeeds::default())
}
