//! The accuracy/cost sweep: every technique, sample count, view angle and height map, with uv
//! error, image error, GPU time ratio and height fetches, written as CSV, markdown and SVG.

use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::Compiled;
use crate::material::DebugOutput;
use crate::render::{self, Frame, Gpu, PreparedDraw, TargetFormat, View, median, time_draws};
use crate::surface::heightfield::HeightFunction;
use crate::surface::mesh::{Mesh, builtin};
use crate::surface::procedural::Pattern;

use super::ground_truth::{Fetches, GroundTruth, UvError, fetch_stats, pixel_fetches, summarise};
use super::scene::{self, MODEL};
use super::{Output, Surface, Technique, TechniqueConfig, compile, material_source, texture_only_source};

/// What a sweep covers and how hard it looks.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    /// The permutations measured.
    pub configs: Vec<TechniqueConfig>,
    /// View angles from the normal, in degrees.
    pub views: Vec<f32>,
    /// The height maps.
    pub surfaces: Vec<Surface>,
    /// Edge of the square frames the uv and image errors are measured on.
    pub error_size: u32,
    /// View azimuths per view angle, evenly spread over 360 degrees: uv errors and fetches
    /// aggregate all of them.
    pub azimuths: u32,
    /// Cells per side of the displaced reference grid.
    pub reference_grid: u32,
    /// Edge of the square frames that are timed.
    pub timing_size: u32,
    /// Frames timed per permutation (and again for its texture-only baseline).
    pub timing_frames: u32,
}

/// The sample counts of the full sweep.
pub const FULL_SAMPLES: [u32; 6] = [4, 8, 16, 32, 64, 128];
/// The view angles of the full sweep, in degrees from the normal.
pub const FULL_VIEWS: [f32; 5] = [0.0, 30.0, 60.0, 75.0, 85.0];

/// Relief's refinement sweep of the full run: 0..=8 steps at this layer count (every other count
/// runs [`FULL_RELIEF_REFINE`] steps). Timing every count x every step at 1024x1024 would take
/// over an hour on lavapipe; 0 steps is steep parallax at any count anyway.
pub const FULL_REFINE_SWEEP_SAMPLES: u32 = 16;
/// Refinement steps of relief at every layer count (Policarpo et al. 2005 use 5 or 6).
pub const FULL_RELIEF_REFINE: u32 = 5;

/// Every technique at every layer range `(min, max)` (a fixed count is `(n, n)`); the techniques
/// that refine (relief, cone stepping) at every range with each of `refine` steps. For max-mip
/// the range bounds its traversal's iterations.
pub fn technique_grid(samples: &[(u32, u32)], refine: &[u32]) -> Vec<TechniqueConfig> {
    let mut configs = Vec::new();
    for technique in Technique::ALL {
        let config = |(min, max): (u32, u32), refine_steps| TechniqueConfig {
            technique,
            samples: max,
            min_samples: if min == max { 0 } else { min },
            refine_steps,
        };
        match (technique.marches(), technique.refines()) {
            (false, _) => configs.push(TechniqueConfig::plain(technique)),
            (true, false) => configs.extend(samples.iter().map(|&range| config(range, 0))),
            (true, true) => {
                for &range in samples {
                    configs.extend(refine.iter().map(|&steps| config(range, steps)));
                }
            }
        }
    }
    configs
}

/// Keeps only the configurations of `techniques` (all of them when it is empty).
pub fn only(configs: Vec<TechniqueConfig>, techniques: &[Technique]) -> Vec<TechniqueConfig> {
    if techniques.is_empty() {
        return configs;
    }
    configs
        .into_iter()
        .filter(|c| techniques.contains(&c.technique))
        .collect()
}

/// Fixed layer counts as the ranges [`technique_grid`] takes.
pub fn fixed(counts: &[u32]) -> Vec<(u32, u32)> {
    counts.iter().map(|&n| (n, n)).collect()
}

/// Azimuths per view of the full and quick sweeps.
pub const DEFAULT_AZIMUTHS: u32 = 8;

