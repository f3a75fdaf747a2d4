//! `relief view`: a live window (winit 0.30, a wgpu 30 surface) that redraws a material as its files are saved.
//!
//! Each frame is drawn by the same harness as `relief render` ([`PreparedDraw`] of the same
//! validated module into the same `Rgba8Srgb` target, read back) and copied into the window's
//! surface texture unchanged (a non-sRGB surface format, so the bytes are not encoded twice):
//! the window shows exactly the picture `relief render` writes for that view. The device is
//! opened on an adapter that can present to the window (`Gpu::from_adapter`): lavapipe
//! (Vulkan over Xlib) on a machine without a GPU, also under Xvfb.
//!
//! Hot reload polls the material's and its texture files' modification times every
//! [`POLL`]: a save recompiles; a file that no longer compiles keeps the last good picture and
//! puts the positioned error in the title and on stderr; the viewer never exits on it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use glam::{Quat, Vec3};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, ModifiersState};
use winit::window::{Window, WindowId};

use relief::Compiled;
use relief::material::{DebugOutput, LightingSpace, TextureSource, load_material, report};
use relief::measure::ground_truth::{fetch_stats, pixel_fetches};
use relief::render::figure::{self, framing_camera, picture_format};
use relief::render::material::load_textures;
use relief::render::{self as harness, Gpu, Light, PreparedDraw, Sampling, TargetFormat, View, render_scene};
use relief::scene::{ScenePlan, load_scene, plan_scene};
use relief::surface::{Mesh, Texture, load_mesh};

use super::render::{parse_light, parse_size};

/// How often the watched files' modification times are read.
pub const POLL: Duration = Duration::from_millis(200);

/// The view angles the number keys 1 to 5 step to, in degrees from the surface normal.
pub const VIEW_KEYS: [f32; 5] = [0.0, 30.0, 60.0, 75.0, 85.0];

/// Arguments of `relief view`.
#[derive(Clone, Debug, clap::Args)]
pub struct ViewArgs {
    /// The material file (`.ron`), watched: saving it (or one of its texture files) redraws.
    #[arg(required_unless_present = "scene")]
    pub material: Option<PathBuf>,
    /// View a whole scene file instead (`scenes/*.ron`), with its own camera and lights, as
    /// `relief render --scene` draws it; the scene, its materials and their textures are watched.
    /// Orbit, zoom, light and the keys apply to single materials only.
    #[arg(long, value_name = "SCENE.ron", conflicts_with_all = ["material", "mesh", "view_angle", "lights", "debug", "lighting"])]
    pub scene: Option<PathBuf>,
    /// A built-in mesh (quad, cube, sphere, torus, ...) or a .gltf/.glb file, as for `relief render`.
    #[arg(long, default_value = "quad")]
    pub mesh: String,
    /// Initial camera tilt from the mesh's +Z axis toward +Y, in degrees (keys 1-5: 0/30/60/75/85).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub view_angle: f32,
    /// A directional light, as for `relief render` (repeatable; shift-drag moves the first).
    #[arg(long = "light", value_name = "DIRX,DIRY,DIRZ[,R,G,B]", value_parser = parse_light, allow_negative_numbers = true)]
    pub lights: Vec<Light>,
    /// Window size in pixels.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Start with a debug output (key `d` cycles them): the found uv, the shading normal, or
    /// the height fetches as a heat map (black none, white the frame's most).
    #[arg(long, value_name = "uv|normal|samples", value_parser = parse_debug)]
    pub debug: Option<DebugOutput>,
    /// Start in this lighting space (key `l` cycles): tangent or world.
    #[arg(long, value_name = "tangent|world", value_parser = parse_space)]
    pub lighting: Option<LightingSpace>,
    /// Draw this many frames, then exit 0 (with --screenshot: write the last one first).
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Write the window's picture here (read back from the surface texture) after every frame
    /// drawn, replacing the file atomically; for scripts and tests.
    #[arg(long, value_name = "OUT.png")]
    pub screenshot: Option<PathBuf>,
}

