//! Sweeps: a base case and axes of dotted case keys, expanded into points, each a
//! whole case file that `simulate` (or `optimize`, `gradient`) runs as is.
//!
//! A sweep file is TOML:
//!
//! ```toml
//! base = "paper-k0.75.toml"          # a case file, relative to the sweep file (or a shipped case's name)
//! command = "simulate"               # "simulate", "optimize" or "gradient"
//! combine = "product"                # or "zip"
//! [axes]
//! "flight.reduced_frequency" = [0.25, 0.5, 0.75]
//! "flapping.amplitude_deg" = { from = 15.0, to = 45.0, count = 3 }
//! ```
//!
//! [`Spec::load`] reads it; [`Spec::points`] expands and validates every point before
//! anything runs. [`results`] reads a sweep folder's points back into one table, and
//! [`maps`] draws its figures.

pub mod maps;
pub mod results;

use crate::case::Case;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Most points a sweep may have (a product of axes grows fast; Slurm's default
/// `MaxArraySize` is 1001 tasks).
pub const MAX_POINTS: usize = 100_000;

/// Most values an axis made by `{ from, to, count }` may have.
pub const MAX_COUNT: i64 = 10_000;

/// Why a sweep file cannot be used: the file, the key and the reason.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// The sweep file.
        file: String,
        /// The operating system's reason.
        reason: String,
    },
    /// A key of the sweep file is missing, unknown, of the wrong type or out of range,
    /// or a point it makes is not a valid case.
    #[error("{file}: {key}: {reason}")]
    Invalid {
        /// The sweep file.
        file: String,
        /// The key (`base`, `axes."flight.reduced_frequency"[2]`, `point 0007`).
        key: String,
        /// Why it is refused.
        reason: String,
    },
}

/// What each point runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// `flapwing simulate`: the means.
    Simulate,
    /// `flapwing optimize`: an optimum from the point's case.
    Optimize,
    /// `flapwing gradient`: the means and their gradients.
    Gradient,
}

impl Command {
    /// The subcommand's name.
    pub fn name(self) -> &'static str {
        match self {
            Command::Simulate => "simulate",
            Command::Optimize => "optimize",
            Command::Gradient => "gradient",
        }
    }

    /// The file a complete point's result folder has (read by [`results`]).
    pub fn result_file(self) -> &'static str {
        match self {
            Command::Simulate | Command::Optimize => "summary.json",
            Command::Gradient => "gradient.json",
        }
    }
}

/// How the axes make points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// Every combination, the last axis fastest.
    Product,
    /// The i-th value of every axis together (the axes of one length).
    Zip,
}

/// One axis: a dotted case key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The key, as `--set` takes it.
    pub key: String,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
}

/// A sweep file, read and checked (its points by [`Spec::points`]).
#[derive(Clone, Debug)]
pub struct Spec {
    /// The sweep file, as given.
    pub file: PathBuf,
    /// What names the base case in messages (its path, or `NAME.toml (shipped)`).
    pub base_name: String,
    /// The base case's text.
    pub base_text: String,
    /// What each point runs.
    pub command: Command,
    /// How the axes combine.
    pub combine: Combine,
    /// Further arguments of the command (`["--max-iter", "30"]`), the same for every point.
    pub args: Vec<String>,
    /// The axes, in the file's order.
    pub axes: Vec<Axis>,
    /// A title for `results.md`.
    pub title: Option<String>,
}

/// One point of a sweep.
#[derive(Clone, Debug)]
pub struct Point {
    /// 1-based; names its folder ([`folder`]).
    pub index: usize,
    /// One value per axis.
    pub values: Vec<toml::Value>,
    /// The base case with this point's values set.
    pub case: Case,
}

/// A point's folder name: its index in four digits (`0007`).
pub fn folder(index: usize) -> String {
    format!("{index:04}")
}

/// A value as TOML text (`0.25`, `"force"`, `[1, 2]`): how it is set, shown and
/// written in `results.csv`.
pub fn value_text(v: &toml::Value) -> String {
    v.to_string()
}

