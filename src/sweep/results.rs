//! A sweep folder read back: its manifest (`sweep.json`), each point's state and
//! numbers, and the table (`results.csv`, `results.md`) made of them.
//!
//! A point's folder `points/NNNN/` holds its `case.toml`, its `log.txt`, and once it
//! ran, either `result/` (the command's results folder, committed whole, so present
//! means complete) or `failed.json` (`status`, `error`).

use super::{Command, folder};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The sweep folder's `sweep.json`: what was expanded, so that `collect` and every
/// point's task need nothing but the folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep file it was expanded from, as given.
    pub spec: String,
    /// `simulate`, `optimize` or `gradient`.
    pub command: String,
    /// `product` or `zip`.
    pub combine: String,
    /// The command's further arguments.
    pub args: Vec<String>,
    /// The axes' keys, in order.
    pub axes: Vec<String>,
    /// The sweep file's title, if it has one.
    #[serde(default)]
    pub title: Option<String>,
    /// Every point: its index and its values as TOML text.
    pub points: Vec<ManifestPoint>,
}

/// One point of a [`Manifest`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestPoint {
    /// 1-based index (its folder is [`folder`] of it).
    pub point: usize,
    /// One value per axis, as TOML text.
    pub values: Vec<String>,
}

impl Manifest {
    /// The command the points run.
    pub fn command(&self) -> Option<Command> {
        match self.command.as_str() {
            "simulate" => Some(Command::Simulate),
            "optimize" => Some(Command::Optimize),
            "gradient" => Some(Command::Gradient),
            _ => None,
        }
    }

    /// Read `dir/sweep.json`.
    pub fn read(dir: &Path) -> Result<Self, String> {
        let path = dir.join("sweep.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "{}: not found; is {} a sweep folder (made by flapwing sweep SPEC --out DIR)?",
                    path.display(),
                    dir.display()
                )
            } else {
                format!("{}: cannot read: {e}", path.display())
            }
        })?;
        let m: Self =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a sweep manifest: {e}", path.display()))?;
        if m.command().is_none() {
            return Err(format!(
                "{}: command: `{}` is not one of simulate, optimize, gradient",
                path.display(),
                m.command
            ));
        }
        Ok(m)
    }
}

/// Where a point stands.
#[derive(Clone, Debug, PartialEq)]
pub enum State {
    /// Its result folder is complete.
    Done,
    /// It ran and failed: the reason.
    Failed(String),
    /// An optimization interrupted before its end: its folder holds the best design so
    /// far (a rerun replaces it).
    Interrupted,
    /// Its result folder is there but its numbers cannot be read (a file deleted or
    /// damaged by hand): the reason. A rerun replaces it.
    Damaged(String),
    /// Not run, running, or killed before its end.
    Pending,
}

impl State {
    /// The word in `results.csv`'s `status`.
    pub fn word(&self) -> &'static str {
        match self {
            State::Done => "done",
            State::Failed(_) | State::Damaged(_) => "failed",
            State::Interrupted => "interrupted",
            State::Pending => "pending",
        }
    }
}

/// The folder of point `index` in sweep folder `dir`.
pub fn point_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join("points").join(folder(index))
}

/// The state of the point whose folder is `dir`, running `command`.
pub fn state(dir: &Path, command: Command) -> State {
    let result = dir.join("result");
    if result.join(crate::output::run_dir::FILES).is_file() {
        let file = result.join(command.result_file());
        return match read_json(&file).and_then(|j| numbers(&j, command).map(|n| (j, n))) {
            Err(e) => State::Damaged(format!("{e}; the sweep again replaces it")),
            Ok((j, _)) if command == Command::Optimize && j["status"] == "interrupted" => State::Interrupted,
            Ok(_) => State::Done,
        };
    }
    match read_json(&dir.join("failed.json")) {
        Ok(j) => State::Failed(j["error"].as_str().unwrap_or("no reason recorded").to_string()),
        Err(_) => State::Pending,
    }
}

