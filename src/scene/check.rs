//! Semantic checks of a scene: caps, names, files, ranges. Every rule points at the text and
//! says what would be right.

use std::collections::BTreeSet;
use std::ops::Range;
use std::path::Path;

use super::schema::*;
use super::{BUILTIN_MESHES, MAX_OBJECTS, MAX_SCENE_LIGHTS};
use crate::graph::ParamDefault;
use crate::material::{CheckedMaterial, ErrorKind, MAX_HEIGHT_SCALE, MAX_SHININESS, MaterialError, locate};

struct Checker<'a> {
    source: &'a str,
    errors: Vec<MaterialError>,
}

impl Checker<'_> {
    fn push(&mut self, kind: ErrorKind, field: String, span: Range<usize>, message: String, help: String) {
        self.errors.push(MaterialError {
            kind,
            field,
            message,
            help: Some(help),
            span,
        });
    }

    /// An error at a top-level path such as `camera.fov`.
    fn at(&mut self, kind: ErrorKind, field: &str, message: String, help: &str) {
        let path: Vec<&str> = field.split('.').collect();
        let span = locate(self.source, &path);
        self.push(kind, field.to_string(), span, message, help.to_string());
    }

    /// An error at `field` (a dotted path) of entry `index` of the list `list`.
    fn entry(&mut self, kind: ErrorKind, list: &str, index: usize, field: &str, message: String, help: &str) {
        let path: Vec<&str> = if field.is_empty() {
            Vec::new()
        } else {
            field.split('.').collect()
        };
        let span = entry_span(self.source, list, index, &path);
        let name = if field.is_empty() {
            format!("{list}[{index}]")
        } else {
            format!("{list}[{index}].{field}")
        };
        self.push(kind, name, span, message, help.to_string());
    }

    fn finite(&mut self, values: &[f32], list: &str, index: usize, field: &str) -> bool {
        let ok = values.iter().all(|v| v.is_finite());
        if !ok {
            self.entry(
                ErrorKind::OutOfRange,
                list,
                index,
                field,
                format!("`{field}` has a value that is not finite"),
                "use finite numbers",
            );
        }
        ok
    }
}

/// Where entry `index` of a list is written: its `index`-th `name:` key (every object and light
/// has exactly one), then `path` searched from the `(` that opens the entry.
pub(crate) fn entry_span(source: &str, list: &str, index: usize, path: &[&str]) -> Range<usize> {
    entry_span_by(source, list, "name", index, path)
}

/// [`entry_span`] for a list whose entries are found by their `key` field (cameras have no name).
fn entry_span_by(source: &str, list: &str, key: &str, index: usize, path: &[&str]) -> Range<usize> {
    let mut keys = vec![list];
    keys.extend(std::iter::repeat_n(key, index + 1));
    let name = locate(source, &keys);
    if path.is_empty() || name.is_empty() {
        return name;
    }
    let start = entry_start(source, name.start);
    let found = locate(&source[start..], path);
    if found.is_empty() {
        name
    } else {
        found.start + start..found.end + start
    }
}

/// The `(` that opens the entry containing `offset` (the innermost unclosed one before it).
fn entry_start(source: &str, offset: usize) -> usize {
    let mut depth = 0usize;
    for (i, c) in source[..offset].char_indices().rev() {
        match c {
            ')' => depth += 1,
            '(' if depth == 0 => return i,
            '(' => depth -= 1,
            _ => {}
        }
    }
    0
}

fn mesh_is_file(mesh: &str) -> bool {
    mesh.ends_with(".gltf") || mesh.ends_with(".glb")
}

