//! Tangent generation cost on displaced grids of 100k, 1M and 4M triangles: the single-pass
//! Lengyel generator against the original implementation (`tests/reference/lengyel_v1.rs`, the
//! baseline, measured in the same run), and MikkTSpace (bevy_mikktspace).
//!
//! `RELIEF_BENCH_SIZES=100k,1M` picks sizes (default all three); MikkTSpace at 4M is skipped
//! unless `RELIEF_BENCH_MIKK_4M=1` (about 7 s per iteration here).

#[path = "../tests/reference/lengyel_v1.rs"]
mod reference;

use criterion::{Criterion, criterion_group, criterion_main};
use relief::surface::{TangentMethod, displaced_grid, generate_tangents, procedural};

fn bench(c: &mut Criterion) {
    // Displaced (not flat) grids so normals vary and MikkTSpace's grouping has work to do:
    // n x n cells = 2 n^2 triangles; 224 -> 100,352, 707 -> 999,698, 1414 -> 3,998,792.
    let field = procedural::heightfield(procedural::Pattern::Bumps, 256);
    let sizes = std::env::var("RELIEF_BENCH_SIZES").unwrap_or_else(|_| "100k,1M,4M".into());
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
        group.bench_function("lengyel_v1", |b| b.iter(|| reference::lengyel(&mesh)));
        if label != "4M" || std::env::var_os("RELIEF_BENCH_MIKK_4M").is_some() {
            group.bench_function("mikktspace", |b| {
                b.iter(|| generate_tangents(&mesh, TangentMethod::MikkTSpace).unwrap())
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
