//! Self-shadowing, depth offset and silhouette clipping against ground truth.
//!
//! - shadows: the CPU twin of shadow.wgsl (`technique::cpu::light_visibility`, which the GPU is
//!   checked against through the `materials/shadows_*.ron` materials in tests/render_reference.rs)
//!   against the exact visibility of the light from the true intersection
//!   (`Heightfield::light_occlusion`: a fine march toward the light and bisection);
//! - depth offset: the depth the GPU writes, bracketed by the dense displaced grid drawn by the
//!   same harness a little behind and a little in front, and a flat plane crossing the field
//!   meeting it where the true intersections cross that height;
//! - silhouette clipping: coverage against the displaced grid, as intersection over union;
//! - curved silhouettes: coverage on a sphere against the displaced dense sphere (IoU), and the
//!   GPU against the CPU twin on a quad given a constant curvature.

use glam::{Mat4, Vec2, Vec3};
use relief::material::{DebugOutput, Silhouette, load_material};
use relief::plan::{ShadowKey, TextureRole};
use relief::render::{self, Camera, Frame, Gpu, Light, PreparedDraw, Projection, TargetFormat, View};
use relief::surface::heightfield::Heightfield;
use relief::surface::procedural::{self, Pattern};
use relief::technique::cpu::{Field, light_visibility};
use relief::{Compiled, SceneNeeds, compile_checked, compile_str};

fn hard(samples: u32) -> ShadowKey {
    ShadowKey { samples, soft: false }
}

/// `light_visibility` on `scale * field + bias`, from the surface point at `uv`.
fn visibility(shadows: ShadowKey, field: &Heightfield, scale: f32, bias: f32, uv: Vec2, l: Vec3) -> f32 {
    let height_at = |uv: Vec2| scale * field.sample(uv) + bias;
    let f = Field {
        height_at: &height_at,
        scale,
        bias,
        accel: None,
    };
    light_visibility(shadows, uv, height_at(uv), l.normalize(), &f, 4.0)
}

/// A light at `elevation_deg` above the surface, from azimuth `azimuth_deg` (0 = +T).
fn light_at(elevation_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

#[test]
fn a_zenith_light_never_shadows_and_a_light_below_the_horizon_always_does() {
    let flat = Heightfield::from_fn(16, 16, |_, _| 0.5).unwrap();
    let bricks = procedural::heightfield(Pattern::Bricks, 64);
    for shadows in [hard(1), hard(16), ShadowKey { samples: 8, soft: true }] {
        for k in 0..64 {
            let uv = Vec2::new(k as f32 * 0.0157 + 0.003, k as f32 * 0.0311 + 0.01);
            assert_eq!(
                visibility(shadows, &flat, 0.05, -0.05, uv, Vec3::Z),
                1.0,
                "{shadows:?} {uv}"
            );
            // At the zenith the ray samples the point itself, which is never above itself.
            assert_eq!(
                visibility(shadows, &bricks, 0.05, -0.05, uv, Vec3::Z),
                1.0,
                "{shadows:?} {uv}"
            );
            for below in [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.6, 0.3, -0.2)] {
                assert_eq!(visibility(shadows, &flat, 0.05, -0.05, uv, below), 0.0, "{shadows:?}");
                assert!(!flat.light_visible(uv, below, 0.05, -0.05));
            }
        }
    }
    // The ground truth agrees: a flat field never shadows a light above its horizon.
    for elevation in [1.0, 10.0, 45.0, 90.0] {
        assert!(flat.light_visible(Vec2::new(0.3, 0.7), light_at(elevation, 30.0), 0.05, -0.05));
    }
}

/// Where, along +u from the foot of a wall, the shadow of the wall ends: the first point of a
/// scan that sees the light.
fn shadow_end(field: &Heightfield, lit: impl Fn(Vec2) -> bool) -> f32 {
    let texel = 1.0 / field.width as f32;
    let mut u = 0.5 + texel;
    while u < 0.99 {
        if lit(Vec2::new(u, 0.5)) {
            return u;
        }
        u += texel / 16.0;
    }
    panic!("no lit point right of the wall");
}

