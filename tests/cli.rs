//! The `relief` binary: exit codes, written files and help text.

use std::process::Command;

fn relief(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs")
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn compile_writes_wgsl_and_layout_for_each_material() {
    let out = scratch("cli-compile");
    let output = relief(&[
        "compile",
        "materials/normal_map.ron",
        "materials/steep.ron",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    for name in ["normal_map", "steep"] {
        let wgsl = std::fs::read_to_string(out.join(format!("{name}.wgsl"))).unwrap();
        relief::emit::validate(&naga::front::wgsl::parse_str(&wgsl).unwrap()).unwrap();
        let layout = std::fs::read_to_string(out.join(format!("{name}.layout.ron"))).unwrap();
        assert!(layout.contains("vertex_attributes"));
    }
}

#[test]
fn compile_can_write_json_layouts() {
    let out = scratch("cli-json");
    let output = relief(&[
        "compile",
        "materials/parallax.ron",
        "-o",
        out.to_str().unwrap(),
        "--layout-format",
        "json",
    ]);
    assert!(output.status.success());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("parallax.layout.json")).unwrap()).unwrap();
    assert_eq!(json["name"], "parallax");
}

#[test]
fn bad_material_exits_1_with_position_and_good_ones_still_compile() {
    let out = scratch("cli-bad");
    let output = relief(&[
        "compile",
        "tests/bad/min_above_max.ron",
        "materials/texture_only.ron",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("tests/bad/min_above_max.ron:5:15"), "{stderr}");
    assert!(
        out.join("texture_only.wgsl").exists(),
        "one bad material does not stop the others"
    );
}

#[test]
fn check_writes_nothing_and_reports_success() {
    let output = relief(&["check", "materials/relief_height_normals.ron"]);
    assert!(output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("ok materials/relief_height_normals.ron"));
}

#[test]
fn missing_file_exits_1_and_usage_errors_exit_2() {
    let output = relief(&["check", "materials/does_not_exist.ron"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("does_not_exist.ron"));
    assert_eq!(relief(&["check"]).status.code(), Some(2));
    assert_eq!(relief(&["no-such-command"]).status.code(), Some(2));
}

#[test]
fn help_documents_every_command() {
    let output = relief(&["--help"]);
    let help = String::from_utf8_lossy(&output.stdout);
    for command in ["compile", "check"] {
        assert!(help.contains(command), "--help lists {command}");
    }
    let help = String::from_utf8_lossy(&relief(&["compile", "--help"]).stdout).to_string();
    for option in ["--output", "--lights", "--reflections", "--layout-format"] {
        assert!(help.contains(option), "compile --help documents {option}");
    }
}

/// The subcommands `relief --help` lists (without `help`).
fn subcommands() -> Vec<String> {
    let help = String::from_utf8(relief(&["--help"]).stdout).unwrap();
    let commands = help
        .split("Commands:")
        .nth(1)
        .and_then(|rest| rest.split("\n\n").next())
        .expect("--help has a Commands: section");
    commands
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

/// Every subcommand exits 2 on a usage error and 1 on bad input, as the README says; none of
/// the bad inputs gets as far as measuring or rendering.
#[test]
fn every_subcommand_exits_2_on_usage_errors_and_1_on_bad_input() {
    let usage: &[(&str, &[&str])] = &[
        ("compile", &[]),
        ("check", &[]),
        ("bake", &[]),
        ("tangents", &[]),
        ("lighting-cost", &["--frames", "0"]),
        ("permutation-cost", &["--frames", "many"]),
        ("build", &[]),
        ("permutations", &[]),
        (
            "import",
            &["tests/assets/gltf/NormalTangentTest/glTF/NormalTangentTest.gltf"],
        ),
        ("render", &["--size", "0x0"]),
        ("compare", &["--views", "steep"]),
        ("view", &["--frames", "many"]),
        ("sweep", &["--timing-size", "5"]),
        ("tune", &["materials/relief_height_normals.ron"]),
        ("snapshot", &["materials"]),
    ];
    let out = scratch("cli-exit-status");
    let out = out.to_str().unwrap();
    let bad: &[(&str, &[&str])] = &[
        ("compile", &["materials/does_not_exist.ron", "-o", out]),
        ("check", &["tests/bad/min_above_max.ron"]),
        ("bake", &["materials/does_not_exist.ron", "-o", out]),
        ("tangents", &["teapot"]),
        // The output is checked before measuring: a path under a file cannot be created.
        ("lighting-cost", &["-o", "Cargo.toml/lighting.md"]),
        ("permutation-cost", &["--materials", "materials/does_not_exist"]),
        ("build", &["scenes/does_not_exist.ron", "-o", out]),
        ("permutations", &["tests/bad_scenes/unknown_mesh.ron"]),
        ("import", &["tests/assets/gltf/does_not_exist.gltf", "-o", out]),
        ("render", &["materials/does_not_exist.ron"]),
        ("compare", &["materials/does_not_exist.ron"]),
        ("view", &["materials/does_not_exist.ron"]),
        ("sweep", &["-o", "Cargo.toml/sweep"]),
        ("tune", &["materials/relief_height_normals.ron", "--budget", "0"]),
        ("snapshot", &["materials/does_not_exist", "-o", out]),
    ];
    let listed = subcommands();
    for (cases, code) in [(usage, 2), (bad, 1)] {
        let tested: Vec<&str> = cases.iter().map(|(c, _)| *c).collect();
        assert_eq!(
            listed, tested,
            "every subcommand of --help has an exit-{code} case, in help order"
        );
        for (command, args) in cases {
            let output = relief(&[&[*command], *args].concat());
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(code), "relief {command} {args:?}:\n{stderr}");
            assert!(!stderr.trim().is_empty(), "relief {command} {args:?} says why");
        }
    }
}

/// `--budget-px` on `build`, `permutations` and `render --scene`: not a number is a usage error
/// (exit 2), a budget that is not positive is bad input (exit 1), both before any GPU work;
/// `render --budget-px` without `--scene` is a usage error.
#[test]
fn budget_px_exits_2_when_not_a_number_and_1_when_not_positive() {
    let out = scratch("cli-budget-px");
    let picture = out.join("room.png");
    let (out, picture) = (out.to_str().unwrap(), picture.to_str().unwrap());
    let commands: [&[&str]; 3] = [
        &["build", "scenes/room.ron", "-o", out],
        &["permutations", "scenes/room.ron"],
        &["render", "--scene", "scenes/room.ron", "-o", picture],
    ];
    for command in commands {
        for (value, code) in [("many", 2), ("-1", 1), ("0", 1)] {
            let args = [command, &["--budget-px", value]].concat();
            let output = relief(&args);
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(code), "relief {args:?}:\n{stderr}");
            assert!(stderr.contains("budget"), "relief {args:?} says why:\n{stderr}");
        }
    }
    let output = relief(&["render", "materials/relief_height_normals.ron", "--budget-px", "0.5"]);
    assert_eq!(
        output.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// `relief render --param NAME=VALUE` sets a named graph parameter: a malformed value (or one
/// with `--scene`, whose objects set their own) is a usage error (exit 2); a name the material
/// lacks or a wrong type is bad input (exit 1) that says what the material has; two values
/// render two different pictures.
#[test]
fn render_param_exits_2_when_malformed_and_1_when_unknown_or_mistyped() {
    let out = scratch("cli-render-param");
    std::fs::create_dir_all(&out).unwrap();
    let material = "materials/graph/albedo_mask_mix.ron";
    let render = |param: &str, name: &str| {
        let picture = out.join(name);
        let output = relief(&[
            "render",
            material,
            "--size",
            "48x48",
            "-o",
            picture.to_str().unwrap(),
            "--param",
            param,
        ]);
        (output, picture)
    };
    for (param, code, says) in [
        ("tint", 2, "NAME=VALUE"),
        ("tint=0.1,0.2", 2, "three"),
        ("tint=red", 2, "red"),
        ("tnit=0.2,0.4,0.9", 1, "its parameters are: tint"),
        ("tint=0.5", 1, "Color"),
        ("tint=0.5,inf,0.5", 1, "finite"),
    ] {
        let (output, picture) = render(param, "bad.png");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(code), "--param {param}:\n{stderr}");
        assert!(stderr.contains(says), "--param {param} says why:\n{stderr}");
        assert!(!picture.exists(), "--param {param} renders nothing");
    }
    let output = relief(&[
        "render",
        "--scene",
        "scenes/graph_params.ron",
        "--param",
        "tint=0.5,0.5,0.5",
    ]);
    assert_eq!(
        output.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );

    let (blue, blue_png) = render("tint=0.2,0.4,0.9", "blue.png");
    let (red, red_png) = render("tint=0.9,0.2,0.1", "red.png");
    for output in [&blue, &red] {
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    }
    let key = |output: &std::process::Output| {
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        stderr.lines().find(|l| l.starts_with("rendering")).map(str::to_string)
    };
    assert_eq!(key(&blue), key(&red), "one permutation for both values");
    let (blue, red) = (
        image::open(blue_png).unwrap().to_rgba8(),
        image::open(red_png).unwrap().to_rgba8(),
    );
    assert_ne!(blue.as_raw(), red.as_raw(), "the tint shows");
}

/// `relief render` with no arguments renders the built-in relief-mapped bricks with every
/// default (the README's "defaults for everything").
#[test]
fn render_with_no_arguments_uses_the_defaults() {
    let dir = scratch("cli-render-defaults");
    std::fs::create_dir_all(&dir).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .arg("render")
        .current_dir(&dir)
        .output()
        .expect("relief runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let image = image::open(dir.join("relief.png")).expect("relief.png").to_rgba8();
    assert_eq!(image.dimensions(), (512, 512));
    let first = image.get_pixel(0, 0);
    assert!(image.pixels().any(|p| p != first), "the picture is not blank");
}

/// `relief tune` and `relief sweep --material` refuse what they cannot measure, before any
/// GPU work, with a positioned error.
#[test]
fn tune_and_sweep_refuse_materials_without_a_height_map() {
    for args in [
        &["tune", "materials/normal_map.ron", "--budget", "0.5"][..],
        &[
            "sweep",
            "--material",
            "materials/normal_map.ron",
            "-o",
            "target/sweep-refused",
        ][..],
    ] {
        let output = relief(args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "relief {args:?}:\n{stderr}");
        assert!(
            stderr.contains("materials/normal_map.ron:") && stderr.contains("no `height:` input"),
            "relief {args:?} names the file and line:\n{stderr}"
        );
    }
    let output = relief(&["tune", "materials/relief_height_normals.ron", "--budget", "-1"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--budget -1"));
    let output = relief(&["sweep", "--samples", "8-4"]);
    assert_eq!(output.status.code(), Some(2), "a reversed range is a usage error");
    let output = relief(&["sweep", "--techniques", "relief,cones"]);
    assert_eq!(output.status.code(), Some(2), "an unknown technique is a usage error");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("`cones` is not a technique") && stderr.contains("cone, maxmip"),
        "names the technique and lists the right ones:
{stderr}"
    );
}

/// `relief compile --emit library` writes `NAME.library.wgsl`, a module that validates and has
/// no entry point; `--emit` with another value or with `--target` is a usage error (exit 2),
/// a bad material exits 1.
#[test]
fn compile_emit_library_writes_a_library() {
    let out = scratch("cli-library");
    let output = relief(&[
        "compile",
        "--emit",
        "library",
        "materials/occlusion_normal_map.ron",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let wgsl = std::fs::read_to_string(out.join("occlusion_normal_map.library.wgsl")).unwrap();
    let module = naga::front::wgsl::parse_str(&wgsl).unwrap();
    relief::emit::validate(&module).unwrap();
    assert!(module.entry_points.is_empty() && module.global_variables.is_empty());
    assert!(wgsl.contains("fn relief_uv("), "{wgsl}");
    assert!(!out.join("occlusion_normal_map.wgsl").exists());
    let out = out.to_str().unwrap();
    for args in [
        &["compile", "--emit", "shader", "materials/steep.ron", "-o", out][..],
        &[
            "compile",
            "--emit",
            "library",
            "--target",
            "spirv",
            "materials/steep.ron",
            "-o",
            out,
        ],
    ] {
        let output = relief(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        assert!(!output.stderr.is_empty());
    }
    let output = relief(&["compile", "--emit", "library", "tests/bad/min_above_max.ron", "-o", out]);
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("min_above_max.ron:"));
}

/// `relief import` on an embedded (`data:`) buffer or image that is not what it says: exit 1,
/// naming the glTF object and the position of the bad character, or the media type.
#[test]
fn import_exits_1_on_bad_data_uris() {
    let dir = scratch("cli-import-data-uri");
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::path::Path::new("tests/assets/gltf/NormalTangentTest/glTF");
    for entry in std::fs::read_dir(src).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
    }
    let file = dir.join("NormalTangentTest.gltf");
    let original: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    let cases = [
        (
            "/buffers/0/uri",
            "data:application/octet-stream;base64,AA!A",
            "buffer 0",
        ),
        ("/images/0/uri", "data:image/png;base64,AA!A", "'!' at character 24"),
        ("/images/0/uri", "data:image/webp;base64,AAAA", "media type image/webp"),
    ];
    for (pointer, uri, said) in cases {
        let mut json = original.clone();
        *json.pointer_mut(pointer).unwrap() = serde_json::json!(uri);
        std::fs::write(&file, serde_json::to_vec(&json).unwrap()).unwrap();
        let out = dir.join("out");
        let output = relief(&["import", file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{uri}:\n{stderr}");
        assert!(stderr.contains(said), "{uri} names {said}:\n{stderr}");
    }
}
