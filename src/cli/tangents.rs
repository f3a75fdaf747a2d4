//! `relief tangents`: generate (or keep) tangent frames for a built-in mesh or a glTF file and write them as CSV.

use std::fmt::Write as _;
use std::path::Path;

use crate::surface::tangent::{TangentMethod, TangentOutput, ensure_tangents};
use crate::surface::{BUILTIN_NAMES, builtin, load_gltf};

/// Arguments of `relief tangents`.
#[derive(Clone, Debug, clap::Args)]
pub struct TangentsArgs {
    /// A built-in mesh name (quad, cube, sphere, torus, and their `_mirrored` variants) or a
    /// .gltf/.glb file.
    pub mesh: String,
    /// Regenerate tangents with this method, even where the mesh supplies them. Without it,
    /// supplied tangents are kept and missing ones are made with MikkTSpace.
    #[arg(long, value_enum)]
    pub method: Option<TangentMethod>,
    /// Write the CSV here instead of to stdout.
    #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
    pub output: Option<String>,
}

/// Exact CSV header; one line per output vertex follows, in the mesh's own coordinates.
pub const CSV_HEADER: &str = "px,py,pz,nx,ny,nz,u,v,tx,ty,tz,tw";

/// Totals over all primitives, printed to stderr by [`run`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TangentsSummary {
    pub primitives: usize,
    pub vertices: usize,
    pub split_vertices: usize,
    pub degenerate_triangles: usize,
}

/// Runs the subcommand: CSV to `--output` or stdout, the summary to stderr.
pub fn run(args: &TangentsArgs) -> Result<(), String> {
    let (csv, summary) = tangents_csv(args)?;
    match &args.output {
        Some(file) => std::fs::write(file, &csv).map_err(|e| format!("cannot write {file}: {e}"))?,
        None => print!("{csv}"),
    }
    eprintln!(
        "{}: {} primitive(s), {} vertices, {} split vertices, {} degenerate triangles",
        args.mesh, summary.primitives, summary.vertices, summary.split_vertices, summary.degenerate_triangles
    );
    Ok(())
}

/// The CSV text and summary, without any I/O beyond reading the mesh (what `run` writes).
pub fn tangents_csv(args: &TangentsArgs) -> Result<(String, TangentsSummary), String> {
    let meshes = if let Some(mesh) = builtin(&args.mesh) {
        vec![(args.mesh.clone(), mesh)]
    } else if args.mesh.ends_with(".gltf") || args.mesh.ends_with(".glb") {
        load_gltf(Path::new(&args.mesh))
            .map_err(|e| e.to_string())?
            .into_iter()
            .map(|p| (p.name, p.mesh))
            .collect()
    } else {
        return Err(format!(
            "unknown mesh '{}': expected a .gltf/.glb file or one of the built-in meshes: {}",
            args.mesh,
            BUILTIN_NAMES.join(", ")
        ));
    };
    let mut csv = String::from(CSV_HEADER);
    csv.push('\n');
    let mut summary = TangentsSummary::default();
    for (name, mesh) in meshes {
        let TangentOutput {
            mesh,
            split_vertices,
            degenerate_triangles,
        } = ensure_tangents(mesh, args.method).map_err(|e| format!("{name}: {e}"))?;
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
