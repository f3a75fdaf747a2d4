//! Acceleration data for the searches that skip empty space: a maximum-height pyramid
//! (Tevs, Ihrke and Seidel 2008, "Maximum mipmaps for fast, accurate, and scalable dynamic
//! height field rendering") and a conservative cone map (Dummer 2006, "Cone step mapping";
//! built as Valasek and Ban 2022, "Quick cone map generation on the GPU", do it: a traversal
//! of the max pyramid per cell instead of the O(N^4) brute force).
//!
//! Both are defined on the **bilinear cells** of the height field, not on its texels: cell
//! `(i, j)` is the square between the centres of texels `(i, j)` and `(i + 1, j + 1)` (wrapped,
//! the sampler's repeat mode), uv `[(i + 0.5) / w, (i + 1.5) / w] x [(j + 0.5) / h, (j + 1.5) / h]`.
//! On a cell the filtered surface is one bilinear patch, bounded by its four corners, so a bound
//! per cell is a bound of exactly what the sampler returns (ARCHITECTURE.md "Conventions").
//! Cell coordinates are `uv * size - 0.5`; cell `i` spans `[i, i + 1)`.
//!
//! Values are rounded to f16 in the safe direction (maxima up, cone ratios down) when built,
//! so the `Rgba16Float` textures the GPU reads hold exactly what the CPU reference uses.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec2;

use super::heightfield::Heightfield;
use super::texture::Texture;

/// Largest stored cone ratio, in uv per unit of normalised height: a flat field has an
/// unbounded cone; a tile of travel per full height is more than a step needs (and a smaller
/// cap prunes more of the build's search).
pub const CONE_RATIO_MAX: f32 = 1.0;

/// The smallest f16 value `>= v` (for `v` in f16's range; heights and ratios are).
pub fn f16_round_up(v: f32) -> f32 {
    let down = f16_round_down(v);
    if down >= v { down } else { f16_next_up(down) }
}

/// The largest f16 value `<= v`, for `v >= 0` (negative values go to 0).
pub fn f16_round_down(v: f32) -> f32 {
    if v.is_nan() || v <= 0.0 {
        return 0.0;
    }
    let v = v.min(65504.0);
    // f16 subnormals are multiples of 2^-24; normal f16 keeps 10 of f32's 23 mantissa bits.
    if v < 6.103_515_6e-5 {
        return (v * 16_777_216.0).floor() / 16_777_216.0;
    }
    f32::from_bits(v.to_bits() & !0x1fff)
}

fn f16_next_up(v: f32) -> f32 {
    if v < 6.103_515_6e-5 {
        return ((v * 16_777_216.0).round() + 1.0) / 16_777_216.0;
    }
    f32::from_bits(v.to_bits() + 0x2000)
}

/// One level of the pyramid: `values[y * width + x]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Nodes per row.
    pub width: u32,
    /// Nodes per column.
    pub height: u32,
    /// Node maxima, row by row.
    pub values: Vec<f32>,
}

impl Level {
    /// The maximum of node `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.values[(y * self.width + x) as usize]
    }
}

/// The maximum-height pyramid of a height field. Level 0 holds the maximum of each bilinear
/// cell (its four corners, wrapped); node `(x, y)` of level `k` covers cells
/// `[x 2^k, min((x + 1) 2^k, w))` (likewise in y), so a non-power-of-two size gives a narrower
/// last node rather than padding, and level sizes are `ceil(w / 2^k)` down to 1x1.
#[derive(Clone, Debug, PartialEq)]
pub struct MaxPyramid {
    /// Cells per row (the height field's width).
    pub width: u32,
    /// Cells per column.
    pub height: u32,
    /// Level 0 (per cell) to the 1x1 root.
    pub levels: Vec<Level>,
}

