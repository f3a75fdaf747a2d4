//! Triangle meshes and the built-in test meshes (quad, cube, sphere, torus, their mirrored-uv variants, displaced grids).
//!
//! Every built-in follows ARCHITECTURE.md "Conventions": top-left uv origin, and wherever the
//! uvs are not mirrored the tangent frame is T = dP/du, B = dP/dv' (v' = 1 - v) with w = +1.
//! A "mirrored" variant maps the half of the surface with parameter `u < 0.5` to texture
//! coordinate `1 - u`, so those triangles have w = -1 and share the vertices on the mirror
//! line (`u = 0.5`) with unmirrored triangles: the case that needs split vertices.

use std::f32::consts::TAU;

use glam::{Vec2, Vec3, Vec4};

use super::heightfield::{HeightFunction, Heightfield};

/// An indexed triangle list: counter-clockwise front faces, right-handed, Y up.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex normals (unit).
    pub normals: Vec<Vec3>,
    /// Vertex texture coordinates (top-left origin).
    pub uvs: Vec<Vec2>,
    /// xyz unit, orthogonal to the normal; w = +1 or -1 (handedness, B = w * cross(N, T)).
    pub tangents: Option<Vec<Vec4>>,
    /// Triangle list indices.
    pub indices: Vec<u32>,
}

/// Names accepted by [`builtin`].
pub const BUILTIN_NAMES: &[&str] = &[
    "quad",
    "cube",
    "sphere",
    "torus",
    "quad_mirrored",
    "cube_mirrored",
    "sphere_mirrored",
    "torus_mirrored",
];

/// Segments of the built-in sphere and torus (longitude x latitude / ring x tube).
const SPHERE_SEGMENTS: (u32, u32) = (32, 16);
const TORUS_SEGMENTS: (u32, u32) = (48, 24);
/// Torus radii: ring (centre to tube centre) and tube.
pub const TORUS_RADII: (f32, f32) = (1.0, 0.4);

/// A built-in mesh by name (see [`BUILTIN_NAMES`]), without tangents.
pub fn builtin(name: &str) -> Option<Mesh> {
    let (sphere_u, sphere_v) = SPHERE_SEGMENTS;
    let (torus_u, torus_v) = TORUS_SEGMENTS;
    Some(match name {
        "quad" => grid(1),
        "quad_mirrored" => parametric(2, 1, true, plane),
        "cube" => cube(false),
        "cube_mirrored" => cube(true),
        "sphere" => parametric(sphere_u, sphere_v, false, sphere_point),
        "sphere_mirrored" => parametric(sphere_u, sphere_v, true, sphere_point),
        "torus" => torus(torus_u, torus_v, false),
        "torus_mirrored" => torus(torus_u, torus_v, true),
        _ => return None,
    })
}

/// An `n x n` grid shaped like the quad: XY plane facing +Z, positions in [-1, 1]^2, uv (0, 0)
/// at (-1, +1). `n = 0` is treated as 1.
pub fn grid(n: u32) -> Mesh {
    let n = n.max(1);
    parametric(n, n, false, plane)
}

/// The grid displaced along +Z by the surface `z(uv) = scale * h(uv) + bias` of ARCHITECTURE.md
/// "Conventions". z is in uv units and the quad spans 2 world units per uv unit, so the world
/// displacement is `2 * z`. Normals are the area-weighted normals of the displaced triangles
/// (the geometry's own, not the heightfield's differences), for the displaced-geometry ground truth.
pub fn displaced_grid<H: HeightFunction + ?Sized>(n: u32, height: &H, scale: f32, bias: f32) -> Mesh {
    let mut mesh = grid(n);
    for (p, uv) in mesh.positions.iter_mut().zip(&mesh.uvs) {
        p.z = 2.0 * (scale * height.height(*uv) + bias);
    }
    mesh.normals = area_weighted_normals(&mesh.positions, &mesh.indices);
    mesh
}

/// A unit sphere of `nu x nv` cells (the built-in `sphere`'s parametrisation), its texture u
/// repeated `u_repeat` times around: with 2, a uv unit is pi world units along u at the equator,
/// as along v everywhere, so the search's isotropic uv offsets match the surface there.
pub fn sphere(nu: u32, nv: u32, u_repeat: f32) -> Mesh {
    let mut mesh = parametric(nu.max(3), nv.max(2), false, sphere_point);
    mesh.uvs.iter_mut().for_each(|uv| uv.x *= u_repeat);
    mesh
}

/// World units per height unit of [`displaced_sphere`]: a uv unit along v of the unit sphere.
pub const SPHERE_HEIGHT_UNIT: f32 = std::f32::consts::PI;

