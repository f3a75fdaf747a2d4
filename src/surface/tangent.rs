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
//! - **Speed: f32 where it is safe, f64 where it matters** (figures in docs/tangents.md). The
//!   per-triangle solve runs in f32 over batches of 64 triangles gathered into structure of
//!   arrays, every branch a select, so LLVM vectorises it (8 f32 lanes with AVX2, 16 with
//!   AVX-512, as compiled; built for each and chosen at run time); the sums and the per-vertex
//!   finish stay f64. Every decision is the f64 scalar code's: a triangle within a margin of
//!   a degeneracy or handedness threshold (margins far wider than the f32 error), or whose T
//!   is ill-conditioned (T's condition number above `F32_MAX_CONDITION` from the better of
//!   two corners), or with edges outside 1e-6..1e6, is redone by the f64 scalar code. The
//!   corner angles are `atan2(|Q1 x Q2|, e1 . e2)` (within 2.7e-7 absolute, slivers included).
//!   A vertex whose sum could amplify the f32 error (total corner angle above
//!   `MAX_AMPLIFICATION` times its projected T, or a handedness test near its threshold) is
//!   redone from f64 contributions in index-buffer order, so it gets the scalar code's bits.
//!   This bound on the kept f32 results is measured, not proven: over every test mesh (the
//!   built-ins, 16 displaced grids, the Khronos models, 2000 random hard cases and 40k-triangle
//!   joins of them) they are within 3.7e-7 of the all-f64 path (`lengyel_scalar`), where the
//!   issue allows 1e-6. The error grows with the amplification: with a limit of 2 it reached
//!   6.9e-7, with 3 (and a condition limit of 4) 1.8e-6, so the limit is 1.5.
//!   The finish computes its square roots and divisions as an f32 guess refined by one Newton
//!   step in f64 (2e-14 relative). The triangle pass runs in parallel (rayon) with each
//!   vertex's sum made in index-buffer order, so the result is the same bits on any number of
//!   threads (see `lengyel`). The groups of vertices several chunks touch are completed by the
//!   task of the last of their chunks to end, and [`ensure_tangents`] checks the vertices
//!   piece by piece in the pass instead of in a pass of their own (those checks are compiled
//!   for AVX2 too). A chunk sums its own vertices in its thread's buffer, which stays in
//!   cache from chunk to chunk. The output, the mesh copy and the pipeline's per-vertex sums
//!   are asked for transparent huge pages (`surface/huge.rs`): where the allocator hands out
//!   fresh memory, 4 KiB first-touch faults cost more than the maths. [`ensure_tangents`]
//!   with a method extends the mesh it is given instead of copying it.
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
use std::mem::MaybeUninit;
use thiserror::Error;

use super::huge;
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
#[derive(Clone, Debug, Error, PartialEq)]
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
    if method == TangentMethod::Lengyel {
        // The indices copied and checked here; the vertex arrays checked and copied by the
        // pass, piece by piece as it finishes them.
        if let Some((indices, ranges)) = copy_indices(mesh) {
            return lengyel(
                Input::Borrowed(mesh, indices),
                batch,
                &ranges,
                Some(&Default::default()),
            );
        }
    } else if let Some((copy, ranges)) = clone_validated(mesh) {
        return generate_validated(copy, method, &ranges);
    }
    // A check failed: `validate` finds and reports it. (It runs the same checks, so it does not
    // accept what a piece check refused; were it to, the mesh is copied plainly.)
    let ranges = validate(mesh)?;
    generate_validated(without_tangents(mesh), method, &ranges)
}

/// A plain copy of `mesh` less its tangents (the generators replace them).
fn without_tangents(mesh: &Mesh) -> Mesh {
    Mesh {
        tangents: None,
        ..mesh.clone()
    }
}

/// `mesh.clone()` less its tangents (the generators replace them), validated: each array
/// checked piece by piece as it is copied (in parallel when the mesh is large, into huge
/// pages), so the mesh is read from memory once, not twice; a 1M-triangle grid is about 30 MB.
/// The copy and the chunks' index ranges (as [`validate`] returns them), or `None` when a check
/// fails (then [`validate`] finds and reports the failure).
fn clone_validated(mesh: &Mesh) -> Option<(Mesh, Vec<(u32, u32)>)> {
    let (indices, ranges) = copy_indices(mesh)?;
    let (parallel, stream) = (parallel_checks(mesh), streamed(mesh));
    let (positions, p) = huge::copy_checked(&mesh.positions, parallel, stream, VERTEX_RUN, finite_positions);
    let (normals, m) = huge::copy_checked(&mesh.normals, parallel, stream, VERTEX_RUN, usable_normals);
    let (uvs, u) = huge::copy_checked(&mesh.uvs, parallel, stream, VERTEX_RUN, finite_uvs);
    let ok = p.into_iter().chain(m).chain(u).all(|ok| ok);
    ok.then_some((
        Mesh {
            positions,
            normals,
            uvs,
            tangents: None,
            indices,
        },
        ranges,
    ))
}

/// The lowest and highest index of each chunk of [`CHUNK_TRIANGLES`] triangles.
type ChunkRanges = Vec<(u32, u32)>;

/// The checks of [`validate_indices`] made while the indices are copied (as in
/// [`clone_validated`]): the copy and the chunks' index ranges, or `None` when a check fails.
fn copy_indices(mesh: &Mesh) -> Option<(Vec<u32>, ChunkRanges)> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.uvs.len() != n || !mesh.indices.len().is_multiple_of(3) {
        return None;
    }
    let (parallel, stream) = (parallel_checks(mesh), streamed(mesh));
    // The index ranges per sixteenth of a chunk, folded into the chunks' below.
    const PIECES: usize = 16;
    let (indices, pieces) = huge::copy_checked(
        &mesh.indices,
        parallel,
        stream,
        3 * CHUNK_TRIANGLES / PIECES,
        index_range,
    );
    let ranges: Vec<(u32, u32)> = pieces
        .chunks(PIECES)
        .map(|p| p.iter().fold((u32::MAX, 0), |(lo, hi), &(l, h)| (lo.min(l), hi.max(h))))
        .collect();
    (!ranges.iter().any(|&(_, hi)| hi as usize >= n)).then_some((indices, ranges))
}

/// Whether the mesh is large enough for [`validate`] and the copies to run in parallel.
fn parallel_checks(mesh: &Mesh) -> bool {
    (mesh.indices.len() >= 3 * PARALLEL_MIN_TRIANGLES || mesh.positions.len() >= 64 * 1024)
        && rayon::current_num_threads() > 1
}

/// Whether the mesh's copy is large enough to be streamed past the caches
/// ([`huge::STREAM_BYTES`]).
fn streamed(mesh: &Mesh) -> bool {
    let bytes = std::mem::size_of_val(&mesh.positions[..])
        + std::mem::size_of_val(&mesh.normals[..])
        + std::mem::size_of_val(&mesh.uvs[..])
        + std::mem::size_of_val(&mesh.indices[..]);
    bytes >= huge::STREAM_BYTES
}

/// Vertices per run of [`validate`]'s vertex checks.
const VERTEX_RUN: usize = 4096;

/// The lowest and highest index of `tris` (`(u32::MAX, 0)` when empty); branch-free. Compiled
/// for AVX2 where the CPU has it, like [`vertices_ok`]: x86-64's baseline (SSE2) has no
/// unsigned 32-bit min or max, and its emulation took 4.5 instructions per index (AVX2: under
/// 0.5).
fn index_range(tris: &[u32]) -> (u32, u32) {
    #[cfg(target_arch = "x86_64")]
    if simd() != Simd::Portable {
        // SAFETY: `simd` found AVX2.
        return unsafe { index_range_avx2(tris) };
    }
    index_range_body(tris)
}

/// [`index_range`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn index_range_avx2(tris: &[u32]) -> (u32, u32) {
    index_range_body(tris)
}