#[test]
fn a_step_casts_a_shadow_of_height_over_tan_elevation() {
    // A wall of height `scale` at u = 0.5 (high on the left), lit from the left (toward -u).
    let width = 512;
    let field = Heightfield::from_fn(width, 4, |x, _| if x < width / 2 { 1.0 } else { 0.0 }).unwrap();
    let (scale, bias) = (0.05, -0.05);
    let texel = 1.0 / width as f32;
    for elevation in [15.0f32, 25.0, 40.0, 60.0] {
        let l = light_at(elevation, 180.0);
        let length = scale / elevation.to_radians().tan();
        // The bilinear wall's top edge is the last high texel centre, half a texel left of 0.5.
        let expected = 0.5 - 0.5 * texel + length;
        let truth = shadow_end(&field, |uv| field.light_visible(uv, l, scale, bias));
        assert!(
            (truth - expected).abs() < texel / 8.0,
            "elevation {elevation}: exact shadow ends at {truth}, height / tan(elevation) puts it at {expected}"
        );
        // 64 samples: the last one is half a sample below the top, so the shadow is short by
        // 0.5 / 64 of its length at most; within a texel.
        let marched = shadow_end(&field, |uv| visibility(hard(64), &field, scale, bias, uv, l) > 0.5);
        assert!(
            (marched - truth).abs() <= texel.max(length * 0.5 / 64.0 + texel / 8.0),
            "elevation {elevation}: 64 samples end the shadow at {marched}, the truth at {truth}"
        );
        // Too few samples shorten it measurably (the test can tell a wrong march).
        let two = shadow_end(&field, |uv| visibility(hard(2), &field, scale, bias, uv, l) > 0.5);
        assert!(two < truth - 2.0 * texel, "2 samples: {two} vs {truth}");
    }
}

/// The fraction of eye rays over one tile whose found point's lit/shadowed state differs from
/// the exact one, for a hard shadow of `samples` samples.
fn mismatch(field: &Heightfield, samples: u32, view: Vec3, light: Vec3) -> (f32, f32) {
    let (scale, bias) = (0.06, -0.06);
    let n = 96;
    let (mut differ, mut false_shadow, mut total) = (0, 0, 0);
    for j in 0..n {
        for i in 0..n {
            let uv0 = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let Some(hit) = field.first_intersection(uv0, view, scale, bias) else {
                continue;
            };
            let exact = field.light_visible(hit, light, scale, bias);
            let marched = visibility(hard(samples), field, scale, bias, hit, light) > 0.5;
            total += 1;
            differ += usize::from(exact != marched);
            false_shadow += usize::from(exact && !marched);
        }
    }
    (differ as f32 / total as f32, false_shadow as f32 / total as f32)
}

#[test]
fn the_shadow_mismatch_falls_as_samples_grow() {
    let field = procedural::heightfield(Pattern::Bricks, 128);
    let view = light_at(50.0, 60.0);
    let light = light_at(25.0, 200.0);
    let counts = [1, 2, 4, 8, 16, 32, 64];
    let results: Vec<(f32, f32)> = counts.iter().map(|&n| mismatch(&field, n, view, light)).collect();
    let fractions: Vec<f32> = results.iter().map(|r| r.0).collect();
    for (n, (f, false_shadow)) in counts.iter().zip(&results) {
        println!(
            "hard shadow, {n:>2} samples: {:.2}% of found points lit/shadowed wrongly ({:.2}% shadowed but lit)",
            100.0 * f,
            100.0 * false_shadow
        );
    }
    // Exactly 1 in the printed table of docs/extras.md; the march only ever misses occluders,
    // so more samples can only help, up to sample placement (a 0.5% allowance).
    for w in fractions.windows(2) {
        assert!(w[1] <= w[0] + 0.005, "{fractions:?}");
    }
    assert!(
        fractions[0] > 0.05,
        "one sample must miss thin occluders: {fractions:?}"
    );
    assert!(fractions[6] < 0.01, "64 samples: {fractions:?}");
    assert!(fractions[6] < fractions[1] / 5.0, "{fractions:?}");
}

