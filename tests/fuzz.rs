//! Hostile input within CI time: proptest mutates the real `materials/*.ron` texts (byte and
//! character insertions, deletions, swaps, truncations, extreme numbers, swapped schema words)
//! and builds random `Material` values (serialised to RON). Properties: no panic, no hang (each
//! case runs on its own thread and fails once it runs past `CASE_LIMIT`, even if it never
//! returns), every rejection is `Error::Material` whose diagnostics have spans inside the source, a field name (except syntax errors) and `file:line:column` in the text,
//! and every acceptance re-parses and re-validates. `tests/regressions/*.ron` keeps the inputs
//! that found bugs, each with its expected outcome on its first line (`// expect: ok` or a kind).

use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use relief::material::*;
use relief::surface::procedural::{Pattern, ProceduralOutput};

const FILE: &str = "fuzz.ron";
/// A case is cheap (parse, validate, maybe compile); this catches anything that loops.
const CASE_LIMIT: Duration = Duration::from_secs(5);
const TEXT_CASES: u32 = 12_000;
const SCHEMA_CASES: u32 = 6_000;
const PERTURBED_CASES: u32 = 4_000;
const GRAPH_CASES: u32 = 3_000;

/// What one input did: `ok` or the first error kind. The case runs on a thread of its own and
/// fails if it has not finished within `CASE_LIMIT`, so a hang fails the test instead of
/// stalling it.
fn outcome(source: &str) -> Result<String, String> {
    let source = source.to_string();
    within(CASE_LIMIT, move || check_case(&source))?
}

/// Runs `work` on a new thread and waits at most `limit` for its result. A case that hangs is
/// abandoned on its thread (the test fails, and the process exits when the tests end).
fn within<T: Send + 'static>(limit: Duration, work: impl FnOnce() -> T + Send + 'static) -> Result<T, String> {
    let (sender, receiver) = mpsc::channel();
    std::thread::Builder::new()
        .name("fuzz case".into())
        .spawn(move || {
            let _ = sender.send(work());
        })
        .map_err(|e| format!("cannot start a thread for the case: {e}"))?;
    receiver.recv_timeout(limit).map_err(|e| match e {
        RecvTimeoutError::Timeout => format!("did not finish within {limit:?} (a hang or a runaway loop)"),
        RecvTimeoutError::Disconnected => "the case's thread ended without a result".to_string(),
    })
}

/// The properties of one input, without a time limit (see [`outcome`]).
fn check_case(source: &str) -> Result<String, String> {
    let result = catch_unwind(AssertUnwindSafe(|| {
        relief::compile_str(source, FILE, Path::new("materials"), Default::default())
    }))
    .map_err(|panic| {
        format!(
            "panicked: {}",
            panic
                .downcast_ref::<String>()
                .cloned()
                .or(panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )
    })?;
    match result {
        Ok(compiled) => {
            let module = naga::front::wgsl::parse_str(&compiled.wgsl)
                .map_err(|e| format!("accepted, but its WGSL does not re-parse: {e}"))?;
            relief::emit::validate(&module).map_err(|e| format!("accepted, but its WGSL does not re-validate: {e}"))?;
            Ok("ok".into())
        }
        Err(relief::Error::Material(d)) => {
            if d.errors.is_empty() {
                return Err("a rejection without diagnostics".into());
            }
            let text = d.render();
            for e in &d.errors {
                if e.span.start > e.span.end || e.span.end > source.len() {
                    return Err(format!(
                        "span {:?} outside the source ({} bytes): {e:?}",
                        e.span,
                        source.len()
                    ));
                }
                if e.kind != ErrorKind::Syntax && e.field.is_empty() && e.kind != ErrorKind::TooLarge {
                    return Err(format!("{:?} error without a field name: {e:?}", e.kind));
                }
                let (line, column) = line_column(source, e.span.start);
                if !text.contains(&format!("{FILE}:{line}:{column}")) {
                    return Err(format!("rendered text lacks {FILE}:{line}:{column}:\n{text}"));
                }
            }
            Ok(format!("{:?}", d.errors[0].kind))
        }
        Err(other) => Err(format!("rejected with something other than a material error: {other}")),
    }
}

struct Tally {
    cases: usize,
    kinds: BTreeMap<String, usize>,
}

static TALLY: Mutex<Tally> = Mutex::new(Tally {
    cases: 0,
    kinds: BTreeMap::new(),
});

fn record(source: &str) -> Result<(), TestCaseError> {
    match outcome(source) {
        Ok(kind) => {
            let mut t = TALLY.lock().unwrap_or_else(|e| e.into_inner());
            t.cases += 1;
            *t.kinds.entry(kind).or_default() += 1;
            Ok(())
        }
        Err(why) => Err(TestCaseError::fail(format!("{why}\n--- input ---\n{source}"))),
    }
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    })
}

