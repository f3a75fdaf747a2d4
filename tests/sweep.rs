//! The sweep behind `relief sweep` and `docs/accuracy.md`: a tiny in-process run writes a CSV
//! whose every numeric column is finite, and the tables the README and `docs/accuracy.md` quote
//! are the ones code writes from the committed `docs/accuracy.csv` (`docs/budget.md`).
//! `RELIEF_UPDATE_DOCS=1 cargo test --test sweep` rewrites `docs/budget.md` after a new sweep.

use relief::measure::budget::{CsvRow, budget_markdown, cheapest_under, parse_csv};
use relief::measure::sweep::{self, CSV_HEADER, SweepConfig, technique_grid};
use relief::measure::{Surface, Technique};
use relief::render;
use relief::surface::procedural::Pattern;

/// The numeric columns of the CSV (all but `technique` and `heightmap`).
fn numeric_columns(line: &str) -> Vec<(&'static str, f64)> {
    let names: Vec<&'static str> = CSV_HEADER.split(',').collect();
    names
        .iter()
        .zip(line.split(','))
        .filter(|(name, _)| !matches!(**name, "technique" | "heightmap"))
        .map(|(name, value)| {
            let number = value
                .parse::<f64>()
                .unwrap_or_else(|e| panic!("{name} = {value:?} is not a number: {e}"));
            (*name, number)
        })
        .collect()
}

#[test]
fn a_tiny_sweep_writes_finite_columns_and_normal_mapping_fetches_nothing() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let config = SweepConfig {
        configs: technique_grid(&[(4, 4)], &[1]),
        views: vec![60.0],
        surfaces: vec![Surface::pattern(Pattern::Bumps)],
        error_size: 24,
        azimuths: 2,
        reference_grid: 16,
        timing_size: 16,
        timing_frames: 1,
    };
    let mut progress = 0;
    let result = sweep::run(gpu, &config, |_| progress += 1).expect("the sweep runs");
    assert_eq!(progress, config.len());
    assert_eq!(result.rows.len(), Technique::ALL.len(), "one row per technique");
    let csv = sweep::to_csv(&result);
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    let timed = ["time_ratio", "time_ms", "baseline_ms"];
    let mut normal_rows = 0;
    for line in lines {
        for (name, value) in numeric_columns(line) {
            if timed.contains(&name) && !gpu.timestamps {
                assert!(value.is_nan(), "{name} without timestamp queries is NaN: {line}");
            } else {
                assert!(value.is_finite(), "{name} = {value} in {line}");
            }
        }
        if line.starts_with("normal,") {
            normal_rows += 1;
            let fetches = numeric_columns(line)
                .into_iter()
                .find(|(n, _)| *n == "fetches")
                .unwrap()
                .1;
            assert_eq!(fetches, 0.0, "normal mapping reads no height: {line}");
        }
    }
    assert_eq!(normal_rows, 1);
    // Every other technique reads heights, and the tables parse what the sweep wrote.
    let rows = parse_csv(&csv).expect("the sweep's CSV parses");
    assert!(
        rows.iter()
            .filter(|r| r.technique != "normal")
            .all(|r| r.fetches() >= 1.0)
    );
    let budget = budget_markdown(&csv).expect("budget.md from the sweep");
    assert!(budget.contains("| bumps | 60 |"), "{budget}");
}

