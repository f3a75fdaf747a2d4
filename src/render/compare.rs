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
    pub max: f32,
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
    pub max: f32,
    pub mean: f32,
    pub p99: f32,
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
        return Ok(ImageDiff::default());
    }
    let reference = image::open(reference_png)
        .map_err(|err| format!("reading reference {}: {err}", reference_png.display()))?
        .to_rgba8();
    let reference = Frame::from_rgba8_image(&reference);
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
    let result = diff_with_threshold(&actual, &reference, tol.channel_threshold);
    if tol.accepts(&result) {
        for stale in [&actual_path, &difference_path] {
            let _ = std::fs::remove_file(stale);
        }
        return Ok(result);
    }
    save_actual()?;
    difference_image(&actual, &reference)
        .save(&difference_path)
        .map_err(|err| format!("writing {}: {err}", difference_path.display()))?;
    Err(format!(
        "{} differs: {result:?} is outside {tol:?}; wrote {} and {}",
        reference_png.display(),
        actual_path.display(),
        difference_path.display()
    ))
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