impl MaxPyramid {
    /// O(N^2): one max of four corners per cell, then one max of up to four children per node.
    pub fn build(field: &Heightfield) -> MaxPyramid {
        let (w, h) = (field.width, field.height);
        let mut values = vec![0.0; (w * h) as usize];
        for_rows(&mut values, w as usize, |y, row| {
            for (x, out) in row.iter_mut().enumerate() {
                let (x, y) = (x as i32, y as i32);
                let m = field
                    .fetch(x, y)
                    .max(field.fetch(x + 1, y))
                    .max(field.fetch(x, y + 1))
                    .max(field.fetch(x + 1, y + 1));
                *out = f16_round_up(m);
            }
        });
        let mut levels = vec![Level {
            width: w,
            height: h,
            values,
        }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (pw, ph) = (last.width.div_ceil(2), last.height.div_ceil(2));
            let mut next = Vec::with_capacity((pw * ph) as usize);
            for y in 0..ph {
                for x in 0..pw {
                    let mut m = f32::NEG_INFINITY;
                    for (cx, cy) in [
                        (2 * x, 2 * y),
                        (2 * x + 1, 2 * y),
                        (2 * x, 2 * y + 1),
                        (2 * x + 1, 2 * y + 1),
                    ] {
                        if cx < last.width && cy < last.height {
                            m = m.max(last.get(cx, cy));
                        }
                    }
                    next.push(m);
                }
            }
            levels.push(Level {
                width: pw,
                height: ph,
                values: next,
            });
        }
        MaxPyramid {
            width: w,
            height: h,
            levels,
        }
    }

    /// The index of the 1x1 top level.
    pub fn top(&self) -> usize {
        self.levels.len() - 1
    }

    /// Node `(x, y)` of level `level`.
    pub fn get(&self, level: usize, x: u32, y: u32) -> f32 {
        self.levels[level].get(x, y)
    }

    /// The power of two the GPU atlas is laid out on: `next_power_of_two(max(w, h))`.
    pub fn atlas_span(&self) -> u32 {
        self.width.max(self.height).next_power_of_two()
    }

    /// Row of the atlas where level `level >= 1` starts: `P - (P >> (level - 1))` for the
    /// [`atlas_span`](Self::atlas_span) `P`, a closed form the shader computes without a table
    /// (level `k` has at most `P >> k` rows, the gap to the next level's start).
    pub fn atlas_row(&self, level: usize) -> u32 {
        let p = self.atlas_span();
        p - (p >> (level - 1))
    }

    /// Levels 1 and up packed in one RGBA texture for the GPU (`textureLoad` at
    /// `(x, atlas_row(level) + y)`), each texel of node `(x, y)` the maxima of its four children
    /// at `level - 1` (R: `(2x, 2y)`, G: `(2x + 1, 2y)`, B: `(2x, 2y + 1)`, A: `(2x + 1, 2y + 1)`;
    /// a child past the edge is 0 and never read), so one fetch tests four nodes (Drobot 2009).
    /// `ceil(w / 2)` wide and `atlas_span` high (1x1 for a 1x1 field, never read).
    pub fn atlas(&self) -> Texture {
        let width = self.width.div_ceil(2).max(1);
        let height = if self.levels.len() > 1 { self.atlas_span() } else { 1 };
        let mut texels = vec![[0.0f32; 4]; (width * height) as usize];
        for (k, level) in self.levels.iter().enumerate().skip(1) {
            let row0 = self.atlas_row(k);
            let child = &self.levels[k - 1];
            let at = |x: u32, y: u32| {
                if x < child.width && y < child.height {
                    child.get(x, y)
                } else {
                    0.0
                }
            };
            for y in 0..level.height {
                for x in 0..level.width {
                    texels[((row0 + y) * width + x) as usize] = [
                        at(2 * x, 2 * y),
                        at(2 * x + 1, 2 * y),
                        at(2 * x, 2 * y + 1),
                        at(2 * x + 1, 2 * y + 1),
                    ];
                }
            }
        }
        Texture {
            width,
            height,
            channels: 4,
            bits: 16,
            texels,
        }
    }
}

