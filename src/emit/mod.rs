//! Emission: WGSL text -> naga module -> validate -> compact -> validate -> writers.
//!
//! Every module this crate hands out has passed naga's validator twice (before and after
//! compaction, as naga's own snapshot tests do), so unused arena entries never reach a writer
//! or a snapshot.

mod layout;
mod layout_file;
mod library;
pub mod targets;

use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};

pub use layout::{
    Field, Layout, SamplerBinding, TextureBinding, UniformBlock, VERTEX_STRIDE, VERTEX_STRIDE_WITH_CURVATURE,
    VertexAttribute, reflect,
};
pub use layout_file::{LayoutFormat, layout_text};
pub use library::build_library;
pub use targets::{Target, write_target};

/// A module that failed to parse or validate. Generated code that fails is a bug in relief, so
/// the message carries the generated source position for the bug report.
#[derive(Debug, thiserror::Error)]
#[error("{stage} failed for permutation {key}:\n{message}")]
pub struct EmitError {
    /// The permutation key of the module that failed.
    pub key: String,
    /// Which step failed (`WGSL parsing`, `validation`...).
    pub stage: &'static str,
    /// naga's message, with the generated source position.
    pub message: String,
}

/// Parses and validates WGSL, compacts it, and validates again.
pub fn build_module(wgsl: &str, key: &str) -> Result<(naga::Module, ModuleInfo), EmitError> {
    let fail = |stage, message| EmitError {
        key: key.to_string(),
        stage,
        message,
    };
    let mut module = naga::front::wgsl::parse_str(wgsl).map_err(|e| fail("WGSL parsing", e.emit_to_string(wgsl)))?;
    validate(&module).map_err(|e| fail("validation", e.emit_to_string(wgsl)))?;
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    let info = validate(&module).map_err(|e| fail("validation after compaction", e.emit_to_string(wgsl)))?;
    Ok((module, info))
}

/// naga's validator with every check on and the capabilities WebGPU guarantees.
pub fn validate(module: &naga::Module) -> Result<ModuleInfo, naga::WithSpan<naga::valid::ValidationError>> {
    Validator::new(ValidationFlags::all(), Capabilities::empty()).validate(module)
}

/// naga's WGSL writer: the canonical text users and snapshots see.
pub fn write_wgsl(module: &naga::Module, info: &ModuleInfo, key: &str) -> Result<String, EmitError> {
    naga::back::wgsl::write_string(module, info, naga::back::wgsl::WriterFlags::empty()).map_err(|e| EmitError {
        key: key.to_string(),
        stage: "WGSL writing",
        message: e.to_string(),
    })
}
