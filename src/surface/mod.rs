//! CPU surface maths: meshes, tangent frames, heightfields, normal-map codec and textures.

pub mod procedural;
