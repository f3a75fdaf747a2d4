//! The measurement scenes, under orthographic cameras so every pixel sees the surface at
//! (nearly) one angle.
//!
//! - uv error and fetches: a quad of many texture tiles ([`tiled_quad`]) seen from several
//!   azimuths ([`uv_view`]). The window is one tile wide and `1 / cos(view)` tiles long, inside
//!   the quad at every azimuth, so the starting texture coordinates cover the whole tile evenly
//!   at every view and from every direction (the sampler repeats).
//! - image error and timing: the built-in quad filling the frame, tilted toward +Y ([`view`]),
//!   and the displaced-geometry reference (`reference_mesh`).

use glam::{Mat4, Vec2, Vec3};

use crate::render::{Camera, Light, Projection, Sampling, TargetFormat, View};
use crate::surface::heightfield::{HeightFunction, MIN_VIEW_COS};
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
    // Measurements are exact, whatever a picture's default: level 0, no anisotropy (what the
    // ground truth assumes), into the linear target the caller names.
    view.sampling = Sampling::Level0;
    Ok(view)
}

/// The point at texture coordinate `uv` of a [`tiled_quad`] of `tiles` tiles (1: the built-in
/// quad, uv (0, 0) at (-1, +1) as ARCHITECTURE.md has it).
pub fn tiled_point(uv: Vec2, tiles: u32) -> Vec3 {
    let k = tiles as f32;
    Vec3::new(2.0 * uv.x - k, k - 2.0 * uv.y, 0.0)
}

/// The tangent-space view vector at `uv0` of a quad of `tiles` tiles exactly as the shaders form
/// it: the quad's frame is T = +X, B = +Y, N = +Z, and V points from the surface point to the eye.
pub fn view_ts_at(camera: &Camera, uv0: Vec2, tiles: u32) -> Vec3 {
    (camera.eye - tiled_point(uv0, tiles)).normalize()
}

/// A quad of `tiles` x `tiles` texture tiles, 2 world units each like the built-in quad (so
/// heights keep their uv units): positions in `[-tiles, tiles]^2`, uv in `[0, tiles]^2`, the
/// centre of the middle tile at the origin when `tiles` is odd.
pub fn tiled_quad(tiles: u32) -> Mesh {
    let tiles = tiles.max(1);
    let k = tiles as f32;
    let corners = [(0.0, 0.0), (k, 0.0), (k, k), (0.0, k)];
    Mesh {
        positions: corners
            .iter()
            .map(|&(u, v)| tiled_point(Vec2::new(u, v), tiles))
            .collect(),
        normals: vec![Vec3::Z; 4],
        uvs: corners.iter().map(|&(u, v)| Vec2::new(u, v)).collect(),
        tangents: Some(vec![glam::Vec4::new(1.0, 0.0, 0.0, 1.0); 4]),
        indices: vec![0, 3, 1, 1, 3, 2],
    }
}

/// One view direction of the uv measurement. The window's sides follow lattice vectors of the
/// tiling, `(a, b)` tiles across and `m (-b, a)` along, so it covers every point of the tile
/// exactly `m (a^2 + b^2)` times: the starting uvs are spread evenly over the tile from every
/// direction, not only from the axis-aligned ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Azimuth {
    /// The direction the view leans toward, degrees from +Y about +Z.
    pub degrees: f32,
    /// The across side's lattice vector, in tiles.
    pub across: (i32, i32),
}

impl Azimuth {
    /// Length of the across side, in tiles.
    pub fn side(&self) -> f32 {
        let (a, b) = self.across;
        ((a * a + b * b) as f32).sqrt()
    }
}

