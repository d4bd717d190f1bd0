//! `flapwing simulate`: run a case and write its folder.

use super::open;
use anyhow::{Context, Result, bail};
use flapwing::core::solver::Simulation;
use flapwing::output;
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
    /// Allow writing into a folder that already holds a run.
    #[arg(long)]
    force: bool,
}

/// Run the case; write `history.csv`, `wing.vtp`, `wake.vtp`, `case.toml` and (last)
/// `summary.json`; print a one-line summary.
pub fn run(Args { case, set, out, force }: Args) -> Result<()> {
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let params = case.resolve()?;
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(path, ""));
    if dir.join("summary.json").exists() && !force {
        bail!("{}: already holds a run (summary.json); choose another --out or pass --force", dir.display());
    }
    let started = Instant::now();
    let mut sim = Simulation::new(params);
    let means = sim.run().with_context(|| format!("{}: simulation failed", path.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        output::write_atomic(&dir.join(name), bytes)
            .with_context(|| format!("{}: cannot write", dir.join(name).display()))
    };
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
        "efficiency": if means.cp.abs() > 1e-12 { Some(means.efficiency) } else { None },
        "steps": sim.step(),
        "average_from_step": sim.params().time.average_from,
        "wing_panels": sim.wing_panels() * halves,
        "wake_panels": wake.panels() * halves,
        "seconds": seconds,
    });
    write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    // With no flapping there is no power and no efficiency.
    let eta = if means.cp.abs() > 1e-12 { format!("{:.4}", means.efficiency) } else { "n/a".into() };
    println!(
        "{}: CL {:.4}  CT {:.4}  CP {:.4}  eta {eta}  ({} steps, {} wake panels, {:.3} s) -> {}",
        path.display(),
        means.cl,
        means.ct,
        means.cp,
        sim.step(),
        wake.panels() * halves,
        seconds,
        dir.display()
    );
    Ok(())
}
