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
//! - **Speed without changing a bit** (figures in docs/tangents.md): the per-triangle solve and
//!   the per-vertex finish run over batches of 64 triangles (vertices) gathered into structure
//!   of arrays, every branch written as a select, so LLVM vectorises them; they are compiled for
//!   AVX2 where the CPU has it (detected at run time; no FMA, so the results are the scalar
//!   code's bits). The few triangles within rounding of a degeneracy threshold, and vertices
//!   near a "vanishes" threshold, are redone by the scalar code, so every decision is the
//!   scalar one. The triangle pass is pipelined with rayon (see [`lengyel`]).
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
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::mesh::Mesh;

#[path = "tangent_mikk.rs"]
mod mikk;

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
/// The mesh is copied into the output; [`ensure_tangents`] with `Some(method)` takes the mesh by
/// value and extends its arrays in place instead (what an importer that owns the mesh calls).
pub fn generate_tangents(mesh: &Mesh, method: TangentMethod) -> Result<TangentOutput, TangentError> {
    validate(mesh)?;
    Ok(generate_validated(clone_mesh(mesh), method))
}

/// `mesh.clone()`, its four arrays copied in parallel when the mesh is large (a 1M-triangle
/// grid is about 30 MB, whose copy and fresh pages cost about as much as half the generation).
fn clone_mesh(mesh: &Mesh) -> Mesh {
    if mesh.indices.len() < 3 * PARALLEL_MIN_TRIANGLES || rayon::current_num_threads() == 1 {
        return mesh.clone();
    }
    let ((positions, normals), (uvs, indices)) = rayon::join(
        || rayon::join(|| mesh.positions.clone(), || mesh.normals.clone()),
        || rayon::join(|| mesh.uvs.clone(), || mesh.indices.clone()),
    );
    Mesh {
        positions,
        normals,
        uvs,
        tangents: mesh.tangents.clone(),
        indices,
    }
}

