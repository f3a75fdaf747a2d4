//! The cell layout of Khronos' NormalTangentTest and NormalTangentMirrorTest renders
//! (tests/assets/gltf/*/README.md) and how a cell is read: shared by tests/render_gltf.rs
//! (the models drawn with a hand-written material) and tests/import.rs (drawn as imported).
//!
//! Cells are 0.30 wide on a 0.32 pitch, five rows at y = -0.8, -0.4, 0, 0.4, 0.8; each group
//! starts with a cell of real hemisphere geometry, the others are flat quads whose normal map
//! draws the same hemisphere. Renders are WIDTH x HEIGHT of a VIEW_HEIGHT-tall view centred on
//! CENTRE, seen along -Z.

#![allow(dead_code)]

use glam::Vec3;
use relief::render::Frame;

pub const PITCH: f32 = 0.32;
pub const ROWS: [f32; 5] = [-0.8, -0.4, 0.0, 0.4, 0.8];
/// Quadrants of a disc this big around each cell centre are compared: inside the hemisphere
/// (radius ~0.09), clear of the labels printed in the cell corners.
pub const DISC: f32 = 0.085;
pub const WIDTH: u32 = 480;
pub const HEIGHT: u32 = 400;
/// Orthographic view volume height (world units) and centre: the whole model, cells as blocks.
pub const VIEW_HEIGHT: f32 = 2.5;
pub const CENTRE: Vec3 = Vec3::new(0.0, -0.1, 0.0);

/// Mean intensity (r + g + b) / 3 in the four quadrants of the disc around (x, y).
pub fn quadrants(frame: &Frame, x: f32, y: f32) -> [f32; 4] {
    let scale = HEIGHT as f32 / VIEW_HEIGHT;
    let (mut sum, mut count) = ([0.0f32; 4], [0u32; 4]);
    let r = (DISC * scale).ceil() as i32;
    let cx = (x - CENTRE.x) * scale + WIDTH as f32 / 2.0;
    let cy = (CENTRE.y - y) * scale + HEIGHT as f32 / 2.0;
    for py in (cy as i32 - r)..=(cy as i32 + r) {
        for px in (cx as i32 - r)..=(cx as i32 + r) {
            let (dx, dy) = (px as f32 + 0.5 - cx, py as f32 + 0.5 - cy);
            if dx * dx + dy * dy > (DISC * scale).powi(2) || dx.abs() < 1.0 || dy.abs() < 1.0 {
                continue;
            }
            let q = usize::from(dx > 0.0) + 2 * usize::from(dy > 0.0);
            let p = frame.pixel(px as u32, py as u32);
            sum[q] += (p[0] + p[1] + p[2]) / 3.0;
            count[q] += 1;
        }
    }
    std::array::from_fn(|q| sum[q] / count[q].max(1) as f32)
}

/// The hemisphere's centre in a cell near (x, y): the centroid of the pixels whose world
/// normal (debug output) tilts more than ~12 degrees, a ring symmetric about the pole. The
/// cells' hemispheres do not all sit exactly on the nominal grid, and a disc off-centre reads a
/// tilt that is not there (measured: discs on the nominal grid differ by up to 0.12 on the
/// mirror test's fourth cells, centred ones by at most 0.03).
pub fn hemisphere_centre(normals: &Frame, x: f32, y: f32) -> (f32, f32) {
    let scale = HEIGHT as f32 / VIEW_HEIGHT;
    let r = (0.13 * scale) as i32;
    let cx = ((x - CENTRE.x) * scale + WIDTH as f32 / 2.0) as i32;
    let cy = ((CENTRE.y - y) * scale + HEIGHT as f32 / 2.0) as i32;
    let (mut sx, mut sy, mut n) = (0.0f32, 0.0f32, 0u32);
    for py in cy - r..=cy + r {
        for px in cx - r..=cx + r {
            let p = normals.pixel(px as u32, py as u32);
            if p[0].hypot(p[1]) > 0.2 {
                sx += px as f32 + 0.5;
                sy += py as f32 + 0.5;
                n += 1;
            }
        }
    }
    assert!(n > 50, "no hemisphere near ({x}, {y})");
    let (px, py) = (sx / n as f32, sy / n as f32);
    (
        (px - WIDTH as f32 / 2.0) / scale + CENTRE.x,
        CENTRE.y - (py - HEIGHT as f32 / 2.0) / scale,
    )
}

/// Each cell's hemisphere centre, per row, from a render of world-space normals: `groups` are
/// (x of the geometry cell, cells in the group).
pub fn cell_centres(normals: &Frame, groups: &[(f32, usize)]) -> Vec<Vec<(f32, f32)>> {
    ROWS.iter()
        .map(|&row| {
            groups
                .iter()
                .flat_map(|&(x0, cells)| (0..cells).map(move |c| (x0 + c as f32 * PITCH, row)))
                .map(|(x, y)| hemisphere_centre(normals, x, y))
                .collect()
        })
        .collect()
}

/// Row `r` of a lit render: the largest quadrant difference of each normal-mapped cell to its
/// group's geometry cell, appended to `line` as ` X+CELL: D`; returns the row's maximum. A
/// geometry cell with no quadrant brighter than `lit` fails (the light missed it).
pub fn row_worst(
    frame: &Frame,
    centres: &[Vec<(f32, f32)>],
    r: usize,
    groups: &[(f32, usize)],
    lit: f32,
    line: &mut String,
) -> f32 {
    let mut worst = 0.0f32;
    let mut first = 0;
    for &(x0, cells) in groups {
        let at = |c: usize| centres[r][first + c];
        let real = quadrants(frame, at(0).0, at(0).1);
        assert!(
            real.iter().any(|&q| q > lit),
            "the real cell at ({x0}, {}) is dark: {real:?}",
            ROWS[r]
        );
        for cell in 1..cells {
            let mapped = quadrants(frame, at(cell).0, at(cell).1);
            let d = real
                .iter()
                .zip(&mapped)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            worst = worst.max(d);
            line.push_str(&format!(" {x0:+.2}+{cell}: {d:.3}"));
        }
        first += cells;
    }
    worst
}
