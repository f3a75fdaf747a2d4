//! Per-vertex quadric curvature for curved silhouettes (Oliveira and Policarpo 2005, "An
//! efficient representation for surface details"): around each vertex the mesh is fitted, by
//! least squares over its neighbours, with the quadric `z = -(a du^2 + c du dv + b dv^2)` in the
//! vertex's tangent plane, where `(du, dv)` is the neighbour's uv offset and `z` its height over
//! the tangent plane in height units (world units over the vertex's world length per uv unit,
//! the square root of the area ratio of its uv Jacobian). `(a, b)` is the vertex attribute
//! `curvature` that `templates/curved.wgsl` reads; a convex surface has `a, b > 0`.
//!
//! The fit lives in uv, where the search's ray lives (its offsets are uv offsets), so the
//! parametrisation's stretch is in `a` and `b`. The cross term `c` is fitted so that it does not
//! bias `a` and `b`, then dropped, as the paper keeps two coefficients. A vertex whose
//! neighbours cannot fix all three (too few, or all in a line) falls back to `a` and `b` alone,
//! then to one isotropic coefficient, then to zero: a flat or degenerate mesh gets zero
//! curvature, never NaN.

use glam::{DVec2, DVec3, Vec2};

use super::mesh::Mesh;

/// The `(a, b)` of every vertex of `mesh` (see the module docs). Vertices are neighbours when
/// a triangle joins them; out-of-range indices are skipped.
pub fn fit_curvature(mesh: &Mesh) -> Vec<Vec2> {
    let n = mesh.positions.len();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for tri in mesh.indices.chunks_exact(3) {
        for (k, &i) in tri.iter().enumerate() {
            if (i as usize) >= n {
                continue;
            }
            for &j in &[tri[(k + 1) % 3], tri[(k + 2) % 3]] {
                if (j as usize) < n && j != i {
                    neighbours[i as usize].push(j);
                }
            }
        }
    }
    (0..n)
        .map(|i| {
            let list = &mut neighbours[i];
            list.sort_unstable();
            list.dedup();
            let normal = mesh.normals.get(i).copied().unwrap_or(glam::Vec3::Z).as_dvec3();
            let offsets = list.iter().map(|&j| {
                let j = j as usize;
                let uv = (mesh.uvs.get(j).copied().unwrap_or_default() - mesh.uvs.get(i).copied().unwrap_or_default())
                    .as_dvec2();
                (uv, (mesh.positions[j] - mesh.positions[i]).as_dvec3())
            });
            fit_vertex(normal, offsets).unwrap_or(Vec2::ZERO)
        })
        .collect()
}

/// The fit of one vertex from its neighbours' `(uv offset, position offset)`; `None` where it is
/// not determined or not finite.
fn fit_vertex(normal: DVec3, offsets: impl Iterator<Item = (DVec2, DVec3)>) -> Option<Vec2> {
    let normal = normal.try_normalize()?;
    let samples: Vec<(DVec2, DVec3)> = offsets.filter(|(uv, p)| uv.is_finite() && p.is_finite()).collect();
    // World units per uv unit: the uv Jacobian J (dp_tangent ~ J duv), fitted by least squares.
    let mut m = [[0.0f64; 2]; 2];
    let mut r = [DVec3::ZERO; 2];
    for (uv, p) in &samples {
        let tangential = *p - normal * p.dot(normal);
        for a in 0..2 {
            r[a] += tangential * uv[a];
            for b in 0..2 {
                m[a][b] += uv[a] * uv[b];
            }
        }
    }
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !(det > 1e-12 * (m[0][0] + m[1][1]).powi(2)) {
        return None;
    }
    let ju = (r[0] * m[1][1] - r[1] * m[1][0]) / det;
    let jv = (r[1] * m[0][0] - r[0] * m[0][1]) / det;
    let units = ju.cross(jv).length().sqrt();
    if !(units.is_finite() && units > 1e-12) {
        return None;
    }
    // z = -(a du^2 + c du dv + b dv^2), z in height units.
    let rows: Vec<([f64; 3], f64)> = samples
        .iter()
        .map(|(uv, p)| ([uv.x * uv.x, uv.x * uv.y, uv.y * uv.y], -p.dot(normal) / units))
        .collect();
    let fit = least_squares::<3>(&rows, |row| *row)
        .map(|[a, _, b]| (a, b))
        .or_else(|| least_squares::<2>(&rows, |row| [row[0], row[2]]).map(|[a, b]| (a, b)))
        .or_else(|| least_squares::<1>(&rows, |row| [row[0] + row[2]]).map(|[k]| (k, k)))?;
    let out = Vec2::new(fit.0 as f32, fit.1 as f32);
    out.is_finite().then_some(out)
}

