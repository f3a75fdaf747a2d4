//! What the render tests share: the technique classes that set how far two renders of one
//! material may differ, and the bounds for each, measured GPU against CPU.
//!
//! `tests/render_reference.rs` asserts that lavapipe against the CPU reference stays inside
//! these bounds (so they are never below what two independent implementations of the same
//! maths differ by), and `tests/render_snapshots.rs` judges renders against their reference
//! PNGs with the same bounds (so a different driver passes, and a real defect does not).

#![allow(dead_code)]

// The classes and bounds live in the library, where `relief::testing` judges with them too.
#[allow(unused_imports)] // each test binary uses some of them
pub use relief::render::tolerance::{Class, class, reference_tolerance, srgb_tolerance, tolerance};

/// Every `.ron` file under `materials/`, subfolders included (`materials/compare/`), sorted
/// (the kit's walk: `relief::testing::material_files`).
pub fn material_files() -> Vec<std::path::PathBuf> {
    let files = relief::testing::material_files(&materials_dir()).unwrap_or_else(|e| panic!("{e}"));
    assert!(!files.is_empty(), "no materials");
    files
}

pub fn materials_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("materials")
}

/// A material's name for snapshots: its path under `materials/` without `.ron`, folders joined
/// by `__` (`compare__relief`), so `compare/parallax.ron` and `parallax.ron` do not collide.
pub fn snapshot_stem(path: &std::path::Path) -> String {
    relief::testing::snapshot_stem(path, &materials_dir())
}
