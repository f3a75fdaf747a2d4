//! Snapshot testing of a team's own permutations: every material under a folder, or every
//! permutation of a scene, as named snapshot files (WGSL, layout, optional back ends, renders at
//! chosen views), and the check of those files against references written earlier.
//!
//! [`collect`] builds the snapshots, [`run`] writes or checks them (what `relief snapshot` does)
//! and, with the `testing` cargo feature, `assert_snapshots` hands them to insta from a
//! downstream crate's test. Renders are judged by [`crate::render::diff_covered`] under
//! [`crate::render::tolerance::tolerance`]: the comparator and bounds relief's own render tests
//! use. What is written depends only on the files' paths relative to the folder (never the
//! checkout path, never the order the folder lists them in); render references already within
//! tolerance are left alone, so another adapter does not churn them. See docs/snapshots.md.

mod diff;
#[cfg(feature = "testing")]
mod kit;

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use crate::emit::{LayoutFormat, Target, layout_text};
use crate::render::{self, Camera, CoveredTolerance, Frame, Light, Projection, View};
use crate::{Compiled, SceneNeeds};

pub use diff::text_diff;
#[cfg(feature = "testing")]
pub use kit::assert_snapshots;

/// Side of every snapshot render, in pixels (as `tests/render_snapshots.rs`).
pub const RENDER_SIZE: u32 = 128;
/// Views rendered when none are given: frontal, and oblique where the parallax modes differ.
pub const DEFAULT_VIEWS: [f32; 2] = [0.0, 60.0];
/// Direction toward the light of material renders (a scene's permutations use its own lights).
pub const RENDER_LIGHT: [f32; 3] = [0.6, 0.5, 0.6];

/// What to snapshot for each permutation.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Views rendered on the built-in quad, in degrees from its normal (`[0, 90)`); empty: no
    /// renders, and no GPU is needed.
    pub views: Vec<f32>,
    /// Back ends written beside `NAME.wgsl` and `NAME.layout.ron` (which are always written).
    pub targets: Vec<Target>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            views: DEFAULT_VIEWS.to_vec(),
            targets: Vec::new(),
        }
    }
}

/// One snapshot file: its name in the snapshot folder and what it holds.
#[derive(Clone, Debug)]
pub struct Entry {
    /// File name in the snapshot folder (`sub__wall.wgsl`, `sub__wall@60.png`).
    pub name: String,
    /// The permutation it belongs to: the material's relative path (or the scene object names)
    /// and the permutation key.
    pub permutation: String,
    /// The content.
    pub content: Content,
}

/// What a snapshot holds.
#[derive(Clone, Debug)]
pub enum Content {
    /// Shader source or a layout, compared line by line.
    Text(String),
    /// SPIR-V words, compared byte for byte.
    Binary(Vec<u8>),
    /// A render (alpha 0 where nothing is drawn), judged on covered pixels under `tolerance`.
    Render {
        /// The frame as rendered.
        frame: Frame,
        /// The bounds of its technique class.
        tolerance: CoveredTolerance,
    },
}

