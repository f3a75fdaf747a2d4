//! Structural checks of a glTF document before any of its data is read (the glTF-Validator's structural rules that relief depends on).
//!
//! `gltf::Gltf::open` already checks that every index points at an existing object and rejects
//! unsupported `extensionsRequired`; the `gltf` crate's readers, however, trust the sizes they
//! are given (underflowing `count - 1`, reading items of the wrong width, unwrapping short
//! sparse values) and a node graph is followed as given. Everything here runs first, so the
//! readers only ever see ranges that exist and item types they expect, and each failure names
//! the buffer, buffer view, accessor, mesh primitive or node and what would be right.
//!
//! **Allocation cap:** a file (JSON or GLB) and each buffer may be at most [`MAX_FILE_BYTES`](crate::surface::gltf_check::MAX_FILE_BYTES),
//! and an accessor at most
//! [`MAX_ACCESSOR_COUNT`](crate::surface::gltf_check::MAX_ACCESSOR_COUNT) elements; both are checked before anything of
//! that size is allocated (file sizes from metadata, buffer sizes from `byteLength`).

use std::path::Path;

use gltf::accessor::{DataType, Dimensions};

/// The largest glTF/GLB file or buffer relief reads: 1 GiB.
pub const MAX_FILE_BYTES: u64 = 1 << 30;
/// The most elements one accessor may have: 2^26 (a 64M-vertex primitive).
pub const MAX_ACCESSOR_COUNT: usize = 1 << 26;

/// What a structural check found: the object (`accessor 3 "name"`) and what is wrong.
pub(crate) struct Problem {
    pub(crate) object: String,
    pub(crate) message: String,
}

fn problem(object: String, message: impl Into<String>) -> Problem {
    Problem {
        object,
        message: message.into(),
    }
}

fn named(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} {index} \"{n}\""),
        None => format!("{kind} {index}"),
    }
}

/// Rejects a file over the cap before it is read.
pub(crate) fn check_file_size(path: &Path) -> Result<(), Problem> {
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    if len > MAX_FILE_BYTES {
        return Err(problem(
            "file".into(),
            format!("is {len} bytes; relief reads at most {MAX_FILE_BYTES}"),
        ));
    }
    Ok(())
}

/// The GLB header's total length covers at least the header (the `gltf` crate subtracts 12
/// from it unchecked).
pub(crate) fn check_glb_header(bytes: &[u8]) -> Result<(), Problem> {
    if bytes.starts_with(b"glTF") && bytes.len() >= 12 {
        let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if length < 12 {
            return Err(problem(
                "GLB header".into(),
                format!("declares a total length of {length} bytes, less than the 12-byte header itself"),
            ));
        }
    }
    Ok(())
}

