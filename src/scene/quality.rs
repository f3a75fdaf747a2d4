//! The scene decides the quality: under `quality: (budget_px: ..)` each object's technique,
//! layer range and refinement steps are the cheapest whose predicted uv error, in screen pixels,
//! stays under the budget from every camera of the scene.
//!
//! Two halves meet here. [`footprint`] samples an object's mesh (sub-triangle centroids, about
//! [`SAMPLES_PER_OBJECT`] of them), projects each sample through every camera and keeps the
//! visible, front-facing ones with their view angle, their pixels per texel (the largest stretch
//! of the uv-to-screen Jacobian, so an error of `e` texels moves at most `e * px_per_texel`
//! pixels) and the screen area they stand for. [`measure`] runs each candidate setting on the
//! CPU twin of its shader ([`crate::technique::cpu::search_heightfield`]) over [`RAYS`] rays of
//! the material's own height map per view angle of [`ANGLES`], against the exact first
//! intersection ([`Heightfield::first_intersection`]): uv errors in texels and fetches, the
//! measurements of `relief tune` without the GPU. A sample takes the measurement of the first
//! grid angle at or above its own (conservative: error grows with the angle). The predicted
//! error is the p95, over the object's covered pixels, of the per-ray errors times each
//! sample's pixels per texel; the predicted cost is the area-weighted mean of fetches.
//! Measurements are cached per height map, scale and bias for the life of the process.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use glam::{Mat3, Mat4, Vec2, Vec3, Vec3Swizzles, Vec4Swizzles};
use serde::Serialize;

use crate::measure::{Surface, Technique, TechniqueConfig};
use crate::plan::UvSearch;
use crate::surface::heightfield::{Heightfield, MIN_VIEW_COS};
use crate::surface::mesh::Mesh;
use crate::technique::cpu::{FADE_END_LEVEL, FADE_START_LEVEL};

/// An object whose largest texels per pixel reaches this (`2^FADE_START_LEVEL`: some texel is
/// a quarter of a pixel or smaller) is considered for the distance fade; others never get it.
pub const FADE_TEXELS_PER_PIXEL: f32 = 4.0;

/// The view angles (degrees from the normal) each candidate is measured at.
pub const ANGLES: [f32; 14] = [
    0.0, 20.0, 35.0, 48.0, 58.0, 65.0, 71.0, 76.0, 80.0, 83.0, 85.0, 87.0, 88.5, 89.4,
];
/// Rays per measured angle (uv and azimuth from a low-discrepancy sequence over the tile).
pub const RAYS: u32 = 128;
/// About how many points of its surface an object is sampled at.
pub const SAMPLES_PER_OBJECT: u32 = 4096;
/// The share of an object's covered pixels whose error may exceed the budget (p95).
pub const QUANTILE: f32 = 0.95;

/// One visible sample of an object's surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewSample {
    /// Angle between the view ray and the shading normal, degrees.
    pub angle_deg: f32,
    /// Screen pixels one texel spans, in its most stretched direction.
    pub px_per_texel: f32,
    /// Screen pixels this sample stands for.
    pub pixels: f32,
}

