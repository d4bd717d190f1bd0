#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The scene shader, the offscreen renderer and `flapwing render`.
//!
//! Image tolerances live in one place ([`GOLDEN`]): software rasterizers (llvmpipe,
//! lavapipe) and versions differ in edge pixels and rounding, not in what is drawn.
//! The tests that draw are skipped where no adapter can be had (they say so on
//! stderr), unless `FLAPWING_REQUIRE_ADAPTER=1` (as `.ci/run` sets).

mod common;

use flapwing::case::{Case, WakeDisplay};
use flapwing::core::solver::Simulation;
use flapwing::view::render::{Camera, Renderer, SHADER, Target, headless_device};
use flapwing::view::scene::{Frame, Mesh, Scales, legend_bars};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Golden-image tolerances: a channel may differ by `channel` (0–255) and up to
/// `fraction` of the pixels may exceed that (antialiasing-free edges move by a pixel
/// between rasterizers); the mean absolute difference stays under `mean`.
struct Tolerance {
    channel: u8,
    fraction: f64,
    mean: f64,
}
const GOLDEN: Tolerance = Tolerance { channel: 24, fraction: 0.02, mean: 2.0 };

#[test]
fn scene_and_blit_shaders_validate_with_naga() {
    for shader in [SHADER, flapwing::gui::app::blit::SHADER] {
        let module = naga::front::wgsl::parse_str(shader).expect("WGSL parses");
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .expect("shader validates");
        let entry: Vec<&str> = module.entry_points.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(entry, ["vs_main", "fs_main"]);
    }
}

fn coarse() -> Case {
    let text = "[wing]\naspect_ratio = 6.0\n[mesh]\nchordwise = 3\nspanwise = 6\n[flight]\nreduced_frequency = 0.75\n\
                root_pitch_deg = 5.0\n[flapping]\namplitude_deg = 15.0\n[time]\nsteps_per_period = 16\nperiods = 1.25\n";
    Case::from_toml_str(text, "coarse", &[]).expect("case")
}

/// The last frame of the coarse case.
fn last_frame() -> Frame {
    let mut sim = Simulation::new(coarse().resolve().expect("resolve"));
    sim.run().expect("run");
    Frame::capture(&sim)
}

fn draw(frame: &Frame, size: (u32, u32)) -> image::RgbaImage {
    draw_wake(frame, size, WakeDisplay::default())
}

fn draw_wake(frame: &Frame, size: (u32, u32), wake: WakeDisplay) -> image::RgbaImage {
    let (device, queue, _) = headless_device().expect("an adapter (install mesa-vulkan-drivers)");
    let mut r = Renderer::new(&device);
    let target = Target::new(&device, size);
    let camera = Camera::fit(frame, &[], 0.0, size.0 as f32 / size.1 as f32);
    r.upload(&device, &queue, &Mesh::build(frame, Scales::of([frame]), wake, camera.eye().into()));
    let mut enc = device.create_command_encoder(&Default::default());
    r.render(&queue, &mut enc, &target, &camera);
    queue.submit([enc.finish()]);
    target.read_rgba(&device, &queue).expect("readback")
}

/// Pixels that are not the background.
fn coverage(img: &image::RgbaImage) -> f64 {
    let bg = flapwing::view::render::BACKGROUND.map(|c| (c * 255.0).round() as i32);
    let n = img.pixels().filter(|p| (0..3).any(|k| (p.0[k] as i32 - bg[k]).abs() > 6)).count();
    n as f64 / (img.width() * img.height()) as f64
}

/// Pixels strongly red or blue: the colour map at work (a lifting wing and its wake).
fn coloured(img: &image::RgbaImage) -> (usize, usize) {
    let red = img.pixels().filter(|p| p.0[0] as i32 - p.0[2] as i32 > 60).count();
    let blue = img.pixels().filter(|p| p.0[2] as i32 - p.0[0] as i32 > 60).count();
    (red, blue)
}

#[test]
fn the_scene_draws_wing_wake_grid_in_colour() {
    if !common::has_adapter("the_scene_draws_wing_wake_grid_in_colour") {
        return;
    }
    let img = draw(&last_frame(), (320, 200));
    assert_eq!(img.dimensions(), (320, 200));
    let c = coverage(&img);
    assert!(c > 0.05 && c < 0.9, "covered fraction {c}");
    let (red, blue) = coloured(&img);
    assert!(red > 50 && blue > 50, "red {red}, blue {blue} pixels");
}