/// A value's text with an integer written as the float it sets (`45` as `45.0`): the
/// case reads both as the same number, so a sweep that gives both gives one point
/// twice.
fn number_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Integer(i) => toml::Value::Float(*i as f64).to_string(),
        other => value_text(other),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    base: String,
    #[serde(default)]
    command: Option<String>,
    #[serde(default)]
    combine: Option<String>,
    #[serde(default)]
    args: Vec<String>,
    #[serde(default)]
    title: Option<String>,
    axes: toml::Table,
}

impl Spec {
    /// Read the sweep file at `path` (at most [`crate::case::MAX_CASE_BYTES`]); its base
    /// case is read relative to its folder, else taken as a shipped case's name.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        use std::io::Read;
        let file = path.display().to_string();
        let io = |reason: String| SweepError::Io { file: file.clone(), reason };
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(crate::case::MAX_CASE_BYTES + 1).read_to_end(&mut bytes))
            .map_err(|e| io(e.to_string()))?;
        if bytes.len() as u64 > crate::case::MAX_CASE_BYTES {
            return Err(io("larger than 1 MiB, which no sweep file is".into()));
        }
        let text = String::from_utf8(bytes).map_err(|_| io("not UTF-8 text".into()))?;
        let folder = path.parent().unwrap_or(Path::new(""));
        Self::from_toml_str(&text, path, |base| {
            let at = folder.join(base);
            if at.is_dir() {
                return Err(format!("{} is a folder, not a case file", at.display()));
            }
            if at.is_file() {
                let text = std::fs::read_to_string(&at).map_err(|e| format!("{}: cannot read: {e}", at.display()))?;
                return Ok((at.display().to_string(), text));
            }
            match crate::cases::shipped(base) {
                Some(text) if Path::new(base).components().count() == 1 => {
                    let name = base.strip_suffix(".toml").unwrap_or(base);
                    Ok((format!("{name}.toml (shipped)"), text.to_string()))
                }
                _ => Err(format!(
                    "{} does not exist, and no shipped case has that name (`flapwing cases` lists them)",
                    at.display()
                )),
            }
        })
    }

    /// Parse sweep text (`file` names it); `base` turns the `base` key into the base
    /// case's name and text, or the reason it cannot.
    pub fn from_toml_str(
        text: &str,
        file: &Path,
        base: impl FnOnce(&str) -> Result<(String, String), String>,
    ) -> Result<Self, SweepError> {
        let name = file.display().to_string();
        let invalid = |key: &str, reason: String| SweepError::Invalid { file: name.clone(), key: key.into(), reason };
        let raw: Raw = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| crate::case::line_of(text, s.start)).unwrap_or(1);
            invalid(&format!("line {line}"), crate::case::shape::cut(&e.message().trim().replace('\n', " "), 300))
        })?;
        let command = match raw.command.as_deref().unwrap_or("simulate") {
            "simulate" => Command::Simulate,
            "optimize" => Command::Optimize,
            "gradient" => Command::Gradient,
            other => return Err(invalid("command", format!("`{other}` is not one of simulate, optimize, gradient"))),
        };
        let combine = match raw.combine.as_deref().unwrap_or("product") {
            "product" => Combine::Product,
            "zip" => Combine::Zip,
            other => return Err(invalid("combine", format!("`{other}` is not one of product, zip"))),
        };
        if let Some(a) = raw.args.iter().find(|a| {
            let flag = a.split('=').next().unwrap_or("");
            ["--out", "--force", "--set"].contains(&flag)
        }) {
            return Err(invalid(
                "args",
                format!("`{a}` is the sweep's to choose (each point's folder and case); give case keys as axes"),
            ));
        }
        if raw.axes.is_empty() {
            return Err(invalid(
                "axes",
                "no axis; give at least one, e.g. \"flight.reduced_frequency\" = [0.25, 0.5]".into(),
            ));
        }
        let mut axes: Vec<Axis> = Vec::new();
        for (key, value) in &raw.axes {
            let at = format!("axes.{key:?}");
            let inside = |a: &str, b: &str| a.starts_with(&format!("{b}."));
            if let Some(a) = axes.iter().find(|a| inside(key, &a.key) || inside(&a.key, key)) {
                return Err(invalid(
                    &at,
                    format!("overlaps the axis {:?} (one sets a key inside the other's table)", a.key),
                ));
            }
            let values = axis_values(value).map_err(|reason| invalid(&at, reason))?;
            let mut seen = std::collections::HashSet::new();
            if combine == Combine::Product
                && let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !seen.insert(number_text(v)))
            {
                return Err(invalid(
                    &format!("{at}[{i}]"),
                    format!("{} is given twice; a product's axis has each value once", value_text(v)),
                ));
            }
            axes.push(Axis { key: key.clone(), values });
        }
        if combine == Combine::Zip
            && let Some(a) = axes.iter().find(|a| a.values.len() != axes[0].values.len())
        {
            return Err(invalid(
                &format!("axes.{:?}", a.key),
                format!(
                    "has {} values, but {:?} has {}; with combine = \"zip\" every axis has as many",
                    a.values.len(),
                    axes[0].key,
                    axes[0].values.len()
                ),
            ));
        }
        let count = match combine {
            Combine::Zip => Some(axes[0].values.len()),
            Combine::Product => axes.iter().try_fold(1usize, |n, a| n.checked_mul(a.values.len())),
        };
        if count.is_none_or(|n| n > MAX_POINTS) {
            let n: f64 = axes.iter().map(|a| a.values.len() as f64).product();
            return Err(invalid("axes", format!("{n:.3e} points, more than the {MAX_POINTS} a sweep may have")));
        }
        let (base_name, base_text) = base(&raw.base).map_err(|reason| invalid("base", reason))?;
        Case::from_toml_str(&base_text, &base_name, &[]).map_err(|e| invalid("base", e.to_string()))?;
        let title = raw.title;
        Ok(Self { file: file.to_path_buf(), base_name, base_text, command, combine, args: raw.args, axes, title })
    }

    /// How many points the sweep has.
    pub fn len(&self) -> usize {
        match self.combine {
            Combine::Zip => self.axes[0].values.len(),
            Combine::Product => self.axes.iter().map(|a| a.values.len()).product(),
        }
    }

    /// Whether it has none (never: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The point with 0-based number `n`: one value per axis (product: the last axis
    /// fastest).
    fn values_of(&self, n: usize) -> Vec<toml::Value> {
        match self.combine {
            Combine::Zip => self.axes.iter().map(|a| a.values[n].clone()).collect(),
            Combine::Product => {
                let mut rest = n;
                let mut values: Vec<toml::Value> = self
                    .axes
                    .iter()
                    .rev()
                    .map(|a| {
                        let v = a.values[rest % a.values.len()].clone();
                        rest /= a.values.len();
                        v
                    })
                    .collect();
                values.reverse();
                values
            }
        }
    }

    /// The `--set` overrides that make point `values`.
    pub fn overrides(&self, values: &[toml::Value]) -> Vec<String> {
        self.axes.iter().zip(values).map(|(a, v)| format!("{}={}", a.key, value_text(v))).collect()
    }

    /// Every point, each a valid case: an axis value the base case refuses is named by
    /// its axis and place, then a combination the case refuses by its point.
    pub fn points(&self) -> Result<Vec<Point>, SweepError> {
        let file = self.file.display().to_string();
        // A value that the base case refuses alone, for the reason its point is
        // refused: named by its axis and place. A value valid only beside the others
        // (`time.periods = 1` with `time.average_periods = 0.5`, where the base
        // averages over one period) is judged by its points alone.
        let alone = |key: &str, v: &toml::Value| {
            Case::from_toml_str(&self.base_text, &self.base_name, &[format!("{key}={}", value_text(v))]).err()
        };
        let mut seen = std::collections::HashSet::new();
        (0..self.len())
            .map(|n| {
                let values = self.values_of(n);
                let case =
                    Case::from_toml_str(&self.base_text, &self.base_name, &self.overrides(&values)).map_err(|e| {
                        let reason = e.to_string();
                        let culprit = self.axes.iter().zip(&values).find_map(|(a, v)| {
                            // By text: a NaN is not equal to itself.
                            let i = a.values.iter().position(|x| number_text(x) == number_text(v))?;
                            alone(&a.key, v)
                                .filter(|e| e.to_string() == reason)
                                .map(|_| format!("axes.{:?}[{i}] = {}", a.key, value_text(v)))
                        });
                        SweepError::Invalid {
                            file: file.clone(),
                            key: culprit
                                .unwrap_or_else(|| format!("point {} ({})", folder(n + 1), self.describe(&values))),
                            reason,
                        }
                    })?;
                // A zip's rows may repeat (a product's axes were checked value by value).
                if !seen.insert(values.iter().map(number_text).collect::<Vec<_>>()) {
                    return Err(SweepError::Invalid {
                        file: file.clone(),
                        key: format!("point {} ({})", folder(n + 1), self.describe(&values)),
                        reason: "is an earlier point again; a sweep runs each point once".into(),
                    });
                }
                Ok(Point { index: n + 1, values, case })
            })
            .collect()
    }

    /// `key = value, key = value` for a point's values.
    pub fn describe(&self, values: &[toml::Value]) -> String {
        let text = self.axes.iter().zip(values).map(|(a, v)| format!("{} = {}", a.key, value_text(v)));
        text.collect::<Vec<_>>().join(", ").replace('\r', "\\r").replace('\n', "\\n")
    }

    /// A point's `case.toml`: a comment naming the sweep and the point, then the whole
    /// case.
    pub fn case_text(&self, point: &Point) -> String {
        format!(
            "# point {} of the sweep {}: {}\n# base case: {}\n{}",
            folder(point.index),
            self.file.display(),
            self.describe(&point.values),
            self.base_name,
            point.case.to_toml_string()
        )
    }
}