impl SweepConfig {
    /// The full grid: 29 permutations (steep and occlusion at 4..128 layers, relief at 4..128
    /// layers with 5 steps and at 16 layers with 0..=8 steps) x 5 views x 2 height maps, errors
    /// at 256x256 against a 512-cell reference, 30 timed frames at 1024x1024.
    pub fn full() -> SweepConfig {
        let mut configs = technique_grid(&fixed(&FULL_SAMPLES), &[FULL_RELIEF_REFINE]);
        configs.extend(
            (0..=8)
                .filter(|&r| r != FULL_RELIEF_REFINE)
                .map(|refine_steps| TechniqueConfig::fixed(Technique::Relief, FULL_REFINE_SWEEP_SAMPLES, refine_steps)),
        );
        SweepConfig {
            configs,
            views: FULL_VIEWS.to_vec(),
            surfaces: vec![Surface::pattern(Pattern::Bumps), Surface::pattern(Pattern::Bricks)],
            error_size: 256,
            azimuths: DEFAULT_AZIMUTHS,
            reference_grid: 512,
            timing_size: 1024,
            timing_frames: 30,
        }
    }

    /// A smoke run: 2 counts, relief with 0 and 5 steps, 3 views, small frames, 10 timed frames.
    pub fn quick() -> SweepConfig {
        SweepConfig {
            configs: technique_grid(&fixed(&[8, 32]), &[0, 5]),
            views: vec![0.0, 60.0, 85.0],
            error_size: 128,
            reference_grid: 256,
            timing_size: 256,
            timing_frames: 10,
            ..SweepConfig::full()
        }
    }

    /// Overrides the views, the layer ranges and refinement steps (either rebuilds the
    /// technique grid, the other keeping this config's values) and the azimuth count.
    pub fn apply(
        &mut self,
        views: Option<Vec<f32>>,
        samples: Option<Vec<(u32, u32)>>,
        refine: Option<Vec<u32>>,
        azimuths: u32,
    ) {
        if let Some(views) = views {
            self.views = views;
        }
        if samples.is_some() || refine.is_some() {
            let marching = |c: &&TechniqueConfig| c.technique.marches();
            let mut ranges: Vec<(u32, u32)> = Vec::new();
            let mut steps: Vec<u32> = Vec::new();
            for c in self.configs.iter().filter(marching) {
                let range = (c.min_samples_column(), c.samples);
                if !ranges.contains(&range) {
                    ranges.push(range);
                }
                if c.technique.refines() && !steps.contains(&c.refine_steps) {
                    steps.push(c.refine_steps);
                }
            }
            let ranges = samples.unwrap_or(ranges);
            // The full grid's 0..=8 steps belong to its 16-layer refinement sweep only.
            let steps = refine.unwrap_or(if steps.len() > 2 {
                vec![FULL_RELIEF_REFINE]
            } else {
                steps
            });
            self.configs = technique_grid(&ranges, &steps);
        }
        self.azimuths = azimuths;
    }

    /// Number of rows the sweep produces (a graph height skips cone stepping and max-mip).
    pub fn len(&self) -> usize {
        let per_view: usize = self
            .surfaces
            .iter()
            .map(|s| self.configs.iter().filter(|c| s.measures(c.technique)).count())
            .sum();
        per_view * self.views.len()
    }

    /// Whether the sweep has no row at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One measured permutation.
#[derive(Clone, Debug)]
pub struct Row {
    /// The permutation.
    pub config: TechniqueConfig,
    /// View angle from the normal, degrees.
    pub view_deg: f32,
    /// The height map's name.
    pub heightmap: String,
    /// uv error against the ground truth.
    pub uv: UvError,
    /// RMSE of the shaded image against displaced geometry.
    pub image_rmse: f32,
    /// Median GPU time of the shaded permutation and of texture-only, in milliseconds.
    pub time_ms: f64,
    /// Median GPU time of the texture-only baseline timed next to it, ms.
    pub baseline_ms: f64,
    /// `time_ms / baseline_ms`.
    pub time_ratio: f64,
    /// Height fetches per pixel over all azimuths: mean, p95 and max.
    pub fetches: Fetches,
    /// The mean uv error of the worst azimuth, texels.
    pub uv_err_worst_azimuth: f32,
}

/// A finished sweep.
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// Every row, in sweep order.
    pub rows: Vec<Row>,
    /// Each surface's name and the unit its uv errors are in ([`crate::measure::Height::unit_note`]).
    pub units: Vec<(String, String)>,
    /// `name (backend, device type, driver)`.
    pub adapter: String,
    /// Wall-clock time of the whole sweep.
    pub duration: Duration,
    /// What was swept.
    pub config: SweepConfig,
}

/// The adapter as the reports name it.
pub fn adapter_description(gpu: &Gpu) -> String {
    let info = &gpu.adapter_info;
    format!(
        "{} ({:?}, {:?}, driver {} {})",
        info.name, info.backend, info.device_type, info.driver, info.driver_info
    )
}