/// [`sphere`] displaced along its normals by `SPHERE_HEIGHT_UNIT * (scale * h(uv) + bias)`,
/// the displaced geometry that curved silhouettes approximate (normals area-weighted, as in
/// [`displaced_grid`]).
pub fn displaced_sphere(nu: u32, nv: u32, u_repeat: f32, height: &Heightfield, scale: f32, bias: f32) -> Mesh {
    let mut mesh = sphere(nu, nv, u_repeat);
    for ((p, n), uv) in mesh.positions.iter_mut().zip(&mesh.normals).zip(&mesh.uvs) {
        *p += *n * (SPHERE_HEIGHT_UNIT * (scale * height.sample(*uv) + bias));
    }
    mesh.normals = area_weighted_normals(&mesh.positions, &mesh.indices);
    mesh
}

/// Vertex normals as the area-weighted sum of the adjacent face normals (+Z where a vertex has
/// no non-degenerate face, so the result is always unit).
pub(crate) fn area_weighted_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut sums = vec![glam::DVec3::ZERO; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] =
            [tri[0], tri[1], tri[2]].map(|i| positions.get(i as usize).copied().unwrap_or(Vec3::ZERO).as_dvec3());
        // |cross| is twice the area: the weight comes for free.
        let n = (b - a).cross(c - a);
        for &i in tri {
            if let Some(s) = sums.get_mut(i as usize) {
                *s += n;
            }
        }
    }
    sums.into_iter()
        .map(|s| s.try_normalize().map(|n| n.as_vec3()).unwrap_or(Vec3::Z))
        .collect()
}

/// The texture u of surface parameter `u`: mirrored variants reflect the half `u < 0.5`.
fn texture_u(u: f32, mirrored: bool) -> f32 {
    if mirrored && u < 0.5 { 1.0 - u } else { u }
}

/// A surface over the parameter square, `nu x nv` cells, vertex (i, j) at parameter
/// (i / nu, j / nv). `surface` returns (position, normal) for a parameter; the surfaces are
/// oriented like the quad (u to the right, v down, normal toward the viewer), so one winding
/// serves them all.
fn parametric(nu: u32, nv: u32, mirrored: bool, surface: impl Fn(f32, f32) -> (Vec3, Vec3)) -> Mesh {
    let mut mesh = Mesh::default();
    for j in 0..=nv {
        for i in 0..=nu {
            let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
            let (p, n) = surface(u, v);
            mesh.positions.push(p);
            mesh.normals.push(n);
            mesh.uvs.push(Vec2::new(texture_u(u, mirrored), v));
        }
    }
    let row = nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            let a = j * row + i;
            // (a, below, right) and (right, below, below-right): counter-clockwise seen from +Z
            // for the quad, where "below" is -Y.
            mesh.indices
                .extend_from_slice(&[a, a + row, a + 1, a + 1, a + row, a + row + 1]);
        }
    }
    mesh
}

fn plane(u: f32, v: f32) -> (Vec3, Vec3) {
    (Vec3::new(-1.0 + 2.0 * u, 1.0 - 2.0 * v, 0.0), Vec3::Z)
}

/// Unit sphere: longitude `phi = 2 pi u` (phi = 0 faces +Z, increasing toward +X), colatitude
/// `theta = pi v` from the north pole. dP/du is horizontal, dP/dv' points north: w = +1.
fn sphere_point(u: f32, v: f32) -> (Vec3, Vec3) {
    let (phi, theta) = (TAU * u, std::f32::consts::PI * v);
    let p = Vec3::new(theta.sin() * phi.sin(), theta.cos(), theta.sin() * phi.cos());
    (p, p.normalize_or(Vec3::Y))
}

/// Torus around the Y axis: ring angle `phi = 2 pi u`, tube angle `psi = 2 pi v` starting at the
/// outer equator and turning downward first, so dP/dv' points up there and w = +1.
fn torus(nu: u32, nv: u32, mirrored: bool) -> Mesh {
    let (ring, tube) = TORUS_RADII;
    parametric(nu, nv, mirrored, |u, v| {
        let (phi, psi) = (TAU * u, TAU * v);
        let radial = Vec3::new(phi.sin(), 0.0, phi.cos());
        let n = radial * psi.cos() - Vec3::Y * psi.sin();
        (radial * ring + n * tube, n)
    })
}

/// Unit cube, four own vertices per face (hard edges), each face a [0,1]^2 uv square laid out
/// like the quad seen from outside. Mirrored: each face is two columns, the left one mirrored.
fn cube(mirrored: bool) -> Mesh {
    // (normal, right = T, up = B) with right x up = normal, so w = +1.
    let faces = [
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
    ];
    let mut mesh = Mesh::default();
    for (normal, right, up) in faces {
        let face = parametric(if mirrored { 2 } else { 1 }, 1, mirrored, |u, v| {
            let (x, y) = (-1.0 + 2.0 * u, 1.0 - 2.0 * v);
            (normal + right * x + up * y, normal)
        });
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(face.positions);
        mesh.normals.extend(face.normals);
        mesh.uvs.extend(face.uvs);
        mesh.indices.extend(face.indices.iter().map(|i| i + base));
    }
    mesh
}
