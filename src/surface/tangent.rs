//! Per-vertex tangent frames: Lengyel's method (2001) and MikkTSpace (Mikkelsen 2008), with split vertices for mirrored uvs.
//!
//! Frame convention (ARCHITECTURE.md "Conventions"): T = dP/du, B = dP/dv' with v' = 1 - v, and
//! `T.w = sign(det[T; B; N])`; shaders rebuild `B = T.w * cross(N, T)`.
//!
//! # Lengyel's method, as implemented here
//! Lengyel 2001, "Computing Tangent Space Basis Vectors for an Arbitrary Mesh": per triangle,
//! with `Q1 = P1 - P0`, `Q2 = P2 - P0`, `(s1, t1) = uv1 - uv0`, `(s2, t2) = uv2 - uv0` (t in v'),
//! `r = 1 / (s1 t2 - s2 t1)`, `T = r (t2 Q1 - t1 Q2)`, `B = r (s1 Q2 - s2 Q1)`. Then:
//! - All of it in f64, and each triangle's T and B are **normalised before summing** and
//!   weighted by the triangle's angle at the vertex (as MikkTSpace does). The result depends
//!   neither on the mesh's scale (1e-6 and 1e6 give the unit-scale frames) nor on how finely a
//!   flat region is triangulated; Lengyel's plain sum would weight by `|Q| / |uv|`.
//! - **Degenerate triangles contribute nothing**: zero area (`|Q1 x Q2| <= 1e-6 |Q1| |Q2|`, i.e.
//!   the sine of the corner angle below 1e-6, so it is scale-free) or a degenerate uv triangle
//!   (`|s1 t2 - s2 t1| <= 1e-6 |uv1 - uv0| |uv2 - uv0|`, which also covers identical uvs and a
//!   determinant of 0 or 1e-12). Below that sine f32 uvs carry mostly rounding noise.
//! - **Mirrored uvs split vertices.** Each corner (triangle, vertex) has a handedness
//!   `h = sign(det[T_tri; B_tri; N_vertex])` (= sign of the uv determinant times the sign of
//!   the face normal against the vertex normal; where the vertex normal lies in the face plane,
//!   the uv determinant's sign alone). A vertex whose corners have both signs becomes two
//!   vertices: the original index keeps the handedness of its first non-degenerate corner (in
//!   index-buffer order), the other handedness gets a copy appended after all original vertices,
//!   and that handedness' triangles are re-indexed to it. Summing across the mirror would
//!   average T with -T into garbage. `split_vertices` counts the copies.
//! - Gram-Schmidt against the unit vertex normal: `T' = T - (N.T) N`; `w = sign(det[T'; B'; N])`
//!   (the corner handedness where that determinant vanishes).
//! - **Fallbacks**, deterministic and orthogonal to N: if `T'` vanishes (T parallel to N) but
//!   B survives, `T' = h * cross(B', N)`; with no usable contribution at all (unused vertex, only
//!   degenerate triangles), T is the coordinate axis least aligned with N, projected, w = +1.
//!
//! # MikkTSpace
//! Through `bevy_mikktspace`, a byte-compatible port of Mikkelsen's reference code. It reads
//! un-indexed faces, so every corner gets its own result; corners of one vertex with different
//! results (MikkTSpace splits at mirror seams too) become separate output vertices, by the
//! same first-keeps-the-index rule. Positions are first scaled by a power of two (exact) so the
//! result does not depend on the mesh's scale. **uv convention:** MikkTSpace is fed `(u, 1 - v)`, i.e. v'.
//! With that, regeneration reproduces the tangents Blender's glTF exporter wrote into
//! NormalTangentMirrorTest (see `tests/surface_gltf.rs` for the measured agreement); feeding
//! `(u, v)` flips the bitangent, and with it every w.
//!
//! Every output tangent, by either method, is finite, unit within 1e-5, orthogonal to the unit
//! normal within 1e-5, with `w = +1` or `-1`.

use glam::{DVec3, Vec4};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::mesh::Mesh;

/// Below this sine of a corner angle (positions or uvs) a triangle is degenerate.
pub(crate) const DEGENERATE_SINE: f64 = 1e-6;

/// How tangents are generated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TangentMethod {
    /// Lengyel 2001, per-triangle solve, angle-weighted sum, Gram-Schmidt.
    #[value(name = "lengyel")]
    Lengyel,
    /// Mikkelsen 2008, the frame glTF assets are baked against.
    #[value(name = "mikktspace")]
    MikkTSpace,
}

/// A mesh with tangents and what it took to make them.
#[derive(Clone, Debug, PartialEq)]
pub struct TangentOutput {
    /// `tangents` is `Some`; split vertices are appended after the original ones, so original
    /// vertex `i` is still vertex `i`.
    pub mesh: Mesh,
    /// Vertices added where mirrored uvs needed two frames.
    pub split_vertices: usize,
    /// Triangles with no uv area.
    pub degenerate_triangles: usize,
}

