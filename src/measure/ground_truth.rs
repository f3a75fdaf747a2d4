//! uv error against the CPU ground truth, in texels.
//!
//! Each covered pixel's `uv0` comes from a render of the unshifted uv (normal mapping's
//! `debug: Uv`, the same rasterisation of the same quad as every technique, so no unprojection
//! rounding enters). Its view vector is the one the shader forms ([`super::scene::view_ts_at`]),
//! and [`Heightfield::first_intersection`] (fine march + bisection) gives the true uv. Both
//! uvs are raw, unwrapped values of the same ray formula, so they are compared directly: a
//! wrapped comparison would hide errors of a whole tile.

use glam::Vec2;

use crate::render::{Camera, Frame};
use crate::surface::heightfield::Heightfield;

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
    /// Largest error, texels.
    pub max: f32,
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
    /// search), seen by `camera`, on `scale * field + bias`. Uses every core.
    pub fn new(
        uv0_frame: &Frame,
        camera: &Camera,
        field: &Heightfield,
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
                        *out = uv.and_then(|uv| field.first_intersection(uv, view_ts_at(camera, uv), scale, bias));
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

    /// Mean, 95th percentile and maximum of [`GroundTruth::pixel_errors`].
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

/// Mean, nearest-rank 95th percentile and maximum; NaN for no values.
pub fn summarise(errors: &[f32], no_hit: usize) -> UvError {
    if errors.is_empty() {
        return UvError {
            mean: f32::NAN,
            p95: f32::NAN,
            max: f32::NAN,
            pixels: 0,
            no_hit,
        };
    }
    let mut sorted = errors.to_vec();
    sorted.sort_by(f32::total_cmp);
    let rank = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    let mean = (sorted.iter().map(|&e| f64::from(e)).sum::<f64>() / sorted.len() as f64) as f32;
    UvError {
        mean,
        p95: sorted[rank - 1],
        max: sorted[sorted.len() - 1],
        pixels: sorted.len(),
        no_hit,
    }
}

/// Mean of the R channel (height fetches) of a `debug: Samples` frame over covered pixels.
pub(crate) fn mean_fetches(frame: &Frame) -> f32 {
    let (sum, n) = frame
        .pixels
        .iter()
        .filter(|p| covered(**p))
        .fold((0.0f64, 0usize), |(s, n), p| (s + f64::from(p[0]), n + 1));
    if n == 0 { f32::NAN } else { (sum / n as f64) as f32 }
}
