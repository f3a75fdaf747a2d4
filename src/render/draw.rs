//! One draw of one naga module into an offscreen target, with its bind groups built from data.

use std::borrow::Cow;

use wgpu::util::DeviceExt;

use super::target::{DEPTH_FORMAT, Frame, TargetFormat, Targets};
use super::texture::{GpuImage, upload_texture};
use super::{Gpu, RenderError};

/// Bytes per vertex of the interleaved buffer (ARCHITECTURE.md, "Vertex layout"): the one
/// constant the emitted layout reports.
pub use crate::emit::VERTEX_STRIDE;

/// Position, normal, uv at locations 0, 1, 2 (ARCHITECTURE.md, "Vertex layout").
pub const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];

/// [`VERTEX_ATTRIBUTES`] plus the tangent (xyz, w = handedness) at location 3, offset 32.
pub const VERTEX_ATTRIBUTES_WITH_TANGENT: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4
];

/// [`VERTEX_ATTRIBUTES_WITH_TANGENT`] plus the curvature of curved silhouettes (a, b) at
/// location 4, offset 48 (stride [`crate::emit::VERTEX_STRIDE_WITH_CURVATURE`]).
pub const VERTEX_ATTRIBUTES_WITH_CURVATURE: [wgpu::VertexAttribute; 5] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4, 4 => Float32x2
];

/// One resource of a bind group. Every binding is visible to the vertex and fragment stages.
#[derive(Clone, Debug, PartialEq)]
pub enum Binding {
    /// A uniform buffer holding `bytes` (zero-padded to a multiple of 16).
    Uniform {
        /// The `@binding` index.
        binding: u32,
        /// The uniform bytes.
        bytes: Vec<u8>,
    },
    /// A sampled texture: `Float { filterable: true }`, `D2`, or `Cube` when `cube`.
    Texture {
        /// The `@binding` index.
        binding: u32,
        /// The image.
        image: GpuImage,
        /// Whether it is a cube map (six faces).
        cube: bool,
    },
    /// A filtering sampler: linear min/mag/mip, repeat addressing, anisotropic up to the
    /// draw's `max_anisotropy`. On a one-level texture it reads level 0 bilinearly.
    Sampler {
        /// The `@binding` index.
        binding: u32,
    },
    /// The same filtering sampler with no anisotropy, whatever the draw's `max_anisotropy`: the
    /// height reads' `s_height` (textures.wgsl `height_at`), exact at level 0 while the
    /// shading reads of the same draw filter anisotropically.
    ExactSampler {
        /// The `@binding` index.
        binding: u32,
    },
}

impl Binding {
    /// The binding index inside its group.
    pub fn index(&self) -> u32 {
        match *self {
            Binding::Uniform { binding, .. }
            | Binding::Texture { binding, .. }
            | Binding::Sampler { binding }
            | Binding::ExactSampler { binding } => binding,
        }
    }
}

/// Everything one draw needs. `bind_groups[g]` are the bindings of `@group(g)`.
///
/// The pipeline: triangle list, counter-clockwise front faces, back faces culled when
/// `cull_back`, depth test `Less` with writes into a `Depth32Float` buffer cleared to 1,
/// no blending, colour cleared to `clear`.
pub struct DrawSpec<'a> {
    /// The validated module itself (drawn through `ShaderSource::Naga`).
    pub module: &'a naga::Module,
    /// Vertex entry point name.
    pub vertex_entry: &'a str,
    /// Fragment entry point name.
    pub fragment_entry: &'a str,
    /// The vertex attributes the module reads.
    pub vertex_attributes: &'a [wgpu::VertexAttribute],
    /// Bytes per vertex.
    pub vertex_stride: u64,
    /// Interleaved vertex data, `vertex_stride` bytes per vertex.
    pub vertices: &'a [u8],
    /// Triangle list indices.
    pub indices: &'a [u32],
    /// `bind_groups[g]` are the bindings of `@group(g)`.
    pub bind_groups: Vec<Vec<Binding>>,
    /// The colour target's format.
    pub format: TargetFormat,
    /// Target width in pixels.
    pub width: u32,
    /// Target height in pixels.
    pub height: u32,
    /// Colour the target is cleared to.
    pub clear: [f64; 4],
    /// Whether back faces are culled.
    pub cull_back: bool,
    /// Largest anisotropy of the sampler (1: none; at most 16, and 1 where the adapter lacks
    /// anisotropic filtering). Anisotropy takes more than one tap even at level 0, so exact
    /// (reference and measurement) draws use 1.
    pub max_anisotropy: u16,
}

