//! The single-pass Lengyel generator against the original implementation (kept verbatim in
//! `tests/reference/lengyel_v1.rs`): same indices, splits and degenerate count, tangents within
//! 1e-6, on every built-in, displaced grids, the Khronos models and random hard-case meshes.

#[path = "reference/lengyel_v1.rs"]
mod reference;

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use relief::surface::{
    BUILTIN_NAMES, Mesh, Pattern, TangentMethod, builtin, displaced_grid, generate_tangents, load_gltf, procedural,
};

/// Asserts the fast and reference Lengyel outputs agree; returns the largest tangent difference.
fn compare(name: &str, mesh: &Mesh) -> f32 {
    let fast = generate_tangents(mesh, TangentMethod::Lengyel).unwrap_or_else(|e| panic!("{name}: {e}"));
    let slow = reference::lengyel(mesh);
    assert_eq!(fast.split_vertices, slow.split_vertices, "{name}: split vertices");
    assert_eq!(
        fast.degenerate_triangles, slow.degenerate_triangles,
        "{name}: degenerate triangles"
    );
    assert_eq!(fast.mesh.indices, slow.mesh.indices, "{name}: indices");
    assert_eq!(fast.mesh.positions, slow.mesh.positions, "{name}: positions");
    assert_eq!(fast.mesh.normals, slow.mesh.normals, "{name}: normals");
    assert_eq!(fast.mesh.uvs, slow.mesh.uvs, "{name}: uvs");
    let (a, b) = (fast.mesh.tangents.unwrap(), slow.mesh.tangents.unwrap());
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

/// A small deterministic generator (xorshift), so the hard cases are the same every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn pick(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Few vertices shared by many triangles, with the hard cases mixed in: repeated and collinear
/// positions, identical and collinear uvs, mirrored uvs, normals in the face plane or opposite
/// to it, unused vertices, and scales from 1e-6 to 1e6.
fn hard_mesh(rng: &mut Rng) -> Mesh {
    let n = 3 + rng.pick(12);
    let scale = [1e-6f32, 1.0, 1e6][rng.pick(3)];
    let mut positions: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(rng.unit(), rng.unit(), rng.unit() * 0.3) * scale)
        .collect();
    let mut uvs: Vec<Vec2> = (0..n).map(|_| Vec2::new(rng.unit(), rng.unit())).collect();
    let mut normals: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, 1.0).normalize())
        .collect();
    for v in 0..n {
        match rng.pick(8) {
            0 => positions[v] = positions[rng.pick(n)],
            1 => uvs[v] = uvs[rng.pick(n)],
            2 => uvs[v].x = 1.0 - uvs[v].x,
            3 => normals[v] = Vec3::X,
            4 => normals[v] = -normals[v],
            5 => positions[v] = (positions[0] + positions[1 % n]) * 0.5,
            _ => {}
        }
    }
    let triangles = 1 + rng.pick(3 * n);
    let indices = (0..3 * triangles)
        .map(|_| rng.pick(n.saturating_sub(1).max(1)) as u32)
        .collect();
    Mesh {
        positions,
        normals,
        uvs,
        tangents: None,
        indices,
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
