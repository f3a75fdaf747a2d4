//! The pipelined, vectorised Lengyel generator against the two implementations before it, kept
//! verbatim in `tests/reference/lengyel_v1.rs` (the original) and
//! `tests/reference/lengyel_v2.rs` (the single-pass one): same indices, splits and degenerate
//! count, tangents within 1e-6, on every built-in, displaced grids (one large enough for the
//! parallel pipeline), the Khronos models and random hard-case meshes. On the same meshes the
//! f32 vectorised kernel is held to the all-f64 scalar per-triangle path (`lengyel_scalar`):
//! the same decisions (indices, splits, degenerate count, every w) and tangents within 5e-7
//! (3.7e-7 measured), half the references' 1e-6; and the parallel passes to the serial one
//! (1 to 7 threads, the same bits).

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
    BUILTIN_NAMES, Mesh, Pattern, TangentMethod, TangentOutput, builtin, displaced_grid, ensure_tangents,
    generate_tangents, load_gltf, procedural,
};

/// Asserts the fast and both reference Lengyel outputs agree; returns the largest tangent
/// difference.
fn compare(name: &str, mesh: &Mesh) -> f32 {
    let fast = generate_tangents(mesh, TangentMethod::Lengyel).unwrap_or_else(|e| panic!("{name}: {e}"));
    let v1 = compare_with(name, &fast, reference::lengyel(mesh));
    let v2 = compare_with(&format!("{name} (v2)"), &fast, reference_v2::lengyel(mesh));
    let f64_path = compare_with(&format!("{name} (all f64)"), &fast, lengyel_scalar(mesh).unwrap());
    assert!(f64_path <= 5e-7, "{name}: {f64_path:e} from the all-f64 path");
    v1.max(v2)
}

