//! The Lengyel implementation as it was before the single-pass rewrite (commit 5b91dae), kept
//! verbatim as the reference the fast one must match (within 1e-6, same splits, same degenerate
//! triangles) and as the baseline in `benches/tangents.rs`.
#![allow(dead_code)]

use glam::{DVec3, Vec3, Vec4};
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

/// Angle of the triangle at corner `c` (0, 1, 2), in f64.
fn corner_angle(mesh: &Mesh, tri: [u32; 3], c: usize) -> f64 {
    let p = |k: usize| mesh.positions[tri[k % 3] as usize].as_dvec3();
    let e1 = (p(c + 1) - p(c)).normalize_or_zero();
    let e2 = (p(c + 2) - p(c)).normalize_or_zero();
    e1.dot(e2).clamp(-1.0, 1.0).acos()
}

/// Per-vertex accumulator for one handedness.
#[derive(Clone, Copy, Default)]
struct Sum {
    t: DVec3,
    b: DVec3,
    used: bool,
}

pub fn lengyel(mesh: &Mesh) -> TangentOutput {
    let n = mesh.positions.len();
    // sums[v][0] for the handedness the vertex keeps, sums[v][1] for the other one.
    let mut sums = vec![[Sum::default(); 2]; n];
    // +1.0 / -1.0 once the first non-degenerate corner fixes the vertex's own handedness.
    let mut own = vec![0.0f64; n];
    let mut corner_slot = vec![0u8; mesh.indices.len()];
    let mut degenerate_triangles = 0;
    for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let tri = [tri[0], tri[1], tri[2]];
        let Some((t, b, det)) = triangle_frame(mesh, tri) else {
            degenerate_triangles += 1;
            continue;
        };
        for c in 0..3 {
            let v = tri[c] as usize;
            let normal = mesh.normals[v].as_dvec3();
            let h = corner_handedness(t, b, det, normal);
            if own[v] == 0.0 {
                own[v] = h;
            }
            let slot = usize::from(h != own[v]);
            corner_slot[3 * k + c] = slot as u8;
            let weight = corner_angle(mesh, tri, c);
            let s = &mut sums[v][slot];
            s.t += t * weight;
            s.b += b * weight;
            s.used = true;
        }
    }

    let mut out = mesh.clone();
    let mut tangents: Vec<Vec4> = (0..n).map(|v| finish(sums[v][0], own[v], mesh.normals[v])).collect();
    // Append one copy per vertex that also has corners of the other handedness.
    let mut copy_of = vec![u32::MAX; n];
    for v in 0..n {
        if sums[v][1].used {
            copy_of[v] = out.positions.len() as u32;
            out.positions.push(mesh.positions[v]);
            out.normals.push(mesh.normals[v]);
            out.uvs.push(mesh.uvs[v]);
            tangents.push(finish(sums[v][1], -own[v], mesh.normals[v]));
        }
    }
    for (i, index) in out.indices.iter_mut().enumerate() {
        if corner_slot[i] == 1 {
            *index = copy_of[*index as usize];
        }
    }
    let split_vertices = out.positions.len() - n;
    out.tangents = Some(tangents);
    TangentOutput {
        mesh: out,
        split_vertices,
        degenerate_triangles,
    }
}

/// `sign(det[T; B; N])` for one corner, where `T x B = (Q1 x Q2) / det`; the uv determinant's
/// sign alone where the vertex normal lies in the face plane.
fn corner_handedness(t: DVec3, b: DVec3, det: f64, normal: DVec3) -> f64 {
    let d = t.cross(b).dot(normal.normalize());
    if d.abs() > 1e-9 { d.signum() } else { det.signum() }
}

/// Gram-Schmidt against the unit normal, handedness, and the fallbacks of the module doc.
fn finish(sum: Sum, handedness: f64, normal: Vec3) -> Vec4 {
    let n = normal.as_dvec3().normalize();
    let h = if handedness < 0.0 { -1.0 } else { 1.0 };
    if !sum.used {
        return fallback(n);
    }
    let t = sum.t - n * n.dot(sum.t);
    let b = sum.b - n * n.dot(sum.b);
    // "Vanishes" relative to what was summed: the sums have magnitude ~ total corner angle.
    let tiny = 1e-9 * (sum.t.length() + sum.b.length());
    let t = if t.length() > tiny {
        t.normalize()
    } else if b.length() > tiny {
        (b.normalize().cross(n) * h).normalize()
    } else {
        return fallback(n);
    };
    let d = t.cross(b).dot(n);
    let w = if d.abs() > tiny { d.signum() } else { h };
    polish(t, w, n)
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
