//! `relief permutation-cost`: GPU frame time of each material's minimal module against the uber
//! shader (`templates/uber.wgsl`) switched, through its uniforms, to the same technique.

use std::path::PathBuf;

use relief::measure::permutation_cost::permutation_cost_table;
use relief::render;

#[derive(Clone, Debug, clap::Args)]
pub struct PermutationCostArgs {
    /// Frames timed per module (the median is reported).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: u32,
    /// Edge of the square target, in pixels.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub size: u32,
    /// Folder of materials to measure (every `.ron` in it).
    #[arg(long, default_value = "materials")]
    pub materials: PathBuf,
    /// Write the markdown table here as well as to stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: &PermutationCostArgs) -> Result<(), String> {
    // An output that cannot be written fails now, not after the measurement.
    let output = super::create_output(args.output.as_deref())?;
    let files =
        relief::material::ron_files(&args.materials).map_err(|e| format!("{}: {e}", args.materials.display()))?;
    let gpu = render::shared().map_err(|e| e.to_string())?;
    let count = files.len();
    let table = permutation_cost_table(gpu, &files, args.frames, args.size, |i, name| {
        eprint!("\r{:2}/{count} {name:40}", i + 1)
    })?;
    eprintln!();
    print!("{table}");
    if let Some((path, mut file)) = output {
        std::io::Write::write_all(&mut file, table.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
