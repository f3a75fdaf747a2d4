//! Compile-time cost: material text -> validated WGSL, and -> SPIR-V, per permutation.
//!
//! One representative material per technique (built in code, so the set is the same on every
//! checkout), then every file in `materials/`. SPIR-V is written from the validated module with
//! naga's default options, as an engine targeting Vulkan would.

use std::path::Path;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use relief::SceneNeeds;
use relief::measure::{Output, Surface, Technique, TechniqueConfig, material_source};
use relief::surface::procedural::Pattern;

fn spirv(compiled: &relief::Compiled) -> Vec<u32> {
    naga::back::spv::write_vec(
        &compiled.module,
        &compiled.info,
        &naga::back::spv::Options::default(),
        None,
    )
    .expect("a validated module writes SPIR-V")
}

fn representative() -> Vec<(String, String)> {
    Technique::ALL
        .iter()
        .map(|&technique| {
            let config = TechniqueConfig::fixed(technique, 32, 5);
            (
                config.label(),
                material_source(&config, &Surface::pattern(Pattern::Bricks), Output::Shaded),
            )
        })
        .collect()
}

fn files() -> Vec<(String, String)> {
    relief::material::ron_files(Path::new("materials"))
        .expect("run from the crate root: materials/ is read")
        .into_iter()
        .map(|p| {
            (
                p.file_stem().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let needs = SceneNeeds::default();
    let base = Path::new("materials");
    for (group_name, set) in [("technique", representative()), ("materials", files())] {
        let mut group = c.benchmark_group(format!("{group_name}/wgsl"));
        for (name, source) in &set {
            group.bench_with_input(BenchmarkId::from_parameter(name), source, |b, source| {
                b.iter(|| {
                    relief::compile_str(source, name, base, needs)
                        .expect("compiles")
                        .wgsl
                        .len()
                })
            });
        }
        group.finish();
        let mut group = c.benchmark_group(format!("{group_name}/spirv"));
        for (name, source) in &set {
            group.bench_with_input(BenchmarkId::from_parameter(name), source, |b, source| {
                b.iter(|| spirv(&relief::compile_str(source, name, base, needs).expect("compiles")).len())
            });
        }
        group.finish();
    }
    // The whole folder in one go: what `relief compile materials -o out` costs, less the I/O.
    let all = files();
    let mut group = c.benchmark_group("all_materials");
    group.bench_function("wgsl", |b| {
        b.iter(|| {
            all.iter()
                .map(|(name, source)| {
                    relief::compile_str(source, name, base, needs)
                        .expect("compiles")
                        .wgsl
                        .len()
                })
                .sum::<usize>()
        })
    });
    group.bench_function("spirv", |b| {
        b.iter(|| {
            all.iter()
                .map(|(name, source)| spirv(&relief::compile_str(source, name, base, needs).expect("compiles")).len())
                .sum::<usize>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