fn render_frame(gpu: &Gpu, compiled: &Compiled, mesh: &Mesh, view: &View) -> Result<Frame, String> {
    render::render_material(gpu, compiled, mesh, MODEL, view).map_err(|e| format!("{}: {e}", compiled.key()))
}

/// Median GPU time of `frames` draws, in ms; NaN where the adapter has no timestamps.
pub(crate) fn time(gpu: &Gpu, compiled: &Compiled, mesh: &Mesh, view: &View, frames: u32) -> Result<f64, String> {
    if !gpu.timestamps || frames == 0 {
        return Ok(f64::NAN);
    }
    let textures = render::material::load_textures(compiled).map_err(|e| e.to_string())?;
    let draw = PreparedDraw::new(compiled, &textures, mesh, MODEL, view, None).map_err(|e| e.to_string())?;
    let times = time_draws(gpu, &draw.spec(compiled, view), frames).map_err(|e| format!("{}: {e}", compiled.key()))?;
    Ok(median(&times) * 1e-6)
}

fn compile_for(config: &TechniqueConfig, surface: &Surface, output: Output) -> Result<Compiled, String> {
    compile(&material_source(config, surface, output), surface).map_err(|e| format!("{}: {e}", config.label()))
}

/// Renders the unshifted uv and computes the ground truth of one view of one surface.
pub fn ground_truth(gpu: &Gpu, surface: &Surface, view_deg: f32, size: u32) -> Result<GroundTruth, String> {
    let field = surface.height()?;
    let quad = builtin("quad").expect("the quad is built in");
    let view = scene::view(view_deg, size, TargetFormat::Rgba32Float)?;
    let uv0 = render_frame(
        gpu,
        &compile_for(
            &TechniqueConfig::plain(Technique::Normal),
            surface,
            Output::Debug(DebugOutput::Uv),
        )?,
        &quad,
        &view,
    )?;
    Ok(GroundTruth::new(
        &uv0,
        &view.camera,
        1,
        &field,
        surface.scale,
        surface.bias,
        super::error_texels(&field),
    ))
}

/// The uv error of one permutation against a ground truth of the same view and size.
pub fn uv_error(
    gpu: &Gpu,
    config: &TechniqueConfig,
    surface: &Surface,
    view_deg: f32,
    truth: &GroundTruth,
) -> Result<(UvError, Frame), String> {
    let quad = builtin("quad").expect("the quad is built in");
    let view = scene::view(view_deg, truth.width, TargetFormat::Rgba32Float)?;
    let frame = render_frame(
        gpu,
        &compile_for(config, surface, Output::Debug(DebugOutput::Uv))?,
        &quad,
        &view,
    )?;
    Ok((truth.errors(&frame)?, frame))
}

/// The modules of one permutation: its uv and fetch-count views and its shaded output.
struct Modules {
    uv: Compiled,
    samples: Compiled,
    shaded: Compiled,
}

/// One view angle of one surface from every azimuth: the tiled quad, each azimuth's view and
/// ground truth.
pub struct AzimuthTruths {
    /// Tiles per side of the quad.
    pub tiles: u32,
    /// The quad.
    pub mesh: Mesh,
    /// (view, truth) per azimuth.
    pub views: Vec<(View, GroundTruth)>,
}

/// Renders the unshifted uv of a [`scene::tiled_quad`] at `view_deg` from `azimuths` directions
/// and computes each one's ground truth on `field` (the surface's [`Surface::height`], read
/// once by the caller for all its views).
pub fn azimuth_truths(
    gpu: &Gpu,
    surface: &Surface,
    field: &dyn HeightFunction,
    view_deg: f32,
    azimuths: u32,
    size: u32,
) -> Result<AzimuthTruths, String> {
    let uv0_module = compile_for(
        &TechniqueConfig::plain(Technique::Normal),
        surface,
        Output::Debug(DebugOutput::Uv),
    )?;
    let directions = scene::azimuths(azimuths);
    let widest = directions.iter().map(scene::Azimuth::side).fold(1.0, f32::max);
    let tiles = scene::tiles_for(view_deg, surface.depth(), widest);
    let mesh = scene::tiled_quad(tiles);
    let mut views = Vec::new();
    for azimuth in &directions {
        let view = scene::uv_view(view_deg, azimuth, size)?;
        let uv0 = render_frame(gpu, &uv0_module, &mesh, &view)?;
        let truth = GroundTruth::new(
            &uv0,
            &view.camera,
            tiles,
            field,
            surface.scale,
            surface.bias,
            super::error_texels(field),
        );
        views.push((view, truth));
    }
    Ok(AzimuthTruths { tiles, mesh, views })
}