/// The body of [`index_range`].
#[inline(always)]
fn index_range_body(tris: &[u32]) -> (u32, u32) {
    tris.iter()
        .fold((u32::MAX, 0u32), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

/// All of the positions are finite. This and the two below are folds with `&`, which
/// vectorise, for the valid case; [`validate`] then locates a failure.
#[inline(always)]
fn finite_positions(p: &[glam::Vec3]) -> bool {
    all_finite(bytemuck::cast_slice(p))
}

/// All of the uvs are finite.
#[inline(always)]
fn finite_uvs(u: &[glam::Vec2]) -> bool {
    all_finite(bytemuck::cast_slice(u))
}

/// Every float is finite (branch-free). The attributes' floats are tested as one flat array
/// (`bytemuck::cast_slice`), whole vectors of floats at a time: as vertices, a 12-byte stride,
/// they took 11 instructions per vertex with AVX2.
#[inline(always)]
fn all_finite(f: &[f32]) -> bool {
    f.iter().fold(true, |a, x| a & x.is_finite())
}

/// All of the normals are finite and non-zero.
#[inline(always)]
fn usable_normals(m: &[glam::Vec3]) -> bool {
    all_finite(bytemuck::cast_slice(m))
        & m.iter()
            .fold(true, |a, m| a & ((m.x != 0.0) | (m.y != 0.0) | (m.z != 0.0)))
}

/// [`generate_tangents`] on a mesh [`validate`] accepted, taken by value.
fn generate_validated(mesh: Mesh, method: TangentMethod, ranges: &[(u32, u32)]) -> Result<TangentOutput, TangentError> {
    match method {
        TangentMethod::Lengyel => lengyel(Input::Owned(mesh), batch, ranges, None),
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
        (Some(TangentMethod::Lengyel), _) => {
            // The vertex checks run inside the pass, on data it reads anyway.
            let ranges = validate_indices(&mesh)?;
            lengyel(Input::Owned(mesh), batch, &ranges, Some(&Default::default()))
        }
        (method, _) => {
            let ranges = validate(&mesh)?;
            generate_validated(mesh, method.unwrap_or(TangentMethod::MikkTSpace), &ranges)
        }
    }
}

/// Input checks shared by both methods: counts, index range, finiteness, non-zero normals.
/// Returns the index range (lowest, highest) of each chunk of [`CHUNK_TRIANGLES`] triangles,
/// found by the index check's pass and used by Lengyel's [`bands`].
fn validate(mesh: &Mesh) -> Result<Vec<(u32, u32)>, TangentError> {
    let ranges = validate_indices(mesh)?;
    check_vertices(mesh)?;
    Ok(ranges)
}

/// The checks of [`validate`] on the counts and indices, returning its ranges. Lengyel's pass
/// makes the vertex checks itself ([`Pieces`]).
fn validate_indices(mesh: &Mesh) -> Result<Vec<(u32, u32)>, TangentError> {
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
    let parallel = parallel_checks(mesh);
    let ranges: Vec<(u32, u32)> = if parallel {
        mesh.indices.par_chunks(3 * CHUNK_TRIANGLES).map(index_range).collect()
    } else {
        mesh.indices.chunks(3 * CHUNK_TRIANGLES).map(index_range).collect()
    };
    let max_index = ranges.iter().fold(0u32, |m, &(_, hi)| m.max(hi));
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
    Ok(ranges)
}

/// The checks of [`validate`] on the vertices: finite positions, normals and uvs, non-zero
/// normals; the first vertex that fails is named.
fn check_vertices(mesh: &Mesh) -> Result<(), TangentError> {
    let (n, parallel) = (mesh.positions.len(), parallel_checks(mesh));
    // Branch-free over runs of vertices, stopping at the first bad run; the bad vertex is then
    // located below.
    let ok = |k: usize| vertices_ok(mesh, k * VERTEX_RUN..((k + 1) * VERTEX_RUN).min(n));
    let runs = n.div_ceil(VERTEX_RUN);
    let all_ok = if parallel {
        (0..runs).into_par_iter().with_min_len(4).all(ok)
    } else {
        (0..runs).all(ok)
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

/// The vertices `r` pass [`check_vertices`]' tests (branch-free, for the valid case); compiled
/// for AVX2 where the CPU has it (8 floats per instruction against SSE2's 4).
fn vertices_ok(mesh: &Mesh, r: std::ops::Range<usize>) -> bool {
    #[cfg(target_arch = "x86_64")]
    if simd() != Simd::Portable {
        // SAFETY: `simd` found AVX2.
        return unsafe { vertices_ok_avx2(mesh, r) };
    }
    vertices_ok_body(mesh, r)
}

/// [`vertices_ok`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertices_ok_avx2(mesh: &Mesh, r: std::ops::Range<usize>) -> bool {
    vertices_ok_body(mesh, r)
}

/// The body of [`vertices_ok`].
#[inline(always)]
fn vertices_ok_body(mesh: &Mesh, r: std::ops::Range<usize>) -> bool {
    finite_positions(&mesh.positions[r.clone()]) & finite_uvs(&mesh.uvs[r.clone()]) & usable_normals(&mesh.normals[r])
}

/// What Lengyel's pass does with each piece of vertices it finishes, besides finishing it, while
/// the piece's data is in cache: [`check_vertices`]' test (when `bad` is given: a failure sets
/// it, and the pass then has [`check_vertices`] name the vertex), and the copy of its
/// positions, normals and uvs into the output mesh (when `copy` is given).
#[derive(Clone, Copy)]
struct Pieces<'a> {
    bad: Option<&'a std::sync::atomic::AtomicBool>,
    copy: Option<Copies>,
}

/// The output mesh's vertex arrays (uninitialised, room for every vertex) that [`Pieces`]
/// copies into, streamed past the caches when `stream` ([`streamed`]).
#[derive(Clone, Copy)]
struct Copies {
    positions: *mut MaybeUninit<glam::Vec3>,
    normals: *mut MaybeUninit<glam::Vec3>,
    uvs: *mut MaybeUninit<glam::Vec2>,
    stream: bool,
}
// SAFETY: only dereferenced by `Pieces::done`, whose callers give each thread disjoint pieces.
unsafe impl Send for Copies {}
unsafe impl Sync for Copies {}

impl Pieces<'_> {
    /// Checks and copies the vertices `r` of `mesh`.
    ///
    /// # Safety
    /// `r` lies inside `mesh` (and so inside the arrays of `copy`), and no other thread works on
    /// the same vertices.
    unsafe fn done(self, mesh: &Mesh, r: std::ops::Range<usize>) {
        if let Some(bad) = self.bad
            && !vertices_ok(mesh, r.clone())
        {
            bad.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some(c) = self.copy {
            /// `src` into the `src.len()` places at `dst`.
            ///
            /// # Safety
            /// As `done`'s.
            unsafe fn one<T: Copy>(dst: *mut MaybeUninit<T>, src: &[T], stream: bool) {
                // SAFETY: the caller's contract.
                huge::copy_piece(unsafe { std::slice::from_raw_parts_mut(dst, src.len()) }, src, stream);
            }
            // SAFETY: the contract.
            unsafe {
                one(c.positions.add(r.start), &mesh.positions[r.clone()], c.stream);
                one(c.normals.add(r.start), &mesh.normals[r.clone()], c.stream);
                one(c.uvs.add(r.start), &mesh.uvs[r], c.stream);
            }
        }
    }
}

/// Where Lengyel's pass reads the mesh, and what it returns.
enum Input<'a> {
    /// A mesh the call owns ([`ensure_tangents`]): extended in place.
    Owned(Mesh),
    /// A borrowed mesh ([`generate_tangents`]) and a copy of its indices: the pass reads the
    /// mesh and copies its vertex arrays into the output piece by piece ([`Pieces`]).
    Borrowed(&'a Mesh, Vec<u32>),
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
/// (`[3..6]`), and the sum of the weights (`[6]`, see [`amplifies`]). A plain array so that
/// the sums can be left uninitialised and written by each vertex's first corner
/// ([`add_corner`]). Whether a vertex's sum was used is its handedness being set (non-zero).
type Sum = [f64; 7];

/// What one corner adds to its vertex's [`Sum`]: T and B times the corner's angle, and the
/// angle. Shared by the scatter and [`redo_in_f64`], so a redone vertex sums the same bits.
#[inline(always)]
fn weighted(t: DVec3, b: DVec3, angle: f64) -> Sum {
    // Component by component, as `DVec3 += DVec3 * f64` does.
    let (tw, bw) = (t * angle, b * angle);
    [tw.x, tw.y, tw.z, bw.x, bw.y, bw.z, angle]
}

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

/// `z R(z)`, with `R(z)` a degree-10 polynomial fit of `(asin(sqrt z) - sqrt z) / sqrt z^3`
/// on `[0, 1/4]` (Chebyshev interpolation in 50-digit arithmetic, mpmath `chebyfit`; its
/// contribution to `asin` is within 5e-16 of the true value there, coefficients rounded to f64
/// included). A polynomial instead of fdlibm's rational `p / q` (`e_acos.c`): no division, the
/// costliest operation of a vectorised kernel (the MikkTSpace port's corner angles use it).
/// Shared by [`acos`] and [`acos_select`].
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn asin_tail(z: f64) -> f64 {
    const C: [f64; 11] = [
        0.027871289137110143,
        -0.006822043980671263,
        0.015445133336819308,
        0.0102896411236249,
        0.014140941807431192,
        0.017337192543712077,
        0.022373010066676288,
        0.030381917485400308,
        0.044642857578717755,
        0.07499999999726302,
        0.1666666666666695,
    ];
    let mut p = C[0];
    for c in &C[1..] {
        p = p * z + c;
    }
    z * p
}

/// `acos` in f64 within about 2e-15 of libm's (tested): `asin` around 0 through [`asin_tail`]
/// and the half-angle identity beyond 0.5, as in fdlibm's `e_acos.c` (Sun Microsystems, 1993),
/// without its extra-precision terms, which the Lengyel weights (1e-6 tolerated) do not need.
#[inline(always)]
fn acos(x: f64) -> f64 {
    const PI: f64 = std::f64::consts::PI;
    if x <= -1.0 {
        return PI;
    }
    if x >= 1.0 {
        return 0.0;
    }
    if x.abs() < 0.5 {
        return std::f64::consts::FRAC_PI_2 - (x + x * asin_tail(x * x));
    }
    // (1 + x) for x < 0 and (1 - x) for x > 0 are both 1 - |x|, exactly.
    let z = (1.0 - x.abs()) * 0.5;
    let s = z.sqrt();
    let half = 2.0 * (s + s * asin_tail(z));
    if x < 0.0 { PI - half } else { half }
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

/// The OR of lanes `8 eight..8 eight + 8` of `flags`: rare flags tested eight lanes at a time
/// (a loop testing lane by lane cost the kernels 5-13% of their instructions).
#[inline(always)]
fn eight_lanes<T: Copy + std::ops::BitOr<Output = T>>(flags: &[T; LANES], eight: usize) -> T {
    flags[8 * eight..8 * eight + 8]
        .iter()
        .fold(flags[8 * eight], |f, &x| f | x)
}

/// Bit of [`Batch::flags`] marking a degenerate triangle (bits 0-2: corner `c` is mirrored,
/// i.e. its handedness is -1).
const DEGENERATE: u32 = 8;
/// Bit of [`Batch::flags`] the kernel sets on a triangle the f64 scalar code must redo (it is
/// gone once redone).
const REDO: u32 = 16;

/// The contributions of up to [`LANES`] consecutive triangles, as structure of arrays so that
/// the kernel computing them vectorises across triangles.
#[derive(Clone)]
struct Batch {
    t: [[f64; LANES]; 3],
    b: [[f64; LANES]; 3],
    angles: [[f64; LANES]; 3],
    /// One 32-bit word per lane, as wide as the kernel's f32 lanes: bytes would cost the
    /// kernel packing instructions.
    flags: [u32; LANES],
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

/// [`acos`] with the branches turned into selects (both formulas evaluated, one kept), so that
/// a loop of it vectorises; bit for bit [`acos`].
#[inline(always)]
fn acos_select(x: f64) -> f64 {
    const PI: f64 = std::f64::consts::PI;
    let small = x.abs() < 0.5;
    let z = if small { x * x } else { (1.0 - x.abs()) * 0.5 };
    let tail = asin_tail(z);
    let s = z.sqrt();
    let near_zero = std::f64::consts::FRAC_PI_2 - (x + x * tail);
    let half = 2.0 * (s + s * tail);
    let a = if small {
        near_zero
    } else if x < 0.0 {
        PI - half
    } else {
        half
    };
    if x <= -1.0 {
        PI
    } else if x >= 1.0 {
        0.0
    } else {
        a
    }
}

/// `atan2(y, x)` for `y >= 0` and `max(y, |x|) > 0`, in f32: `atan` of the ratio of the smaller
/// to the larger on `[0, 1]` from a degree-8 polynomial in its square (Chebyshev fit of
/// `atan(sqrt s) / sqrt s` on `[0, 1]` in 40-digit arithmetic, mpmath `chebyfit`, within 1.8e-8
/// of it), then the octant. Branch-free, so a loop of it vectorises; within 2.7e-7 absolute of
/// the f64 `atan2` (measured in the unit tests).
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn atan2_pos(y: f32, x: f32) -> f32 {
    const C: [f32; 9] = [
        0.002766283501762026,
        -0.01573124912218365,
        0.04213762358919304,
        -0.07456854826004547,
        0.10618370636953849,
        -0.14197797794085124,
        0.19991872029109073,
        -0.33333036709286273,
        0.9999999817886557,
    ];
    let ax = x.abs();
    let (lo, hi) = (y.min(ax), y.max(ax));
    let z = lo / hi;
    let s = z * z;
    let mut p = C[0];
    for c in &C[1..] {
        p = p * s + c;
    }
    let a = z * p;
    let a = if y > ax { std::f32::consts::FRAC_PI_2 - a } else { a };
    if x < 0.0 { std::f32::consts::PI - a } else { a }
}

/// Squared lengths (of edges and uv edges) the f32 kernel takes: `[2^-40, 2^40]`, lengths from
/// about 1e-6 to 1e6, so that products of two stay normal f32 with the degeneracy threshold's
/// `1e-12` applied. Triangles outside are redone in f64.
const F32_MIN_SQUARED: f32 = 1.0 / (1u64 << 40) as f32;
const F32_MAX_SQUARED: f32 = (1u64 << 40) as f32;
/// The largest condition number `(|t2| |Q1| + |t1| |Q2|) / |t2 Q1 - t1 Q2|` of T (B may have 16
/// times it) a triangle may have for the f32 kernel; with [`MAX_AMPLIFICATION`] it bounds how
/// far the kept f32 results can be from the f64 ones (see the module doc).
const F32_MAX_CONDITION: f32 = 2.0;

/// Gathers the corners of the 8 triangles `tris` into lanes `j..j + 8` of `g`, transposed in
/// registers: a vertex's position (and normal) is one 16-byte load whose fourth float is the
/// next vertex's and is dropped, its uv one 8-byte load. Against a scalar load and store per
/// float this is a third of the memory operations.
///
/// # Safety
/// AVX2 is available; `tris` holds 24 indices `v` with `v + 1 < positions.len()`,
/// `v + 1 < normals.len()` and `v < uvs.len()`; `j + 8 <= LANES`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gather8(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    normals: &[glam::Vec3],
    tris: &[u32; 24],
    g: *mut Gathered,
    j: usize,
) {
    use std::arch::x86_64::*;
    use std::ptr::addr_of_mut;
    // Rows `x y z _` of 8 vertices (lanes 0-3 in the low halves, 4-7 in the high) into the
    // columns x, y and z: two unpacks make `x0 x1 y0 y1` and `x2 x3 y2 y3`, a shuffle joins them.
    let xyz = |base: *const f32, c: usize| -> [__m256; 3] {
        // SAFETY (all loads): `v + 1 < len`, so the 16 bytes at `base + 3 v` lie in the slice.
        let row = |k: usize| unsafe { _mm_loadu_ps(base.add(3 * tris[3 * k + c] as usize)) };
        let pair = |lo: usize| _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(lo)), row(lo + 4));
        let (a0, a1, a2, a3) = (pair(0), pair(1), pair(2), pair(3));
        let (t0, t1) = (_mm256_unpacklo_ps(a0, a1), _mm256_unpacklo_ps(a2, a3));
        let (t2, t3) = (_mm256_unpackhi_ps(a0, a1), _mm256_unpackhi_ps(a2, a3));
        [
            _mm256_shuffle_ps::<0x44>(t0, t1),
            _mm256_shuffle_ps::<0xEE>(t0, t1),
            _mm256_shuffle_ps::<0x44>(t2, t3),
        ]
    };
    let (pb, nb, ub) = (
        positions.as_ptr() as *const f32,
        normals.as_ptr() as *const f32,
        uvs.as_ptr() as *const f32,
    );
    for c in 0..3 {
        // uvs `u v` of vertices k and k + 1 as one 128-bit value, then u and v apart.
        let uv = |k: usize| unsafe { std::ptr::read_unaligned(ub.add(2 * tris[3 * k + c] as usize) as *const i64) };
        let quad = |k: usize| _mm_castsi128_ps(_mm_set_epi64x(uv(k + 1), uv(k)));
        let a = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(quad(0)), quad(4));
        let b = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(quad(2)), quad(6));
        let (p, n) = (xyz(pb, c), xyz(nb, c));
        let w = [_mm256_shuffle_ps::<0x88>(a, b), _mm256_shuffle_ps::<0xDD>(a, b)];
        // SAFETY: `j + 8 <= LANES`; the stores go to plain f32 places of `g` (no reference).
        unsafe {
            for k in 0..3 {
                _mm256_storeu_ps((addr_of_mut!((*g).p[c][k]) as *mut f32).add(j), p[k]);
                _mm256_storeu_ps((addr_of_mut!((*g).n[c][k]) as *mut f32).add(j), n[k]);
            }
            for (k, w) in w.into_iter().enumerate() {
                _mm256_storeu_ps((addr_of_mut!((*g).w[c][k]) as *mut f32).add(j), w);
            }
        }
    }
}

