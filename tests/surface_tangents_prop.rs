//! Property tests: tangent soundness on random (often degenerate) meshes, and Lengyel against an independent f64 reference.

use glam::{DVec3, Mat2, Vec2, Vec3, Vec4};
use proptest::prelude::*;
use relief::surface::tangent::lengyel_scalar;
use relief::surface::{Mesh, TangentMethod, ensure_tangents, generate_tangents};

/// Every output tangent: finite, unit within 1e-5, orthogonal to the unit normal within 1e-5, |w| = 1.
fn check(mesh: &Mesh, method: TangentMethod) -> Result<Vec<Vec4>, TestCaseError> {
    let out = generate_tangents(mesh, method).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let m = &out.mesh;
    let tangents = m.tangents.clone().unwrap();
    prop_assert_eq!(tangents.len(), m.positions.len());
    for (i, (t, n)) in tangents.iter().zip(&m.normals).enumerate() {
        let n = n.as_dvec3().normalize();
        let t3 = t.truncate().as_dvec3();
        prop_assert!(t.is_finite(), "{:?} vertex {}: {}", method, i, t);
        prop_assert!(
            (t3.length() - 1.0).abs() < 1e-5,
            "{:?} vertex {}: not unit {}",
            method,
            i,
            t
        );
        prop_assert!(
            t3.dot(n).abs() < 1e-5,
            "{:?} vertex {}: {} not orthogonal to {}",
            method,
            i,
            t,
            n
        );
        prop_assert!(t.w == 1.0 || t.w == -1.0, "{:?} vertex {}: w {}", method, i, t.w);
    }
    Ok(tangents)
}

fn vec3(r: f32) -> impl Strategy<Value = Vec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Random meshes built to hit the degenerate cases: positions and uvs drawn from small pools
/// (so duplicated vertices, repeated uvs and zero-area triangles are common), some positions
/// collinear, the whole mesh scaled by 1e-6 .. 1e6, random normals (never zero).
fn degenerate_mesh() -> impl Strategy<Value = Mesh> {
    (
        prop::collection::vec(vec3(1.0), 2..6),
        prop::collection::vec((0.0f32..1.0, 0.0f32..1.0), 1..5),
        prop::collection::vec((0usize..16, 0usize..16, 0usize..16, any::<bool>()), 3..24),
        -6i32..=6,
    )
        .prop_flat_map(|(pool, uv_pool, corners, exp)| {
            let n = corners.len();
            (
                Just((pool, uv_pool, corners, exp)),
                prop::collection::vec(vec3(1.0), n),
                prop::collection::vec(0u32..64, n * 3),
            )
        })
        .prop_map(|((pool, uv_pool, corners, exp), normals, indices)| {
            let scale = 10f32.powi(exp);
            let mut mesh = Mesh::default();
            for (k, (p, u, t, collinear)) in corners.iter().enumerate() {
                let a = pool[p % pool.len()];
                let b = pool[(p + 1) % pool.len()];
                // Collinear: a point on the segment between two pool points.
                let pos = if *collinear {
                    a + (b - a) * (*t as f32 / 16.0)
                } else {
                    a
                };
                mesh.positions.push(pos * scale);
                let uv = uv_pool[u % uv_pool.len()];
                mesh.uvs.push(Vec2::new(uv.0, uv.1));
                let nrm = normals[k];
                mesh.normals.push(if nrm.length() > 1e-3 { nrm } else { Vec3::Z });
            }
            let count = mesh.positions.len() as u32;
            mesh.indices = indices.iter().map(|i| i % count).collect();
            mesh
        })
}

/// A well-conditioned mesh: a jittered grid in the XY plane with small z relief, normals near
/// +Z, uvs an affine map of (x, y) with |det| >= 0.3 (either handedness, the same everywhere).
fn regular_mesh() -> impl Strategy<Value = Mesh> {
    (
        2u32..6,
        2u32..6,
        prop::collection::vec((-0.15f32..0.15, -0.15f32..0.15, -0.2f32..0.2), 36),
        (-1.5f32..1.5, -1.5f32..1.5, -1.5f32..1.5, -1.5f32..1.5),
        prop::collection::vec(vec3(0.3), 36),
    )
        .prop_filter("uv map well conditioned", |(_, _, _, (a, b, c, d), _)| {
            (a * d - b * c).abs() >= 0.3
        })
        .prop_map(|(nx, ny, jitter, (a, b, c, d), tilt)| {
            let uv_map = Mat2::from_cols(Vec2::new(a, c), Vec2::new(b, d));
            let mut mesh = Mesh::default();
            for j in 0..=ny {
                for i in 0..=nx {
                    let k = (j * (nx + 1) + i) as usize;
                    let (jx, jy, jz) = jitter[k];
                    let p = Vec3::new(i as f32 + jx, j as f32 + jy, jz);
                    mesh.positions.push(p);
                    mesh.normals.push(Vec3::Z + tilt[k]);
                    mesh.uvs.push(uv_map * p.truncate() * 0.2);
                }
            }
            let row = nx + 1;
            for j in 0..ny {
                for i in 0..nx {
                    let v = j * row + i;
                    mesh.indices
                        .extend_from_slice(&[v, v + 1, v + row, v + 1, v + row + 1, v + row]);
                }
            }
            mesh
        })
}