/// A permutation's uv error and fetches over every azimuth of `truths`, and its worst
/// azimuth's mean error.
pub fn azimuth_errors(
    gpu: &Gpu,
    uv_module: &Compiled,
    samples_module: &Compiled,
    truths: &AzimuthTruths,
) -> Result<(UvError, Fetches, f32), String> {
    let mut errors = Vec::new();
    let mut counts = Vec::new();
    let mut no_hit = 0;
    let mut worst = 0.0f32;
    for (view, truth) in &truths.views {
        let frame = render_frame(gpu, uv_module, &truths.mesh, view)?;
        let here: Vec<f32> = truth.pixel_errors(&frame)?.into_iter().flatten().collect();
        let mean = summarise(&here, 0).mean;
        if !mean.is_nan() {
            worst = worst.max(mean);
        }
        errors.extend(here);
        no_hit += truth.no_hit();
        counts.extend(pixel_fetches(&render_frame(gpu, samples_module, &truths.mesh, view)?));
    }
    Ok((summarise(&errors, no_hit), fetch_stats(&counts), worst))
}

/// Runs the sweep; `progress` hears each finished row's label.
pub fn run(gpu: &Gpu, config: &SweepConfig, mut progress: impl FnMut(&str)) -> Result<SweepResult, String> {
    let start = Instant::now();
    let quad = builtin("quad").expect("the quad is built in");
    let mut rows = Vec::with_capacity(config.len());
    let mut units = Vec::new();
    for surface in &config.surfaces {
        let field = surface.height()?;
        units.push((surface.name(), field.unit_note()));
        // The displaced grid samples `field` at its vertices: a graph height as the truth sees it.
        let reference_mesh = scene::reference_mesh(config.reference_grid, &field, surface.scale, surface.bias);
        let texture_only = compile(&texture_only_source(surface), surface).map_err(|e| e.to_string())?;
        let configs: Vec<TechniqueConfig> = config
            .configs
            .iter()
            .copied()
            .filter(|c| surface.measures(c.technique))
            .collect();
        // Each permutation's modules once per surface: views and azimuths only move the camera.
        let modules = configs
            .iter()
            .map(|technique| {
                Ok(Modules {
                    uv: compile_for(technique, surface, Output::Debug(DebugOutput::Uv))?,
                    samples: compile_for(technique, surface, Output::Debug(DebugOutput::Samples))?,
                    shaded: compile_for(technique, surface, Output::Shaded)?,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        for &view_deg in &config.views {
            let truths = azimuth_truths(gpu, surface, &field, view_deg, config.azimuths, config.error_size)?;
            // Image error and timing: one azimuth, the built-in quad filling the frame.
            let shaded_view = scene::view(view_deg, config.error_size, TargetFormat::Rgba8)?;
            let timing_view = scene::view(view_deg, config.timing_size, TargetFormat::Rgba8)?;
            let reference = render_frame(gpu, &texture_only, &reference_mesh, &shaded_view)?;
            for (technique, modules) in configs.iter().zip(&modules) {
                let (uv, fetches, uv_err_worst_azimuth) = azimuth_errors(gpu, &modules.uv, &modules.samples, &truths)?;
                let image_rmse = render::rmse(&render_frame(gpu, &modules.shaded, &quad, &shaded_view)?, &reference);
                // The baseline is re-timed next to every permutation so drift hits both.
                let baseline_ms = time(gpu, &texture_only, &quad, &timing_view, config.timing_frames)?;
                let time_ms = time(gpu, &modules.shaded, &quad, &timing_view, config.timing_frames)?;
                let row = Row {
                    config: *technique,
                    view_deg,
                    heightmap: surface.name(),
                    uv,
                    image_rmse,
                    time_ms,
                    baseline_ms,
                    time_ratio: time_ms / baseline_ms,
                    fetches,
                    uv_err_worst_azimuth,
                };
                progress(&format!("{} {} {view_deg}deg", row.heightmap, technique.label()));
                rows.push(row);
            }
        }
    }
    Ok(SweepResult {
        rows,
        units,
        adapter: adapter_description(gpu),
        duration: start.elapsed(),
        config: config.clone(),
    })
}

/// The CSV header; the first eleven columns are the contract, in its order. uv errors
/// and fetches aggregate every azimuth of the tiled quad; `image_rmse` and the times are of the
/// built-in quad at azimuth 0. `samples` is the most layers, `samples_min` the fewest.
pub const CSV_HEADER: &str = "technique,samples,refine_steps,view_deg,heightmap,uv_err_mean,uv_err_p95,uv_err_max,image_rmse,time_ratio,fetches,uv_pixels,uv_no_hit,time_ms,baseline_ms,uv_err_p99,uv_bad_frac,fetches_p95,fetches_max,uv_err_worst_azimuth,samples_min,azimuths";

/// The sweep as CSV text: [`CSV_HEADER`], then one line per row.
pub fn to_csv(result: &SweepResult) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in &result.rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.5},{:.5},{:.5},{:.5},{:.4},{:.3},{},{},{:.4},{:.4},{:.5},{:.5},{:.1},{:.1},{:.5},{},{}",
            r.config.technique.name(),
            r.config.samples_column(),
            r.config.refine_column(),
            r.view_deg,
            r.heightmap,
            r.uv.mean,
            r.uv.p95,
            r.uv.max,
            r.image_rmse,
            r.time_ratio,
            r.fetches.mean,
            r.uv.pixels,
            r.uv.no_hit,
            r.time_ms,
            r.baseline_ms,
            r.uv.p99,
            r.uv.bad_frac,
            r.fetches.p95,
            r.fetches.max,
            r.uv_err_worst_azimuth,
            r.config.min_samples_column(),
            result.config.azimuths,
        );
    }
    s
}

