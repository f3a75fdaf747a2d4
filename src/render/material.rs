//! Drawing a compiled material: its textures, uniforms and vertex buffer from a [`Compiled`]
//! module's reflected layout, so nothing here repeats what the shader declares.

use glam::{Mat4, Vec3, Vec4};

use crate::Compiled;
use crate::material::TextureSource;
use crate::surface::mesh::Mesh;
use crate::surface::procedural;
use crate::surface::tangent::ensure_tangents;
use crate::surface::texture::{Texture, load_png};

use super::draw::{
    Binding, DrawSpec, VERTEX_ATTRIBUTES, VERTEX_ATTRIBUTES_WITH_CURVATURE, VERTEX_ATTRIBUTES_WITH_TANGENT,
};
use super::target::{Frame, TargetFormat};
use super::texture::GpuImage;
use super::{Gpu, RenderError};

/// A right-handed camera looking from `eye` at `target` (Y up), with wgpu's 0..1 depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: Vec3,
    /// The point it looks at.
    pub target: Vec3,
    /// Which way is up on screen.
    pub up: Vec3,
    /// Perspective or orthographic.
    pub projection: Projection,
}

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Vertical field of view in degrees.
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_deg: f32,
    },
    /// Height of the view volume in world units: every pixel sees the surface at one angle,
    /// which is what accuracy measurements want.
    Orthographic {
        /// Height.
        height: f32,
    },
    /// A view volume of its own width and height, whatever the frame's aspect (non-square pixels).
    OrthographicBox {
        /// Width, world units.
        width: f32,
        /// Height, world units.
        height: f32,
    },
}

impl Camera {
    /// A camera at `distance` from the origin, tilted `view_deg` from the +Z axis toward +Y:
    /// 0 looks straight at the built-in quad, 90 is edge-on.
    pub fn tilted(view_deg: f32, distance: f32, projection: Projection) -> Camera {
        let angle = view_deg.to_radians();
        Camera {
            eye: Vec3::new(0.0, angle.sin(), angle.cos()) * distance,
            target: Vec3::ZERO,
            up: if view_deg.abs() > 89.9 { Vec3::NEG_Z } else { Vec3::Y },
            projection,
        }
    }

    /// [`Camera::tilted`], then turned `azimuth_deg` about +Z (the quad's normal), so the view
    /// leans toward `(-sin a, cos a, 0)`: the same view angle from another direction.
    pub fn tilted_azimuth(view_deg: f32, azimuth_deg: f32, distance: f32, projection: Projection) -> Camera {
        let base = Camera::tilted(view_deg, distance, projection);
        let turn = glam::Quat::from_rotation_z(azimuth_deg.to_radians());
        Camera {
            eye: turn * base.eye,
            target: Vec3::ZERO,
            up: turn * base.up,
            projection,
        }
    }

    /// Right-handed view, WebGPU clip space (z in [0, 1], y up: glam's `directx` convention).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        use glam::camera::rh::proj::directx;
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up);
        let distance = (self.eye - self.target).length();
        let near = (distance * 0.01).max(1e-3);
        let far = distance * 10.0 + 10.0;
        let projection = match self.projection {
            Projection::Perspective { fov_y_deg } => directx::perspective(fov_y_deg.to_radians(), aspect, near, far),
            Projection::Orthographic { height } => {
                let (h, w) = (height * 0.5, height * 0.5 * aspect);
                directx::orthographic(-w, w, -h, h, near, far)
            }
            Projection::OrthographicBox { width, height } => {
                let (h, w) = (height * 0.5, width * 0.5);
                directx::orthographic(-w, w, -h, h, near, far)
            }
        };
        projection * view
    }
}

/// A light as the shader sees it (ARCHITECTURE.md, "Bind groups").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// w = 0: directional, xyz toward the light; w = 1: a point light at xyz.
    pub position: Vec4,
    /// Radiance, linear RGB.
    pub color: Vec3,
}

