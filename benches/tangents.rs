//! Tangent generation cost on displaced grids of 100k, 1M and 4M triangles, all generators in one
//! run so their ratios are comparable: Lengyel (parallel and on one thread) against the original
//! implementation (`tests/reference/lengyel_v1.rs`), and relief's MikkTSpace port (parallel and
//! on one thread) against `bevy_mikktspace` through relief's previous wrapper
//! (`tests/reference/mikktspace_bevy.rs`).
//!
//! `lengyel_plain_f32` (`tests/reference/lengyel_plain_f32.rs`) is the floor: the textbook
//! per-triangle solve in f32 on one thread, with none of the safeguards; like `lengyel`
//! (`generate_tangents(&mesh)`) it copies the mesh into its output. `lengyel_owned` and
//! `lengyel_plain_f32_owned` are the same two taking the mesh by value (as an importer that owns
//! it calls `ensure_tangents`) and copying nothing; the clone they are handed is made untimed.
//!
//! `RELIEF_BENCH_SIZES=100k,1M` picks sizes (default all three); `RELIEF_BENCH_LENGYEL_ONLY=1`
//! skips the MikkTSpace rows; `bevy_mikktspace` at 4M is
//! skipped unless `RELIEF_BENCH_MIKK_4M=1` (about 7 s per iteration here).

#[path = "../tests/reference/lengyel_v1.rs"]
mod reference;
#[path = "../tests/reference/mikktspace_bevy.rs"]
mod reference_mikk;
#[path = "../tests/reference/lengyel_plain_f32.rs"]
mod reference_plain;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use relief::surface::{TangentMethod, displaced_grid, ensure_tangents, generate_tangents, procedural};

fn bench(c: &mut Criterion) {
    // Displaced (not flat) grids so normals vary and MikkTSpace's grouping has work to do:
    // n x n cells = 2 n^2 triangles; 224 -> 100,352, 707 -> 999,698, 1414 -> 3,998,792.
    let field = procedural::heightfield(procedural::Pattern::Bumps, 256);
    let sizes = std::env::var("RELIEF_BENCH_SIZES").unwrap_or_else(|_| "100k,1M,4M".into());
    // The single-threaded figures: the same code in a one-thread pool takes its serial path.
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for (label, n) in [("100k", 224u32), ("1M", 707), ("4M", 1414)] {
        if !sizes.split(',').any(|s| s == label) {
            continue;
        }
        let mesh = displaced_grid(n, &field, 0.05, 0.0);
        let mut group = c.benchmark_group(format!("tangents_{label}"));
        group.sample_size(10);
        group.bench_function("lengyel", |b| {
            b.iter(|| generate_tangents(&mesh, TangentMethod::Lengyel).unwrap())
        });
        group.bench_function("lengyel_1t", |b| {
            b.iter(|| one.install(|| generate_tangents(&mesh, TangentMethod::Lengyel).unwrap()))
        });
        // The owned call (`ensure_tangents(mesh, Some(..))`) extends the mesh's arrays in place.
        group.bench_function("lengyel_owned", |b| {
            b.iter_batched(
                || mesh.clone(),
                |m| ensure_tangents(m, Some(TangentMethod::Lengyel)).unwrap(),
                BatchSize::LargeInput,
            )
        });
        group.bench_function("lengyel_owned_1t", |b| {
            b.iter_batched(
                || mesh.clone(),
                |m| one.install(|| ensure_tangents(m, Some(TangentMethod::Lengyel)).unwrap()),
                BatchSize::LargeInput,
            )
        });
        group.bench_function("lengyel_v1", |b| b.iter(|| reference::lengyel(&mesh)));
        group.bench_function("lengyel_plain_f32", |b| {
            b.iter(|| reference_plain::lengyel_plain_f32(&mesh))
        });
        group.bench_function("lengyel_plain_f32_owned", |b| {
            b.iter_batched(
                || mesh.clone(),
                reference_plain::lengyel_plain_f32_owned,
                BatchSize::LargeInput,
            )
        });
        if std::env::var_os("RELIEF_BENCH_LENGYEL_ONLY").is_some() {
            group.finish();
            continue;
        }
        group.bench_function("mikktspace", |b| {
            b.iter(|| generate_tangents(&mesh, TangentMethod::MikkTSpace).unwrap())
        });
        group.bench_function("mikktspace_1t", |b| {
            b.iter(|| one.install(|| generate_tangents(&mesh, TangentMethod::MikkTSpace).unwrap()))
        });
        if label != "4M" || std::env::var_os("RELIEF_BENCH_MIKK_4M").is_some() {
            group.bench_function("mikktspace_bevy", |b| b.iter(|| reference_mikk::mikktspace(&mesh)));
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
