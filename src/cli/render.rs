//! `relief render` (one material to a PNG) and `relief compare` (the lecture's figure: one surface, eight techniques, two views).

use std::path::{Path, PathBuf};

use glam::Vec3;

use relief::Compiled;
use relief::render::figure::{self, compare_grid, framing_camera, render_image};
use relief::render::{self, Gpu, Light, TargetFormat, render_scene};
use relief::surface::load_mesh;

/// Arguments of `relief render`.
#[derive(Clone, Debug, clap::Args)]
pub struct RenderArgs {
    /// The material file (`.ron`). Default: the built-in relief-mapped bricks of
    /// `relief compare` (`materials/compare/relief.ron`), written to `relief.png`.
    pub material: Option<PathBuf>,
    /// Render a whole scene file instead (`scenes/*.ron`): every object with its own
    /// permutation, transform and values, the scene's lights, camera and environment.
    /// `--mesh`, `--view-angle` and `--light` come from the scene and cannot be given.
    #[arg(long, value_name = "SCENE.ron", conflicts_with_all = ["material", "mesh", "view_angle", "lights", "params"])]
    pub scene: Option<PathBuf>,
    /// A built-in mesh (quad, cube, sphere, torus, and their `_mirrored` variants) or a
    /// .gltf/.glb file (its primitives, with their node transforms, drawn with this material).
    #[arg(long, default_value = "quad")]
    pub mesh: String,
    /// Camera tilt from the mesh's +Z axis toward +Y, in degrees (0 = frontal, 90 = edge-on).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub view_angle: f32,
    /// A directional light: direction toward the light, optionally followed by its RGB
    /// radiance (default 1,1,1). Repeat for several lights. Default: one light from 0.8,0.35,0.45.
    #[arg(long = "light", value_name = "DIRX,DIRY,DIRZ[,R,G,B]", value_parser = parse_light, allow_negative_numbers = true)]
    pub lights: Vec<Light>,
    /// Sets a named parameter of the material's graph (a `Param` node), as a scene object's
    /// `params` does: `--param tint=0.2,0.4,0.9` (a colour) or `--param tile=4` (a scalar).
    /// A runtime value: the module is the same. Repeat for several.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parse_param, allow_negative_numbers = true)]
    pub params: Vec<(String, relief::graph::ParamDefault)>,
    /// Image size in pixels.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Output PNG (default: the material's or scene's file stem with `.png`, in the current folder).
    #[arg(short = 'o', long = "output", value_name = "OUT.png")]
    pub output: Option<PathBuf>,
    /// With `--scene`: an error budget in screen pixels (as `relief build --budget-px`), for
    /// this render's `--size`.
    #[arg(long, value_name = "PIXELS", allow_negative_numbers = true)]
    pub budget_px: Option<f32>,
}

/// Arguments of `relief compare`.
#[derive(Clone, Debug, clap::Args)]
pub struct CompareArgs {
    /// Materials, one column each, captioned with their file stems. Default: the built-in set
    /// (texture, normal, parallax, steep, parallax occlusion and relief mapping of one brick
    /// surface; `materials/compare/`).
    pub materials: Vec<PathBuf>,
    /// The two (or more) view angles, one row each, in degrees from the surface normal.
    #[arg(long, value_delimiter = ',', default_values_t = figure::COMPARE_VIEWS)]
    pub views: Vec<f32>,
    /// Directional light (see `relief render --light`); default 0.8,0.35,0.45.
    #[arg(long = "light", value_name = "DIRX,DIRY,DIRZ[,R,G,B]", value_parser = parse_light, allow_negative_numbers = true)]
    pub lights: Vec<Light>,
    /// Size of each cell in pixels (square).
    #[arg(long, default_value_t = 256)]
    pub cell: u32,
    /// Output PNG.
    #[arg(short = 'o', long = "output", value_name = "GRID.png", default_value = "compare.png")]
    pub output: PathBuf,
}

pub fn parse_light(text: &str) -> Result<Light, String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let (direction, color) = match values.as_slice() {
        [x, y, z] => (Vec3::new(*x, *y, *z), Vec3::ONE),
        [x, y, z, r, g, b] => (Vec3::new(*x, *y, *z), Vec3::new(*r, *g, *b)),
        _ => return Err(format!("expected DIRX,DIRY,DIRZ or DIRX,DIRY,DIRZ,R,G,B, got {text:?}")),
    };
    if !direction.is_finite() || direction.length_squared() == 0.0 || !color.is_finite() {
        return Err(format!("light {text:?}: the direction must be finite and non-zero"));
    }
    Ok(Light::directional(direction, color))
}

/// `NAME=V` (a scalar) or `NAME=R,G,B` (a colour).
pub fn parse_param(text: &str) -> Result<(String, relief::graph::ParamDefault), String> {
    use relief::graph::ParamDefault;
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE or NAME=R,G,B, got {text:?}"))?;
    let values: Vec<f32> = value
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|e| format!("{v:?} in {text:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let value = match values.as_slice() {
        [v] => ParamDefault::Scalar(*v),
        [r, g, b] => ParamDefault::Color([*r, *g, *b]),
        _ => {
            return Err(format!(
                "expected one number (a scalar) or three (a colour), got {text:?}"
            ));
        }
    };
    Ok((name.trim().to_string(), value))
}

pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got {text:?}"))?;
    let parse = |s: &str| s.trim().parse::<u32>().ok().filter(|&v| (1..=8192).contains(&v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("expected WxH with sizes 1..=8192, got {text:?}")),
    }
}