/// Independent reference for Lengyel's method as documented in src/surface/tangent.rs, written
/// the straightforward way: per triangle solve [T B] from the 2x2 uv matrix inverse (in v'),
/// normalise, weight by the corner angle, sum, Gram-Schmidt, w from the determinant.
fn reference_lengyel(mesh: &Mesh) -> Vec<Vec4> {
    let n = mesh.positions.len();
    let mut t_sum = vec![DVec3::ZERO; n];
    let mut b_sum = vec![DVec3::ZERO; n];
    for tri in mesh.indices.chunks_exact(3) {
        let p: Vec<DVec3> = tri.iter().map(|&i| mesh.positions[i as usize].as_dvec3()).collect();
        let uv: Vec<(f64, f64)> = tri
            .iter()
            .map(|&i| (mesh.uvs[i as usize].x as f64, 1.0 - mesh.uvs[i as usize].y as f64))
            .collect();
        // [s1 t1; s2 t2] [T; B] = [Q1; Q2]  =>  [T; B] = inverse * [Q1; Q2].
        let m = [
            [uv[1].0 - uv[0].0, uv[1].1 - uv[0].1],
            [uv[2].0 - uv[0].0, uv[2].1 - uv[0].1],
        ];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let inv = [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]];
        let (q1, q2) = (p[1] - p[0], p[2] - p[0]);
        let t = (q1 * inv[0][0] + q2 * inv[0][1]).normalize();
        let b = (q1 * inv[1][0] + q2 * inv[1][1]).normalize();
        for c in 0..3 {
            let e1 = p[(c + 1) % 3] - p[c];
            let e2 = p[(c + 2) % 3] - p[c];
            let angle = e1.angle_between(e2);
            t_sum[tri[c] as usize] += t * angle;
            b_sum[tri[c] as usize] += b * angle;
        }
    }
    (0..n)
        .map(|v| {
            let nrm = mesh.normals[v].as_dvec3().normalize();
            let t = (t_sum[v] - nrm * nrm.dot(t_sum[v])).normalize();
            let b = b_sum[v] - nrm * nrm.dot(b_sum[v]);
            let w = t.cross(b).dot(nrm).signum();
            t.as_vec3().extend(w as f32)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn lengyel_tangents_are_sound_on_degenerate_meshes(mesh in degenerate_mesh()) {
        check(&mesh, TangentMethod::Lengyel)?;
    }

    #[test]
    fn mikktspace_tangents_are_sound_on_degenerate_meshes(mesh in degenerate_mesh()) {
        check(&mesh, TangentMethod::MikkTSpace)?;
    }

    #[test]
    fn lengyel_equals_the_reference_on_regular_meshes(mesh in regular_mesh()) {
        let got = check(&mesh, TangentMethod::Lengyel)?;
        let out = generate_tangents(&mesh, TangentMethod::Lengyel).unwrap();
        prop_assert_eq!(out.split_vertices, 0);
        prop_assert_eq!(out.degenerate_triangles, 0);
        let expected = reference_lengyel(&mesh);
        for (v, (g, e)) in got.iter().zip(&expected).enumerate() {
            prop_assert_eq!(g.w, e.w, "vertex {}", v);
            let diff = (g.truncate() - e.truncate()).abs().max_element();
            prop_assert!(diff <= 1e-5, "vertex {}: {} vs reference {}", v, g, e);
        }
    }

    #[test]
    fn mikktspace_is_sound_on_regular_meshes(mesh in regular_mesh()) {
        check(&mesh, TangentMethod::MikkTSpace)?;
    }

    /// Both Lengyel calls check the vertices inside the pass: on a mesh with one spoiled value
    /// (NaN, an infinity, or a zero normal) at a random vertex, and on the mesh as it is, they
    /// give the error of `lengyel_scalar`'s up-front checks, or both the same output.
    #[test]
    fn the_checks_in_the_pass_find_what_the_checks_before_it_find(
        mesh in degenerate_mesh(),
        at in any::<prop::sample::Index>(),
        spoil in 0usize..8,
    ) {
        let mut mesh = mesh;
        let v = at.index(mesh.positions.len());
        let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][spoil % 3];
        match spoil {
            0..=2 => mesh.positions[v].y = bad,
            3..=5 => mesh.uvs[v].x = bad,
            6 => mesh.normals[v] = Vec3::ZERO,
            _ => {}
        }
        let expected = lengyel_scalar(&mesh).err();
        let copying = generate_tangents(&mesh, TangentMethod::Lengyel);
        let owned = ensure_tangents(mesh, Some(TangentMethod::Lengyel));
        match (copying, owned) {
            (Ok(a), Ok(b)) => {
                prop_assert!(expected.is_none(), "{:?} not found", expected);
                prop_assert!(a.mesh == b.mesh, "different outputs");
            }
            (a, b) => {
                prop_assert_eq!(a.err(), expected.clone(), "copying");
                prop_assert_eq!(b.err(), expected, "owned");
            }
        }
    }
}