fn parse_debug(text: &str) -> Result<DebugOutput, String> {
    match text {
        "uv" => Ok(DebugOutput::Uv),
        "normal" => Ok(DebugOutput::Normal),
        "samples" => Ok(DebugOutput::Samples),
        _ => Err(format!("expected uv, normal or samples, got {text:?}")),
    }
}

fn parse_space(text: &str) -> Result<LightingSpace, String> {
    match text {
        "tangent" => Ok(LightingSpace::Tangent),
        "world" => Ok(LightingSpace::World),
        _ => Err(format!("expected tangent or world, got {text:?}")),
    }
}

/// Runs `relief view`: returns when the window is closed or `--frames` are drawn.
pub fn run(args: &ViewArgs) -> Result<(), String> {
    if args.frames == Some(0) {
        return Err("--frames needs at least 1 frame".into());
    }
    let lights = if args.lights.is_empty() {
        figure::default_lights()
    } else {
        args.lights.clone()
    };
    let mesh = load_mesh(&args.mesh)?;
    let options = Options {
        debug: args.debug,
        space: args.lighting,
    };
    let material = Loaded::load(&args.source(), &lights, options).map_err(|e| e.message)?;
    if std::env::var_os("DISPLAY").is_none_or(|d| d.is_empty()) {
        return Err(format!(
            "no window system: DISPLAY is unset (relief view opens an X11 window; under no display, \
             run it in `xvfb-run`), or write a PNG with `relief render {}`",
            args.source().path().display()
        ));
    }
    let event_loop = EventLoop::new().map_err(|e| format!("cannot open the window system: {e}"))?;
    let mut app = App {
        args: args.clone(),
        mesh,
        lights,
        material,
        options,
        orbit: Orbit {
            tilt: args.view_angle,
            azimuth: 0.0,
            zoom: 1.0,
        },
        window: None,
        error: None,
        last_poll: Instant::now(),
        frames: 0,
        drag: None,
        modifiers: ModifiersState::empty(),
        status: String::new(),
        fatal: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("window event loop: {e}"))?;
    match app.fatal {
        Some(error) => Err(error),
        None => Ok(()),
    }
}

/// What is viewed: a material file or a scene file.
#[derive(Clone, Debug)]
enum Source {
    Material(PathBuf),
    Scene(PathBuf),
}

impl Source {
    fn path(&self) -> &Path {
        match self {
            Source::Material(path) | Source::Scene(path) => path,
        }
    }
}

impl ViewArgs {
    fn source(&self) -> Source {
        match (&self.scene, &self.material) {
            (Some(scene), _) => Source::Scene(scene.clone()),
            (None, Some(material)) => Source::Material(material.clone()),
            (None, None) => unreachable!("clap requires a material unless --scene is given"),
        }
    }
}

/// What the keys switch: applied to the material before it is compiled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Options {
    debug: Option<DebugOutput>,
    space: Option<LightingSpace>,
}

/// A compiled material, its textures and the files it was read from.
struct Loaded {
    drawn: Drawn,
    watched: Vec<(PathBuf, Option<SystemTime>)>,
}

/// What one frame draws. One value per viewer: its size does not matter.
#[allow(clippy::large_enum_variant)]
enum Drawn {
    Material {
        compiled: Compiled,
        textures: Vec<Texture>,
        /// The fetch-count view (`debug: Samples`), where the material reads heights.
        samples: Option<(Compiled, Vec<Texture>)>,
    },
    Scene {
        plan: Box<ScenePlan>,
        base_dir: PathBuf,
    },
}

impl Drawn {
    fn describe(&self) -> String {
        match self {
            Drawn::Material { compiled, .. } => compiled.key().to_string(),
            Drawn::Scene { plan, .. } => format!(
                "scene {}: {} objects, {} permutations",
                plan.name,
                plan.objects.len(),
                plan.permutations.len()
            ),
        }
    }
}

