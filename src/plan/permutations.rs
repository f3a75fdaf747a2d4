//! Every structural permutation the schema allows, built in code and sent through the real
//! front door (`Material` -> RON text ([`crate::material::to_ron`]) -> [`crate::material::parse_material`]).
//!
//! Axes: mode x shading-normal source x normal-map space/format/green/image (its own, or the
//! albedo's) x height source
//! (R of a grey height map, A of the albedo, a depth map, a constant) x lighting space x debug
//! output x scene lights (0, 1, 3) x reflections. Two reductions keep the count reasonable and
//! lose no module: a debug output is unlit (the plan drops lights and reflections), so debug
//! permutations use one scene; and a normal map is only declared where it is the shading
//! normal (elsewhere validation rejects it as unused, and the map axes would not reach the plan).
//! Runtime values (scales, colours) are fixed: they never change the module. The extras
//! (shadows, depth offset, silhouette clipping and curved silhouettes) are crossed with each other, the marching modes,
//! the lighting spaces, the uv view and 0, 1 or 3 lights, on one normal and height choice; so is
//! the metallic-roughness lighting model with its texture and occlusion slots.
//!
//! Combinations that are rejected by design are skipped, and checked to be rejected with the
//! expected error, so that a rule that stops rejecting them is noticed:
//! - `HeightField`, `shading_normal: FromHeight`, or a search that derives acceleration data
//!   (`ConeStep`, `MaxMip`), with a constant height (`Conflict`);
//! - tangent-space lighting with an object- or world-space normal map (`Conflict`);
//! - tangent-space lighting with reflections (a plan error on `lighting.space`).

use std::collections::BTreeMap;
use std::path::Path;

use crate::SceneNeeds;
use crate::material::*;
use crate::surface::procedural::{Pattern, ProceduralOutput};

/// Height sources of the height axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Height {
    GreyR,
    AlbedoA,
    Depth,
    Constant,
}

/// One permutation that validation or planning rejects by design, with why.
#[derive(Clone, Debug)]
pub struct Rejected {
    /// The permutation's axes, readable.
    pub description: String,
    /// The error kind (validation) or `plan:<field>` (planning).
    pub reason: String,
}

/// All accepted permutations, and the rejected ones that were skipped.
#[derive(Clone, Debug)]
pub struct Enumeration {
    /// (description, checked material, scene needs) of every accepted permutation.
    pub accepted: Vec<(String, CheckedMaterial, SceneNeeds)>,
    /// The combinations rejected by design.
    pub rejected: Vec<Rejected>,
}

/// Every structural permutation: (description, checked material, scene needs). Each plans and
/// compiles; see the module docs for the axes and what is skipped.
pub fn all_structural_permutations() -> Vec<(String, CheckedMaterial, SceneNeeds)> {
    enumerate().accepted
}

