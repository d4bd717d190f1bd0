//! `flapwing check`: validate a case and print its resolved parameters.

use super::{Budget, open, within_budget};
use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::PathBuf;

/// `flapwing check`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    #[command(flatten)]
    budget: Budget,
}

/// Resolve the case, estimate its cost (refused as `simulate` refuses it) and compute
/// its first step (so "valid" means it runs); print the derived quantities and the
/// estimate (as `#` lines) and the case as TOML.
pub fn run(Args { case, set, budget }: Args) -> Result<()> {
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let p = case.resolve()?;
    // The variables `optimize` would free must exist and pair, as `optimize` checks them.
    let design = flapwing::core::sensitivity::design_variables(&p);
    flapwing::core::optimize::check_free(&case.optimize.variables, &design, case.optimize.sin_cos())
        .with_context(|| super::source_of(path, &set, "optimize.variables"))?;
    let (e, seconds) = within_budget(path, &p, 0, budget)?;
    flapwing::core::solver::Simulation::new(p.clone())
        .advance()
        .with_context(|| format!("{}: the first step cannot be computed", path.display()))?;
    let mut out = String::new();
    // A shipped case is named as its errors name it (the file of that name is not here).
    let shipped = !path.exists() && path.to_str().and_then(flapwing::cases::shipped).is_some();
    writeln!(out, "# {}{}: valid", path.display(), if shipped { " (shipped)" } else { "" })?;
    writeln!(
        out,
        "# span {:.6} m, root chord {:.6} m, S {:.6} m^2, omega {:.6} rad/s, period {:.6} s, dt {:.6} s",
        p.wing.span_m,
        p.wing.root_chord_m,
        p.reference_area_m2(),
        p.motion.omega_rad_s,
        p.period_s(),
        p.dt_s()
    )?;
    writeln!(
        out,
        "# steps 0..={}, averaged over steps {}..={}, wing panels {} per half",
        p.time.steps,
        p.time.average_from,
        p.time.steps,
        p.mesh.chordwise * p.mesh.spanwise
    )?;
    writeln!(
        out,
        "# estimate: {} of memory, {:.2e} Biot-Savart evaluations, {}",
        flapwing::core::estimate::bytes(e.memory_bytes),
        e.pairs,
        seconds.map_or_else(
            || "a few seconds".into(),
            |s| format!("{} (calibrated)", flapwing::core::estimate::duration(s))
        )
    )?;
    writeln!(out, "# kernels: {}", flapwing::core::biot_savart::instruction_set())?;
    out.push_str(&case.to_toml_string());
    super::print(&out)
}
