//! uv error against the CPU ground truth, in texels.
//!
//! Each covered pixel's `uv0` comes from a render of the unshifted uv (normal mapping's
//! `debug: Uv`, the same rasterisation of the same quad as every technique, so no unprojection
//! rounding enters). Its view vector is the one the shader forms ([`super::scene::view_ts_at`]),
//! and [`first_intersection`] (fine march + bisection) gives the true uv, on a height map or a
//! material graph's height. Both
//! uvs are raw, unwrapped values of the same ray formula, so they are compared directly: a
//! wrapped comparison would hide errors of a whole tile.

use glam::Vec2;

use crate::render::{Camera, Frame};
use crate::surface::heightfield::{HeightFunction, first_intersection};

use super::scene::view_ts_at;

/// Per-pixel truth for one view of one surface.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The unshifted uv of each covered pixel.
    pub uv0: Vec<Option<Vec2>>,
    /// The true intersection, where the ground truth found one.
    pub truth: Vec<Option<Vec2>>,
    /// Texels per uv unit, the unit of every error.
    pub texels: Vec2,
}

/// Summary of a technique's uv error over the covered pixels, in texels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvError {
    /// Mean error, texels.
    pub mean: f32,
    /// The 95th percentile (nearest rank).
    pub p95: f32,
    /// The 99th percentile (nearest rank): the tail a few skipped features make.
    pub p99: f32,
    /// Largest error, texels.
    pub max: f32,
    /// Fraction of the pixels more than one texel off.
    pub bad_frac: f32,
    /// Pixels that entered the statistics.
    pub pixels: usize,
    /// Covered pixels without a true intersection: excluded from the statistics, counted here.
    pub no_hit: usize,
}

/// Covered means alpha > 0.5: the measurement views clear to alpha 0 and draw alpha 1.
pub fn covered(pixel: [f32; 4]) -> bool {
    pixel[3] > 0.5
}

impl GroundTruth {
    /// The truth for every covered pixel of `uv0_frame` (a `debug: Uv` render without uv
    /// search of a quad of `tiles` tiles), seen by `camera`, on `scale * field + bias`. Uses
    /// every core.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        uv0_frame: &Frame,
        camera: &Camera,
        tiles: u32,
        field: &dyn HeightFunction,
        scale: f32,
        bias: f32,
        texels: Vec2,
    ) -> GroundTruth {
        let uv0: Vec<Option<Vec2>> = uv0_frame
            .pixels
            .iter()
            .map(|p| covered(*p).then(|| Vec2::new(p[0], p[1])))
            .collect();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).max(1);
        let chunk = uv0.len().div_ceil(threads).max(1);
        let mut truth = vec![None; uv0.len()];
        std::thread::scope(|scope| {
            for (inputs, outputs) in uv0.chunks(chunk).zip(truth.chunks_mut(chunk)) {
                scope.spawn(move || {
                    for (uv, out) in inputs.iter().zip(outputs.iter_mut()) {
                        *out =
                            uv.and_then(|uv| first_intersection(field, uv, view_ts_at(camera, uv, tiles), scale, bias));
                    }
                });
            }
        });
        GroundTruth {
            width: uv0_frame.width,
            height: uv0_frame.height,
            uv0,
            truth,
            texels,
        }
    }

    /// Per-pixel error in texels of a technique's `debug: Uv` frame (`None` where the pixel is
    /// not covered or has no truth). Errors if the frame's size differs.
    pub fn pixel_errors(&self, frame: &Frame) -> Result<Vec<Option<f32>>, String> {
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(format!(
                "frame is {}x{}, the ground truth {}x{}",
                frame.width, frame.height, self.width, self.height
            ));
        }
        Ok(frame
            .pixels
            .iter()
            .zip(&self.truth)
            .zip(&self.uv0)
            .map(|((p, truth), uv0)| match (uv0, truth) {
                // A pixel the reference covers but the technique does not is an infinite error.
                (Some(_), Some(_)) if !covered(*p) => Some(f32::INFINITY),
                (Some(_), Some(t)) => Some(((Vec2::new(p[0], p[1]) - *t) * self.texels).length()),
                _ => None,
            })
            .collect())
    }

    /// Covered pixels without a true intersection.
    pub fn no_hit(&self) -> usize {
        self.uv0
            .iter()
            .zip(&self.truth)
            .filter(|(u, t)| u.is_some() && t.is_none())
            .count()
    }

    /// Summary of [`GroundTruth::pixel_errors`].
    pub fn errors(&self, frame: &Frame) -> Result<UvError, String> {
        let errors: Vec<f32> = self.pixel_errors(frame)?.into_iter().flatten().collect();
        let no_hit = self
            .uv0
            .iter()
            .zip(&self.truth)
            .filter(|(u, t)| u.is_some() && t.is_none())
            .count();
        Ok(summarise(&errors, no_hit))
    }
}

/// The nearest-rank percentile `q` of sorted, non-empty `values`.
pub fn percentile(sorted: &[f32], q: f64) -> f32 {
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// Height fetches per covered pixel of one or more `debug: Samples` frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fetches {
    /// Mean over the pixels.
    pub mean: f32,
    /// 95th percentile (nearest rank).
    pub p95: f32,
    /// The most any pixel made.
    pub max: f32,
}

/// Fetch statistics of per-pixel counts (NaN for none).
pub fn fetch_stats(counts: &[f32]) -> Fetches {
    if counts.is_empty() {
        return Fetches {
            mean: f32::NAN,
            p95: f32::NAN,
            max: f32::NAN,
        };
    }
    let mut sorted = counts.to_vec();
    sorted.sort_by(f32::total_cmp);
    Fetches {
        mean: (sorted.iter().map(|&c| f64::from(c)).sum::<f64>() / sorted.len() as f64) as f32,
        p95: percentile(&sorted, 0.95),
        max: sorted[sorted.len() - 1],
    }
}

/// The fetch count (R channel) of each covered pixel of a `debug: Samples` frame.
pub fn pixel_fetches(frame: &Frame) -> Vec<f32> {
    frame.pixels.iter().filter(|p| covered(**p)).map(|p| p[0]).collect()
}

/// Mean, nearest-rank 95th and 99th percentiles, maximum and the fraction over one texel; NaN
/// for no values.
pub fn summarise(errors: &[f32], no_hit: usize) -> UvError {
    if errors.is_empty() {
        return UvError {
            mean: f32::NAN,
            p95: f32::NAN,
            p99: f32::NAN,
            max: f32::NAN,
            bad_frac: f32::NAN,
            pixels: 0,
            no_hit,
        };
    }
    let mut sorted = errors.to_vec();
    sorted.sort_by(f32::total_cmp);
    let mean = (sorted.iter().map(|&e| f64::from(e)).sum::<f64>() / sorted.len() as f64) as f32;
    let bad = sorted.iter().filter(|&&e| e > 1.0).count();
    UvError {
        mean,
        p95: percentile(&sorted, 0.95),
        p99: percentile(&sorted, 0.99),
        max: sorted[sorted.len() - 1],
        bad_frac: bad as f32 / sorted.len() as f32,
        pixels: sorted.len(),
        no_hit,
    }
}