fn committed(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn docs_budget_md_is_what_code_writes_from_docs_accuracy_csv() {
    let generated = budget_markdown(&committed("docs/accuracy.csv")).expect("docs/accuracy.csv parses");
    if std::env::var_os("RELIEF_UPDATE_DOCS").is_some() {
        std::fs::write("docs/budget.md", &generated).expect("write docs/budget.md");
    }
    assert_eq!(
        committed("docs/budget.md"),
        generated,
        "docs/budget.md is stale: run RELIEF_UPDATE_DOCS=1 cargo test --test sweep"
    );
}

/// `docs/per_fetch.md`: the accuracy-per-fetch tables of the acceleration sweeps, on the
/// procedural maps (`docs/accel.csv`) and on Bevy's depth map (`docs/accel_bevy.csv`).
fn per_fetch_docs() -> String {
    let tables = |csv: &str| {
        relief::measure::budget::per_fetch_markdown(&committed(csv)).unwrap_or_else(|e| panic!("{csv}: {e}"))
    };
    let procedural = tables("docs/accel.csv");
    let bevy = tables("docs/accel_bevy.csv");
    // One page: Bevy's tables follow without their page title and note.
    let at = bevy.find("\n####").unwrap_or(bevy.len());
    procedural + &bevy[at..]
}

#[test]
fn docs_per_fetch_md_is_what_code_writes_from_the_acceleration_sweeps() {
    let generated = per_fetch_docs();
    if std::env::var_os("RELIEF_UPDATE_DOCS").is_some() {
        std::fs::write("docs/per_fetch.md", &generated).expect("write docs/per_fetch.md");
    }
    assert_eq!(
        committed("docs/per_fetch.md"),
        generated,
        "docs/per_fetch.md is stale: run RELIEF_UPDATE_DOCS=1 cargo test --test sweep"
    );
}

/// Every table row of `docs/accuracy.md` is a row of the generated tables: the budget tables of
/// `docs/accuracy.csv`, the per-row tables of Bevy's depth map from `docs/bevy.csv`, or the
/// accuracy-per-fetch tables of `docs/per_fetch.md`.
#[test]
fn docs_accuracy_md_quotes_the_generated_tables() {
    let mut generated = budget_markdown(&committed("docs/accuracy.csv")).expect("docs/accuracy.csv parses");
    generated.push_str(
        &relief::measure::budget::rows_markdown(&committed("docs/bevy.csv"), "bevy_cube_depth")
            .expect("docs/bevy.csv has Bevy's rows"),
    );
    generated.push_str(&per_fetch_docs());
    let accuracy = committed("docs/accuracy.md");
    let rows: Vec<&str> = accuracy.lines().filter(|l| l.starts_with('|')).collect();
    assert!(rows.len() > 50, "docs/accuracy.md has its tables");
    for row in rows {
        assert!(
            generated.lines().any(|l| l == row),
            "docs/accuracy.md has a table row that code does not write:\n{row}"
        );
    }
}

/// The README's "What accuracy costs" table is the 0.5-texel column of the budget table.
#[test]
fn readme_accuracy_table_matches_the_budget_table() {
    let rows = parse_csv(&committed("docs/accuracy.csv")).expect("docs/accuracy.csv parses");
    let readme = committed("README.md");
    let choice = |map: &str, view: f64| {
        cheapest_under(&rows, map, view, 0.5).unwrap_or_else(|| panic!("no choice under 0.5 for {map} {view}"))
    };
    let name = |r: &CsvRow| match r.technique.as_str() {
        "normal" => "normal mapping".to_string(),
        "occlusion" => format!("parallax occlusion, {} layers", r.samples),
        "relief" => format!("relief, {} layers + {} steps", r.samples, r.refine_steps),
        "steep" => format!("steep parallax, {} layers", r.samples),
        other => other.to_string(),
    };
    let mut expected = Vec::new();
    let ((bumps, bumps_ratio), (bricks, bricks_ratio)) = (choice("bumps", 0.0), choice("bricks", 0.0));
    assert_eq!((name(&bumps), bumps.fetches()), (name(&bricks), bricks.fetches()));
    assert_eq!(format!("{:.2}", bumps.uv_p95()), format!("{:.2}", bricks.uv_p95()));
    expected.push(format!(
        "| any map, head-on | {} | {:.2} | {bumps_ratio:.1}x, {bricks_ratio:.1}x (noise) | {:.0} |",
        name(&bumps),
        bumps.uv_p95(),
        bumps.fetches()
    ));
    for (case, map, view) in [
        ("smooth bumps, 60 degrees", "bumps", 60.0),
        ("bricks, 60 degrees", "bricks", 60.0),
        ("bricks, 75 degrees", "bricks", 75.0),
        ("bricks, 85 degrees", "bricks", 85.0),
    ] {
        let (r, ratio) = choice(map, view);
        expected.push(format!(
            "| {case} | {} | {:.2} | {ratio:.1}x | {:.0} |",
            name(&r),
            r.uv_p95(),
            r.fetches()
        ));
    }
    let table: Vec<&str> = readme
        .split("## What accuracy costs")
        .nth(1)
        .expect("the README has its accuracy section")
        .lines()
        .skip_while(|l| !l.starts_with("| case"))
        .skip(2) // the header and its rule
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table, expected, "README.md's accuracy table against docs/accuracy.csv");
}

