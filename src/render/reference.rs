//! CPU reference shading: what `fs_main` (templates/*.wgsl) computes, per pixel, in Rust (glam, f32).
//!
//! The reference draws the built-in quad (XY plane facing +Z, ARCHITECTURE.md "Conventions")
//! under any model matrix. Each pixel-centre ray is unprojected through the inverse of the same
//! [`Camera::view_proj`](super::Camera::view_proj) the GPU uses and intersected with the quad's
//! plane analytically. On a plane every vertex output of `vs_main` (uv, world position, normal,
//! tangent, and the tangent-space view and light vectors) is an affine function of the position,
//! so perspective-correct interpolation reproduces it exactly: the reference needs no rasterizer.
//! Textures are read with [`Texture::sample_bilinear`], which is a GPU linear/repeat sampler at
//! level 0: the reference is the GPU drawn with [`Sampling::Level0`](super::Sampling) (one
//! level, no anisotropy), where `textureSampleGrad` reads level 0. Colour management is the
//! GPU's: sRGB slots are decoded to linear light texel by texel before filtering (as sRGB
//! formats are), lighting is linear, and an sRGB target's encode is applied last
//! (`surface::color`).
//!
//! The environment of reflections is read from the same cube map the GPU gets
//! ([`View::environment`], half floats), with seamless bilinear filtering as Vulkan does it
//! ([`sample_cube`]).
//!
//! Every branch below names the template it mirrors; change both together.

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4, Vec4Swizzles};

use crate::material::{DebugOutput, GreenAxis, LightingModel, NormalFormat, NormalSpace, Silhouette};
use crate::plan::{HeightRead, NormalSource, ParamValue, Plan, Space, TextureRole};
use crate::surface::texture::Texture;
use crate::surface::{color, normal_map};
use crate::technique::cpu::{self, Field};
use crate::technique::{self, Stage};

use super::material::{Light, View};
use super::target::Frame;
use super::texture::{GpuImage, Texels, f16_to_f32};

/// A shaded frame and which of its pixels the quad covers (uncovered pixels hold `view.clear`).
#[derive(Clone, Debug)]
pub struct ReferenceFrame {
    /// The shaded pixels.
    pub frame: Frame,
    /// Per pixel, whether the quad covers it.
    pub covered: Vec<bool>,
}

/// The interpolated vertex outputs at one point of the quad (what `VertexOutput` carries, plus
/// the vertex-stage frame that tangent-space lighting bakes into `view_ts` and `light_ts_*`).
#[derive(Clone, Copy, Debug)]
pub struct Fragment {
    /// The interpolated texture coordinate.
    pub uv: Vec2,
    /// The world position.
    pub world_position: Vec3,
    /// `safe_normalize(normal_matrix * n)` (vertex.wgsl).
    pub world_normal: Vec3,
    /// `safe_normalize(model * t.xyz)`, with w the handedness.
    pub world_tangent: Vec4,
    /// `dpdx(uv)`: lavapipe's fine derivative, the uv difference across the pixel's row of its
    /// 2x2 quad (right pixel minus left), from the plane's uv at those pixel centres.
    pub uv_dx: Vec2,
    /// `dpdy(uv)`: the difference down the pixel's column of its quad (lower minus upper).
    pub uv_dy: Vec2,
}

/// Renders the built-in quad (model matrix `model`) with `plan`'s shader on the CPU.
/// `textures` are the plan's slots in binding order (as [`super::material::load_textures`]
/// returns them); `params` are the `MaterialParams` values (`None`: the plan's own).
pub fn render_quad(
    plan: &Plan,
    textures: &[Texture],
    model: Mat4,
    view: &View,
    params: Option<&[(&str, f32)]>,
) -> ReferenceFrame {
    render_quad_with_curvature(plan, textures, model, view, params, Vec2::ZERO)
}

