//! The floor `benches/tangents.rs` measures Lengyel against: the plain textbook method (Lengyel
//! 2001) in f32 on one thread with none of relief's safeguards. Per triangle `r = 1 / det`,
//! `T = r (t2 Q1 - t1 Q2)`, `B = r (s1 Q2 - s2 Q1)` summed unweighted into its vertices; per
//! vertex Gram-Schmidt and `w = sign((N x T) . B)`. No degenerate test (a zero determinant gives
//! infinities), no angle weights, no f64, no split vertices. It returns the same kind of output
//! as relief's generator (the mesh copied, tangents added), so the comparison is the same work;
//! `lengyel_plain_f32_owned` takes the mesh by value, as `ensure_tangents` does, and copies nothing.
#![allow(dead_code)]

use glam::{Vec3, Vec4};
use relief::surface::{Mesh, TangentOutput};

pub fn lengyel_plain_f32(mesh: &Mesh) -> TangentOutput {
    let mut out = mesh.clone();
    out.tangents = Some(plain_tangents(mesh));
    TangentOutput {
        mesh: out,
        split_vertices: 0,
        degenerate_triangles: 0,
    }
}

pub fn lengyel_plain_f32_owned(mut mesh: Mesh) -> TangentOutput {
    mesh.tangents = Some(plain_tangents(&mesh));
    TangentOutput {
        mesh,
        split_vertices: 0,
        degenerate_triangles: 0,
    }
}

fn plain_tangents(mesh: &Mesh) -> Vec<Vec4> {
    let n = mesh.positions.len();
    let mut sums = vec![(Vec3::ZERO, Vec3::ZERO); n];
    for tri in mesh.indices.chunks_exact(3) {
        let [i0, i1, i2] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
        let (p0, p1, p2) = (mesh.positions[i0], mesh.positions[i1], mesh.positions[i2]);
        let (w0, w1, w2) = (mesh.uvs[i0], mesh.uvs[i1], mesh.uvs[i2]);
        let (q1, q2) = (p1 - p0, p2 - p0);
        // t in v' = 1 - v, relief's convention.
        let (s1, t1) = (w1.x - w0.x, w0.y - w1.y);
        let (s2, t2) = (w2.x - w0.x, w0.y - w2.y);
        let r = 1.0 / (s1 * t2 - s2 * t1);
        let t = (q1 * t2 - q2 * t1) * r;
        let b = (q2 * s1 - q1 * s2) * r;
        for i in [i0, i1, i2] {
            sums[i].0 += t;
            sums[i].1 += b;
        }
    }
    sums.iter()
        .zip(&mesh.normals)
        .map(|(&(t, b), &n)| {
            let n = n.normalize();
            let t = (t - n * n.dot(t)).normalize_or_zero();
            t.extend(if n.cross(t).dot(b) < 0.0 { -1.0 } else { 1.0 })
        })
        .collect()
}
