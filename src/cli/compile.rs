//! `relief compile` and `relief check`: materials to validated modules and their layouts.

use std::path::{Path, PathBuf};

use crate::SceneNeeds;

/// Output format of the layout description.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutFormat {
    #[default]
    Ron,
    Json,
}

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
    pub fn needs(&self) -> SceneNeeds {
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
    #[arg(long = "target", value_enum, default_values_t = [crate::emit::Target::Wgsl])]
    pub targets: Vec<crate::emit::Target>,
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

/// What an engine reads next to the WGSL: the permutation and its interface.
#[derive(serde::Serialize)]
struct LayoutFile<'a> {
    name: &'a str,
    key: String,
    lighting_space: String,
    lights: u32,
    textures: Vec<TextureFile>,
    params: Vec<(&'a str, Vec<f32>)>,
    layout: &'a crate::emit::Layout,
}

#[derive(serde::Serialize)]
struct TextureFile {
    binding: u32,
    variable: String,
    texture: String,
    roles: Vec<&'static str>,
}

/// Writes each `--target`'s files and `NAME.layout.{ron,json}` for each material. Returns how
/// many failed.
pub fn compile(args: &CompileArgs) -> Result<usize, String> {
    std::fs::create_dir_all(&args.output).map_err(|e| format!("{}: {e}", args.output.display()))?;
    let mut failed = 0;
    for path in &expand(&args.materials)? {
        match crate::compile_file(path, args.needs.needs()) {
            Ok(compiled) => {
                let name = &compiled.plan.name;
                // Write every target or none: a writer failure is reported like a compile error.
                let mut files = Vec::new();
                let mut targets = args.targets.clone();
                targets.sort();
                targets.dedup();
                for target in targets {
                    match crate::emit::write_target(&compiled, target) {
                        Ok(written) => files.extend(written),
                        Err(error) => {
                            files.clear();
                            failed += 1;
                            eprint!("{}", report(&crate::Error::Internal(error.to_string())));
                            break;
                        }
                    }
                }
                if files.is_empty() {
                    continue;
                }
                let layout = layout_text(&compiled, args.layout_format)?;
                let extension = match args.layout_format {
                    LayoutFormat::Ron => "ron",
                    LayoutFormat::Json => "json",
                };
                let layout_path = args.output.join(format!("{name}.layout.{extension}"));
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
        match crate::compile_file(path, args.needs.needs()) {
            Ok(compiled) => eprintln!("ok {} ({})", path.display(), compiled.key()),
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
            out.extend(crate::material::ron_files(path).map_err(|e| format!("{}: {e}", path.display()))?);
        } else {
            out.push(path.clone());
        }
    }
    Ok(out)
}

/// The text a user sees for an error: diagnostics render with source lines and carets.
pub fn report(error: &crate::Error) -> String {
    match error {
        crate::Error::Material(diagnostics) => diagnostics.render(),
        other => format!("error: {other}\n"),
    }
}

pub fn layout_text(compiled: &crate::Compiled, format: LayoutFormat) -> Result<String, String> {
    let plan = &compiled.plan;
    let file = LayoutFile {
        name: &plan.name,
        key: plan.key.to_string(),
        lighting_space: format!("{:?}", plan.key.lighting),
        lights: plan.key.lights,
        textures: plan
            .textures
            .iter()
            .map(|t| TextureFile {
                binding: t.binding,
                variable: t.variable(),
                texture: t.texture.clone(),
                roles: t.roles.iter().map(|r| r.name()).collect(),
            })
            .collect(),
        params: plan
            .params
            .iter()
            .map(|p| {
                (
                    p.name.name(),
                    match p.value {
                        crate::plan::ParamValue::F32(v) => vec![v],
                        crate::plan::ParamValue::Vec4(v) => v.to_vec(),
                    },
                )
            })
            .collect(),
        layout: &compiled.layout,
    };
    match format {
        LayoutFormat::Ron => {
            ron::ser::to_string_pretty(&file, ron::ser::PrettyConfig::default()).map_err(|e| e.to_string())
        }
        LayoutFormat::Json => serde_json::to_string_pretty(&file).map_err(|e| e.to_string()),
    }
}

pub fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}