/// A markdown report: what ran where, then every row.
pub(crate) fn to_markdown(result: &SweepResult) -> String {
    let c = &result.config;
    let mut s = String::from("# relief sweep\n\n");
    let _ = writeln!(s, "- adapter: {}", result.adapter);
    let _ = writeln!(
        s,
        "- duration: {:.1} s, {} rows",
        result.duration.as_secs_f64(),
        result.rows.len()
    );
    let _ = writeln!(
        s,
        "- errors on {0}x{0} frames (orthographic, built-in quad), image reference: displaced grid of {1} cells; timing: median of {2} frames at {3}x{3}, shaded, over texture-only timed next to it",
        c.error_size, c.reference_grid, c.timing_frames, c.timing_size
    );
    s.push_str("- uv errors in texels over all covered pixels (no pixel lacked a true intersection unless `no hit` says so); samples = layers (min = max), 0 = no march\n");
    for (name, unit) in &result.units {
        let _ = writeln!(s, "- {name}: uv errors in {unit}");
    }
    s.push('\n');
    s.push_str("| technique | samples | refine | view | heightmap | uv mean | uv p95 | uv max | image RMSE | time ratio | fetches | no hit |\n");
    s.push_str("|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in &result.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.4} | {:.2} | {:.1} | {} |",
            r.config.technique.name(),
            r.config.samples_column(),
            r.config.refine_column(),
            r.view_deg,
            r.heightmap,
            r.uv.mean,
            r.uv.p95,
            r.uv.max,
            r.image_rmse,
            r.time_ratio,
            r.fetches.mean,
            r.uv.no_hit
        );
    }
    s
}

/// The refining techniques' curves in the plot: the refinement count nearest 5 that the sweep has.
fn plotted_refine(result: &SweepResult) -> u32 {
    let steps: Vec<u32> = result
        .rows
        .iter()
        .filter(|r| r.config.technique.refines())
        .map(|r| r.config.refine_steps)
        .collect();
    steps.iter().copied().min_by_key(|s| s.abs_diff(5)).unwrap_or(0)
}

/// What a plot of the sweep draws: uv error p95 against the time ratio (`sweep.svg`), or mean
/// uv error against mean fetches (`per_fetch.svg`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Plot {
    /// p95 against GPU time over texture-only.
    ErrorPerTime,
    /// Mean against mean height fetches.
    ErrorPerFetch,
}

impl Plot {
    fn x(self, r: &Row) -> f64 {
        match self {
            Plot::ErrorPerTime => r.time_ratio,
            Plot::ErrorPerFetch => f64::from(r.fetches.mean),
        }
    }
    fn y(self, r: &Row) -> f64 {
        match self {
            Plot::ErrorPerTime => f64::from(r.uv.p95),
            Plot::ErrorPerFetch => f64::from(r.uv.mean),
        }
    }
    fn axes(self) -> (&'static str, &'static str) {
        match self {
            Plot::ErrorPerTime => ("GPU time / texture-only", "uv error p95 (texels)"),
            Plot::ErrorPerFetch => ("mean height fetches", "uv error mean (texels)"),
        }
    }
}

