//! The tables `docs/accuracy.md` and the README quote, written by code from `sweep.csv`: which
//! technique is cheapest under each uv error budget, the key rows at 60 and 85 degrees, and
//! relief's refinement at 16 layers. `relief sweep` writes them as `budget.md` beside the CSV;
//! they are computed from the CSV text (not the in-memory rows), so the committed
//! `docs/accuracy.csv` regenerates exactly the committed `docs/budget.md`.

use std::fmt::Write as _;

use super::sweep::{CSV_HEADER, FULL_REFINE_SWEEP_SAMPLES};

/// The uv p95 budgets of the table, in texels.
pub const BUDGETS: [f64; 4] = [0.25, 0.5, 1.0, 2.0];
/// The view angles of the key-row tables, in degrees.
pub const KEY_VIEWS: [f64; 2] = [60.0, 85.0];
/// The sample counts of the key-row tables (relief with [`super::sweep::FULL_RELIEF_REFINE`] steps).
pub const KEY_SAMPLES: [u32; 3] = [8, 32, 128];
/// The view angles of the refinement table, in degrees.
pub const REFINE_VIEWS: [f64; 3] = [30.0, 60.0, 85.0];

/// One line of `sweep.csv`, every column as a number except the names.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvRow {
    /// The technique's CSV name (`normal`, `relief`...).
    pub technique: String,
    /// Most layers (0 where the technique does not march).
    pub samples: u32,
    /// Fewest layers (equal to `samples` for a fixed count).
    pub samples_min: u32,
    /// Refinement steps of relief and cone stepping (0 for every other technique).
    pub refine_steps: u32,
    /// View angle from the normal, in degrees.
    pub view_deg: f64,
    /// The height map's name (`bumps`, `bricks`).
    pub heightmap: String,
    /// The numeric columns after `heightmap`, in [`CSV_HEADER`] order: `uv_err_mean`,
    /// `uv_err_p95`, `uv_err_max`, `image_rmse`, `time_ratio`, `fetches`, `uv_pixels`,
    /// `uv_no_hit`, `time_ms`, `baseline_ms`.
    pub values: [f64; 10],
    /// The columns after those (`uv_err_p99`, `uv_bad_frac`, `fetches_p95`, `fetches_max`,
    /// `uv_err_worst_azimuth`, `azimuths`), by name.
    pub tail: Vec<(String, f64)>,
}

impl CsvRow {
    /// Mean uv error, texels.
    pub fn uv_mean(&self) -> f64 {
        self.values[0]
    }
    /// 95th percentile uv error, texels.
    pub fn uv_p95(&self) -> f64 {
        self.values[1]
    }
    /// Largest uv error, texels.
    pub fn uv_max(&self) -> f64 {
        self.values[2]
    }
    /// Image RMSE against displaced geometry.
    pub fn image_rmse(&self) -> f64 {
        self.values[3]
    }
    /// Median GPU time over the texture-only baseline timed next to it.
    pub fn time_ratio(&self) -> f64 {
        self.values[4]
    }
    /// Mean height fetches per pixel.
    pub fn fetches(&self) -> f64 {
        self.values[5]
    }
    /// Median GPU time, ms.
    pub fn time_ms(&self) -> f64 {
        self.values[8]
    }
    /// Median GPU time of the texture-only baseline, ms.
    pub fn baseline_ms(&self) -> f64 {
        self.values[9]
    }

    /// A column after the first fifteen, by name (NaN if the CSV lacks it).
    pub fn column(&self, name: &str) -> f64 {
        self.tail.iter().find(|(n, _)| n == name).map_or(f64::NAN, |(_, v)| *v)
    }

    /// The permutation as the tables name it: `normal`, `steep 8`, `relief 16+5`.
    pub fn label(&self) -> String {
        let samples = if self.samples_min != self.samples {
            format!("{}..{}", self.samples_min, self.samples)
        } else {
            self.samples.to_string()
        };
        match self.technique.as_str() {
            "relief" | "cone" => format!("{} {samples}+{}", self.technique, self.refine_steps),
            "steep" | "occlusion" | "maxmip" => format!("{} {samples}", self.technique),
            other => other.to_string(),
        }
    }
}

