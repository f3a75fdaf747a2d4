//! `relief bake`: the files hold the library's acceleration data, rounded the safe way.

use std::process::Command;

use relief::surface::accel::{Accel, CONE_RATIO_MAX};
use relief::surface::{Heightfield, load_png};

fn relief(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs")
}

#[test]
fn bake_writes_a_conservative_pyramid_and_cone_map() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bake");
    let _ = std::fs::remove_dir_all(&out);
    let output = relief(&["bake", "materials/max_mip.ron", "-o", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    // materials/max_mip.ron: procedural cobbles, a depth map read from R.
    let compiled = relief::compile_file("materials/max_mip.ron".as_ref(), relief::SceneNeeds::default()).unwrap();
    let textures = relief::render::material::load_textures(&compiled).unwrap();
    let height_slot = compiled.plan.key.slot_of(relief::plan::TextureRole::Height).unwrap();
    let field = Heightfield::from_rgba_component(&textures[height_slot], 0, true).unwrap();
    let accel = Accel::build(&field);

    let pyramid = load_png(&out.join("max_mip.maxmip.png")).unwrap();
    let atlas = accel.pyramid.atlas();
    assert_eq!(
        (pyramid.width, pyramid.height, pyramid.bits),
        (atlas.width, atlas.height, 16)
    );
    for (file, exact) in pyramid.texels.iter().zip(&atlas.texels) {
        for c in 0..4 {
            assert!(
                file[c] >= exact[c] && file[c] - exact[c] < 2.0 / 65535.0,
                "{file:?} {exact:?}"
            );
        }
    }
    let cones = load_png(&out.join("max_mip.cone.png")).unwrap();
    assert_eq!((cones.width, cones.height), (field.width, field.height));
    for (file, exact) in cones.texels.iter().zip(&accel.cones.ratios) {
        let ratio = file[0] * CONE_RATIO_MAX;
        assert!(
            ratio <= *exact && exact - ratio < 2.0 * CONE_RATIO_MAX / 65535.0,
            "{ratio} {exact}"
        );
    }
    assert!(String::from_utf8_lossy(&output.stdout).contains("max_mip.cone.png"));
}

#[test]
fn bake_refuses_a_material_without_a_height_texture() {
    let output = relief(&["bake", "materials/texture_only.ron", "-o", env!("CARGO_TARGET_TMPDIR")]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("reads no height texture"), "{stderr}");
}
