//! The measurement where the answer is known: flat fields, a tilted plane and a step, on the GPU
//! (64x64 frames) and for the CPU ground truth alone.

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use relief::measure::ground_truth::summarise;
use relief::measure::sweep::{self, CSV_HEADER, SweepConfig};
use relief::measure::{HeightSource, Surface, Technique, TechniqueConfig, scene};
use relief::render::{self, Gpu};
use relief::surface::heightfield::Heightfield;
use relief::surface::texture::Texture;

const SIZE: u32 = 64;

fn gpu() -> &'static Gpu {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    eprintln!("adapter: {}", sweep::adapter_description(gpu));
    gpu
}

fn config(technique: Technique, samples: u32, refine_steps: u32) -> TechniqueConfig {
    TechniqueConfig::fixed(technique, samples, refine_steps)
}

fn marching() -> Vec<TechniqueConfig> {
    vec![
        TechniqueConfig::plain(Technique::Parallax),
        config(Technique::Steep, 8, 0),
        config(Technique::Occlusion, 8, 0),
        config(Technique::Relief, 8, 3),
    ]
}

/// Float error of a uv found on the GPU: V comes from eye-to-surface vectors ~1000 long
/// interpolated in f32 (relative error ~1e-6), which moves a uv offset of `|z| / V.z` by about
/// 1e-6 of itself. In texels at 256 per uv, plus 1e-4 for the uv itself.
fn float_bound(view_deg: f32, z: f32) -> f32 {
    1e-4 + 2e-6 * z.abs() / view_deg.to_radians().cos() * 256.0
}

fn flat(value: f32, scale: f32, bias: f32) -> Surface {
    Surface {
        source: HeightSource::Constant(value),
        scale,
        bias,
    }
}

fn check_exact(surface: &Surface, configs: &[TechniqueConfig], views: &[f32]) {
    let gpu = gpu();
    let z = surface.scale
        * match surface.source {
            HeightSource::Constant(c) => c,
            _ => unreachable!("flat fields only"),
        }
        + surface.bias;
    for &view in views {
        let truth = sweep::ground_truth(gpu, surface, view, SIZE).unwrap();
        for config in configs {
            let (error, _) = sweep::uv_error(gpu, config, surface, view, &truth).unwrap();
            assert_eq!(
                error.pixels,
                (SIZE * SIZE) as usize,
                "{} at {view}: every pixel is covered",
                config.label()
            );
            assert!(
                error.max <= float_bound(view, z),
                "{} at {view} deg on {}: max uv error {} texels",
                config.label(),
                surface.name(),
                error.max
            );
        }
    }
}

#[test]
fn flat_field_at_the_polygon_is_exact_for_every_technique() {
    // z = 0.05 * 1 - 0.05 = 0: the surface is the polygon, so even no shift at all is exact.
    let configs: Vec<_> = [
        TechniqueConfig::plain(Technique::Normal),
        TechniqueConfig::plain(Technique::ParallaxLimited),
    ]
    .into_iter()
    .chain(marching())
    .collect();
    check_exact(&flat(1.0, 0.05, -0.05), &configs, &[0.0, 60.0, 85.0]);
}

#[test]
fn flat_field_below_the_polygon_is_exact_for_every_uv_search() {
    // z = -0.05, the bottom of the field: parallax is exact on any flat field, and the march
    // ends on its last layer exactly there.
    check_exact(&flat(0.0, 0.05, -0.05), &marching(), &[0.0, 60.0, 85.0]);
    // Offset limiting drops 1 / V.z, which is 1 only head-on.
    check_exact(
        &flat(0.0, 0.05, -0.05),
        &[TechniqueConfig::plain(Technique::ParallaxLimited)],
        &[0.0],
    );
    // Scale 0 with a bias: every sample sits on the surface.
    check_exact(&flat(0.5, 0.0, -0.03), &marching(), &[30.0, 75.0]);
}