/// [`generate_tangents`] on a mesh [`validate`] accepted, taken by value.
fn generate_validated(mesh: Mesh, method: TangentMethod) -> TangentOutput {
    match method {
        TangentMethod::Lengyel => lengyel(mesh, batch),
        TangentMethod::MikkTSpace => mikktspace(mesh),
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
        (method, _) => {
            validate(&mesh)?;
            Ok(generate_validated(mesh, method.unwrap_or(TangentMethod::MikkTSpace)))
        }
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
    // A branch-free pass first (the common, valid case); the error is then located serially.
    let max_index = mesh.indices.iter().fold(0u32, |m, &i| m.max(i));
    if !mesh.indices.is_empty() && max_index as usize >= n {
        let (k, &index) = mesh
            .indices
            .iter()
            .enumerate()
            .find(|(_, i)| **i as usize >= n)
            .expect("an index past the end");
        return Err(TangentError::IndexOutOfRange {
            triangle: k / 3,
            index,
            vertex_count: n,
        });
    }
    let ok = |v: usize| {
        let normal = mesh.normals[v];
        mesh.positions[v].is_finite() && normal.is_finite() && mesh.uvs[v].is_finite() && normal != glam::Vec3::ZERO
    };
    let all_ok = if n >= 64 * 1024 && rayon::current_num_threads() > 1 {
        (0..n).into_par_iter().with_min_len(16 * 1024).all(ok)
    } else {
        (0..n).all(ok)
    };
    if all_ok {
        return Ok(());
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

/// Per-vertex accumulator for one handedness: the weighted sums of T (`[0..3]`) and B
/// (`[3..6]`). A plain array so that `vec![[0.0; 6]; n]` is a zeroed allocation (fresh zero
/// pages, no fill pass). Whether a vertex's sum was used is its handedness being set (non-zero).
type Sum = [f64; 6];

/// The T and B of a [`Sum`].
#[inline(always)]
fn sum_tb(s: &Sum) -> (DVec3, DVec3) {
    (DVec3::new(s[0], s[1], s[2]), DVec3::new(s[3], s[4], s[5]))
}

/// `a <= b` for `a = sqrt(a2)` and `b = sqrt(b2)`, both non-negative and finite, decided from
/// the squares without the square roots, and with them only where the squares are too close for
/// rounding to be ruled out (then the comparison is made exactly as the unsquared formula does,
/// so the decision is bit for bit the one `sqrt(a2) <= sqrt(b2)` would make).
#[inline(always)]
fn sqrt_le(a2: f64, b2: f64, a: impl FnOnce() -> f64, b: impl FnOnce() -> f64) -> bool {
    let margin = 1e-9 * b2;
    if a2 < b2 - margin {
        true
    } else if a2 > b2 + margin {
        false
    } else {
        a() <= b()
    }
}

/// fdlibm's pi/2 split in two: `ACOS_PIO2_HI` (the f64 nearest pi/2) + `ACOS_PIO2_LO`.
const ACOS_PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
const ACOS_PIO2_LO: f64 = 6.123_233_995_736_766e-17;

/// fdlibm's rational approximation `R(z)` of `(asin(sqrt z) - sqrt z) / sqrt z^3` (`e_acos.c`),
/// shared by [`acos`] and [`acos_select`].
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn acos_rational(z: f64) -> f64 {
    let p = z
        * (1.666_666_666_666_666_574e-1
            + z * (-3.255_658_186_224_009_154e-1
                + z * (2.012_125_321_348_629_259e-1
                    + z * (-4.005_553_450_067_941_140e-2
                        + z * (7.915_349_942_898_145_322e-4 + z * 3.479_331_075_960_211_676e-5)))));
    let q = 1.0
        + z * (-2.403_394_911_734_414_219e0
            + z * (2.020_945_760_233_505_695e0
                + z * (-6.882_839_716_054_532_930e-1 + z * 7.703_815_055_590_193_528e-2)));
    p / q
}

/// `acos` in f64 to within an ulp or so of libm's: fdlibm's `e_acos.c` (Sun Microsystems, 1993),
/// its rational approximation of `asin` around 0 and the half-angle identities beyond 0.5. About
/// half the cost of glibc's `acos` here, and far inside the 1e-6 the Lengyel weights tolerate.
#[inline(always)]
fn acos(x: f64) -> f64 {
    const PI: f64 = std::f64::consts::PI;
    let r = acos_rational;
    if x.abs() < 0.5 {
        ACOS_PIO2_HI - (x - (ACOS_PIO2_LO - x * r(x * x)))
    } else if x < 0.0 {
        if x <= -1.0 {
            return PI;
        }
        let z = (1.0 + x) * 0.5;
        let s = z.sqrt();
        let w = r(z) * s - ACOS_PIO2_LO;
        PI - 2.0 * (s + w)
    } else {
        if x >= 1.0 {
            return 0.0;
        }
        let z = (1.0 - x) * 0.5;
        let s = z.sqrt();
        let df = f64::from_bits(s.to_bits() & 0xffff_ffff_0000_0000);
        let c = (z - df * df) / (s + df);
        2.0 * (df + (r(z) * s + c))
    }
}

/// [`triangle_frame`] on a triangle's f64 corners, with the same outcome: unit T and B, the uv
/// determinant, the two edges from corner 0 and their squared lengths; `None` when degenerate.
/// The degeneracy tests are decided from squared lengths where that is unambiguous (see
/// [`sqrt_le`]), saving three square roots.
#[inline(always)]
fn triangle_frame_fast(p: [DVec3; 3], w: [glam::DVec2; 3]) -> Option<(DVec3, DVec3, f64, [DVec3; 2], [f64; 2])> {
    let [p0, p1, p2] = p;
    let [w0, w1, w2] = w;
    let (q1, q2) = (p1 - p0, p2 - p0);
    let (l1s, l2s) = (q1.length_squared(), q2.length_squared());
    let cross = q1.cross(q2);
    let eps2 = DEGENERATE_SINE * DEGENERATE_SINE;
    if sqrt_le(
        cross.length_squared(),
        eps2 * l1s * l2s,
        || cross.length(),
        || DEGENERATE_SINE * q1.length() * q2.length(),
    ) {
        return None;
    }
    let (s1, t1) = (w1.x - w0.x, -(w1.y - w0.y));
    let (s2, t2) = (w2.x - w0.x, -(w2.y - w0.y));
    let det = s1 * t2 - s2 * t1;
    let (u1s, u2s) = (s1 * s1 + t1 * t1, s2 * s2 + t2 * t2);
    // Inputs are finite f32, so `det` is finite: `!(|det| > x)` is `|det| <= x`.
    if sqrt_le(
        det * det,
        eps2 * u1s * u2s,
        || det.abs(),
        || DEGENERATE_SINE * (u1s.sqrt() * u2s.sqrt()),
    ) {
        return None;
    }
    let r = 1.0 / det;
    let t = ((q1 * t2 - q2 * t1) * r).try_normalize()?;
    let b = ((q2 * s1 - q1 * s2) * r).try_normalize()?;
    Some((t, b, det, [q1, q2], [l1s, l2s]))
}

/// One triangle's contribution: unit T and B, `T x B`, the uv determinant and the corner angles
/// (the weights), or `None` when degenerate. The frame of [`triangle_frame_fast`], plus the
/// angles from three normalised edges instead of six: `normalize(-e) = -normalize(e)` and a
/// negated dot product are exact, so the first two angles are those of the per-corner formula
/// `acos(clamp(e1 . e2))`.
#[inline(always)]
fn triangle_contribution(p: [DVec3; 3], w: [glam::DVec2; 3]) -> Option<Contribution> {
    let (t, b, det, [q1, q2], [l1s, l2s]) = triangle_frame_fast(p, w)?;
    let [_, p1, p2] = p;
    // normalize_or_zero, spelled with the lengths (same rounding as `length()`).
    let unit = |e: DVec3, len: f64| {
        let rcp = 1.0 / len;
        if rcp.is_finite() && rcp > 0.0 {
            e * rcp
        } else {
            DVec3::ZERO
        }
    };
    let d01 = unit(q1, l1s.sqrt());
    let d02 = unit(q2, l2s.sqrt());
    let q12 = p2 - p1;
    let d12 = unit(q12, q12.length());
    let angle = |d: f64| acos(d.clamp(-1.0, 1.0));
    // Two acos, not three: the angles sum to pi (to ~1e-16 absolute, far below the 1e-6 the
    // reference comparison allows even where a vertex's sums nearly cancel).
    let (a0, a1) = (angle(d01.dot(d02)), angle(d12.dot(-d01)));
    let angles = [a0, a1, (std::f64::consts::PI - a0 - a1).max(0.0)];
    Some(Contribution {
        t,
        b,
        txb: t.cross(b),
        det,
        angles,
    })
}

/// What a non-degenerate triangle adds to its three vertices (the scalar path: fix-ups of the
/// batched kernel and `ensure_tangents`).
#[derive(Clone, Copy, Default)]
struct Contribution {
    t: DVec3,
    b: DVec3,
    txb: DVec3,
    det: f64,
    angles: [f64; 3],
}

/// A corner's handedness is -1: `sign(det[T; B; N])`, where `T x B` is the triangle's and `N`
/// the unit vertex normal; the uv determinant's sign where N lies in the face plane.
/// (`!(d > 0)` as the scalar code had it: a NaN counts as negative.)
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn corner_negative(txb: DVec3, det: f64, n: DVec3) -> bool {
    let d = txb.dot(n);
    if d.abs() > 1e-9 { !(d > 0.0) } else { !(det > 0.0) }
}

/// Triangles per batch of the vectorised kernel ([`batch_kernel`]); its inputs and outputs
/// (about 20 KiB) stay in L1.
const LANES: usize = 64;
/// Bit of [`Batch::flags`] marking a degenerate triangle (bits 0-2: corner `c` is mirrored,
/// i.e. its handedness is -1).
const DEGENERATE: u8 = 8;

/// The contributions of up to [`LANES`] consecutive triangles, as structure of arrays so that
/// the kernel computing them vectorises across triangles.
#[derive(Clone)]
struct Batch {
    t: [[f64; LANES]; 3],
    b: [[f64; LANES]; 3],
    angles: [[f64; LANES]; 3],
    flags: [u8; LANES],
}

impl Default for Batch {
    fn default() -> Batch {
        Batch {
            t: [[0.0; LANES]; 3],
            b: [[0.0; LANES]; 3],
            angles: [[0.0; LANES]; 3],
            flags: [DEGENERATE; LANES],
        }
    }
}

/// [`acos`] with the branches turned into selects (all three of fdlibm's formulas evaluated,
/// one kept), so that a loop of it vectorises; bit for bit [`acos`] on `[-1, 1]`.
#[inline(always)]
fn acos_select(x: f64) -> f64 {
    const PI: f64 = std::f64::consts::PI;
    let small = x.abs() < 0.5;
    // (1 + x) for x < 0 and (1 - x) for x > 0 are both 1 - |x|, exactly.
    let z = if small { x * x } else { (1.0 - x.abs()) * 0.5 };
    let r = acos_rational(z);
    let s = z.sqrt();
    let near_zero = ACOS_PIO2_HI - (x - (ACOS_PIO2_LO - x * r));
    let negative = PI - 2.0 * (s + (r * s - ACOS_PIO2_LO));
    let df = f64::from_bits(s.to_bits() & 0xffff_ffff_0000_0000);
    let c = (z - df * df) / (s + df);
    let positive = 2.0 * (df + (r * s + c));
    let a = if small {
        near_zero
    } else if x < 0.0 {
        negative
    } else {
        positive
    };
    if x <= -1.0 {
        PI
    } else if x >= 1.0 {
        0.0
    } else {
        a
    }
}

/// The batched [`triangle_contribution`]: the same f64 arithmetic in the same order, with every
/// branch a select, over [`LANES`] triangles at a time so LLVM vectorises it (4 f64 lanes with
/// AVX2, see [`batch`]). The degeneracy tests use the squared forms of [`sqrt_le`]; a triangle
/// within its 1e-9 margin (rare: exactly degenerate or within rounding of the threshold) is
/// redone by the scalar path, so every decision is the scalar one. `tris` holds at most
/// [`LANES`] triangles; lanes past them are left degenerate.
#[inline(always)]
fn batch_kernel(positions: &[glam::Vec3], uvs: &[glam::Vec2], unit_normals: &[DVec3], tris: &[u32], out: &mut Batch) {
    let count = tris.len() / 3;
    debug_assert!(count <= LANES);
    // Gathered corners, [corner][axis][lane]; unused lanes stay zero (degenerate).
    let mut p = [[[0.0f64; LANES]; 3]; 3];
    let mut w = [[[0.0f64; LANES]; 2]; 3];
    let mut nrm = [[[0.0f64; LANES]; 3]; 3];
    for (j, tri) in tris.chunks_exact(3).enumerate() {
        for c in 0..3 {
            let v = tri[c] as usize;
            let (pos, uv, n) = (positions[v], uvs[v], unit_normals[v]);
            (p[c][0][j], p[c][1][j], p[c][2][j]) = (pos.x as f64, pos.y as f64, pos.z as f64);
            (w[c][0][j], w[c][1][j]) = (uv.x as f64, uv.y as f64);
            (nrm[c][0][j], nrm[c][1][j], nrm[c][2][j]) = (n.x, n.y, n.z);
        }
    }
    let mut redo = [false; LANES];
    let eps2 = DEGENERATE_SINE * DEGENERATE_SINE;
    for j in 0..LANES {
        let corner = |c: usize| DVec3::new(p[c][0][j], p[c][1][j], p[c][2][j]);
        let (p0, p1, p2) = (corner(0), corner(1), corner(2));
        let (q1, q2) = (p1 - p0, p2 - p0);
        let (l1s, l2s) = (q1.length_squared(), q2.length_squared());
        // Position test of `triangle_frame_fast`: degenerate when |Q1 x Q2|^2 <= eps^2 l1^2 l2^2.
        let (a2, b2) = (q1.cross(q2).length_squared(), eps2 * l1s * l2s);
        let (pos_degenerate, pos_ok) = (a2 < b2 - 1e-9 * b2, a2 > b2 + 1e-9 * b2);
        let (s1, t1) = (w[1][0][j] - w[0][0][j], -(w[1][1][j] - w[0][1][j]));
        let (s2, t2) = (w[2][0][j] - w[0][0][j], -(w[2][1][j] - w[0][1][j]));
        let det = s1 * t2 - s2 * t1;
        let (u1s, u2s) = (s1 * s1 + t1 * t1, s2 * s2 + t2 * t2);
        let (c2, d2) = (det * det, eps2 * u1s * u2s);
        let (uv_degenerate, uv_ok) = (c2 < d2 - 1e-9 * d2, c2 > d2 + 1e-9 * d2);
        let r = 1.0 / det;
        let tv = (q1 * t2 - q2 * t1) * r;
        let bv = (q2 * s1 - q1 * s2) * r;
        // try_normalize, as selects.
        let (t_rcp, b_rcp) = (1.0 / tv.length(), 1.0 / bv.length());
        let (t_ok, b_ok) = (t_rcp.is_finite() && t_rcp > 0.0, b_rcp.is_finite() && b_rcp > 0.0);
        let (t, b) = (tv * t_rcp, bv * b_rcp);
        let unit = |e: DVec3, len: f64| {
            let rcp = 1.0 / len;
            if rcp.is_finite() && rcp > 0.0 {
                e * rcp
            } else {
                DVec3::ZERO
            }
        };
        let d01 = unit(q1, l1s.sqrt());
        let d02 = unit(q2, l2s.sqrt());
        let q12 = p2 - p1;
        let d12 = unit(q12, q12.length());
        let a0 = acos_select(d01.dot(d02).clamp(-1.0, 1.0));
        let a1 = acos_select(d12.dot(-d01).clamp(-1.0, 1.0));
        let a_2 = (std::f64::consts::PI - a0 - a1).max(0.0);
        let txb = t.cross(b);
        let mut flags = 0u8;
        for (c, n) in nrm.iter().enumerate() {
            flags |= (corner_negative(txb, det, DVec3::new(n[0][j], n[1][j], n[2][j])) as u8) << c;
        }
        let ok = pos_ok && uv_ok && t_ok && b_ok;
        flags |= (!ok as u8) * DEGENERATE;
        // Within a margin of a threshold that mattered: decided by the scalar path.
        redo[j] = (!pos_degenerate && !pos_ok) || (pos_ok && !uv_degenerate && !uv_ok);
        (out.t[0][j], out.t[1][j], out.t[2][j]) = (t.x, t.y, t.z);
        (out.b[0][j], out.b[1][j], out.b[2][j]) = (b.x, b.y, b.z);
        (out.angles[0][j], out.angles[1][j], out.angles[2][j]) = (a0, a1, a_2);
        out.flags[j] = flags;
    }
    for (j, tri) in tris.chunks_exact(3).enumerate() {
        if !redo[j] {
            continue;
        }
        scalar_lane(positions, uvs, unit_normals, tri, out, j);
    }
    for j in count..LANES {
        out.flags[j] = DEGENERATE;
    }
}

/// [`batch_kernel`] compiled for AVX2 (wider vectors, no FMA: the results are the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn batch_kernel_avx2(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    unit_normals: &[DVec3],
    tris: &[u32],
    out: &mut Batch,
) {
    batch_kernel(positions, uvs, unit_normals, tris, out)
}

/// Computes the batches of the triangles `tris` (a whole number of triangles, `LANES` per batch).
fn batch(positions: &[glam::Vec3], uvs: &[glam::Vec2], unit_normals: &[DVec3], tris: &[u32], out: &mut [Batch]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        for (tris, out) in tris.chunks(3 * LANES).zip(out.iter_mut()) {
            // SAFETY: AVX2 was detected at run time.
            unsafe { batch_kernel_avx2(positions, uvs, unit_normals, tris, out) };
        }
        return;
    }
    for (tris, out) in tris.chunks(3 * LANES).zip(out.iter_mut()) {
        batch_kernel(positions, uvs, unit_normals, tris, out);
    }
}

/// The scalar equivalent of [`batch`], one [`triangle_contribution`] per triangle: what
/// [`lengyel_scalar`] runs, so the tests can hold the vectorised kernel to it bit for bit.
fn batch_scalar(positions: &[glam::Vec3], uvs: &[glam::Vec2], unit_normals: &[DVec3], tris: &[u32], out: &mut [Batch]) {
    for (tris, out) in tris.chunks(3 * LANES).zip(out.iter_mut()) {
        *out = Batch::default();
        for (j, tri) in tris.chunks_exact(3).enumerate() {
            scalar_lane(positions, uvs, unit_normals, tri, out, j);
        }
    }
}

/// Lane `j` of `out` from the scalar [`triangle_contribution`] of triangle `tri`.
fn scalar_lane(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    unit_normals: &[DVec3],
    tri: &[u32],
    out: &mut Batch,
    j: usize,
) {
    let tri = [tri[0], tri[1], tri[2]].map(|i| i as usize);
    let c = triangle_contribution(tri.map(|i| positions[i].as_dvec3()), tri.map(|i| uvs[i].as_dvec2()));
    out.flags[j] = match c {
        None => DEGENERATE,
        Some(c) => {
            for k in 0..3 {
                (out.t[k][j], out.b[k][j], out.angles[k][j]) = (c.t[k], c.b[k], c.angles[k]);
            }
            (0..3).fold(0, |f, k| {
                f | (corner_negative(c.txb, c.det, unit_normals[tri[k]]) as u8) << k
            })
        }
    };
}

/// Lengyel tangents with the per-triangle solve done triangle by triangle (no vectorised
/// kernel), otherwise as [`generate_tangents`]: the tests compare the two bit for bit.
#[doc(hidden)]
pub fn lengyel_scalar(mesh: &Mesh) -> Result<TangentOutput, TangentError> {
    validate(mesh)?;
    Ok(lengyel(clone_mesh(mesh), batch_scalar))
}

/// Triangles per pipeline block: one block's contributions (about 0.6 MiB) stay in cache while
/// the next block is computed.
const BLOCK: usize = 8 * 1024;
/// Below this many triangles (and on one thread) Lengyel runs serially: the threads' start-up
/// would cost more than they save.
const PARALLEL_MIN_TRIANGLES: usize = 2 * BLOCK;

/// The running per-vertex sums of the triangle pass, filled in index-buffer order.
struct Accumulator {
    sums: Vec<Sum>,
    /// +1 / -1 once the first non-degenerate corner fixes the vertex's own handedness (and adds
    /// to `sums`); 0 while the vertex is unused.
    own: Vec<i8>,
    /// Per vertex: 1 + the index into `others` of its other-handedness sum, or 0 (so the array
    /// starts as a zeroed allocation).
    other_of: Vec<u32>,
    others: Vec<(u32, Sum)>,
    /// Corners re-indexed to the other-handedness copy.
    mirrored_corners: Vec<u32>,
    degenerate_triangles: usize,
}

impl Accumulator {
    /// Adds one block of triangles (starting at triangle `first`), in order.
    fn scatter(&mut self, indices: &[u32], first: usize, block: &[Batch]) {
        for (i, (tris, batch)) in indices.chunks(3 * LANES).zip(block).enumerate() {
            for (j, tri) in tris.chunks_exact(3).enumerate() {
                let flags = batch.flags[j];
                if flags & DEGENERATE != 0 {
                    self.degenerate_triangles += 1;
                    continue;
                }
                let t = DVec3::new(batch.t[0][j], batch.t[1][j], batch.t[2][j]);
                let b = DVec3::new(batch.b[0][j], batch.b[1][j], batch.b[2][j]);
                for corner in 0..3 {
                    let v = tri[corner] as usize;
                    let h: i8 = if flags >> corner & 1 != 0 { -1 } else { 1 };
                    if self.own[v] == 0 {
                        self.own[v] = h;
                    }
                    let weight = batch.angles[corner][j];
                    let s = if h == self.own[v] {
                        &mut self.sums[v]
                    } else {
                        self.mirrored_corners
                            .push((3 * (first + i * LANES + j) + corner) as u32);
                        if self.other_of[v] == 0 {
                            self.others.push((v as u32, [0.0; 6]));
                            self.other_of[v] = self.others.len() as u32;
                        }
                        &mut self.others[self.other_of[v] as usize - 1].1
                    };
                    // Component by component, as `DVec3 += DVec3 * f64` does.
                    let (tw, bw) = (t * weight, b * weight);
                    s[0] += tw.x;
                    s[1] += tw.y;
                    s[2] += tw.z;
                    s[3] += bw.x;
                    s[4] += bw.y;
                    s[5] += bw.z;
                }
            }
        }
    }
}

/// Lengyel's method in one pass over the triangles: per-vertex unit normals computed once, each
/// triangle's frame and angles computed once (not per corner) by a vectorised kernel, the
/// handedness the vertex keeps summed in a dense array and the rare other handedness in a side
/// list.
///
/// In parallel (rayon) the triangle pass is a two-stage pipeline over blocks of [`BLOCK`]
/// triangles: while one thread adds block `i` into the sums, in index-buffer order exactly as the
/// serial pass does, the others compute block `i + 1`'s contributions. The sums are therefore made
/// in the same order with the same arithmetic as serially: the parallel result is bit for bit the
/// serial one. The per-vertex Gram-Schmidt and the output copy are parallel maps.
/// `kernel` computes a run of batches: [`batch`], or [`batch_scalar`] for the tests.
type Kernel = fn(&[glam::Vec3], &[glam::Vec2], &[DVec3], &[u32], &mut [Batch]);

fn lengyel(mesh: Mesh, kernel: Kernel) -> TangentOutput {
    let n = mesh.positions.len();
    let triangles = mesh.indices.len() / 3;
    let parallel = triangles >= PARALLEL_MIN_TRIANGLES && rayon::current_num_threads() > 1;
    let unit_normal = |v: &glam::Vec3| v.as_dvec3().normalize();
    let unit_normals: Vec<DVec3> = if parallel {
        mesh.normals.par_iter().map(unit_normal).collect()
    } else {
        mesh.normals.iter().map(unit_normal).collect()
    };
    let mut acc = Accumulator {
        sums: vec![[0.0; 6]; n],
        own: vec![0i8; n],
        other_of: vec![0u32; n],
        others: Vec::new(),
        mirrored_corners: Vec::new(),
        degenerate_triangles: 0,
    };
    let (positions, uvs, normals) = (&mesh.positions[..], &mesh.uvs[..], &unit_normals[..]);
    let blocks: Vec<&[u32]> = mesh.indices.chunks(3 * BLOCK).collect();
    let batches = BLOCK.min(triangles).div_ceil(LANES);
    let mut current = vec![Batch::default(); batches];
    let mut next = vec![Batch::default(); batches];
    if let Some(first) = blocks.first() {
        kernel(positions, uvs, normals, first, &mut current);
    }
    for (i, block) in blocks.iter().enumerate() {
        let len = (block.len() / 3).div_ceil(LANES);
        let following = blocks.get(i + 1);
        match following {
            Some(f) if parallel => {
                rayon::join(
                    || acc.scatter(block, i * BLOCK, &current[..len]),
                    || {
                        next[..(f.len() / 3).div_ceil(LANES)]
                            .par_chunks_mut(16)
                            .zip(f.par_chunks(3 * 16 * LANES))
                            .for_each(|(out, tris)| kernel(positions, uvs, normals, tris, out))
                    },
                );
            }
            Some(f) => {
                acc.scatter(block, i * BLOCK, &current[..len]);
                kernel(positions, uvs, normals, f, &mut next[..(f.len() / 3).div_ceil(LANES)]);
            }
            None => acc.scatter(block, i * BLOCK, &current[..len]),
        }
        std::mem::swap(&mut current, &mut next);
    }
    let Accumulator {
        sums,
        own,
        other_of,
        mut others,
        mirrored_corners,
        degenerate_triangles,
    } = acc;

    // Copies in vertex order, appended after all original vertices.
    others.sort_unstable_by_key(|&(v, _)| v);
    let total = n + others.len();
    let mut tangents: Vec<Vec4> = Vec::with_capacity(total);
    {
        let out = &mut tangents.spare_capacity_mut()[..n];
        const CHUNK: usize = 64 * LANES;
        if parallel {
            out.par_chunks_mut(CHUNK).enumerate().for_each(|(i, out)| {
                let r = i * CHUNK..i * CHUNK + out.len();
                finish_vertices(&sums[r.clone()], &own[r.clone()], &unit_normals[r], out)
            });
        } else {
            finish_vertices(&sums, &own, &unit_normals, out);
        }
    }
    // SAFETY: `finish_vertices` wrote all of the first n elements.
    unsafe { tangents.set_len(n) };
    tangents.extend(
        others
            .iter()
            .map(|&(v, sum)| finish(sum, -own[v as usize] as f64, unit_normals[v as usize])),
    );
    // Sorted by vertex, the copy of vertex `v` is its rank among the split vertices, after n;
    // `other_of` (ranks in the unsorted list) is reused for it.
    let mut copy_of = other_of;
    for (rank, &(v, _)) in others.iter().enumerate() {
        copy_of[v as usize] = (n + rank) as u32;
    }
    // The split copies are appended to the mesh's own arrays (no copy of the rest).
    let Mesh {
        mut positions,
        mut normals,
        mut uvs,
        mut indices,
        ..
    } = mesh;
    let split: Vec<u32> = others.iter().map(|&(v, _)| v).collect();
    append_copies(&mut positions, &split);
    append_copies(&mut normals, &split);
    append_copies(&mut uvs, &split);
    for corner in mirrored_corners {
        let index = &mut indices[corner as usize];
        *index = copy_of[*index as usize];
    }
    TangentOutput {
        mesh: Mesh {
            positions,
            normals,
            uvs,
            tangents: Some(tangents),
            indices,
        },
        split_vertices: total - n,
        degenerate_triangles,
    }
}

/// Appends a copy of vertex `v`'s attribute for each `v` of `split`, in order.
fn append_copies<T: Copy>(attribute: &mut Vec<T>, split: &[u32]) {
    attribute.reserve_exact(split.len());
    for &v in split {
        attribute.push(attribute[v as usize]);
    }
}

/// [`finish`] over up to [`LANES`] consecutive vertices: the common case (a used sum whose
/// projected T and handedness are well clear of the "vanishes" thresholds) as selects, so the
/// loop vectorises, with the same f64 arithmetic in the same order; every other vertex goes
/// through [`finish`] itself. `handedness[j]` is vertex `j`'s own handedness (as in [`finish`]).
#[inline(always)]
fn finish_kernel(sums: &[Sum], handedness: &[i8], normals: &[DVec3], out: &mut [std::mem::MaybeUninit<Vec4>]) {
    let count = sums.len();
    debug_assert!(count <= LANES && handedness.len() == count && normals.len() == count && out.len() == count);
    // Gathered into structure of arrays (unused lanes stay zero, and are not written out).
    let (mut st, mut sb, mut nn) = ([[0.0f64; LANES]; 3], [[0.0f64; LANES]; 3], [[0.0f64; LANES]; 3]);
    let mut used = [false; LANES];
    for (j, ((s, n), &h)) in sums.iter().zip(normals).zip(handedness).enumerate() {
        (st[0][j], st[1][j], st[2][j]) = (s[0], s[1], s[2]);
        (sb[0][j], sb[1][j], sb[2][j]) = (s[3], s[4], s[5]);
        (nn[0][j], nn[1][j], nn[2][j]) = (n.x, n.y, n.z);
        used[j] = h != 0;
    }
    let mut scalar = [false; LANES];
    let mut result = [[0.0f32; LANES]; 4];
    for j in 0..LANES {
        let v = |a: &[[f64; LANES]; 3]| DVec3::new(a[0][j], a[1][j], a[2][j]);
        let (s_t, s_b, n) = (v(&st), v(&sb), v(&nn));
        let t = s_t - n * n.dot(s_t);
        let b = s_b - n * n.dot(s_b);
        let tiny = 1e-9 * (s_t.length() + s_b.length());
        let t_length = t.length();
        let t = t * (1.0 / t_length);
        let d = t.cross(b).dot(n);
        // polish(t, sign(d), n)
        let t = t - n * n.dot(t);
        let rcp = 1.0 / t.length();
        scalar[j] = !(used[j] && t_length > tiny && d.abs() > tiny && rcp.is_finite() && rcp > 0.0);
        let t = (t * rcp).as_vec3();
        (result[0][j], result[1][j], result[2][j]) = (t.x, t.y, t.z);
        result[3][j] = if d < 0.0 { -1.0 } else { 1.0 };
    }
    for (j, o) in out.iter_mut().enumerate() {
        o.write(Vec4::new(result[0][j], result[1][j], result[2][j], result[3][j]));
    }
    for j in 0..count {
        if scalar[j] {
            out[j].write(finish(sums[j], handedness[j] as f64, normals[j]));
        }
    }
}

/// [`finish_kernel`] compiled for AVX2 (no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn finish_kernel_avx2(sums: &[Sum], handedness: &[i8], normals: &[DVec3], out: &mut [std::mem::MaybeUninit<Vec4>]) {
    finish_kernel(sums, handedness, normals, out)
}

