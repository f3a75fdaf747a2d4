//! Headless wgpu harness: draws compiled materials offscreen and reads the pixels back.
//!
//! A draw is one naga module, one interleaved vertex buffer (ARCHITECTURE.md, "Vertex
//! layout"), and bind groups given as data ([`Binding`]); [`render`] builds the pipeline with an
//! explicit layout, renders into an offscreen [`TargetFormat`] with a `Depth32Float` depth
//! buffer, and reads the colour target back into a [`Frame`] (row 0 at the top, which is
//! `v = 0`). wgpu's validation errors come back as [`RenderError::Wgpu`], never as a panic.
//!
//! [`time_draws`] measures GPU time with timestamp queries, [`compare`] checks frames against
//! reference PNGs, [`label`] captions figures, [`reference`](mod@reference) shades the built-in quad on the
//! CPU with the templates' equations. [`scene`] draws whole scenes into one depth buffer, and
//! [`figure`] draws single materials and the comparison grid.
//!
//! On a machine without a GPU, wgpu finds Mesa's software rasterizers: lavapipe (Vulkan,
//! preferred) or llvmpipe (GL through EGL). `RELIEF_BACKEND=vulkan|gl` forces one.

pub mod compare;
mod draw;
pub mod figure;
mod gpu;
pub mod label;
pub mod material;
pub mod reference;
pub mod scene;
pub mod sky;
mod target;
mod texture;
mod timing;
pub mod tolerance;

pub use compare::{
    CoveredDiff, CoveredTolerance, ImageDiff, Tolerance, check_against_reference, check_covered_against_reference,
    diff, diff_covered, difference_image, rmse,
};
pub use draw::{
    Binding, DrawSpec, VERTEX_ATTRIBUTES, VERTEX_ATTRIBUTES_WITH_CURVATURE, VERTEX_ATTRIBUTES_WITH_TANGENT,
    VERTEX_STRIDE, render, render_all,
};
pub use gpu::{BACKEND_ENV, Gpu, shared};
pub use label::{draw_text, grid};
pub use material::{Camera, Light, PreparedDraw, Projection, Sampling, View, render_material};
pub use scene::{CLEAR, render_scene};
pub use sky::sky_cube;
pub use target::{DEPTH_FORMAT, Frame, TargetFormat};
pub use texture::{GpuImage, Texels, f16_to_f32};
pub use timing::{median, time_draws};

/// Why the harness could not draw.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter found ({0}). Install a software rasterizer: \
         `apt-get install -y mesa-vulkan-drivers` (lavapipe, Vulkan) or \
         `apt-get install -y libegl1 libgl1-mesa-dri` (llvmpipe, GL)"
    )]
    /// No adapter was found.
    NoAdapter(String),
    /// `RELIEF_BACKEND` names no backend.
    #[error("RELIEF_BACKEND={0:?} is not a backend: use `vulkan` or `gl`")]
    UnknownBackend(String),
    /// The adapter would not open a device.
    #[error("could not open a device: {0}")]
    RequestDevice(String),
    /// wgpu reported a validation or device error.
    #[error("wgpu error: {0}")]
    Wgpu(String),
    /// The draw does not fit its module (bindings, sizes).
    #[error("invalid draw: {0}")]
    InvalidSpec(String),
    /// The adapter cannot render into this format.
    #[error("adapter {adapter} cannot render into {format:?}")]
    UnsupportedTarget {
        /// The format asked for.
        format: TargetFormat,
        /// The adapter's name.
        adapter: String,
    },
    /// Timing needs timestamp queries, which the adapter lacks.
    #[error("adapter {0} does not support timestamp queries")]
    NoTimestamps(String),
}
