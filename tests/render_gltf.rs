//! Real assets: Khronos' NormalTangentTest (tangents generated, MikkTSpace) and
//! NormalTangentMirrorTest (tangents supplied), drawn with their own base-colour and normal
//! textures; every normal-mapped cell must shade like the real-geometry cell of its row.
//!
//! Layout (read from the meshes; see tests/assets/gltf/*/README.md): cells are 0.30 wide on a
//! 0.32 pitch, five rows at y = -0.8, -0.4, 0, 0.4, 0.8. Each group starts with a cell of real
//! hemisphere geometry (NormalTangentTest: groups at x = -0.96, -0.16, 0.64, two cells each;
//! the mirror test: groups at x = -1.275 and 0.3, four cells each); the other cells of a group
//! are flat quads whose normal map draws the same hemisphere.

use std::path::Path;

use glam::Vec3;
use relief::material::LightingSpace;
use relief::plan::TextureRole;
use relief::render::{self, Camera, Light, PreparedDraw, Projection, TargetFormat, View};
use relief::surface::{ensure_tangents, load_gltf};
use relief::{SceneNeeds, compile_str};

mod gltf_cells;

use gltf_cells::{CENTRE, HEIGHT, ROWS, VIEW_HEIGHT, WIDTH, cell_centres, row_worst};

/// The model's base colour and normal map bound in place of the placeholders; the normal
/// map is glTF's (tangent space, green up), which is ARCHITECTURE.md's convention as is.
const MATERIAL: &str = r#"(
    mode: NormalMap,
    textures: {
        "base_color": Procedural(pattern: Tiles, output: Albedo),
        "normals": Procedural(pattern: Tiles, output: Normal),
    },
    albedo: "base_color",
    normal_map: (texture: "normals"),
    lighting: (specular: 0.0),
)"#;

/// Max over rows and normal-mapped cells of the largest quadrant difference to the real cell.
fn check_model(dir: &str, file: &str, groups: &[(f32, usize)]) -> f32 {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/gltf")
        .join(dir)
        .join("glTF")
        .join(file);
    let primitives = load_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(primitives.len(), 1, "{file}: one primitive expected");
    let primitive = &primitives[0];
    let supplied = primitive.mesh.tangents.is_some();
    // Supplied tangents are kept; missing ones are generated with MikkTSpace.
    let mesh = ensure_tangents(primitive.mesh.clone(), None)
        .unwrap_or_else(|e| panic!("{e}"))
        .mesh;
    let camera = Camera {
        eye: CENTRE + Vec3::Z * 4.0,
        target: CENTRE,
        up: Vec3::Y,
        projection: Projection::Orthographic { height: VIEW_HEIGHT },
    };
    let textures_for = |compiled: &relief::Compiled| -> Vec<relief::surface::Texture> {
        compiled
            .plan
            .textures
            .iter()
            .map(|slot| match slot.roles[0] {
                TextureRole::Albedo => primitive.base_color.clone().expect("a base colour texture"),
                _ => primitive.normal_map.clone().expect("a normal map"),
            })
            .collect()
    };
    // Pass 1: world-space shading normals, to find each cell's hemisphere.
    let debug = MATERIAL
        .replace("specular: 0.0", "space: World")
        .replace("lighting:", "debug: Normal, lighting:");
    let compiled = compile_str(&debug, file, Path::new("."), SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"));
    let view = View::new(camera, vec![], WIDTH, HEIGHT, TargetFormat::Rgba32Float);
    // This module reads no material value, so naga compacts `MaterialParams` away and
    // `Compiled::material_params_bytes` has no block to fill: bind a dummy 16 bytes.
    let draw = PreparedDraw::new(
        &compiled,
        &textures_for(&compiled),
        &mesh,
        primitive.transform,
        &view,
        Some(vec![0; 16]),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let normals = render::render(gpu, &draw.spec(&compiled, &view)).unwrap_or_else(|e| panic!("{e}"));
    let centres = cell_centres(&normals, groups);
    let mut worst = 0.0f32;
    for space in [LightingSpace::Tangent, LightingSpace::World] {
        let text = MATERIAL.replace("specular: 0.0", &format!("specular: 0.0, space: {space:?}"));
        let compiled =
            compile_str(&text, file, Path::new("."), SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"));
        let textures = textures_for(&compiled);
        // Two raking lights from opposite quadrants: a flipped x or y moves the bright side.
        for toward in [Vec3::new(0.6, 0.5, 0.6), Vec3::new(-0.5, -0.6, 0.6)] {
            let view = View::new(
                camera,
                vec![Light::directional(toward, Vec3::ONE)],
                WIDTH,
                HEIGHT,
                TargetFormat::Rgba32Float,
            );
            let draw = PreparedDraw::new(&compiled, &textures, &mesh, primitive.transform, &view, None)
                .unwrap_or_else(|e| panic!("{e}"));
            let frame = render::render(gpu, &draw.spec(&compiled, &view)).unwrap_or_else(|e| panic!("{e}"));
            for (r, &row) in ROWS.iter().enumerate() {
                let mut line = format!(
                    "{file} ({}) {space:?} light {toward} row y={row:+.1}:",
                    if supplied { "supplied tangents" } else { "MikkTSpace" }
                );
                let row_max = row_worst(&frame, &centres, r, groups, 0.2, &mut line);
                line.push_str(&format!("; max {row_max:.3}"));
                eprintln!("{line}");
                worst = worst.max(row_max);
            }
        }
    }
    worst
}

/// A normal map reproduces the geometry's shading up to its 8-bit encoding, the bilinear
/// filter across the hemisphere's steep rim, and the tessellation of the real hemisphere
/// (interpolated vertex normals on 8 rings): a quadrant mean may differ by 0.05 of the full
/// range (measured max 0.030, NormalTangentTest; 0.022 for the mirror test). A flipped green channel or a wrong handedness swaps bright and dark quadrants under
/// these raking lights, a difference of ~0.3.
const TOLERANCE: f32 = 0.05;

#[test]
fn generated_tangents_shade_like_geometry() {
    let worst = check_model(
        "NormalTangentTest",
        "NormalTangentTest.gltf",
        &[(-0.96, 2), (-0.16, 2), (0.64, 2)],
    );
    assert!(
        worst <= TOLERANCE,
        "NormalTangentTest: a normal-mapped cell differs from its row's geometry by {worst}"
    );
}

#[test]
fn supplied_tangents_shade_like_geometry() {
    let worst = check_model(
        "NormalTangentMirrorTest",
        "NormalTangentMirrorTest.gltf",
        &[(-1.275, 4), (0.3, 4)],
    );
    assert!(
        worst <= TOLERANCE,
        "NormalTangentMirrorTest: a normal-mapped cell differs from its row's geometry by {worst}"
    );
}
