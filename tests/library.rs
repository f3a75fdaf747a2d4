//! The surface-function library (`relief compile --emit library`): every permutation's library
//! validates, binds nothing and has no entry point; one is snapshotted; and a hand-written host
//! shader (`tests/library/host.wgsl`, its own bindings and lighting) imports it with WESL and
//! with naga_oil and renders what the full relief module of the same material renders; a
//! second host (`tests/library/host_shadow.wgsl`) does so with `relief_shadow` on a
//! self-shadowed material.

use glam::{Mat4, Vec3};
use relief::plan::{ParamName, ParamValue, TextureRole};
use relief::render::{self, Binding, Camera, DrawSpec, Frame, PreparedDraw, Projection, TargetFormat, View};
use relief::{Compiled, SceneNeeds};

/// The functions a library hands out, by name.
fn functions(module: &naga::Module) -> Vec<String> {
    module.functions.iter().filter_map(|(_, f)| f.name.clone()).collect()
}

#[test]
fn every_permutation_has_a_library_that_binds_nothing() {
    let permutations = relief::all_structural_permutations();
    assert!(permutations.len() > 100, "only {} permutations", permutations.len());
    for (name, checked, needs) in &permutations {
        let plan = relief::plan::plan(checked, *needs).expect("enumerated permutations plan");
        let key = &plan.key;
        let library = relief::compile_library(key).unwrap_or_else(|e| panic!("{name} ({key}): {e}"));
        assert!(library.module.entry_points.is_empty(), "{key}: entry points");
        assert!(library.module.global_variables.is_empty(), "{key}: globals");
        // What an engine gets is the text: it must parse and validate on its own.
        let reparsed = naga::front::wgsl::parse_str(&library.wgsl).unwrap_or_else(|e| panic!("{key}: {e}"));
        relief::emit::validate(&reparsed).unwrap_or_else(|e| panic!("{key}: {e:?}"));
        let names = functions(&library.module);
        let has = |f: &str| names.iter().any(|n| n == f);
        assert_eq!(
            has("relief_uv"),
            key.uv_search != relief::plan::UvSearch::None,
            "{key}: {names:?}"
        );
        assert_eq!(has("relief_depth"), key.height.is_some(), "{key}: {names:?}");
        assert_eq!(
            has("relief_normal_ts"),
            key.normal.in_tangent_space(),
            "{key}: {names:?}"
        );
        assert_eq!(has("relief_shadow"), key.shadows.is_some(), "{key}: {names:?}");
        // No function reads a binding: every texture and sampler a function uses is a parameter.
        for (_, function) in library.module.functions.iter() {
            for (_, expression) in function.expressions.iter() {
                assert!(
                    !matches!(expression, naga::Expression::GlobalVariable(_)),
                    "{key}: {:?} reads a global",
                    function.name
                );
            }
        }
    }
}

/// The material of the host tests: parallax occlusion mapping with a normal map and an albedo.
const MATERIAL: &str = "materials/occlusion_normal_map.ron";

/// The material's text with `fields` added (the debug view; the lighting the host reproduces:
/// tangent space, no specular term).
fn variant(fields: &str) -> Compiled {
    variant_of(MATERIAL, fields)
}

/// `material`'s text with the host's lighting and `fields` added.
fn variant_of(material: &str, fields: &str) -> Compiled {
    variant_edited(material, fields, |t| t)
}

/// [`variant_of`] with the file's text passed through `edit` first.
fn variant_edited(material: &str, fields: &str, edit: impl FnOnce(String) -> String) -> Compiled {
    let text = edit(std::fs::read_to_string(material).unwrap());
    let end = text.trim_end().strip_suffix(')').expect("a material is one RON struct");
    let text = format!("{end}    lighting: (space: Tangent, specular: 0.0),\n    {fields}\n)\n");
    relief::compile_str(&text, material, "materials".as_ref(), SceneNeeds::default())
        .unwrap_or_else(|e| panic!("{}", relief::material::report(&e)))
}

#[test]
fn a_library_snapshot() {
    let compiled = variant("");
    let library = relief::compile_library(compiled.key()).unwrap();
    insta::with_settings!({ snapshot_path => "../snapshots/library", prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("occlusion_normal_map", format!("// key: {}\n{}", compiled.key(), library.wgsl));
    });
}

/// The host's import line for each importer, and its text.
fn host(import: &str, file: &str) -> String {
    let body = std::fs::read_to_string(file).unwrap();
    format!("{import}\n{body}")
}

/// A host shader and the library functions it imports.
#[derive(Clone, Copy)]
struct Host {
    file: &'static str,
    imported: &'static str,
}

const HOST: Host = Host {
    file: "tests/library/host.wgsl",
    imported: "relief_uv, relief_normal_ts, view_to_tangent, sample_albedo",
};

