//! The `relief` command-line tool: compile, check, render and measure bump-mapping materials.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use relief::cli;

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
    /// Compile materials to NAME.wgsl and NAME.layout.ron (or .json) in an output folder.
    Compile(cli::compile::CompileArgs),
    /// Check materials and report every error, writing nothing.
    Check(cli::compile::CheckArgs),
    /// Generate tangent frames for a built-in mesh or a glTF file and write them as CSV.
    Tangents(cli::tangents::TangentsArgs),
    /// Measure every technique's uv error, image error, GPU time and height fetches against the
    /// CPU ground truth; writes sweep.csv, sweep.md and sweep.svg.
    Sweep(cli::sweep::SweepArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Compile(args) => cli::compile::compile(args).map(|failed| failed == 0),
        Command::Check(args) => Ok(cli::compile::check(args) == 0),
        Command::Tangents(args) => cli::tangents::run(args).map(|()| true),
        Command::Sweep(args) => cli::sweep::run(args).map(|_| true),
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
