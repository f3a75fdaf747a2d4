//! Pictures as renderers make them: colour spaces (sRGB colour decoded on sampling, data read
//! as it is, lighting in linear light, output encoded by an sRGB target) and texture filtering
//! (mip chains and anisotropy against a supersampled reference at grazing views).

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use relief::material::ColorSpace;
use relief::render::{self, Camera, Frame, Light, Projection, Sampling, TargetFormat, View, reference};
use relief::surface::color::{linear_to_srgb, srgb_to_linear};
use relief::{Compiled, SceneNeeds, compile_str};

fn tmp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir
}

/// A `size` square 8-bit RGB PNG of `texel(x, y)` in `dir`.
fn write_png(dir: &Path, file: &str, size: u32, texel: impl Fn(u32, u32) -> [u8; 3]) {
    image::RgbImage::from_fn(size, size, |x, y| image::Rgb(texel(x, y)))
        .save(dir.join(file))
        .expect("png");
}

fn compile(text: &str, dir: &Path) -> Compiled {
    compile_str(text, "test.ron", dir, SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The quad seen head-on, orthographic, filling the frame.
fn head_on(lights: Vec<Light>, size: u32, format: TargetFormat) -> View {
    let camera = Camera::tilted(0.0, 3.0, Projection::Orthographic { height: 1.9 });
    View::new(camera, lights, size, size, format)
}

/// A texture-only material over `grey.png`, unlit but for the diffuse term.
fn grey_material(color_space: Option<ColorSpace>) -> String {
    let spaces = color_space.map_or(String::new(), |s| format!("color_spaces: {{ \"grey\": {s:?} }},"));
    format!(
        "(mode: TextureOnly, textures: {{ \"grey\": File(\"grey.png\") }}, {spaces} albedo: \"grey\",
          lighting: (ambient: 0.0, specular: 0.0))"
    )
}

fn centre_code(frame: &Frame) -> u8 {
    let p = frame.pixel(frame.width / 2, frame.height / 2);
    (p[0] * 255.0).round() as u8
}

#[test]
fn a_mid_grey_srgb_texture_under_a_light_gives_the_linear_light_code() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let dir = tmp_dir("mid-grey");
    write_png(&dir, "grey.png", 8, |_, _| [128; 3]);
    let quad = relief::surface::builtin("quad").expect("quad");
    let compiled = compile(&grey_material(None), &dir);
    assert_eq!(
        compiled.plan.textures[0].color_space,
        ColorSpace::Srgb,
        "colour files default to sRGB"
    );
    let layout = relief::emit::layout_text(&compiled, Default::default()).expect("layout");
    assert!(layout.contains("color_space: Srgb"), "{layout}");
    // A unit light head-on returns code 128 (decode and encode invert each other); at half the
    // light, linear light gives 0.5 * 0.2159 encoded = code 92, where gamma-space lighting
    // (no decode, no encode) would give 64.
    for (radiance, expected) in [(1.0f32, 128u8), (0.5, 92)] {
        let light = Light::directional(Vec3::Z, Vec3::splat(radiance));
        let view = head_on(vec![light], 16, TargetFormat::Rgba8Srgb);
        let frame = render::render_material(gpu, &compiled, &quad, Mat4::IDENTITY, &view).expect("render");
        let exact = linear_to_srgb(radiance * srgb_to_linear(128.0 / 255.0)) * 255.0;
        assert_eq!(expected, exact.round() as u8);
        // lavapipe's sRGB conversions land within one code of the exact value (93 for 92.37).
        assert!(
            centre_code(&frame).abs_diff(expected) <= 1,
            "radiance {radiance}: {}",
            centre_code(&frame)
        );
        // The CPU reference decodes and encodes the same way.
        let textures = render::material::load_textures(&compiled).expect("textures");
        let cpu = reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
        assert_eq!(centre_code(&cpu.frame), expected, "CPU reference, radiance {radiance}");
        assert!(centre_code(&cpu.frame).abs_diff(centre_code(&frame)) <= 1);
    }
    // The same file declared linear is not decoded: 0.5 * 128/255 encoded is code 137.
    let linear = compile(&grey_material(Some(ColorSpace::Linear)), &dir);
    let light = Light::directional(Vec3::Z, Vec3::splat(0.5));
    let view = head_on(vec![light], 16, TargetFormat::Rgba8Srgb);
    let frame = render::render_material(gpu, &linear, &quad, Mat4::IDENTITY, &view).expect("render");
    assert!(centre_code(&frame).abs_diff(137) <= 1, "{}", centre_code(&frame));
}