/// [`render_quad`] where every vertex carries the curvature `(a, b)` of curved silhouettes (the
/// fit of the flat quad is zero; a constant one shades the quad as a patch of a curved surface).
pub fn render_quad_with_curvature(
    plan: &Plan,
    textures: &[Texture],
    model: Mat4,
    view: &View,
    params: Option<&[(&str, f32)]>,
    curvature: Vec2,
) -> ReferenceFrame {
    // sRGB slots: what the shader samples is the decoded texel (deep images are decoded
    // before upload, 8-bit ones by the sRGB format: the same values).
    let decoded: Vec<Texture> = plan
        .textures
        .iter()
        .zip(textures)
        .map(|(slot, texture)| {
            let mut texture = texture.clone();
            if slot.color_space == crate::material::ColorSpace::Srgb {
                texture.texels.iter_mut().for_each(|t| *t = color::decode_texel(*t));
            }
            texture
        })
        .collect();
    let encode = view.format == super::TargetFormat::Rgba8Srgb;
    let mut shader = Shader::new(plan, &decoded, model, view, params);
    shader.curvature = curvature;
    let aspect = view.width as f32 / view.height.max(1) as f32;
    let inverse = view.camera.view_proj(aspect).inverse();
    let model_inverse = model.inverse();
    let clear = view.clear.map(|c| c as f32);
    let mut pixels = Vec::with_capacity((view.width * view.height) as usize);
    let mut covered = Vec::with_capacity(pixels.capacity());
    // The ray through pixel centre (x, y) in the quad's own coordinates, where the quad is
    // z = 0, |x|, |y| <= 1.
    let ray = |x: u32, y: u32| {
        // Pixel centres in NDC; framebuffer row 0 is at NDC y = +1.
        let ndc_x = (x as f32 + 0.5) / view.width as f32 * 2.0 - 1.0;
        let ndc_y = 1.0 - (y as f32 + 0.5) / view.height as f32 * 2.0;
        let near = inverse.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inverse.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        (
            model_inverse.transform_point3(near),
            model_inverse.transform_point3(far),
        )
    };
    // The interpolated uv at a pixel centre, on or off the quad (helper lanes extrapolate it
    // along the plane, as this does).
    let plane_uv = |x: u32, y: u32| {
        let (a, b) = ray(x, y);
        let p = a + (b - a) * (-a.z / (b.z - a.z));
        Vec2::new((p.x + 1.0) * 0.5, (1.0 - p.y) * 0.5)
    };
    for y in 0..view.height {
        for x in 0..view.width {
            let (a, b) = ray(x, y);
            let hit = if (b.z - a.z).abs() > 0.0 {
                let s = -a.z / (b.z - a.z);
                let p = a + (b - a) * s;
                // Front faces only (the pipeline culls back faces): the eye on the +Z side.
                let facing = model_inverse.transform_point3(view.camera.eye).z > 0.0;
                (facing && (0.0..=1.0).contains(&s) && p.x.abs() <= 1.0 && p.y.abs() <= 1.0).then_some(p)
            } else {
                None
            };
            match hit {
                Some(p) => {
                    let fragment = Fragment {
                        uv: Vec2::new((p.x + 1.0) * 0.5, (1.0 - p.y) * 0.5),
                        world_position: model.transform_point3(Vec3::new(p.x, p.y, 0.0)),
                        world_normal: safe_normalize(shader.normal_matrix * Vec3::Z),
                        world_tangent: safe_normalize(model.transform_vector3(Vec3::X)).extend(1.0),
                        uv_dx: plane_uv(x | 1, y) - plane_uv(x & !1, y),
                        uv_dy: plane_uv(x, y | 1) - plane_uv(x, y & !1),
                    };
                    match shader.shade(&fragment) {
                        Some(rgba) => {
                            let shaded = rgba.to_array();
                            pixels.push(if encode { color::encode_texel(shaded) } else { shaded });
                            covered.push(true);
                        }
                        // Discarded (silhouette clipping, a curved silhouette's miss).
                        None => {
                            pixels.push(clear);
                            covered.push(false);
                        }
                    }
                }
                None => {
                    pixels.push(clear);
                    covered.push(false);
                }
            }
        }
    }
    ReferenceFrame {
        frame: Frame {
            width: view.width,
            height: view.height,
            pixels,
        },
        covered,
    }
}

