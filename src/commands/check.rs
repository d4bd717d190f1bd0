//! `flapwing check`: validate a case and print its resolved parameters.

use super::open;
use anyhow::Result;
use std::path::PathBuf;

/// `flapwing check`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Resolve the case; print the derived quantities (as `#` lines) and the case as TOML.
pub fn run(Args { case, set }: Args) -> Result<()> {
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let p = case.resolve()?;
    println!("# {}: valid", path.display());
    println!(
        "# span {:.6} m, root chord {:.6} m, S {:.6} m^2, omega {:.6} rad/s, period {:.6} s, dt {:.6} s",
        p.wing.span_m,
        p.wing.root_chord_m,
        p.reference_area_m2(),
        p.motion.omega_rad_s,
        p.period_s(),
        p.dt_s()
    );
    println!(
        "# steps 0..={}, averaged over steps {}..={}, wing panels {} per half",
        p.time.steps,
        p.time.average_from,
        p.time.steps,
        p.mesh.chordwise * p.mesh.spanwise
    );
    println!("# kernels: {}", flapwing::core::biot_savart::instruction_set());
    print!("{}", case.to_toml_string());
    Ok(())
}
