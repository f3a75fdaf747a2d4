//! How far two renders of one permutation may differ: the technique classes and their
//! bounds, measured GPU against CPU. relief's own render tests (`tests/render_reference.rs`,
//! `tests/render_snapshots.rs`) and [`crate::testing`] judge renders with these bounds, so
//! there is one comparator ([`super::compare::diff_covered`]) and one table of tolerances.

use crate::material::DebugOutput;
use crate::plan::{NormalSource, Plan, UvSearch};

use super::CoveredTolerance;

/// Views at or beyond this many degrees from the normal are judged with the grazing bounds.
pub const GRAZING_DEG: f32 = 80.0;

/// The largest GPU-against-CPU difference of one pixel of a marched material-graph output (a
/// flipped layer on a combined height; measured 0.59, [`tolerance`]).
pub const GRAPH_MARCH_MAX: f32 = 0.65;

/// How a technique turns filtering noise into pixel differences.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// A uv and a normal in closed form from texture samples (texture, normal and offset maps).
    ClosedForm,
    /// Normals differentiated from heights (height field, or a search shaded `FromHeight`
    /// without marching).
    HeightNormals,
    /// One height fetch moves the uv (Kaneko, Welsh).
    SingleStep,
    /// A march compares the ray with the surface per layer (steep, occlusion, relief).
    Marching,
    /// The debug fetch and layer counts (integers).
    Samples,
}

/// The class of the permutation `plan` (the only place the tolerances read plan fields).
pub fn class(plan: &Plan) -> Class {
    if plan.key.debug == Some(DebugOutput::Samples) {
        return Class::Samples;
    }
    match plan.key.uv_search {
        UvSearch::Steep { .. }
        | UvSearch::Occlusion { .. }
        | UvSearch::Relief { .. }
        | UvSearch::ConeStep { .. }
        | UvSearch::MaxMip { .. } => Class::Marching,
        UvSearch::Parallax | UvSearch::ParallaxLimited => Class::SingleStep,
        UvSearch::None if plan.key.normal == NormalSource::Height => Class::HeightNormals,
        UvSearch::None => Class::ClosedForm,
    }
}

