//! The command-line front end: one module per `relief` subcommand, each an `Args` struct and a
//! `run` function, so `src/main.rs` only dispatches. Everything they compute is in the library;
//! this is argument parsing and printing.

pub mod bake;
pub mod compile;
pub mod import;
pub mod lighting;
pub mod permutation_cost;
pub mod render;
pub mod scene;
pub mod snapshot;
pub mod sweep;
pub mod tangents;
pub mod tune;
pub mod view;

/// Creates (truncates) an optional output file up front, so that a path that cannot be written
/// is reported before a long measurement rather than after it.
fn create_output(path: Option<&std::path::Path>) -> Result<Option<(std::path::PathBuf, std::fs::File)>, String> {
    path.map(|path| {
        std::fs::File::create(path)
            .map(|file| (path.to_path_buf(), file))
            .map_err(|e| format!("cannot write {}: {e}", path.display()))
    })
    .transpose()
}
