//! Tangent- against world-space lighting (`relief lighting-cost`): GPU frame time for 1 to 16
//! lights, the measurement behind `plan::AUTO_TANGENT_SPACE_MAX_LIGHTS`.

use std::fmt::Write as _;

use glam::{Mat4, Vec3};

use crate::material::{MAX_LIGHTS, MAX_TANGENT_SPACE_LIGHTS};
use crate::render::{self, Camera, Gpu, Light, PreparedDraw, Projection, TargetFormat, View, material::load_textures};

/// How hard `relief lighting-cost` looks.
#[derive(Clone, Copy, Debug)]
pub struct LightingCostConfig {
    /// Frames timed per configuration (the median is reported).
    pub frames: u32,
    /// Edge of the square target, in pixels.
    pub size: u32,
    /// Grid resolution of the lit surface (2 n^2 triangles).
    pub grid: u32,
}

const MATERIAL: &str = r#"(
    mode: NormalMap,
    textures: {
        "bricks": Procedural(pattern: Bricks, output: Albedo),
        "normals": Procedural(pattern: Bricks, output: Normal),
    },
    albedo: "bricks",
    normal_map: (texture: "normals"),
    lighting: (space: SPACE),
)"#;

/// Median GPU time in milliseconds of the normal-mapped grid lit by `lights` point lights.
fn median_ms(gpu: &render::Gpu, space: &str, lights: u32, config: &LightingCostConfig) -> Result<f64, String> {
    let source = MATERIAL.replace("SPACE", space);
    let needs = crate::SceneNeeds {
        lights,
        reflections: false,
    };
    let compiled = crate::compile_str(&source, "lighting-cost.ron", std::path::Path::new("."), needs)
        .map_err(|e| e.to_string())?;
    let lights: Vec<Light> = (0..lights)
        .map(|i| {
            let angle = i as f32 * std::f32::consts::TAU / lights as f32;
            Light::point(
                Vec3::new(angle.cos() * 1.5, angle.sin() * 1.5, 1.0),
                Vec3::splat(1.0 / lights as f32),
            )
        })
        .collect();
    let view = View::new(
        Camera::tilted(0.0, 3.0, Projection::Orthographic { height: 2.0 }),
        lights,
        config.size,
        config.size,
        TargetFormat::Rgba8,
    );
    let textures = load_textures(&compiled).map_err(|e| e.to_string())?;
    let mesh = crate::surface::mesh::grid(config.grid);
    let draw =
        PreparedDraw::new(&compiled, &textures, &mesh, Mat4::IDENTITY, &view, None).map_err(|e| e.to_string())?;
    let times = render::time_draws(gpu, &draw.spec(&compiled, &view), config.frames).map_err(|e| e.to_string())?;
    Ok(render::median(&times) / 1e6)
}

/// Times both lighting spaces for every light count, back to back so that machine noise hits
/// them alike, and returns the markdown table. `progress` hears each light count first.
pub fn lighting_cost_table(
    gpu: &Gpu,
    config: &LightingCostConfig,
    mut progress: impl FnMut(u32),
) -> Result<String, String> {
    let mut table = format!(
        "Adapter: {} ({:?}). {}x{} target, grid of {} triangles, median of {} frames.\n\n\
         | lights | tangent space (ms) | world space (ms) | tangent / world |\n|---:|---:|---:|---:|\n",
        gpu.adapter_info.name,
        gpu.adapter_info.backend,
        config.size,
        config.size,
        2 * config.grid * config.grid,
        config.frames
    );
    for lights in 1..=MAX_LIGHTS {
        progress(lights);
        let world = median_ms(gpu, "World", lights, config)?;
        if lights <= MAX_TANGENT_SPACE_LIGHTS {
            let tangent = median_ms(gpu, "Tangent", lights, config)?;
            let _ = writeln!(
                table,
                "| {lights} | {tangent:.3} | {world:.3} | {:.3} |",
                tangent / world
            );
        } else {
            let _ = writeln!(table, "| {lights} | (no room for {lights} varyings) | {world:.3} | |");
        }
    }
    Ok(table)
}