// ---- GPU: depth offset and silhouettes ----

const SIZE: u32 = 128;

fn material(name: &str) -> relief::material::CheckedMaterial {
    load_material(std::path::Path::new(&format!("materials/{name}.ron"))).unwrap_or_else(|e| panic!("{e}"))
}

/// The material's height field as the GPU samples it (and its scale and bias).
fn field_of(compiled: &Compiled, textures: &[relief::surface::texture::Texture]) -> (Heightfield, f32, f32) {
    let slot = compiled
        .plan
        .key
        .slot_of(TextureRole::Height)
        .expect("a height texture");
    let field = Heightfield::from_rgba_component(&textures[slot], 0, false).expect("heights");
    let value = |name| match compiled.plan.param(name) {
        Some(relief::plan::ParamValue::F32(v)) => v,
        other => panic!("{other:?}"),
    };
    (
        field,
        value(relief::plan::ParamName::HeightScale),
        value(relief::plan::ParamName::HeightBias),
    )
}

/// A strong blue (the uv views of the parallax materials have blue 0): texture-only, no specular.
fn blue() -> Compiled {
    compile_str(
        r#"(mode: TextureOnly, textures: { "c": Procedural(pattern: Tiles, output: Albedo) }, albedo: "c",
            base_color: (0.0, 0.0, 40.0), lighting: (ambient: 1.0, specular: 0.0))"#,
        "blue.ron",
        std::path::Path::new("."),
        SceneNeeds::default(),
    )
    .expect("compiles")
}

fn view(view_deg: f32) -> View {
    let camera = Camera::tilted(view_deg, 2.6, Projection::Perspective { fov_y_deg: 45.0 });
    let mut view = View::new(
        camera,
        vec![Light::directional(Vec3::Z, Vec3::ONE)],
        SIZE,
        SIZE,
        TargetFormat::Rgba32Float,
    );
    view.clear = [0.0; 4];
    view
}

/// Draws `first` then `second` into one target and depth buffer (Less).
fn draw_pair(
    gpu: &Gpu,
    first: (&Compiled, &relief::surface::Mesh, Mat4),
    second: (&Compiled, &relief::surface::Mesh, Mat4),
    view: &View,
) -> Frame {
    let prepare = |(compiled, mesh, model): (&Compiled, &relief::surface::Mesh, Mat4)| {
        let textures = render::material::load_textures(compiled).expect("textures");
        PreparedDraw::new(compiled, &textures, mesh, model, view, None).expect("draw")
    };
    let (a, b) = (prepare(first), prepare(second));
    render::render_all(gpu, &[a.spec(first.0, view), b.spec(second.0, view)]).expect("renders")
}

fn is_blue(p: &[f32; 4]) -> bool {
    p[3] > 0.5 && p[2] > 0.5
}

/// The depth-offset material's uv view (blue is 0 in it) and its field.
fn depth_offset_uv(depth_offset: bool) -> (Compiled, Heightfield, f32, f32) {
    let mut checked = material("depth_offset");
    checked.material.debug = Some(DebugOutput::Uv);
    checked.material.depth_offset = depth_offset;
    let compiled = compile_checked(&checked, SceneNeeds::default(), "depth_offset.ron").expect("compiles");
    let textures = render::material::load_textures(&compiled).expect("textures");
    let (field, scale, bias) = field_of(&compiled, &textures);
    (compiled, field, scale, bias)
}

/// Per pixel of `view`, the true intersection's height (None: off the quad, or hitting the
/// surface beyond the tile).
fn true_heights(view: &View, field: &Heightfield, scale: f32, bias: f32) -> Vec<Option<f32>> {
    let inverse = view.camera.view_proj(1.0).inverse();
    let mut out = Vec::new();
    for y in 0..view.height {
        for x in 0..view.width {
            let ndc = Vec2::new(
                (x as f32 + 0.5) / view.width as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / view.height as f32 * 2.0,
            );
            let near = inverse.project_point3(ndc.extend(0.0));
            let far = inverse.project_point3(ndc.extend(1.0));
            let s = -near.z / (far.z - near.z);
            let p = near + (far - near) * s;
            if p.x.abs() > 1.0 || p.y.abs() > 1.0 {
                out.push(None);
                continue;
            }
            let uv0 = Vec2::new((p.x + 1.0) * 0.5, (1.0 - p.y) * 0.5);
            let hit = field.first_intersection(uv0, (view.camera.eye - p).normalize(), scale, bias);
            // A ray that meets the surface beyond the tile meets no mesh: not compared.
            let inside = |uv: &Vec2| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y);
            out.push(hit.filter(inside).map(|uv| scale * field.sample(uv) + bias));
        }
    }
    out
}