impl Light {
    /// A directional light shining from `toward_light` (normalised here).
    pub fn directional(toward_light: Vec3, color: Vec3) -> Light {
        Light {
            position: toward_light.normalize_or_zero().extend(0.0),
            color,
        }
    }
    /// A point light at `at`.
    pub fn point(at: Vec3, color: Vec3) -> Light {
        Light {
            position: at.extend(1.0),
            color,
        }
    }
}

/// How material textures are filtered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// One level, bilinear: what the CPU reference ([`super::reference`]), the ground truth and
    /// the measurements assume, so it is what they render with.
    Level0,
    /// Full mip chains ([`Texture::mip_chain`]: box filter in linear light for sRGB colour,
    /// linear for data, renormalised for normal maps), read trilinearly through the
    /// derivatives the templates pass to `textureSampleGrad`, and anisotropically up to
    /// `max_anisotropy` taps where the adapter can ([`max_anisotropy`]). Height reads stay on
    /// level 0 with no anisotropy (textures.wgsl `height_at`, through their own sampler where
    /// shading reads share the module), so the searches see the surface the truth assumes.
    Mipmapped {
        /// 1 to 16.
        max_anisotropy: u16,
    },
}

impl Sampling {
    /// What pictures are made with: mip chains and 16x anisotropy.
    pub const DISPLAY: Sampling = Sampling::Mipmapped { max_anisotropy: 16 };

    /// The sampler's anisotropy clamp.
    pub const fn max_anisotropy(self) -> u16 {
        match self {
            Sampling::Level0 => 1,
            Sampling::Mipmapped { max_anisotropy } => max_anisotropy,
        }
    }
}

/// What to draw into: the camera, the lights and the target.
#[derive(Clone, Debug)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// The lights, in the order the module's light array takes them.
    pub lights: Vec<Light>,
    /// Target width in pixels.
    pub width: u32,
    /// Target height in pixels.
    pub height: u32,
    /// The colour target's format.
    pub format: TargetFormat,
    /// Colour the target is cleared to.
    pub clear: [f64; 4],
    /// A cube map (6 faces, +X -X +Y -Y +Z -Z), bound where the module has reflections.
    pub environment: Option<GpuImage>,
    /// How material textures are filtered.
    pub sampling: Sampling,
}

impl View {
    /// A view with a black clear colour, no environment and exact [`Sampling::Level0`]
    /// filtering (pictures for people set [`Sampling::DISPLAY`] and an sRGB target).
    pub fn new(camera: Camera, lights: Vec<Light>, width: u32, height: u32, format: TargetFormat) -> View {
        View {
            camera,
            lights,
            width,
            height,
            format,
            clear: [0.0, 0.0, 0.0, 1.0],
            environment: None,
            sampling: Sampling::Level0,
        }
    }
}

/// Loads or generates the image of each of a module's texture slots, in binding order, and
/// builds its derived slots (acceleration data) from them.
pub fn load_textures(compiled: &Compiled) -> Result<Vec<Texture>, RenderError> {
    let mut textures = load_slot_textures(&compiled.plan.textures, &compiled.base_dir)?;
    derive_slot_textures(&compiled.plan.key, &mut textures)?;
    Ok(textures)
}

/// Replaces the image of each derived slot of `key` (loaded as its source image by
/// [`load_slot_textures`]) with the acceleration data built from the height channel the key
/// reads: the max-pyramid atlas or the cone map (`surface::accel`).
pub fn derive_slot_textures(key: &crate::plan::Key, textures: &mut [Texture]) -> Result<(), RenderError> {
    use crate::plan::{DerivedKind, HeightRead, SlotKind};
    for (slot, kind) in key.slots.iter().enumerate() {
        let SlotKind::Derived { kind, from } = *kind else {
            continue;
        };
        let Some(HeightRead::Texture { channel, depth, .. }) = key.height else {
            return Err(RenderError::InvalidSpec(format!(
                "slot {slot} derives from heights, but {key} reads no height texture"
            )));
        };
        let field = height_field(&textures[from], channel, depth)?;
        let pyramid = crate::surface::MaxPyramid::build(&field);
        textures[slot] = match kind {
            DerivedKind::MaxPyramid => pyramid.atlas(),
            DerivedKind::ConeMap => crate::surface::ConeMap::build_relaxed(&field, &pyramid).texture(),
        };
    }
    Ok(())
}