/// The corners of one batch's triangles, `[corner][axis][lane]`, as [`batch_kernel`] reads them.
struct Gathered {
    p: [[[f32; LANES]; 3]; 3],
    w: [[[f32; LANES]; 2]; 3],
    n: [[[f32; LANES]; 3]; 3],
}

/// The batched per-triangle solve, in f32 (8 lanes with AVX2, 16 with AVX-512, see
/// [`batch`]), every branch a select so LLVM vectorises it, over [`LANES`] triangles at a
/// time, its results widened into the f64 [`Batch`]. It gives [`triangle_contribution`]'s
/// T, B and corner angles to a few f32 ulps where that is certain, and every decision exactly:
/// - a triangle is degenerate (or not) when its f32 sines are outside `[1/3, 3]` times the
///   threshold, whose error (below 0.42 of the threshold: 7 ulps of `|Q1| |Q2|` against
///   the threshold's 16.8) cannot move them across it;
/// - a corner's handedness when `|(T x B) . N| > 1e-4`, far above its f32 error (~3e-6);
/// - the angles as `atan2(|Q1 x Q2|, e1 . e2)`, within a few 1e-7 absolute even for slivers
///   (acos of a dot product would lose `1 / sin` of them);
/// - T and B from whichever of corners 0 and 1 cancels less, kept where T's condition number
///   is at most [`F32_MAX_CONDITION`] (B's 16 times that).
///
/// Every other triangle (lengths outside [`F32_MIN_SQUARED`]..[`F32_MAX_SQUARED`], within the
/// margins of a threshold, or ill-conditioned) is redone by the f64 scalar path. The vertices
/// whose sums could amplify the f32 error (see [`finish_kernel`]) are redone in f64 afterwards.
/// `tris` holds at most [`LANES`] triangles; lanes past them are left degenerate.
/// With `AVX2` (set only by the AVX2 and AVX-512 builds) whole groups of 8 triangles are
/// gathered by [`gather8`] where their indices are in bounds for it; the rest one by one.
#[inline(always)]
fn batch_kernel<const AVX2: bool>(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    normals: &[glam::Vec3],
    tris: &[u32],
    out: &mut Batch,
) {
    use glam::Vec3;
    let count = tris.len() / 3;
    debug_assert!(count <= LANES);
    // The corners gathered, [corner][axis][lane]. Not zeroed first (6 KiB per batch, a memset
    // that cost more than the validation): each lane is written once, unused lanes with zeros.
    let mut gathered = MaybeUninit::<Gathered>::uninit();
    let g = gathered.as_mut_ptr();
    // Whole groups of 8 triangles by the AVX2 gather where every corner has a vertex after it
    // (its 16-byte loads read one float past a position or normal), the rest one by one.
    let mut vectored = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        let last = tris.iter().fold(0u32, |m, &v| m.max(v)) as usize;
        if last + 1 < positions.len().min(normals.len()) && last < uvs.len() {
            vectored = count / 8 * 8;
            for j in (0..vectored).step_by(8) {
                // SAFETY: `simd` found AVX2 (the only callers with `AVX2` are the AVX2 and
                // AVX-512 builds); every index is below `last`, checked against the lengths.
                let group = tris[3 * j..3 * j + 24].try_into().expect("24 indices");
                unsafe { gather8(positions, uvs, normals, group, g, j) };
            }
        }
    }
    for (j, tri) in tris.chunks_exact(3).enumerate().skip(vectored) {
        for c in 0..3 {
            let v = tri[c] as usize;
            let (pos, uv, n) = (positions[v], uvs[v], normals[v]);
            // SAFETY: writes of plain `f32` places inside `gathered` (no reference to
            // uninitialised memory is made).
            unsafe {
                ((*g).p[c][0][j], (*g).p[c][1][j], (*g).p[c][2][j]) = (pos.x, pos.y, pos.z);
                ((*g).w[c][0][j], (*g).w[c][1][j]) = (uv.x, uv.y);
                ((*g).n[c][0][j], (*g).n[c][1][j], (*g).n[c][2][j]) = (n.x, n.y, n.z);
            }
        }
    }
    for j in count..LANES {
        for c in 0..3 {
            // SAFETY: as above.
            unsafe {
                ((*g).p[c][0][j], (*g).p[c][1][j], (*g).p[c][2][j]) = (0.0, 0.0, 0.0);
                ((*g).w[c][0][j], (*g).w[c][1][j]) = (0.0, 0.0);
                ((*g).n[c][0][j], (*g).n[c][1][j], (*g).n[c][2][j]) = (0.0, 0.0, 0.0);
            }
        }
    }
    // SAFETY: every element of every lane was written by one of the two loops.
    let Gathered { p, w, n: nrm } = unsafe { gathered.assume_init_ref() };
    // The results in f32 first, widened into `out` by a loop of their own: with f64 in this
    // loop LLVM sizes its vectors by the f64 (4 lanes in 256 bits), which halves the AVX2
    // build's width (it ran 4 f32 lanes in 128-bit registers; AVX-512 ran 8).
    let mut tb = MaybeUninit::<[[[f32; LANES]; 3]; 3]>::uninit();
    let tbp = tb.as_mut_ptr();
    let eps2 = (DEGENERATE_SINE * DEGENERATE_SINE) as f32;
    let in_range = |x: f32| (F32_MIN_SQUARED..=F32_MAX_SQUARED).contains(&x);
    for j in 0..LANES {
        let corner = |c: usize| Vec3::new(p[c][0][j], p[c][1][j], p[c][2][j]);
        let (p0, p1, p2) = (corner(0), corner(1), corner(2));
        let (q1, q2, q12) = (p1 - p0, p2 - p0, p2 - p1);
        let (l1s, l2s, l12s) = (q1.length_squared(), q2.length_squared(), q12.length_squared());
        let cross = q1.cross(q2);
        let c2 = cross.length_squared();
        let sin2 = c2 / (l1s * l2s);
        let uv = |c: usize, k: usize| w[c][k][j];
        let (s1, t1) = (uv(1, 0) - uv(0, 0), -(uv(1, 1) - uv(0, 1)));
        let (s2, t2) = (uv(2, 0) - uv(0, 0), -(uv(2, 1) - uv(0, 1)));
        let det = s1 * t2 - s2 * t1;
        let (u1s, u2s) = (s1 * s1 + t1 * t1, s2 * s2 + t2 * t2);
        let sin2_uv = det * det / (u1s * u2s);
        let ranged = in_range(l1s) && in_range(l2s) && in_range(l12s) && in_range(u1s) && in_range(u2s);
        let (pos_degenerate, pos_ok) = (sin2 < eps2 / 9.0, sin2 > 9.0 * eps2);
        let (uv_degenerate, uv_ok) = (sin2_uv < eps2 / 9.0, sin2_uv > 9.0 * eps2);
        // T = r (t2 Q1 - t1 Q2) and B = r (s1 Q2 - s2 Q1) with r = 1 / det, normalised: the
        // normalised raw vectors times sign(det). The raw vectors are the same from corner 1's
        // edges (`t12 Q1 - t1 Q12`, `s1 Q12 - s12 Q1`, with `(s12, t12) = uv2 - uv1` taken from
        // the uvs directly); each is taken from the corner where it cancels less. On a steep
        // grid the edges from one corner nearly cancel in T or B, and from the other not.
        let (s12, t12) = (uv(2, 0) - uv(1, 0), -(uv(2, 1) - uv(1, 1)));
        let (l1, l2, l12) = (l1s.sqrt(), l2s.sqrt(), l12s.sqrt());
        let pick = |a: Vec3, a_bound: f32, b: Vec3, b_bound: f32| {
            let (al, bl) = (a.length(), b.length());
            // Condition numbers a_bound / al and b_bound / bl, compared without dividing.
            if a_bound * bl <= b_bound * al {
                (a, al, a_bound)
            } else {
                (b, bl, b_bound)
            }
        };
        let (tr, tl, t_bound) = pick(
            q1 * t2 - q2 * t1,
            t2.abs() * l1 + t1.abs() * l2,
            q1 * t12 - q12 * t1,
            t12.abs() * l1 + t1.abs() * l12,
        );
        let (br, bl, b_bound) = pick(
            q2 * s1 - q1 * s2,
            s1.abs() * l2 + s2.abs() * l1,
            q12 * s1 - q1 * s12,
            s1.abs() * l12 + s12.abs() * l1,
        );
        // T's error enters the tangent; B's only the handedness tests, whose margins are far
        // wider than its error even at 16 times T's condition.
        let conditioned = t_bound <= F32_MAX_CONDITION * tl && b_bound <= 16.0 * F32_MAX_CONDITION * bl;
        let sign = if det < 0.0 { -1.0 } else { 1.0 };
        let (t, b) = (tr * (sign / tl), br * (sign / bl));
        let y = c2.sqrt();
        let a0 = atan2_pos(y, q1.dot(q2));
        let a1 = atan2_pos(y, -q1.dot(q12));
        let a_2 = (std::f32::consts::PI - a0 - a1).max(0.0);
        let txb = t.cross(b);
        let mut flags = 0u32;
        let mut certain = true;
        for (c, m) in nrm.iter().enumerate() {
            let m = Vec3::new(m[0][j], m[1][j], m[2][j]);
            let d = txb.dot(m);
            certain &= d * d > 1e-8 * m.length_squared();
            flags |= ((d < 0.0) as u32) << c;
        }
        let ok = ranged && pos_ok && uv_ok;
        flags |= (!ok as u32) * DEGENERATE;
        // Decided exactly here: degenerate for certain, or non-degenerate, well-conditioned and
        // every handedness certain. The rest goes to the f64 scalar path.
        let decided = ranged && (pos_degenerate || (pos_ok && (uv_degenerate || (uv_ok && conditioned && certain))));
        flags |= (!decided as u32) * REDO;
        // SAFETY: writes of plain `f32` places inside `tb`; every lane of every row is written.
        unsafe {
            ((*tbp)[0][0][j], (*tbp)[0][1][j], (*tbp)[0][2][j]) = (t.x, t.y, t.z);
            ((*tbp)[1][0][j], (*tbp)[1][1][j], (*tbp)[1][2][j]) = (b.x, b.y, b.z);
            ((*tbp)[2][0][j], (*tbp)[2][1][j], (*tbp)[2][2][j]) = (a0, a1, a_2);
        }
        out.flags[j] = flags;
    }
    // SAFETY: the loop above wrote every lane.
    let [tf, bf, af] = unsafe { tb.assume_init_ref() };
    for j in 0..LANES {
        for k in 0..3 {
            (out.t[k][j], out.b[k][j], out.angles[k][j]) = (tf[k][j] as f64, bf[k][j] as f64, af[k][j] as f64);
        }
    }
    // Redone triangles are rare (the zeroed lanes past `count` are not triangles: skipped).
    for eight in 0..count.div_ceil(8) {
        if eight_lanes(&out.flags, eight) & REDO == 0 {
            continue;
        }
        for j in 8 * eight..(8 * eight + 8).min(count) {
            if out.flags[j] & REDO != 0 {
                scalar_lane(positions, uvs, normals, &tris[3 * j..3 * j + 3], out, j);
            }
        }
    }
    for j in count..LANES {
        out.flags[j] = DEGENERATE;
    }
}

/// The widest vector extension both generators' kernels are compiled for that this CPU has
/// (detected at run time; `std` caches the answer).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Simd {
    /// AVX-512 F, DQ, VL and BW, with AVX2.
    Avx512,
    /// AVX2.
    Avx2,
    /// Neither (or not x86-64): the portable build of each kernel.
    Portable,
}

/// See [`Simd`].
pub(super) fn simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx2") {
            return if has!("avx512f") && has!("avx512dq") && has!("avx512vl") && has!("avx512bw") {
                Simd::Avx512
            } else {
                Simd::Avx2
            };
        }
    }
    Simd::Portable
}

/// [`batch_kernel`] compiled for AVX2 (wider vectors, no FMA: the portable build's results).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn batch_kernel_avx2(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    normals: &[glam::Vec3],
    tris: &[u32],
    out: &mut Batch,
) {
    batch_kernel::<true>(positions, uvs, normals, tris, out)
}

/// [`batch_kernel`] compiled for AVX-512 (FMA is enabled but Rust never contracts
/// `a * b + c` into it, so the results are the portable build's).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw")]
fn batch_kernel_avx512(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    normals: &[glam::Vec3],
    tris: &[u32],
    out: &mut Batch,
) {
    batch_kernel::<true>(positions, uvs, normals, tris, out)
}

/// Computes the batches of the triangles `tris` (a whole number of triangles, `LANES` per batch).
fn batch(positions: &[glam::Vec3], uvs: &[glam::Vec2], normals: &[glam::Vec3], tris: &[u32], out: &mut [Batch]) {
    type One = fn(&[glam::Vec3], &[glam::Vec2], &[glam::Vec3], &[u32], &mut Batch);
    let kernel: One = match simd() {
        // SAFETY (both): `simd` detected the features at run time.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => |p, u, n, t, o| unsafe { batch_kernel_avx512(p, u, n, t, o) },
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => |p, u, n, t, o| unsafe { batch_kernel_avx2(p, u, n, t, o) },
        _ => batch_kernel::<false>,
    };
    for (tris, out) in tris.chunks(3 * LANES).zip(out.iter_mut()) {
        kernel(positions, uvs, normals, tris, out);
    }
}