fn link_wesl(library: &str) -> naga::Module {
    link_wesl_host(library, HOST)
}

fn link_wesl_host(library: &str, h: Host) -> naga::Module {
    let imported = h.imported;
    let mut resolver = wesl::VirtualResolver::new();
    resolver.add_module("package::relief".parse().unwrap(), library.to_string().into());
    resolver.add_module(
        "package::host".parse().unwrap(),
        host(&format!("import package::relief::{{{imported}}};"), h.file).into(),
    );
    let compiler = wesl::Wesl::new("").set_custom_resolver(resolver);
    let wgsl = compiler
        .compile(&"package::host".parse().unwrap())
        .unwrap_or_else(|e| panic!("WESL does not link the library: {e}"))
        .to_string();
    naga::front::wgsl::parse_str(&wgsl).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&wgsl)))
}

fn link_naga_oil(library: &str) -> naga::Module {
    link_naga_oil_host(library, HOST)
}

fn link_naga_oil_host(library: &str, h: Host) -> naga::Module {
    let imported = h.imported;
    use naga_oil::compose::{ComposableModuleDescriptor, Composer, NagaModuleDescriptor};
    let mut composer = Composer::default();
    let added = composer
        .add_composable_module(ComposableModuleDescriptor {
            source: library,
            file_path: "relief.library.wgsl",
            as_name: Some("relief".into()),
            ..Default::default()
        })
        .map(|_| ());
    if let Err(e) = added {
        panic!("naga_oil does not take the library: {}", e.emit_to_string(&composer));
    }
    let host = host(&format!("#import relief::{{{imported}}}"), h.file);
    let linked = composer.make_naga_module(NagaModuleDescriptor {
        source: &host,
        file_path: "host.wgsl",
        ..Default::default()
    });
    linked.unwrap_or_else(|e| panic!("naga_oil does not link the host: {}", e.emit_to_string(&composer)))
}

const SIZE: u32 = 96;
/// Toward the light: high enough that relief's Blinn-Phong self-shadow term
/// (`saturate(4 cos)`) is 1, so with no specular it is the host's Lambert.
const LIGHT: [f32; 3] = [0.6, 0.5, 0.6];

fn view_toward(light: [f32; 3]) -> View {
    let camera = Camera::tilted(55.0, 3.0, Projection::Perspective { fov_y_deg: 45.0 });
    let lights = vec![render::Light::directional(Vec3::from_array(light), Vec3::ONE)];
    let mut view = View::new(camera, lights, SIZE, SIZE, TargetFormat::Rgba32Float);
    view.clear = [0.0; 4];
    view
}

fn param(compiled: &Compiled, name: ParamName) -> f32 {
    match compiled.plan.params.iter().find(|p| p.name == name).map(|p| &p.value) {
        Some(ParamValue::F32(v)) => *v,
        other => panic!("{name:?}: {other:?}"),
    }
}

/// Draws the host module's `entry` with its own bindings: the relief draw's vertices and
/// texture images, `scale` times the material's height scale.
fn render_host(module: &naga::Module, entry: &str, compiled: &Compiled, scale: f32) -> Frame {
    let roles = [
        (2, TextureRole::Albedo),
        (3, TextureRole::Height),
        (4, TextureRole::Normal),
    ];
    render_host_with(module, entry, compiled, scale, LIGHT, None, &roles)
}

/// [`render_host`] under `light`, binding each texture role at its binding; `shadow_light`
/// (the host's direction for `relief_shadow`) is appended to the uniform where given.
fn render_host_with(
    module: &naga::Module,
    entry: &str,
    compiled: &Compiled,
    scale: f32,
    light: [f32; 3],
    shadow_light: Option<[f32; 3]>,
    roles: &[(u32, TextureRole)],
) -> Frame {
    let gpu = render::shared().expect("a GPU adapter");
    let view = view_toward(light);
    let textures = render::material::load_textures(compiled).unwrap();
    let quad = relief::surface::builtin("quad").unwrap();
    let draw = PreparedDraw::new(compiled, &textures, &quad, Mat4::IDENTITY, &view, None).unwrap();
    assert!(draw.with_tangent);
    let image = |role| {
        let slot = compiled.key().slot_of(role).expect("the material has the role");
        draw.bind_groups[2]
            .iter()
            .find_map(|b| match b {
                Binding::Texture { binding, image, .. } if *binding == 2 + slot as u32 => Some(image.clone()),
                _ => None,
            })
            .expect("the slot's image")
    };
    let mut floats = view.camera.view_proj(1.0).to_cols_array().to_vec();
    floats.extend(view.camera.eye.extend(1.0).to_array());
    floats.extend(Vec3::from_array(light).extend(0.0).to_array());
    floats.extend([
        param(compiled, ParamName::Ambient),
        param(compiled, ParamName::HeightScale) * scale,
        param(compiled, ParamName::HeightBias),
        0.0,
    ]);
    if let Some(l) = shadow_light {
        floats.extend(Vec3::from_array(l).extend(0.0).to_array());
    }
    let mut bindings = vec![
        Binding::Uniform {
            binding: 0,
            bytes: bytemuck::cast_slice(&floats).to_vec(),
        },
        Binding::Sampler { binding: 1 },
    ];
    for &(binding, role) in roles {
        bindings.push(Binding::Texture {
            binding,
            image: image(role),
            cube: false,
        });
    }
    let spec = DrawSpec {
        module,
        vertex_entry: "vs",
        fragment_entry: entry,
        vertex_attributes: &render::VERTEX_ATTRIBUTES_WITH_TANGENT,
        vertex_stride: render::VERTEX_STRIDE,
        vertices: &draw.vertices,
        indices: &draw.indices,
        bind_groups: vec![bindings],
        format: view.format,
        width: SIZE,
        height: SIZE,
        clear: view.clear,
        cull_back: true,
        max_anisotropy: 1,
    };
    render::render(gpu, &spec).unwrap_or_else(|e| panic!("{entry}: {e}"))
}

