//! Whole scenes drawn into one target with one depth buffer: every object with its own
//! permutation, transform, textures and uniform values, under the scene's camera, lights and
//! environment (`relief render --scene`).

use std::path::Path;

use glam::Vec3;

use super::{Camera, Frame, Gpu, GpuImage, Light, PreparedDraw, Projection, TargetFormat, View};
use crate::scene::{Environment, ScenePlan};
use crate::surface::{builtin, load_mesh_part};

/// Background of scene renders and of `relief render`.
pub const CLEAR: [f64; 4] = [0.05, 0.05, 0.06, 1.0];

/// The renderer's camera for a scene camera: perspective, Y up.
pub(crate) fn scene_camera(camera: &crate::scene::Camera) -> Camera {
    let eye = Vec3::from(camera.position);
    let target = Vec3::from(camera.target);
    // Y up, unless the camera looks straight up or down.
    let up = if (target - eye).normalize_or_zero().cross(Vec3::Y).length_squared() < 1e-6 {
        Vec3::NEG_Z
    } else {
        Vec3::Y
    };
    Camera {
        eye,
        target,
        up,
        projection: Projection::Perspective { fov_y_deg: camera.fov },
    }
}

/// The scene's lights, in scene order (the module's light array takes them in that order).
pub(crate) fn scene_lights(plan: &ScenePlan) -> Vec<Light> {
    plan.lights
        .iter()
        .map(|l| Light {
            position: glam::Vec4::from_array(l.position),
            color: Vec3::new(l.color[0], l.color[1], l.color[2]),
        })
        .collect()
}

/// The environment cube map: a built-in sky, or a PNG of six square faces stacked top to
/// bottom (+X, -X, +Y, -Y, +Z, -Z) relative to `base_dir`.
pub(crate) fn scene_environment(plan: &ScenePlan, base_dir: &Path) -> Result<Option<GpuImage>, String> {
    match &plan.environment {
        None => Ok(None),
        Some(Environment::Sky(sky)) => Ok(Some(super::sky_cube(*sky, super::sky::SKY_FACE_SIZE))),
        Some(Environment::CubeMap(file)) => {
            let path = base_dir.join(file);
            let texture = crate::surface::texture::load_png(&path).map_err(|e| e.to_string())?;
            if texture.height != 6 * texture.width {
                return Err(format!(
                    "{}: a cube map is six square faces stacked vertically (W x 6W), got {}x{}",
                    path.display(),
                    texture.width,
                    texture.height
                ));
            }
            let mut image = super::material::gpu_image(&texture);
            image.height = texture.width;
            Ok(Some(image))
        }
    }
}

/// Renders the objects `only` (all when `None`) of a planned scene through the scene's camera,
/// lights and environment, into one target with one depth buffer. Meshes and environment
/// files are relative to `base_dir` (the scene's folder).
pub fn render_scene(
    gpu: &Gpu,
    plan: &ScenePlan,
    base_dir: &Path,
    (width, height): (u32, u32),
    format: TargetFormat,
    only: Option<&[usize]>,
) -> Result<Frame, String> {
    // Pictures (8-bit targets) are filtered as renderers filter; float targets exactly.
    let sampling = if format != TargetFormat::Rgba32Float {
        super::Sampling::DISPLAY
    } else {
        super::Sampling::Level0
    };
    let view = View {
        clear: CLEAR,
        environment: scene_environment(plan, base_dir)?,
        sampling,
        ..View::new(scene_camera(&plan.camera), scene_lights(plan), width, height, format)
    };
    let mut draws = Vec::new();
    for (i, object) in plan.objects.iter().enumerate() {
        if only.is_some_and(|only| !only.contains(&i)) {
            continue;
        }
        let mesh_name = if builtin(&object.mesh).is_some() {
            object.mesh.clone()
        } else {
            base_dir.join(&object.mesh).display().to_string()
        };
        let mesh = load_mesh_part(&mesh_name, object.primitive.as_ref())
            .map_err(|e| format!("object {}: {e}", object.name))?;
        let compiled = &plan.permutations[object.permutation].1;
        let mut textures = super::material::load_slot_textures(&object.textures, &object.material_dir)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        super::material::derive_slot_textures(&compiled.plan.key, &mut textures)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        let params = (!object.params_bytes.is_empty()).then(|| object.params_bytes.clone());
        let draw = PreparedDraw::new(compiled, &textures, &mesh, object.transform, &view, params)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        draws.push((draw, compiled));
    }
    if draws.is_empty() {
        return Err("no object to draw".into());
    }
    let specs: Vec<_> = draws
        .iter()
        .map(|(draw, compiled)| draw.spec(compiled, &view))
        .collect();
    super::render_all(gpu, &specs).map_err(|e| e.to_string())
}