/// Bounds for the permutation `plan` (its [`class`], and whether it reflects the sky), from the
/// GPU-vs-CPU differences measured on lavapipe (`llvmpipe (LLVM 15.0.6, 256 bits)`, Vulkan;
/// the table is in docs/rendering.md, `tests/render_reference.rs` prints every figure), each set
/// a little above the largest value measured in its class. `grazing` is for views of 80 degrees
/// and more (85, 89 and 89.7 in the measurements). Units are 0..1 per channel (uv units for the debug uv output).
///
/// Where the differences come from: lavapipe filters unorm8 textures in 8-bit fixed point, so
/// every filtered sample is off by up to ~2e-3; height-derived normals multiply that by
/// `scale * size / 2` (about 5); a height off by 1/255 moves a single-step parallax lookup
/// (by `h / v.z`, so by texels at grazing angles) and flips a march's layer where the ray grazes
/// a brick edge (single pixels jump by up to 0.45: mortar for brick). At grazing views the
/// rasterizer's interpolated uv and the CPU's ray-plane intersection part by ~1e-3 uv as well.
/// None of that shifts an area or makes a blob: the tile bias stays below 3e-3 (1.1e-3 outside
/// height-derived normals) and no 3x3 block of pixels differs by more than 0.05 anywhere, so
/// those two bounds are tight for every class, and they are what catches a shifted patch
/// (+2/255 = 7.8e-3) or a black block in `tests/render_snapshots.rs`.
pub fn tolerance(plan: &Plan, grazing: bool) -> CoveredTolerance {
    // Measured 0 everywhere (pixel centres on the edge fall the same way on both sides).
    let strict = CoveredTolerance {
        coverage_mismatch: 16,
        mean: 0.0,
        p99: 0.0,
        max: 0.0,
        // 1.1e-3 (normal_map_two_channel at 0 degrees: the filtered x, y round the same way
        // over a bevel, and z = sqrt(1 - x^2 - y^2) follows); elsewhere below 1.4e-4.
        tile_bias: 1.5e-3,
        cluster_threshold: 0.05,
        clusters: 0,
    };
    // (mean, p99, max) by class, measured maxima in the comments (normal views: materials/ at 0
    // and 60 degrees and the transformed quad at 35; grazing: the transformed quad at 85, 89
    // and 89.7 degrees).
    let (mean, p99, max): (f32, f32, f32) = match (class(plan), grazing) {
        // 4.6e-4 / 6.7e-3 / 2.7e-2 (1.3e-1 with reflections: the sun disc's rim)
        (Class::ClosedForm, false) => (1e-3, 0.01, 0.04),
        // 2.4e-3 / 5.4e-2 / 2.1e-1
        (Class::ClosedForm, true) => (3e-3, 0.06, 0.25),
        // 5.1e-3 / 2.0e-2 / 3.8e-2 (tile bias 2.8e-3)
        (Class::HeightNormals, false) => (6e-3, 0.025, 0.05),
        // 1.6e-3 / 2.9e-2 / 1.5e-1
        (Class::HeightNormals, true) => (3e-3, 0.035, 0.2),
        // 1.3e-3 / 3.1e-2 / 5.4e-2
        (Class::SingleStep, false) => (2e-3, 0.04, 0.07),
        // 9.1e-3 / 3.7e-1 / 6.5e-1: at 89 degrees 1/255 of height is 1.4 texels of uv
        (Class::SingleStep, true) => (0.012, 0.4, 0.7),
        // 1.6e-3 / 7.1e-3 / 4.5e-1 (layer flips); p99 1.2e-2 for pbr_metal_rough at 60 degrees
        // (a flipped layer at a tile edge swaps metal for dielectric) and 1.04e-2 for
        // compare/cone_step at 60 (mean 6.6e-4; not yet traced to a cause).
        (Class::Marching, false) => (2e-3, 0.015, 0.5),
        // 3.0e-3 / 5.1e-2 / 4.6e-1
        (Class::Marching, true) => (4e-3, 0.06, 0.5),
        // Integer counts: a flipped layer changes one by 1 or more (kept from the earlier test;
        // no material in materials/ writes counts).
        (Class::Samples, _) => (0.05, 1.0, 1e9),
    };
    let max = if plan.key.reflections && !grazing {
        max.max(0.15)
    } else {
        max
    };
    let tile_bias = if class(plan) == Class::HeightNormals {
        3.5e-3
    } else {
        strict.tile_bias
    };
    // A material-graph output combines several filtered fetches, each off by the 8-bit
    // filtering error above, so the mean, the p99 and (where an output is a closed-form sum of
    // its reads) the max scale with the most fetches one output makes. A march's max is a
    // flipped layer, whose size is the shaded contrast between two surface points, not a sum
    // of filtering errors: it stays finite at a measured bound. Measured on materials/graph at
    // 0 and 60 degrees, both lighting spaces (96x96, lavapipe llvmpipe LLVM 15.0.6): UDN and
    // whiteout of two maps max 2.2e-2 (bound 0.08), the mask mix of three reads 6.7e-3 (0.12);
    // marched: height_max 0.59 at 60 degrees (one pixel, the march landing on the other side
    // of the max() crease, where the normals of the combined field turn), bricks_detail 0.31
    // (2 pixels over 0.2), height_blend 5.6e-2; p99 at most 1.8e-2. The tile bias stays
    // strict: it is what catches a shifted patch.
    let fetches = plan.key.graph.as_ref().map_or(1, |g| {
        use crate::graph::Output;
        Output::ALL.into_iter().map(|o| g.fetches(o)).max().unwrap_or(1).max(1)
    }) as f32;
    let max = match class(plan) {
        Class::Marching if fetches > 1.0 => GRAPH_MARCH_MAX.max(max),
        _ => max * fetches,
    };
    let (mean, p99) = (mean * fetches, p99 * fetches);
    CoveredTolerance {
        mean,
        p99,
        max,
        tile_bias,
        ..strict
    }
}

/// The largest tile bias a render may show against a stored 8-bit reference drawn by the same
/// driver on another CPU: 1.5/255, above one 8-bit level and below the +2/255 patch the
/// snapshot tests must catch. Lavapipe's code depends on the host CPU: on an `AMD EPYC` the
/// 60-degree views of the references drawn on an `Intel(R) Xeon(R) Processor` differ by at
/// most 1/255 at any pixel (mean about 2e-4), but in some 8x8 tiles more than half the pixels
/// round up by that one level, a tile bias of exactly 1/255 against [`tolerance`]'s 1.5e-3.
pub const REFERENCE_TILE_BIAS: f32 = 1.5 / 255.0;

/// [`tolerance`] for a render against a stored reference PNG (GPU against GPU: the snapshot
/// kit and `tests/render_snapshots.rs`): the tile bias admits one 8-bit level, see
/// [`REFERENCE_TILE_BIAS`].
pub fn reference_tolerance(plan: &Plan, grazing: bool) -> CoveredTolerance {
    let linear = tolerance(plan, grazing);
    CoveredTolerance {
        tile_bias: linear.tile_bias.max(REFERENCE_TILE_BIAS),
        ..linear
    }
}

/// [`tolerance`] restated for an sRGB target (encoded values, 0..1, the GPU's quantised to 8
/// bits): measured on lavapipe GPU against the encoded CPU reference
/// (`tests/render_reference.rs`, docs/rendering.md).
pub fn srgb_tolerance(plan: &Plan, grazing: bool) -> CoveredTolerance {
    let linear = tolerance(plan, grazing);
    CoveredTolerance {
        mean: linear.mean * 4.0 + 2e-3,
        p99: (linear.p99 * 4.0 + 4e-3).min(1.0),
        max: (linear.max * 4.0 + 4e-3).min(1.0),
        tile_bias: linear.tile_bias * 2.0 + 2e-3,
        ..linear
    }
}