pub use cpu::safe_normalize;

/// common.wgsl `sign_not_zero`.
fn sign_not_zero(w: f32) -> f32 {
    if w >= 0.0 { 1.0 } else { -1.0 }
}

/// The fragment shader of one plan, its textures, uniforms and lights.
pub struct Shader<'a> {
    plan: &'a Plan,
    albedo: Option<&'a Texture>,
    height: Option<&'a Texture>,
    normal: Option<&'a Texture>,
    offset: Option<&'a Texture>,
    metallic_roughness: Option<&'a Texture>,
    occlusion: Option<&'a Texture>,
    emissive_texture: Option<&'a Texture>,
    /// The environment cube map, where the plan reflects one.
    environment: Option<&'a GpuImage>,
    /// The key's derived slot (acceleration data), if it has one.
    derived: Option<&'a Texture>,
    lights: Vec<Light>,
    camera: Vec3,
    normal_matrix: Mat3,
    base_color: Vec3,
    ambient: f32,
    specular: f32,
    shininess: f32,
    height_scale: f32,
    height_bias: f32,
    height_constant: f32,
    offset_strength: f32,
    reflectivity: f32,
    shadow_softness: f32,
    metallic: f32,
    roughness: f32,
    emissive: Vec3,
    occlusion_strength: f32,
    /// The interpolated `curvature` of curved silhouettes (constant over the quad).
    curvature: Vec2,
    /// Every slot's texture (the material graph reads slots by index).
    textures: &'a [Texture],
    /// The values of the graph's uniforms `g0, g1, ...`.
    graph_uniforms: Vec<[f32; 4]>,
}

