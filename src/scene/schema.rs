//! The scene schema: what a scene `.ron` file may say, as serde types.
//!
//! Only the light count, `effects.reflections` and `effects.debug` reach the planner; everything
//! else (transforms, colours, overrides, the camera) is a runtime value and never a permutation.

use serde::{Deserialize, Serialize};

use crate::material::DebugOutput;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    pub camera: Camera,
    pub objects: Vec<Object>,
    #[serde(default)]
    pub lights: Vec<Light>,
    #[serde(default)]
    pub effects: Effects,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub position: [f32; 3],
    pub target: [f32; 3],
    /// Vertical field of view, in degrees.
    #[serde(default = "default_fov")]
    pub fov: f32,
}

fn default_fov() -> f32 {
    60.0
}

/// One drawn object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    pub name: String,
    /// A built-in mesh name (see [`super::BUILTIN_MESHES`]) or a `.gltf` / `.glb` path.
    pub mesh: String,
    /// Material `.ron`, relative to the scene file.
    pub material: String,
    #[serde(default)]
    pub transform: Transform,
    /// Runtime values that replace the material's for this object only.
    #[serde(default)]
    pub overrides: Overrides,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transform {
    #[serde(default)]
    pub translation: [f32; 3],
    #[serde(default)]
    pub rotation: Rotation,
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
    #[serde(default)]
    pub base_color: Option<[f32; 3]>,
    #[serde(default)]
    pub shininess: Option<f32>,
    #[serde(default)]
    pub specular: Option<f32>,
    #[serde(default)]
    pub height_scale: Option<f32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Light {
    /// `direction` points from the light toward the scene.
    Directional(DirectionalLight),
    Point(PointLight),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalLight {
    pub name: String,
    pub direction: [f32; 3],
    #[serde(default = "unit_scale")]
    pub color: [f32; 3],
    #[serde(default = "one")]
    pub intensity: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointLight {
    pub name: String,
    pub position: [f32; 3],
    #[serde(default = "unit_scale")]
    pub color: [f32; 3],
    #[serde(default = "one")]
    pub intensity: f32,
}

fn one() -> f32 {
    1.0
}

impl Light {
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
    #[serde(default)]
    pub reflections: bool,
    /// What reflections reflect; required with `reflections: true`.
    #[serde(default)]
    pub environment: Option<Environment>,
    /// Render every object with this debug view instead of shading.
    #[serde(default)]
    pub debug: Option<DebugOutput>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Environment {
    /// A built-in procedural sky.
    Sky(Sky),
    /// A cube-map image file, relative to the scene file.
    CubeMap(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sky {
    Day,
    Sunset,
    Studio,
}
