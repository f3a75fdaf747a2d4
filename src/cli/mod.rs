//! The command-line front end: one module per `relief` subcommand, each an `Args` struct and a
//! `run` function, so `src/main.rs` only dispatches.

pub mod bake;
pub mod compile;
pub mod lighting;
pub mod permutation_cost;
pub mod render;
pub mod scene;
pub mod sweep;
pub mod tangents;
