//! `relief build` and `relief permutations`: a scene to exactly the modules it needs.

use std::path::PathBuf;

use relief::emit::{LayoutFormat, layout_text};
use relief::material::report;
use relief::scene::{Scene, ScenePlan, load_scene, manifest_text, permutations_text, plan_scene};

use super::compile::write;

#[derive(Clone, Debug, clap::Args)]
pub struct BuildArgs {
    /// Scene file (`.ron`); material paths in it are relative to it.
    pub scene: PathBuf,
    /// Output folder for KEY.wgsl, KEY.layout.* and manifest.ron; created if missing.
    #[arg(short, long, default_value = "out")]
    pub output: PathBuf,
    /// Format of each `KEY.layout.*`.
    #[arg(long, value_enum, default_value_t = LayoutFormat::Ron)]
    pub layout_format: LayoutFormat,
    /// Error budget in screen pixels (p95 of each object's uv error): chooses each object's
    /// technique and samples from the scene's cameras; replaces the scene's `quality.budget_px`.
    #[arg(long, value_name = "PIXELS", allow_negative_numbers = true)]
    pub budget_px: Option<f32>,
}

#[derive(Clone, Debug, clap::Args)]
pub struct PermutationsArgs {
    /// Scene file (`.ron`).
    pub scene: PathBuf,
    /// Error budget in screen pixels, as for `relief build`.
    #[arg(long, value_name = "PIXELS", allow_negative_numbers = true)]
    pub budget_px: Option<f32>,
}

/// Loads and plans a scene under an optional budget, printing the budget's warnings.
pub fn load(
    path: &std::path::Path,
    budget_px: Option<f32>,
    resolution: Option<[u32; 2]>,
) -> Result<(Scene, ScenePlan), String> {
    let mut scene = load_scene(path).map_err(|e| report(&e))?;
    scene
        .set_budget(budget_px, resolution)
        .map_err(|e| format!("error: {e}\n"))?;
    let plan = plan_scene(&scene).map_err(|e| report(&e))?;
    for warning in &plan.quality.warnings {
        eprintln!("warning: {warning}");
    }
    Ok((scene, plan))
}

/// Writes every module the scene needs, its layout and `manifest.ron`. Returns false if the
/// scene failed (the error is already printed).
pub fn build(args: &BuildArgs) -> Result<bool, String> {
    let (scene, plan) = match load(&args.scene, args.budget_px, None) {
        Ok(loaded) => loaded,
        Err(text) => {
            eprint!("{text}");
            return Ok(false);
        }
    };
    std::fs::create_dir_all(&args.output).map_err(|e| format!("{}: {e}", args.output.display()))?;
    let extension = args.layout_format.extension();
    let manifest = plan.manifest(&scene, extension);
    for ((_, compiled), entry) in plan.permutations.iter().zip(&manifest.permutations) {
        write(&args.output.join(&entry.module), compiled.wgsl.as_bytes())?;
        write(
            &args.output.join(&entry.layout),
            layout_text(compiled, args.layout_format)?.as_bytes(),
        )?;
        eprintln!("module {} for {}", entry.module, entry.objects.join(", "));
    }
    let text = manifest_text(&scene, &plan, extension)?;
    write(&args.output.join("manifest.ron"), text.as_bytes())?;
    eprintln!(
        "built {}: {} objects, {} permutations -> {}",
        args.scene.display(),
        plan.objects.len(),
        plan.permutations.len(),
        args.output.join("manifest.ron").display()
    );
    Ok(true)
}

/// Prints the permutation report. Returns false if the scene failed.
pub fn permutations(args: &PermutationsArgs) -> bool {
    match load(&args.scene, args.budget_px, None) {
        Ok((_, plan)) => {
            print!("{}", permutations_text(&plan));
            true
        }
        Err(text) => {
            eprint!("{text}");
            false
        }
    }
}
