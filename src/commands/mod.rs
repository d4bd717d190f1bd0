//! The subcommands, one module each: its arguments (clap) and its work. This is the
//! binary's side: errors are `anyhow`, printed as one line by `main`.

pub mod check;
pub mod gradient;
pub mod interrupt;
pub mod optimize;
pub mod simulate;
pub mod study;
pub mod window;

use anyhow::Result;
use flapwing::case::Case;
use std::path::{Path, PathBuf};

/// The case `arg` names (a file, else a shipped case) and the path that names it.
pub fn open(arg: &Path, set: &[String]) -> Result<(Case, PathBuf)> {
    Ok(flapwing::cases::open(arg, set)?)
}

/// `flapwing cases`: each shipped case's name and title, one a line.
pub fn list_cases() -> Result<()> {
    let mut out = String::new();
    for (name, text) in flapwing::cases::SHIPPED {
        let title = Case::from_toml_str(text, name, &[]).ok().and_then(|c| c.title).unwrap_or_default();
        out.push_str(&format!("{name:<26} {title}\n"));
    }
    print(&out)
}

/// Write `text` to stdout; a reader that stopped reading (`| head`) is not an error.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}

/// Whether the tests asked for fault `name` (`FLAPWING_TEST_FAULT=figures,row2`): the
/// failures no input can cause any more (a folder in the way, now that every run writes
/// a private folder of its own), to test what follows them.
pub fn test_fault(name: &str) -> bool {
    std::env::var("FLAPWING_TEST_FAULT").is_ok_and(|v| v.split(',').any(|f| f == name))
}

/// `--allow-large`: the switch past the resource estimate ([`within_budget`]).
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct Budget {
    /// Run even where the estimate exceeds the memory or time budget (75 % of this
    /// machine's memory; 12 hours).
    #[arg(long)]
    pub allow_large: bool,
}

/// The most one run may be estimated to take without `--allow-large`.
const TIME_BUDGET_S: f64 = 12.0 * 3600.0;

/// Below this many pair evaluations a run takes seconds: no calibration is needed.
const CALIBRATE_ABOVE_PAIRS: f64 = 2e9;

/// The estimate of one run of `params` (carrying `directions` tangents) and its
/// seconds (`None` below [`CALIBRATE_ABOVE_PAIRS`], where it takes seconds), refused
/// with one line (the estimate and the switch) when it exceeds the budget; a note on
/// stderr when it will take more than a minute.
pub fn within_budget(
    path: &Path,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    budget: Budget,
) -> Result<(flapwing::core::estimate::Estimate, Option<f64>)> {
    use flapwing::core::estimate::{Estimate, Size, bytes, calibrate, duration};
    let e = Estimate::of(Size::of(params).with_directions(directions));
    let calibrated = (e.pairs > CALIBRATE_ABOVE_PAIRS).then(|| e.seconds(calibrate(params)));
    let seconds = calibrated.unwrap_or(0.0);
    // Elsewhere than Linux, a budget of 16 GB.
    let memory = machine_memory_bytes().unwrap_or(16e9);
    let what = format!(
        "{:.0} wing panels, {} steps, {:.0} wake panels at the end: about {} of memory and {}",
        e.wing_panels,
        params.time.steps,
        e.wake_panels,
        bytes(e.memory_bytes),
        calibrated.map_or_else(|| "seconds".into(), duration)
    );
    if !budget.allow_large {
        if e.memory_bytes > 0.75 * memory {
            anyhow::bail!(
                "{}: too large for this machine ({what}, against {} of memory); reduce mesh or time, or pass --allow-large",
                path.display(),
                bytes(memory)
            );
        }
        if seconds > TIME_BUDGET_S {
            anyhow::bail!(
                "{}: too long a run ({what}, beyond the budget of {}); reduce mesh or time, or pass --allow-large",
                path.display(),
                duration(TIME_BUDGET_S)
            );
        }
    }
    if seconds > 60.0 {
        eprintln!("note: {}: {what}", path.display());
    }
    Ok((e, calibrated))
}

/// This machine's memory (Linux: `MemTotal` of /proc/meminfo); `None` elsewhere.
fn machine_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}
