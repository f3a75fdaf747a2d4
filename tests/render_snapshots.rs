//! Rendered-output snapshots: every material under `materials/` (subfolders included, so a new
//! file gets its checks with no new test code) at fixed views, checked against
//! `snapshots/renders/NAME@VIEW.png` (`compare__relief@60.png` for `materials/compare/relief.ron`;
//! written when missing and `CI` is unset).
//!
//! The target is cleared to alpha 0 and every fragment writes alpha 1, so the PNG's alpha is
//! the coverage and a render is judged on the pixels both cover, with the bounds of its
//! technique class (`tests/common`: measured GPU against CPU, where two implementations of the
//! same maths differ by their texture filtering), with one 8-bit level of tile bias for a
//! reference drawn on another CPU (`REFERENCE_TILE_BIAS`). The references are rendered on
//! lavapipe, where a render on the same CPU matches its reference exactly; the bounds admit
//! another driver or CPU. Every check is then
//! shown to bite: the same render with a 4x4 black block, and with a 16x16 patch brightened by
//! 2/255, must both fail.

mod common;

use std::path::Path;

use relief::render::{self, CoveredTolerance, Frame};
use relief::{SceneNeeds, compile_file};

const SIZE: u32 = relief::testing::RENDER_SIZE;
/// A frontal and an oblique view: the oblique one is where the parallax modes differ.
const VIEWS_DEG: [u32; 2] = [0, 60];

/// The first position (spiralling out from the centre of the covered area) where a `side`
/// square of pixels is covered and every pixel passes `keep`.
fn find_square(frame: &Frame, side: u32, keep: impl Fn(&[f32; 4]) -> bool) -> Option<(u32, u32)> {
    let covered: Vec<(u32, u32)> = (0..frame.height)
        .flat_map(|y| (0..frame.width).map(move |x| (x, y)))
        .filter(|&(x, y)| render::compare::is_covered(&frame.pixels[(y * frame.width + x) as usize]))
        .collect();
    let n = covered.len().max(1) as u32;
    let cx = covered.iter().map(|p| p.0).sum::<u32>() / n;
    let cy = covered.iter().map(|p| p.1).sum::<u32>() / n;
    let fits = |x0: i64, y0: i64| {
        x0 >= 0
            && y0 >= 0
            && x0 + i64::from(side) <= i64::from(frame.width)
            && y0 + i64::from(side) <= i64::from(frame.height)
            && (y0..y0 + i64::from(side)).all(|y| {
                (x0..x0 + i64::from(side)).all(|x| {
                    let p = &frame.pixels[(y as u32 * frame.width + x as u32) as usize];
                    render::compare::is_covered(p) && keep(p)
                })
            })
    };
    for radius in 0i64..i64::from(SIZE / 2) {
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                if dx.abs().max(dy.abs()) != radius {
                    continue;
                }
                let (x0, y0) = (
                    i64::from(cx) + dx - i64::from(side / 2),
                    i64::from(cy) + dy - i64::from(side / 2),
                );
                if fits(x0, y0) {
                    return Some((x0 as u32, y0 as u32));
                }
            }
        }
    }
    None
}

/// `frame` with `change` applied to a `side` square at `at`.
fn with_patch(frame: &Frame, at: (u32, u32), side: u32, change: impl Fn(&mut [f32; 4])) -> Frame {
    let mut out = frame.clone();
    for y in at.1..at.1 + side {
        for x in at.0..at.0 + side {
            change(&mut out.pixels[(y * frame.width + x) as usize]);
        }
    }
    out
}

/// The two defects, applied to `actual` (8-bit, as it would be saved), must fail `tol` against
/// `reference`. Returns a failure message, if any.
fn defects_are_caught(stem: &str, actual: &Frame, reference: &Frame, tol: CoveredTolerance) -> Vec<String> {
    let actual = Frame::from_rgba8_image(&actual.to_rgba8_image());
    let mut failures = Vec::new();
    // A 4x4 black block where the picture is clearly not black (every channel max >= 0.25).
    match find_square(&actual, 4, |p| p[..3].iter().copied().fold(0.0, f32::max) >= 0.25) {
        Some(at) => {
            let broken = with_patch(&actual, at, 4, |p| p[..3].fill(0.0));
            let diff = render::diff_covered(&broken, reference, tol.cluster_threshold);
            if tol.accepts(&diff) {
                failures.push(format!("{stem}: a 4x4 black block at {at:?} passes: {diff:?}"));
            } else {
                eprintln!("{stem}: 4x4 black block caught by {}", tol.exceeded(&diff).join(", "));
            }
        }
        None => failures.push(format!("{stem}: no bright 4x4 covered square to break")),
    }
    // +2/255 on every colour channel of a 16x16 patch (where no channel would clip at 1).
    match find_square(&actual, 16, |p| p[..3].iter().all(|&c| c <= 253.0 / 255.0)) {
        Some(at) => {
            let broken = with_patch(&actual, at, 16, |p| p[..3].iter_mut().for_each(|c| *c += 2.0 / 255.0));
            let diff = render::diff_covered(&broken, reference, tol.cluster_threshold);
            if tol.accepts(&diff) {
                failures.push(format!("{stem}: a +2/255 patch at {at:?} passes: {diff:?}"));
            } else {
                eprintln!("{stem}: +2/255 patch caught by {}", tol.exceeded(&diff).join(", "));
            }
        }
        None => failures.push(format!("{stem}: no unsaturated 16x16 covered square to shift")),
    }
    failures
}

#[test]
fn every_material_renders_like_its_reference() {
    let gpu = render::shared().unwrap_or_else(|err| panic!("{err}"));
    eprintln!("adapter: {} ({:?})", gpu.adapter_info.name, gpu.adapter_info.backend);
    let lights = relief::testing::material_lights();
    let mut failures = Vec::new();
    let mut defects = Vec::new();
    for file in common::material_files() {
        let compiled = compile_file(&file, SceneNeeds::default()).unwrap_or_else(|e| panic!("{e}"));
        let stem = common::snapshot_stem(&file);
        let tol = common::reference_tolerance(&compiled.plan, false);
        for view_deg in VIEWS_DEG {
            // The kit's render (alpha 0 where nothing is drawn: the coverage travels in the PNG),
            // so `relief snapshot` and these references are drawn alike.
            let frame = relief::testing::render_view(gpu, &compiled, view_deg as f32, &lights, None)
                .unwrap_or_else(|e| panic!("{stem}: {e}"));
            let name = format!("{stem}@{view_deg}");
            let reference_png = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("snapshots/renders/{name}.png"));
            match render::check_covered_against_reference(&frame, &reference_png, tol) {
                Ok(diff) => eprintln!(
                    "{name}: mean {:.2e} p99 {:.2e} max {:.2e} bias {:.2e} clusters {} ({} px)",
                    diff.mean, diff.p99, diff.max, diff.tile_bias, diff.clusters, diff.covered
                ),
                Err(message) => failures.push(message),
            }
            // A missing reference (under CI) is already a failure above.
            if let Ok(reference) = render::compare::load_reference(&reference_png) {
                defects.extend(defects_are_caught(&name, &frame, &reference, tol));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        defects.is_empty(),
        "defects the comparison misses:\n{}",
        defects.join("\n")
    );
}
