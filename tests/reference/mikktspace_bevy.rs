//! relief's MikkTSpace as it was before its own port (commit b01eee5, `src/surface/tangent.rs`):
//! `bevy_mikktspace` on the un-indexed corners, welded back per vertex. Kept verbatim as the
//! reference the port must match (`tests/surface_tangents_mikk.rs`) and as the baseline in
//! `benches/tangents.rs`.
#![allow(dead_code)]

use glam::{DVec3, Vec4};
use relief::surface::{Mesh, TangentOutput};

const DEGENERATE_SINE: f64 = 1e-6;

/// One triangle's Lengyel frame: unit T and B (f64) and the uv determinant, or `None` when the
/// triangle is degenerate in positions or uvs (see the module doc for the thresholds).
fn triangle_frame(mesh: &Mesh, tri: [u32; 3]) -> Option<(DVec3, DVec3, f64)> {
    let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize].as_dvec3());
    let [w0, w1, w2] = tri.map(|i| mesh.uvs[i as usize].as_dvec2());
    let (q1, q2) = (p1 - p0, p2 - p0);
    if q1.cross(q2).length() <= DEGENERATE_SINE * q1.length() * q2.length() {
        return None;
    }
    // t in v' = 1 - v: differences flip sign.
    let (s1, t1) = (w1.x - w0.x, -(w1.y - w0.y));
    let (s2, t2) = (w2.x - w0.x, -(w2.y - w0.y));
    let det = s1 * t2 - s2 * t1;
    let uv_lengths = (s1 * s1 + t1 * t1).sqrt() * (s2 * s2 + t2 * t2).sqrt();
    if !(det.abs() > DEGENERATE_SINE * uv_lengths) {
        return None;
    }
    let r = 1.0 / det;
    let t = ((q1 * t2 - q2 * t1) * r).try_normalize()?;
    let b = ((q2 * s1 - q1 * s2) * r).try_normalize()?;
    Some((t, b, det))
}

/// The tangent for a vertex with no usable contribution: the coordinate axis least aligned with
/// N, projected onto N's plane (always at least ~0.8 long before normalising), w = +1.
fn fallback(n: DVec3) -> Vec4 {
    let a = n.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        DVec3::X
    } else if a.y <= a.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    polish(axis - n * n.dot(axis), 1.0, n)
}

/// Final f64 re-orthogonalisation and normalisation, so the f32 result meets the 1e-5
/// unit/orthogonality contract whatever produced `t`.
fn polish(t: DVec3, w: f64, n: DVec3) -> Vec4 {
    let t = t - n * n.dot(t);
    match t.try_normalize() {
        Some(t) => t.as_vec3().extend(if w < 0.0 { -1.0 } else { 1.0 }),
        None => fallback(n),
    }
}

/// Runs MikkTSpace on the corners and welds identical results back per vertex.
pub fn mikktspace(mesh: &Mesh) -> TangentOutput {
    struct Faces<'a> {
        mesh: &'a Mesh,
        normals: Vec<[f32; 3]>,
        out: Vec<Option<[f32; 4]>>,
    }
    impl bevy_mikktspace::Geometry for Faces<'_> {
        fn num_faces(&self) -> usize {
            self.mesh.indices.len() / 3
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.mesh.positions[self.mesh.indices[face * 3 + vert] as usize].to_array()
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            self.normals[self.mesh.indices[face * 3 + vert] as usize]
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            // v' = 1 - v: MikkTSpace's bitangent follows its second uv coordinate, and the
            // convention's B points up the image.
            let uv = self.mesh.uvs[self.mesh.indices[face * 3 + vert] as usize];
            [uv.x, 1.0 - uv.y]
        }
        fn set_tangent(&mut self, ts: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
            self.out[face * 3 + vert] = ts.map(|t| t.tangent_encoded());
        }
    }
    let n = mesh.positions.len();
    // MikkTSpace projects with `t - dot(n, t) n`, which assumes a unit normal.
    let normals = mesh
        .normals
        .iter()
        .map(|v| v.as_dvec3().normalize().as_vec3().to_array())
        .collect();
    // MikkTSpace works in f32 with absolute epsilons, so a mesh near 1e-6 or 1e6 gets slightly
    // different frames than at unit scale. Tangents are invariant under uniform scaling, so feed
    // it the mesh scaled by a power of two (exact in floating point) that brings the largest
    // coordinate near 1; unit-scale meshes are unchanged bit for bit.
    let extent = mesh.positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    let scale = if extent > 0.0 {
        2f32.powi(-(extent.log2().round() as i32))
    } else {
        1.0
    };
    let scaled;
    let mesh_for_mikk = if scale == 1.0 {
        mesh
    } else {
        scaled = Mesh {
            positions: mesh.positions.iter().map(|p| *p * scale).collect(),
            ..mesh.clone()
        };
        &scaled
    };
    let mut faces = Faces {
        mesh: mesh_for_mikk,
        normals,
        out: vec![None; mesh.indices.len()],
    };
    // The error type has no variants: generation cannot fail.
    let _ = bevy_mikktspace::generate_tangents(&mut faces);

    let degenerate_triangles = mesh
        .indices
        .chunks_exact(3)
        .filter(|t| triangle_frame(mesh, [t[0], t[1], t[2]]).is_none())
        .count();
    let mut out = mesh.clone();
    // Distinct results seen at each vertex: (output vertex index, tangent).
    let mut seen: Vec<Vec<(u32, Vec4)>> = vec![Vec::new(); n];
    let mut tangents: Vec<Option<Vec4>> = vec![None; n];
    for (i, index) in out.indices.iter_mut().enumerate() {
        let v = *index as usize;
        let Some(t) = faces.out[i] else { continue };
        let t = Vec4::from_array(t);
        let normal = mesh.normals[v];
        if let Some(&(o, _)) = seen[v].iter().find(|(_, s)| same_tangent(*s, t)) {
            *index = o;
        } else if seen[v].is_empty() {
            seen[v].push((*index, t));
            tangents[v] = Some(t);
        } else {
            let o = out.positions.len() as u32;
            out.positions.push(mesh.positions[v]);
            out.normals.push(normal);
            out.uvs.push(mesh.uvs[v]);
            tangents.push(Some(t));
            seen[v].push((o, t));
            *index = o;
        }
    }
    let tangents = tangents
        .into_iter()
        .zip(&out.normals)
        .map(|(t, normal)| {
            let nd = normal.as_dvec3().normalize();
            match t {
                Some(t) => polish(t.truncate().as_dvec3(), t.w as f64, nd),
                None => fallback(nd),
            }
        })
        .collect();
    let split_vertices = out.positions.len() - n;
    out.tangents = Some(tangents);
    TangentOutput {
        mesh: out,
        split_vertices,
        degenerate_triangles,
    }
}

/// MikkTSpace gives bit-identical results to corners it welded; a tolerance covers corners
/// that differ only by rounding.
fn same_tangent(a: Vec4, b: Vec4) -> bool {
    a.w == b.w && (a.truncate() - b.truncate()).abs().max_element() <= 1e-6
}