#[test]
fn a_linear_data_texture_is_not_decoded() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let dir = tmp_dir("data-texture");
    let texel = [200u8, 90, 220];
    write_png(&dir, "normals.png", 8, |_, _| texel);
    let text = "(mode: NormalMap, textures: { \"n\": File(\"normals.png\") },
        normal_map: (texture: \"n\"), lighting: (space: Tangent), debug: Some(Normal))";
    let compiled = compile(text, &dir);
    assert_eq!(compiled.plan.textures[0].color_space, ColorSpace::Linear);
    let view = head_on(vec![], 16, TargetFormat::Rgba32Float);
    let frame = render::render_material(gpu, &compiled, &quad(), Mat4::IDENTITY, &view).expect("render");
    let n = Vec3::from_array(texel.map(|k| 2.0 * f32::from(k) / 255.0 - 1.0)).normalize();
    let got = Vec3::from_slice(&frame.pixel(8, 8)[..3]);
    assert!(got.distance(n) < 3e-3, "normal {got} read from {texel:?}, expected {n}");
    // Decoded as sRGB it would have been this, far away.
    let decoded = Vec3::from_array(texel.map(|k| 2.0 * srgb_to_linear(f32::from(k) / 255.0) - 1.0)).normalize();
    assert!(got.distance(decoded) > 0.3);
}

fn quad() -> relief::surface::Mesh {
    relief::surface::builtin("quad").expect("quad")
}

/// A floor of 16 x 16 texture tiles (`measure::scene::tiled_quad`) seen in perspective with a
/// 10 degree field of view, the centre ray `view_deg` from the normal: over the frame the view
/// angle runs about 5 degrees either side, and a pixel spans up to `1 / cos` times more texture
/// along v than along u (7x at 82 degrees), which only anisotropic filtering follows.
fn grazing(view_deg: f32, width: u32, height: u32, format: TargetFormat, sampling: Sampling) -> View {
    let camera = Camera::tilted(view_deg, 4.0, Projection::Perspective { fov_y_deg: 10.0 });
    let light = Light::directional(Vec3::new(0.3, 0.4, 0.87), Vec3::ONE);
    View {
        sampling,
        ..View::new(camera, vec![light], width, height, format)
    }
}

/// `frame` averaged over `k x k` blocks in linear light, then encoded: the supersampled picture.
fn downsample_encoded(frame: &Frame, k: u32) -> Frame {
    let (w, h) = (frame.width / k, frame.height / k);
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0.0f32; 4];
            for dy in 0..k {
                for dx in 0..k {
                    let p = frame.pixel(x * k + dx, y * k + dy);
                    (0..4).for_each(|c| sum[c] += p[c]);
                }
            }
            let n = (k * k) as f32;
            pixels.push([
                linear_to_srgb(sum[0] / n),
                linear_to_srgb(sum[1] / n),
                linear_to_srgb(sum[2] / n),
                sum[3] / n,
            ]);
        }
    }
    Frame {
        width: w,
        height: h,
        pixels,
    }
}

/// RMSE over RGB (display-encoded values, 0..1).
fn rgb_rmse(a: &Frame, b: &Frame) -> f32 {
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(pa, pb)| (0..3).map(move |c| f64::from(pa[c] - pb[c]).powi(2)))
        .sum();
    (sum / (3 * a.pixels.len()) as f64).sqrt() as f32
}