#[test]
fn flat_field_error_of_no_shift_is_the_parallax_offset() {
    // Normal mapping ignores z = -0.05: its error is |z| tan(view) in texels, which shows the
    // metric measures what it claims and is not trivially zero.
    let gpu = gpu();
    let surface = flat(0.0, 0.05, -0.05);
    let truth = sweep::ground_truth(gpu, &surface, 60.0, SIZE).unwrap();
    let (error, _) = sweep::uv_error(gpu, &TechniqueConfig::plain(Technique::Normal), &surface, 60.0, &truth).unwrap();
    let expected = 0.05 * 60f32.to_radians().tan() * 256.0;
    assert!(
        (error.mean - expected).abs() < 0.01 * expected,
        "mean {} vs {expected}",
        error.mean
    );
}

/// A 256x256 8-bit grey ramp, row y = y / 255: bilinear filtering makes it the plane
/// h(v) = (256 v - 0.5) / 255 between the first and last texel centres.
fn ramp_png() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relief-measure-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ramp.png");
    let texels = (0..256 * 256).map(|k| {
        let h = (k / 256) as f32 / 255.0;
        [h, h, h, 1.0]
    });
    Texture::new(256, 256, 1, 8, texels.collect())
        .unwrap()
        .save_png(&path, 8)
        .unwrap();
    path
}

/// Rays whose whole march stays on the plane: uv0.v in [0.01, 0.85] and the march spans
/// `scale * tan(view)` <= 0.087 uv further down at 60 degrees, below the last texel centre.
fn on_plane(uv0: Vec2) -> bool {
    (0.01..=0.85).contains(&uv0.y)
}

/// The ramp as a surface, `z = 0.05 h - 0.05`, and its ground truth at 60 degrees.
fn tilted_plane(gpu: &Gpu) -> (Surface, relief::measure::ground_truth::GroundTruth) {
    let surface = Surface {
        source: HeightSource::File(ramp_png()),
        scale: 0.05,
        bias: -0.05,
    };
    let truth = sweep::ground_truth(gpu, &surface, 60.0, SIZE).unwrap();
    (surface, truth)
}

/// uv error of `config` on [`tilted_plane`] over the pixels whose march stays on the plane.
fn plane_errors(
    gpu: &Gpu,
    surface: &Surface,
    truth: &relief::measure::ground_truth::GroundTruth,
    config: &TechniqueConfig,
) -> relief::measure::ground_truth::UvError {
    let (_, frame) = sweep::uv_error(gpu, config, surface, 60.0, truth).unwrap();
    let per_pixel = truth.pixel_errors(&frame).unwrap();
    let kept: Vec<f32> = per_pixel
        .iter()
        .zip(&truth.uv0)
        .filter(|(_, uv)| uv.is_some_and(on_plane))
        .filter_map(|(e, _)| *e)
        .collect();
    assert!(kept.len() > (SIZE * SIZE / 2) as usize, "most pixels see the plane");
    summarise(&kept, 0)
}

#[test]
fn parallax_occlusion_is_exact_on_a_tilted_plane() {
    let gpu = gpu();
    let (surface, truth) = tilted_plane(gpu);
    let errors = |config: &TechniqueConfig| plane_errors(gpu, &surface, &truth, config);
    // POM intersects the ray with the segment between two samples on the plane: the segment is
    // the plane, so only the samples' own error remains. llvmpipe filters unorm8 textures in
    // 8-bit arithmetic, so a filtered height is rounded to the nearest k / 255 (|dh| <= 1/510;
    // a GPU filtering in float gives ~1e-4 texel here). That moves the surface by
    // dz = scale / 510, and the hit along v by dz / (cot(view) + dz/dv of the plane).
    let (scale, slope) = (surface.scale, surface.scale * 256.0 / 255.0);
    let bound = (scale / 510.0) / (1.0 / 60f32.to_radians().tan() + slope) * 256.0 + 1e-3;
    let occlusion = errors(&config(Technique::Occlusion, 8, 0));
    eprintln!("occlusion on the plane: {occlusion:?} (bound {bound})");
    assert!(
        occlusion.max <= bound,
        "occlusion on a plane: max {} texels, bound {bound}",
        occlusion.max
    );
    // Steep parallax on the same plane is quantised to a layer: the check can fail.
    let steep = errors(&config(Technique::Steep, 8, 0));
    assert!(
        steep.mean > 10.0 * occlusion.max.max(1e-3),
        "steep mean {} vs occlusion max {}",
        steep.mean,
        occlusion.max
    );
}

