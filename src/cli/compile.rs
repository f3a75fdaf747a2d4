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
    /// What to write: the shader modules of `--target` with their layouts, or the surface-function
    /// library (`NAME.library.wgsl`: `relief_uv`, `relief_normal_ts`... for an engine's own
    /// shader; it binds nothing, so it has no layout and only WGSL).
    #[arg(long, value_enum, default_value_t = Emit::Module)]
    pub emit: Emit,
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

/// What `relief compile` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// The modules (`--target`) and `NAME.layout.*`.
    Module,
    /// `NAME.library.wgsl`, the surface-function library (README, "Using relief from an engine").
    Library,
}

/// Writes each `--target`'s files and `NAME.layout.{ron,json}` for each material (or, with
/// `--emit library`, its library). Returns how many failed.
pub fn compile(args: &CompileArgs) -> Result<usize, String> {
    if args.emit == Emit::Library && args.targets != [relief::emit::Target::Wgsl] {
        clap::Error::raw(
            clap::error::ErrorKind::ArgumentConflict,
            "--emit library writes WGSL only: leave out --target\n",
        )
        .exit();
    }
    std::fs::create_dir_all(&args.output).map_err(|e| format!("{}: {e}", args.output.display()))?;
    if args.emit == Emit::Library {
        return compile_libraries(args);
    }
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
                print_warnings(path);
            }
            Err(error) => {
                failed += 1;
                eprint!("{}", report(&error));
            }
        }
    }
    Ok(failed)
}

/// Writes `NAME.library.wgsl` for each material. Returns how many failed.
fn compile_libraries(args: &CompileArgs) -> Result<usize, String> {
    let mut failed = 0;
    for path in &expand(&args.materials)? {
        let library = relief::compile_file(path, args.needs.needs())
            .and_then(|compiled| Ok((relief::compile_library(compiled.key())?, compiled)));
        match library {
            Ok((library, compiled)) => {
                let file_path = args.output.join(format!("{}.library.wgsl", compiled.plan.name));
                write(&file_path, library.wgsl.as_bytes())?;
                eprintln!(
                    "compiled {} -> {} ({})",
                    path.display(),
                    file_path.display(),
                    compiled.key()
                );
                print_warnings(path);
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
                print_warnings(path);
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

/// Prints what is legal but probably a mistake in a material that compiled (a graph node no
/// slot reads, a height graph that leaves the marches' range).
fn print_warnings(path: &Path) {
    if let (Ok(source), Ok(checked)) = (std::fs::read_to_string(path), relief::material::load_material(path)) {
        let file = path.display().to_string();
        eprint!(
            "{}",
            relief::material::render_warnings(&file, &source, &checked.warnings)
        );
    }
}
