//! Image comparison for snapshot tests: difference statistics, difference images, and
//! checking a frame against a reference PNG.

use std::path::{Path, PathBuf};

use super::Frame;

/// A channel differing by more than this (one and a half 8-bit steps) counts as differing in
/// [`diff`].
pub const DEFAULT_CHANNEL_THRESHOLD: f32 = 1.5 / 255.0;

/// Factor [`difference_image`] amplifies differences by.
pub const DIFFERENCE_AMPLIFICATION: f32 = 8.0;

/// Statistics of the per-pixel difference `max over channels |a - b|`, in 0..1 units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageDiff {
    /// The largest difference.
    pub max: f32,
    /// The mean difference.
    pub mean: f32,
    /// The 99th percentile (nearest rank).
    pub p99: f32,
    /// Fraction of all channels (RGBA) that differ by more than the threshold.
    pub differing_fraction: f32,
}

/// How far a frame may be from its reference. Every bound is inclusive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// A channel differing by more than this counts towards `differing_fraction`.
    pub channel_threshold: f32,
    /// Bound on [`ImageDiff::max`].
    pub max: f32,
    /// Bound on [`ImageDiff::mean`].
    pub mean: f32,
    /// Bound on [`ImageDiff::p99`].
    pub p99: f32,
    /// Bound on [`ImageDiff::differing_fraction`].
    pub differing_fraction: f32,
}

impl Tolerance {
    /// Identical 8-bit pixels.
    pub const EXACT: Tolerance = Tolerance {
        channel_threshold: 0.0,
        max: 0.0,
        mean: 0.0,
        p99: 0.0,
        differing_fraction: 0.0,
    };

    /// Whether `diff` (computed with this tolerance's threshold) is within every bound.
    pub fn accepts(&self, diff: &ImageDiff) -> bool {
        diff.max <= self.max
            && diff.mean <= self.mean
            && diff.p99 <= self.p99
            && diff.differing_fraction <= self.differing_fraction
    }
}

/// [`diff_with_threshold`] with [`DEFAULT_CHANNEL_THRESHOLD`].
///
/// # Panics
/// If the frames differ in size.
pub fn diff(a: &Frame, b: &Frame) -> ImageDiff {
    diff_with_threshold(a, b, DEFAULT_CHANNEL_THRESHOLD)
}

/// Difference statistics of two equally sized frames; `threshold` decides `differing_fraction`.
///
/// # Panics
/// If the frames differ in size.
pub fn diff_with_threshold(a: &Frame, b: &Frame, threshold: f32) -> ImageDiff {
    assert_same_size(a, b);
    if a.pixels.is_empty() {
        return ImageDiff::default();
    }
    let mut per_pixel = Vec::with_capacity(a.pixels.len());
    let mut differing_channels = 0usize;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let mut pixel_max = 0.0f32;
        for c in 0..4 {
            let d = (pa[c] - pb[c]).abs();
            pixel_max = pixel_max.max(d);
            differing_channels += usize::from(d > threshold);
        }
        per_pixel.push(pixel_max);
    }
    let mean = (per_pixel.iter().map(|&d| f64::from(d)).sum::<f64>() / per_pixel.len() as f64) as f32;
    per_pixel.sort_by(f32::total_cmp);
    let rank = ((0.99 * per_pixel.len() as f64).ceil() as usize).clamp(1, per_pixel.len());
    ImageDiff {
        max: per_pixel[per_pixel.len() - 1],
        mean,
        p99: per_pixel[rank - 1],
        differing_fraction: differing_channels as f32 / (4 * a.pixels.len()) as f32,
    }
}

/// Root mean square difference over all channels (RGBA), in 0..1 units.
///
/// # Panics
/// If the frames differ in size.
pub fn rmse(a: &Frame, b: &Frame) -> f32 {
    assert_same_size(a, b);
    if a.pixels.is_empty() {
        return 0.0;
    }
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(pa, pb)| (0..4).map(move |c| f64::from(pa[c] - pb[c]).powi(2)))
        .sum();
    (sum / (4 * a.pixels.len()) as f64).sqrt() as f32
}

/// `|a - b|` per RGB channel times [`DIFFERENCE_AMPLIFICATION`], opaque; alpha differences
/// show as grey in all three channels where they exceed the colour differences.
///
/// # Panics
/// If the frames differ in size.
pub fn difference_image(a: &Frame, b: &Frame) -> image::RgbaImage {
    assert_same_size(a, b);
    let mut out = image::RgbaImage::new(a.width, a.height);
    for (pixel, (pa, pb)) in out.pixels_mut().zip(a.pixels.iter().zip(&b.pixels)) {
        let alpha = (pa[3] - pb[3]).abs();
        let channel = |c: usize| {
            let d = (pa[c] - pb[c]).abs().max(alpha) * DIFFERENCE_AMPLIFICATION;
            (d.clamp(0.0, 1.0) * 255.0).round() as u8
        };
        *pixel = image::Rgba([channel(0), channel(1), channel(2), 255]);
    }
    out
}