#[test]
fn relief_refinement_converges_on_a_tilted_plane_and_beats_the_plain_march() {
    // The same plane and ground truth as above. Each binary-search step halves the bracket the
    // 8-layer march found (one layer is 0.05 / 8 in height, about 2.8 texels of uv at 60
    // degrees), so the error must fall step by step, down to the 8-bit filtering floor
    // computed in the test above (~0.04 texels here). With 0 steps relief mapping is the plain
    // march; with any step it must beat steep parallax at equal layers.
    let gpu = gpu();
    let (surface, truth) = tilted_plane(gpu);
    let errors = |config: &TechniqueConfig| plane_errors(gpu, &surface, &truth, config);
    let steep = errors(&config(Technique::Steep, 8, 0));
    let floor = (surface.scale / 510.0) / (1.0 / 60f32.to_radians().tan() + surface.scale * 256.0 / 255.0) * 256.0;
    let mut previous = steep.mean;
    for steps in 0..=6 {
        let relief = errors(&config(Technique::Relief, 8, steps));
        eprintln!("relief, 8 layers, {steps} steps: {relief:?} (steep: {steep:?}, floor {floor})");
        if steps == 0 {
            assert!(
                (relief.mean - steep.mean).abs() <= 1e-3 * steep.mean
                    && (relief.max - steep.max).abs() <= 1e-3 * steep.max,
                "relief with no refinement is the plain march: {relief:?} vs {steep:?}"
            );
            continue;
        }
        // Bisection: the worst error is the march's worst halved per step, plus the floor;
        // the mean falls by about half each step until it reaches the floor.
        let halved = 0.5f32.powi(steps as i32);
        assert!(
            relief.max <= steep.max * halved + floor && relief.mean < steep.mean,
            "relief with {steps} steps: {relief:?}, steep at 8 layers: {steep:?} (floor {floor})"
        );
        assert!(
            relief.mean < previous && relief.mean <= 0.5 * previous + floor,
            "{steps} steps: mean {} texels after {previous} with one step fewer",
            relief.mean
        );
        previous = relief.mean;
    }
    assert!(previous <= floor, "6 steps end at {previous} texels, floor {floor}");
}

/// The ray of ARCHITECTURE.md: uv(z) = uv0 + z (V.x, -V.y) / V.z.
fn ray(uv0: Vec2, v: Vec3, z: f32) -> Vec2 {
    uv0 + z * Vec2::new(v.x, -v.y) / v.z
}

fn view_vector(deg_from_normal: f32, azimuth_deg: f32) -> Vec3 {
    let (t, a) = (deg_from_normal.to_radians(), azimuth_deg.to_radians());
    Vec3::new(t.sin() * a.cos(), t.sin() * a.sin(), t.cos())
}

#[test]
fn ground_truth_agrees_with_ray_plane_intersection() {
    let field = Heightfield::from_fn(256, 256, |_, y| y as f32 / 255.0).unwrap();
    let (s, b) = (0.05f32, -0.05f32);
    let mut checked = 0;
    for view in [0.0, 30.0, 60.0, 80.0] {
        for azimuth in [90.0, 60.0, -90.0] {
            let v = view_vector(view, azimuth);
            for v0 in [0.2f32, 0.5, 0.7] {
                let uv0 = Vec2::new(0.4, v0);
                // z = s (256 v(z) - 0.5) / 255 + b with v(z) = v0 + k z, solved for z.
                let k = -v.y / v.z;
                let z = (s * (256.0 * v0 - 0.5) / 255.0 + b) / (1.0 - 256.0 * s * k / 255.0);
                // Only rays that stay on the plane from the top of the field (z = 0) to the hit;
                // beyond the first or last texel centre the repeat wrap is a cliff.
                let plane = 0.5 / 256.0..=255.5 / 256.0;
                if !(plane.contains(&v0) && plane.contains(&(v0 + k * z))) {
                    continue;
                }
                checked += 1;
                let expected = ray(uv0, v, z);
                let found = field.first_intersection(uv0, v, s, b).unwrap();
                assert!(
                    (found - expected).length() * 256.0 < 1e-3,
                    "view {view} az {azimuth} v0 {v0}: {found} vs {expected}"
                );
            }
        }
    }
    assert!(checked >= 30, "only {checked} rays stayed on the plane");
}

