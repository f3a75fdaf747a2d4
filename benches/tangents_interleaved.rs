//! Lengyel against its floor with the rows interleaved: every round times each row once, in
//! turn, so a slow phase of a shared host hits all rows alike, and each row's per-round ratio
//! to its floor is the figure to read. (`benches/tangents.rs` times one row at a time under
//! criterion; on a noisy shared host two rows measured a minute apart can differ by 2x on
//! their own, and the floor and the generator suffer differently from a busy neighbour.)
//!
//! `cargo bench --bench tangents_interleaved`; env `RELIEF_PROBE_SIZE` = 100k | 1M | 4M
//! (default 1M), `RELIEF_PROBE_ROUNDS` (default 30), `RELIEF_PROBE_ROWS` (a comma list of rows
//! to time, default all; a row whose floor is left out gets no ratio). Prints each row's
//! minimum, median and quartiles, and the median (and quartiles) of its per-round ratio to its
//! floor: `lengyel_plain_f32_owned` for the rows that take the mesh by value,
//! `lengyel_plain_f32` for `lengyel`, which copies it. The figures
//! docs/tangents.md quotes ran under `benches/tangents.sh`'s `reuse` allocator regime:
//! `GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=17179869184`.

#[path = "../tests/reference/lengyel_plain_f32.rs"]
mod reference_plain;

use relief::surface::{Mesh, TangentMethod, displaced_grid, ensure_tangents, generate_tangents, procedural};
use std::time::Instant;

/// A timed row: its name, the row it is compared with, and what it runs on its own copy of the
/// mesh.
struct Row<'a> {
    name: &'static str,
    floor: usize,
    run: Box<dyn Fn(Mesh) + 'a>,
}

fn main() {
    let size = std::env::var("RELIEF_PROBE_SIZE").unwrap_or_else(|_| "1M".into());
    // The grids of `benches/tangents.rs`: n x n cells, 2 n^2 triangles.
    let n = match size.as_str() {
        "100k" => 224,
        "1M" => 707,
        "4M" => 1414,
        other => {
            eprintln!("RELIEF_PROBE_SIZE={other}: expected 100k, 1M or 4M");
            std::process::exit(2);
        }
    };
    let rounds: usize = match std::env::var("RELIEF_PROBE_ROUNDS").map(|r| r.parse()) {
        Err(_) => 30,
        Ok(Ok(r)) if r > 0 => r,
        Ok(_) => {
            eprintln!("RELIEF_PROBE_ROUNDS: expected a positive count");
            std::process::exit(2);
        }
    };
    let field = procedural::heightfield(procedural::Pattern::Bumps, 256);
    let mesh = displaced_grid(n, &field, 0.05, 0.0);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let lengyel = |m: Mesh| drop(ensure_tangents(m, Some(TangentMethod::Lengyel)).unwrap());
    let rows = [
        Row {
            name: "lengyel_plain_f32_owned",
            floor: 0,
            run: Box::new(|m| drop(reference_plain::lengyel_plain_f32_owned(m))),
        },
        Row {
            name: "lengyel_owned",
            floor: 0,
            run: Box::new(lengyel),
        },
        Row {
            name: "lengyel_owned_1t",
            floor: 0,
            run: Box::new(|m| one.install(|| lengyel(m))),
        },
        Row {
            name: "lengyel_plain_f32",
            floor: 3,
            run: Box::new(|m| drop(reference_plain::lengyel_plain_f32(&m))),
        },
        Row {
            name: "lengyel",
            floor: 3,
            run: Box::new(|m| drop(generate_tangents(&m, TangentMethod::Lengyel).unwrap())),
        },
    ];
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("model name"))?;
            Some(line.split(':').nth(1)?.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    println!(
        "# {size} ({} triangles), {rounds} rounds, {cpu}, {} threads",
        mesh.indices.len() / 3,
        rayon::current_num_threads()
    );
    // Milliseconds per row and round; the first two rounds warm the allocator and the caches
    // and are not kept. The copying rows get the mesh by reference (their copy is timed); the
    // owned rows a clone made before the clock starts, as criterion's `iter_batched` does.
    let wanted = std::env::var("RELIEF_PROBE_ROWS").ok();
    let timed: Vec<bool> = rows
        .iter()
        .map(|r| {
            wanted
                .as_deref()
                .is_none_or(|w| w.split(',').any(|name| name.trim() == r.name))
        })
        .collect();
    if let Some(w) = &wanted
        && let Some(unknown) = w.split(',').find(|name| rows.iter().all(|r| r.name != name.trim()))
    {
        let names: Vec<&str> = rows.iter().map(|r| r.name).collect();
        eprintln!(
            "RELIEF_PROBE_ROWS: no row {unknown:?}; the rows are {}",
            names.join(", ")
        );
        std::process::exit(2);
    }
    let mut times = vec![Vec::with_capacity(rounds); rows.len()];
    for round in 0..rounds + 2 {
        for (k, row) in rows.iter().enumerate() {
            if !timed[k] {
                continue;
            }
            let input = mesh.clone();
            let start = Instant::now();
            (row.run)(input);
            if round >= 2 {
                times[k].push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    // The quartiles of a sample (rounds is at least 1).
    let quartiles = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let at = |q: usize| v[(v.len() - 1) * q / 4];
        [at(0), at(1), at(2), at(3)]
    };
    for (k, row) in rows.iter().enumerate().filter(|&(k, _)| timed[k]) {
        let [min, q1, median, q3] = quartiles(times[k].clone());
        print!(
            "{:24} min {min:7.2} ms  median {median:7.2} ms (quartiles {q1:.2}-{q3:.2})",
            row.name
        );
        if timed[row.floor] {
            let ratio: Vec<f64> = times[k].iter().zip(&times[row.floor]).map(|(a, b)| a / b).collect();
            let [_, r1, ratio, r3] = quartiles(ratio);
            print!("  ratio to {} {ratio:.3} ({r1:.3}-{r3:.3})", rows[row.floor].name);
        }
        println!();
    }
}
