//! Back-end targets: every file is written by a naga back end from the one validated module.
//!
//! | target | files | what | validated in `tests/targets.rs` by |
//! |---|---|---|---|
//! | `wgsl` | `NAME.wgsl` | naga's WGSL writer ([`crate::Compiled::wgsl`]) | naga: re-parsed and validated |
//! | `spirv` | `NAME.spv` | SPIR-V 1.0 (naga's default), both entry points in one module | `spirv-val --target-env vulkan1.0` |
//! | `glsl` | `NAME.vert.glsl`, `NAME.frag.glsl` | GLSL `450 core` | `glslangValidator -V --target-env vulkan1.0 -S vert|frag` |
//! | `hlsl` | `NAME.hlsl` | HLSL shader model 5.1, both entry points | written without error (no DXC on CI) |
//! | `msl` | `NAME.metal` | Metal Shading Language 2.0, both entry points | written without error (no Metal on CI) |
//!
//! Bindings, target by target (WGSL `@group(g) @binding(b)`, see ARCHITECTURE.md "Bind groups"):
//! - SPIR-V: `DescriptorSet g, Binding b` (naga's identity mapping, `fake_missing_bindings`).
//! - GLSL: naga's GLSL writer has no descriptor sets, so bindings are flattened to
//!   `layout(binding = 16 * g + b)` (set 0). Textures and the sampler combine into `sampler2D` /
//!   `samplerCube` at the texture's binding. Writer flags: `ADJUST_COORDINATE_SPACE` (y flip and
//!   z remap, as for SPIR-V).
//! - HLSL: `register(_b, space g)`: register spaces per group, registers = WGSL bindings
//!   (naga's `fake_missing_bindings` identity mapping). Samplers go through naga's sampler heap.
//! - MSL: per-stage argument tables, assigned in (group, binding) order: buffers `[[buffer(i)]]`,
//!   textures `[[texture(i)]]` and samplers `[[sampler(i)]]`, each counted from 0 (as wgpu does).

use naga::ShaderStage;

use super::EmitError;

/// A back end `relief compile --target` can write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, clap::ValueEnum)]
pub enum Target {
    /// `NAME.wgsl`: naga's WGSL writer.
    Wgsl,
    /// `NAME.spv`: SPIR-V 1.0 for Vulkan 1.0, both entry points.
    Spirv,
    /// `NAME.vert.glsl` and `NAME.frag.glsl`: GLSL 450 core (Vulkan semantics).
    Glsl,
    /// `NAME.hlsl`: HLSL shader model 5.1.
    Hlsl,
    /// `NAME.metal`: MSL 2.0.
    Msl,
}

impl Target {
    /// Every target, in the order `--target` lists them.
    pub const ALL: [Target; 5] = [Target::Wgsl, Target::Spirv, Target::Glsl, Target::Hlsl, Target::Msl];
}

/// SPIR-V version written (naga's default, what Vulkan 1.0 accepts).
pub const SPIRV_VERSION: (u8, u8) = (1, 0);
/// GLSL version written: `#version 450 core`.
pub const GLSL_VERSION: u16 = 450;
/// HLSL shader model written.
pub const HLSL_SHADER_MODEL: naga::back::hlsl::ShaderModel = naga::back::hlsl::ShaderModel::V5_1;
/// MSL version written.
pub const MSL_VERSION: (u8, u8) = (2, 0);
/// Names of the two entry points every module has (see `templates/vertex.wgsl`, `fragment.wgsl`).
pub const ENTRY_POINTS: [(ShaderStage, &str); 2] =
    [(ShaderStage::Vertex, "vs_main"), (ShaderStage::Fragment, "fs_main")];

