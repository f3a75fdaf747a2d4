//! Every structural permutation of `relief::plan::permutations` plans, composes and validates.

use std::collections::BTreeSet;
use std::time::Instant;

#[test]
fn every_structural_permutation_compiles() {
    let start = Instant::now();
    let enumeration = relief::plan::permutations::enumerate();
    assert!(
        !enumeration.rejected.is_empty(),
        "the enumeration must exercise the rules that reject by design"
    );
    let permutations = relief::all_structural_permutations();
    assert_eq!(permutations.len(), enumeration.accepted.len());
    let mut keys = BTreeSet::new();
    let mut failures = Vec::new();
    for (description, checked, needs) in &permutations {
        match relief::compile_checked(checked, *needs, "permutation.ron") {
            Ok(compiled) => {
                keys.insert(compiled.key());
            }
            Err(error) => failures.push(format!("{description}: {error}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} permutations failed:\n{}",
        failures.len(),
        permutations.len(),
        failures.join("\n")
    );
    // Every axis must reach the plan: far fewer keys than permutations would mean a lost axis.
    for needle in [
        ".nmap-os-rg-gd",
        ".nmap-ws",
        ".hconst",
        "-depth",
        ".lt",
        ".lw3",
        ".refl",
        ".dbg-uv",
        ".dbg-normal",
        ".dbg-samples",
        "relief-",
        "offset.",
    ] {
        assert!(
            keys.iter().any(|k| k.contains(needle)),
            "no permutation key contains {needle}"
        );
    }
    println!(
        "covered {} permutations ({} distinct keys), {} rejected by design, in {:.1?}",
        permutations.len(),
        keys.len(),
        enumeration.rejected.len(),
        start.elapsed()
    );
}