/// Parses `sweep.csv` text (its header must be [`CSV_HEADER`]).
pub fn parse_csv(text: &str) -> Result<Vec<CsvRow>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    if header != CSV_HEADER.split(',').collect::<Vec<_>>() {
        return Err("not a sweep CSV: the first line is not the sweep header".into());
    }
    lines
        .enumerate()
        .filter(|(_, line)| !line.is_empty())
        .map(|(i, line)| {
            let line_no = i + 2;
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != header.len() {
                return Err(format!(
                    "line {line_no}: {} columns, expected {}",
                    fields.len(),
                    header.len()
                ));
            }
            let number = |column: usize| {
                fields[column]
                    .parse::<f64>()
                    .map_err(|e| format!("line {line_no}, column {}: {e}", column + 1))
            };
            let count = |column: usize| {
                fields[column]
                    .parse::<u32>()
                    .map_err(|e| format!("line {line_no}, column {}: {e}", column + 1))
            };
            let mut values = [0.0; 10];
            for (k, value) in values.iter_mut().enumerate() {
                *value = number(5 + k)?;
            }
            let samples_min = header.iter().position(|h| *h == "samples_min").map_or(Ok(0), count)?;
            let tail = (15..header.len())
                .filter(|&c| header[c] != "samples_min")
                .map(|c| Ok((header[c].to_string(), number(c)?)))
                .collect::<Result<Vec<_>, String>>()?;
            Ok(CsvRow {
                technique: fields[0].to_string(),
                samples: count(1)?,
                samples_min,
                refine_steps: count(2)?,
                view_deg: number(3)?,
                heightmap: fields[4].to_string(),
                values,
                tail,
            })
        })
        .collect()
}

/// Values in order of first appearance.
fn distinct<T: PartialEq + Clone>(values: impl Iterator<Item = T>) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for v in values {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => (values[n / 2 - 1] + values[n / 2]) / 2.0,
    }
}

/// The rows of one height map and view, with the median of their baselines: the time ratio the
/// tables rank by is `time_ms` over that median (less noisy on a shared CPU than the ratio to
/// the baseline timed next to each row).
fn group<'a>(rows: &'a [CsvRow], heightmap: &str, view_deg: f64) -> (Vec<&'a CsvRow>, f64) {
    let here: Vec<&CsvRow> = rows
        .iter()
        .filter(|r| r.heightmap == heightmap && r.view_deg == view_deg)
        .collect();
    let baseline = median(here.iter().map(|r| r.baseline_ms()).collect());
    (here, baseline)
}

/// The cheapest row (by time over the median baseline of its height map and view) whose uv
/// p95 is under `budget` texels, with that ratio; `None` when no row is under it.
pub fn cheapest_under(rows: &[CsvRow], heightmap: &str, view_deg: f64, budget: f64) -> Option<(CsvRow, f64)> {
    let (here, baseline) = group(rows, heightmap, view_deg);
    here.into_iter()
        .filter(|r| r.uv_p95() < budget)
        .map(|r| (r, r.time_ms() / baseline))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, ratio)| (r.clone(), ratio))
}

