//! Every cap of `relief::material` caps.rs, at the cap (accepted) and one past it (rejected with
//! the right kind and a message that names the cap).

use std::path::Path;

use relief::material::*;
use relief::{Error, SceneNeeds};

fn check_in(source: &str, dir: &Path, needs: SceneNeeds) -> Result<relief::Compiled, Error> {
    relief::compile_str(source, "caps.ron", dir, needs)
}

fn check(source: &str) -> Result<relief::Compiled, Error> {
    check_in(source, Path::new("."), SceneNeeds::default())
}

/// The material errors of a rejection (panics on acceptance or another error).
fn material_errors(result: Result<relief::Compiled, Error>) -> Vec<MaterialError> {
    match result {
        Err(Error::Material(d)) => {
            assert!(
                d.render().contains("caps.ron:"),
                "rendered text names the file: {}",
                d.render()
            );
            d.errors
        }
        Err(other) => panic!("expected a material error, got {other}"),
        Ok(c) => panic!("expected a rejection, compiled {}", c.key()),
    }
}

fn assert_rejected(result: Result<relief::Compiled, Error>, kind: ErrorKind, field: &str, cap: &str) {
    let errors = material_errors(result);
    assert!(
        errors
            .iter()
            .any(|e| e.kind == kind && e.field.starts_with(field) && e.message.contains(cap)),
        "expected {kind:?} on {field} naming {cap}, got {errors:#?}"
    );
}

fn relief_source(min: u32, max: u32, steps: u32) -> String {
    format!(
        r#"(mode: Relief, textures: {{ "h": Procedural(pattern: Bumps, output: Height) }},
            height: (source: Texture(texture: "h")), samples: (min: {min}, max: {max}), refine_steps: {steps})"#
    )
}

#[test]
fn samples_cap() {
    assert_eq!(MAX_SAMPLES, 256);
    check(&relief_source(1, 256, 5)).expect("256 samples is the cap");
    assert_rejected(
        check(&relief_source(1, 257, 5)),
        ErrorKind::OutOfRange,
        "samples.max",
        "256",
    );
    assert_rejected(
        check(&relief_source(257, 257, 5)),
        ErrorKind::OutOfRange,
        "samples.min",
        "256",
    );
}

#[test]
fn refine_steps_cap() {
    assert_eq!(MAX_REFINE_STEPS, 16);
    check(&relief_source(8, 32, 16)).expect("16 steps is the cap");
    assert_rejected(
        check(&relief_source(8, 32, 17)),
        ErrorKind::OutOfRange,
        "refine_steps",
        "16",
    );
}

fn shadow_source(samples: u32, softness: f32) -> String {
    format!(
        r#"(mode: Relief, textures: {{ "h": Procedural(pattern: Bumps, output: Height) }},
            height: (source: Texture(texture: "h")), shadows: (samples: {samples}, soft: true, softness: {softness:?}))"#
    )
}

#[test]
fn shadow_samples_and_softness_caps() {
    assert_eq!(MAX_SHADOW_SAMPLES, 64);
    let at_cap = check(&shadow_source(64, MAX_SHADOW_SOFTNESS)).expect("64 shadow samples is the cap");
    assert!(at_cap.key().to_string().contains(".sh64-soft"), "{}", at_cap.key());
    assert_rejected(
        check(&shadow_source(65, 4.0)),
        ErrorKind::OutOfRange,
        "shadows.samples",
        "64",
    );
    assert_rejected(
        check(&shadow_source(0, 4.0)),
        ErrorKind::OutOfRange,
        "shadows.samples",
        "64",
    );
    assert_rejected(
        check(&shadow_source(8, MAX_SHADOW_SOFTNESS * 2.0)),
        ErrorKind::OutOfRange,
        "shadows.softness",
        "256",
    );
    // Shadows need a march to follow: a single-step mode has none.
    let errors = material_errors(check(
        r#"(mode: Parallax, textures: { "h": Procedural(pattern: Bumps, output: Height) },
            height: (source: Texture(texture: "h")), shadows: (samples: 8))"#,
    ));
    assert!(
        errors
            .iter()
            .any(|e| e.kind == ErrorKind::UnusedInput && e.field == "shadows"),
        "{errors:#?}"
    );
}