/// The normalised heights a shader reads from `texture`: channel `channel` of the expanded RGBA
/// texel (textures.wgsl `height_at`), `1 - d` for a depth map. A deeper-than-8-bit image is
/// read as the half floats `gpu_image` uploads it as, not as k / 65535.
pub fn height_field(
    texture: &Texture,
    channel: crate::material::Channel,
    depth: bool,
) -> Result<crate::surface::Heightfield, RenderError> {
    let deep = texture.bits > 8;
    let width = texture.width;
    crate::surface::Heightfield::from_fn(width, texture.height, |x, y| {
        let sample = texture.texels[(y * width + x) as usize][channel.index()];
        let sample = if deep {
            super::texture::f16_to_f32(super::texture::f32_to_f16(sample))
        } else {
            sample
        };
        if depth { 1.0 - sample } else { sample }
    })
    .map_err(|e| RenderError::InvalidSpec(e.to_string()))
}

/// Loads (a file, relative to `base_dir`) or generates (a procedural pattern) one image.
pub(crate) fn load_source(source: &TextureSource, base_dir: &std::path::Path) -> Result<Texture, RenderError> {
    match source {
        TextureSource::Procedural(p) => Ok(procedural::generate(
            p.pattern,
            p.output,
            p.size.unwrap_or(procedural::DEFAULT_SIZE),
        )),
        TextureSource::File(file) => {
            load_png(&base_dir.join(file)).map_err(|e| RenderError::InvalidSpec(e.to_string()))
        }
    }
}

/// Loads or generates the image of each slot; files are relative to `base_dir`. A derived slot
/// gets its source image: [`derive_slot_textures`] builds it.
pub fn load_slot_textures(
    slots: &[crate::plan::TextureSlot],
    base_dir: &std::path::Path,
) -> Result<Vec<Texture>, RenderError> {
    slots.iter().map(|slot| load_source(&slot.source, base_dir)).collect()
}

/// A texture as the GPU takes it: 8-bit images stay exact unorm, 16-bit ones go to half floats.
pub(crate) fn gpu_image(texture: &Texture) -> GpuImage {
    if texture.bits <= 8 {
        GpuImage::rgba8(texture.width, texture.height, texture.to_rgba8())
    } else {
        GpuImage::rgba_f32(texture.width, texture.height, &texture.texels)
    }
}

/// The image of one material slot as the GPU takes it: `gpu_image`, uploaded in an sRGB
/// format when the slot's colour space is sRGB, with its mip chain under
/// [`Sampling::Mipmapped`] (not for derived slots, read texel by texel, nor for slots read only
/// for heights, which are read at level 0).
pub fn slot_image(
    texture: &Texture,
    slot: &crate::plan::TextureSlot,
    key: &crate::plan::Key,
    sampling: Sampling,
) -> GpuImage {
    use crate::material::{ColorSpace, NormalFormat};
    use crate::plan::{NormalSource, SlotKind, TextureRole};
    use crate::surface::texture::MipFilter;
    let srgb = slot.color_space == ColorSpace::Srgb;
    // No sRGB format holds more than 8 bits: deeper sRGB colour is decoded here, to half floats.
    let decoded;
    let texture = if srgb && texture.bits > 8 {
        let mut linear = texture.clone();
        linear
            .texels
            .iter_mut()
            .for_each(|t| *t = crate::surface::color::decode_texel(*t));
        decoded = linear;
        &decoded
    } else {
        texture
    };
    let mut image = gpu_image(texture);
    image.srgb = srgb && texture.bits <= 8;
    let heights_only = slot.roles == [TextureRole::Height];
    if sampling == Sampling::Level0 || slot.kind != SlotKind::Image || heights_only {
        return image;
    }
    let filter = match key.normal {
        NormalSource::Map { format, .. } if slot.roles.contains(&TextureRole::Normal) => MipFilter::NormalMap {
            rg: format == NormalFormat::Rg,
        },
        _ if image.srgb => MipFilter::Srgb,
        _ => MipFilter::Linear,
    };
    image.mips = texture
        .mip_chain(filter)
        .iter()
        .map(|level| gpu_image(level).texels)
        .collect();
    image
}