/// Compares `actual` (quantised to 8 bits) with the PNG at `reference_png`.
///
/// - Reference missing, env `CI` unset: writes it from `actual` and passes.
/// - Reference missing, `CI` set: fails.
/// - Out of `tol` (or a different size): fails, writing `NAME-actual.png` and
///   `NAME-difference.png` beside the reference (git-ignored); a pass removes stale ones.
pub fn check_against_reference(actual: &Frame, reference_png: &Path, tol: Tolerance) -> Result<ImageDiff, String> {
    against_reference(actual, reference_png, |actual, reference| {
        let result = diff_with_threshold(actual, reference, tol.channel_threshold);
        if tol.accepts(&result) {
            Ok(result)
        } else {
            Err(format!("{result:?} is outside {tol:?}"))
        }
    })
}

/// The steps both reference checks share: write a missing reference (unless `CI` is set),
/// compare sizes, `judge` the 8-bit frame against the reference, and on a failure write the
/// actual and difference images beside it (a pass removes stale ones).
fn against_reference<D: Default>(
    actual: &Frame,
    reference_png: &Path,
    judge: impl FnOnce(&Frame, &Frame) -> Result<D, String>,
) -> Result<D, String> {
    let actual = Frame::from_rgba8_image(&actual.to_rgba8_image());
    let actual_path = sibling(reference_png, "actual");
    let difference_path = sibling(reference_png, "difference");
    if !reference_png.exists() {
        if std::env::var_os("CI").is_some() {
            return Err(format!(
                "reference {} is missing (CI is set, so it is not written)",
                reference_png.display()
            ));
        }
        if let Some(parent) = reference_png.parent() {
            std::fs::create_dir_all(parent).map_err(|err| format!("creating {}: {err}", parent.display()))?;
        }
        actual
            .save_png(reference_png)
            .map_err(|err| format!("writing reference {}: {err}", reference_png.display()))?;
        eprintln!("wrote missing reference {}", reference_png.display());
        return Ok(D::default());
    }
    let reference = load_reference(reference_png)?;
    let save_actual = || {
        actual
            .save_png(&actual_path)
            .map_err(|err| format!("writing {}: {err}", actual_path.display()))
    };
    if (reference.width, reference.height) != (actual.width, actual.height) {
        save_actual()?;
        return Err(format!(
            "{} is {}x{}, the frame is {}x{}; wrote {}",
            reference_png.display(),
            reference.width,
            reference.height,
            actual.width,
            actual.height,
            actual_path.display()
        ));
    }
    match judge(&actual, &reference) {
        Ok(result) => {
            for stale in [&actual_path, &difference_path] {
                let _ = std::fs::remove_file(stale);
            }
            Ok(result)
        }
        Err(why) => {
            save_actual()?;
            difference_image(&actual, &reference)
                .save(&difference_path)
                .map_err(|err| format!("writing {}: {err}", difference_path.display()))?;
            Err(format!(
                "{} differs: {why}; wrote {} and {}",
                reference_png.display(),
                actual_path.display(),
                difference_path.display()
            ))
        }
    }
}

/// Side of the square tiles [`diff_covered`] takes median biases over.
pub const BIAS_TILE: u32 = 8;

/// Fewest pixels both frames cover for a tile to count in [`CoveredDiff::tile_bias`]: a tile cut
/// by the silhouette holds too few samples for a stable median.
pub const BIAS_TILE_MIN_PIXELS: usize = 48;

/// How two frames differ where both draw something. A pixel is covered when its alpha exceeds
/// one half (targets are cleared to alpha 0, every fragment writes alpha 1), so the background
/// can never hide or excuse a difference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoveredDiff {
    /// Pixels both frames cover.
    pub covered: usize,
    /// Pixels exactly one frame covers.
    pub coverage_mismatch: usize,
    /// Of `max over RGBA |a - b|` per covered pixel.
    pub mean: f32,
    /// The 99th percentile (nearest rank).
    pub p99: f32,
    /// The largest difference.
    pub max: f32,
    /// The largest `|median(a - b)|` of one RGB channel over one [`BIAS_TILE`]-square tile with
    /// at least [`BIAS_TILE_MIN_PIXELS`] covered pixels: a shift of a whole area, which noise
    /// and isolated outliers (a flipped march layer) do not move.
    pub tile_bias: f32,
    /// Covered pixels whose whole 3x3 neighbourhood is covered and differs by more than the
    /// tolerance's `cluster_threshold`: a blemish of 3x3 pixels or more, where noise and
    /// outliers along an edge leave thin lines.
    pub clusters: usize,
}