#[test]
fn ground_truth_agrees_with_ray_step_intersection() {
    // Low (0) left of column 128, high (1) from it: bilinear filtering makes the step a ramp
    // over the texel between the centres 127.5 / 256 and 128.5 / 256.
    let field = Heightfield::from_fn(256, 256, |x, _| if x < 128 { 0.0 } else { 1.0 }).unwrap();
    let (s, b) = (0.05f32, -0.05f32);
    let surface_z = |u: f32| s * (256.0 * u - 127.5).clamp(0.0, 1.0) + b;
    for view in [20.0, 45.0, 70.0] {
        for azimuth in [0.0, 180.0] {
            let v = view_vector(view, azimuth);
            let a = v.x / v.z;
            for u0 in [0.3f32, 0.45, 0.49, 0.51, 0.6] {
                let uv0 = Vec2::new(u0, 0.5);
                // Candidates along the ray from the top: the top itself (on the high side), the
                // ramp's line, the floor; the first one (largest z) that is valid is the hit.
                let mut candidates = vec![s + b, b];
                candidates.push((s * (256.0 * u0 - 127.5) + b) / (1.0 - 256.0 * s * a));
                let z = candidates
                    .into_iter()
                    .filter(|&z| (b - 1e-6..=s + b + 1e-6).contains(&z) && (z - surface_z(u0 + a * z)).abs() < 1e-5)
                    .fold(f32::MIN, f32::max);
                // Nothing between the top and z may lie under the surface (first intersection).
                assert!((0..1000).all(|i| {
                    let zi = s + b - (s + b - z) * i as f32 / 1000.0;
                    zi - surface_z(u0 + a * zi) > -1e-6
                }));
                let expected = ray(uv0, v, z);
                let found = field.first_intersection(uv0, v, s, b).unwrap();
                assert!(
                    (found - expected).length() * 256.0 < 1e-2,
                    "view {view} az {azimuth} u0 {u0}: {found} vs {expected} (z {z})"
                );
            }
        }
    }
}

#[test]
fn summary_statistics() {
    let errors: Vec<f32> = (1..=100).map(|i| i as f32).collect();
    let s = summarise(&errors, 3);
    assert_eq!((s.mean, s.p95, s.max, s.pixels, s.no_hit), (50.5, 95.0, 100.0, 100, 3));
    assert!(summarise(&[], 0).mean.is_nan());
}

#[test]
fn a_tiny_sweep_writes_every_output() {
    let gpu = gpu();
    let config = SweepConfig {
        configs: vec![
            TechniqueConfig::plain(Technique::Normal),
            config(Technique::Occlusion, 8, 0),
        ],
        views: vec![45.0],
        surfaces: vec![Surface::pattern(relief::surface::procedural::Pattern::Bumps)],
        error_size: 32,
        reference_grid: 64,
        timing_size: 32,
        timing_frames: 2,
        ..SweepConfig::quick()
    };
    let result = sweep::run(gpu, &config, |_| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("relief-sweep-{}", std::process::id()));
    sweep::write_outputs(&result, &dir).unwrap();
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    assert!(CSV_HEADER.starts_with("technique,samples,refine_steps,view_deg,heightmap,uv_err_mean,uv_err_p95,uv_err_max,image_rmse,time_ratio,fetches"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[0][0], rows[1][0], rows[1][1]), ("normal", "occlusion", "8"));
    // Occlusion with 8 layers at 45 degrees beats no shift at all, and fetches 2..=9 heights.
    let p95 = |r: &Vec<&str>| r[6].parse::<f32>().unwrap();
    assert!(p95(&rows[1]) < p95(&rows[0]));
    let fetches: f32 = rows[1][10].parse().unwrap();
    assert!((2.0..=9.0).contains(&fetches), "fetches {fetches}");
    assert!(std::fs::read_to_string(dir.join("sweep.svg")).unwrap().contains("<svg"));
    assert!(
        std::fs::read_to_string(dir.join("sweep.md"))
            .unwrap()
            .contains(&result.adapter)
    );
}

