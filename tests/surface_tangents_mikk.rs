//! relief's MikkTSpace port against `bevy_mikktspace` (through relief's previous wrapper, kept
//! verbatim in `tests/reference/mikktspace_bevy.rs`): the same indices, split vertices and
//! degenerate count, and tangents within 1e-5, on the Khronos models,
//! displaced grids, the built-ins, grids full of hard cases and random hard-case meshes.
//!
//! The port itself is called (`mikktspace_port`), so a case it hands over to bevy cannot pass by
//! running bevy twice; the tests also require the port to take the meshes named above.

#[path = "reference/hard_mesh.rs"]
mod hard_mesh;
#[path = "reference/mikktspace_bevy.rs"]
mod reference;

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use hard_mesh::{Rng, hard_mesh};
use relief::surface::tangent::mikktspace_port;
use relief::surface::{
    BUILTIN_NAMES, Mesh, Pattern, TangentMethod, builtin, displaced_grid, generate_tangents, grid, load_gltf,
    procedural,
};

/// Whether the port took the mesh; panics where it did and differs from the reference. The
/// default generator (`generate_tangents`) must give the reference result either way.
fn compare(name: &str, mesh: &Mesh) -> bool {
    let slow = reference::mikktspace(mesh);
    let default = generate_tangents(mesh, TangentMethod::MikkTSpace).unwrap_or_else(|e| panic!("{name}: {e}"));
    same(&format!("{name} (default)"), &default, &slow);
    match mikktspace_port(mesh).unwrap_or_else(|e| panic!("{name}: {e}")) {
        Some(fast) => {
            same(name, &fast, &slow);
            true
        }
        None => false,
    }
}

fn same(name: &str, fast: &relief::surface::TangentOutput, slow: &relief::surface::TangentOutput) {
    assert_eq!(fast.split_vertices, slow.split_vertices, "{name}: split vertices");
    assert_eq!(
        fast.degenerate_triangles, slow.degenerate_triangles,
        "{name}: degenerate triangles"
    );
    assert_eq!(fast.mesh.indices, slow.mesh.indices, "{name}: indices");
    assert_eq!(fast.mesh.positions, slow.mesh.positions, "{name}: positions");
    assert_eq!(fast.mesh.normals, slow.mesh.normals, "{name}: normals");
    assert_eq!(fast.mesh.uvs, slow.mesh.uvs, "{name}: uvs");
    let (a, b) = (
        fast.mesh.tangents.as_ref().unwrap(),
        slow.mesh.tangents.as_ref().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{name}");
    for (v, (a, b)) in a.iter().zip(b).enumerate() {
        assert_eq!(a.w, b.w, "{name} vertex {v}: {a} vs {b}");
        let d = (a.truncate() - b.truncate()).abs().max_element();
        assert!(d <= 1e-5, "{name} vertex {v}: {a} vs {b}");
    }
}

#[test]
fn khronos_models_match_bevy_mikktspace() {
    for model in ["NormalTangentTest", "NormalTangentMirrorTest"] {
        let path =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/assets/gltf/{model}/glTF/{model}.gltf"));
        for p in load_gltf(&path).unwrap() {
            let mut mesh = p.mesh;
            mesh.tangents = None;
            assert!(compare(&p.name, &mesh), "{}: the port handed it over", p.name);
        }
    }
}

#[test]
fn displaced_grids_and_builtins_match_bevy_mikktspace() {
    for pattern in [Pattern::Bricks, Pattern::Cobbles, Pattern::Tiles, Pattern::Bumps] {
        let field = procedural::heightfield(pattern, 64);
        for (n, scale) in [(1, 0.1), (17, 0.05), (64, 0.2), (64, 4.0), (150, 0.05)] {
            let name = format!("{pattern:?} {n} x {scale}");
            assert!(
                compare(&name, &displaced_grid(n, &field, scale, 0.0)),
                "{name}: handed over"
            );
        }
    }
    for name in BUILTIN_NAMES {
        assert!(compare(name, &builtin(name).unwrap()), "{name}: handed over");
    }
}

/// A displaced grid with hard cases planted: mirrored uv islands, vertices duplicated with
/// identical attributes (MikkTSpace welds them) or with a different uv (a seam), collapsed
/// triangles (two corners at one position), triangles with zero uv area or identical uvs,
/// normals flipped or in the face plane, and scales from 2^-20 to 2^20.
fn hard_grid(rng: &mut Rng) -> Mesh {
    let n = 4 + rng.pick(20) as u32;
    let field = procedural::heightfield(Pattern::Bumps, 32);
    let mut mesh = if rng.pick(2) == 0 {
        displaced_grid(n, &field, 0.3, 0.0)
    } else {
        grid(n)
    };
    let scale = [2f32.powi(-20), 1.0, 2f32.powi(20)][rng.pick(3)];
    for p in mesh.positions.iter_mut() {
        *p *= scale;
    }
    let vertices = mesh.positions.len();
    for _ in 0..rng.pick(2 * n as usize) {
        let v = rng.pick(vertices);
        match rng.pick(7) {
            0 => mesh.uvs[v].x = 1.0 - mesh.uvs[v].x,
            1 => mesh.normals[v] = -mesh.normals[v],
            2 => mesh.normals[v] = Vec3::X,
            3 => {
                // A duplicate with identical attributes, used by one corner of v.
                mesh.positions.push(mesh.positions[v]);
                mesh.normals.push(mesh.normals[v]);
                mesh.uvs.push(mesh.uvs[v]);
                if let Some(k) = mesh.indices.iter().position(|&i| i as usize == v) {
                    mesh.indices[k] = (mesh.positions.len() - 1) as u32;
                }
            }
            4 => {
                // A uv seam: the duplicate's uv differs.
                mesh.positions.push(mesh.positions[v]);
                mesh.normals.push(mesh.normals[v]);
                mesh.uvs.push(mesh.uvs[v] + Vec2::new(0.5, 0.0));
                if let Some(k) = mesh.indices.iter().rposition(|&i| i as usize == v) {
                    mesh.indices[k] = (mesh.positions.len() - 1) as u32;
                }
            }
            5 => {
                // Collapse a triangle's corner onto another's position.
                let t = rng.pick(mesh.indices.len() / 3);
                let (a, b) = (mesh.indices[3 * t] as usize, mesh.indices[3 * t + 1] as usize);
                mesh.positions[b] = mesh.positions[a];
            }
            _ => {
                // Zero uv area: a triangle's uvs made collinear or equal.
                let t = rng.pick(mesh.indices.len() / 3);
                let (a, b) = (mesh.indices[3 * t] as usize, mesh.indices[3 * t + 1] as usize);
                mesh.uvs[b] = mesh.uvs[a];
            }
        }
    }
    mesh
}

#[test]
fn hard_case_grids_match_bevy_mikktspace() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut taken, mut splits, mut degenerate) = (0, 0, 0);
    let cases = 400;
    for case in 0..cases {
        let mesh = hard_grid(&mut rng);
        if compare(&format!("hard grid {case}"), &mesh) {
            taken += 1;
        }
        let out = generate_tangents(&mesh, TangentMethod::MikkTSpace).unwrap();
        splits += out.split_vertices;
        degenerate += out.degenerate_triangles;
    }
    // The planted cases must be exercised, and (being manifold) taken by the port.
    assert!(
        splits > 100 && degenerate > 100,
        "splits {splits}, degenerate {degenerate}"
    );
    eprintln!("hard grids: the port took {taken} of {cases}; {splits} splits, {degenerate} degenerate");
    assert!(taken >= cases * 9 / 10, "the port took only {taken} of {cases}");
}