impl<'a> Shader<'a> {
    /// The shader of `plan` drawing the quad under `model` in `view`; `params` override the
    /// plan's runtime values by field name.
    pub fn new(
        plan: &'a Plan,
        textures: &'a [Texture],
        model: Mat4,
        view: &'a View,
        params: Option<&[(&str, f32)]>,
    ) -> Shader<'a> {
        let role = |role: TextureRole| {
            plan.textures
                .iter()
                .position(|s| s.roles.contains(&role))
                .map(|i| &textures[i])
        };
        let scalar = |name: &str| -> f32 {
            if let Some(value) = params.and_then(|p| p.iter().find(|(n, _)| *n == name)) {
                return value.1;
            }
            match crate::plan::ParamName::from_name(name).and_then(|name| plan.param(name)) {
                Some(ParamValue::F32(v)) => v,
                Some(ParamValue::Vec4(v)) => v[0],
                None => 0.0,
            }
        };
        let base_color = match plan.param(crate::plan::ParamName::BaseColor) {
            Some(ParamValue::Vec4(c)) => Vec3::new(c[0], c[1], c[2]),
            _ => Vec3::ONE,
        };
        let emissive = match plan.param(crate::plan::ParamName::Emissive) {
            Some(ParamValue::Vec4(c)) => Vec3::new(c[0], c[1], c[2]),
            _ => Vec3::ZERO,
        };
        Shader {
            plan,
            albedo: role(TextureRole::Albedo),
            height: role(TextureRole::Height),
            normal: role(TextureRole::Normal),
            offset: role(TextureRole::Offset),
            metallic_roughness: role(TextureRole::MetallicRoughness),
            occlusion: role(TextureRole::Occlusion),
            emissive_texture: role(TextureRole::Emissive),
            environment: if plan.key.reflections {
                Some(
                    view.environment
                        .as_ref()
                        .expect("the plan reflects an environment; the view has none"),
                )
            } else {
                None
            },
            derived: plan
                .key
                .slots
                .iter()
                .position(|s| matches!(s, crate::plan::SlotKind::Derived { .. }))
                .map(|i| &textures[i]),
            lights: view.lights.iter().take(plan.key.lights as usize).copied().collect(),
            camera: view.camera.eye,
            normal_matrix: Mat3::from_mat4(model.inverse().transpose()),
            base_color,
            ambient: scalar("ambient"),
            specular: scalar("specular"),
            shininess: scalar("shininess"),
            height_scale: scalar("height_scale"),
            height_bias: scalar("height_bias"),
            height_constant: scalar("height_constant"),
            offset_strength: scalar("offset_strength"),
            reflectivity: scalar("reflectivity"),
            shadow_softness: scalar("shadow_softness"),
            metallic: scalar("metallic"),
            roughness: scalar("roughness"),
            emissive,
            occlusion_strength: scalar("occlusion_strength"),
            curvature: Vec2::ZERO,
            textures,
            graph_uniforms: plan
                .params
                .iter()
                .filter_map(|p| match (p.name, p.value) {
                    (crate::plan::ParamName::Graph(_), ParamValue::Vec4(v)) => Some(v),
                    _ => None,
                })
                .collect(),
        }
    }

    /// The material graph's `output` at `uv` (graph.wgsl, through `graph::eval`).
    fn graph(&self, output: crate::graph::Output, uv: Vec2) -> Vec4 {
        let g = self.plan.key.graph.as_ref().expect("the key reads a graph");
        let sample = |slot: usize, uv: Vec2| self.textures[slot].sample_bilinear(uv);
        crate::graph::eval(g, output, uv, &self.graph_uniforms, &sample)
    }

    /// `fs_main` (fragment.wgsl) at one fragment; `None` where it discards.
    pub fn shade(&self, f: &Fragment) -> Option<Vec4> {
        let plan = self.plan;
        let world = plan.key.lighting == Space::World;
        let fetches = std::cell::Cell::new(0u32);
        // ---- frame and view ----
        let ng = safe_normalize(f.world_normal);
        let wt = f.world_tangent.xyz();
        let (t, b, v, view_ts) = if world {
            let t = safe_normalize(wt - ng * ng.dot(wt));
            let b = sign_not_zero(f.world_tangent.w) * ng.cross(t);
            let v = safe_normalize(self.camera - f.world_position);
            (t, b, v, Vec3::new(v.dot(t), v.dot(b), v.dot(ng)))
        } else {
            // vertex.wgsl: the frame and the unnormalised to-eye vector per vertex; on a plane
            // their interpolation is exact, and fs_main normalises.
            let t = safe_normalize(wt - ng * ng.dot(wt));
            let b = sign_not_zero(f.world_tangent.w) * ng.cross(t);
            let to_eye = self.camera - f.world_position;
            let view_ts = safe_normalize(Vec3::new(to_eye.dot(t), to_eye.dot(b), to_eye.dot(ng)));
            (t, b, view_ts, view_ts)
        };
        // textures.wgsl counts HEIGHT_FETCHES per height_at: a graph height's fetches.
        let per_height = match (&plan.key.graph, plan.key.height) {
            (Some(g), Some(HeightRead::Graph)) => g.fetches(crate::graph::Output::Height),
            _ => 1,
        };
        let height_at = |uv: Vec2| -> f32 {
            fetches.set(fetches.get() + per_height);
            self.height_at(uv)
        };
        let texel = |x: i32, y: i32| self.height_texel(x, y);
        let derived = |x: i32, y: i32| self.derived.map_or([0.0; 4], |t| t.fetch(x, y).to_array());
        let fetched = || fetches.set(fetches.get() + 1);

        // fade.wgsl: the footprint's level, the search it leaves and how far it has faded.
        let (search, fade) = match (plan.key.fade, self.height) {
            (true, Some(h)) => {
                let level = cpu::texel_level(f.uv_dx, f.uv_dy, Vec2::new(h.width as f32, h.height as f32));
                (cpu::faded_search(plan.key.uv_search, level), cpu::fade_weight(level))
            }
            _ => (plan.key.uv_search, 0.0),
        };
        // ---- texture coordinate: the technique record's CPU reference of `search_uv` ----
        let uv = match technique::search_mode(plan.key.uv_search).map(|m| technique::of_mode(m).stage) {
            // fade.wgsl `faded_search_uv`: past the fade, no search.
            Some(Stage::UvSearch { .. }) if fade >= 1.0 => f.uv,
            Some(Stage::UvSearch { reference, .. }) => {
                let field = Field {
                    height_at: &height_at,
                    scale: self.height_scale,
                    bias: self.height_bias,
                    accel: match (self.derived, self.height) {
                        (Some(_), Some(h)) => Some(cpu::Accel {
                            size: glam::IVec2::new(h.width as i32, h.height as i32),
                            texel: &texel,
                            derived: &derived,
                            fetched: &fetched,
                        }),
                        _ => None,
                    },
                };
                if plan.key.silhouette == Some(Silhouette::Curved) {
                    // fragment.wgsl SILHOUETTE_CURVED: curved.wgsl, and its discard.
                    cpu::curved(plan.key.uv_search, f.uv, view_ts, self.curvature, &field)?
                } else {
                    let found = reference(search, f.uv, view_ts, &field);
                    if plan.key.fade {
                        Vec2::new(cpu::mix(found.x, f.uv.x, fade), cpu::mix(found.y, f.uv.y, fade))
                    } else {
                        found
                    }
                }
            }
            _ => f.uv,
        };
        // fragment.wgsl SILHOUETTE_CLIP.
        if plan.key.silhouette == Some(Silhouette::Clip) && (uv.x < 0.0 || uv.y < 0.0 || uv.x > 1.0 || uv.y > 1.0) {
            return None;
        }
        // fragment.wgsl FOUND_HEIGHT: where light rays start.
        let found_z = self.height_at(uv);
        let plain_height = |uv: Vec2| self.height_at(uv);
        let shadow_field = Field {
            height_at: &plain_height,
            scale: self.height_scale,
            bias: self.height_bias,
            accel: None,
        };
        let visibility = |l_ts: Vec3| match plan.key.shadows {
            Some(shadows) => cpu::light_visibility(shadows, uv, found_z, l_ts, &shadow_field, self.shadow_softness),
            None => 1.0,
        };

        // ---- shading normal ----
        let n_ts = match plan.key.normal {
            NormalSource::Height => self.normal_from_height(uv),
            NormalSource::Offset { .. } => self.normal_from_offsets(uv),
            NormalSource::Map { .. } => self.decode_normal_map(uv),
            NormalSource::Graph => self.graph(crate::graph::Output::Normal, uv).xyz(),
            NormalSource::Geometric => Vec3::Z,
        };
        let n = if world {
            match plan.key.normal {
                NormalSource::Map {
                    space: NormalSpace::Object,
                    ..
                } => safe_normalize(self.normal_matrix * n_ts),
                NormalSource::Map {
                    space: NormalSpace::World,
                    ..
                } => n_ts,
                NormalSource::Geometric => ng,
                _ => safe_normalize(t * n_ts.x + b * n_ts.y + ng * n_ts.z),
            }
        } else {
            n_ts
        };

        // ---- output ----
        match plan.key.debug {
            Some(DebugOutput::Uv) => return Some(Vec4::new(uv.x, uv.y, 0.0, 1.0)),
            Some(DebugOutput::Normal) => return Some(n.extend(1.0)),
            Some(DebugOutput::Samples) => {
                let layers = match search.samples() {
                    Some((min, max)) => layer_count(view_ts, min, max) as f32,
                    None => 0.0,
                };
                let counted = if plan.key.height.is_some() {
                    fetches.get() as f32
                } else {
                    0.0
                };
                return Some(Vec4::new(counted, layers, 0.0, 1.0));
            }
            None => {}
        }
        let graph_albedo = plan.key.graph.as_ref().is_some_and(|g| g.albedo.is_some());
        let albedo = match self.albedo.filter(|_| plan.key.albedo.is_some()) {
            Some(texture) => self.base_color * texture.sample_bilinear(uv).xyz(),
            None if graph_albedo => self.base_color * self.graph(crate::graph::Output::Albedo, uv).xyz(),
            None => self.base_color,
        };
        let mut color = albedo * self.ambient;
        // metallic_roughness.wgsl `pbr_surface` and `sample_occlusion`.
        let pbr = plan.key.model == LightingModel::MetallicRoughness;
        let graph_reads = |output| plan.key.graph.as_ref().is_some_and(|g| g.root(output).is_some());
        use crate::graph::Output;
        let metallic_roughness = if graph_reads(Output::MetallicRoughness) {
            Some(self.graph(Output::MetallicRoughness, uv))
        } else {
            self.metallic_roughness
                .filter(|_| plan.key.metallic_roughness.is_some())
                .map(|texture| texture.sample_bilinear(uv))
        };
        let surface = match metallic_roughness {
            Some(rm) => cpu::PbrSurface {
                base: albedo,
                metallic: self.metallic * rm.z,
                roughness: self.roughness * rm.y,
            },
            None => cpu::PbrSurface {
                base: albedo,
                metallic: self.metallic,
                roughness: self.roughness,
            },
        };
        let occlusion = if graph_reads(Output::Occlusion) {
            Some(self.graph(Output::Occlusion, uv).x)
        } else {
            self.occlusion
                .filter(|_| plan.key.occlusion.is_some())
                .map(|texture| texture.sample_bilinear(uv).x)
        };
        if let Some(ao) = occlusion {
            color *= 1.0 + self.occlusion_strength * (ao - 1.0);
        }
        let light_term = |l: Vec3, geometric_cos: f32, radiance: Vec3| {
            if pbr {
                cpu::metallic_roughness(surface, n, l, v, geometric_cos, radiance)
            } else {
                self.blinn_phong(n, l, v, geometric_cos, albedo, radiance)
            }
        };
        for light in &self.lights {
            if world {
                let l = safe_normalize(light.position.xyz() - f.world_position * light.position.w);
                let lit = visibility(Vec3::new(l.dot(t), l.dot(b), l.dot(ng)));
                color += lit * light_term(l, ng.dot(l), light.color);
            } else {
                let to_light = light.position.xyz() - f.world_position * light.position.w;
                let l = safe_normalize(Vec3::new(to_light.dot(t), to_light.dot(b), to_light.dot(ng)));
                color += visibility(l) * light_term(l, l.z, light.color);
            }
        }
        // fragment.wgsl REFLECTIONS (world-space lighting only: planning refuses tangent space).
        if let Some(environment) = self.environment {
            color += self.reflectivity * sample_cube(environment, (-v).reflect(n));
        }
        // fragment.wgsl: emissive last, scaled by metallic_roughness.wgsl `sample_emissive`.
        if pbr {
            color += if graph_reads(Output::Emissive) {
                self.emissive * self.graph(Output::Emissive, uv).xyz()
            } else {
                match self.emissive_texture.filter(|_| plan.key.emissive.is_some()) {
                    Some(texture) => self.emissive * texture.sample_bilinear(uv).xyz(),
                    None => self.emissive,
                }
            };
        }
        // fragment.wgsl TONE_MAP: in linear light, before the target's encode.
        if let Some(map) = plan.key.tone_map {
            color = cpu::tone_map(map, color);
        }
        Some(color.extend(1.0))
    }

    /// textures.wgsl `height_at`.
    fn height_at(&self, uv: Vec2) -> f32 {
        let h = match self.plan.key.height {
            Some(HeightRead::Texture { channel, depth, .. }) => {
                let sample = self.height.expect("the plan has a height texture").sample_bilinear(uv)[channel.index()];
                if depth { 1.0 - sample } else { sample }
            }
            Some(HeightRead::Graph) => self.graph(crate::graph::Output::Height, uv).x,
            _ => self.height_constant,
        };
        self.height_scale * h + self.height_bias
    }

    /// max_mip.wgsl `height_texel`: the normalised height of texel `(x, y)` (textureLoad).
    fn height_texel(&self, x: i32, y: i32) -> f32 {
        let Some(HeightRead::Texture { channel, depth, .. }) = self.plan.key.height else {
            return self.height_constant;
        };
        let sample = self.height.expect("the plan has a height texture").fetch(x, y)[channel.index()];
        if depth { 1.0 - sample } else { sample }
    }

    /// normal_map.wgsl `decode_normal_map` (the same steps as [`normal_map::decode`]).
    fn decode_normal_map(&self, uv: Vec2) -> Vec3 {
        let texel = self.normal.expect("the plan has a normal map").sample_bilinear(uv);
        let NormalSource::Map { format, green, .. } = self.plan.key.normal else {
            return Vec3::Z;
        };
        let n = normal_map::decode(texel.xyz(), format == NormalFormat::Rg, green == GreenAxis::Down);
        // The shader renormalises with safe_normalize; `decode` already returns a unit vector
        // (or +Z for a zero one, as safe_normalize does).
        safe_normalize(n)
    }

    /// height_normal.wgsl `normal_from_height`.
    fn normal_from_height(&self, uv: Vec2) -> Vec3 {
        let texture = self
            .height
            .map_or(Vec2::ONE, |t| Vec2::new(t.width as f32, t.height as f32));
        let texel = Vec2::ONE / texture;
        let du = Vec2::new(texel.x, 0.0);
        let dv = Vec2::new(0.0, texel.y);
        let dz_du = (self.height_at(uv + du) - self.height_at(uv - du)) / (2.0 * texel.x);
        let dz_dv_up = (self.height_at(uv - dv) - self.height_at(uv + dv)) / (2.0 * texel.y);
        safe_normalize(Vec3::new(-dz_du, -dz_dv_up, 1.0))
    }

    /// offset_vector.wgsl `normal_from_offsets`.
    fn normal_from_offsets(&self, uv: Vec2) -> Vec3 {
        let texel = self.offset.expect("the plan has an offset map").sample_bilinear(uv);
        let offsets = (Vec2::new(texel.x, texel.y) * 2.0 - Vec2::ONE) * self.offset_strength;
        safe_normalize(offsets.extend(1.0))
    }

    /// lighting.wgsl `blinn_phong`, with this material's values.
    fn blinn_phong(&self, n: Vec3, l: Vec3, v: Vec3, geometric_cos: f32, albedo: Vec3, radiance: Vec3) -> Vec3 {
        let model = cpu::BlinnPhong {
            specular: self.specular,
            shininess: self.shininess,
        };
        cpu::blinn_phong(model, n, l, v, geometric_cos, albedo, radiance)
    }
}