/// The accuracy-per-fetch table compares with relief at the same mean fetches, interpolated in
/// log-log between the relief rows that bracket them, and finds the cheapest row under a target.
#[test]
fn per_fetch_table_interpolates_relief_at_equal_fetches() {
    // technique,samples,refine,view,map, mean,p95,max,rmse,ratio,fetches,pixels,no_hit,ms,base_ms,
    // p99,bad,fetches_p95,fetches_max,worst,samples_min,azimuths
    let row = |t: &str, n: u32, r: u32, mean: f64, fetches: f64| {
        format!(
            "{t},{n},{r},75,m,{mean},{mean},{mean},0.1,2,{fetches},100,0,2,1,{mean},0,{fetches},{fetches},{mean},{n},8"
        )
    };
    let csv = [
        CSV_HEADER.to_string(),
        row("relief", 8, 5, 1.0, 10.0),
        row("relief", 16, 5, 0.25, 20.0),
        row("maxmip", 32, 0, 0.05, 200f64.sqrt()),
        row("maxmip", 64, 0, 0.01, 40.0),
        row("maxmip", 8, 0, 0.2, 5.0),
    ]
    .join("\n");
    let table = relief::measure::budget::per_fetch_markdown(&csv).expect("the CSV parses");
    // sqrt(10 * 20) fetches is halfway in log-log: relief's error there is sqrt(1 * 0.25) = 0.5.
    assert!(
        table.contains("| maxmip 32 | 0.050 | 0.050 | 14.1 / 14 | 0.500 | 0.10 | 2.00 |"),
        "{table}"
    );
    assert!(
        table.contains("| maxmip 64 | 0.010 | 0.010 | 40.0 / 40 | outside relief's range | n/a |"),
        "{table}"
    );
    // Fewer fetches than relief's cheapest row: bounded by that row (relief 8+5, 1.0 at 10).
    assert!(
        table.contains("| maxmip 8 | 0.200 | 0.200 | 5.0 / 5 | fewer than relief's cheapest (relief 8+5: 1.000 at 10.0) | <= 0.20 |"),
        "{table}"
    );
    assert!(
        table.contains("| m | 75 | 0.1 | maxmip | maxmip 32 | 0.050 | 14.1 |"),
        "{table}"
    );
    assert!(
        table.contains("| m | 75 | 0.1 | relief | none measured | | |"),
        "{table}"
    );
}

/// The README's "which technique to pick" rows are rows of `docs/per_fetch.md`.
#[test]
fn readme_pick_table_quotes_the_per_fetch_tables() {
    let generated = per_fetch_docs();
    let readme = committed("README.md");
    let section = readme
        .split("### Which technique to pick")
        .nth(1)
        .expect("the README says which technique to pick");
    let rows: Vec<&str> = section
        .lines()
        .skip_while(|l| !l.starts_with("| heightmap"))
        .skip(2) // the header and its rule
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert!(rows.len() >= 4, "the pick table has its rows");
    for row in rows {
        assert!(
            generated.lines().any(|l| l == row),
            "README.md quotes a row that docs/per_fetch.md does not have:\n{row}"
        );
    }
}

/// Writes `text` as `name.ron` in a fresh folder of the test's and returns its path.
fn material_file(dir: &str, name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    path
}

/// A relief material on the bumps' heights whose height input is `height` (a texture or a graph
/// node), with `graph` as its graph.
fn bumps_material(graph: &str, height: &str) -> String {
    format!(
        r#"(
    mode: Relief,
    textures: {{ "bumps": Procedural(pattern: Bumps, output: Height) }},
    graph: {{ {graph} }},
    height: (source: Texture(texture: "{height}"), scale: 0.06, bias: -0.06),
    shading_normal: FromHeight,
    samples: (min: 8, max: 8),
    refine_steps: 5,
)"#
    )
}