fn print_tally(what: &str, start: Instant) {
    let t = TALLY.lock().unwrap_or_else(|e| e.into_inner());
    println!(
        "{what}: {} cases so far in this binary, {:.1?}; outcomes: {:?}",
        t.cases,
        start.elapsed(),
        t.kinds
    );
}

fn examples() -> Vec<String> {
    let paths = relief::material::ron_files("materials".as_ref()).unwrap();
    paths.iter().map(|p| std::fs::read_to_string(p).unwrap()).collect()
}

const EXTREMES: [&str; 9] = [
    "0",
    "-1",
    "1e30",
    "NaN",
    "257",
    "4294967296",
    "-0.0",
    "inf",
    "1.0000001",
];
const WORDS: [&str; 38] = [
    "mode",
    "textures",
    "albedo",
    "height",
    "normal_map",
    "offset_map",
    "shading_normal",
    "samples",
    "refine_steps",
    "lighting",
    "debug",
    "Relief",
    "ConeStep",
    "MaxMip",
    "Steep",
    "NormalMap",
    "TextureOnly",
    "Texture",
    "Constant",
    "File",
    "Procedural",
    "Some",
    "None",
    "R",
    "A",
    "Tangent",
    "World",
    "Object",
    "Depth",
    "Uv",
    "Samples",
    "min",
    "max",
    "space",
    "channel",
    "true",
    "scale",
    "bias",
];

#[derive(Clone, Debug)]
enum Mutation {
    InsertByte(usize, u8),
    InsertChar(usize, char),
    Delete(usize, usize),
    Swap(usize, usize),
    Truncate(usize),
    Number(usize, usize),
    Word(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Mutation::InsertByte(p, b)),
        (any::<usize>(), any::<char>()).prop_map(|(p, c)| Mutation::InsertChar(p, c)),
        (any::<usize>(), 1..8usize).prop_map(|(p, n)| Mutation::Delete(p, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 0..EXTREMES.len()).prop_map(|(n, e)| Mutation::Number(n, e)),
        (any::<usize>(), 0..WORDS.len()).prop_map(|(n, w)| Mutation::Word(n, w)),
    ]
}

/// Byte ranges of the tokens `is_part` accepts (numbers or identifiers).
fn tokens(text: &[u8], start: fn(u8) -> bool, part: fn(u8) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if start(text[i]) && (i == 0 || !part(text[i - 1])) {
            let s = i;
            while i < text.len() && part(text[i]) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn apply(text: &mut Vec<u8>, m: &Mutation) {
    let len = text.len().max(1);
    match *m {
        Mutation::InsertByte(p, b) => text.insert(p % (text.len() + 1), b),
        Mutation::InsertChar(p, c) => {
            let at = p % (text.len() + 1);
            let mut buf = [0u8; 4];
            text.splice(at..at, c.encode_utf8(&mut buf).bytes());
        }
        Mutation::Delete(p, n) => {
            let at = p % len;
            let end = (at + n).min(text.len());
            text.drain(at.min(end)..end);
        }
        Mutation::Swap(a, b) if !text.is_empty() => {
            let n = text.len();
            text.swap(a % n, b % n)
        }
        Mutation::Swap(..) => {}
        Mutation::Truncate(p) => text.truncate(p % len),
        Mutation::Number(n, e) => {
            let numbers = tokens(
                text,
                |c| c.is_ascii_digit(),
                |c| c.is_ascii_digit() || c == b'.' || c == b'e',
            );
            if !numbers.is_empty() {
                let (s, t) = numbers[n % numbers.len()];
                text.splice(s..t, EXTREMES[e].bytes());
            }
        }
        Mutation::Word(n, w) => {
            let words = tokens(
                text,
                |c| c.is_ascii_alphabetic(),
                |c| c.is_ascii_alphanumeric() || c == b'_',
            );
            if !words.is_empty() {
                let (s, t) = words[n % words.len()];
                text.splice(s..t, WORDS[w].bytes());
            }
        }
    }
}

fn mutated_example_texts() {
    let start = Instant::now();
    let sources = examples();
    let n = sources.len();
    runner(TEXT_CASES)
        .run(
            &(0..n, prop::collection::vec(mutation(), 1..5)),
            |(index, mutations)| {
                let mut bytes = sources[index].clone().into_bytes();
                for m in &mutations {
                    apply(&mut bytes, m);
                }
                record(&String::from_utf8_lossy(&bytes))
            },
        )
        .unwrap();
    print_tally("mutated example texts", start);
}

fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        prop::sample::select(vec![
            0.0f32,
            -1.0,
            0.05,
            0.5,
            1.0,
            1.0000001,
            16.0,
            64.0,
            4096.0,
            4097.0,
            1e30,
            f32::NAN,
            f32::INFINITY,
            -0.0
        ]),
        -2.0f32..2.0,
    ]
}