/// Draws `spec` once and reads the colour target back.
///
/// wgpu validation, internal and out-of-memory errors come back as [`RenderError::Wgpu`]
/// instead of reaching wgpu's uncaptured-error handler (which panics).
pub fn render(gpu: &Gpu, spec: &DrawSpec) -> Result<Frame, RenderError> {
    let (prepared, commands, readback) = gpu.capture(|| {
        let prepared = prepare(gpu, spec)?;
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("relief draw"),
        });
        prepared.encode_pass(&mut encoder, spec.clear, None);
        let readback = prepared.targets.encode_readback(gpu, &mut encoder);
        Ok((prepared, encoder.finish(), readback))
    })?;
    gpu.capture(|| {
        gpu.queue.submit([commands]);
        prepared.targets.finish_readback(gpu, &readback)
    })
}

/// Draws several specs into one colour target and one shared depth buffer, in order, and reads
/// the colour back: a whole scene, one spec per object, each with its own module.
///
/// Every spec must have the same format and size. The first pass clears colour (to the first
/// spec's `clear`) and depth; later passes load both, so depth testing works across objects.
pub fn render_all(gpu: &Gpu, specs: &[DrawSpec]) -> Result<Frame, RenderError> {
    let first = specs
        .first()
        .ok_or_else(|| RenderError::InvalidSpec("render_all needs at least one draw".into()))?;
    if let Some((i, spec)) = specs
        .iter()
        .enumerate()
        .find(|(_, s)| (s.format, s.width, s.height) != (first.format, first.width, first.height))
    {
        return Err(RenderError::InvalidSpec(format!(
            "draw {i} renders into {:?} {}x{}, draw 0 into {:?} {}x{}: one target holds them all",
            spec.format, spec.width, spec.height, first.format, first.width, first.height
        )));
    }
    let (targets, commands, readback) = gpu.capture(|| {
        let first_prepared = prepare(gpu, first)?;
        let rest = specs[1..]
            .iter()
            .map(|spec| prepare_pass(gpu, spec))
            .collect::<Result<Vec<_>, _>>()?;
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("relief draws"),
        });
        first_prepared.encode_pass(&mut encoder, first.clear, None);
        for pass in &rest {
            pass.record(&mut encoder, &first_prepared.targets, None, None);
        }
        let readback = first_prepared.targets.encode_readback(gpu, &mut encoder);
        Ok((first_prepared.targets, encoder.finish(), readback))
    })?;
    gpu.capture(|| {
        gpu.queue.submit([commands]);
        targets.finish_readback(gpu, &readback)
    })
}

/// The GPU objects of a [`DrawSpec`], ready to record passes with.
pub(crate) struct Prepared {
    pass: PreparedPass,
    pub targets: Targets,
}

/// A spec's pipeline and buffers, without targets: several draw into one target.
pub(crate) struct PreparedPass {
    pipeline: wgpu::RenderPipeline,
    bind_groups: Vec<wgpu::BindGroup>,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

impl Prepared {
    /// Records the render pass: clear colour and depth, draw every index.
    pub(crate) fn encode_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        clear: [f64; 4],
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        self.pass.record(encoder, &self.targets, Some(clear), timestamp_writes);
    }
}

impl PreparedPass {
    /// Records one pass into `targets`: clears colour to `clear` and depth to 1 when `clear` is
    /// given, otherwise loads both (a later object of a scene).
    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        clear: Option<[f64; 4]>,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let (color_load, depth_load) = match clear {
            Some([r, g, b, a]) => (
                wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                wgpu::LoadOp::Clear(1.0),
            ),
            None => (wgpu::LoadOp::Load, wgpu::LoadOp::Load),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("relief pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: color_load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: depth_load,
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        for (group, bind_group) in self.bind_groups.iter().enumerate() {
            pass.set_bind_group(group as u32, bind_group, &[]);
        }
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

/// Builds the pipeline and resources of `spec`. Call inside [`Gpu::capture`]: wgpu reports
/// most mistakes as errors on the device, not as return values.
pub(crate) fn prepare(gpu: &Gpu, spec: &DrawSpec) -> Result<Prepared, RenderError> {
    let pass = prepare_pass(gpu, spec)?;
    Ok(Prepared {
        pass,
        targets: Targets::new(gpu, spec.format, spec.width, spec.height),
    })
}

/// [`prepare`] without the targets.
fn prepare_pass(gpu: &Gpu, spec: &DrawSpec) -> Result<PreparedPass, RenderError> {
    check_spec(spec)?;
    if spec.format == TargetFormat::Rgba32Float && !gpu.float32_target {
        return Err(RenderError::UnsupportedTarget {
            format: spec.format,
            adapter: gpu.adapter_info.name.clone(),
        });
    }
    let device = &gpu.device;
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("relief module"),
        source: wgpu::ShaderSource::Naga(Cow::Owned(spec.module.clone())),
    });

    let linear_sampler = |anisotropy: u16| {
        device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("relief linear repeat sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: if gpu.anisotropic { anisotropy.clamp(1, 16) } else { 1 },
            ..Default::default()
        })
    };
    let sampler = linear_sampler(spec.max_anisotropy);
    let exact = linear_sampler(1);
    let samplers = (&sampler, &exact);

