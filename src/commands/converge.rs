//! `flapwing converge`: run a case at two or more resolutions (panels and time step
//! refined together) and extrapolate its means to zero spacing, with an error
//! estimate for each.

use super::{Budget, within_budget};
use anyhow::{Context, Result, bail};
use flapwing::core::richardson::{Extrapolation, extrapolate};
use flapwing::core::sanity::{self, Shown};
use flapwing::core::solver::Simulation;
use flapwing::output::run_dir::RunDir;
use std::path::PathBuf;
use std::time::Instant;

/// `flapwing converge`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path, the value parsed as TOML (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Refinement factors, coarsest first: each multiplies the chordwise and spanwise
    /// panels and the steps a period (so the wake panels keep their length in chordwise
    /// panels), and must give whole numbers of each.
    #[arg(long, default_value = "1,1.5,2", allow_hyphen_values = true)]
    levels: String,
    /// Output folder (default: a fresh runs/<case>-converge-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (as simulate --force).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: Budget,
}

/// One resolution's run.
struct Level {
    factor: f64,
    chordwise: usize,
    spanwise: usize,
    steps_per_period: usize,
    means: [Option<f64>; 4],
    seconds: f64,
}

/// The case's sizes times `factor`, or why they are not whole.
fn refined(n: usize, factor: f64) -> Option<usize> {
    let x = n as f64 * factor;
    ((x - x.round()).abs() < 1e-9 && x >= 1.0).then_some(x.round() as usize)
}

