//! Whole scenes rendered headless (`relief render --scene`): every `scenes/*.ron` renders finite
//! pixels, every object shows through the scene camera, objects share one depth buffer (the
//! nearer of two overlapping objects wins, whatever their order), and the environment
//! reflection changes the reflective objects of `room.ron`.

use std::path::{Path, PathBuf};

use relief::render::{self, Frame, TargetFormat};
use relief::render::{CLEAR, render_scene};
use relief::scene::{self, ScenePlan};

/// Small, so that every object of every scene can be rendered alone as well.
const SIZE: (u32, u32) = (128, 96);

fn scene_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("scenes")
        .expect("scenes/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

fn plan_text(text: &str, path: &Path) -> ScenePlan {
    let scene =
        scene::parse_scene(text, path, Path::new("scenes")).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn draw(plan: &ScenePlan, only: Option<&[usize]>) -> Frame {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    render_scene(gpu, plan, Path::new("scenes"), SIZE, TargetFormat::Rgba32Float, only)
        .unwrap_or_else(|e| panic!("{}: {e}", plan.name))
}

/// Pixels an object drawn alone covers: anything but the clear colour of the empty frame.
fn coverage(frame: &Frame, background: [f32; 4]) -> Vec<bool> {
    frame
        .pixels
        .iter()
        .map(|p| p.iter().zip(background).any(|(a, b)| (a - b).abs() > 1e-6))
        .collect()
}

#[test]
fn every_scene_renders_and_every_object_shows() {
    let files = scene_files();
    assert!(files.len() >= 4, "expected the example scenes");
    for path in files {
        let text = std::fs::read_to_string(&path).expect("scene text");
        let plan = plan_text(&text, &path);
        let name = path.display();
        let full = draw(&plan, None);
        assert!(
            full.pixels.iter().flatten().all(|v| v.is_finite()),
            "{name}: NaN or Inf in the render"
        );
        let background = CLEAR.map(|c| c as f32);
        let mut covering = vec![0u32; full.pixels.len()];
        let mut alone_frames = Vec::new();
        for (i, object) in plan.objects.iter().enumerate() {
            let alone = draw(&plan, Some(&[i]));
            assert!(
                alone.pixels.iter().flatten().all(|v| v.is_finite()),
                "{name}: {} alone: NaN or Inf",
                object.name
            );
            let covered = coverage(&alone, background);
            let count = covered.iter().filter(|&&c| c).count();
            assert!(count >= 16, "{name}: object {} covers {count} pixels", object.name);
            for (n, c) in covering.iter_mut().zip(&covered) {
                *n += u32::from(*c);
            }
            alone_frames.push((alone, covered));
        }
        // One depth buffer, colour loaded between objects: where exactly one object covers a
        // pixel the scene shows that object's pixel, and where none does, the background.
        for (p, &n) in covering.iter().enumerate() {
            let expected = match n {
                0 => background,
                1 => {
                    alone_frames
                        .iter()
                        .find(|(_, covered)| covered[p])
                        .expect("one covers")
                        .0
                        .pixels[p]
                }
                _ => continue,
            };
            let got = full.pixels[p];
            assert!(
                got.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-5),
                "{name}: pixel {p} is {got:?}, expected {expected:?} ({n} objects)"
            );
        }
    }
}

#[test]
fn room_reflections_change_the_reflective_objects() {
    let path = Path::new("scenes/room.ron");
    let text = std::fs::read_to_string(path).expect("room.ron");
    let effects = "effects: (reflections: true, environment: Sky(Day)),";
    assert!(text.contains(effects), "room.ron reflects Sky(Day)");
    let with = plan_text(&text, path);
    let without = plan_text(&text.replace(effects, ""), path);
    assert!(with.permutations.iter().all(|(_, c)| c.plan.key.reflections));
    assert!(without.permutations.iter().all(|(_, c)| !c.plan.key.reflections));

    let (a, b) = (draw(&with, None), draw(&without, None));
    let background = CLEAR.map(|c| c as f32);
    // Every lit object of the room reflects (reflectivity defaults to 0.25); its pixels are
    // where any object covers the frame.
    let mut mask = vec![false; a.pixels.len()];
    for i in 0..with.objects.len() {
        for (m, c) in mask.iter_mut().zip(coverage(&draw(&with, Some(&[i])), background)) {
            *m |= c;
        }
    }
    let masked: Vec<usize> = (0..mask.len()).filter(|&p| mask[p]).collect();
    assert!(masked.len() > a.pixels.len() / 4, "the room fills the frame");
    let changed = masked
        .iter()
        .filter(|&&p| (0..3).any(|c| (a.pixels[p][c] - b.pixels[p][c]).abs() > 0.01))
        .count();
    assert!(
        changed * 10 > masked.len() * 9,
        "{changed} of {} object pixels change with reflections",
        masked.len()
    );
    // The reflection is added light: the reflective pixels are brighter on average.
    let mean = |f: &Frame| {
        masked
            .iter()
            .map(|&p| f.pixels[p][..3].iter().sum::<f32>())
            .sum::<f32>()
            / masked.len() as f32
    };
    assert!(mean(&a) > mean(&b) + 0.05, "with {} vs without {}", mean(&a), mean(&b));
    // Background pixels do not change: only objects reflect.
    for p in (0..mask.len()).filter(|&p| !mask[p]) {
        assert_eq!(a.pixels[p], b.pixels[p], "background pixel {p}");
    }
}

#[test]
fn render_takes_a_material_or_a_scene() {
    let relief = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
            .args(args)
            .output()
            .expect("relief runs")
    };
    let both = relief(&["render", "materials/normal_map.ron", "--scene", "scenes/wall.ron"]);
    assert!(!both.status.success());
    assert!(
        String::from_utf8_lossy(&both.stderr).contains("cannot be used with"),
        "{}",
        String::from_utf8_lossy(&both.stderr)
    );
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("scene-render-wall.png");
    let _ = std::fs::remove_file(&out);
    let ok = relief(&[
        "render",
        "--scene",
        "scenes/wall.ron",
        "--size",
        "64x48",
        "-o",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let image = image::open(&out).expect("a PNG").to_rgba8();
    assert_eq!(image.dimensions(), (64, 48));
}

/// Two quads that overlap on screen, `near` 0.5 in front of `far`: `near` is green
/// (`base_color` 0,1,0 over the bricks), `far` red. In `first`-to-last object order.
fn overlap_scene(first: &str) -> ScenePlan {
    let near = r#"(name: "near", mesh: "quad", material: "../materials/texture_only.ron",
        transform: (translation: (0.4, 0.0, 0.5)), overrides: (base_color: (0.0, 1.0, 0.0)))"#;
    let far = r#"(name: "far", mesh: "quad", material: "../materials/texture_only.ron",
        transform: (translation: (-0.4, 0.0, 0.0)), overrides: (base_color: (1.0, 0.0, 0.0)))"#;
    let objects = if first == "near" { [near, far] } else { [far, near] };
    let text = format!(
        "(camera: (position: (0.0, 0.0, 4.0), target: (0.0, 0.0, 0.0), fov: 45.0),\n\
         objects: [{}, {}],\n\
         lights: [Directional(name: \"sun\", direction: (0.0, 0.0, -1.0), intensity: 1.0)])",
        objects[0], objects[1]
    );
    plan_text(&text, Path::new("scenes/overlap.ron"))
}