/// `n` azimuths spread over 360 degrees: for each `360 k / n`, the nearest direction of a lattice
/// vector with components up to 3 (exactly even for n = 1, 2, 4 and 8; within 4 degrees of
/// even otherwise).
pub fn azimuths(n: u32) -> Vec<Azimuth> {
    let n = n.max(1);
    let mut lattice = Vec::new();
    for a in -3i32..=3 {
        for b in -3i32..=3 {
            if (a, b) != (0, 0) && gcd(a.unsigned_abs(), b.unsigned_abs()) == 1 {
                lattice.push((a, b));
            }
        }
    }
    // The across side of the view leaning toward azimuth 0 (+Y) is +X: azimuth = angle of across.
    let degrees = |(a, b): (i32, i32)| (b as f32).atan2(a as f32).to_degrees().rem_euclid(360.0);
    (0..n)
        .map(|k| {
            let target = 360.0 * k as f32 / n as f32;
            let distance = |v: (i32, i32)| {
                let d = (degrees(v) - target).rem_euclid(360.0);
                d.min(360.0 - d)
            };
            let best = lattice
                .iter()
                .copied()
                .min_by(|&p, &q| {
                    distance(p)
                        .total_cmp(&distance(q))
                        .then((p.0 * p.0 + p.1 * p.1).cmp(&(q.0 * q.0 + q.1 * q.1)))
                })
                .expect("the lattice has directions");
            Azimuth {
                degrees: degrees(best),
                across: best,
            }
        })
        .collect()
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Tiles along per tile across at `view_deg`: `1 / cos(view)` rounded, so pixels stay nearly
/// square on screen while the window spans whole lattice vectors.
pub fn along_multiple(view_deg: f32) -> u32 {
    let theta = view_deg.clamp(0.0, MAX_VIEW_DEG).to_radians();
    (1.0 / theta.cos()).round().max(1.0) as u32
}

/// The odd number of tiles a [`tiled_quad`] needs so that the [`uv_view`] window at `view_deg`
/// with an across side of `side` tiles, and every ray through it down to `depth` uv units below
/// the polygon, stay on it.
pub fn tiles_for(view_deg: f32, depth: f32, side: f32) -> u32 {
    let theta = view_deg.clamp(0.0, MAX_VIEW_DEG).to_radians();
    let along = side * along_multiple(view_deg) as f32;
    // Half-diagonal of the window in world units (tiles are 2 wide), plus the ray's travel
    // (2 world units per uv unit, with the shaders' MIN_VIEW_COS clamp), plus a tile of margin.
    let travel = 2.0 * depth.abs() * (theta.sin() / theta.cos().max(MIN_VIEW_COS));
    let reach = (side * side + along * along).sqrt() + travel + 2.0;
    (reach.ceil() as u32) | 1
}

/// The uv-error view: `view_deg` from the normal toward `azimuth`, an orthographic window
/// `azimuth.side()` tiles across and `along_multiple` times that along, centred on the centre of
/// the [`tiled_quad`]'s middle tile.
pub fn uv_view(view_deg: f32, azimuth: &Azimuth, size: u32) -> Result<View, String> {
    if !(0.0..=MAX_VIEW_DEG).contains(&view_deg) {
        return Err(format!("view angle {view_deg} degrees is outside [0, {MAX_VIEW_DEG}]"));
    }
    if size == 0 {
        return Err("frame size must be at least 1 pixel".into());
    }
    let side = 2.0 * azimuth.side();
    let camera = Camera::tilted_azimuth(
        view_deg,
        azimuth.degrees,
        CAMERA_DISTANCE,
        Projection::OrthographicBox {
            width: side,
            height: side * along_multiple(view_deg) as f32 * view_deg.to_radians().cos(),
        },
    );
    let mut view = View::new(camera, vec![light()], size, size, TargetFormat::Rgba32Float);
    view.clear = [0.0, 0.0, 0.0, 0.0];
    view.sampling = Sampling::Level0;
    Ok(view)
}

/// The displaced-geometry reference: `displaced_grid(n, ...)` and its copies one tile above and
/// below (texture repeat makes them the same mesh moved by 2 world units), because rays through
/// the quad's far edge land on the next tile, which a single tile would leave empty.
pub(crate) fn reference_mesh(n: u32, field: &dyn HeightFunction, scale: f32, bias: f32) -> Mesh {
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
