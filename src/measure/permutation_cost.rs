//! The cost of permutations (`relief permutation-cost`): GPU frame time of each material's
//! minimal module against the uber shader (`templates/uber.wgsl`) switched, through its
//! uniforms, to the same technique.

use std::fmt::Write as _;
use std::path::PathBuf;

use glam::{Mat4, Vec3};

use crate::Compiled;
use crate::emit::{Layout, UniformBlock};
use crate::material::{Channel, DebugOutput, GreenAxis, NormalFormat, NormalSpace};
use crate::plan::{HeightRead, NormalSource, ParamValue, Plan, TextureRole, UvSearch};
use crate::render::{
    self, Binding, DrawSpec, Gpu, GpuImage, Light, PreparedDraw, Projection, TargetFormat,
    VERTEX_ATTRIBUTES_WITH_TANGENT, VERTEX_STRIDE, View,
};
use crate::surface::texture::Texture;

/// The uber module and its reflected layout, validated like every module.
pub struct Uber {
    /// The validated uber module.
    pub module: naga::Module,
    /// Its interface, reflected like every module's.
    pub layout: Layout,
}

impl Uber {
    /// Composes and validates `templates/uber.wgsl` and reflects its layout.
    pub fn new() -> Result<Uber, String> {
        let (module, _) = crate::scene::size::uber().map_err(|e| e.to_string())?;
        let layout = crate::emit::reflect(&module);
        Ok(Uber { module, layout })
    }

    fn block(&self, name: &str) -> Result<&UniformBlock, String> {
        self.layout
            .uniforms
            .iter()
            .find(|u| u.variable == name)
            .ok_or_else(|| format!("the uber shader has no `{name}` uniform"))
    }

    /// The uber shader's bind groups for `compiled`'s technique: its switches set from the
    /// plan, its runtime values from the plan's params, the material's images in the roles
    /// they serve and a 1x1 placeholder in every role the material does not use.
    pub fn bind_groups(
        &self,
        compiled: &Compiled,
        textures: &[Texture],
        model: Mat4,
        view: &View,
    ) -> Result<Vec<Vec<Binding>>, String> {
        let plan = &compiled.plan;
        let frame = self.block("frame")?;
        let mut frame_bytes = vec![0u8; frame.size as usize];
        let aspect = view.width as f32 / view.height.max(1) as f32;
        frame.write(
            &mut frame_bytes,
            "view_proj",
            &view.camera.view_proj(aspect).to_cols_array(),
        )?;
        frame.write(
            &mut frame_bytes,
            "camera_position",
            &view.camera.eye.extend(1.0).to_array(),
        )?;
        let lights = plan.key.lights.min(view.lights.len() as u32);
        frame.write(&mut frame_bytes, "light_count", &[f32::from_bits(lights)])?;
        frame.write(
            &mut frame_bytes,
            "reflections",
            &[f32::from_bits(u32::from(plan.key.reflections))],
        )?;
        for (i, light) in view.lights.iter().take(lights as usize).enumerate() {
            frame.write(
                &mut frame_bytes,
                &format!("lights[{i}].position"),
                &light.position.to_array(),
            )?;
            frame.write(
                &mut frame_bytes,
                &format!("lights[{i}].color"),
                &light.color.extend(1.0).to_array(),
            )?;
        }
        let environment = view
            .environment
            .clone()
            .unwrap_or_else(|| GpuImage::rgba8(1, 1, vec![0; 24]));

        let material = self.block("material")?;
        let mut material_bytes = vec![0u8; material.size as usize];
        for param in &plan.params {
            let values: &[f32] = match &param.value {
                ParamValue::F32(v) => std::slice::from_ref(v),
                ParamValue::Vec4(v) => v,
            };
            material.write(&mut material_bytes, param.name.name(), values)?;
        }
        for (name, value) in switches(plan)? {
            material.write(&mut material_bytes, name, &[f32::from_bits(value)])?;
        }
        if textures.len() != plan.textures.len() {
            return Err(format!(
                "{} textures given for {} slots",
                textures.len(),
                plan.textures.len()
            ));
        }
        let image_for = |role: TextureRole| {
            plan.textures
                .iter()
                .zip(textures)
                .find(|(slot, _)| slot.roles.contains(&role))
                .map_or_else(
                    || GpuImage::rgba8(1, 1, vec![128, 128, 255, 255]),
                    |(slot, t)| render::material::slot_image(t, slot, &plan.key, view.sampling),
                )
        };
        let roles = [
            (2, TextureRole::Albedo),
            (3, TextureRole::Height),
            (4, TextureRole::Normal),
            (5, TextureRole::Offset),
        ];
        let mut material_group = vec![
            Binding::Uniform {
                binding: 0,
                bytes: material_bytes,
            },
            Binding::Sampler { binding: 1 },
        ];
        material_group.extend(roles.map(|(binding, role)| Binding::Texture {
            binding,
            image: image_for(role),
            cube: false,
        }));
        Ok(vec![
            vec![
                Binding::Uniform {
                    binding: 0,
                    bytes: frame_bytes,
                },
                Binding::Texture {
                    binding: 1,
                    image: environment,
                    cube: true,
                },
                Binding::Sampler { binding: 2 },
            ],
            vec![Binding::Uniform {
                binding: 0,
                bytes: render::material::object_bytes(model),
            }],
            material_group,
        ])
    }
}

