//! The insta side of the kit (cargo feature `testing`): one call from a downstream test.

use std::path::Path;

use super::{Content, Options, collect};

/// Snapshots every permutation of `source` (a folder of materials, or a scene file) into the
/// folder `snapshots`, both relative to `root` (pass `env!("CARGO_MANIFEST_DIR")`, or use
/// [`crate::assert_snapshots!`], which does): the WGSL, layout and `options.targets` through
/// insta (`NAME.wgsl.snap`, ...; SPIR-V as a binary snapshot), and each render against
/// `NAME@VIEW.png`, judged like relief's own renders and written when missing and `CI` is unset;
/// a changed render leaves `NAME@VIEW-actual.png` and `NAME@VIEW-difference.png` beside it.
///
/// # Panics
/// After checking every snapshot, when any differs (listing each), or when `source` does not
/// compile (with relief's report of why).
pub fn assert_snapshots(root: &Path, source: impl AsRef<Path>, snapshots: impl AsRef<Path>, options: &Options) {
    let source = root.join(source);
    let snapshots = root.join(snapshots);
    let entries = collect(&source, options).unwrap_or_else(|e| panic!("{}:\n{e}", source.display()));
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(&snapshots);
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    let mut failures = Vec::new();
    settings.bind(|| {
        for entry in &entries {
            let result = match &entry.content {
                Content::Text(text) => std::panic::catch_unwind(|| insta::assert_snapshot!(entry.name.as_str(), text))
                    .map_err(|_| "its text differs (insta printed the diff above)".to_string()),
                Content::Binary(bytes) => {
                    std::panic::catch_unwind(|| insta::assert_binary_snapshot!(entry.name.as_str(), bytes.clone()))
                        .map_err(|_| "its bytes differ".to_string())
                }
                Content::Render { frame, tolerance } => {
                    crate::render::check_covered_against_reference(frame, &snapshots.join(&entry.name), *tolerance)
                        .map(|_| ())
                }
            };
            if let Err(why) = result {
                failures.push(format!("{} ({}): {why}", entry.name, entry.permutation));
            }
        }
    });
    assert!(
        failures.is_empty(),
        "{} of {} snapshots changed:\n{}",
        failures.len(),
        entries.len(),
        failures.join("\n")
    );
}

/// `assert_snapshots!("materials", "snapshots")`: [`assert_snapshots`] relative to the calling
/// crate's manifest folder, with [`Options::default`] unless options are given.
#[macro_export]
macro_rules! assert_snapshots {
    ($source:expr, $snapshots:expr $(,)?) => {
        $crate::assert_snapshots!($source, $snapshots, &$crate::testing::Options::default())
    };
    ($source:expr, $snapshots:expr, $options:expr $(,)?) => {
        $crate::testing::assert_snapshots(
            ::std::path::Path::new(env!("CARGO_MANIFEST_DIR")),
            $source,
            $snapshots,
            $options,
        )
    };
}