/// Bounds on a [`CoveredDiff`], every one inclusive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoveredTolerance {
    /// Bound on pixels covered in one frame only.
    pub coverage_mismatch: usize,
    /// Bound on the mean.
    pub mean: f32,
    /// Bound on the 99th percentile.
    pub p99: f32,
    /// Bound on the largest difference.
    pub max: f32,
    /// Bound on the tile bias.
    pub tile_bias: f32,
    /// Per-pixel difference above which a pixel may belong to a cluster.
    pub cluster_threshold: f32,
    /// Bound on the cluster count.
    pub clusters: usize,
}

impl CoveredTolerance {
    /// Whether `diff` (computed with this tolerance's `cluster_threshold`) is within every bound.
    pub fn accepts(&self, diff: &CoveredDiff) -> bool {
        diff.coverage_mismatch <= self.coverage_mismatch
            && diff.mean <= self.mean
            && diff.p99 <= self.p99
            && diff.max <= self.max
            && diff.tile_bias <= self.tile_bias
            && diff.clusters <= self.clusters
    }

    /// The bounds `diff` exceeds, by name (empty when it is accepted).
    pub fn exceeded(&self, diff: &CoveredDiff) -> Vec<&'static str> {
        let checks = [
            ("coverage_mismatch", diff.coverage_mismatch > self.coverage_mismatch),
            ("mean", diff.mean > self.mean),
            ("p99", diff.p99 > self.p99),
            ("max", diff.max > self.max),
            ("tile_bias", diff.tile_bias > self.tile_bias),
            ("clusters", diff.clusters > self.clusters),
        ];
        checks.into_iter().filter(|c| c.1).map(|c| c.0).collect()
    }
}

/// Whether a pixel is covered: alpha above one half.
pub fn is_covered(pixel: &[f32; 4]) -> bool {
    pixel[3] > 0.5
}

/// [`CoveredDiff`] of two equally sized frames; `cluster_threshold` decides `clusters`.
///
/// # Panics
/// If the frames differ in size.
pub fn diff_covered(a: &Frame, b: &Frame, cluster_threshold: f32) -> CoveredDiff {
    assert_same_size(a, b);
    let (w, h) = (a.width as usize, a.height as usize);
    let mut per_pixel: Vec<Option<f32>> = Vec::with_capacity(w * h);
    let mut coverage_mismatch = 0;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        match (is_covered(pa), is_covered(pb)) {
            (true, true) => per_pixel.push(Some((0..4).map(|c| (pa[c] - pb[c]).abs()).fold(0.0, f32::max))),
            (false, false) => per_pixel.push(None),
            _ => {
                coverage_mismatch += 1;
                per_pixel.push(None);
            }
        }
    }
    let mut sorted: Vec<f32> = per_pixel.iter().flatten().copied().collect();
    if sorted.is_empty() {
        return CoveredDiff {
            coverage_mismatch,
            ..CoveredDiff::default()
        };
    }
    let mean = (sorted.iter().map(|&d| f64::from(d)).sum::<f64>() / sorted.len() as f64) as f32;
    sorted.sort_by(f32::total_cmp);
    let rank = ((0.99 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());

    let mut tile_bias = 0.0f32;
    let tile = BIAS_TILE as usize;
    for ty in (0..h).step_by(tile) {
        for tx in (0..w).step_by(tile) {
            let mut signed: [Vec<f32>; 3] = Default::default();
            for y in ty..(ty + tile).min(h) {
                for x in tx..(tx + tile).min(w) {
                    let i = y * w + x;
                    if per_pixel[i].is_some() {
                        for (c, values) in signed.iter_mut().enumerate() {
                            values.push(a.pixels[i][c] - b.pixels[i][c]);
                        }
                    }
                }
            }
            if signed[0].len() < BIAS_TILE_MIN_PIXELS {
                continue;
            }
            for values in &mut signed {
                values.sort_by(f32::total_cmp);
                let n = values.len();
                let median = if n % 2 == 1 {
                    values[n / 2]
                } else {
                    0.5 * (values[n / 2 - 1] + values[n / 2])
                };
                tile_bias = tile_bias.max(median.abs());
            }
        }
    }

    let differs = |x: usize, y: usize| per_pixel[y * w + x].is_some_and(|d| d > cluster_threshold);
    let mut clusters = 0;
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            if (y - 1..=y + 1).all(|yy| (x - 1..=x + 1).all(|xx| differs(xx, yy))) {
                clusters += 1;
            }
        }
    }
    CoveredDiff {
        covered: sorted.len(),
        coverage_mismatch,
        mean,
        p99: sorted[rank - 1],
        max: sorted[sorted.len() - 1],
        tile_bias,
        clusters,
    }
}