/// A graph height whose function is its texture's (`a + 0`, `a * 1`) measures as the plain
/// texture does, to the digit: the same truth (graph::eval over the same bilinear reads, the
/// same bounds and texel unit), the same GPU uvs and fetches, the same image error.
#[test]
fn identity_graph_heights_measure_as_their_texture_to_the_digit() {
    let gpu = render::shared().expect("an adapter (lavapipe in CI)");
    let plain = material_file("sweep-identity", "plain", &bumps_material("", "bumps"));
    let add = material_file(
        "sweep-identity",
        "add_zero",
        &bumps_material(
            r#""t": Texture(texture: "bumps", channel: R), "zero": Scalar(0.0), "h": Add(a: "t", b: "zero"),"#,
            "h",
        ),
    );
    let mul = material_file(
        "sweep-identity",
        "times_one",
        &bumps_material(
            r#""t": Texture(texture: "bumps", channel: R), "one": Scalar(1.0), "h": Multiply(a: "one", b: "t"),"#,
            "h",
        ),
    );
    let surfaces: Vec<Surface> = [&plain, &add, &mul]
        .iter()
        .map(|p| Surface::from_material(p).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let config = SweepConfig {
        configs: sweep::only(
            technique_grid(&[(8, 8)], &[5]),
            &[Technique::Parallax, Technique::Steep, Technique::Relief],
        ),
        views: vec![60.0],
        surfaces,
        error_size: 32,
        azimuths: 2,
        reference_grid: 32,
        timing_size: 16,
        timing_frames: 1,
    };
    let result = sweep::run(gpu, &config, |_| {}).expect("the sweep runs");
    assert_eq!(result.rows.len(), 9);
    // Every column but the height map's name and the timings.
    let names: Vec<&str> = CSV_HEADER.split(',').collect();
    let untimed = |line: &str| -> String {
        names
            .iter()
            .zip(line.split(','))
            .filter(|(n, _)| !matches!(**n, "heightmap" | "time_ratio" | "time_ms" | "baseline_ms"))
            .map(|(n, v)| format!("{n}={v}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let csv = sweep::to_csv(&result);
    let lines: Vec<String> = csv.lines().skip(1).map(untimed).collect();
    let (plain_rows, graphs) = lines.split_at(3);
    for (i, graph) in graphs.iter().enumerate() {
        assert_eq!(graph, &plain_rows[i % 3], "graph row {i} against the texture's");
    }
    assert!(
        result.rows[..3].iter().all(|r| r.uv.pixels > 0 && r.uv.mean > 0.0),
        "the rows measure something: {csv}"
    );
    assert_eq!(result.units[0].1, "texels of the 256x256 height map");
    assert!(
        result.units[1]
            .1
            .starts_with("256x256 texels per uv unit (a graph height of 1 fetches"),
        "{:?}",
        result.units
    );
}

fn relief_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs")
}

/// `relief sweep --material` on the README's graph material (one view, one technique, one
/// count) measures its graph height end to end and says the error unit; cone stepping and
/// max-mip, which need one height texture, are left out rather than failing.
#[test]
fn cli_sweep_measures_a_graph_material() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep-graph-cli");
    let _ = std::fs::remove_dir_all(&out);
    let output = relief_cli(&[
        "sweep",
        "--quick",
        "--material",
        "materials/graph/bricks_detail.ron",
        "--views",
        "60",
        "--samples",
        "8",
        "--refine",
        "5",
        "--techniques",
        "relief,cone,maxmip",
        "--azimuths",
        "1",
        "--timing-frames",
        "1",
        "--timing-size",
        "16",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows = parse_csv(&csv).expect("the CSV parses");
    assert_eq!(
        rows.len(),
        1,
        "relief only (a graph height takes no cone map or pyramid):\n{csv}"
    );
    let row = &rows[0];
    assert_eq!(
        (row.technique.as_str(), row.heightmap.as_str()),
        ("relief", "bricks_detail")
    );
    // 2 fetches (bricks' alpha, bumps' red) per height read.
    assert!(row.fetches() >= 2.0, "{csv}");
    // Errors count texels of the bumps tiled 6x: 8 layers are 13 of them apart at 60 degrees
    // (0.04 tan 60 / 8 uv), so relief's p95 is of that order, not of a whole march.
    assert!(row.uv_p95().is_finite() && row.uv_p95() < 40.0, "{csv}");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("- bricks_detail: uv errors in 1536x1536 texels per uv unit (a graph height of 2 fetches"),
        "{md}"
    );
}

/// `relief tune` on a graph material: the candidates march the graph and the tuned material
/// it writes compiles (the CLI checks) with the graph kept.
#[test]
fn cli_tune_tunes_a_graph_material() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("tune-graph.ron");
    let _ = std::fs::remove_file(&out);
    let output = relief_cli(&[
        "tune",
        "materials/graph/height_max.ron",
        "--budget",
        "1",
        "--views",
        "60",
        "--azimuths",
        "1",
        "--techniques",
        "occlusion",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let chosen = stdout
        .lines()
        .find_map(|l| l.strip_prefix("chosen: "))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(chosen.starts_with("occlusion-s"), "{stdout}");
    let tuned = std::fs::read_to_string(&out).unwrap();
    assert!(tuned.contains("Max(") && tuned.contains("Occlusion"), "{tuned}");
}