fn plan_error(result: Result<relief::Compiled, Error>, cap: &str) {
    match result {
        Err(Error::Plan { error, .. }) => {
            assert!(error.message.contains(cap), "plan error names {cap}: {error}");
            assert!(!error.field.is_empty());
        }
        Err(other) => panic!("expected a plan error, got {other}"),
        Ok(c) => panic!("expected a rejection, compiled {}", c.key()),
    }
}

#[test]
fn lights_cap() {
    assert_eq!(MAX_LIGHTS, 16);
    let world = r#"(mode: TextureOnly, textures: { "a": Procedural(pattern: Bricks, output: Albedo) }, albedo: "a", lighting: (space: World))"#;
    let compiled = check_in(
        world,
        Path::new("."),
        SceneNeeds {
            lights: 16,
            reflections: false,
        },
    )
    .expect("16 lights is the cap");
    assert_eq!(compiled.plan.key.lights, 16);
    plan_error(
        check_in(
            world,
            Path::new("."),
            SceneNeeds {
                lights: 17,
                reflections: false,
            },
        ),
        "16",
    );
}

#[test]
fn tangent_space_lights_cap() {
    assert_eq!(MAX_TANGENT_SPACE_LIGHTS, 8);
    let tangent = r#"(mode: NormalMap, textures: { "n": Procedural(pattern: Bricks, output: Normal) }, normal_map: (texture: "n"), lighting: (space: Tangent))"#;
    let compiled = check_in(
        tangent,
        Path::new("."),
        SceneNeeds {
            lights: 8,
            reflections: false,
        },
    )
    .expect("8 tangent-space lights is the cap");
    assert_eq!(compiled.plan.key.lighting, relief::plan::Space::Tangent);
    plan_error(
        check_in(
            tangent,
            Path::new("."),
            SceneNeeds {
                lights: 9,
                reflections: false,
            },
        ),
        "8",
    );
}

