//! `relief import`: a glTF model's materials as RON, its textures and a scene that draws it.

use std::path::PathBuf;

use relief::import::{ImportOptions, import_gltf};

#[derive(Clone, Debug, clap::Args)]
pub struct ImportArgs {
    /// The model: a `.gltf` (with its buffers and images) or a `.glb`.
    pub model: PathBuf,
    /// Output folder for one NAME.ron per glTF material, textures/ and scene.ron; created if
    /// missing.
    #[arg(short, long)]
    pub output: PathBuf,
    /// A height map (PNG or JPEG, R, white high) every material gets as relief mapping; glTF
    /// has no height map of its own.
    #[arg(long, value_name = "TEXTURE")]
    pub height: Option<PathBuf>,
}

pub fn run(args: &ImportArgs) -> Result<(), String> {
    let ext = args.model.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "gltf" && ext != "glb" {
        return Err(format!("{}: expected a .gltf or .glb file", args.model.display()));
    }
    let options = ImportOptions {
        height: args.height.clone(),
    };
    let report = import_gltf(&args.model, &args.output, &options).map_err(|e| e.to_string())?;
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    eprintln!(
        "imported {}: {} materials, {} objects, {} files -> {} (relief render --scene {})",
        args.model.display(),
        report.materials,
        report.objects,
        report.written.len(),
        args.output.display(),
        report.scene.display()
    );
    Ok(())
}