/// The means a complete result holds (for `optimize` the start's), or which is missing.
fn numbers(j: &serde_json::Value, command: Command) -> Result<[f64; 3], String> {
    let at = |v: &serde_json::Value, k: &str| {
        v[k].as_f64().ok_or_else(|| format!("{}: {k} is not a number", command.result_file()))
    };
    let v = match command {
        Command::Simulate => [at(j, "CL")?, at(j, "CT")?, at(j, "CP")?],
        Command::Optimize => [at(&j["baseline"], "CL")?, at(&j["baseline"], "CT")?, at(j, "CL")?],
        Command::Gradient => {
            let f = &j["functions"];
            [at(&f["CL"], "value")?, at(&f["CT"], "value")?, at(&f["CP"], "value")?]
        }
    };
    Ok(v)
}

fn read_json(path: &Path) -> Result<serde_json::Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))
}

/// One row of the results.
#[derive(Clone, Debug)]
pub struct Row {
    /// The point's index.
    pub point: usize,
    /// Its values, as TOML text.
    pub values: Vec<String>,
    /// Where it stands.
    pub state: State,
    /// Mean lift, thrust and power coefficients and the efficiency (`None` where
    /// undefined) of the point's case (for `optimize`: of its start).
    pub means: Option<[Option<f64>; 4]>,
    /// For `optimize`: the optimum's C_L, C_T, C_P, η.
    pub optimum: Option<[Option<f64>; 4]>,
    /// For `optimize`: whether the optimum meets every constraint.
    pub feasible: Option<bool>,
    /// The run's seconds.
    pub seconds: Option<f64>,
    /// What the run warned of (impossible means, an optimizer's early end), from its
    /// result's `warnings`.
    pub warnings: Vec<String>,
}

/// Every point of the sweep in `dir`, in order.
pub fn read(dir: &Path) -> Result<(Manifest, Vec<Row>), String> {
    let m = Manifest::read(dir)?;
    let command = m.command().ok_or("unknown command")?;
    let rows = m.points.iter().map(|p| row(&point_dir(dir, p.point), p, command)).collect();
    Ok((m, rows))
}

fn row(dir: &Path, p: &ManifestPoint, command: Command) -> Row {
    let mut r = Row {
        point: p.point,
        values: p.values.clone(),
        state: state(dir, command),
        means: None,
        optimum: None,
        feasible: None,
        seconds: None,
        warnings: Vec::new(),
    };
    if !matches!(r.state, State::Done | State::Interrupted) {
        return r;
    }
    let file = dir.join("result").join(command.result_file());
    let Ok(j) = read_json(&file) else { return r };
    let f = |v: &serde_json::Value| v.as_f64();
    r.seconds = f(&j["seconds"]);
    r.warnings = j["warnings"].as_array().into_iter().flatten().filter_map(|w| w.as_str().map(String::from)).collect();
    match command {
        Command::Simulate => r.means = Some([f(&j["CL"]), f(&j["CT"]), f(&j["CP"]), f(&j["efficiency"])]),
        Command::Gradient => {
            let v = |k: &str| f(&j["functions"][k]["value"]);
            r.means = Some([v("CL"), v("CT"), v("CP"), v("efficiency")]);
        }
        Command::Optimize => {
            let b = &j["baseline"];
            r.means = Some([f(&b["CL"]), f(&b["CT"]), f(&b["CP"]), f(&b["efficiency"])]);
            r.optimum = Some([f(&j["CL"]), f(&j["CT"]), f(&j["CP"]), f(&j["efficiency"])]);
            r.feasible = j["feasible"].as_bool();
        }
    }
    r
}