/// Finishes the vertices of `sums` (with their own handedness and unit normals) into `out`,
/// writing every element.
fn finish_vertices(sums: &[Sum], handedness: &[i8], normals: &[DVec3], out: &mut [std::mem::MaybeUninit<Vec4>]) {
    let chunks = sums
        .chunks(LANES)
        .zip(handedness.chunks(LANES))
        .zip(normals.chunks(LANES))
        .zip(out.chunks_mut(LANES));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        for (((s, h), n), o) in chunks {
            // SAFETY: AVX2 was detected at run time.
            unsafe { finish_kernel_avx2(s, h, n, o) };
        }
        return;
    }
    for (((s, h), n), o) in chunks {
        finish_kernel(s, h, n, o);
    }
}

/// Gram-Schmidt against the unit normal, handedness, and the fallbacks of the module doc.
/// `handedness` 0: the vertex is unused (no non-degenerate corner).
fn finish(sum: Sum, handedness: f64, n: DVec3) -> Vec4 {
    let h = if handedness < 0.0 { -1.0 } else { 1.0 };
    if handedness == 0.0 {
        return fallback(n);
    }
    let (sum_t, sum_b) = sum_tb(&sum);
    let t = sum_t - n * n.dot(sum_t);
    let b = sum_b - n * n.dot(sum_b);
    // "Vanishes" relative to what was summed: the sums have magnitude ~ total corner angle.
    let tiny = 1e-9 * (sum_t.length() + sum_b.length());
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

/// MikkTSpace's inputs as relief feeds them: positions scaled by a power of two, unit f32
/// normals, `(u, 1 - v)`.
struct MikkInput {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
}

impl MikkInput {
    fn new(mesh: &Mesh) -> MikkInput {
        // MikkTSpace works in f32 with absolute epsilons, so a mesh near 1e-6 or 1e6 gets
        // slightly different frames than at unit scale. Tangents are invariant under uniform
        // scaling, so feed it the mesh scaled by a power of two (exact in floating point) that
        // brings the largest coordinate near 1; unit-scale meshes are unchanged bit for bit.
        // One parallel pass per attribute (rayon runs short ones on the calling thread).
        const MIN: usize = 16 * 1024;
        let extent = mesh
            .positions
            .par_iter()
            .with_min_len(MIN)
            .map(|p| p.abs().max_element())
            .reduce(|| 0.0f32, f32::max);
        let scale = if extent > 0.0 {
            2f32.powi(-(extent.log2().round() as i32))
        } else {
            1.0
        };
        MikkInput {
            positions: mesh
                .positions
                .par_iter()
                .with_min_len(MIN)
                .map(|p| (*p * scale).to_array())
                .collect(),
            // MikkTSpace projects with `t - dot(n, t) n`, which assumes a unit normal.
            normals: mesh
                .normals
                .par_iter()
                .with_min_len(MIN)
                .map(|v| v.as_dvec3().normalize().as_vec3().to_array())
                .collect(),
            // v' = 1 - v: MikkTSpace's bitangent follows its second uv coordinate, and the
            // convention's B points up the image.
            uvs: mesh
                .uvs
                .par_iter()
                .with_min_len(MIN)
                .map(|uv| [uv.x, 1.0 - uv.y])
                .collect(),
        }
    }
}

/// MikkTSpace per corner through `bevy_mikktspace` itself (the reference implementation): the
/// fallback for the inputs [`mikk::generate`] hands back.
fn mikktspace_bevy(input: &MikkInput, indices: &[u32]) -> Vec<Option<[f32; 4]>> {
    struct Faces<'a> {
        input: &'a MikkInput,
        indices: &'a [u32],
        out: Vec<Option<[f32; 4]>>,
    }
    impl bevy_mikktspace::Geometry for Faces<'_> {
        fn num_faces(&self) -> usize {
            self.indices.len() / 3
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.input.positions[self.indices[face * 3 + vert] as usize]
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            self.input.normals[self.indices[face * 3 + vert] as usize]
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            self.input.uvs[self.indices[face * 3 + vert] as usize]
        }
        fn set_tangent(&mut self, ts: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
            self.out[face * 3 + vert] = ts.map(|t| t.tangent_encoded());
        }
    }
    let mut faces = Faces {
        input,
        indices,
        out: vec![None; indices.len()],
    };
    // The error type has no variants: generation cannot fail.
    let _ = bevy_mikktspace::generate_tangents(&mut faces);
    faces.out
}

