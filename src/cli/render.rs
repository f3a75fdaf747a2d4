//! `relief render` (one material to a PNG) and `relief compare` (the lecture's figure: one surface, six techniques, two views).

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use crate::render::{self, Camera, Frame, Gpu, GpuImage, Light, PreparedDraw, Projection, TargetFormat, View};
use crate::scene::{Environment, ScenePlan};
use crate::surface::mesh::Mesh;
use crate::surface::{BUILTIN_NAMES, builtin, ensure_tangents, load_gltf};
use crate::{Compiled, SceneNeeds};

/// The default light: directional, from the upper right and low (about 25 degrees above the
/// surface), so bumps cast visible shading without a normal map looking flat.
pub const DEFAULT_LIGHT: [f32; 3] = [0.8, 0.35, 0.45];

/// The comparison figure's default columns: the same bricks, the same surface (scale 0.05
/// below the polygon), only the technique differs. (caption, file name, RON text)
pub const COMPARE_SET: [(&str, &str, &str); 6] = [
    (
        "texture",
        "texture.ron",
        include_str!("../../materials/compare/texture.ron"),
    ),
    (
        "normal",
        "normal.ron",
        include_str!("../../materials/compare/normal.ron"),
    ),
    (
        "parallax",
        "parallax.ron",
        include_str!("../../materials/compare/parallax.ron"),
    ),
    ("steep", "steep.ron", include_str!("../../materials/compare/steep.ron")),
    (
        "POM",
        "occlusion.ron",
        include_str!("../../materials/compare/occlusion.ron"),
    ),
    (
        "relief",
        "relief.ron",
        include_str!("../../materials/compare/relief.ron"),
    ),
];

/// Arguments of `relief render`.
#[derive(Clone, Debug, clap::Args)]
pub struct RenderArgs {
    /// The material file (`.ron`); give this or `--scene`.
    pub material: Option<PathBuf>,
    /// Render a whole scene file instead (`scenes/*.ron`): every object with its own
    /// permutation, transform and values, the scene's lights, camera and environment.
    /// `--mesh`, `--view-angle` and `--light` come from the scene and cannot be given.
    #[arg(long, value_name = "SCENE.ron", conflicts_with_all = ["material", "mesh", "view_angle", "lights"])]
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
    /// Image size in pixels.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Output PNG (default: the material's or scene's file stem with `.png`, in the current folder).
    #[arg(short = 'o', long = "output", value_name = "OUT.png")]
    pub output: Option<PathBuf>,
}

/// Arguments of `relief compare`.
#[derive(Clone, Debug, clap::Args)]
pub struct CompareArgs {
    /// Materials, one column each, captioned with their file stems. Default: the built-in set
    /// (texture, normal, parallax, steep, parallax occlusion and relief mapping of one brick
    /// surface; `materials/compare/`).
    pub materials: Vec<PathBuf>,
    /// The two (or more) view angles, one row each, in degrees from the surface normal.
    #[arg(long, value_delimiter = ',', default_values_t = [20.0, 70.0])]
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

fn parse_light(text: &str) -> Result<Light, String> {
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

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got {text:?}"))?;
    let parse = |s: &str| s.trim().parse::<u32>().ok().filter(|&v| (1..=8192).contains(&v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("expected WxH with sizes 1..=8192, got {text:?}")),
    }
}

fn default_lights(lights: &[Light]) -> Vec<Light> {
    if lights.is_empty() {
        vec![Light::directional(Vec3::from_array(DEFAULT_LIGHT), Vec3::ONE)]
    } else {
        lights.to_vec()
    }
}

/// A built-in mesh, or every primitive of a glTF file merged into one mesh in world space
/// (node transforms applied; tangents kept where supplied, MikkTSpace where missing).
pub fn load_mesh(name: &str) -> Result<Mesh, String> {
    if let Some(mesh) = builtin(name) {
        return Ok(mesh);
    }
    if !(name.ends_with(".gltf") || name.ends_with(".glb")) {
        return Err(format!(
            "unknown mesh '{name}': expected a .gltf/.glb file or one of {}",
            BUILTIN_NAMES.join(", ")
        ));
    }
    let mut merged = Mesh {
        tangents: Some(Vec::new()),
        ..Mesh::default()
    };
    for primitive in load_gltf(Path::new(name)).map_err(|e| e.to_string())? {
        let mesh = ensure_tangents(primitive.mesh, None)
            .map_err(|e| format!("{}: {e}", primitive.name))?
            .mesh;
        let m = primitive.transform;
        let normal_matrix = m.inverse().transpose();
        let base = merged.positions.len() as u32;
        merged
            .positions
            .extend(mesh.positions.iter().map(|p| m.transform_point3(*p)));
        merged.normals.extend(
            mesh.normals
                .iter()
                .map(|n| normal_matrix.transform_vector3(*n).normalize_or_zero()),
        );
        merged.uvs.extend_from_slice(&mesh.uvs);
        let tangents = mesh.tangents.as_deref().unwrap_or(&[]);
        // A mirroring transform flips the handedness of the frame.
        let flip = if m.determinant() < 0.0 { -1.0 } else { 1.0 };
        merged.tangents.as_mut().expect("set above").extend(
            tangents
                .iter()
                .map(|t| m.transform_vector3(t.truncate()).normalize_or_zero().extend(t.w * flip)),
        );
        merged.indices.extend(mesh.indices.iter().map(|i| i + base));
    }
    if merged.indices.is_empty() {
        return Err(format!("{name} has no triangles"));
    }
    Ok(merged)
}

/// A perspective camera (45 degree field of view) that frames `mesh`'s bounding sphere, tilted
/// `view_deg` from +Z toward +Y around its centre.
pub fn framing_camera(mesh: &Mesh, view_deg: f32) -> Camera {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo) * 0.5).length().max(1e-3);
    let fov_y_deg = 45.0f32;
    let distance = radius / (fov_y_deg.to_radians() * 0.5).sin();
    let mut camera = Camera::tilted(view_deg, distance, Projection::Perspective { fov_y_deg });
    camera.eye += centre;
    camera.target = centre;
    camera
}

