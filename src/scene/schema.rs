//! The scene schema: what a scene `.ron` file may say, as serde types.
//!
//! Only the light count, `effects.reflections` and `effects.debug` reach the planner; everything
//! else (transforms, colours, overrides, the camera) is a runtime value and never a permutation,
//! except under a `quality` budget, where the cameras and transforms choose each object's
//! technique and sample counts.

use serde::{Deserialize, Serialize};

use crate::material::DebugOutput;
pub use crate::surface::GltfPart;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    /// Where the scene is seen from.
    pub camera: Camera,
    /// More viewpoints the scene is seen from (renders use `camera`; a quality budget covers
    /// every one of them).
    #[serde(default)]
    pub cameras: Vec<Camera>,
    /// How accurate the scene must look: an error budget in screen pixels that picks each
    /// object's technique and sample counts (see `scene::quality`).
    #[serde(default)]
    pub quality: Option<Quality>,
    /// The objects, each with its mesh, material and transform.
    pub objects: Vec<Object>,
    /// The lights, in the order the modules' light arrays take them.
    #[serde(default)]
    pub lights: Vec<Light>,
    /// Reflections, environment and debug view.
    #[serde(default)]
    pub effects: Effects,
}

/// A perspective camera, Y up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Where the camera is.
    pub position: [f32; 3],
    /// The point it looks at.
    pub target: [f32; 3],
    /// Vertical field of view, in degrees.
    #[serde(default = "default_fov")]
    pub fov: f32,
}

fn default_fov() -> f32 {
    60.0
}

/// The scene's quality target: `quality: (budget_px: 0.5)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quality {
    /// The p95 of each object's uv error, in screen pixels, must stay under this.
    pub budget_px: f32,
    /// The frame size the budget is for, in pixels (default 512 x 512, `relief render`'s).
    #[serde(default = "default_resolution")]
    pub resolution: [u32; 2],
}

fn default_resolution() -> [u32; 2] {
    [512, 512]
}

impl Quality {
    /// A budget at the default resolution.
    pub fn new(budget_px: f32) -> Quality {
        Quality {
            budget_px,
            resolution: default_resolution(),
        }
    }
}

/// One drawn object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Unique name, used in reports and the manifest.
    pub name: String,
    /// A built-in mesh name (see [`super::BUILTIN_MESHES`]) or a `.gltf` / `.glb` path.
    pub mesh: String,
    /// Only this primitive of a glTF `mesh`, placed by its node's world transform (before
    /// `transform`): `primitive: (node: 1, mesh: 0, primitive: 0)`; default every primitive.
    #[serde(default)]
    pub primitive: Option<GltfPart>,
    /// Material `.ron`, relative to the scene file.
    pub material: String,
    /// Where it is, how it is turned and scaled.
    #[serde(default)]
    pub transform: Transform,
    /// Runtime values that replace the material's for this object only.
    #[serde(default)]
    pub overrides: Overrides,
    /// Values of the material's named graph parameters (its `Param` nodes) for this object
    /// only: `params: {"tint": Color(0.2, 0.4, 0.9), "tile": Scalar(4.0)}`. Runtime values:
    /// objects sharing a material still share its module.
    #[serde(default)]
    pub params: std::collections::BTreeMap<String, crate::graph::ParamDefault>,
}

/// Scale, then rotation, then translation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transform {
    /// Translation (default none).
    #[serde(default)]
    pub translation: [f32; 3],
    /// Rotation (default none).
    #[serde(default)]
    pub rotation: Rotation,
    /// Scale per axis (default 1, 1, 1).
    #[serde(default = "unit_scale")]
    pub scale: [f32; 3],
}

fn unit_scale() -> [f32; 3] {
    [1.0; 3]
}

impl Default for Transform {
    fn default() -> Self {
        Transform {
            translation: [0.0; 3],
            rotation: Rotation::default(),
            scale: unit_scale(),
        }
    }
}

/// A rotation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Rotation {
    /// Degrees about X, then Y, then Z (applied in that order): `Euler(-90.0, 0.0, 0.0)`.
    Euler([f32; 3]),
    /// A quaternion `Quaternion(x, y, z, w)`; normalised on load.
    Quaternion([f32; 4]),
}

impl Default for Rotation {
    fn default() -> Self {
        Rotation::Euler([0.0; 3])
    }
}

/// Per-object runtime values. Each fills a uniform field the permutation already has.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// Replaces the material's `base_color`.
    #[serde(default)]
    pub base_color: Option<[f32; 3]>,
    /// Replaces the material's `shininess`.
    #[serde(default)]
    pub shininess: Option<f32>,
    /// Replaces the material's `specular`.
    #[serde(default)]
    pub specular: Option<f32>,
    /// Replaces the material's height `scale`.
    #[serde(default)]
    pub height_scale: Option<f32>,
    /// Replaces the material's `metallic` (metallic-roughness lighting).
    #[serde(default)]
    pub metallic: Option<f32>,
    /// Replaces the material's `roughness` (metallic-roughness lighting).
    #[serde(default)]
    pub roughness: Option<f32>,
}

/// A light of the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Light {
    /// `direction` points from the light toward the scene.
    Directional(DirectionalLight),
    /// A point light.
    Point(PointLight),
}

/// A light from one direction (the sun).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalLight {
    /// Unique name, used in reports.
    pub name: String,
    /// The direction the light travels.
    pub direction: [f32; 3],
    /// Colour, linear RGB (default white).
    #[serde(default = "unit_scale")]
    pub color: [f32; 3],
    /// Multiplies the colour.
    #[serde(default = "one")]
    pub intensity: f32,
}

/// A light at a point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointLight {
    /// Unique name, used in reports.
    pub name: String,
    /// Where the light is.
    pub position: [f32; 3],
    /// Colour, linear RGB (default white).
    #[serde(default = "unit_scale")]
    pub color: [f32; 3],
    /// Multiplies the colour.
    #[serde(default = "one")]
    pub intensity: f32,
}

fn one() -> f32 {
    1.0
}

impl Light {
    /// The light's name.
    pub fn name(&self) -> &str {
        match self {
            Light::Directional(l) => &l.name,
            Light::Point(l) => &l.name,
        }
    }
}

/// Scene-wide effects: the only structural choices a scene makes besides its light count.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Whether lit objects reflect the environment.
    #[serde(default)]
    pub reflections: bool,
    /// What reflections reflect; required with `reflections: true`.
    #[serde(default)]
    pub environment: Option<Environment>,
    /// Render every object with this debug view instead of shading.
    #[serde(default)]
    pub debug: Option<DebugOutput>,
    /// Tone map every lit object with this operator, whatever its material's
    /// `lighting.tone_map` says (one picture, one tone map).
    #[serde(default)]
    pub tone_map: Option<crate::material::ToneMap>,
}

/// What reflections reflect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Environment {
    /// A built-in procedural sky.
    Sky(Sky),
    /// A cube-map image file, relative to the scene file.
    CubeMap(String),
}

/// A built-in procedural sky.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sky {
    /// A blue day sky.
    Day,
    /// A warm low sun.
    Sunset,
    /// A grey studio with a bright top.
    Studio,
}