/// Runs MikkTSpace on the corners (relief's port, [`mikk`], or `bevy_mikktspace` for the inputs
/// the port hands back; both give the same results) and welds identical results back per vertex.
fn mikktspace(mesh: Mesh) -> TangentOutput {
    let input = MikkInput::new(&mesh);
    // The degenerate count reads only the mesh: it fills the other thread's gaps in the port's
    // serial stages.
    let (generated, degenerate) = rayon::join(
        || {
            mikk::generate(&mikk::Input {
                positions: &input.positions,
                normals: &input.normals,
                uvs: &input.uvs,
                indices: &mesh.indices,
            })
        },
        || degenerate_count(&mesh),
    );
    match generated {
        Some(corners) => weld_corners(mesh, |k| corners.get(k), degenerate),
        None => {
            let corners = mikktspace_bevy(&input, &mesh.indices);
            weld_corners(mesh, |k| corners[k], degenerate)
        }
    }
}

/// MikkTSpace through relief's port alone, or `None` where the port hands the input over to
/// `bevy_mikktspace` (the cases listed in `src/surface/tangent_mikk.rs`): what the tests hold to
/// the reference, knowing which path ran.
#[doc(hidden)]
pub fn mikktspace_port(mesh: &Mesh) -> Result<Option<TangentOutput>, TangentError> {
    validate(mesh)?;
    let input = MikkInput::new(mesh);
    Ok(mikk::generate(&mikk::Input {
        positions: &input.positions,
        normals: &input.normals,
        uvs: &input.uvs,
        indices: &mesh.indices,
    })
    .map(|corners| weld_corners(mesh.clone(), |k| corners.get(k), degenerate_count(mesh))))
}