fn lights_or_default(lights: &[Light]) -> Vec<Light> {
    if lights.is_empty() {
        figure::default_lights()
    } else {
        lights.to_vec()
    }
}

fn gpu() -> Result<&'static Gpu, String> {
    let gpu = render::shared().map_err(|e| e.to_string())?;
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    Ok(gpu)
}

/// Runs `relief render`.
pub fn run_render(args: &RenderArgs) -> Result<(), String> {
    if args.budget_px.is_some() && args.scene.is_none() {
        // A usage error (exit 2): a pixel budget is a scene's, chosen from its cameras.
        clap::Error::raw(
            clap::error::ErrorKind::MissingRequiredArgument,
            "--budget-px needs --scene SCENE.ron: the budget is chosen from a scene's cameras
",
        )
        .exit();
    }
    if let Some(scene) = &args.scene {
        return run_render_scene(scene, args);
    }
    let lights = lights_or_default(&args.lights);
    let needs = figure::needs_for(&lights);
    let (mut checked, file, name, stem) = match &args.material {
        Some(path) => (
            relief::material::load_material(path).map_err(|e| e.to_string())?,
            path.display().to_string(),
            path.display().to_string(),
            path.file_stem()
                .map_or_else(|| "material".to_string(), |s| s.to_string_lossy().into_owned()),
        ),
        None => {
            let (file, text) = figure::DEFAULT_MATERIAL;
            (
                relief::material::parse_material(text, file, Path::new("."))
                    .map_err(|e| relief::Error::Material(e).to_string())?,
                file.to_string(),
                format!("the built-in {file}"),
                file.trim_end_matches(".ron").to_string(),
            )
        }
    };
    // Named parameters are runtime values of the graph: the same module, other uniforms.
    for (param, value) in &args.params {
        relief::graph::check_param(&checked.material.graph, param, value)
            .map_err(|e| format!("--param {param}: {} (help: {})", e.message(&file), e.help()))?;
        relief::graph::set_param(&mut checked.material.graph, param, *value);
    }
    let compiled = relief::compile_checked(&checked, needs, &file).map_err(|e| e.to_string())?;
    let mesh = load_mesh(&args.mesh)?;
    let gpu = gpu()?;
    eprintln!(
        "rendering {name} ({}) on {} at {} degrees, {}x{}",
        compiled.key(),
        args.mesh,
        args.view_angle,
        args.size.0,
        args.size.1
    );
    let image = render_image(
        gpu,
        &compiled,
        &mesh,
        framing_camera(&mesh, args.view_angle),
        &lights,
        args.size,
    )?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}.png")));
    save_png(&output, |path| image.save(path))?;
    eprintln!("wrote {}", output.display());
    Ok(())
}

/// Runs `relief compare`.
pub fn run_compare(args: &CompareArgs) -> Result<(), String> {
    let lights = lights_or_default(&args.lights);
    if args.views.is_empty() {
        return Err("--views needs at least one angle".into());
    }
    let materials: Vec<(String, Compiled)> = if args.materials.is_empty() {
        figure::compare_set(&lights).map_err(|e| e.to_string())?
    } else {
        args.materials
            .iter()
            .map(|path| {
                let caption = path
                    .file_stem()
                    .map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned());
                relief::compile_file(path, figure::needs_for(&lights))
                    .map(|c| (caption, c))
                    .map_err(|e| e.to_string())
            })
            .collect::<Result<_, _>>()?
    };
    let gpu = gpu()?;
    eprintln!(
        "comparing {} materials at {} views, cells {}x{}",
        materials.len(),
        args.views.len(),
        args.cell,
        args.cell
    );
    let image = compare_grid(
        gpu,
        &materials,
        &args.views,
        &lights,
        args.cell.max(8),
        |caption, view_deg| eprintln!("  {caption} at {view_deg} degrees"),
    )?;
    save_png(&args.output, |path| image.save(path))?;
    eprintln!("wrote {} ({}x{})", args.output.display(), image.width(), image.height());
    Ok(())
}

fn run_render_scene(path: &Path, args: &RenderArgs) -> Result<(), String> {
    // A budget is for the frame rendered: this render's size.
    let (scene, plan) = super::scene::load(path, args.budget_px, Some([args.size.0, args.size.1]))?;
    let gpu = gpu()?;
    eprintln!(
        "rendering scene {}: {} objects, {} permutations, {} lights, {}x{}",
        plan.name,
        plan.objects.len(),
        plan.permutations.len(),
        plan.lights.len(),
        args.size.0,
        args.size.1
    );
    // Pictures are encoded for display; a scene of debug views only keeps its raw quantities.
    let format = if plan.permutations.iter().all(|(_, c)| c.plan.key.debug.is_some()) {
        TargetFormat::Rgba8
    } else {
        TargetFormat::Rgba8Srgb
    };
    let frame = render_scene(gpu, &plan, &scene.base_dir(), args.size, format, None)?;
    let output = args.output.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "{}.png",
            path.file_stem().map_or("scene".into(), |s| s.to_string_lossy())
        ))
    });
    save_png(&output, |path| frame.save_png(path))?;
    eprintln!("wrote {}", output.display());
    Ok(())
}

/// Writes a picture, creating its folder first (`-o out/figures/grid.png` on a fresh checkout).
fn save_png(path: &Path, write: impl FnOnce(&Path) -> Result<(), image::ImageError>) -> Result<(), String> {
    if let Some(folder) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(folder).map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    }
    write(path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
