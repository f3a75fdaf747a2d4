//! From a scene to the permutations it needs: plan every object, deduplicate by key, and record
//! which objects and lights call for each feature of each module.

use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::Serialize;

use super::Scene;
use super::schema::*;
use crate::SceneNeeds;
use crate::material::{DebugOutput, LightingSpace, NormalSpace};
use crate::plan::{
    AUTO_TANGENT_SPACE_MAX_LIGHTS, HeightRead, Key, NormalSource, Param, ParamName, ParamValue, Plan, Space, UvSearch,
};

/// One drawn object, ready for a renderer.
#[derive(Clone, Debug)]
pub struct ObjectInstance {
    /// The scene's name for the object.
    pub name: String,
    /// Built-in mesh name or `.gltf` / `.glb` path (relative to the scene file).
    pub mesh: String,
    /// The glTF primitive drawn, if the object names one (else every primitive of `mesh`).
    pub primitive: Option<GltfPart>,
    /// Model matrix: translation * rotation * scale.
    pub transform: Mat4,
    /// Index into [`ScenePlan::permutations`].
    pub permutation: usize,
    /// The `MaterialParams` uniform: this object's material values with its overrides applied.
    pub params_bytes: Vec<u8>,
    /// The values `params_bytes` holds, field by field (its material's, with the object's
    /// overrides and named parameters applied): what a CPU reference of this object shades.
    pub params: Vec<Param>,
    /// This object's images for the permutation's texture slots (same bindings and roles):
    /// objects sharing a key may still use different images.
    pub textures: Vec<crate::plan::TextureSlot>,
    /// The folder this object's texture files are relative to (its material's).
    pub material_dir: std::path::PathBuf,
}

/// A light as the `Frame` uniform's `Light` holds it (ARCHITECTURE.md, "Bind groups").
#[derive(Clone, Debug, PartialEq)]
pub struct LightInstance {
    /// The scene's name for the light.
    pub name: String,
    /// `w = 0`: directional, `xyz` points toward the light; `w = 1`: point light at `xyz`.
    pub position: [f32; 4],
    /// Radiance: colour times intensity, `w = 0`.
    pub color: [f32; 4],
}

/// A feature of one module and who asked for it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeatureUse {
    /// The feature, readable.
    pub feature: String,
    /// Who needs it: objects (with why), lights or effects.
    pub needed_by: Vec<String>,
}

/// Everything a renderer needs to draw a scene, and the report of why each module exists.
#[derive(Clone, Debug)]
pub struct ScenePlan {
    /// The scene's name (its file stem).
    pub name: String,
    /// The distinct modules, each with its permutation key, in order of first use.
    pub permutations: Vec<(Key, crate::Compiled)>,
    /// Per permutation (same index): each feature and the objects, lights or effects needing it.
    pub features: Vec<Vec<FeatureUse>>,
    /// Every object, in scene order.
    pub objects: Vec<ObjectInstance>,
    /// Every light, as the `Frame` uniform holds them.
    pub lights: Vec<LightInstance>,
    /// The scene's camera.
    pub camera: Camera,
    /// The environment reflections show, if any.
    pub environment: Option<Environment>,
    /// What every module was planned under.
    pub needs: SceneNeeds,
    /// The scene-wide debug view, if any.
    pub debug: Option<DebugOutput>,
    /// What the scene's quality budget chose per object, and its warnings.
    pub quality: super::quality::SceneQuality,
}

