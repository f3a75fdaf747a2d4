//! The `relief` command-line tool: compile, check, render and measure bump-mapping materials.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// relief compiles declarative RON materials (bump, normal, parallax and relief mapping) into
/// shader modules that naga has validated, renders them headless, and measures what each
/// technique's accuracy costs.
#[derive(Parser, Debug)]
#[command(name = "relief", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compile materials to NAME.wgsl (or the --target back ends) and NAME.layout.ron (or .json).
    Compile(cli::compile::CompileArgs),
    /// Check materials and report every error, writing nothing.
    Check(cli::compile::CheckArgs),
    /// Write a material's acceleration data (max pyramid atlas, cone map) as 16-bit PNGs.
    Bake(cli::bake::BakeArgs),
    /// Generate tangent frames for a built-in mesh or a glTF file and write them as CSV.
    Tangents(cli::tangents::TangentsArgs),
    /// Measure GPU frame time of tangent- versus world-space lighting for 1 to 16 lights.
    LightingCost(cli::lighting::LightingCostArgs),
    /// Measure GPU frame time of each material's minimal module against the uber shader
    /// switched to the same technique.
    PermutationCost(cli::permutation_cost::PermutationCostArgs),
    /// Build a scene: write only the modules its objects, lights and effects need (KEY.wgsl,
    /// KEY.layout.ron) and manifest.ron mapping each object to its module.
    Build(cli::scene::BuildArgs),
    /// Print a scene's permutation keys and, per feature, which object, light or effect needs it.
    Permutations(cli::scene::PermutationsArgs),
    /// Import a glTF model: one RON material per glTF material, its textures, and scene.ron
    /// placing its primitives by their nodes (`relief render --scene DIR/scene.ron`).
    Import(cli::import::ImportArgs),
    /// Render one material headless to a PNG (defaults: the relief-mapped bricks of `compare`,
    /// the quad, 30 degrees, one light, 512x512), or a whole scene with --scene.
    Render(cli::render::RenderArgs),
    /// Render the comparison figure: texture, normal, parallax, steep, occlusion and relief
    /// mapping of one surface at a frontal and a grazing view, labelled.
    Compare(cli::render::CompareArgs),
    /// Open a window that draws a material like `render` and redraws it when its files are
    /// saved: drag to orbit, shift-drag the light, wheel to zoom, keys 1-5 for the view angle.
    View(cli::view::ViewArgs),
    /// Measure every technique's uv error, image error, GPU time and height fetches against the
    /// CPU ground truth; writes sweep.csv, sweep.md, budget.md (the error-budget tables) and
    /// sweep.svg.
    Sweep(cli::sweep::SweepArgs),
    /// Find the cheapest marching setting (technique, layers, refinement) whose p95 uv error on
    /// a material's own height map stays under a budget at every view and azimuth.
    Tune(cli::tune::TuneArgs),
    /// Snapshot every permutation of a materials folder or a scene (WGSL, layout, renders), or
    /// --check against the references and exit 1 on a change.
    Snapshot(cli::snapshot::SnapshotArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Compile(args) => cli::compile::compile(args).map(|failed| failed == 0),
        Command::Check(args) => Ok(cli::compile::check(args) == 0),
        Command::Bake(args) => cli::bake::run(args).map(|()| true),
        Command::Tangents(args) => cli::tangents::run(args).map(|()| true),
        Command::LightingCost(args) => cli::lighting::run(args).map(|()| true),
        Command::PermutationCost(args) => cli::permutation_cost::run(args).map(|()| true),
        Command::Build(args) => cli::scene::build(args),
        Command::Permutations(args) => Ok(cli::scene::permutations(args)),
        Command::Import(args) => cli::import::run(args).map(|()| true),
        Command::Render(args) => cli::render::run_render(args).map(|()| true),
        Command::Compare(args) => cli::render::run_compare(args).map(|()| true),
        Command::View(args) => cli::view::run(args).map(|()| true),
        Command::Sweep(args) => cli::sweep::run(args).map(|_| true),
        Command::Tune(args) => cli::tune::run(args),
        Command::Snapshot(args) => cli::snapshot::run_snapshot(args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}