#[test]
fn the_nearer_of_two_overlapping_objects_wins_the_depth_test() {
    let background = CLEAR.map(|c| c as f32);
    for first in ["near", "far"] {
        let plan = overlap_scene(first);
        let index = |name: &str| plan.objects.iter().position(|o| o.name == name).expect("object");
        let (near, far) = (index("near"), index("far"));
        let full = draw(&plan, None);
        let near_alone = draw(&plan, Some(&[near]));
        let far_alone = draw(&plan, Some(&[far]));
        let (near_covers, far_covers) = (coverage(&near_alone, background), coverage(&far_alone, background));
        let overlap: Vec<usize> = (0..full.pixels.len())
            .filter(|&p| near_covers[p] && far_covers[p])
            .collect();
        assert!(
            overlap.len() > full.pixels.len() / 10,
            "{first} first: the quads overlap on {} pixels only",
            overlap.len()
        );
        for &p in &overlap {
            let (got, near_pixel, far_pixel) = (full.pixels[p], near_alone.pixels[p], far_alone.pixels[p]);
            assert!(
                got[1] > got[0],
                "{first} first: pixel {p} is {got:?}, not the green near quad"
            );
            assert!(
                got.iter().zip(near_pixel).all(|(a, b)| (a - b).abs() < 1e-5),
                "{first} first: pixel {p} is {got:?}, the near quad alone {near_pixel:?}"
            );
            assert!(far_pixel[0] > far_pixel[1], "the far quad is red: {far_pixel:?}");
        }
        // Where only the far quad covers, it shows.
        let far_only = (0..full.pixels.len()).find(|&p| far_covers[p] && !near_covers[p]);
        let p = far_only.expect("part of the far quad is not hidden");
        assert!(
            full.pixels[p][0] > full.pixels[p][1],
            "{first} first: far quad pixel {p}"
        );
    }
}