/// Every `.ron` file under `dir`, subfolders included, sorted by their path relative to `dir`.
pub fn material_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for entry in entries {
            let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
            if path.is_dir() {
                walk(&path, out)?;
            } else if path.extension().is_some_and(|e| e == "ron") {
                out.push(path);
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    walk(dir, &mut files)?;
    // By the relative components, so the listing order and the checkout path never matter.
    files.sort_by_key(|path| stem_parts(path, dir));
    Ok(files)
}

/// A material's snapshot name: its path under `dir` without `.ron`, folders joined by `__`
/// (`compare/relief.ron` is `compare__relief`), so equal file names in two folders differ.
pub fn snapshot_stem(path: &Path, dir: &Path) -> String {
    stem_parts(path, dir).join("__")
}

fn stem_parts(path: &Path, dir: &Path) -> Vec<String> {
    let relative = path.strip_prefix(dir).unwrap_or(path).with_extension("");
    relative
        .components()
        .filter(|c| matches!(c, std::path::Component::Normal(_)))
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect()
}

/// The snapshot render of one permutation: the built-in quad at `view_deg`, 128x128, cleared to
/// alpha 0 so the PNG's alpha is the coverage.
pub fn render_view(
    gpu: &render::Gpu,
    compiled: &Compiled,
    view_deg: f32,
    lights: &[Light],
    environment: Option<render::GpuImage>,
) -> Result<Frame, String> {
    let quad = crate::surface::builtin("quad").expect("the built-in quad");
    let camera = Camera::tilted(view_deg, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
    // A picture as renderers make it: sRGB target (raw Rgba8 for debug views), mip chains,
    // anisotropic filtering.
    let format = render::figure::picture_format(compiled);
    let mut view = View::new(camera, lights.to_vec(), RENDER_SIZE, RENDER_SIZE, format);
    view.sampling = render::Sampling::DISPLAY;
    view.clear = [0.0; 4];
    view.environment = environment;
    render::render_material(gpu, compiled, &quad, Mat4::IDENTITY, &view).map_err(|e| e.to_string())
}

/// The one light of material renders.
pub fn material_lights() -> Vec<Light> {
    vec![Light::directional(Vec3::from_array(RENDER_LIGHT), Vec3::ONE)]
}

/// A permutation to snapshot: its name stem, what to call it in reports, the module, and how
/// to light it.
struct Permutation {
    stem: String,
    label: String,
    compiled: Compiled,
    lights: Vec<Light>,
    environment: Option<render::GpuImage>,
}

/// Every snapshot of `source` (a folder of materials, or a scene file), sorted by name.
/// Errors (a material or scene that does not compile, no adapter) are the user-facing report.
pub fn collect(source: &Path, options: &Options) -> Result<Vec<Entry>, String> {
    for &view in &options.views {
        if !(0.0..90.0).contains(&view) {
            return Err(format!(
                "view {view} is outside [0, 90) degrees from the surface normal"
            ));
        }
    }
    let permutations = if source.is_dir() {
        material_permutations(source)?
    } else {
        scene_permutations(source)?
    };
    let gpu = if options.views.is_empty() {
        None
    } else {
        Some(render::shared().map_err(|e| e.to_string())?)
    };
    let mut targets = options.targets.clone();
    targets.sort();
    targets.dedup();
    let mut entries = Vec::new();
    for p in &permutations {
        let text = |suffix: &str, text: String| Entry {
            name: format!("{}{suffix}", p.stem),
            permutation: p.label.clone(),
            content: Content::Text(text),
        };
        entries.push(text(".wgsl", p.compiled.wgsl.clone()));
        entries.push(text(".layout.ron", layout_text(&p.compiled, LayoutFormat::Ron)?));
        for &target in targets.iter().filter(|&&t| t != Target::Wgsl) {
            let files = crate::emit::write_target(&p.compiled, target).map_err(|e| format!("{}: {e}", p.label))?;
            for (suffix, bytes) in files {
                let name = format!("{}{suffix}", p.stem);
                let content = match String::from_utf8(bytes) {
                    Ok(text) if target != Target::Spirv => Content::Text(text),
                    Ok(text) => Content::Binary(text.into_bytes()),
                    Err(e) => Content::Binary(e.into_bytes()),
                };
                entries.push(Entry {
                    name,
                    permutation: p.label.clone(),
                    content,
                });
            }
        }
        if let Some(gpu) = gpu {
            for &view in &options.views {
                let frame = render_view(gpu, &p.compiled, view, &p.lights, p.environment.clone())
                    .map_err(|e| format!("{} at {view} degrees: {e}", p.label))?;
                let grazing = view >= render::tolerance::GRAZING_DEG;
                entries.push(Entry {
                    name: format!("{}@{view}.png", p.stem),
                    permutation: p.label.clone(),
                    content: Content::Render {
                        frame,
                        // The linear bounds, on encoded pictures too: GPU against GPU, they are what
                        // separates a driver from a real change (docs/snapshots.md measures
                        // lavapipe against llvmpipe GL under them), with one 8-bit level of tile
                        // bias for a reference drawn on another CPU; the looser sRGB bounds are
                        // for GPU against the CPU reference.
                        tolerance: render::tolerance::reference_tolerance(&p.compiled.plan, grazing),
                    },
                });
            }
        }
    }
    entries.sort_by(|a, b| a.name.cmp(&b.name));
    if let Some(pair) = entries.windows(2).find(|w| w[0].name == w[1].name) {
        return Err(format!(
            "two snapshots would both be named {} ({} and {}): rename one material",
            pair[0].name, pair[0].permutation, pair[1].permutation
        ));
    }
    Ok(entries)
}

fn material_permutations(dir: &Path) -> Result<Vec<Permutation>, String> {
    let files = material_files(dir)?;
    if files.is_empty() {
        return Err(format!(
            "{}: no .ron material in this folder or below it",
            dir.display()
        ));
    }
    files
        .iter()
        .map(|file| {
            let compiled = crate::compile_file(file, SceneNeeds::default()).map_err(|e| crate::material::report(&e))?;
            let relative = stem_parts(file, dir).join("/");
            Ok(Permutation {
                stem: snapshot_stem(file, dir),
                label: format!("{relative}.ron [{}]", compiled.key()),
                compiled,
                lights: material_lights(),
                environment: None,
            })
        })
        .collect()
}

fn scene_permutations(path: &Path) -> Result<Vec<Permutation>, String> {
    let scene = crate::scene::load_scene(path).map_err(|e| crate::material::report(&e))?;
    let plan = crate::scene::plan_scene(&scene).map_err(|e| crate::material::report(&e))?;
    let lights = render::scene::scene_lights(&plan);
    let environment = render::scene::scene_environment(&plan, &scene.base_dir())?;
    Ok(plan
        .permutations
        .iter()
        .enumerate()
        .map(|(i, (key, compiled))| {
            let objects: Vec<&str> = plan
                .objects
                .iter()
                .filter(|o| o.permutation == i)
                .map(|o| o.name.as_str())
                .collect();
            Permutation {
                stem: crate::scene::file_stem(&key.to_string()),
                label: format!("{} [{key}]", objects.join(", ")),
                compiled: compiled.clone(),
                lights: lights.clone(),
                environment: environment.clone(),
            }
        })
        .collect())
}

/// Whether [`run`] writes references or checks against them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Write every snapshot that is missing or changed; keep renders within tolerance as they are.
    Write,
    /// Compare only; write nothing but `-actual` and `-difference` PNGs of changed renders.
    Check,
}

/// How one snapshot file stands against the folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Equal text or bytes, or a render within its tolerance.
    Unchanged,
    /// No reference yet (written in [`Mode::Write`]).
    New,
    /// Differs; the text says how (a text diff, or the render statistics and the PNGs written).
    Changed(String),
    /// A reference no permutation produces any more (reported, never deleted).
    Removed,
}