#[test]
fn depth_offset_meets_a_flat_plane_where_the_true_surface_crosses_it() {
    let gpu = render::shared().expect("an adapter");
    let quad = relief::surface::builtin("quad").expect("quad");
    let plane = blue();
    for view_deg in [0.0f32, 45.0] {
        let view = view(view_deg);
        for with_offset in [true, false] {
            let (compiled, field, scale, bias) = depth_offset_uv(with_offset);
            // The plane halfway down the field (uv units; 2 world units per uv unit).
            let crossing = bias + 0.5 * scale;
            let model =
                Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0 * crossing)) * Mat4::from_scale(Vec3::splat(0.999));
            let frame = draw_pair(gpu, (&plane, &quad, model), (&compiled, &quad, Mat4::IDENTITY), &view);
            let truth = true_heights(&view, &field, scale, bias);
            let (mut wrong, mut total, mut plane_px) = (0, 0, 0);
            for (pixel, z) in frame.pixels.iter().zip(&truth) {
                let Some(z) = z else { continue };
                // Within a hundredth of the scale of the plane the pixel may go either way.
                if (z - crossing).abs() < 0.01 * scale {
                    continue;
                }
                total += 1;
                plane_px += usize::from(is_blue(pixel));
                wrong += usize::from(is_blue(pixel) != (*z < crossing));
            }
            let fraction = wrong as f32 / total as f32;
            println!(
                "{view_deg} degrees, depth offset {with_offset}: {:.2}% of {total} pixels on the wrong side of the plane ({plane_px} show it)",
                100.0 * fraction
            );
            if with_offset {
                assert!(fraction < 0.02, "{view_deg}: {fraction}");
                assert!(plane_px > total / 50, "the plane must show through: {plane_px}");
            } else {
                // The polygon at z = 0 hides the plane everywhere: that is the bug it fixes.
                assert_eq!(plane_px, 0, "{view_deg}");
                assert!(fraction > 0.02, "{view_deg}: {fraction}");
            }
        }
    }
}

