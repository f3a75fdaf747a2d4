//! MikkTSpace (Mikkelsen 2008) for triangle lists, rebuilt for speed with the same f32 arithmetic,
//! rules and tie-breaking as `bevy_mikktspace` 1.0 (itself byte-compatible with Mikkelsen's C
//! reference), so that it returns the same per-corner tangents bit for bit.
//!
//! Derived from `bevy_mikktspace` (Zlib AND (MIT OR Apache-2.0)), a Rust reimplementation of
//! <https://github.com/mmikk/MikkTSpace>, Copyright (C) 2011 by Morten S. Mikkelsen, under the zlib
//! licence: this is an altered version (plainly marked as such here), and the notice of that
//! licence is kept in `bevy_mikktspace`'s sources.
//!
//! What changes is only how the work is organised, never what is computed:
//! - **Welding** (MikkTSpace merges corners with equal position, normal and uv): bevy sorts all
//!   corners into 2048 slabs and splits them recursively; here the vertices go once each through
//!   an open-addressing table keyed on their bits (`-0.0` as `0.0`, which `==` also equates).
//! - **Neighbours**: bevy sorts all edges (its "pricy one"); here each edge is looked up in the
//!   corner list of its first vertex (one flat counting sort by welded vertex, each entry
//!   carrying its face's other two welded vertices). On the fused path below this happens inside
//!   each fan (the neighbour across v -> b is the fan's corner whose previous vertex is b), with
//!   the manifold test, and no per-face neighbour array is built; otherwise every edge is looked
//!   up on its own, in parallel.
//! - **Groups**: where every good face has a usable uv frame (the common case), no face takes
//!   its orientation from another group, so a welded vertex's groups are the connected
//!   components of its fan; they are found and evaluated per welded vertex, in parallel.
//!   Otherwise groups are walked in bevy's order, on one thread (a group-with-anything face
//!   takes the orientation of the first group that reaches it), and evaluated in parallel
//!   blocks of whole groups. Either way the projected frames and angle weights are computed once
//!   per member instead of once per pair, and the pairwise subgroup test is skipped where all of
//!   a group's frames lie within 84 degrees of one (then every subgroup is the whole group).
//! - **Batched kernels**: the per-face frames and, on the fused path, every corner's projected
//!   frame and angle are computed 32 at a time, gathered into structure of arrays with every
//!   branch a select so that the loops vectorise (compiled for AVX2 where the CPU has it; no FMA,
//!   so the bits are the scalar code's, which a unit test checks).
//! - **The angle's `acos`**: bevy takes `(cos as f64).acos() as f32` (libm). Here it is the
//!   Lengyel kernel's `acos` as selects (a division-free polynomial, at most 8 f64 ulps from
//!   libm's), and its f32 rounding is kept only where the f64 result lies more than 16 ulps from
//!   a midpoint between two f32 values; there both round alike, and elsewhere libm is called.
//!   Checked once over every f32 in [-1, 1] (2,130,706,434 values: 23 go to libm, none
//!   differs); the unit test replays a stride of them and those 23. So the port stays
//!   bit-identical to bevy.
//! - Results come back as the distinct values plus each corner's place among them ([`Corners`]),
//!   not as one option per corner.
//! - Faces keep their index-buffer numbers (degenerate ones are skipped, not compacted), every
//!   per-face and per-corner quantity is one flat array, and the per-face frames are computed
//!   in parallel (rayon; serial below a few thousand items).
//!
//! Two of the C implementation's quirks, which bevy reproduces, depend on an order this port
//! does not rebuild; where an input could hit them, [`generate`] returns `None` and the caller
//! runs `bevy_mikktspace` itself:
//! - an edge shared by three or more non-degenerate triangles (which two become neighbours
//!   depends on the edge sort's order);
//! - the C edge sort's off-by-one (mmikk/MikkTSpace#5): the edges whose smaller welded vertex
//!   (as bevy numbers them) is the largest such vertex are left unsorted, so two halves of one
//!   edge can end up apart and not become neighbours. Where that chunk holds three or more edges
//!   and some edge twice, the input is handed over; otherwise the quirk cannot change anything.
//!   Finding that chunk needs bevy's own vertex numbers, which its welding picks in slab order:
//!   that welding is replayed exactly, but only for the slabs holding candidates, and within
//!   them only down the splits that hold a candidate.
//!
//! Also not reproduced, and outside relief's inputs: quads, non-finite values (relief rejects
//! them first), and coordinates large enough for bevy's slab split to overflow (relief scales
//! positions near 1 first).

use rayon::prelude::*;

/// Per-vertex MikkTSpace inputs, as relief feeds them: scaled positions, unit normals, (u, 1 - v).
pub(super) struct Input<'a> {
    pub positions: &'a [[f32; 3]],
    pub normals: &'a [[f32; 3]],
    pub uvs: &'a [[f32; 2]],
    /// Triangle list, every index in range.
    pub indices: &'a [u32],
}

/// bevy_mikktspace's `Vec3` arithmetic, operation for operation.
#[derive(Clone, Copy, PartialEq, Default)]
struct V3 {
    x: f32,
    y: f32,
    z: f32,
}