#[test]
fn bad_input_is_an_error() {
    assert!(scene::camera(90.0).unwrap_err().contains("outside"));
    assert!(scene::camera(-1.0).is_err());
    let missing = Surface {
        source: HeightSource::File("/nonexistent/heights.png".into()),
        scale: 0.05,
        bias: 0.0,
    };
    assert!(missing.heightfield().is_err());
}

/// Every azimuth, the whole tile: on a flat field every technique is exact from every direction
/// (what the tiled quad and the turned camera measure is the same surface).
#[test]
fn flat_fields_are_exact_at_every_azimuth() {
    let gpu = gpu();
    let surface = flat(0.5, 0.1, -0.1);
    let field = surface.heightfield().unwrap();
    for view in [30.0, 75.0] {
        let truths = sweep::azimuth_truths(gpu, &surface, &field, view, 4, SIZE).unwrap();
        assert_eq!(truths.views.len(), 4);
        for c in marching() {
            let compile = |output| {
                relief::measure::compile(&relief::measure::material_source(&c, &surface, output), &surface).unwrap()
            };
            let uv = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Uv));
            let samples = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Samples));
            let (error, fetches, worst) = sweep::azimuth_errors(gpu, &uv, &samples, &truths).unwrap();
            assert_eq!(
                error.pixels,
                4 * (SIZE * SIZE) as usize,
                "every pixel of every azimuth counts"
            );
            let bound = float_bound(view, 0.05) * 4.0;
            assert!(
                error.max <= bound,
                "{} at {view}: max {} > {bound}",
                c.label(),
                error.max
            );
            assert!(worst <= bound && error.bad_frac == 0.0);
            assert!(fetches.mean >= 1.0 && fetches.max >= fetches.p95 && fetches.p95 >= 1.0);
        }
    }
}

/// The tiled framing covers the tile evenly: the starting uvs of all azimuths, wrapped into the
/// tile, fill an 8x8 grid of cells within 25% of the mean count each.
#[test]
fn starting_uvs_cover_the_tile_evenly() {
    let gpu = gpu();
    let surface = flat(0.5, 0.1, -0.1);
    let field = surface.heightfield().unwrap();
    for view in [0.0, 60.0, 85.0] {
        let truths = sweep::azimuth_truths(gpu, &surface, &field, view, 8, SIZE).unwrap();
        let mut cells = [0usize; 64];
        for (_, truth) in &truths.views {
            for uv in truth.uv0.iter().flatten() {
                let w = uv.fract();
                let (x, y) = ((w.x * 8.0) as usize % 8, (w.y * 8.0) as usize % 8);
                cells[y * 8 + x] += 1;
            }
        }
        let mean = cells.iter().sum::<usize>() as f32 / 64.0;
        for (i, &n) in cells.iter().enumerate() {
            assert!(
                (n as f32 - mean).abs() <= 0.25 * mean,
                "{view} degrees: cell {i} has {n} starts, the mean is {mean}"
            );
        }
    }
}

