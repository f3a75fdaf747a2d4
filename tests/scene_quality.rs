//! The scene decides the quality (`quality: (budget_px: ..)`): the settings chosen for
//! `scenes/room.ron` are checked against the truth on the GPU. Every object with a uv search is
//! rendered alone with its chosen setting and with an exact reference (relief mapping with 256
//! layers and 8 binary steps); the per-pixel uv error, converted to screen pixels through the
//! screen-space derivatives of the unshifted uv, must have its p95 under the budget, and the
//! mean height fetches per covered pixel must drop against the material's own settings.

use std::path::Path;

use relief::material::DebugOutput;
use relief::measure::{Technique, TechniqueConfig};
use relief::render::{self, CLEAR, Frame, TargetFormat, render_scene};
use relief::scene::{self, Quality, Scene, quality};

const SIZE: (u32, u32) = (256, 192);
const BUDGET_PX: f32 = 0.5;

fn room(budget: Option<f32>) -> Scene {
    let mut scene = scene::load_scene(Path::new("scenes/room.ron")).expect("room.ron loads");
    scene.file.quality = budget.map(|budget_px| Quality {
        budget_px,
        resolution: [SIZE.0, SIZE.1],
    });
    scene
}

/// Renders object `i` alone under a debug view (exact level-0 sampling, float target).
fn draw(scene: &Scene, i: usize, debug: DebugOutput) -> Frame {
    let mut scene = scene.clone();
    scene.file.effects.debug = Some(debug);
    let plan = scene::plan_scene(&scene).expect("plans");
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    render_scene(
        gpu,
        &plan,
        &scene.base_dir(),
        SIZE,
        TargetFormat::Rgba32Float,
        Some(&[i]),
    )
    .expect("renders")
}

/// Debug views write blue 0; the clear colour's blue is not.
fn covered(p: [f32; 4]) -> bool {
    (p[2] - CLEAR[2] as f32).abs() > 1e-3
}

/// The scene with object `i`'s material switched to `config` (no budget).
fn with_setting(scene: &Scene, i: usize, config: &TechniqueConfig) -> Scene {
    let mut scene = scene.clone();
    scene.file.quality = None;
    scene.materials[i] = quality::apply(&scene.materials[i], config).expect("the setting validates");
    scene
}

/// Per covered pixel: the uv error of `found` against `truth` in screen pixels, through the
/// inverse of the texel offset per pixel step of the unshifted uv `uv0` (central differences).
fn pixel_errors(found: &Frame, truth: &Frame, uv0: &Frame, texels: [f32; 2]) -> Vec<f32> {
    let (w, h) = (uv0.width as i32, uv0.height as i32);
    let at =
        |f: &Frame, x: i32, y: i32| (0..w).contains(&x) && (0..h).contains(&y) && covered(f.pixel(x as u32, y as u32));
    let uv = |x: i32, y: i32| {
        let p = uv0.pixel(x as u32, y as u32);
        glam::Vec2::new(p[0] * texels[0], p[1] * texels[1])
    };
    let mut errors = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !at(uv0, x, y) {
                continue;
            }
            let step = |dx: i32, dy: i32| match (at(uv0, x + dx, y + dy), at(uv0, x - dx, y - dy)) {
                (true, true) => Some((uv(x + dx, y + dy) - uv(x - dx, y - dy)) * 0.5),
                (true, false) => Some(uv(x + dx, y + dy) - uv(x, y)),
                (false, true) => Some(uv(x, y) - uv(x - dx, y - dy)),
                _ => None,
            };
            let (Some(ddx), Some(ddy)) = (step(1, 0), step(0, 1)) else {
                continue;
            };
            let m = glam::Mat2::from_cols(ddx, ddy);
            if m.determinant().abs() < 1e-9 {
                continue;
            }
            let (f, t) = (found.pixel(x as u32, y as u32), truth.pixel(x as u32, y as u32));
            let e = glam::Vec2::new((f[0] - t[0]) * texels[0], (f[1] - t[1]) * texels[1]);
            errors.push((m.inverse() * e).length());
        }
    }
    errors
}