/// The enumeration with its rejections. Panics if a combination is rejected that should not
/// be, or is accepted although the rules forbid it: that is a change of the rules, not input.
pub fn enumerate() -> Enumeration {
    let mut accepted = Vec::new();
    let mut rejected = Vec::new();
    let mut maps = Vec::new();
    for space in [NormalSpace::Tangent, NormalSpace::Object, NormalSpace::World] {
        for format in [NormalFormat::Rgb, NormalFormat::Rg] {
            for green in [GreenAxis::Up, GreenAxis::Down] {
                maps.push(NormalMapInput {
                    texture: "normals".into(),
                    space,
                    format,
                    green,
                });
            }
        }
    }
    // The texture-sharing axis: a normal map that is the albedo image (one slot, two roles), so
    // that the slot each role reads is exercised (issue 10: it was missing from the key).
    for format in [NormalFormat::Rgb, NormalFormat::Rg] {
        maps.push(NormalMapInput {
            texture: "albedo".into(),
            space: NormalSpace::Tangent,
            format,
            green: GreenAxis::Up,
        });
    }
    let heights = [Height::GreyR, Height::AlbedoA, Height::Depth, Height::Constant];
    let scenes = [(0, false), (1, false), (3, false), (0, true), (1, true), (3, true)];
    for mode in Mode::ALL {
        // (shading normal, normal map, height) choices of this mode.
        let mut shapes: Vec<(Option<ShadingNormal>, Option<NormalMapInput>, Option<Height>)> = Vec::new();
        match mode {
            Mode::TextureOnly | Mode::OffsetVector => shapes.push((None, None, None)),
            Mode::HeightField => shapes.extend(heights.iter().map(|h| (None, None, Some(*h)))),
            Mode::NormalMap => shapes.extend(maps.iter().map(|m| (None, Some(m.clone()), None))),
            _ => {
                for h in heights {
                    shapes.extend(
                        maps.iter()
                            .map(|m| (Some(ShadingNormal::NormalMap), Some(m.clone()), Some(h))),
                    );
                    shapes.push((Some(ShadingNormal::FromHeight), None, Some(h)));
                    shapes.push((Some(ShadingNormal::Geometric), None, Some(h)));
                }
            }
        }
        for (shading, map, height) in shapes {
            for lighting in [LightingSpace::Tangent, LightingSpace::World, LightingSpace::Auto] {
                for debug in [
                    None,
                    Some(DebugOutput::Uv),
                    Some(DebugOutput::Normal),
                    Some(DebugOutput::Samples),
                ] {
                    let material = build(mode, shading, map.clone(), height, lighting, debug);
                    let description = describe(&material, height);
                    let expect_conflict = (height == Some(Height::Constant)
                        && (mode == Mode::HeightField || mode.derives() || shading == Some(ShadingNormal::FromHeight)))
                        || (lighting == LightingSpace::Tangent
                            && map.as_ref().is_some_and(|m| m.space != NormalSpace::Tangent));
                    let text = to_ron(&material).expect("a Material serialises");
                    let checked = match parse_material(&text, "permutation.ron", Path::new(".")) {
                        Ok(checked) => {
                            assert!(
                                !expect_conflict,
                                "{description}: accepted, but the rules reject it by design"
                            );
                            checked
                        }
                        Err(diagnostics) => {
                            let kinds: Vec<ErrorKind> = diagnostics.errors.iter().map(|e| e.kind).collect();
                            assert!(
                                expect_conflict && kinds.iter().all(|k| *k == ErrorKind::Conflict),
                                "{description}: rejected unexpectedly:\n{}\n{text}",
                                diagnostics.render()
                            );
                            rejected.push(Rejected {
                                description,
                                reason: format!("{:?}", ErrorKind::Conflict),
                            });
                            continue;
                        }
                    };
                    let scenes: &[(u32, bool)] = if debug.is_some() { &scenes[1..2] } else { &scenes };
                    for &(lights, reflections) in scenes {
                        let needs = SceneNeeds { lights, reflections };
                        let description = format!(
                            "{description}/lights={lights}{}",
                            if reflections { "/refl" } else { "" }
                        );
                        match crate::plan::plan(&checked, needs) {
                            Ok(_) => {
                                assert!(
                                    !(lighting == LightingSpace::Tangent && reflections && debug.is_none()),
                                    "{description}: planned, but tangent-space reflections are rejected by design"
                                );
                                accepted.push((description, checked.clone(), needs));
                            }
                            Err(error) => {
                                assert!(
                                    lighting == LightingSpace::Tangent
                                        && reflections
                                        && error.field == "lighting.space",
                                    "{description}: plan rejected unexpectedly: {error}"
                                );
                                rejected.push(Rejected {
                                    description,
                                    reason: format!("plan:{}", error.field),
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    // The extras axes (self-shadowing hard/soft, depth offset, silhouette clipping) on every
    // marching mode, crossed with each other and the lighting spaces but not with the normal and
    // height axes above (those reach the extras through the same template lines), so the count
    // stays tractable; the uv view keeps depth offset and clipping and drops shadows.
    let shadow_choices = [
        None,
        Some(Shadows {
            samples: 8,
            soft: false,
            softness: 4.0,
        }),
        Some(Shadows {
            samples: 8,
            soft: true,
            softness: 4.0,
        }),
    ];
    for mode in Mode::ALL.into_iter().filter(|m| m.marches()) {
        for lighting in [LightingSpace::Tangent, LightingSpace::World] {
            for debug in [None, Some(DebugOutput::Uv)] {
                for shadows in shadow_choices {
                    for depth_offset in [false, true] {
                        for silhouette in [None, Some(Silhouette::Clip), Some(Silhouette::Curved)] {
                            if shadows.is_none() && !depth_offset && silhouette.is_none() {
                                continue;
                            }
                            // Curved silhouettes bend the layer march only (validate.rs).
                            if silhouette == Some(Silhouette::Curved)
                                && !matches!(mode, Mode::Steep | Mode::Occlusion | Mode::Relief)
                            {
                                continue;
                            }
                            let mut material = build(
                                mode,
                                Some(ShadingNormal::FromHeight),
                                None,
                                Some(Height::GreyR),
                                lighting,
                                debug,
                            );
                            material.shadows = shadows;
                            material.depth_offset = depth_offset;
                            material.silhouette = silhouette;
                            let description = format!(
                                "{}/shadows={}/depth_offset={depth_offset}/silhouette={silhouette:?}",
                                describe(&material, Some(Height::GreyR)),
                                shadows.map_or("none".into(), |s| format!(
                                    "{}{}",
                                    s.samples,
                                    if s.soft { "-soft" } else { "" }
                                ))
                            );
                            let text = to_ron(&material).expect("a Material serialises");
                            let checked = parse_material(&text, "permutation.ron", Path::new("."))
                                .unwrap_or_else(|d| panic!("{description}: rejected unexpectedly:\n{}", d.render()));
                            let scenes: &[(u32, bool)] = if debug.is_some() { &scenes[1..2] } else { &scenes[..3] };
                            plan_under(&mut accepted, &description, &checked, scenes);
                        }
                    }
                }
            }
        }
    }
    // The distance fade on each layer march, in both lighting spaces, shaded and in the two
    // views that show it (the uv it finds, the layers it counts), with and without shadows
    // (which start from the faded uv).
    for mode in [Mode::Steep, Mode::Occlusion, Mode::Relief] {
        for lighting in [LightingSpace::Tangent, LightingSpace::World] {
            for debug in [None, Some(DebugOutput::Uv), Some(DebugOutput::Samples)] {
                for shadows in [None, shadow_choices[1]] {
                    if debug.is_some() && shadows.is_some() {
                        continue;
                    }
                    let mut material = build(
                        mode,
                        Some(ShadingNormal::FromHeight),
                        None,
                        Some(Height::GreyR),
                        lighting,
                        debug,
                    );
                    material.shadows = shadows;
                    material.distance_fade = true;
                    let description = format!(
                        "{}/shadows={}/fade",
                        describe(&material, Some(Height::GreyR)),
                        shadows.map_or("none".into(), |s| s.samples.to_string())
                    );
                    let text = to_ron(&material).expect("a Material serialises");
                    let checked = parse_material(&text, "permutation.ron", Path::new("."))
                        .unwrap_or_else(|d| panic!("{description}: rejected unexpectedly:\n{}", d.render()));
                    plan_under(&mut accepted, &description, &checked, &[(1, false)]);
                }
            }
        }
    }
    // The lighting-model axis: metallic-roughness lighting (factors only, its packed texture,
    // and occlusion from the same image or from the albedo's, one slot two roles) on one
    // normal and height choice per mode, in both lighting spaces; the normal view checks that
    // an unlit module drops the model. Not crossed with the map variants above: the BRDF reads
    // the shading normal the same way whatever made it.
    // The third entry is the emissive texture (colour: it may share the albedo's slot).
    let pbr_textures: [(Option<&str>, Option<&str>, Option<&str>); 6] = [
        (None, None, None),
        (Some("orm"), None, None),
        (Some("orm"), Some("orm"), None),
        (None, Some("albedo"), None),
        (None, None, Some("albedo")),
        (Some("orm"), Some("orm"), Some("albedo")),
    ];
    for mode in Mode::ALL {
        let (shading, map, height) = one_input_choice(mode, &maps[0]);
        for lighting in [LightingSpace::Tangent, LightingSpace::World] {
            for debug in [None, Some(DebugOutput::Normal)] {
                for (mr, ao, em) in pbr_textures {
                    let mut material = build(mode, shading, map.clone(), height, lighting, debug);
                    material.lighting.model = LightingModel::MetallicRoughness;
                    material.lighting.metallic = 0.5;
                    material.lighting.roughness = 0.5;
                    if mr.is_some() || ao == Some("orm") {
                        material
                            .textures
                            .insert("orm".into(), procedural(ProceduralOutput::Orm));
                    }
                    material.lighting.metallic_roughness = mr.map(str::to_string);
                    material.lighting.occlusion = ao.map(|texture| OcclusionInput {
                        texture: texture.to_string(),
                        strength: 1.0,
                    });
                    material.lighting.emissive_texture = em.map(str::to_string);
                    let description = format!("{}/pbr/mr={mr:?}/ao={ao:?}/em={em:?}", describe(&material, height));
                    let text = to_ron(&material).expect("a Material serialises");
                    let checked = parse_material(&text, "permutation.ron", Path::new("."))
                        .unwrap_or_else(|d| panic!("{description}: rejected unexpectedly:\n{}", d.render()));
                    let scenes: &[(u32, bool)] = match (debug, lighting) {
                        (Some(_), _) => &scenes[1..2],
                        (None, LightingSpace::World) => &[(1, false), (3, false), (1, true)],
                        (None, _) => &[(1, false), (3, false)],
                    };
                    plan_under(&mut accepted, &description, &checked, scenes);
                }
            }
        }
    }
    // The tone-map axis: each tone map under both lighting models, on a mode without a search,
    // a normal map and a marching mode; the normal view checks that an unlit module drops it.
    // Not crossed with the rest: the tone map reads only the final colour.
    for mode in [Mode::TextureOnly, Mode::NormalMap, Mode::Relief] {
        let (shading, map, height) = one_input_choice(mode, &maps[0]);
        for model in [LightingModel::BlinnPhong, LightingModel::MetallicRoughness] {
            for debug in [None, Some(DebugOutput::Normal)] {
                for tone_map in [ToneMap::PbrNeutral, ToneMap::Aces] {
                    let mut material = build(mode, shading, map.clone(), height, LightingSpace::Auto, debug);
                    material.lighting.model = model;
                    material.lighting.tone_map = Some(tone_map);
                    let description = format!("{}/{model:?}/tone_map={tone_map:?}", describe(&material, height));
                    let text = to_ron(&material).expect("a Material serialises");
                    let checked = parse_material(&text, "permutation.ron", Path::new("."))
                        .unwrap_or_else(|d| panic!("{description}: rejected unexpectedly:\n{}", d.render()));
                    let scenes: &[(u32, bool)] = if debug.is_some() {
                        &scenes[1..2]
                    } else {
                        &[(1, false), (3, true)]
                    };
                    plan_under(&mut accepted, &description, &checked, scenes);
                }
            }
        }
    }
    Enumeration { accepted, rejected }
}

/// Plans `checked` under each of `scenes` (lights, reflections), which must all succeed, and
/// records each as accepted.
fn plan_under(
    accepted: &mut Vec<(String, CheckedMaterial, SceneNeeds)>,
    description: &str,
    checked: &CheckedMaterial,
    scenes: &[(u32, bool)],
) {
    for &(lights, reflections) in scenes {
        let needs = SceneNeeds { lights, reflections };
        crate::plan::plan(checked, needs).unwrap_or_else(|e| panic!("{description}: plan rejected unexpectedly: {e}"));
        accepted.push((
            format!("{description}/lights={lights}/reflections={reflections}"),
            checked.clone(),
            needs,
        ));
    }
}

/// One normal and height choice per mode (for the axes not crossed with the input axes): the
/// normal map `map` wherever a mode can shade with one, heights from a grey texture wherever it
/// reads them.
fn one_input_choice(
    mode: Mode,
    map: &NormalMapInput,
) -> (Option<ShadingNormal>, Option<NormalMapInput>, Option<Height>) {
    match mode {
        Mode::TextureOnly | Mode::OffsetVector => (None, None, None),
        Mode::HeightField => (None, None, Some(Height::GreyR)),
        Mode::NormalMap => (None, Some(map.clone()), None),
        _ => (Some(ShadingNormal::NormalMap), Some(map.clone()), Some(Height::GreyR)),
    }
}

fn procedural(output: ProceduralOutput) -> TextureSource {
    TextureSource::Procedural(ProceduralTexture {
        pattern: Pattern::Bricks,
        output,
        size: Some(64),
    })
}

fn build(
    mode: Mode,
    shading_normal: Option<ShadingNormal>,
    normal_map: Option<NormalMapInput>,
    height: Option<Height>,
    space: LightingSpace,
    debug: Option<DebugOutput>,
) -> Material {
    let mut textures = BTreeMap::new();
    textures.insert("albedo".to_string(), procedural(ProceduralOutput::Albedo));
    let height = height.map(|h| {
        let source = match h {
            Height::GreyR => {
                textures.insert("heights".into(), procedural(ProceduralOutput::Height));
                HeightSource::Texture(TextureChannel {
                    texture: "heights".into(),
                    channel: Channel::R,
                })
            }
            Height::AlbedoA => HeightSource::Texture(TextureChannel {
                texture: "albedo".into(),
                channel: Channel::A,
            }),
            Height::Depth => {
                textures.insert("depths".into(), procedural(ProceduralOutput::Depth));
                HeightSource::Texture(TextureChannel {
                    texture: "depths".into(),
                    channel: Channel::R,
                })
            }
            Height::Constant => HeightSource::Constant(0.5),
        };
        let kind = if h == Height::Depth {
            HeightMapKind::Depth
        } else {
            HeightMapKind::Height
        };
        HeightInput {
            source,
            kind,
            scale: 0.05,
            bias: -0.025,
        }
    });
    if let Some(map) = normal_map.as_ref().filter(|m| m.texture == "normals") {
        let output = if map.format == NormalFormat::Rg {
            ProceduralOutput::NormalRg
        } else {
            ProceduralOutput::Normal
        };
        textures.insert("normals".into(), procedural(output));
    }
    let offset_map = (mode == Mode::OffsetVector).then(|| {
        textures.insert("offsets".into(), procedural(ProceduralOutput::Offset));
        OffsetMapInput {
            texture: "offsets".into(),
            strength: 1.0,
        }
    });
    Material {
        name: Some("permutation".into()),
        mode,
        textures,
        color_spaces: Default::default(),
        graph: Default::default(),
        albedo: Some("albedo".into()),
        base_color: [1.0, 1.0, 1.0],
        height,
        normal_map,
        offset_map,
        shading_normal,
        samples: mode.marches().then_some(Samples { min: 8, max: 32 }),
        refine_steps: mode.refines().then_some(5),
        lighting: Lighting {
            space,
            ..Lighting::default()
        },
        debug,
        shadows: None,
        depth_offset: false,
        silhouette: None,
        distance_fade: false,
    }
}

fn describe(m: &Material, height: Option<Height>) -> String {
    let mut d = format!("{:?}", m.mode);
    if let Some(s) = m.shading_normal {
        d.push_str(&format!("/shading={s:?}"));
    }
    if let Some(map) = &m.normal_map {
        d.push_str(&format!(
            "/map={:?}-{:?}-{:?}@{}",
            map.space, map.format, map.green, map.texture
        ));
    }
    if let Some(h) = height {
        d.push_str(&format!("/height={h:?}"));
    }
    d.push_str(&format!(
        "/lighting={:?}/debug={}",
        m.lighting.space,
        m.debug.map_or("none".into(), |x| format!("{x:?}"))
    ));
    d
}