fn watch_textures(checked: &relief::material::CheckedMaterial, watched: &mut Vec<(PathBuf, Option<SystemTime>)>) {
    for source in checked.material.textures.values() {
        if let TextureSource::File(file) = source {
            let file = checked.base_dir.join(file);
            let time = mtime(&file);
            watched.push((file, time));
        }
    }
}

struct LoadError {
    message: String,
    watched: Vec<(PathBuf, Option<SystemTime>)>,
}

fn mtime(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

impl Loaded {
    fn load(source: &Source, lights: &[Light], options: Options) -> Result<Loaded, LoadError> {
        let path = match source {
            Source::Material(path) => path,
            Source::Scene(path) => return Loaded::load_scene(path),
        };
        let mut watched = vec![(path.to_path_buf(), mtime(path))];
        let fail = |message: String, watched: &Vec<(PathBuf, Option<SystemTime>)>| LoadError {
            message,
            watched: watched.clone(),
        };
        let mut checked = load_material(path).map_err(|e| fail(report(&e), &watched))?;
        watch_textures(&checked, &mut watched);
        checked.material.debug = options.debug.or(checked.material.debug);
        if let Some(space) = options.space {
            checked.material.lighting.space = space;
        }
        let name = path.display().to_string();
        let needs = figure::needs_for(lights);
        let compiled = relief::compile_checked(&checked, needs, &name).map_err(|e| fail(report(&e), &watched))?;
        let textures = load_textures(&compiled).map_err(|e| fail(e.to_string(), &watched))?;
        let samples = if compiled.plan.key.height.is_some() {
            checked.material.debug = Some(DebugOutput::Samples);
            relief::compile_checked(&checked, needs, &name)
                .ok()
                .and_then(|c| load_textures(&c).ok().map(|t| (c, t)))
        } else {
            None
        };
        Ok(Loaded {
            drawn: Drawn::Material {
                compiled,
                textures,
                samples,
            },
            watched,
        })
    }

    fn load_scene(path: &Path) -> Result<Loaded, LoadError> {
        let mut watched = vec![(path.to_path_buf(), mtime(path))];
        let scene = match load_scene(path) {
            Ok(scene) => scene,
            Err(error) => {
                // Watch the materials it names too, when the scene file itself parses.
                return Err(LoadError {
                    message: report(&error),
                    watched,
                });
            }
        };
        let base_dir = scene.base_dir();
        for (object, checked) in scene.file.objects.iter().zip(&scene.materials) {
            let file = base_dir.join(&object.material);
            let time = mtime(&file);
            watched.push((file, time));
            watch_textures(checked, &mut watched);
        }
        let plan = plan_scene(&scene).map_err(|e| LoadError {
            message: report(&e),
            watched: watched.clone(),
        })?;
        Ok(Loaded {
            drawn: Drawn::Scene {
                plan: Box::new(plan),
                base_dir,
            },
            watched,
        })
    }

    fn changed(watched: &[(PathBuf, Option<SystemTime>)]) -> bool {
        watched.iter().any(|(path, time)| mtime(path) != *time)
    }
}

/// The camera: `framing_camera` at `tilt`, turned `azimuth` degrees about the mesh's +Z and
/// moved `zoom` times its distance. Azimuth 0 and zoom 1 are exactly `relief render`'s camera.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    tilt: f32,
    azimuth: f32,
    zoom: f32,
}

impl Orbit {
    fn camera(&self, mesh: &Mesh) -> harness::Camera {
        let mut camera = framing_camera(mesh, self.tilt);
        if self.azimuth != 0.0 || self.zoom != 1.0 {
            let turn = Quat::from_rotation_z(self.azimuth.to_radians());
            camera.eye = camera.target + turn * (camera.eye - camera.target) * self.zoom;
            camera.up = turn * camera.up;
        }
        camera
    }
}