fn mean_fetches(frame: &Frame) -> (f64, usize) {
    let counts: Vec<f32> = frame.pixels.iter().filter(|p| covered(**p)).map(|p| p[0]).collect();
    (
        counts.iter().map(|&c| c as f64).sum::<f64>() / counts.len().max(1) as f64,
        counts.len(),
    )
}

#[test]
fn chosen_settings_meet_the_pixel_budget_against_the_exact_search_and_cost_fewer_fetches() {
    let budgeted = room(Some(BUDGET_PX));
    let plan = scene::plan_scene(&budgeted).expect("plans");
    let author = room(None);
    let normal_map = relief::material::load_material(Path::new("materials/normal_map.ron")).unwrap();
    let exact = TechniqueConfig::fixed(Technique::Relief, 256, 8);
    let (mut chosen_total, mut author_total) = (0.0f64, 0.0f64);
    let mut checked = 0;
    for (i, q) in plan.quality.objects.iter().enumerate() {
        let Some(q) = q else { continue };
        assert!(q.met, "{}: {}", plan.objects[i].name, q.line());
        let surface = relief::measure::Surface::from_checked(&budgeted.materials[i]).unwrap();
        let texels = quality::height_texture_size(&surface).unwrap().map(|t| t as f32);
        let found = draw(&budgeted, i, DebugOutput::Uv);
        let truth = draw(&with_setting(&author, i, &exact), i, DebugOutput::Uv);
        let mut flat = author.clone();
        flat.materials[i] = normal_map.clone();
        flat.file.objects[i].overrides.height_scale = None;
        let uv0 = draw(&flat, i, DebugOutput::Uv);
        let mut errors = pixel_errors(&found, &truth, &uv0, texels);
        assert!(
            errors.len() > 500,
            "{}: {} pixels measured",
            plan.objects[i].name,
            errors.len()
        );
        errors.sort_by(f32::total_cmp);
        let p95 = errors[(errors.len() as f32 * 0.95) as usize];
        let (chosen_fetches, pixels) = mean_fetches(&draw(&budgeted, i, DebugOutput::Samples));
        let (author_fetches, _) = mean_fetches(&draw(&author, i, DebugOutput::Samples));
        eprintln!(
            "{}: {} p95 {p95:.3} px (predicted {:.3}), {chosen_fetches:.2} fetches/px against the material's {} at {author_fetches:.2}",
            plan.objects[i].name, q.chosen, q.error_px, q.author
        );
        assert!(
            p95 < BUDGET_PX,
            "{}: p95 {p95} px over the budget {BUDGET_PX}",
            plan.objects[i].name
        );
        assert!(
            chosen_fetches <= author_fetches * 1.001,
            "{}: {chosen_fetches} fetches/px against the author's {author_fetches}",
            plan.objects[i].name
        );
        chosen_total += chosen_fetches * pixels as f64;
        author_total += author_fetches * pixels as f64;
        checked += 1;
    }
    assert_eq!(checked, 3, "the floor and both walls march");
    assert!(
        chosen_total < 0.8 * author_total,
        "fetches over the scene: {chosen_total} chosen against {author_total} authored"
    );
}

/// A relief wall (the material asks for 8..32 layers and 5 steps) seen from `cameras`.
fn wall_scene(quality: &str, cameras: &str) -> Scene {
    let text = format!(
        r#"(
    camera: (position: (0.0, 0.0, 6.0), target: (0.0, 0.0, 0.0)),
    cameras: [{cameras}],
    {quality}
    objects: [ (name: "wall", mesh: "quad", material: "../materials/relief_height_normals.ron") ],
)"#
    );
    scene::parse_scene(&text, Path::new("scenes/wall_quality.ron"), Path::new("scenes"))
        .unwrap_or_else(|e| panic!("{}", relief::material::report(&e)))
}

