//! glTF materials to relief (`relief import`): one RON material per glTF material, its textures
//! written beside it as PNG, and a scene placing every primitive by its node.
//!
//! What a glTF 2.0 material says and what relief's schema holds (ARCHITECTURE.md "glTF import"):
//! base colour factor and texture -> `base_color`, `albedo`; the normal texture -> `normal_map`
//! (a `scale` other than 1 is baked into the written map: the schema has no normal scale);
//! metallic/roughness factors and texture, occlusion with its strength, emissive factor (times
//! `KHR_materials_emissive_strength`) and texture -> `lighting: (model: MetallicRoughness, ..)`.
//! A `KHR_texture_transform` on any of the five textures becomes material graph nodes,
//! `Uv(scale, offset, rotation)` (one per distinct transform, shared) read by a `Texture` or
//! `NormalMap` node in that slot (the graph has no normal strength: a normal `scale` stays baked
//! into the written map). relief reads `TEXCOORD_0` only: another `texCoord` is a warning. Buffers and images may be
//! `data:` URIs (base64, capped, see [`crate::surface::data_uri`]). Alpha modes and
//! double-sidedness are warnings: the schema has neither (relief draws opaque, back faces
//! culled). glTF has no ratified height map
//! (KhronosGroup/glTF PR #2196 was a draft): [`ImportOptions::height`] turns every material into
//! relief mapping over one height texture.
//!
//! The glTF JSON is read as JSON here (materials, textures, images, samplers, extensions);
//! meshes and nodes go through [`crate::surface::load_gltf`] and its structural checks. Every
//! written material and the scene are loaded back through relief's own checks before the import
//! reports success.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

use glam::Vec3;
use serde_json::Value;

use crate::surface::data_uri;
use crate::surface::gltf_check::MAX_FILE_BYTES;
use crate::surface::texture::{Texture, load_image_bytes};
use crate::surface::{GltfPrimitive, load_gltf};

/// Extensions `relief import` understands (so they may be marked required).
pub const SUPPORTED_EXTENSIONS: [&str; 2] = ["KHR_materials_emissive_strength", "KHR_texture_transform"];

/// Choices of an import beyond the glTF file.
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// A height map (PNG or JPEG, R read, white high) that every material gets as relief
    /// mapping (`mode: Relief`); `None` keeps the materials' own modes.
    pub height: Option<PathBuf>,
}

/// What an import wrote and what it could not express.
#[derive(Clone, Debug, Default)]
pub struct ImportReport {
    /// Every file written, materials and textures and the scene.
    pub written: Vec<PathBuf>,
    /// What was dropped or approximated, one line each, naming the glTF object.
    pub warnings: Vec<String>,
    /// The scene file (`DIR/scene.ron`).
    pub scene: PathBuf,
    /// Materials written (one per glTF material, and `default.ron` where a primitive has none).
    pub materials: usize,
    /// Objects of the scene (one per drawn primitive).
    pub objects: usize,
}

/// Why an import failed: the file and the glTF object (material, texture, image) named.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ImportError(pub String);