/// Plans every object of a scene and compiles each distinct permutation once.
pub fn plan_scene(scene: &Scene) -> Result<ScenePlan, crate::Error> {
    let file = &scene.file;
    let effects = &file.effects;
    let needs = SceneNeeds {
        lights: file.lights.len() as u32,
        reflections: effects.reflections,
    };
    let mut permutations: Vec<(Key, crate::Compiled)> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut objects = Vec::new();
    let quality = super::quality::scene_quality(scene, needs)?;
    for (i, (object, checked)) in file.objects.iter().zip(&scene.materials).enumerate() {
        // Under a budget the view chooses the setting; without one the material's stays.
        let mut checked = match &quality.objects[i] {
            Some(q) => super::quality::apply_quality(checked, q)?,
            None => checked.clone(),
        };
        if effects.debug.is_some() {
            // A scene-wide debug view replaces whatever the material would output.
            checked.material.debug = effects.debug;
        }
        if effects.tone_map.is_some() {
            // So does a scene-wide tone map replace the material's.
            checked.material.lighting.tone_map = effects.tone_map;
        }
        // Named parameters are constants of the graph: they change uniforms, never the key.
        for (name, value) in &object.params {
            crate::graph::set_param(&mut checked.material.graph, name, *value);
        }
        let mut plan = crate::plan::plan(&checked, needs).map_err(|e| {
            scene.object_error(
                i,
                "material",
                format!("object \"{}\": {} ({})", object.name, e.message, e.field),
                e.help.clone(),
            )
        })?;
        apply_overrides(&mut plan.params, &object.overrides);
        // Deduplicated by the typed key: the key is all that reaches a module.
        let key = plan.key.clone();
        let index = match permutations.iter().position(|(k, _)| *k == key) {
            Some(index) => index,
            None => {
                let mut compiled = crate::compile_plan(plan.clone())?;
                // Texture files are relative to the material, not to the scene or the cwd.
                compiled.base_dir = checked.base_dir.clone();
                permutations.push((key.clone(), compiled));
                members.push(Vec::new());
                permutations.len() - 1
            }
        };
        members[index].push(i);
        // A module that reads no material value (a debug normal view of a plain normal map)
        // has its `material` uniform compacted away: nothing to bind, no bytes.
        let params_bytes = match permutations[index].1.material_block() {
            Some(block) => params_bytes(block, &plan.params)?,
            None => Vec::new(),
        };
        objects.push(ObjectInstance {
            name: object.name.clone(),
            mesh: object.mesh.clone(),
            primitive: object.primitive,
            transform: model_matrix(&object.transform),
            permutation: index,
            params_bytes,
            params: plan.params.clone(),
            textures: plan.textures.clone(),
            material_dir: checked.base_dir.clone(),
        });
    }
    let features = permutations
        .iter()
        .zip(&members)
        .map(|((_, compiled), members)| features(&compiled.plan, members, scene))
        .collect();
    Ok(ScenePlan {
        name: scene.name.clone(),
        permutations,
        features,
        objects,
        lights: file.lights.iter().map(light_instance).collect(),
        camera: file.camera.clone(),
        environment: effects.environment.clone(),
        needs,
        debug: effects.debug,
        quality,
    })
}

/// Writes runtime values into a `MaterialParams` block; the fields come from the key, so every
/// object of a permutation fills the same fields. Fields compaction removed are skipped.
fn params_bytes(block: &crate::emit::UniformBlock, params: &[Param]) -> Result<Vec<u8>, crate::Error> {
    let mut bytes = vec![0u8; block.size as usize];
    for param in params.iter().filter(|p| block.field(p.name.name()).is_some()) {
        let values: &[f32] = match &param.value {
            ParamValue::F32(v) => std::slice::from_ref(v),
            ParamValue::Vec4(v) => v,
        };
        block
            .write(&mut bytes, param.name.name(), values)
            .map_err(crate::Error::Internal)?;
    }
    Ok(bytes)
}

/// Overrides replace values the plan already carries; one the permutation never reads (a
/// colour under a debug view) is dropped, never added as a new field.
fn apply_overrides(params: &mut [Param], o: &Overrides) {
    for param in params {
        match (param.name, &mut param.value) {
            (ParamName::BaseColor, ParamValue::Vec4(v)) => {
                if let Some(c) = o.base_color {
                    *v = [c[0], c[1], c[2], 1.0];
                }
            }
            (ParamName::Shininess, ParamValue::F32(v)) => *v = o.shininess.unwrap_or(*v),
            (ParamName::Specular, ParamValue::F32(v)) => *v = o.specular.unwrap_or(*v),
            (ParamName::HeightScale, ParamValue::F32(v)) => *v = o.height_scale.unwrap_or(*v),
            (ParamName::Metallic, ParamValue::F32(v)) => *v = o.metallic.unwrap_or(*v),
            (ParamName::Roughness, ParamValue::F32(v)) => *v = o.roughness.unwrap_or(*v),
            _ => {}
        }
    }
}

