//! The pipelined, vectorised Lengyel generator against the two implementations before it, kept
//! verbatim in `tests/reference/lengyel_v1.rs` (the original) and
//! `tests/reference/lengyel_v2.rs` (the single-pass one): same indices, splits and degenerate
//! count, tangents within 1e-6, on every built-in, displaced grids (one large enough for the
//! parallel pipeline), the Khronos models and random hard-case meshes. On the same meshes the
//! vectorised per-triangle kernel is held bit for bit to the scalar per-triangle path
//! (`lengyel_scalar`), which decides every degenerate and handedness test the same way.

#[path = "reference/hard_mesh.rs"]
mod hard_mesh;
#[path = "reference/lengyel_v1.rs"]
mod reference;
#[path = "reference/lengyel_v2.rs"]
mod reference_v2;

use hard_mesh::{Rng, hard_mesh};

use std::path::PathBuf;

use relief::surface::tangent::lengyel_scalar;
use relief::surface::{
    BUILTIN_NAMES, Mesh, Pattern, TangentMethod, TangentOutput, builtin, displaced_grid, generate_tangents, load_gltf,
    procedural,
};

/// Asserts the fast and both reference Lengyel outputs agree; returns the largest tangent
/// difference.
fn compare(name: &str, mesh: &Mesh) -> f32 {
    let fast = generate_tangents(mesh, TangentMethod::Lengyel).unwrap_or_else(|e| panic!("{name}: {e}"));
    let v1 = compare_with(name, &fast, reference::lengyel(mesh));
    let v2 = compare_with(&format!("{name} (v2)"), &fast, reference_v2::lengyel(mesh));
    same_bits(name, &fast, &lengyel_scalar(mesh).unwrap());
    v1.max(v2)
}

/// The vectorised kernel's output is the scalar path's, bit for bit.
fn same_bits(name: &str, fast: &TangentOutput, scalar: &TangentOutput) {
    assert_eq!(
        fast.split_vertices, scalar.split_vertices,
        "{name}: split vertices (scalar path)"
    );
    assert_eq!(
        fast.degenerate_triangles, scalar.degenerate_triangles,
        "{name}: degenerate triangles (scalar path)"
    );
    assert!(
        fast.mesh.indices == scalar.mesh.indices,
        "{name}: indices (scalar path)"
    );
    let (a, b) = (
        fast.mesh.tangents.as_ref().unwrap(),
        scalar.mesh.tangents.as_ref().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{name}");
    for (v, (a, b)) in a.iter().zip(b).enumerate() {
        let bits = |t: &glam::Vec4| t.to_array().map(f32::to_bits);
        assert_eq!(bits(a), bits(b), "{name} vertex {v}: {a} vs {b} (scalar path)");
    }
}

fn compare_with(name: &str, fast: &TangentOutput, slow: TangentOutput) -> f32 {
    assert_eq!(fast.split_vertices, slow.split_vertices, "{name}: split vertices");
    assert_eq!(
        fast.degenerate_triangles, slow.degenerate_triangles,
        "{name}: degenerate triangles"
    );
    assert_eq!(fast.mesh.indices, slow.mesh.indices, "{name}: indices");
    assert_eq!(fast.mesh.positions, slow.mesh.positions, "{name}: positions");
    assert_eq!(fast.mesh.normals, slow.mesh.normals, "{name}: normals");
    assert_eq!(fast.mesh.uvs, slow.mesh.uvs, "{name}: uvs");
    let (a, b) = (fast.mesh.tangents.as_ref().unwrap(), slow.mesh.tangents.unwrap());
    assert_eq!(a.len(), b.len(), "{name}");
    let mut worst = 0.0f32;
    for (v, (a, b)) in a.iter().zip(&b).enumerate() {
        assert_eq!(a.w, b.w, "{name} vertex {v}: {a} vs {b}");
        let d = (a.truncate() - b.truncate()).abs().max_element();
        assert!(d <= 1e-6, "{name} vertex {v}: {a} vs {b}");
        worst = worst.max(d);
    }
    worst
}

#[test]
fn builtins_match_the_reference() {
    for name in BUILTIN_NAMES {
        compare(name, &builtin(name).unwrap());
    }
}

#[test]
fn displaced_grids_match_the_reference() {
    for pattern in [Pattern::Bricks, Pattern::Cobbles, Pattern::Tiles, Pattern::Bumps] {
        let field = procedural::heightfield(pattern, 64);
        for (n, scale) in [(1, 0.1), (17, 0.05), (64, 0.2), (64, 4.0)] {
            compare(
                &format!("{pattern:?} {n} x {scale}"),
                &displaced_grid(n, &field, scale, 0.0),
            );
        }
    }
}

/// 2 x 200^2 = 80,000 triangles: past `PARALLEL_MIN_TRIANGLES`, so the pipelined path runs
/// (where the machine has two threads), with mirrored uvs on one half so it splits vertices.
#[test]
fn large_grid_takes_the_parallel_path_and_matches_the_reference() {
    let field = procedural::heightfield(Pattern::Cobbles, 64);
    let mut mesh = displaced_grid(200, &field, 0.1, 0.0);
    for uv in mesh.uvs.iter_mut() {
        if uv.x > 0.5 {
            uv.x = 1.0 - uv.x;
        }
    }
    let out = generate_tangents(&mesh, TangentMethod::Lengyel).unwrap();
    assert!(out.split_vertices > 100, "splits {}", out.split_vertices);
    compare("mirrored 200 x 200 grid", &mesh);
}

#[test]
fn khronos_models_match_the_reference() {
    for model in ["NormalTangentTest", "NormalTangentMirrorTest"] {
        let path =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/assets/gltf/{model}/glTF/{model}.gltf"));
        for p in load_gltf(&path).unwrap() {
            compare(&p.name, &p.mesh);
        }
    }
}

#[test]
fn random_hard_case_meshes_match_the_reference() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut splits, mut degenerate) = (0, 0);
    for case in 0..2000 {
        let mesh = hard_mesh(&mut rng);
        compare(&format!("hard case {case}"), &mesh);
        let out = generate_tangents(&mesh, TangentMethod::Lengyel).unwrap();
        splits += out.split_vertices;
        degenerate += out.degenerate_triangles;
    }
    // The generator must actually exercise the split and degenerate paths.
    assert!(
        splits > 100 && degenerate > 100,
        "splits {splits}, degenerate {degenerate}"
    );
}
