//! `docs/quality_heatmap.png`: height fetches per pixel of `scenes/room.ron`, with the
//! materials' own settings and with the settings a pixel budget chose (`--budget-px`, the
//! scene's `quality`), side by side on one colour scale, and the per-object choices printed.
//!
//! `cargo run --example quality_heatmap [BUDGET_PX] [FIGURE.png]` (defaults 0.5 and
//! `docs/quality_heatmap.png`). Counts come from the `debug: Samples` view (exact level-0
//! sampling, float target), so they are the fetches the shaders make, not a prediction.

use std::path::Path;

use relief::material::DebugOutput;
use relief::render::{self, CLEAR, Frame, TargetFormat, draw_text, render_scene};
use relief::scene::{self, Scene};

const SIZE: (u32, u32) = (512, 512);

fn fetches(scene: &Scene) -> Frame {
    let mut scene = scene.clone();
    scene.file.effects.debug = Some(DebugOutput::Samples);
    let plan = scene::plan_scene(&scene).unwrap_or_else(|e| panic!("{}", relief::material::report(&e)));
    let gpu = render::shared().expect("an adapter");
    render_scene(gpu, &plan, &scene.base_dir(), SIZE, TargetFormat::Rgba32Float, None).expect("renders")
}

fn covered(p: [f32; 4]) -> bool {
    (p[2] - CLEAR[2] as f32).abs() > 1e-3
}

/// Dark blue (0) through red to yellow (`top` fetches and more).
fn color(count: f32, top: f32) -> [u8; 4] {
    let t = (count / top).clamp(0.0, 1.0);
    let stops = [
        [20.0, 24.0, 82.0],
        [120.0, 28.0, 140.0],
        [220.0, 60.0, 60.0],
        [250.0, 200.0, 40.0],
        [255.0, 255.0, 210.0],
    ];
    let x = t * (stops.len() - 1) as f32;
    let (i, f) = (
        (x.floor() as usize).min(stops.len() - 2),
        x - x.floor().min((stops.len() - 2) as f32),
    );
    let c = |k: usize| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f;
    [c(0) as u8, c(1) as u8, c(2) as u8, 255]
}

fn heatmap(frame: &Frame, top: f32) -> image::RgbaImage {
    image::RgbaImage::from_fn(frame.width, frame.height, |x, y| {
        let p = frame.pixel(x, y);
        image::Rgba(if covered(p) {
            color(p[0], top)
        } else {
            [40, 40, 44, 255]
        })
    })
}

fn mean(frame: &Frame) -> f64 {
    let counts: Vec<f64> = frame
        .pixels
        .iter()
        .filter(|p| covered(**p))
        .map(|p| p[0] as f64)
        .collect();
    counts.iter().sum::<f64>() / counts.len().max(1) as f64
}

fn main() {
    let mut args = std::env::args().skip(1);
    let budget: f32 = args.next().map_or(0.5, |b| b.parse().expect("a budget in pixels"));
    let output = args.next().unwrap_or_else(|| "docs/quality_heatmap.png".into());
    let author = scene::load_scene(Path::new("scenes/room.ron")).expect("room.ron");
    let mut budgeted = author.clone();
    budgeted
        .set_budget(Some(budget), Some([SIZE.0, SIZE.1]))
        .expect("a usable budget");
    let plan = scene::plan_scene(&budgeted).expect("plans");
    for (object, q) in plan.objects.iter().zip(&plan.quality.objects) {
        if let Some(q) = q {
            println!("{}: {}", object.name, q.line());
        }
    }
    let (before, after) = (fetches(&author), fetches(&budgeted));
    let top = before
        .pixels
        .iter()
        .chain(&after.pixels)
        .filter(|p| covered(**p))
        .map(|p| p[0])
        .fold(1.0f32, f32::max);
    let cells = vec![
        (
            format!("authored: {:.2} fetches/px", mean(&before)),
            heatmap(&before, top),
        ),
        (
            format!("budget {budget} px: {:.2} fetches/px", mean(&after)),
            heatmap(&after, top),
        ),
    ];
    println!(
        "mean height fetches per covered pixel (every object): authored {:.2}, budget {budget} px {:.2}",
        mean(&before),
        mean(&after)
    );
    let mut figure = relief::render::grid(&cells, 2, &[]);
    // The colour scale along the bottom.
    let (w, h) = figure.dimensions();
    let mut out = image::RgbaImage::from_pixel(w, h + 40, image::Rgba([255, 255, 255, 255]));
    image::imageops::overlay(&mut out, &figure, 0, 0);
    for x in 0..w / 2 {
        for y in h + 4..h + 20 {
            out.put_pixel(x + 8, y, image::Rgba(color(x as f32 / (w / 2) as f32 * top, top)));
        }
    }
    draw_text(&mut out, 8, h + 24, "0", 1, [0, 0, 0, 255]);
    draw_text(&mut out, w / 2, h + 24, &format!("{top:.0} fetches"), 1, [0, 0, 0, 255]);
    figure = out;
    if let Some(folder) = Path::new(&output).parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(folder).expect("output folder");
    }
    figure.save(&output).expect("writes the figure");
    eprintln!("wrote {output}");
}