/// translation * rotation * scale.
pub fn model_matrix(t: &Transform) -> Mat4 {
    let rotation = match t.rotation {
        Rotation::Euler(d) => Quat::from_euler(EulerRot::ZYX, d[2].to_radians(), d[1].to_radians(), d[0].to_radians()),
        Rotation::Quaternion(q) => Quat::from_xyzw(q[0], q[1], q[2], q[3]).normalize(),
    };
    Mat4::from_scale_rotation_translation(Vec3::from(t.scale), rotation, Vec3::from(t.translation))
}

fn light_instance(light: &Light) -> LightInstance {
    let (position, color, intensity) = match light {
        // The shader wants the direction toward the light.
        Light::Directional(l) => {
            let d = -Vec3::from(l.direction).normalize_or_zero();
            ([d.x, d.y, d.z, 0.0], l.color, l.intensity)
        }
        Light::Point(l) => ([l.position[0], l.position[1], l.position[2], 1.0], l.color, l.intensity),
    };
    LightInstance {
        name: light.name().to_string(),
        position,
        color: [color[0] * intensity, color[1] * intensity, color[2] * intensity, 0.0],
    }
}

/// Every feature of a permutation, each with who needs it. Structural features come from the
/// members' materials (equal keys, so every member needs each), lights from the scene's lights.
fn features(plan: &Plan, members: &[usize], scene: &Scene) -> Vec<FeatureUse> {
    let plan = &plan.key;
    let objects: Vec<&str> = members.iter().map(|&i| scene.file.objects[i].name.as_str()).collect();
    let light_names: Vec<String> = scene.file.lights.iter().map(|l| l.name().to_string()).collect();
    let mut out = Vec::new();
    let mut add = |feature: String, needed_by: Vec<String>| out.push(FeatureUse { feature, needed_by });
    let by_objects = |why: &str| objects.iter().map(|o| format!("{o}: {why}")).collect::<Vec<_>>();

    match plan.uv_search {
        UvSearch::None => {}
        UvSearch::Parallax => add(
            "uv search: parallax (one height fetch)".into(),
            by_objects("mode Parallax"),
        ),
        UvSearch::ParallaxLimited => add(
            "uv search: parallax with offset limiting".into(),
            by_objects("mode ParallaxLimited"),
        ),
        UvSearch::Steep { min, max } => add(
            format!("uv search: steep march, {min}..{max} layers (loop bound {max})"),
            by_objects("mode Steep"),
        ),
        UvSearch::Occlusion { min, max } => add(
            format!("uv search: occlusion march, {min}..{max} layers (loop bound {max})"),
            by_objects("mode Occlusion"),
        ),
        UvSearch::Relief { min, max, refine_steps } => add(
            format!("uv search: relief march, {min}..{max} layers (loop bound {max}) + {refine_steps} binary steps"),
            by_objects("mode Relief"),
        ),
        UvSearch::ConeStep { min, max, refine_steps } => add(
            format!("uv search: cone steps, {min}..{max} (loop bound {max}) + {refine_steps} binary steps; cone map"),
            by_objects("mode ConeStep"),
        ),
        UvSearch::MaxMip { min, max } => add(
            format!("uv search: max-mip traversal, {min}..{max} iterations (loop bound {max}); max pyramid"),
            by_objects("mode MaxMip"),
        ),
    }
    match plan.height {
        Some(HeightRead::Texture { depth, .. }) => add(
            format!("height texture{}", if depth { " (depth map)" } else { "" }),
            by_objects("height field"),
        ),
        Some(HeightRead::Constant) => add("height constant (uniform)".into(), by_objects("constant height")),
        Some(HeightRead::Graph) => add("height graph".into(), by_objects("height graph")),
        None => {}
    }
    match plan.normal {
        NormalSource::Geometric => {}
        NormalSource::Offset { .. } => add("normal: offset-vector map".into(), by_objects("offset map")),
        NormalSource::Height => add(
            "normal: from height differences".into(),
            by_objects("shading normal from height"),
        ),
        NormalSource::Map { space, .. } => add(format!("normal map ({space:?} space)"), by_objects("normal map")),
        NormalSource::Graph => add("normal graph (tangent space)".into(), by_objects("normal graph")),
    }
    if plan.albedo.is_some() {
        add("albedo texture".into(), by_objects("albedo"));
    }
    if plan.graph.as_ref().is_some_and(|g| g.albedo.is_some()) {
        add("albedo graph".into(), by_objects("albedo graph"));
    }
    if plan.tangent_frame() {
        let why = if matches!(
            plan.normal,
            NormalSource::Map {
                space: NormalSpace::Tangent,
                ..
            }
        ) {
            "tangent-space normal map"
        } else if matches!(plan.normal, NormalSource::Offset { .. }) {
            "offset map"
        } else if plan.normal == NormalSource::Height {
            "height normals"
        } else if plan.uv_search != UvSearch::None {
            "uv search along the view ray"
        } else {
            "tangent-space lighting"
        };
        add("tangent frame (vertex tangent attribute)".into(), by_objects(why));
    }
    if plan.debug.is_none() {
        let space = match plan.lighting {
            Space::Tangent => format!("lighting in tangent space ({} interpolated light vectors)", plan.lights),
            _ => "lighting in world space".into(),
        };
        let asked = members
            .iter()
            .map(|&i| scene.materials[i].material.lighting.space)
            .collect::<std::collections::BTreeSet<_>>();
        let why = if asked.contains(&LightingSpace::Auto) {
            match plan.lighting {
                Space::Tangent => format!(
                    "Auto: {} lights <= AUTO_TANGENT_SPACE_MAX_LIGHTS ({AUTO_TANGENT_SPACE_MAX_LIGHTS}), no reflections, a tangent frame anyway",
                    plan.lights
                ),
                _ if plan.reflections => "Auto: effects.reflections need world normals".to_string(),
                _ if matches!(
                    plan.normal,
                    NormalSource::Map {
                        space: NormalSpace::Object | NormalSpace::World,
                        ..
                    }
                ) =>
                {
                    "Auto: the normal map is not in tangent space".to_string()
                }
                _ if plan.lights > AUTO_TANGENT_SPACE_MAX_LIGHTS => {
                    format!(
                        "Auto: {} lights > AUTO_TANGENT_SPACE_MAX_LIGHTS ({AUTO_TANGENT_SPACE_MAX_LIGHTS})",
                        plan.lights
                    )
                }
                _ => "Auto: nothing else needs a tangent frame".to_string(),
            }
        } else {
            format!("material lighting.space: {:?}", plan.lighting)
        };
        add(space, objects.iter().map(|o| format!("{o}: {why}")).collect());
        match plan.lights {
            0 => add("no lights (ambient only)".into(), vec!["scene.lights is empty".into()]),
            1 => add(
                "one light".into(),
                light_names.iter().map(|n| format!("light {n}")).collect(),
            ),
            n => add(
                format!("light array of {n}"),
                vec![format!("lights {}", light_names.join(", "))],
            ),
        }
    }
    if plan.reflections {
        add(
            "reflections (environment cube map)".into(),
            vec!["effects.reflections".into()],
        );
    }
    if let Some(map) = plan.tone_map {
        let why = if scene.file.effects.tone_map.is_some() {
            vec!["effects.tone_map".to_string()]
        } else {
            by_objects("material lighting.tone_map")
        };
        add(format!("tone map: {map:?}"), why);
    }
    if let Some(debug) = plan.debug {
        let why = if scene.file.effects.debug.is_some() {
            "effects.debug".to_string()
        } else {
            "material debug".to_string()
        };
        add(format!("debug view: {debug:?} (unlit)"), vec![why]);
    }
    out
}