/// Reads `model` (.gltf or .glb) and writes its materials, textures and `scene.ron` into `out`.
pub fn import_gltf(model: &Path, out: &Path, options: &ImportOptions) -> Result<ImportReport, ImportError> {
    let file = model.display().to_string();
    let fail = |message: String| ImportError(format!("glTF file {file}: {message}"));
    let bytes = std::fs::read(model).map_err(|e| ImportError(format!("cannot read glTF file {file}: {e}")))?;
    let (json, bin) = split_glb(&bytes).map_err(&fail)?;
    let root: Value = serde_json::from_slice(json).map_err(|e| fail(format!("is not valid glTF JSON: {e}")))?;
    let mut warnings = Vec::new();

    let list = |key: &str| -> Vec<String> {
        root.get(key)
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_str).map(str::to_owned).collect())
            .unwrap_or_default()
    };
    let required = list("extensionsRequired");
    for extension in &required {
        if !SUPPORTED_EXTENSIONS.contains(&extension.as_str()) {
            return Err(fail(format!(
                "requires extension {extension}, which relief import does not support (it reads {})",
                SUPPORTED_EXTENSIONS.join(", ")
            )));
        }
    }
    for extension in list("extensionsUsed") {
        if !SUPPORTED_EXTENSIONS.contains(&extension.as_str()) {
            warnings.push(format!("optional extension {extension} is not supported: ignored"));
        }
    }
    let materials = array(&root, "materials");
    if materials.is_empty() {
        return Err(fail(
            "has no materials: relief import writes one RON material per glTF material (use `relief render --scene` with a material of your own)"
                .into(),
        ));
    }
    let writer_base = model.parent().unwrap_or(Path::new(".")).to_path_buf();
    // Every image a material reads is PNG or JPEG, named by material and role if not (the mesh
    // loader below reads some of them too, and would name the image only); then structure,
    // meshes and nodes. A bad file is refused before anything is written.
    {
        let probe = Writer {
            root: &root,
            model,
            base: writer_base.clone(),
            bin,
            out: out.to_path_buf(),
            written: Vec::new(),
            names: BTreeSet::new(),
            images: BTreeMap::new(),
        };
        for (index, material) in materials.iter().enumerate() {
            let what = match material.get("name").and_then(Value::as_str) {
                Some(n) => format!("material {index} \"{n}\""),
                None => format!("material {index}"),
            };
            probe.check_images(material, &what).map_err(&fail)?;
        }
    }
    let primitives = load_gltf(model).map_err(|e| ImportError(e.to_string()))?;
    if primitives.is_empty() {
        return Err(fail("has no triangle primitive to place".into()));
    }
    if primitives.len() > crate::scene::MAX_OBJECTS {
        return Err(fail(format!(
            "has {} primitives; a relief scene holds at most {} objects",
            primitives.len(),
            crate::scene::MAX_OBJECTS
        )));
    }

    std::fs::create_dir_all(out.join("textures"))
        .map_err(|e| ImportError(format!("cannot create {}: {e}", out.join("textures").display())))?;
    let mut writer = Writer {
        root: &root,
        model,
        base: writer_base,
        bin,
        out: out.to_path_buf(),
        written: Vec::new(),
        names: BTreeSet::new(),
        images: BTreeMap::new(),
    };
    let height = match &options.height {
        Some(path) => {
            let bytes = std::fs::read(path).map_err(|e| ImportError(format!("height map {}: {e}", path.display())))?;
            let texture = load_image_bytes(&bytes, path).map_err(|e| ImportError(format!("height map: {e}")))?;
            Some(writer.write_texture(&texture, "height")?)
        }
        None => None,
    };

    let mut stems = BTreeSet::new();
    let mut material_files = Vec::new();
    for (index, material) in materials.iter().enumerate() {
        let name = material.get("name").and_then(Value::as_str);
        let what = match name {
            Some(n) => format!("material {index} \"{n}\""),
            None => format!("material {index}"),
        };
        let stem = unique(&mut stems, &sanitize(name.unwrap_or(&format!("material{index}"))));
        let text = writer
            .material(material, &what, height.as_deref(), &mut warnings)
            .map_err(|m| fail(format!("{what}: {m}")))?;
        material_files.push(writer.write_material(&format!("{stem}.ron"), &what, &text)?);
    }
    let mut default_file = None;
    if primitives.iter().any(|p| p.material.is_none()) {
        let stem = unique(&mut stems, "default");
        let text = writer
            .material(
                &Value::Object(Default::default()),
                "the default material",
                height.as_deref(),
                &mut warnings,
            )
            .map_err(|m| fail(format!("the default material: {m}")))?;
        default_file = Some(writer.write_material(&format!("{stem}.ron"), "the default material", &text)?);
    }

    let scene_text = scene_text(model, out, &primitives, &material_files, default_file.as_deref())?;
    let scene = out.join("scene.ron");
    std::fs::write(&scene, &scene_text).map_err(|e| ImportError(format!("cannot write {}: {e}", scene.display())))?;
    writer.written.push(scene.clone());
    // Loaded back through the scene's own checks: the import hands out what `render --scene` reads.
    let loaded = crate::scene::load_scene(&scene).map_err(|e| {
        ImportError(format!(
            "internal error: the imported scene is refused:\n{}",
            crate::material::report(&e)
        ))
    })?;
    crate::scene::plan_scene(&loaded).map_err(|e| {
        ImportError(format!(
            "the imported scene cannot be planned:\n{}",
            crate::material::report(&e)
        ))
    })?;
    Ok(ImportReport {
        written: writer.written,
        warnings,
        scene,
        materials: material_files.len() + usize::from(default_file.is_some()),
        objects: primitives.len(),
    })
}

