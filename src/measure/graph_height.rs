//! A material graph's height as the ground truth's [`HeightFunction`]: `graph::eval` (the CPU
//! interpreter the render reference runs) over bilinear reads of the graph's textures, with
//! the uv transforms in `KHR_texture_transform`'s order, so the truth is the graph's own
//! function and not a re-baked texture of it.
//!
//! The error unit of a graph height (its [`HeightFunction::texels`]) is the finest texel
//! spacing among its reads: for each texture read of size `W x H` through the uv matrix `M`
//! (identity without a `Uv` node), a step of one uv unit along u crosses `|(M00 W, M10 H)|`
//! texels and along v `|(M01 W, M11 H)|`; the unit is the largest of each over the reads
//! (bricks tiled 2x: 512 per uv unit; bumps at 6x: 1536).

use std::collections::BTreeMap;
use std::path::Path;

use glam::{Vec2, Vec4};

use crate::graph::{Expr, GraphKey, Node, Output};
use crate::material::TextureSource;
use crate::surface::heightfield::HeightFunction;
use crate::surface::texture::Texture;

/// A graph's height `h(uv)` with its bounds and texel unit.
#[derive(Clone, Debug)]
pub struct GraphHeight {
    key: GraphKey,
    uniforms: Vec<[f32; 4]>,
    /// The image of each of `key.slots` (which here are image indices).
    textures: Vec<Texture>,
    bounds: (f32, f32),
    texels: Vec2,
}

impl GraphHeight {
    /// The height of node `root` of `nodes` (a graph material validation accepted), reading
    /// `textures` (files relative to `base_dir`).
    pub fn new(
        nodes: &BTreeMap<String, Node>,
        root: &str,
        textures: &BTreeMap<String, TextureSource>,
        base_dir: &Path,
    ) -> Result<GraphHeight, String> {
        let graph = crate::graph::build(
            nodes,
            crate::graph::Outputs {
                height: Some(root),
                ..Default::default()
            },
        );
        let images = graph
            .images
            .iter()
            .map(|name| {
                let source = textures
                    .get(name)
                    .ok_or_else(|| format!("graph node reads texture \"{name}\", which `textures` lacks"))?;
                crate::render::material::load_source(source, base_dir).map_err(|e| format!("texture \"{name}\": {e}"))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let key = graph.key;
        let uniforms = graph.values;
        let range = |slot: usize| {
            images[slot]
                .texels
                .iter()
                .fold((Vec4::INFINITY, Vec4::NEG_INFINITY), |(lo, hi), t| {
                    (lo.min(Vec4::from_array(*t)), hi.max(Vec4::from_array(*t)))
                })
        };
        let (lo, hi) = crate::graph::eval::bounds(&key, Output::Height, &uniforms, &range);
        let texels = finest_texels(&key, &uniforms, &images);
        Ok(GraphHeight {
            key,
            uniforms,
            textures: images,
            bounds: (lo.x, hi.x),
            texels,
        })
    }

    /// Texture fetches one evaluation makes (what the samples view counts per height read).
    pub fn fetches(&self) -> u32 {
        self.key.fetches(Output::Height)
    }
}

/// The error unit of the module doc: per axis, the most texels per uv unit over the reads.
fn finest_texels(key: &GraphKey, uniforms: &[[f32; 4]], images: &[Texture]) -> Vec2 {
    let seen = key.reachable(Output::Height);
    let mut texels = Vec2::ZERO;
    for (i, e) in key.exprs.iter().enumerate() {
        let (true, Expr::Fetch { image, uv }) = (seen[i], e) else {
            continue;
        };
        let t = &images[key.slots[*image as usize]];
        let size = Vec2::new(t.width as f32, t.height as f32);
        let (r0, r1) = match uv.map(|h| key.exprs[h.index()]) {
            Some(Expr::Uv { uniform }) => (uniforms[uniform as usize], uniforms[uniform as usize + 1]),
            _ => ([1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]),
        };
        let along_u = (Vec2::new(r0[0], r1[0]) * size).length();
        let along_v = (Vec2::new(r0[1], r1[1]) * size).length();
        texels = texels.max(Vec2::new(along_u, along_v));
    }
    texels
}

impl HeightFunction for GraphHeight {
    fn height(&self, uv: Vec2) -> f32 {
        let sample = |slot: usize, uv: Vec2| self.textures[slot].sample_bilinear(uv);
        crate::graph::eval(&self.key, Output::Height, uv, &self.uniforms, &sample).x
    }
    fn bounds(&self) -> (f32, f32) {
        self.bounds
    }
    fn texels(&self) -> Vec2 {
        self.texels
    }
}
