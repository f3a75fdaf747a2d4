//! CPU surface maths: meshes, tangent frames, heightfields, normal-map codec and textures.
//!
//! Every module follows ARCHITECTURE.md "Conventions" (top-left uv origin, T = dP/du,
//! B = dP/dv' with v' = 1 - v, `T.w = sign(det[T; B; N])`).

/// Acceleration data for the empty-space-skipping searches: max pyramid and cone map.
pub mod accel;
/// The sRGB transfer functions as GPUs apply them.
pub mod color;
/// Per-vertex quadric curvature for curved silhouettes (Oliveira and Policarpo 2005).
pub mod curvature;
/// `data:` URIs (base64) as glTF embeds buffers and images: media type, size cap, positioned errors.
pub mod data_uri;
/// Structural checks of glTF documents (bounds, counts, types, node forest) and the allocation cap.
pub mod gltf_check;
/// glTF 2.0 loading: primitives, node transforms, base-colour and normal-map textures.
pub mod gltf_load;
/// Heightfields: bilinear sampling, Blinn normals and offsets, the ray-intersection ground truth.
pub mod heightfield;
mod huge;
/// Meshes by name (built-in or glTF) for drawing, and tangent frames as CSV.
mod load;
/// Triangle meshes and the built-in test meshes.
pub mod mesh;
/// Normal-map encode/decode exactly as the shaders do it.
pub mod normal_map;
/// Procedural bricks, cobbles, tiles and bumps.
pub mod procedural;
/// Tangent frames: Lengyel 2001 and MikkTSpace, with split vertices at mirrored uvs.
pub mod tangent;
/// PNG textures and a GPU-exact bilinear/repeat sampler.
pub mod texture;

pub use accel::{Accel, ConeMap, MaxPyramid};
pub use gltf_load::{GltfError, GltfPart, GltfPrimitive, load_gltf};
pub use heightfield::{Heightfield, HeightfieldError, MIN_VIEW_COS};
pub use load::{TANGENTS_CSV_HEADER, TangentsSummary, load_mesh, load_mesh_part, tangents_csv};
pub use mesh::{BUILTIN_NAMES, Mesh, builtin, displaced_grid, grid};
pub use procedural::{DEFAULT_NORMAL_SCALE, Pattern, ProceduralOutput};
pub use tangent::{TangentError, TangentMethod, TangentOutput, ensure_tangents, generate_tangents};
pub use texture::{MAX_TEXTURE_SIZE, Texture, TextureError, load_png};