/// Least squares `x` of `sum (basis(row) . x - rhs)^2` by the normal equations (Gaussian
/// elimination with partial pivoting); `None` when they are near-singular.
fn least_squares<const N: usize>(rows: &[([f64; 3], f64)], basis: impl Fn(&[f64; 3]) -> [f64; N]) -> Option<[f64; N]> {
    let mut a = [[0.0f64; N]; N];
    let mut y = [0.0f64; N];
    for (row, rhs) in rows {
        let b = basis(row);
        for i in 0..N {
            y[i] += b[i] * rhs;
            for j in 0..N {
                a[i][j] += b[i] * b[j];
            }
        }
    }
    let scale = (0..N).map(|i| a[i][i]).fold(0.0f64, f64::max);
    if !(scale > 0.0) {
        return None;
    }
    for col in 0..N {
        let pivot = (col..N).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        // Relative to the largest diagonal: rows that only fix a combination fall through.
        if a[pivot][col].abs() <= 1e-9 * scale {
            return None;
        }
        a.swap(col, pivot);
        y.swap(col, pivot);
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
            y[row] -= f * y[col];
        }
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= a[i][k] * x[k];
        }
        x[i] = s / a[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::mesh;

    #[test]
    fn a_flat_grid_has_zero_curvature() {
        for c in fit_curvature(&mesh::grid(4)) {
            assert_eq!(c, Vec2::ZERO);
        }
    }

    #[test]
    fn degenerate_meshes_get_zero_not_nan() {
        // Every vertex at one point; a line of vertices; no triangles; an index out of range.
        let point = Mesh {
            positions: vec![glam::Vec3::ONE; 3],
            normals: vec![glam::Vec3::Z; 3],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
            tangents: None,
            indices: vec![0, 1, 2, 0, 1, 7],
        };
        let line = Mesh {
            positions: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::X * 2.0],
            normals: vec![glam::Vec3::Z; 3],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::X * 2.0],
            tangents: None,
            indices: vec![0, 1, 2],
        };
        let empty = Mesh {
            indices: Vec::new(),
            ..line.clone()
        };
        for m in [point, line, empty] {
            let c = fit_curvature(&m);
            assert_eq!(c.len(), m.positions.len());
            assert!(c.iter().all(|c| *c == Vec2::ZERO), "{c:?}");
        }
    }

    #[test]
    fn the_sphere_fits_its_radius() {
        // Unit sphere, u repeated twice: at the equator a uv unit is pi world units both ways, a
        // neighbour at uv distance d falls by (pi d)^2 / 2, which is pi d^2 / 2 height units.
        let sphere = mesh::sphere(64, 32, 2.0);
        let fit = fit_curvature(&sphere);
        let expected = std::f32::consts::PI / 2.0;
        let mut checked = 0;
        for (p, c) in sphere.positions.iter().zip(&fit) {
            assert!(c.is_finite());
            if p.y.abs() < 0.2 {
                checked += 1;
                // A uv unit is pi sin(theta) world units along u and pi along v; the height unit
                // is their geometric mean.
                let sin = (1.0 - p.y * p.y).sqrt();
                let (a, b) = (expected * sin.powf(1.5), expected / sin.sqrt());
                assert!((c.x - a).abs() < 0.02 * a, "{p} {c} against {a} {b}");
                assert!((c.y - b).abs() < 0.02 * b, "{p} {c} against {a} {b}");
            }
        }
        assert!(checked > 64);
    }

    #[test]
    fn scaling_the_mesh_keeps_the_height_unit_curvature() {
        let mut sphere = mesh::sphere(32, 16, 1.0);
        let a = fit_curvature(&sphere);
        sphere.positions.iter_mut().for_each(|p| *p *= 3.0);
        let b = fit_curvature(&sphere);
        for (a, b) in a.iter().zip(&b) {
            assert!((*a - *b).length() < 1e-3 * (1.0 + a.length()), "{a} {b}");
        }
    }
}
