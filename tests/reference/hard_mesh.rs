//! Random small meshes full of the hard cases, shared by the tangent reference tests.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use relief::surface::Mesh;

/// A small deterministic generator (xorshift), so the hard cases are the same every run.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    pub fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn pick(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Few vertices shared by many triangles, with the hard cases mixed in: repeated and collinear
/// positions, identical and collinear uvs, mirrored uvs, normals in the face plane or opposite
/// to it, unused vertices, and scales from 1e-6 to 1e6.
pub fn hard_mesh(rng: &mut Rng) -> Mesh {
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