/// Interleaved vertices (ARCHITECTURE.md, "Vertex layout"); tangents are generated (Lengyel)
/// when the module reads them and the mesh has none.
pub fn vertex_bytes(mesh: &Mesh, with_tangent: bool) -> Result<(Vec<u8>, Vec<u32>), RenderError> {
    let mesh = if with_tangent && mesh.tangents.is_none() {
        ensure_tangents(mesh.clone(), None)
            .map_err(|e| RenderError::InvalidSpec(e.to_string()))?
            .mesh
    } else {
        mesh.clone()
    };
    let mut floats = Vec::with_capacity(mesh.positions.len() * 12);
    for i in 0..mesh.positions.len() {
        floats.extend_from_slice(&mesh.positions[i].to_array());
        floats.extend_from_slice(&mesh.normals[i].to_array());
        floats.extend_from_slice(&mesh.uvs[i].to_array());
        let tangent = mesh.tangents.as_ref().map_or(Vec4::new(1.0, 0.0, 0.0, 1.0), |t| t[i]);
        floats.extend_from_slice(&tangent.to_array());
    }
    Ok((bytemuck::cast_slice(&floats).to_vec(), mesh.indices.clone()))
}

/// [`vertex_bytes`] with tangents and, after each tangent, the vertex's curvature `(a, b)`
/// (location 4; stride [`crate::emit::VERTEX_STRIDE_WITH_CURVATURE`]): `curvatures`
/// per vertex, or fitted from the mesh ([`crate::surface::curvature::fit_curvature`]). Tangents
/// are generated first where the mesh has none (which may split vertices at mirrored uvs), so
/// the fit and the given curvatures are per vertex of the mesh that is drawn.
pub fn vertex_bytes_with_curvature(
    mesh: &Mesh,
    curvatures: Option<&[glam::Vec2]>,
) -> Result<(Vec<u8>, Vec<u32>), RenderError> {
    let mesh = &if mesh.tangents.is_none() {
        ensure_tangents(mesh.clone(), None)
            .map_err(|e| RenderError::InvalidSpec(e.to_string()))?
            .mesh
    } else {
        mesh.clone()
    };
    let fitted;
    let curvatures = match curvatures {
        Some(c) if c.len() == mesh.positions.len() => c,
        Some(c) => {
            return Err(RenderError::InvalidSpec(format!(
                "{} curvatures for {} vertices",
                c.len(),
                mesh.positions.len()
            )));
        }
        None => {
            fitted = crate::surface::curvature::fit_curvature(mesh);
            &fitted
        }
    };
    let (bytes, indices) = vertex_bytes(mesh, true)?;
    let floats: &[f32] = bytemuck::cast_slice(&bytes);
    let mut out = Vec::with_capacity(mesh.positions.len() * 14);
    for (vertex, c) in floats.chunks_exact(12).zip(curvatures) {
        out.extend_from_slice(vertex);
        out.extend_from_slice(&c.to_array());
    }
    Ok((bytemuck::cast_slice(&out).to_vec(), indices))
}