/// The JSON and the BIN chunk of a GLB, or the whole file as JSON.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes, None));
    }
    let u32_at = |at: usize| -> Result<usize, String> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or_else(|| format!("GLB is truncated at byte {at}"))
    };
    let mut at = 12;
    let mut chunks = Vec::new();
    while at + 8 <= bytes.len() {
        let length = u32_at(at)?;
        let kind = u32_at(at + 4)?;
        let data = bytes
            .get(at + 8..at + 8 + length)
            .ok_or_else(|| format!("GLB chunk at byte {at} runs past the end of the file"))?;
        chunks.push((kind, data));
        at += 8 + length;
    }
    const JSON: usize = 0x4E4F534A;
    const BIN: usize = 0x004E4942;
    match chunks.first() {
        Some(&(JSON, json)) => Ok((json, chunks.get(1).filter(|c| c.0 == BIN).map(|c| c.1))),
        _ => Err("GLB has no JSON chunk first".into()),
    }
}

fn array<'v>(root: &'v Value, key: &str) -> &'v [Value] {
    root.get(key).and_then(Value::as_array).map_or(&[], Vec::as_slice)
}

fn number(v: &Value, key: &str, default: f64) -> f64 {
    v.get(key).and_then(Value::as_f64).unwrap_or(default)
}

fn floats<const N: usize>(v: &Value, key: &str, default: [f32; N]) -> [f32; N] {
    match v.get(key).and_then(Value::as_array) {
        Some(a) if a.len() == N => std::array::from_fn(|i| a[i].as_f64().unwrap_or(default[i] as f64) as f32),
        _ => default,
    }
}

/// A file name from a glTF name: letters, digits, `-` and `_` kept, the rest `_`.
fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "unnamed".into() } else { s }
}

fn unique(taken: &mut BTreeSet<String>, stem: &str) -> String {
    let mut name = stem.to_string();
    let mut n = 1;
    while !taken.insert(name.clone()) {
        n += 1;
        name = format!("{stem}_{n}");
    }
    name
}

/// A RON string literal.
fn quoted(s: &str) -> String {
    format!("{s:?}")
}

fn f(v: f32) -> String {
    format!("{v:?}")
}

struct Writer<'a> {
    root: &'a Value,
    model: &'a Path,
    base: PathBuf,
    bin: Option<&'a [u8]>,
    out: PathBuf,
    written: Vec<PathBuf>,
    /// Texture file stems already used.
    names: BTreeSet<String>,
    /// (image index, normal scale bits) -> the written texture's path relative to `out`.
    images: BTreeMap<(usize, u32), String>,
}

/// One texture reference of a material, resolved: the written file (relative to `out`).
struct TextureRef {
    file: String,
    name: String,
    /// A non-identity `KHR_texture_transform`.
    transform: Option<UvTransform>,
}

/// A `KHR_texture_transform`'s offset, rotation (radians) and scale, as the graph's `Uv` node
/// takes them (`uv' = T(offset) R(rotation) S(scale) uv`, the extension's order).
#[derive(Clone, Copy, Debug, PartialEq)]
struct UvTransform {
    offset: [f32; 2],
    rotation: f32,
    scale: [f32; 2],
}

impl UvTransform {
    const IDENTITY: Self = UvTransform {
        offset: [0.0; 2],
        rotation: 0.0,
        scale: [1.0; 2],
    };

    /// The graph node's RON text.
    fn node(&self) -> String {
        format!(
            "Uv(scale: ({}, {}), offset: ({}, {}), rotation: {})",
            f(self.scale[0]),
            f(self.scale[1]),
            f(self.offset[0]),
            f(self.offset[1]),
            f(self.rotation)
        )
    }
}

/// The graph a material's transformed texture reads need: one `Uv` node per distinct
/// transform (so reads through the same transform share it), a read node per slot; names never
/// collide with the material's texture names.
#[derive(Default)]
struct GraphText {
    taken: BTreeSet<String>,
    uvs: Vec<(UvTransform, String)>,
    nodes: Vec<(String, String)>,
}

