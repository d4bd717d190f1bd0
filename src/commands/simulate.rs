//! `flapwing simulate`: run a case and write its folder.

use super::{Budget, open, within_budget};
use anyhow::{Context, Result};
use flapwing::core::sanity::{self, Shown};
use flapwing::core::solver::Simulation;
use flapwing::output;
use flapwing::output::run_dir::RunDir;
use std::path::PathBuf;
use std::time::Instant;

/// `flapwing simulate`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path, the value parsed as TOML (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output folder (default: a fresh runs/<case>-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (the old run's files are
    /// deleted once the new run is in place; other files are kept).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: Budget,
}

/// Run the case; write `history.csv`, `wing.vtp`, `wake.vtp`, `case.toml` and
/// `summary.json` into a folder that appears whole at the end; print a one-line
/// summary, and a warning for each physically impossible mean.
pub fn run(Args { case, set, out, force, budget }: Args) -> Result<()> {
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let params = case.resolve()?;
    within_budget(path, &params, 0, budget)?;
    // Not polled: an interrupt keeps nothing of a simulation, so the handler ends it at
    // once (a step of a big case takes minutes), removing the private folder.
    let run = RunDir::new(out.as_deref(), path, "", force)?;
    let started = Instant::now();
    let mut sim = Simulation::new(params);
    let bar = output::progress(sim.params().time.steps as u64, &path.display().to_string());
    while !sim.is_done() {
        sim.advance().with_context(|| format!("{}: simulation failed", path.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let means = sim.means();
    let seconds = started.elapsed().as_secs_f64();
    let verdict = sanity::judge(&means, sim.params());
    let write = |name: &str, bytes: &[u8]| run.write(name, bytes);
    write("history.csv", &output::history_csv(&sim)?)?;
    let lat = sim.lattice();
    let wing = output::lattice_vtp(
        sim.surface_nodes(),
        lat.cols,
        &[("circulation", sim.gamma()), ("pressure_jump", sim.pressure())],
    );
    write("wing.vtp", &wing)?;
    let wake = sim.wake();
    write("wake.vtp", &output::lattice_vtp(&wake.corners, wake.cols, &[("circulation", &wake.gamma)]))?;
    write("case.toml", case.to_toml_string().as_bytes())?;
    let halves = if sim.params().wake.symmetry { 2 } else { 1 };
    let summary = serde_json::json!({
        "case": path.display().to_string(),
        "CL": means.cl,
        "CT": means.ct,
        "CP": means.cp,
        "CP_force": means.cp_force,
        "CP_pressure": means.cp_pressure,
        "efficiency": verdict.efficiency,
        "no_efficiency": verdict.no_efficiency,
        "steps": sim.step(),
        "average_from_step": sim.params().time.average_from,
        "wing_panels": sim.wing_panels() * halves,
        "wake_panels": wake.panels() * halves,
        "seconds": seconds,
        "warnings": verdict.warnings,
    });
    write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    let dir = run.commit()?;
    for w in &verdict.warnings {
        tell!("warning: {}: {w}", path.display());
    }
    let eta = verdict.efficiency.map_or_else(|| "n/a".into(), |e| Shown(e).to_string());
    say!(
        "{}: CL {}  CT {}  CP {}  eta {eta}  ({} steps, {} wake panels, {:.3} s) -> {}",
        path.display(),
        Shown(means.cl),
        Shown(means.ct),
        Shown(means.cp),
        sim.step(),
        wake.panels() * halves,
        seconds,
        dir.display()
    )?;
    Ok(())
}