/// Two outputs are the same bits (one thread count against another).
fn same_bits(name: &str, fast: &TangentOutput, scalar: &TangentOutput) {
    assert_eq!(fast.split_vertices, scalar.split_vertices, "{name}: split vertices");
    assert_eq!(
        fast.degenerate_triangles, scalar.degenerate_triangles,
        "{name}: degenerate triangles"
    );
    assert!(fast.mesh.indices == scalar.mesh.indices, "{name}: indices");
    // The vertex arrays too: the copying call copies them piece by piece inside its pass.
    assert!(fast.mesh.positions == scalar.mesh.positions, "{name}: positions");
    assert!(fast.mesh.normals == scalar.mesh.normals, "{name}: normals");
    assert!(fast.mesh.uvs == scalar.mesh.uvs, "{name}: uvs");
    let (a, b) = (
        fast.mesh.tangents.as_ref().unwrap(),
        scalar.mesh.tangents.as_ref().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{name}");
    for (v, (a, b)) in a.iter().zip(b).enumerate() {
        let bits = |t: &glam::Vec4| t.to_array().map(f32::to_bits);
        assert_eq!(bits(a), bits(b), "{name} vertex {v}: {a} vs {b}");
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

/// A displaced 200 x 200 grid whose uvs are mirrored at u = 0.5, so it splits vertices.
fn mirrored_grid() -> Mesh {
    let field = procedural::heightfield(Pattern::Cobbles, 64);
    let mut mesh = displaced_grid(200, &field, 0.1, 0.0);
    for uv in mesh.uvs.iter_mut() {
        if uv.x > 0.5 {
            uv.x = 1.0 - uv.x;
        }
    }
    mesh
}

/// 2 x 200^2 = 80,000 triangles: past `PARALLEL_MIN_TRIANGLES`, so the pipelined path runs
/// (where the machine has two threads), with mirrored uvs on one half so it splits vertices.
#[test]
fn large_grid_takes_the_parallel_path_and_matches_the_reference() {
    let mesh = mirrored_grid();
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

/// Many random hard-case meshes joined into one of more than `PARALLEL_MIN_TRIANGLES`
/// triangles. In order, each chunk of triangles touches a narrow range of vertices (the banded
/// pass, with vertices shared by two chunks at their boundaries); shuffled, every block touches
/// vertices all over the mesh (the pipeline, whose scatter's vertex-range pieces interleave).
fn joined_hard_meshes(rng: &mut Rng, shuffle: bool) -> Mesh {
    let mut mesh = Mesh {
        positions: Vec::new(),
        normals: Vec::new(),
        uvs: Vec::new(),
        tangents: None,
        indices: Vec::new(),
    };
    while mesh.indices.len() < 3 * 40_000 {
        let part = hard_mesh(rng);
        let base = mesh.positions.len() as u32;
        mesh.indices.extend(part.indices.iter().map(|i| i + base));
        mesh.positions.extend(part.positions);
        mesh.normals.extend(part.normals);
        mesh.uvs.extend(part.uvs);
    }
    let mut triangles: Vec<[u32; 3]> = mesh.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    for k in (1..triangles.len()).rev().filter(|_| shuffle) {
        triangles.swap(k, rng.pick(k + 1));
    }
    mesh.indices = triangles.concat();
    mesh
}

/// The parallel path's result does not depend on the number of threads: 1 (the serial path),
/// 2, 3, 4 and 7 threads give the same bits, on the mirrored grid (in index order) and on the
/// joined hard cases in order and shuffled (both triangle passes); all match the references.
#[test]
fn any_thread_count_gives_the_same_bits() {
    let grid = mirrored_grid();
    let joined = joined_hard_meshes(&mut Rng(0x2545_f491_4f6c_dd1d), false);
    let shuffled = joined_hard_meshes(&mut Rng(0x2545_f491_4f6c_dd1d), true);
    for (name, mesh) in [
        ("mirrored 200 x 200 grid", &grid),
        ("joined hard cases", &joined),
        ("shuffled hard cases", &shuffled),
    ] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| generate_tangents(mesh, TangentMethod::Lengyel).unwrap())
        };
        let serial = run(1);
        assert!(
            serial.split_vertices > 100 && (name == "mirrored 200 x 200 grid" || serial.degenerate_triangles > 100),
            "{name}: splits {}, degenerate {}",
            serial.split_vertices,
            serial.degenerate_triangles
        );
        for threads in [2, 3, 4, 7] {
            same_bits(&format!("{name}, {threads} threads"), &run(threads), &serial);
        }
        // The owned call (which checks the vertices inside its pass) gives the same bits.
        let owned = ensure_tangents(mesh.clone(), Some(TangentMethod::Lengyel)).unwrap();
        same_bits(&format!("{name}, owned"), &owned, &serial);
    }
    compare("joined hard cases", &joined);
    compare("shuffled hard cases", &shuffled);
}

/// Both Lengyel calls check the vertices inside the pass, piece by piece as it finishes them,
/// instead of in a pass of their own: every bad vertex (in one chunk's range, in the ranges of
/// two, in none: unused) gives the error that `lengyel_scalar`'s up-front checks give, on 1
/// and 2 threads, through the banded pass (the grid in order) and the pipeline (shuffled).
#[test]
fn every_bad_vertex_is_found_in_the_pass() {
    let mut grid = mirrored_grid();
    // An unused vertex, after all others.
    grid.positions.push(glam::Vec3::ONE);
    grid.normals.push(glam::Vec3::Z);
    grid.uvs.push(glam::Vec2::ZERO);
    let shuffled = joined_hard_meshes(&mut Rng(0x2545_f491_4f6c_dd1d), true);
    let spoils: [fn(&mut Mesh, usize); 8] = [
        |m, v| m.positions[v].y = f32::NAN,
        |m, v| m.positions[v].x = f32::INFINITY,
        |m, v| m.positions[v].z = f32::NEG_INFINITY,
        |m, v| m.uvs[v].y = f32::NEG_INFINITY,
        |m, v| m.normals[v].z = f32::NAN,
        |m, v| m.normals[v].x = f32::NEG_INFINITY,
        |m, v| m.normals[v] = glam::Vec3::ZERO,
        // Zero, though not all its bits are.
        |m, v| m.normals[v] = glam::Vec3::splat(-0.0),
    ];
    for (name, mesh) in [("mirrored grid", &grid), ("shuffled hard cases", &shuffled)] {
        let n = mesh.positions.len();
        // 201 vertices a row: row 82 is about where the first chunk's range meets the second's.
        for v in [0, 201 * 81 + 7, 201 * 82 + 5, n / 2, n - 2, n - 1] {
            for (k, spoil) in spoils.iter().enumerate() {
                let mut bad = mesh.clone();
                spoil(&mut bad, v);
                let expected = lengyel_scalar(&bad).err();
                assert!(expected.is_some(), "{name}: vertex {v}, spoil {k}");
                for threads in [1, 2] {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    let copying = pool.install(|| generate_tangents(&bad, TangentMethod::Lengyel));
                    let owned = pool.install(|| ensure_tangents(bad.clone(), Some(TangentMethod::Lengyel)));
                    // (Not `unwrap_err`: it would print the whole output mesh.)
                    let at = format!("{name}: vertex {v}, spoil {k}, {threads} threads");
                    assert_eq!(copying.err(), expected, "{at}, copying");
                    assert_eq!(owned.err(), expected, "{at}, owned");
                }
            }
        }
    }
}

/// A banded mesh in which one chunk's index range covers all of the next chunk's (its last
/// triangle reaches a vertex near the end of that range), so that the chunk is in three groups
/// of shared vertices (with the chunk before it, with the next, and with the next two), the
/// case where its kept corners are indexed by group rather than filtered once per group: any
/// thread count gives the same bits, and the references agree.
#[test]
fn a_chunk_in_three_groups_gives_the_same_bits() {
    const CHUNK: usize = 32 * 1024; // `tangent::CHUNK_TRIANGLES`
    let field = procedural::heightfield(Pattern::Bumps, 64);
    // 400 x 400 cells: 800 triangles and 401 vertices a row, 320k triangles, 10 chunks.
    let mut mesh = displaced_grid(400, &field, 0.05, 0.0);
    let range = |mesh: &Mesh, c: usize| {
        let tris = &mesh.indices[3 * c * CHUNK..(3 * (c + 1) * CHUNK).min(mesh.indices.len())];
        (*tris.iter().min().unwrap(), *tris.iter().max().unwrap())
    };
    // Chunk 3's last corner moved to chunk 4's highest vertex, in the rows chunk 5 shares.
    let top = range(&mesh, 4).1;
    mesh.indices[3 * (4 * CHUNK - 1) + 2] = top;
    let ((lo3, hi3), (lo4, hi4), (lo5, _)) = (range(&mesh, 3), range(&mesh, 4), range(&mesh, 5));
    assert!(
        lo3 <= lo4 && hi4 <= hi3 && lo5 <= hi3,
        "chunk 3 {lo3}-{hi3}, 4 {lo4}-{hi4}, 5 from {lo5}"
    );
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| generate_tangents(&mesh, TangentMethod::Lengyel).unwrap())
    };
    let serial = run(1);
    for threads in [2, 3] {
        same_bits(&format!("three groups, {threads} threads"), &run(threads), &serial);
    }
    let owned = ensure_tangents(mesh.clone(), Some(TangentMethod::Lengyel)).unwrap();
    same_bits("three groups, owned", &owned, &serial);
    compare("three groups", &mesh);
}