/// `budget.md`: the budget table, the key rows and the refinement table of a sweep's CSV.
pub fn budget_markdown(csv: &str) -> Result<String, String> {
    let rows = parse_csv(csv)?;
    let maps = distinct(rows.iter().map(|r| r.heightmap.clone()));
    let views = distinct(rows.iter().map(|r| r.view_deg));
    let mut s = String::from(
        "# Error budgets\n\nWritten by `relief sweep` from `sweep.csv`; `docs/accuracy.md` and the README quote \
         these tables.\n\n## Which technique for which error budget\n\nCheapest permutation (by time ratio to \
         the median baseline) whose uv p95 is under the budget:\n\n| heightmap | view |",
    );
    for budget in BUDGETS {
        let _ = write!(s, " p95 < {budget} |");
    }
    s.push_str("\n|---|---:|");
    s.push_str(&"---|".repeat(BUDGETS.len()));
    s.push('\n');
    for map in &maps {
        for &view in &views {
            let _ = write!(s, "| {map} | {view} |");
            for budget in BUDGETS {
                match cheapest_under(&rows, map, view, budget) {
                    Some((r, ratio)) => {
                        let _ = write!(
                            s,
                            " {} ({:.2}, {ratio:.2}x, {:.0} fetches) |",
                            r.label(),
                            r.uv_p95(),
                            r.fetches()
                        );
                    }
                    None => s.push_str(" none |"),
                }
            }
            s.push('\n');
        }
    }

    s.push_str("\n## Key rows\n");
    let keys = key_permutations();
    for view in KEY_VIEWS.into_iter().filter(|v| views.contains(v)) {
        for map in &maps {
            let (here, baseline) = group(&rows, map, view);
            let _ = write!(
                s,
                "\n#### {map}, {view} degrees\n\n| permutation | uv mean | uv p95 | uv max | image RMSE | time ratio | \
                 ratio (median baseline) | fetches |\n|---|---:|---:|---:|---:|---:|---:|---:|\n"
            );
            for key in &keys {
                let Some(r) = here.iter().find(|r| &r.label() == key) else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| {key} | {:.3} | {:.3} | {:.2} | {:.4} | {:.2} | {:.2} | {:.1} |",
                    r.uv_mean(),
                    r.uv_p95(),
                    r.uv_max(),
                    r.image_rmse(),
                    r.time_ratio(),
                    r.time_ms() / baseline,
                    r.fetches()
                );
            }
        }
    }

    let is_refine_row = |r: &&CsvRow| r.technique == "relief" && r.samples == FULL_REFINE_SWEEP_SAMPLES;
    let mut steps = distinct(rows.iter().filter(is_refine_row).map(|r| r.refine_steps));
    steps.sort_unstable();
    if !steps.is_empty() {
        let _ = write!(
            s,
            "\n#### Relief refinement at {FULL_REFINE_SWEEP_SAMPLES} layers\n\n| heightmap | view |"
        );
        for step in &steps {
            let _ = write!(s, " r={step} |");
        }
        s.push_str("\n|---|---:|");
        s.push_str(&"---:|".repeat(steps.len()));
        s.push('\n');
        for map in &maps {
            for view in REFINE_VIEWS.into_iter().filter(|v| views.contains(v)) {
                let _ = write!(s, "| {map} | {view} |");
                for step in &steps {
                    match rows
                        .iter()
                        .filter(is_refine_row)
                        .find(|r| &r.heightmap == map && r.view_deg == view && r.refine_steps == *step)
                    {
                        Some(r) => {
                            let _ = write!(s, " {:.3} |", r.uv_p95());
                        }
                        None => s.push_str(" |"),
                    }
                }
                s.push('\n');
            }
        }
    }
    Ok(s)
}

/// The permutations of the key-row tables, as [`CsvRow::label`] names them.
fn key_permutations() -> Vec<String> {
    let mut keys: Vec<String> = ["normal", "parallax", "parallax_limited"].map(String::from).to_vec();
    for technique in ["steep", "occlusion"] {
        keys.extend(KEY_SAMPLES.iter().map(|n| format!("{technique} {n}")));
    }
    keys.extend(
        KEY_SAMPLES
            .iter()
            .map(|n| format!("relief {n}+{}", super::sweep::FULL_RELIEF_REFINE)),
    );
    keys
}