/// The uber shader's `MaterialParams` switches (u32 fields) for a plan: the constants at the
/// top of `templates/uber.wgsl`.
fn switches(plan: &Plan) -> Result<Vec<(&'static str, u32)>, String> {
    if plan.key.graph.is_some() {
        return Err(format!(
            "the uber shader has no material graph ({}); cost it with its own module only",
            plan.key
        ));
    }
    if plan.key.shadows.is_some() || plan.key.depth_offset || plan.key.silhouette.is_some() {
        return Err(format!(
            "the uber shader has no shadows, depth offset or clipping ({}); `cargo run --example extras` costs them",
            plan.key
        ));
    }
    if plan.key.tone_map.is_some() {
        return Err(format!(
            "the uber shader has no tone map ({}); cost the material without `tone_map`",
            plan.key
        ));
    }
    let (uv_search, min, max, refine) = match plan.key.uv_search {
        UvSearch::ConeStep { .. } | UvSearch::MaxMip { .. } => {
            return Err(format!(
                "the uber shader has no search that reads acceleration data ({}); cost it with its own module only",
                plan.key
            ));
        }
        UvSearch::None => (0, 0, 0, 0),
        UvSearch::Parallax => (1, 0, 0, 0),
        UvSearch::ParallaxLimited => (2, 0, 0, 0),
        UvSearch::Steep { min, max } => (3, min, max, 0),
        UvSearch::Occlusion { min, max } => (4, min, max, 0),
        UvSearch::Relief { min, max, refine_steps } => (5, min, max, refine_steps),
    };
    let (normal_source, space, rg, green_down) = match plan.key.normal {
        NormalSource::Geometric => (0, 0, 0, 0),
        NormalSource::Offset { .. } => (1, 0, 0, 0),
        NormalSource::Height => (2, 0, 0, 0),
        NormalSource::Graph => unreachable!("refused above: the uber shader has no graph"),
        NormalSource::Map {
            space, format, green, ..
        } => (
            3,
            match space {
                NormalSpace::Tangent => 0,
                NormalSpace::Object => 1,
                NormalSpace::World => 2,
            },
            u32::from(format == NormalFormat::Rg),
            u32::from(green == GreenAxis::Down),
        ),
    };
    let (from_texture, channel, depth) = match plan.key.height {
        Some(HeightRead::Texture { channel, depth, .. }) => (
            1,
            match channel {
                Channel::R => 0,
                Channel::G => 1,
                Channel::B => 2,
                Channel::A => 3,
            },
            u32::from(depth),
        ),
        _ => (0, 0, 0),
    };
    let debug = match plan.key.debug {
        None => 0,
        Some(DebugOutput::Uv) => 1,
        Some(DebugOutput::Normal) => 2,
        Some(DebugOutput::Samples) => 3,
    };
    Ok(vec![
        ("uv_search", uv_search),
        ("min_samples", min),
        ("max_samples", max),
        ("refine_steps", refine),
        ("normal_source", normal_source),
        ("normal_space", space),
        ("normal_rg", rg),
        ("green_down", green_down),
        ("height_from_texture", from_texture),
        ("height_channel", channel),
        ("height_depth", depth),
        ("albedo_texture", u32::from(plan.key.albedo.is_some())),
        ("debug", debug),
    ])
}

