//! glTF 2.0 loading (.gltf with .bin, and .glb): triangle primitives with their node transform, base-colour and normal-map textures.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::gltf_check::{self, Problem};
use super::mesh::{Mesh, area_weighted_normals};
use super::texture::{Texture, TextureError, load_image_bytes};

/// One triangle primitive of a glTF file.
#[derive(Clone, Debug)]
pub struct GltfPrimitive {
    /// "node/mesh/primitive index", from the file's names where it has them.
    pub name: String,
    /// Which primitive of the file this is (the node that placed it, the mesh, the index).
    pub part: GltfPart,
    /// The glTF material index (`None`: the default material).
    pub material: Option<usize>,
    /// In the mesh's own coordinates (no node transform applied).
    pub mesh: Mesh,
    /// The node's world transform (parents included), for rendering.
    pub transform: Mat4,
    /// The base-colour texture, where the material has one.
    pub base_color: Option<Texture>,
    /// The normal texture, where the material has one.
    pub normal_map: Option<Texture>,
}

/// One primitive of a glTF file: `(node: 1, mesh: 0, primitive: 0)` in a scene's object.
/// `node` is the node whose world transform places it (`None`: the mesh untransformed, for
/// files with no scene, or every node that instances the mesh when selecting).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GltfPart {
    /// The node index.
    #[serde(default)]
    pub node: Option<usize>,
    /// The mesh index.
    pub mesh: usize,
    /// The primitive's index in the mesh.
    pub primitive: usize,
}

impl GltfPart {
    /// Whether `self`, used as a selector, picks the primitive `other`.
    pub fn selects(&self, other: &GltfPart) -> bool {
        self.mesh == other.mesh && self.primitive == other.primitive && (self.node.is_none() || self.node == other.node)
    }
}

/// Why a glTF file could not be loaded.
#[derive(Debug, Error)]
pub enum GltfError {
    /// The file's structure is broken: a buffer, buffer view, accessor or node is inconsistent
    /// (see `gltf_check` for the rules and the allocation cap).
    #[error("glTF file {path}: {object} {message}")]
    Structure {
        /// The file.
        path: PathBuf,
        /// The object, e.g. `accessor 3 "positions"` or `node 7`.
        object: String,
        /// What is wrong and what would be right.
        message: String,
    },
    /// The file could not be opened or parsed.
    #[error("cannot read glTF file {path}: {message}")]
    Open {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Its buffers could not be read.
    #[error("cannot load the buffers of glTF file {path}: {message}")]
    Buffers {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A primitive lacks what relief needs or is malformed.
    #[error("glTF file {path}, primitive {primitive}: {message}")]
    Primitive {
        /// The file.
        path: PathBuf,
        /// The primitive, `node/mesh/primitive`.
        primitive: String,
        /// What went wrong.
        message: String,
    },
    /// A texture image could not be loaded.
    #[error("glTF file {path}: image {image}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The image.
        image: usize,
        /// Why the image failed.
        source: TextureError,
    },
    /// A texture image is in a form relief does not read.
    #[error("glTF file {path}: image {image}: {message}")]
    UnsupportedImage {
        /// The file.
        path: PathBuf,
        /// The image.
        image: usize,
        /// What went wrong.
        message: String,
    },
}

/// Loads every triangle primitive reachable from the file's scenes (all meshes, untransformed,
/// if it has no scene), in node order. A primitive without NORMAL gets area-weighted vertex
/// normals; without TEXCOORD_0 it gets uv (0, 0) everywhere (every triangle is then degenerate
/// for tangent generation, which falls back); without indices it is an unindexed list.
///
/// The structure is checked before any data is read (see `gltf_check`): a broken file is an
/// error naming the object, never a panic, and nothing over the stated caps is allocated.
pub fn load_gltf(path: &Path) -> Result<Vec<GltfPrimitive>, GltfError> {
    let structure = |p: Problem| GltfError::Structure {
        path: path.into(),
        object: p.object,
        message: p.message,
    };
    gltf_check::check_file_size(path).map_err(structure)?;
    let open = |message: String| GltfError::Open {
        path: path.into(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| open(e.to_string()))?;
    gltf_check::check_glb_header(&bytes).map_err(structure)?;
    // Parsed without validation first: gltf-json's own validation indexes the accessors with a
    // primitive's POSITION unchecked (a panic), so that index is checked before it runs.
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| open(e.to_string()))?;
    let json = document.into_json();
    gltf_check::check_raw_json(&json).map_err(structure)?;
    let document = gltf::Document::from_json(json).map_err(|e| open(e.to_string()))?;
    let gltf = gltf::Gltf { document, blob };
    let base = path.parent().unwrap_or(Path::new("."));
    gltf_check::check_buffers(&gltf.document, base, gltf.blob.as_ref().map(Vec::len)).map_err(structure)?;
    let buffers =
        gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone()).map_err(|e| GltfError::Buffers {
            path: path.into(),
            message: e.to_string(),
        })?;
    gltf_check::check_views_and_accessors(&gltf.document, &buffers).map_err(structure)?;
    gltf_check::check_nodes(&gltf.document).map_err(structure)?;
    let mut loader = Loader {
        path,
        base,
        buffers,
        images: HashMap::new(),
        out: Vec::new(),
    };
    let document = &gltf.document;
    let scenes: Vec<_> = document.scenes().collect();
    if scenes.is_empty() {
        for mesh in document.meshes() {
            loader.mesh(&mesh, &format!("mesh{}", mesh.index()), None, Mat4::IDENTITY)?;
        }
    } else {
        let scene = document.default_scene().unwrap_or_else(|| scenes[0].clone());
        for node in scene.nodes() {
            loader.node(&node, Mat4::IDENTITY)?;
        }
    }
    Ok(loader.out)
}

