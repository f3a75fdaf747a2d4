//! Materials: parse RON text into a [`Material`] and check that it makes sense, with errors
//! that point at the text (`file:line:column`, the line, a caret, and what would be right).

mod caps;
pub(crate) mod diagnostic;
mod schema;
mod validate;

use std::path::{Path, PathBuf};

pub use caps::*;
pub(crate) use diagnostic::locate;
pub use diagnostic::{Diagnostics, ErrorKind, MaterialError, line_column, render_warnings, report};
pub use schema::*;
pub(crate) use validate::has_channel;

/// A material that parsed and passed every check, with what the later stages need to know
/// about its textures.
#[derive(Clone, Debug)]
pub struct CheckedMaterial {
    /// Output name (the `name` field, else the file stem).
    pub name: String,
    /// The material as parsed.
    pub material: Material,
    /// Folder that texture file names are relative to.
    pub base_dir: PathBuf,
    /// Channel count of each declared texture, as read from the image or the procedural table.
    pub texture_channels: std::collections::BTreeMap<String, u8>,
    /// What is legal but probably a mistake (a graph node no slot reads), pointing at the text.
    pub warnings: Vec<MaterialError>,
}

/// Parses and checks one material text. `file` names it in errors; texture files are looked up
/// relative to `base_dir`.
pub fn parse_material(source: &str, file: &str, base_dir: &Path) -> Result<CheckedMaterial, Diagnostics> {
    let fail = |errors: Vec<MaterialError>| Diagnostics {
        file: file.to_string(),
        source: source.to_string(),
        errors,
    };
    if source.len() > MAX_MATERIAL_BYTES {
        return Err(fail(vec![MaterialError {
            kind: ErrorKind::TooLarge,
            field: String::new(),
            message: format!(
                "material file is {} bytes, more than the cap of {MAX_MATERIAL_BYTES}",
                source.len()
            ),
            help: Some("a material is a short description; split it or remove what is unused".into()),
            span: 0..0,
        }]));
    }
    let material: Material = ron_options()
        .from_str(source)
        .map_err(|e| fail(vec![syntax_error(source, &e)]))?;
    let stem = Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("material")
        .to_string();
    validate::check(material, stem, source, base_dir).map_err(fail)
}

/// The `.ron` files of a folder, sorted by name: what data-driven tests and `relief compile DIR`
/// iterate over.
pub fn ron_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "ron") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Reads, parses and checks a material file.
pub fn load_material(path: &Path) -> Result<CheckedMaterial, crate::Error> {
    let source = read_capped(path)?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_material(&source, &path.display().to_string(), &base_dir).map_err(crate::Error::Material)
}

fn read_capped(path: &Path) -> Result<String, crate::Error> {
    let io = |error: std::io::Error| crate::Error::Io {
        path: path.to_path_buf(),
        error,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_MATERIAL_BYTES as u64 {
        return Err(crate::Error::Io {
            path: path.to_path_buf(),
            error: std::io::Error::other(format!(
                "{size} bytes is more than the cap of {MAX_MATERIAL_BYTES} bytes for a material"
            )),
        });
    }
    std::fs::read_to_string(path).map_err(io)
}

/// Writes a material as RON text that [`parse_material`] reads back. Plain `ron::ser::to_string`
/// does not round-trip: it writes `Procedural((pattern: ..))`, which the loader's
/// `unwrap_variant_newtypes` dialect rejects; this writes the loader's dialect.
pub fn to_ron(material: &Material) -> Result<String, ron::Error> {
    ron_options().to_string(material)
}

/// [`to_ron`], indented one field a line, as a person would write the file.
pub fn to_ron_pretty(material: &Material) -> Result<String, ron::Error> {
    ron_options().to_string_pretty(material, ron::ser::PrettyConfig::default())
}

/// RON as materials are written: `Some(..)` may be left out, and newtype variants unwrap, so
/// `Procedural(pattern: Bricks, output: Height)` needs no double parentheses.
pub(crate) fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
}

pub(crate) fn syntax_error(source: &str, error: &ron::error::SpannedError) -> MaterialError {
    let start = diagnostic::offset_of(source, error.span.start.line, error.span.start.col);
    let mut end = diagnostic::offset_of(source, error.span.end.line, error.span.end.col);
    if end <= start {
        end = (start + 1).min(source.len());
    }
    let help = match &error.code {
        ron::Error::NoSuchStructField { expected, found, .. }
        | ron::Error::NoSuchEnumVariant { expected, found, .. } => {
            closest(found, expected).map(|name| format!("did you mean `{name}`?"))
        }
        ron::Error::MissingStructField { field, .. } => Some(format!("add `{field}: ...`")),
        _ => None,
    };
    MaterialError {
        kind: ErrorKind::Syntax,
        field: String::new(),
        message: error.code.to_string(),
        help,
        span: start..end,
    }
}

/// The expected word nearest to a misspelt one, if it is near enough to be a typo.
fn closest<'a>(found: &str, expected: &[&'a str]) -> Option<&'a str> {
    let distance = |a: &str, b: &str| {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut previous = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let substitute = previous + usize::from(ca.to_ascii_lowercase() != cb.to_ascii_lowercase());
                previous = row[j + 1];
                row[j + 1] = substitute.min(row[j] + 1).min(row[j + 1] + 1);
            }
        }
        row[b.len()]
    };
    expected
        .iter()
        .map(|e| (distance(found, e), *e))
        .filter(|(d, e)| *d <= (e.len() / 3).max(2))
        .min()
        .map(|(_, e)| e)
}
