//! relief: a material compiler for the bump-mapping family (bump, normal, parallax, relief mapping).

pub mod cli;
pub mod surface;
pub mod render;
pub mod measure;