/// Checks everything that does not need the materials.
pub(crate) fn check(file: &SceneFile, source: &str, base_dir: &Path) -> Vec<MaterialError> {
    let mut c = Checker {
        source,
        errors: Vec::new(),
    };
    if file.objects.is_empty() {
        c.at(
            ErrorKind::MissingInput,
            "objects",
            "the scene has no objects".into(),
            "add an object: (name: \"wall\", mesh: \"quad\", material: \"../materials/normal_map.ron\")",
        );
    }
    if file.objects.len() > MAX_OBJECTS {
        c.at(
            ErrorKind::TooLarge,
            "objects",
            format!("{} objects, more than the cap of {MAX_OBJECTS}", file.objects.len()),
            "split the scene; each object is one draw with its own uniforms",
        );
    }
    if file.lights.len() > MAX_SCENE_LIGHTS {
        c.at(
            ErrorKind::TooLarge,
            "lights",
            format!("{} lights, more than the cap of {MAX_SCENE_LIGHTS}", file.lights.len()),
            "modules loop over a fixed light array of at most 16; merge distant lights",
        );
    }

    let mut names = BTreeSet::new();
    for (i, object) in file.objects.iter().enumerate().take(MAX_OBJECTS + 1) {
        if object.name.trim().is_empty() {
            c.entry(
                ErrorKind::OutOfRange,
                "objects",
                i,
                "name",
                "an object name is empty".into(),
                "name every object; the manifest maps names to modules",
            );
        } else if !names.insert(object.name.as_str()) {
            c.entry(
                ErrorKind::Conflict,
                "objects",
                i,
                "name",
                format!("object name \"{}\" is used twice", object.name),
                "give every object a distinct name",
            );
        }
        if object.primitive.is_some() && !mesh_is_file(&object.mesh) {
            c.entry(
                ErrorKind::UnusedInput,
                "objects",
                i,
                "primitive",
                format!(
                    "`primitive` selects a glTF primitive, but mesh \"{}\" is not a glTF file",
                    object.mesh
                ),
                "remove `primitive`, or name a .gltf/.glb mesh",
            );
        }
        if mesh_is_file(&object.mesh) {
            if !base_dir.join(&object.mesh).is_file() {
                c.entry(
                    ErrorKind::MissingInput,
                    "objects",
                    i,
                    "mesh",
                    format!("mesh file \"{}\" does not exist", object.mesh),
                    "mesh paths are relative to the scene file",
                );
            }
        } else if !BUILTIN_MESHES.contains(&object.mesh.as_str()) {
            c.entry(
                ErrorKind::OutOfRange,
                "objects",
                i,
                "mesh",
                format!("\"{}\" is not a built-in mesh or a .gltf/.glb path", object.mesh),
                &format!(
                    "use one of: {}, or a path ending .gltf or .glb",
                    BUILTIN_MESHES.join(", ")
                ),
            );
        }
        if !object.material.ends_with(".ron") {
            c.entry(
                ErrorKind::OutOfRange,
                "objects",
                i,
                "material",
                format!("material \"{}\" is not a .ron file", object.material),
                "name a material file such as \"../materials/normal_map.ron\"",
            );
        } else if !base_dir.join(&object.material).is_file() {
            c.entry(
                ErrorKind::MissingInput,
                "objects",
                i,
                "material",
                format!("material file \"{}\" does not exist", object.material),
                "material paths are relative to the scene file",
            );
        }
        check_transform(&mut c, &object.transform, i);
        check_override_values(&mut c, &object.overrides, i);
    }

    let mut light_names = BTreeSet::new();
    for (i, light) in file.lights.iter().enumerate().take(MAX_SCENE_LIGHTS + 1) {
        let (vector, field, color, intensity) = match light {
            Light::Directional(l) => (l.direction, "direction", l.color, l.intensity),
            Light::Point(l) => (l.position, "position", l.color, l.intensity),
        };
        if light.name().trim().is_empty() {
            c.entry(
                ErrorKind::OutOfRange,
                "lights",
                i,
                "name",
                "a light name is empty".into(),
                "name every light; the permutation report lists lights by name",
            );
        } else if !light_names.insert(light.name()) {
            c.entry(
                ErrorKind::Conflict,
                "lights",
                i,
                "name",
                format!("light name \"{}\" is used twice", light.name()),
                "give every light a distinct name",
            );
        }
        if c.finite(&vector, "lights", i, field)
            && matches!(light, Light::Directional(_))
            && vector.iter().all(|v| *v == 0.0)
        {
            c.entry(
                ErrorKind::OutOfRange,
                "lights",
                i,
                field,
                "a directional light's direction is zero".into(),
                "e.g. direction: (0.0, -1.0, -1.0)",
            );
        }
        if !color.iter().all(|v| v.is_finite() && *v >= 0.0) {
            c.entry(
                ErrorKind::OutOfRange,
                "lights",
                i,
                "color",
                "light colours must be finite and at least 0".into(),
                "linear RGB, e.g. color: (1.0, 0.9, 0.8)",
            );
        }
        if !(intensity.is_finite() && intensity >= 0.0) {
            c.entry(
                ErrorKind::OutOfRange,
                "lights",
                i,
                "intensity",
                format!("`intensity` is {intensity}, not finite and >= 0"),
                "e.g. intensity: 2.0",
            );
        }
    }

    for (i, cam) in file.cameras.iter().enumerate() {
        if !(cam.position.iter().chain(&cam.target).all(|v| v.is_finite()) && cam.position != cam.target) {
            let span = entry_span_by(source, "cameras", "position", i, &["target"]);
            c.push(
                ErrorKind::OutOfRange,
                format!("cameras[{i}].target"),
                span,
                "camera position and target must be finite and apart".into(),
                "use finite numbers, and look at a point away from the camera".into(),
            );
        }
        if !(cam.fov.is_finite() && (1.0..=179.0).contains(&cam.fov)) {
            let span = entry_span_by(source, "cameras", "position", i, &["fov"]);
            c.push(
                ErrorKind::OutOfRange,
                format!("cameras[{i}].fov"),
                span,
                format!("`fov` is {}, outside [1, 179] degrees", cam.fov),
                "a vertical field of view such as 60".into(),
            );
        }
    }
    if let Some(quality) = &file.quality {
        check_quality(&mut c, quality);
    }

    let cam = &file.camera;
    if !cam.position.iter().chain(&cam.target).all(|v| v.is_finite()) {
        c.at(
            ErrorKind::OutOfRange,
            "camera.position",
            "camera position and target must be finite".into(),
            "use finite numbers",
        );
    } else if cam.position == cam.target {
        c.at(
            ErrorKind::Conflict,
            "camera.target",
            "the camera target is the camera position".into(),
            "look at a point away from the camera",
        );
    }
    if !(cam.fov.is_finite() && (1.0..=179.0).contains(&cam.fov)) {
        c.at(
            ErrorKind::OutOfRange,
            "camera.fov",
            format!("`camera.fov` is {}, outside [1, 179] degrees", cam.fov),
            "a vertical field of view such as 60",
        );
    }

    let effects = &file.effects;
    match (&effects.environment, effects.reflections) {
        (None, true) => c.at(
            ErrorKind::MissingInput,
            "effects.reflections",
            "reflections need an environment".into(),
            "add `environment: Sky(Day)` (Day, Sunset, Studio) or `environment: CubeMap(\"sky.png\")`",
        ),
        (Some(_), false) => c.at(
            ErrorKind::UnusedInput,
            "effects.environment",
            "`environment` has no effect without reflections".into(),
            "remove `environment`, or set `reflections: true`",
        ),
        (Some(Environment::CubeMap(file)), true) if !base_dir.join(file).is_file() => c.at(
            ErrorKind::MissingInput,
            "effects.environment",
            format!("cube map \"{file}\" does not exist"),
            "cube-map paths are relative to the scene file; or use a built-in Sky(Day)",
        ),
        _ => {}
    }
    c.errors
}