struct Loader<'p> {
    path: &'p Path,
    base: &'p Path,
    buffers: Vec<gltf::buffer::Data>,
    images: HashMap<usize, Texture>,
    out: Vec<GltfPrimitive>,
}

impl Loader<'_> {
    /// Depth-first in node order, with an explicit stack: `check_nodes` made the hierarchy a
    /// forest, and no depth can overflow the call stack.
    fn node(&mut self, root: &gltf::Node, parent: Mat4) -> Result<(), GltfError> {
        let mut stack = vec![(root.clone(), parent)];
        while let Some((node, parent)) = stack.pop() {
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            if !local.is_finite() {
                return Err(GltfError::Structure {
                    path: self.path.into(),
                    object: format!("node {}", node.index()),
                    message: "has a non-finite transform (NaN or infinity)".into(),
                });
            }
            let transform = parent * local;
            if let Some(mesh) = node.mesh() {
                let name = node
                    .name()
                    .map(str::to_owned)
                    .unwrap_or_else(|| format!("node{}", node.index()));
                self.mesh(&mesh, &name, Some(node.index()), transform)?;
            }
            let children: Vec<_> = node.children().collect();
            stack.extend(children.into_iter().rev().map(|c| (c, transform)));
        }
        Ok(())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, prefix: &str, node: Option<usize>, transform: Mat4) -> Result<(), GltfError> {
        let mesh_name = mesh
            .name()
            .map(str::to_owned)
            .unwrap_or_else(|| format!("mesh{}", mesh.index()));
        let mesh_index = mesh.index();
        for primitive in mesh.primitives() {
            let name = format!("{prefix}/{mesh_name}/{}", primitive.index());
            let err = |message: String| GltfError::Primitive {
                path: self.path.into(),
                primitive: name.clone(),
                message,
            };
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                return Err(err(format!(
                    "mode {:?} is not supported (only triangle lists)",
                    primitive.mode()
                )));
            }
            // Types and counts before anything is read: the readers trust both.
            let structure = |p: Problem| GltfError::Primitive {
                path: self.path.into(),
                primitive: name.clone(),
                message: format!("{} {}", p.object, p.message),
            };
            let mut count = None;
            for (semantic, accessor) in primitive.attributes() {
                let role = match semantic {
                    gltf::Semantic::Positions => "POSITION",
                    gltf::Semantic::Normals => "NORMAL",
                    gltf::Semantic::Tangents => "TANGENT",
                    gltf::Semantic::TexCoords(0) => "TEXCOORD_0",
                    _ => continue,
                };
                gltf_check::check_attribute(role, &accessor).map_err(structure)?;
                match count {
                    None => count = Some((role, accessor.count())),
                    Some((first, n)) if n != accessor.count() => {
                        return Err(err(format!(
                            "{role} (accessor {}) has {} elements but {first} has {n}: all attributes need the same count",
                            accessor.index(),
                            accessor.count()
                        )));
                    }
                    Some(_) => {}
                }
            }
            if let Some(indices) = primitive.indices() {
                gltf_check::check_attribute("indices", &indices).map_err(structure)?;
                if indices.count() % 3 != 0 {
                    return Err(err(format!(
                        "indices (accessor {}) count {} is not a multiple of 3 (a triangle list)",
                        indices.index(),
                        indices.count()
                    )));
                }
            } else if let Some((_, n)) = count
                && n % 3 != 0
            {
                return Err(err(format!(
                    "has no indices and {n} vertices, not a multiple of 3 (a triangle list)"
                )));
            }
            let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|d| &d[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| err("has no POSITION attribute".into()))?
                .map(Vec3::from_array)
                .collect();
            let n = positions.len();
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(err(format!("index {bad} out of range for {n} vertices")));
            }
            let normals: Vec<Vec3> = match reader.read_normals() {
                Some(it) => it.map(Vec3::from_array).collect(),
                None => area_weighted_normals(&positions, &indices),
            };
            let uvs: Vec<Vec2> = match reader.read_tex_coords(0) {
                Some(it) => it.into_f32().map(Vec2::from_array).collect(),
                None => vec![Vec2::ZERO; n],
            };
            let tangents: Option<Vec<Vec4>> = reader.read_tangents().map(|it| it.map(Vec4::from_array).collect());
            let finite = [
                ("POSITION", positions.iter().position(|p| !p.is_finite())),
                ("NORMAL", normals.iter().position(|p| !p.is_finite())),
                ("TEXCOORD_0", uvs.iter().position(|p| !p.is_finite())),
                ("TANGENT", tangents.iter().flatten().position(|p| !p.is_finite())),
            ];
            if let Some((attribute, Some(i))) = finite.into_iter().find(|(_, i)| i.is_some()) {
                return Err(err(format!("{attribute} element {i} is not finite (NaN or infinity)")));
            }
            for (attribute, len) in [
                ("NORMAL", normals.len()),
                ("TEXCOORD_0", uvs.len()),
                ("TANGENT", tangents.as_ref().map_or(n, Vec::len)),
            ] {
                if len != n {
                    return Err(err(format!("{attribute} has {len} elements for {n} positions")));
                }
            }
            let material = primitive.material();
            let base_color = match material.pbr_metallic_roughness().base_color_texture() {
                Some(info) => Some(self.image(info.texture().source())?),
                None => None,
            };
            let normal_map = match material.normal_texture() {
                Some(info) => Some(self.image(info.texture().source())?),
                None => None,
            };
            let mesh = Mesh {
                positions,
                normals,
                uvs,
                tangents,
                indices,
            };
            self.out.push(GltfPrimitive {
                name,
                part: GltfPart {
                    node,
                    mesh: mesh_index,
                    primitive: primitive.index(),
                },
                material: material.index(),
                mesh,
                transform,
                base_color,
                normal_map,
            });
        }
        Ok(())
    }

    /// Loads an image once per file (PNG or JPEG), from a relative URI or a buffer view.
    fn image(&mut self, image: gltf::Image) -> Result<Texture, GltfError> {
        let index = image.index();
        if let Some(t) = self.images.get(&index) {
            return Ok(t.clone());
        }
        let path = self.path;
        let texture = match image.source() {
            gltf::image::Source::Uri { uri, .. } => {
                if uri.starts_with("data:") {
                    let (_, bytes) =
                        super::data_uri::decode(uri, &super::data_uri::IMAGE_TYPES, gltf_check::MAX_FILE_BYTES)
                            .map_err(|e| GltfError::UnsupportedImage {
                                path: path.into(),
                                image: index,
                                message: e.0,
                            })?;
                    let name = PathBuf::from(format!("{}#image{index}", path.display()));
                    let texture = load_image_bytes(&bytes, &name).map_err(|source| GltfError::Image {
                        path: path.into(),
                        image: index,
                        source,
                    })?;
                    self.images.insert(index, texture.clone());
                    return Ok(texture);
                }
                let file = self.base.join(percent_decode(uri));
                std::fs::read(&file)
                    .map_err(|e| TextureError::Io {
                        path: file.clone(),
                        message: e.to_string(),
                    })
                    .and_then(|bytes| load_image_bytes(&bytes, &file))
                    .map_err(|source| GltfError::Image {
                        path: path.into(),
                        image: index,
                        source,
                    })?
            }
            gltf::image::Source::View { view, .. } => {
                let data = &self.buffers[view.buffer().index()];
                let bytes = data.get(view.offset()..view.offset() + view.length()).ok_or_else(|| {
                    GltfError::UnsupportedImage {
                        path: path.into(),
                        image: index,
                        message: "buffer view out of range".into(),
                    }
                })?;
                let name = PathBuf::from(format!("{}#image{index}", path.display()));
                load_image_bytes(bytes, &name).map_err(|source| GltfError::Image {
                    path: path.into(),
                    image: index,
                    source,
                })?
            }
        };
        self.images.insert(index, texture.clone());
        Ok(texture)
    }
}

/// Decodes `%XX` escapes in a relative URI (glTF URIs are percent-encoded; spaces are common).
pub(crate) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(v) = uri.get(i + 1..i + 3).and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
