//! Technique records: one entry per technique of the bump-mapping family and per lighting model.
//!
//! Each record holds what the pipeline needs to know about one technique and nothing else does:
//! its permutation-key fragment (also its name in sweep CSVs and tables), its WGSL templates,
//! the feature that switches them on, its CPU reference function, its knobs and its paper.
//! Adding a technique is a schema variant ([`Mode`]), a record here, its template in
//! `templates/` and its reference function in [`cpu`]; `ARCHITECTURE.md` gives the recipe.

pub mod cpu;

use crate::compose::Feature;
use crate::material::Mode;
use crate::plan::{Key, NormalSource, UvSearch};

/// A WGSL snippet of `templates/`, embedded at build time (the library reads no files).
#[derive(Clone, Copy, Debug)]
pub struct Template {
    /// File name under `templates/`, for error messages.
    pub file: &'static str,
    /// Its text.
    pub text: &'static str,
}

/// `template!("x.wgsl")`: the [`Template`] of `templates/x.wgsl`, embedded.
macro_rules! template {
    ($file:literal) => {
        $crate::technique::Template {
            file: $file,
            text: include_str!(concat!("../../templates/", $file)),
        }
    };
}
pub(crate) use template;

/// Which material fields a technique reads beyond its inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Knobs {
    /// `samples: (min, max)` (marching modes).
    pub samples: bool,
    /// `refine_steps` (relief).
    pub refine_steps: bool,
}

const NO_KNOBS: Knobs = Knobs {
    samples: false,
    refine_steps: false,
};
const MARCH_KNOBS: Knobs = Knobs {
    samples: true,
    refine_steps: false,
};

/// What a technique contributes.
#[derive(Clone, Copy, Debug)]
pub enum Stage {
    /// Finds the texture coordinate along the view ray: `search_uv` in its templates, and its
    /// CPU reference.
    UvSearch {
        /// On when the key's search is this technique.
        feature: Feature,
        /// The CPU reference of its `search_uv`.
        reference: cpu::SearchFn,
    },
    /// Provides the shading normal (its CPU reference decodes the same texels in
    /// `render::reference`, where the textures are).
    Normal {
        /// On when the key's normal source is this technique's (`None`: the geometric normal).
        feature: Option<Feature>,
    },
}

/// One technique of the family.
#[derive(Clone, Copy, Debug)]
pub struct Technique {
    /// The material mode it implements.
    pub mode: Mode,
    /// The fragment of permutation keys, sweep CSVs, tables and the CLI.
    pub key: &'static str,
    /// The snippets its module includes, in order.
    pub templates: &'static [Template],
    /// What it contributes (a uv search or a shading normal).
    pub stage: Stage,
    /// The material fields it reads beyond its inputs.
    pub knobs: Knobs,
    /// The paper it follows.
    pub paper: &'static str,
}

