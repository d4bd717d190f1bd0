//! The subcommands, one module each: its arguments (clap) and its work. This is the
//! binary's side: errors are `anyhow`, printed as one line by `main`.

pub mod check;
pub mod gradient;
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
pub fn list_cases() {
    for (name, text) in flapwing::cases::SHIPPED {
        let title = Case::from_toml_str(text, name, &[]).ok().and_then(|c| c.title).unwrap_or_default();
        println!("{name:<26} {title}");
    }
}