/// Samples `mesh` under `model` as each camera sees it at `resolution`; `texture_size` is the
/// height texture's size in texels (uv 0..1 spans it once). Hidden surface behind other objects
/// is counted as visible (a conservative simplification).
pub fn footprint(
    mesh: &Mesh,
    model: Mat4,
    cameras: &[crate::render::Camera],
    resolution: [u32; 2],
    texture_size: [u32; 2],
) -> Vec<ViewSample> {
    let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
    let (w, h) = (resolution[0] as f32, resolution[1] as f32);
    let triangles = mesh.indices.len() / 3;
    let n = ((SAMPLES_PER_OBJECT as f32 / triangles.max(1) as f32).sqrt().floor() as u32).clamp(1, 64);
    let mut out = Vec::new();
    for camera in cameras {
        let vp = camera.view_proj(w / h);
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let p = [a, b, c].map(|i| model.transform_point3(mesh.positions[i]));
            let uv = [a, b, c].map(|i| mesh.uvs[i]);
            let nrm = [a, b, c].map(|i| mesh.normals[i]);
            let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
            let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
            let det = d1.x * d2.y - d2.x * d1.y;
            if det.abs() < 1e-12 {
                continue;
            }
            // World-space derivatives of position along u and v.
            let tu = (e1 * d2.y - e2 * d1.y) / det;
            let tv = (e2 * d1.x - e1 * d2.x) / det;
            let sub_uv_area = 0.5 * det.abs() / (n * n) as f32;
            for (bu, bv) in centroids(n) {
                let bary = Vec3::new(1.0 - bu - bv, bu, bv);
                let point = p[0] * bary.x + p[1] * bary.y + p[2] * bary.z;
                let normal =
                    (normal_matrix * (nrm[0] * bary.x + nrm[1] * bary.y + nrm[2] * bary.z)).normalize_or_zero();
                let to_eye = (camera.eye - point).normalize_or_zero();
                let cos = normal.dot(to_eye);
                if cos <= 0.0 {
                    continue;
                }
                let clip = vp * point.extend(1.0);
                if clip.w <= 0.0 {
                    continue;
                }
                let ndc = clip.xyz() / clip.w;
                if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 || !(0.0..=1.0).contains(&ndc.z) {
                    continue;
                }
                // Pixels moved per unit of uv along a world direction.
                let pixels_along = |d: Vec3| {
                    let dc = vp * d.extend(0.0);
                    let dndc = (dc.xy() - ndc.xy() * dc.w) / clip.w;
                    Vec2::new(0.5 * w * dndc.x, -0.5 * h * dndc.y)
                };
                let (ju, jv) = (pixels_along(tu), pixels_along(tv));
                let (pu, pv) = (ju / texture_size[0] as f32, jv / texture_size[1] as f32);
                out.push(ViewSample {
                    angle_deg: cos.min(1.0).acos().to_degrees(),
                    px_per_texel: largest_stretch(pu, pv),
                    pixels: (ju.x * jv.y - jv.x * ju.y).abs() * sub_uv_area,
                });
            }
        }
    }
    out
}

/// Barycentric (u, v) of the centroids of the n^2 sub-triangles of a triangle.
fn centroids(n: u32) -> impl Iterator<Item = (f32, f32)> {
    let nf = n as f32;
    (0..n).flat_map(move |i| {
        (0..n - i).flat_map(move |j| {
            let up = ((i as f32 + 1.0 / 3.0) / nf, (j as f32 + 1.0 / 3.0) / nf);
            let down = ((i as f32 + 2.0 / 3.0) / nf, (j as f32 + 2.0 / 3.0) / nf);
            std::iter::once(up).chain((i + j + 2 <= n).then_some(down))
        })
    })
}

/// The largest singular value of the 2x2 matrix with columns `a`, `b`.
fn largest_stretch(a: Vec2, b: Vec2) -> f32 {
    let s = a.length_squared() + b.length_squared();
    let d = a.x * b.y - b.x * a.y;
    (0.5 * (s + (s * s - 4.0 * d * d).max(0.0).sqrt())).sqrt()
}

/// One candidate measured at one angle.
#[derive(Clone, Debug)]
pub struct Measured {
    /// Per-ray uv errors in texels, sorted.
    pub errors: Vec<f32>,
    /// Mean fetches per ray.
    pub mean_fetches: f32,
}

/// A height map the candidates run on, with its acceleration data.
struct Field {
    heights: Heightfield,
    pyramid: crate::surface::Texture,
    cones: crate::surface::Texture,
    /// Per angle: the rays (uv0, view) and their exact intersections.
    truths: Vec<Vec<(Vec2, Vec3, Vec2)>>,
}

type Cache = HashMap<(String, Option<TechniqueConfig>, usize), Arc<Measured>>;

fn fields() -> &'static Mutex<HashMap<String, Arc<Field>>> {
    static FIELDS: OnceLock<Mutex<HashMap<String, Arc<Field>>>> = OnceLock::new();
    FIELDS.get_or_init(Default::default)
}

fn cache() -> &'static Mutex<Cache> {
    static CACHE: OnceLock<Mutex<Cache>> = OnceLock::new();
    CACHE.get_or_init(Default::default)
}

fn surface_key(surface: &Surface) -> String {
    format!(
        "{:?}|{}|{}",
        surface.source,
        surface.scale.to_bits(),
        surface.bias.to_bits()
    )
}