/// A conservative cone per bilinear cell (Dummer 2006): for every point `q` of cell `(i, j)`
/// (closed) and every point `y` of the plane, `h(y) <= h(q) + |y - q| / ratio`, with `h` the
/// bilinear field (wrapped) and `|y - q|` in uv units. So a ray above the surface at `q` may
/// descend to the cone's wall without touching the surface, whatever point of the cell it reads
/// the cone at. Cones are read per cell (`textureLoad`), never filtered: an interpolated cone
/// map is not conservative (Ban et al. 2024, "Robust cone step mapping", fix that with a 3x3
/// minimum pass; a per-cell definition needs none).
#[derive(Clone, Debug, PartialEq)]
pub struct ConeMap {
    /// Cells per row.
    pub width: u32,
    /// Cells per column.
    pub height: u32,
    /// `ratios[j * width + i]`: horizontal uv per unit of normalised height `h`, in
    /// `[0, CONE_RATIO_MAX]`, rounded down to f16.
    pub ratios: Vec<f32>,
}

impl ConeMap {
    /// The ratio of cell `(i, j)`, wrapped.
    pub fn get(&self, i: i32, j: i32) -> f32 {
        let x = i.rem_euclid(self.width as i32) as u32;
        let y = j.rem_euclid(self.height as i32) as u32;
        self.ratios[(y * self.width + x) as usize]
    }

    /// Builds the cone map from the field and its max pyramid. Near a cell (its 3x3 block of
    /// cells, a convex square holding both `q` and `y`) the bound is the field's largest slope
    /// there: the gradient of a bilinear patch is affine, so its largest norm is at a corner.
    /// Farther, `h(y) - h(q) <= max(D) - min(C)` over the gap between the two cells; the pyramid
    /// prunes every node whose gap / (max - min(C)) cannot lower the ratio found so far, which
    /// keeps the build near O(N^2 log N) (Valasek and Ban 2022).
    pub fn build(field: &Heightfield, pyramid: &MaxPyramid) -> ConeMap {
        let (w, h) = (field.width, field.height);
        let cells = Cells::new(field);
        let mut ratios = vec![0.0; (w * h) as usize];
        for_rows(&mut ratios, w as usize, |j, row| {
            let mut heap = BinaryHeap::with_capacity(256);
            let mut hint = None;
            for (i, out) in row.iter_mut().enumerate() {
                *out = f16_round_down(cone_of_cell(&cells, pyramid, i as i32, j as i32, &mut heap, &mut hint));
            }
        });
        ConeMap {
            width: w,
            height: h,
            ratios,
        }
    }

    /// Builds the relaxed cone map (see `relaxed_cones` for the property it guarantees):
    /// what cone_step.wgsl reads.
    pub fn build_relaxed(field: &Heightfield, pyramid: &MaxPyramid) -> ConeMap {
        relaxed_cones(field, pyramid)
    }

    /// The ratios as a grey texture for the GPU (16-bit, so it uploads as `Rgba16Float`, which
    /// holds the f16-rounded ratios exactly).
    pub fn texture(&self) -> Texture {
        Texture {
            width: self.width,
            height: self.height,
            channels: 1,
            bits: 16,
            texels: self.ratios.iter().map(|&r| [r, r, r, 1.0]).collect(),
        }
    }
}

/// Per-cell minimum, maximum and largest slope (|gradient| in h per uv).
struct Cells {
    w: i32,
    h: i32,
    min: Vec<f32>,
    slope3: Vec<f32>,
    /// Not a plane (h00 - h10 - h01 + h11 != 0).
    twisted: Vec<bool>,
}

impl Cells {
    fn new(field: &Heightfield) -> Cells {
        let (w, h) = (field.width as i32, field.height as i32);
        let n = (w * h) as usize;
        let (mut min, mut slope) = (vec![0.0; n], vec![0.0; n]);
        let mut twisted = vec![false; n];
        let (sx, sy) = (w as f32, h as f32);
        for j in 0..h {
            for i in 0..w {
                let (h00, h10) = (field.fetch(i, j), field.fetch(i + 1, j));
                let (h01, h11) = (field.fetch(i, j + 1), field.fetch(i + 1, j + 1));
                let k = (j * w + i) as usize;
                min[k] = h00.min(h10).min(h01).min(h11);
                twisted[k] = h00 - h10 - h01 + h11 != 0.0;
                // Corner gradients of the patch, in h per uv (one texel is 1 / size of uv).
                let norm = |gx: f32, gy: f32| Vec2::new(gx * sx, gy * sy).length();
                slope[k] = norm(h10 - h00, h01 - h00)
                    .max(norm(h10 - h00, h11 - h10))
                    .max(norm(h11 - h01, h01 - h00))
                    .max(norm(h11 - h01, h11 - h10));
            }
        }
        let at = |v: &Vec<f32>, i: i32, j: i32| v[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize];
        let mut slope3 = vec![0.0; n];
        for j in 0..h {
            for i in 0..w {
                let mut s = 0.0f32;
                for dj in -1..=1 {
                    for di in -1..=1 {
                        s = s.max(at(&slope, i + di, j + dj));
                    }
                }
                slope3[(j * w + i) as usize] = s;
            }
        }
        Cells {
            w,
            h,
            min,
            slope3,
            twisted,
        }
    }
}

