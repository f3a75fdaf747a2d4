//! Every target of every permutation and every example material, checked by independent tools:
//! SPIR-V by `spirv-val`, both GLSL stages by `glslangValidator`, the WGSL re-parsed and
//! validated by naga, HLSL and MSL written without error.
//!
//! naga checks run on every distinct permutation. The external tools cost a process start per
//! file (about 0.1 s of CPU for glslang), so they run on every example material and on a
//! deterministic stratified subset of the permutations: every distinct key component (mode, uv
//! search, normal source and map variant, height read, texture count, lighting space and light
//! count, reflections, debug view) in at least one module, plus every `STRIDE`th distinct key in
//! sorted order. `RELIEF_ALL_TARGETS=1` runs the tools on every permutation.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use relief::emit::{Target, write_target};

const STRIDE: usize = 16;

/// One external validation: what it checks, and the command line.
struct Job {
    what: String,
    program: &'static str,
    args: Vec<String>,
}

fn require_tool(program: &str, package: &str) {
    match Command::new(program).arg("--version").output() {
        Ok(_) => {}
        Err(error) => panic!(
            "`{program}` cannot be run ({error}): install it, e.g. `apt-get install -y {package}` \
             (spirv-val is in spirv-tools, glslangValidator in glslang-tools); this test does not skip"
        ),
    }
}

/// Runs the jobs two at a time; returns the failures with the tool's output.
fn run_parallel(jobs: &[Job]) -> Vec<String> {
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let output = Command::new(job.program)
                        .args(&job.args)
                        .output()
                        .expect("the tool ran a moment ago");
                    if !output.status.success() {
                        failures.lock().unwrap().push(format!(
                            "{} rejected {}:\n{}{}",
                            job.program,
                            job.what,
                            String::from_utf8_lossy(&output.stdout),
                            String::from_utf8_lossy(&output.stderr)
                        ));
                    }
                }
            });
        }
    });
    failures.into_inner().unwrap()
}

/// Writes every target of `compiled` into `dir` as `stem` + suffix and checks WGSL, HLSL and
/// MSL in-process; returns the external jobs for SPIR-V and GLSL.
fn write_and_check(
    compiled: &relief::Compiled,
    what: &str,
    dir: &Path,
    stem: &str,
    external: bool,
) -> Result<Vec<Job>, String> {
    let mut jobs = Vec::new();
    for target in Target::ALL {
        let files = write_target(compiled, target).map_err(|e| format!("{what}: {target:?}: {e}"))?;
        assert!(!files.is_empty(), "{what}: {target:?} wrote nothing");
        for (suffix, bytes) in files {
            match target {
                Target::Wgsl => {
                    let text = String::from_utf8(bytes).map_err(|e| format!("{what}: WGSL is not UTF-8: {e}"))?;
                    let module = naga::front::wgsl::parse_str(&text)
                        .map_err(|e| format!("{what}: naga re-parse of the WGSL: {}", e.emit_to_string(&text)))?;
                    relief::emit::validate(&module)
                        .map_err(|e| format!("{what}: naga re-validation of the WGSL: {}", e.emit_to_string(&text)))?;
                }
                Target::Hlsl | Target::Msl => {
                    let text = String::from_utf8(bytes).map_err(|e| format!("{what}: {target:?} is not UTF-8: {e}"))?;
                    for entry in ["vs_main", "fs_main"] {
                        if !text.contains(entry) {
                            return Err(format!("{what}: {target:?} has no entry point {entry}"));
                        }
                    }
                }
                Target::Spirv | Target::Glsl if external => {
                    let path = dir.join(format!("{stem}{suffix}"));
                    std::fs::write(&path, &bytes).unwrap();
                    let file = path.display().to_string();
                    let what = format!("{what} ({file})");
                    jobs.push(if target == Target::Spirv {
                        Job {
                            what,
                            program: "spirv-val",
                            args: vec!["--target-env".into(), "vulkan1.0".into(), file],
                        }
                    } else {
                        let stage = if suffix.starts_with(".vert") { "vert" } else { "frag" };
                        let spv = format!("{file}.spv");
                        Job {
                            what,
                            program: "glslangValidator",
                            args: ["-V", "--target-env", "vulkan1.0", "-S", stage, &file, "-o", &spv]
                                .map(String::from)
                                .to_vec(),
                        }
                    });
                }
                Target::Spirv | Target::Glsl => {}
            }
        }
    }
    Ok(jobs)
}