/// march.wgsl `layer_count` (re-exported for tests that count layers).
pub use cpu::layer_count;

/// `textureSampleLevel(cube, linear sampler, direction, 0.0).rgb` on a cube map of six faces
/// (+X, -X, +Y, -Y, +Z, -Z, rows top to bottom, as `sky::cube_direction` lays them
/// out). The face and its (s, t) follow the Vulkan / WebGPU cube-map table; filtering is
/// bilinear at texel centres, and a texel beyond a face's edge is read from the neighbouring
/// face (seamless filtering, which Vulkan requires): the one its centre's direction falls in.
pub fn sample_cube(image: &GpuImage, direction: Vec3) -> Vec3 {
    let (face, s, t) = cube_face(direction);
    let size = image.width as f32;
    let x = s * size - 0.5;
    let y = t * size - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let texel = |dx: i32, dy: i32| cube_texel(image, face, x0 as i32 + dx, y0 as i32 + dy);
    let top = texel(0, 0) * (1.0 - fx) + texel(1, 0) * fx;
    let bottom = texel(0, 1) * (1.0 - fx) + texel(1, 1) * fx;
    (top * (1.0 - fy) + bottom * fy).xyz()
}

/// The face a direction selects (the largest component; ties go to x, then y) and the
/// face coordinates (s, t) in [0, 1].
fn cube_face(d: Vec3) -> (u32, f32, f32) {
    let a = d.abs();
    let (face, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if d.x >= 0.0 {
            (0, -d.z, -d.y, a.x)
        } else {
            (1, d.z, -d.y, a.x)
        }
    } else if a.y >= a.z {
        if d.y >= 0.0 {
            (2, d.x, d.z, a.y)
        } else {
            (3, d.x, -d.z, a.y)
        }
    } else if d.z >= 0.0 {
        (4, d.x, -d.y, a.z)
    } else {
        (5, -d.x, -d.y, a.z)
    };
    (face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0))
}

