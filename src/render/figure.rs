//! The comparison figure (`relief compare`): one surface, one column per technique, one row per
//! view angle, captioned; and single-material pictures (`relief render`).

use std::path::Path;

use glam::{Mat4, Vec3};

use super::{Camera, Gpu, Light, PreparedDraw, Projection, Sampling, TargetFormat, View};
use crate::surface::builtin;
use crate::surface::mesh::Mesh;
use crate::{Compiled, SceneNeeds};

/// The default light: directional, from the upper right and low (about 25 degrees above the
/// surface), so bumps cast visible shading without a normal map looking flat.
pub const DEFAULT_LIGHT: [f32; 3] = [0.8, 0.35, 0.45];

/// The comparison figure's default view angles, in degrees from the surface normal.
pub const COMPARE_VIEWS: [f32; 2] = [20.0, 70.0];

/// The comparison figure's default columns: the same bricks, the same surface (scale 0.05
/// below the polygon), only the technique differs. (caption, file name, RON text)
pub const COMPARE_SET: [(&str, &str, &str); 8] = [
    (
        "texture",
        "texture.ron",
        include_str!("../../materials/compare/texture.ron"),
    ),
    (
        "normal",
        "normal.ron",
        include_str!("../../materials/compare/normal.ron"),
    ),
    (
        "parallax",
        "parallax.ron",
        include_str!("../../materials/compare/parallax.ron"),
    ),
    ("steep", "steep.ron", include_str!("../../materials/compare/steep.ron")),
    (
        "POM",
        "occlusion.ron",
        include_str!("../../materials/compare/occlusion.ron"),
    ),
    (
        "relief",
        "relief.ron",
        include_str!("../../materials/compare/relief.ron"),
    ),
    (
        "cone",
        "cone_step.ron",
        include_str!("../../materials/compare/cone_step.ron"),
    ),
    (
        "max-mip",
        "max_mip.ron",
        include_str!("../../materials/compare/max_mip.ron"),
    ),
];

/// What `relief render` draws when it is given no material: the relief-mapped bricks of
/// [`COMPARE_SET`]. (file name, RON text)
pub const DEFAULT_MATERIAL: (&str, &str) = (COMPARE_SET[5].1, COMPARE_SET[5].2);

/// The default light as a list (what `--light` defaults to).
pub fn default_lights() -> Vec<Light> {
    vec![Light::directional(Vec3::from_array(DEFAULT_LIGHT), Vec3::ONE)]
}

/// What a module is compiled for when it is drawn under `lights` and nothing else.
pub fn needs_for(lights: &[Light]) -> SceneNeeds {
    SceneNeeds {
        lights: lights.len() as u32,
        reflections: false,
    }
}

/// [`COMPARE_SET`] compiled for `lights`, each with its caption.
pub fn compare_set(lights: &[Light]) -> Result<Vec<(String, Compiled)>, crate::Error> {
    COMPARE_SET
        .iter()
        .map(|(caption, file, text)| {
            crate::compile_str(text, file, Path::new("."), needs_for(lights)).map(|c| (caption.to_string(), c))
        })
        .collect()
}

/// A perspective camera (45 degree field of view) that frames `mesh`'s bounding sphere, tilted
/// `view_deg` from +Z toward +Y around its centre.
pub fn framing_camera(mesh: &Mesh, view_deg: f32) -> Camera {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo) * 0.5).length().max(1e-3);
    let fov_y_deg = 45.0f32;
    let distance = radius / (fov_y_deg.to_radians() * 0.5).sin();
    let mut camera = Camera::tilted(view_deg, distance, Projection::Perspective { fov_y_deg });
    camera.eye += centre;
    camera.target = centre;
    camera
}

/// Draws one compiled material on `mesh` into an 8-bit image, over [`super::CLEAR`], as a
/// picture: an sRGB target and [`Sampling::DISPLAY`] (mip chains, 16x anisotropy).
pub fn render_image(
    gpu: &Gpu,
    compiled: &Compiled,
    mesh: &Mesh,
    camera: Camera,
    lights: &[Light],
    (width, height): (u32, u32),
) -> Result<image::RgbaImage, String> {
    let textures = super::material::load_textures(compiled).map_err(|e| e.to_string())?;
    let view = View {
        clear: super::CLEAR,
        sampling: Sampling::DISPLAY,
        ..View::new(camera, lights.to_vec(), width, height, picture_format(compiled))
    };
    let draw = PreparedDraw::new(compiled, &textures, mesh, Mat4::IDENTITY, &view, None).map_err(|e| e.to_string())?;
    let frame = super::render(gpu, &draw.spec(compiled, &view)).map_err(|e| e.to_string())?;
    Ok(frame.to_rgba8_image())
}

/// The target a picture of `compiled` is drawn into: `Rgba8Srgb` (linear light encoded for
/// display), but a debug view's quantities (uv, normal, counts) are written raw into `Rgba8`.
pub fn picture_format(compiled: &Compiled) -> TargetFormat {
    if compiled.plan.key.debug.is_some() {
        TargetFormat::Rgba8
    } else {
        TargetFormat::Rgba8Srgb
    }
}

/// The comparison grid: one column per material, one row per view angle, each cell `cell`
/// pixels square and captioned ([`super::grid`]). `progress` hears each cell before it is drawn.
pub fn compare_grid(
    gpu: &Gpu,
    materials: &[(String, Compiled)],
    views: &[f32],
    lights: &[Light],
    cell: u32,
    mut progress: impl FnMut(&str, f32),
) -> Result<image::RgbaImage, String> {
    let quad = builtin("quad").expect("the built-in quad");
    let mut cells = Vec::new();
    for &view_deg in views {
        for (caption, compiled) in materials {
            progress(caption, view_deg);
            // Every cell frames the quad the same way, so only the technique differs; closer
            // than `framing_camera` (which fits the bounding sphere) so the bricks fill the cell.
            let camera = Camera::tilted(view_deg, 2.6, Projection::Perspective { fov_y_deg: 45.0 });
            let image = render_image(gpu, compiled, &quad, camera, lights, (cell, cell))?;
            cells.push((caption.clone(), image));
        }
    }
    let row_labels: Vec<String> = views.iter().map(|v| format!("{v} deg")).collect();
    Ok(super::grid(&cells, materials.len() as u32, &row_labels))
}