/// The stratified subset: keys covering every key component, plus every STRIDE-th key.
fn stratified(keys: &BTreeSet<String>) -> BTreeSet<String> {
    let mut covered = BTreeSet::new();
    let mut chosen = BTreeSet::new();
    for (i, key) in keys.iter().enumerate() {
        let parts: Vec<&str> = key.split(['.', '-']).collect();
        let new = parts.iter().any(|p| !covered.contains(*p));
        if new || i % STRIDE == 0 {
            covered.extend(parts.iter().map(|p| p.to_string()));
            chosen.insert(key.clone());
        }
    }
    chosen
}

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relief-targets-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn every_target_validates() {
    require_tool("spirv-val", "spirv-tools");
    require_tool("glslangValidator", "glslang-tools");
    let start = Instant::now();
    let all = std::env::var("RELIEF_ALL_TARGETS").is_ok_and(|v| v == "1");
    let dir = temp_dir();
    let mut failures = Vec::new();
    let mut jobs = Vec::new();

    // The example materials: every target, every tool.
    let materials = relief::material::ron_files("materials".as_ref()).unwrap();
    assert!(materials.len() >= 16, "the example materials are missing");
    for path in &materials {
        let compiled =
            relief::compile_file(path, Default::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let stem = format!("material-{}", compiled.plan.name);
        match write_and_check(
            &compiled,
            &format!("{} [{}]", path.display(), compiled.key()),
            &dir,
            &stem,
            true,
        ) {
            Ok(more) => jobs.extend(more),
            Err(e) => failures.push(e),
        }
    }

    // Every permutation: equal keys are equal modules, so each distinct key is written once.
    let permutations = relief::all_structural_permutations();
    let mut by_key: BTreeMap<String, (String, relief::Compiled)> = BTreeMap::new();
    for (description, checked, needs) in &permutations {
        match relief::compile_checked(checked, *needs, "permutation.ron") {
            Ok(compiled) => {
                by_key
                    .entry(compiled.key().to_string())
                    .or_insert_with(|| (description.clone(), compiled));
            }
            Err(e) => failures.push(format!("{description}: {e}")),
        }
    }
    let keys: BTreeSet<String> = by_key.keys().cloned().collect();
    let subset = if all { keys.clone() } else { stratified(&keys) };
    for (i, (key, (description, compiled))) in by_key.iter().enumerate() {
        match write_and_check(
            compiled,
            &format!("permutation {key} ({description})"),
            &dir,
            &format!("p{i}"),
            subset.contains(key),
        ) {
            Ok(more) => jobs.extend(more),
            Err(e) => failures.push(e),
        }
    }
    let naga_done = start.elapsed();
    let spirv_jobs = jobs.iter().filter(|j| j.program == "spirv-val").count();
    let glsl_jobs = jobs.len() - spirv_jobs;
    failures.extend(run_parallel(&jobs));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    println!(
        "{} materials + {} permutations ({} distinct keys) x 5 targets written; WGSL re-validated, HLSL and MSL written for all {} modules ({:.1?})",
        materials.len(),
        permutations.len(),
        keys.len(),
        materials.len() + keys.len(),
        naga_done
    );
    println!(
        "external tools on {} materials + {} permutation keys ({}): {spirv_jobs} spirv-val runs, {glsl_jobs} glslangValidator runs; total {:.1?}",
        materials.len(),
        subset.len(),
        if all { "all" } else { "stratified subset" },
        start.elapsed()
    );
}

#[test]
fn stratified_subset_covers_every_key_component() {
    let keys: BTreeSet<String> = ["a.x.lt1", "a.x.lt3", "a.y.lt1", "a.y.lt3"].map(String::from).into();
    let subset = stratified(&keys);
    let parts = |set: &BTreeSet<String>| {
        set.iter()
            .flat_map(|k| k.split(['.', '-']).map(String::from).collect::<Vec<_>>())
            .collect::<BTreeSet<_>>()
    };
    assert_eq!(parts(&subset), parts(&keys));
    assert!(subset.len() < keys.len());
}