/// The scalar equivalent of [`batch`], one [`triangle_contribution`] per triangle: what
/// [`lengyel_scalar`] runs, so the tests can hold the f32 kernel to the all-f64 path.
fn batch_scalar(positions: &[glam::Vec3], uvs: &[glam::Vec2], normals: &[glam::Vec3], tris: &[u32], out: &mut [Batch]) {
    for (tris, out) in tris.chunks(3 * LANES).zip(out.iter_mut()) {
        *out = Batch::default();
        for (j, tri) in tris.chunks_exact(3).enumerate() {
            scalar_lane(positions, uvs, normals, tri, out, j);
        }
    }
}

/// Lane `j` of `out` from the scalar [`triangle_contribution`] of triangle `tri`.
fn scalar_lane(
    positions: &[glam::Vec3],
    uvs: &[glam::Vec2],
    normals: &[glam::Vec3],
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
                f | (corner_negative(c.txb, c.det, normals[tri[k]].as_dvec3().normalize()) as u32) << k
            })
        }
    };
}

/// Lengyel tangents with the per-triangle solve done triangle by triangle (no vectorised
/// f32 kernel: every triangle in f64), otherwise as [`generate_tangents`]: the tests hold the
/// two to the same decisions and tangents within 5e-7.
#[doc(hidden)]
pub fn lengyel_scalar(mesh: &Mesh) -> Result<TangentOutput, TangentError> {
    let ranges = validate(mesh)?;
    lengyel(Input::Owned(without_tangents(mesh)), batch_scalar, &ranges, None)
}

/// Triangles per pipeline block: one block's contributions (about 0.6 MiB) stay in cache while
/// the next block is computed.
const BLOCK: usize = 8 * 1024;
/// Below this many triangles (and on one thread) Lengyel runs serially: the threads' start-up
/// would cost more than they save.
const PARALLEL_MIN_TRIANGLES: usize = 2 * BLOCK;

/// A corner whose handedness is not its vertex's own: its weighted contribution, kept aside
/// until the triangle pass ends, then summed per vertex in index-buffer order into the vertex's
/// split copy.
#[derive(Clone, Copy)]
struct Mirrored {
    vertex: u32,
    corner: u32,
    /// `T * weight` (`[0..3]`) and `B * weight` (`[3..6]`), as the sums add them.
    weighted: Sum,
}

/// A corner of a vertex that several chunks of the banded pass may touch: its contribution,
/// kept until all chunks are done and then added in index-buffer order (see [`banded_pass`]).
#[derive(Clone, Copy)]
struct Shared {
    corner: u32,
    negative: bool,
    /// As [`Mirrored::weighted`].
    weighted: Sum,
}

/// The per-vertex sums, handedness and output tangents, written through raw pointers by threads
/// that own disjoint sets of vertices (each caller of [`scatter`], [`banded_pass`] and
/// [`finish_runs`] states which). `sums` may point before its allocation (a chunk's own sums,
/// [`Sink::with_sums`]), so it is offset with wrapping arithmetic and only the vertices the
/// caller states are read or written.
#[derive(Clone, Copy)]
struct Sink {
    sums: *mut MaybeUninit<Sum>,
    own: *mut i8,
    out: *mut MaybeUninit<Vec4>,
}
// SAFETY: a `Sink` is only dereferenced by the functions above, whose callers give each thread
// a disjoint set of vertices.
unsafe impl Send for Sink {}
unsafe impl Sync for Sink {}

impl Sink {
    /// The sink of `n` vertices' sums, handedness values and outputs, from the spare capacity
    /// of `sums` and `out` (each at least `n`) and `own`.
    fn new(sums: &mut Vec<Sum>, own: &mut [i8], out: &mut Vec<Vec4>) -> Sink {
        Sink {
            sums: sums.spare_capacity_mut().as_mut_ptr(),
            own: own.as_mut_ptr(),
            out: out.spare_capacity_mut().as_mut_ptr(),
        }
    }

    /// The sum and handedness of vertex `v`.
    ///
    /// # Safety
    /// `v` is inside the arrays, and no other thread accesses it while the references live.
    unsafe fn vertex<'a>(self, v: usize) -> (&'a mut MaybeUninit<Sum>, &'a mut i8) {
        // SAFETY: the contract.
        unsafe { (&mut *self.sums.wrapping_add(v), &mut *self.own.add(v)) }
    }

    /// This sink with the sums of vertices `first..first + sums.len()` in `sums` instead (the
    /// handedness values and outputs stay).
    fn with_sums(self, sums: &mut [MaybeUninit<Sum>], first: usize) -> Sink {
        Sink {
            sums: sums.as_mut_ptr().wrapping_sub(first),
            ..self
        }
    }

    /// The sums, handedness values and outputs of the vertices `r`.
    ///
    /// # Safety
    /// `r` lies inside the arrays, and no other thread accesses its vertices while the slices
    /// live.
    unsafe fn piece<'a>(
        self,
        r: std::ops::Range<usize>,
    ) -> (&'a mut [MaybeUninit<Sum>], &'a [i8], &'a mut [MaybeUninit<Vec4>]) {
        // SAFETY: the contract.
        unsafe {
            (
                std::slice::from_raw_parts_mut(self.sums.wrapping_add(r.start), r.len()),
                std::slice::from_raw_parts(self.own.add(r.start), r.len()),
                std::slice::from_raw_parts_mut(self.out.add(r.start), r.len()),
            )
        }
    }
}

/// Adds one block of triangles (starting at triangle `first`) into the sums of the vertices in
/// `range`, in index-buffer order; corners of other vertices are skipped, so disjoint vertex
/// sets can be scattered by different threads and each vertex still sees exactly the serial
/// sequence of additions. Corners of vertices marked in `shared` (when not empty) go to
/// `shared_corners` instead, mirrored corners to `mirrored`. Returns the block's degenerate
/// triangles when `count_degenerate` (one caller per block counts them). With `BANDED` (the
/// banded pass) `range` holds every vertex and is not tested, and `shared` is read; without,
/// `shared` is empty and not read: the per-corner tests compiled out of each.
///
/// # Safety
/// `sink` points to `n` sums and handedness values (every index of `indices` below `n`), and no
/// other thread accesses those of the vertices in `range` that `shared` does not mark.
#[allow(clippy::too_many_arguments)]
unsafe fn scatter<const BANDED: bool>(
    sink: Sink,
    range: std::ops::Range<usize>,
    shared: &[bool],
    indices: &[u32],
    first: usize,
    block: &[Batch],
    out: (&mut Vec<Mirrored>, &mut Vec<Shared>),
    count_degenerate: bool,
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if simd() != Simd::Portable {
        // SAFETY: `simd` found AVX2; the rest is this function's contract.
        return unsafe { scatter_avx2::<BANDED>(sink, range, shared, indices, first, block, out, count_degenerate) };
    }
    // SAFETY: this function's contract.
    unsafe { scatter_body::<BANDED>(sink, range, shared, indices, first, block, out, count_degenerate) }
}

/// [`scatter`] compiled for AVX2: a corner's seven f64 added as 4 + 2 + 1 lanes (SSE2: 2 + 2 +
/// 2 + 1), with the three-operand forms saving SSE2's register copies; 2-4% faster on one
/// thread (interleaved rows, AMD EPYC Zen 4). Never masked or 512 bits wide: a masked store's
/// data does not forward to the next corner's load of the same sum, and consecutive triangles
/// share vertices (AVX-512 masked loads and stores measured 10% slower).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn scatter_avx2<const BANDED: bool>(
    sink: Sink,
    range: std::ops::Range<usize>,
    shared: &[bool],
    indices: &[u32],
    first: usize,
    block: &[Batch],
    out: (&mut Vec<Mirrored>, &mut Vec<Shared>),
    count_degenerate: bool,
) -> usize {
    // SAFETY: [`scatter`]'s contract.
    unsafe { scatter_body::<BANDED>(sink, range, shared, indices, first, block, out, count_degenerate) }
}

/// The body of [`scatter`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn scatter_body<const BANDED: bool>(
    sink: Sink,
    range: std::ops::Range<usize>,
    shared: &[bool],
    indices: &[u32],
    first: usize,
    block: &[Batch],
    out: (&mut Vec<Mirrored>, &mut Vec<Shared>),
    count_degenerate: bool,
) -> usize {
    let (mirrored, shared_corners) = out;
    let mut degenerate = 0;
    for (i, (tris, batch)) in indices.chunks(3 * LANES).zip(block).enumerate() {
        for (j, tri) in tris.chunks_exact(3).enumerate() {
            let flags = batch.flags[j];
            if flags & DEGENERATE != 0 {
                degenerate += count_degenerate as usize;
                continue;
            }
            // Read once per triangle, not per corner.
            let t = DVec3::new(batch.t[0][j], batch.t[1][j], batch.t[2][j]);
            let b = DVec3::new(batch.b[0][j], batch.b[1][j], batch.b[2][j]);
            let angles = [batch.angles[0][j], batch.angles[1][j], batch.angles[2][j]];
            for corner in 0..3 {
                let v = tri[corner] as usize;
                if !BANDED && !range.contains(&v) {
                    continue;
                }
                let h: i8 = if flags >> corner & 1 != 0 { -1 } else { 1 };
                let corner_index = (3 * (first + i * LANES + j) + corner) as u32;
                debug_assert!(!BANDED || v < shared.len());
                // SAFETY: with `BANDED`, `shared` has an entry per vertex and `v < n`.
                if BANDED && unsafe { *shared.get_unchecked(v) } {
                    shared_corners.push(Shared {
                        corner: corner_index,
                        negative: h < 0,
                        weighted: weighted(t, b, angles[corner]),
                    });
                    continue;
                }
                // SAFETY: `v < n`, and this thread alone touches vertex `v` (the contract).
                let (s, own) = unsafe { sink.vertex(v) };
                add_corner(s, own, v, corner_index, h, weighted(t, b, angles[corner]), mirrored);
            }
        }
    }
    degenerate
}

/// Adds one corner's weighted contribution to its vertex: the first corner fixes the vertex's
/// own handedness and writes the sum (the sums are not zeroed beforehand: that pass cost as
/// much as a tenth of the generation), the others of that handedness add to it, and a corner of
/// the other handedness goes to `mirrored`. A sum is initialised exactly when `own` is non-zero.
#[inline(always)]
fn add_corner(
    s: &mut MaybeUninit<Sum>,
    own: &mut i8,
    v: usize,
    corner: u32,
    h: i8,
    weighted: Sum,
    mirrored: &mut Vec<Mirrored>,
) {
    if *own == 0 {
        *own = h;
        // `w + 0.0` is what adding to a zeroed sum gives, bit for bit (-0.0 becomes +0.0).
        s.write(weighted.map(|w| w + 0.0));
    } else if h == *own {
        // SAFETY: `own` is non-zero, so the vertex's first corner wrote its sum.
        let s = unsafe { s.assume_init_mut() };
        *s = std::array::from_fn(|k| s[k] + weighted[k]);
    } else {
        mirrored.push(Mirrored {
            vertex: v as u32,
            corner,
            weighted,
        });
    }
}

/// Scatters one block into the sums, split by vertex range into `mirrored.len()` pieces run in
/// parallel (one piece: serially). The split only decides which thread adds to a vertex, never
/// the order of its additions, so the sums are the same bits for any number of pieces.
fn scatter_block(
    sums: &mut [MaybeUninit<Sum>],
    own: &mut [i8],
    indices: &[u32],
    first: usize,
    block: &[Batch],
    mirrored: &mut [Vec<Mirrored>],
) -> usize {
    // The finish comes after the pass: no output here.
    let sink = Sink {
        sums: sums.as_mut_ptr(),
        own: own.as_mut_ptr(),
        out: std::ptr::null_mut(),
    };
    let run = |range, mirrored: &mut Vec<Mirrored>, count| {
        // SAFETY: the indices were validated below `n`; the pieces' ranges are disjoint.
        unsafe {
            scatter::<false>(
                sink,
                range,
                &[],
                indices,
                first,
                block,
                (mirrored, &mut Vec::new()),
                count,
            )
        }
    };
    if mirrored.len() == 1 {
        return run(0..sums.len(), &mut mirrored[0], true);
    }
    let (lo, hi) = index_range(indices);
    if lo > hi {
        return 0;
    }
    let (lo, hi) = (lo as usize, hi as usize + 1);
    let piece = (hi - lo).div_ceil(mirrored.len());
    mirrored
        .par_iter_mut()
        .enumerate()
        .map(|(k, mirrored)| {
            let start = (lo + k * piece).min(hi);
            run(start..(start + piece).min(hi), mirrored, k == 0)
        })
        .sum()
}

