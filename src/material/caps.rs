//! Caps on everything that could make a shader or a run explode. Each is tested at cap and cap + 1.

/// Largest layer count of a march (a loop bound in the shader: no material can hang a GPU).
pub const MAX_SAMPLES: u32 = 256;
/// Largest number of binary-search steps of relief mapping (2^-16 of a layer is below f32 noise).
pub const MAX_REFINE_STEPS: u32 = 16;
/// Largest number of height samples along a light ray (self-shadowing's loop bound, per light).
pub const MAX_SHADOW_SAMPLES: u32 = 64;
/// Largest soft-shadow softness.
pub const MAX_SHADOW_SOFTNESS: f32 = 256.0;
/// Largest number of lights a module is compiled for.
pub const MAX_LIGHTS: u32 = 16;
/// Lights that tangent-space lighting can carry: each is one interpolated vec3, and WebGPU
/// guarantees 16 inter-stage locations (uv and the view vector take two).
pub const MAX_TANGENT_SPACE_LIGHTS: u32 = 8;
/// Largest material file, in bytes.
pub const MAX_MATERIAL_BYTES: usize = 64 * 1024;
/// Most textures one material may declare.
pub const MAX_TEXTURES: usize = 8;
/// Smallest edge of a procedural texture (its patterns need a few texels per feature).
pub use crate::surface::procedural::MIN_SIZE as MIN_PROCEDURAL_SIZE;
/// Largest edge of a texture, in texels (the texture loader enforces the same cap).
pub use crate::surface::texture::MAX_TEXTURE_SIZE;
/// Largest absolute value of a height scale or bias, in uv units.
pub const MAX_HEIGHT_SCALE: f32 = 1.0;
/// Largest Blinn-Phong exponent.
pub const MAX_SHININESS: f32 = 4096.0;
/// Most nodes of a material graph (each constant-bearing node is one or two `vec4` uniforms).
pub const MAX_GRAPH_NODES: usize = 32;
/// Most nodes on one input chain of a material graph (the graph functions stay short).
pub const MAX_GRAPH_DEPTH: usize = 12;