/// The measurement view: the built-in quad filling a square target, seen 30 degrees off its
/// normal (so the uv searches march more than their minimum), one directional light.
pub fn cost_view(size: u32) -> View {
    let tilt = 30.0f32;
    // Orthographic: a 2x2 quad tilted by `tilt` spans 2 cos(tilt) vertically; a view volume
    // that high (and as wide) shows only quad, every pixel shaded.
    let camera = render::Camera::tilted(
        tilt,
        3.0,
        Projection::Orthographic {
            height: 2.0 * tilt.to_radians().cos(),
        },
    );
    let light = Light::directional(Vec3::from_array(crate::render::figure::DEFAULT_LIGHT), Vec3::ONE);
    View::new(camera, vec![light], size, size, TargetFormat::Rgba8)
}

/// A uber draw's spec over the built-in quad (tangents in the vertex buffer, as uber reads them).
pub fn uber_spec<'a>(
    uber: &'a Uber,
    vertices: &'a [u8],
    indices: &'a [u32],
    bind_groups: Vec<Vec<Binding>>,
    view: &View,
) -> DrawSpec<'a> {
    DrawSpec {
        module: &uber.module,
        vertex_entry: &uber.layout.vertex_entry,
        fragment_entry: &uber.layout.fragment_entry,
        vertex_attributes: &VERTEX_ATTRIBUTES_WITH_TANGENT,
        vertex_stride: VERTEX_STRIDE,
        vertices,
        indices,
        bind_groups,
        format: view.format,
        width: view.width,
        height: view.height,
        clear: view.clear,
        cull_back: true,
        max_anisotropy: 1,
    }
}

/// Times every material of `files` (minimal module, then the uber shader switched to it, back
/// to back) over `frames` frames at `size` x `size`, and returns the markdown table.
/// `progress` hears each material's index and name before it is timed.
pub fn permutation_cost_table(
    gpu: &Gpu,
    files: &[PathBuf],
    frames: u32,
    size: u32,
    mut progress: impl FnMut(usize, &str),
) -> Result<String, String> {
    let uber = Uber::new()?;
    let view = cost_view(size);
    let quad = crate::surface::builtin("quad").expect("the built-in quad");
    let (vertices, indices) = render::material::vertex_bytes(&quad, true).map_err(|e| e.to_string())?;
    let needs = crate::SceneNeeds {
        lights: 1,
        reflections: false,
    };
    let mut table = format!(
        "Adapter: {} ({:?}). {}x{} target, the built-in quad filling it at 30 degrees, one light, \
         median of {} frames; minimal and uber timed back to back per material.\n\n\
         | material | permutation key | minimal (ms) | uber (ms) | minimal / uber |\n|---|---|---:|---:|---:|\n",
        gpu.adapter_info.name, gpu.adapter_info.backend, size, size, frames
    );
    let mut ratios = Vec::new();
    for (i, path) in files.iter().enumerate() {
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        progress(i, name);
        let compiled = crate::compile_file(path, needs).map_err(|e| e.to_string())?;
        let textures = render::material::load_textures(&compiled).map_err(|e| e.to_string())?;
        let minimal =
            PreparedDraw::new(&compiled, &textures, &quad, Mat4::IDENTITY, &view, None).map_err(|e| e.to_string())?;
        let minimal_times =
            render::time_draws(gpu, &minimal.spec(&compiled, &view), frames).map_err(|e| e.to_string())?;
        let groups = uber.bind_groups(&compiled, &textures, Mat4::IDENTITY, &view)?;
        let uber_times = render::time_draws(gpu, &uber_spec(&uber, &vertices, &indices, groups, &view), frames)
            .map_err(|e| e.to_string())?;
        let (m, u) = (render::median(&minimal_times) / 1e6, render::median(&uber_times) / 1e6);
        ratios.push(m / u);
        let _ = writeln!(
            table,
            "| {name} | `{}` | {m:.3} | {u:.3} | {:.2} |",
            compiled.key(),
            m / u
        );
    }
    ratios.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (ratios.first(), ratios.last()) {
        let _ = writeln!(
            table,
            "\nminimal / uber ranges from {lo:.2} to {hi:.2} (median {:.2}).",
            render::median(&ratios)
        );
    }
    Ok(table)
}
