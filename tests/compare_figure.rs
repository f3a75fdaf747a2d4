//! `relief compare`, the README's main job, through the library function it calls: the grid
//! has the stated size, one cell per technique and view, and every cell shows the
//! surface rather than the background.

use relief::render::figure::{COMPARE_SET, COMPARE_VIEWS, compare_grid, compare_set, default_lights};
use relief::render::label::{GLYPH_SIZE, GRID_PADDING, text_width};
use relief::render::{self, CLEAR};

/// Small cells keep the test fast; under 128 px the captions use text scale 1.
const CELL: u32 = 48;

#[test]
fn compare_grid_has_a_cell_per_technique_and_view_each_showing_the_surface() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let lights = default_lights();
    let materials = compare_set(&lights).expect("the built-in set compiles");
    let n = COMPARE_SET.len() as u32;
    assert_eq!(
        materials.len(),
        8,
        "texture, normal, the four textbook uv searches, cone and max-mip"
    );
    let mut drawn = Vec::new();
    let grid = compare_grid(gpu, &materials, &COMPARE_VIEWS, &lights, CELL, |caption, view| {
        drawn.push((caption.to_string(), view))
    })
    .expect("the grid renders");
    assert_eq!(drawn.len(), 2 * COMPARE_SET.len(), "{drawn:?}");
    for (i, (caption, view)) in drawn.iter().enumerate() {
        assert_eq!(caption, COMPARE_SET[i % COMPARE_SET.len()].0);
        assert_eq!(*view, COMPARE_VIEWS[i / COMPARE_SET.len()]);
    }

    // The layout documented on `render::grid`, at text scale 1.
    let caption_h = GLYPH_SIZE + GRID_PADDING;
    let label_w = text_width("70 deg", 1) + GRID_PADDING;
    let pitch_x = CELL + GRID_PADDING;
    let pitch_y = CELL + caption_h + GRID_PADDING;
    assert_eq!(
        grid.dimensions(),
        (label_w + n * pitch_x + GRID_PADDING, 2 * pitch_y + GRID_PADDING)
    );

    let background = CLEAR.map(|c| (c * 255.0).round() as i32);
    let mut cells = Vec::new();
    for row in 0..2 {
        for column in 0..n {
            let (left, top) = (label_w + GRID_PADDING + column * pitch_x, GRID_PADDING + row * pitch_y);
            let cell: Vec<[u8; 4]> = (0..CELL * CELL)
                .map(|i| grid.get_pixel(left + i % CELL, top + i / CELL).0)
                .collect();
            let name = format!(
                "{} at {} degrees",
                COMPARE_SET[column as usize].0, COMPARE_VIEWS[row as usize]
            );
            let surface = cell
                .iter()
                .filter(|p| (0..3).any(|c| (i32::from(p[c]) - background[c]).abs() > 2))
                .count();
            assert!(
                surface * 4 > cell.len(),
                "{name}: only {surface} of {} pixels show the surface",
                cell.len()
            );
            let has_caption = (0..CELL).any(|x| {
                (0..GLYPH_SIZE).any(|y| grid.get_pixel(left + x, top + CELL + GRID_PADDING / 2 + y).0[0] < 128)
            });
            assert!(has_caption, "{name}: no caption under the cell");
            cells.push(cell);
        }
    }
    for column in 0..COMPARE_SET.len() {
        assert_ne!(
            cells[column],
            cells[COMPARE_SET.len() + column],
            "{}: the two views render the same picture",
            COMPARE_SET[column].0
        );
    }
}

/// `relief compare` itself (defaults but the cell size) writes that grid.
#[test]
fn relief_compare_writes_the_grid_png() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare-cli/grid.png");
    let _ = std::fs::remove_file(&out);
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["compare", "--cell", "32", "-o", out.to_str().expect("utf-8 path")])
        .output()
        .expect("relief runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let image = image::open(&out).expect("a PNG").to_rgba8();
    let label_w = text_width("70 deg", 1) + GRID_PADDING;
    assert_eq!(
        image.dimensions(),
        (
            label_w + COMPARE_SET.len() as u32 * (32 + GRID_PADDING) + GRID_PADDING,
            2 * (32 + GLYPH_SIZE + 2 * GRID_PADDING) + GRID_PADDING
        )
    );
}