/// An independent re-implementation of relief 16+5 (the CPU loop of `technique::cpu`, fed the
/// same bilinear heights) over random starting points and random azimuths agrees with the
/// sweep's GPU figure from 8 evenly spread azimuths.
#[test]
fn azimuth_averaged_error_matches_an_independent_cpu_loop() {
    use relief::material::Mode;
    let gpu = gpu();
    let surface = Surface::pattern(relief::surface::procedural::Pattern::Bricks);
    let field = surface.heightfield().unwrap();
    let view = 75.0f32;
    let relief = config(Technique::Relief, 16, 5);
    let truths = sweep::azimuth_truths(gpu, &surface, &field, view, 8, 64).unwrap();
    let compile = |output| {
        relief::measure::compile(&relief::measure::material_source(&relief, &surface, output), &surface).unwrap()
    };
    let uv = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Uv));
    let samples = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Samples));
    let (gpu_error, _, _) = sweep::azimuth_errors(gpu, &uv, &samples, &truths).unwrap();

    let record = relief::technique::of_mode(Mode::Relief);
    let relief::technique::Stage::UvSearch { reference, .. } = record.stage else {
        unreachable!("relief searches uv")
    };
    let key_search = relief::plan::UvSearch::Relief {
        min: 16,
        max: 16,
        refine_steps: 5,
    };
    let height_at = |uv: Vec2| surface.scale * field.sample(uv) + surface.bias;
    let cpu_field = relief::technique::cpu::Field {
        height_at: &height_at,
        scale: surface.scale,
        bias: surface.bias,
        accel: None,
    };
    // A fixed-seed LCG: reproducible random starting points and azimuths.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut random = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let texels = Vec2::new(field.width as f32, field.height as f32);
    let mut errors = Vec::new();
    for _ in 0..8_000 {
        let uv0 = Vec2::new(random(), random());
        let azimuth = random() * std::f32::consts::TAU;
        let (s, c) = view.to_radians().sin_cos();
        // The camera leans toward (-sin a, cos a) (Camera::tilted_azimuth), so V does too.
        let v = Vec3::new(-azimuth.sin() * s, azimuth.cos() * s, c);
        let Some(truth) = field.first_intersection(uv0, v, surface.scale, surface.bias) else {
            continue;
        };
        let found = reference(key_search, uv0, v, &cpu_field);
        errors.push(((found - truth) * texels).length());
    }
    let cpu_error = summarise(&errors, 0);
    eprintln!(
        "relief 16+5 at {view} degrees on bricks: GPU over 8 azimuths (64x64) mean {:.3} p95 {:.3}; CPU over random azimuths mean {:.3} p95 {:.3}",
        gpu_error.mean, gpu_error.p95, cpu_error.mean, cpu_error.p95
    );
    // The means carry a heavy tail (a few percent of rays skip a brick edge), so two samplings
    // of the same distribution differ by tens of percent, not by factors.
    let ratio = gpu_error.mean / cpu_error.mean;
    assert!(
        (0.7..=1.4).contains(&ratio),
        "GPU {} vs CPU {}",
        gpu_error.mean,
        cpu_error.mean
    );
    let p95_ratio = gpu_error.p95 / cpu_error.p95;
    assert!(
        (0.7..=1.4).contains(&p95_ratio),
        "p95: GPU {} vs CPU {}",
        gpu_error.p95,
        cpu_error.p95
    );
}

/// `relief tune`'s search: the cheapest candidate under the budget by mean fetches, dropped at
/// the first view over it; the tuned material compiles; an impossible budget finds nothing.
#[test]
fn tune_picks_the_cheapest_setting_under_the_budget() {
    use relief::measure::tune::{self, TuneConfig};
    let gpu = gpu();
    let surface = Surface::pattern(relief::surface::procedural::Pattern::Bumps);
    let mut config = TuneConfig::new(0.5);
    config.views = vec![60.0];
    config.azimuths = 2;
    config.size = 32;
    config.candidates = vec![
        config_of(Technique::Steep, 4, 0),
        config_of(Technique::Occlusion, 32, 0),
        config_of(Technique::Occlusion, 8, 0),
        config_of(Technique::Relief, 16, 5),
    ];
    let result = tune::tune(gpu, &surface, &config, |_, _, _| {}).unwrap();
    let best = result
        .best()
        .expect("occlusion 8 is under 0.5 texel at 60 degrees on bumps");
    // Steep 4 is cheaper but over the budget (p95 ~2.6 texels at 8 layers already).
    assert_eq!(
        best.config,
        config_of(Technique::Occlusion, 8, 0),
        "{:#?}",
        result.candidates
    );
    let steep = result
        .candidates
        .iter()
        .find(|c| c.config.technique == Technique::Steep)
        .unwrap();
    assert!(!steep.feasible && steep.worst_p95 > 0.5);
    assert!(
        result
            .candidates
            .iter()
            .filter(|c| c.feasible)
            .all(|c| c.mean_fetches >= best.mean_fetches)
    );

    let mut material = relief::material::load_material(std::path::Path::new("materials/relief_height_normals.ron"))
        .unwrap()
        .material;
    tune::apply(&mut material, &best.config);
    let text = relief::material::to_ron_pretty(&material).unwrap();
    let tuned = relief::compile_str(
        &text,
        "tuned.ron",
        std::path::Path::new("materials"),
        Default::default(),
    )
    .unwrap_or_else(|e| panic!("the tuned material compiles: {e}\n{text}"));
    assert!(
        tuned.key().to_string().starts_with("occlusion-s8-8."),
        "{}",
        tuned.key()
    );

    config.budget = 1e-4;
    config.candidates.truncate(2);
    assert!(
        tune::tune(gpu, &surface, &config, |_, _, _| {})
            .unwrap()
            .best()
            .is_none()
    );
}

