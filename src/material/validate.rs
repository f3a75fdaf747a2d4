//! Semantic checks: everything serde cannot say (which inputs a mode needs, ranges, channels).
//! Every rule names the field and says what would be right.

use std::collections::BTreeMap;
use std::path::Path;

use super::CheckedMaterial;
use super::caps::*;
use super::diagnostic::{ErrorKind, MaterialError, locate};
use super::schema::*;

struct Checker<'a> {
    source: &'a str,
    errors: Vec<MaterialError>,
}

impl Checker<'_> {
    fn error(&mut self, kind: ErrorKind, field: &str, message: impl Into<String>, help: impl Into<String>) {
        let path: Vec<&str> = field.split('.').collect();
        self.errors.push(MaterialError {
            kind,
            field: field.to_string(),
            message: message.into(),
            help: Some(help.into()),
            span: locate(self.source, &path),
        });
    }

    fn unused<T>(&mut self, value: &Option<T>, field: &str, mode: Mode, why: &str) {
        if value.is_some() {
            self.error(
                ErrorKind::UnusedInput,
                field,
                format!("`{field}` has no effect in mode {mode:?}"),
                format!("remove `{field}`, or choose a mode that uses it ({why})"),
            );
        }
    }

    fn range(&mut self, value: f32, field: &str, low: f32, high: f32, help: &str) {
        if !(value.is_finite() && value >= low && value <= high) {
            self.error(
                ErrorKind::OutOfRange,
                field,
                format!("`{field}` is {value}, outside [{low}, {high}]"),
                help.to_string(),
            );
        }
    }

    /// Checks a texture reference and returns its channel count when it is known.
    fn texture(&mut self, name: &str, field: &str, channels: &BTreeMap<String, u8>) -> Option<u8> {
        match channels.get(name) {
            Some(count) => Some(*count),
            None => {
                let known: Vec<&str> = channels.keys().map(String::as_str).collect();
                self.error(
                    ErrorKind::UnknownTexture,
                    field,
                    format!("texture \"{name}\" is not declared in `textures`"),
                    if known.is_empty() {
                        format!("declare it: textures: {{ \"{name}\": Procedural(pattern: Bricks, output: Height) }}")
                    } else {
                        format!("use one of: {}", known.join(", "))
                    },
                );
                None
            }
        }
    }
}

/// Which channels an image with `count` channels has: grey is R; grey+alpha is R and A.
pub(crate) fn has_channel(count: u8, channel: Channel) -> bool {
    match count {
        1 => channel == Channel::R,
        2 => matches!(channel, Channel::R | Channel::A),
        3 => channel != Channel::A,
        _ => true,
    }
}

/// A texture as errors name it: `"bricks"`, and the file where it is one, so that a channel
/// error says which image to fix.
fn label(textures: &BTreeMap<String, TextureSource>, name: &str) -> String {
    match textures.get(name) {
        Some(TextureSource::File(file)) => format!("\"{name}\" (file \"{file}\")"),
        _ => format!("\"{name}\""),
    }
}

fn channel_names(count: u8) -> &'static str {
    match count {
        1 => "R (grey)",
        2 => "R and A (grey + alpha)",
        3 => "R, G, B",
        _ => "R, G, B, A",
    }
}

