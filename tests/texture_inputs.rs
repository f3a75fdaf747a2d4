//! Texture files that are missing, corrupt, not PNG, 16-bit, grey where RGB is expected, or too
//! large: each is accepted or gives a clear error naming the file and what was expected. The
//! rendered error texts are snapshots (`snapshots/texture_inputs/`).

use std::path::{Path, PathBuf};

use relief::material::ErrorKind;

/// A fresh folder for this test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relief-texture-inputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn compile(dir: &Path, source: &str) -> Result<relief::Compiled, relief::Error> {
    relief::compile_str(source, "inputs.ron", dir, Default::default())
}

/// The error a material gives: its kinds and its rendered text, with the folder normalised.
fn rejection(dir: &Path, source: &str) -> (Vec<ErrorKind>, String) {
    match compile(dir, source) {
        Err(relief::Error::Material(d)) => {
            let text = d.render().replace(&dir.display().to_string(), "$DIR");
            (d.errors.iter().map(|e| e.kind).collect(), text)
        }
        Err(other) => panic!("expected a material error, got {other}"),
        Ok(c) => panic!("expected a rejection, compiled {}", c.key()),
    }
}

fn snapshot(name: &str, text: &str) {
    insta::with_settings!({snapshot_path => "../snapshots/texture_inputs", prepend_module_to_snapshot => false}, {
        insta::assert_snapshot!(name, text);
    });
}

fn height_material(file: &str) -> String {
    format!(
        "(\n    mode: HeightField,\n    textures: {{ \"heights\": File(\"{file}\") }},\n    height: (source: Texture(texture: \"heights\")),\n)\n"
    )
}

fn normal_material(file: &str) -> String {
    format!(
        "(\n    mode: NormalMap,\n    textures: {{ \"normals\": File(\"{file}\") }},\n    normal_map: (texture: \"normals\"),\n)\n"
    )
}

#[test]
fn missing_file() {
    let dir = folder("missing");
    let (kinds, text) = rejection(&dir, &height_material("nowhere/heights.png"));
    assert_eq!(kinds, [ErrorKind::TextureFile]);
    assert!(
        text.contains("nowhere/heights.png") && text.contains("inputs.ron:3:17"),
        "{text}"
    );
    snapshot("missing_file", &text);
}

#[test]
fn corrupt_png() {
    let dir = folder("corrupt");
    // Deterministic noise after a PNG signature: the header chunk cannot be read.
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut state = 0x2545_f491_u32;
    for _ in 0..256 {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        bytes.push(state as u8);
    }
    std::fs::write(dir.join("noise.png"), &bytes).unwrap();
    let (kinds, text) = rejection(&dir, &height_material("noise.png"));
    assert_eq!(kinds, [ErrorKind::TextureFile]);
    assert!(text.contains("noise.png") && text.contains("corrupt PNG"), "{text}");
    snapshot("corrupt_png", &text);

    // Random bytes without the signature, named .png.
    std::fs::write(dir.join("random.png"), &bytes[8..]).unwrap();
    let (kinds, text) = rejection(&dir, &height_material("random.png"));
    assert_eq!(kinds, [ErrorKind::TextureFile]);
    assert!(text.contains("random.png"), "{text}");
    snapshot("random_bytes_png", &text);
}

#[test]
fn not_a_png() {
    let dir = folder("not-png");
    // A GIF's bytes under a .png name: the content decides, not the name.
    std::fs::write(dir.join("actually_gif.png"), b"GIF89a\x01\x00\x01\x00\x00\x00\x00;").unwrap();
    let (kinds, text) = rejection(&dir, &height_material("actually_gif.png"));
    assert_eq!(kinds, [ErrorKind::TextureFile]);
    assert!(
        text.contains("actually_gif.png") && text.contains("not a PNG"),
        "{text}"
    );
    snapshot("gif_named_png", &text);
    std::fs::write(dir.join("heights.txt"), "0 1 0\n1 0 1\n").unwrap();
    let (kinds, text) = rejection(&dir, &height_material("heights.txt"));
    assert_eq!(kinds, [ErrorKind::TextureFile]);
    assert!(text.contains("heights.txt") && text.contains("not a PNG"), "{text}");
    snapshot("text_file", &text);
}

/// 16-bit PNGs are accepted (documented on `TextureSource::File`): heights need the precision.
#[test]
fn sixteen_bit_pngs_are_accepted() {
    let dir = folder("16bit");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(8, 8, |x, y| image::Luma([(x * 8000 + y * 100) as u16]))
        .save(dir.join("heights16.png"))
        .unwrap();
    image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_pixel(8, 8, image::Rgb([32768, 32768, 65535]))
        .save(dir.join("normals16.png"))
        .unwrap();
    let compiled = compile(&dir, &height_material("heights16.png")).expect("a 16-bit grey height map");
    assert!(
        compiled.key().to_string().starts_with("heightfield"),
        "{}",
        compiled.key()
    );
    compile(&dir, &normal_material("normals16.png")).expect("a 16-bit RGB normal map");
    // A 16-bit grey normal map is still grey: the depth never stands in for channels.
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(8, 8)
        .save(dir.join("grey16.png"))
        .unwrap();
    let (kinds, _) = rejection(&dir, &normal_material("grey16.png"));
    assert_eq!(kinds, [ErrorKind::MissingChannel]);
}

#[test]
fn grey_png_as_normal_map() {
    let dir = folder("grey");
    image::GrayImage::new(8, 8).save(dir.join("grey.png")).unwrap();
    let (kinds, text) = rejection(&dir, &normal_material("grey.png"));
    assert_eq!(kinds, [ErrorKind::MissingChannel]);
    assert!(
        text.contains("\"normals\"") && text.contains("grey.png") && text.contains("needs R, G and B"),
        "{text}"
    );
    snapshot("grey_as_normal_map", &text);
    // A grey image has no alpha to read heights from either.
    let source = "(\n    mode: HeightField,\n    textures: { \"heights\": File(\"grey.png\") },\n    height: (source: Texture(texture: \"heights\", channel: A)),\n)\n";
    let (kinds, text) = rejection(&dir, source);
    assert_eq!(kinds, [ErrorKind::MissingChannel]);
    assert!(text.contains("grey.png") && text.contains("no channel A"), "{text}");
    snapshot("grey_alpha_channel", &text);
}

#[test]
fn too_large_png() {
    let dir = folder("large");
    image::GrayImage::new(4097, 2).save(dir.join("wide.png")).unwrap();
    let (kinds, text) = rejection(&dir, &height_material("wide.png"));
    assert_eq!(kinds, [ErrorKind::TooLarge]);
    assert!(
        text.contains("wide.png") && text.contains("4097x2") && text.contains("4096"),
        "{text}"
    );
    snapshot("too_large", &text);
}
