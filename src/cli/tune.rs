//! `relief tune`: the cheapest marching setting under a uv error budget on a material's own
//! height map, printed as a table; `-o` writes the material with it.

use std::path::PathBuf;

use relief::measure::Surface;
use relief::measure::tune::{self, TuneConfig};
use relief::render;

use super::sweep::parse_view;

/// Arguments of `relief tune`.
#[derive(Clone, Debug, clap::Args)]
pub struct TuneArgs {
    /// The material whose height input (texture, channel, kind, scale, bias) is measured.
    #[arg(value_name = "MATERIAL.ron")]
    pub material: PathBuf,
    /// The uv error budget in texels: the 95th percentile at every view must stay under it.
    #[arg(long, value_name = "TEXELS", allow_negative_numbers = true)]
    pub budget: f32,
    /// View angles from the normal, in degrees.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_view, default_value = "0,30,60,75,85")]
    pub views: Vec<f32>,
    /// Azimuths per view, evenly spread over 360 degrees.
    #[arg(long, value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub azimuths: u32,
    /// Try only these techniques, e.g. occlusion,relief (default: steep, occlusion, relief, cone,
    /// maxmip; a graph height takes neither cone nor maxmip).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = super::sweep::parse_technique)]
    pub techniques: Vec<relief::measure::Technique>,
    /// Write the material with the chosen mode, samples and refine steps here (RON, comments
    /// not kept).
    #[arg(short = 'o', long = "output", value_name = "TUNED.ron")]
    pub output: Option<PathBuf>,
}

/// Runs the tune; `Ok(false)` when no candidate meets the budget.
pub fn run(args: &TuneArgs) -> Result<bool, String> {
    if !(args.budget > 0.0 && args.budget.is_finite()) {
        return Err(format!(
            "--budget {}: the uv error budget must be a positive number of texels (e.g. --budget 0.5)",
            args.budget
        ));
    }
    let surface = Surface::from_material(&args.material)?;
    // An unreadable map fails here, before any GPU work.
    surface.height()?;
    let checked = relief::material::load_material(&args.material).map_err(|e| relief::material::report(&e))?;
    let output = super::create_output(args.output.as_deref())?;
    let gpu = render::Gpu::new().map_err(|e| e.to_string())?;
    eprintln!("adapter: {}", relief::measure::sweep::adapter_description(&gpu));
    let mut config = TuneConfig::new(args.budget);
    config.views = args.views.clone();
    config.azimuths = args.azimuths;
    config.candidates = relief::measure::sweep::only(std::mem::take(&mut config.candidates), &args.techniques);
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let result = tune::tune(&gpu, &surface, &config, |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    });
    bar.finish_and_clear();
    let result = result?;
    println!(
        "{}: p95 uv error under {} texels at {:?} degrees, {} azimuths ({:.0} s)\n",
        args.material.display(),
        args.budget,
        args.views,
        args.azimuths,
        result.seconds
    );
    println!("| setting | mean fetches | worst p95 (texels) | at view | under budget | time ratio |");
    println!("|---|---:|---:|---:|---|---:|");
    let feasible = result.candidates.iter().filter(|c| c.feasible).count();
    for c in result.candidates.iter().take(feasible.clamp(1, 8)) {
        println!(
            "| {} | {:.1} | {:.3} | {} | {} | {} |",
            c.config.label(),
            c.mean_fetches,
            c.worst_p95,
            c.worst_view,
            if c.feasible { "yes" } else { "no" },
            if c.time_ratio.is_finite() {
                format!("{:.2}x", c.time_ratio)
            } else {
                "-".into()
            }
        );
    }
    let Some(best) = result.best() else {
        let closest = result
            .candidates
            .iter()
            .min_by(|a, b| a.worst_p95.total_cmp(&b.worst_p95))
            .map(|c| {
                format!(
                    " (the closest, {}, reaches {:.3} texels)",
                    c.config.label(),
                    c.worst_p95
                )
            })
            .unwrap_or_default();
        eprintln!("no setting meets {} texels at every view{closest}", args.budget);
        return Ok(false);
    };
    println!("\nchosen: {}", best.config.label());
    if let Some((path, file)) = output {
        let mut material = checked.material.clone();
        tune::apply(&mut material, &best.config);
        let text = relief::material::to_ron_pretty(&material).map_err(|e| e.to_string())?;
        // The tuned material must itself compile before it is written.
        relief::compile_str(
            &text,
            &path.display().to_string(),
            &checked.base_dir,
            Default::default(),
        )
        .map_err(|e| relief::material::report(&e))?;
        std::io::Write::write_all(&mut &file, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(true)
}
