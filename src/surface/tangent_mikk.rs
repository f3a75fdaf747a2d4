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
//!   corners into 2048 slabs and splits them recursively; here the vertices are hashed by value
//!   (`-0.0` as `0.0`, which `==` also equates), once per vertex instead of per corner.
//! - **Neighbours**: bevy sorts all edges (its "pricy one"); here each edge is looked up in the
//!   corner lists of its first vertex (a counting sort by welded vertex).
//! - **Groups and subgroups** are evaluated as soon as each group is complete (nothing later
//!   changes what a group reads), with the projected first-order frames computed once per group
//!   member instead of once per pair, and no allocation per group.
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
//!   that welding is replayed exactly, but only for the few slabs holding candidates.
//!
//! Also not reproduced, and outside relief's inputs: quads, non-finite values (relief rejects
//! them first), and coordinates large enough for bevy's slab split to overflow (relief scales
//! positions near 1 first).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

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

/// One non-degenerate triangle (bevy's `TriangleInfo`, without the quad fields).
#[derive(Clone, Copy)]
struct Tri {
    s: V3,
    t: V3,
    mag_s: f32,
    mag_t: f32,
    /// Original face index.
    face: u32,
    group_with_any: bool,
    orientation_preserving: bool,
    /// Neighbouring good triangle across edge e (vertices e and e + 1), or NONE.
    neighbors: [u32; 3],
    /// Group of each corner, or NONE.
    assigned: [u32; 3],
}

/// A multiply-rotate hasher (FxHash's constant) for the weld table: keys are already
/// well-mixed float bits, and SipHash would cost more than the rest of the weld.
#[derive(Default)]
struct FxHasher(u64);
impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.write_u64(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        for b in chunks.remainder() {
            self.write_u64(*b as u64);
        }
    }
    #[inline(always)]
    fn write_u32(&mut self, i: u32) {
        self.write_u64(i as u64);
    }
    #[inline(always)]
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// Float bits with `-0.0` folded into `0.0` (MikkTSpace welds with `==`).
#[inline(always)]
fn key_bits(x: f32) -> u32 {
    if x == 0.0 { 0 } else { x.to_bits() }
}

