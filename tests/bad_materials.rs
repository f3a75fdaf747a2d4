//! Error snapshots: every file in `tests/bad/` is rejected, never panics, and its rendered
//! diagnostic (file:line:column, the line, a caret, the fix) is kept by insta.

use std::collections::BTreeSet;
use std::path::Path;

fn rejection(path: &Path) -> relief::material::Diagnostics {
    let source = std::fs::read_to_string(path).unwrap();
    let file = format!("tests/bad/{}", path.file_name().unwrap().to_string_lossy());
    // A relative folder, so that messages naming the folder do not depend on the checkout.
    match relief::material::parse_material(&source, &file, Path::new("tests/bad")) {
        Ok(_) => panic!("{file} was accepted; every file in tests/bad must be rejected"),
        Err(diagnostics) => diagnostics,
    }
}

#[test]
fn every_bad_material_is_rejected_with_a_positioned_message() {
    insta::with_settings!({ snapshot_path => "../snapshots/errors", prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::glob!("bad", "*.ron", |path| {
            let diagnostics = rejection(path);
            let text = diagnostics.render();
            assert!(text.contains(&diagnostics.location()), "the report names file:line:column");
            for error in &diagnostics.errors {
                assert!(error.span.end <= diagnostics.source.len(), "span inside the source");
                if error.kind != relief::material::ErrorKind::Syntax {
                    assert!(!error.field.is_empty(), "semantic errors name the field");
                    assert!(error.help.is_some(), "semantic errors say what would be right");
                }
            }
            insta::assert_snapshot!("error", text);
        });
    });
}

#[test]
fn bad_materials_cover_at_least_fifteen_kinds_of_mistake() {
    let mut files = 0;
    let mut kinds = BTreeSet::new();
    let mut messages = BTreeSet::new();
    for entry in std::fs::read_dir("tests/bad").unwrap() {
        let path = entry.unwrap().path();
        files += 1;
        for error in rejection(&path).errors {
            kinds.insert(error.kind);
            // The message shape without numbers and names: one per kind of mistake.
            messages.insert(
                error
                    .message
                    .split(|c: char| c == '"' || c.is_ascii_digit())
                    .next()
                    .unwrap()
                    .to_string(),
            );
        }
    }
    eprintln!(
        "{files} bad files, {} error kinds, {} distinct messages",
        kinds.len(),
        messages.len()
    );
    assert!(
        files >= 15 && messages.len() >= 15,
        "{files} files, {} distinct messages",
        messages.len()
    );
}
