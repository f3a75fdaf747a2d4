//! Command-line subcommands implemented as library functions (wired into `src/main.rs` by the lead).

pub mod tangents;
