//! The shipped cases (`assets/cases/*.toml`), built into the binary: an installed
//! `flapwing` opens them by name anywhere (`flapwing simulate paper-k0.75`), with
//! the source tree gone. `flapwing cases` lists them.

use crate::case::{Case, CaseError};
use std::path::{Path, PathBuf};

/// Every shipped case: its name (the file name without `.toml`) and its text.
pub const SHIPPED: &[(&str, &str)] = &[
    ("heave-ar200-k0.5", include_str!("../assets/cases/heave-ar200-k0.5.toml")),
    ("paper-k0.1-twist", include_str!("../assets/cases/paper-k0.1-twist.toml")),
    ("paper-k0.1", include_str!("../assets/cases/paper-k0.1.toml")),
    ("paper-k0.75-spline28", include_str!("../assets/cases/paper-k0.75-spline28.toml")),
    ("paper-k0.75-twist", include_str!("../assets/cases/paper-k0.75-twist.toml")),
    ("paper-k0.75", include_str!("../assets/cases/paper-k0.75.toml")),
    ("steady-ar6-flat", include_str!("../assets/cases/steady-ar6-flat.toml")),
    ("table2-row1", include_str!("../assets/cases/table2-row1.toml")),
    ("table2-row2", include_str!("../assets/cases/table2-row2.toml")),
    ("table2-row3", include_str!("../assets/cases/table2-row3.toml")),
    ("table2-row4", include_str!("../assets/cases/table2-row4.toml")),
    ("table2-row5", include_str!("../assets/cases/table2-row5.toml")),
    ("table2-row6", include_str!("../assets/cases/table2-row6.toml")),
    ("table3-row1", include_str!("../assets/cases/table3-row1.toml")),
    ("table3-row2", include_str!("../assets/cases/table3-row2.toml")),
    ("table3-row3", include_str!("../assets/cases/table3-row3.toml")),
    ("table3-row4", include_str!("../assets/cases/table3-row4.toml")),
    ("table3-row5", include_str!("../assets/cases/table3-row5.toml")),
    ("table3-row6", include_str!("../assets/cases/table3-row6.toml")),
    ("wagner-ar200", include_str!("../assets/cases/wagner-ar200.toml")),
];

/// The text of the shipped case `name` (with or without `.toml`).
pub fn shipped(name: &str) -> Option<&'static str> {
    let name = name.strip_suffix(".toml").unwrap_or(name);
    SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

/// Open the case `arg` names with `overrides` applied: the file at that path if one
/// exists (a file, not a folder), else the shipped case of that name. Also returns the path that names the
/// case in messages and output folders (`NAME.toml` for a shipped case, so that
/// `runs/NAME-001` keeps the whole name).
pub fn open(arg: &Path, overrides: &[String]) -> Result<(Case, PathBuf), CaseError> {
    open_in(arg, overrides).map_err(|e| e.blamed_on_overrides(overrides))
}

/// The shipped case `name` with `overrides` applied, whatever files are here (the
/// window's default case: a `paper-k0.75.toml` it saved here must not replace it).
pub fn open_shipped(name: &str, overrides: &[String]) -> Result<(Case, PathBuf), CaseError> {
    let text = shipped(name)
        .ok_or_else(|| CaseError::Io { file: name.into(), reason: "no shipped case has that name".into() })?;
    shipped_case(name, text, overrides).map_err(|e| e.blamed_on_overrides(overrides))
}

/// The shipped case `name` (text `text`), named `NAME.toml (shipped)` in its errors.
fn shipped_case(name: &str, text: &str, overrides: &[String]) -> Result<(Case, PathBuf), CaseError> {
    let path = PathBuf::from(format!("{}.toml", name.strip_suffix(".toml").unwrap_or(name)));
    Case::from_toml_str(text, &format!("{} (shipped)", path.display()), overrides).map(|case| (case, path))
}

