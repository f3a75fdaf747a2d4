//! `relief sweep`: measure every technique's uv error, image error, GPU time and height fetches
//! against the CPU ground truth, and write `sweep.csv`, `sweep.md`, `budget.md` and `sweep.svg`.

use std::path::PathBuf;

use relief::measure::sweep::{self, SweepConfig};
use relief::render;

/// Arguments of `relief sweep`.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepArgs {
    /// Folder for sweep.csv, sweep.md, budget.md and sweep.svg (created if missing).
    #[arg(short = 'o', long = "output", value_name = "DIR", default_value = "out/sweep")]
    pub output: PathBuf,
    /// A smoke run: sample counts 8 and 32, relief with 0 and 5 refinement steps, views 0, 60
    /// and 85 degrees, 128x128 error frames, 10 timed frames at 256x256 (under two minutes on
    /// lavapipe). Without it: counts 4, 8, 16, 32, 64, 128 (relief with 5 steps, and with 0..=8
    /// steps at 16 layers), views 0, 30, 60, 75, 85,
    /// 256x256 error frames against a 512-cell displaced grid, 30 timed frames at 1024x1024.
    #[arg(long)]
    pub quick: bool,
    /// Edge of the square timed frames, 16..=4096 (default: 1024, or 256 with --quick).
    #[arg(long, value_name = "PIXELS", value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub timing_size: Option<u32>,
    /// Frames timed per permutation and per baseline, 1..=1000 (default: 30, or 10 with --quick).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub timing_frames: Option<u32>,
    /// Print the adapter (name, backend, driver) and exit without measuring.
    #[arg(long)]
    pub adapter: bool,
}

/// Runs the sweep with a progress bar; returns the output folder.
pub fn run(args: &SweepArgs) -> Result<PathBuf, String> {
    if !args.adapter {
        // An output folder that cannot be made fails now, not after the whole sweep.
        std::fs::create_dir_all(&args.output).map_err(|e| format!("{}: {e}", args.output.display()))?;
    }
    let gpu = render::Gpu::new().map_err(|e| e.to_string())?;
    let adapter = sweep::adapter_description(&gpu);
    eprintln!("adapter: {adapter}");
    if args.adapter {
        return Ok(args.output.clone());
    }
    if !gpu.timestamps {
        eprintln!(
            "warning: {} has no timestamp queries; time_ratio will be NaN",
            gpu.adapter_info.name
        );
    }
    let mut config = if args.quick {
        SweepConfig::quick()
    } else {
        SweepConfig::full()
    };
    if let Some(size) = args.timing_size {
        config.timing_size = size;
    }
    if let Some(frames) = args.timing_frames {
        config.timing_frames = frames;
    }
    let bar = indicatif::ProgressBar::new(config.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} eta {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    // Without a terminal (nohup, CI) indicatif draws nothing: log each row instead.
    let hidden = bar.is_hidden();
    let mut done = 0;
    let result = sweep::run(&gpu, &config, |label| {
        done += 1;
        if hidden {
            eprintln!("[{done}/{}] {label}", config.len());
        }
        bar.set_message(label.to_string());
        bar.inc(1);
    });
    bar.finish_and_clear();
    let result = result?;
    sweep::write_outputs(&result, &args.output)?;
    eprintln!(
        "{} rows in {:.1} s -> {}",
        result.rows.len(),
        result.duration.as_secs_f64(),
        args.output.join("{sweep.csv,sweep.md,budget.md,sweep.svg}").display()
    );
    Ok(args.output.clone())
}
