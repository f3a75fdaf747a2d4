//! The measurement scene: the built-in quad under an orthographic camera, so every pixel sees
//! the surface at (nearly) one angle, and the displaced-geometry reference for image error.

use glam::{Mat4, Vec2, Vec3};

use crate::render::{Camera, Light, Projection, TargetFormat, View};
use crate::surface::heightfield::Heightfield;
use crate::surface::mesh::{Mesh, displaced_grid};

/// Camera distance. The shaders take V from the eye position, not the projection, so a far eye
/// keeps V within 0.06 degrees of constant across the quad; the ground truth uses each
/// pixel's own V anyway ([`view_ts_at`]).
pub(crate) const CAMERA_DISTANCE: f32 = 1000.0;

/// Largest view angle accepted: at 90 degrees the quad is edge-on and covers no pixel.
pub(crate) const MAX_VIEW_DEG: f32 = 89.0;

/// The light of the shaded renders: directional, from the upper right front.
pub fn light() -> Light {
    Light::directional(Vec3::new(0.4, 0.6, 1.0), Vec3::splat(1.0))
}

/// The camera tilted `view_deg` from the quad's normal toward +Y, its orthographic window the
/// projected quad's height (`2 cos`), so a square frame is covered edge to edge: all of `v`,
/// and the middle `cos(view)` of `u`.
pub fn camera(view_deg: f32) -> Result<Camera, String> {
    if !(0.0..=MAX_VIEW_DEG).contains(&view_deg) {
        return Err(format!("view angle {view_deg} degrees is outside [0, {MAX_VIEW_DEG}]"));
    }
    // A hair smaller than the quad so no edge pixel is half covered.
    let height = 2.0 * view_deg.to_radians().cos() * 0.999;
    Ok(Camera::tilted(
        view_deg,
        CAMERA_DISTANCE,
        Projection::Orthographic { height },
    ))
}

/// A square view of `size` pixels; the clear colour has alpha 0 so uncovered pixels are masked.
pub fn view(view_deg: f32, size: u32, format: TargetFormat) -> Result<View, String> {
    if size == 0 {
        return Err("frame size must be at least 1 pixel".into());
    }
    let mut view = View::new(camera(view_deg)?, vec![light()], size, size, format);
    view.clear = [0.0, 0.0, 0.0, 0.0];
    Ok(view)
}

/// The quad's point at texture coordinate `uv` (ARCHITECTURE.md: uv (0, 0) at (-1, +1)).
pub(crate) fn quad_point(uv: Vec2) -> Vec3 {
    Vec3::new(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y, 0.0)
}

/// The tangent-space view vector at `uv0` exactly as the shaders form it: the quad's frame is
/// T = +X, B = +Y, N = +Z, and V points from the surface point to the eye.
pub(crate) fn view_ts_at(camera: &Camera, uv0: Vec2) -> Vec3 {
    (camera.eye - quad_point(uv0)).normalize()
}

/// The displaced-geometry reference: `displaced_grid(n, ...)` and its copies one tile above and
/// below (texture repeat makes them the same mesh moved by 2 world units), because rays through
/// the quad's far edge land on the next tile, which a single tile would leave empty.
pub(crate) fn reference_mesh(n: u32, field: &Heightfield, scale: f32, bias: f32) -> Mesh {
    let tile = displaced_grid(n, field, scale, bias);
    let mut mesh = Mesh::default();
    for dy in [-2.0f32, 0.0, 2.0] {
        let base = mesh.positions.len() as u32;
        mesh.positions
            .extend(tile.positions.iter().map(|p| *p + Vec3::new(0.0, dy, 0.0)));
        mesh.normals.extend_from_slice(&tile.normals);
        mesh.uvs.extend_from_slice(&tile.uvs);
        mesh.indices.extend(tile.indices.iter().map(|i| i + base));
    }
    mesh
}

/// The model matrix of every measurement draw.
pub(crate) const MODEL: Mat4 = Mat4::IDENTITY;