/// Few vertices shared by many triangles: most have edges in three or more triangles, which the
/// port hands over; those it takes must match.
#[test]
fn random_hard_case_meshes_match_bevy_mikktspace() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut taken = 0;
    for case in 0..2000 {
        if compare(&format!("hard case {case}"), &hard_mesh(&mut rng)) {
            taken += 1;
        }
    }
    eprintln!("random hard cases: the port took {taken} of 2000");
    assert!(taken >= 100, "the port took only {taken} of 2000");
}

/// Closed fans around one vertex with random uvs, some ring uvs on the centre's: triangles of
/// both orientations and group-with-anything triangles (no uv area) meet at one welded vertex,
/// where MikkTSpace's result depends on the order its depth-first walk reaches them.
#[test]
fn fans_with_mixed_orientations_match_bevy_mikktspace() {
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    let mut taken = 0;
    let cases = 3000;
    for case in 0..cases {
        let k = 3 + rng.pick(7);
        let mut positions = vec![Vec3::new(0.0, 0.0, 0.2 * rng.unit())];
        let mut uvs = vec![Vec2::new(rng.unit(), rng.unit())];
        for i in 0..k {
            let a = std::f32::consts::TAU * (i as f32 + 0.3 * rng.unit()) / k as f32;
            positions.push(Vec3::new(a.cos(), a.sin(), 0.3 * (rng.unit() - 0.5)));
            uvs.push(if rng.pick(4) == 0 {
                uvs[0]
            } else {
                Vec2::new(rng.unit(), rng.unit())
            });
        }
        let normals = vec![Vec3::Z; k + 1];
        let indices = (0..k)
            .flat_map(|i| [0, 1 + i as u32, 1 + ((i + 1) % k) as u32])
            .collect();
        let mesh = Mesh {
            positions,
            normals,
            uvs,
            tangents: None,
            indices,
        };
        if compare(&format!("fan {case}"), &mesh) {
            taken += 1;
        }
    }
    assert_eq!(taken, cases, "closed fans are manifold: the port must take them all");
}
