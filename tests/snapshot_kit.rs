//! The snapshot kit for other teams' permutations: `relief snapshot` writes references, its
//! `--check` passes on them and fails (exit 1, saying which permutation changed and how) on a
//! shader edit and on a render change; what it writes does not depend on the checkout path or
//! the listing order; and `relief::testing::assert_snapshots` passes on the example crate's
//! committed snapshots and fails on a changed material.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/team_snapshots");

fn relief(args: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs")
}

fn snapshot(materials: &Path, out: &Path, check: bool) -> (i32, String, String) {
    let mut args: Vec<&Path> = vec![Path::new("snapshot"), materials, Path::new("-o"), out];
    if check {
        args.push(Path::new("--check"));
    }
    let output = relief(&args);
    (
        output.status.code().expect("an exit code"),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Copies the files of `from` into `to` (made), in `reverse` listing order if asked, so two
/// copies are created in different orders.
fn copy_tree(from: &Path, to: &Path, reverse: bool) {
    std::fs::create_dir_all(to).unwrap();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(from).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    if reverse {
        entries.reverse();
    }
    for path in entries {
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_tree(&path, &target, reverse);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// Every file under `dir` (relative path, bytes), sorted.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&path).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

fn edit(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{} has {from:?}", path.display());
    std::fs::write(path, text.replace(from, to)).unwrap();
}

#[test]
fn snapshot_writes_references_check_passes_and_fails_on_a_shader_edit_and_a_render_change() {
    let dir = scratch("snapshot-check");
    let materials = dir.join("materials");
    copy_tree(&Path::new(EXAMPLE).join("materials"), &materials, false);
    let out = dir.join("snapshots");
    let (code, _, stderr) = snapshot(&materials, &out, false);
    assert_eq!(code, 0, "{stderr}");
    let written: Vec<String> = files(&out).into_iter().map(|f| f.0).collect();
    for name in [
        "walls__cobbles.wgsl",
        "walls__cobbles.layout.ron",
        "walls__cobbles@0.png",
        "floor__tiles@60.png",
    ] {
        assert!(written.iter().any(|w| w == name), "{name} in {written:?}");
    }
    let (code, stdout, stderr) = snapshot(&materials, &out, true);
    assert_eq!(code, 0, "unchanged materials pass:\n{stdout}{stderr}");
    assert!(stderr.contains("0 of 12 snapshots"), "{stderr}");

    // A shader edit: more march layers change a constant of the module.
    edit(&materials.join("walls/cobbles.ron"), "max: 24", "max: 32");
    // A render change alone: another albedo image, the same module.
    edit(
        &materials.join("walls/bricks.ron"),
        "\"albedo\": Procedural(pattern: Bricks",
        "\"albedo\": Procedural(pattern: Tiles",
    );
    let (code, stdout, stderr) = snapshot(&materials, &out, true);
    assert_eq!(code, 1, "a change fails the check:\n{stdout}{stderr}");
    // Which permutation, and how: a unified diff of the WGSL.
    assert!(
        stdout.contains("changed: walls__cobbles.wgsl (walls/cobbles.ron [occlusion-s8-32"),
        "{stdout}"
    );
    assert!(stdout.contains("-const MAX_SAMPLES: u32 = 24u;"), "{stdout}");
    assert!(stdout.contains("+const MAX_SAMPLES: u32 = 32u;"), "{stdout}");
    // The render change: covered-pixel statistics and the difference PNG, and no shader change.
    assert!(stdout.contains("changed: walls__bricks@0.png"), "{stdout}");
    assert!(!stdout.contains("changed: walls__bricks.wgsl"), "{stdout}");
    assert!(
        stdout.contains("covered pixels") && stdout.contains("tile bias"),
        "{stdout}"
    );
    assert!(out.join("walls__bricks@0-difference.png").is_file());
    assert!(out.join("walls__bricks@0-actual.png").is_file());
    // Untouched permutations are not reported.
    assert!(!stdout.contains("floor__tiles"), "{stdout}");

    // Writing again accepts the change; the check passes and the failure images are gone.
    let (code, _, stderr) = snapshot(&materials, &out, false);
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) = snapshot(&materials, &out, true);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(!out.join("walls__bricks@0-difference.png").exists());

    // A material removed: its references are reported as stale, never silently kept.
    std::fs::remove_file(materials.join("floor/tiles.ron")).unwrap();
    let (code, stdout, _) = snapshot(&materials, &out, true);
    assert_eq!(code, 1);
    assert!(stdout.contains("removed: floor__tiles.wgsl"), "{stdout}");
}

#[test]
fn written_files_do_not_depend_on_the_checkout_path_or_the_listing_order() {
    let dir = scratch("snapshot-stable");
    let source = Path::new(EXAMPLE).join("materials");
    let (a, b) = (dir.join("a/materials"), dir.join("checkout/deeper/b/materials"));
    copy_tree(&source, &a, false);
    copy_tree(&source, &b, true);
    let (out_a, out_b) = (dir.join("out_a"), dir.join("elsewhere/out_b"));
    for (materials, out) in [(&a, &out_a), (&b, &out_b)] {
        let (code, _, stderr) = snapshot(materials, out, false);
        assert_eq!(code, 0, "{stderr}");
    }
    let (files_a, files_b) = (files(&out_a), files(&out_b));
    assert_eq!(files_a.len(), 12);
    assert_eq!(
        files_a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        files_b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, bytes_a), (_, bytes_b)) in files_a.iter().zip(&files_b) {
        assert!(bytes_a == bytes_b, "{name} differs between the two copies");
        let text = String::from_utf8_lossy(bytes_a);
        assert!(!text.contains(dir.to_str().unwrap()), "{name} holds the checkout path");
    }
}

#[test]
fn a_scene_snapshots_each_permutation_once() {
    let dir = scratch("snapshot-scene");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/wall.ron");
    let (code, _, stderr) = snapshot(&scene, &dir, false);
    assert_eq!(code, 0, "{stderr}");
    let plan = relief::scene::plan_scene(&relief::scene::load_scene(&scene).unwrap()).unwrap();
    let wgsl: Vec<String> = files(&dir)
        .into_iter()
        .map(|f| f.0)
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    assert_eq!(wgsl.len(), plan.permutations.len(), "{wgsl:?}");
    for (key, _) in &plan.permutations {
        let stem = relief::scene::file_stem(&key.to_string());
        assert!(dir.join(format!("{stem}@60.png")).is_file(), "{stem}");
    }
    let (code, stdout, stderr) = snapshot(&scene, &dir, true);
    assert_eq!(code, 0, "{stdout}{stderr}");
}

#[test]
fn the_kit_passes_on_the_example_crate_and_fails_on_a_changed_material() {
    // The example crate's own test, from here: its committed references match.
    relief::testing::assert_snapshots(
        Path::new(EXAMPLE),
        "materials",
        "snapshots",
        &relief::testing::Options::default(),
    );
    // The same references against an edited copy: the kit panics, naming what changed.
    let dir = scratch("snapshot-kit");
    copy_tree(&Path::new(EXAMPLE).join("materials"), &dir.join("materials"), false);
    copy_tree(&Path::new(EXAMPLE).join("snapshots"), &dir.join("snapshots"), false);
    // Far fewer layers: a change a person sees (24 -> 32 layers moves p99 by 8e-3 only, inside
    // the marching bound, since colour reads are mipmapped).
    edit(
        &dir.join("materials/walls/cobbles.ron"),
        "min: 8, max: 24",
        "min: 2, max: 4",
    );
    let result = std::panic::catch_unwind(|| {
        relief::testing::assert_snapshots(&dir, "materials", "snapshots", &relief::testing::Options::default())
    });
    let message = result
        .expect_err("a changed material fails the kit")
        .downcast::<String>()
        .map(|s| *s)
        .unwrap_or_default();
    assert!(message.contains("walls__cobbles.wgsl"), "{message}");
    assert!(message.contains("walls__cobbles@60.png"), "{message}");
    assert!(!message.contains("floor__tiles"), "{message}");
    assert!(dir.join("snapshots/walls__cobbles@60-difference.png").is_file());
}

#[test]
fn targets_are_snapshotted_and_no_renders_needs_no_views() {
    let dir = scratch("snapshot-targets");
    let materials = Path::new(EXAMPLE).join("materials");
    let run = |check: bool| {
        let mut args: Vec<&Path> = vec![Path::new("snapshot"), &materials, Path::new("-o"), &dir];
        args.extend(["--targets", "spirv,glsl,hlsl,msl", "--no-renders"].map(Path::new));
        if check {
            args.push(Path::new("--check"));
        }
        relief(&args)
    };
    assert!(run(false).status.success());
    let names: Vec<String> = files(&dir).into_iter().map(|f| f.0).collect();
    for suffix in [
        ".wgsl",
        ".layout.ron",
        ".spv",
        ".vert.glsl",
        ".frag.glsl",
        ".hlsl",
        ".metal",
    ] {
        assert!(
            names.contains(&format!("walls__bricks{suffix}")),
            "{suffix} in {names:?}"
        );
    }
    assert!(!names.iter().any(|n| n.ends_with(".png")), "{names:?}");
    assert!(run(true).status.success());
    // A changed SPIR-V file is reported as bytes.
    std::fs::write(dir.join("walls__bricks.spv"), b"not spir-v").unwrap();
    let output = run(true);
    assert_eq!(output.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("changed: walls__bricks.spv") && stdout.contains("first difference at byte 0"),
        "{stdout}"
    );
}