fn wall_choice(scene: &Scene) -> (quality::ObjectQuality, scene::ScenePlan) {
    let plan = scene::plan_scene(scene).expect("plans");
    let q = plan.quality.objects[0].clone().expect("the wall marches and is seen");
    (q, plan)
}

#[test]
fn a_budget_in_the_scene_file_picks_a_cheaper_setting_and_a_grazing_camera_a_dearer_one() {
    let (head_on, plan) = wall_choice(&wall_scene("quality: (budget_px: 0.5, resolution: (256, 256)),", ""));
    assert!(head_on.met, "{}", head_on.line());
    assert_eq!(head_on.author, "relief-s8-32-r5");
    assert!(head_on.fetches < head_on.author_fetches, "{}", head_on.line());
    assert!(head_on.view_deg.1 < 15.0, "{}", head_on.line());
    // The key is the chosen setting's, not the material's.
    let key = plan.permutations[plan.objects[0].permutation].0.to_string();
    assert!(key.starts_with(&head_on.chosen), "{key} for {}", head_on.chosen);
    // A second camera close to the wall and near its plane sees it at grazing angles and
    // magnified: the same budget needs more.
    let (grazing, _) = wall_choice(&wall_scene(
        "quality: (budget_px: 0.5, resolution: (256, 256)),",
        "(position: (0.0, -0.9, 0.25), target: (0.0, 1.0, 0.0), fov: 60.0)",
    ));
    assert!(grazing.view_deg.1 > 75.0, "{}", grazing.line());
    assert!(
        grazing.fetches > head_on.fetches,
        "{} against {}",
        grazing.line(),
        head_on.line()
    );
    let text = scene::permutations_text(&plan);
    assert!(
        text.contains("wall: ") && text.contains("texels/px") && text.contains("the material's relief-s8-32-r5"),
        "{text}"
    );
    let manifest = scene::manifest_text(&wall_scene("quality: (budget_px: 0.5),", ""), &plan, "ron").unwrap();
    assert!(
        manifest.contains("author_fetches") && manifest.contains("view_deg"),
        "{manifest}"
    );
}

#[test]
fn an_unmeetable_budget_warns_naming_the_object_and_the_best_error() {
    let (q, plan) = wall_choice(&wall_scene(
        "quality: (budget_px: 0.0001),",
        "(position: (0.0, -0.9, 0.25), target: (0.0, 1.0, 0.0))",
    ));
    assert!(!q.met);
    assert_eq!(plan.quality.warnings.len(), 1, "{:?}", plan.quality.warnings);
    let warning = &plan.quality.warnings[0];
    assert!(warning.contains("\"wall\"") && warning.contains(&q.chosen), "{warning}");
    assert!(warning.contains(&format!("{:.3} px", q.error_px)), "{warning}");
    // The best reachable is the smallest predicted error of all the candidates.
    assert!(q.error_px <= q.author_error_px, "{}", q.line());
}

#[test]
fn without_a_budget_the_materials_keep_their_settings() {
    let scene = room(None);
    let plan = scene::plan_scene(&scene).unwrap();
    assert!(plan.quality.objects.iter().all(Option::is_none));
    let keys: Vec<String> = plan.permutations.iter().map(|(k, _)| k.to_string()).collect();
    assert!(keys.iter().any(|k| k.starts_with("occlusion-s8-32.")), "{keys:?}");
    assert!(keys.iter().any(|k| k.starts_with("relief-s8-32-r5.")), "{keys:?}");
    assert!(!scene::permutations_text(&plan).contains("quality:"));
}