/// Writes `target` from the validated module of `compiled`: a list of (file suffix, bytes),
/// e.g. `(".vert.glsl", ..)`, to be written as `NAME` + suffix.
pub fn write_target(compiled: &crate::Compiled, target: Target) -> Result<Vec<(String, Vec<u8>)>, EmitError> {
    let key = compiled.key();
    let fail = |stage: &'static str, message: String| EmitError {
        key: key.to_string(),
        stage,
        message,
    };
    let (module, info) = (&compiled.module, &compiled.info);
    match target {
        Target::Wgsl => Ok(vec![(".wgsl".into(), compiled.wgsl.clone().into_bytes())]),
        Target::Spirv => {
            let options = naga::back::spv::Options {
                lang_version: SPIRV_VERSION,
                // The default minus `DEBUG`, so that the bytes do not depend on the build profile.
                flags: naga::back::spv::WriterFlags::ADJUST_COORDINATE_SPACE
                    | naga::back::spv::WriterFlags::LABEL_VARYINGS
                    | naga::back::spv::WriterFlags::CLAMP_FRAG_DEPTH,
                fake_missing_bindings: true,
                ..Default::default()
            };
            let words = naga::back::spv::write_vec(module, info, &options, None)
                .map_err(|e| fail("SPIR-V writing", e.to_string()))?;
            Ok(vec![(
                ".spv".into(),
                words.iter().flat_map(|w| w.to_le_bytes()).collect(),
            )])
        }
        Target::Glsl => {
            let mut binding_map = naga::back::glsl::BindingMap::default();
            for (_, global) in module.global_variables.iter() {
                if let Some(rb) = global.binding {
                    let flat = 16 * rb.group + rb.binding;
                    let flat = u8::try_from(flat).map_err(|_| {
                        fail(
                            "GLSL writing",
                            format!("binding {rb:?} does not fit a flattened GLSL binding"),
                        )
                    })?;
                    binding_map.insert(rb, flat);
                }
            }
            let options = naga::back::glsl::Options {
                version: naga::back::glsl::Version::Desktop(GLSL_VERSION),
                writer_flags: naga::back::glsl::WriterFlags::ADJUST_COORDINATE_SPACE,
                binding_map,
                zero_initialize_workgroup_memory: true,
            };
            let mut files = Vec::new();
            for (stage, entry_point) in ENTRY_POINTS {
                let pipeline = naga::back::glsl::PipelineOptions {
                    shader_stage: stage,
                    entry_point: entry_point.into(),
                    multiview: None,
                };
                let mut text = String::new();
                let mut writer = naga::back::glsl::Writer::new(
                    &mut text,
                    module,
                    info,
                    &options,
                    &pipeline,
                    naga::proc::BoundsCheckPolicies::default(),
                )
                .map_err(|e| fail("GLSL writing", format!("{entry_point}: {e}")))?;
                writer
                    .write()
                    .map_err(|e| fail("GLSL writing", format!("{entry_point}: {e}")))?;
                let suffix = if stage == ShaderStage::Vertex {
                    ".vert.glsl"
                } else {
                    ".frag.glsl"
                };
                files.push((suffix.to_string(), text.into_bytes()));
            }
            Ok(files)
        }
        Target::Hlsl => {
            let options = naga::back::hlsl::Options {
                shader_model: HLSL_SHADER_MODEL,
                fake_missing_bindings: true,
                ..Default::default()
            };
            let pipeline = naga::back::hlsl::PipelineOptions::default();
            let mut text = String::new();
            let reflection = naga::back::hlsl::Writer::new(&mut text, &options, &pipeline)
                .write(module, info, None)
                .map_err(|e| fail("HLSL writing", e.to_string()))?;
            for name in reflection.entry_point_names {
                name.map_err(|e| fail("HLSL writing", e.to_string()))?;
            }
            Ok(vec![(".hlsl".into(), text.into_bytes())])
        }
        Target::Msl => {
            let resources = msl_resources(module);
            let options = naga::back::msl::Options {
                lang_version: MSL_VERSION,
                per_entry_point_map: ENTRY_POINTS
                    .iter()
                    .map(|(_, name)| (name.to_string(), resources.clone()))
                    .collect(),
                // Every binding is mapped above; a missing one is a bug, not a slot 0.
                fake_missing_bindings: false,
                ..Default::default()
            };
            let (text, translation) =
                naga::back::msl::write_string(module, info, &options, &naga::back::msl::PipelineOptions::default())
                    .map_err(|e| fail("MSL writing", e.to_string()))?;
            for name in translation.entry_point_names {
                name.map_err(|e| fail("MSL writing", e.to_string()))?;
            }
            Ok(vec![(".metal".into(), text.into_bytes())])
        }
    }
}

/// MSL argument-table slots: buffers, textures and samplers each counted in (group, binding) order.
fn msl_resources(module: &naga::Module) -> naga::back::msl::EntryPointResources {
    use naga::back::msl::{BindSamplerTarget, BindTarget};
    let mut bound: Vec<(naga::ResourceBinding, &naga::TypeInner)> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| g.binding.map(|b| (b, &module.types[g.ty].inner)))
        .collect();
    bound.sort_by_key(|(b, _)| (b.group, b.binding));
    let (mut buffers, mut textures, mut samplers) = (0u8, 0u8, 0u8);
    let mut resources = naga::back::msl::EntryPointResources::default();
    for (binding, inner) in bound {
        let mut target = BindTarget::default();
        let next = |counter: &mut u8| {
            let slot = *counter;
            *counter = counter.saturating_add(1);
            slot
        };
        match inner {
            naga::TypeInner::Image { .. } => target.texture = Some(next(&mut textures)),
            naga::TypeInner::Sampler { .. } => target.sampler = Some(BindSamplerTarget::Resource(next(&mut samplers))),
            _ => target.buffer = Some(next(&mut buffers)),
        }
        resources.resources.insert(binding, target);
    }
    resources
}
