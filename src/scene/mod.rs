//! Scenes: a RON file of objects, lights, effects and a camera, which decides the permutations.
//!
//! [`load_scene`] parses and checks a scene and loads every material it names, with errors that
//! point at the scene text (`file:line:column`, a caret, a help line) just as materials do.
//! [`plan_scene`] then derives only the modules the scene calls for: each object's material is
//! planned under the scene's needs (light count, reflections, debug view) and deduplicated by
//! [`crate::plan::Plan::key`], so runtime values never make a new permutation.

mod check;
mod plan;
pub mod quality;
mod schema;
pub mod size;

use std::path::{Path, PathBuf};

use crate::material::{CheckedMaterial, Diagnostics, ErrorKind, MaterialError};

pub use plan::{FeatureUse, LightInstance, Manifest, ObjectInstance, ScenePlan, file_stem, model_matrix, plan_scene};
pub use schema::*;

/// Most objects one scene may hold.
pub const MAX_OBJECTS: usize = 64;
/// Largest scene file, in bytes.
pub const MAX_SCENE_BYTES: usize = 64 * 1024;
/// Most lights one scene may hold: the most a module is compiled for.
pub const MAX_SCENE_LIGHTS: usize = crate::material::MAX_LIGHTS as usize;

/// Mesh names built into relief; `_mirrored` variants flip the uv handedness so tangent frames
/// with `w = -1` are exercised.
pub use crate::surface::mesh::BUILTIN_NAMES as BUILTIN_MESHES;

/// A scene that parsed and passed every check, with each object's material loaded.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The `name` field, else the file stem.
    pub name: String,
    /// The scene file as given (material paths are relative to its folder).
    pub path: PathBuf,
    /// The scene text, kept so later errors (planning) can point at it.
    pub source: String,
    /// The scene file as parsed.
    pub file: SceneFile,
    /// One checked material per object, in object order.
    pub materials: Vec<CheckedMaterial>,
}

impl Scene {
    /// The folder material, mesh and environment paths are relative to.
    pub fn base_dir(&self) -> PathBuf {
        self.path.parent().map(Path::to_path_buf).unwrap_or_default()
    }

    /// Diagnostics pointing at `field` of object `index` (used by planning errors).
    pub(crate) fn object_error(&self, index: usize, field: &str, message: String, help: String) -> crate::Error {
        let span = check::entry_span(&self.source, "objects", index, &[field]);
        crate::Error::Material(Diagnostics {
            file: self.path.display().to_string(),
            source: self.source.clone(),
            errors: vec![MaterialError {
                kind: ErrorKind::Conflict,
                field: format!("objects[{index}].{field}"),
                message,
                help: Some(help),
                span,
            }],
        })
    }
}

/// Reads, parses and checks a scene file and loads its materials.
pub fn load_scene(path: &Path) -> Result<Scene, crate::Error> {
    let io = |error: std::io::Error| crate::Error::Io {
        path: path.to_path_buf(),
        error,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_SCENE_BYTES as u64 {
        return Err(crate::Error::Io {
            path: path.to_path_buf(),
            error: std::io::Error::other(format!(
                "{size} bytes is more than the cap of {MAX_SCENE_BYTES} bytes for a scene"
            )),
        });
    }
    let source = std::fs::read_to_string(path).map_err(io)?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scene(&source, path, &base_dir)
}

/// Parses and checks scene text; `path` names it in errors, and files are relative to `base_dir`.
pub fn parse_scene(source: &str, path: &Path, base_dir: &Path) -> Result<Scene, crate::Error> {
    let file_name = path.display().to_string();
    let fail = |errors: Vec<MaterialError>| {
        crate::Error::Material(Diagnostics {
            file: file_name.clone(),
            source: source.to_string(),
            errors,
        })
    };
    if source.len() > MAX_SCENE_BYTES {
        return Err(fail(vec![MaterialError {
            kind: ErrorKind::TooLarge,
            field: String::new(),
            message: format!(
                "scene file is {} bytes, more than the cap of {MAX_SCENE_BYTES}",
                source.len()
            ),
            help: Some("split the scene, or move repeated materials into shared material files".into()),
            span: 0..0,
        }]));
    }
    let file: SceneFile = crate::material::ron_options()
        .from_str(source)
        .map_err(|e| fail(vec![crate::material::syntax_error(source, &e)]))?;
    let errors = check::check(&file, source, base_dir);
    if !errors.is_empty() {
        return Err(fail(errors));
    }
    let mut materials = Vec::with_capacity(file.objects.len());
    for object in &file.objects {
        // A material's own errors point at the material file, which is where the fix goes.
        materials.push(crate::material::load_material(&base_dir.join(&object.material))?);
    }
    let errors = check::check_overrides(&file, &materials, source);
    if !errors.is_empty() {
        return Err(fail(errors));
    }
    let name = file
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_string());
    Ok(Scene {
        name,
        path: path.to_path_buf(),
        source: source.to_string(),
        file,
        materials,
    })
}

impl Scene {
    /// Sets (or replaces) the scene's pixel budget, keeping its `quality.resolution` unless
    /// `resolution` is given (`relief render --scene` passes its `--size`). The message of an
    /// unusable budget says what would be right.
    pub fn set_budget(&mut self, budget_px: Option<f32>, resolution: Option<[u32; 2]>) -> Result<(), String> {
        if let Some(budget_px) = budget_px {
            check::quality_budget_ok(budget_px).map_err(|e| format!("--budget-px: {e}, e.g. --budget-px 0.5"))?;
            let resolution = self
                .file
                .quality
                .as_ref()
                .map_or(Quality::new(budget_px).resolution, |q| q.resolution);
            self.file.quality = Some(Quality { budget_px, resolution });
        }
        if let (Some(q), Some(resolution)) = (&mut self.file.quality, resolution) {
            q.resolution = resolution;
        }
        Ok(())
    }
}

/// The manifest text of a planned scene: what `relief build` writes as `manifest.ron`.
/// `layout_extension` is the extension of the layout files it names (`ron` or `json`).
pub fn manifest_text(scene: &Scene, plan: &ScenePlan, layout_extension: &str) -> Result<String, String> {
    let manifest = plan.manifest(scene, layout_extension);
    ron::ser::to_string_pretty(&manifest, ron::ser::PrettyConfig::default()).map_err(|e| e.to_string())
}

/// The permutation report `relief permutations` prints: each key, its objects, and per
/// feature who needs it.
pub fn permutations_text(plan: &ScenePlan) -> String {
    let mut out = format!(
        "scene {}: {} objects, {} permutations\n",
        plan.name,
        plan.objects.len(),
        plan.permutations.len()
    );
    if plan.quality.objects.iter().any(Option::is_some) {
        out.push_str("\nquality: the cheapest setting whose predicted p95 uv error stays under the budget\n");
        for (object, quality) in plan.objects.iter().zip(&plan.quality.objects) {
            if let Some(q) = quality {
                out.push_str(&format!("  {}: {}\n", object.name, q.line()));
            }
        }
        for warning in &plan.quality.warnings {
            out.push_str(&format!("  warning: {warning}\n"));
        }
    }
    for (p, (key, _)) in plan.permutations.iter().enumerate() {
        let objects: Vec<&str> = plan
            .objects
            .iter()
            .filter(|o| o.permutation == p)
            .map(|o| o.name.as_str())
            .collect();
        out.push_str(&format!("\n{key}\n  objects: {}\n", objects.join(", ")));
        for feature in &plan.features[p] {
            out.push_str(&format!("  {}: {}\n", feature.feature, feature.needed_by.join("; ")));
        }
    }
    out
}
