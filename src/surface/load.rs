//! Meshes by name: a built-in mesh or a glTF file, for drawing (merged into one mesh) or for
//! listing tangent frames as CSV (`relief tangents`).

use std::fmt::Write as _;
use std::path::Path;

use super::mesh::{BUILTIN_NAMES, Mesh, builtin};
use super::tangent::{TangentMethod, TangentOutput, ensure_tangents};
use super::{GltfPart, GltfPrimitive, load_gltf};

/// Exact header of the tangent CSV; one line per output vertex follows, in the mesh's own
/// coordinates.
pub const TANGENTS_CSV_HEADER: &str = "px,py,pz,nx,ny,nz,u,v,tx,ty,tz,tw";

/// Totals over all primitives of a [`tangents_csv`] run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TangentsSummary {
    /// Primitives (1 for a built-in mesh).
    pub primitives: usize,
    /// Output vertices, split ones included (the CSV's line count).
    pub vertices: usize,
    /// Vertices added where mirrored uvs needed two frames.
    pub split_vertices: usize,
    /// Triangles with no uv area (their tangents come from neighbours or a fallback).
    pub degenerate_triangles: usize,
}

fn is_gltf(name: &str) -> bool {
    name.ends_with(".gltf") || name.ends_with(".glb")
}

fn unknown_mesh(name: &str, list: &str) -> String {
    format!(
        "unknown mesh '{name}': expected a .gltf/.glb file or one of {list}{}",
        BUILTIN_NAMES.join(", ")
    )
}

/// A built-in mesh, or every primitive of a glTF file merged into one mesh in world space
/// (node transforms applied; tangents kept where supplied, MikkTSpace where missing).
pub fn load_mesh(name: &str) -> Result<Mesh, String> {
    load_mesh_part(name, None)
}

/// [`load_mesh`], keeping only the glTF primitives `part` selects (all with `None`). A part of
/// a built-in mesh, or one that selects nothing, is an error naming it.
pub fn load_mesh_part(name: &str, part: Option<&GltfPart>) -> Result<Mesh, String> {
    if let Some(mesh) = builtin(name) {
        return match part {
            None => Ok(mesh),
            Some(_) => Err(format!(
                "'{name}' is a built-in mesh: it has no glTF primitives to select"
            )),
        };
    }
    if !is_gltf(name) {
        return Err(unknown_mesh(name, ""));
    }
    let mut merged = Mesh {
        tangents: Some(Vec::new()),
        ..Mesh::default()
    };
    let primitives = load_gltf(Path::new(name)).map_err(|e| e.to_string())?;
    let selected: Vec<GltfPrimitive> = primitives
        .into_iter()
        .filter(|p| part.is_none_or(|part| part.selects(&p.part)))
        .collect();
    if let (Some(part), true) = (part, selected.is_empty()) {
        return Err(format!(
            "{name} has no primitive {} of mesh {}{}",
            part.primitive,
            part.mesh,
            part.node.map(|n| format!(" placed by node {n}")).unwrap_or_default()
        ));
    }
    for primitive in selected {
        let GltfPrimitive {
            name: primitive_name,
            mesh,
            transform: m,
            ..
        } = primitive;
        let mesh = ensure_tangents(mesh, None)
            .map_err(|e| format!("{primitive_name}: {e}"))?
            .mesh;
        let normal_matrix = m.inverse().transpose();
        let base = merged.positions.len() as u32;
        merged
            .positions
            .extend(mesh.positions.iter().map(|p| m.transform_point3(*p)));
        merged.normals.extend(
            mesh.normals
                .iter()
                .map(|n| normal_matrix.transform_vector3(*n).normalize_or_zero()),
        );
        merged.uvs.extend_from_slice(&mesh.uvs);
        let tangents = mesh.tangents.as_deref().unwrap_or(&[]);
        // A mirroring transform flips the handedness of the frame.
        let flip = if m.determinant() < 0.0 { -1.0 } else { 1.0 };
        merged.tangents.as_mut().expect("set above").extend(
            tangents
                .iter()
                .map(|t| m.transform_vector3(t.truncate()).normalize_or_zero().extend(t.w * flip)),
        );
        if flip < 0.0 {
            // A mirroring transform also turns counter-clockwise (front) faces clockwise.
            merged.indices.extend(
                mesh.indices
                    .chunks_exact(3)
                    .flat_map(|t| [t[0] + base, t[2] + base, t[1] + base]),
            );
        } else {
            merged.indices.extend(mesh.indices.iter().map(|i| i + base));
        }
    }
    if merged.indices.is_empty() {
        return Err(format!("{name} has no triangles"));
    }
    Ok(merged)
}

/// The tangent CSV of a built-in mesh or of every primitive of a glTF file (in each
/// primitive's own coordinates), and its totals. `method` regenerates every frame; `None`
/// keeps supplied tangents and makes missing ones with MikkTSpace.
pub fn tangents_csv(mesh: &str, method: Option<TangentMethod>) -> Result<(String, TangentsSummary), String> {
    let meshes = if let Some(built) = builtin(mesh) {
        vec![(mesh.to_string(), built)]
    } else if is_gltf(mesh) {
        load_gltf(Path::new(mesh))
            .map_err(|e| e.to_string())?
            .into_iter()
            .map(|p| (p.name, p.mesh))
            .collect()
    } else {
        return Err(unknown_mesh(mesh, "the built-in meshes: "));
    };
    let mut csv = String::from(TANGENTS_CSV_HEADER);
    csv.push('\n');
    let mut summary = TangentsSummary::default();
    for (name, mesh) in meshes {
        let TangentOutput {
            mesh,
            split_vertices,
            degenerate_triangles,
        } = ensure_tangents(mesh, method).map_err(|e| format!("{name}: {e}"))?;
        let tangents = mesh.tangents.as_deref().unwrap_or(&[]);
        for (((p, n), uv), t) in mesh.positions.iter().zip(&mesh.normals).zip(&mesh.uvs).zip(tangents) {
            // `{}` on f32 prints the shortest string that parses back to the same value.
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
                p.x, p.y, p.z, n.x, n.y, n.z, uv.x, uv.y, t.x, t.y, t.z, t.w
            );
        }
        summary.primitives += 1;
        summary.vertices += mesh.positions.len();
        summary.split_vertices += split_vertices;
        summary.degenerate_triangles += degenerate_triangles;
    }
    Ok((csv, summary))
}