fn golden_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name)
}

/// Compare with a stored image; `FLAPWING_BLESS=1` rewrites it (then look at it).
fn check_golden(img: &image::RgbaImage, name: &str) {
    let path = golden_path(name);
    if std::env::var_os("FLAPWING_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().expect("dir")).expect("mkdir");
        img.save(&path).expect("bless");
    }
    let want = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (FLAPWING_BLESS=1 writes it)", path.display()))
        .to_rgba8();
    assert_eq!(want.dimensions(), img.dimensions());
    let (mut over, mut sum) = (0usize, 0f64);
    for (a, b) in want.pixels().zip(img.pixels()) {
        let d = (0..3).map(|k| (a.0[k] as i32 - b.0[k] as i32).unsigned_abs()).max().unwrap_or(0);
        sum += d as f64;
        if d > GOLDEN.channel as u32 {
            over += 1;
        }
    }
    let n = (img.width() * img.height()) as f64;
    let (frac, mean) = (over as f64 / n, sum / n);
    assert!(frac <= GOLDEN.fraction && mean <= GOLDEN.mean, "{name}: {frac:.4} of pixels off, mean {mean:.2}");
}

#[test]
fn golden_images_of_the_coarse_case() {
    if !common::has_adapter("golden_images_of_the_coarse_case") {
        return;
    }
    let frame = last_frame();
    check_golden(&draw(&frame, (240, 160)), "coarse-last.png");
    for wake in [WakeDisplay::Filaments, WakeDisplay::Cores, WakeDisplay::Panels] {
        check_golden(&draw_wake(&frame, (240, 160), wake), &format!("coarse-last-{}.png", wake.name()));
    }
    let mut first = Simulation::new(coarse().resolve().expect("resolve"));
    for _ in 0..4 {
        first.advance().expect("step");
    }
    check_golden(&draw(&Frame::capture(&first), (240, 160)), "coarse-step4.png");
}

fn flapwing(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flapwing")).args(args).output().expect("run flapwing")
}

