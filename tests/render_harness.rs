//! The headless render harness, on whatever adapter this machine has (lavapipe here and in CI).

use std::path::PathBuf;

use relief::render::{
    self, Binding, DrawSpec, Frame, Gpu, GpuImage, RenderError, TargetFormat, Tolerance, VERTEX_ATTRIBUTES,
    VERTEX_STRIDE,
};

/// Vertex stage shared by every test shader: ARCHITECTURE.md's layout (position, normal, uv at
/// locations 0..2). Positions are clip space; the normal is passed on as a colour.
const VERTEX_WGSL: &str = r#"
struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};
struct VertexOutput {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec3<f32>,
};
@vertex
fn vs_main(v: VertexInput) -> VertexOutput {
    var out: VertexOutput;
    out.clip = vec4<f32>(v.position, 1.0);
    out.uv = v.uv;
    out.color = v.normal;
    return out;
}
"#;

const UNIFORM_COLOR_WGSL: &str = r#"
struct Params { color: vec4<f32> };
@group(0) @binding(0) var<uniform> params: Params;
@fragment
fn fs_main() -> @location(0) vec4<f32> { return params.color; }
"#;

const UV_WGSL: &str = r#"
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> { return vec4<f32>(in.uv, 0.0, 1.0); }
"#;

const TEXTURE_WGSL: &str = r#"
@group(0) @binding(1) var material_sampler: sampler;
@group(0) @binding(2) var material_texture: texture_2d<f32>;
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    return textureSample(material_texture, material_sampler, in.uv);
}
"#;

const VERTEX_COLOR_WGSL: &str = r#"
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> { return vec4<f32>(in.color, 1.0); }
"#;

/// The shared device, with its adapter printed so every test log says what it ran on.
fn gpu() -> &'static Gpu {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    let info = &gpu.adapter_info;
    eprintln!("adapter: {} ({:?}, {})", info.name, info.backend, info.driver_info);
    gpu
}

/// Parses and validates the vertex stage plus `fragment`.
fn module(fragment: &str) -> naga::Module {
    let source = format!("{VERTEX_WGSL}\n{fragment}");
    let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|err| panic!("{}", err.emit_to_string(&source)));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|err| panic!("{}", err.emit_to_string(&source)));
    module
}

/// Interleaved vertex bytes, stride 48 (the tangent slot unused).
fn vertex_bytes(vertices: &[([f32; 3], [f32; 3], [f32; 2])]) -> Vec<u8> {
    let mut bytes = Vec::new();
    for (position, normal, uv) in vertices {
        let mut record = [0.0f32; 12];
        record[0..3].copy_from_slice(position);
        record[3..6].copy_from_slice(normal);
        record[6..8].copy_from_slice(uv);
        bytes.extend_from_slice(bytemuck::cast_slice(&record));
    }
    assert_eq!(bytes.len() as u64, vertices.len() as u64 * VERTEX_STRIDE);
    bytes
}

/// A clip-space quad covering the target, uv (0,0) at the top-left, counter-clockwise.
fn full_screen_quad() -> (Vec<u8>, Vec<u32>) {
    let n = [0.0, 0.0, 1.0];
    let vertices = vertex_bytes(&[
        ([-1.0, 1.0, 0.5], n, [0.0, 0.0]),
        ([1.0, 1.0, 0.5], n, [1.0, 0.0]),
        ([1.0, -1.0, 0.5], n, [1.0, 1.0]),
        ([-1.0, -1.0, 0.5], n, [0.0, 1.0]),
    ]);
    (vertices, vec![3, 2, 1, 3, 1, 0])
}

/// One draw of `module`'s `vs_main`/`fs_main` with the defaults the tests share.
fn spec<'a>(
    module: &'a naga::Module,
    vertices: &'a [u8],
    indices: &'a [u32],
    bindings: Vec<Binding>,
    format: TargetFormat,
    (width, height): (u32, u32),
) -> DrawSpec<'a> {
    DrawSpec {
        module,
        vertex_entry: "vs_main",
        fragment_entry: "fs_main",
        vertex_attributes: &VERTEX_ATTRIBUTES,
        vertex_stride: VERTEX_STRIDE,
        vertices,
        indices,
        bind_groups: vec![bindings],
        format,
        width,
        height,
        clear: [1.0, 0.0, 1.0, 1.0],
        cull_back: true,
        max_anisotropy: 1,
    }
}