/// Gap (in cells) between the cell `[c, c + 1]` and the span `[lo, hi]` on a circle of `n`
/// cells: the nearest of the span's images.
fn circle_gap(c: i32, lo: i32, hi: i32, n: i32) -> i32 {
    (-1..=1)
        .map(|k| (lo + k * n - (c + 1)).max(c - (hi + k * n)).max(0))
        .min()
        .unwrap_or(0)
}

/// `hint`: the offset from the previous cell of the row to the cell that bound its cone. Its
/// bound for this cell is a valid start (any cell's constraint is), and neighbours are mostly
/// bound by the same feature, so the search starts tight and prunes most of the pyramid.
fn cone_of_cell(
    cells: &Cells,
    pyramid: &MaxPyramid,
    i: i32,
    j: i32,
    heap: &mut BinaryHeap<Reverse<Node>>,
    hint: &mut Option<(i32, i32)>,
) -> f32 {
    let (w, h) = (cells.w, cells.h);
    let k = (j * w + i) as usize;
    let min_c = cells.min[k];
    let slope = cells.slope3[k];
    let mut best = if slope > 0.0 {
        (1.0 / slope).min(CONE_RATIO_MAX)
    } else {
        CONE_RATIO_MAX
    };
    let (tx, ty) = (1.0 / w as f32, 1.0 / h as f32);
    let mut bound_by = None;
    let level0 = &pyramid.levels[0];
    let mut consider = |ox: i32, oy: i32, rise: f32, best: &mut f32| {
        if ox.abs() <= 1 && oy.abs() <= 1 {
            return;
        }
        if tighten(ox, oy, rise, (tx, ty), best) {
            bound_by = Some((ox, oy));
        }
    };
    if let Some((ox, oy)) = hint.map(|(x, y)| (x - 1, y)) {
        let d = level0.get((i + ox).rem_euclid(w) as u32, (j + oy).rem_euclid(h) as u32);
        if d > min_c {
            consider(ox, oy, d - min_c, &mut best);
        }
    }
    // Best first: nodes in order of the smallest ratio they could allow, so the first node
    // whose bound is no better than `best` ends the search.
    heap.clear();
    heap.push(Reverse(Node {
        bound: 0,
        level: pyramid.top() as u32,
        x: 0,
        y: 0,
    }));
    while let Some(Reverse(node)) = heap.pop() {
        if f32::from_bits(node.bound) >= best * best {
            break;
        }
        let (level, nx, ny) = (node.level as usize, node.x, node.y);
        let rise = pyramid.get(level, nx, ny) - min_c;
        if rise <= 0.0 {
            continue;
        }
        let child = &pyramid.levels[level - 1];
        let span = 1i32 << (level - 1);
        for (cx, cy) in [
            (2 * nx, 2 * ny),
            (2 * nx + 1, 2 * ny),
            (2 * nx, 2 * ny + 1),
            (2 * nx + 1, 2 * ny + 1),
        ] {
            if cx >= child.width || cy >= child.height {
                continue;
            }
            let rise = child.get(cx, cy) - min_c;
            if rise <= 0.0 {
                continue;
            }
            if level == 1 {
                // A cell: every image of it outside the 3x3 block (the near bound covers those
                // inside; on a small map another image of a block cell can be farther out).
                let near_x = nearest_offset(cx as i32 - i, w);
                let near_y = nearest_offset(cy as i32 - j, h);
                if near_x.abs() > 1 || near_y.abs() > 1 {
                    // Outside the block, the nearest image binds; the others are farther.
                    consider(near_x, near_y, rise, &mut best);
                } else {
                    for ox in [near_x - w, near_x, near_x + w] {
                        for oy in [near_y - h, near_y, near_y + h] {
                            consider(ox, oy, rise, &mut best);
                        }
                    }
                }
                continue;
            }
            let (lo_x, hi_x) = (cx as i32 * span, ((cx as i32 + 1) * span).min(w));
            let (lo_y, hi_y) = (cy as i32 * span, ((cy as i32 + 1) * span).min(h));
            let (gx, gy) = (
                circle_gap(i, lo_x, hi_x, w) as f32 * tx,
                circle_gap(j, lo_y, hi_y, h) as f32 * ty,
            );
            // Squared: (gap / rise)^2 orders nodes as gap / rise does, without a square root.
            let bound2 = (gx * gx + gy * gy) / (rise * rise);
            if bound2 < best * best {
                heap.push(Reverse(Node {
                    bound: bound2.to_bits(),
                    level: level as u32 - 1,
                    x: cx,
                    y: cy,
                }));
            }
        }
    }
    *hint = bound_by.or(hint.map(|(x, y)| (x - 1, y)));
    best
}