/// The `Frame` uniform of a module for a view, filled through the reflected field offsets.
pub(crate) fn frame_bytes(compiled: &Compiled, view: &View) -> Result<Vec<u8>, RenderError> {
    let block = compiled
        .layout
        .uniforms
        .iter()
        .find(|u| u.variable == "frame")
        .ok_or_else(|| RenderError::InvalidSpec("module has no frame uniform".into()))?;
    let mut bytes = vec![0u8; block.size as usize];
    let invalid = RenderError::InvalidSpec;
    let aspect = view.width as f32 / view.height.max(1) as f32;
    block
        .write(&mut bytes, "view_proj", &view.camera.view_proj(aspect).to_cols_array())
        .map_err(invalid)?;
    if block.field("camera_position").is_some() {
        block
            .write(&mut bytes, "camera_position", &view.camera.eye.extend(1.0).to_array())
            .map_err(invalid)?;
    }
    let lights = compiled.plan.key.lights as usize;
    if lights > 0 && view.lights.len() < lights {
        return Err(RenderError::InvalidSpec(format!(
            "the module is compiled for {lights} lights; the view has {}",
            view.lights.len()
        )));
    }
    for (i, light) in view.lights.iter().take(lights).enumerate() {
        let prefix = if lights == 1 {
            "light".to_string()
        } else {
            format!("lights[{i}]")
        };
        block
            .write(&mut bytes, &format!("{prefix}.position"), &light.position.to_array())
            .map_err(invalid)?;
        block
            .write(
                &mut bytes,
                &format!("{prefix}.color"),
                &light.color.extend(1.0).to_array(),
            )
            .map_err(invalid)?;
    }
    Ok(bytes)
}

/// The `Object` uniform: the model matrix and its inverse transpose.
pub(crate) fn object_bytes(model: Mat4) -> Vec<u8> {
    let normal_matrix = model.inverse().transpose();
    let mut floats = model.to_cols_array().to_vec();
    floats.extend_from_slice(&normal_matrix.to_cols_array());
    bytemuck::cast_slice(&floats).to_vec()
}

/// Everything needed to draw one object with one compiled material, ready for [`super::render`]
/// or [`super::time_draws`].
pub struct PreparedDraw {
    /// The interleaved vertex buffer.
    pub vertices: Vec<u8>,
    /// Triangle list indices.
    pub indices: Vec<u32>,
    /// `bind_groups[g]` are the bindings of `@group(g)`.
    pub bind_groups: Vec<Vec<Binding>>,
    /// Whether the vertices carry tangents (the module reads them).
    pub with_tangent: bool,
    /// Whether the vertices carry curvatures after the tangents (curved silhouettes).
    pub with_curvature: bool,
}

impl PreparedDraw {
    /// `material_params` overrides the material's own runtime values (a scene's per-object
    /// values); `None` uses [`Compiled::material_params_bytes`].
    pub fn new(
        compiled: &Compiled,
        textures: &[Texture],
        mesh: &Mesh,
        model: Mat4,
        view: &View,
        material_params: Option<Vec<u8>>,
    ) -> Result<PreparedDraw, RenderError> {
        let with_tangent = compiled.layout.vertex_attributes.iter().any(|a| a.location == 3);
        let with_curvature = compiled.layout.vertex_attributes.iter().any(|a| a.location == 4);
        let (vertices, indices) = if with_curvature {
            vertex_bytes_with_curvature(mesh, None)?
        } else {
            vertex_bytes(mesh, with_tangent)?
        };
        let mut frame_group = vec![Binding::Uniform {
            binding: 0,
            bytes: frame_bytes(compiled, view)?,
        }];
        if compiled.plan.key.reflections {
            let environment = view.environment.clone().ok_or_else(|| {
                RenderError::InvalidSpec("the module reflects an environment; the view has none".into())
            })?;
            frame_group.push(Binding::Texture {
                binding: 1,
                image: environment,
                cube: true,
            });
            frame_group.push(Binding::Sampler { binding: 2 });
        }
        let mut material_group = Vec::new();
        if compiled.material_block().is_some() {
            material_group.push(Binding::Uniform {
                binding: 0,
                bytes: material_params.unwrap_or_else(|| compiled.material_params_bytes()),
            });
        }
        if !compiled.plan.textures.is_empty() {
            material_group.push(Binding::Sampler { binding: 1 });
        }
        // The heights' own sampler, where the module declares one (compose: `HEIGHT_SAMPLER`).
        if let Some(height_sampler) = compiled
            .layout
            .samplers
            .iter()
            .find(|s| s.variable == "s_height" && s.group == 2)
        {
            material_group.push(Binding::ExactSampler {
                binding: height_sampler.binding,
            });
        }
        if textures.len() != compiled.plan.textures.len() {
            return Err(RenderError::InvalidSpec(format!(
                "{} textures given for {} slots",
                textures.len(),
                compiled.plan.textures.len()
            )));
        }
        for (slot, texture) in compiled.plan.textures.iter().zip(textures) {
            material_group.push(Binding::Texture {
                binding: slot.binding,
                image: slot_image(texture, slot, &compiled.plan.key, view.sampling),
                cube: false,
            });
        }
        Ok(PreparedDraw {
            vertices,
            indices,
            bind_groups: vec![
                frame_group,
                vec![Binding::Uniform {
                    binding: 0,
                    bytes: object_bytes(model),
                }],
                material_group,
            ],
            with_tangent,
            with_curvature,
        })
    }

