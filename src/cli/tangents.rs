//! `relief tangents`: generate (or keep) tangent frames for a built-in mesh or a glTF file and write them as CSV.

use relief::surface::{TangentMethod, tangents_csv};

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

/// Runs the subcommand: CSV to `--output` or stdout, the summary to stderr.
pub fn run(args: &TangentsArgs) -> Result<(), String> {
    let (csv, summary) = tangents_csv(&args.mesh, args.method)?;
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