    let mut layouts = Vec::new();
    let mut bind_groups = Vec::new();
    for (group, bindings) in spec.bind_groups.iter().enumerate() {
        let (layout, bind_group) = build_group(gpu, group, bindings, samplers)?;
        layouts.push(layout);
        bind_groups.push(bind_group);
    }
    let layout_refs: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(Some).collect();
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("relief pipeline layout"),
        bind_group_layouts: &layout_refs,
        immediate_size: 0,
    });

    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("relief pipeline"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some(spec.vertex_entry),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: spec.vertex_stride,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: spec.vertex_attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: spec.cull_back.then_some(wgpu::Face::Back),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some(spec.fragment_entry),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: spec.format.wgpu(),
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });

    let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("relief vertices"),
        contents: spec.vertices,
        usage: wgpu::BufferUsages::VERTEX,
    });
    let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("relief indices"),
        contents: bytemuck::cast_slice(spec.indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    Ok(PreparedPass {
        pipeline,
        bind_groups,
        vertices,
        indices,
        index_count: spec.indices.len() as u32,
    })
}

fn check_spec(spec: &DrawSpec) -> Result<(), RenderError> {
    let invalid = |message: String| Err(RenderError::InvalidSpec(message));
    if spec.width == 0 || spec.height == 0 {
        return invalid(format!("target size {}x{} is empty", spec.width, spec.height));
    }
    if spec.vertex_stride == 0 || spec.vertices.is_empty() {
        return invalid("no vertices (or a zero vertex stride)".into());
    }
    if !(spec.vertices.len() as u64).is_multiple_of(spec.vertex_stride) {
        return invalid(format!(
            "{} vertex bytes is not a whole number of {}-byte vertices",
            spec.vertices.len(),
            spec.vertex_stride
        ));
    }
    let vertex_count = spec.vertices.len() as u64 / spec.vertex_stride;
    if spec.indices.is_empty() || !spec.indices.len().is_multiple_of(3) {
        return invalid(format!("{} indices do not make a triangle list", spec.indices.len()));
    }
    if let Some(&index) = spec.indices.iter().find(|&&i| u64::from(i) >= vertex_count) {
        return invalid(format!("index {index} is past the {vertex_count} vertices"));
    }
    Ok(())
}

fn build_group(
    gpu: &Gpu,
    group: usize,
    bindings: &[Binding],
    (sampler, exact): (&wgpu::Sampler, &wgpu::Sampler),
) -> Result<(wgpu::BindGroupLayout, wgpu::BindGroup), RenderError> {
    let device = &gpu.device;
    let visibility = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    let mut layout_entries = Vec::new();
    let mut buffers = Vec::new();
    let mut views = Vec::new();
    for binding in bindings {
        let ty = match binding {
            Binding::Uniform { bytes, .. } => {
                let mut contents = bytes.clone();
                contents.resize(bytes.len().div_ceil(16).max(1) * 16, 0);
                buffers.push(device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("relief uniform"),
                    contents: &contents,
                    usage: wgpu::BufferUsages::UNIFORM,
                }));
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                }
            }
            Binding::Texture { image, cube, .. } => {
                views.push(upload_texture(gpu, image, *cube)?.1);
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: if *cube {
                        wgpu::TextureViewDimension::Cube
                    } else {
                        wgpu::TextureViewDimension::D2
                    },
                    multisampled: false,
                }
            }
            Binding::Sampler { .. } | Binding::ExactSampler { .. } => {
                wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)
            }
        };
        layout_entries.push(wgpu::BindGroupLayoutEntry {
            binding: binding.index(),
            visibility,
            ty,
            count: None,
        });
    }
    let label = format!("relief group {group}");
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(&label),
        entries: &layout_entries,
    });
    let (mut buffers, mut views) = (buffers.iter(), views.iter());
    let entries: Vec<wgpu::BindGroupEntry> = bindings
        .iter()
        .map(|binding| wgpu::BindGroupEntry {
            binding: binding.index(),
            resource: match binding {
                Binding::Uniform { .. } => buffers.next().expect("one buffer per uniform").as_entire_binding(),
                Binding::Texture { .. } => {
                    wgpu::BindingResource::TextureView(views.next().expect("one view per texture"))
                }
                Binding::Sampler { .. } => wgpu::BindingResource::Sampler(sampler),
                Binding::ExactSampler { .. } => wgpu::BindingResource::Sampler(exact),
            },
        })
        .collect();
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(&label),
        layout: &layout,
        entries: &entries,
    });
    Ok((layout, bind_group))
}
