//! The extras (self-shadowing, depth offset, silhouette clipping): what each costs on the GPU
//! (median frame time of one module against the same material without the extra, measured in
//! one run on one adapter), and `docs/extras.png`: a brick wall at a low light without and with
//! hard and soft shadows, a box through the wall without and with depth offset, and a displaced
//! cube without and with clipping next to the clipped quad's coverage against the displaced mesh,
//! and a sphere without and with curved silhouettes, the displaced sphere itself, and the
//! curved outline's coverage against it.
//!
//! `cargo run --example extras [FIGURE.png]` (default `docs/extras.png`); prints a markdown
//! table. Timings are noisy on a shared machine: each row is the median over 5 interleaved rounds
//! of a median of 101 frames; compare ratios within one run.

use glam::{Mat4, Quat, Vec3};
use relief::material::{CheckedMaterial, Shadows, Silhouette, load_material};
use relief::render::{
    self, Camera, Frame, Gpu, Light, PreparedDraw, Projection, TargetFormat, View, median, time_draws,
};
use relief::{Compiled, SceneNeeds, compile_checked, compile_str};

const CELL: u32 = 256;

fn compile(checked: &CheckedMaterial) -> Compiled {
    compile_checked(checked, SceneNeeds::default(), "extras.ron").unwrap_or_else(|e| panic!("{e}"))
}

fn view(view_deg: f32, light: Vec3, size: u32) -> View {
    let camera = Camera::tilted(view_deg, 2.8, Projection::Perspective { fov_y_deg: 45.0 });
    let mut view = View::new(
        camera,
        vec![Light::directional(light, Vec3::ONE)],
        size,
        size,
        TargetFormat::Rgba8,
    );
    view.clear = [0.05, 0.05, 0.06, 1.0];
    view
}

fn draw(gpu: &Gpu, objects: &[(&Compiled, &relief::surface::Mesh, Mat4)], view: &View) -> Frame {
    let prepared: Vec<PreparedDraw> = objects
        .iter()
        .map(|(compiled, mesh, model)| {
            let textures = render::material::load_textures(compiled).expect("textures");
            PreparedDraw::new(compiled, &textures, mesh, *model, view, None).expect("draw")
        })
        .collect();
    let specs: Vec<_> = prepared
        .iter()
        .zip(objects)
        .map(|(p, (compiled, ..))| p.spec(compiled, view))
        .collect();
    render::render_all(gpu, &specs).expect("renders")
}

/// The coverage (alpha) of `a` against `b`'s as a picture (white both, red `b` only, green `a`
/// only) and their intersection over union.
fn coverage_diff(a: &Frame, b: &Frame) -> (image::RgbaImage, f64) {
    let mut diff = image::RgbaImage::new(a.width, a.height);
    let (mut both, mut either) = (0u32, 0u32);
    for (out, (p, q)) in diff.pixels_mut().zip(a.pixels.iter().zip(&b.pixels)) {
        let (x, y) = (p[3] > 0.5, q[3] > 0.5);
        both += u32::from(x && y);
        either += u32::from(x || y);
        *out = image::Rgba(match (x, y) {
            (true, true) => [200, 200, 200, 255],
            (false, true) => [230, 40, 40, 255],
            (true, false) => [40, 200, 40, 255],
            (false, false) => [13, 13, 15, 255],
        });
    }
    (diff, f64::from(both) / f64::from(either.max(1)))
}

fn image(frame: &Frame) -> image::RgbaImage {
    frame.to_rgba8_image()
}