/// An axis's values: a non-empty array, or `{ from, to, count }` (evenly spaced, both
/// ends included, `to` exactly the last, each rounded to 12 significant digits).
fn axis_values(value: &toml::Value) -> Result<Vec<toml::Value>, String> {
    match value {
        toml::Value::Array(a) if a.is_empty() => Err("has no value".into()),
        toml::Value::Array(a) => Ok(a.clone()),
        toml::Value::Table(t) => {
            if let Some(k) = t.keys().find(|k| !["from", "to", "count"].contains(&k.as_str())) {
                return Err(format!("`{k}` is not a key of a range (from, to, count)"));
            }
            let number = |k: &str| match t.get(k) {
                Some(toml::Value::Float(x)) if x.is_finite() => Ok(*x),
                Some(toml::Value::Integer(i)) => Ok(*i as f64),
                Some(v) => Err(format!("{k}: must be a finite number, not {}", value_text(v))),
                None => Err(format!("{k}: missing (a range is {{ from, to, count }})")),
            };
            let (from, to) = (number("from")?, number("to")?);
            let whole = |k: &str| matches!(t.get(k), Some(toml::Value::Integer(_)));
            let count = match t.get("count") {
                Some(toml::Value::Integer(n)) if (1..=MAX_COUNT).contains(n) => *n as usize,
                Some(v) => {
                    return Err(format!("count: must be a whole number from 1 to {MAX_COUNT}, not {}", value_text(v)));
                }
                None => return Err("count: missing (a range is { from, to, count })".into()),
            };
            if count == 1 && from != to {
                return Err("count: 1 value cannot go from `from` to a different `to`; give count = 2 or more".into());
            }
            // Whole numbers at both ends give whole numbers (mesh.chordwise = { from = 4,
            // to = 8, count = 3 } is 4, 6, 8), where the spacing is whole.
            if whole("from") && whole("to") {
                let step = if count > 1 { (to - from) / (count - 1) as f64 } else { 0.0 };
                if step.fract() != 0.0 {
                    return Err(format!(
                        "whole numbers from {from} to {to} in {count} values are {step} apart, not whole; \
                         choose count so that (to - from) / (count - 1) is whole, or write from and to as decimals"
                    ));
                }
                return Ok((0..count).map(|i| toml::Value::Integer((from + step * i as f64) as i64)).collect());
            }
            Ok((0..count)
                .map(|i| {
                    let x = if i + 1 == count { to } else { from + (to - from) * i as f64 / (count - 1).max(1) as f64 };
                    // To 12 significant digits: 0.3, not 0.30000000000000004.
                    toml::Value::Float(format!("{x:.11e}").parse().unwrap_or(x))
                })
                .collect())
        }
        v => Err(format!(
            "must be a list of values ([0.25, 0.5]) or a range ({{ from = 15.0, to = 45.0, count = 3 }}), not {}",
            value_text(v)
        )),
    }
}

#[cfg(test)]
mod tests;
