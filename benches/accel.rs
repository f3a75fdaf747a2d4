//! Building the acceleration data of the searches: the max pyramid (O(N^2)), the conservative
//! cone map and the relaxed one ConeStep reads (pyramid traversals per cell), at 1024x1024
//! (goal: a cone map in at most 1 s on 2 cores) and 4096x4096 (the largest texture relief
//! accepts).

use criterion::{Criterion, criterion_group, criterion_main};
use relief::surface::{ConeMap, MaxPyramid, procedural};

fn bench(c: &mut Criterion) {
    // Bricks: flat faces and sharp mortar steps, the shape of real depth maps (flat regions
    // are where the pyramid prunes least, steps where the cones are narrowest).
    for size in [1024u32, 4096] {
        let field = procedural::heightfield(procedural::Pattern::Bricks, size);
        let pyramid = MaxPyramid::build(&field);
        let mut group = c.benchmark_group(format!("accel_{size}"));
        group.sample_size(10);
        group.bench_function("max_pyramid", |b| b.iter(|| MaxPyramid::build(&field)));
        group.bench_function("cone_map", |b| b.iter(|| ConeMap::build(&field, &pyramid)));
        group.bench_function("cone_map_relaxed", |b| {
            b.iter(|| ConeMap::build_relaxed(&field, &pyramid))
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