impl V3 {
    const ZERO: V3 = V3 { x: 0.0, y: 0.0, z: 0.0 };
    #[inline(always)]
    fn new(a: [f32; 3]) -> V3 {
        V3 {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
    #[inline(always)]
    fn dot(self, o: V3) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn length(self) -> f32 {
        self.dot(self).sqrt()
    }
    #[inline(always)]
    fn normalized_or_zero(self) -> V3 {
        if not_zero(self.x) || not_zero(self.y) || not_zero(self.z) {
            self.scale(self.length().recip())
        } else {
            self
        }
    }
    #[inline(always)]
    fn scale(self, s: f32) -> V3 {
        V3 {
            x: s * self.x,
            y: s * self.y,
            z: s * self.z,
        }
    }
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    /// `v - (n . v) n`, as bevy projects.
    #[inline(always)]
    fn project(self, n: V3) -> V3 {
        self.sub(n.scale(n.dot(self)))
    }
}

#[inline(always)]
fn not_zero(x: f32) -> bool {
    x.abs() > f32::MIN_POSITIVE
}

const NONE: u32 = u32::MAX;

/// [`Face::flags`]: both ends of an edge at one position (no frame, copied from neighbours).
const DEGENERATE: u8 = 1;
/// [`Face::flags`]: no usable uv frame; joins any group that reaches it (bevy's `group_with_any`).
const GROUP_WITH_ANY: u8 = 2;
/// [`Face::flags`]: positive uv area, or the orientation of the first group that reached it.
const ORIENTATION_PRESERVING: u8 = 4;

/// Below this many items a parallel stage runs on the calling thread: rayon's task overhead
/// would cost more than the work.
const MIN_LEN: usize = 4096;

/// Per-face frame (bevy's `TriangleInfo`, without the quad fields, the magnitudes relief does not
/// read and the neighbours and groups, which live in their own arrays).
#[derive(Clone, Copy)]
struct Face {
    s: V3,
    t: V3,
    flags: u8,
}

/// The multiply-rotate step of FxHash, for the weld table: the keys are float bits.
#[inline(always)]
fn fx(h: u64, word: u64) -> u64 {
    (h.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95)
}

/// Float bits with `-0.0` folded into `0.0` (MikkTSpace welds with `==`).
#[inline(always)]
fn key_bits(x: f32) -> u32 {
    if x == 0.0 { 0 } else { x.to_bits() }
}

/// Weld classes: for each vertex the first vertex index with the same position, normal and uv
/// (compared as [`key_bits`]), through an open-addressing table of (hash, vertex) words.
fn weld(input: &Input) -> Vec<u32> {
    let n = input.positions.len();
    let key = |v: usize| -> [u32; 8] {
        let (p, q, w) = (input.positions[v], input.normals[v], input.uvs[v]);
        [p[0], p[1], p[2], q[0], q[1], q[2], w[0], w[1]].map(key_bits)
    };
    let hashes: Vec<u32> = (0..n)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .map(|v| {
            let k = key(v);
            let h = k
                .chunks_exact(2)
                .fold(0u64, |h, w| fx(h, (w[0] as u64) << 32 | w[1] as u64));
            (h >> 32) as u32
        })
        .collect();
    let mask = (2 * n).next_power_of_two().max(16) - 1;
    // (hash << 32 | vertex), or u64::MAX for an empty slot: the hash spares most key reads.
    let mut table = vec![u64::MAX; mask + 1];
    let mut class = Vec::with_capacity(n);
    for (v, &h) in hashes.iter().enumerate() {
        let mut slot = h as usize & mask;
        let mut k = None;
        class.push(loop {
            let e = table[slot];
            if e == u64::MAX {
                table[slot] = (h as u64) << 32 | v as u64;
                break v as u32;
            }
            if (e >> 32) as u32 == h {
                let other = e as u32;
                if key(other as usize) == *k.get_or_insert_with(|| key(v)) {
                    break other;
                }
            }
            slot = (slot + 1) & mask;
        });
    }
    class
}

/// bevy's per-triangle frame (generate_triangle_info_list), operation for operation: the
/// scalar form of [`frame_kernel`], which the tests hold it to.
#[cfg(test)]
fn face_frame(input: &Input, f: usize) -> Face {
    let idx = [0, 1, 2].map(|i| input.indices[3 * f + i] as usize);
    let p = idx.map(|i| input.positions[i]);
    if p[0] == p[1] || p[1] == p[2] || p[2] == p[0] {
        return Face {
            s: V3::ZERO,
            t: V3::ZERO,
            flags: DEGENERATE,
        };
    }
    let v = p.map(V3::new);
    let tx = idx.map(|i| input.uvs[i]);
    let d_tx = [1, 2].map(|t| [0, 1].map(|i| tx[t][i] - tx[0][i]));
    let d_v = [v[1].sub(v[0]), v[2].sub(v[0])];
    let signed_area_double = d_tx[0][0] * d_tx[1][1] - d_tx[0][1] * d_tx[1][0];
    let area_double = signed_area_double.abs();
    let s = d_v[0].scale(d_tx[1][1]).sub(d_v[1].scale(d_tx[0][1]));
    let t = d_v[0].scale(-d_tx[1][0]).add(d_v[1].scale(d_tx[0][0]));
    let preserving = signed_area_double > 0.0;
    let mut face = Face {
        s: V3::ZERO,
        t: V3::ZERO,
        flags: GROUP_WITH_ANY | if preserving { ORIENTATION_PRESERVING } else { 0 },
    };
    if not_zero(area_double) {
        let sign = if preserving { 1.0f32 } else { -1.0 };
        face.s = s.normalized_or_zero().scale(sign);
        face.t = t.normalized_or_zero().scale(sign);
        if not_zero(s.length() / area_double) && not_zero(t.length() / area_double) {
            face.flags &= !GROUP_WITH_ANY;
        }
    }
    face
}

/// How many faces [`frame_kernel`] takes at once.
const FRAME_LANES: usize = 32;

/// [`face_frame`] for the faces `first..first + out.len()` (at most [`FRAME_LANES`]): the same
/// f32 operations in the same order, gathered into structure of arrays with every branch a
/// select, so that the loop vectorises.
#[inline(always)]
fn frame_kernel(input: &Input, first: usize, out: &mut [std::mem::MaybeUninit<Face>]) {
    const L: usize = FRAME_LANES;
    debug_assert!(out.len() <= L);
    // Per lane: the three corners' positions, then their uvs.
    let (mut p, mut w) = ([[[0f32; L]; 3]; 3], [[[0f32; L]; 2]; 3]);
    for j in 0..out.len() {
        for c in 0..3 {
            let v = input.indices[3 * (first + j) + c] as usize;
            let (q, uv) = (input.positions[v], input.uvs[v]);
            (p[c][0][j], p[c][1][j], p[c][2][j]) = (q[0], q[1], q[2]);
            (w[c][0][j], w[c][1][j]) = (uv[0], uv[1]);
        }
    }
    let mut res = [[[0f32; L]; 3]; 2];
    let mut flags = [0u8; L];
    for j in 0..L {
        let v = |c: usize| V3 {
            x: p[c][0][j],
            y: p[c][1][j],
            z: p[c][2][j],
        };
        let (v0, v1, v2) = (v(0), v(1), v(2));
        // `==` on each pair, without short-circuits (so that the loop vectorises).
        let same = |a: V3, b: V3| (a.x == b.x) & (a.y == b.y) & (a.z == b.z);
        let degenerate = same(v0, v1) | same(v1, v2) | same(v2, v0);
        let d_tx = [
            [w[1][0][j] - w[0][0][j], w[1][1][j] - w[0][1][j]],
            [w[2][0][j] - w[0][0][j], w[2][1][j] - w[0][1][j]],
        ];
        let d_v = [v1.sub(v0), v2.sub(v0)];
        let signed_area_double = d_tx[0][0] * d_tx[1][1] - d_tx[0][1] * d_tx[1][0];
        let area_double = signed_area_double.abs();
        let s = d_v[0].scale(d_tx[1][1]).sub(d_v[1].scale(d_tx[0][1]));
        let t = d_v[0].scale(-d_tx[1][0]).add(d_v[1].scale(d_tx[0][0]));
        let preserving = signed_area_double > 0.0;
        let sign = if preserving { 1.0f32 } else { -1.0 };
        let (s_unit, t_unit) = (
            normalized_or_zero_select(s).scale(sign),
            normalized_or_zero_select(t).scale(sign),
        );
        let usable = not_zero(area_double);
        let frame = usable & not_zero(s.length() / area_double) & not_zero(t.length() / area_double);
        let (s, t) = if usable { (s_unit, t_unit) } else { (V3::ZERO, V3::ZERO) };
        (res[0][0][j], res[0][1][j], res[0][2][j]) = if degenerate { (0.0, 0.0, 0.0) } else { (s.x, s.y, s.z) };
        (res[1][0][j], res[1][1][j], res[1][2][j]) = if degenerate { (0.0, 0.0, 0.0) } else { (t.x, t.y, t.z) };
        let good = (if frame { 0 } else { GROUP_WITH_ANY }) | if preserving { ORIENTATION_PRESERVING } else { 0 };
        flags[j] = if degenerate { DEGENERATE } else { good };
    }
    for (j, o) in out.iter_mut().enumerate() {
        let v = |r: usize| V3 {
            x: res[r][0][j],
            y: res[r][1][j],
            z: res[r][2][j],
        };
        o.write(Face {
            s: v(0),
            t: v(1),
            flags: flags[j],
        });
    }
}

/// [`frame_kernel`] compiled for AVX2 (no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn frame_kernel_avx2(input: &Input, first: usize, out: &mut [std::mem::MaybeUninit<Face>]) {
    frame_kernel(input, first, out)
}

/// Every face's [`face_frame`], in parallel blocks of batches.
fn face_frames(input: &Input) -> Vec<Face> {
    let faces = input.indices.len() / 3;
    let mut tris = Vec::with_capacity(faces);
    type One = fn(&Input, usize, &mut [std::mem::MaybeUninit<Face>]);
    let kernel: One = match super::simd() {
        // SAFETY: `simd` detected AVX2 (which AVX-512 implies there) at run time.
        #[cfg(target_arch = "x86_64")]
        super::Simd::Avx512 | super::Simd::Avx2 => |i, f, o| unsafe { frame_kernel_avx2(i, f, o) },
        _ => frame_kernel,
    };
    tris.spare_capacity_mut()[..faces]
        .par_chunks_mut(FRAME_LANES)
        .enumerate()
        .with_min_len(MIN_LEN / FRAME_LANES)
        .for_each(|(b, out)| kernel(input, b * FRAME_LANES, out));
    // SAFETY: every element of the first `faces` was written above.
    unsafe { tris.set_len(faces) };
    tris
}

/// Per-corner MikkTSpace results, kept as the distinct values and each corner's place among
/// them (one corner list of 20-byte options would be the largest array of the run).
pub(super) struct Corners {
    values: Vec<[f32; 4]>,
    /// Per corner, the index of its value, or [`NONE`] where MikkTSpace gives none.
    place: Vec<u32>,
}

impl Corners {
    /// Corner `k`'s `tangent_encoded`, or `None` where MikkTSpace gives none.
    #[inline(always)]
    pub(super) fn get(&self, k: usize) -> Option<[f32; 4]> {
        let m = self.place[k];
        (m != NONE).then(|| self.values[m as usize])
    }
}

/// Per-corner MikkTSpace results (`tangent_encoded`, or `None` where MikkTSpace gives none),
/// identical to `bevy_mikktspace::generate_tangents` on the same faces; `None` for an input
/// with one of the quirks of the module doc.
///
/// Corners are numbered `3 * face + i` throughout; degenerate faces keep their numbers and are
/// skipped, which visits the good ones in bevy's order.
pub(super) fn generate(input: &Input) -> Option<Corners> {
    let Input {
        positions,
        normals,
        indices,
        ..
    } = *input;
    let faces = indices.len() / 3;
    let n = positions.len();
    // bevy's slab split stops welding where coordinates overflow; relief scales them near 1.
    if positions
        .par_iter()
        .with_min_len(MIN_LEN)
        .any(|p| p.iter().any(|x| !(x.abs() < 1e30)))
    {
        return None;
    }
    let class = weld(input);
    let mut tris = face_frames(input);
    // Welded vertex of each corner.
    let cls: Vec<u32> = indices
        .par_iter()
        .with_min_len(MIN_LEN)
        .map(|&i| class[i as usize])
        .collect();
    let is_good = |f: usize| tris[f].flags & DEGENERATE == 0;

    // Good corners per welded vertex (counting sort, in corner order): `start[c]` ends up at the
    // start of c's run after the placing pass has moved each to the next run's start.
    let mut start = vec![0u32; n + 1];
    for f in (0..faces).filter(|&f| is_good(f)) {
        for &c in &cls[3 * f..3 * f + 3] {
            start[c as usize + 1] += 1;
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    // Each entry: the corner, and the welded vertices after and before it in its face.
    let mut corners_of = vec![[0u32; 3]; start[n] as usize];
    // Where each good corner went in `corners_of` (its value's place on the fused path).
    let mut place = vec![NONE; 3 * faces];
    for f in (0..faces).filter(|&f| is_good(f)) {
        let c = &cls[3 * f..3 * f + 3];
        for i in 0..3 {
            let s = &mut start[c[i] as usize];
            corners_of[*s as usize] = [(3 * f + i) as u32, c[(i + 1) % 3], c[(i + 2) % 3]];
            place[3 * f + i] = *s;
            *s += 1;
        }
    }
    start.copy_within(0..n, 1);
    start[0] = 0;

    let (good_faces, degenerate): (Vec<u32>, Vec<u32>) = (0..faces as u32).partition(|&f| is_good(f as usize));
    if !edge_sort_quirk_is_harmless(input, &good_faces, &cls, &class, &degenerate) {
        return None;
    }
    drop(good_faces);
    if !tris
        .par_iter()
        .with_min_len(MIN_LEN)
        .any(|t| t.flags & GROUP_WITH_ANY != 0)
    {
        // Neighbours and the manifold test are found inside each fan there.
        return fused_groups(input, &tris, &start, &corners_of, place, &cls);
    }
    drop(place);

    // Neighbours: the other good face holding both ends of an edge, if it runs the other way.
    // An edge in three or more good faces is one of the order-dependent cases. Each edge finds
    // its own neighbour, so both halves of a pair agree.
    let mut neighbors = vec![[NONE; 3]; faces];
    let manifold = neighbors
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_LEN)
        .all(|(f, nb)| {
            if !is_good(f) {
                return true;
            }
            for e in 0..3 {
                let (a, b) = (cls[3 * f + e] as usize, cls[3 * f + (e + 1) % 3]);
                let (mut count, mut found) = (1, NONE);
                for &[k, next, previous] in &corners_of[start[a] as usize..start[a + 1] as usize] {
                    let g = k / 3;
                    if g as usize == f {
                        continue;
                    }
                    if previous == b {
                        // g's edge before the corner runs b -> a: opposite, a neighbour.
                        count += 1;
                        found = g;
                    } else if next == b {
                        count += 1;
                    }
                }
                if count > 2 {
                    return false;
                }
                nb[e] = found;
            }
            true
        });
    if !manifold {
        return None;
    }
    drop((start, corners_of));

    // Groups (bevy's build_4_rule_groups): the corners of each group, in the order bevy adds
    // them, as runs of `members`; `assigned` holds each corner's place in `members`.
    let mut assigned = vec![NONE; 3 * faces];
    let mut members: Vec<u32> = Vec::with_capacity(3 * faces);
    let mut group_start: Vec<u32> = vec![0];
    let mut group_of: Vec<(u32, bool)> = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    for f in 0..faces {
        if tris[f].flags & (DEGENERATE | GROUP_WITH_ANY) != 0 {
            continue;
        }
        let orientation = tris[f].flags & ORIENTATION_PRESERVING != 0;
        for i in 0..3 {
            if assigned[3 * f + i] != NONE {
                continue;
            }
            let rep = cls[3 * f + i];
            assigned[3 * f + i] = members.len() as u32;
            members.push((3 * f + i) as u32);
            // bevy recurses into neighbours [(i + 2) % 3, i], depth first: a stack popped in
            // that order visits the same faces in the same order.
            stack.clear();
            stack.extend(
                [i, (i + 2) % 3]
                    .map(|e| neighbors[f][e])
                    .into_iter()
                    .filter(|&nb| nb != NONE),
            );
            while let Some(t) = stack.pop() {
                let t = t as usize;
                let j = (0..3)
                    .find(|&j| cls[3 * t + j] == rep)
                    .expect("a neighbour shares the vertex");
                if assigned[3 * t + j] != NONE {
                    continue;
                }
                let face = &mut tris[t];
                if face.flags & GROUP_WITH_ANY != 0 && assigned[3 * t..3 * t + 3] == [NONE; 3] {
                    // The first group to reach a group-with-anything face sets its orientation.
                    face.flags =
                        face.flags & !ORIENTATION_PRESERVING | if orientation { ORIENTATION_PRESERVING } else { 0 };
                }
                if (face.flags & ORIENTATION_PRESERVING != 0) != orientation {
                    continue;
                }
                assigned[3 * t + j] = members.len() as u32;
                members.push((3 * t + j) as u32);
                stack.extend(
                    [j, (j + 2) % 3]
                        .map(|e| neighbors[t][e])
                        .into_iter()
                        .filter(|&nb| nb != NONE),
                );
            }
            group_start.push(members.len() as u32);
            group_of.push((rep, orientation));
        }
    }
    drop((neighbors, stack));

    // Each group's tangent spaces (bevy's generate_tangent_spaces), in blocks of whole groups
    // run in parallel: a group reads only the faces and writes only its own members' values.
    let mut values = vec![[0f32; 4]; members.len()];
    let mut blocks: Vec<(std::ops::Range<usize>, &mut [[f32; 4]])> = Vec::new();
    {
        let mut rest = &mut values[..];
        let mut g = 0;
        while g < group_of.len() {
            let mut h = g + 1;
            while h < group_of.len() && ((group_start[h] - group_start[g]) as usize) < MIN_LEN {
                h += 1;
            }
            let (block, tail) = std::mem::take(&mut rest).split_at_mut((group_start[h] - group_start[g]) as usize);
            blocks.push((g..h, block));
            rest = tail;
            g = h;
        }
    }
    blocks.into_par_iter().for_each(|(groups, out)| {
        let mut scratch = Vec::new();
        let base = group_start[groups.start] as usize;
        for g in groups {
            let (a, b) = (group_start[g] as usize, group_start[g + 1] as usize);
            let (rep, orientation) = group_of[g];
            let n = V3::new(normals[rep as usize]);
            let value = |v: V3| [v.x, v.y, v.z, if orientation { 1.0 } else { -1.0 }];
            group_tangents(input, &tris, &members[a..b], n, &mut scratch, &mut |slot, v| {
                out[a - base + slot] = value(v)
            });
        }
    });
    drop((members, group_start, group_of));

    // Degenerate faces copy the first good corner of the same welded vertex.
    if !degenerate.is_empty() {
        let mut first_good = vec![NONE; n];
        for k in (0..3 * faces).rev() {
            if tris[k / 3].flags & DEGENERATE == 0 {
                first_good[cls[k] as usize] = k as u32;
            }
        }
        for &f in &degenerate {
            for k in 3 * f as usize..3 * f as usize + 3 {
                let src = first_good[cls[k] as usize];
                if src != NONE {
                    assigned[k] = assigned[src as usize];
                }
            }
        }
    }
    drop(tris);
    Some(Corners {
        values,
        place: assigned,
    })
}

/// Groups and their tangent spaces for an input where every good face has a usable uv frame,
/// per welded vertex in parallel. Then no face's orientation depends on which group reaches it
/// first, so bevy's groups at a welded vertex are the connected components of its fan: its good
/// corners, joined across each shared edge (the neighbours are symmetric) between faces of one
/// orientation. Which group finds a component first changes nothing: each group is summed in
/// face order, and `corners_of` lists a vertex's corners in that order already.
fn fused_groups(
    input: &Input,
    tris: &[Face],
    start: &[u32],
    corners_of: &[[u32; 3]],
    mut place: Vec<u32>,
    cls: &[u32],
) -> Option<Corners> {
    let n = start.len() - 1;
    // Values in `corners_of` order, in blocks of whole welded vertices.
    let mut values = vec![[0f32; 4]; corners_of.len()];
    const BLOCK: usize = 2048;
    let mut blocks: Vec<(std::ops::Range<usize>, &mut [[f32; 4]])> = Vec::with_capacity(n / BLOCK + 1);
    {
        let mut rest = &mut values[..];
        for v in (0..n).step_by(BLOCK) {
            let w = (v + BLOCK).min(n);
            let (block, tail) = std::mem::take(&mut rest).split_at_mut((start[w] - start[v]) as usize);
            blocks.push((v..w, block));
            rest = tail;
        }
    }
    let preserving = |f: usize| tris[f].flags & ORIENTATION_PRESERVING != 0;
    // Each worker's buffers, reused from block to block (a fresh one per block would cost a
    // mapping and its page faults: they are a few hundred kB).
    let buffers = || {
        (
            Vec::<u32>::new(),
            Vec::<Member>::new(),
            Vec::<Member>::new(),
            Vec::<u32>::new(),
            Vec::<(u32, u32)>::new(),
        )
    };
    let manifold =
        blocks
            .into_par_iter()
            .try_for_each_init(buffers, |(welded, all, scratch, root, keys), (vertices, out)| {
                let base = start[vertices.start] as usize;
                let end = start[vertices.end] as usize;
                // Every corner's member, computed in batches before the groups are known (a member
                // depends only on its corner and its welded vertex's normal).
                welded.clear();
                for v in vertices.clone() {
                    welded.extend(std::iter::repeat_n(v as u32, (start[v + 1] - start[v]) as usize));
                }
                all.clear();
                all.resize(end - base, Member::default());
                members_of(input, tris, &corners_of[base..end], welded, all);
                for v in vertices {
                    let (a, b) = (start[v] as usize, start[v + 1] as usize);
                    let fan = &corners_of[a..b];
                    // Neighbours, the manifold test and union-find, all within the fan: the face of
                    // corner y is the neighbour across x's edge v -> next_x (bevy's neighbour, the one
                    // `generate` finds for the serial path) iff y's edge into v comes from there
                    // (previous_y == next_x); the edge is in three or more good faces iff two or more
                    // other corners of the fan have next_x next or previous. Every edge of a good face
                    // is tested once, at the fan of its first end.
                    root.clear();
                    root.extend(0..fan.len() as u32);
                    // Large fans look their keys up in a sorted list instead of comparing all pairs.
                    let large = fan.len() > 24;
                    if large {
                        keys.clear();
                        keys.extend(
                            fan.iter()
                                .enumerate()
                                .flat_map(|(y, e)| [(e[2], y as u32), (e[1], y as u32)]),
                        );
                        keys.sort_unstable();
                    }
                    let mut joined = false;
                    for (x, entry) in fan.iter().enumerate() {
                        let next = entry[1];
                        let (mut count, mut found) = (1, NONE);
                        let mut meet = |y: usize, e: &[u32; 3]| {
                            if y != x && (e[2] == next || e[1] == next) {
                                count += 1;
                                if e[2] == next {
                                    found = y as u32;
                                }
                            }
                        };
                        if large {
                            let from = keys.partition_point(|&(k, _)| k < next);
                            for &(_, y) in keys[from..].iter().take_while(|&&(k, _)| k == next) {
                                meet(y as usize, &fan[y as usize]);
                            }
                        } else {
                            for (y, e) in fan.iter().enumerate() {
                                meet(y, e);
                            }
                        }
                        if count > 2 {
                            return Err(());
                        }
                        if found != NONE
                            && preserving(fan[found as usize][0] as usize / 3) == preserving(entry[0] as usize / 3)
                        {
                            let (rx, ry) = (find(root, x as u32), find(root, found));
                            root[rx.max(ry) as usize] = rx.min(ry);
                            joined = true;
                        }
                    }
                    let fan_members = &mut all[a - base..b - base];
                    for (y, m) in fan_members.iter_mut().enumerate() {
                        m.slot = y as u32;
                    }
                    let fan_members = &*fan_members;
                    let w = |x: usize| if preserving(fan[x][0] as usize / 3) { 1.0 } else { -1.0 };
                    // The common case, one component: the fan in order (already sorted by corner).
                    if joined && (1..fan.len()).all(|y| find(root, y as u32) == 0) {
                        let w = w(0);
                        subgroup_tangents(fan_members, &mut |slot, t| {
                            out[a - base + slot] = [t.x, t.y, t.z, w];
                        });
                        continue;
                    }
                    for x in 0..fan.len() {
                        if find(root, x as u32) != x as u32 {
                            continue;
                        }
                        // x is the first corner of its component: gather the component in fan order.
                        scratch.clear();
                        for (y, m) in fan_members.iter().enumerate().skip(x) {
                            if find(root, y as u32) == x as u32 {
                                scratch.push(*m);
                            }
                        }
                        let w = w(x);
                        subgroup_tangents(scratch, &mut |slot, t| {
                            out[a - base + slot] = [t.x, t.y, t.z, w];
                        });
                    }
                }
                Ok(())
            });
    if manifold.is_err() {
        return None;
    }
    // Degenerate faces copy the first good corner of the same welded vertex.
    for f in (0..tris.len()).filter(|&f| tris[f].flags & DEGENERATE != 0) {
        for k in 3 * f..3 * f + 3 {
            let c = cls[k] as usize;
            place[k] = if start[c] < start[c + 1] { start[c] } else { NONE };
        }
    }
    Some(Corners { values, place })
}

/// Union-find root of `x`, halving the path on the way.
fn find(root: &mut [u32], mut x: u32) -> u32 {
    while root[x as usize] != x {
        root[x as usize] = root[root[x as usize] as usize];
        x = root[x as usize];
    }
    x
}

/// One group member, as bevy's subgroup test and evaluate_tangent_space read it.
#[derive(Clone, Copy, Default)]
struct Member {
    /// The member's corner (`3 * face + i`): bevy sorts subgroups by face.
    corner: u32,
    /// Place in the group's member list, where its value goes.
    slot: u32,
    /// The face's s and t projected into the group normal's plane and normalised.
    s: V3,
    t: V3,
    /// The face's angle at the corner, in the same plane (0 for group-with-anything faces).
    angle: f32,
    group_with_any: bool,
}

/// bevy's angle at a corner, `(cos as f64).acos() as f32`, bit for bit: the Lengyel kernel's
/// `acos` as selects ([`super::acos_select`], a polynomial without division, vectorisable, at
/// most 8 f64 ulps from libm's over every f32 input), kept where its f64 result lies more than
/// [`ACOS_MARGIN`] ulps from a midpoint between two f32 values, so that libm's result rounds to
/// the same f32. Returns the angle and whether it must be redone with libm's `acos` instead
/// (about 1 in 10^8 inputs, and NaN).
#[inline(always)]
fn corner_angle(cos: f32) -> (f32, bool) {
    let r = super::acos_select(cos as f64);
    // The low 29 bits of an f64 are those an f32 drops; 1 << 28 is the rounding midpoint.
    let low = r.to_bits() & ((1 << 29) - 1);
    (r as f32, !(low.abs_diff(1 << 28) > ACOS_MARGIN && cos.abs() <= 1.0))
}

/// How many f64 ulps [`corner_angle`]'s result must keep from an f32 rounding midpoint: it is
/// at most 8 ulps from libm's (measured over all f32 inputs), so 16 leaves room. If
/// [`super::acos_select`] changes, that measurement must be redone.
const ACOS_MARGIN: u64 = 16;

/// The angle with libm's `acos`, exactly as bevy computes it.
#[inline(never)]
fn corner_angle_libm(cos: f32) -> f32 {
    (cos as f64).acos() as f32
}

/// [`V3::normalized_or_zero`] with its branch as a select (the same operations), for kernels.
#[inline(always)]
fn normalized_or_zero_select(v: V3) -> V3 {
    let scaled = v.scale(v.length().recip());
    if not_zero(v.x) | not_zero(v.y) | not_zero(v.z) {
        scaled
    } else {
        v
    }
}

/// Member `k` of a group with normal `n`, as bevy's evaluate_tangent_space reads it: the face's
/// s and t projected into the normal's plane and normalised, and the face's angle at the corner
/// in that plane (0 for group-with-anything faces). `slot` is left 0.
#[inline(always)]
fn member(input: &Input, tris: &[Face], k: u32, n: V3) -> Member {
    let (f, i) = (k as usize / 3, k as usize % 3);
    let face = &tris[f];
    let group_with_any = face.flags & GROUP_WITH_ANY != 0;
    let angle = if group_with_any {
        0.0
    } else {
        let corner = |j: usize| V3::new(input.positions[input.indices[3 * f + (i + j) % 3] as usize]);
        let p = [corner(1), corner(0), corner(2)];
        let v = [p[0].sub(p[1]), p[2].sub(p[1])].map(|v| v.project(n).normalized_or_zero());
        let cos = v[0].dot(v[1]).clamp(-1.0, 1.0);
        match corner_angle(cos) {
            (angle, false) => angle,
            (_, true) => corner_angle_libm(cos),
        }
    };
    Member {
        corner: k,
        slot: 0,
        s: face.s.project(n).normalized_or_zero(),
        t: face.t.project(n).normalized_or_zero(),
        angle,
        group_with_any,
    }
}

/// How many corners [`member_kernel`] takes at once.
const KERNEL_LANES: usize = 32;

/// [`member`] for up to [`KERNEL_LANES`] corners (`corners[j][0]`) at once, corner `j` with the
/// normal of welded vertex `vertices[j]`, into `out` (slots left 0): the same f32 operations in
/// the same order, gathered into structure of arrays with every branch a select, so that the
/// loop vectorises; the rare angles [`corner_angle`] cannot vouch for are redone with libm.
#[inline(always)]
fn member_kernel(input: &Input, tris: &[Face], corners: &[[u32; 3]], vertices: &[u32], out: &mut [Member]) {
    const L: usize = KERNEL_LANES;
    let count = corners.len();
    debug_assert!(count <= L && vertices.len() == count && out.len() == count);
    // Per lane: s, t, the normal, the corner and its next and previous corner's positions.
    let mut g = [[[0f32; L]; 3]; 6];
    let mut gwa = [false; L];
    for (j, (entry, &v)) in corners.iter().zip(vertices).enumerate() {
        let k = entry[0] as usize;
        let (f, i) = (k / 3, k % 3);
        let face = &tris[f];
        gwa[j] = face.flags & GROUP_WITH_ANY != 0;
        let corner = |d: usize| input.positions[input.indices[3 * f + (i + d) % 3] as usize];
        let n = input.normals[v as usize];
        let rows = [
            [face.s.x, face.s.y, face.s.z],
            [face.t.x, face.t.y, face.t.z],
            n,
            corner(0),
            corner(1),
            corner(2),
        ];
        for (r, row) in rows.iter().enumerate() {
            for c in 0..3 {
                g[r][c][j] = row[c];
            }
        }
    }
    let mut res = [[[0f32; L]; 3]; 2];
    let mut angles = [0f32; L];
    let mut redo = [false; L];
    let mut cosines = [0f32; L];
    for j in 0..L {
        let v = |r: usize| V3 {
            x: g[r][0][j],
            y: g[r][1][j],
            z: g[r][2][j],
        };
        let n = v(2);
        let project = |x: V3| normalized_or_zero_select(x.project(n));
        let (s, t) = (project(v(0)), project(v(1)));
        let (p1, p0, p2) = (v(4), v(3), v(5));
        let e = [project(p1.sub(p0)), project(p2.sub(p0))];
        let cos = e[0].dot(e[1]).clamp(-1.0, 1.0);
        let (angle, again) = corner_angle(cos);
        (res[0][0][j], res[0][1][j], res[0][2][j]) = (s.x, s.y, s.z);
        (res[1][0][j], res[1][1][j], res[1][2][j]) = (t.x, t.y, t.z);
        angles[j] = if gwa[j] { 0.0 } else { angle };
        redo[j] = again & !gwa[j];
        cosines[j] = cos;
    }
    for (j, (o, entry)) in out.iter_mut().zip(corners).enumerate() {
        let v = |r: usize| V3 {
            x: res[r][0][j],
            y: res[r][1][j],
            z: res[r][2][j],
        };
        *o = Member {
            corner: entry[0],
            slot: 0,
            s: v(0),
            t: v(1),
            angle: if redo[j] {
                corner_angle_libm(cosines[j])
            } else {
                angles[j]
            },
            group_with_any: gwa[j],
        };
    }
}

/// [`member_kernel`] compiled for AVX2 (no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn member_kernel_avx2(input: &Input, tris: &[Face], corners: &[[u32; 3]], vertices: &[u32], out: &mut [Member]) {
    member_kernel(input, tris, corners, vertices, out)
}

/// [`member_kernel`] compiled for AVX-512 (16 f32 and 8 f64 lanes; no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f")]
fn member_kernel_avx512(input: &Input, tris: &[Face], corners: &[[u32; 3]], vertices: &[u32], out: &mut [Member]) {
    member_kernel(input, tris, corners, vertices, out)
}

/// [`member`] for every corner of `corners` (`vertices[j]` the welded vertex of corner `j`).
fn members_of(input: &Input, tris: &[Face], corners: &[[u32; 3]], vertices: &[u32], out: &mut [Member]) {
    type One = fn(&Input, &[Face], &[[u32; 3]], &[u32], &mut [Member]);
    let kernel: One = match super::simd() {
        // SAFETY (both): `simd` detected the features at run time (AVX-512 with AVX2).
        #[cfg(target_arch = "x86_64")]
        super::Simd::Avx512 => |i, t, c, v, o| unsafe { member_kernel_avx512(i, t, c, v, o) },
        #[cfg(target_arch = "x86_64")]
        super::Simd::Avx2 => |i, t, c, v, o| unsafe { member_kernel_avx2(i, t, c, v, o) },
        _ => member_kernel,
    };
    let chunks = corners
        .chunks(KERNEL_LANES)
        .zip(vertices.chunks(KERNEL_LANES))
        .zip(out.chunks_mut(KERNEL_LANES));
    for ((c, v), o) in chunks {
        kernel(input, tris, c, v, o);
    }
}

/// bevy's generate_tangent_spaces for one group (linear threshold -1) with normal `n`: each
/// member's subgroup (the members whose projected frames are not opposite to its own, plus the
/// group-with-anything ones) averaged by evaluate_tangent_space, passed to `put` with the
/// member's slot. Only the tangent direction is computed (relief uses nothing else).
fn group_tangents(
    input: &Input,
    tris: &[Face],
    members: &[u32],
    n: V3,
    scratch: &mut Vec<Member>,
    put: &mut impl FnMut(usize, V3),
) {
    scratch.clear();
    scratch.extend(members.iter().enumerate().map(|(slot, &k)| Member {
        slot: slot as u32,
        ..member(input, tris, k, n)
    }));
    // bevy sums each subgroup in face order.
    scratch.sort_unstable_by_key(|m| m.corner);
    subgroup_tangents(scratch, put);
}

/// [`group_tangents`] on its members, sorted by corner (face order).
fn subgroup_tangents(members: &[Member], put: &mut impl FnMut(usize, V3)) {
    let sum = |include: &dyn Fn(&Member) -> bool| {
        members
            .iter()
            .filter(|b| !b.group_with_any && include(b))
            .fold(V3::ZERO, |sum, b| sum.add(b.s.scale(b.angle)))
            .normalized_or_zero()
    };
    // Almost always every pair meets bevy's test (dot products > -1), so every subgroup is the
    // whole group. That is certain when all frames lie within 84 degrees of the first one: then
    // no two are more than 169 degrees apart, and their f32 dot products are near -0.98 at worst.
    let mut frames = members.iter().filter(|m| !m.group_with_any);
    let close = match frames.clone().next() {
        None => true,
        Some(d) => frames.all(|m| {
            let unit = |v: V3| (v.dot(v) - 1.0).abs() < 1e-3;
            unit(m.s) && unit(m.t) && m.s.dot(d.s) > 0.1 && m.t.dot(d.t) > 0.1
        }),
    };
    if close {
        let value = sum(&|_| true);
        for m in members {
            put(m.slot as usize, value);
        }
        return;
    }
    for a in members {
        let meets = |b: &Member| {
            a.group_with_any || b.group_with_any || a.corner == b.corner || (a.s.dot(b.s) > -1.0 && a.t.dot(b.t) > -1.0)
        };
        put(a.slot as usize, sum(&meets));
    }
}

/// bevy numbers corners `face << 2 | vertex` and a welded vertex by one of its corners, chosen
/// by its slab welding. Its edge sort leaves the edges whose smaller end is the largest such
/// number unsorted (see the module doc). Returns whether that chunk cannot change the result:
/// at most two edges, or no edge in it twice.
fn edge_sort_quirk_is_harmless(
    input: &Input,
    good_faces: &[u32],
    cls: &[u32],
    class: &[u32],
    degenerate: &[u32],
) -> bool {
    if good_faces.is_empty() {
        return true;
    }
    let Input { positions, indices, .. } = *input;
    let n = positions.len();
    let edge = |f: u32, e: usize| (cls[3 * f as usize + e], cls[3 * f as usize + (e + 1) % 3]);
    // First and last corner of each welded vertex in the index buffer (bevy's number lies
    // between; corner f, i is numbered f << 2 | i, in the same order).
    let (mut lo, mut hi) = (vec![NONE; n], vec![0u32; n]);
    for (k, &c) in cls.iter().enumerate() {
        let c = c as usize;
        if lo[c] == NONE {
            lo[c] = k as u32;
        }
        hi[c] = k as u32;
    }
    // Walked from the last face back: a face's edges have min(lo) <= lo of its last corner <=
    // its own last corner, so once that falls below the best found no earlier face can beat it.
    let mut m_lo = 0;
    for &f in good_faces.iter().rev() {
        if 3 * f + 2 < m_lo {
            break;
        }
        for e in 0..3 {
            let (a, b) = edge(f, e);
            m_lo = m_lo.max(lo[a as usize].min(lo[b as usize]));
        }
    }
    // Only welded vertices that can reach m_lo can end the chunk.
    let candidate = |c: usize| lo[c] != NONE && hi[c] >= m_lo;
    // Replay bevy's welding for the slabs holding candidates, to get their exact numbers. The
    // bounding box of all corners is that of the welded vertices they use (a welded vertex has
    // its members' position, up to the sign of zero, which the box does not see).
    let first = positions[indices[0] as usize];
    let (min, max) = (0..n)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .filter(|&v| lo[v] != NONE)
        .fold(
            || (first, first),
            |(mut min, mut max), v| {
                let p = positions[v];
                for c in 0..3 {
                    min[c] = min[c].min(p[c]);
                    max[c] = max[c].max(p[c]);
                }
                (min, max)
            },
        )
        .reduce(
            || (first, first),
            |(a, b), (c, d)| ([0, 1, 2].map(|i| a[i].min(c[i])), [0, 1, 2].map(|i| b[i].max(d[i]))),
        );
    let d = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    let axis = if d[1] > d[0] && d[1] > d[2] {
        1
    } else if d[2] > d[0] {
        2
    } else {
        0
    };
    let slab = |p: [f32; 3]| -> u16 {
        let t = (p[axis] - min[axis]) / d[axis];
        ((2048.0 * t.clamp(0.0, 1.0)) as u16).clamp(0, 2047)
    };
    let mut slabs: Vec<u16> = (0..n)
        .filter(|&v| class[v] as usize == v && candidate(v))
        .map(|v| slab(positions[v]))
        .collect();
    slabs.sort_unstable();
    slabs.dedup();
    // One pass gathers the corners of every wanted slab, in bevy's corner order (good faces,
    // then degenerate ones; its sort is stable).
    let mut buffer_of = vec![NONE; 2048];
    for (i, &s) in slabs.iter().enumerate() {
        buffer_of[s as usize] = i as u32;
    }
    let wanted: Vec<u32> = positions
        .par_iter()
        .with_min_len(MIN_LEN)
        .map(|&p| buffer_of[slab(p) as usize])
        .collect();
    let list: Vec<u32> = good_faces.iter().chain(degenerate).copied().collect();
    let mut buffers: Vec<Vec<WeldEntry>> = vec![Vec::new(); slabs.len()];
    // The good faces with a candidate corner: only their edges can join two candidates.
    let mut near: Vec<u32> = Vec::new();
    for (g, &f) in list.iter().enumerate() {
        for i in 0..3 {
            let v = indices[3 * f as usize + i] as usize;
            if wanted[v] != NONE {
                let wanted_corner = candidate(class[v] as usize);
                buffers[wanted[v] as usize].push((positions[v], (3 * g + i) as u32, wanted_corner));
                if wanted_corner && g < good_faces.len() && near.last() != Some(&f) {
                    near.push(f);
                }
            }
        }
    }
    // bevy's number of each candidate welded vertex, u64::MAX elsewhere.
    let mut number_of = vec![u64::MAX; n];
    for buffer in &mut buffers {
        merge_verts(buffer, &mut |leaf| {
            for &(_, k, _) in leaf {
                let k = k as usize;
                let face = list[k / 3] as usize;
                let c = class[indices[3 * face + k % 3] as usize] as usize;
                if candidate(c) && number_of[c] == u64::MAX {
                    number_of[c] = (face as u64) << 2 | (k % 3) as u64;
                }
            }
        });
    }
    // The chunk's smaller end: the largest min over edges between candidates.
    let exact = |f: u32, e: usize| {
        let (a, b) = edge(f, e);
        let (x, y) = (number_of[a as usize], number_of[b as usize]);
        (x != u64::MAX && y != u64::MAX).then_some(x.min(y))
    };
    let edges = || near.iter().flat_map(|&f| (0..3).map(move |e| (f, e)));
    let m = edges().filter_map(|(f, e)| exact(f, e)).max().unwrap_or(0);
    let mut chunk: Vec<(u32, u32)> = edges()
        .filter(|&(f, e)| exact(f, e) == Some(m))
        .map(|(f, e)| {
            let (a, b) = edge(f, e);
            (a.min(b), a.max(b))
        })
        .collect();
    if chunk.len() <= 2 {
        return true;
    }
    let len = chunk.len();
    chunk.sort_unstable();
    chunk.dedup();
    chunk.len() == len
}

/// One corner in bevy's weld: its position, its place in bevy's corner list, and whether its
/// welded vertex is wanted.
type WeldEntry = ([f32; 3], u32, bool);

/// bevy's `merge_verts_fast` split (weld_vertices_legacy.rs), calling `leaf` on each final
/// buffer in its final order (where bevy welds each corner to the first equal one before it).
/// Only buffers holding a wanted corner are split further: how one is split depends on nothing
/// outside it, so the leaves that hold wanted corners come out as bevy's do.
fn merge_verts(buffer: &mut [WeldEntry], leaf: &mut impl FnMut(&[WeldEntry])) {
    if !buffer.iter().any(|e| e.2) {
        return;
    }
    if buffer.len() < 2 {
        leaf(buffer);
        return;
    }
    let (mut min, mut max) = (buffer[0].0, buffer[0].0);
    for (p, _, _) in buffer.iter() {
        for c in 0..3 {
            min[c] = min[c].min(p[c]);
            max[c] = max[c].max(p[c]);
        }
    }
    let d = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    let c = if d[1] > d[0] && d[1] > d[2] {
        1
    } else if d[2] > d[0] {
        2
    } else {
        0
    };
    let sep = 0.5f32 * (max[c] + min[c]);
    if !sep.is_finite() {
        // bevy stops without welding; relief's scaled, finite positions never get here.
        leaf(buffer);
        return;
    }
    if !(min[c] < sep && sep < max[c]) {
        leaf(buffer);
        return;
    }
    let mut unsorted = 0..buffer.len();
    while unsorted.len() >= 2 {
        let a = unsorted.find(|&i| buffer[i].0[c] >= sep);
        let b = (&mut unsorted).rev().find(|&i| buffer[i].0[c] < sep);
        unsorted = match (a, b) {
            (Some(a), Some(b)) => {
                buffer.swap(a, b);
                (a + 1)..b
            }
            (None, Some(b)) => unsorted.start..(b + 1),
            (Some(a), None) => a..(a + 1),
            (None, None) => unsorted,
        };
    }
    let partition = if !unsorted.is_empty() && buffer[unsorted.start].0[c] < sep {
        unsorted.start + 1
    } else {
        unsorted.start
    };
    let (lesser, greater) = buffer.split_at_mut(partition);
    merge_verts(lesser, leaf);
    merge_verts(greater, leaf);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random f32 positions and uvs from a small set of values (so that corners coincide, uv
    /// areas vanish and edges are tiny or huge), every face's corners drawn from them; positions
    /// scaled by a per-seed factor.
    /// Positions, normals, uvs and indices.
    type Arrays = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<u32>);

    fn random_input(seed: u64, vertices: usize, faces: usize) -> Arrays {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let values = [0.0f32, -0.0, 1.0, -1.0, 0.5, 1e-20, -3e-39, 0.1, 0.3, 1e7, 0.70710677];
        let value = |next: &mut dyn FnMut() -> u32| {
            let r = next();
            if r.is_multiple_of(3) {
                values[(r / 3) as usize % values.len()]
            } else {
                (r % 2001) as f32 / 1000.0 - 1.0
            }
        };
        // Some meshes at tiny scales, down to subnormals (where a uv frame's `|s| / area` vanishes).
        let scale = [1.0, 1e-30, 1e-39][seed as usize % 3];
        let positions = (0..vertices)
            .map(|_| [0; 3].map(|_| scale * value(&mut next)))
            .collect();
        let normals = (0..vertices)
            .map(|_| {
                let n = [0; 3].map(|_| value(&mut next));
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if l > 0.0 && l.is_finite() {
                    n.map(|x| x / l)
                } else {
                    [0.0, 0.0, 1.0]
                }
            })
            .collect();
        let uvs = (0..vertices).map(|_| [0; 2].map(|_| value(&mut next))).collect();
        let indices = (0..3 * faces).map(|_| next() % vertices as u32).collect();
        (positions, normals, uvs, indices)
    }

    /// The batched kernels give the scalar code's bits, face by face and corner by corner.
    #[test]
    fn kernels_match_the_scalar_code_bit_for_bit() {
        let bits = |v: V3| [v.x, v.y, v.z].map(f32::to_bits);
        for seed in 0..40 {
            let (positions, normals, uvs, indices) = random_input(seed, 12, 200);
            let input = Input {
                positions: &positions,
                normals: &normals,
                uvs: &uvs,
                indices: &indices,
            };
            let tris = face_frames(&input);
            for (f, face) in tris.iter().enumerate() {
                let scalar = face_frame(&input, f);
                assert_eq!(face.flags, scalar.flags, "seed {seed} face {f}");
                assert_eq!(
                    (bits(face.s), bits(face.t)),
                    (bits(scalar.s), bits(scalar.t)),
                    "seed {seed} face {f}"
                );
            }
            let corners: Vec<[u32; 3]> = (0..indices.len() as u32).map(|k| [k, 0, 0]).collect();
            let welded: Vec<u32> = indices.clone();
            let mut out = vec![Member::default(); corners.len()];
            members_of(&input, &tris, &corners, &welded, &mut out);
            for (k, m) in out.iter().enumerate() {
                let scalar = member(&input, &tris, k as u32, V3::new(normals[welded[k] as usize]));
                assert_eq!(m.group_with_any, scalar.group_with_any, "seed {seed} corner {k}");
                assert_eq!(m.angle.to_bits(), scalar.angle.to_bits(), "seed {seed} corner {k}");
                assert_eq!(
                    (bits(m.s), bits(m.t)),
                    (bits(scalar.s), bits(scalar.t)),
                    "seed {seed} corner {k}"
                );
            }
        }
    }

    /// bevy's angle with its fallback taken where [`corner_angle`] asks for it.
    fn angle(cos: f32) -> f32 {
        match corner_angle(cos) {
            (a, false) => a,
            (_, true) => corner_angle_libm(cos),
        }
    }

    /// Every f32 in [-1, 1] was checked once (2,130,706,434 values; with the polynomial `acos`
    /// at most 8 f64 ulps from libm's, 23 redone with libm, none different); here a stride
    /// through all of them, the ends and the cut at 0.5 of the two formulas, and those 23, which
    /// lie within the margin of an f32 rounding midpoint.
    #[test]
    fn corner_angle_is_libm_acos_bit_for_bit() {
        let near_midpoint: [u32; 23] = [
            0xbf006330, 0xbe75ceee, 0xbe6dff37, 0xbe668cd1, 0xbd56bd25, 0xbc406ccd, 0xba9d5f75, 0xba66deed, 0xb3ddde97,
            0x328885a1, 0x328885a2, 0x328885a3, 0x328885a4, 0x328885a5, 0x39825222, 0x39826222, 0x3a6a490f, 0x3a9e4c86,
            0x3b7d281b, 0x3bc1dfd8, 0x3c8a2f9b, 0x3db6ec75, 0x3e0b7255,
        ];
        for bits in near_midpoint {
            let cos = f32::from_bits(bits);
            assert!(corner_angle(cos).1, "{cos:e} is near a midpoint: it must be redone");
            assert_eq!(angle(cos).to_bits(), corner_angle_libm(cos).to_bits(), "{cos:e}");
        }
        let ends = [-1.0f32, -0.5, 0.0, 0.5, 1.0]
            .into_iter()
            .flat_map(|x| (-2000i32..=2000).map(move |d| f32::from_bits((x.to_bits() as i32 + d) as u32)));
        // Positive floats 0..=1 have bits 0..=0x3f80_0000, negative ones the same with the sign bit.
        let stride = (0..=0x3f80_0000u32).step_by(997).flat_map(|b| [b, b | 0x8000_0000]);
        let mut checked = 0;
        for cos in ends.chain(stride.map(f32::from_bits)).filter(|c| c.abs() <= 1.0) {
            assert_eq!(angle(cos).to_bits(), corner_angle_libm(cos).to_bits(), "{cos:e}");
            checked += 1;
        }
        assert!(checked > 2_000_000);
    }
}
