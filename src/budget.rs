//! The budget a run must fit before it starts: its estimated memory
//! ([`crate::core::estimate`]) against this machine's, and its estimated time against
//! a limit. The command line refuses a run beyond it unless `--allow-large`; the
//! window refuses it always (it would take the window down with it).

use crate::core::estimate::{Estimate, Size, bytes, calibrate, duration};
use crate::core::params::Params;

/// The most one run may be estimated to take.
pub const TIME_BUDGET_S: f64 = 12.0 * 3600.0;

/// The share of this machine's memory one run may be estimated to need.
pub const MEMORY_SHARE: f64 = 0.75;

/// Below this many pair evaluations a run takes seconds: no calibration is needed.
pub const CALIBRATE_ABOVE_PAIRS: f64 = 2e9;

/// A run's estimate, within the budget or not.
#[derive(Clone, Debug)]
pub struct Planned {
    /// The estimate.
    pub estimate: Estimate,
    /// Memory with what the caller keeps besides the run (the window's frames).
    pub memory_bytes: f64,
    /// Seconds, from a calibration; `None` below [`CALIBRATE_ABOVE_PAIRS`].
    pub seconds: Option<f64>,
    /// The estimate in words ("120 wing panels, 320 steps, …: about 32 MB of memory
    /// and 20 s").
    pub summary: String,
}

/// A run beyond the budget: the estimate and what is exceeded, in words, and whether
/// `allow_large` would run it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct TooLarge {
    /// The estimate and what it exceeds.
    pub message: String,
    /// Beyond the budget only (not beyond the whole memory): `allow_large` runs it.
    pub overridable: bool,
}

/// Estimate one run of `params` carrying `directions` tangents, with `extra_bytes`
/// kept besides it; an error when it exceeds the budget and `allow_large` is false,
/// and always when it exceeds the whole memory.
pub fn plan(params: &Params<f64>, directions: usize, extra_bytes: f64, allow_large: bool) -> Result<Planned, TooLarge> {
    let estimate = Estimate::of(Size::of(params).with_directions(directions));
    // Once a process (half a second): the window plans every design it runs.
    static SECONDS_PER_PAIR: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    let seconds = (estimate.pairs > CALIBRATE_ABOVE_PAIRS)
        .then(|| estimate.seconds(*SECONDS_PER_PAIR.get_or_init(|| calibrate(params))));
    let memory_bytes = estimate.memory_bytes + extra_bytes;
    let summary = format!(
        "{:.0} wing panels, {} steps, {:.0} wake panels at the end: about {} of memory and {}",
        estimate.wing_panels,
        params.time.steps,
        estimate.wake_panels,
        bytes(memory_bytes),
        seconds.map_or_else(|| "a few seconds".into(), duration)
    );
    // Elsewhere than Linux, a machine of 16 GB.
    let memory = machine_memory_bytes().unwrap_or(16e9);
    if memory_bytes > memory {
        // Not even `allow_large`: the allocation would fail and abort the process.
        return Err(TooLarge {
            message: format!("needs more memory than this machine has ({summary}, against {})", bytes(memory)),
            overridable: false,
        });
    }
    if !allow_large {
        if memory_bytes > MEMORY_SHARE * memory {
            let message = format!("too large for this machine ({summary}, against {} of memory)", bytes(memory));
            return Err(TooLarge { message, overridable: true });
        }
        if seconds.is_some_and(|s| s > TIME_BUDGET_S) {
            let message = format!("too long a run ({summary}, beyond the budget of {})", duration(TIME_BUDGET_S));
            return Err(TooLarge { message, overridable: true });
        }
    }
    Ok(Planned { estimate, memory_bytes, seconds, summary })
}

/// This machine's memory (Linux: `MemTotal` of /proc/meminfo); `None` elsewhere.
pub fn machine_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}