fn field(surface: &Surface) -> Result<Arc<Field>, String> {
    let key = surface_key(surface);
    if let Some(f) = fields().lock().expect("not poisoned").get(&key) {
        return Ok(f.clone());
    }
    let heights = surface.heightfield()?;
    let accel = crate::surface::accel::Accel::build(&heights);
    let truths = ANGLES
        .iter()
        .map(|&angle| {
            (0..RAYS)
                .filter_map(|i| {
                    // R2 sequence (Roberts 2018) for uv, golden-ratio azimuths.
                    let uv0 = Vec2::new(
                        (0.5 + i as f32 * 0.754_877_7).fract(),
                        (0.5 + i as f32 * 0.569_840_3).fract(),
                    );
                    let phi = std::f32::consts::TAU * (i as f32 * 0.618_034).fract();
                    let theta = angle.to_radians();
                    let view = Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                        theta.cos().max(MIN_VIEW_COS),
                    );
                    let truth = heights.first_intersection(uv0, view, surface.scale, surface.bias)?;
                    Some((uv0, view, truth))
                })
                .collect()
        })
        .collect();
    let f = Arc::new(Field {
        pyramid: accel.pyramid.atlas(),
        cones: accel.cones.texture(),
        heights,
        truths,
    });
    fields().lock().expect("not poisoned").insert(key, f.clone());
    Ok(f)
}

/// The uv search a setting compiles to (`None` in: normal mapping, no search).
pub fn search_of(config: &TechniqueConfig) -> UvSearch {
    let (min, max, refine_steps) = (config.min_samples_column(), config.samples, config.refine_steps);
    match config.technique {
        Technique::Normal => UvSearch::None,
        Technique::Parallax => UvSearch::Parallax,
        Technique::ParallaxLimited => UvSearch::ParallaxLimited,
        Technique::Steep => UvSearch::Steep { min, max },
        Technique::Occlusion => UvSearch::Occlusion { min, max },
        Technique::Relief => UvSearch::Relief { min, max, refine_steps },
        Technique::ConeStep => UvSearch::ConeStep { min, max, refine_steps },
        Technique::MaxMip => UvSearch::MaxMip { min, max },
    }
}

/// The setting of a planned uv search (`None` for no search).
pub fn config_of(search: UvSearch) -> Option<TechniqueConfig> {
    let technique = match search {
        UvSearch::None => return None,
        UvSearch::Parallax => Technique::Parallax,
        UvSearch::ParallaxLimited => Technique::ParallaxLimited,
        UvSearch::Steep { .. } => Technique::Steep,
        UvSearch::Occlusion { .. } => Technique::Occlusion,
        UvSearch::Relief { .. } => Technique::Relief,
        UvSearch::ConeStep { .. } => Technique::ConeStep,
        UvSearch::MaxMip { .. } => Technique::MaxMip,
    };
    let (min, max) = search.samples().unwrap_or((0, 0));
    Some(TechniqueConfig {
        technique,
        samples: max,
        min_samples: if min == max { 0 } else { min },
        refine_steps: search.refine_steps().unwrap_or(0),
    })
}

/// `config` on `surface` at [`ANGLES`]`[angle]`: per-ray uv errors in texels and mean fetches.
pub fn measure(surface: &Surface, config: &TechniqueConfig, angle: usize) -> Result<Arc<Measured>, String> {
    let key = (surface_key(surface), Some(*config), angle);
    if let Some(m) = cache().lock().expect("not poisoned").get(&key) {
        return Ok(m.clone());
    }
    let f = field(surface)?;
    let search = search_of(config);
    let derived = match config.technique {
        Technique::MaxMip => Some(&f.pyramid),
        Technique::ConeStep => Some(&f.cones),
        _ => None,
    };
    let size = Vec2::new(f.heights.width as f32, f.heights.height as f32);
    let mut errors = Vec::with_capacity(f.truths[angle].len());
    let mut fetches = 0u64;
    for &(uv0, view, truth) in &f.truths[angle] {
        let (uv, count) = crate::technique::cpu::search_heightfield(
            search,
            &f.heights,
            derived,
            surface.scale,
            surface.bias,
            uv0,
            view,
        );
        errors.push(((uv - truth) * size).length());
        fetches += count as u64;
    }
    errors.sort_by(f32::total_cmp);
    let m = Arc::new(Measured {
        mean_fetches: fetches as f32 / errors.len().max(1) as f32,
        errors,
    });
    cache().lock().expect("not poisoned").insert(key, m.clone());
    Ok(m)
}