/// Texel (`x`, `y`) of `face`; coordinates off the face are read from the face the texel
/// centre's direction points into.
fn cube_texel(image: &GpuImage, face: u32, x: i32, y: i32) -> Vec4 {
    let size = image.width as i32;
    let (face, x, y) = if (0..size).contains(&x) && (0..size).contains(&y) {
        (face, x, y)
    } else {
        let (face, s, t) = cube_face(super::sky::face_direction(face, x, y, image.width));
        let index = |c: f32| ((c * size as f32).floor() as i32).clamp(0, size - 1);
        (face, index(s), index(t))
    };
    let i = (((face as i32 * size + y) * size + x) * 4) as usize;
    match &image.texels {
        Texels::Rgba16Float(halves) => Vec4::from_array(std::array::from_fn(|c| f16_to_f32(halves[i + c]))),
        Texels::Rgba8(bytes) => Vec4::from_array(std::array::from_fn(|c| f32::from(bytes[i + c]) / 255.0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sky::{SKY_FACE_SIZE, cube_direction, sky_cube, sky_radiance};
    use crate::scene::Sky;

    #[test]
    fn cube_faces_invert_cube_direction() {
        for face in 0..6 {
            for (x, y) in [(0, 0), (3, 9), (15, 15), (8, 2)] {
                let (f, s, t) = cube_face(cube_direction(face, x, y, 16));
                assert_eq!(f, face);
                assert!((s * 16.0 - (x as f32 + 0.5)).abs() < 1e-4, "face {face} s {s}");
                assert!((t * 16.0 - (y as f32 + 0.5)).abs() < 1e-4, "face {face} t {t}");
            }
        }
    }

    #[test]
    fn sampling_a_texel_centre_reads_the_sky() {
        let cube = sky_cube(Sky::Day, SKY_FACE_SIZE);
        for face in 0..6 {
            for (x, y) in [(0, 0), (20, 40), (63, 63)] {
                let d = cube_direction(face, x, y, SKY_FACE_SIZE);
                let expected = sky_radiance(Sky::Day, d);
                // Half floats: relative error 2^-11.
                assert!(
                    sample_cube(&cube, d).distance(expected) <= 4e-3 * expected.length(),
                    "{face} {x} {y}"
                );
            }
        }
        // A texel one past the right edge of +Z is the left column of +X, one past the top
        // of +Z the bottom row of +Y; on the edge the filter blends the two faces.
        for y in [0, 25, 63] {
            assert_eq!(cube_texel(&cube, 4, 64, y), cube_texel(&cube, 0, 0, y), "row {y}");
        }
        assert_eq!(cube_texel(&cube, 4, 30, -1), cube_texel(&cube, 2, 30, 63));
        let edge = Vec3::new(1.0, 0.3, 1.0).normalize();
        let blended = sample_cube(&cube, edge);
        assert!(blended.distance(sky_radiance(Sky::Day, edge)) < 0.02, "{blended}");
    }
}
