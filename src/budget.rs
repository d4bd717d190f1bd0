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
    plan_runs(params, directions, Runs::ONE, extra_bytes, allow_large)
}

/// How many runs of one plan a command makes: dual numbers make one run a variable,
/// central differences two and a centre run; `at_once` of them run side by side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Runs {
    /// The runs in all.
    pub count: usize,
    /// The most that run at the same time (their memory adds up).
    pub at_once: usize,
}

impl Runs {
    /// One run.
    pub const ONE: Self = Self { count: 1, at_once: 1 };
}

/// [`plan`] for `runs` runs of `params`: their time adds up, and the memory of the
/// ones side by side.
pub fn plan_runs(
    params: &Params<f64>,
    directions: usize,
    runs: Runs,
    extra_bytes: f64,
    allow_large: bool,
) -> Result<Planned, TooLarge> {
    let estimate = Estimate::of(Size::of(params).with_directions(directions));
    let (count, at_once) = (runs.count.max(1) as f64, runs.at_once.clamp(1, runs.count.max(1)) as f64);
    // Once a process (half a second): the window plans every design it runs.
    static SECONDS_PER_PAIR: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    let seconds = (count * estimate.pairs > CALIBRATE_ABOVE_PAIRS)
        .then(|| count * estimate.seconds(*SECONDS_PER_PAIR.get_or_init(|| calibrate(params))));
    let memory_bytes = at_once * estimate.memory_bytes + extra_bytes;
    let of_runs = if runs.count > 1 { format!(" in {} runs", runs.count) } else { String::new() };
    let summary = format!(
        "{:.0} wing panels, {} steps, {:.0} wake panels at the end: about {} of memory and {}{of_runs}",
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Several runs of one plan: their time adds up, the memory of those side by side.
    #[test]
    fn runs_add_time_and_the_memory_of_those_at_once() {
        let sets = ["time.periods=2.5".to_string()];
        let text = crate::cases::shipped("paper-k0.75").expect("shipped");
        let params = crate::case::Case::from_toml_str(text, "paper-k0.75", &sets).expect("case").resolve().expect("p");
        let one = plan(&params, 1, 0.0, true).expect("one run");
        let many = plan_runs(&params, 1, Runs { count: 28, at_once: 2 }, 0.0, true).expect("28 runs");
        assert_eq!(many.memory_bytes, 2.0 * one.memory_bytes);
        // One run of 100 steps is below the calibration's threshold; 28 of them are not.
        let pairs = one.estimate.pairs;
        assert!(pairs < CALIBRATE_ABOVE_PAIRS && 28.0 * pairs > CALIBRATE_ABOVE_PAIRS, "{pairs:e} pairs a run");
        let seconds = many.seconds.expect("timed");
        let per_pair = seconds / (28.0 * one.estimate.pairs);
        assert!(per_pair > 0.0 && per_pair.is_finite(), "{seconds} s");
        assert!(many.summary.contains("in 28 runs"), "{}", many.summary);
        // Side by side no more than there are runs.
        let two = plan_runs(&params, 1, Runs { count: 2, at_once: 8 }, 0.0, true).expect("2 runs");
        assert_eq!(two.memory_bytes, 2.0 * one.memory_bytes);
    }
}