/// Every row of one height map as a table, view by view: the error's mean and tail over all
/// azimuths, the worst azimuth, the fetches and the time ratio to the median baseline. This is
/// the table of a user's own map (`relief sweep --material`), and of Bevy's in `docs/accuracy.md`.
pub fn rows_markdown(csv: &str, heightmap: &str) -> Result<String, String> {
    let rows = parse_csv(csv)?;
    let views = distinct(rows.iter().filter(|r| r.heightmap == heightmap).map(|r| r.view_deg));
    if views.is_empty() {
        return Err(format!("the sweep has no rows for height map `{heightmap}`"));
    }
    let mut s = String::new();
    for view in views {
        let (here, baseline) = group(&rows, heightmap, view);
        let _ = write!(
            s,
            "\n#### {heightmap}, {view} degrees\n\n| permutation | uv mean | uv p95 | uv p99 | > 1 texel | worst azimuth (mean) | \
             fetches mean / p95 / max | ratio (median baseline) |\n|---|---:|---:|---:|---:|---:|---:|---:|\n"
        );
        for r in here {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} | {:.2} | {:.1}% | {:.3} | {:.1} / {:.0} / {:.0} | {:.2} |",
                r.label(),
                r.uv_mean(),
                r.uv_p95(),
                r.column("uv_err_p99"),
                100.0 * r.column("uv_bad_frac"),
                r.column("uv_err_worst_azimuth"),
                r.fetches(),
                r.column("fetches_p95"),
                r.column("fetches_max"),
                r.time_ms() / baseline
            );
        }
    }
    Ok(s)
}

/// The mean-error targets of the accuracy-per-fetch tables: (view, mean uv error in texels),
/// the goals of issue #12 (at most 9 and 12 mean fetches for them on Bevy's depth map).
pub const PER_FETCH_TARGETS: [(f64, f64); 2] = [(75.0, 0.1), (85.0, 0.25)];

/// Relief's mean error at a row's mean fetches.
enum ReliefAt {
    /// Interpolated in log-log between the two relief rows whose fetches bracket it.
    Equal(f64),
    /// The row fetches less than relief's cheapest row (label, fetches, mean error): relief at
    /// equal fetches would have fewer layers, so its error is at least about that row's.
    Below(String, f64, f64),
    /// No relief row, or more fetches than relief's most expensive row.
    Outside,
}

/// Relief's error at `fetches` mean fetches, from relief's fixed-count rows of `refine` steps.
fn relief_at(here: &[&CsvRow], refine: u32, fetches: f64) -> ReliefAt {
    let mut relief: Vec<(f64, f64, String)> = here
        .iter()
        .filter(|r| r.technique == "relief" && r.refine_steps == refine && r.samples_min == r.samples)
        .map(|r| (r.fetches(), r.uv_mean(), r.label()))
        .filter(|(f, e, _)| *f > 0.0 && *e > 0.0)
        .collect();
    relief.sort_by(|a, b| a.0.total_cmp(&b.0));
    match relief.first() {
        None => return ReliefAt::Outside,
        Some((f, e, label)) if fetches < *f => return ReliefAt::Below(label.clone(), *f, *e),
        Some(_) => {}
    }
    let Some(pair) = relief.windows(2).find(|w| w[0].0 <= fetches && fetches <= w[1].0) else {
        return match relief.last() {
            Some((f, e, _)) if *f == fetches => ReliefAt::Equal(*e),
            _ => ReliefAt::Outside,
        };
    };
    let (a, b) = ((pair[0].0, pair[0].1), (pair[1].0, pair[1].1));
    if a.0 == b.0 {
        return ReliefAt::Equal(a.1.min(b.1));
    }
    let t = (fetches.ln() - a.0.ln()) / (b.0.ln() - a.0.ln());
    ReliefAt::Equal((a.1.ln() + t * (b.1.ln() - a.1.ln())).exp())
}

