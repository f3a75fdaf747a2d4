//! `relief tune`: the cheapest marching setting whose uv error stays under a budget on a
//! material's own height map, at every listed view and from every azimuth.
//!
//! Candidates are the marching techniques (steep, occlusion, relief, cone stepping, max-mip) at
//! layer ranges `(min, max)` (for max-mip: its iteration bound) and, for relief and cone stepping,
//! refinement steps ([`candidates`]). Each is measured like a sweep
//! row (the tiled quad from every azimuth against the exact first intersection), hardest view
//! first, and dropped at the first view whose p95 is over the budget, so most candidates cost
//! one view. The cheapest survivor is the one with the fewest mean fetches over the views; the
//! time ratio (timed only for those within 1% of the fewest) breaks ties.

use std::time::Instant;

use crate::Compiled;
use crate::material::DebugOutput;
use crate::render::{Gpu, TargetFormat};

use super::scene;
use super::sweep::{AzimuthTruths, azimuth_errors, azimuth_truths};
use super::{Output, Surface, Technique, TechniqueConfig, compile, material_source, texture_only_source};

/// What to tune for.
#[derive(Clone, Debug)]
pub struct TuneConfig {
    /// uv error budget: p95 at every view, in texels.
    pub budget: f32,
    /// View angles, degrees.
    pub views: Vec<f32>,
    /// Azimuths per view.
    pub azimuths: u32,
    /// Edge of the square error frames.
    pub size: u32,
    /// Timing frames for the tie-break (at 256x256).
    pub timing_frames: u32,
    /// The settings tried ([`candidates`] by default).
    pub candidates: Vec<TechniqueConfig>,
}

impl TuneConfig {
    /// The defaults of `relief tune`: views 0, 30, 60, 75, 85, 4 azimuths, 128x128 frames.
    pub fn new(budget: f32) -> TuneConfig {
        TuneConfig {
            budget,
            views: vec![0.0, 30.0, 60.0, 75.0, 85.0],
            azimuths: 4,
            size: 128,
            timing_frames: 10,
            candidates: candidates(),
        }
    }
}

/// One measured candidate.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The setting.
    pub config: TechniqueConfig,
    /// Mean fetches over the views it was measured at.
    pub mean_fetches: f32,
    /// The largest p95 over those views, texels.
    pub worst_p95: f32,
    /// The view whose p95 was largest (or where it first went over the budget).
    pub worst_view: f32,
    /// Whether it stayed under the budget at every view.
    pub feasible: bool,
    /// GPU time over texture-only (only timed for the tie-break; NaN otherwise).
    pub time_ratio: f64,
}

/// The outcome of a tune.
#[derive(Clone, Debug)]
pub struct TuneResult {
    /// Every candidate, cheapest feasible first, then the infeasible ones.
    pub candidates: Vec<Candidate>,
    /// Seconds the tune took.
    pub seconds: f64,
}

impl TuneResult {
    /// The chosen setting, if any candidate met the budget.
    pub fn best(&self) -> Option<&Candidate> {
        self.candidates.first().filter(|c| c.feasible)
    }
}

/// The layer ranges tried: fixed counts 4..128 and `max / 4 .. max` ranges (cheaper head-on).
pub fn layer_ranges() -> Vec<(u32, u32)> {
    let mut ranges = Vec::new();
    for max in [4, 8, 16, 24, 32, 48, 64, 96, 128] {
        ranges.push((max, max));
        if max >= 8 {
            ranges.push((max / 4, max));
        }
    }
    ranges
}

/// Every candidate: steep, occlusion and max-mip at each range, relief and cone stepping at each
/// range with 2..=6 steps.
pub fn candidates() -> Vec<TechniqueConfig> {
    let mut out = Vec::new();
    for (min, max) in layer_ranges() {
        let config = |technique, refine_steps| TechniqueConfig {
            technique,
            samples: max,
            min_samples: if min == max { 0 } else { min },
            refine_steps,
        };
        out.push(config(Technique::Steep, 0));
        out.push(config(Technique::Occlusion, 0));
        out.push(config(Technique::MaxMip, 0));
        for steps in 2..=6 {
            out.push(config(Technique::Relief, steps));
            out.push(config(Technique::ConeStep, steps));
        }
    }
    out
}

