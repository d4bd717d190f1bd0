//! Shared helpers for the integration tests.
#![allow(dead_code)]
// Test helpers may stop the test on a broken fixture.
#![allow(clippy::expect_used)]

use flapwing::case::Case;
use flapwing::core::loads::Means;
use flapwing::core::params::Params;
use flapwing::core::solver::Simulation;

/// A flat rectangular plate, no flapping; `sets` override any key.
pub const PLATE: &str = r#"
[wing]
aspect_ratio = 6.0
camber = "flat"
[flight]
reduced_frequency = 0.1
root_pitch_deg = 5.0
[wake]
free = false
"#;

/// Resolve case text with overrides.
pub fn params(text: &str, sets: &[&str]) -> Params<f64> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::from_toml_str(text, "test case", &sets).expect("test case is valid").resolve().expect("test case resolves")
}

/// Resolve one of the shipped cases with overrides.
pub fn shipped(name: &str, sets: &[&str]) -> Params<f64> {
    let path = format!("{}/assets/cases/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("shipped case exists");
    params(&text, sets)
}

/// Run to the end; the cycle means and the simulation.
pub fn run(p: Params<f64>) -> (Means<f64>, Simulation<f64>) {
    let mut sim = Simulation::new(p);
    let m = sim.run().expect("run completes");
    (m, sim)
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Whether a test that needs `what` (missing on this machine because `why`) may be
/// skipped: it prints on stderr that it was skipped, `why` and how to install what
/// it needs, and returns true. With `require` (an environment variable, e.g.
/// `FLAPWING_REQUIRE_WINDOW`) set to `1` it panics instead: CI sets it, so a missing
/// install fails there rather than passing untested.
pub fn skip_without(what: &str, why: &str, install: &str, require: &str) -> bool {
    if std::env::var(require).is_ok_and(|v| v == "1") {
        panic!("{what}: {why}; {require}=1 requires it: {install}");
    }
    // Straight to the process's stderr: the test harness captures `eprintln!` of a
    // passing test, and this line is for the person running the tests.
    let line = format!("SKIPPED {what}: {why}; {install} to run it ({require}=1 makes this a failure)\n");
    let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
    true
}

/// Whether a graphics adapter (software Vulkan or GL included) can be had; where none
/// can, the test needing it is skipped by [`skip_without`] (`FLAPWING_REQUIRE_ADAPTER=1`
/// makes that a failure, as `.ci/run` sets).
#[cfg(feature = "gui")]
pub fn has_adapter(what: &str) -> bool {
    match flapwing::view::render::headless_device() {
        Ok(_) => true,
        Err(e) => !skip_without(
            what,
            &e.to_string(),
            "`apt-get install -y mesa-vulkan-drivers` (as root)",
            "FLAPWING_REQUIRE_ADAPTER",
        ),
    }
}