/// Per-corner MikkTSpace results (`tangent_encoded`, or `None` where MikkTSpace gives none),
/// identical to `bevy_mikktspace::generate_tangents` on the same faces; `None` for an input
/// with one of the quirks of the module doc.
pub(super) fn generate(input: &Input) -> Option<Vec<Option<[f32; 4]>>> {
    let Input {
        positions,
        normals,
        uvs,
        indices,
    } = *input;
    let faces = indices.len() / 3;
    let n = positions.len();
    // bevy's slab split stops welding where coordinates overflow; relief scales them near 1.
    if positions.iter().flatten().any(|x| !(x.abs() < 1e30)) {
        return None;
    }

    // Weld classes: the first vertex index with the same (position, normal, uv).
    let mut class: Vec<u32> = Vec::with_capacity(n);
    {
        let mut seen: HashMap<[u64; 4], u32, BuildHasherDefault<FxHasher>> =
            HashMap::with_capacity_and_hasher(n, Default::default());
        for v in 0..n {
            let (p, q, w) = (positions[v], normals[v], uvs[v]);
            let pair = |a: f32, b: f32| (key_bits(a) as u64) << 32 | key_bits(b) as u64;
            let key = [pair(p[0], p[1]), pair(p[2], q[0]), pair(q[1], q[2]), pair(w[0], w[1])];
            class.push(*seen.entry(key).or_insert(v as u32));
        }
    }

    // Triangle info, good triangles in face order; degenerate faces listed apart.
    let mut tris: Vec<Tri> = Vec::with_capacity(faces);
    let mut degenerate: Vec<u32> = Vec::new();
    for f in 0..faces {
        let idx = [indices[3 * f], indices[3 * f + 1], indices[3 * f + 2]].map(|i| i as usize);
        let p = idx.map(|i| positions[i]);
        if p[0] == p[1] || p[1] == p[2] || p[2] == p[0] {
            degenerate.push(f as u32);
            continue;
        }
        let v = p.map(V3::new);
        let tx = idx.map(|i| uvs[i]);
        let d_tx = [1, 2].map(|t| [0, 1].map(|i| tx[t][i] - tx[0][i]));
        let d_v = [v[1].sub(v[0]), v[2].sub(v[0])];
        let signed_area_double = d_tx[0][0] * d_tx[1][1] - d_tx[0][1] * d_tx[1][0];
        let area_double = signed_area_double.abs();
        let s = d_v[0].scale(d_tx[1][1]).sub(d_v[1].scale(d_tx[0][1]));
        let t = d_v[0].scale(-d_tx[1][0]).add(d_v[1].scale(d_tx[0][0]));
        let mut tri = Tri {
            s: V3::ZERO,
            t: V3::ZERO,
            mag_s: 0.0,
            mag_t: 0.0,
            face: f as u32,
            group_with_any: true,
            orientation_preserving: signed_area_double > 0.0,
            neighbors: [NONE; 3],
            assigned: [NONE; 3],
        };
        if not_zero(area_double) {
            let sign = if tri.orientation_preserving { 1.0f32 } else { -1.0 };
            tri.s = s.normalized_or_zero().scale(sign);
            tri.t = t.normalized_or_zero().scale(sign);
            tri.mag_s = s.length() / area_double;
            tri.mag_t = t.length() / area_double;
            if not_zero(tri.mag_s) && not_zero(tri.mag_t) {
                tri.group_with_any = false;
            }
        }
        tris.push(tri);
    }
    let good = tris.len();
    // Welded vertex of each good corner.
    let cls: Vec<u32> = tris
        .iter()
        .flat_map(|t| {
            let f = t.face as usize;
            [0, 1, 2].map(|i| class[indices[3 * f + i] as usize])
        })
        .collect();

    // Good corners per welded vertex (counting sort, in corner order).
    let mut start = vec![0u32; n + 1];
    for &c in &cls {
        start[c as usize + 1] += 1;
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut corners_of = vec![0u32; cls.len()];
    for (k, &c) in cls.iter().enumerate() {
        corners_of[fill[c as usize] as usize] = k as u32;
        fill[c as usize] += 1;
    }
    drop(fill);

    // Neighbours: the other good triangle holding both ends of an edge, if it runs the other
    // way. An edge in three or more good triangles is one of the order-dependent cases.
    for g in 0..good {
        for e in 0..3 {
            if tris[g].neighbors[e] != NONE {
                continue;
            }
            let (a, b) = (cls[3 * g + e], cls[3 * g + (e + 1) % 3]);
            let mut count = 1;
            let mut found = None;
            for &k in &corners_of[start[a as usize] as usize..start[a as usize + 1] as usize] {
                let (g2, i2) = (k as usize / 3, k as usize % 3);
                if g2 == g {
                    continue;
                }
                if cls[3 * g2 + (i2 + 2) % 3] == b {
                    // g2's edge (i2 + 2) runs b -> a: opposite, a neighbour.
                    count += 1;
                    found = Some((g2, (i2 + 2) % 3));
                } else if cls[3 * g2 + (i2 + 1) % 3] == b {
                    count += 1;
                }
            }
            if count > 2 {
                return None;
            }
            if let Some((g2, e2)) = found {
                tris[g].neighbors[e] = g2 as u32;
                tris[g2].neighbors[e2] = g as u32;
            }
        }
    }

    if !edge_sort_quirk_is_harmless(input, &tris, &cls, &class, &degenerate) {
        return None;
    }

    // Groups (bevy's build_4_rule_groups) and their tangent spaces, group by group.
    let mut out: Vec<Option<([f32; 3], bool)>> = vec![None; 3 * faces];
    let mut members: Vec<u32> = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    let mut projected: Vec<(V3, V3)> = Vec::new();
    let mut subgroups: Vec<(Vec<u32>, V3)> = Vec::new();
    let mut scratch: Vec<u32> = Vec::new();
    let mut group_id = 0u32;
    for g in 0..good {
        for i in 0..3 {
            let tri = &tris[g];
            if tri.group_with_any || tri.assigned[i] != NONE {
                continue;
            }
            let id = group_id;
            group_id += 1;
            let rep = cls[3 * g + i];
            let orientation = tri.orientation_preserving;
            members.clear();
            members.push(g as u32);
            tris[g].assigned[i] = id;
            // bevy recurses into neighbours [(i + 2) % 3, i], depth first: a stack popped in
            // that order visits the same triangles in the same order.
            stack.clear();
            for e in [i, (i + 2) % 3] {
                let nb = tris[g].neighbors[e];
                if nb != NONE {
                    stack.push(nb);
                }
            }
            while let Some(t) = stack.pop() {
                let t = t as usize;
                let j = (0..3)
                    .find(|&j| cls[3 * t + j] == rep)
                    .expect("a neighbour shares the vertex");
                let info = &mut tris[t];
                if info.assigned[j] != NONE {
                    continue;
                }
                if info.group_with_any && info.assigned == [NONE; 3] {
                    // The first group to reach a group-with-anything triangle sets its orientation.
                    info.orientation_preserving = orientation;
                }
                if info.orientation_preserving != orientation {
                    continue;
                }
                members.push(t as u32);
                info.assigned[j] = id;
                for e in [j, (j + 2) % 3] {
                    let nb = info.neighbors[e];
                    if nb != NONE {
                        stack.push(nb);
                    }
                }
            }

            // bevy's generate_tangent_spaces for this group (linear threshold -1).
            let nrm = V3::new(normals[rep as usize]);
            projected.clear();
            projected.extend(members.iter().map(|&m| {
                let b = &tris[m as usize];
                (
                    b.s.project(nrm).normalized_or_zero(),
                    b.t.project(nrm).normalized_or_zero(),
                )
            }));
            subgroups.clear();
            for (ai, &a) in members.iter().enumerate() {
                let ta = &tris[a as usize];
                let (s_a, t_a) = projected[ai];
                scratch.clear();
                scratch.extend(members.iter().enumerate().filter_map(|(bi, &b)| {
                    let tb = &tris[b as usize];
                    let (s_b, t_b) = projected[bi];
                    let meets = s_a.dot(s_b) > -1.0 && t_a.dot(t_b) > -1.0;
                    (ta.group_with_any || tb.group_with_any || a == b || meets).then_some(b)
                }));
                scratch.sort_unstable();
                let value = match subgroups.iter().find(|(m, _)| *m == scratch) {
                    Some(&(_, value)) => value,
                    None => {
                        let value = evaluate(&scratch, &tris, &cls, rep, nrm, input);
                        subgroups.push((scratch.clone(), value));
                        value
                    }
                };
                let corner = (0..3).find(|&j| ta.assigned[j] == id).expect("member corner");
                out[3 * ta.face as usize + corner] = Some(([value.x, value.y, value.z], orientation));
            }
        }
    }

    // Degenerate triangles copy the first good corner of the same welded vertex.
    if !degenerate.is_empty() {
        let mut first_good = vec![NONE; n];
        for (k, &c) in cls.iter().enumerate().rev() {
            first_good[c as usize] = k as u32;
        }
        for &f in &degenerate {
            for i in 0..3 {
                let c = class[indices[3 * f as usize + i] as usize] as usize;
                let k = first_good[c];
                if k != NONE {
                    let src = 3 * tris[k as usize / 3].face as usize + k as usize % 3;
                    out[3 * f as usize + i] = out[src];
                }
            }
        }
    }
    Some(
        out.into_iter()
            .map(|o| o.map(|(s, op)| [s[0], s[1], s[2], if op { 1.0 } else { -1.0 }]))
            .collect(),
    )
}

/// bevy's evaluate_tangent_space: the angle-weighted average of the members' projected frames
/// (only the tangent direction is returned; relief uses nothing else).
fn evaluate(members: &[u32], tris: &[Tri], cls: &[u32], rep: u32, n: V3, input: &Input) -> V3 {
    let mut sum = V3::ZERO;
    for &f in members {
        let tri = &tris[f as usize];
        if tri.group_with_any {
            continue;
        }
        let f = f as usize;
        let i = (0..3).find(|&i| cls[3 * f + i] == rep).expect("member corner");
        let face = tri.face as usize;
        let p = [1, 0, 2].map(|j| V3::new(input.positions[input.indices[3 * face + (i + j) % 3] as usize]));
        let v = [p[0].sub(p[1]), p[2].sub(p[1])].map(|v| v.project(n).normalized_or_zero());
        let cos = v[0].dot(v[1]).clamp(-1.0, 1.0);
        let angle = (cos as f64).acos() as f32;
        sum = sum.add(tri.s.project(n).normalized_or_zero().scale(angle));
    }
    sum.normalized_or_zero()
}

/// bevy numbers corners `face << 2 | vertex` and a welded vertex by one of its corners, chosen
/// by its slab welding. Its edge sort leaves the edges whose smaller end is the largest such
/// number unsorted (see the module doc). Returns whether that chunk cannot change the result:
/// at most two edges, or no edge in it twice.
fn edge_sort_quirk_is_harmless(input: &Input, tris: &[Tri], cls: &[u32], class: &[u32], degenerate: &[u32]) -> bool {
    let good = tris.len();
    if good == 0 {
        return true;
    }
    let indices = input.indices;
    // bevy's corner list: good triangles' corners, then degenerate ones.
    let corner_face = |k: usize| -> usize {
        if k < 3 * good {
            tris[k / 3].face as usize
        } else {
            degenerate[(k - 3 * good) / 3] as usize
        }
    };
    let total = 3 * (good + degenerate.len());
    let number = |k: usize| -> u64 { ((corner_face(k) as u64) << 2) | (k % 3) as u64 };
    let vertex_of = |k: usize| -> usize { indices[3 * corner_face(k) + k % 3] as usize };
    // Smallest and largest corner number per welded vertex (bevy's number lies between), read
    // straight off the index buffer: corner f, i is numbered f << 2 | i.
    let n = input.positions.len();
    let (mut lo, mut hi) = (vec![u64::MAX; n], vec![0u64; n]);
    for (k, &v) in indices.iter().enumerate() {
        let c = class[v as usize] as usize;
        let x = ((k / 3) as u64) << 2 | (k % 3) as u64;
        lo[c] = lo[c].min(x);
        hi[c] = hi[c].max(x);
    }
    let edges = || (0..good).flat_map(|g| (0..3).map(move |e| (cls[3 * g + e], cls[3 * g + (e + 1) % 3])));
    let m_lo = edges()
        .map(|(a, b)| lo[a as usize].min(lo[b as usize]))
        .max()
        .unwrap_or(0);
    // Only welded vertices that can reach m_lo can end the chunk.
    let candidate = |c: u32| hi[c as usize] >= m_lo;
    // Replay bevy's welding for the slabs holding candidates, to get their exact numbers.
    let position = |k: usize| input.positions[vertex_of(k)];
    // The bounding box of all corners is that of the vertices they use.
    let (mut min, mut max) = (
        input.positions[indices[0] as usize],
        input.positions[indices[0] as usize],
    );
    for &v in indices {
        let p = input.positions[v as usize];
        for c in 0..3 {
            min[c] = min[c].min(p[c]);
            max[c] = max[c].max(p[c]);
        }
    }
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
        .filter(|&v| class[v] as usize == v && lo[v] != u64::MAX && candidate(v as u32))
        .map(|v| slab(input.positions[v]))
        .collect();
    slabs.sort_unstable();
    slabs.dedup();
    // One pass gathers the corners of every wanted slab, in corner order (bevy's stable sort).
    let mut buffer_of = vec![u32::MAX; 2048];
    for (i, &s) in slabs.iter().enumerate() {
        buffer_of[s as usize] = i as u32;
    }
    let mut buffers: Vec<Vec<([f32; 3], usize)>> = vec![Vec::new(); slabs.len()];
    let wanted: Vec<u32> = input.positions.iter().map(|&p| buffer_of[slab(p) as usize]).collect();
    for k in 0..total {
        let b = wanted[vertex_of(k)];
        if b != u32::MAX {
            buffers[b as usize].push((position(k), k));
        }
    }
    let mut number_of: HashMap<u32, u64> = HashMap::new();
    for buffer in &mut buffers {
        merge_verts(buffer, &mut |leaf| {
            for &(_, k) in leaf {
                let c = class[vertex_of(k)];
                if candidate(c) {
                    number_of.entry(c).or_insert(number(k));
                }
            }
        });
    }
    let exact = |c: u32| number_of.get(&c).copied();
    // The chunk's smaller end: the largest min over edges between candidates.
    let mut m = 0u64;
    for (a, b) in edges() {
        if let (Some(x), Some(y)) = (exact(a), exact(b)) {
            m = m.max(x.min(y));
        }
    }
    let mut chunk: Vec<(u32, u32)> = edges()
        .filter(|&(a, b)| matches!((exact(a), exact(b)), (Some(x), Some(y)) if x.min(y) == m))
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    if chunk.len() <= 2 {
        return true;
    }
    let len = chunk.len();
    chunk.sort_unstable();
    chunk.dedup();
    chunk.len() == len
}

/// bevy's `merge_verts_fast` split (weld_vertices_legacy.rs), calling `leaf` on each final
/// buffer in its final order (where bevy welds each corner to the first equal one before it).
fn merge_verts(buffer: &mut [([f32; 3], usize)], leaf: &mut impl FnMut(&[([f32; 3], usize)])) {
    if buffer.len() < 2 {
        leaf(buffer);
        return;
    }
    let (mut min, mut max) = (buffer[0].0, buffer[0].0);
    for (p, _) in buffer.iter() {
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
