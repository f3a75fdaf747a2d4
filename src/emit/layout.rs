//! The layout description an engine needs to build a pipeline without reading WGSL, read back
//! from the validated module itself (so Rust and shader cannot disagree).

use serde::Serialize;

use naga::{AddressSpace, Binding, ImageClass, ImageDimension, ScalarKind, ShaderStage, TypeInner, VectorSize};

/// One vertex attribute of the interleaved 48-byte vertex (ARCHITECTURE.md, "Vertex layout").
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VertexAttribute {
    /// The `@location` index.
    pub location: u32,
    /// The attribute's name in the vertex input struct, e.g. `tangent`.
    pub name: String,
    /// wgpu's `VertexFormat` name, e.g. `Float32x3`.
    pub format: String,
    /// Byte offset in the interleaved vertex.
    pub offset: u64,
}

/// One member of a uniform block, flattened: `light.position`, `lights[1].color`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Field {
    /// The flattened member path, e.g. `lights[1].color`.
    pub name: String,
    /// Byte offset from the start of the block.
    pub offset: u32,
    /// Size in bytes.
    pub size: u32,
    /// WGSL type, e.g. `vec4<f32>`.
    pub ty: String,
}

/// One uniform buffer of the module, with every member's offset as naga lays it out.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UniformBlock {
    /// The `@group` index.
    pub group: u32,
    /// The `@binding` index.
    pub binding: u32,
    /// The WGSL variable, e.g. `frame`.
    pub variable: String,
    /// The WGSL struct, e.g. `Frame`.
    pub struct_name: String,
    /// Size of the block in bytes (what the buffer must hold).
    pub size: u32,
    /// Every member, flattened, in offset order.
    pub fields: Vec<Field>,
}

impl UniformBlock {
    /// The member called `name` (flattened path), if the block has it.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Writes `values` (f32s, as many as the field holds) into `bytes` at the field's offset.
    pub fn write(&self, bytes: &mut [u8], name: &str, values: &[f32]) -> Result<(), String> {
        let field = self
            .field(name)
            .ok_or_else(|| format!("{} has no field `{name}`", self.struct_name))?;
        let size = values.len() * 4;
        if size as u32 > field.size {
            return Err(format!(
                "{} values do not fit `{name}` ({} bytes)",
                values.len(),
                field.size
            ));
        }
        let start = field.offset as usize;
        bytes[start..start + size].copy_from_slice(bytemuck::cast_slice(values));
        Ok(())
    }
}

/// One texture binding of the module.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextureBinding {
    /// The `@group` index.
    pub group: u32,
    /// The `@binding` index.
    pub binding: u32,
    /// The WGSL variable, e.g. `t_height`.
    pub variable: String,
    /// `2d` or `cube`.
    pub dimension: String,
}

/// One sampler binding of the module.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SamplerBinding {
    /// The `@group` index.
    pub group: u32,
    /// The `@binding` index.
    pub binding: u32,
    /// The WGSL variable, e.g. `s_material`.
    pub variable: String,
}

/// Everything about a module's interface.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Layout {
    /// Name of the vertex entry point.
    pub vertex_entry: String,
    /// Name of the fragment entry point.
    pub fragment_entry: String,
    /// Bytes per vertex of the interleaved buffer: [`VERTEX_STRIDE`], or
    /// [`VERTEX_STRIDE_WITH_CURVATURE`] where the module reads the curvature attribute.
    pub vertex_stride: u64,
    /// The vertex inputs the module reads, by location.
    pub vertex_attributes: Vec<VertexAttribute>,
    /// Vertex-to-fragment values, `location: name`.
    pub varyings: Vec<String>,
    /// Every uniform block (`frame`, `object`, `material`).
    pub uniforms: Vec<UniformBlock>,
    /// Every texture binding.
    pub textures: Vec<TextureBinding>,
    /// Every sampler binding.
    pub samplers: Vec<SamplerBinding>,
}

/// Stride of the interleaved vertex (position, normal, uv, tangent).
pub const VERTEX_STRIDE: u64 = 48;
/// Stride with the curvature of curved silhouettes after the tangent (location 4, offset 48).
pub const VERTEX_STRIDE_WITH_CURVATURE: u64 = 56;

fn vertex_offset(name: &str) -> Option<u64> {
    match name {
        "position" => Some(0),
        "normal" => Some(12),
        "uv" => Some(24),
        "tangent" => Some(32),
        "curvature" => Some(48),
        _ => None,
    }
}