/// Median GPU frame time (ms) of `compiled` on the quad, filling the frame.
fn time(gpu: &Gpu, compiled: &Compiled, view: &View) -> f64 {
    let quad = relief::surface::builtin("quad").expect("quad");
    let textures = render::material::load_textures(compiled).expect("textures");
    let draw = PreparedDraw::new(compiled, &textures, &quad, Mat4::IDENTITY, view, None).expect("draw");
    let spec = draw.spec(compiled, view);
    let _ = time_draws(gpu, &spec, 5).expect("timestamps");
    median(&time_draws(gpu, &spec, 101).expect("timestamps")) / 1e6
}

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "docs/extras.png".into());
    let gpu = render::shared().unwrap_or_else(|e| panic!("{e}"));
    println!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    let base = load_material("materials/shadows_hard.ron".as_ref()).unwrap_or_else(|e| panic!("{e}"));
    let with = |f: &dyn Fn(&mut CheckedMaterial)| {
        let mut m = base.clone();
        m.material.shadows = None;
        f(&mut m);
        compile(&m)
    };
    let low_light = Vec3::new(0.95, 0.1, 0.22);

    // ---- cost: one run, one view filling the frame ----
    let timing_view = view(35.0, low_light, 512);
    let plain = with(&|_| {});
    let mut variants: Vec<(String, Compiled)> = vec![("relief 8-32 + 5, no extras".into(), plain.clone())];
    for samples in [4, 8, 16, 32] {
        let c = with(&|m| {
            m.material.shadows = Some(Shadows {
                samples,
                soft: false,
                softness: 4.0,
            })
        });
        variants.push((format!("+ hard shadows, {samples} samples"), c));
    }
    let soft = with(&|m| {
        m.material.shadows = Some(Shadows {
            samples: 16,
            soft: true,
            softness: 4.0,
        })
    });
    variants.push(("+ soft shadows, 16 samples".into(), soft.clone()));
    let depth = with(&|m| m.material.depth_offset = true);
    variants.push(("+ depth offset".into(), depth.clone()));
    let clip = with(&|m| m.material.silhouette = Some(Silhouette::Clip));
    variants.push(("+ silhouette clip".into(), clip));
    // On the quad the fitted curvature is zero: this is the curved march's own arithmetic.
    let curved_quad = with(&|m| m.material.silhouette = Some(Silhouette::Curved));
    variants.push(("+ silhouette curved (quad: zero curvature)".into(), curved_quad));
    // Rounds over all variants, so slow spells of the shared machine hit every row alike; each
    // row reports the median of its rounds' medians.
    const ROUNDS: usize = 5;
    let mut times = vec![Vec::new(); variants.len()];
    for _ in 0..ROUNDS {
        for (t, (_, compiled)) in times.iter_mut().zip(&variants) {
            t.push(time(gpu, compiled, &timing_view));
        }
    }
    let rows: Vec<(String, f64)> = variants
        .iter()
        .zip(&times)
        .map(|((name, _), t)| (name.clone(), median(t)))
        .collect();
    let reference = rows[0].1;
    println!(
        "\n| module (512x512, 35 degrees, one light; median of {ROUNDS} rounds) | median GPU ms | vs no extras |\n|---|---|---|"
    );
    for (name, ms) in &rows {
        println!("| {name} | {ms:.3} | {:.2}x |", ms / reference);
    }

    // ---- the figure ----
    let quad = relief::surface::builtin("quad").expect("quad");
    let cube = relief::surface::builtin("cube").expect("cube");
    let wall_view = view(35.0, low_light, CELL);
    let hard = with(&|m| {
        m.material.shadows = Some(Shadows {
            samples: 16,
            soft: false,
            softness: 4.0,
        })
    });
    let mut cells = Vec::new();
    for (caption, compiled) in [
        ("no shadows", &plain),
        ("hard, 16 samples", &hard),
        ("soft, 16 samples", &soft),
    ] {
        cells.push((
            caption.to_string(),
            image(&draw(gpu, &[(compiled, &quad, Mat4::IDENTITY)], &wall_view)),
        ));
    }
    // A box through the wall: with depth offset it meets the bricks where they are, sunk into the
    // mortar less than into the brick faces.
    let blue = compile_str(
        r#"(mode: TextureOnly, textures: { "c": Procedural(pattern: Tiles, output: Albedo) }, albedo: "c",
            base_color: (0.3, 0.5, 1.6))"#,
        "box.ron",
        ".".as_ref(),
        SceneNeeds::default(),
    )
    .expect("compiles");
    let box_model = Mat4::from_scale_rotation_translation(
        Vec3::new(0.35, 0.35, 0.35),
        Quat::from_rotation_z(0.5) * Quat::from_rotation_x(0.3),
        Vec3::new(0.1, 0.0, -0.2),
    );
    let box_view = view(35.0, Vec3::new(0.6, 0.5, 0.6), CELL);
    for (caption, compiled) in [("box, no offset", &plain), ("box, offset", &depth)] {
        let frame = draw(
            gpu,
            &[(compiled, &quad, Mat4::IDENTITY), (&blue, &cube, box_model)],
            &box_view,
        );
        cells.push((caption.to_string(), image(&frame)));
    }
    let cube_view = view(40.0, Vec3::new(0.6, 0.5, 0.6), CELL);
    let cube_model = Mat4::from_scale(Vec3::splat(0.6)) * Mat4::from_rotation_y(0.6);
    let clip_deep = {
        let mut m = load_material("materials/silhouette_clip.ron".as_ref()).expect("material");
        if let Some(h) = m.material.height.as_mut() {
            h.scale = 0.1;
            h.bias = -0.1;
        }
        let clipped = compile(&m);
        m.material.silhouette = None;
        (compile(&m), clipped)
    };
    cells.push((
        "cube, unclipped".into(),
        image(&draw(gpu, &[(&clip_deep.0, &cube, cube_model)], &cube_view)),
    ));
    cells.push((
        "cube, clipped".into(),
        image(&draw(gpu, &[(&clip_deep.1, &cube, cube_model)], &cube_view)),
    ));
    // Coverage of the clipped quad against the displaced mesh: white both, red the mesh only,
    // green the clipped quad only.
    let coverage_view = {
        let mut v = view(60.0, Vec3::Z, CELL);
        v.clear = [0.0; 4];
        v
    };
    let clip_material = compile(&load_material("materials/silhouette_clip.ron".as_ref()).expect("material"));
    let textures = render::material::load_textures(&clip_material).expect("textures");
    let slot = clip_material
        .plan
        .key
        .slot_of(relief::plan::TextureRole::Height)
        .expect("heights");
    let field = relief::surface::Heightfield::from_rgba_component(&textures[slot], 0, false).expect("heights");
    let grid = relief::surface::displaced_grid(512, &field, 0.06, -0.06);
    let a = draw(gpu, &[(&clip_material, &quad, Mat4::IDENTITY)], &coverage_view);
    let b = draw(gpu, &[(&blue, &grid, Mat4::IDENTITY)], &coverage_view);
    let (diff, iou) = coverage_diff(&a, &b);
    println!("\nclipped quad against the displaced mesh at 60 degrees: IoU {iou:.4}");
    cells.push(("clip vs mesh".into(), diff));

    // ---- curved silhouettes on a sphere ----
    // Twice the material's depth, so the notches of the outline show at this size.
    let mut curved_material = load_material("materials/silhouette_curved.ron".as_ref()).expect("material");
    if let Some(h) = curved_material.material.height.as_mut() {
        h.scale = 0.08;
        h.bias = -0.08;
    }
    let curved = compile(&curved_material);
    let mut no_silhouette = curved_material.clone();
    no_silhouette.material.silhouette = None;
    let no_silhouette = compile(&no_silhouette);
    let sphere = relief::surface::mesh::sphere(64, 32, 2.0);
    let textures = render::material::load_textures(&curved).expect("textures");
    let slot = curved
        .plan
        .key
        .slot_of(relief::plan::TextureRole::Height)
        .expect("heights");
    let field = relief::surface::Heightfield::from_rgba_component(&textures[slot], 0, false).expect("heights");
    let (scale, bias) = match (
        curved.plan.param(relief::plan::ParamName::HeightScale),
        curved.plan.param(relief::plan::ParamName::HeightBias),
    ) {
        (Some(relief::plan::ParamValue::F32(s)), Some(relief::plan::ParamValue::F32(b))) => (s, b),
        other => panic!("{other:?}"),
    };
    let displaced = relief::surface::mesh::displaced_sphere(1024, 512, 2.0, &field, scale, bias);
    // Down the pole from 4 units (tests/extras.rs): the outline runs near the equator, where
    // the repeated u makes a uv unit as long both ways.
    let sphere_model = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let mut sphere_view = view(0.0, Vec3::new(0.6, 0.5, 0.6), CELL);
    sphere_view.camera = Camera::tilted(0.0, 4.0, Projection::Perspective { fov_y_deg: 35.0 });
    let bricks_only = compile_str(
        r#"(mode: TextureOnly, textures: { "c": Procedural(pattern: Bricks, output: Albedo) }, albedo: "c")"#,
        "bricks.ron",
        ".".as_ref(),
        SceneNeeds::default(),
    )
    .expect("compiles");
    for (caption, compiled, mesh) in [
        ("sphere, plain", &no_silhouette, &sphere),
        ("sphere, curved", &curved, &sphere),
        ("displaced mesh", &bricks_only, &displaced),
    ] {
        cells.push((
            caption.to_string(),
            image(&draw(gpu, &[(compiled, mesh, sphere_model)], &sphere_view)),
        ));
    }
    let mut coverage_sphere_view = sphere_view.clone();
    coverage_sphere_view.clear = [0.0; 4];
    let a = draw(gpu, &[(&curved, &sphere, sphere_model)], &coverage_sphere_view);
    let b = draw(gpu, &[(&blue, &displaced, sphere_model)], &coverage_sphere_view);
    let plain_cover = draw(gpu, &[(&no_silhouette, &sphere, sphere_model)], &coverage_sphere_view);
    let (diff, iou) = coverage_diff(&a, &b);
    let (_, iou_plain) = coverage_diff(&plain_cover, &b);
    println!(
        "sphere outline (depth 0.08) against the displaced sphere: IoU {iou:.4} curved, {iou_plain:.4} without silhouette"
    );
    cells.push(("curved vs mesh".into(), diff));

    // What curved silhouettes cost where they discard: the sphere filling the frame.
    let mut sphere_timing = sphere_view.clone();
    sphere_timing.width = 512;
    sphere_timing.height = 512;
    let time_sphere = |compiled: &Compiled| {
        let textures = render::material::load_textures(compiled).expect("textures");
        let draw = PreparedDraw::new(compiled, &textures, &sphere, sphere_model, &sphere_timing, None).expect("draw");
        let spec = draw.spec(compiled, &sphere_timing);
        let _ = time_draws(gpu, &spec, 5).expect("timestamps");
        median(&time_draws(gpu, &spec, 101).expect("timestamps")) / 1e6
    };
    let mut sphere_times = [Vec::new(), Vec::new()];
    for _ in 0..ROUNDS {
        sphere_times[0].push(time_sphere(&no_silhouette));
        sphere_times[1].push(time_sphere(&curved));
    }
    let (t_plain, t_curved) = (median(&sphere_times[0]), median(&sphere_times[1]));
    println!(
        "\n| sphere (512x512, down the pole, depth 0.08; median of {ROUNDS} rounds) | median GPU ms | vs no silhouette |\n|---|---|---|"
    );
    println!("| relief 8-32 + 5, no silhouette | {t_plain:.3} | 1.00x |");
    println!("| + silhouette curved | {t_curved:.3} | {:.2}x |", t_curved / t_plain);
    let figure = render::grid(&cells, 4, &[]);
    figure.save(&out).unwrap_or_else(|e| panic!("{out}: {e}"));
    println!("wrote {out}");
}