/// Renders `draw`; where the adapter cannot render into `Rgba32Float` (wgpu's GL backend on
/// Mesa), checks that the draw is refused with `UnsupportedTarget` and returns `None`: a known
/// limitation kept as an expectation, not a skipped test.
fn render_or_expected_refusal(gpu: &Gpu, draw: &DrawSpec) -> Option<Frame> {
    let result = render::render(gpu, draw);
    if draw.format == TargetFormat::Rgba32Float && !gpu.float32_target {
        match result {
            Err(RenderError::UnsupportedTarget { .. }) => {
                eprintln!("expected on this adapter: {}", result.unwrap_err());
                return None;
            }
            other => panic!("expected UnsupportedTarget, got {other:?}"),
        }
    }
    Some(result.unwrap_or_else(|err| panic!("{err}")))
}

fn color_uniform(color: [f32; 4]) -> Binding {
    Binding::Uniform {
        binding: 0,
        bytes: bytemuck::cast_slice(&color).to_vec(),
    }
}

#[test]
fn uniform_colour_fills_every_pixel_of_both_formats() {
    let gpu = gpu();
    let module = module(UNIFORM_COLOR_WGSL);
    let (vertices, indices) = full_screen_quad();
    // Multiples of 1/255 that f32 holds closely enough to convert to unorm8 without a tie;
    // the odd width makes rows need padding (67 * 4 and 67 * 16 bytes are not multiples of 256).
    let color = [0.2f32, 0.4, 0.8, 1.0];
    for format in [TargetFormat::Rgba8, TargetFormat::Rgba8Srgb, TargetFormat::Rgba32Float] {
        let draw = spec(
            &module,
            &vertices,
            &indices,
            vec![color_uniform(color)],
            format,
            (67, 13),
        );
        let Some(frame) = render_or_expected_refusal(gpu, &draw) else {
            continue;
        };
        assert_eq!((frame.width, frame.height, frame.pixels.len()), (67, 13, 67 * 13));
        let expected = match format {
            TargetFormat::Rgba8 => color.map(|c| (c * 255.0).round() / 255.0),
            // Encoded on store (alpha stays linear); the conversion may land one code off.
            TargetFormat::Rgba8Srgb => relief::surface::color::encode_texel(color).map(|c| (c * 255.0).round() / 255.0),
            TargetFormat::Rgba32Float => color,
        };
        let slack = if format == TargetFormat::Rgba8Srgb {
            1.01 / 255.0
        } else {
            0.0
        };
        for (i, pixel) in frame.pixels.iter().enumerate() {
            let off = pixel
                .iter()
                .zip(expected)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f32::max);
            assert!(
                off <= slack,
                "{format:?} pixel ({}, {}): {pixel:?}, expected {expected:?}",
                i % 67,
                i / 67
            );
        }
    }
}

#[test]
fn uv_origin_is_top_left_at_pixel_centres() {
    let gpu = gpu();
    let module = module(UV_WGSL);
    let (vertices, indices) = full_screen_quad();
    let (width, height) = (40, 24);
    let draw = spec(
        &module,
        &vertices,
        &indices,
        vec![],
        TargetFormat::Rgba32Float,
        (width, height),
    );
    let Some(frame) = render_or_expected_refusal(gpu, &draw) else {
        return;
    };
    let mut worst = 0.0f32;
    for y in 0..height {
        for x in 0..width {
            let [u, v, _, _] = frame.pixel(x, y);
            let expected_u = (x as f32 + 0.5) / width as f32;
            let expected_v = (y as f32 + 0.5) / height as f32;
            let error = (u - expected_u).abs().max((v - expected_v).abs());
            worst = worst.max(error);
            assert!(
                error <= 1e-5,
                "pixel ({x}, {y}) has uv ({u}, {v}), expected ({expected_u}, {expected_v})"
            );
        }
    }
    eprintln!("largest uv error: {worst:e}");
}