/// Batches the banded pass computes before scattering them: few enough that they are still in
/// L1 when the scatter reads them.
const RUN: usize = 4;

/// Triangles per chunk of [`banded_pass`].
const CHUNK_TRIANGLES: usize = 32 * 1024;

/// How [`banded_pass`] splits the vertices between its chunks of [`CHUNK_TRIANGLES`] triangles.
struct Bands {
    /// `late[v]`: vertex `v` lies in the index ranges of several chunks (so several may touch
    /// it) or of none; its corners are kept by the chunks and added per [`Group`], every other
    /// vertex's by the one chunk whose range holds it.
    late: Vec<bool>,
    /// The vertices in no chunk's range (so unused), as ranges, in order.
    unused_runs: Vec<std::ops::Range<usize>>,
    /// The vertices in one chunk's range alone, as ranges, in order.
    chunk_runs: Vec<std::ops::Range<usize>>,
    /// The vertices in several chunks' ranges, grouped by that set of chunks.
    groups: Vec<Group>,
    /// Every run of the groups with its group, in vertex order (see [`Bands::group_of`]).
    group_runs: Vec<(std::ops::Range<usize>, usize)>,
    /// For each chunk, the groups whose chunks include it, in order.
    chunk_groups: Vec<Vec<usize>>,
}

impl Bands {
    /// The group of vertex `v`, if it is in one (a binary search of the runs).
    fn group_of(&self, v: usize) -> Option<usize> {
        let k = self.group_runs.partition_point(|(r, _)| r.end <= v);
        self.group_runs.get(k).filter(|(r, _)| r.start <= v).map(|&(_, g)| g)
    }
}

/// Late vertices that the same chunks' index ranges hold: when the last of those chunks ends,
/// the chunks' kept corners of these vertices are added (chunk after chunk, so in index-buffer
/// order) and the vertices finished, by that chunk's task (see [`banded_pass`]).
struct Group {
    /// The vertices, as ranges in order.
    runs: Vec<std::ops::Range<usize>>,
    /// The chunks whose ranges hold them, in order.
    chunks: Vec<usize>,
}

impl Group {
    /// Vertex `v` is in the group (a scan of its runs: a chunk in at most two groups has groups
    /// of one or two runs, since another chunk's range ending inside one would be a third).
    fn holds(&self, v: usize) -> bool {
        self.runs.iter().any(|r| r.contains(&v))
    }
}

/// The corners a chunk kept, for its groups to add (see [`banded_pass`]).
struct Kept {
    corners: Vec<Shared>,
    /// Per group of the chunk (as [`Bands::chunk_groups`] lists them), the positions of its
    /// corners in `corners`: made only for a chunk in more than two groups, where filtering the
    /// whole list once per group would be the slower way (in a banded mesh a chunk is in two:
    /// its boundaries with the chunks before and after it).
    by_group: Option<Vec<Vec<u32>>>,
}

/// The [`Bands`] of a mesh with `n` vertices whose chunks of [`CHUNK_TRIANGLES`] triangles
/// have the index ranges `ranges` (from [`validate`]), or `None` when more than an eighth of
/// the vertices lie in several ranges (the mesh is not in a banded order and [`banded_pass`]
/// would not pay).
fn bands(ranges: &[(u32, u32)], n: usize) -> Option<Bands> {
    // A sweep over the ranges' ends (two per chunk), so only the late vertices are touched,
    // not every vertex.
    let mut ends: Vec<(u32, i32, usize)> = ranges
        .iter()
        .enumerate()
        .filter(|(_, (lo, hi))| lo <= hi)
        .flat_map(|(c, &(lo, hi))| [(lo, 1, c), (hi + 1, -1, c)])
        .collect();
    ends.sort_unstable();
    ends.push((n as u32, 0, 0));
    let mut late = vec![false; n];
    let (mut unused_runs, mut chunk_runs, mut groups) = (Vec::new(), Vec::new(), Vec::<Group>::new());
    let mut group_runs = Vec::new();
    // Appends `run` to `runs`, joined to the last one where they meet.
    let push = |runs: &mut Vec<std::ops::Range<usize>>, run: std::ops::Range<usize>| match runs.last_mut() {
        Some(last) if last.end == run.start => last.end = run.end,
        _ => runs.push(run),
    };
    // The chunks whose ranges hold the vertices from `from` on, in order.
    let (mut active, mut shared, mut from) = (Vec::<usize>::new(), 0, 0u32);
    for (at, d, c) in ends {
        if at > from {
            let run = from as usize..at as usize;
            match active.len() {
                1 => push(&mut chunk_runs, run),
                0 => {
                    late[run.clone()].fill(true);
                    push(&mut unused_runs, run);
                }
                _ => {
                    late[run.clone()].fill(true);
                    shared += run.len();
                    match groups.last_mut() {
                        Some(g) if g.chunks == active => push(&mut g.runs, run.clone()),
                        _ => groups.push(Group {
                            runs: vec![run.clone()],
                            chunks: active.clone(),
                        }),
                    }
                    group_runs.push((run, groups.len() - 1));
                }
            }
        }
        match d {
            1 => active.insert(active.partition_point(|&a| a < c), c),
            -1 => active.retain(|&a| a != c),
            _ => {}
        }
        from = at;
    }
    let mut chunk_groups = vec![Vec::new(); ranges.len()];
    for (g, group) in groups.iter().enumerate() {
        for &c in &group.chunks {
            chunk_groups[c].push(g);
        }
    }
    (shared <= n / 8).then_some(Bands {
        late,
        unused_runs,
        chunk_runs,
        groups,
        group_runs,
        chunk_groups,
    })
}

/// The triangle pass over chunks of [`CHUNK_TRIANGLES`] triangles, each computed, scattered and
/// finished by one task (in parallel, with work stealing, or serially in order): a vertex that
/// only one chunk touches is summed there, in index-buffer order, and finished when the chunk
/// ends, while its sum is still in cache. The corners of the [`Bands::late`] vertices are kept
/// per chunk and [`Group`]; the task of the last chunk of a group to end adds the group's
/// kept corners, chunk after chunk, so again in index-buffer order, and finishes its vertices.
/// Each vertex's sum is therefore the serial one, bit for bit, on any number of threads, with a
/// single synchronisation (against one per block for the pipeline). Returns the degenerate
/// triangles; appends the mirrored corners to `mirrored` and the finished vertices to redo in
/// f64 to `redo`. The unused vertices ([`Bands::unused_runs`]) are left to the caller. Each
/// finished piece goes to `pieces`.
///
/// # Safety
/// `sink` points to the mesh's sums, handedness and outputs, which no other thread accesses
/// during the call; `ranges` are the chunks' index ranges that `bands` was made from.
#[allow(clippy::too_many_arguments)]
unsafe fn banded_pass(
    mesh: &Mesh,
    bands: &Bands,
    ranges: &[(u32, u32)],
    kernel: Kernel,
    sink: Sink,
    mirrored: &mut Vec<Vec<Mirrored>>,
    redo: &mut Vec<u32>,
    parallel: bool,
    pieces: Pieces,
) -> usize {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let n = mesh.positions.len();
    let late = &bands.late[..];
    // Per group, its chunks not yet ended; per chunk, its kept corners once it ends.
    let pending: Vec<AtomicUsize> = bands.groups.iter().map(|g| AtomicUsize::new(g.chunks.len())).collect();
    let kept_by: Vec<std::sync::OnceLock<Kept>> = ranges.iter().map(|_| Default::default()).collect();
    // The sums of a chunk's own vertices: one buffer per thread of the pool (and one for a
    // caller outside it, the serial pass), reused chunk after chunk and freed with the call.
    let threads = rayon::current_num_threads();
    let buffers: Vec<std::sync::Mutex<Vec<Sum>>> = (0..=threads).map(|_| Default::default()).collect();
    let chunk = |(c, indices): (usize, &[u32])| {
        let mut batches = vec![Batch::default(); RUN];
        let (mut mine, mut kept, mut degenerate, mut redo) = (Vec::new(), Vec::new(), 0, Vec::new());
        // The chunk's own vertices are summed in its thread's buffer (about 1 MB for a
        // 32k-triangle chunk of a grid, so it stays in cache from chunk to chunk), not in the
        // mesh-sized sums: those would be fetched from memory on their first write and written
        // back after their finish (at 1M triangles, 28 MB each way). The late vertices keep
        // the mesh-sized sums.
        let (lo, hi) = (ranges[c].0 as usize, ranges[c].1 as usize + 1);
        let span = hi.saturating_sub(lo);
        let slot = rayon::current_thread_index().unwrap_or(threads);
        // Never contended (a thread runs one chunk at a time); a new buffer were it to be.
        let mut guard = buffers.get(slot).and_then(|b| b.try_lock().ok());
        let mut spare = Vec::new();
        let own_sums = guard.as_deref_mut().unwrap_or(&mut spare);
        if own_sums.capacity() < span {
            // A new buffer, not a `reserve`: its reallocation would copy the old contents.
            // A quarter more, as the chunks' ranges differ a little.
            *own_sums = Vec::with_capacity(span + span / 4);
        }
        let local = sink.with_sums(&mut own_sums.spare_capacity_mut()[..span], lo);
        for (k, tris) in indices.chunks(3 * RUN * LANES).enumerate() {
            let len = (tris.len() / 3).div_ceil(LANES);
            kernel(&mesh.positions, &mesh.uvs, &mesh.normals, tris, &mut batches[..len]);
            let first = c * CHUNK_TRIANGLES + k * RUN * LANES;
            // SAFETY: the indices were validated below `n`; a vertex not marked late lies in
            // this chunk's index range `lo..hi` alone (whose sums `local` holds), so no other
            // task touches it.
            degenerate += unsafe {
                scatter::<true>(
                    local,
                    0..n,
                    late,
                    tris,
                    first,
                    &batches[..len],
                    (&mut mine, &mut kept),
                    true,
                )
            };
        }
        // The chunk's own vertices are complete: finished now, while their sums are in cache.
        let runs = &bands.chunk_runs;
        for r in runs[runs.partition_point(|r| r.end <= lo)..]
            .iter()
            .take_while(|r| r.start < hi)
        {
            // SAFETY: a vertex of `lo..hi` not marked late is this chunk's alone (as above).
            unsafe { finish_range(local, mesh, pieces, r.start.max(lo)..r.end.min(hi), &mut redo) };
        }
        drop(guard);
        let groups = &bands.chunk_groups[c];
        let vertex = |s: &Shared| mesh.indices[s.corner as usize] as usize;
        let by_group = (groups.len() > 2).then(|| {
            let mut by = vec![Vec::new(); groups.len()];
            for (i, s) in kept.iter().enumerate() {
                // A late vertex in this chunk's range is in one of its groups.
                let g = bands
                    .group_of(vertex(s))
                    .expect("a late vertex in a range is in a group");
                let k = groups.binary_search(&g).expect("the group is one of the chunk's");
                by[k].push(i as u32);
            }
            by
        });
        let _ = kept_by[c].set(Kept {
            corners: kept,
            by_group,
        });
        // The last chunk of a group to end completes it. The release of each decrement (after
        // its chunk's `set`) and the acquire of the last make every kept list visible here.
        for &g in groups {
            if pending[g].fetch_sub(1, Ordering::AcqRel) != 1 {
                continue;
            }
            let group = &bands.groups[g];
            for &d in &group.chunks {
                let kept = kept_by[d].get().expect("every chunk of the group has ended");
                let mut add = |s: &Shared| {
                    let (v, h) = (vertex(s), if s.negative { -1 } else { 1 });
                    // SAFETY: `v` was validated below `n`; it is in group `g`, whose vertices
                    // only this call touches (the chunks kept their corners).
                    let (sum, own) = unsafe { sink.vertex(v) };
                    add_corner(sum, own, v, s.corner, h, s.weighted, &mut mine);
                };
                match &kept.by_group {
                    Some(by) => {
                        let k = bands.chunk_groups[d].binary_search(&g).expect("d is in g");
                        by[k].iter().for_each(|&i| add(&kept.corners[i as usize]));
                    }
                    // The chunk's list holds the corners of its (at most two) groups.
                    None => kept
                        .corners
                        .iter()
                        .filter(|s| group.holds(vertex(s)))
                        .for_each(&mut add),
                }
            }
            for r in &group.runs {
                // SAFETY: as above: the group's vertices are complete and this task's alone.
                unsafe { finish_range(sink, mesh, pieces, r.clone(), &mut redo) };
            }
        }
        (mine, degenerate, redo)
    };
    let chunks = mesh.indices.chunks(3 * CHUNK_TRIANGLES).enumerate();
    let results: Vec<(Vec<Mirrored>, usize, Vec<u32>)> = if parallel {
        chunks.collect::<Vec<_>>().into_par_iter().map(chunk).collect()
    } else {
        chunks.map(chunk).collect()
    };
    let mut degenerate = 0;
    for (mine, d, r) in results {
        degenerate += d;
        mirrored.push(mine);
        redo.extend(r);
    }
    degenerate
}