const SIZE: u32 = 128;
/// Samples per pixel side of the reference: at 82 degrees a pixel spans 7 times more texture
/// along v than along u, so 16 x 16 samples resolve every texel of level 0.
const SUPERSAMPLE: u32 = 16;

/// (level 0, mipmapped and anisotropic, supersampled reference), all display-encoded.
fn three_pictures(gpu: &render::Gpu, compiled: &Compiled, view_deg: f32) -> [Frame; 3] {
    let floor = relief::measure::scene::tiled_quad(16);
    let draw = |view: &View| render::render_material(gpu, compiled, &floor, Mat4::IDENTITY, view).expect("render");
    let level0 = draw(&grazing(
        view_deg,
        SIZE,
        SIZE,
        TargetFormat::Rgba8Srgb,
        Sampling::Level0,
    ));
    let filtered = draw(&grazing(
        view_deg,
        SIZE,
        SIZE,
        TargetFormat::Rgba8Srgb,
        Sampling::DISPLAY,
    ));
    let fine = draw(&grazing(
        view_deg,
        SIZE * SUPERSAMPLE,
        SIZE * SUPERSAMPLE,
        TargetFormat::Rgba32Float,
        Sampling::Level0,
    ));
    [level0, filtered, downsample_encoded(&fine, SUPERSAMPLE)]
}

#[test]
fn mipmaps_and_anisotropy_approach_the_supersampled_picture_at_grazing_views() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    eprintln!(
        "adapter: {} ({:?}), anisotropic filtering: {}",
        gpu.adapter_info.name, gpu.adapter_info.backend, gpu.anisotropic
    );
    let dir = tmp_dir("grazing");
    // 256 texels, 4-texel checks, black and white sRGB colour.
    write_png(&dir, "checker.png", 256, |x, y| {
        [if (x / 4 + y / 4) % 2 == 0 { 255 } else { 0 }; 3]
    });
    let checker = compile(
        "(mode: TextureOnly, textures: { \"c\": File(\"checker.png\") }, albedo: \"c\",
          lighting: (specular: 0.0))",
        &dir,
    );
    // The normal-mapped bricks of the comparison figure: albedo and normal map both filtered.
    let bricks = relief::compile_file(Path::new("materials/compare/normal.ron"), SceneNeeds::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut cells = Vec::new();
    for (name, compiled, view_deg) in [("checker", &checker, 82.0f32), ("bricks", &bricks, 85.0)] {
        let [level0, filtered, reference] = three_pictures(gpu, compiled, view_deg);
        let trilinear = render::render_material(
            gpu,
            compiled,
            &relief::measure::scene::tiled_quad(16),
            Mat4::IDENTITY,
            &grazing(
                view_deg,
                SIZE,
                SIZE,
                TargetFormat::Rgba8Srgb,
                Sampling::Mipmapped { max_anisotropy: 1 },
            ),
        )
        .expect("render");
        let (e0, e1) = (rgb_rmse(&level0, &reference), rgb_rmse(&filtered, &reference));
        let e_mips = rgb_rmse(&trilinear, &reference);
        eprintln!(
            "{name} at {view_deg} degrees: RMSE against {SUPERSAMPLE}x{SUPERSAMPLE} supersampling: \
             level 0 {e0:.4}, mipmaps + anisotropy {e1:.4} (ratio {:.2}), mipmaps alone {:.4}",
            e1 / e0,
            e_mips
        );
        // Measured on lavapipe: 0.22 (checker) and 0.56 (bricks).
        assert!(e1 < 0.7 * e0, "{name}: filtered {e1} is not well below level 0 {e0}");
        // Anisotropic taps alone filter level 0 too; the checker shows the mip chain's own
        // share (0.21 of level 0's error with no anisotropy; the bricks gain only with both).
        if name == "checker" {
            assert!(
                e_mips < 0.5 * e0,
                "checker: mipmaps alone {e_mips} against level 0 {e0}"
            );
        }
        for (caption, frame) in [("level 0", &level0), ("mip+16x", &filtered), ("16x16 ss", &reference)] {
            cells.push((caption.to_string(), frame.to_rgba8_image()));
        }
    }
    let figure = render::grid(&cells, 3, &["checker".into(), "bricks".into()]);
    // The docs figure is written where references are (CI unset), and checked to exist in CI.
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/filtering.png");
    if std::env::var_os("CI").is_none() {
        figure.save(&docs).expect("docs/filtering.png");
    } else {
        let on_disk = image::open(&docs).expect("docs/filtering.png exists (run without CI to write it)");
        assert_eq!(on_disk.width(), figure.width());
    }
}