/// An object's view, summarised: samples grouped by the measured angle they use.
#[derive(Clone, Debug)]
pub struct ViewSummary {
    /// Per entry of [`ANGLES`]: groups of (px per texel, pixels), the largest stretch of each
    /// group standing for it.
    groups: Vec<Vec<(f32, f32)>>,
    /// Screen pixels covered.
    pub pixels: f32,
    /// Smallest and largest view angle, degrees.
    pub angle_range: (f32, f32),
    /// Smallest and largest texels per pixel (the inverse of the largest stretch).
    pub texels_per_pixel: (f32, f32),
}

impl ViewSummary {
    /// Groups `samples` (`None` if none is visible).
    pub fn new(samples: &[ViewSample]) -> Option<ViewSummary> {
        if samples.is_empty() {
            return None;
        }
        let mut by_angle: Vec<Vec<(f32, f32)>> = vec![Vec::new(); ANGLES.len()];
        for s in samples {
            let k = ANGLES
                .iter()
                .position(|&a| a >= s.angle_deg)
                .unwrap_or(ANGLES.len() - 1);
            by_angle[k].push((s.px_per_texel, s.pixels));
        }
        let groups = by_angle
            .into_iter()
            .map(|mut list| {
                list.sort_by(|a, b| a.0.total_cmp(&b.0));
                // At most 32 groups per angle, each as its largest stretch.
                let per = list.len().div_ceil(32).max(1);
                list.chunks(per)
                    .map(|c| (c.last().expect("chunks are non-empty").0, c.iter().map(|s| s.1).sum()))
                    .collect()
            })
            .collect();
        let fold = |f: fn(&ViewSample) -> f32| {
            samples
                .iter()
                .map(f)
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        let ppt = fold(|s| s.px_per_texel);
        Some(ViewSummary {
            groups,
            pixels: samples.iter().map(|s| s.pixels).sum(),
            angle_range: fold(|s| s.angle_deg),
            texels_per_pixel: (1.0 / ppt.1, 1.0 / ppt.0),
        })
    }

    /// The angles (indices into [`ANGLES`]) this view uses.
    pub fn angles(&self) -> impl Iterator<Item = usize> + '_ {
        (0..ANGLES.len()).filter(|&k| !self.groups[k].is_empty())
    }

    /// Predicted (p95 error in pixels, mean fetches per covered pixel) of `measured` (one per
    /// angle this view uses, in [`Self::angles`] order).
    pub fn predict(&self, measured: &[Arc<Measured>]) -> (f32, f32) {
        let used: Vec<(Vec<(f32, f32)>, &Measured)> = self
            .angles()
            .map(|k| self.groups[k].clone())
            .zip(measured.iter().map(|m| m.as_ref()))
            .collect();
        predict_groups(&used)
    }

    /// Predicted (p95 error in pixels, mean fetches) of `config` with the distance fade
    /// (fade.wgsl) on. Each group's mip level is bounded above by `log2(1 / (px_per_texel cos
    /// angle))` (the footprint's short axis shrinks by the cosine, at the group's upper angle):
    /// below [`FADE_START_LEVEL`] it gets the measurements of `config` with its layers halved
    /// per whole level (more halving than the GPU does, so more error), from there on the
    /// errors of no search at all (the blend lies between the searched and the unshifted uv,
    /// and the searched one is the closer), and past [`FADE_END_LEVEL`] no fetches.
    pub fn predict_faded(&self, surface: &Surface, config: &TechniqueConfig) -> Result<(f32, f32), String> {
        use crate::technique::cpu::fade_layers;
        let plain = TechniqueConfig::plain(Technique::Normal);
        let mut owned: Vec<(Vec<(f32, f32)>, Arc<Measured>)> = Vec::new();
        for k in self.angles() {
            let cos = ANGLES[k].to_radians().cos().max(MIN_VIEW_COS);
            for &(ppt, px) in &self.groups[k] {
                let level = (1.0 / (ppt * cos).max(1e-12)).log2();
                let halved = |level: f32| TechniqueConfig {
                    samples: fade_layers(config.samples, level),
                    min_samples: if config.min_samples == 0 {
                        0
                    } else {
                        fade_layers(config.min_samples, level)
                    },
                    ..*config
                };
                let m = if level < FADE_START_LEVEL {
                    measure(surface, &halved(level), k)?
                } else {
                    let fetches = if level >= FADE_END_LEVEL {
                        0.0
                    } else {
                        measure(surface, &halved(level), k)?.mean_fetches
                    };
                    Arc::new(Measured {
                        errors: measure(surface, &plain, k)?.errors.clone(),
                        mean_fetches: fetches,
                    })
                };
                owned.push((vec![(ppt, px)], m));
            }
        }
        let used: Vec<(Vec<(f32, f32)>, &Measured)> = owned.iter().map(|(g, m)| (g.clone(), m.as_ref())).collect();
        Ok(predict_groups(&used))
    }
}