#[test]
fn depth_offset_is_bracketed_by_the_displaced_grid() {
    let gpu = render::shared().expect("an adapter");
    let quad = relief::surface::builtin("quad").expect("quad");
    let grid_material = blue();
    let (compiled, field, scale, bias) = depth_offset_uv(true);
    // 512 cells on the 256-texel map: a vertex on every texel centre and every texel edge, so
    // the triangles follow the bilinear field the shader samples (a coarser grid rounds edges).
    let grid = relief::surface::mesh::displaced_grid(512, &field, scale, bias);
    // The tolerance, a fraction of the field's depth (world units, 2 per uv unit), along the
    // view: the grid moved back by it must be hidden, moved forward by it must hide.
    let mut closed_at = None;
    for fraction_of_depth in [0.02f32, 0.05, 0.1] {
        let tolerance = 2.0 * fraction_of_depth * scale;
        let mut worst: (f32, f32) = (0.0, 1.0);
        for view_deg in [0.0f32, 40.0] {
            let view = view(view_deg);
            let truth = true_heights(&view, &field, scale, bias);
            let mut fractions = Vec::new();
            for shift in [-tolerance, tolerance] {
                // Along the view (a shift along the normal would not move a wall seen from
                // the side), so every pixel's hit moves by about `shift` in depth.
                let toward_eye = (view.camera.eye - view.camera.target).normalize();
                let model = Mat4::from_translation(toward_eye * shift);
                // The grid first: the material's fragment wins where its depth is less.
                let frame = draw_pair(
                    gpu,
                    (&grid_material, &grid, model),
                    (&compiled, &quad, Mat4::IDENTITY),
                    &view,
                );
                let (mut grid_px, mut total) = (0, 0);
                for (pixel, z) in frame.pixels.iter().zip(&truth) {
                    if z.is_none() || pixel[3] < 0.5 {
                        continue;
                    }
                    total += 1;
                    grid_px += usize::from(is_blue(pixel));
                }
                fractions.push(grid_px as f32 / total as f32);
            }
            println!(
                "{view_deg} degrees, tolerance {:.0}% of the depth: the grid behind shows on {:.2}%, in front on {:.2}%",
                100.0 * fraction_of_depth,
                100.0 * fractions[0],
                100.0 * fractions[1]
            );
            worst = (worst.0.max(fractions[0]), worst.1.min(fractions[1]));
        }
        // Bracketed on all but 3% of the pixels (brick walls, where the march and the mesh's
        // triangles part most, may go either way).
        if worst.0 < 0.03 && worst.1 > 0.97 {
            closed_at = Some(fraction_of_depth);
            break;
        }
    }
    println!("bracketed within {closed_at:?} of the depth");
    assert!(
        closed_at.is_some_and(|f| f <= 0.05),
        "depth offset is not within 5% of the depth: {closed_at:?}"
    );
    let tolerance = 2.0 * 0.05 * scale;
    // Without the offset the polygon's depth hides the grid even when it is moved forward.
    let (plain, ..) = depth_offset_uv(false);
    let view = view(40.0);
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, tolerance));
    let frame = draw_pair(
        gpu,
        (&grid_material, &grid, model),
        (&plain, &quad, Mat4::IDENTITY),
        &view,
    );
    let shown = frame.pixels.iter().filter(|p| is_blue(p)).count();
    let covered = frame.pixels.iter().filter(|p| p[3] > 0.5).count();
    assert!((shown as f32) < 0.5 * covered as f32, "{shown} of {covered}");
}

/// Coverage masks (alpha > 0.5; targets clear to alpha 0) and their intersection over union.
fn iou(a: &Frame, b: &Frame) -> (f32, usize) {
    let (mut both, mut either) = (0, 0);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let (x, y) = (p[3] > 0.5, q[3] > 0.5);
        both += usize::from(x && y);
        either += usize::from(x || y);
    }
    (both as f32 / either.max(1) as f32, either - both)
}

#[test]
fn silhouette_clipping_follows_the_displaced_mesh() {
    let gpu = render::shared().expect("an adapter");
    let quad = relief::surface::builtin("quad").expect("quad");
    let mut checked = material("silhouette_clip");
    checked.material.debug = Some(DebugOutput::Uv);
    let clipped = compile_checked(&checked, SceneNeeds::default(), "silhouette_clip.ron").expect("compiles");
    checked.material.silhouette = None;
    let unclipped = compile_checked(&checked, SceneNeeds::default(), "silhouette_clip.ron").expect("compiles");
    assert_eq!(clipped.plan.key.silhouette, Some(Silhouette::Clip));
    let textures = render::material::load_textures(&clipped).expect("textures");
    let (field, scale, bias) = field_of(&clipped, &textures);
    let grid = relief::surface::mesh::displaced_grid(512, &field, scale, bias);
    let mesh_material = blue();
    for view_deg in [50.0f32, 70.0] {
        let view = view(view_deg);
        let draw = |compiled: &Compiled, mesh: &relief::surface::Mesh| {
            let textures = render::material::load_textures(compiled).expect("textures");
            let d = PreparedDraw::new(compiled, &textures, mesh, Mat4::IDENTITY, &view, None).expect("draw");
            render::render(gpu, &d.spec(compiled, &view)).expect("renders")
        };
        let truth = draw(&mesh_material, &grid);
        let (with_clip, differ_clip) = iou(&draw(&clipped, &quad), &truth);
        let (without, differ_plain) = iou(&draw(&unclipped, &quad), &truth);
        println!(
            "{view_deg} degrees: coverage IoU with the displaced mesh {with_clip:.4} clipped ({differ_clip} px differ), {without:.4} unclipped ({differ_plain} px)"
        );
        assert!(with_clip > without, "{view_deg}: clipping must follow the mesh better");
        assert!(
            differ_clip < differ_plain,
            "{view_deg}: {differ_clip} vs {differ_plain}"
        );
        // What stays: the mesh's near edge lies below the polygon's (no polygon covers it).
        assert!(with_clip > 0.8, "{view_deg}: {with_clip}");
    }
}

