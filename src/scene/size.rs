//! Module size: what minimal permutations save against one all-features "uber" shader.
//!
//! Size is counted on the validated, compacted naga IR (expressions and statements over every
//! function and entry point) and on the WGSL naga writes. Frame time needs the GPU harness.

use std::fmt::Write as _;
use std::path::Path;

use naga::{Block, Statement};

use crate::SceneNeeds;

/// The hand-written uber shader: every structural choice a uniform-driven branch.
pub const UBER_WGSL: &str = include_str!("../../templates/uber.wgsl");

/// Size of a naga module's code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModuleSize {
    /// Functions plus entry points.
    pub functions: usize,
    /// Expressions in all function arenas.
    pub expressions: usize,
    /// Statements, nested blocks included.
    pub statements: usize,
}

/// Counts the code of a module.
pub fn module_size(module: &naga::Module) -> ModuleSize {
    let mut size = ModuleSize::default();
    let functions = module
        .functions
        .iter()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter().map(|e| &e.function));
    for function in functions {
        size.functions += 1;
        size.expressions += function.expressions.len();
        size.statements += block_statements(&function.body);
    }
    size
}

fn block_statements(block: &Block) -> usize {
    block
        .iter()
        .map(|statement| {
            1 + match statement {
                Statement::Block(b) => block_statements(b),
                Statement::If { accept, reject, .. } => block_statements(accept) + block_statements(reject),
                Statement::Switch { cases, .. } => cases.iter().map(|c| block_statements(&c.body)).sum(),
                Statement::Loop { body, continuing, .. } => block_statements(body) + block_statements(continuing),
                _ => 0,
            }
        })
        .sum()
}

/// The uber module, validated like every other module, and its WGSL.
pub fn uber() -> Result<(naga::Module, String), crate::emit::EmitError> {
    let (module, info) = crate::emit::build_module(UBER_WGSL, "uber")?;
    let wgsl = crate::emit::write_wgsl(&module, &info, "uber")?;
    Ok((module, wgsl))
}

/// One row of the size table.
#[derive(Clone, Debug)]
pub struct SizeRow {
    /// The material's file stem.
    pub material: String,
    /// Its permutation key.
    pub key: String,
    /// Its module's size.
    pub size: ModuleSize,
    /// Bytes of its WGSL text.
    pub wgsl_bytes: usize,
}

/// Sizes of every material in `dir` under `needs`, sorted by file name.
pub fn material_sizes(dir: &Path, needs: SceneNeeds) -> Result<Vec<SizeRow>, crate::Error> {
    let io = |error| crate::Error::Io {
        path: dir.to_path_buf(),
        error,
    };
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|path| {
            let compiled = crate::compile_file(path, needs)?;
            Ok(SizeRow {
                material: path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or_default()
                    .to_string(),
                key: compiled.key().to_string(),
                size: module_size(&compiled.module),
                wgsl_bytes: compiled.wgsl.len(),
            })
        })
        .collect()
}

/// The Markdown table of `rows` against the uber shader.
pub fn size_table(rows: &[SizeRow], uber: ModuleSize, uber_wgsl_bytes: usize) -> String {
    let pct = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    let mut out = String::from(
        "| material | permutation key | functions | expressions | statements | WGSL bytes | expressions vs uber | WGSL vs uber |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | `{}` | {} | {} | {} | {} | {:.0}% | {:.0}% |",
            r.material,
            r.key,
            r.size.functions,
            r.size.expressions,
            r.size.statements,
            r.wgsl_bytes,
            pct(r.size.expressions, uber.expressions),
            pct(r.wgsl_bytes, uber_wgsl_bytes)
        );
    }
    let _ = writeln!(
        out,
        "| **uber** (all features, runtime switches) | `uber` | {} | {} | {} | {} | 100% | 100% |",
        uber.functions, uber.expressions, uber.statements, uber_wgsl_bytes
    );
    out
}