fn count() -> impl Strategy<Value = u32> {
    prop::sample::select(vec![0u32, 1, 5, 8, 16, 17, 32, 256, 257, u32::MAX])
}

const NAMES: [&str; 4] = ["a", "h", "n", "missing"];

fn name() -> impl Strategy<Value = String> {
    prop::sample::select(NAMES.to_vec()).prop_map(String::from)
}

fn texture() -> impl Strategy<Value = TextureSource> {
    let pattern = prop::sample::select(vec![Pattern::Bricks, Pattern::Cobbles, Pattern::Tiles, Pattern::Bumps]);
    let output = prop::sample::select(vec![
        ProceduralOutput::Albedo,
        ProceduralOutput::Height,
        ProceduralOutput::Depth,
        ProceduralOutput::Normal,
        ProceduralOutput::NormalRg,
        ProceduralOutput::Offset,
        ProceduralOutput::Orm,
    ]);
    prop_oneof![
        4 => (pattern, output, prop::option::of(prop::sample::select(vec![0u32, 1, 64, 4096, 4097]))).prop_map(|(pattern, output, size)| TextureSource::Procedural(ProceduralTexture { pattern, output, size })),
        1 => prop::sample::select(vec!["absent.png", "../../etc/passwd", ""]).prop_map(|f| TextureSource::File(f.into())),
    ]
}