fn check_transform(c: &mut Checker, t: &Transform, i: usize) {
    c.finite(&t.translation, "objects", i, "transform.translation");
    if c.finite(&t.scale, "objects", i, "transform.scale") && t.scale.contains(&0.0) {
        c.entry(
            ErrorKind::OutOfRange,
            "objects",
            i,
            "transform.scale",
            "a scale of 0 flattens the object and has no normal matrix".into(),
            "use non-zero scales",
        );
    }
    match t.rotation {
        Rotation::Euler(d) => {
            c.finite(&d, "objects", i, "transform.rotation");
        }
        Rotation::Quaternion(q) => {
            if c.finite(&q, "objects", i, "transform.rotation") && q.iter().map(|v| v * v).sum::<f32>() < 1e-12 {
                c.entry(
                    ErrorKind::OutOfRange,
                    "objects",
                    i,
                    "transform.rotation",
                    "a zero quaternion is no rotation".into(),
                    "the identity is Quaternion((0.0, 0.0, 0.0, 1.0))",
                );
            }
        }
    }
}

fn check_override_values(c: &mut Checker, o: &Overrides, i: usize) {
    if let Some(color) = o.base_color
        && !color.iter().all(|v| v.is_finite() && *v >= 0.0)
    {
        c.entry(
            ErrorKind::OutOfRange,
            "objects",
            i,
            "overrides.base_color",
            "base colours must be finite and at least 0".into(),
            "linear RGB, e.g. (0.8, 0.2, 0.2)",
        );
    }
    if let Some(s) = o.shininess
        && !(s.is_finite() && s > 0.0 && s <= MAX_SHININESS)
    {
        c.entry(
            ErrorKind::OutOfRange,
            "objects",
            i,
            "overrides.shininess",
            format!("`shininess` is {s}, outside (0, {MAX_SHININESS}]"),
            "a Blinn-Phong exponent such as 32",
        );
    }
    if let Some(s) = o.specular
        && !(s.is_finite() && (0.0..=16.0).contains(&s))
    {
        c.entry(
            ErrorKind::OutOfRange,
            "objects",
            i,
            "overrides.specular",
            format!("`specular` is {s}, outside [0, 16]"),
            "e.g. 0.3",
        );
    }
    if let Some(s) = o.height_scale
        && !(s.is_finite() && s.abs() <= MAX_HEIGHT_SCALE)
    {
        c.entry(
            ErrorKind::OutOfRange,
            "objects",
            i,
            "overrides.height_scale",
            format!("`height_scale` is {s}, outside [-{MAX_HEIGHT_SCALE}, {MAX_HEIGHT_SCALE}]"),
            "in uv units, e.g. 0.05",
        );
    }
    for (field, value) in [("overrides.metallic", o.metallic), ("overrides.roughness", o.roughness)] {
        if let Some(s) = value
            && !(s.is_finite() && (0.0..=1.0).contains(&s))
        {
            c.entry(
                ErrorKind::OutOfRange,
                "objects",
                i,
                field,
                format!("`{}` is {s}, outside [0, 1]", &field["overrides.".len()..]),
                "a factor in [0, 1], e.g. 0.5",
            );
        }
    }
}