impl GraphText {
    /// The name `r` goes by in its slot: its texture's, or a new read node's through a `Uv`
    /// node (`read` builds the node's text from the texture and uv names).
    fn slot(&mut self, r: TextureRef, stem: &str, read: impl FnOnce(&str, &str) -> String) -> String {
        let Some(t) = r.transform else { return r.name };
        let uv = match self.uvs.iter().find(|(u, _)| *u == t) {
            Some((_, name)) => name.clone(),
            None => {
                let name = unique(&mut self.taken, &format!("uv{}", self.uvs.len()));
                self.nodes.push((name.clone(), t.node()));
                self.uvs.push((t, name.clone()));
                name
            }
        };
        let name = unique(&mut self.taken, stem);
        self.nodes.push((name.clone(), read(&quoted(&r.name), &quoted(&uv))));
        name
    }
}

impl Writer<'_> {
    /// The RON text of one glTF material (`material` is its JSON object).
    fn material(
        &mut self,
        material: &Value,
        what: &str,
        height: Option<&str>,
        warnings: &mut Vec<String>,
    ) -> Result<String, String> {
        let empty = Value::Object(Default::default());
        let pbr = material.get("pbrMetallicRoughness").unwrap_or(&empty);
        let mut textures: BTreeMap<String, String> = BTreeMap::new();
        let mut texture =
            |this: &mut Self, role: &str, info: Option<&Value>, normal_scale: f32, warnings: &mut Vec<String>| {
                let Some(info) = info else { return Ok(None) };
                let r = this.texture_info(info, &format!("{what} {role}"), normal_scale, warnings)?;
                textures.insert(r.name.clone(), r.file.clone());
                Ok::<_, String>(Some(r))
            };
        let base_color = floats(pbr, "baseColorFactor", [1.0; 4]);
        let albedo = texture(self, "baseColorTexture", pbr.get("baseColorTexture"), 1.0, warnings)?;
        let normal_info = material.get("normalTexture");
        let normal_scale = normal_info.map_or(1.0, |n| number(n, "scale", 1.0) as f32);
        let normal = texture(self, "normalTexture", normal_info, normal_scale, warnings)?;
        let metallic_roughness = texture(
            self,
            "metallicRoughnessTexture",
            pbr.get("metallicRoughnessTexture"),
            1.0,
            warnings,
        )?;
        let occlusion_info = material.get("occlusionTexture");
        let occlusion = texture(self, "occlusionTexture", occlusion_info, 1.0, warnings)?;
        let emissive_texture = texture(self, "emissiveTexture", material.get("emissiveTexture"), 1.0, warnings)?;
        // Transformed reads become graph nodes: colour reads for the albedo, the packed
        // metallic-roughness (G, B) and the emissive; the decoded normal; occlusion's R.
        let mut graph = GraphText {
            taken: textures
                .keys()
                .cloned()
                .chain(["white".into(), "height".into()])
                .collect(),
            ..GraphText::default()
        };
        let albedo = albedo.map(|r| graph.slot(r, "base_color", |t, uv| format!("Texture(texture: {t}, uv: {uv})")));
        let normal = normal.map(|r| graph.slot(r, "normal", |t, uv| format!("NormalMap(texture: {t}, uv: {uv})")));
        let metallic_roughness = metallic_roughness.map(|r| {
            graph.slot(r, "metallic_roughness", |t, uv| {
                format!("Texture(texture: {t}, uv: {uv})")
            })
        });
        let occlusion = occlusion.map(|r| {
            graph.slot(r, "occlusion", |t, uv| {
                format!("Texture(texture: {t}, channel: R, uv: {uv})")
            })
        });
        let emissive_texture =
            emissive_texture.map(|r| graph.slot(r, "emissive", |t, uv| format!("Texture(texture: {t}, uv: {uv})")));
        let strength = material
            .pointer("/extensions/KHR_materials_emissive_strength/emissiveStrength")
            .and_then(Value::as_f64)
            .unwrap_or(1.0) as f32;
        let emissive = floats(material, "emissiveFactor", [0.0; 3]).map(|c| c * strength);

        if base_color[3] < 1.0
            || material
                .get("alphaMode")
                .and_then(Value::as_str)
                .is_some_and(|m| m != "OPAQUE")
        {
            warnings.push(format!(
                "{what}: alpha (alphaMode {}, base colour alpha {}) is not supported: drawn opaque",
                material.get("alphaMode").and_then(Value::as_str).unwrap_or("OPAQUE"),
                base_color[3]
            ));
        }
        if material.get("doubleSided").and_then(Value::as_bool) == Some(true) {
            warnings.push(format!("{what}: doubleSided is not supported: back faces are culled"));
        }
        if let Some(extensions) = material.get("extensions").and_then(Value::as_object) {
            for name in extensions
                .keys()
                .filter(|n| n.as_str() != "KHR_materials_emissive_strength")
            {
                warnings.push(format!("{what}: extension {name} is not supported: ignored"));
            }
        }

        // The mode: relief mapping over the given height, else a normal map, else colour only.
        let mut text = format!(
            "// Imported by `relief import` from {what} of {}.\n(\n",
            self.model.display()
        );
        let mode = match (height, &normal) {
            (Some(_), _) => "Relief",
            (None, Some(_)) => "NormalMap",
            (None, None) => "TextureOnly",
        };
        let albedo = match (albedo, mode) {
            (None, "TextureOnly") => {
                // TextureOnly reads an albedo: a white texel, so the colour is the factor.
                let white = Texture::new(1, 1, 3, 8, vec![[1.0; 4]]).map_err(|e| e.to_string())?;
                let file = match self.images.get(&(usize::MAX, 0)) {
                    Some(file) => file.clone(),
                    None => {
                        let file = self.write_texture(&white, "white").map_err(|e| e.0)?;
                        self.images.insert((usize::MAX, 0), file.clone());
                        file
                    }
                };
                textures.insert("white".into(), file);
                Some("white".to_string())
            }
            (albedo, _) => albedo,
        };
        if let Some(h) = height {
            textures.insert("height".into(), h.to_string());
        }
        let _ = writeln!(text, "    mode: {mode},");
        text.push_str("    textures: {\n");
        for (name, file) in &textures {
            let _ = writeln!(text, "        {}: File({}),", quoted(name), quoted(file));
        }
        text.push_str("    },\n");
        if !graph.nodes.is_empty() {
            text.push_str("    graph: {\n");
            for (name, node) in &graph.nodes {
                let _ = writeln!(text, "        {}: {node},", quoted(name));
            }
            text.push_str("    },\n");
        }
        if let Some(a) = &albedo {
            let _ = writeln!(text, "    albedo: {},", quoted(a));
        }
        let _ = writeln!(
            text,
            "    base_color: ({}, {}, {}),",
            f(base_color[0]),
            f(base_color[1]),
            f(base_color[2])
        );
        if let Some(n) = &normal {
            let _ = writeln!(text, "    normal_map: (texture: {}),", quoted(n));
        }
        if height.is_some() {
            text.push_str("    height: (source: Texture(texture: \"height\"), scale: 0.05, bias: -0.05),\n");
            let shading = if normal.is_some() { "NormalMap" } else { "FromHeight" };
            let _ = writeln!(text, "    shading_normal: {shading},");
            text.push_str("    samples: (min: 8, max: 32),\n    refine_steps: 5,\n");
        }
        text.push_str("    lighting: (\n        model: MetallicRoughness,\n");
        let _ = writeln!(
            text,
            "        metallic: {},",
            f(number(pbr, "metallicFactor", 1.0) as f32)
        );
        let _ = writeln!(
            text,
            "        roughness: {},",
            f(number(pbr, "roughnessFactor", 1.0) as f32)
        );
        if let Some(t) = &metallic_roughness {
            let _ = writeln!(text, "        metallic_roughness: {},", quoted(t));
        }
        if let Some(t) = &occlusion {
            let strength = occlusion_info.map_or(1.0, |o| number(o, "strength", 1.0) as f32);
            let _ = writeln!(
                text,
                "        occlusion: (texture: {}, strength: {}),",
                quoted(t),
                f(strength)
            );
        }
        let _ = writeln!(
            text,
            "        emissive: ({}, {}, {}),",
            f(emissive[0]),
            f(emissive[1]),
            f(emissive[2])
        );
        if let Some(t) = &emissive_texture {
            let _ = writeln!(text, "        emissive_texture: {},", quoted(t));
        }
        text.push_str("    ),\n)\n");
        Ok(text)
    }

    /// Decodes every image `material` reads, for the errors only.
    fn check_images(&self, material: &Value, what: &str) -> Result<(), String> {
        let pbr = material.get("pbrMetallicRoughness");
        let infos = [
            ("baseColorTexture", pbr.and_then(|p| p.get("baseColorTexture"))),
            (
                "metallicRoughnessTexture",
                pbr.and_then(|p| p.get("metallicRoughnessTexture")),
            ),
            ("normalTexture", material.get("normalTexture")),
            ("occlusionTexture", material.get("occlusionTexture")),
            ("emissiveTexture", material.get("emissiveTexture")),
        ];
        for (role, info) in infos {
            let Some(index) = info.and_then(|i| i.get("index")).and_then(Value::as_u64) else {
                continue;
            };
            let at = format!("{what} {role} (texture {index})");
            if let Some(image) = array(self.root, "textures")
                .get(index as usize)
                .and_then(|t| t.get("source"))
                .and_then(Value::as_u64)
            {
                self.image(image as usize, &at)?;
            }
        }
        Ok(())
    }

    /// A textureInfo: its texture's image written (once per image and normal scale).
    fn texture_info(
        &mut self,
        info: &Value,
        what: &str,
        normal_scale: f32,
        warnings: &mut Vec<String>,
    ) -> Result<TextureRef, String> {
        let index = info
            .get("index")
            .and_then(Value::as_u64)
            .ok_or_else(|| format!("{what} has no texture index"))? as usize;
        let texture = array(self.root, "textures")
            .get(index)
            .ok_or_else(|| format!("{what}: texture {index} does not exist"))?;
        let at = format!("{what} (texture {index})");
        let mut tex_coord = number(info, "texCoord", 0.0);
        let mut transform = None;
        if let Some(t) = info.pointer("/extensions/KHR_texture_transform") {
            // The extension's texCoord overrides the textureInfo's where the extension is read.
            tex_coord = number(t, "texCoord", tex_coord);
            let read = UvTransform {
                offset: floats(t, "offset", [0.0; 2]),
                rotation: number(t, "rotation", 0.0) as f32,
                scale: floats(t, "scale", [1.0; 2]),
            };
            if read != UvTransform::IDENTITY {
                transform = Some(read);
            }
        }
        if tex_coord != 0.0 {
            warnings.push(format!(
                "{at}: texCoord {tex_coord} is not supported: relief reads TEXCOORD_0"
            ));
        }
        if let Some(sampler) = texture
            .get("sampler")
            .and_then(Value::as_u64)
            .and_then(|s| array(self.root, "samplers").get(s as usize))
        {
            const REPEAT: f64 = 10497.0;
            if number(sampler, "wrapS", REPEAT) != REPEAT || number(sampler, "wrapT", REPEAT) != REPEAT {
                warnings.push(format!(
                    "{at}: its sampler's wrap mode is not supported: relief repeats"
                ));
            }
        }
        let image = texture.get("source").and_then(Value::as_u64).ok_or_else(|| {
            let extensions = texture
                .get("extensions")
                .and_then(Value::as_object)
                .map(|e| e.keys().cloned().collect::<Vec<_>>().join(", "))
                .unwrap_or_default();
            format!("{at} has no PNG or JPEG source (only {extensions}); relief import reads PNG and JPEG")
        })? as usize;
        let key = (image, normal_scale.to_bits());
        if let Some(file) = self.images.get(&key) {
            return Ok(TextureRef {
                name: texture_name(file),
                file: file.clone(),
                transform,
            });
        }
        let (mut decoded, stem) = self.image(image, &at)?;
        let stem = if normal_scale != 1.0 {
            // glTF scales the decoded normal's xy before normalising; baked per texel here.
            for t in &mut decoded.texels {
                let n = Vec3::new(2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0, 2.0 * t[2] - 1.0);
                let n = (n * Vec3::new(normal_scale, normal_scale, 1.0)).normalize_or_zero();
                *t = [0.5 * n.x + 0.5, 0.5 * n.y + 0.5, 0.5 * n.z + 0.5, t[3]];
            }
            warnings.push(format!(
                "{at}: normal scale {normal_scale} is baked into the written map (the material schema has no normal scale)"
            ));
            format!("{stem}_scale{}", sanitize(&normal_scale.to_string()))
        } else {
            stem
        };
        let file = self.write_texture(&decoded, &stem).map_err(|e| e.0)?;
        self.images.insert(key, file.clone());
        Ok(TextureRef {
            name: texture_name(&file),
            file,
            transform,
        })
    }

    /// Image `index`, decoded (PNG or JPEG), and a file stem for it.
    fn image(&self, index: usize, at: &str) -> Result<(Texture, String), String> {
        let image = array(self.root, "images")
            .get(index)
            .ok_or_else(|| format!("{at}: image {index} does not exist"))?;
        let uri = image.get("uri").and_then(Value::as_str);
        let what = match (image.get("name").and_then(Value::as_str), uri) {
            (Some(n), _) => format!("image {index} \"{n}\""),
            (None, Some(u)) if !u.starts_with("data:") => format!("image {index} \"{u}\""),
            _ => format!("image {index}"),
        };
        let bytes: Vec<u8> = match uri {
            Some(uri) if uri.starts_with("data:") => {
                data_uri::decode(uri, &data_uri::IMAGE_TYPES, MAX_FILE_BYTES)
                    .map_err(|e| format!("{at}, {what}: {e}"))?
                    .1
            }
            Some(uri) => {
                let path = self.base.join(crate::surface::gltf_load::percent_decode(uri));
                std::fs::read(&path).map_err(|e| format!("{at}, {what}: cannot read {}: {e}", path.display()))?
            }
            None => {
                let view = image
                    .get("bufferView")
                    .and_then(Value::as_u64)
                    .and_then(|v| array(self.root, "bufferViews").get(v as usize))
                    .ok_or_else(|| format!("{at}, {what} has neither a uri nor a valid bufferView"))?;
                self.view_bytes(view).map_err(|m| format!("{at}, {what}: {m}"))?
            }
        };
        let format = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            "PNG"
        } else if bytes.starts_with(b"\xff\xd8\xff") {
            "JPEG"
        } else {
            let looks = image::guess_format(&bytes).map_or("an unknown format".to_string(), |f| format!("{f:?}"));
            return Err(format!("{at}, {what} is {looks}; relief import reads PNG and JPEG"));
        };
        let name = PathBuf::from(format!("{}#image{index}", self.model.display()));
        let texture = load_image_bytes(&bytes, &name).map_err(|e| format!("{at}, {what} ({format}): {e}"))?;
        let stem = match (image.get("name").and_then(Value::as_str), uri) {
            (Some(n), _) => sanitize(n),
            (None, Some(u)) if !u.starts_with("data:") => {
                sanitize(Path::new(u).file_stem().and_then(|s| s.to_str()).unwrap_or("image"))
            }
            _ => format!("image{index}"),
        };
        Ok((texture, stem))
    }

    /// The bytes of a buffer view: of the GLB's BIN chunk or of an external buffer file.
    fn view_bytes(&self, view: &Value) -> Result<Vec<u8>, String> {
        let buffer_index = view.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
        let buffer = array(self.root, "buffers")
            .get(buffer_index)
            .ok_or_else(|| format!("buffer {buffer_index} does not exist"))?;
        let data: Vec<u8> = match buffer.get("uri").and_then(Value::as_str) {
            Some(uri) if uri.starts_with("data:") => {
                data_uri::decode(uri, &data_uri::BUFFER_TYPES, MAX_FILE_BYTES)
                    .map_err(|e| format!("buffer {buffer_index}: {e}"))?
                    .1
            }
            Some(uri) => {
                let path = self.base.join(crate::surface::gltf_load::percent_decode(uri));
                std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?
            }
            None => self
                .bin
                .ok_or("the buffer has no uri and the file no BIN chunk")?
                .to_vec(),
        };
        let offset = number(view, "byteOffset", 0.0) as usize;
        let length = number(view, "byteLength", 0.0) as usize;
        data.get(offset..offset.saturating_add(length))
            .map(<[u8]>::to_vec)
            .ok_or_else(|| format!("bufferView bytes {offset}..+{length} lie outside buffer {buffer_index}"))
    }

    /// Writes `texture` as `textures/STEM.png` (8 or 16 bits as read); returns its path
    /// relative to `out`.
    fn write_texture(&mut self, texture: &Texture, stem: &str) -> Result<String, ImportError> {
        let stem = unique(&mut self.names, &sanitize(stem));
        let relative = format!("textures/{stem}.png");
        let path = self.out.join(&relative);
        texture
            .save_png(&path, texture.bits)
            .map_err(|e| ImportError(e.to_string()))?;
        self.written.push(path);
        Ok(relative)
    }

    /// Writes a material and loads it back through relief's checks.
    fn write_material(&mut self, file: &str, what: &str, text: &str) -> Result<String, ImportError> {
        let path = self.out.join(file);
        std::fs::write(&path, text).map_err(|e| ImportError(format!("cannot write {}: {e}", path.display())))?;
        self.written.push(path.clone());
        crate::material::load_material(&path).map_err(|e| {
            ImportError(format!(
                "glTF file {}: {what} does not make a valid relief material:\n{}",
                self.model.display(),
                crate::material::report(&e)
            ))
        })?;
        Ok(file.to_string())
    }
}

