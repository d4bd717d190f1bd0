//! The subcommands, one module each: its arguments (clap) and its work. This is the
//! binary's side: errors are `anyhow`, printed as one line by `main`.

/// `eprintln!` that never panics: a line on stderr, lost if stderr cannot be written.
macro_rules! tell {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        // A stderr that cannot be written (`2>/dev/full`) loses the line, not the run.
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// `println!` through [`print`]: a line on stdout, `Ok` when the reader has gone
/// (`flapwing simulate CASE | head -c 10`), an error on any other failure.
macro_rules! say {
    ($($t:tt)*) => {
        $crate::commands::print(&format!("{}\n", format_args!($($t)*)))
    };
}

pub mod check;
pub mod converge;
pub mod gradient;
pub mod interrupt;
pub mod optimize;
pub mod simulate;
pub mod study;
pub mod sweep;
pub mod window;

use anyhow::Result;
use flapwing::case::Case;
use std::path::{Path, PathBuf};

/// The case `arg` names (a file, else a shipped case) and the path that names it.
pub fn open(arg: &Path, set: &[String]) -> Result<(Case, PathBuf)> {
    Ok(flapwing::cases::open(arg, set)?)
}

/// Where the value of case key `key` came from, as an error names it: `--set` if one
/// of `set` gave it (or a table above it), else the case `path`.
pub fn source_of(path: &Path, set: &[String], key: &str) -> String {
    if flapwing::case::set_by_overrides(set, key) { "--set".into() } else { path.display().to_string() }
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

/// The estimate of one run of `params` (carrying `directions` tangents) and its
/// seconds (`None` where it takes seconds), refused with one line (the estimate and
/// the switch) when it exceeds the budget ([`flapwing::budget`]); a note on stderr when
/// it will take more than a minute.
pub fn within_budget(
    path: &Path,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    budget: Budget,
) -> Result<(flapwing::core::estimate::Estimate, Option<f64>)> {
    within_budget_with(path, params, directions, 0.0, budget)
}

/// [`within_budget`] with `extra_bytes` kept beside the run (reverse mode's record).
pub fn within_budget_with(
    path: &Path,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    extra_bytes: f64,
    budget: Budget,
) -> Result<(flapwing::core::estimate::Estimate, Option<f64>)> {
    within_budget_runs(path, params, directions, flapwing::budget::Runs::ONE, extra_bytes, budget)
}

/// [`within_budget_with`] for several runs of the same plan (dual numbers, central
/// differences).
pub fn within_budget_runs(
    path: &Path,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    runs: flapwing::budget::Runs,
    extra_bytes: f64,
    budget: Budget,
) -> Result<(flapwing::core::estimate::Estimate, Option<f64>)> {
    let planned = plan_or_refuse_runs(&path.display(), params, directions, runs, extra_bytes, budget)?;
    if planned.seconds.is_some_and(|s| s > 60.0) {
        tell!("note: {}: {}", path.display(), planned.summary);
    }
    Ok((planned.estimate, planned.seconds))
}

/// The plan of one run of `params` ([`flapwing::budget::plan`]), or one line naming
/// `what`, the estimate and the way on when it exceeds the budget.
pub fn plan_or_refuse(
    what: &dyn std::fmt::Display,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    budget: Budget,
) -> Result<flapwing::budget::Planned> {
    plan_or_refuse_with(what, params, directions, 0.0, budget)
}

/// [`plan_or_refuse`] with `extra_bytes` kept beside the run (reverse mode's record).
pub fn plan_or_refuse_with(
    what: &dyn std::fmt::Display,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    extra_bytes: f64,
    budget: Budget,
) -> Result<flapwing::budget::Planned> {
    plan_or_refuse_runs(what, params, directions, flapwing::budget::Runs::ONE, extra_bytes, budget)
}

/// [`plan_or_refuse_with`] for several runs of the same plan.
fn plan_or_refuse_runs(
    what: &dyn std::fmt::Display,
    params: &flapwing::core::params::Params<f64>,
    directions: usize,
    runs: flapwing::budget::Runs,
    extra_bytes: f64,
    budget: Budget,
) -> Result<flapwing::budget::Planned> {
    flapwing::budget::plan_runs(params, directions, runs, extra_bytes, budget.allow_large).map_err(|e| {
        let way = if e.overridable { "reduce mesh or time, or pass --allow-large" } else { "reduce mesh or time" };
        anyhow::anyhow!("{what}: {e}; {way}")
    })
}

/// clap's message up to its usage, on one line ("the following required arguments
/// were not provided: --out <OUT>").
pub fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let said: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    let said = said.join(" ");
    said.strip_prefix("error: ").unwrap_or(&said).to_string()
}

/// Another program's error output as one line (its exit status where it said nothing).
pub fn tell_lines(text: &str, status: std::process::ExitStatus) -> String {
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    if lines.is_empty() { format!("it said nothing ({status})") } else { lines.join("; ") }
}