/// How many of the mesh's triangles are degenerate by relief's rule (Lengyel's, see the module
/// doc): what [`TangentOutput::degenerate_triangles`] reports for either method.
fn degenerate_count(mesh: &Mesh) -> usize {
    let parallel = mesh.indices.len() >= 3 * PARALLEL_MIN_TRIANGLES && rayon::current_num_threads() > 1;
    let is_degenerate = |t: &[u32]| {
        let tri = [t[0], t[1], t[2]].map(|i| i as usize);
        triangle_frame_fast(
            tri.map(|i| mesh.positions[i].as_dvec3()),
            tri.map(|i| mesh.uvs[i].as_dvec2()),
        )
        .is_none()
    };
    if parallel {
        mesh.indices.par_chunks_exact(3).filter(|t| is_degenerate(t)).count()
    } else {
        mesh.indices.chunks_exact(3).filter(|t| is_degenerate(t)).count()
    }
}

/// Per-corner MikkTSpace results (`corner(k)` for corner `k`) welded back per vertex: corners of one vertex with the same
/// result share it, the first distinct result keeps the vertex's index and each further one
/// gets a copy appended after all original vertices (in the order corners meet them).
/// `degenerate_triangles` is the mesh's [`degenerate_count`].
fn weld_corners(
    mesh: Mesh,
    corner: impl Fn(usize) -> Option<[f32; 4]>,
    degenerate_triangles: usize,
) -> TangentOutput {
    let n = mesh.positions.len();
    let parallel = mesh.indices.len() >= 3 * PARALLEL_MIN_TRIANGLES && rayon::current_num_threads() > 1;
    let Mesh {
        mut positions,
        mut normals,
        mut uvs,
        mut indices,
        ..
    } = mesh;
    // The first distinct result at each vertex, and the rare further ones per vertex (output
    // index, tangent) in the order they were met.
    let mut tangents: Vec<Option<Vec4>> = vec![None; n];
    let mut further: std::collections::HashMap<u32, Vec<(u32, Vec4)>> = Default::default();
    let mut copies: Vec<(u32, Vec4)> = Vec::new();
    for (k, index) in indices.iter_mut().enumerate() {
        let v = *index as usize;
        let Some(t) = corner(k) else { continue };
        let t = Vec4::from_array(t);
        match tangents[v] {
            None => tangents[v] = Some(t),
            Some(first) if same_tangent(first, t) => {}
            Some(_) => {
                let list = further.entry(v as u32).or_default();
                if let Some(&(o, _)) = list.iter().find(|(_, s)| same_tangent(*s, t)) {
                    *index = o;
                } else {
                    let o = (n + copies.len()) as u32;
                    copies.push((v as u32, t));
                    list.push((o, t));
                    *index = o;
                }
            }
        }
    }
    let total = n + copies.len();
    let finish_vertex = |t: Option<Vec4>, normal: glam::Vec3| {
        let nd = normal.as_dvec3().normalize();
        match t {
            Some(t) => polish(t.truncate().as_dvec3(), t.w as f64, nd),
            None => fallback(nd),
        }
    };
    // Straight into the output (no intermediate list of pairs: that would be another ~18 MB of
    // fresh pages at 1M triangles).
    let mut out: Vec<Vec4> = Vec::with_capacity(total);
    if parallel {
        tangents
            .par_iter()
            .zip(normals.par_iter())
            .map(|(&t, &normal)| finish_vertex(t, normal))
            .collect_into_vec(&mut out);
    } else {
        out.extend(tangents.iter().zip(&normals).map(|(&t, &normal)| finish_vertex(t, normal)));
    }
    out.extend(copies.iter().map(|&(v, t)| finish_vertex(Some(t), normals[v as usize])));
    let tangents = out;
    let split: Vec<u32> = copies.iter().map(|&(v, _)| v).collect();
    append_copies(&mut positions, &split);
    append_copies(&mut normals, &split);
    append_copies(&mut uvs, &split);
    TangentOutput {
        mesh: Mesh {
            positions,
            normals,
            uvs,
            tangents: Some(tangents),
            indices,
        },
        split_vertices: total - n,
        degenerate_triangles,
    }
}

/// MikkTSpace gives bit-identical results to corners it welded; a tolerance covers corners
/// that differ only by rounding.
fn same_tangent(a: Vec4, b: Vec4) -> bool {
    a.w == b.w && (a.truncate() - b.truncate()).abs().max_element() <= 1e-6
}