/// The material's name for a written texture: its file stem.
fn texture_name(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("texture")
        .to_string()
}

/// `to` relative to the folder `from` (both made absolute), or `to` absolute where no relative
/// path exists.
fn relative_to(to: &Path, from: &Path) -> PathBuf {
    let (Ok(to), Ok(from)) = (std::path::absolute(to), std::path::absolute(from)) else {
        return to.to_path_buf();
    };
    fn normal(p: &Path) -> Vec<Component<'_>> {
        let mut out: Vec<Component> = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    }
    let (to_c, from_c) = (normal(&to), normal(&from));
    if to_c.first() != from_c.first() {
        return to;
    }
    let common = to_c.iter().zip(&from_c).take_while(|(a, b)| a == b).count();
    let mut path = PathBuf::new();
    for _ in common..from_c.len() {
        path.push("..");
    }
    for c in &to_c[common..] {
        path.push(c.as_os_str());
    }
    path
}

/// The scene: one object per primitive, its node's transform from the file, the camera framing
/// the model's bounds from +Z, one key light and a fill.
fn scene_text(
    model: &Path,
    out: &Path,
    primitives: &[GltfPrimitive],
    materials: &[String],
    default: Option<&str>,
) -> Result<String, ImportError> {
    let mesh = relative_to(model, out);
    let mesh = mesh
        .to_str()
        .ok_or_else(|| ImportError(format!("{} is not UTF-8", model.display())))?;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in primitives {
        for &v in &p.mesh.positions {
            let w = p.transform.transform_point3(v);
            lo = lo.min(w);
            hi = hi.max(w);
        }
    }
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    const FOV: f32 = 45.0;
    // The bounding sphere fits the vertical field of view.
    let distance = radius / (FOV.to_radians() * 0.5).sin();
    let eye = centre + Vec3::Z * distance;
    let v = |v: Vec3| format!("({}, {}, {})", f(v.x), f(v.y), f(v.z));
    let mut text = format!(
        "// Imported by `relief import` from {}: one object per primitive, placed by its node's\n\
         // world transform (read from the file; `transform` moves it further).\n(\n    camera: (position: {}, target: {}, fov: {}),\n    objects: [\n",
        model.display(),
        v(eye),
        v(centre),
        f(FOV)
    );
    let mut names = BTreeSet::new();
    for p in primitives {
        let material = match p.material {
            Some(i) => materials
                .get(i)
                .ok_or_else(|| ImportError(format!("primitive {} uses material {i}, which does not exist", p.name)))?,
            None => default.expect("written when a primitive has no material"),
        };
        let name = unique(&mut names, &p.name);
        let node = p.part.node.map(|n| format!("node: {n}, ")).unwrap_or_default();
        let _ = writeln!(
            text,
            "        (name: {}, mesh: {}, primitive: ({node}mesh: {}, primitive: {}), material: {}),",
            quoted(&name),
            quoted(mesh),
            p.part.mesh,
            p.part.primitive,
            quoted(material)
        );
    }
    let _ = write!(
        text,
        "    ],\n    lights: [\n        Directional(name: \"key\", direction: (-0.4, -0.5, -1.0)),\n        Directional(name: \"fill\", direction: (0.6, 0.2, -1.0), intensity: 0.3),\n    ],\n)\n"
    );
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_common_folder() {
        assert_eq!(
            relative_to(Path::new("/a/b/m.gltf"), Path::new("/a/c/d")),
            PathBuf::from("../../b/m.gltf")
        );
        assert_eq!(
            relative_to(Path::new("/a/m.gltf"), Path::new("/a")),
            PathBuf::from("m.gltf")
        );
    }

    #[test]
    fn glb_chunks_are_split_and_truncation_is_an_error() {
        let mut glb = b"glTF\x02\0\0\0\0\0\0\0".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(0x4E4F534Au32.to_le_bytes());
        glb.extend(b"{}");
        let (json, bin) = split_glb(&glb).unwrap();
        assert_eq!((json, bin), (&b"{}"[..], None));
        glb.extend(100u32.to_le_bytes());
        glb.extend(0x004E4942u32.to_le_bytes());
        assert!(split_glb(&glb).unwrap_err().contains("runs past the end"));
    }
}