/// Reads the interface of a validated module.
pub fn reflect(module: &naga::Module) -> Layout {
    let mut layout = Layout {
        vertex_entry: String::new(),
        fragment_entry: String::new(),
        vertex_stride: VERTEX_STRIDE,
        vertex_attributes: Vec::new(),
        varyings: Vec::new(),
        uniforms: Vec::new(),
        textures: Vec::new(),
        samplers: Vec::new(),
    };
    for entry in &module.entry_points {
        match entry.stage {
            ShaderStage::Vertex => {
                layout.vertex_entry = entry.name.clone();
                for argument in &entry.function.arguments {
                    for (name, ty, binding) in
                        io_members(module, argument.ty, argument.name.as_deref(), argument.binding.as_ref())
                    {
                        if let Some(Binding::Location { location, .. }) = binding {
                            layout.vertex_attributes.push(VertexAttribute {
                                location,
                                format: vertex_format(&module.types[ty].inner),
                                offset: vertex_offset(&name).unwrap_or(0),
                                name,
                            });
                        }
                    }
                }
                if let Some(result) = &entry.function.result {
                    for (name, _, binding) in io_members(module, result.ty, None, result.binding.as_ref()) {
                        if let Some(Binding::Location { location, .. }) = binding {
                            layout.varyings.push(format!("{location}: {name}"));
                        }
                    }
                }
            }
            ShaderStage::Fragment => layout.fragment_entry = entry.name.clone(),
            _ => {}
        }
    }
    layout.vertex_attributes.sort_by_key(|a| a.location);
    if layout.vertex_attributes.iter().any(|a| a.name == "curvature") {
        layout.vertex_stride = VERTEX_STRIDE_WITH_CURVATURE;
    }

    for (_, global) in module.global_variables.iter() {
        let Some(binding) = &global.binding else { continue };
        let variable = global.name.clone().unwrap_or_default();
        let ty = &module.types[global.ty];
        match (&global.space, &ty.inner) {
            (AddressSpace::Uniform, inner) => {
                let mut fields = Vec::new();
                flatten(module, global.ty, "", 0, &mut fields);
                layout.uniforms.push(UniformBlock {
                    group: binding.group,
                    binding: binding.binding,
                    variable,
                    struct_name: ty.name.clone().unwrap_or_default(),
                    size: inner.size(module.to_ctx()),
                    fields,
                });
            }
            (
                AddressSpace::Handle,
                TypeInner::Image {
                    dim,
                    class: ImageClass::Sampled { .. },
                    ..
                },
            ) => {
                layout.textures.push(TextureBinding {
                    group: binding.group,
                    binding: binding.binding,
                    variable,
                    dimension: match dim {
                        ImageDimension::Cube => "cube",
                        _ => "2d",
                    }
                    .to_string(),
                });
            }
            (AddressSpace::Handle, TypeInner::Sampler { .. }) => {
                layout.samplers.push(SamplerBinding {
                    group: binding.group,
                    binding: binding.binding,
                    variable,
                });
            }
            _ => {}
        }
    }
    let order = |g: u32, b: u32| (g, b);
    layout.uniforms.sort_by_key(|u| order(u.group, u.binding));
    layout.textures.sort_by_key(|t| order(t.group, t.binding));
    layout.samplers.sort_by_key(|s| order(s.group, s.binding));
    layout
}

/// The members of an entry point's argument or result: a struct's members, or the value itself.
fn io_members(
    module: &naga::Module,
    ty: naga::Handle<naga::Type>,
    name: Option<&str>,
    binding: Option<&Binding>,
) -> Vec<(String, naga::Handle<naga::Type>, Option<Binding>)> {
    match &module.types[ty].inner {
        TypeInner::Struct { members, .. } => members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.ty, m.binding.clone()))
            .collect(),
        _ => vec![(name.unwrap_or_default().to_string(), ty, binding.cloned())],
    }
}

fn flatten(module: &naga::Module, ty: naga::Handle<naga::Type>, prefix: &str, base: u32, out: &mut Vec<Field>) {
    match &module.types[ty].inner {
        TypeInner::Struct { members, .. } => {
            for member in members {
                let name = member.name.clone().unwrap_or_default();
                let path = if prefix.is_empty() {
                    name
                } else {
                    format!("{prefix}.{name}")
                };
                flatten(module, member.ty, &path, base + member.offset, out);
            }
        }
        TypeInner::Array {
            base: element,
            size: naga::ArraySize::Constant(count),
            stride,
        } => {
            for i in 0..count.get() {
                flatten(module, *element, &format!("{prefix}[{i}]"), base + i * stride, out);
            }
        }
        inner => out.push(Field {
            name: prefix.to_string(),
            offset: base,
            size: inner.size(module.to_ctx()),
            ty: wgsl_type(inner),
        }),
    }
}

fn wgsl_type(inner: &TypeInner) -> String {
    let scalar = |kind: ScalarKind| match kind {
        ScalarKind::Float => "f32",
        ScalarKind::Uint => "u32",
        ScalarKind::Sint => "i32",
        _ => "bool",
    };
    let n = |size: &VectorSize| *size as u8;
    match inner {
        TypeInner::Scalar(s) => scalar(s.kind).to_string(),
        TypeInner::Vector { size, scalar: s } => format!("vec{}<{}>", n(size), scalar(s.kind)),
        TypeInner::Matrix {
            columns,
            rows,
            scalar: s,
        } => format!("mat{}x{}<{}>", n(columns), n(rows), scalar(s.kind)),
        other => format!("{other:?}"),
    }
}

fn vertex_format(inner: &TypeInner) -> String {
    match inner {
        TypeInner::Vector { size, .. } => format!("Float32x{}", *size as u8),
        _ => "Float32".to_string(),
    }
}