pub(super) fn check(
    mut material: Material,
    stem: String,
    source: &str,
    base_dir: &Path,
) -> Result<CheckedMaterial, Vec<MaterialError>> {
    let mut c = Checker {
        source,
        errors: Vec::new(),
    };
    let name = material.name.clone().unwrap_or(stem);
    if name.is_empty()
        || !name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
    {
        c.error(
            ErrorKind::OutOfRange,
            "name",
            format!("name \"{name}\" is not a plain file name"),
            "use letters, digits, `_` and `-` only",
        );
    }

    // Textures: their channel counts decide which channel choices are valid.
    if material.textures.len() > MAX_TEXTURES {
        c.error(
            ErrorKind::TooLarge,
            "textures",
            format!(
                "{} textures declared, more than the cap of {MAX_TEXTURES}",
                material.textures.len()
            ),
            "a material reads at most an albedo, a height, a normal and an offset map",
        );
    }
    let mut channels = BTreeMap::new();
    for (key, texture) in &material.textures {
        let field = format!("textures.\"{key}\"");
        match texture {
            TextureSource::Procedural(p) => {
                if let Some(size) = p.size
                    && !(MIN_PROCEDURAL_SIZE..=MAX_TEXTURE_SIZE).contains(&size)
                {
                    // Above the cap is `TooLarge`, like every other cap; too small is a plain range error.
                    let kind = if size > MAX_TEXTURE_SIZE {
                        ErrorKind::TooLarge
                    } else {
                        ErrorKind::OutOfRange
                    };
                    c.error(
                        kind,
                        &field,
                        format!("procedural size {size} is outside [{MIN_PROCEDURAL_SIZE}, {MAX_TEXTURE_SIZE}]"),
                        "use a size such as 256 or 512",
                    );
                }
                channels.insert(key.clone(), p.output.channels());
            }
            TextureSource::File(file) => match probe_png(&base_dir.join(file)) {
                Ok((width, height, count)) => {
                    if width == 0 || height == 0 || width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
                        c.error(
                            if width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
                                ErrorKind::TooLarge
                            } else {
                                ErrorKind::TextureFile
                            },
                            &field,
                            format!("\"{file}\" is {width}x{height}; each side must be in [1, {MAX_TEXTURE_SIZE}]"),
                            "resize the image",
                        );
                    }
                    channels.insert(key.clone(), count);
                }
                Err(why) => c.error(
                    ErrorKind::TextureFile,
                    &field,
                    format!("cannot use \"{file}\": {why}"),
                    "give the path of a PNG file, relative to the material file",
                ),
            },
        }
    }
    // `albedo`, `height.source.texture`, `normal_map.texture` and the lighting textures may name
    // a graph node, which `crate::graph::check` checks (a name both a texture and a node is an
    // error there).
    let is_node = |name: &str| material.graph.contains_key(name) && !material.textures.contains_key(name);
    let known = |c: &mut Checker, name: &str, field: &str| {
        if material.textures.contains_key(name) {
            channels.get(name).copied()
        } else {
            c.texture(name, field, &channels)
        }
    };

    let mode = material.mode;
    // Inputs each mode needs, and inputs it would ignore.
    if let Some(albedo) = &material.albedo {
        if !is_node(albedo) {
            known(&mut c, albedo, "albedo");
        }
    } else if mode == Mode::TextureOnly {
        c.error(
            ErrorKind::MissingInput,
            "mode",
            "mode TextureOnly needs an albedo texture",
            "add `albedo: \"name\"` naming a texture in `textures`",
        );
    }
    let heightfield_mode = mode == Mode::HeightField || mode.shifts_uv();
    match &material.height {
        None if heightfield_mode => c.error(
            ErrorKind::MissingInput,
            "mode",
            format!("mode {mode:?} needs a height source"),
            "add `height: (source: Texture(texture: \"name\", channel: R), scale: 0.05)`",
        ),
        Some(_) if !heightfield_mode => c.unused(&material.height, "height", mode, "HeightField or a parallax mode"),
        Some(height) => {
            match &height.source {
                HeightSource::Texture(tc) => {
                    if !is_node(&tc.texture)
                        && let Some(count) = known(&mut c, &tc.texture, "height.source.texture")
                        && !has_channel(count, tc.channel)
                    {
                        c.error(
                            ErrorKind::MissingChannel,
                            "height.source.channel",
                            format!(
                                "texture {} has no channel {:?}; it has {}",
                                label(&material.textures, &tc.texture),
                                tc.channel,
                                channel_names(count)
                            ),
                            "choose a channel the image has",
                        );
                    }
                }
                HeightSource::Constant(value) => {
                    c.range(
                        *value,
                        "height.source",
                        0.0,
                        1.0,
                        "a constant height is a normalised sample in [0, 1]",
                    );
                    if mode == Mode::HeightField {
                        c.error(
                            ErrorKind::Conflict,
                            "height.source",
                            "a constant height has no slope, so HeightField has nothing to shade",
                            "use a height texture, or mode TextureOnly",
                        );
                    }
                    if mode.derives() {
                        c.error(
                            ErrorKind::Conflict,
                            "height.source",
                            format!(
                                "mode {mode:?} builds acceleration data from a height texture; a constant has none"
                            ),
                            "use a height texture, or mode Parallax for a flat offset",
                        );
                    }
                }
            }
            c.range(
                height.scale,
                "height.scale",
                0.0,
                MAX_HEIGHT_SCALE,
                "a height scale in uv units, e.g. 0.05; use `kind: Depth` rather than a negative scale",
            );
            c.range(
                height.bias,
                "height.bias",
                -MAX_HEIGHT_SCALE,
                MAX_HEIGHT_SCALE,
                "a bias in uv units, e.g. -scale / 2 for Kaneko's sea level",
            );
        }
        None => {}
    }

    let normal_map_usable = mode == Mode::NormalMap || mode.shifts_uv();
    if let Some(map) = &material.normal_map {
        if !normal_map_usable {
            c.unused(&material.normal_map, "normal_map", mode, "NormalMap or a parallax mode");
        } else if !is_node(&map.texture)
            && let Some(count) = known(&mut c, &map.texture, "normal_map.texture")
            && count < 3
        {
            c.error(
                ErrorKind::MissingChannel,
                "normal_map.texture",
                format!(
                    "normal map {} has {}; {}",
                    label(&material.textures, &map.texture),
                    channel_names(count),
                    match map.format {
                        NormalFormat::Rgb => "an RGB normal map needs R, G and B",
                        NormalFormat::Rg => "a two-channel normal map needs R and G",
                    }
                ),
                "use an RGB image (a two-channel map stores x, y in R, G)",
            );
        }
        if map.space != NormalSpace::Tangent && material.lighting.space == LightingSpace::Tangent {
            c.error(
                ErrorKind::Conflict,
                "lighting.space",
                format!("a normal map in {:?} space cannot be lit in tangent space", map.space),
                "use `space: World` or `space: Auto` in `lighting`, or a tangent-space normal map",
            );
        }
    } else if mode == Mode::NormalMap {
        c.error(
            ErrorKind::MissingInput,
            "mode",
            "mode NormalMap needs a normal map",
            "add `normal_map: (texture: \"name\")`",
        );
    }

    match &material.offset_map {
        Some(map) if mode == Mode::OffsetVector => {
            if let Some(count) = known(&mut c, &map.texture, "offset_map.texture")
                && count < 3
            {
                c.error(
                    ErrorKind::MissingChannel,
                    "offset_map.texture",
                    format!(
                        "offset map {} has {}; offsets need R and G",
                        label(&material.textures, &map.texture),
                        channel_names(count)
                    ),
                    "use an RGB image with bu in R and bv in G",
                );
            }
            c.range(
                map.strength,
                "offset_map.strength",
                0.0,
                64.0,
                "a multiplier of the decoded offsets, e.g. 1.0",
            );
        }
        Some(_) => c.unused(&material.offset_map, "offset_map", mode, "OffsetVector"),
        None if mode == Mode::OffsetVector => c.error(
            ErrorKind::MissingInput,
            "mode",
            "mode OffsetVector needs an offset map",
            "add `offset_map: (texture: \"name\")`",
        ),
        None => {}
    }

    // The shading normal of the parallax family.
    if mode.shifts_uv() {
        let height_texture = matches!(
            material.height.as_ref().map(|h| &h.source),
            Some(HeightSource::Texture(_))
        );
        let resolved = material.shading_normal.unwrap_or(if material.normal_map.is_some() {
            ShadingNormal::NormalMap
        } else if height_texture {
            ShadingNormal::FromHeight
        } else {
            ShadingNormal::Geometric
        });
        match resolved {
            ShadingNormal::NormalMap if material.normal_map.is_none() => c.error(
                ErrorKind::MissingInput,
                "shading_normal",
                "`shading_normal: NormalMap` needs a normal map",
                "add `normal_map: (texture: \"name\")`, or use FromHeight or Geometric",
            ),
            ShadingNormal::FromHeight if !height_texture && material.height.is_some() => c.error(
                ErrorKind::Conflict,
                "shading_normal",
                "`shading_normal: FromHeight` needs a height texture; a constant height has no slope",
                "use a height texture, or `shading_normal: Geometric`",
            ),
            ShadingNormal::FromHeight | ShadingNormal::Geometric if material.normal_map.is_some() => {
                c.unused(&material.normal_map, "normal_map", mode, "`shading_normal: NormalMap`")
            }
            _ => {}
        }
        material.shading_normal = Some(resolved);
    } else {
        c.unused(&material.shading_normal, "shading_normal", mode, "a parallax mode");
    }

    // Loop bounds: compile-time constants, capped so that no material can hang a GPU.
    if mode.marches() {
        let samples = *material.samples.get_or_insert(Samples { min: 8, max: 32 });
        if samples.min == 0 || samples.min > MAX_SAMPLES {
            c.error(
                ErrorKind::OutOfRange,
                "samples.min",
                format!("`samples.min` is {}, outside [1, {MAX_SAMPLES}]", samples.min),
                "use at least 1 layer, e.g. 8",
            );
        }
        if samples.max == 0 || samples.max > MAX_SAMPLES {
            c.error(
                ErrorKind::OutOfRange,
                "samples.max",
                format!("`samples.max` is {}, outside [1, {MAX_SAMPLES}]", samples.max),
                format!("use at most {MAX_SAMPLES} layers, e.g. 32"),
            );
        }
        let in_range = |n: u32| (1..=MAX_SAMPLES).contains(&n);
        if in_range(samples.min) && in_range(samples.max) && samples.min > samples.max {
            c.error(
                ErrorKind::Conflict,
                "samples.min",
                format!(
                    "`samples.min` ({}) is above `samples.max` ({})",
                    samples.min, samples.max
                ),
                "min is the count at normal incidence and max at grazing angles: min <= max",
            );
        }
    } else {
        c.unused(
            &material.samples,
            "samples",
            mode,
            "Steep, Occlusion, Relief, ConeStep or MaxMip",
        );
    }
    if mode.refines() {
        let steps = *material.refine_steps.get_or_insert(5);
        if steps > MAX_REFINE_STEPS {
            c.error(
                ErrorKind::OutOfRange,
                "refine_steps",
                format!("`refine_steps` is {steps}, above the cap of {MAX_REFINE_STEPS}"),
                "5 to 8 binary-search steps reach sub-texel accuracy",
            );
        }
    } else {
        c.unused(&material.refine_steps, "refine_steps", mode, "Relief or ConeStep");
    }

    // Self-shadowing marches the same field toward each light: only where a march exists.
    if mode.marches() {
        if let Some(shadows) = material.shadows {
            if shadows.samples == 0 || shadows.samples > MAX_SHADOW_SAMPLES {
                c.error(
                    ErrorKind::OutOfRange,
                    "shadows.samples",
                    format!(
                        "`shadows.samples` is {}, outside [1, {MAX_SHADOW_SAMPLES}]",
                        shadows.samples
                    ),
                    "8 to 32 samples per light; each is one height fetch per light",
                );
            }
            if !(shadows.softness.is_finite() && shadows.softness > 0.0 && shadows.softness <= MAX_SHADOW_SOFTNESS) {
                c.error(
                    ErrorKind::OutOfRange,
                    "shadows.softness",
                    format!(
                        "`shadows.softness` is {}, outside (0, {MAX_SHADOW_SOFTNESS}]",
                        shadows.softness
                    ),
                    "a penumbra factor such as 4 (larger is sharper)",
                );
            }
        }
    } else {
        c.unused(
            &material.shadows,
            "shadows",
            mode,
            "Steep, Occlusion, Relief, ConeStep or MaxMip",
        );
    }
    // Depth offset and silhouettes need a found point that differs from the polygon's.
    if !mode.shifts_uv() {
        let depth_offset = material.depth_offset.then_some(());
        c.unused(&depth_offset, "depth_offset", mode, "a parallax mode");
        c.unused(&material.silhouette, "silhouette", mode, "a parallax mode");
    }
    // Curved silhouettes bend the layer march (the quadric changes the ray's depth and its
    // range); the cone and max-mip searches step by bounds of a flat field.
    if material.silhouette == Some(Silhouette::Curved)
        && mode.shifts_uv()
        && !matches!(mode, Mode::Steep | Mode::Occlusion | Mode::Relief)
    {
        c.error(
            ErrorKind::Conflict,
            "silhouette",
            format!("`silhouette: Curved` needs a layer march; mode {mode:?} has none"),
            "use mode Steep, Occlusion or Relief, or `silhouette: Clip`",
        );
    }
    // fragment.wgsl marches the curved field instead of the faded search: one or the other.
    if material.silhouette == Some(Silhouette::Curved) && material.distance_fade {
        c.error(
            ErrorKind::Conflict,
            "distance_fade",
            "`distance_fade` and `silhouette: Curved` cannot be combined: the curved march has no fade".to_string(),
            "drop `distance_fade: true`, or use `silhouette: Clip`",
        );
    }
    // The fade scales the layer march's count (fade.wgsl); the other searches have no layers.
    if !matches!(mode, Mode::Steep | Mode::Occlusion | Mode::Relief) {
        let fade = material.distance_fade.then_some(());
        c.unused(&fade, "distance_fade", mode, "Steep, Occlusion or Relief");
    }

    // Runtime values.
    for (i, component) in material.base_color.iter().enumerate() {
        c.range(
            *component,
            &format!("base_color.{i}"),
            0.0,
            64.0,
            "a linear RGB multiplier, e.g. (1.0, 1.0, 1.0)",
        );
    }
    let lighting = &material.lighting;
    c.range(
        lighting.ambient,
        "lighting.ambient",
        0.0,
        16.0,
        "a small fraction, e.g. 0.1",
    );
    c.range(lighting.specular, "lighting.specular", 0.0, 16.0, "e.g. 0.3");
    if !(lighting.shininess.is_finite() && lighting.shininess > 0.0 && lighting.shininess <= MAX_SHININESS) {
        c.error(
            ErrorKind::OutOfRange,
            "lighting.shininess",
            format!(
                "`lighting.shininess` is {}, outside (0, {MAX_SHININESS}]",
                lighting.shininess
            ),
            "a Blinn-Phong exponent such as 32",
        );
    }
    c.range(
        lighting.reflectivity,
        "lighting.reflectivity",
        0.0,
        1.0,
        "a weight in [0, 1]",
    );
    // The metallic-roughness inputs (glTF 2.0 Appendix B); Blinn-Phong reads none of them.
    let pbr = lighting.model == LightingModel::MetallicRoughness;
    c.range(
        lighting.metallic,
        "lighting.metallic",
        0.0,
        1.0,
        "0 for a dielectric, 1 for a metal",
    );
    c.range(
        lighting.roughness,
        "lighting.roughness",
        0.0,
        1.0,
        "perceptual roughness, e.g. 0.5",
    );
    for (i, component) in lighting.emissive.iter().enumerate() {
        c.range(
            *component,
            &format!("lighting.emissive.{i}"),
            0.0,
            64.0,
            "a linear RGB colour, e.g. (0.0, 0.0, 0.0)",
        );
    }
    if let Some(name) = &lighting.metallic_roughness {
        if !pbr {
            c.error(
                ErrorKind::UnusedInput,
                "lighting.metallic_roughness",
                "`lighting.metallic_roughness` has no effect with `model: BlinnPhong`",
                "add `model: MetallicRoughness` to `lighting`, or remove the texture",
            );
        }
        if !is_node(name)
            && let Some(count) = known(&mut c, name, "lighting.metallic_roughness")
            && count < 3
        {
            c.error(
                ErrorKind::MissingChannel,
                "lighting.metallic_roughness",
                format!("texture \"{name}\" has {count} channel(s); roughness is read from G and metallic from B"),
                "use an RGB image packed as glTF packs it (G roughness, B metallic)",
            );
        }
    }
    if let Some(occlusion) = &lighting.occlusion {
        if !pbr {
            c.error(
                ErrorKind::UnusedInput,
                "lighting.occlusion",
                "`lighting.occlusion` has no effect with `model: BlinnPhong`",
                "add `model: MetallicRoughness` to `lighting`, or remove the occlusion",
            );
        }
        if !is_node(&occlusion.texture) {
            known(&mut c, &occlusion.texture, "lighting.occlusion.texture");
        }
        c.range(
            occlusion.strength,
            "lighting.occlusion.strength",
            0.0,
            1.0,
            "a weight in [0, 1], e.g. 1.0",
        );
    }
    if let Some(name) = &lighting.emissive_texture {
        if !pbr {
            c.error(
                ErrorKind::UnusedInput,
                "lighting.emissive_texture",
                "`lighting.emissive_texture` has no effect with `model: BlinnPhong`",
                "add `model: MetallicRoughness` to `lighting`, or remove the texture",
            );
        }
        if !is_node(name) {
            known(&mut c, name, "lighting.emissive_texture");
        }
    }

    for key in material.color_spaces.keys() {
        if !material.textures.contains_key(key) {
            c.error(
                ErrorKind::UnknownTexture,
                &format!("color_spaces.\"{key}\""),
                format!("texture \"{key}\" is not declared in `textures`"),
                "name a texture declared in `textures`",
            );
        }
    }

    let (graph_errors, warnings) = crate::graph::check(&material, source, &channels);
    c.errors.extend(graph_errors);

    // Declared textures that nothing reads would be dead bindings: say so.
    let mut used: Vec<&str> = crate::graph::node_textures(&material).collect();
    used.extend(material.albedo.as_deref());
    if let Some(HeightSource::Texture(tc)) = material.height.as_ref().map(|h| &h.source) {
        used.push(&tc.texture);
    }
    used.extend(material.normal_map.as_ref().map(|m| m.texture.as_str()));
    used.extend(material.offset_map.as_ref().map(|m| m.texture.as_str()));
    used.extend(material.lighting.metallic_roughness.as_deref());
    used.extend(material.lighting.occlusion.as_ref().map(|o| o.texture.as_str()));
    used.extend(material.lighting.emissive_texture.as_deref());
    for key in material.textures.keys() {
        if !used.contains(&key.as_str()) {
            c.error(
                ErrorKind::UnusedInput,
                &format!("textures.\"{key}\""),
                format!("texture \"{key}\" is declared but no input reads it"),
                "remove it, or name it in albedo, height, normal_map, offset_map or lighting",
            );
        }
    }

    if c.errors.is_empty() {
        Ok(CheckedMaterial {
            name,
            material,
            base_dir: base_dir.to_path_buf(),
            texture_channels: channels,
            warnings,
        })
    } else {
        c.errors.sort_by_key(|e| e.span.start);
        Err(c.errors)
    }
}

/// Reads a PNG's header: (width, height, channels), without decoding the pixels. Any bit depth
/// is accepted: 16-bit PNGs are the usual format of height maps (8 bits make visible terraces
/// in a march), and the channel count, not the depth, is what the checks need.
fn probe_png(path: &Path) -> Result<(u32, u32, u8), String> {
    if !path.exists() {
        return Err(format!("no file at {}", path.display()));
    }
    let reader = image::ImageReader::open(path).map_err(|e| format!("{e}"))?;
    let reader = reader.with_guessed_format().map_err(|e| format!("{e}"))?;
    if reader.format() != Some(image::ImageFormat::Png) {
        return Err("not a PNG file".into());
    }
    use image::ImageDecoder;
    let decoder = image::codecs::png::PngDecoder::new(std::io::BufReader::new(
        std::fs::File::open(path).map_err(|e| e.to_string())?,
    ))
    .map_err(|e| format!("corrupt PNG ({e})"))?;
    let (width, height) = decoder.dimensions();
    Ok((width, height, decoder.color_type().channel_count()))
}