/// `manifest.ron`: each object's permutation and module file, and why each module exists.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// The scene's name.
    pub scene: String,
    /// What every module was planned under.
    pub needs: ManifestNeeds,
    /// Each module, why it exists and who uses it.
    pub permutations: Vec<ManifestPermutation>,
    /// Each object and its module.
    pub objects: Vec<ManifestObject>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ManifestNeeds {
    pub lights: Vec<String>,
    pub reflections: bool,
    pub debug: Option<DebugOutput>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ManifestPermutation {
    pub key: String,
    pub module: String,
    pub layout: String,
    pub objects: Vec<String>,
    pub varyings: Vec<String>,
    pub textures: Vec<String>,
    /// Each texture slot in binding order: its variable, what it holds (a declared image, or
    /// one relief derives from another slot) and its roles.
    pub slots: Vec<String>,
    pub material_fields: Vec<String>,
    pub features: Vec<FeatureUse>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ManifestObject {
    pub name: String,
    pub mesh: String,
    /// The glTF primitive of `mesh` drawn, where the object selects one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub primitive: Option<GltfPart>,
    pub material: String,
    pub key: String,
    pub module: String,
    /// What the scene's quality budget chose for this object and why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quality: Option<super::quality::ObjectQuality>,
}

fn slot_lines(key: &Key) -> Vec<String> {
    (0..key.slots.len())
        .map(|slot| {
            let holds = match key.slots[slot] {
                crate::plan::SlotKind::Image => "image".to_string(),
                crate::plan::SlotKind::Derived { kind, from } => format!("{} of slot {from}", kind.name()),
            };
            let roles: Vec<&str> = key.roles(slot).iter().map(|r| r.name()).collect();
            format!("{}: {holds} ({})", key.slot_variable(slot), roles.join(", "))
        })
        .collect()
}

/// A key as a file name: anything but `[A-Za-z0-9._-]` becomes `_`.
pub fn file_stem(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl ScenePlan {
    /// The manifest, with module files named `KEY.wgsl` and layouts `KEY.layout.<extension>`.
    pub fn manifest(&self, scene: &Scene, layout_extension: &str) -> Manifest {
        let module = |key: &str| format!("{}.wgsl", file_stem(key));
        Manifest {
            scene: self.name.clone(),
            needs: ManifestNeeds {
                lights: self.lights.iter().map(|l| l.name.clone()).collect(),
                reflections: self.needs.reflections,
                debug: self.debug,
            },
            permutations: self
                .permutations
                .iter()
                .enumerate()
                .map(|(p, (key, compiled))| ManifestPermutation {
                    key: key.to_string(),
                    module: module(&key.to_string()),
                    layout: format!("{}.layout.{layout_extension}", file_stem(&key.to_string())),
                    objects: self
                        .objects
                        .iter()
                        .filter(|o| o.permutation == p)
                        .map(|o| o.name.clone())
                        .collect(),
                    varyings: compiled.layout.varyings.clone(),
                    textures: compiled.layout.textures.iter().map(|t| t.variable.clone()).collect(),
                    slots: slot_lines(key),
                    material_fields: compiled
                        .material_block()
                        .map(|b| b.fields.iter().map(|f| f.name.clone()).collect())
                        .unwrap_or_default(),
                    features: self.features[p].clone(),
                })
                .collect(),
            objects: self
                .objects
                .iter()
                .zip(&scene.file.objects)
                .zip(&self.quality.objects)
                .map(|((o, source), quality)| {
                    let key = self.permutations[o.permutation].0.to_string();
                    ManifestObject {
                        name: o.name.clone(),
                        mesh: o.mesh.clone(),
                        primitive: o.primitive,
                        material: source.material.clone(),
                        module: module(&key),
                        key,
                        quality: quality.clone(),
                    }
                })
                .collect(),
        }
    }
}