#[test]
fn render_cli_writes_frames_and_a_manifest() {
    if !common::has_adapter("render_cli_writes_frames_and_a_manifest") {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let case = dir.path().join("coarse.toml");
    std::fs::write(&case, coarse().to_toml_string()).expect("write case");
    let out = dir.path().join("frames");
    let o = flapwing(&[
        "render",
        case.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--size",
        "320x200",
        "--every",
        "4",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest")).expect("json");
    let frames = manifest["frames"].as_array().expect("frames");
    // Steps 0, 4, 8, 12, 16, 20.
    assert_eq!(frames.len(), 6);
    assert_eq!(manifest["size"], serde_json::json!([320, 200]));
    assert_eq!(manifest["case"]["mesh"]["chordwise"], 3);
    let imgs: Vec<image::RgbaImage> = frames
        .iter()
        .map(|f| image::open(out.join(f["file"].as_str().expect("file"))).expect("png").to_rgba8())
        .collect();
    // The scene, left of the legend and below the caption (each frame's own text
    // would make every frame differ and none blank).
    let scene = |img: &image::RgbaImage| image::imageops::crop_imm(img, 0, 30, 320 - 150, 200 - 30).to_image();
    for img in &imgs {
        assert_eq!(img.dimensions(), (320, 200));
        assert!(coverage(&scene(img)) > 0.02, "not blank");
    }
    assert_ne!(scene(&imgs[1]), scene(&imgs[5]), "frames change as the wake grows");
    // The colour legend, top right (the default sheet drawing has three bars, the
    // wing's first, 40 pixels from the top, 140 tall): red at +, blue at −; and the
    // time, top left, in grey ink (the scene's colours are not grey).
    let x = 320 - 68 - 2 * flapwing::view::scene::LEGEND_STEP as u32 + 7;
    let (r, b) = (imgs[5].get_pixel(x, 42), imgs[5].get_pixel(x, 177));
    assert!(r[0] as i32 - r[2] as i32 > 60 && b[2] as i32 - b[0] as i32 > 60, "legend bar {r:?} .. {b:?}");
    let ink = |p: &image::Rgba<u8>| {
        let [r, g, b] = [p[0], p[1], p[2]].map(i32::from);
        r < 120 && (r - g).abs() < 10 && (g - b).abs() < 10
    };
    let dark = (12..120).flat_map(|x| (10..24).map(move |y| (x, y))).filter(|&(x, y)| ink(imgs[5].get_pixel(x, y)));
    assert!(dark.count() > 20, "no caption");
    // The colour scales come from every step, so drawing every step gives the same.
    let all = dir.path().join("all");
    let o =
        flapwing(&["render", case.to_str().expect("utf8"), "--out", all.to_str().expect("utf8"), "--size", "320x200"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let every1: serde_json::Value =
        serde_json::from_slice(&std::fs::read(all.join("manifest.json")).expect("manifest")).expect("json");
    assert_eq!(every1["frames"].as_array().expect("frames").len(), 21);
    assert_eq!(every1["colour_scales"], manifest["colour_scales"]);
    let wakes: Vec<u64> = frames.iter().map(|f| f["wake_panels"].as_u64().expect("n")).collect();
    assert!(wakes.windows(2).all(|w| w[1] > w[0]), "{wakes:?}");
}

/// `--gif`: every frame in a looping animation, each shown for the case's time
/// between frames, and close to its PNG (256 colours).
#[test]
fn render_cli_writes_an_animated_gif() {
    use image::AnimationDecoder;
    if !common::has_adapter("render_cli_writes_an_animated_gif") {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let case = dir.path().join("coarse.toml");
    std::fs::write(&case, coarse().to_toml_string()).expect("write case");
    let out = dir.path().join("frames");
    let o = flapwing(&[
        "render",
        case.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--size",
        "320x200",
        "--every",
        "4",
        "--gif",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest")).expect("json");
    assert_eq!(manifest["animation"], "animation.gif");
    // Four steps of Δt = T / steps_per_period, T = 2π c / (2 U k).
    let c = &manifest["case"];
    let k = c["flight"]["reduced_frequency"].as_f64().expect("k");
    let (u, chord) = (c["flight"]["speed_m_s"].as_f64().expect("U"), c["wing"]["chord_m"].as_f64().expect("c"));
    let spp = c["time"]["steps_per_period"].as_f64().expect("steps");
    let dt_ms = 2.0 * std::f64::consts::PI * chord / (2.0 * u * k) / spp * 1000.0;
    let delay = manifest["frame_delay_ms"].as_u64().expect("delay");
    // To the nearest hundredth of a second, GIF's unit.
    assert_eq!(delay, (4.0 * dt_ms / 10.0).round().clamp(2.0, 100.0) as u64 * 10);
    let file = std::fs::File::open(out.join("animation.gif")).expect("animation.gif");
    let gif = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(file)).expect("a GIF");
    let frames = gif.into_frames().collect_frames().expect("frames");
    let pngs = manifest["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), pngs.len(), "every frame");
    for (f, p) in frames.iter().zip(pngs) {
        let (n, d) = f.delay().numer_denom_ms();
        // The delay stored is the one the manifest reports.
        assert_eq!(f64::from(n) / f64::from(d), delay as f64, "{n}/{d} ms against {delay}");
        let png = image::open(out.join(p["file"].as_str().expect("file"))).expect("png").to_rgba8();
        let gif = f.buffer();
        assert_eq!(gif.dimensions(), png.dimensions());
        // 256 colours of a frame that has few: a small mean difference per channel.
        let diff: u64 = gif.as_raw().iter().zip(png.as_raw()).map(|(a, b)| u64::from(a.abs_diff(*b))).sum();
        let mean = diff as f64 / gif.as_raw().len() as f64;
        assert!(mean < 3.0, "mean difference {mean} of 255");
    }
}

#[test]
fn render_cli_rejects_bad_options_with_one_line() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/cases/paper-k0.75.toml");
    for (args, needle) in [
        (vec!["render", case, "--size", "12by4"], "--size"),
        (vec!["render", case, "--camera", "1,2"], "--camera"),
        // A negative azimuth is a value, not an option: it reaches the camera's check.
        (vec!["render", case, "--camera", "-140,95,12"], "degrees in -90..90"),
        (vec!["render", case, "--every", "0"], "--every"),
        (vec!["render", "nope.toml"], "nope.toml"),
    ] {
        let o = flapwing(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle) && err.lines().count() == 1, "{args:?}: {err}");
    }
}

/// Without a display, `gui` renders headless instead; but a screenshot or a
/// measurement is of the window, so asking for one is an error, before any frame.
/// `--after` and `--idle` belong to those two and are refused without them.
#[test]
fn gui_without_a_display_refuses_a_screenshot_or_measurement() {
    let dir = tempfile::tempdir().expect("tmp");
    // Without a case named the window opens the shipped one, not a `paper-k0.75.toml`
    // here (the window's default save path, which a user's plain `gui` then opened):
    // this broken one would be refused first.
    std::fs::write(dir.path().join("paper-k0.75.toml"), "[wing\n").expect("write");
    for (args, needle) in [
        (vec!["gui", "--screenshot", "shot.png", "--after", "1"], "--screenshot needs the window"),
        (vec!["gui", "--measure", "2"], "--measure needs the window"),
        (vec!["gui", "--after", "1"], "--screenshot"),
        (vec!["gui", "--measure", "2", "--idle"], "--measure needs the window"),
        (vec!["gui", "--idle"], "--measure"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_flapwing"))
            .args(&args)
            .current_dir(dir.path())
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!dir.path().join("runs").exists() && !dir.path().join("shot.png").exists(), "{args:?}: wrote");
    }
}

#[test]
fn render_without_an_adapter_names_the_package_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("frames");
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/cases/paper-k0.75.toml");
    // No backend at all: no adapter can be found.
    let o = Command::new(env!("CARGO_BIN_EXE_flapwing"))
        .args(["render", case, "--out", out.to_str().expect("utf8")])
        .env("WGPU_BACKEND", "")
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no graphics adapter") && err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!out.exists(), "nothing written");
    // A backend name wgpu does not know is named as the cause.
    let o = Command::new(env!("CARGO_BIN_EXE_flapwing"))
        .args(["render", case, "--out", out.to_str().expect("utf8")])
        .env("WGPU_BACKEND", "foo")
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("WGPU_BACKEND=\"foo\" names no graphics backend"), "{err}");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn frame_legend_bars_are_smooth_without_gaps() {
    // On white, so a gap would show as a white row.
    let mut img = image::RgbaImage::from_pixel(640, 360, image::Rgba([255, 255, 255, 255]));
    let bars = legend_bars(Scales { dcp: 1.0, gamma: 1.0, sheet: 1.0 }, WakeDisplay::Sheet);
    flapwing::view::legend::frame_legend(&mut img, &bars, "t/T = 0").expect("legend");
    let step = flapwing::view::scene::LEGEND_STEP as u32;
    let left = 640 - 68 - step * (bars.len() as u32 - 1);
    for (i, bar) in bars.iter().enumerate() {
        let x = left + step * i as u32 + 7;
        for y in 40..180 {
            let want = bar.colour((y - 40) as f32 / 140.0 + 0.5 / 140.0).map(|v| (v * 255.0).round() as i32);
            let got = img.get_pixel(x, y).0;
            let off = (0..3).map(|k| (got[k] as i32 - want[k]).abs()).max().unwrap_or(0);
            // 1: rounding of the map's value to a byte.
            assert!(off <= 1, "{}: row {y} is {got:?}, the map gives {want:?}", bar.name);
        }
    }
}

/// `render --inset`: each frame carries the loads card in its bottom left (the three
/// load curves in their colours, the frame's instant marked); the rest of the frame
/// is the frame without it, pixel for pixel.
#[test]
fn render_inset_draws_the_loads_card_and_leaves_the_rest() {
    if !common::has_adapter("render_inset_draws_the_loads_card_and_leaves_the_rest") {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let case = dir.path().join("coarse.toml");
    std::fs::write(&case, coarse().to_toml_string()).expect("write case");
    let frames = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec!["render", case.to_str().expect("utf8"), "--out", out.to_str().expect("utf8")];
        args.extend(["--size", "640x360", "--every", "10"]);
        args.extend(extra);
        let o = flapwing(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(out.join("frame_00001.png")).expect("png").to_rgba8()
    };
    let (plain, inset) = (frames("plain", &[]), frames("inset", &["--inset"]));
    // The card: 34 % x 30 % of the frame, 10 pixels from the bottom-left corner.
    let (x1, y0) = ((640.0 * 0.34) as u32 + 10, 360 - (360.0 * 0.3) as u32 - 10);
    let on_card = |x: u32, y: u32| x >= 10 && x < x1 && y >= y0 && y < 350;
    let mut outside_differs = 0;
    let mut card_differs = 0;
    for (x, y, p) in inset.enumerate_pixels() {
        let same = p == plain.get_pixel(x, y);
        if on_card(x, y) {
            card_differs += usize::from(!same);
        } else {
            outside_differs += usize::from(!same);
        }
    }
    assert_eq!(outside_differs, 0, "the inset changed the frame outside its card");
    assert!(card_differs > 2000, "no card drawn ({card_differs} pixels differ)");
    // The plot's line colours (the C_L, C_T, C_P curves) are on the card.
    for c in [[214, 39, 40], [44, 160, 44], [148, 103, 189]] {
        let n = (10..x1)
            .flat_map(|x| (y0..350).map(move |y| (x, y)))
            .filter(|&(x, y)| (0..3).all(|k| (inset.get_pixel(x, y).0[k] as i32 - c[k]).abs() < 30))
            .count();
        assert!(n > 20, "colour {c:?}: {n} pixels");
    }
    // The means above the plot fit the card: no dark text pixel in its outer three
    // columns along the caption's band (a user's 640-pixel frame cut "cycle means …
    // η 0.2657" at both ends).
    let dark = |x: u32, y: u32| inset.get_pixel(x, y).0[..3].iter().all(|&c| c < 120);
    let edges = (10..13).chain(x1 - 3..x1);
    let cut: Vec<(u32, u32)> =
        edges.flat_map(|x| (y0..y0 + 22).map(move |y| (x, y))).filter(|&(x, y)| dark(x, y)).collect();
    assert!(cut.is_empty(), "caption text at the card's edge: {cut:?}");
    let text = (20..x1 - 10).flat_map(|x| (y0..y0 + 22).map(move |y| (x, y))).filter(|&(x, y)| dark(x, y)).count();
    assert!(text > 50, "no caption drawn ({text} dark pixels)");
}

/// Whether every wing node of `frame` projects inside the picture of `camera`.
fn wing_inside(camera: &Camera, frame: &Frame, aspect: f32) -> bool {
    let m = camera.view_proj(aspect);
    frame.wing_nodes.iter().all(|v| {
        let c = m * glam::Vec4::new(v[0], v[1], v[2], 1.0);
        c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w
    })
}

/// A view is fitted once: on the last frame for the exported frames, on the first one
/// the worker publishes in the window. Either way it must hold the wing in every frame,
/// so the fit takes the space the wing sweeps over a period, not the frame at hand.
#[test]
fn a_view_fitted_on_one_frame_holds_the_wing_in_every_frame() {
    // 45° flapping (the paper's amplitude) with a twist, on a wide picture.
    let text = "[wing]\naspect_ratio = 6.0\n[mesh]\nchordwise = 3\nspanwise = 6\n[flight]\nreduced_frequency = 0.75\n\
                root_pitch_deg = 5.0\n[flapping]\namplitude_deg = 45.0\n[morphing.twist1]\namplitude_deg = 20.0\n\
                [time]\nsteps_per_period = 16\nperiods = 1.25\n";
    let case = Case::from_toml_str(text, "wide flap", &[]).expect("case");
    let mut sim = Simulation::new(case.resolve().expect("resolve"));
    let mut frames = vec![Frame::capture(&sim)];
    while !sim.is_done() {
        sim.advance().expect("step");
        frames.push(Frame::capture(&sim));
    }
    let sweep = Frame::swept_wing(&sim);
    let aspect = 2.0;
    for (which, fitted) in [("first", &frames[0]), ("last", &frames[frames.len() - 1])] {
        let camera = Camera::fit(fitted, &sweep, 0.0, aspect);
        let clipped: Vec<usize> = frames.iter().filter(|f| !wing_inside(&camera, f, aspect)).map(|f| f.step).collect();
        assert!(clipped.is_empty(), "fitted on the {which} frame, the wing leaves the picture at steps {clipped:?}");
    }
    // Without the sweep the first frame's fit (the wing level, no wake yet) clips the
    // flapping wing: the case tests the sweep. (The last frame's wake, shed at every
    // phase, covers most of the sweep on its own in this case.)
    let bare = Camera::fit(&frames[0], &[], 0.0, aspect);
    assert!(frames.iter().any(|f| !wing_inside(&bare, f, aspect)), "the first frame's own fit holds every frame");
}