fn material() -> impl Strategy<Value = Material> {
    let channel = prop::sample::select(vec![Channel::R, Channel::G, Channel::B, Channel::A]);
    let height = (
        prop_oneof![
            (name(), channel).prop_map(|(texture, channel)| HeightSource::Texture(TextureChannel { texture, channel })),
            float().prop_map(HeightSource::Constant)
        ],
        prop::sample::select(vec![HeightMapKind::Height, HeightMapKind::Depth]),
        float(),
        float(),
    )
        .prop_map(|(source, kind, scale, bias)| HeightInput {
            source,
            kind,
            scale,
            bias,
        });
    let normal_map = (
        name(),
        prop::sample::select(vec![NormalSpace::Tangent, NormalSpace::Object, NormalSpace::World]),
        prop::sample::select(vec![NormalFormat::Rgb, NormalFormat::Rg]),
        prop::sample::select(vec![GreenAxis::Up, GreenAxis::Down]),
    )
        .prop_map(|(texture, space, format, green)| NormalMapInput {
            texture,
            space,
            format,
            green,
        });
    // The metallic-roughness inputs: the model, its factors, and texture names (known or not).
    let pbr = (
        prop::sample::select(vec![LightingModel::BlinnPhong, LightingModel::MetallicRoughness]),
        float(),
        float(),
        prop::option::of(name()),
        prop::option::of((name(), float())),
        [float(), float(), float()],
    );
    let lighting = (
        prop::sample::select(vec![LightingSpace::Tangent, LightingSpace::World, LightingSpace::Auto]),
        float(),
        float(),
        float(),
        float(),
        pbr,
        prop::option::of(prop::sample::select(vec![ToneMap::PbrNeutral, ToneMap::Aces])),
    )
        .prop_map(
            |(
                space,
                ambient,
                specular,
                shininess,
                reflectivity,
                (model, metallic, roughness, mr, ao, emissive),
                tone_map,
            )| {
                Lighting {
                    space,
                    ambient,
                    specular,
                    shininess,
                    reflectivity,
                    model,
                    metallic,
                    roughness,
                    metallic_roughness: mr,
                    occlusion: ao.map(|(texture, strength)| OcclusionInput { texture, strength }),
                    emissive,
                    emissive_texture: None,
                    tone_map,
                }
            },
        );
    (
        (
            prop::option::of(prop::sample::select(vec!["ok", "", "../up", "a b"]).prop_map(String::from)),
            prop::sample::select(Mode::ALL.to_vec()),
            prop::collection::btree_map(name(), texture(), 0..4),
            prop::option::of(name()),
            [float(), float(), float()],
            prop::option::of(height),
            prop::option::of(normal_map),
        ),
        (
            prop::option::of((name(), float()).prop_map(|(texture, strength)| OffsetMapInput { texture, strength })),
            prop::option::of(prop::sample::select(vec![
                ShadingNormal::NormalMap,
                ShadingNormal::FromHeight,
                ShadingNormal::Geometric,
            ])),
            prop::option::of((count(), count()).prop_map(|(min, max)| Samples { min, max })),
            prop::option::of(count()),
            lighting,
            prop::option::of(prop::sample::select(vec![
                DebugOutput::Uv,
                DebugOutput::Normal,
                DebugOutput::Samples,
            ])),
        ),
        (
            prop::option::of(
                (count(), any::<bool>(), float()).prop_map(|(samples, soft, softness)| Shadows {
                    samples,
                    soft,
                    softness,
                }),
            ),
            any::<bool>(),
            prop::option::of(Just(Silhouette::Clip)),
            any::<bool>(),
        ),
    )
        .prop_map(
            |(
                (name, mode, textures, albedo, base_color, height, normal_map),
                (offset_map, shading_normal, samples, refine_steps, lighting, debug),
                (shadows, depth_offset, silhouette, distance_fade),
            )| Material {
                name,
                mode,
                textures,
                color_spaces: Default::default(),
                graph: Default::default(),
                albedo,
                base_color,
                height,
                normal_map,
                offset_map,
                shading_normal,
                samples,
                refine_steps,
                lighting,
                debug,
                shadows,
                depth_offset,
                silhouette,
                distance_fade,
            },
        )
}

fn random_schema_values() {
    let start = Instant::now();
    runner(SCHEMA_CASES)
        .run(&material(), |m| {
            let text = to_ron(&m).map_err(|e| TestCaseError::fail(format!("cannot serialise {m:?}: {e}")))?;
            record(&text)
        })
        .unwrap();
    print_tally("random schema values", start);
}

/// Valid permutations with one structural field replaced by a random value: most still
/// compile, so this reaches planning, composition and naga far more often than random values.
fn perturbed_permutations() {
    let start = Instant::now();
    let materials: Vec<Material> = relief::all_structural_permutations()
        .into_iter()
        .step_by(7)
        .map(|(_, c, _)| c.material)
        .collect();
    let n = materials.len();
    runner(PERTURBED_CASES)
        .run(
            &(0..n, 0..6usize, count(), count(), float(), material()),
            |(i, field, a, b, x, other)| {
                let mut m = materials[i].clone();
                match field {
                    0 => m.samples = Some(Samples { min: a, max: b }),
                    1 => m.refine_steps = Some(a),
                    2 => m.lighting = other.lighting,
                    3 => m.debug = other.debug,
                    4 => m.height.iter_mut().for_each(|h| h.scale = x),
                    _ => m.shading_normal = other.shading_normal,
                }
                let text = to_ron(&m).map_err(|e| TestCaseError::fail(format!("cannot serialise {m:?}: {e}")))?;
                record(&text)
            },
        )
        .unwrap();
    print_tally("perturbed permutations", start);
}

