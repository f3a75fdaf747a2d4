//! relief: a material compiler for the bump-mapping family (bump, normal, parallax, relief mapping).
//!
//! A material is a RON description (`materials/*.ron`). [`compile_file`] turns it into a
//! [`Compiled`] module: a naga module that has passed validation, the WGSL naga writes for it,
//! and the [`emit::Layout`] an engine needs to build a pipeline. The stages are modules of their
//! own, in pipeline order: [`material`] -> [`plan`] -> [`compose`] -> [`emit`] -> [`render`]
//! -> [`measure`]; [`surface`] holds the CPU maths they share.
//!
//! ```
//! let source = r#"(
//!     mode: NormalMap,
//!     textures: { "bricks": Procedural(pattern: Bricks, output: Normal) },
//!     normal_map: (texture: "bricks"),
//! )"#;
//! let compiled = relief::compile_str(source, "wall.ron", std::path::Path::new("."), Default::default())
//!     .expect("a valid material");
//! // Everything needed to build a pipeline, without reading WGSL:
//! let material = compiled.material_block().expect("a lit material reads runtime values");
//! assert!(material.field("shininess").is_some());
//! assert_eq!(compiled.layout.vertex_attributes.len(), 4); // position, normal, uv, tangent
//! assert!(compiled.layout.textures.iter().all(|t| t.variable != "t_height"));
//! let bytes = compiled.material_params_bytes();
//! assert_eq!(bytes.len() as u32, material.size);
//! ```

#![warn(missing_docs)]

pub mod compose;
pub mod emit;
pub mod graph;
pub mod import;
pub mod material;
pub mod measure;
pub mod plan;
pub mod render;
pub mod scene;
pub mod surface;
pub mod technique;
pub mod testing;

use std::path::{Path, PathBuf};

pub use plan::SceneNeeds;
pub use plan::permutations::all_structural_permutations;

/// Everything that can go wrong between a material file and a module.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The material text is wrong; the diagnostics point at it.
    #[error("{0}")]
    Material(material::Diagnostics),
    /// The scene asks for something the material cannot do.
    #[error("{file}: {error}")]
    Plan {
        /// The material file.
        file: String,
        /// What the planner refused.
        error: plan::PlanError,
    },
    /// Generated code failed: a bug in relief, reported with the generated source.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// A compiled material: a validated module and everything needed to use it.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The plan it was compiled from (its key and what fills its bindings).
    pub plan: plan::Plan,
    /// The WGSL composed from templates, before naga (what naga parsed).
    pub composed: String,
    /// The validated, compacted module.
    pub module: naga::Module,
    /// naga's validation info for `module`.
    pub info: naga::valid::ModuleInfo,
    /// naga's WGSL writer output: canonical, and what snapshots keep.
    pub wgsl: String,
    /// The interface read back from the module.
    pub layout: emit::Layout,
    /// Folder that the material's texture files are relative to.
    pub base_dir: PathBuf,
}

impl Compiled {
    /// The permutation key (equal keys, equal modules); its `Display` is the readable name.
    pub fn key(&self) -> &plan::Key {
        &self.plan.key
    }

    /// The `material` uniform block's layout; `None` when the module reads no runtime value
    /// (an unlit debug view of a plain normal map, say).
    pub fn material_block(&self) -> Option<&emit::UniformBlock> {
        self.layout.uniforms.iter().find(|u| u.variable == "material")
    }

    /// Bytes of the `MaterialParams` uniform filled with the material's runtime values (empty
    /// when the module has no such uniform).
    pub fn material_params_bytes(&self) -> Vec<u8> {
        let Some(block) = self.material_block() else {
            return Vec::new();
        };
        let mut bytes = vec![0u8; block.size as usize];
        for param in &self.plan.params {
            let values: &[f32] = match &param.value {
                plan::ParamValue::F32(v) => std::slice::from_ref(v),
                plan::ParamValue::Vec4(v) => v,
            };
            block
                .write(&mut bytes, param.name.name(), values)
                .expect("plan params are the block's fields");
        }
        bytes
    }
}

/// Compiles a checked material for a scene's needs.
pub fn compile_checked(checked: &material::CheckedMaterial, needs: SceneNeeds, file: &str) -> Result<Compiled, Error> {
    let plan = plan::plan(checked, needs).map_err(|error| Error::Plan {
        file: file.to_string(),
        error,
    })?;
    let mut compiled = compile_plan(plan)?;
    compiled.base_dir = checked.base_dir.clone();
    Ok(compiled)
}

/// Composes, validates and writes the module of a plan.
pub fn compile_plan(plan: plan::Plan) -> Result<Compiled, Error> {
    let key = plan.key.to_string();
    let composed = compose::compose(&plan.key).map_err(|e| Error::Internal(e.to_string()))?;
    let (module, info) = emit::build_module(&composed, &key).map_err(|e| Error::Internal(e.to_string()))?;
    let wgsl = emit::write_wgsl(&module, &info, &key).map_err(|e| Error::Internal(e.to_string()))?;
    let layout = emit::reflect(&module);
    Ok(Compiled {
        plan,
        composed,
        module,
        info,
        wgsl,
        layout,
        base_dir: PathBuf::new(),
    })
}

/// Parses, checks and compiles material text. `file` names it in errors; texture files are
/// relative to `base_dir`.
pub fn compile_str(source: &str, file: &str, base_dir: &Path, needs: SceneNeeds) -> Result<Compiled, Error> {
    let checked = material::parse_material(source, file, base_dir).map_err(Error::Material)?;
    compile_checked(&checked, needs, file)
}

/// Reads, checks and compiles a material file.
pub fn compile_file(path: &Path, needs: SceneNeeds) -> Result<Compiled, Error> {
    let checked = material::load_material(path)?;
    compile_checked(&checked, needs, &path.display().to_string())
}

/// A surface-function library (`relief compile --emit library`): a validated module with no
/// entry points and no global bindings, whose functions (`relief_uv`, `relief_normal_ts`,
/// `relief_depth`, `relief_shadow`, `view_to_tangent` and the helpers they call) take the
/// textures, the sampler and the runtime values they read as leading parameters.
#[derive(Clone, Debug)]
pub struct Library {
    /// The WGSL composed from templates, before the globals became parameters.
    pub composed: String,
    /// The validated, compacted module.
    pub module: naga::Module,
    /// naga's WGSL writer output: what an engine imports (WESL, naga_oil) as it is.
    pub wgsl: String,
}

/// The surface-function library of a permutation key, composed from the same templates as its
/// module (`compose::compose_library`, `emit::build_library`).
pub fn compile_library(key: &plan::Key) -> Result<Library, Error> {
    let name = key.to_string();
    let composed = compose::compose_library(key).map_err(|e| Error::Internal(e.to_string()))?;
    let (module, info) = emit::build_library(&composed, &name).map_err(|e| Error::Internal(e.to_string()))?;
    let wgsl = emit::write_wgsl(&module, &info, &name).map_err(|e| Error::Internal(e.to_string()))?;
    Ok(Library { composed, module, wgsl })
}
