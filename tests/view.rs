//! `relief view` as a person uses it: a window on an X server (Xvfb, started here on a free
//! display), its screenshot against `relief render` of the same view, and hot reload of a
//! material rewritten while the viewer runs (a new colour, a broken file, the fix).
//!
//! Xvfb is required (Debian's `xvfb`; `.ci/run` installs it), and `xdotool` for the test that
//! presses keys and drags: without them these tests fail with that message, never pass silently. The window's surface is lavapipe Vulkan over Xlib.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use relief::render::compare::diff_with_threshold;
use relief::render::{Frame, Tolerance};

/// How long a step may take on a loaded 2-core machine before the test gives up (not a speed
/// goal: the viewer redraws within a poll, 200 ms, plus one frame).
const PATIENCE: Duration = Duration::from_secs(120);

fn relief() -> Command {
    Command::new(env!("CARGO_BIN_EXE_relief"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An Xvfb server on a display nobody uses, stopped on drop.
struct Xvfb {
    server: Child,
    display: String,
}

impl Xvfb {
    fn start(first: u32) -> Xvfb {
        for n in first..first + 50 {
            let socket = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
            if socket.exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
                continue;
            }
            let mut server = Command::new("Xvfb")
                .args([&format!(":{n}"), "-screen", "0", "640x640x24", "-nolisten", "tcp"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| {
                    panic!("cannot start Xvfb ({e}): relief view's tests need an X server; install it with `apt-get install -y xvfb`")
                });
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(20) {
                if socket.exists() {
                    return Xvfb {
                        server,
                        display: format!(":{n}"),
                    };
                }
                if server.try_wait().unwrap().is_some() {
                    break; // another process took this display first
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = server.kill();
            let _ = server.wait();
        }
        panic!("Xvfb could not open any display :{first}..:{}", first + 50)
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

fn load(path: &Path) -> Frame {
    let image = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8();
    Frame::from_rgba8_image(&image)
}

fn render(material: &Path, out: &Path, extra: &[&str]) {
    let output = relief()
        .arg("render")
        .arg(material)
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

/// The window shows exactly `relief render`'s picture: the same module through the same harness
/// on the same adapter, copied into the surface unchanged and read back from it.
fn assert_same_picture(shot: &Path, reference: &Path) {
    let (a, b) = (load(shot), load(reference));
    assert_eq!((a.width, a.height), (b.width, b.height), "screenshot size");
    let diff = diff_with_threshold(&a, &b, 0.0);
    assert!(
        Tolerance::EXACT.accepts(&diff),
        "{} differs from {}: {diff:?}",
        shot.display(),
        reference.display()
    );
}

#[test]
fn view_screenshot_is_relief_render_of_the_same_view() {
    let x = Xvfb::start(90);
    let dir = scratch("view-screenshot");
    for (material, angle) in [
        ("materials/compare/relief.ron", "60"),
        ("materials/normal_map.ron", "30"),
    ] {
        let shot = dir.join("shot.png");
        let reference = dir.join("render.png");
        let output = relief()
            .args(["view", material, "--view-angle", angle, "--frames", "3", "--screenshot"])
            .arg(&shot)
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "relief view {material}:\n{stderr}");
        assert_eq!(stderr.matches("frame ").count(), 3, "three frames drawn:\n{stderr}");
        assert!(
            stderr.contains("title: relief view: "),
            "the title names the key:\n{stderr}"
        );
        render(Path::new(material), &reference, &["--view-angle", angle]);
        assert_same_picture(&shot, &reference);
    }
    // A scene: its own camera, lights and every object, as `relief render --scene` draws it.
    let (shot, reference) = (dir.join("scene-shot.png"), dir.join("scene-render.png"));
    let output = relief()
        .args(["view", "--scene", "scenes/wall.ron", "--frames", "2", "--screenshot"])
        .arg(&shot)
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let output = relief()
        .args(["render", "--scene", "scenes/wall.ron", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_same_picture(&shot, &reference);
}

#[test]
fn view_debug_outputs_and_lighting_space_are_the_materials_own() {
    let x = Xvfb::start(190);
    let dir = scratch("view-debug");
    let source = std::fs::read_to_string("materials/compare/relief.ron").unwrap();
    // `--debug uv` is the material with `debug: Uv`, drawn as `relief render` draws it.
    let with_uv = dir.join("relief_uv.ron");
    std::fs::write(
        &with_uv,
        source.replacen("    refine_steps: 6,", "    refine_steps: 6,\n    debug: Uv,", 1),
    )
    .unwrap();
    let (shot, reference) = (dir.join("uv-shot.png"), dir.join("uv-render.png"));
    let view = |options: &[&str], shot: &Path| {
        let output = relief()
            .args(["view", "materials/compare/relief.ron", "--frames", "1", "--screenshot"])
            .arg(shot)
            .args(options)
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "{stderr}");
        stderr
    };
    view(&["--debug", "uv"], &shot);
    render(&with_uv, &reference, &[]);
    assert_same_picture(&shot, &reference);
    // `--lighting world` is the material with `lighting: (space: World)`.
    let world = dir.join("relief_world.ron");
    std::fs::write(
        &world,
        source.replacen(
            "    refine_steps: 6,",
            "    refine_steps: 6,\n    lighting: (space: World),",
            1,
        ),
    )
    .unwrap();
    let (shot, reference) = (dir.join("world-shot.png"), dir.join("world-render.png"));
    let stderr = view(&["--lighting", "world"], &shot);
    assert!(stderr.contains(".lw1"), "the key says world space:\n{stderr}");
    render(&world, &reference, &[]);
    assert_same_picture(&shot, &reference);
    // `--debug samples`: a heat map of the fetch counts, its scale in the title.
    let heat = dir.join("samples-shot.png");
    let stderr = view(&["--debug", "samples"], &heat);
    let max = stderr
        .lines()
        .filter_map(|l| l.split("heat 0..").nth(1))
        .filter_map(|rest| rest.split(|c: char| !c.is_ascii_digit()).next()?.parse::<u32>().ok())
        .next_back()
        .unwrap_or_else(|| panic!("the title gives the heat map's scale:\n{stderr}"));
    assert!(
        max > 8,
        "relief mapping with 8 to 48 layers fetches more than 8 heights somewhere: {max}"
    );
    let image = image::open(&heat).unwrap().to_rgba8();
    let clear = relief::render::CLEAR.map(|c| (c * 255.0).round() as u8);
    let covered: Vec<_> = image.pixels().filter(|p| p.0 != clear).collect();
    let mut colours: Vec<[u8; 4]> = covered.iter().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    // The raw 8-bit view saturates every count above 0 to one colour; the heat map grades them.
    assert!(
        covered.len() > 1000 && colours.len() > 4 && covered.iter().all(|p| p[0] > 0),
        "the covered pixels are graded by their fetches: {} colours over {} pixels",
        colours.len(),
        covered.len()
    );
}

/// The viewer's stderr, line by line, gathered by a thread.
struct Viewer {
    child: Child,
    log: Arc<Mutex<Vec<String>>>,
}

impl Viewer {
    fn lines(&self) -> Vec<String> {
        self.log.lock().unwrap().clone()
    }

    /// Waits until a line after the first `after` lines satisfies `done`; returns its index.
    fn wait_for(&mut self, after: usize, what: &str, done: impl Fn(&str) -> bool) -> usize {
        let start = Instant::now();
        loop {
            let lines = self.lines();
            if let Some(i) = lines.iter().skip(after).position(|l| done(l)) {
                return after + i;
            }
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("the viewer exited ({status}) waiting for {what}:\n{}", lines.join("\n"));
            }
            assert!(start.elapsed() < PATIENCE, "no {what} in time:\n{}", lines.join("\n"));
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn spawn_viewer(args: &[&str], display: &str) -> Viewer {
    let mut child = relief()
        .arg("view")
        .args(args)
        .env("DISPLAY", display)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let stderr = child.stderr.take().unwrap();
    let sink = log.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(line);
        }
    });
    Viewer { child, log }
}

/// Runs `xdotool` (XTEST input, as a person's keyboard and mouse) on `display`.
fn xdotool(display: &str, args: &[&str]) -> String {
    let output = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run xdotool ({e}): the input test needs it; install it with `apt-get install -y xdotool`")
        });
    assert!(
        output.status.success(),
        "xdotool {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn view_keys_and_drag_move_the_camera() {
    let x = Xvfb::start(240);
    let dir = scratch("view-input");
    let shot = dir.join("shot.png");
    let shot_arg = shot.to_str().unwrap();
    let mut viewer = spawn_viewer(&["materials/normal_map.ron", "--screenshot", shot_arg], &x.display);
    let mut seen = viewer.wait_for(0, "a first frame", |l| l == "frame 1: drawn");
    // No window manager gives focus under Xvfb: give it, as clicking the window would.
    let window = xdotool(&x.display, &["search", "--sync", "--name", "relief view"]);
    let window = window.lines().next().expect("xdotool finds the window").to_string();
    xdotool(&x.display, &["windowfocus", "--sync", &window]);
    // The title is set after each frame from the state that frame was drawn with.
    let mut step = |viewer: &mut Viewer, input: &[&str], title: &str| {
        xdotool(&x.display, input);
        let titled = viewer.wait_for(seen, title, |l| l.starts_with("title: ") && l.contains(title));
        let lines = viewer.lines();
        assert!(
            lines[seen + 1..titled].iter().any(|l| l.ends_with(": drawn")),
            "a frame drawn for {title}: {:?}",
            &lines[seen..=titled]
        );
        seen = titled;
    };
    let reference = |angle: &str| {
        let out = dir.join(format!("render-{angle}.png"));
        render(Path::new("materials/normal_map.ron"), &out, &["--view-angle", angle]);
        out
    };
    // Key 3: 60 degrees, `relief render --view-angle 60`'s picture.
    step(&mut viewer, &["mousemove", "100", "100", "key", "3"], "at 60° az 0°");
    assert_same_picture(&shot, &reference("60"));
    // A drag orbits (half a degree of azimuth per pixel): the picture leaves the render's.
    step(
        &mut viewer,
        &[
            "mousedown",
            "1",
            "mousemove",
            "150",
            "100",
            "sleep",
            "0.2",
            "mousemove",
            "200",
            "100",
            "sleep",
            "0.2",
            "mouseup",
            "1",
        ],
        "az 25°",
    );
    let turned = load(&shot);
    let diff = diff_with_threshold(&turned, &load(&reference("60")), 0.0);
    assert!(diff.max > 0.1, "an orbit changes the picture: {diff:?}");
    // Key 0 resets the orbit, key 4 steps to 75 degrees.
    step(&mut viewer, &["key", "0"], "at 60° az 0°");
    step(&mut viewer, &["key", "4"], "at 75° az 0°");
    assert_same_picture(&shot, &reference("75"));
}

fn material(color: &str) -> String {
    format!(
        "// relief view's reload test.\n(\n    mode: Relief,\n    textures: {{\n        \"heights\": Procedural(pattern: Bricks, output: Height),\n    }},\n    base_color: ({color}),\n    height: (source: Texture(texture: \"heights\"), scale: 0.05, bias: -0.05),\n    samples: (min: 8, max: 32),\n    refine_steps: 4,\n)\n"
    )
}

/// Saves `text` to `path` so that its modification time surely changes (coarse clocks).
fn save(path: &Path, text: &str) {
    let before = std::fs::metadata(path).and_then(|m| m.modified()).ok();
    loop {
        std::fs::write(path, text).unwrap();
        if std::fs::metadata(path).and_then(|m| m.modified()).ok() != before {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn view_reloads_a_saved_material_and_keeps_the_last_picture_when_it_breaks() {
    let x = Xvfb::start(140);
    let dir = scratch("view-reload");
    let (warm, cool) = ("0.8, 0.7, 0.6", "0.2, 0.4, 0.9");
    // The references, from files of their own with the same text.
    for (name, color) in [("warm", warm), ("cool", cool)] {
        let file = dir.join(format!("{name}.ron"));
        std::fs::write(&file, material(color)).unwrap();
        render(&file, &dir.join(format!("{name}.png")), &[]);
    }
    let watched = dir.join("live.ron");
    let shot = dir.join("shot.png");
    std::fs::write(&watched, material(warm)).unwrap();
    let mut child = relief()
        .arg("view")
        .arg(&watched)
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", &x.display)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let stderr = child.stderr.take().unwrap();
    let sink = log.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(line);
        }
    });
    let mut viewer = Viewer { child, log };

    let first = viewer.wait_for(0, "a first frame", |l| l == "frame 1: drawn");
    assert_same_picture(&shot, &dir.join("warm.png"));

    // A new base colour: recompiled and drawn.
    save(&watched, &material(cool));
    let reloaded = viewer.wait_for(first, "the reload", |l| l.starts_with("reloaded: "));
    let drawn = viewer.wait_for(reloaded, "a frame of the new colour", |l| l.ends_with(": drawn"));
    assert_same_picture(&shot, &dir.join("cool.png"));

    // A broken file: the positioned error in the terminal and the title, the last picture kept.
    save(&watched, &material(cool).replace("min: 8, max: 32", "min: 64, max: 8"));
    let error = viewer.wait_for(drawn, "the error", |l| {
        l.starts_with("error (keeping the last good picture)")
    });
    let kept = viewer.wait_for(error, "a frame while broken", |l| {
        l.ends_with("last good picture (file broken)")
    });
    let lines = viewer.lines();
    let position = format!("{}:", watched.display());
    let positioned = |l: &str| {
        l.split_once(&position).is_some_and(|(_, rest)| {
            let mut parts = rest.splitn(3, ':');
            let number = |p: Option<&str>| {
                p.is_some_and(|p| !p.is_empty() && p.chars().take_while(char::is_ascii_digit).count() > 0)
            };
            number(parts.next()) && number(parts.next())
        })
    };
    assert!(
        lines[error..].iter().any(|l| positioned(l)),
        "the error names file:line:column:\n{}",
        lines[error..].join("\n")
    );
    assert!(
        lines[error..kept + 1]
            .iter()
            .any(|l| l.starts_with("title: relief view: ERROR") && positioned(l)),
        "the title shows the positioned error:\n{}",
        lines[error..].join("\n")
    );
    assert_same_picture(&shot, &dir.join("cool.png"));
    assert!(
        viewer.child.try_wait().unwrap().is_none(),
        "a broken file never stops the viewer"
    );

    // The fix: drawing resumes.
    save(&watched, &material(warm));
    let fixed = viewer.wait_for(kept, "the fix", |l| l.starts_with("fixed: "));
    viewer.wait_for(fixed, "a frame after the fix", |l| l.ends_with(": drawn"));
    assert_same_picture(&shot, &dir.join("warm.png"));
    assert!(
        viewer.child.try_wait().unwrap().is_none(),
        "the viewer runs until closed"
    );
}

#[test]
fn view_without_a_display_points_to_relief_render() {
    let output = relief()
        .args(["view", "materials/normal_map.ron"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("DISPLAY") && stderr.contains("relief render"),
        "{stderr}"
    );
}