/// Overrides that the object's material has no value for.
/// Largest pixel budget: beyond it no technique is needed at all.
pub const MAX_BUDGET_PX: f32 = 64.0;

fn check_quality(c: &mut Checker, quality: &Quality) {
    if let Err(message) = quality_budget_ok(quality.budget_px) {
        c.at(
            ErrorKind::OutOfRange,
            "quality.budget_px",
            message,
            "an error budget in screen pixels such as `budget_px: 0.5`",
        );
    }
    if quality.resolution.iter().any(|&r| !(1..=8192).contains(&r)) {
        c.at(
            ErrorKind::OutOfRange,
            "quality.resolution",
            format!(
                "`resolution` is {:?}, each side must be 1..=8192 pixels",
                quality.resolution
            ),
            "the frame size the budget is for, e.g. `resolution: (1920, 1080)`",
        );
    }
}

/// Whether `budget_px` is a usable pixel budget; the message says what is wrong.
pub fn quality_budget_ok(budget_px: f32) -> Result<(), String> {
    if budget_px.is_finite() && budget_px > 0.0 && budget_px <= MAX_BUDGET_PX {
        Ok(())
    } else {
        Err(format!(
            "the pixel budget {budget_px} is not in (0, {MAX_BUDGET_PX}] screen pixels"
        ))
    }
}

pub(crate) fn check_overrides(file: &SceneFile, materials: &[CheckedMaterial], source: &str) -> Vec<MaterialError> {
    let mut c = Checker {
        source,
        errors: Vec::new(),
    };
    for (i, (object, material)) in file.objects.iter().zip(materials).enumerate() {
        if object.overrides.height_scale.is_some() && material.material.height.is_none() {
            c.entry(
                ErrorKind::UnusedInput,
                "objects",
                i,
                "overrides.height_scale",
                format!("material \"{}\" has no height field to scale", object.material),
                "remove `height_scale`, or use a heightfield material",
            );
        }
        check_params(&mut c, &object.params, material, &object.material, i);
        // Each lighting model reads its own values: the others' would silently do nothing.
        let pbr = material.material.lighting.model == crate::material::LightingModel::MetallicRoughness;
        let unread = [
            ("overrides.metallic", object.overrides.metallic.is_some() && !pbr),
            ("overrides.roughness", object.overrides.roughness.is_some() && !pbr),
            ("overrides.shininess", object.overrides.shininess.is_some() && pbr),
            ("overrides.specular", object.overrides.specular.is_some() && pbr),
        ];
        for (field, unread) in unread {
            if unread {
                c.entry(
                    ErrorKind::UnusedInput,
                    "objects",
                    i,
                    field,
                    format!(
                        "material \"{}\" is lit with {:?}, which does not read `{}`",
                        object.material,
                        material.material.lighting.model,
                        &field["overrides.".len()..]
                    ),
                    if pbr {
                        "use `metallic` and `roughness` with a MetallicRoughness material"
                    } else {
                        "use `shininess` and `specular` with a BlinnPhong material"
                    },
                );
            }
        }
    }
    c.errors
}

/// An object's named parameters: each must be a `Param` node of its material, of the node's
/// type, with finite values (`graph::check_param`). Errors point at the parameter's name.
fn check_params(
    c: &mut Checker,
    params: &std::collections::BTreeMap<String, ParamDefault>,
    material: &CheckedMaterial,
    file: &str,
    i: usize,
) {
    for (name, value) in params {
        if let Err(e) = crate::graph::check_param(&material.material.graph, name, value) {
            let kind = match e {
                crate::graph::ParamError::Unknown { .. } => ErrorKind::UnknownNode,
                crate::graph::ParamError::Type { .. } => ErrorKind::Type,
                crate::graph::ParamError::NotFinite { .. } => ErrorKind::OutOfRange,
            };
            let quoted = format!("\"{name}\"");
            let span = entry_span(c.source, "objects", i, &["params", &quoted]);
            c.push(
                kind,
                format!("objects[{i}].params.{quoted}"),
                span,
                e.message(file),
                e.help(),
            );
        }
    }
}