fn render_relief(compiled: &Compiled) -> Frame {
    render_relief_toward(compiled, LIGHT)
}

fn render_relief_toward(compiled: &Compiled, light: [f32; 3]) -> Frame {
    let gpu = render::shared().expect("a GPU adapter");
    let quad = relief::surface::builtin("quad").unwrap();
    render::render_material(gpu, compiled, &quad, Mat4::IDENTITY, &view_toward(light)).unwrap()
}

/// The host's frame covers a quarter of the frame or more and matches relief's: at most
/// `MAX_FRACTION` of the covered pixels differ by more than `THRESHOLD`.
fn assert_host_matches(label: &str, relief_frame: &Frame, host_frame: &Frame) {
    let (covered, fraction, largest) = compare(relief_frame, host_frame, THRESHOLD);
    eprintln!(
        "{label}: {covered} pixels, {:.3}% over {THRESHOLD}, largest {largest:.2e}",
        100.0 * fraction
    );
    assert!(
        covered > (SIZE * SIZE / 4) as usize,
        "{label}: {covered} pixels covered"
    );
    assert!(
        fraction <= MAX_FRACTION,
        "{label}: {:.2}% of pixels differ by more than {THRESHOLD}",
        100.0 * fraction
    );
}

/// Pixels both cover, and the fraction of them whose largest channel difference exceeds
/// `threshold`, and the largest difference.
fn compare(a: &Frame, b: &Frame, threshold: f32) -> (usize, f32, f32) {
    let mut covered = 0;
    let mut over = 0;
    let mut largest = 0.0f32;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        if p[3] < 1.0 || q[3] < 1.0 {
            continue;
        }
        covered += 1;
        let d = (0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0, f32::max);
        largest = largest.max(d);
        if d > threshold {
            over += 1;
        }
    }
    (covered, over as f32 / covered.max(1) as f32, largest)
}

/// The tolerance: at most 0.1% of the covered pixels may differ by more than 1e-4 (uv units,
/// normal components, linear colour). Both sides run the same template code on the same
/// inputs; the host builds its view vector per pixel where relief interpolates a tangent-space
/// one, which on the flat quad is the same vector up to rounding (lavapipe: largest difference
/// 1.2e-7, no pixel over). The slack is for a driver whose rounding flips a march layer.
const THRESHOLD: f32 = 1e-4;
const MAX_FRACTION: f32 = 0.001;
/// The same check must reject the host drawn with half the height scale: another surface.
const WRONG_MIN_FRACTION: f32 = 0.1;

fn check_host(importer: &str, module: &naga::Module) {
    relief::emit::validate(module).unwrap_or_else(|e| panic!("{importer}: the linked host does not validate: {e:?}"));
    // The host's textures and values are the lit material's (a debug view binds no albedo).
    let lit = variant("");
    for (entry, fields) in [
        ("fs_uv", "debug: Uv,"),
        ("fs_normal", "debug: Normal,"),
        ("fs_lambert", ""),
    ] {
        let compiled = variant(fields);
        assert_eq!(compiled.key().lighting, relief::plan::Space::Tangent);
        let relief_frame = render_relief(&compiled);
        let host_frame = render_host(module, entry, &lit, 1.0);
        assert_host_matches(&format!("{importer} {entry}"), &relief_frame, &host_frame);
        // The check bites: the host with half the height scale is another surface.
        let wrong = render_host(module, entry, &lit, 0.5);
        let (_, wrong_fraction, _) = compare(&relief_frame, &wrong, THRESHOLD);
        eprintln!(
            "{importer} {entry}, half the height scale: {:.1}% over",
            100.0 * wrong_fraction
        );
        assert!(
            wrong_fraction > WRONG_MIN_FRACTION,
            "{importer} {entry}: half the height scale passes ({:.2}%)",
            100.0 * wrong_fraction
        );
    }
}