/// Every technique, in [`Mode::ALL`] order.
pub const TECHNIQUES: [Technique; 11] = [
    Technique {
        mode: Mode::TextureOnly,
        key: "texture",
        templates: &[],
        stage: Stage::Normal { feature: None },
        knobs: NO_KNOBS,
        paper: "",
    },
    Technique {
        mode: Mode::OffsetVector,
        key: "offset",
        templates: &[template!("offset_vector.wgsl")],
        stage: Stage::Normal {
            feature: Some(Feature::NormalOffset),
        },
        knobs: NO_KNOBS,
        paper: "Blinn 1978, Simulation of wrinkled surfaces",
    },
    Technique {
        mode: Mode::HeightField,
        key: "heightfield",
        templates: &[template!("height_normal.wgsl")],
        stage: Stage::Normal {
            feature: Some(Feature::NormalHeight),
        },
        knobs: NO_KNOBS,
        paper: "Blinn 1978, Simulation of wrinkled surfaces",
    },
    Technique {
        mode: Mode::NormalMap,
        key: "normal",
        templates: &[template!("normal_map.wgsl")],
        stage: Stage::Normal {
            feature: Some(Feature::NormalMap),
        },
        knobs: NO_KNOBS,
        paper: "Cohen, Olano and Manocha 1998; Cignoni et al. 1998",
    },
    Technique {
        mode: Mode::Parallax,
        key: "parallax",
        templates: &[template!("parallax.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvParallax,
            reference: cpu::parallax,
        },
        knobs: NO_KNOBS,
        paper: "Kaneko et al. 2001, Detailed shape representation with parallax mapping",
    },
    Technique {
        mode: Mode::ParallaxLimited,
        key: "parallax_limited",
        templates: &[template!("parallax_limited.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvLimited,
            reference: cpu::parallax_limited,
        },
        knobs: NO_KNOBS,
        paper: "Welsh 2004, Parallax mapping with offset limiting",
    },
    Technique {
        mode: Mode::Steep,
        key: "steep",
        templates: &[template!("march.wgsl"), template!("steep.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvSteep,
            reference: cpu::steep,
        },
        knobs: MARCH_KNOBS,
        paper: "McGuire and McGuire 2005, Steep parallax mapping",
    },
    Technique {
        mode: Mode::Occlusion,
        key: "occlusion",
        templates: &[template!("march.wgsl"), template!("occlusion.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvOcclusion,
            reference: cpu::occlusion,
        },
        knobs: MARCH_KNOBS,
        paper: "Tatarchuk 2006, Dynamic parallax occlusion mapping with approximate soft shadows",
    },
    Technique {
        mode: Mode::Relief,
        key: "relief",
        templates: &[template!("march.wgsl"), template!("relief.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvRelief,
            reference: cpu::relief,
        },
        knobs: Knobs {
            samples: true,
            refine_steps: true,
        },
        paper: "Policarpo, Oliveira and Comba 2005, Real-time relief mapping on arbitrary polygonal surfaces",
    },
    Technique {
        mode: Mode::ConeStep,
        key: "cone",
        templates: &[template!("march.wgsl"), template!("cone_step.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvConeStep,
            reference: cpu::cone_step,
        },
        knobs: Knobs {
            samples: true,
            refine_steps: true,
        },
        paper: "Dummer 2006, Cone step mapping; Policarpo and Oliveira 2007, Relaxed cone stepping for relief mapping (GPU Gems 3 ch. 18)",
    },
    Technique {
        mode: Mode::MaxMip,
        key: "maxmip",
        templates: &[template!("march.wgsl"), template!("max_mip.wgsl")],
        stage: Stage::UvSearch {
            feature: Feature::UvMaxMip,
            reference: cpu::max_mip,
        },
        knobs: MARCH_KNOBS,
        paper: "Tevs, Ihrke and Seidel 2008, Maximum mipmaps for fast, accurate, and scalable dynamic height field rendering; Drobot 2009, Quadtree displacement mapping",
    },
];

/// The record of a mode.
pub fn of_mode(mode: Mode) -> &'static Technique {
    TECHNIQUES
        .iter()
        .find(|t| t.mode == mode)
        .expect("TECHNIQUES has a record for every Mode")
}

/// The record of a key's uv search; without a search, the record of its normal source (so a
/// debug-uv view of a normal-mapped material is named `texture`, like the module it is).
pub fn of_key(key: &Key) -> &'static Technique {
    match search_mode(key.uv_search) {
        Some(mode) => of_mode(mode),
        None => of_normal(key.normal),
    }
}

/// The record providing a key's shading normal.
pub fn of_normal(normal: NormalSource) -> &'static Technique {
    of_mode(match normal {
        NormalSource::Geometric => Mode::TextureOnly,
        NormalSource::Offset { .. } => Mode::OffsetVector,
        NormalSource::Height => Mode::HeightField,
        // A graph normal is a (blended) normal map; compose takes its code from the graph.
        NormalSource::Map { .. } | NormalSource::Graph => Mode::NormalMap,
    })
}

/// The mode whose search `search` is.
pub const fn search_mode(search: UvSearch) -> Option<Mode> {
    match search {
        UvSearch::None => None,
        UvSearch::Parallax => Some(Mode::Parallax),
        UvSearch::ParallaxLimited => Some(Mode::ParallaxLimited),
        UvSearch::Steep { .. } => Some(Mode::Steep),
        UvSearch::Occlusion { .. } => Some(Mode::Occlusion),
        UvSearch::Relief { .. } => Some(Mode::Relief),
        UvSearch::ConeStep { .. } => Some(Mode::ConeStep),
        UvSearch::MaxMip { .. } => Some(Mode::MaxMip),
    }
}

/// A lighting model: its templates and the paper it follows. Its CPU reference is
/// [`cpu::blinn_phong`].
#[derive(Clone, Copy, Debug)]
pub struct LightingModel {
    /// Its name.
    pub key: &'static str,
    /// The snippets its modules include.
    pub templates: &'static [Template],
    /// The paper it follows.
    pub paper: &'static str,
}

/// The default lighting model.
pub const BLINN_PHONG: LightingModel = LightingModel {
    key: "blinn_phong",
    templates: &[template!("lighting.wgsl")],
    paper: "Blinn 1977, Models of light reflection for computer synthesized pictures",
};

/// The glTF 2.0 metallic-roughness BRDF; its CPU reference is [`cpu::metallic_roughness`].
pub const METALLIC_ROUGHNESS: LightingModel = LightingModel {
    key: "metallic_roughness",
    templates: &[template!("metallic_roughness.wgsl")],
    paper: "The Khronos Group, glTF 2.0 Specification, Appendix B: BRDF Implementation",
};

/// The record of a lighting model.
pub const fn lighting_model(model: crate::material::LightingModel) -> &'static LightingModel {
    match model {
        crate::material::LightingModel::BlinnPhong => &BLINN_PHONG,
        crate::material::LightingModel::MetallicRoughness => &METALLIC_ROUGHNESS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_has_one_record_in_order() {
        for (mode, record) in Mode::ALL.into_iter().zip(&TECHNIQUES) {
            assert_eq!(record.mode, mode);
            assert_eq!(record.knobs.samples, mode.marches(), "{mode:?}");
            assert_eq!(record.knobs.refine_steps, mode.refines(), "{mode:?}");
            assert_eq!(
                matches!(record.stage, Stage::UvSearch { .. }),
                mode.shifts_uv(),
                "{mode:?}"
            );
        }
        let keys: std::collections::BTreeSet<_> = TECHNIQUES.iter().map(|t| t.key).collect();
        assert_eq!(keys.len(), TECHNIQUES.len(), "key fragments are unique");
    }
}