/// CPU bilinear filter with repeat addressing, texel centres at (i + 0.5) / size.
fn bilinear_repeat(texels: &[[u8; 4]], size: (u32, u32), uv: [f32; 2]) -> ([f32; 4], f32) {
    let (w, h) = (size.0 as i64, size.1 as i64);
    let s = f64::from(uv[0]) * w as f64 - 0.5;
    let t = f64::from(uv[1]) * h as f64 - 0.5;
    let (x0, y0) = (s.floor() as i64, t.floor() as i64);
    let (fx, fy) = (s - x0 as f64, t - y0 as f64);
    let texel = |x: i64, y: i64| texels[(y.rem_euclid(h) * w + x.rem_euclid(w)) as usize];
    let corners = [
        texel(x0, y0),
        texel(x0 + 1, y0),
        texel(x0, y0 + 1),
        texel(x0 + 1, y0 + 1),
    ];
    let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    let mut out = [0.0f32; 4];
    let mut spread = 0.0f32;
    for c in 0..4 {
        let values = corners.map(|t| f64::from(t[c]) / 255.0);
        out[c] = values.iter().zip(weights).map(|(v, w)| v * w).sum::<f64>() as f32;
        let (lo, hi) = values
            .iter()
            .fold((1.0f64, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        spread = spread.max((hi - lo) as f32);
    }
    (out, spread)
}

#[test]
fn linear_repeat_sampling_matches_cpu_bilinear() {
    let gpu = gpu();
    let module = module(TEXTURE_WGSL);
    let size = (5u32, 3u32);
    let texels: Vec<[u8; 4]> = (0..size.0 * size.1)
        .map(|i| {
            [
                (i * 53 % 256) as u8,
                (i * 97 % 256) as u8,
                (255 - i * 31 % 256) as u8,
                255,
            ]
        })
        .collect();
    let image = GpuImage::rgba8(size.0, size.1, texels.iter().flatten().copied().collect());
    // Two repeats of the texture across the quad: uv runs 0..2, so addressing wraps.
    let n = [0.0, 0.0, 1.0];
    let vertices = vertex_bytes(&[
        ([-1.0, 1.0, 0.5], n, [0.0, 0.0]),
        ([1.0, 1.0, 0.5], n, [2.0, 0.0]),
        ([1.0, -1.0, 0.5], n, [2.0, 2.0]),
        ([-1.0, -1.0, 0.5], n, [0.0, 2.0]),
    ]);
    let indices = [3, 2, 1, 3, 1, 0];
    let (width, height) = (37u32, 29u32);
    let bindings = vec![
        Binding::Sampler { binding: 1 },
        Binding::Texture {
            binding: 2,
            image,
            cube: false,
        },
    ];
    let draw = spec(
        &module,
        &vertices,
        &indices,
        bindings,
        TargetFormat::Rgba32Float,
        (width, height),
    );
    let Some(frame) = render_or_expected_refusal(gpu, &draw) else {
        return;
    };
    // Tolerance: llvmpipe/lavapipe (like most GPUs) quantise the bilinear weights to 8 bits of
    // subtexel precision, so each axis's weight may be off by up to 1/256, moving the result by
    // up to 1/256 of the spread of the four texels per axis. Allow two axes' worth plus float
    // slack; a GPU with exact weights passes trivially.
    let mut worst = 0.0f32;
    for y in 0..height {
        for x in 0..width {
            let uv = [
                2.0 * (x as f32 + 0.5) / width as f32,
                2.0 * (y as f32 + 0.5) / height as f32,
            ];
            let (expected, spread) = bilinear_repeat(&texels, size, uv);
            let tolerance = 2.0 * spread / 256.0 + 1e-5;
            let actual = frame.pixel(x, y);
            for c in 0..4 {
                let error = (actual[c] - expected[c]).abs();
                worst = worst.max(error);
                assert!(
                    error <= tolerance,
                    "pixel ({x}, {y}) channel {c}: {} vs CPU {} (tolerance {tolerance})",
                    actual[c],
                    expected[c]
                );
            }
        }
    }
    eprintln!(
        "largest bilinear error: {worst:e} (~{:.2} of an 8-bit step)",
        worst * 255.0
    );
}

#[test]
fn depth_test_keeps_the_nearer_triangle() {
    let gpu = gpu();
    let module = module(VERTEX_COLOR_WGSL);
    let (near, far) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    // The near triangle (z = 0.25, red) is drawn first; the far one (z = 0.75, green) is drawn
    // over it and is larger, so only depth testing keeps red where they overlap.
    let vertices = vertex_bytes(&[
        ([-0.5, -0.5, 0.25], near, [0.0; 2]),
        ([0.5, -0.5, 0.25], near, [0.0; 2]),
        ([0.0, 0.5, 0.25], near, [0.0; 2]),
        ([-1.0, -1.0, 0.75], far, [0.0; 2]),
        ([1.0, -1.0, 0.75], far, [0.0; 2]),
        ([1.0, 1.0, 0.75], far, [0.0; 2]),
    ]);
    let indices = [0, 1, 2, 3, 4, 5];
    let draw = spec(&module, &vertices, &indices, vec![], TargetFormat::Rgba8, (32, 32));
    let frame = render::render(gpu, &draw).unwrap_or_else(|err| panic!("{err}"));
    assert_eq!(
        frame.pixel(16, 18),
        [1.0, 0.0, 0.0, 1.0],
        "overlap shows the near triangle"
    );
    assert_eq!(frame.pixel(30, 2), [0.0, 1.0, 0.0, 1.0], "far triangle alone");
    assert_eq!(frame.pixel(1, 2), [1.0, 0.0, 1.0, 1.0], "clear colour outside both");
}

#[test]
fn texture_bound_where_shader_wants_a_uniform_is_an_error() {
    let gpu = gpu();
    let module = module(UNIFORM_COLOR_WGSL);
    let (vertices, indices) = full_screen_quad();
    let wrong = vec![Binding::Texture {
        binding: 0,
        image: GpuImage::rgba8(1, 1, vec![255; 4]),
        cube: false,
    }];
    let draw = spec(&module, &vertices, &indices, wrong, TargetFormat::Rgba8, (8, 8));
    match render::render(gpu, &draw) {
        Err(RenderError::Wgpu(message)) => eprintln!("wgpu said: {message}"),
        other => panic!("expected a wgpu validation error, got {other:?}"),
    }
    // The device is still usable afterwards.
    let right = spec(
        &module,
        &vertices,
        &indices,
        vec![color_uniform([0.0, 1.0, 0.0, 1.0])],
        TargetFormat::Rgba8,
        (8, 8),
    );
    assert_eq!(
        render::render(gpu, &right).expect("a valid draw").pixel(4, 4),
        [0.0, 1.0, 0.0, 1.0]
    );
}

#[test]
fn draw_timestamps_are_positive_and_finite() {
    let gpu = gpu();
    let module = module(TEXTURE_WGSL);
    let (vertices, indices) = full_screen_quad();
    let bindings = vec![
        Binding::Sampler { binding: 1 },
        Binding::Texture {
            binding: 2,
            image: GpuImage::rgba8(2, 2, (0..16).map(|i| i * 16).collect()),
            cube: false,
        },
    ];
    let draw = spec(
        &module,
        &vertices,
        &indices,
        bindings,
        TargetFormat::Rgba8,
        (1024, 1024),
    );
    match render::time_draws(gpu, &draw, 5) {
        Ok(durations) => {
            eprintln!("1024x1024 textured quad, ns per frame: {durations:?}");
            eprintln!("median: {:.3} ms", render::median(&durations) / 1e6);
            assert_eq!(durations.len(), 5);
            for d in &durations {
                assert!(d.is_finite() && *d > 0.0, "duration {d}");
            }
        }
        // An expectation, not a skip: only an adapter without timestamps may refuse.
        Err(RenderError::NoTimestamps(name)) => {
            assert!(!gpu.timestamps);
            eprintln!("{name} has no timestamp queries: time_draws refuses, as it must");
        }
        Err(err) => panic!("{err}"),
    }
    assert_eq!(render::median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(render::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
}

fn solid(width: u32, height: u32, pixel: [f32; 4]) -> Frame {
    Frame {
        width,
        height,
        pixels: vec![pixel; (width * height) as usize],
    }
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relief-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn diff_rmse_and_reference_checks() {
    let a = solid(10, 10, [0.5, 0.5, 0.5, 1.0]);
    let mut b = a.clone();
    // One pixel of 100 off by 0.5 in red: max 0.5, mean 0.005, p99 (rank 99 of 100) 0.
    b.pixels[7][0] = 1.0;
    let d = render::diff(&a, &b);
    assert_eq!(d.max, 0.5);
    assert!((d.mean - 0.005).abs() < 1e-7, "{d:?}");
    assert_eq!(d.p99, 0.0);
    assert_eq!(d.differing_fraction, 1.0 / 400.0);
    assert!((render::rmse(&a, &b) - (0.25f32 / 400.0).sqrt()).abs() < 1e-7);
    assert_eq!(render::diff(&a, &a), render::ImageDiff::default());
    assert_eq!(render::rmse(&a, &a), 0.0);
    let amplified = render::difference_image(&a, &b);
    assert_eq!(amplified.get_pixel(7, 0).0, [255, 0, 0, 255]);
    assert_eq!(amplified.get_pixel(0, 0).0, [0, 0, 0, 255]);

    let dir = scratch_dir("compare");
    // A missing reference is written locally and refused under CI.
    let missing = dir.join("missing.png");
    let result = render::check_against_reference(&a, &missing, Tolerance::EXACT);
    if std::env::var_os("CI").is_some() {
        assert!(result.is_err() && !missing.exists());
    } else {
        assert_eq!(result, Ok(render::ImageDiff::default()));
        assert!(missing.exists());
    }

    let reference = dir.join("quad.png");
    a.save_png(&reference).expect("write reference");
    assert_eq!(
        render::check_against_reference(&a, &reference, Tolerance::EXACT),
        Ok(render::ImageDiff::default())
    );
    let message = render::check_against_reference(&b, &reference, Tolerance::EXACT).expect_err("a mismatch");
    eprintln!("{message}");
    assert!(dir.join("quad-actual.png").exists() && dir.join("quad-difference.png").exists());
    let loose = Tolerance {
        channel_threshold: 0.6,
        max: 0.6,
        mean: 0.01,
        p99: 0.0,
        differing_fraction: 0.0,
    };
    assert!(render::check_against_reference(&b, &reference, loose).is_ok());
    assert!(!dir.join("quad-actual.png").exists(), "a pass removes stale outputs");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn grid_tiles_cells_with_captions_and_row_labels() {
    let cell = |shade: u8| image::RgbaImage::from_pixel(40, 30, image::Rgba([shade, shade, 255, 255]));
    let cells = vec![
        ("bump".to_string(), cell(40)),
        ("normal".to_string(), cell(90)),
        ("parallax".to_string(), cell(140)),
    ];
    let labels = vec!["flat".to_string(), "steep".to_string()];
    let figure = render::grid(&cells, 2, &labels);
    // Scale 1 (cells under 128 px); label column 8 * 5 + 4; two rows of 30 + 8 + 8.
    let label_w = 8 * 5 + 4;
    assert_eq!(figure.dimensions(), (label_w + 2 * (40 + 4) + 4, 2 * (30 + 8 + 8) + 4));
    let is_text = |x: u32, y: u32| figure.get_pixel(x, y).0 == render::label::GRID_TEXT;
    // The caption band under the first cell holds text, the cell itself is untouched.
    let (left, top) = (label_w + 4, 4);
    let caption_band = (left..left + 40).flat_map(|x| (top + 30..top + 30 + 12).map(move |y| (x, y)));
    assert!(caption_band.filter(|&(x, y)| is_text(x, y)).count() > 10);
    assert_eq!(figure.get_pixel(left + 20, top + 15).0, [40, 40, 255, 255]);
    // Row labels are drawn left of the cells.
    assert!(
        (0..label_w)
            .flat_map(|x| (0..figure.height()).map(move |y| (x, y)))
            .any(|(x, y)| is_text(x, y))
    );

    let mut canvas = image::RgbaImage::new(20, 10);
    render::draw_text(&mut canvas, 2, 1, "A", 1, [255, 0, 0, 255]);
    assert!(canvas.pixels().any(|p| p.0 == [255, 0, 0, 255]));
    assert!((10..20).all(|x| (0..10).all(|y| canvas.get_pixel(x, y).0 == [0, 0, 0, 0])));
}

const CUBE_WGSL: &str = r#"
@group(0) @binding(1) var environment: texture_cube<f32>;
@group(0) @binding(2) var environment_sampler: sampler;
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    // Left half of the target looks along +X, right half along -Z.
    let direction = select(vec3<f32>(0.0, 0.0, -1.0), vec3<f32>(1.0, 0.0, 0.0), in.uv.x < 0.5);
    return textureSampleLevel(environment, environment_sampler, direction, 0.0);
}
"#;

#[test]
fn float_cube_faces_are_uploaded_in_order() {
    let gpu = gpu();
    let module = module(CUBE_WGSL);
    let (vertices, indices) = full_screen_quad();
    // Faces +X, -X, +Y, -Y, +Z, -Z, each 2x2 of one colour; values exact in f16 and unorm8.
    let face_colors: [[f32; 4]; 6] = [
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [1.0, 1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0, 1.0],
        [1.0, 0.0, 1.0, 1.0],
    ];
    let texels: Vec<[f32; 4]> = face_colors.iter().flat_map(|&c| [c; 4]).collect();
    let bindings = vec![
        Binding::Texture {
            binding: 1,
            image: GpuImage::rgba_f32(2, 2, &texels),
            cube: true,
        },
        Binding::Sampler { binding: 2 },
    ];
    let draw = spec(&module, &vertices, &indices, bindings, TargetFormat::Rgba8, (16, 8));
    let frame = render::render(gpu, &draw).unwrap_or_else(|err| panic!("{err}"));
    assert_eq!(frame.pixel(3, 4), face_colors[0], "+X face");
    assert_eq!(frame.pixel(12, 4), face_colors[5], "-Z face");
}
