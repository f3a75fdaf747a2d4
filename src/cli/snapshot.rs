//! `relief snapshot`: write a team's snapshot references, or check against them in CI.

use std::path::PathBuf;

use relief::emit::Target;
use relief::testing::{Mode, Options, Status, run};

#[derive(Clone, Debug, clap::Args)]
pub struct SnapshotArgs {
    /// A folder of materials (`.ron`, subfolders included), or a scene file (`.ron`): every
    /// permutation it needs.
    #[arg(value_name = "DIR|SCENE.ron")]
    pub source: PathBuf,
    /// Snapshot folder: NAME.wgsl, NAME.layout.ron, the --targets files and NAME@VIEW.png.
    #[arg(short, long, value_name = "SNAPSHOTS")]
    pub output: PathBuf,
    /// Compare with the folder instead of writing it: exit 1 when anything changed, is new or
    /// is gone (changed renders leave NAME@VIEW-actual.png and NAME@VIEW-difference.png).
    #[arg(long)]
    pub check: bool,
    /// Views rendered on the quad, degrees from its normal, in [0, 90).
    #[arg(long, value_delimiter = ',', default_values_t = relief::testing::DEFAULT_VIEWS, allow_negative_numbers = true)]
    pub views: Vec<f32>,
    /// Back ends snapshotted besides WGSL: spirv, glsl, hlsl, msl (comma-separated).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub targets: Vec<Target>,
    /// Snapshot shader text and layouts only: no renders, no GPU needed.
    #[arg(long, conflicts_with = "views")]
    pub no_renders: bool,
    /// Print every render's covered-pixel statistics against its reference, changed or not
    /// (how much of its tolerance another adapter uses).
    #[arg(long)]
    pub stats: bool,
}

/// Runs `relief snapshot`. Returns false when `--check` found a difference.
pub fn run_snapshot(args: &SnapshotArgs) -> Result<bool, String> {
    if !args.source.exists() {
        return Err(format!("{}: no such folder or scene file", args.source.display()));
    }
    if args.check && !args.output.is_dir() {
        return Err(format!(
            "{}: no snapshot folder to check against (run without --check to write it)",
            args.output.display()
        ));
    }
    let options = Options {
        views: if args.no_renders {
            Vec::new()
        } else {
            args.views.clone()
        },
        targets: args.targets.clone(),
    };
    if !options.views.is_empty() {
        let gpu = relief::render::shared().map_err(|e| e.to_string())?;
        eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    }
    let mode = if args.check { Mode::Check } else { Mode::Write };
    let outcomes = run(&args.source, &args.output, &options, mode)?;
    let mut differ = 0;
    for outcome in &outcomes {
        let (name, permutation) = (&outcome.name, &outcome.permutation);
        if let (true, Some(d)) = (args.stats, &outcome.render_diff) {
            println!(
                "stats: {name}: covered {} mismatch {} mean {:.2e} p99 {:.2e} max {:.2e} tile bias {:.2e} clusters {}",
                d.covered, d.coverage_mismatch, d.mean, d.p99, d.max, d.tile_bias, d.clusters
            );
        }
        match (&outcome.status, mode) {
            (Status::Unchanged, _) => {}
            (Status::New, Mode::Write) => eprintln!("wrote {name} ({permutation})"),
            (Status::Changed(_), Mode::Write) => eprintln!("updated {name} ({permutation})"),
            (Status::Removed, Mode::Write) => {
                eprintln!("stale {name}: no permutation writes it any more (delete it if that is intended)")
            }
            (Status::New, Mode::Check) => {
                differ += 1;
                println!("new: {name} ({permutation}): no reference (run without --check to write it)");
            }
            (Status::Changed(how), Mode::Check) => {
                differ += 1;
                println!("changed: {name} ({permutation})");
                for line in how.lines() {
                    println!("  {line}");
                }
            }
            (Status::Removed, Mode::Check) => {
                differ += 1;
                println!("removed: {name}: no permutation writes it any more");
            }
        }
    }
    let total = outcomes.iter().filter(|o| o.status != Status::Removed).count();
    if args.check {
        eprintln!("{} of {total} snapshots in {} differ", differ, args.output.display());
    } else {
        let unchanged = outcomes.iter().filter(|o| o.status == Status::Unchanged).count();
        eprintln!("{total} snapshots in {} ({unchanged} unchanged)", args.output.display());
    }
    Ok(differ == 0)
}