/// The footprint of a quad seen head-on from far away: every sample at about the analytic
/// pixels per texel and view angle, and the covered pixels the quad's projected area.
#[test]
fn footprint_of_a_distant_quad_matches_the_projection() {
    let mesh = relief::surface::builtin("quad").unwrap();
    let xs = mesh.positions.iter().map(|p| p.x);
    let extent = xs.clone().fold(f32::MIN, f32::max) - xs.fold(f32::MAX, f32::min);
    let distance = 20.0;
    let camera = relief::render::Camera {
        eye: glam::Vec3::new(0.0, 0.0, distance),
        target: glam::Vec3::ZERO,
        up: glam::Vec3::Y,
        projection: relief::render::Projection::Perspective { fov_y_deg: 60.0 },
    };
    let samples = quality::footprint(&mesh, glam::Mat4::IDENTITY, &[camera], [512, 512], [256, 256]);
    let quad_px = 512.0 / (2.0 * distance * 30f32.to_radians().tan()) * extent;
    let expected = quad_px / 256.0;
    assert!(samples.len() > 1000, "{} samples", samples.len());
    for s in &samples {
        assert!(
            (s.px_per_texel / expected - 1.0).abs() < 0.03,
            "{s:?} against {expected}"
        );
        // At most the angle to a corner of the quad.
        let corner = (extent / 2.0 * 2f32.sqrt() / distance).atan().to_degrees();
        assert!(s.angle_deg <= corner + 0.01, "{s:?} against {corner}");
    }
    let pixels: f32 = samples.iter().map(|s| s.pixels).sum();
    assert!(
        (pixels / (quad_px * quad_px) - 1.0).abs() < 0.03,
        "{pixels} against {}",
        quad_px * quad_px
    );
    // Seen from behind, nothing is visible.
    let behind = relief::render::Camera {
        eye: glam::Vec3::new(0.0, 0.0, -distance),
        ..camera
    };
    assert!(quality::footprint(&mesh, glam::Mat4::IDENTITY, &[behind], [512, 512], [256, 256]).is_empty());
}

/// A generous budget on a material with self-shadowing (which needs a march) never picks a
/// one-fetch parallax mapping the material could not take: the scene still plans.
#[test]
fn the_budget_only_picks_settings_the_material_validates_with() {
    let text = r#"(
    camera: (position: (0.0, 0.0, 30.0), target: (0.0, 0.0, 0.0)),
    quality: (budget_px: 8.0),
    objects: [ (name: "wall", mesh: "quad", material: "../materials/shadows_hard.ron") ],
    lights: [ Directional(name: "sun", direction: (-0.5, -0.5, -1.0)) ],
)"#;
    let scene = scene::parse_scene(text, Path::new("scenes/shadow_quality.ron"), Path::new("scenes")).unwrap();
    let plan = scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{}", relief::material::report(&e)));
    let q = plan.quality.objects[0].as_ref().expect("the wall marches");
    assert!(q.met && q.config.technique.marches(), "{}", q.line());
    // Without shadows the same view takes at most one fetch: a one-fetch parallax mapping, or
    // (8.7 texels per pixel, past the fade's end) a faded march that never runs its search.
    let plain = text.replace("shadows_hard", "relief_height_normals");
    let scene = scene::parse_scene(&plain, Path::new("scenes/plain_quality.ron"), Path::new("scenes")).unwrap();
    let plan = scene::plan_scene(&scene).unwrap();
    let q = plan.quality.objects[0].as_ref().unwrap();
    assert!(
        !q.config.technique.marches() || (q.fade && q.fetches < 1.0),
        "{}",
        q.line()
    );
}