/// A relaxed cone per bilinear cell (Policarpo and Oliveira 2007, "Relaxed cone stepping for
/// relief mapping", GPU Gems 3 ch. 18), made safe per cell as Ban et al. 2024 ("Robust cone step
/// mapping") ask. With `h` the bilinear field (wrapped as the sampler repeats), call `y` an
/// *exit point seen from* `q` when `h` is differentiable at `y` and falls along the way out
/// from `q`: `grad h(y) . (y - q) < 0`. The guarantee, for every point `q` of cell `(i, j)`
/// (closed) and every exit point `y` seen from it:
///
/// `h(y) - h(q) <= |y - q| / ratio(i, j)` (uv units).
///
/// So a ray that starts above the surface on the vertical through `q` and descends cannot pass
/// from under the surface back above it strictly inside the cone: where it emerged it would sit
/// on a falling surface inside the cone. A step to the cone's wall therefore crosses the surface
/// at most once, from above to below, and the bracket of the first step that ends below holds
/// exactly that crossing. Unlike the original construction (its cones checked only rays through
/// the texel's top, the flaw Ban et al. fix), every start height and direction is covered.
///
/// [`ConeMap::build_relaxed`] builds it like [`ConeMap::build`], but far cells count only where they fall as seen from the
/// cell: a patch whose gradient cannot point against every direction from the cell to it (flat
/// tops, faces rising away) never bounds a relaxed cone, so cones open past rising walls up to
/// the next falling edge. Four extra max pyramids (cells falling along +x, -x, +y, -y) prune the
/// search the way the max pyramid does for the conservative cones.
pub(crate) fn relaxed_cones(field: &Heightfield, pyramid: &MaxPyramid) -> ConeMap {
    let (w, h) = (field.width, field.height);
    let cells = Cells::new(field);
    let falling = Falling::build(field, pyramid);
    let mut ratios = vec![0.0; (w * h) as usize];
    for_rows(&mut ratios, w as usize, |j, row| {
        let mut heap = BinaryHeap::with_capacity(256);
        let mut hint = None;
        for (i, out) in row.iter_mut().enumerate() {
            let r = relaxed_cone_of_cell(&cells, &falling, i as i32, j as i32, &mut heap, &mut hint);
            *out = f16_round_down(r);
        }
    });
    ConeMap {
        width: w,
        height: h,
        ratios,
    }
}

/// Per node of the max pyramid's shape, the highest corner of the cells below it that fall
/// somewhere along +x, -x, +y and -y (`-1`: none): `[x+, x-, y+, y-]`.
struct Falling {
    levels: Vec<(u32, u32, Vec<[f32; 4]>)>,
}

/// Which of +x, -x, +y, -y the patch of corners `h` (h00, h10, h01, h11) falls along somewhere:
/// its gradient is affine, so each component's extremes are the two edge differences.
fn falls(h: [f32; 4]) -> [bool; 4] {
    let (gx0, gx1) = (h[1] - h[0], h[3] - h[2]);
    let (gy0, gy1) = (h[2] - h[0], h[3] - h[1]);
    [
        gx0.min(gx1) < 0.0,
        gx0.max(gx1) > 0.0,
        gy0.min(gy1) < 0.0,
        gy0.max(gy1) > 0.0,
    ]
}