/// Finishes (with [`finish_piece`]) the vertices of `runs` in pieces of whole batches, in
/// parallel when `parallel`; appends those to redo in f64 to `redo`. Each piece goes to
/// `pieces`.
///
/// # Safety
/// `sink` points to the sums, handedness values and outputs of at least as many vertices as
/// the ranges of `runs` reach; the sums of their vertices are complete (every corner added),
/// and no other thread accesses those vertices.
unsafe fn finish_runs(
    sink: Sink,
    mesh: &Mesh,
    runs: &[std::ops::Range<usize>],
    parallel: bool,
    redo: &mut Vec<u32>,
    pieces: Pieces,
) {
    const PIECE: usize = 64 * LANES;
    let parts: Vec<std::ops::Range<usize>> = runs
        .iter()
        .flat_map(|r| r.clone().step_by(PIECE).map(|start| start..(start + PIECE).min(r.end)))
        .collect();
    let one = |r: &std::ops::Range<usize>| {
        let mut redo = Vec::new();
        // SAFETY: the pieces are disjoint ranges inside the arrays, each finished by one task
        // alone (the contract).
        unsafe { finish_range(sink, mesh, pieces, r.clone(), &mut redo) };
        redo
    };
    if parallel && parts.len() > 1 {
        redo.extend(parts.par_iter().map(one).collect::<Vec<_>>().concat());
    } else {
        redo.extend(parts.iter().flat_map(one));
    }
}

/// Lengyel's method in one pass over the triangles: each
/// triangle's frame and angles computed once (not per corner) by a vectorised kernel, the
/// handedness the vertex keeps summed in a dense array and the rare other handedness kept per
/// corner and summed at the end.
///
/// Meshes whose triangles come in a banded vertex order (grids, most exported meshes) take
/// [`banded_pass`]. Others take a two-stage pipeline over blocks of [`BLOCK`] triangles: block
/// `i` is added into the sums (in index-buffer order per vertex, split by vertex range across
/// the threads, see [`scatter_block`]) while block `i + 1`'s contributions are computed (rayon,
/// with work stealing). Either way every vertex's sum is made in the serial order with the same
/// arithmetic on any number of threads: the parallel result is bit for bit the serial one.
/// The per-vertex Gram-Schmidt ([`finish_kernel`]) runs in each banded chunk as it ends, or as
/// a parallel map after the pipeline. `kernel` computes a run of batches: [`batch`], or
/// [`batch_scalar`] for the tests.
///
/// With `bad` given, the mesh's vertices have not been checked: every piece is checked as it
/// is finished ([`Pieces`]), and the first bad vertex is reported after the pass. Without it,
/// the mesh passed [`validate`]. A borrowed `input`'s vertex arrays are copied the same way.
type Kernel = fn(&[glam::Vec3], &[glam::Vec2], &[glam::Vec3], &[u32], &mut [Batch]);

fn lengyel(
    input: Input,
    kernel: Kernel,
    ranges: &[(u32, u32)],
    bad: Option<&std::sync::atomic::AtomicBool>,
) -> Result<TangentOutput, TangentError> {
    let mesh = match &input {
        Input::Owned(mesh) => mesh,
        Input::Borrowed(mesh, _) => *mesh,
    };
    let n = mesh.positions.len();
    // The output's vertex arrays, for a borrowed mesh: filled by `done`.
    let (mut out_positions, mut out_normals, mut out_uvs) = match input {
        Input::Owned(_) => (Vec::new(), Vec::new(), Vec::new()),
        Input::Borrowed(..) => (huge::with_capacity(n), huge::with_capacity(n), huge::with_capacity(n)),
    };
    let done = Pieces {
        bad,
        copy: matches!(input, Input::Borrowed(..)).then(|| Copies {
            positions: out_positions.spare_capacity_mut().as_mut_ptr(),
            normals: out_normals.spare_capacity_mut().as_mut_ptr(),
            uvs: out_uvs.spare_capacity_mut().as_mut_ptr(),
            stream: streamed(mesh),
        }),
    };
    let triangles = mesh.indices.len() / 3;
    let parallel = triangles >= PARALLEL_MIN_TRIANGLES && rayon::current_num_threads() > 1;
    // +1 / -1 once the first non-degenerate corner fixes the vertex's own handedness; 0 while
    // the vertex is unused.
    let mut own = vec![0i8; n];
    // The tangents, one per original vertex then one per split copy.
    let mut tangents: Vec<Vec4> = huge::with_capacity(n);
    // Lists of mirrored corners (one per scatter piece or chunk).
    let mut mirrored: Vec<Vec<Mirrored>>;
    // The vertices whose tangents must be redone in f64 (`amplifies`).
    let mut redo = Vec::new();
    let mut degenerate_triangles = 0;
    let bands = (triangles >= PARALLEL_MIN_TRIANGLES)
        .then(|| bands(ranges, n))
        .flatten();
    // Written by each vertex's first corner (see `add_corner`), or zeroed where none came just
    // before the vertex is finished (`finish_piece`); read only by the finish. The banded pass
    // sums the chunks' own vertices elsewhere and touches only the late and unused ones here
    // (a few percent of a grid's), so its sums get plain pages: a huge page would be faulted
    // and zeroed whole for each boundary row.
    let mut sums: Vec<Sum> = if bands.is_some() {
        Vec::with_capacity(n)
    } else {
        huge::with_capacity(n)
    };
    let normals = &mesh.normals[..];
    if let Some(bands) = bands {
        mirrored = Vec::new();
        // SAFETY (both): the sums, handedness and outputs have room for `n` vertices and are
        // only accessed through `sink`; the pass finishes every vertex but the unused ones, and
        // `finish_runs` finishes those.
        let sink = Sink::new(&mut sums, &mut own, &mut tangents);
        degenerate_triangles = unsafe {
            banded_pass(
                mesh,
                &bands,
                ranges,
                kernel,
                sink,
                &mut mirrored,
                &mut redo,
                parallel,
                done,
            )
        };
        unsafe { finish_runs(sink, mesh, &bands.unused_runs, parallel, &mut redo, done) };
    } else {
        let pieces = if parallel {
            rayon::current_num_threads().min(8)
        } else {
            1
        };
        mirrored = (0..pieces).map(|_| Vec::new()).collect();
        let uninit = &mut sums.spare_capacity_mut()[..n];
        let (positions, uvs) = (&mesh.positions[..], &mesh.uvs[..]);
        let blocks: Vec<&[u32]> = mesh.indices.chunks(3 * BLOCK).collect();
        let batches = BLOCK.min(triangles).div_ceil(LANES);
        let mut current = vec![Batch::default(); batches];
        let mut next = vec![Batch::default(); batches];
        if let Some(first) = blocks.first() {
            kernel(positions, uvs, normals, first, &mut current);
        }
        for (i, block) in blocks.iter().enumerate() {
            let len = (block.len() / 3).div_ceil(LANES);
            let mut scatter = || scatter_block(uninit, &mut own, block, i * BLOCK, &current[..len], &mut mirrored);
            match blocks.get(i + 1) {
                Some(f) if parallel => {
                    let (degenerate, ()) = rayon::join(scatter, || {
                        next[..(f.len() / 3).div_ceil(LANES)]
                            .par_chunks_mut(16)
                            .zip(f.par_chunks(3 * 16 * LANES))
                            .for_each(|(out, tris)| kernel(positions, uvs, normals, tris, out))
                    });
                    degenerate_triangles += degenerate;
                }
                Some(f) => {
                    degenerate_triangles += scatter();
                    kernel(positions, uvs, normals, f, &mut next[..(f.len() / 3).div_ceil(LANES)]);
                }
                None => degenerate_triangles += scatter(),
            }
            std::mem::swap(&mut current, &mut next);
        }
        let sink = Sink::new(&mut sums, &mut own, &mut tangents);
        // SAFETY: as above; the pass is over, every sum complete.
        unsafe { finish_runs(sink, mesh, std::slice::from_ref(&(0..n)), parallel, &mut redo, done) };
    }
    if bad.is_some_and(|b| b.load(std::sync::atomic::Ordering::Relaxed)) {
        // A piece failed a vertex check: named here (the results so far are dropped).
        check_vertices(mesh)?;
    }
    // SAFETY: the finish wrote all of the first n tangents. The sums are not read again.
    unsafe { tangents.set_len(n) };
    drop(sums);

    // The mirrored corners by vertex, each vertex's in index-buffer order (corners are unique,
    // so the order is the same however the pieces split them): summed in that order, as the
    // serial pass adds them, into the vertex's copy, appended after all original vertices in
    // vertex order.
    let mut mirrored: Vec<Mirrored> = mirrored.concat();
    if parallel {
        mirrored.par_sort_unstable_by_key(|m| (m.vertex, m.corner));
    } else {
        mirrored.sort_unstable_by_key(|m| (m.vertex, m.corner));
    }
    let mut others: Vec<(u32, Sum)> = Vec::new();
    for m in &mirrored {
        if others.last().is_none_or(|&(v, _)| v != m.vertex) {
            others.push((m.vertex, [0.0; 7]));
        }
        let s = &mut others.last_mut().expect("pushed").1;
        for (s, w) in s.iter_mut().zip(m.weighted) {
            *s += w;
        }
    }
    tangents.reserve_exact(others.len());
    let mut redo_copies = Vec::new();
    tangents.extend(others.iter().enumerate().map(|(k, &(v, sum))| {
        let n = mesh.normals[v as usize].as_dvec3().normalize();
        if sum_amplifies(&sum, n) {
            redo_copies.push(k);
        }
        finish(sum, -own[v as usize] as f64, n)
    }));
    let split: Vec<u32> = others.iter().map(|&(v, _)| v).collect();
    if !redo.is_empty() || !redo_copies.is_empty() {
        redo.sort_unstable();
        redo_in_f64(mesh, &own, &redo, &redo_copies, &split, &mut tangents);
    }
    let mut mesh = match input {
        Input::Owned(mesh) => mesh,
        Input::Borrowed(_, indices) => {
            // SAFETY: every vertex was in one finished piece, which `done` copied.
            unsafe {
                out_positions.set_len(n);
                out_normals.set_len(n);
                out_uvs.set_len(n);
            }
            Mesh {
                positions: out_positions,
                normals: out_normals,
                uvs: out_uvs,
                tangents: None,
                indices,
            }
        }
    };
    // The copy of a vertex is its rank among the split vertices, after n.
    let mut rank = 0;
    for (k, m) in mirrored.iter().enumerate() {
        if k > 0 && mirrored[k - 1].vertex != m.vertex {
            rank += 1;
        }
        mesh.indices[m.corner as usize] = (n + rank) as u32;
    }
    Ok(with_split_copies(mesh, &split, tangents, degenerate_triangles))
}

/// [`amplifies`] for one sum, as [`finish`] would compute its projected T and handedness test.
fn sum_amplifies(sum: &Sum, n: DVec3) -> bool {
    let (sum_t, sum_b) = sum_tb(sum);
    let t = sum_t - n * n.dot(sum_t);
    let b = sum_b - n * n.dot(sum_b);
    let t_length = t.length();
    amplifies(sum[6], t_length, (t * (1.0 / t_length)).cross(b).dot(n))
}

/// Recomputes the tangents of the vertices `vertices` (their own handedness) and of the split
/// copies `copies` (positions in `split`; copy `k` is vertex `n + k`) from the f64 scalar
/// contributions, summed in index-buffer order as the scalar path sums them: those vertices
/// get the scalar path's bits. One pass over the triangles, for the few vertices [`amplifies`]
/// picked out; `mesh.indices` are not yet pointed at the copies.
fn redo_in_f64(mesh: &Mesh, own: &[i8], vertices: &[u32], copies: &[usize], split: &[u32], tangents: &mut [Vec4]) {
    let n = mesh.positions.len();
    // Per vertex: its slot in `sums` (u32::MAX: not redone); per slot the own and copy sums
    // and whether each is wanted.
    let mut slot = vec![u32::MAX; n];
    let mut sums: Vec<([Sum; 2], [bool; 2], u32)> = Vec::new();
    let mut want = |v: u32, which: usize| {
        if slot[v as usize] == u32::MAX {
            slot[v as usize] = sums.len() as u32;
            sums.push(([[0.0; 7]; 2], [false; 2], v));
        }
        sums[slot[v as usize] as usize].1[which] = true;
    };
    for &v in vertices {
        want(v, 0);
    }
    for &k in copies {
        want(split[k], 1);
    }
    for tri in mesh.indices.chunks_exact(3) {
        if tri.iter().all(|&v| slot[v as usize] == u32::MAX) {
            continue;
        }
        let tri = [tri[0], tri[1], tri[2]].map(|i| i as usize);
        let Some(c) = triangle_contribution(
            tri.map(|i| mesh.positions[i].as_dvec3()),
            tri.map(|i| mesh.uvs[i].as_dvec2()),
        ) else {
            continue;
        };
        for (k, &v) in tri.iter().enumerate() {
            let Some(entry) = sums.get_mut(slot[v] as usize) else {
                continue;
            };
            let negative = corner_negative(c.txb, c.det, mesh.normals[v].as_dvec3().normalize());
            let which = usize::from(negative != (own[v] < 0));
            if entry.1[which] {
                for (s, w) in entry.0[which].iter_mut().zip(weighted(c.t, c.b, c.angles[k])) {
                    *s += w;
                }
            }
        }
    }
    for &k in copies {
        let v = split[k] as usize;
        let normal = mesh.normals[v].as_dvec3().normalize();
        tangents[n + k] = finish(sums[slot[v] as usize].0[1], -own[v] as f64, normal);
    }
    for (sums, wanted, v) in &sums {
        if wanted[0] {
            let v = *v as usize;
            tangents[v] = finish(sums[0], own[v] as f64, mesh.normals[v].as_dvec3().normalize());
        }
    }
}

