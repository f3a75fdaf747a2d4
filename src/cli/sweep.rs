//! `relief sweep`: measure every technique's uv error, image error, GPU time and height fetches
//! against the CPU ground truth, and write `sweep.csv`, `sweep.md`, `budget.md`, `per_fetch.md`, `rows.md`,
//! `sweep.svg` and `per_fetch.svg`.

use std::path::PathBuf;

use relief::measure::sweep::{self, SweepConfig};
use relief::measure::{Surface, Technique};
use relief::render;

/// One `--views` entry: an angle from the normal in [0, 89] degrees.
pub fn parse_view(text: &str) -> Result<f32, String> {
    let v: f32 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a view angle in degrees"))?;
    if (0.0..=89.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("view angle {v} is outside [0, 89] degrees"))
    }
}

/// One `--samples` entry: a fixed layer count, or a `MIN-MAX` range (`n = mix(max, min, |v.z|)`).
pub fn parse_samples(text: &str) -> Result<(u32, u32), String> {
    let cap = relief::material::MAX_SAMPLES;
    let t = text.trim();
    let count = |s: &str| -> Result<u32, String> {
        let n: u32 = s
            .trim()
            .parse()
            .map_err(|_| format!("`{t}` is not a layer count or a MIN-MAX range"))?;
        if (1..=cap).contains(&n) {
            Ok(n)
        } else {
            Err(format!("layer count {n} is outside 1..={cap}"))
        }
    };
    match t.split_once('-') {
        Some((min, max)) => {
            let (min, max) = (count(min)?, count(max)?);
            if min > max {
                return Err(format!("range {t}: the fewest layers ({min}) exceed the most ({max})"));
            }
            Ok((min, max))
        }
        None => count(t).map(|n| (n, n)),
    }
}

/// One `--refine` entry: relief's binary-search steps.
pub fn parse_refine(text: &str) -> Result<u32, String> {
    let cap = relief::material::MAX_REFINE_STEPS;
    let n: u32 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a step count"))?;
    if n <= cap {
        Ok(n)
    } else {
        Err(format!("{n} refinement steps is more than the cap of {cap}"))
    }
}

/// One `--techniques` entry: a technique's name as the CSV writes it.
pub fn parse_technique(text: &str) -> Result<Technique, String> {
    let t = text.trim();
    Technique::ALL.into_iter().find(|k| k.name() == t).ok_or_else(|| {
        let names: Vec<&str> = Technique::ALL.iter().map(|k| k.name()).collect();
        format!(
            "`{t}` is not a technique of the sweep; expected one of {}",
            names.join(", ")
        )
    })
}

/// A list option: `None` when it was not given.
fn given<T: Clone>(values: &[T]) -> Option<Vec<T>> {
    (!values.is_empty()).then(|| values.to_vec())
}

/// Arguments of `relief sweep`.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepArgs {
    /// Folder for sweep.csv, sweep.md, budget.md, per_fetch.md, rows.md, sweep.svg and
    /// per_fetch.svg (created if missing).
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
    /// Measure the height input of each of these materials (texture file or procedural image,
    /// channel, height or depth kind, scale and bias) instead of the built-in bumps and bricks.
    #[arg(long = "material", value_name = "FILE.ron", num_args = 1..)]
    pub materials: Vec<PathBuf>,
    /// View angles from the normal, in degrees (default: 0,30,60,75,85, or 0,60,85 with --quick).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_view)]
    pub views: Vec<f32>,
    /// Layer counts of the marching modes: fixed counts or MIN-MAX ranges, e.g. 4,8,16,1-16
    /// (default: 4,8,16,32,64,128, or 8,32 with --quick).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_samples)]
    pub samples: Vec<(u32, u32)>,
    /// Relief's refinement steps, e.g. 0,3,5 (default: 5, plus 0..=8 at 16 layers; 0,5 with --quick).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_refine)]
    pub refine: Vec<u32>,
    /// Measure only these techniques, e.g. relief,occlusion,cone,maxmip (default: all of
    /// normal, parallax, parallax_limited, steep, occlusion, relief, cone, maxmip).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_technique)]
    pub techniques: Vec<Technique>,
    /// View azimuths per angle, evenly spread over 360 degrees; uv errors and fetches aggregate
    /// them all, and the worst one's mean is reported too.
    #[arg(long, value_name = "N", default_value_t = sweep::DEFAULT_AZIMUTHS, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub azimuths: u32,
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
    config.apply(
        given(&args.views),
        given(&args.samples),
        given(&args.refine),
        args.azimuths,
    );
    config.configs = sweep::only(std::mem::take(&mut config.configs), &args.techniques);
    if !args.materials.is_empty() {
        config.surfaces = args
            .materials
            .iter()
            .map(|path| Surface::from_material(path))
            .collect::<Result<_, _>>()?;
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
        args.output
            .join("{sweep.csv,sweep.md,budget.md,per_fetch.md,rows.md,sweep.svg,per_fetch.svg}")
            .display()
    );
    Ok(args.output.clone())
}
