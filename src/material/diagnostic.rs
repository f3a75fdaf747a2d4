//! Material errors with source positions, rendered with codespan-reporting.

use std::fmt;
use std::ops::Range;

use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term;

/// What went wrong, as a stable kind that tests and tools can match on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ErrorKind {
    /// The text is not RON, or does not fit the schema (unknown field, wrong type...).
    Syntax,
    /// A field required by the chosen mode is missing.
    MissingInput,
    /// A field is given that the chosen mode never reads.
    UnusedInput,
    /// A texture name that `textures` does not define.
    UnknownTexture,
    /// A channel the image does not have.
    MissingChannel,
    /// A number outside its allowed range.
    OutOfRange,
    /// Options that contradict each other.
    Conflict,
    /// A texture file that cannot be read.
    TextureFile,
    /// The input is larger than a cap allows.
    TooLarge,
    /// A graph input names no node of the graph.
    UnknownNode,
    /// A graph node depends on itself.
    Cycle,
    /// A graph value of the wrong type (a colour where a scalar is needed...).
    Type,
}

/// One problem in a material, pointing at the text that caused it.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialError {
    /// What kind of problem it is.
    pub kind: ErrorKind,
    /// The field path, e.g. `samples.min`; empty for syntax errors.
    pub field: String,
    /// What is wrong.
    pub message: String,
    /// What would be right.
    pub help: Option<String>,
    /// Byte range in the source.
    pub span: Range<usize>,
}

/// All the problems of one material file, with the text needed to show them.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    /// The file name as given (what `file:line:column` starts with).
    pub file: String,
    /// The whole text of the file.
    pub source: String,
    /// Every problem found, in source order.
    pub errors: Vec<MaterialError>,
}

impl Diagnostics {
    /// `file:line:column` of the first error (1-based), as editors expect.
    pub fn location(&self) -> String {
        let start = self.errors.first().map_or(0, |e| e.span.start);
        let (line, column) = line_column(&self.source, start);
        format!("{}:{line}:{column}", self.file)
    }

    /// The plain-text report: every error with its line, a caret and the fix.
    pub fn render(&self) -> String {
        let file = SimpleFile::new(&self.file, &self.source);
        let config = term::Config::default();
        let mut out = String::new();
        for error in &self.errors {
            let (line, column) = line_column(&self.source, error.span.start);
            let mut diagnostic = Diagnostic::error()
                .with_message(format!("{}:{line}:{column}: {}", self.file, error.message))
                .with_labels(vec![Label::primary((), clamp_span(&error.span, &self.source))]);
            if let Some(help) = &error.help {
                diagnostic = diagnostic.with_notes(vec![format!("help: {help}")]);
            }
            match term::emit_into_string(&config, &file, &diagnostic) {
                Ok(text) => out.push_str(&text),
                Err(_) => out.push_str(&format!("error: {}:{line}:{column}: {}\n", self.file, error.message)),
            }
        }
        out
    }
}

/// The warnings of a material that checked (`CheckedMaterial::warnings`), rendered as
/// `render` renders errors, with `warning` in place of `error`.
pub fn render_warnings(file: &str, source: &str, warnings: &[MaterialError]) -> String {
    let files = SimpleFile::new(file, source);
    let mut out = String::new();
    for w in warnings {
        let (line, column) = line_column(source, w.span.start);
        let mut diagnostic = Diagnostic::warning()
            .with_message(format!("{file}:{line}:{column}: {}", w.message))
            .with_labels(vec![Label::primary((), clamp_span(&w.span, source))]);
        if let Some(help) = &w.help {
            diagnostic = diagnostic.with_notes(vec![format!("help: {help}")]);
        }
        match term::emit_into_string(&term::Config::default(), &files, &diagnostic) {
            Ok(text) => out.push_str(&text),
            Err(_) => out.push_str(&format!("warning: {file}:{line}:{column}: {}\n", w.message)),
        }
    }
    out
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for Diagnostics {}

fn clamp_span(span: &Range<usize>, source: &str) -> Range<usize> {
    let start = floor_char_boundary(source, span.start.min(source.len()));
    let end = floor_char_boundary(source, span.end.clamp(start, source.len()));
    start..end
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(source, offset.min(source.len()));
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, source[line_start..offset].chars().count() + 1)
}

/// Byte offset of a 1-based (line, column) pair as ron reports it.
pub(crate) fn offset_of(source: &str, line: usize, column: usize) -> usize {
    let mut offset = 0;
    for (index, text) in source.split_inclusive('\n').enumerate() {
        if index + 1 == line {
            let within: usize = text.chars().take(column.saturating_sub(1)).map(char::len_utf8).sum();
            return offset + within;
        }
        offset += text.len();
    }
    source.len()
}

/// Finds where a field path (`["samples", "min"]`) is written, so that semantic errors point at
/// the text. Keys are found in order, each after the previous one, skipping strings and
/// comments; a map key is given with its quotes (`"\"bricks\""`). Falls back to the deepest key
/// found, then to the start of the file.
pub(crate) fn locate(source: &str, path: &[&str]) -> Range<usize> {
    let tokens = key_tokens(source);
    let mut from = 0;
    let mut found = 0..0;
    for segment in path {
        match tokens.iter().find(|(start, text)| *start >= from && text == segment) {
            Some((start, text)) => {
                found = *start..*start + text.len();
                from = *start + text.len();
            }
            None => break,
        }
    }
    found
}

/// Every `name:` or `"name":` key of a RON text, with its byte offset.
fn key_tokens(source: &str) -> Vec<(usize, String)> {
    let bytes = source.as_bytes();
    let mut keys = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
        } else if c == b'/' && bytes.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < bytes.len() && !(bytes[i] == b'*' && bytes[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if c == b'"' {
            let start = i;
            i += 1;
            while i < bytes.len() && bytes[i] != b'"' {
                if bytes[i] == b'\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            let end = i.min(bytes.len());
            if followed_by_colon(bytes, end) {
                keys.push((start, source[start..end].to_string()));
            }
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            if followed_by_colon(bytes, i) {
                keys.push((start, source[start..i].to_string()));
            }
        } else {
            i += 1;
        }
    }
    keys
}

fn followed_by_colon(bytes: &[u8], mut i: usize) -> bool {
    while i < bytes.len() && bytes[i].is_ascii_whitespace() {
        i += 1;
    }
    bytes.get(i) == Some(&b':')
}

/// The text a user sees for an error: material and scene diagnostics render with their source
/// lines and carets, anything else as one `error: ...` line.
pub fn report(error: &crate::Error) -> String {
    match error {
        crate::Error::Material(diagnostics) => diagnostics.render(),
        other => format!("error: {other}\n"),
    }
}