/// Run the levels, print the table and the extrapolation, write `converge.csv` and
/// `summary.json`.
pub fn run(Args { case, set, levels, out, force, budget }: Args) -> Result<()> {
    let (base, path) = super::open(&case, &set)?;
    let path = path.as_path();
    let said = flapwing::case::cut(&format!("{levels:?}"), 40);
    let factors: Vec<f64> = levels
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|f| f.is_finite() && *f > 0.0))
        .collect::<Option<_>>()
        .with_context(|| format!("--levels {said}: expected positive refinement factors like 1,1.5,2"))?;
    if factors.len() < 2 || factors.windows(2).any(|w| w[1] <= w[0]) {
        bail!("--levels {said}: give two or more factors, increasing (coarsest first), e.g. 1,1.5,2");
    }
    let p = base.resolve()?;
    let (nc, ns, spp) = (base.mesh.chordwise, base.mesh.spanwise, p.time.steps_per_period);
    let free_rows = base.wake.free_rows;
    // Every level's case first: a level that is not whole, or too large, is refused
    // before any run.
    let mut cases = Vec::new();
    for &f in &factors {
        let (Some(c), Some(s), Some(t)) = (refined(nc, f), refined(ns, f), refined(spp, f)) else {
            bail!(
                "--levels: {f} times {nc} x {ns} panels and {spp} steps a period is not whole; \
                 choose factors that make whole numbers of each (1,2 always does)"
            );
        };
        let mut sets = set.clone();
        sets.extend([
            format!("mesh.chordwise={c}"),
            format!("mesh.spanwise={s}"),
            format!("time.steps_per_period={t}"),
        ]);
        if free_rows > 0 && base.wake.free {
            // The free part of the wake keeps its length in chords.
            let rows = refined(free_rows, f)
                .with_context(|| format!("--levels: {f} times wake.free_rows {free_rows} is not whole"))?;
            sets.push(format!("wake.free_rows={rows}"));
        }
        let at = |e: anyhow::Error| e.context(format!("--levels: level {f} ({c} x {s} panels, {t} steps a period)"));
        let (level_case, _) = super::open(&case, &sets).map_err(at)?;
        let params = level_case.resolve().map_err(|e| at(e.into()))?;
        within_budget(path, &params, 0, budget).map_err(at)?;
        cases.push((f, c, s, t, params));
    }
    let run = RunDir::new(out.as_deref(), path, "-converge", force)?;
    let mut done: Vec<Level> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();
    for (factor, chordwise, spanwise, steps_per_period, params) in cases {
        let started = Instant::now();
        let mut sim = Simulation::new(params);
        let m = sim.run().with_context(|| format!("{}: level {factor}: simulation failed", path.display()))?;
        let verdict = sanity::judge(&m, sim.params());
        for w in &verdict.warnings {
            tell!("warning: {}: level {factor}: {w}", path.display());
            warnings.push(format!("level {factor}: {w}"));
        }
        let level = Level {
            factor,
            chordwise,
            spanwise,
            steps_per_period,
            means: [Some(m.cl), Some(m.ct), Some(m.cp), verdict.efficiency],
            seconds: started.elapsed().as_secs_f64(),
        };
        tell!(
            "level {factor}: {chordwise} x {spanwise} panels, {steps_per_period} steps a period: CL {}  CT {}  CP {}  ({:.2} s)",
            Shown(m.cl),
            Shown(m.ct),
            Shown(m.cp),
            level.seconds
        );
        done.push(level);
    }
    let h: Vec<f64> = done.iter().map(|l| 1.0 / l.factor).collect();
    let names = ["CL", "CT", "CP", "efficiency"];
    let extrapolated: Vec<Result<Extrapolation, String>> = (0..4)
        .map(|q| {
            let f: Option<Vec<f64>> = done.iter().map(|l| l.means[q]).collect();
            let f = f.ok_or_else(|| "undefined at some level (C_T ≤ 0 or C_P ≤ 0)".to_string())?;
            extrapolate(&h, &f).map_err(|e| e.to_string())
        })
        .collect();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["factor", "chordwise", "spanwise", "steps_per_period", "CL", "CT", "CP", "efficiency", "seconds"])?;
    let exact = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x}"));
    for l in &done {
        let mut rec =
            vec![l.factor.to_string(), l.chordwise.to_string(), l.spanwise.to_string(), l.steps_per_period.to_string()];
        rec.extend(l.means.map(exact));
        rec.push(format!("{}", l.seconds));
        w.write_record(&rec)?;
    }
    run.write("converge.csv", &w.into_inner().map_err(|e| e.into_error())?)?;
    let json_of = |e: &Result<Extrapolation, String>| match e {
        Ok(e) => serde_json::json!({
            "value": e.value, "order": if e.order.is_finite() { Some(e.order) } else { None },
            "order_assumed": e.assumed, "error_of_finest": e.error,
        }),
        Err(why) => serde_json::json!({ "value": null, "why_not": why }),
    };
    run.write("case.toml", base.to_toml_string().as_bytes())?;
    let summary = serde_json::json!({
        "case": path.display().to_string(),
        "set": set,
        "warnings": warnings,
        "levels": done.iter().map(|l| serde_json::json!({
            "factor": l.factor, "chordwise": l.chordwise, "spanwise": l.spanwise,
            "steps_per_period": l.steps_per_period, "CL": l.means[0], "CT": l.means[1],
            "CP": l.means[2], "efficiency": l.means[3], "seconds": l.seconds,
        })).collect::<Vec<_>>(),
        "extrapolated": names.iter().zip(&extrapolated).map(|(n, e)| (n.to_string(), json_of(e))).collect::<serde_json::Map<_, _>>(),
    });
    run.write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    let dir = run.commit()?;
    let mut text =
        format!("{}: the means at {} resolutions, extrapolated to zero spacing\n", path.display(), done.len());
    text.push_str(&format!("{:<12}{:>12}{:>12}{:>12}{:>12}\n", "", "CL", "CT", "CP", "eta"));
    for l in &done {
        let cells: Vec<String> =
            l.means.iter().map(|v| v.map_or_else(|| "n/a".into(), |x| format!("{x:.4}"))).collect();
        let name = format!("{}x{}/{}", l.chordwise, l.spanwise, l.steps_per_period);
        text.push_str(&format!("{name:<12}{:>12}{:>12}{:>12}{:>12}\n", cells[0], cells[1], cells[2], cells[3]));
    }
    let row = |label: &str, pick: &dyn Fn(&Extrapolation) -> String| {
        let cells: Vec<String> = extrapolated.iter().map(|e| e.as_ref().map_or_else(|_| "n/a".into(), pick)).collect();
        format!("{label:<12}{:>12}{:>12}{:>12}{:>12}\n", cells[0], cells[1], cells[2], cells[3])
    };
    text.push_str(&row("extrapolated", &|e| format!("{:.4}", e.value)));
    text.push_str(&row("error ±", &|e| format!("{:.4}", e.error)));
    text.push_str(&row("order", &|e| {
        if e.order.is_finite() {
            format!("{:.2}{}", e.order, if e.assumed { " (set)" } else { "" })
        } else {
            "—".into()
        }
    }));
    for (n, e) in names.iter().zip(&extrapolated) {
        if let Err(why) = e {
            text.push_str(&format!("{n}: not extrapolated: {why}\n"));
        }
    }
    text.push_str(if done.len() > 2 {
        "error ±: |finest − extrapolated|, the estimated error of the finest level; order: observed from the three finest levels\n"
    } else {
        "error ±: |finest − extrapolated|, the estimated error of the finest level; order: assumed 1 (set), from two levels\n"
    });
    text.push_str(&format!("-> {}\n", dir.display()));
    super::print(&text)
}