// ---- curved silhouettes ----

/// The unit sphere the curved material is drawn on, its texture u repeated twice (a uv unit is
/// then pi world units both ways at the equator: `relief::surface::mesh::sphere`).
const SPHERE_U_REPEAT: f32 = 2.0;

/// Looking down the sphere's pole (turned toward +Z) from 4 units: the outline is 14.5 degrees
/// from the equator. Perspective, because the shaders take the view vector from the eye's
/// position (an orthographic view's rays would not be the ones they march).
fn sphere_view() -> (View, Mat4) {
    let mut view = view(0.0);
    view.camera = Camera::tilted(0.0, 4.0, Projection::Perspective { fov_y_deg: 35.0 });
    (view, Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2))
}

#[test]
fn curved_silhouettes_follow_the_displaced_sphere() {
    let gpu = render::shared().expect("an adapter");
    let (view, model) = sphere_view();
    let sphere = relief::surface::mesh::sphere(64, 32, SPHERE_U_REPEAT);
    let mut checked = material("silhouette_curved");
    checked.material.debug = Some(DebugOutput::Uv);
    let curved = compile_checked(&checked, SceneNeeds::default(), "silhouette_curved.ron").expect("compiles");
    assert_eq!(curved.plan.key.silhouette, Some(Silhouette::Curved));
    checked.material.silhouette = None;
    let plain = compile_checked(&checked, SceneNeeds::default(), "silhouette_curved.ron").expect("compiles");
    let textures = render::material::load_textures(&curved).expect("textures");
    let (field, scale, bias) = field_of(&curved, &textures);
    // The dense displaced sphere: 8 vertices per texel of the 256-texel map around the equator.
    let truth_mesh = relief::surface::mesh::displaced_sphere(1024, 512, SPHERE_U_REPEAT, &field, scale, bias);
    let draw = |compiled: &Compiled, mesh: &relief::surface::Mesh| {
        let textures = render::material::load_textures(compiled).expect("textures");
        let d = PreparedDraw::new(compiled, &textures, mesh, model, &view, None).expect("draw");
        render::render(gpu, &d.spec(compiled, &view)).expect("renders")
    };
    let truth = draw(&blue(), &truth_mesh);
    let curved_frame = draw(&curved, &sphere);
    let (with_curved, differ_curved) = iou(&curved_frame, &truth);
    let (without, differ_plain) = iou(&draw(&plain, &sphere), &truth);
    println!(
        "sphere outline: coverage IoU with the displaced sphere {with_curved:.4} curved ({differ_curved} px differ), {without:.4} without ({differ_plain} px)"
    );
    // Clipping is not meaningful here: the repeated u leaves [0, 1] on half the sphere.
    assert!(
        with_curved > without,
        "curved silhouettes must follow the sphere better"
    );
    assert!(
        2 * differ_curved < differ_plain,
        "curved silhouettes must halve the differing pixels: {differ_curved} vs {differ_plain}"
    );
    // The discards are at the outline, not inside it: every pixel within 0.8 of the radius of
    // the centre is kept.
    let radius = SIZE as f32 / 2.0 * (1.0f32 / 15.0f32.sqrt()) / 17.5f32.to_radians().tan();
    for (i, p) in curved_frame.pixels.iter().enumerate() {
        let (x, y) = ((i as u32 % SIZE) as f32 + 0.5, (i as u32 / SIZE) as f32 + 0.5);
        let r = ((x - SIZE as f32 / 2.0).powi(2) + (y - SIZE as f32 / 2.0).powi(2)).sqrt();
        if r < 0.8 * radius {
            assert!(p[3] > 0.5, "pixel ({x}, {y}) inside the outline was discarded");
        }
    }
}