/// The prediction of groups of (px per texel, pixels), each with its measurement.
fn predict_groups(used: &[(Vec<(f32, f32)>, &Measured)]) -> (f32, f32) {
    {
        let total: f32 = used.iter().flat_map(|(g, _)| g.iter()).map(|g| g.1).sum();
        let fetches = used
            .iter()
            .map(|(g, m)| g.iter().map(|x| x.1).sum::<f32>() * m.mean_fetches)
            .sum::<f32>()
            / total.max(1e-12);
        // Share of pixels whose error exceeds t.
        let over = |t: f32| {
            used.iter()
                .map(|(groups, m)| {
                    let n = m.errors.len().max(1) as f32;
                    groups
                        .iter()
                        .map(|&(ppt, px)| {
                            let below = m.errors.partition_point(|&e| e * ppt <= t);
                            px * (m.errors.len() - below) as f32 / n
                        })
                        .sum::<f32>()
                })
                .sum::<f32>()
                / total.max(1e-12)
        };
        let hi = used
            .iter()
            .map(|(g, m)| m.errors.last().copied().unwrap_or(0.0) * g.last().map_or(0.0, |x| x.0))
            .fold(0.0f32, f32::max);
        let (mut lo, mut up) = (0.0f32, hi);
        for _ in 0..40 {
            let mid = 0.5 * (lo + up);
            if over(mid) > 1.0 - QUANTILE {
                lo = mid;
            } else {
                up = mid;
            }
        }
        (up, fetches)
    }
}

/// The settings a budget chooses from: every candidate of `relief tune` and the two one-fetch
/// parallax mappings; a constant height (no texture to derive acceleration data from) drops
/// cone stepping and max-mip.
pub fn candidates(surface: &Surface) -> Vec<TechniqueConfig> {
    let textured = !matches!(surface.source, crate::measure::HeightSource::Constant(_));
    let mut out = vec![
        TechniqueConfig::plain(Technique::Parallax),
        TechniqueConfig::plain(Technique::ParallaxLimited),
    ];
    out.extend(
        crate::measure::tune::candidates()
            .into_iter()
            .filter(|c| textured || !matches!(c.technique, Technique::ConeStep | Technique::MaxMip)),
    );
    out
}

/// What the budget chose for one object, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectQuality {
    /// The budget, screen pixels (p95 of the uv error).
    pub budget_px: f32,
    /// Smallest and largest view angle over the visible surface, degrees.
    pub view_deg: (f32, f32),
    /// Smallest and largest texels per pixel (most stretched direction) over it.
    pub texels_per_pixel: (f32, f32),
    /// Screen pixels it covers (summed over cameras, occlusion ignored).
    pub covered_px: f32,
    /// The setting chosen, as `relief sweep` labels it.
    pub chosen: String,
    /// Its predicted p95 uv error, screen pixels.
    pub error_px: f32,
    /// Its predicted mean height fetches per covered pixel.
    pub fetches: f32,
    /// The material's own setting.
    pub author: String,
    /// What the material's own setting would have given: p95 error, screen pixels.
    pub author_error_px: f32,
    /// And its mean fetches per covered pixel.
    pub author_fetches: f32,
    /// Whether the chosen setting meets the budget (else it is the most accurate one).
    pub met: bool,
    /// Whether the module fades to normal mapping far away (fade.wgsl): a candidate of every
    /// layer march on an object reaching [`FADE_TEXELS_PER_PIXEL`] and never otherwise, chosen
    /// like any other (its prediction: [`ViewSummary::predict_faded`]); `error_px` and
    /// `fetches` are then the faded ones.
    pub fade: bool,
    /// The setting chosen.
    #[serde(skip)]
    pub config: TechniqueConfig,
}