/// glTF's emissive texture is colour: an sRGB file unless declared linear, decoded before it
/// scales `emissive`, on the GPU as in the CPU reference. Unlit but for emission (a black light, no
/// ambient, black base), a float target shows the emitted linear light itself.
#[test]
fn an_emissive_texture_is_srgb_colour_by_default() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let dir = tmp_dir("emissive");
    write_png(&dir, "glow.png", 8, |_, _| [128; 3]);
    write_png(&dir, "black.png", 8, |_, _| [0; 3]);
    let material = |spaces: &str| {
        format!(
            "(mode: TextureOnly, textures: {{ \"black\": File(\"black.png\"), \"glow\": File(\"glow.png\") }},
              {spaces} albedo: \"black\", lighting: (model: MetallicRoughness, ambient: 0.0,
              emissive: (1.0, 0.5, 0.25), emissive_texture: \"glow\"))"
        )
    };
    let quad = relief::surface::builtin("quad").expect("quad");
    // Modules are compiled for one light: a black one.
    let view = head_on(
        vec![Light::directional(Vec3::Z, Vec3::ZERO)],
        16,
        TargetFormat::Rgba32Float,
    );
    let grey = 128.0 / 255.0;
    for (spaces, texel) in [
        ("", srgb_to_linear(grey)),
        ("color_spaces: { \"glow\": Linear },", grey),
    ] {
        let compiled = compile(&material(spaces), &dir);
        let slot = compiled.plan.key.emissive.expect("an emissive slot");
        let space = compiled.plan.textures[slot].color_space;
        assert_eq!(space == ColorSpace::Srgb, spaces.is_empty(), "{spaces}: {space:?}");
        assert!(
            compiled.plan.key.to_string().ends_with(".pbr-em1"),
            "{}",
            compiled.plan.key
        );
        let frame = render::render_material(gpu, &compiled, &quad, Mat4::IDENTITY, &view).expect("render");
        let textures = render::material::load_textures(&compiled).expect("textures");
        let cpu = reference::render_quad(&compiled.plan, &textures, Mat4::IDENTITY, &view, None);
        let (gpu_px, cpu_px) = (frame.pixel(8, 8), cpu.frame.pixel(8, 8));
        for (c, factor) in [1.0, 0.5, 0.25].into_iter().enumerate() {
            let expected = factor * texel;
            // lavapipe's sRGB decode is within half a code of the exact transfer function.
            assert!(
                (gpu_px[c] - expected).abs() < 2e-3,
                "{spaces} GPU channel {c}: {gpu_px:?} vs {expected}"
            );
            assert!(
                (cpu_px[c] - expected).abs() < 1e-5,
                "{spaces} CPU channel {c}: {cpu_px:?} vs {expected}"
            );
        }
    }
}

/// A relief-mapped brick field under a uniform albedo image: mip levels and anisotropic taps of
/// a uniform image change nothing, so the picture moves between exact and display sampling only
/// if the height reads do.
fn relief_under_uniform_albedo(dir: &Path) -> Compiled {
    write_png(dir, "flat.png", 16, |_, _| [180, 160, 140]);
    compile(
        "(mode: Relief, textures: { \"flat\": File(\"flat.png\"),
            \"heights\": Procedural(pattern: Bricks, output: Height) },
          albedo: \"flat\", height: (source: Texture(texture: \"heights\"), scale: 0.05, bias: -0.05),
          shading_normal: FromHeight, samples: (min: 8, max: 32), refine_steps: 5)",
        dir,
    )
}