/// What the `gltf` crate assumes without checking, checked on the raw JSON before its
/// validation runs: every primitive attribute's accessor exists (its validation indexes
/// POSITION's unchecked), and every image has exactly one of `uri` and `bufferView`, the latter
/// with a `mimeType` (`Image::source` unwraps both).
pub(crate) fn check_raw_json(root: &gltf::json::Root) -> Result<(), Problem> {
    for (i, image) in root.images.iter().enumerate() {
        let object = named("image", i, image.name.as_deref());
        match (&image.uri, &image.buffer_view, &image.mime_type) {
            (Some(_), None, _) | (None, Some(_), Some(_)) => {}
            (None, Some(_), None) => return Err(problem(object, "has a bufferView but no mimeType")),
            _ => return Err(problem(object, "must have exactly one of uri and bufferView")),
        }
    }
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &primitive.attributes {
                if index.value() >= accessors {
                    return Err(problem(
                        format!("mesh {m} primitive {p}"),
                        format!(
                            "attribute {semantic:?} refers to accessor {}, but the file has {accessors} accessors",
                            index.value()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// A URI relief may follow: a `data:` URI or a relative path without a scheme.
fn check_uri(object: &str, uri: &str) -> Result<(), Problem> {
    if uri.starts_with("data:") {
        return Ok(());
    }
    let absolute = uri.starts_with('/') || uri.starts_with('\\') || uri.as_bytes().get(1) == Some(&b':');
    if absolute || uri.contains("://") {
        return Err(problem(
            object.into(),
            format!("URI \"{uri}\" is not a relative path (only relative file paths and data: URIs are read)"),
        ));
    }
    Ok(())
}

/// Buffers before `gltf::import_buffers` reads them: size cap, the GLB chunk, URIs, file sizes.
pub(crate) fn check_buffers(document: &gltf::Document, base: &Path, blob: Option<usize>) -> Result<(), Problem> {
    for buffer in document.buffers() {
        let object = named("buffer", buffer.index(), buffer.name());
        let len = buffer.length() as u64;
        if len > MAX_FILE_BYTES {
            return Err(problem(
                object,
                format!("byteLength {len} is over relief's cap of {MAX_FILE_BYTES} bytes"),
            ));
        }
        match buffer.source() {
            gltf::buffer::Source::Bin => match blob {
                Some(blob_len) if buffer.index() == 0 => {
                    if (blob_len as u64) < len {
                        return Err(problem(
                            object,
                            format!("byteLength {len} but the GLB binary chunk has only {blob_len} bytes"),
                        ));
                    }
                }
                _ => {
                    return Err(problem(
                        object,
                        "has no uri, but only buffer 0 of a .glb with a binary chunk may omit it",
                    ));
                }
            },
            gltf::buffer::Source::Uri(uri) => {
                check_uri(&object, uri)?;
                if uri.starts_with("data:") {
                    // Decoded here for the media type, the cap and a positioned error (the
                    // `gltf` crate's own decode reports neither); it decodes again on import.
                    let (_, data) = super::data_uri::decode(uri, &super::data_uri::BUFFER_TYPES, MAX_FILE_BYTES)
                        .map_err(|e| problem(object.clone(), e.0))?;
                    if (data.len() as u64) < len {
                        return Err(problem(
                            object,
                            format!("byteLength {len} but its data: URI holds only {} bytes", data.len()),
                        ));
                    }
                } else {
                    let file = base.join(super::gltf_load::percent_decode(uri));
                    let size = std::fs::metadata(&file)
                        .map(|m| m.len())
                        .map_err(|e| problem(object.clone(), format!("cannot read {}: {e}", file.display())))?;
                    if size > MAX_FILE_BYTES {
                        return Err(problem(
                            object,
                            format!(
                                "file {} is {size} bytes, over relief's cap of {MAX_FILE_BYTES}",
                                file.display()
                            ),
                        ));
                    }
                    if size < len {
                        return Err(problem(
                            object,
                            format!("byteLength {len} but file {} has only {size} bytes", file.display()),
                        ));
                    }
                }
            }
        }
    }
    for image in document.images() {
        if let gltf::image::Source::Uri { uri, .. } = image.source() {
            check_uri(&named("image", image.index(), image.name()), uri)?;
        }
    }
    Ok(())
}

/// Buffer views and accessors (dense and sparse) against the buffers' declared lengths; `data`
/// are the loaded buffers (at least `byteLength` long, as `import_buffers` guarantees).
pub(crate) fn check_views_and_accessors(document: &gltf::Document, data: &[gltf::buffer::Data]) -> Result<(), Problem> {
    for view in document.views() {
        let object = named("bufferView", view.index(), view.name());
        let buffer = view.buffer();
        let (offset, length) = (view.offset() as u64, view.length() as u64);
        if length == 0 {
            return Err(problem(object, "byteLength is 0 (must be at least 1)"));
        }
        let have = buffer.length().min(data.get(buffer.index()).map_or(0, |d| d.len())) as u64;
        if offset.saturating_add(length) > have {
            return Err(problem(
                object,
                format!(
                    "bytes {offset}..{} lie outside buffer {} ({have} bytes)",
                    offset.saturating_add(length),
                    buffer.index()
                ),
            ));
        }
        if let Some(stride) = view.stride()
            && !(4..=252).contains(&stride)
        {
            return Err(problem(
                object,
                format!("byteStride {stride} is outside 4..=252 (and must be a multiple of 4)"),
            ));
        }
        if let Some(stride) = view.stride()
            && stride % 4 != 0
        {
            return Err(problem(object, format!("byteStride {stride} is not a multiple of 4")));
        }
    }
    for accessor in document.accessors() {
        check_accessor(&accessor, data)?;
    }
    Ok(())
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// The bytes `count` elements of `element` bytes at `offset` with `stride` need, checked
/// against a view of `view_len` bytes.
fn check_range(
    object: &str,
    what: &str,
    offset: usize,
    stride: usize,
    count: usize,
    element: usize,
    view_len: usize,
) -> Result<(), Problem> {
    let end = (offset as u64)
        .saturating_add((stride as u64).saturating_mul(count as u64 - 1))
        .saturating_add(element as u64);
    if end > view_len as u64 {
        return Err(problem(
            object.into(),
            format!(
                "{what}: {count} elements of {element} bytes from byte {offset} with stride {stride} need {end} bytes, but its bufferView has {view_len}"
            ),
        ));
    }
    Ok(())
}

fn check_accessor(accessor: &gltf::Accessor, data: &[gltf::buffer::Data]) -> Result<(), Problem> {
    let object = named("accessor", accessor.index(), accessor.name());
    let count = accessor.count();
    if count == 0 {
        return Err(problem(object, "count is 0 (must be at least 1)"));
    }
    if count > MAX_ACCESSOR_COUNT {
        return Err(problem(
            object,
            format!("count {count} is over relief's cap of {MAX_ACCESSOR_COUNT} elements"),
        ));
    }
    let component = component_size(accessor.data_type());
    let element = accessor.size();
    if let Some(view) = accessor.view() {
        let stride = view.stride().unwrap_or(element);
        if stride < element {
            return Err(problem(
                object,
                format!(
                    "bufferView {} has byteStride {stride}, smaller than one {element}-byte element",
                    view.index()
                ),
            ));
        }
        if accessor.offset() % component != 0 || view.offset().wrapping_add(accessor.offset()) % component != 0 {
            return Err(problem(
                object,
                format!(
                    "byteOffset {} is not aligned to its {component}-byte components",
                    accessor.offset()
                ),
            ));
        }
        check_range(
            &object,
            "data",
            accessor.offset(),
            stride,
            count,
            element,
            view.length(),
        )?;
    }
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        if n == 0 || n > count {
            return Err(problem(
                object,
                format!("sparse.count {n} must be in 1..={count} (the accessor's count)"),
            ));
        }
        let indices = sparse.indices();
        let values = sparse.values();
        for (what, view) in [("sparse.indices", indices.view()), ("sparse.values", values.view())] {
            if view.stride().is_some() {
                return Err(problem(
                    object.clone(),
                    format!("{what}: bufferView {} must not have a byteStride", view.index()),
                ));
            }
        }
        let index_size = indices.index_type().size();
        check_range(
            &object,
            "sparse.indices",
            indices.offset(),
            index_size,
            n,
            index_size,
            indices.view().length(),
        )?;
        check_range(
            &object,
            "sparse.values",
            values.offset(),
            element,
            n,
            element,
            values.view().length(),
        )?;
        // The indices themselves: strictly increasing and inside the accessor.
        let view = indices.view();
        let bytes = data
            .get(view.buffer().index())
            .and_then(|d| d.get(view.offset().checked_add(indices.offset())?..))
            .ok_or_else(|| problem(object.clone(), "sparse.indices lie outside their buffer"))?;
        let mut previous: Option<u64> = None;
        for k in 0..n {
            let at = k * index_size;
            let i = match index_size {
                1 => bytes[at] as u64,
                2 => u16::from_le_bytes([bytes[at], bytes[at + 1]]) as u64,
                _ => u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as u64,
            };
            if i >= count as u64 || previous.is_some_and(|p| i <= p) {
                return Err(problem(
                    object,
                    format!("sparse index {k} is {i}: indices must strictly increase and stay below count {count}"),
                ));
            }
            previous = Some(i);
        }
    }
    Ok(())
}

/// The accessor types relief reads for one primitive attribute (or the indices).
pub(crate) fn check_attribute(role: &str, accessor: &gltf::Accessor) -> Result<(), Problem> {
    let object = named("accessor", accessor.index(), accessor.name());
    let (dims, ty, normalized) = (accessor.dimensions(), accessor.data_type(), accessor.normalized());
    let ok = match role {
        "POSITION" | "NORMAL" => dims == Dimensions::Vec3 && ty == DataType::F32,
        "TANGENT" => dims == Dimensions::Vec4 && ty == DataType::F32,
        "TEXCOORD_0" => {
            dims == Dimensions::Vec2
                && (ty == DataType::F32 || (normalized && matches!(ty, DataType::U8 | DataType::U16)))
        }
        _ => dims == Dimensions::Scalar && !normalized && matches!(ty, DataType::U8 | DataType::U16 | DataType::U32),
    };
    if ok {
        return Ok(());
    }
    let expected = match role {
        "POSITION" | "NORMAL" => "VEC3 of FLOAT",
        "TANGENT" => "VEC4 of FLOAT",
        "TEXCOORD_0" => "VEC2 of FLOAT, or of normalized UNSIGNED_BYTE / UNSIGNED_SHORT",
        _ => "SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, not normalized",
    };
    Err(problem(
        object,
        format!(
            "used as {role}, is {dims:?} of {ty:?}{}, but {role} must be {expected}",
            if normalized { " (normalized)" } else { "" }
        ),
    ))
}

/// The node graph must be a forest whose roots are the scene's nodes: no node with two parents,
/// no cycle, no scene root that is also a child. Checked without recursion.
pub(crate) fn check_nodes(document: &gltf::Document) -> Result<(), Problem> {
    let nodes = document.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; nodes];
    for node in document.nodes() {
        for child in node.children() {
            let c = child.index();
            if c == node.index() {
                return Err(problem(
                    named("node", c, child.name()),
                    "lists itself as a child (the node hierarchy must be a tree)",
                ));
            }
            if let Some(p) = parent[c] {
                return Err(problem(
                    named("node", c, child.name()),
                    format!(
                        "is a child of both node {p} and node {} (each node has at most one parent)",
                        node.index()
                    ),
                ));
            }
            parent[c] = Some(node.index());
        }
    }
    // With at most one parent each, a cycle is a walk up the parents that never ends.
    let mut state = vec![0u8; nodes]; // 0 unvisited, 1 on the current walk, 2 done
    for start in 0..nodes {
        let mut walk = Vec::new();
        let mut v = Some(start);
        while let Some(n) = v {
            match state[n] {
                2 => break,
                1 => {
                    return Err(problem(
                        format!("node {n}"),
                        "is its own ancestor (a cycle in the node hierarchy)",
                    ));
                }
                _ => {}
            }
            state[n] = 1;
            walk.push(n);
            v = parent[n];
        }
        for n in walk {
            state[n] = 2;
        }
    }
    for scene in document.scenes() {
        for root in scene.nodes() {
            if let Some(p) = parent[root.index()] {
                return Err(problem(
                    named("node", root.index(), root.name()),
                    format!("is a root of scene {} but also a child of node {p}", scene.index()),
                ));
            }
        }
    }
    Ok(())
}