/// Why tangents could not be made: bad input, naming the vertex.
#[derive(Debug, Error, PartialEq)]
pub enum TangentError {
    /// A vertex attribute is NaN or infinite.
    #[error("vertex {vertex} has a non-finite {attribute} (NaN or infinity)")]
    NonFinite {
        /// The vertex.
        vertex: usize,
        /// The attribute (`position`, `normal`, `uv`...).
        attribute: &'static str,
    },
    /// A vertex normal has zero length.
    #[error("vertex {vertex} has a zero-length normal")]
    ZeroNormal {
        /// The vertex.
        vertex: usize,
    },
    /// An attribute has a different count than the positions.
    #[error("mesh has {got} {attribute} for {expected} positions")]
    AttributeCount {
        /// The attribute (`position`, `normal`, `uv`...).
        attribute: &'static str,
        /// How many were given.
        got: usize,
        /// How many were expected.
        expected: usize,
    },
    /// The index count is not a multiple of three.
    #[error("index count {count} is not a multiple of 3 (the mesh must be a triangle list)")]
    IndexCount {
        /// How many indices were given.
        count: usize,
    },
    /// An index points past the last vertex.
    #[error("triangle {triangle} uses vertex {index}, but the mesh has only {vertex_count} vertices")]
    IndexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// Index of the first bad value.
        index: u32,
        /// How many vertices the mesh has.
        vertex_count: usize,
    },
}

/// Generates tangents with `method`, replacing any the mesh has.
pub fn generate_tangents(mesh: &Mesh, method: TangentMethod) -> Result<TangentOutput, TangentError> {
    validate(mesh)?;
    match method {
        TangentMethod::Lengyel => Ok(lengyel(mesh)),
        TangentMethod::MikkTSpace => Ok(mikktspace(mesh)),
    }
}

/// Keeps supplied tangents unless `method` asks for regeneration; a mesh without tangents gets
/// MikkTSpace ones when `method` is `None` (glTF's rule). Supplied tangents are checked (count,
/// finiteness), never modified.
pub fn ensure_tangents(mesh: Mesh, method: Option<TangentMethod>) -> Result<TangentOutput, TangentError> {
    match (method, &mesh.tangents) {
        (None, Some(tangents)) => {
            validate(&mesh)?;
            if tangents.len() != mesh.positions.len() {
                return Err(TangentError::AttributeCount {
                    attribute: "tangents",
                    got: tangents.len(),
                    expected: mesh.positions.len(),
                });
            }
            if let Some(vertex) = tangents.iter().position(|t| !t.is_finite()) {
                return Err(TangentError::NonFinite {
                    vertex,
                    attribute: "tangent",
                });
            }
            let degenerate_triangles = mesh
                .indices
                .chunks_exact(3)
                .filter(|t| triangle_frame(&mesh, [t[0], t[1], t[2]]).is_none())
                .count();
            Ok(TangentOutput {
                mesh,
                split_vertices: 0,
                degenerate_triangles,
            })
        }
        (method, _) => generate_tangents(&mesh, method.unwrap_or(TangentMethod::MikkTSpace)),
    }
}

/// Input checks shared by both methods: counts, index range, finiteness, non-zero normals.
fn validate(mesh: &Mesh) -> Result<(), TangentError> {
    let n = mesh.positions.len();
    for (attribute, got) in [("normals", mesh.normals.len()), ("uvs", mesh.uvs.len())] {
        if got != n {
            return Err(TangentError::AttributeCount {
                attribute,
                got,
                expected: n,
            });
        }
    }
    if mesh.indices.len() % 3 != 0 {
        return Err(TangentError::IndexCount {
            count: mesh.indices.len(),
        });
    }
    if let Some((k, &index)) = mesh.indices.iter().enumerate().find(|(_, i)| **i as usize >= n) {
        return Err(TangentError::IndexOutOfRange {
            triangle: k / 3,
            index,
            vertex_count: n,
        });
    }
    for vertex in 0..n {
        let checks = [
            ("position", mesh.positions[vertex].is_finite()),
            ("normal", mesh.normals[vertex].is_finite()),
            ("uv", mesh.uvs[vertex].is_finite()),
        ];
        if let Some((attribute, _)) = checks.iter().find(|(_, ok)| !ok) {
            return Err(TangentError::NonFinite { vertex, attribute });
        }
        if mesh.normals[vertex].as_dvec3().length_squared() == 0.0 {
            return Err(TangentError::ZeroNormal { vertex });
        }
    }
    Ok(())
}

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
fn lengyel(mesh: &Mesh) -> TangentOutput {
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

/// Runs MikkTSpace on the corners and welds identical results back per vertex.
fn mikktspace(mesh: &Mesh) -> TangentOutput {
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
