//! The acceleration searches on fields built to defeat a plain march: a one-texel wall, a
//! single spike and a step. Max-mip finds the true first intersection everywhere; relief with
//! 16 layers does not; cone stepping (conservative cones) stays close. The truth is
//! `Heightfield::first_intersection` (1/8-texel march + bisection).

use glam::{Vec2, Vec3};
use relief::plan::UvSearch;
use relief::surface::{ConeMap, Heightfield, MaxPyramid, Texture};
use relief::technique::cpu::search_heightfield;

const SIZE: u32 = 64;
const SCALE: f32 = 0.1;
/// Policarpo's convention (the sweep's): rays enter the field at the polygon.
const BIAS: f32 = -SCALE;
/// Max-mip's hit is the exact root of the cell's quadratic; the truth's bisection is 1e-6 in z.
const EXACT_TEXELS: f32 = 0.01;

fn fields() -> Vec<(&'static str, Heightfield)> {
    vec![
        (
            "wall",
            Heightfield::from_fn(SIZE, SIZE, |x, _| if x == 20 { 1.0 } else { 0.0 }).unwrap(),
        ),
        (
            "spike",
            Heightfield::from_fn(SIZE, SIZE, |x, y| if (x, y) == (20, 20) { 1.0 } else { 0.0 }).unwrap(),
        ),
        (
            "step",
            Heightfield::from_fn(SIZE, SIZE, |x, _| if x < 32 { 0.8 } else { 0.1 }).unwrap(),
        ),
    ]
}

/// Rays from a grid of uv0 over the tile, 8 azimuths, at 60, 75 and 85 degrees from the normal.
fn rays() -> Vec<(Vec2, Vec3)> {
    let mut out = Vec::new();
    for view_deg in [60.0f32, 75.0, 85.0] {
        for k in 0..8 {
            let azimuth = (k as f32 * 45.0 + 10.0).to_radians();
            let (s, c) = view_deg.to_radians().sin_cos();
            let view = Vec3::new(s * azimuth.cos(), s * azimuth.sin(), c);
            for j in 0..12 {
                for i in 0..12 {
                    out.push((Vec2::new((i as f32 + 0.37) / 12.0, (j as f32 + 0.61) / 12.0), view));
                }
            }
        }
    }
    out
}

/// Whether `found` is a first intersection the truth's 1/8-texel march stepped over: on the
/// surface, earlier along the ray, and with the ray above the surface before it (sampled every
/// 1/64 texel).
fn earlier_sliver(field: &Heightfield, uv0: Vec2, view: Vec3, found: Vec2, truth: Vec2) -> bool {
    let dir = Vec2::new(view.x, -view.y) / view.z.max(relief::surface::MIN_VIEW_COS);
    let z_of = |uv: Vec2| (uv - uv0).dot(dir) / dir.length_squared();
    let (z_found, z_truth) = (z_of(found), z_of(truth));
    let on_surface = (z_found - (SCALE * field.sample(found) + BIAS)).abs() < 1e-4;
    let steps = ((SCALE + BIAS - z_found) * dir.length() * SIZE as f32 * 64.0).ceil() as u32;
    let above = (0..steps).all(|k| {
        let z = SCALE + BIAS - k as f32 / (dir.length() * SIZE as f32 * 64.0);
        z - (SCALE * field.sample(uv0 + z * dir) + BIAS) > -1e-5
    });
    z_found > z_truth && on_surface && above
}

struct Stats {
    mean: f32,
    max: f32,
    /// Rays more than a texel off.
    misses: usize,
    fetches: f32,
}

fn run(search: UvSearch, field: &Heightfield, derived: Option<&Texture>) -> Stats {
    let (mut sum, mut max, mut misses, mut fetches, mut n) = (0.0, 0.0f32, 0, 0u64, 0);
    for (uv0, view) in rays() {
        let truth = field.first_intersection(uv0, view, SCALE, BIAS).unwrap();
        let (uv, count) = search_heightfield(search, field, derived, SCALE, BIAS, uv0, view);
        let mut error = (uv - truth).length() * SIZE as f32;
        if error > EXACT_TEXELS && earlier_sliver(field, uv0, view, uv, truth) {
            error = 0.0;
        }
        sum += error;
        max = max.max(error);
        misses += usize::from(error > 1.0);
        fetches += count as u64;
        n += 1;
    }
    Stats {
        mean: sum / n as f32,
        max,
        misses,
        fetches: fetches as f32 / n as f32,
    }
}

#[test]
fn max_mip_finds_the_first_intersection_where_relief_16_misses_it() {
    let relief16 = UvSearch::Relief {
        min: 16,
        max: 16,
        refine_steps: 5,
    };
    // A budget no ray here exhausts (the loop bound is the cap).
    let max_mip = UvSearch::MaxMip { min: 256, max: 256 };
    for (name, field) in fields() {
        let atlas = MaxPyramid::build(&field).atlas();
        let exact = run(max_mip, &field, Some(&atlas));
        let relief = run(relief16, &field, None);
        eprintln!(
            "{name}: max-mip mean {:.4} max {:.4} texels, {:.1} fetches; relief 16+5 mean {:.3} max {:.1}, {} misses",
            exact.mean, exact.max, exact.fetches, relief.mean, relief.max, relief.misses
        );
        assert!(
            exact.max <= EXACT_TEXELS,
            "{name}: max-mip is off by {} texels",
            exact.max
        );
        assert!(
            relief.misses > 0,
            "{name}: relief 16 should step over the feature somewhere"
        );
        assert!(relief.max > 1.0, "{name}");
    }
}

#[test]
fn cone_steps_never_tunnel_through_a_feature() {
    // Conservative cones: a cone step never crosses the surface; only the minimum step (a
    // quarter texel of travel) may, and so it can skip only a sliver shorter than that: where
    // the search ends past the truth, the ray must be out of the surface again within one
    // minimum step after it. Too wide a cone would tunnel through the wall or the step.
    let search = UvSearch::ConeStep {
        min: 256,
        max: 256,
        refine_steps: 0,
    };
    let min_step = relief::technique::cpu::CONE_MIN_STEP_TEXELS;
    for (name, field) in fields() {
        let cones = ConeMap::build(&field, &MaxPyramid::build(&field)).texture();
        let (mut slivers, mut converged, mut n) = (0, 0, 0);
        for (uv0, view) in rays() {
            let truth = field.first_intersection(uv0, view, SCALE, BIAS).unwrap();
            let (uv, _) = search_heightfield(search, &field, Some(&cones), SCALE, BIAS, uv0, view);
            let dir = Vec2::new(view.x, -view.y) / view.z;
            // Travel past the truth along the ray, in texels (negative: short of it).
            let past = (uv - truth).dot(-dir.normalize()) * SIZE as f32;
            n += 1;
            if past <= min_step + 1e-3 {
                converged += usize::from(past.abs() <= min_step);
                continue;
            }
            let z_truth = (truth - uv0).dot(dir) / dir.length_squared();
            let step_z = min_step / (SIZE as f32 * dir.length());
            let out_again = (1..=32).any(|k| {
                let z = z_truth - k as f32 / 32.0 * step_z;
                z - (SCALE * field.sample(uv0 + z * dir) + BIAS) > 0.0
            });
            assert!(
                out_again,
                "{name}: uv0 {uv0} view {view}: tunnelled {past} texels through the surface"
            );
            slivers += 1;
        }
        eprintln!("{name}: {converged}/{n} rays end within a minimum step of the truth, {slivers} skip a sliver");
        assert!(
            converged * 10 >= n * 9,
            "{name}: {converged}/{n} rays converged in 256 steps"
        );
    }
}