#[test]
fn height_reads_stay_exact_while_shading_reads_filter_anisotropically() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let dir = tmp_dir("height-sampler");
    let compiled = relief_under_uniform_albedo(&dir);
    // The albedo read makes the module filter anisotropically; the heights have their own sampler.
    assert!(compiled.wgsl.contains("var s_height: sampler;"), "{}", compiled.key());
    assert_eq!(render::material::max_anisotropy(compiled.key(), Sampling::DISPLAY), 16);
    let floor = relief::measure::scene::tiled_quad(16);
    let draw = |sampling| {
        let view = grazing(60.0, 96, 96, TargetFormat::Rgba8Srgb, sampling);
        render::render_material(gpu, &compiled, &floor, Mat4::IDENTITY, &view).expect("render")
    };
    let (exact, display) = (draw(Sampling::Level0), draw(Sampling::DISPLAY));
    let diff = render::diff_covered(&exact, &display, 1.0);
    eprintln!(
        "adapter {} (anisotropic: {}): relief under a uniform albedo, Level0 against DISPLAY at 60 degrees: {diff:?}",
        gpu.adapter_info.name, gpu.anisotropic
    );
    // Heights read through the 16x anisotropic sampler moved this picture by up to 157/255
    // (mean 6.7/255) on lavapipe, measured with s_height replaced by s_material: a march
    // flips layers where its heights change. Exact heights give the same picture.
    assert!(diff.covered > 1000, "{diff:?}");
    assert!(
        diff.max <= 2.0 / 255.0,
        "height reads are not exact under DISPLAY: {diff:?}"
    );
}

#[test]
fn a_search_keeps_anisotropic_shading_reads() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let bricks = relief::compile_file(Path::new("materials/compare/relief.ron"), SceneNeeds::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let floor = relief::measure::scene::tiled_quad(16);
    const SIZE: u32 = 96;
    const SUPERSAMPLE: u32 = 8;
    let draw = |size: u32, format, sampling| {
        let view = grazing(80.0, size, size, format, sampling);
        render::render_material(gpu, &bricks, &floor, Mat4::IDENTITY, &view).expect("render")
    };
    let reference = downsample_encoded(
        &draw(SIZE * SUPERSAMPLE, TargetFormat::Rgba32Float, Sampling::Level0),
        SUPERSAMPLE,
    );
    let e = |sampling| rgb_rmse(&draw(SIZE, TargetFormat::Rgba8Srgb, sampling), &reference);
    let (level0, trilinear, display) = (
        e(Sampling::Level0),
        e(Sampling::Mipmapped { max_anisotropy: 1 }),
        e(Sampling::DISPLAY),
    );
    eprintln!(
        "adapter {} (anisotropic: {}): relief bricks at 80 degrees, RMSE against {SUPERSAMPLE}x{SUPERSAMPLE} \
         supersampling: level 0 {level0:.4}, mipmaps without anisotropy (what a search got while heights \
         shared the sampler) {trilinear:.4}, mipmaps + 16x with exact heights {display:.4}",
        gpu.adapter_info.name, gpu.anisotropic
    );
    // Measured on lavapipe: level 0 0.0354, trilinear 0.0827, 16x 0.0576. Level 0 is closest
    // here: the derivatives are those of the unshifted uv, and at 80 degrees the relief's
    // found uvs (brick faces standing up toward the eye) cover less texture per pixel than the
    // polygon does, so any level above 0 over-blurs; anisotropy shrinks that blur.
    assert!(level0 > 0.0 && trilinear > 0.0);
    if gpu.anisotropic {
        assert!(
            display < trilinear,
            "16x shading reads {display} are not below trilinear {trilinear}"
        );
    }
}