/// Draws one compiled material on `mesh` into an 8-bit image.
pub fn render_image(
    gpu: &Gpu,
    compiled: &Compiled,
    mesh: &Mesh,
    camera: Camera,
    lights: &[Light],
    (width, height): (u32, u32),
) -> Result<image::RgbaImage, String> {
    let textures = render::material::load_textures(compiled).map_err(|e| e.to_string())?;
    let view = View {
        clear: CLEAR,
        ..View::new(camera, lights.to_vec(), width, height, TargetFormat::Rgba8)
    };
    let draw = PreparedDraw::new(compiled, &textures, mesh, Mat4::IDENTITY, &view, None).map_err(|e| e.to_string())?;
    let frame = render::render(gpu, &draw.spec(compiled, &view)).map_err(|e| e.to_string())?;
    Ok(frame.to_rgba8_image())
}

fn gpu() -> Result<&'static Gpu, String> {
    let gpu = render::shared().map_err(|e| e.to_string())?;
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    Ok(gpu)
}

fn needs(lights: &[Light]) -> SceneNeeds {
    SceneNeeds {
        lights: lights.len() as u32,
        reflections: false,
    }
}

/// Runs `relief render`.
pub fn run_render(args: &RenderArgs) -> Result<(), String> {
    let material = match (&args.material, &args.scene) {
        (Some(material), None) => material,
        (None, Some(scene)) => return run_render_scene(scene, args),
        (Some(_), Some(_)) => return Err("give either MATERIAL or --scene SCENE.ron, not both".into()),
        (None, None) => return Err("nothing to render: give a MATERIAL file or --scene SCENE.ron".into()),
    };
    let lights = default_lights(&args.lights);
    let compiled = crate::compile_file(material, needs(&lights)).map_err(|e| e.to_string())?;
    let mesh = load_mesh(&args.mesh)?;
    let gpu = gpu()?;
    eprintln!(
        "rendering {} ({}) on {} at {} degrees, {}x{}",
        material.display(),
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
    let output = args.output.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "{}.png",
            material.file_stem().map_or("material".into(), |s| s.to_string_lossy())
        ))
    });
    save_png(&output, |path| image.save(path))?;
    eprintln!("wrote {}", output.display());
    Ok(())
}

/// The comparison grid: one column per material, one row per view angle.
pub fn compare_grid(
    gpu: &Gpu,
    materials: &[(String, Compiled)],
    views: &[f32],
    lights: &[Light],
    cell: u32,
) -> Result<image::RgbaImage, String> {
    let quad = builtin("quad").expect("the built-in quad");
    let mut cells = Vec::new();
    for &view_deg in views {
        for (caption, compiled) in materials {
            eprintln!("  {caption} at {view_deg} degrees");
            // Every cell frames the quad the same way, so only the technique differs; closer
            // than `framing_camera` (which fits the bounding sphere) so the bricks fill the cell.
            let camera = Camera::tilted(view_deg, 2.6, Projection::Perspective { fov_y_deg: 45.0 });
            let image = render_image(gpu, compiled, &quad, camera, lights, (cell, cell))?;
            cells.push((caption.clone(), image));
        }
    }
    let row_labels: Vec<String> = views.iter().map(|v| format!("{v} deg")).collect();
    Ok(render::grid(&cells, materials.len() as u32, &row_labels))
}