impl Falling {
    fn build(field: &Heightfield, pyramid: &MaxPyramid) -> Falling {
        let (w, h) = (field.width, field.height);
        let mut base = vec![[-1.0f32; 4]; (w * h) as usize];
        for j in 0..h as i32 {
            for i in 0..w as i32 {
                let f = falls(corners(field, i, j));
                let m = pyramid.levels[0].get(i as u32, j as u32);
                base[(j * w as i32 + i) as usize] = f.map(|b| if b { m } else { -1.0 });
            }
        }
        let mut levels = vec![(w, h, base)];
        while let Some((lw, lh, last)) = levels.last().filter(|(lw, lh, _)| *lw > 1 || *lh > 1) {
            let (lw, lh) = (*lw, *lh);
            let (pw, ph) = (lw.div_ceil(2), lh.div_ceil(2));
            let mut next = Vec::with_capacity((pw * ph) as usize);
            for y in 0..ph {
                for x in 0..pw {
                    let mut m = [-1.0f32; 4];
                    for (cx, cy) in [
                        (2 * x, 2 * y),
                        (2 * x + 1, 2 * y),
                        (2 * x, 2 * y + 1),
                        (2 * x + 1, 2 * y + 1),
                    ] {
                        if cx < lw && cy < lh {
                            let c = last[(cy * lw + cx) as usize];
                            for k in 0..4 {
                                m[k] = m[k].max(c[k]);
                            }
                        }
                    }
                    next.push(m);
                }
            }
            levels.push((pw, ph, next));
        }
        Falling { levels }
    }

    /// The highest falling corner under node `(x, y)` of `level` that can be an exit point seen
    /// from a cell `sx`, `sy` of it (`+1`: the node lies wholly on the + side; `0`: on both).
    fn max(&self, level: usize, x: u32, y: u32, sx: i32, sy: i32) -> f32 {
        let (lw, _, values) = &self.levels[level];
        let m = values[(y * lw + x) as usize];
        // Directions with dx > 0 meet a gradient with gx < 0 ("falls along +x"); dx of both
        // signs meet any gx != 0.
        let fx = match sx {
            1 => m[0],
            -1 => m[1],
            _ => m[0].max(m[1]),
        };
        let fy = match sy {
            1 => m[2],
            -1 => m[3],
            _ => m[2].max(m[3]),
        };
        fx.max(fy)
    }
}

/// The corners (h00, h10, h01, h11) of cell `(i, j)`, wrapped.
fn corners(field: &Heightfield, i: i32, j: i32) -> [f32; 4] {
    [
        field.fetch(i, j),
        field.fetch(i + 1, j),
        field.fetch(i, j + 1),
        field.fetch(i + 1, j + 1),
    ]
}