#[test]
fn curved_silhouettes_match_the_cpu_reference_on_a_curved_patch() {
    // The quad given a constant curvature: every pixel-centre ray is analytic on the CPU, and
    // where grazing rays turn back up both sides discard. Judged with the technique class's
    // bounds of tests/render_reference.rs (zero curvature: the quad's own fit, the same check).
    let gpu = render::shared().expect("an adapter");
    let quad = relief::surface::builtin("quad").expect("quad");
    for debug in [Some(DebugOutput::Uv), None] {
        let mut checked = material("silhouette_curved");
        checked.material.debug = debug;
        let compiled = compile_checked(&checked, SceneNeeds::default(), "silhouette_curved.ron").expect("compiles");
        let textures = render::material::load_textures(&compiled).expect("textures");
        let tol = render::tolerance::tolerance(&compiled.plan, false);
        for curvature in [Vec2::ZERO, Vec2::new(80.0, 50.0)] {
            for view_deg in [35.0f32, 55.0] {
                let mut view = view(view_deg);
                // tests/render_reference.rs's raking light.
                view.lights = vec![Light::directional(Vec3::new(0.6, 0.5, 0.6), Vec3::ONE)];
                let mut d = PreparedDraw::new(&compiled, &textures, &quad, Mat4::IDENTITY, &view, None).expect("draw");
                d.vertices = render::material::vertex_bytes_with_curvature(&quad, Some(&[curvature; 4]))
                    .expect("vertices")
                    .0;
                let gpu_frame = render::render(gpu, &d.spec(&compiled, &view)).expect("renders");
                let cpu = render::reference::render_quad_with_curvature(
                    &compiled.plan,
                    &textures,
                    Mat4::IDENTITY,
                    &view,
                    None,
                    curvature,
                );
                let flat = render::reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
                let kept = cpu.covered.iter().filter(|&&c| c).count();
                let on_quad = flat.covered.iter().filter(|&&c| c).count();
                let diff = render::diff_covered(&gpu_frame, &cpu.frame, tol.cluster_threshold);
                println!(
                    "curvature {curvature}, {view_deg} degrees, {}: {kept} of {on_quad} quad pixels kept; GPU against CPU mean {:.2e} p99 {:.2e} max {:.2e} tile bias {:.2e}, {} coverage mismatches",
                    if debug.is_some() { "uv view" } else { "lit" },
                    diff.mean,
                    diff.p99,
                    diff.max,
                    diff.tile_bias,
                    diff.coverage_mismatch
                );
                if curvature == Vec2::ZERO {
                    assert_eq!(kept, on_quad, "a flat patch discards nothing");
                } else {
                    // The patch discards a visible part of the quad, and not all of it.
                    assert!(kept < on_quad * 95 / 100 && kept > on_quad / 10, "{kept} of {on_quad}");
                }
                assert!(tol.accepts(&diff), "{:?}: {diff:?}", tol.exceeded(&diff));
            }
        }
    }
}

#[test]
fn curvatures_follow_the_vertices_that_tangent_generation_splits() {
    // Mirrored uvs split vertices when tangents are generated: the curvature of every drawn
    // vertex must follow, 56 bytes per vertex of the same mesh that the 48-byte layout draws.
    let mesh = relief::surface::builtin("sphere_mirrored").expect("mesh");
    let (with_curvature, indices) = render::material::vertex_bytes_with_curvature(&mesh, None).expect("vertices");
    let (plain, plain_indices) = render::material::vertex_bytes(&mesh, true).expect("vertices");
    assert!(
        plain.len() / 48 > mesh.positions.len(),
        "the mirrored sphere splits vertices"
    );
    assert_eq!(with_curvature.len() % 56, 0);
    assert_eq!(with_curvature.len() / 56, plain.len() / 48);
    assert_eq!(indices, plain_indices);
    let floats: &[f32] = bytemuck::cast_slice(&with_curvature);
    for vertex in floats.chunks_exact(14) {
        assert!(vertex[12].is_finite() && vertex[13].is_finite());
    }
}