fn config_of(technique: Technique, samples: u32, refine_steps: u32) -> TechniqueConfig {
    TechniqueConfig::fixed(technique, samples, refine_steps)
}

/// A user's own 16-bit depth map, through a material: the truth uses the half floats the
/// renderer uploads (not k / 65535), the depth kind and the channel; the GPU's uv agrees with it
/// on a flat region to float precision.
#[test]
fn a_sixteen_bit_depth_map_through_a_material_is_measured_as_the_gpu_samples_it() {
    let dir = std::env::temp_dir().join(format!("relief-measure-16bit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A 16-bit value that f16 cannot hold exactly: 12345 / 65535.
    let d = 12345.0 / 65535.0;
    Texture::new(8, 8, 1, 16, vec![[d, d, d, 1.0]; 64])
        .unwrap()
        .save_png(&dir.join("depth16.png"), 16)
        .unwrap();
    let material = dir.join("user.ron");
    std::fs::write(
        &material,
        r#"(
    mode: Relief,
    textures: { "d": File("depth16.png") },
    height: (source: Texture(texture: "d"), kind: Depth, scale: 0.1, bias: -0.1),
    shading_normal: Geometric,
    samples: (min: 8, max: 8),
    refine_steps: 4,
)"#,
    )
    .unwrap();
    let surface = Surface::from_material(&material).unwrap();
    assert_eq!(surface.name(), "user");
    let field = surface.heightfield().unwrap();
    let loaded = relief::surface::texture::load_png(&dir.join("depth16.png"))
        .unwrap()
        .texels[0][0];
    let half = render::f16_to_f32(relief_f16(loaded));
    assert_ne!(half, loaded, "the test value is not a half float");
    assert_eq!(
        field.fetch(3, 3),
        1.0 - half,
        "truth = 1 - the half float the GPU samples"
    );
    // Flat: relief finds the plane at z = 0.1 (1 - d) - 0.1 everywhere.
    let gpu = gpu();
    let truths = sweep::azimuth_truths(gpu, &surface, &field, 60.0, 2, SIZE).unwrap();
    let compile = |output| {
        relief::measure::compile(
            &relief::measure::material_source(&config(Technique::Relief, 8, 4), &surface, output),
            &surface,
        )
        .unwrap()
    };
    let uv = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Uv));
    let samples = compile(relief::measure::Output::Debug(relief::material::DebugOutput::Samples));
    let (error, _, _) = sweep::azimuth_errors(gpu, &uv, &samples, &truths).unwrap();
    // The bisection stops within 1/16 of a layer (0.1 / 8 / 16 in z) of the plane, times the
    // uv travel per unit height at 60 degrees (tan 60), in texels of the 8-texel map.
    let bound = 0.1 / 8.0 / 16.0 * 60f32.to_radians().tan() * 8.0 + 1e-3;
    assert!(error.max <= bound, "max {} > {bound}", error.max);
    let _ = std::fs::remove_dir_all(&dir);
}

/// IEEE binary16 rounding (to nearest even) of a value in [0, 1].
fn relief_f16(value: f32) -> u16 {
    let bits = value.to_bits();
    let exponent = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    if exponent <= 0 {
        return 0;
    }
    let mantissa = bits & 0x7f_ffff;
    let mut half = ((exponent as u32) << 10) | (mantissa >> 13);
    let rest = mantissa & 0x1fff;
    if rest > 0x1000 || (rest == 0x1000 && half & 1 == 1) {
        half += 1;
    }
    half as u16
}

