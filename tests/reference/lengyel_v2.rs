//! The single-pass Lengyel implementation as it was before the pipelined rewrite (commit
//! b01eee5, `src/surface/tangent.rs`), kept verbatim as a second reference the current one must
//! match (within 1e-6, same splits, same degenerate triangles).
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

/// Per-vertex accumulator for one handedness.
#[derive(Clone, Copy, Default)]
struct Sum {
    t: DVec3,
    b: DVec3,
    used: bool,
}

/// One triangle's contribution: unit T and B, `T x B`, the uv determinant and the corner angles
/// (the weights), or `None` when degenerate. The same arithmetic as [`triangle_frame`] (whose
/// degeneracy tests it repeats verbatim), plus the angles from three normalised edges instead of
/// six: `normalize(-e) = -normalize(e)` and a negated dot product are exact, so the first two
/// angles are bit for bit those of the per-corner formula `acos(clamp(e1 . e2))`.
#[inline(always)]
fn triangle_contribution(p: [DVec3; 3], w: [glam::DVec2; 3]) -> Option<(DVec3, DVec3, DVec3, f64, [f64; 3])> {
    let [p0, p1, p2] = p;
    let [w0, w1, w2] = w;
    let (q1, q2) = (p1 - p0, p2 - p0);
    let (l1, l2) = (q1.length(), q2.length());
    if q1.cross(q2).length() <= DEGENERATE_SINE * l1 * l2 {
        return None;
    }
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
    // normalize_or_zero, spelled with the lengths already at hand (same rounding).
    let unit = |e: DVec3, len: f64| {
        let rcp = 1.0 / len;
        if rcp.is_finite() && rcp > 0.0 {
            e * rcp
        } else {
            DVec3::ZERO
        }
    };
    let d01 = unit(q1, l1);
    let d02 = unit(q2, l2);
    let q12 = p2 - p1;
    let d12 = unit(q12, q12.length());
    let angle = |d: f64| d.clamp(-1.0, 1.0).acos();
    // Two acos, not three: the angles sum to pi (to ~1e-16 absolute, far below the 1e-6 the
    // reference comparison allows even where a vertex's sums nearly cancel).
    let (a0, a1) = (angle(d01.dot(d02)), angle(d12.dot(-d01)));
    let angles = [a0, a1, (std::f64::consts::PI - a0 - a1).max(0.0)];
    Some((t, b, t.cross(b), det, angles))
}

/// Lengyel's method in one pass over the triangles: per-vertex unit normals computed once, each
/// triangle's frame and angles computed once (not per corner), the handedness the vertex keeps
/// summed in a dense array and the rare other handedness in a side list.
pub fn lengyel(mesh: &Mesh) -> TangentOutput {
    let n = mesh.positions.len();
    let unit_normals: Vec<DVec3> = mesh.normals.iter().map(|v| v.as_dvec3().normalize()).collect();
    let mut sums = vec![Sum::default(); n];
    // +1 / -1 once the first non-degenerate corner fixes the vertex's own handedness.
    let mut own = vec![0i8; n];
    // Per vertex: index into `others` of its other-handedness sum, or u32::MAX.
    let mut other_of = vec![u32::MAX; n];
    let mut others: Vec<(u32, Sum)> = Vec::new();
    // Corners re-indexed to the other-handedness copy.
    let mut mirrored_corners: Vec<u32> = Vec::new();
    let mut degenerate_triangles = 0;
    let (positions, uvs) = (&mesh.positions, &mesh.uvs);
    for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let tri = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        let p = tri.map(|i| positions[i].as_dvec3());
        let w = tri.map(|i| uvs[i].as_dvec2());
        let Some((t, b, txb, det, angles)) = triangle_contribution(p, w) else {
            degenerate_triangles += 1;
            continue;
        };
        for c in 0..3 {
            let v = tri[c];
            let d = txb.dot(unit_normals[v]);
            let h: i8 = if d.abs() > 1e-9 {
                if d > 0.0 { 1 } else { -1 }
            } else if det > 0.0 {
                1
            } else {
                -1
            };
            if own[v] == 0 {
                own[v] = h;
            }
            let weight = angles[c];
            let s = if h == own[v] {
                &mut sums[v]
            } else {
                mirrored_corners.push((3 * k + c) as u32);
                if other_of[v] == u32::MAX {
                    other_of[v] = others.len() as u32;
                    others.push((v as u32, Sum::default()));
                }
                &mut others[other_of[v] as usize].1
            };
            s.t += t * weight;
            s.b += b * weight;
            s.used = true;
        }
    }

    let mut out = mesh.clone();
    let mut tangents: Vec<Vec4> = Vec::with_capacity(n + others.len());
    tangents.extend((0..n).map(|v| finish(sums[v], own[v] as f64, unit_normals[v])));
    // Copies in vertex order, appended after all original vertices.
    let mut order: Vec<usize> = (0..others.len()).collect();
    order.sort_unstable_by_key(|&i| others[i].0);
    let mut copy_of = vec![0u32; others.len()];
    for i in order {
        let (v, sum) = others[i];
        let v = v as usize;
        copy_of[i] = out.positions.len() as u32;
        out.positions.push(mesh.positions[v]);
        out.normals.push(mesh.normals[v]);
        out.uvs.push(mesh.uvs[v]);
        tangents.push(finish(sum, -own[v] as f64, unit_normals[v]));
    }
    for corner in mirrored_corners {
        let index = &mut out.indices[corner as usize];
        *index = copy_of[other_of[*index as usize] as usize];
    }
    let split_vertices = out.positions.len() - n;
    out.tangents = Some(tangents);
    TangentOutput {
        mesh: out,
        split_vertices,
        degenerate_triangles,
    }
}

/// Gram-Schmidt against the unit normal, handedness, and the fallbacks of the module doc.
fn finish(sum: Sum, handedness: f64, n: DVec3) -> Vec4 {
    let h = if handedness < 0.0 { -1.0 } else { 1.0 };
    if !sum.used {
        return fallback(n);
    }
    let t = sum.t - n * n.dot(sum.t);
    let b = sum.b - n * n.dot(sum.b);
    // "Vanishes" relative to what was summed: the sums have magnitude ~ total corner angle.
    let tiny = 1e-9 * (sum.t.length() + sum.b.length());
    let t_length = t.length();
    let t = if t_length > tiny {
        // = t.normalize(), reusing the length.
        t * (1.0 / t_length)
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