    /// The draw as a [`DrawSpec`] of `compiled`'s module into `view`'s target.
    pub fn spec<'a>(&'a self, compiled: &'a Compiled, view: &View) -> DrawSpec<'a> {
        DrawSpec {
            module: &compiled.module,
            vertex_entry: &compiled.layout.vertex_entry,
            fragment_entry: &compiled.layout.fragment_entry,
            vertex_attributes: if self.with_curvature {
                &VERTEX_ATTRIBUTES_WITH_CURVATURE
            } else if self.with_tangent {
                &VERTEX_ATTRIBUTES_WITH_TANGENT
            } else {
                &VERTEX_ATTRIBUTES
            },
            vertex_stride: compiled.layout.vertex_stride,
            vertices: &self.vertices,
            indices: &self.indices,
            bind_groups: self.bind_groups.clone(),
            format: view.format,
            width: view.width,
            height: view.height,
            clear: view.clear,
            cull_back: true,
            max_anisotropy: max_anisotropy(&compiled.plan.key, view.sampling),
        }
    }
}

/// The anisotropy of the material sampler `s_material` in a draw of `key`: the view's, but 1
/// when heights are read through it, which is when the module reads heights from a texture and
/// does not give them `s_height`, a sampler of their own with no anisotropy (compose
/// `HEIGHT_SAMPLER`: where shading reads of other images share the module). lavapipe applies a sampler's anisotropy even at an explicit
/// level: through an anisotropic sampler the uv view of `materials/debug_uv_occlusion.ron`
/// moved by up to 19/255 at 60 degrees. So searches keep exact level-0 heights, and their
/// colour and normal reads filter anisotropically.
pub fn max_anisotropy(key: &crate::plan::Key, sampling: Sampling) -> u16 {
    let heights_through_material_sampler = matches!(
        key.height,
        Some(crate::plan::HeightRead::Texture { .. } | crate::plan::HeightRead::Graph)
    ) && !crate::compose::flags(key)
        .contains(&crate::compose::Feature::HeightSampler);
    if heights_through_material_sampler {
        1
    } else {
        sampling.max_anisotropy()
    }
}

/// Draws one mesh with one compiled material and reads the pixels back.
pub fn render_material(
    gpu: &Gpu,
    compiled: &Compiled,
    mesh: &Mesh,
    model: Mat4,
    view: &View,
) -> Result<Frame, RenderError> {
    let textures = load_textures(compiled)?;
    let draw = PreparedDraw::new(compiled, &textures, mesh, model, view, None)?;
    super::render(gpu, &draw.spec(compiled, view))
}