/// The relaxed cone of cell `(i, j)`. Near (its 3x3 block, a convex square holding both points)
/// the Lipschitz bound of [`cone_of_cell`] applies, needed only when a block cell higher than
/// the cell's lowest corner can hold an exit point (a twisted patch can hold one seen from its
/// own points: along a line it is a parabola). Far, one pyramid image of the tile per period
/// around the cell (9; images farther than a tile cannot beat [`CONE_RATIO_MAX`]), searched best
/// first on `gap / (falling max - min(C))`.
fn relaxed_cone_of_cell(
    cells: &Cells,
    falling: &Falling,
    i: i32,
    j: i32,
    heap: &mut BinaryHeap<Reverse<ImageNode>>,
    hint: &mut Option<(i32, i32)>,
) -> f32 {
    let (w, h) = (cells.w, cells.h);
    let k = (j * w + i) as usize;
    let min_c = cells.min[k];
    let mut best = CONE_RATIO_MAX;
    let mut near = cells.twisted[k];
    for oy in -1..=1 {
        for ox in -1..=1 {
            if (ox, oy) != (0, 0)
                && falling.max(0, (i + ox).rem_euclid(w) as u32, (j + oy).rem_euclid(h) as u32, ox, oy) > min_c
            {
                near = true;
            }
        }
    }
    if near && cells.slope3[k] > 0.0 {
        best = best.min(1.0 / cells.slope3[k]);
    }
    let (tx, ty) = (1.0 / w as f32, 1.0 / h as f32);
    let mut bound_by = None;
    // A cell at offset (ox, oy) outside the block: gap / rise.
    let mut consider = |ox: i32, oy: i32, best: &mut f32| {
        if ox.abs() <= 1 && oy.abs() <= 1 {
            return;
        }
        let rise = falling.max(
            0,
            (i + ox).rem_euclid(w) as u32,
            (j + oy).rem_euclid(h) as u32,
            ox.signum(),
            oy.signum(),
        ) - min_c;
        if rise <= 0.0 {
            return;
        }
        if tighten(ox, oy, rise, (tx, ty), best) {
            bound_by = Some((ox, oy));
        }
    };
    if let Some((ox, oy)) = hint.map(|(x, y)| (x - 1, y)) {
        consider(ox, oy, &mut best);
    }
    let top = falling.levels.len() - 1;
    heap.clear();
    for ky in -1..=1 {
        for kx in -1..=1 {
            heap.push(Reverse(ImageNode {
                bound: 0,
                level: top as u32,
                x: 0,
                y: 0,
                kx,
                ky,
            }));
        }
    }
    while let Some(Reverse(node)) = heap.pop() {
        if f32::from_bits(node.bound) >= best * best {
            break;
        }
        let level = node.level as usize;
        let (cw, ch, _) = falling.levels[level - 1];
        let span = 1i32 << (level - 1);
        for (cx, cy) in [
            (2 * node.x, 2 * node.y),
            (2 * node.x + 1, 2 * node.y),
            (2 * node.x, 2 * node.y + 1),
            (2 * node.x + 1, 2 * node.y + 1),
        ] {
            if cx >= cw || cy >= ch {
                continue;
            }
            if level == 1 {
                consider(cx as i32 + node.kx * w - i, cy as i32 + node.ky * h - j, &mut best);
                continue;
            }
            // The child's cells, as this image places them, against the cell [i, i + 1].
            let lo_x = cx as i32 * span + node.kx * w;
            let hi_x = ((cx as i32 + 1) * span).min(w) + node.kx * w;
            let lo_y = cy as i32 * span + node.ky * h;
            let hi_y = ((cy as i32 + 1) * span).min(h) + node.ky * h;
            let side = |lo: i32, hi: i32, c: i32| {
                if lo > c {
                    1
                } else if hi <= c {
                    -1
                } else {
                    0
                }
            };
            let rise = falling.max(level - 1, cx, cy, side(lo_x, hi_x, i), side(lo_y, hi_y, j)) - min_c;
            if rise <= 0.0 {
                continue;
            }
            let gx = (lo_x - (i + 1)).max(i - hi_x).max(0) as f32 * tx;
            let gy = (lo_y - (j + 1)).max(j - hi_y).max(0) as f32 * ty;
            let bound2 = (gx * gx + gy * gy) / (rise * rise);
            if bound2 < best * best {
                heap.push(Reverse(ImageNode {
                    bound: bound2.to_bits(),
                    level: level as u32 - 1,
                    x: cx,
                    y: cy,
                    kx: node.kx,
                    ky: node.ky,
                }));
            }
        }
    }
    *hint = bound_by.or(hint.map(|(x, y)| (x - 1, y)));
    best
}

/// A node of one image of the tile (`kx`, `ky` periods away) in the relaxed cone search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct ImageNode {
    bound: u32,
    level: u32,
    x: u32,
    y: u32,
    kx: i32,
    ky: i32,
}

/// Lowers `best` to the ratio a cell `(ox, oy)` cells away that rises `rise` above the cone's
/// cell allows (the gap between the two cells is one cell less per axis); whether it did.
fn tighten(ox: i32, oy: i32, rise: f32, (tx, ty): (f32, f32), best: &mut f32) -> bool {
    let (gx, gy) = ((ox.abs() - 1).max(0) as f32 * tx, (oy.abs() - 1).max(0) as f32 * ty);
    let limit = *best * rise;
    let g2 = gx * gx + gy * gy;
    if g2 < limit * limit {
        *best = g2.sqrt() / rise;
        true
    } else {
        false
    }
}