/// [`open`], its errors naming the file.
fn open_in(arg: &Path, overrides: &[String]) -> Result<(Case, PathBuf), CaseError> {
    // `NAME` where `NAME.toml` is a file here: that file, as `NAME.toml` would be (a
    // user's edited copy of a shipped case, which the shipped one silently beat).
    let with_toml =
        arg.as_os_str().to_str().filter(|a| !a.ends_with(".toml")).map(|a| PathBuf::from(format!("{a}.toml")));
    if let Some(file) = with_toml.filter(|f| !arg.exists() && f.is_file()) {
        return Case::load(&file, overrides).map(|case| (case, file));
    }
    // A folder of that name (a run written with `--out NAME`) is not a case file.
    let name = arg.to_str().filter(|_| !arg.is_file() && arg.components().count() == 1);
    match name.and_then(|n| shipped(n).map(|text| (n, text))) {
        Some((n, text)) => shipped_case(n, text, overrides),
        None => match Case::load(arg, overrides) {
            Err(CaseError::Io { file, reason }) if !arg.exists() => Err(CaseError::Io {
                file,
                reason: format!("{reason}, and no shipped case has that name (`flapwing cases` lists them)"),
            }),
            other => other.map(|case| (case, arg.to_path_buf())),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error in a value `--set` gave names `--set`, not the file, which may not
    /// hold the key at all; one in the file's own value names the file.
    #[test]
    fn errors_in_set_values_name_the_set() {
        let err = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            open(Path::new("paper-k0.75"), &sets).expect_err("refused").to_string()
        };
        assert_eq!(
            err(&["flight.reduced_frequency=-1"]),
            "--set: flight.reduced_frequency: must be positive, got -1.0"
        );
        assert!(err(&["mesh.chordwsie=4"]).starts_with("--set: mesh.chordwsie: unknown field"));
        assert!(err(&["wing=[3]"]).starts_with("--set: wing: must be a table"));
        assert_eq!(
            err(&["morphing.twist1.knots_deg=[0, -100, 0]"]),
            "--set: morphing.twist1.knots_deg: must lie within ±90 deg, got a knot of -100.0"
        );
        // A key under the one refused came from --set, the rest perhaps from the file.
        assert!(
            err(&["morphing.twist3.amplitude_deg=1"])
                .starts_with("paper-k0.75.toml (shipped) with --set: morphing.twist3: unknown field")
        );
        // The run's length is refused by the file's key, with both keys named.
        let e = err(&["time.steps_per_period=1000000"]);
        assert!(e.starts_with("paper-k0.75.toml (shipped): time.periods: 1250000 steps (time.periods x"), "{e}");
    }

    /// `NAME` opens `NAME.toml` where that file exists (before the shipped case of the
    /// name), and `NAME` itself where it is a file.
    #[test]
    fn a_local_copy_of_a_shipped_case_wins() {
        let dir = tempfile::tempdir().expect("temp dir");
        let copy = dir.path().join("paper-k0.75.toml");
        let text = shipped("paper-k0.75").expect("shipped").replace("root_pitch_deg = 5.0", "root_pitch_deg = 3.0");
        assert!(text.contains("root_pitch_deg = 3.0"), "the shipped case has no root pitch of 5");
        std::fs::write(&copy, text).expect("write");
        let bare = dir.path().join("paper-k0.75");
        let (case, path) = open(&bare, &[]).expect("opens");
        assert_eq!((case.flight.root_pitch_deg, path), (3.0, copy.clone()));
        let (case, _) = open(&copy, &[]).expect("opens");
        assert_eq!(case.flight.root_pitch_deg, 3.0);
        // Elsewhere the name is the shipped case.
        let (case, path) = open(Path::new("paper-k0.75"), &[]).expect("shipped");
        assert_eq!((case.flight.root_pitch_deg, path), (5.0, PathBuf::from("paper-k0.75.toml")));
        assert_eq!(open_shipped("paper-k0.75", &[]).expect("shipped").0.flight.root_pitch_deg, 5.0);
    }

    /// Every file in `assets/cases` is shipped, and every shipped case is valid.
    #[test]
    fn every_case_file_is_shipped_and_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cases");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .expect("assets/cases")
            .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".toml").map(str::to_string))
            .collect();
        files.sort();
        let mut names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
        names.sort();
        assert_eq!(files, names, "assets/cases and SHIPPED differ");
        for (name, text) in SHIPPED {
            let on_disk = std::fs::read_to_string(dir.join(format!("{name}.toml"))).expect("case file");
            assert_eq!(*text, on_disk, "{name}");
            Case::from_toml_str(text, name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    /// A name opens the shipped case (with or without `.toml`); an unknown name says
    /// that no shipped case has it.
    #[test]
    fn names_open_shipped_cases() {
        let (case, path) = open(Path::new("paper-k0.75"), &[]).expect("shipped");
        assert_eq!(path, PathBuf::from("paper-k0.75.toml"));
        assert_eq!(case, Case::from_toml_str(shipped("paper-k0.75").expect("text"), "x", &[]).expect("case"));
        let (case, path) = open(Path::new("wagner-ar200.toml"), &["title='mine'".into()]).expect("with .toml");
        assert_eq!(path, PathBuf::from("wagner-ar200.toml"));
        assert_eq!(case.title.as_deref(), Some("mine"), "the overrides apply");
        let err = open(Path::new("no-such-case"), &[]).expect_err("unknown").to_string();
        assert!(err.contains("no-such-case") && err.contains("flapwing cases"), "{err}");
    }
}