/// The inputs of a graph node, to rewire.
fn inputs_mut(node: &mut relief::graph::Node) -> Vec<&mut String> {
    use relief::graph::Node as N;
    match node {
        N::Uv { .. } | N::Scalar(_) | N::Color(_) | N::Param { .. } => vec![],
        N::Texture { uv, .. } | N::NormalMap { uv, .. } => uv.iter_mut().collect(),
        N::Add { a, b } | N::Multiply { a, b } | N::Max { a, b } => vec![a, b],
        N::Mix { a, b, mask } | N::HeightBlend { a, b, mask, .. } => vec![a, b, mask],
        N::Clamp { input, .. } | N::OneMinus { input } | N::Remap { input, .. } => vec![input],
        N::BlendNormals { base, detail, .. } => vec![base, detail],
    }
}

/// A node of kind `kind` whose inputs are `names` (wrapping) and numbers `x`.
fn random_node(kind: u32, names: &[String], textures: &[String], x: f32, k: u32) -> relief::graph::Node {
    use relief::graph::Node as N;
    let n = |i: u32| names[(k.wrapping_add(i) as usize) % names.len()].clone();
    let t = textures[k as usize % textures.len()].clone();
    let channel = [None, Some(Channel::R), Some(Channel::G), Some(Channel::A)][k as usize % 4];
    match kind % 13 {
        0 => N::Add { a: n(0), b: n(1) },
        1 => N::Multiply { a: n(0), b: n(1) },
        2 => N::Max { a: n(0), b: n(1) },
        3 => N::Mix {
            a: n(0),
            b: n(1),
            mask: n(2),
        },
        4 => N::Clamp {
            input: n(0),
            min: x,
            max: 1.0,
        },
        5 => N::OneMinus { input: n(0) },
        6 => N::Remap {
            input: n(0),
            from: [0.0, x],
            to: [x, 1.0],
        },
        7 => N::HeightBlend {
            a: n(0),
            b: n(1),
            mask: n(2),
            depth: x,
        },
        8 => N::BlendNormals {
            base: n(0),
            detail: n(1),
            method: relief::graph::NormalBlend::Rnm,
        },
        9 => N::Texture {
            texture: t,
            channel,
            uv: k.is_multiple_of(2).then(|| n(3)),
        },
        10 => N::NormalMap {
            texture: t,
            uv: None,
            format: NormalFormat::Rg,
            green: GreenAxis::Down,
        },
        11 => N::Scalar(x),
        _ => N::Uv {
            scale: [x, 2.0],
            offset: [0.0, x],
            rotation: x,
        },
    }
}

/// The `materials/graph/` examples with their graphs mutated: inputs rewired (cycles, wrong
/// types, unknown names), nodes replaced by random kinds, long chains (past the depth cap),
/// fans (past the node cap), nodes removed, slots pointed at random nodes.
fn graph_mutations() {
    let start = Instant::now();
    let dir = Path::new("materials/graph");
    let materials: Vec<Material> = relief::material::ron_files(dir)
        .unwrap()
        .iter()
        .map(|p| {
            relief::material::load_material(p)
                .expect("the graph examples are valid")
                .material
        })
        .collect();
    assert!(!materials.is_empty());
    let n = materials.len();
    let op = (0..7u32, any::<u32>(), any::<u32>(), float());
    runner(GRAPH_CASES)
        .run(&(0..n, proptest::collection::vec(op, 1..4)), |(i, ops)| {
            let mut m = materials[i].clone();
            for (op, a, b, x) in ops {
                let names: Vec<String> = m.graph.keys().cloned().collect();
                if names.is_empty() {
                    break;
                }
                let pick = |k: u32| names[k as usize % names.len()].clone();
                let textures: Vec<String> = m.textures.keys().cloned().collect();
                match op {
                    0 => {
                        let target = pick(a);
                        let node = m.graph.get_mut(&target).unwrap();
                        let mut ins = inputs_mut(node);
                        let count = ins.len();
                        if count > 0 {
                            *ins[b as usize % count] = pick(b / 7);
                        }
                    }
                    1 => {
                        let node = random_node(b, &names, &textures, x, a);
                        m.graph.insert(pick(a), node);
                    }
                    2 => {
                        // A chain of up to 40 nodes on top of a node, read by the albedo.
                        let mut last = pick(a);
                        for j in 0..(b % 40) {
                            let name = format!("chain{j}");
                            m.graph
                                .insert(name.clone(), relief::graph::Node::OneMinus { input: last });
                            last = name;
                        }
                        m.albedo = Some(last);
                    }
                    3 => {
                        // A fan of up to 40 constants (the node cap is 32).
                        for j in 0..(b % 40) {
                            m.graph.insert(format!("fan{j}"), relief::graph::Node::Scalar(j as f32));
                        }
                    }
                    4 => {
                        m.graph.remove(&pick(a));
                    }
                    5 => {
                        let node = pick(b);
                        match a % 3 {
                            0 => m.albedo = Some(node),
                            1 => {
                                if let Some(h) = &mut m.height {
                                    h.source = HeightSource::Texture(TextureChannel {
                                        texture: node,
                                        channel: Channel::R,
                                    });
                                }
                            }
                            _ => {
                                if let Some(map) = &mut m.normal_map {
                                    map.texture = node;
                                }
                            }
                        }
                    }
                    _ => {
                        let name = format!("extra{a}");
                        m.graph.insert(name, random_node(b, &names, &textures, x, a));
                    }
                }
            }
            let text = to_ron(&m).map_err(|e| TestCaseError::fail(format!("cannot serialise {m:?}: {e}")))?;
            record(&text)
        })
        .unwrap();
    print_tally("graph mutations", start);
}