/// Like [`check_against_reference`], judged by [`diff_covered`] under `tol`: `actual` is
/// quantised to 8 bits, the reference PNG's alpha says which pixels it covers.
pub fn check_covered_against_reference(
    actual: &Frame,
    reference_png: &Path,
    tol: CoveredTolerance,
) -> Result<CoveredDiff, String> {
    against_reference(actual, reference_png, |actual, reference| {
        let result = diff_covered(actual, reference, tol.cluster_threshold);
        if tol.accepts(&result) {
            Ok(result)
        } else {
            Err(format!(
                "{} out of bounds: {result:?} is outside {tol:?}",
                tol.exceeded(&result).join(", ")
            ))
        }
    })
}

/// A reference PNG as a frame (8-bit RGBA).
pub fn load_reference(reference_png: &Path) -> Result<Frame, String> {
    let reference = image::open(reference_png)
        .map_err(|err| format!("reading reference {}: {err}", reference_png.display()))?
        .to_rgba8();
    Ok(Frame::from_rgba8_image(&reference))
}

/// `dir/NAME-suffix.png` for `dir/NAME.png`.
fn sibling(reference_png: &Path, suffix: &str) -> PathBuf {
    let stem = reference_png
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    reference_png.with_file_name(format!("{stem}-{suffix}.png"))
}

fn assert_same_size(a: &Frame, b: &Frame) {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "frames of different sizes cannot be compared"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 32x32 frame: grey 0.5 inside a covered 24x24 square at (4, 4), alpha 0 outside.
    fn frame() -> Frame {
        let pixels = (0..32 * 32)
            .map(|i| {
                let (x, y) = (i % 32, i / 32);
                if (4..28).contains(&x) && (4..28).contains(&y) {
                    [0.5, 0.5, 0.5, 1.0]
                } else {
                    [0.0; 4]
                }
            })
            .collect();
        Frame {
            width: 32,
            height: 32,
            pixels,
        }
    }

    fn edit(frame: &Frame, x0: usize, y0: usize, w: usize, h: usize, f: impl Fn(&mut [f32; 4])) -> Frame {
        let mut out = frame.clone();
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                f(&mut out.pixels[y * 32 + x]);
            }
        }
        out
    }

    #[test]
    fn the_background_never_counts() {
        let a = frame();
        let b = edit(&a, 0, 0, 32, 4, |p| *p = [0.9, 0.1, 0.3, 0.0]);
        assert_eq!(diff_covered(&a, &b, 0.05), diff_covered(&a, &a, 0.05));
        assert_eq!(diff_covered(&a, &a, 0.05).covered, 24 * 24);
        let uncovered = edit(&a, 4, 4, 24, 1, |p| p[3] = 0.0);
        assert_eq!(diff_covered(&a, &uncovered, 0.05).coverage_mismatch, 24);
    }

    #[test]
    fn a_shifted_patch_moves_the_tile_bias_and_outliers_do_not() {
        let a = frame();
        let shifted = edit(&a, 10, 10, 16, 16, |p| p[1] += 2.0 / 255.0);
        let d = diff_covered(&shifted, &a, 0.05);
        assert!((d.tile_bias - 2.0 / 255.0).abs() < 1e-6, "{d:?}");
        // Isolated pixels, even large ones, leave every tile's median alone.
        let speckled = edit(&a, 12, 12, 1, 1, |p| p[0] = 1.0);
        let speckled = edit(&speckled, 20, 6, 1, 1, |p| p[2] = 0.0);
        let d = diff_covered(&speckled, &a, 0.05);
        assert_eq!((d.tile_bias, d.clusters), (0.0, 0));
        assert_eq!(d.max, 0.5);
    }

    #[test]
    fn a_block_is_a_cluster_and_a_line_is_not() {
        let a = frame();
        let block = edit(&a, 12, 12, 4, 4, |p| p[..3].fill(0.0));
        assert_eq!(diff_covered(&block, &a, 0.05).clusters, 4);
        let lines = edit(&a, 6, 8, 20, 2, |p| p[0] = 0.0);
        assert_eq!(diff_covered(&lines, &a, 0.05).clusters, 0);
        let tol = CoveredTolerance {
            coverage_mismatch: 0,
            mean: 1.0,
            p99: 1.0,
            max: 1.0,
            tile_bias: 1.0,
            cluster_threshold: 0.05,
            clusters: 0,
        };
        assert!(!tol.accepts(&diff_covered(&block, &a, 0.05)));
        assert_eq!(tol.exceeded(&diff_covered(&block, &a, 0.05)), vec!["clusters"]);
        assert!(tol.accepts(&diff_covered(&lines, &a, 0.05)));
    }
}
