//! Text labels (the public-domain 8x8 bitmap font of `font8x8`) and captioned image grids.

use font8x8::UnicodeFonts;

/// Glyph cell size in pixels at scale 1.
pub const GLYPH_SIZE: u32 = 8;

/// Padding around and between grid cells, in pixels.
pub const GRID_PADDING: u32 = 4;

/// Grid background and text colours.
pub const GRID_BACKGROUND: [u8; 4] = [255, 255, 255, 255];
/// Colour of captions and row labels.
pub const GRID_TEXT: [u8; 4] = [0, 0, 0, 255];

/// Draws `text` with its top-left corner at (`x`, `y`), each font pixel a `scale x scale`
/// square (scale 0 is treated as 1). Characters without a glyph draw as `?`; `\n` starts a new
/// line; whatever falls outside the image is clipped.
pub fn draw_text(img: &mut image::RgbaImage, x: u32, y: u32, text: &str, scale: u32, color: [u8; 4]) {
    let scale = scale.max(1);
    let advance = GLYPH_SIZE * scale;
    let (mut pen_x, mut pen_y) = (x, y);
    for ch in text.chars() {
        if ch == '\n' {
            pen_x = x;
            pen_y = pen_y.saturating_add(advance);
            continue;
        }
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        // Row `r` of a glyph is byte `r`; bit `c` (least significant first) is column `c`.
        for (row, bits) in glyph.iter().enumerate() {
            for column in 0..GLYPH_SIZE {
                if bits & (1 << column) == 0 {
                    continue;
                }
                let left = pen_x.saturating_add(column * scale);
                let top = pen_y.saturating_add(row as u32 * scale);
                for py in top..top.saturating_add(scale).min(img.height()) {
                    for px in left..left.saturating_add(scale).min(img.width()) {
                        img.put_pixel(px, py, image::Rgba(color));
                    }
                }
            }
        }
        pen_x = pen_x.saturating_add(advance);
    }
}

/// Width in pixels of one line of `text` at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH_SIZE * scale.max(1)
}

/// Tiles equally sized images `columns` to a row, each with its caption centred under it, on a
/// white background; `row_labels[r]` (when given) is written left of row `r`.
///
/// Layout: text scale `s` is 2 for cells at least 128 px wide, else 1; a caption band of
/// `8 s + 4` px sits under each cell; cells and bands are separated and surrounded by 4 px;
/// with row labels, a left column `8 s * longest + 4` px wide is added. So the size is
/// `(label_column + columns (w + 4) + 4) x (rows (h + 8 s + 8) + 4)`. Captions longer than the
/// cell are truncated.
///
/// # Panics
/// If `columns` is 0 or the images differ in size.
pub fn grid(cells: &[(String, image::RgbaImage)], columns: u32, row_labels: &[String]) -> image::RgbaImage {
    assert!(columns > 0, "a grid needs at least one column");
    let (cell_w, cell_h) = cells.first().map_or((0, 0), |(_, img)| img.dimensions());
    for (caption, img) in cells {
        assert_eq!(
            img.dimensions(),
            (cell_w, cell_h),
            "grid cell {caption:?} differs in size from the first cell"
        );
    }
    let scale = if cell_w >= 128 { 2 } else { 1 };
    let caption_h = GLYPH_SIZE * scale + GRID_PADDING;
    let rows = (cells.len() as u32).div_ceil(columns).max(row_labels.len() as u32);
    let label_w = row_labels
        .iter()
        .map(|label| text_width(label, scale) + GRID_PADDING)
        .max()
        .unwrap_or(0);
    let pitch_x = cell_w + GRID_PADDING;
    let pitch_y = cell_h + caption_h + GRID_PADDING;
    let width = label_w + columns * pitch_x + GRID_PADDING;
    let height = rows * pitch_y + GRID_PADDING;
    let mut out = image::RgbaImage::from_pixel(width, height, image::Rgba(GRID_BACKGROUND));

    for (r, label) in row_labels.iter().enumerate() {
        let top = GRID_PADDING + r as u32 * pitch_y;
        let y = top + (cell_h.saturating_sub(GLYPH_SIZE * scale)) / 2;
        draw_text(&mut out, GRID_PADDING, y, label, scale, GRID_TEXT);
    }
    for (i, (caption, img)) in cells.iter().enumerate() {
        let (column, row) = (i as u32 % columns, i as u32 / columns);
        let left = label_w + GRID_PADDING + column * pitch_x;
        let top = GRID_PADDING + row * pitch_y;
        image::imageops::replace(&mut out, img, i64::from(left), i64::from(top));
        let fits = (cell_w / (GLYPH_SIZE * scale)) as usize;
        let caption: String = caption.chars().take(fits).collect();
        let x = left + (cell_w - text_width(&caption, scale)) / 2;
        draw_text(&mut out, x, top + cell_h + GRID_PADDING / 2, &caption, scale, GRID_TEXT);
    }
    out
}