/// A material file in a fresh folder of the test's.
fn graph_material(dir: &str, text: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("graph.ron");
    std::fs::write(&path, text).unwrap();
    path
}

/// Rays from a spread of starting points and view directions (R2 sequence, Roberts 2018).
fn rays() -> impl Iterator<Item = (Vec2, Vec3)> {
    (0..600).map(|i| {
        let uv0 = Vec2::new(
            (0.5 + i as f32 * 0.754_877_7).fract(),
            (0.5 + i as f32 * 0.569_840_3).fract(),
        );
        let theta = [0.0f32, 45.0, 70.0, 85.0][i % 4].to_radians();
        let phi = i as f32 * 2.399_963;
        (
            uv0,
            Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()),
        )
    })
}

/// The bumps tiled 2x by a graph's uv transform and the bumps pre-tiled into a 512x512 map are
/// one surface: the same bounds, error unit (512 texels per uv) and, ray by ray, the same
/// first intersection within 1e-6 uv (measured: equal; `2u * 256` and `u * 512` round alike).
#[test]
fn a_tiled_graph_height_has_the_truth_of_the_pre_tiled_map() {
    use relief::surface::heightfield::{HeightFunction, first_intersection};
    let graph = graph_material(
        "measure-tiled-graph",
        r#"(
    mode: Relief,
    textures: { "bumps": Procedural(pattern: Bumps, output: Height) },
    graph: {
        "twice": Uv(scale: (2.0, 2.0)),
        "h": Texture(texture: "bumps", channel: R, uv: "twice"),
    },
    height: (source: Texture(texture: "h"), scale: 0.05, bias: -0.05),
    samples: (min: 8, max: 8),
    refine_steps: 5,
)"#,
    );
    let graph = Surface::from_material(&graph).unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(graph.source, HeightSource::Graph { .. }));
    assert!(graph.heightfield().is_err(), "a graph height is not one map");
    let graph_height = graph.height().unwrap();
    let bumps = relief::render::material::height_field(
        &relief::surface::procedural::generate(
            relief::surface::procedural::Pattern::Bumps,
            relief::surface::procedural::ProceduralOutput::Height,
            256,
        ),
        relief::material::Channel::R,
        false,
    )
    .unwrap();
    let tiled = Heightfield::from_fn(512, 512, |x, y| bumps.fetch(x as i32, y as i32)).unwrap();
    assert_eq!(graph_height.texels(), Vec2::splat(512.0));
    assert_eq!(graph_height.bounds(), tiled.bounds());
    let mut worst = 0.0f32;
    for (uv0, view) in rays() {
        let a = first_intersection(&graph_height, uv0, view, 0.05, -0.05).unwrap();
        let b = first_intersection(&tiled, uv0, view, 0.05, -0.05).unwrap();
        worst = worst.max((a - b).abs().max_element());
    }
    assert!(worst <= 1e-6, "tiled graph against pre-tiled map: {worst} uv");
}

/// A graph height's bounds (interval arithmetic over its expressions) hold every value it
/// takes, for each graph material with a height, and are not wider than the layers allow.
#[test]
fn graph_height_bounds_hold_its_values() {
    use relief::surface::heightfield::HeightFunction;
    for name in ["bricks_detail", "height_blend", "height_max"] {
        let path = PathBuf::from(format!("materials/graph/{name}.ron"));
        let h = Surface::from_material(&path).unwrap().height().unwrap();
        let (lo, hi) = h.bounds();
        let (mut min, mut max) = (f32::INFINITY, f32::NEG_INFINITY);
        for (uv, _) in rays().take(400) {
            for k in 0..16 {
                let v = h.height(uv + Vec2::new(k as f32 / 97.0, k as f32 / 89.0));
                (min, max) = (min.min(v), max.max(v));
            }
        }
        assert!(lo <= min && max <= hi, "{name}: values {min}..{max} outside {lo}..{hi}");
        // Every layer here lies in [0, 1] and bricks_detail adds a quarter of another.
        assert!(lo >= 0.0 && hi <= 1.25, "{name}: {lo}..{hi}");
    }
}