impl ObjectQuality {
    /// One line for reports.
    pub fn line(&self) -> String {
        format!(
            "{}{} (view {:.0}..{:.0} deg, {:.2}..{:.2} texels/px, predicted p95 {:.3} px {} budget {} px, {:.1} fetches/px); \
             the material's {} would give {:.3} px at {:.1} fetches/px",
            self.chosen,
            if self.fade { " with the distance fade" } else { "" },
            self.view_deg.0,
            self.view_deg.1,
            self.texels_per_pixel.0,
            self.texels_per_pixel.1,
            self.error_px,
            if self.met { "<" } else { "OVER" },
            self.budget_px,
            self.fetches,
            self.author,
            self.author_error_px,
            self.author_fetches,
        )
    }
}

/// Chooses a setting for one object: the fewest predicted fetches under `budget_px` (a tie:
/// fewer loop iterations, then no fade), else the smallest predicted error. `author` is the material's own setting;
/// the fade is a candidate only where `fade_allowed`.
pub fn choose(
    surface: &Surface,
    view: &ViewSummary,
    author: TechniqueConfig,
    budget_px: f32,
    candidates: &[TechniqueConfig],
    fade_allowed: bool,
) -> Result<ObjectQuality, String> {
    let evaluate = |config: &TechniqueConfig| -> Result<(f32, f32), String> {
        let measured = view
            .angles()
            .map(|k| measure(surface, config, k))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(view.predict(&measured))
    };
    // Each layer march is a candidate with the fade too where the object reaches far enough.
    let far = fade_allowed && view.texels_per_pixel.1 >= FADE_TEXELS_PER_PIXEL;
    let mut best: Option<(TechniqueConfig, bool, f32, f32)> = None;
    let mut closest: Option<(TechniqueConfig, bool, f32, f32)> = None;
    for &config in candidates {
        let (error, fetches) = evaluate(&config)?;
        let mut options = vec![(false, error, fetches)];
        if far && fades(config.technique) {
            let (error, fetches) = view.predict_faded(surface, &config)?;
            options.push((true, error, fetches));
        }
        for (fade, error, fetches) in options {
            let cheaper =
                |b: &(TechniqueConfig, bool, f32, f32)| (fetches, config.samples, fade) < (b.3, b.0.samples, b.1);
            if error < budget_px && best.as_ref().is_none_or(cheaper) {
                best = Some((config, fade, error, fetches));
            }
            if closest.as_ref().is_none_or(|c| (error, fetches) < (c.2, c.3)) {
                closest = Some((config, fade, error, fetches));
            }
        }
    }
    let met = best.is_some();
    let (config, fade, error_px, fetches) = best.or(closest).ok_or("no candidate setting")?;
    let (author_error_px, author_fetches) = evaluate(&author)?;
    Ok(ObjectQuality {
        budget_px,
        view_deg: view.angle_range,
        texels_per_pixel: view.texels_per_pixel,
        covered_px: view.pixels,
        chosen: config.label(),
        error_px,
        fetches,
        author: author.label(),
        author_error_px,
        author_fetches,
        met,
        fade,
        config,
    })
}

/// Whether `technique` can fade (fade.wgsl scales a layer march).
pub fn fades(technique: Technique) -> bool {
    matches!(technique, Technique::Steep | Technique::Occlusion | Technique::Relief)
}

/// The size in texels of the texture a height input reads.
pub fn height_texture_size(surface: &Surface) -> Result<[u32; 2], String> {
    let f = field(surface)?;
    Ok([f.heights.width, f.heights.height])
}

/// The material `checked` switched to `config`, validated again as a material file would be
/// (its own distance fade kept where `config` can fade).
pub fn apply(
    checked: &crate::material::CheckedMaterial,
    config: &TechniqueConfig,
) -> Result<crate::material::CheckedMaterial, crate::Error> {
    apply_fade(checked, config, checked.material.distance_fade)
}

/// What a budget chose for an object: [`apply`] with the fade it decided.
pub fn apply_quality(
    checked: &crate::material::CheckedMaterial,
    quality: &ObjectQuality,
) -> Result<crate::material::CheckedMaterial, crate::Error> {
    apply_fade(checked, &quality.config, quality.fade)
}

