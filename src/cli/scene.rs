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
}

#[derive(Clone, Debug, clap::Args)]
pub struct PermutationsArgs {
    /// Scene file (`.ron`).
    pub scene: PathBuf,
}

fn load(path: &std::path::Path) -> Result<(Scene, ScenePlan), String> {
    let scene = load_scene(path).map_err(|e| report(&e))?;
    let plan = plan_scene(&scene).map_err(|e| report(&e))?;
    Ok((scene, plan))
}

/// Writes every module the scene needs, its layout and `manifest.ron`. Returns false if the
/// scene failed (the error is already printed).
pub fn build(args: &BuildArgs) -> Result<bool, String> {
    let (scene, plan) = match load(&args.scene) {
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
    match load(&args.scene) {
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
