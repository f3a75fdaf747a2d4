//! `relief tangents` through its library entry point (`surface::tangents_csv`) and the binary:
//! CSV header, lines, handedness, glTF input, errors.

use relief::surface::{BUILTIN_NAMES, TANGENTS_CSV_HEADER as CSV_HEADER, TangentMethod, tangents_csv};

/// Runs the subcommand and parses the CSV: returns the rows as numbers.
fn check(mesh: &str, method: Option<TangentMethod>) -> Vec<Vec<f32>> {
    let (csv, summary) = tangents_csv(mesh, method).unwrap_or_else(|e| panic!("{e}"));
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    assert_eq!(CSV_HEADER, "px,py,pz,nx,ny,nz,u,v,tx,ty,tz,tw");
    let rows: Vec<Vec<f32>> = lines
        .map(|l| {
            l.split(',')
                .map(|f| f.parse::<f32>().unwrap_or_else(|e| panic!("{l}: {e}")))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), summary.vertices);
    assert!(rows.iter().all(|r| r.len() == 12 && (r[11] == 1.0 || r[11] == -1.0)));
    rows
}

#[test]
fn quad_writes_four_vertices_with_w_plus_one() {
    for method in [None, Some(TangentMethod::Lengyel), Some(TangentMethod::MikkTSpace)] {
        let rows = check("quad", method);
        assert_eq!(rows.len(), 4);
        assert!(rows.iter().all(|r| r[8..] == [1.0, 0.0, 0.0, 1.0]), "{rows:?}");
    }
}

#[test]
fn quad_mirrored_has_some_w_minus_one() {
    let rows = check("quad_mirrored", Some(TangentMethod::Lengyel));
    assert_eq!(rows.len(), 6 + 2, "two split vertices");
    assert_eq!(rows.iter().filter(|r| r[11] == -1.0).count(), 4);
}

#[test]
fn gltf_file_works_and_output_file_is_written() {
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/assets/gltf/NormalTangentMirrorTest/glTF/NormalTangentMirrorTest.gltf"
    );
    let rows = check(model, None);
    assert_eq!(rows.len(), 2770, "supplied tangents kept, no split");
    assert!(rows.iter().any(|r| r[11] == -1.0));
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("tangents_quad.csv");
    let _ = std::fs::remove_file(&out);
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["tangents", "quad", "-o", out.to_str().unwrap()])
        .output()
        .expect("relief runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let written = std::fs::read_to_string(&out).unwrap();
    assert_eq!(written.lines().count(), 5);
}

#[test]
fn unknown_mesh_lists_the_builtin_names() {
    let err = tangents_csv("teapot", None).unwrap_err();
    assert!(err.contains("teapot"), "{err}");
    for name in BUILTIN_NAMES {
        assert!(err.contains(name), "{err}");
    }
    let err = tangents_csv("missing.gltf", None).unwrap_err();
    assert!(err.contains("missing.gltf"), "{err}");
}