/// Both fuzzers, then the tally: at least 10,000 cases, and outcomes past the parser (so that
/// the generators reach validation and compilation).
#[test]
fn fuzz_texts_and_schema() {
    mutated_example_texts();
    random_schema_values();
    perturbed_permutations();
    graph_mutations();
    let t = TALLY.lock().unwrap_or_else(|e| e.into_inner());
    let kinds: BTreeSet<&String> = t.kinds.keys().collect();
    println!(
        "fuzz total: {} cases, {} distinct outcomes: {:?}",
        t.cases,
        kinds.len(),
        kinds
    );
    assert!(t.cases >= 10_000, "only {} cases ran", t.cases);
    for needed in [
        "ok",
        "Syntax",
        "OutOfRange",
        "UnknownTexture",
        "MissingInput",
        "UnusedInput",
        // The graph mutations reach each of the graph's rules.
        "Cycle",
        "Type",
        "UnknownNode",
        "TooLarge",
    ] {
        assert!(t.kinds.contains_key(needed), "no case ended in {needed}: {:?}", t.kinds);
    }
}

/// Inputs the fuzzers (and the permutation test) found bugs with, kept with their outcome.
#[test]
fn regressions() {
    let paths = relief::material::ron_files("tests/regressions".as_ref()).unwrap();
    assert!(!paths.is_empty());
    for path in &paths {
        let source = std::fs::read_to_string(path).unwrap();
        let expected = source
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .unwrap_or_else(|| {
                panic!(
                    "{}: first line must be `// expect: ok` or `// expect: KIND`",
                    path.display()
                )
            });
        let got = outcome(&source).unwrap_or_else(|why| panic!("{}: {why}", path.display()));
        assert_eq!(got, expected.trim(), "{}", path.display());
    }
    println!("{} regression inputs", paths.len());
}

/// The per-case limit is a real timeout: a case that sleeps far past it is reported as a
/// failure while it is still running, and a quick case comes back with its value.
#[test]
fn a_case_past_the_limit_fails_while_it_still_runs() {
    let (release, blocked) = mpsc::channel::<()>();
    let hung = within(Duration::from_millis(100), move || {
        // Sleeps until released (or 60 s): far past the limit.
        let _ = blocked.recv_timeout(Duration::from_secs(60));
        "finished"
    });
    let error = hung.expect_err("a hung case must fail");
    assert!(error.contains("did not finish within"), "{error}");
    drop(release); // lets the abandoned thread end
    assert_eq!(within(CASE_LIMIT, || 6 * 7), Ok(42));
    let syntax = within(CASE_LIMIT, || check_case("(mode: NormalMap"));
    assert!(matches!(syntax, Ok(Ok(ref kind)) if kind == "Syntax"), "{syntax:?}");
}
