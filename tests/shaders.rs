//! Shader snapshots: every material under `materials/` (subfolders included: `compare/relief.ron`
//! is kept as `wgsl@compare__relief.ron.snap`) compiles, validates, and its WGSL and layout are
//! kept by insta. A new material file gets its snapshots with no new test code.

use std::path::Path;

fn compile(path: &Path) -> relief::Compiled {
    relief::compile_file(path, relief::SceneNeeds::default()).unwrap_or_else(|error| {
        panic!(
            "{} does not compile:\n{}",
            path.display(),
            relief::material::report(&error)
        )
    })
}

#[test]
fn every_material_compiles_to_snapshotted_wgsl() {
    insta::with_settings!({ snapshot_path => "../snapshots/shaders", prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::glob!("../materials", "**/*.ron", |path| {
            let compiled = compile(path);
            // naga's writer output must itself parse and validate: what users get is valid.
            let reparsed = naga::front::wgsl::parse_str(&compiled.wgsl).expect("emitted WGSL parses");
            relief::emit::validate(&reparsed).expect("emitted WGSL validates");
            insta::assert_snapshot!("wgsl", format!("// key: {}\n{}", compiled.key(), compiled.wgsl));
            insta::assert_snapshot!("layout", ron::ser::to_string_pretty(&compiled.layout, Default::default()).unwrap());
        });
    });
}

#[test]
fn materials_folder_has_one_material_per_technique() {
    let mut modes = std::collections::BTreeSet::new();
    for path in relief::material::ron_files("materials".as_ref()).unwrap() {
        modes.insert(compile(&path).key().technique().mode);
    }
    for mode in relief::material::Mode::ALL {
        assert!(modes.contains(&mode), "no material in materials/ uses mode {mode:?}");
    }
}
