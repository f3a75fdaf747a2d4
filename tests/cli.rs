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
