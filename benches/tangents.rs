//! Tangent generation cost: Lengyel vs MikkTSpace on 100k- and 1M-triangle grids.

use criterion::{Criterion, criterion_group, criterion_main};
use relief::surface::{TangentMethod, displaced_grid, generate_tangents, procedural};

fn bench(c: &mut Criterion) {
    // Displaced (not flat) grids so normals vary and MikkTSpace's grouping has work to do:
    // n x n cells = 2 n^2 triangles; 224 -> 100,352 and 707 -> 999,698 triangles.
    let field = procedural::heightfield(procedural::Pattern::Bumps, 256);
    for (label, n) in [("100k", 224u32), ("1M", 707)] {
        let mesh = displaced_grid(n, &field, 0.05, 0.0);
        let mut group = c.benchmark_group(format!("tangents_{label}"));
        group.sample_size(10);
        for (name, method) in [
            ("lengyel", TangentMethod::Lengyel),
            ("mikktspace", TangentMethod::MikkTSpace),
        ] {
            group.bench_function(name, |b| b.iter(|| generate_tangents(&mesh, method).unwrap()));
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