/// Either generator's output: `mesh` (indices already pointing at the copies) with a copy of
/// vertex `v`'s position, normal and uv appended for each `v` of `split`, in order, extending
/// the mesh's own arrays (no copy of the rest), and `tangents`, one per vertex of the result.
fn with_split_copies(mut mesh: Mesh, split: &[u32], tangents: Vec<Vec4>, degenerate_triangles: usize) -> TangentOutput {
    fn append<T: Copy>(attribute: &mut Vec<T>, split: &[u32]) {
        attribute.reserve_exact(split.len());
        for &v in split {
            attribute.push(attribute[v as usize]);
        }
    }
    append(&mut mesh.positions, split);
    append(&mut mesh.normals, split);
    append(&mut mesh.uvs, split);
    debug_assert_eq!(tangents.len(), mesh.positions.len());
    mesh.tangents = Some(tangents);
    TangentOutput {
        mesh,
        split_vertices: split.len(),
        degenerate_triangles,
    }
}

/// Where [`rsqrt`] holds: its f32 first guess is a normal f32.
const RSQRT_RANGE: std::ops::RangeInclusive<f64> = 1e-30..=1e30;

/// `1 / sqrt(x)` for `x` in [`RSQRT_RANGE`], to about 2e-14 relative: the f32 reciprocal square
/// root (about 1.5 f32 ulps) refined by one Newton step in f64, which squares its error. Half
/// the cost of an f64 square root and division, which dominate the per-vertex finish.
#[inline(always)]
fn rsqrt(x: f64) -> f64 {
    let y = (1.0 / (x as f32).sqrt()) as f64;
    y * (1.5 - 0.5 * x * y * y)
}

/// [`finish`] over up to [`LANES`] consecutive vertices, as selects so that the loop
/// vectorises, with the square roots and divisions as [`rsqrt`] (within about 1e-13 of
/// [`finish`]'s); a vertex whose projected T or handedness test is near a "vanishes" threshold
/// [`amplifies`] and is redone in f64, and one outside [`rsqrt`]'s range (or unused) goes
/// through [`finish`] itself. `handedness[j]` is vertex `j`'s own handedness (as in [`finish`]).
/// With `AVX2` (set only by the AVX2 and AVX-512 builds) groups of 4 vertices are gathered by
/// [`gather_sums4`] and written out by [`store4`], the rest one by one.
#[inline(always)]
fn finish_kernel<const AVX2: bool>(
    sums: &[Sum],
    handedness: &[i8],
    normals: &[glam::Vec3],
    out: &mut [std::mem::MaybeUninit<Vec4>],
    first: u32,
    redo: &mut Vec<u32>,
) {
    let count = sums.len();
    debug_assert!(count <= LANES && handedness.len() == count && normals.len() == count && out.len() == count);
    // Gathered into structure of arrays, not zeroed first (as in `batch_kernel`): each lane is
    // written once, unused lanes with zeros (and their results are not written out).
    let mut gathered = MaybeUninit::<Sums>::uninit();
    let g = gathered.as_mut_ptr();
    // Groups of 4 whose normals have a float after them (`gather_sums4` reads 16 bytes per
    // normal).
    let mut vectored = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        vectored = count.saturating_sub(1) / 4 * 4;
        for j in (0..vectored).step_by(4) {
            // SAFETY: `simd` found AVX2 (the only callers with `AVX2` are the AVX2 and AVX-512
            // builds); `j + 4 < count`, so the 4 sums and 5 normals from `j` are in the slices.
            unsafe { gather_sums4(sums, normals, g, j) };
        }
    }
    for (j, &h) in handedness.iter().enumerate() {
        // SAFETY: a plain place inside `gathered`.
        unsafe { (*g).used[j] = (h != 0) as u64 };
    }
    for (j, (s, n)) in sums.iter().zip(normals).enumerate().skip(vectored) {
        // SAFETY: writes of plain places inside `gathered` (no reference to uninitialised
        // memory is made).
        unsafe {
            ((*g).t[0][j], (*g).t[1][j], (*g).t[2][j]) = (s[0], s[1], s[2]);
            ((*g).b[0][j], (*g).b[1][j], (*g).b[2][j]) = (s[3], s[4], s[5]);
            (*g).weight[j] = s[6];
            ((*g).n[0][j], (*g).n[1][j], (*g).n[2][j]) = (n.x as f64, n.y as f64, n.z as f64);
        }
    }
    for j in count..LANES {
        // SAFETY: as above.
        unsafe {
            ((*g).t[0][j], (*g).t[1][j], (*g).t[2][j]) = (0.0, 0.0, 0.0);
            ((*g).b[0][j], (*g).b[1][j], (*g).b[2][j]) = (0.0, 0.0, 0.0);
            (*g).weight[j] = 0.0;
            ((*g).n[0][j], (*g).n[1][j], (*g).n[2][j]) = (0.0, 0.0, 0.0);
            (*g).used[j] = 0;
        }
    }
    // SAFETY: every element of every lane was written by one of the two loops.
    let Sums {
        t: st,
        b: sb,
        n: nn,
        weight,
        used,
    } = unsafe { gathered.assume_init_mut() };
    // Per lane, [`SCALAR`] and [`AMPLIFIED`]: words as wide as the f64 lanes (bools would cost
    // packing instructions).
    let mut flags = [0u64; LANES];
    let mut result = [[0.0f32; LANES]; 4];
    let mut tl2s = [0.0f64; LANES];
    // Two loops, one square root each, so the two dependent square-root-and-divide chains of a
    // vertex are not in one loop body (with `gather_sums4` and `store4`, 6-8% fewer of the
    // finish's samples on Zen 3: docs/tangents.md, session 8).
    // The projections, in place of the sums and the normals.
    for j in 0..LANES {
        let v = |a: &[[f64; LANES]; 3]| DVec3::new(a[0][j], a[1][j], a[2][j]);
        let (s_t, s_b, n) = (v(st), v(sb), v(nn));
        let nl2 = n.length_squared();
        let n = n * rsqrt(nl2);
        let t = s_t - n * n.dot(s_t);
        let b = s_b - n * n.dot(s_b);
        tl2s[j] = t.length_squared();
        flags[j] = !((used[j] != 0) & RSQRT_RANGE.contains(&nl2)) as u64 * SCALAR;
        for (a, x) in [(&mut *st, t), (&mut *sb, b), (&mut *nn, n)] {
            (a[0][j], a[1][j], a[2][j]) = (x.x, x.y, x.z);
        }
    }
    for j in 0..LANES {
        let v = |a: &[[f64; LANES]; 3]| DVec3::new(a[0][j], a[1][j], a[2][j]);
        let (t, b, n) = (v(st), v(sb), v(nn));
        let tl2 = tl2s[j];
        let rcp = rsqrt(tl2);
        let t_length = tl2 * rcp;
        let t = t * rcp;
        let d = t.cross(b).dot(n);
        // `finish`'s final `polish` is left out: `t` is already unit and orthogonal to `n` to
        // about 1e-15, far inside the 1e-5 contract and the f32 rounding of the result.
        // Where `t` (nearly) vanishes or `d` is small, `amplifies` holds and the vertex is
        // redone in f64; outside the range of `rsqrt`, `finish` computes it.
        flags[j] |= !RSQRT_RANGE.contains(&tl2) as u64 * SCALAR;
        flags[j] |= ((used[j] != 0) & amplifies(weight[j], t_length, d)) as u64 * AMPLIFIED;
        let t = t.as_vec3();
        (result[0][j], result[1][j], result[2][j]) = (t.x, t.y, t.z);
        result[3][j] = if d < 0.0 { -1.0 } else { 1.0 };
    }
    let mut written = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        written = count / 4 * 4;
        for j in (0..written).step_by(4) {
            // SAFETY: as above; `j + 4 <= count`.
            unsafe { store4(&result, out, j) };
        }
    }
    for (j, o) in out.iter_mut().enumerate().skip(written) {
        o.write(Vec4::new(result[0][j], result[1][j], result[2][j], result[3][j]));
    }
    // Both are rare.
    for eight in (0..count.div_ceil(8)).filter(|&e| eight_lanes(&flags, e) != 0) {
        for j in 8 * eight..(8 * eight + 8).min(count) {
            if flags[j] & SCALAR != 0 {
                out[j].write(finish(sums[j], handedness[j] as f64, normals[j].as_dvec3().normalize()));
            }
            if flags[j] & AMPLIFIED != 0 {
                redo.push(first + j as u32);
            }
        }
    }
}

/// Gathers the sums and normals of vertices `j..j + 4` into lanes `j..j + 4` of `g`, transposed
/// in registers: each sum as two overlapping 4-double loads (`s0..s3`, `s3..s6`), each normal
/// as one 16-byte load whose fourth float is the next vertex's and is dropped.
///
/// # Safety
/// AVX2 is available; `j + 4 < sums.len()`, `j + 4 < normals.len()`, `j + 4 <= LANES`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gather_sums4(sums: &[Sum], normals: &[glam::Vec3], g: *mut Sums, j: usize) {
    use std::arch::x86_64::*;
    use std::ptr::addr_of_mut;
    // Rows `a b c d` of 4 vertices into their 4 columns.
    let transpose = |r: [__m256d; 4]| -> [__m256d; 4] {
        let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
        let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    };
    let s = sums[j..].as_ptr() as *const f64;
    // SAFETY (all loads): vertex `j + k` for k < 4 is in `sums`; its 7 doubles hold both loads.
    let low = transpose(std::array::from_fn(|k| unsafe { _mm256_loadu_pd(s.add(7 * k)) }));
    let high = transpose(std::array::from_fn(|k| unsafe { _mm256_loadu_pd(s.add(7 * k + 3)) }));
    // Normals `x y z _` into x, y, z (f32), then widened; vertex `j + 4` exists, so the 16 bytes
    // at normal `j + 3` are in the slice.
    let m = normals[j..].as_ptr() as *const f32;
    let n = transpose4(std::array::from_fn(|k| unsafe { _mm_loadu_ps(m.add(3 * k)) }));
    // SAFETY: `j + 4 <= LANES`; the stores go to plain f64 places of `g` (no reference).
    unsafe {
        let at = |p: *mut [f64; LANES]| (p as *mut f64).add(j);
        // `n[3]`, the dropped floats, is not stored.
        for k in 0..3 {
            _mm256_storeu_pd(at(addr_of_mut!((*g).t[k])), low[k]);
            _mm256_storeu_pd(at(addr_of_mut!((*g).b[k])), high[k]);
            _mm256_storeu_pd(at(addr_of_mut!((*g).n[k])), _mm256_cvtps_pd(n[k]));
        }
        _mm256_storeu_pd(at(addr_of_mut!((*g).weight)), high[3]);
    }
}

/// The 4 x 4 transpose of four rows of 4 floats (row `k`'s element `i` becomes row `i`'s
/// element `k`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn transpose4(r: [std::arch::x86_64::__m128; 4]) -> [std::arch::x86_64::__m128; 4] {
    use std::arch::x86_64::*;
    let (t0, t1) = (_mm_unpacklo_ps(r[0], r[1]), _mm_unpacklo_ps(r[2], r[3]));
    let (t2, t3) = (_mm_unpackhi_ps(r[0], r[1]), _mm_unpackhi_ps(r[2], r[3]));
    [
        _mm_movelh_ps(t0, t1),
        _mm_movehl_ps(t1, t0),
        _mm_movelh_ps(t2, t3),
        _mm_movehl_ps(t3, t2),
    ]
}

/// Writes the results of lanes `j..j + 4` (`result[component][lane]`) to `out[j..j + 4]` as
/// `Vec4`s, transposed in registers.
///
/// # Safety
/// AVX2 is available; `j + 4 <= out.len()` and `j + 4 <= LANES`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn store4(result: &[[f32; LANES]; 4], out: &mut [MaybeUninit<Vec4>], j: usize) {
    use std::arch::x86_64::*;
    // SAFETY: `j + 4 <= LANES`.
    let rows = transpose4(std::array::from_fn(|k| unsafe {
        _mm_loadu_ps(result[k][j..].as_ptr())
    }));
    let o = out[j..j + 4].as_mut_ptr() as *mut f32;
    for (k, row) in rows.into_iter().enumerate() {
        // SAFETY: `out[j + k]` is 16 bytes inside the slice.
        unsafe { _mm_storeu_ps(o.add(4 * k), row) };
    }
}