struct Surface {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    gpu: Gpu,
    config: wgpu::SurfaceConfiguration,
    /// The last good picture (RGBA, the surface's size when drawn), kept while a file is broken.
    picture: Option<image::RgbaImage>,
}

struct App {
    args: ViewArgs,
    mesh: Mesh,
    lights: Vec<Light>,
    material: Loaded,
    options: Options,
    orbit: Orbit,
    window: Option<Surface>,
    /// The current compile error (and the files to watch for its fix).
    error: Option<LoadError>,
    last_poll: Instant,
    frames: u32,
    drag: Option<(f64, f64)>,
    modifiers: ModifiersState,
    /// Fetches and GPU time of the last frame, for the title.
    status: String,
    fatal: Option<String>,
}

impl App {
    fn stop(&mut self, event_loop: &ActiveEventLoop, error: String) {
        self.fatal = Some(error);
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Surface, String> {
        let (width, height) = self.args.size;
        let attributes = Window::default_attributes()
            .with_title("relief view")
            .with_inner_size(winit::dpi::PhysicalSize::new(width, height))
            .with_resizable(true);
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| format!("cannot open a window: {e}"))?,
        );
        let backends = match std::env::var(harness::BACKEND_ENV).unwrap_or_default().trim() {
            "gl" => wgpu::Backends::GL,
            "vulkan" => wgpu::Backends::VULKAN,
            _ => wgpu::Backends::VULKAN | wgpu::Backends::GL,
        };
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_with_display_handle(Box::new(event_loop.owned_display_handle()))
        });
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot make a wgpu surface for the window: {e}"))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| format!("no adapter can present to this window ({e}); `relief render` needs none"))?;
        let caps = surface.get_capabilities(&adapter);
        // The harness's picture is already sRGB-encoded bytes: a UNORM surface shows them as they are.
        let format = [wgpu::TextureFormat::Bgra8Unorm, wgpu::TextureFormat::Rgba8Unorm]
            .into_iter()
            .find(|f| caps.formats.contains(f))
            .ok_or_else(|| format!("the surface offers no 8-bit UNORM format: {:?}", caps.formats))?;
        let mut usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_DST;
        if !caps.usages.contains(usage) {
            return Err(format!(
                "the {:?} surface cannot be copied into (usages {:?}): relief view copies the harness's \
                 picture into it, which wgpu's GL surfaces do not allow; use Vulkan (lavapipe: \
                 `apt-get install -y mesa-vulkan-drivers`, RELIEF_BACKEND unset or vulkan)",
                adapter.get_info().backend,
                caps.usages
            ));
        }
        if self.args.screenshot.is_some() {
            if !caps.usages.contains(wgpu::TextureUsages::COPY_SRC) {
                return Err(format!(
                    "--screenshot: the surface cannot be read back (usages {:?})",
                    caps.usages
                ));
            }
            usage |= wgpu::TextureUsages::COPY_SRC;
        }
        let gpu = Gpu::from_adapter(adapter).map_err(|e| e.to_string())?;
        eprintln!(
            "adapter: {} ({:?}), surface {format:?}",
            gpu.adapter_info.name, gpu.adapter_info.backend
        );
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        Ok(Surface {
            window,
            surface,
            gpu,
            config,
            picture: None,
        })
    }

    /// Recompiles after a save or a key; on an error keeps the last good material and picture.
    fn reload(&mut self) {
        match Loaded::load(&self.args.source(), &self.lights, self.options) {
            Ok(loaded) => {
                self.material = loaded;
                if self.error.take().is_some() {
                    eprintln!("fixed: {}", self.args.source().path().display());
                }
                eprintln!("reloaded: {}", self.material.drawn.describe());
            }
            Err(error) => {
                eprintln!("error (keeping the last good picture):\n{}", error.message);
                self.error = Some(error);
            }
        }
        self.update_title();
        if let Some(surface) = &self.window {
            surface.window.request_redraw();
        }
    }

    fn update_title(&self) {
        let Some(surface) = &self.window else { return };
        let title = match &self.error {
            Some(error) => format!(
                "relief view: ERROR {}",
                error.message.lines().take(2).collect::<Vec<_>>().join(" ").trim()
            ),
            None if matches!(self.material.drawn, Drawn::Scene { .. }) => {
                format!("relief view: {}", self.material.drawn.describe())
            }
            None => format!(
                "relief view: {} at {:.0}° az {:.0}° {}",
                self.material.drawn.describe(),
                self.orbit.tilt,
                self.orbit.azimuth,
                self.status
            ),
        };
        // Echoed to the terminal on each change, so a script (and the test) sees what the title says.
        if surface.window.title() != title {
            eprintln!("title: {title}");
            surface.window.set_title(&title);
        }
    }

    /// Draws the current material (or re-presents the last good picture while a file is broken).
    fn redraw(&mut self) -> Result<(), String> {
        let Some(surface) = &mut self.window else { return Ok(()) };
        let (width, height) = (surface.config.width, surface.config.height);
        let gpu = &surface.gpu;
        if self.error.is_none() || surface.picture.is_none() {
            match &self.material.drawn {
                Drawn::Scene { plan, base_dir } => {
                    // `relief render --scene`'s format rule: raw quantities for all-debug scenes.
                    let format = if plan.permutations.iter().all(|(_, c)| c.plan.key.debug.is_some()) {
                        TargetFormat::Rgba8
                    } else {
                        TargetFormat::Rgba8Srgb
                    };
                    let frame = render_scene(gpu, plan, base_dir, (width, height), format, None)?;
                    surface.picture = Some(frame.to_rgba8_image());
                }
                Drawn::Material {
                    compiled,
                    textures,
                    samples,
                } => {
                    let view = View {
                        clear: harness::CLEAR,
                        sampling: Sampling::DISPLAY,
                        ..View::new(
                            self.orbit.camera(&self.mesh),
                            self.lights.clone(),
                            width,
                            height,
                            picture_format(compiled),
                        )
                    };
                    let draw = PreparedDraw::new(compiled, textures, &self.mesh, glam::Mat4::IDENTITY, &view, None)
                        .map_err(|e| e.to_string())?;
                    let spec = draw.spec(compiled, &view);
                    let frame = harness::render(gpu, &spec).map_err(|e| e.to_string())?;
                    let mut status = Vec::new();
                    let mut heat = None;
                    if let Some((samples, textures)) = samples
                        && gpu.float32_target
                    {
                        let counts_view = View {
                            clear: [0.0; 4],
                            ..View::new(
                                view.camera,
                                view.lights.clone(),
                                width,
                                height,
                                TargetFormat::Rgba32Float,
                            )
                        };
                        let counts =
                            PreparedDraw::new(samples, textures, &self.mesh, glam::Mat4::IDENTITY, &counts_view, None)
                                .and_then(|d| harness::render(gpu, &d.spec(samples, &counts_view)))
                                .map_err(|e| e.to_string())?;
                        let stats = fetch_stats(&pixel_fetches(&counts));
                        status.push(format!("{:.1} fetches/px", stats.mean));
                        if self.options.debug == Some(DebugOutput::Samples) {
                            status.push(format!("heat 0..{:.0}", stats.max));
                            heat = Some(heat_map(&counts, stats.max));
                        }
                    }
                    if gpu.timestamps
                        && let Ok(times) = harness::time_draws(gpu, &spec, 1)
                    {
                        status.push(format!("{:.2} ms GPU", harness::median(&times) / 1e6));
                    }
                    self.status = status.join(", ");
                    surface.picture = Some(heat.unwrap_or_else(|| frame.to_rgba8_image()));
                }
            }
        }
        let picture = surface.picture.as_ref().expect("drawn above");
        if picture.dimensions() != (width, height) {
            // Resized while broken: nothing good of this size to show; the title says why.
            return Ok(());
        }
        let texture = match surface.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                surface.surface.configure(&gpu.device, &surface.config);
                surface.window.request_redraw();
                return Ok(());
            }
            other => {
                eprintln!("skipping a frame: {other:?}");
                surface.window.request_redraw();
                return Ok(());
            }
        };
        let bgra = surface.config.format == wgpu::TextureFormat::Bgra8Unorm;
        let mut bytes = picture.as_raw().clone();
        if bgra {
            bytes.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        gpu.queue.write_texture(
            texture.texture.as_image_copy(),
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * width),
                rows_per_image: Some(height),
            },
            extent,
        );
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        let padded = (4 * width).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.args.screenshot.as_ref().map(|_| {
            let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("relief view screenshot"),
                size: u64::from(padded) * u64::from(height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            encoder.copy_texture_to_buffer(
                texture.texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(height),
                    },
                },
                extent,
            );
            buffer
        });
        gpu.queue.submit([encoder.finish()]);
        if let (Some(buffer), Some(path)) = (readback, &self.args.screenshot) {
            let (sender, receiver) = std::sync::mpsc::channel();
            buffer.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = sender.send(r);
            });
            gpu.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| format!("waiting for the GPU: {e}"))?;
            receiver
                .recv()
                .map_err(|_| "screenshot mapping never finished".to_string())?
                .map_err(|e| format!("mapping the screenshot: {e}"))?;
            let mapped = buffer
                .get_mapped_range(..)
                .map_err(|e| format!("reading the screenshot: {e}"))?;
            let mut pixels = Vec::with_capacity((4 * width * height) as usize);
            for row in mapped.chunks(padded as usize).take(height as usize) {
                pixels.extend_from_slice(&row[..(4 * width) as usize]);
            }
            drop(mapped);
            if bgra {
                pixels.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
            }
            let shot = image::RgbaImage::from_raw(width, height, pixels).expect("width * height pixels");
            // Written beside and renamed, so a reader never sees half a file.
            let partial = path.with_extension("partial.png");
            shot.save(&partial).map_err(|e| format!("{}: {e}", partial.display()))?;
            std::fs::rename(&partial, path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        surface.window.pre_present_notify();
        gpu.queue.present(texture);
        self.frames += 1;
        eprintln!(
            "frame {}: {}",
            self.frames,
            if self.error.is_some() {
                "last good picture (file broken)"
            } else {
                "drawn"
            }
        );
        Ok(())
    }

    fn key(&mut self, key: &Key) {
        let Key::Character(text) = key else { return };
        match text.as_str() {
            digit @ ("1" | "2" | "3" | "4" | "5") => {
                self.orbit.tilt = VIEW_KEYS[digit.parse::<usize>().expect("a digit") - 1];
            }
            "0" => {
                self.orbit = Orbit {
                    tilt: self.orbit.tilt,
                    azimuth: 0.0,
                    zoom: 1.0,
                }
            }
            "d" => {
                self.options.debug = match self.options.debug {
                    None => Some(DebugOutput::Uv),
                    Some(DebugOutput::Uv) => Some(DebugOutput::Normal),
                    Some(DebugOutput::Normal) => Some(DebugOutput::Samples),
                    Some(DebugOutput::Samples) => None,
                };
                eprintln!("debug output: {:?}", self.options.debug);
                return self.reload();
            }
            "l" => {
                self.options.space = match self.options.space {
                    None => Some(LightingSpace::Tangent),
                    Some(LightingSpace::Tangent) => Some(LightingSpace::World),
                    Some(_) => None,
                };
                eprintln!("lighting space: {:?} (none: the material's)", self.options.space);
                return self.reload();
            }
            _ => return,
        }
        if let Some(surface) = &self.window {
            surface.window.request_redraw();
        }
    }
}