/// A number as `results.csv` writes it: Rust's shortest text that reads back to the
/// same bits; empty where there is none.
fn exact(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

/// `results.csv`: `point`, one column per axis key, `CL`, `CT`, `CP`, `efficiency`
/// (for `optimize` the start's, then `optimum_CL` … `optimum_efficiency`, `feasible`),
/// `seconds`, `status`, `error`, `warnings` (the run's, joined by "; ").
pub fn csv(m: &Manifest, rows: &[Row]) -> Result<Vec<u8>, csv::Error> {
    let optimize = m.command().is_some_and(|c| c == Command::Optimize);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head: Vec<String> = vec!["point".into()];
    head.extend(m.axes.iter().cloned());
    head.extend(["CL", "CT", "CP", "efficiency"].map(String::from));
    if optimize {
        head.extend(["optimum_CL", "optimum_CT", "optimum_CP", "optimum_efficiency", "feasible"].map(String::from));
    }
    head.extend(["seconds", "status", "error", "warnings"].map(String::from));
    w.write_record(&head)?;
    for r in rows {
        let mut rec = vec![r.point.to_string()];
        rec.extend(r.values.iter().cloned());
        rec.extend(r.means.unwrap_or_default().map(exact));
        if optimize {
            rec.extend(r.optimum.unwrap_or_default().map(exact));
            rec.push(r.feasible.map_or_else(String::new, |b| b.to_string()));
        }
        rec.push(exact(r.seconds));
        rec.push(r.state.word().into());
        rec.push(match &r.state {
            State::Failed(e) | State::Damaged(e) => e.clone(),
            _ => String::new(),
        });
        rec.push(r.warnings.join("; "));
        w.write_record(&rec)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// How many points are in each state: (done, failed, interrupted, pending).
pub fn counts(rows: &[Row]) -> (usize, usize, usize, usize) {
    let n = |w: &str| rows.iter().filter(|r| r.state.word() == w).count();
    (n("done"), n("failed"), n("interrupted"), n("pending"))
}

/// `results.md`: a heading with the counts, the table (four decimals), the failed
/// points' reasons, and the figures (`figures`: file names beside it).
pub fn markdown(m: &Manifest, rows: &[Row], figures: &[String], notes: &[String]) -> String {
    let optimize = m.command().is_some_and(|c| c == Command::Optimize);
    let (done, failed, interrupted, pending) = counts(rows);
    let mut md = format!(
        "# {}\n\nSweep {} ({}, {} points): {done} done, {failed} failed, {interrupted} interrupted, {pending} pending.\n\n",
        m.title.clone().unwrap_or_else(|| format!("Sweep {}", m.spec)),
        m.spec,
        m.command,
        rows.len()
    );
    let mut head: Vec<String> = vec!["point".into()];
    head.extend(m.axes.iter().map(|a| format!("`{a}`")));
    head.extend(["C_L", "C_T", "C_P", "η"].map(String::from));
    if optimize {
        head.extend(["optimum C_L", "optimum C_T", "optimum C_P", "optimum η", "feasible"].map(String::from));
    }
    head.extend(["s", "status"].map(String::from));
    md.push_str(&format!("| {} |\n|{}\n", head.join(" | "), "---|".repeat(head.len())));
    // Four decimals, or an exponent from 1e5 on (a diverged point's C_P of 6.9e27).
    let four = |v: Option<f64>| v.map_or_else(|| "—".to_string(), |x| crate::core::sanity::Shown(x).to_string());
    for r in rows {
        let mut cells = vec![folder(r.point)];
        cells.extend(r.values.iter().map(|v| v.replace('|', "\\|")));
        cells.extend(r.means.unwrap_or_default().map(four));
        if optimize {
            cells.extend(r.optimum.unwrap_or_default().map(four));
            cells.push(r.feasible.map_or_else(|| "—".into(), |b| if b { "yes".into() } else { "NO".into() }));
        }
        cells.push(r.seconds.map_or_else(|| "—".into(), |s| format!("{s:.2}")));
        let warned = if r.warnings.is_empty() { "" } else { " (warned)" };
        cells.push(format!("{}{warned}", r.state.word()));
        md.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    for r in rows {
        if let State::Failed(e) | State::Damaged(e) = &r.state {
            md.push_str(&format!("\nPoint {} failed: {e}\n", folder(r.point)));
        }
        for w in &r.warnings {
            md.push_str(&format!("\nPoint {}: warning: {w}\n", folder(r.point)));
        }
    }
    for n in notes {
        md.push_str(&format!("\n{n}\n"));
    }
    for f in figures {
        md.push_str(&format!("\n![{f}]({f})\n"));
    }
    md
}