/// A pyramid node waiting in the cone search, ordered by `bound`, the squared smallest ratio it
/// could allow (the bits of a non-negative f32 order as the value does).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Node {
    bound: u32,
    level: u32,
    x: u32,
    y: u32,
}

/// `d` moved by a multiple of `n` into `[-n / 2, n / 2]`.
fn nearest_offset(d: i32, n: i32) -> i32 {
    let r = d.rem_euclid(n);
    if r > n / 2 { r - n } else { r }
}

/// Fills `out` (rows of `width`) on every available core, handing out bands of 8 rows from a
/// shared queue (the cost of a row varies with the relief, so fixed halves would idle a core).
fn for_rows<F>(out: &mut [f32], width: usize, f: F)
where
    F: Fn(usize, &mut [f32]) + Sync,
{
    const BAND: usize = 8;
    let rows = out.len() / width.max(1);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads <= 1 || rows < 4 * BAND {
        for (y, row) in out.chunks_mut(width).enumerate() {
            f(y, row);
        }
        return;
    }
    let queue = std::sync::Mutex::new(out.chunks_mut(BAND * width).enumerate());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let next = queue.lock().map(|mut q| q.next());
                    let Ok(Some((b, chunk))) = next else { break };
                    for (k, row) in chunk.chunks_mut(width).enumerate() {
                        f(b * BAND + k, row);
                    }
                }
            });
        }
    });
}

/// Both structures of one height field, as a search mode uses them.
#[derive(Clone, Debug, PartialEq)]
pub struct Accel {
    /// The maximum-height pyramid.
    pub pyramid: MaxPyramid,
    /// The relaxed cone map built from it (what `ConeStep` reads; the conservative one is
    /// [`ConeMap::build`]).
    pub cones: ConeMap,
}

impl Accel {
    /// Builds both.
    pub fn build(field: &Heightfield) -> Accel {
        let pyramid = MaxPyramid::build(field);
        let cones = ConeMap::build_relaxed(field, &pyramid);
        Accel { pyramid, cones }
    }
}

/// `relief bake`: builds both structures from `texture` (component `index` of its RGBA texels,
/// `depth`: a depth map) and writes them as 16-bit PNGs in `dir`: `STEM.maxmip.png` (RGBA, the
/// pyramid atlas, [`MaxPyramid::atlas`]) and `STEM.cone.png` (one ratio per cell, `ratio /
/// CONE_RATIO_MAX`). A PNG holds k / 65535, so maxima are rounded up and ratios down: the files
/// stay conservative. Returns the files written.
pub fn bake(
    texture: &Texture,
    index: usize,
    depth: bool,
    dir: &std::path::Path,
    stem: &str,
) -> Result<Vec<std::path::PathBuf>, String> {
    let field = Heightfield::from_rgba_component(texture, index, depth).map_err(|e| e.to_string())?;
    let accel = Accel::build(&field);
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let quantised = |t: Texture, up: bool, unit: f32| Texture {
        texels: t
            .texels
            .iter()
            .map(|p| {
                let q = |v: f32| {
                    let k = v / unit * 65535.0;
                    if up { k.ceil() } else { k.floor() }.clamp(0.0, 65535.0) / 65535.0
                };
                if t.channels == 1 {
                    [q(p[0]), q(p[0]), q(p[0]), 1.0]
                } else {
                    p.map(q)
                }
            })
            .collect(),
        ..t
    };
    let files = [
        (
            format!("{stem}.maxmip.png"),
            quantised(accel.pyramid.atlas(), true, 1.0),
        ),
        (
            format!("{stem}.cone.png"),
            quantised(accel.cones.texture(), false, CONE_RATIO_MAX),
        ),
    ];
    let mut written = Vec::new();
    for (name, image) in files {
        let path = dir.join(name);
        image.save_png(&path, 16).map_err(|e| e.to_string())?;
        written.push(path);
    }
    Ok(written)
}
