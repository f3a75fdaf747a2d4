//! `relief compile` and `relief check`: materials to validated modules and their layouts.

use std::path::{Path, PathBuf};

use relief::SceneNeeds;
use relief::emit::{LayoutFormat, layout_text};
use relief::material::report;

/// Options that decide the permutation beyond the material file (a scene decides these).
#[derive(Clone, Debug, clap::Args)]
pub struct NeedsArgs {
    /// Number of lights the module is compiled for.
    #[arg(long, default_value_t = 1)]
    pub lights: u32,
    /// Add an environment reflection (forces world-space lighting under `Auto`).
    #[arg(long)]
    pub reflections: bool,
}

impl NeedsArgs {
    fn needs(&self) -> SceneNeeds {
        SceneNeeds {
            lights: self.lights,
            reflections: self.reflections,
        }
    }
}

#[derive(Clone, Debug, clap::Args)]
pub struct CompileArgs {
    /// Material files (`.ron`), or folders of them.
    #[arg(required = true)]
    pub materials: Vec<PathBuf>,
    /// Output folder; created if missing.
    #[arg(short, long, default_value = "out")]
    pub output: PathBuf,
    /// Format of `NAME.layout.*`.
    #[arg(long, value_enum, default_value_t = LayoutFormat::Ron)]
    pub layout_format: LayoutFormat,
    /// Back end to write, repeatable: wgsl (NAME.wgsl), spirv (NAME.spv, SPIR-V 1.0), glsl
    /// (NAME.vert.glsl and NAME.frag.glsl, GLSL 450 core), hlsl (NAME.hlsl, shader model 5.1),
    /// msl (NAME.metal, MSL 2.0). All are written from the same validated module.
    #[arg(long = "target", value_enum, default_values_t = [relief::emit::Target::Wgsl])]
    pub targets: Vec<relief::emit::Target>,
    #[command(flatten)]
    pub needs: NeedsArgs,
}

#[derive(Clone, Debug, clap::Args)]
pub struct CheckArgs {
    /// Material files (`.ron`), or folders of them.
    #[arg(required = true)]
    pub materials: Vec<PathBuf>,
    #[command(flatten)]
    pub needs: NeedsArgs,
}

/// Writes each `--target`'s files and `NAME.layout.{ron,json}` for each material. Returns how
/// many failed.
pub fn compile(args: &CompileArgs) -> Result<usize, String> {
    std::fs::create_dir_all(&args.output).map_err(|e| format!("{}: {e}", args.output.display()))?;
    let mut failed = 0;
    for path in &expand(&args.materials)? {
        match relief::compile_file(path, args.needs.needs()) {
            Ok(compiled) => {
                let name = &compiled.plan.name;
                // Write every target or none: a writer failure is reported like a compile error.
                let mut files = Vec::new();
                let mut targets = args.targets.clone();
                targets.sort();
                targets.dedup();
                for target in targets {
                    match relief::emit::write_target(&compiled, target) {
                        Ok(written) => files.extend(written),
                        Err(error) => {
                            files.clear();
                            failed += 1;
                            eprint!("{}", report(&relief::Error::Internal(error.to_string())));
                            break;
                        }
                    }
                }
                if files.is_empty() {
                    continue;
                }
                let layout = layout_text(&compiled, args.layout_format)?;
                let layout_path = args
                    .output
                    .join(format!("{name}.layout.{}", args.layout_format.extension()));
                let mut written = Vec::new();
                for (suffix, bytes) in &files {
                    let file_path = args.output.join(format!("{name}{suffix}"));
                    write(&file_path, bytes)?;
                    written.push(file_path.display().to_string());
                }
                write(&layout_path, layout.as_bytes())?;
                eprintln!(
                    "compiled {} -> {} ({})",
                    path.display(),
                    written.join(", "),
                    compiled.key()
                );
            }
            Err(error) => {
                failed += 1;
                eprint!("{}", report(&error));
            }
        }
    }
    Ok(failed)
}

/// Checks each material without writing anything. Returns how many failed.
pub fn check(args: &CheckArgs) -> usize {
    let mut failed = 0;
    let paths = match expand(&args.materials) {
        Ok(paths) => paths,
        Err(message) => {
            eprintln!("error: {message}");
            return 1;
        }
    };
    for path in &paths {
        match relief::compile_file(path, args.needs.needs()) {
            Ok(compiled) => {
                eprintln!("ok {} ({})", path.display(), compiled.key());
                // What is legal but probably a mistake (a graph node no slot reads).
                if let (Ok(source), Ok(checked)) =
                    (std::fs::read_to_string(path), relief::material::load_material(path))
                {
                    let file = path.display().to_string();
                    eprint!(
                        "{}",
                        relief::material::render_warnings(&file, &source, &checked.warnings)
                    );
                }
            }
            Err(error) => {
                failed += 1;
                eprint!("{}", report(&error));
            }
        }
    }
    failed
}

/// Material paths with every folder replaced by its `.ron` files (sorted).
fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for path in paths {
        if path.is_dir() {
            out.extend(relief::material::ron_files(path).map_err(|e| format!("{}: {e}", path.display()))?);
        } else {
            out.push(path.clone());
        }
    }
    Ok(out)
}

/// Writes a file, naming it in the error.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}
