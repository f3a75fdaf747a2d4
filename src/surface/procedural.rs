//! Procedural textures (bricks, cobbles, tiles, bumps) so that relief runs with nothing downloaded.

use serde::{Deserialize, Serialize};

/// A built-in height pattern. Every pattern yields all of its [`ProceduralOutput`]s from one
/// height field, so a material's albedo, heights and normals always line up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Pattern {
    /// Running-bond bricks with sharp mortar edges (a step discontinuity: the hard case).
    Bricks,
    /// Rounded cobbles or rocks of varying size.
    Cobbles,
    /// Square tiles with bevelled edges.
    Tiles,
    /// A smooth sum of sinusoidal bumps (everything differentiable: the easy case).
    Bumps,
}

/// Which image of a pattern to make. The channel counts are part of the material contract:
/// the compiler checks a material's channel choices against [`ProceduralOutput::channels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ProceduralOutput {
    /// RGBA base colour (sRGB-looking values, stored linear) with the height map in alpha.
    Albedo,
    /// One channel, white = high.
    Height,
    /// One channel, white = low (1 - height).
    Depth,
    /// RGB tangent-space normal map, green up, encoded `0.5 * n + 0.5`.
    Normal,
    /// RGB with only R and G meaningful (x, y of the normal; B = 0): a two-channel normal map.
    NormalRg,
    /// RG offset vectors (Blinn's bu, bv), encoded `0.5 * b + 0.5`, B = 0.
    Offset,
}

impl ProceduralOutput {
    /// Number of channels the generated image has (1 = grey, 3 = RGB, 4 = RGBA).
    pub const fn channels(self) -> u8 {
        match self {
            ProceduralOutput::Albedo => 4,
            ProceduralOutput::Height | ProceduralOutput::Depth => 1,
            ProceduralOutput::Normal | ProceduralOutput::NormalRg | ProceduralOutput::Offset => 3,
        }
    }
}

/// Default edge length, in texels, of a procedural texture.
pub const DEFAULT_SIZE: u32 = 256;