/// Up to [`LANES`] vertices' sums and normals as structure of arrays, as [`finish_kernel`] reads
/// them.
struct Sums {
    t: [[f64; LANES]; 3],
    b: [[f64; LANES]; 3],
    n: [[f64; LANES]; 3],
    weight: [f64; LANES],
    /// 1 where the vertex was used (its handedness is set), else 0.
    used: [u64; LANES],
}

/// [`finish_kernel`] compiled for AVX2 (no FMA: the portable build's results).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn finish_kernel_avx2(
    sums: &[Sum],
    handedness: &[i8],
    normals: &[glam::Vec3],
    out: &mut [std::mem::MaybeUninit<Vec4>],
    first: u32,
    redo: &mut Vec<u32>,
) {
    finish_kernel::<true>(sums, handedness, normals, out, first, redo)
}

/// [`finish_kernel`] compiled for AVX-512 (no contraction into FMA: the portable build's
/// results).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw")]
fn finish_kernel_avx512(
    sums: &[Sum],
    handedness: &[i8],
    normals: &[glam::Vec3],
    out: &mut [std::mem::MaybeUninit<Vec4>],
    first: u32,
    redo: &mut Vec<u32>,
) {
    finish_kernel::<true>(sums, handedness, normals, out, first, redo)
}

/// Hands the vertices `r` of `mesh` to `pieces` and finishes them ([`finish_piece`]) into
/// `sink`'s outputs; appends those to redo in f64 to `redo`.
///
/// # Safety
/// `r` lies inside `sink`'s arrays and `mesh`, every sum of `r` is complete, and no other thread
/// accesses those vertices.
unsafe fn finish_range(sink: Sink, mesh: &Mesh, pieces: Pieces, r: std::ops::Range<usize>, redo: &mut Vec<u32>) {
    // SAFETY: the contract.
    let (sums, own, out) = unsafe {
        pieces.done(mesh, r.clone());
        sink.piece(r.clone())
    };
    finish_piece(sums, own, &mesh.normals[r.clone()], out, r.start, redo);
}

/// [`finish_vertices`] on sums of which those of the unused vertices (`handedness` 0) are not
/// written: those are zeroed first, as [`finish`] reads them.
fn finish_piece(
    sums: &mut [MaybeUninit<Sum>],
    handedness: &[i8],
    normals: &[glam::Vec3],
    out: &mut [MaybeUninit<Vec4>],
    first: usize,
    redo: &mut Vec<u32>,
) {
    for (sum, &h) in sums.iter_mut().zip(handedness) {
        if h == 0 {
            sum.write([0.0; 7]);
        }
    }
    // SAFETY: every sum is written: by its vertex's first corner where `handedness` is set
    // (`add_corner`), else just above.
    let sums = unsafe { &*(sums as *const [MaybeUninit<Sum>] as *const [Sum]) };
    finish_vertices(sums, handedness, normals, out, first, redo);
}

/// Finishes the vertices of `sums` (with their own handedness and their normals, normalised
/// here) into `out`, writing every element; appends the vertices (numbered from `first`) that
/// must be redone in f64 ([`amplifies`]) to `redo`.
fn finish_vertices(
    sums: &[Sum],
    handedness: &[i8],
    normals: &[glam::Vec3],
    out: &mut [std::mem::MaybeUninit<Vec4>],
    first: usize,
    redo: &mut Vec<u32>,
) {
    type One = fn(&[Sum], &[i8], &[glam::Vec3], &mut [std::mem::MaybeUninit<Vec4>], u32, &mut Vec<u32>);
    let kernel: One = match simd() {
        // SAFETY (both): `simd` detected the features at run time.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => |s, h, n, o, f, r| unsafe { finish_kernel_avx512(s, h, n, o, f, r) },
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => |s, h, n, o, f, r| unsafe { finish_kernel_avx2(s, h, n, o, f, r) },
        _ => finish_kernel::<false>,
    };
    let chunks = sums
        .chunks(LANES)
        .zip(handedness.chunks(LANES))
        .zip(normals.chunks(LANES))
        .zip(out.chunks_mut(LANES));
    for (k, (((s, h), n), o)) in chunks.enumerate() {
        kernel(s, h, n, o, (first + k * LANES) as u32, redo);
    }
}

/// Largest amplification `W / |T'|` of a vertex's sum (`W` its total corner angle, `T'` its
/// projected T sum) at which the f32 kernel's contributions are kept: where the corners' T
/// nearly cancel, their few-ulp errors grow by that factor, and the vertex is redone in f64.
const MAX_AMPLIFICATION: f64 = 1.5;

/// Flag of [`finish_kernel`]'s lanes: the vertex is finished by the scalar [`finish`] (unused,
/// or outside [`RSQRT_RANGE`]).
const SCALAR: u64 = 1;
/// Flag of [`finish_kernel`]'s lanes: the vertex is redone in f64 ([`amplifies`]).
const AMPLIFIED: u64 = 2;

/// The vertex must be redone from f64 contributions: its sum amplifies the f32 kernel's error
/// past [`MAX_AMPLIFICATION`], or its handedness test `d = (T x B') . N` is within a margin of
/// the f32 error (relative to `W`) of deciding otherwise.
#[inline(always)]
fn amplifies(weight: f64, t_length: f64, d: f64) -> bool {
    !((weight <= MAX_AMPLIFICATION * t_length) & (d.abs() > 1e-4 * weight))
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
    // Not through `polish`, whose fallback is this: only a normal that is not finite and
    // non-zero (which the checks reject, but the pass may finish before they report it) leaves
    // nothing to normalise, and then the axis stands.
    orthonormal(axis - n * n.dot(axis), n)
        .unwrap_or(axis)
        .as_vec3()
        .extend(1.0)
}

/// Final f64 re-orthogonalisation and normalisation, so the f32 result meets the 1e-5
/// unit/orthogonality contract whatever produced `t`.
fn polish(t: DVec3, w: f64, n: DVec3) -> Vec4 {
    match orthonormal(t, n) {
        Some(t) => t.as_vec3().extend(if w < 0.0 { -1.0 } else { 1.0 }),
        None => fallback(n),
    }
}

/// `t` made orthogonal to the unit `n` once more and normalised, if it does not vanish.
fn orthonormal(t: DVec3, n: DVec3) -> Option<DVec3> {
    (t - n * n.dot(t)).try_normalize()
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
    mut mesh: Mesh,
    corner: impl Fn(usize) -> Option<[f32; 4]>,
    degenerate_triangles: usize,
) -> TangentOutput {
    let n = mesh.positions.len();
    let parallel = mesh.indices.len() >= 3 * PARALLEL_MIN_TRIANGLES && rayon::current_num_threads() > 1;
    // The first distinct result at each vertex, and the rare further ones per vertex (output
    // index, tangent) in the order they were met.
    let mut tangents: Vec<Option<Vec4>> = vec![None; n];
    let mut further: std::collections::HashMap<u32, Vec<(u32, Vec4)>> = Default::default();
    let mut copies: Vec<(u32, Vec4)> = Vec::new();
    for (k, index) in mesh.indices.iter_mut().enumerate() {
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
            .zip(mesh.normals.par_iter())
            .map(|(&t, &normal)| finish_vertex(t, normal))
            .collect_into_vec(&mut out);
    } else {
        out.extend(
            tangents
                .iter()
                .zip(&mesh.normals)
                .map(|(&t, &normal)| finish_vertex(t, normal)),
        );
    }
    out.extend(
        copies
            .iter()
            .map(|&(v, t)| finish_vertex(Some(t), mesh.normals[v as usize])),
    );
    let split: Vec<u32> = copies.iter().map(|&(v, _)| v).collect();
    with_split_copies(mesh, &split, out, degenerate_triangles)
}

/// MikkTSpace gives bit-identical results to corners it welded; a tolerance covers corners
/// that differ only by rounding.
fn same_tangent(a: Vec4, b: Vec4) -> bool {
    a.w == b.w && (a.truncate() - b.truncate()).abs().max_element() <= 1e-6
}

#[cfg(test)]
mod tests {
    use super::{RSQRT_RANGE, acos, acos_select, atan2_pos, bands, rsqrt};

    /// The bands of ten chunks of 1000 vertices each, overlapping their neighbours by 10, where
    /// chunk 3's range also covers all of chunk 4's: chunk 3 is in three groups ({2, 3},
    /// {3, 4}, {3, 4, 5}), each vertex is in the group of the chunks whose ranges hold it, and
    /// the runs partition the vertices.
    #[test]
    fn bands_group_the_shared_vertices_by_their_chunks() {
        let n = 10_000;
        let mut ranges: Vec<(u32, u32)> = (0..10)
            .map(|c| ((1000 * c).max(5) - 5, (1000 * c + 1004).min(9999)))
            .collect();
        ranges[3].1 = ranges[4].1;
        let b = bands(&ranges, n).expect("a ninth of the vertices are shared: banded");
        let chunks_of = |g: usize| b.groups[g].chunks.clone();
        assert_eq!(
            b.chunk_groups[3].iter().map(|&g| chunks_of(g)).collect::<Vec<_>>(),
            [vec![2, 3], vec![3, 4], vec![3, 4, 5]]
        );
        for v in 0..n {
            let holders: Vec<usize> = (0..10)
                .filter(|&c| (ranges[c].0 as usize..=ranges[c].1 as usize).contains(&v))
                .collect();
            match holders.len() {
                1 => assert!(!b.late[v] && b.group_of(v).is_none(), "vertex {v}"),
                0 => assert!(b.late[v] && b.unused_runs.iter().any(|r| r.contains(&v)), "vertex {v}"),
                _ => {
                    assert!(b.late[v], "vertex {v}");
                    assert_eq!(b.group_of(v).map(chunks_of), Some(holders), "vertex {v}");
                }
            }
            let runs = b
                .chunk_runs
                .iter()
                .chain(&b.unused_runs)
                .chain(b.groups.iter().flat_map(|g| &g.runs));
            assert_eq!(runs.filter(|r| r.contains(&v)).count(), 1, "vertex {v}");
        }
    }

    /// The f32 kernel's `atan2` is within 4 f32 ulps of 1 (4.8e-7; 2.7e-7 measured) of the f64
    /// one over the half circle: dense angles at radii from 1e-6 to 1e6, and the axes exact.
    #[test]
    fn atan2_pos_is_within_a_few_ulps() {
        let mut worst = 0.0f64;
        for k in 0..=200_000 {
            let phi = std::f64::consts::PI * k as f64 / 200_000.0;
            for r in [1e-6, 0.37, 1.0, 3.0e4, 1e6] {
                let (y, x) = ((r * phi.sin()).max(0.0) as f32, (r * phi.cos()) as f32);
                if y == 0.0 && x == 0.0 {
                    continue;
                }
                let exact = (y as f64).atan2(x as f64);
                worst = worst.max((atan2_pos(y, x) as f64 - exact).abs());
            }
        }
        assert!(worst <= 4.0 * f32::EPSILON as f64, "atan2_pos off by {worst:e}");
        assert_eq!(atan2_pos(0.0, 1.0), 0.0);
        assert_eq!(atan2_pos(1.0, 0.0), std::f32::consts::FRAC_PI_2);
        assert_eq!(atan2_pos(0.0, -1.0), std::f32::consts::PI);
    }

    /// `rsqrt` is within 3e-14 relative of `1 / sqrt` over its whole range (2.0e-14 measured).
    #[test]
    fn rsqrt_is_within_3e14() {
        let (lo, hi) = (RSQRT_RANGE.start().log2(), RSQRT_RANGE.end().log2());
        let mut worst = 0.0f64;
        for k in 0..=100_000 {
            let x = (lo + (hi - lo) * k as f64 / 100_000.0).exp2() * (1.0 + 0.3 * ((k * 7919) % 1000) as f64 / 1000.0);
            let x = x.clamp(*RSQRT_RANGE.start(), *RSQRT_RANGE.end());
            let exact = 1.0 / x.sqrt();
            worst = worst.max(((rsqrt(x) - exact) / exact).abs());
        }
        assert!(worst <= 3e-14, "rsqrt off by {worst:e}");
    }

    /// The polynomial `acos` is within 4e-15 of libm's on all of `[-1, 1]` (dense samples, the
    /// branch points 0.5 and -0.5 and the ends included), and the select form is its bits.
    #[test]
    fn acos_matches_libm() {
        let n = 400_000;
        let mut worst = 0.0f64;
        let samples = (0..=n).map(|i| -1.0 + 2.0 * i as f64 / n as f64).chain([
            -1.0,
            -0.5,
            0.5,
            1.0,
            f64::from_bits(0.5f64.to_bits() - 1),
            -1.0 + f64::EPSILON,
        ]);
        for x in samples {
            let (a, b) = (acos(x), acos_select(x));
            assert_eq!(a.to_bits(), b.to_bits(), "acos_select({x})");
            worst = worst.max((a - x.acos()).abs());
        }
        assert!(worst <= 4e-15, "acos off by {worst:e}");
    }
}