/// The `debug: Samples` view's fetch counts as a heat map: black (none) through red and yellow
/// to white (`max`, the frame's most); uncovered pixels in the harness's clear colour. The raw
/// view writes counts into an 8-bit target, where every count above 0 saturates.
fn heat_map(counts: &harness::Frame, max: f32) -> image::RgbaImage {
    let clear = harness::CLEAR.map(|c| (c * 255.0).round() as u8);
    let mut image = image::RgbaImage::new(counts.width, counts.height);
    for (pixel, count) in image.pixels_mut().zip(&counts.pixels) {
        pixel.0 = if count[3] > 0.5 {
            let t = (count[0] / max.max(1.0)).clamp(0.0, 1.0) * 3.0;
            let ramp = [t, t - 1.0, t - 2.0].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            [ramp[0], ramp[1], ramp[2], 255]
        } else {
            clear
        };
    }
    image
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(surface) => {
                surface.window.request_redraw();
                self.window = Some(surface);
                self.update_title();
            }
            Err(error) => self.stop(event_loop, error),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(surface) = &mut self.window
                    && size.width > 0
                    && size.height > 0
                {
                    surface.config.width = size.width;
                    surface.config.height = size.height;
                    surface.surface.configure(&surface.gpu.device, &surface.config);
                    if self.error.is_none() {
                        surface.picture = None;
                    }
                    surface.window.request_redraw();
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(error) = self.redraw() {
                    // A wgpu error on a module that validated is relief's bug: report, don't hide.
                    return self.stop(event_loop, error);
                }
                self.update_title();
                if let Some(frames) = self.args.frames {
                    if self.frames >= frames {
                        return event_loop.exit();
                    }
                    if let Some(surface) = &self.window {
                        surface.window.request_redraw();
                    }
                }
            }
            WindowEvent::ModifiersChanged(modifiers) => self.modifiers = modifiers.state(),
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => {
                if state == ElementState::Released {
                    self.drag = None;
                } else {
                    self.drag = Some((f64::NAN, f64::NAN));
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let Some((x0, y0)) = self.drag else { return };
                self.drag = Some((position.x, position.y));
                if x0.is_nan() {
                    return;
                }
                let (dx, dy) = ((position.x - x0) as f32, (position.y - y0) as f32);
                if self.modifiers.shift_key() {
                    // Shift-drag: turn the first light about +Z and toward/away from the normal.
                    if let Some(light) = self.lights.first_mut() {
                        let dir = light.position.truncate().normalize_or(Vec3::Z);
                        let turned = Quat::from_rotation_z((dx * 0.5).to_radians()) * dir;
                        let side = Vec3::Z.cross(turned).normalize_or(Vec3::X);
                        let tilted = Quat::from_axis_angle(side, (dy * 0.5).to_radians()) * turned;
                        *light = Light::directional(if tilted.z > 0.02 { tilted } else { turned }, light.color);
                    }
                } else {
                    self.orbit.azimuth = (self.orbit.azimuth + dx * 0.5) % 360.0;
                    self.orbit.tilt = (self.orbit.tilt + dy * 0.3).clamp(-89.0, 89.0);
                }
                if let Some(surface) = &self.window {
                    surface.window.request_redraw();
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                self.orbit.zoom = (self.orbit.zoom * 0.9f32.powf(lines)).clamp(0.2, 5.0);
                if let Some(surface) = &self.window {
                    surface.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                self.key(&event.logical_key)
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.last_poll.elapsed() >= POLL {
            self.last_poll = Instant::now();
            let watched = match &self.error {
                Some(error) => &error.watched,
                None => &self.material.watched,
            };
            if Loaded::changed(watched) {
                self.reload();
            }
        }
        event_loop.set_control_flow(ControlFlow::WaitUntil(self.last_poll + POLL));
    }
}