/// Runs `relief compare`.
pub fn run_compare(args: &CompareArgs) -> Result<(), String> {
    let lights = default_lights(&args.lights);
    if args.views.is_empty() {
        return Err("--views needs at least one angle".into());
    }
    let materials: Vec<(String, Compiled)> = if args.materials.is_empty() {
        COMPARE_SET
            .iter()
            .map(|(caption, file, text)| {
                crate::compile_str(text, file, Path::new("."), needs(&lights))
                    .map(|c| (caption.to_string(), c))
                    .map_err(|e| e.to_string())
            })
            .collect::<Result<_, _>>()?
    } else {
        args.materials
            .iter()
            .map(|path| {
                let caption = path
                    .file_stem()
                    .map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned());
                crate::compile_file(path, needs(&lights))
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
    let image = compare_grid(gpu, &materials, &args.views, &lights, args.cell.max(8))?;
    save_png(&args.output, |path| image.save(path))?;
    eprintln!("wrote {} ({}x{})", args.output.display(), image.width(), image.height());
    Ok(())
}

/// Background of scene renders and of `relief render`.
pub const CLEAR: [f64; 4] = [0.05, 0.05, 0.06, 1.0];

/// The renderer's camera for a scene camera: perspective, Y up.
pub fn scene_camera(camera: &crate::scene::Camera) -> Camera {
    let eye = Vec3::from(camera.position);
    let target = Vec3::from(camera.target);
    // Y up, unless the camera looks straight up or down.
    let up = if (target - eye).normalize_or_zero().cross(Vec3::Y).length_squared() < 1e-6 {
        Vec3::NEG_Z
    } else {
        Vec3::Y
    };
    Camera {
        eye,
        target,
        up,
        projection: Projection::Perspective { fov_y_deg: camera.fov },
    }
}

/// The scene's lights, in scene order (the module's light array takes them in that order).
pub fn scene_lights(plan: &ScenePlan) -> Vec<Light> {
    plan.lights
        .iter()
        .map(|l| Light {
            position: glam::Vec4::from_array(l.position),
            color: Vec3::new(l.color[0], l.color[1], l.color[2]),
        })
        .collect()
}

/// The environment cube map: a built-in sky, or a PNG of six square faces stacked top to
/// bottom (+X, -X, +Y, -Y, +Z, -Z) relative to the scene file.
pub fn scene_environment(plan: &ScenePlan, base_dir: &Path) -> Result<Option<GpuImage>, String> {
    match &plan.environment {
        None => Ok(None),
        Some(Environment::Sky(sky)) => Ok(Some(render::sky_cube(*sky, render::sky::SKY_FACE_SIZE))),
        Some(Environment::CubeMap(file)) => {
            let path = base_dir.join(file);
            let texture = crate::surface::texture::load_png(&path).map_err(|e| e.to_string())?;
            if texture.height != 6 * texture.width {
                return Err(format!(
                    "{}: a cube map is six square faces stacked vertically (W x 6W), got {}x{}",
                    path.display(),
                    texture.width,
                    texture.height
                ));
            }
            let mut image = render::material::gpu_image(&texture);
            image.height = texture.width;
            Ok(Some(image))
        }
    }
}

/// Renders the objects `only` (all when `None`) of a planned scene through the scene's camera,
/// lights and environment, into one target with one depth buffer. Meshes and environment
/// files are relative to `base_dir` (the scene's folder).
pub fn render_scene(
    gpu: &Gpu,
    plan: &ScenePlan,
    base_dir: &Path,
    (width, height): (u32, u32),
    format: TargetFormat,
    only: Option<&[usize]>,
) -> Result<Frame, String> {
    let view = View {
        clear: CLEAR,
        environment: scene_environment(plan, base_dir)?,
        ..View::new(scene_camera(&plan.camera), scene_lights(plan), width, height, format)
    };
    let mut draws = Vec::new();
    for (i, object) in plan.objects.iter().enumerate() {
        if only.is_some_and(|only| !only.contains(&i)) {
            continue;
        }
        let mesh_name = if builtin(&object.mesh).is_some() {
            object.mesh.clone()
        } else {
            base_dir.join(&object.mesh).display().to_string()
        };
        let mesh = load_mesh(&mesh_name).map_err(|e| format!("object {}: {e}", object.name))?;
        let compiled = &plan.permutations[object.permutation].1;
        let mut textures = render::material::load_slot_textures(&object.textures, &object.material_dir)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        render::material::derive_slot_textures(&compiled.plan.key, &mut textures)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        let params = (!object.params_bytes.is_empty()).then(|| object.params_bytes.clone());
        let draw = PreparedDraw::new(compiled, &textures, &mesh, object.transform, &view, params)
            .map_err(|e| format!("object {}: {e}", object.name))?;
        draws.push((draw, compiled));
    }
    if draws.is_empty() {
        return Err("no object to draw".into());
    }
    let specs: Vec<_> = draws
        .iter()
        .map(|(draw, compiled)| draw.spec(compiled, &view))
        .collect();
    render::render_all(gpu, &specs).map_err(|e| e.to_string())
}

fn run_render_scene(path: &Path, args: &RenderArgs) -> Result<(), String> {
    let scene = crate::scene::load_scene(path).map_err(|e| crate::cli::compile::report(&e))?;
    let plan = crate::scene::plan_scene(&scene).map_err(|e| crate::cli::compile::report(&e))?;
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
    let frame = render_scene(gpu, &plan, &scene.base_dir(), args.size, TargetFormat::Rgba8, None)?;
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