/// `per_fetch.md`: accuracy per fetch. For every height map and view, each permutation's mean
/// error and fetches beside relief's mean error at the same mean fetches (log-log interpolation
/// between relief's rows at the refinement count nearest 5), and the ratio of the two (a bound,
/// `<= r`, for rows that fetch less than relief's cheapest row); then, for
/// the [`PER_FETCH_TARGETS`], the fewest mean fetches with which each technique reaches the
/// target mean error.
pub fn per_fetch_markdown(csv: &str) -> Result<String, String> {
    let rows = parse_csv(csv)?;
    let maps = distinct(rows.iter().map(|r| r.heightmap.clone()));
    let views = distinct(rows.iter().map(|r| r.view_deg));
    let refine = distinct(rows.iter().filter(|r| r.technique == "relief").map(|r| r.refine_steps))
        .into_iter()
        .min_by_key(|s| s.abs_diff(super::sweep::FULL_RELIEF_REFINE));
    let mut s = String::from(
        "# Accuracy per fetch\n\nWritten by `relief sweep` from `sweep.csv`. Relief at equal fetches is relief's \
         mean uv error interpolated (log-log) between its two rows whose mean fetches bracket the row's; \
         ratio = the row's mean error over it (under 1/3 is the goal of the acceleration searches).\n",
    );
    for map in &maps {
        for &view in &views {
            let (here, baseline) = group(&rows, map, view);
            let marching: Vec<&&CsvRow> = here.iter().filter(|r| r.fetches() > 0.0 && r.samples > 0).collect();
            if marching.is_empty() {
                continue;
            }
            let _ = write!(
                s,
                "\n#### {map}, {view} degrees: error per fetch\n\n| permutation | uv mean | uv p95 | fetches mean / p95 | \
                 relief at equal fetches | ratio | time (median baseline) |\n|---|---:|---:|---:|---:|---:|---:|\n"
            );
            for r in marching {
                let at = refine.map_or(ReliefAt::Outside, |k| relief_at(&here, k, r.fetches()));
                let (at_text, ratio) = match at {
                    ReliefAt::Equal(e) => (format!("{e:.3}"), format!("{:.2}", r.uv_mean() / e)),
                    ReliefAt::Below(label, f, e) => (
                        format!("fewer than relief's cheapest ({label}: {e:.3} at {f:.1})"),
                        format!("<= {:.2}", r.uv_mean() / e),
                    ),
                    ReliefAt::Outside => ("outside relief's range".to_string(), "n/a".to_string()),
                };
                let _ = writeln!(
                    s,
                    "| {} | {:.3} | {:.3} | {:.1} / {:.0} | {at_text} | {ratio} | {:.2} |",
                    r.label(),
                    r.uv_mean(),
                    r.uv_p95(),
                    r.fetches(),
                    r.column("fetches_p95"),
                    r.time_ms() / baseline
                );
            }
        }
    }
    let targets: Vec<(f64, f64)> = PER_FETCH_TARGETS
        .into_iter()
        .filter(|(v, _)| views.contains(v))
        .collect();
    if !targets.is_empty() {
        s.push_str(
            "\n#### Fewest mean fetches for a mean error target\n\n| heightmap | view | target (texels) | technique | \
             cheapest row | uv mean | fetches |\n|---|---:|---:|---|---|---:|---:|\n",
        );
        let techniques = distinct(rows.iter().filter(|r| r.samples > 0).map(|r| r.technique.clone()));
        for map in &maps {
            for &(view, target) in &targets {
                let (here, _) = group(&rows, map, view);
                for technique in &techniques {
                    let best = here
                        .iter()
                        .filter(|r| &r.technique == technique && r.uv_mean() <= target)
                        .min_by(|a, b| a.fetches().total_cmp(&b.fetches()));
                    match best {
                        Some(r) => {
                            let _ = writeln!(
                                s,
                                "| {map} | {view} | {target} | {technique} | {} | {:.3} | {:.1} |",
                                r.label(),
                                r.uv_mean(),
                                r.fetches()
                            );
                        }
                        None => {
                            let _ = writeln!(s, "| {map} | {view} | {target} | {technique} | none measured | | |");
                        }
                    }
                }
            }
        }
    }
    Ok(s)
}
