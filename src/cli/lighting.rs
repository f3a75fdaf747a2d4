//! `relief lighting-cost`: GPU frame time of tangent- versus world-space lighting for 1 to 16
//! lights, the measurement behind `plan::AUTO_TANGENT_SPACE_MAX_LIGHTS`.

use relief::material::MAX_LIGHTS;
use relief::measure::lighting_cost::{LightingCostConfig, lighting_cost_table};
use relief::render;

#[derive(Clone, Debug, clap::Args)]
pub struct LightingCostArgs {
    /// Frames timed per configuration (the median is reported).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: u32,
    /// Edge of the square target, in pixels.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub size: u32,
    /// Grid resolution of the lit surface (2 n^2 triangles): vertex work grows with it.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub grid: u32,
    /// Write the markdown table here as well as to stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
}

pub fn run(args: &LightingCostArgs) -> Result<(), String> {
    // An output that cannot be written fails now, not after the measurement.
    let output = super::create_output(args.output.as_deref())?;
    let gpu = render::shared().map_err(|e| e.to_string())?;
    let config = LightingCostConfig {
        frames: args.frames,
        size: args.size,
        grid: args.grid,
    };
    let table = lighting_cost_table(gpu, &config, |lights| eprint!("\rlights {lights:2}/{MAX_LIGHTS}"))?;
    eprintln!();
    print!("{table}");
    if let Some((path, mut file)) = output {
        std::io::Write::write_all(&mut file, table.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