/// uv error against time ratio or fetches ([`Plot`]), log axes, one curve per technique (sample
/// counts along it; the refining techniques at one refinement count), one panel per height map
/// and view angle; techniques that fetch nothing are left out of the per-fetch plot.
pub(crate) fn write_svg(result: &SweepResult, path: &Path, plot: Plot) -> Result<(), String> {
    use plotters::prelude::*;
    let views = &result.config.views;
    let maps: Vec<String> = result.config.surfaces.iter().map(Surface::name).collect();
    let refine = plotted_refine(result);
    let (cols, rows) = (views.len().max(1), maps.len().max(1));
    let root = SVGBackend::new(path, (360 * cols as u32, 320 * rows as u32)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((rows, cols));
    let colours = [
        BLACK,
        RED,
        MAGENTA,
        BLUE,
        GREEN,
        CYAN,
        RGBColor(230, 140, 0),
        RGBColor(120, 60, 160),
    ];
    let floor = 1e-3f64;
    for (i, panel) in panels.iter().enumerate() {
        let (map, view) = (&maps[i / cols], views[i % cols]);
        let here: Vec<&Row> = result
            .rows
            .iter()
            .filter(|r| &r.heightmap == map && r.view_deg == view)
            .collect();
        let finite = |v: f64| v.is_finite() && v > 0.0;
        let xs: Vec<f64> = here.iter().map(|r| plot.x(r)).filter(|v| finite(*v)).collect();
        let ys: Vec<f64> = here
            .iter()
            .map(|r| plot.y(r).max(floor))
            .filter(|v| finite(*v))
            .collect();
        let (x0, x1) = xs.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let (y0, y1) = ys.iter().fold((f64::MAX, f64::MIN), |(a, b), &y| (a.min(y), b.max(y)));
        let (x0, x1) = if x0 < x1 { (x0 / 1.1, x1 * 1.1) } else { (0.5, 2.0) };
        let (y0, y1) = if y0 < y1 { (y0 / 1.5, y1 * 1.5) } else { (floor, 10.0) };
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{map}, {view} deg"), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(48)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| err(&e))?;
        let (x_desc, y_desc) = plot.axes();
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .draw()
            .map_err(|e| err(&e))?;
        for (technique, colour) in Technique::ALL.iter().zip(colours) {
            let mut points: Vec<(u32, f64, f64)> = here
                .iter()
                .filter(|r| {
                    r.config.technique == *technique && (!technique.refines() || r.config.refine_steps == refine)
                })
                .map(|r| (r.config.samples, plot.x(r), plot.y(r).max(floor)))
                .filter(|p| finite(p.1) && finite(p.2))
                .collect();
            points.sort_by_key(|p| p.0);
            let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.1, p.2)).collect();
            if points.is_empty() {
                continue;
            }
            let label = if technique.refines() {
                format!("{} (r={refine})", technique.name())
            } else {
                technique.name().to_string()
            };
            chart
                .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            chart
                .draw_series(xy.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                .map_err(|e| err(&e))?;
        }
        if i == 0 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Writes `sweep.csv`, `sweep.md`, `budget.md`, `per_fetch.md` and `rows.md` (the tables of
/// [`super::budget`], computed from the CSV text), `sweep.svg` and `per_fetch.svg` into `dir`
/// (created if missing).
pub fn write_outputs(result: &SweepResult, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))
    };
    let csv = to_csv(result);
    write("budget.md", super::budget::budget_markdown(&csv)?)?;
    write("per_fetch.md", super::budget::per_fetch_markdown(&csv)?)?;
    let mut rows = String::from("# Every row, with the error's tail\n");
    for surface in &result.config.surfaces {
        rows.push_str(&super::budget::rows_markdown(&csv, &surface.name())?);
    }
    write("rows.md", rows)?;
    write("sweep.csv", csv)?;
    write("sweep.md", to_markdown(result))?;
    write_svg(result, &dir.join("sweep.svg"), Plot::ErrorPerTime)?;
    write_svg(result, &dir.join("per_fetch.svg"), Plot::ErrorPerFetch)
}