fn apply_fade(
    checked: &crate::material::CheckedMaterial,
    config: &TechniqueConfig,
    fade: bool,
) -> Result<crate::material::CheckedMaterial, crate::Error> {
    let mut material = checked.material.clone();
    material.distance_fade = fade && fades(config.technique);
    if config.technique.marches() {
        crate::measure::tune::apply(&mut material, config);
    } else {
        material.mode = config.technique.material_mode();
        material.samples = None;
        material.refine_steps = None;
    }
    let text = crate::material::to_ron(&material).map_err(|e| crate::Error::Internal(e.to_string()))?;
    crate::material::parse_material(&text, &checked.name, &checked.base_dir).map_err(|d| {
        crate::Error::Internal(format!(
            "the setting {} chosen for material {} does not validate: {}",
            config.label(),
            checked.name,
            d.errors.first().map_or(String::new(), |e| e.message.clone())
        ))
    })
}

/// What a scene's budget chose, per object (`None`: the object has no uv search, or none of it
/// is visible, and keeps its material's setting), and a warning per object the budget cannot be
/// met for.
#[derive(Clone, Debug, Default)]
pub struct SceneQuality {
    /// Per object, in scene order.
    pub objects: Vec<Option<ObjectQuality>>,
    /// One line per object whose budget no setting meets, naming it and the best error reached.
    pub warnings: Vec<String>,
}

/// Chooses every object's setting under the scene's `quality` (an empty result without one).
pub fn scene_quality(scene: &super::Scene, needs: crate::SceneNeeds) -> Result<SceneQuality, crate::Error> {
    let file = &scene.file;
    let Some(quality) = &file.quality else {
        return Ok(SceneQuality {
            objects: vec![None; file.objects.len()],
            warnings: Vec::new(),
        });
    };
    let cameras: Vec<crate::render::Camera> = std::iter::once(&file.camera)
        .chain(&file.cameras)
        .map(crate::render::scene::scene_camera)
        .collect();
    let mut out = SceneQuality::default();
    for (i, (object, checked)) in file.objects.iter().zip(&scene.materials).enumerate() {
        let fail = |message: String| {
            scene.object_error(
                i,
                "material",
                format!("object \"{}\": {message}", object.name),
                "the quality budget measures the material's height map on its mesh".into(),
            )
        };
        let planned = crate::plan::plan(checked, needs).map_err(|e| fail(e.message.clone()))?;
        let (Some(author), Some(mut surface)) = (config_of(planned.key.uv_search), Surface::from_checked(checked))
        else {
            out.objects.push(None);
            continue;
        };
        if let Some(scale) = object.overrides.height_scale {
            surface.scale = scale;
        }
        let mesh_name = if crate::surface::mesh::builtin(&object.mesh).is_some() {
            object.mesh.clone()
        } else {
            scene.base_dir().join(&object.mesh).display().to_string()
        };
        let mesh = crate::surface::load_mesh(&mesh_name).map_err(&fail)?;
        let size = height_texture_size(&surface).map_err(&fail)?;
        let samples = footprint(
            &mesh,
            super::model_matrix(&object.transform),
            &cameras,
            quality.resolution,
            size,
        );
        let Some(view) = ViewSummary::new(&samples) else {
            out.objects.push(None);
            continue;
        };
        // Only techniques the material validates with (self-shadowing needs a march, say).
        let all = candidates(&surface);
        let (mut tried, mut valid): (Vec<Technique>, Vec<Technique>) = (Vec::new(), Vec::new());
        for config in &all {
            if !tried.contains(&config.technique) {
                tried.push(config.technique);
                if apply(checked, config).is_ok() {
                    valid.push(config.technique);
                }
            }
        }
        let usable: Vec<TechniqueConfig> = all.into_iter().filter(|c| valid.contains(&c.technique)).collect();
        // The curved march has no fade (validation refuses the pair).
        let fade_allowed = checked.material.silhouette != Some(crate::material::Silhouette::Curved);
        let chosen = choose(&surface, &view, author, quality.budget_px, &usable, fade_allowed).map_err(&fail)?;
        if !chosen.met {
            out.warnings.push(format!(
                "object \"{}\": no setting meets the budget of {} px (p95); the best reachable is {} at {:.3} px",
                object.name, quality.budget_px, chosen.chosen, chosen.error_px
            ));
        }
        out.objects.push(Some(chosen));
    }
    Ok(out)
}