fn textures_source(count: usize) -> String {
    let textures: Vec<String> = (0..count)
        .map(|i| format!(r#""t{i}": Procedural(pattern: Bricks, output: Albedo)"#))
        .collect();
    format!(
        r#"(mode: TextureOnly, textures: {{ {} }}, albedo: "t0")"#,
        textures.join(", ")
    )
}

#[test]
fn textures_per_material_cap() {
    assert_eq!(MAX_TEXTURES, 8);
    // A material reads at most four images, so eight declared textures are always partly
    // unused; at the cap the only complaint is that, never the cap.
    let at_cap = material_errors(check(&textures_source(8)));
    assert!(at_cap.iter().all(|e| e.kind == ErrorKind::UnusedInput), "{at_cap:#?}");
    assert_rejected(check(&textures_source(9)), ErrorKind::TooLarge, "textures", "8");
}

fn procedural_size(size: u32) -> String {
    format!(
        r#"(mode: TextureOnly, textures: {{ "a": Procedural(pattern: Bricks, output: Albedo, size: {size}) }}, albedo: "a")"#
    )
}

#[test]
fn procedural_texture_size_cap() {
    assert_eq!(MAX_TEXTURE_SIZE, 4096);
    check(&procedural_size(4096)).expect("4096 is the cap");
    assert_rejected(
        check(&procedural_size(4097)),
        ErrorKind::TooLarge,
        "textures.\"a\"",
        "4096",
    );
    assert_rejected(
        check(&procedural_size(0)),
        ErrorKind::OutOfRange,
        "textures.\"a\"",
        "4096",
    );
}

#[test]
fn png_texture_size_cap() {
    let dir = std::env::temp_dir().join(format!("relief-caps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    image::GrayImage::new(4096, 1).save(dir.join("at_cap.png")).unwrap();
    image::GrayImage::new(1, 4097).save(dir.join("over_cap.png")).unwrap();
    let source = |file: &str| {
        format!(r#"(mode: HeightField, textures: {{ "h": File("{file}") }}, height: (source: Texture(texture: "h")))"#)
    };
    let at_cap = check_in(&source("at_cap.png"), &dir, SceneNeeds::default());
    let over = check_in(&source("over_cap.png"), &dir, SceneNeeds::default());
    let _ = std::fs::remove_dir_all(&dir);
    at_cap.expect("a 4096-texel edge is the cap");
    let errors = material_errors(over);
    assert!(
        errors.iter().any(|e| e.kind == ErrorKind::TooLarge
            && e.message.contains("4096")
            && e.message.contains("over_cap.png")
            && e.message.contains("1x4097")),
        "{errors:#?}"
    );
}

/// A valid material padded with a comment to exactly `bytes` bytes.
fn padded(bytes: usize) -> String {
    let mut source = String::from(
        r#"(mode: TextureOnly, textures: { "a": Procedural(pattern: Bricks, output: Albedo) }, albedo: "a")"#,
    );
    source.push_str("\n//");
    while source.len() < bytes {
        source.push('x');
    }
    assert_eq!(source.len(), bytes);
    source
}

#[test]
fn material_size_cap() {
    assert_eq!(MAX_MATERIAL_BYTES, 65536);
    check(&padded(65536)).expect("64 KiB is the cap");
    assert_rejected(check(&padded(65537)), ErrorKind::TooLarge, "", "65536");
    // Files are capped before they are read.
    let dir = std::env::temp_dir().join(format!("relief-caps-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("at_cap.ron"), padded(65536)).unwrap();
    std::fs::write(dir.join("over_cap.ron"), padded(65537)).unwrap();
    let at_cap = relief::compile_file(&dir.join("at_cap.ron"), SceneNeeds::default());
    let over = relief::compile_file(&dir.join("over_cap.ron"), SceneNeeds::default());
    let _ = std::fs::remove_dir_all(&dir);
    at_cap.expect("a 64 KiB file is the cap");
    match over {
        Err(e @ Error::Io { .. }) => assert!(
            e.to_string().contains("65536") && e.to_string().contains("over_cap.ron"),
            "{e}"
        ),
        other => panic!("expected an I/O error naming the cap, got {other:?}"),
    }
}

fn height_source(scale: f32, bias: f32) -> String {
    format!(
        r#"(mode: Parallax, textures: {{ "h": Procedural(pattern: Bumps, output: Height) }}, height: (source: Texture(texture: "h"), scale: {scale:?}, bias: {bias:?}))"#
    )
}

#[test]
fn height_scale_and_bias_bounds() {
    assert_eq!(MAX_HEIGHT_SCALE, 1.0);
    let above = f32::from_bits(1.0f32.to_bits() + 1);
    check(&height_source(1.0, 1.0)).expect("scale and bias at the cap");
    check(&height_source(0.0, -1.0)).expect("scale 0 and bias -1 at the bounds");
    assert_rejected(
        check(&height_source(above, 0.0)),
        ErrorKind::OutOfRange,
        "height.scale",
        "[0, 1]",
    );
    assert_rejected(
        check(&height_source(-0.01, 0.0)),
        ErrorKind::OutOfRange,
        "height.scale",
        "[0, 1]",
    );
    assert_rejected(
        check(&height_source(0.05, above)),
        ErrorKind::OutOfRange,
        "height.bias",
        "[-1, 1]",
    );
    assert_rejected(
        check(&height_source(0.05, -above)),
        ErrorKind::OutOfRange,
        "height.bias",
        "[-1, 1]",
    );
}

#[test]
fn shininess_cap() {
    assert_eq!(MAX_SHININESS, 4096.0);
    let source = |s: f32| {
        format!(
            r#"(mode: TextureOnly, textures: {{ "a": Procedural(pattern: Bricks, output: Albedo) }}, albedo: "a", lighting: (shininess: {s:?}))"#
        )
    };
    check(&source(4096.0)).expect("4096 is the cap");
    assert_rejected(
        check(&source(4097.0)),
        ErrorKind::OutOfRange,
        "lighting.shininess",
        "4096",
    );
}