/// One snapshot's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// File name in the snapshot folder.
    pub name: String,
    /// The permutation it belongs to (empty for [`Status::Removed`]).
    pub permutation: String,
    /// What was found.
    pub status: Status,
    /// For a render with a reference: how it differs from it, covered pixels only.
    pub render_diff: Option<render::CoveredDiff>,
}

/// Snapshot files that [`run`] reads as its own: what a stale reference looks like.
const SNAPSHOT_SUFFIXES: [&str; 7] = [".wgsl", ".layout.ron", ".spv", ".glsl", ".hlsl", ".metal", ".png"];

/// Writes (`Mode::Write`) or checks (`Mode::Check`) every snapshot of `source` in the folder
/// `snapshots`. Returns every outcome, sorted by name; in check mode anything but
/// [`Status::Unchanged`] is a failure.
pub fn run(source: &Path, snapshots: &Path, options: &Options, mode: Mode) -> Result<Vec<Outcome>, String> {
    let entries = collect(source, options)?;
    if mode == Mode::Write {
        std::fs::create_dir_all(snapshots).map_err(|e| format!("{}: {e}", snapshots.display()))?;
    }
    let mut outcomes = Vec::new();
    for entry in &entries {
        let path = snapshots.join(&entry.name);
        let status = compare(entry, &path)?;
        let render_diff = render_diff(entry, &path);
        if mode == Mode::Write && status != Status::Unchanged {
            write(entry, &path)?;
        }
        outcomes.push(Outcome {
            name: entry.name.clone(),
            permutation: entry.permutation.clone(),
            status,
            render_diff,
        });
    }
    for name in existing_snapshots(snapshots) {
        if entries.binary_search_by(|e| e.name.as_str().cmp(&name)).is_err() {
            outcomes.push(Outcome {
                name,
                permutation: String::new(),
                status: Status::Removed,
                render_diff: None,
            });
        }
    }
    outcomes.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(outcomes)
}

/// The snapshot-like files of the folder (without the `-actual` / `-difference` PNGs), sorted.
fn existing_snapshots(dir: &Path) -> Vec<String> {
    let Ok(read) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = read
        .flatten()
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .filter(|n| SNAPSHOT_SUFFIXES.iter().any(|s| n.ends_with(s)))
        .filter(|n| !n.ends_with("-actual.png") && !n.ends_with("-difference.png"))
        .collect();
    names.sort();
    names
}

