//! `NAME.layout.ron` / `.json`: what an engine reads next to a module (the permutation key, its
//! lighting space, texture slots, runtime values and the reflected [`Layout`]).

use super::Layout;

/// Format of the layout file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutFormat {
    /// RON (`NAME.layout.ron`).
    #[default]
    Ron,
    /// JSON (`NAME.layout.json`).
    Json,
}

impl LayoutFormat {
    /// The file extension, without the dot.
    pub const fn extension(self) -> &'static str {
        match self {
            LayoutFormat::Ron => "ron",
            LayoutFormat::Json => "json",
        }
    }
}

/// What an engine reads next to the WGSL: the permutation and its interface.
#[derive(serde::Serialize)]
struct LayoutFile<'a> {
    name: &'a str,
    key: String,
    lighting_space: String,
    lights: u32,
    textures: Vec<TextureFile>,
    params: Vec<(&'a str, Vec<f32>)>,
    /// The material graph's uniforms by node name (`("g0", "tile.row0")`), where it has any.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    graph_params: Vec<(String, &'a str)>,
    layout: &'a Layout,
}

#[derive(serde::Serialize)]
struct TextureFile {
    binding: u32,
    variable: String,
    texture: String,
    roles: Vec<&'static str>,
    /// `Srgb`: create the texture in an sRGB format (the GPU decodes it); `Linear`: as it is.
    color_space: crate::material::ColorSpace,
}

/// The text of a compiled material's layout file, in `format`.
pub fn layout_text(compiled: &crate::Compiled, format: LayoutFormat) -> Result<String, String> {
    let plan = &compiled.plan;
    let file = LayoutFile {
        name: &plan.name,
        key: plan.key.to_string(),
        lighting_space: format!("{:?}", plan.key.lighting),
        lights: plan.key.lights,
        textures: plan
            .textures
            .iter()
            .map(|t| TextureFile {
                binding: t.binding,
                variable: plan.key.slot_variable((t.binding - 2) as usize),
                texture: t.texture.clone(),
                roles: t.roles.iter().map(|r| r.name()).collect(),
                color_space: t.color_space,
            })
            .collect(),
        params: plan
            .params
            .iter()
            .map(|p| {
                (
                    p.name.name(),
                    match p.value {
                        crate::plan::ParamValue::F32(v) => vec![v],
                        crate::plan::ParamValue::Vec4(v) => v.to_vec(),
                    },
                )
            })
            .collect(),
        graph_params: plan
            .graph_names
            .iter()
            .enumerate()
            .map(|(i, name)| (crate::plan::ParamName::Graph(i as u8).name().to_string(), name.as_str()))
            .collect(),
        layout: &compiled.layout,
    };
    match format {
        LayoutFormat::Ron => {
            ron::ser::to_string_pretty(&file, ron::ser::PrettyConfig::default()).map_err(|e| e.to_string())
        }
        LayoutFormat::Json => serde_json::to_string_pretty(&file).map_err(|e| e.to_string()),
    }
}