#[test]
fn wesl_links_the_library_into_a_host_that_renders_like_relief() {
    let library = relief::compile_library(variant("").key()).unwrap();
    check_host("WESL", &link_wesl(&library.wgsl));
}

#[test]
fn naga_oil_links_the_library_into_a_host_that_renders_like_relief() {
    let library = relief::compile_library(variant("").key()).unwrap();
    check_host("naga_oil", &link_naga_oil(&library.wgsl));
}

/// The self-shadowed material of the shadow host: relief mapping, normals from the height
/// field, 16 hard shadow samples (Policarpo et al. 2005).
const SHADOW_MATERIAL: &str = "materials/shadows_hard.ron";

const SHADOW_HOST: Host = Host {
    file: "tests/library/host_shadow.wgsl",
    imported: "relief_uv, relief_normal_ts, view_to_tangent, sample_albedo, relief_shadow",
};

/// A low light (tangent-space z about 0.3, still high enough that relief's `saturate(4 cos)`
/// is 1), so bricks cast shadows several texels long on the mortar.
const SHADOW_LIGHT: [f32; 3] = [0.9, 0.3, 0.3];

/// The same light mirrored about the normal's plane of incidence: what a host passing its
/// light vector with a wrong sign on the tangent axes (or in the wrong frame) would hand over.
const WRONG_SHADOW_LIGHT: [f32; 3] = [-0.9, -0.3, 0.3];

fn check_shadow_host(importer: &str, module: &naga::Module) {
    relief::emit::validate(module).unwrap_or_else(|e| panic!("{importer}: the linked host does not validate: {e:?}"));
    let compiled = variant_of(SHADOW_MATERIAL, "");
    assert!(compiled.key().shadows.is_some(), "{}", compiled.key());
    assert_eq!(compiled.key().lighting, relief::plan::Space::Tangent);
    let roles = [(2, TextureRole::Albedo), (3, TextureRole::Height)];
    let relief_frame = render_relief_toward(&compiled, SHADOW_LIGHT);
    let host = |shadow_light| {
        render_host_with(
            module,
            "fs_shadowed",
            &compiled,
            1.0,
            SHADOW_LIGHT,
            Some(shadow_light),
            &roles,
        )
    };
    assert_host_matches(&format!("{importer} fs_shadowed"), &relief_frame, &host(SHADOW_LIGHT));
    // The shadows are there to compare: without them (all light through) pixels change.
    let unshadowed = variant_edited(SHADOW_MATERIAL, "", |t| t.replace("shadows: (samples: 16),", ""));
    assert!(unshadowed.key().shadows.is_none(), "{}", unshadowed.key());
    let unshadowed = render_relief_toward(&unshadowed, SHADOW_LIGHT);
    let (_, shadowed, _) = compare(&relief_frame, &unshadowed, THRESHOLD);
    // The check bites: the mirrored light vector casts the shadows on the other sides.
    let (_, wrong, _) = compare(&relief_frame, &host(WRONG_SHADOW_LIGHT), THRESHOLD);
    eprintln!(
        "{importer}: {:.1}% of pixels shadowed; the host with a mirrored light vector differs on {:.1}%",
        100.0 * shadowed,
        100.0 * wrong
    );
    assert!(shadowed > MIN_SHADOWED, "{:.2}% shadowed", 100.0 * shadowed);
    assert!(
        wrong > shadowed,
        "{importer}: a wrong light vector passes ({:.2}% of pixels differ)",
        100.0 * wrong
    );
}

/// Enough shadow for the comparison to mean something (lavapipe: 4.5% of the covered pixels;
/// the mirrored light vector changes 14.2%).
const MIN_SHADOWED: f32 = 0.03;

#[test]
fn wesl_links_the_shadow_into_a_host_that_renders_like_relief() {
    let library = relief::compile_library(variant_of(SHADOW_MATERIAL, "").key()).unwrap();
    check_shadow_host("WESL", &link_wesl_host(&library.wgsl, SHADOW_HOST));
}

#[test]
fn naga_oil_links_the_shadow_into_a_host_that_renders_like_relief() {
    let library = relief::compile_library(variant_of(SHADOW_MATERIAL, "").key()).unwrap();
    check_shadow_host("naga_oil", &link_naga_oil_host(&library.wgsl, SHADOW_HOST));
}
