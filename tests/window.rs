#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The real window: `flapwing gui` under Xvfb (a virtual X display) takes a
//! screenshot of itself through egui's screenshot command and closes. Needs
//! `xvfb-run` (Debian packages `xvfb` and `xauth`; `.ci/run` installs them): without
//! it the test says on stderr that it was skipped and passes, unless
//! `FLAPWING_REQUIRE_WINDOW=1` (as `.ci/run` sets), which makes it fail.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn the_window_opens_under_xvfb_stays_up_and_draws() {
    let found = Command::new("sh").args(["-c", "command -v xvfb-run"]).output().expect("sh");
    if !found.status.success()
        && common::skip_without(
            "the window test",
            "xvfb-run is not on PATH (it opens the real window on a virtual display)",
            "`apt-get install -y xvfb xauth` (as root)",
            "FLAPWING_REQUIRE_WINDOW",
        )
    {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let shot = dir.path().join("window.png");
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/cases/paper-k0.75.toml");
    let runtime = dir.path().join("xdg");
    std::fs::create_dir_all(&runtime).expect("xdg dir");
    let mut child = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", env!("CARGO_BIN_EXE_flapwing"), "gui", case])
        .args(["--screenshot", shot.to_str().expect("utf8"), "--after", "4"])
        .env("XDG_RUNTIME_DIR", &runtime)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start xvfb-run");
    let end = Instant::now() + Duration::from_secs(180);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("the window did not close within 180 s after its screenshot");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = child.wait_with_output().expect("output");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(status.success(), "flapwing gui failed: {stderr}");
    let img = image::open(&shot).unwrap_or_else(|e| panic!("no screenshot ({e}): {stderr}")).to_rgba8();
    assert_eq!(img.dimensions(), (1280, 800));
    // Not blank: the panels, the plot and the coloured wing and wake.
    let mut colours: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 500, "only {} distinct colours", colours.len());
    let red = img.pixels().filter(|p| p.0[0] as i32 - p.0[2] as i32 > 60).count();
    let blue = img.pixels().filter(|p| p.0[2] as i32 - p.0[0] as i32 > 60).count();
    assert!(red > 2000 && blue > 2000, "red {red}, blue {blue} pixels: the 3D view is drawn");
}
