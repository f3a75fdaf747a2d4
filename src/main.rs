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
    /// Compile materials to NAME.wgsl (or the --target back ends) and NAME.layout.ron (or .json).
    Compile(cli::compile::CompileArgs),
    /// Check materials and report every error, writing nothing.
    Check(cli::compile::CheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Compile(args) => cli::compile::compile(args).map(|failed| failed == 0),
        Command::Check(args) => Ok(cli::compile::check(args) == 0),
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