/// A wall 22 units from the camera (about 20 pixels tall: 12 texels per pixel) and one 2.5
/// units away (a texel larger than half a pixel), both relief 8..32 + 5, seen head-on. A
/// receding floor does not get the fade under this budget: at 85 degrees the whole parallax
/// shift of its far end is ~9 px, so fading to normal mapping would break the budget.
fn fade_scene() -> Scene {
    let text = format!(
        r#"(
    camera: (position: (0.0, 1.0, 6.0), target: (0.0, 1.0, 0.0)),
    quality: (budget_px: {BUDGET_PX}, resolution: ({}, {})),
    objects: [
        (name: "far_wall", mesh: "quad", material: "../materials/relief_height_normals.ron",
            transform: (translation: (0.3, 1.2, -16.0))),
        (name: "near_wall", mesh: "quad", material: "../materials/relief_height_normals.ron",
            transform: (translation: (0.0, 1.0, 3.5))),
    ],
)"#,
        SIZE.0, SIZE.1
    );
    scene::parse_scene(&text, Path::new("scenes/fade_quality.ron"), Path::new("scenes"))
        .unwrap_or_else(|e| panic!("{}", relief::material::report(&e)))
}

#[test]
fn the_budget_fades_the_far_wall_and_not_the_near_one() {
    let plan = scene::plan_scene(&fade_scene()).expect("plans");
    let [Some(far), Some(near)] = [0, 1].map(|i| plan.quality.objects[i].clone()) else {
        panic!("both march and are seen: {:?}", plan.quality.objects);
    };
    eprintln!("far_wall: {}\nnear_wall: {}", far.line(), near.line());
    assert!(far.met && near.met, "{}\n{}", far.line(), near.line());
    assert!(
        far.texels_per_pixel.1 >= quality::FADE_TEXELS_PER_PIXEL && far.fade,
        "{}",
        far.line()
    );
    assert!(
        near.texels_per_pixel.1 < quality::FADE_TEXELS_PER_PIXEL && !near.fade,
        "{}",
        near.line()
    );
    let key = |i: usize| plan.permutations[plan.objects[i].permutation].0.to_string();
    assert!(key(0).ends_with(".fade"), "{}", key(0));
    assert!(!key(1).contains(".fade"), "{}", key(1));
    assert!(scene::permutations_text(&plan).contains("with the distance fade"));
}

/// The faded far wall on the GPU: under the budget against the exact search, and fewer
/// fetches than the same setting without the fade.
#[test]
fn the_faded_far_wall_meets_the_budget_with_fewer_fetches() {
    let budgeted = fade_scene();
    let plan = scene::plan_scene(&budgeted).expect("plans");
    let q = plan.quality.objects[0].clone().expect("the far wall marches");
    assert!(q.fade, "{}", q.line());
    let mut author = budgeted.clone();
    author.file.quality = None;
    let exact = TechniqueConfig::fixed(Technique::Relief, 256, 8);
    let normal_map = relief::material::load_material(Path::new("materials/normal_map.ron")).unwrap();
    let surface = relief::measure::Surface::from_checked(&budgeted.materials[0]).unwrap();
    let texels = quality::height_texture_size(&surface).unwrap().map(|t| t as f32);
    let found = draw(&budgeted, 0, DebugOutput::Uv);
    let truth = draw(&with_setting(&author, 0, &exact), 0, DebugOutput::Uv);
    let mut flat = author.clone();
    flat.materials[0] = normal_map;
    let uv0 = draw(&flat, 0, DebugOutput::Uv);
    let mut errors = pixel_errors(&found, &truth, &uv0, texels);
    assert!(errors.len() > 150, "{} pixels measured", errors.len());
    errors.sort_by(f32::total_cmp);
    let p95 = errors[(errors.len() as f32 * 0.95) as usize];
    let (faded, _) = mean_fetches(&draw(&budgeted, 0, DebugOutput::Samples));
    let (unfaded, _) = mean_fetches(&draw(&with_setting(&author, 0, &q.config), 0, DebugOutput::Samples));
    eprintln!(
        "far_wall: {} with the fade: p95 {p95:.3} px (predicted {:.3}) over {} px, {faded:.2} fetches/px against {unfaded:.2} without",
        q.chosen,
        q.error_px,
        errors.len()
    );
    assert!(p95 < BUDGET_PX, "p95 {p95} px over the budget {BUDGET_PX}");
    assert!(faded < 0.9 * unfaded, "{faded} fetches/px faded against {unfaded}");
}