/// Tunes `surface`; `progress` hears (done, total, label) after each measured view.
pub fn tune(
    gpu: &Gpu,
    surface: &Surface,
    config: &TuneConfig,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<TuneResult, String> {
    let start = Instant::now();
    // Hardest (most grazing) view first: it rejects most candidates.
    let mut views = config.views.clone();
    views.sort_by(|a, b| b.total_cmp(a));
    let field = surface.height()?;
    let truths: Vec<(f32, AzimuthTruths)> = views
        .iter()
        .map(|&v| {
            Ok((
                v,
                azimuth_truths(gpu, surface, &field, v, config.azimuths, config.size)?,
            ))
        })
        .collect::<Result<_, String>>()?;
    // A graph height takes no acceleration data: its candidates march the graph itself.
    let all: Vec<TechniqueConfig> = config
        .candidates
        .iter()
        .copied()
        .filter(|c| surface.measures(c.technique))
        .collect();
    let total = all.len() * truths.len();
    let mut done = 0;
    let mut measured = Vec::new();
    for technique in all {
        let compile_as = |output| {
            compile(&material_source(&technique, surface, output), surface)
                .map_err(|e| format!("{}: {e}", technique.label()))
        };
        let uv: Compiled = compile_as(Output::Debug(DebugOutput::Uv))?;
        let samples: Compiled = compile_as(Output::Debug(DebugOutput::Samples))?;
        let mut fetches = Vec::new();
        let (mut worst_p95, mut worst_view, mut feasible) = (0.0f32, views[0], true);
        for (view, truth) in &truths {
            let (error, fetch, _) = azimuth_errors(gpu, &uv, &samples, truth)?;
            done += 1;
            progress(done, total, &technique.label());
            fetches.push(fetch.mean);
            if !(error.p95 <= worst_p95) {
                worst_p95 = error.p95;
                worst_view = *view;
            }
            if !(error.p95 < config.budget) {
                feasible = false;
                worst_view = *view;
                // Skip its other views; count them as done for the progress bar.
                done += truths.len() - fetches.len();
                break;
            }
        }
        measured.push(Candidate {
            config: technique,
            mean_fetches: fetches.iter().sum::<f32>() / fetches.len().max(1) as f32,
            worst_p95,
            worst_view,
            feasible,
            time_ratio: f64::NAN,
        });
    }
    measured.sort_by(|a, b| {
        b.feasible
            .cmp(&a.feasible)
            .then(a.mean_fetches.total_cmp(&b.mean_fetches))
    });
    // Tie-break by measured time among the feasible ones within 1% of the fewest fetches.
    if let Some(fewest) = measured.first().filter(|c| c.feasible).map(|c| c.mean_fetches) {
        let tied = measured
            .iter()
            .take_while(|c| c.feasible && c.mean_fetches <= fewest * 1.01)
            .count();
        if tied > 1 {
            let timing_view = scene::view(60.0, 256, TargetFormat::Rgba8)?;
            let quad = crate::surface::mesh::builtin("quad").expect("the quad is built in");
            let baseline = compile(&texture_only_source(surface), surface).map_err(|e| e.to_string())?;
            for c in measured.iter_mut().take(tied) {
                let shaded = compile(&material_source(&c.config, surface, Output::Shaded), surface)
                    .map_err(|e| e.to_string())?;
                let time = super::sweep::time(gpu, &shaded, &quad, &timing_view, config.timing_frames)?;
                let base = super::sweep::time(gpu, &baseline, &quad, &timing_view, config.timing_frames)?;
                c.time_ratio = time / base;
            }
            measured[..tied].sort_by(|a, b| a.time_ratio.total_cmp(&b.time_ratio));
        }
    }
    Ok(TuneResult {
        candidates: measured,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Sets a material's mode, samples and refinement steps to `config` (a marching technique).
pub fn apply(material: &mut crate::material::Material, config: &TechniqueConfig) {
    material.mode = config.technique.material_mode();
    material.samples = Some(crate::material::Samples {
        min: config.min_samples_column(),
        max: config.samples,
    });
    material.refine_steps = config.technique.refines().then_some(config.refine_steps);
}