/// The covered-pixel difference of a render from its reference, when both exist and agree in size.
fn render_diff(entry: &Entry, reference_png: &Path) -> Option<render::CoveredDiff> {
    match &entry.content {
        Content::Render { frame, tolerance } => covered_diff(frame, reference_png, tolerance.cluster_threshold),
        _ => None,
    }
}

/// How `entry` stands against the reference at `path`. A changed render writes its
/// `-actual` and `-difference` PNGs beside the reference (a match removes stale ones).
fn compare(entry: &Entry, path: &Path) -> Result<Status, String> {
    if !path.exists() {
        return Ok(Status::New);
    }
    let read = || std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()));
    Ok(match &entry.content {
        Content::Text(text) => {
            let reference = String::from_utf8_lossy(&read()?).into_owned();
            if reference == *text {
                Status::Unchanged
            } else {
                Status::Changed(text_diff(&reference, text, 3, 60))
            }
        }
        Content::Binary(bytes) => {
            let reference = read()?;
            if reference == *bytes {
                Status::Unchanged
            } else {
                let first = reference.iter().zip(bytes).position(|(a, b)| a != b);
                let at = first.unwrap_or(reference.len().min(bytes.len()));
                Status::Changed(format!(
                    "{} bytes, reference {} bytes; first difference at byte {at} (the text targets show where)",
                    bytes.len(),
                    reference.len()
                ))
            }
        }
        // The reference exists, so this only compares (it writes a reference only when missing).
        Content::Render { frame, tolerance } => {
            match render::check_covered_against_reference(frame, path, *tolerance) {
                Ok(_) => Status::Unchanged,
                Err(why) => Status::Changed(render_change(frame, path, tolerance).unwrap_or(why)),
            }
        }
    })
}

/// The covered-pixel statistics of a changed render, each beside its bound (`None` when the
/// sizes differ: the comparator's own message says so).
fn render_change(frame: &Frame, reference_png: &Path, tol: &CoveredTolerance) -> Option<String> {
    let d = covered_diff(frame, reference_png, tol.cluster_threshold)?;
    let stem = reference_png.file_stem()?.to_string_lossy().into_owned();
    // (name, value, bound, whether it is a count of pixels)
    let rows = [
        (
            "coverage mismatch",
            d.coverage_mismatch as f32,
            tol.coverage_mismatch as f32,
            true,
        ),
        ("mean", d.mean, tol.mean, false),
        ("p99", d.p99, tol.p99, false),
        ("max", d.max, tol.max, false),
        ("tile bias", d.tile_bias, tol.tile_bias, false),
        (
            "3x3 clusters over the cluster threshold",
            d.clusters as f32,
            tol.clusters as f32,
            true,
        ),
    ];
    let mut lines = vec![format!(
        "covered pixels {} of {RENDER_SIZE}x{RENDER_SIZE}; bounds exceeded: {}",
        d.covered,
        tol.exceeded(&d).join(", ")
    )];
    for (name, value, bound, count) in rows {
        let over = if value > bound { "  <- over" } else { "" };
        lines.push(if count {
            format!("{name} {value} (bound {bound}){over}")
        } else {
            format!("{name} {value:.2e} (bound {bound:.2e}){over}")
        });
    }
    lines.push(format!(
        "wrote {stem}-actual.png and {stem}-difference.png (differences x{}) beside it",
        render::compare::DIFFERENCE_AMPLIFICATION
    ));
    Some(lines.join("\n"))
}

/// [`render::diff_covered`] of `frame` (quantised to 8 bits, as it would be saved) against the
/// PNG at `reference_png`, when it can be read and has the frame's size.
fn covered_diff(frame: &Frame, reference_png: &Path, cluster_threshold: f32) -> Option<render::CoveredDiff> {
    let reference = render::compare::load_reference(reference_png).ok()?;
    let actual = Frame::from_rgba8_image(&frame.to_rgba8_image());
    ((actual.width, actual.height) == (reference.width, reference.height))
        .then(|| render::diff_covered(&actual, &reference, cluster_threshold))
}

fn write(entry: &Entry, path: &Path) -> Result<(), String> {
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    match &entry.content {
        Content::Text(text) => std::fs::write(path, text).map_err(io),
        Content::Binary(bytes) => std::fs::write(path, bytes).map_err(io),
        Content::Render { frame, .. } => {
            frame.save_png(path).map_err(|e| format!("{}: {e}", path.display()))?;
            for suffix in ["actual", "difference"] {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let _ = std::fs::remove_file(path.with_file_name(format!("{stem}-{suffix}.png")));
            }
            Ok(())
        }
    }
}
