//! `flapwing optimize` and `flapwing study`: run the optimizer on a case and write its
//! folder; run a whole table of the paper, each row warm-started from the optima
//! before it, and write the table beside the paper's.

use crate::case::{BendCase, Case, TwistCase};
use crate::core::optimize::{CONSTRAINT_TOLERANCE, Problem, Settings, optimize};
use crate::core::params::Params;
use crate::core::schedule::Schedule;
use crate::core::solver::Simulation;
use crate::output;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What one optimization ended with.
#[derive(Clone, Debug)]
pub struct Optimized {
    /// The optimum as a complete case.
    pub optimum: Case,
    /// Efficiency, C_L, C_T, C_P at the optimum.
    pub efficiency: f64,
    /// Mean lift.
    pub cl: f64,
    /// Mean thrust.
    pub ct: f64,
    /// Mean power.
    pub cp: f64,
    /// The baseline's efficiency, C_L, C_T, C_P.
    pub baseline: [f64; 4],
    /// Whether the optimum satisfies every constraint.
    pub feasible: bool,
    /// SLSQP iterations (accepted steps).
    pub iterations: usize,
    /// Gradient runs (the start, each line search's full step, each accepted
    /// shorter step).
    pub gradients: usize,
    /// Plain simulations (trial points after a backtrack).
    pub simulations: usize,
    /// Seconds.
    pub seconds: f64,
    /// SLSQP's verdict.
    pub status: String,
    /// Each start's result (the chosen one's counts are the fields above; `seconds`
    /// is all of them together).
    pub starts: Vec<StartResult>,
    /// The chosen start (its index in `starts`' numbering).
    pub chosen_start: usize,
    /// Every design variable's name and value at the optimum (free and fixed).
    pub variables: Vec<(String, f64)>,
    /// How many of them were free.
    pub free: usize,
    /// What the user should know about the run, one line each (the start outside its
    /// bounds, design points that could not be simulated, the evaluation limit
    /// reached, no feasible design); also `summary.json`'s `warnings`.
    pub warnings: Vec<String>,
}

/// `n` spline knots sampling `amp sin(2π t/T + phase)` at t/T = k/n.
pub fn sinusoid_knots(amp: f64, phase_deg: f64, n: usize) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    (0..n).map(|k| amp * (tau * k as f64 / n as f64 + phase_deg.to_radians()).sin()).collect()
}

/// Copy the schedules of `from` into `into` for every mode `into` schedules, converting
/// a sinusoid into a spline's knots (sampled at t/T = k/n) where the kinds differ; a
/// mode `from` does not schedule, or a spline where `into` wants a sinusoid, is left.
pub fn carry_schedules(from: &Case, into: &mut Case) {
    fn twist(f: &TwistCase, t: &mut TwistCase) {
        match (&f.knots_deg, f.amplitude_deg, t.knots_deg.as_mut()) {
            (Some(k), _, Some(tk)) if k.len() == tk.len() => tk.clone_from(k),
            (None, Some(a), Some(tk)) => *tk = sinusoid_knots(a, f.phase_deg.unwrap_or(0.0), tk.len()),
            (None, Some(a), None) if t.amplitude_deg.is_some() => {
                t.amplitude_deg = Some(a);
                t.phase_deg = f.phase_deg;
            }
            _ => {}
        }
    }
    fn bend(f: &BendCase, t: &mut BendCase) {
        match (&f.knots_chords, f.amplitude_chords, t.knots_chords.as_mut()) {
            (Some(k), _, Some(tk)) if k.len() == tk.len() => tk.clone_from(k),
            (None, Some(a), Some(tk)) => *tk = sinusoid_knots(a, f.phase_deg.unwrap_or(0.0), tk.len()),
            (None, Some(a), None) if t.amplitude_chords.is_some() => {
                t.amplitude_chords = Some(a);
                t.phase_deg = f.phase_deg;
            }
            _ => {}
        }
    }
    twist(&from.morphing.twist1, &mut into.morphing.twist1);
    twist(&from.morphing.twist2, &mut into.morphing.twist2);
    bend(&from.morphing.bend1, &mut into.morphing.bend1);
    bend(&from.morphing.bend2, &mut into.morphing.bend2);
}

/// `case` with the variables of `problem` (made from it) set to `x` (case units).
pub fn case_at(case: &Case, problem: &Problem, x: &[f64]) -> Result<Case> {
    let mut sets = Vec::new();
    let d = problem.design_at(x);
    for (k, v) in problem.design.iter().enumerate() {
        match v.name.split_once('[') {
            None => sets.push(format!("morphing.{}={}", v.name, d[k])),
            Some((base, _)) => {
                let knots: Vec<String> = problem
                    .design
                    .iter()
                    .zip(&d)
                    .filter(|(w, _)| w.name.starts_with(&format!("{base}[")))
                    .map(|(_, x)| x.to_string())
                    .collect();
                let s = format!("morphing.{base}=[{}]", knots.join(", "));
                if !sets.contains(&s) {
                    sets.push(s);
                }
            }
        }
    }
    Ok(Case::from_toml_str(&case.to_toml_string(), "optimum", &sets)?)
}

/// Where the optimizer starts: the case's own start (or the warm start) and
/// `count − 1` random designs drawn from `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Starts {
    /// How many starts in all (at least 1).
    pub count: usize,
    /// Seed of the random starts (the same seed gives the same starts).
    pub seed: u64,
}

impl Default for Starts {
    /// One start: the case's.
    fn default() -> Self {
        Self { count: 1, seed: 0 }
    }
}

/// A random start's variables lie within this fraction of each half-range around its
/// bounds' middle (±60 % of Table 1 for the paper's symmetric bounds): within the
/// amplitude bound of a sine/cosine pair (0.6² + 0.6² < 1), and mostly within the
/// deflection limit. Table 3 row 6 from five such starts ended at 0.610–0.614 in three
/// of five, as from the unmorphed wing.
pub const RANDOM_START_SPAN: f64 = 0.6;

/// How one start of [`optimize_case`] ended (`summary.json`'s `starts`, `starts.csv`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct StartResult {
    /// 0 for the case's start, then the random ones in order.
    pub start: usize,
    /// The start's chosen design: efficiency.
    pub efficiency: f64,
    /// Whether it satisfies every constraint.
    pub feasible: bool,
    /// Its largest constraint violation.
    pub max_violation: f64,
    /// SLSQP iterations.
    pub iterations: usize,
    /// Gradient runs.
    pub gradient_runs: usize,
    /// Plain simulations.
    pub plain_simulations: usize,
    /// Evaluations that could not be simulated (NaN to SLSQP).
    pub failed_evaluations: usize,
    /// Seconds.
    pub seconds: f64,
    /// SLSQP's verdict.
    pub status: String,
}

/// Optimize `case` (its scheduled coefficients are the variables; `warm` replaces the
/// start where it names the same variables) from each of `starts`, each with up to
/// `max_iter` evaluations, and write the best run's `optimum.toml`, `iterations.csv`
/// and `summary.json` (last) into `dir`, with `starts.csv` when there is more than one
/// start. The best run: the highest feasible efficiency, else the least violation.
pub fn optimize_case(
    path: &Path,
    case: &Case,
    warm: Option<&Case>,
    max_iter: u32,
    starts: Starts,
    dir: &Path,
) -> Result<Optimized> {
    let settings = case.optimize_settings()?;
    let problem =
        Problem::with_settings(case.resolve()?, settings.clone()).with_context(|| format!("{}", path.display()))?;
    let mut x0: Vec<f64> = problem.variables.iter().map(|v| v.value).collect();
    if let Some(w) = warm {
        let all = Settings { free: None, ..settings };
        let start = Problem::with_settings(w.resolve()?, all).context("the warm start")?;
        for (k, v) in problem.variables.iter().enumerate() {
            x0[k] = start.variables.iter().find(|s| s.name == v.name).map_or(x0[k], |s| s.value);
        }
    }
    // A start beyond a bound starts at the bound, and the user is told.
    let mut warnings: Vec<String> = problem
        .out_of_bounds(&x0)
        .into_iter()
        .map(|w| format!("the start's {w}: started from within the bounds"))
        .collect();
    let x0 = problem.clamp(&x0);
    let b = problem.baseline;
    let started = Instant::now();
    let name = path.file_stem().map_or("optimize".into(), |s| s.to_string_lossy().into_owned());
    let count = starts.count.max(1);
    let mut rng = fastrand::Rng::with_seed(starts.seed);
    let mut runs = Vec::with_capacity(count);
    for s in 0..count {
        let x = if s == 0 {
            x0.clone()
        } else {
            (0..x0.len())
                .map(|k| {
                    let (lo, hi) = (problem.lower[k], problem.upper[k]);
                    0.5 * (lo + hi) + 0.5 * (hi - lo) * RANDOM_START_SPAN * (2.0 * rng.f64() - 1.0)
                })
                .collect()
        };
        let label = if count > 1 { format!("{name} start {s} (of 0-{})", count - 1) } else { name.clone() };
        let bar = output::progress(u64::from(max_iter), &label);
        let mut best_eta = f64::NEG_INFINITY;
        let run_started = Instant::now();
        let outcome = optimize(&problem, &x, max_iter, &mut |e| {
            if e.violation <= CONSTRAINT_TOLERANCE {
                best_eta = best_eta.max(e.efficiency());
            }
            bar.inc(1);
            bar.set_prefix(format!(
                "eta {:.4} (best feasible {:.4}, baseline {:.4}) violation {:.1e}",
                e.efficiency(),
                best_eta,
                b.efficiency,
                e.violation
            ));
        });
        bar.finish_and_clear();
        runs.push((outcome, run_started.elapsed().as_secs_f64()));
    }
    let seconds = started.elapsed().as_secs_f64();
    let results: Vec<StartResult> = runs
        .iter()
        .enumerate()
        .map(|(s, (o, secs))| {
            // A start that could not be simulated at all: NaN, never chosen.
            let (efficiency, violation) = o.chosen().map_or((f64::NAN, f64::NAN), |i| {
                let e = &o.history[i];
                (e.efficiency(), e.violation)
            });
            StartResult {
                start: s,
                efficiency,
                feasible: o.best.is_some(),
                max_violation: violation,
                iterations: o.iterations,
                gradient_runs: o.gradients,
                plain_simulations: o.simulations,
                failed_evaluations: o.failures.len(),
                seconds: *secs,
                status: if o.history.is_empty() { "cannot be simulated".into() } else { o.status.clone() },
            }
        })
        .collect();
    let Some(chosen) = results
        .iter()
        .filter(|r| r.feasible)
        .max_by(|a, b| a.efficiency.total_cmp(&b.efficiency))
        .or_else(|| {
            results
                .iter()
                .filter(|r| !r.max_violation.is_nan())
                .min_by(|a, b| a.max_violation.total_cmp(&b.max_violation))
        })
        .map(|r| r.start)
    else {
        if count > 1 {
            bail!("{}: no start could be simulated", path.display());
        }
        bail!("{}: the start point cannot be simulated", path.display());
    };
    let outcome = runs.swap_remove(chosen).0;
    let feasible = outcome.best.is_some();
    if let Some((_, why)) = outcome.failures.first() {
        warnings.push(format!(
            "{} evaluations could not be simulated (NaN to SLSQP, which steps back from such points); the first: {why}",
            outcome.failures.len()
        ));
    }
    let kind = if feasible { "feasible" } else { "(least-violating)" };
    if let Some(why) = outcome.status.strip_prefix("stopped: ") {
        warnings.push(format!("SLSQP ended early ({why}); the best {kind} design so far is written"));
    }
    if outcome.at_evaluation_limit() {
        warnings.push(format!(
            "stopped at the evaluation limit ({max_iter}) before SLSQP's tolerances were met; the best {kind} design so \
             far is written (go on from it with --warm-start {})",
            dir.join("optimum.toml").display()
        ));
    }
    if !feasible {
        warnings.push("no feasible design found; wrote the least-violating one".into());
    }
    let pick = outcome.chosen().unwrap_or(0);
    let best = &outcome.history[pick];
    let optimum = case_at(case, &problem, &best.x)?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        output::write_atomic(&dir.join(name), bytes)
            .with_context(|| format!("{}: cannot write", dir.join(name).display()))
    };
    write("optimum.toml", optimum.to_toml_string().as_bytes())?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = ["iteration", "efficiency", "CL", "CT", "CP", "max_violation"]
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>();
    // The design variables in the case's terms (a sin/cos pair as amplitude and phase).
    header.extend(problem.design.iter().map(|v| v.name.clone()));
    w.write_record(&header)?;
    for (i, e) in outcome.history.iter().enumerate() {
        let mut row = vec![(i + 1).to_string()];
        row.extend([e.efficiency(), e.g.cl.0, e.g.ct.0, e.g.cp.0, e.violation].iter().map(|x| format!("{x:.9e}")));
        row.extend(problem.design_at(&e.x).iter().map(|x| format!("{x:.9e}")));
        w.write_record(&row)?;
    }
    write("iterations.csv", &w.into_inner().map_err(|e| e.into_error())?)?;
    if count > 1 {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &results {
            w.serialize(r)?;
        }
        write("starts.csv", &w.into_inner().map_err(|e| e.into_error())?)?;
    } else if dir.join("starts.csv").exists() {
        // A folder reused for one start: no stale list of another run's starts.
        std::fs::remove_file(dir.join("starts.csv"))
            .with_context(|| format!("{}: cannot remove", dir.join("starts.csv").display()))?;
    }
    // In the case's own terms (a sin/cos pair as amplitude and phase).
    let variables: Vec<(String, f64)> =
        problem.design.iter().zip(problem.design_at(&best.x)).map(|(v, x)| (v.name.clone(), x)).collect();
    let vars: serde_json::Map<String, serde_json::Value> =
        variables.iter().map(|(n, x)| (n.clone(), serde_json::json!(x))).collect();
    // The figures re-run the baseline and the optimum; a figure that cannot be drawn
    // costs a warning, not the optimization's results.
    let figures = || -> Result<()> { optimum_figures(&case.resolve()?, &optimum.resolve()?, dir) };
    if let Err(e) = figures() {
        // No mix of this run's figures and an earlier run's in a reused folder.
        for f in FIGURES {
            let _ = std::fs::remove_file(dir.join(f));
        }
        warnings.push(format!("the figures could not be drawn (none is left in the folder): {e:#}"));
    }
    let summary = serde_json::json!({
        "case": path.display().to_string(),
        "efficiency": best.efficiency(), "CL": best.g.cl.0, "CT": best.g.ct.0, "CP": best.g.cp.0,
        "feasible": feasible, "max_violation": best.violation, "constraint_tolerance": CONSTRAINT_TOLERANCE,
        "iterations": outcome.iterations, "gradient_runs": outcome.gradients,
        "plain_simulations": outcome.simulations, "design_points": outcome.history.len(),
        "seconds": seconds, "status": outcome.status,
        "chosen_start": chosen, "starts": results,
        "design_variables": vars,
        "baseline": { "efficiency": b.efficiency, "CL": b.cl, "CT": b.ct, "CP": b.cp },
        "warnings": warnings,
    });
    write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(Optimized {
        optimum,
        efficiency: best.efficiency(),
        cl: best.g.cl.0,
        ct: best.g.ct.0,
        cp: best.g.cp.0,
        baseline: [b.efficiency, b.cl, b.ct, b.cp],
        feasible,
        iterations: outcome.iterations,
        gradients: outcome.gradients,
        simulations: outcome.simulations,
        seconds,
        status: outcome.status,
        starts: results,
        chosen_start: chosen,
        variables,
        free: problem.variables.len(),
        warnings,
    })
}

/// The files [`optimum_figures`] writes.
const FIGURES: [&str; 4] = ["schedules.png", "loads.png", "normal_force.png", "shape.png"];

/// The optimum's figures: `schedules.png`, each scheduled mode's coordinate against
/// the flapping angle over the averaged cycle (the phase plots of Figs 13, 15, 16), and
/// `loads.png`, C_L, C_T and C_P against the flapping angle for the baseline (no
/// morphing) and the optimum (Figs 18, 19), and `normal_force.png`, the sectional
/// normal force along the semispan at t/T = 0, 1/4, 1/2, 3/4 of the averaged cycle
/// (Figs 20, 21), and `shape.png`, the optimum wing at six instants of the cycle
/// (Figs 14, 17).
fn optimum_figures(start: &Params<f64>, optimum: &Params<f64>, dir: &Path) -> Result<()> {
    use crate::plot::{Panel, Series, figure};
    let mut baseline = start.clone();
    for m in [
        &mut baseline.morphing.twist1,
        &mut baseline.morphing.twist2,
        &mut baseline.morphing.bend1,
        &mut baseline.morphing.bend2,
    ] {
        m.schedule = Schedule::None;
    }
    let from = optimum.time.average_from;
    let steps = optimum.time.steps;
    // Instants of the first period of the averaging window, as fractions of a period
    // (the window may hold several periods, or, cut short, less than one).
    let per_period = (optimum.period_s() / optimum.dt_s()).round().max(1.0) as usize;
    let at = |parts: usize| -> Vec<usize> {
        let mut v: Vec<usize> = (0..parts).map(|k| from + k * per_period / parts).filter(|&i| i <= steps).collect();
        v.dedup();
        v
    };
    // Figs 20, 21: four instants; Figs 14, 17: six.
    let (instants, shape_instants) = (at(4), at(6));
    /// Per step of the window (flap, C_L, C_T, C_P); sections; shapes.
    type Run = (Vec<[f64; 4]>, Vec<(usize, Vec<(f64, f64)>)>, Vec<(usize, Shape)>);
    let history = |p: &Params<f64>| -> Result<Run> {
        let mut sim = Simulation::new(p.clone());
        let (mut sections, mut shapes) = (Vec::new(), Vec::new());
        while !sim.is_done() {
            sim.advance().context("simulating for the figures")?;
            if instants.contains(&sim.step()) {
                sections.push((sim.step(), sectional_normal_force(&sim)));
            }
            if shape_instants.contains(&sim.step()) {
                shapes.push((sim.step(), wing_shape(&sim)));
            }
        }
        let h = sim.history()[from..].iter().map(|l| [l.flap_rad.to_degrees(), l.cl, l.ct, l.cp]).collect();
        Ok((h, sections, shapes))
    };
    let ((b, bs, _), (o, os, shapes)) = (history(&baseline)?, history(optimum)?);
    let label = |i: usize| format!("t/T = {:.2}", (i - from) as f64 / per_period as f64);
    type View = (&'static str, &'static str, &'static str, fn(&Shape) -> Vec<(f64, f64)>);
    let views: [View; 3] = [
        ("front view: leading edge", "Y / c", "Z / c", |s| s.leading.clone()),
        ("front view: trailing edge", "Y / c", "Z / c", |s| s.trailing.clone()),
        ("tip section, body frame (twist and bending)", "x / c", "z / c", |s| s.tip.clone()),
    ];
    let panels: Vec<Panel> = views
        .iter()
        .map(|(title, xl, yl, pick)| Panel {
            title: format!("optimum wing {title}"),
            x_label: xl.to_string(),
            y_label: yl.to_string(),
            series: shapes.iter().map(|(i, s)| Series::line(label(*i), pick(s))).collect(),
        })
        .collect();
    figure(&dir.join("shape.png"), &panels, 3, (520, 420))?;
    let panels: Vec<Panel> = bs
        .into_iter()
        .zip(os)
        .map(|((i, b), (_, o))| Panel {
            title: format!("sectional normal force, {}", label(i)),
            x_label: "y / (b/2)".into(),
            y_label: "N' / (q c)".into(),
            series: vec![Series::line("baseline", b), Series::line("optimum", o)],
        })
        .collect();
    figure(&dir.join("normal_force.png"), &panels, 2, (560, 400))?;
    let names = ["C_L", "C_T", "C_P"];
    let panels: Vec<Panel> = names
        .iter()
        .enumerate()
        .map(|(k, n)| Panel {
            title: format!("{n} against the flapping angle"),
            x_label: "flapping angle (deg)".into(),
            y_label: n.to_string(),
            series: vec![
                Series::line("baseline", b.iter().map(|r| (r[0], r[k + 1])).collect()),
                Series::line("optimum", o.iter().map(|r| (r[0], r[k + 1])).collect()),
            ],
        })
        .collect();
    figure(&dir.join("loads.png"), &panels, 3, (520, 400))?;
    let period = optimum.period_s();
    let dt = optimum.dt_s();
    let modes = [
        ("twist1 (deg)", &optimum.morphing.twist1, 180.0 / std::f64::consts::PI),
        ("twist2 (deg)", &optimum.morphing.twist2, 180.0 / std::f64::consts::PI),
        ("bend1 (chords)", &optimum.morphing.bend1, 1.0 / optimum.wing.root_chord_m),
        ("bend2 (chords)", &optimum.morphing.bend2, 1.0 / optimum.wing.root_chord_m),
    ];
    let panels: Vec<Panel> = modes
        .iter()
        .filter(|(_, m, _)| m.schedule != Schedule::None)
        .map(|(name, m, unit)| Panel {
            title: format!("optimum {name} against the flapping angle"),
            x_label: "flapping angle (deg)".into(),
            y_label: name.to_string(),
            series: vec![Series::line(
                "optimum",
                (from..=optimum.time.steps)
                    .map(|i| {
                        let t = i as f64 * dt;
                        let flap = crate::core::kinematics::Pose::at(&optimum.motion, t).flap_rad.to_degrees();
                        (flap, m.schedule.value(t / period) * unit)
                    })
                    .collect(),
            )],
        })
        .collect();
    if !panels.is_empty() {
        figure(&dir.join("schedules.png"), &panels, panels.len().min(2), (560, 420))?;
    }
    Ok(())
}

/// The wing's shape at one step (root chords): the semispan's leading and trailing
/// edges in the world's front view (Y, Z), and the tip section in the body frame
/// (x, z), where twist and bending show without the flapping rotation.
struct Shape {
    leading: Vec<(f64, f64)>,
    trailing: Vec<(f64, f64)>,
    tip: Vec<(f64, f64)>,
}

fn wing_shape(sim: &Simulation<f64>) -> Shape {
    let p = sim.params();
    let c = p.wing.root_chord_m;
    let (n, rows) = (p.mesh.spanwise, p.mesh.chordwise + 1);
    let nodes = sim.surface_nodes();
    let cols = nodes.len() / rows;
    let first = semispan_start(cols, n);
    let edge = |r: usize| (first..cols).map(|j| (nodes[r * cols + j].y / c, nodes[r * cols + j].z / c)).collect();
    let body = sim.body_nodes();
    let tip = (0..rows).map(|r| (body[r * (n + 1) + n].x / c, body[r * (n + 1) + n].z / c)).collect();
    Shape { leading: edge(0), trailing: edge(rows - 1), tip }
}

/// The first node column of the right semispan in a modelled surface of `cols`
/// columns (0 with symmetry; the root column when the model spans both halves).
fn semispan_start(cols: usize, n: usize) -> usize {
    cols - 1 - n
}

/// The sectional normal force along the semispan at the simulation's last step (Figs
/// 20, 21): `N'/(q c) = Σ_i p_ij c_ij / (q c_root)` over the chordwise panels of each
/// spanwise strip, `p` the pressure jump of Eq 9 and `c_ij` the panel chord (world
/// frame), at the strip's station `y/(b/2)`: the mean body-frame y of its leading-edge
/// nodes over the tip's.
fn sectional_normal_force(sim: &Simulation<f64>) -> Vec<(f64, f64)> {
    let p = sim.params();
    let (lat, pressure, nodes) = (sim.lattice(), sim.pressure(), sim.surface_nodes());
    let (cols, n) = (lat.cols, p.mesh.spanwise);
    let pc = cols - 1;
    let first = semispan_start(cols, n);
    let le = &sim.body_nodes()[..=n];
    let station = |k: usize| 0.5 * (le[k].y + le[k + 1].y) / le[n].y;
    let qc = p.dynamic_pressure_pa() * p.wing.root_chord_m;
    (first..pc)
        .map(|j| {
            let force: f64 = (0..lat.rows - 1)
                .map(|i| {
                    let at = |r: usize, c: usize| nodes[r * cols + c];
                    let chord = 0.5 * ((at(i + 1, j) - at(i, j)).norm() + (at(i + 1, j + 1) - at(i, j + 1)).norm());
                    pressure[i * pc + j] * chord
                })
                .sum();
            (station(j - first), force / qc)
        })
        .collect()
}

/// The paper's efficiencies, rows 1–6 (Table 2: k = 0.1; Table 3: k = 0.75).
pub fn paper_efficiency(table: u8) -> Option<[f64; 6]> {
    match table {
        2 => Some([0.191, 0.191, 0.191, 0.213, 0.281, 0.440]),
        3 => Some([0.249, 0.522, 0.249, 0.522, 0.627, 0.781]),
        _ => None,
    }
}

/// One row of a study.
#[derive(Clone, Debug)]
pub struct StudyRow {
    /// 1–6.
    pub row: usize,
    /// The case's title.
    pub title: String,
    /// Design variables.
    pub variables: usize,
    /// The paper's η.
    pub paper: f64,
    /// Our baseline η.
    pub baseline: f64,
    /// Our η (row 1: the baseline's).
    pub efficiency: f64,
    /// Mean lift, thrust, power.
    pub cl: f64,
    /// Mean thrust.
    pub ct: f64,
    /// Mean power.
    pub cp: f64,
    /// Feasible (row 1: true).
    pub feasible: bool,
    /// SLSQP iterations (row 1: none).
    pub iterations: usize,
    /// Gradient runs (row 1: none).
    pub gradients: usize,
    /// Plain simulations (trial points after a backtrack; row 1: its one run).
    pub simulations: usize,
    /// Seconds.
    pub seconds: f64,
    /// Why the row failed (its numbers are then NaN); `None` when it ran.
    pub error: Option<String>,
}

/// Run `table` (2 or 3): row 1 simulated, rows 2–6 optimized in order, each started
/// from its case with the schedules of the earlier optima carried in (the latest
/// optimum of each mode; sinusoids sampled into spline knots). Writes
/// `DIR/rowN/…`, then `DIR/table.csv` and `DIR/table.md`.
pub fn study(table: u8, max_iter: u32, rows: &[usize], dir: &Path) -> Result<Vec<StudyRow>> {
    let paper = paper_efficiency(table).with_context(|| format!("study table{table}: only table2 and table3 exist"))?;
    let mut done: Vec<StudyRow> = Vec::new();
    let mut optima: Vec<Case> = Vec::new();
    for &r in rows {
        if !(1..=6).contains(&r) {
            bail!("--rows: row {r} does not exist (1..=6)");
        }
        // The shipped cases are built into the binary (`crate::cases`), so an installed
        // `flapwing` runs the study anywhere; the path names them in messages and
        // summaries.
        let path = PathBuf::from(format!("assets/cases/table{table}-row{r}.toml"));
        let text = crate::cases::shipped(&format!("table{table}-row{r}"))
            .with_context(|| format!("{}: not a shipped case", path.display()))?;
        let mut case = Case::from_toml_str(text, &path.display().to_string(), &[])?;
        let title = case.title.clone().unwrap_or_else(|| format!("row {r}"));
        let row_dir = dir.join(format!("row{r}"));
        let started = Instant::now();
        let result = if r == 1 {
            (|| -> Result<StudyRow> {
                let mut sim = Simulation::new(case.resolve()?);
                let m = sim.run().with_context(|| format!("{}: simulation failed", path.display()))?;
                Ok(StudyRow {
                    row: r,
                    title: title.clone(),
                    variables: 0,
                    paper: paper[0],
                    baseline: m.efficiency,
                    efficiency: m.efficiency,
                    cl: m.cl,
                    ct: m.ct,
                    cp: m.cp,
                    feasible: true,
                    iterations: 0,
                    gradients: 0,
                    simulations: 1,
                    seconds: started.elapsed().as_secs_f64(),
                    error: None,
                })
            })()
        } else {
            for o in &optima {
                carry_schedules(o, &mut case);
            }
            eprintln!("{}: {}", path.display(), title);
            optimize_case(&path, &case, None, max_iter, Starts::default(), &row_dir).map(|o| {
                for w in &o.warnings {
                    eprintln!("row {r}: warning: {w}");
                }
                optima.push(o.optimum.clone());
                StudyRow {
                    row: r,
                    title: title.clone(),
                    variables: o.free,
                    paper: paper[r - 1],
                    baseline: o.baseline[0],
                    efficiency: o.efficiency,
                    cl: o.cl,
                    ct: o.ct,
                    cp: o.cp,
                    feasible: o.feasible,
                    iterations: o.iterations,
                    gradients: o.gradients,
                    simulations: o.simulations,
                    seconds: o.seconds,
                    error: None,
                }
            })
        };
        // A row that fails is marked so in the table, and the later rows still run
        // (from the optima there are); the study then ends with an error naming it.
        let row = result.unwrap_or_else(|e| {
            eprintln!("row {r}: error: {e:#}");
            StudyRow {
                row: r,
                title,
                variables: 0,
                paper: paper[r - 1],
                baseline: f64::NAN,
                efficiency: f64::NAN,
                cl: f64::NAN,
                ct: f64::NAN,
                cp: f64::NAN,
                feasible: false,
                iterations: 0,
                gradients: 0,
                simulations: 0,
                seconds: started.elapsed().as_secs_f64(),
                error: Some(format!("{e:#}")),
            }
        });
        if row.error.is_none() {
            eprintln!(
                "row {r}: eta {:.4} (paper {:.3}), {} iterations, {} gradient runs, {} plain simulations, {:.1} s",
                row.efficiency, row.paper, row.iterations, row.gradients, row.simulations, row.seconds
            );
        }
        done.push(row);
        write_table(table, &done, dir)?;
    }
    let failed: Vec<String> = done.iter().filter(|r| r.error.is_some()).map(|r| r.row.to_string()).collect();
    if !failed.is_empty() {
        bail!(
            "study table{table}: row {} failed (see above); {} has every row, the failed marked so",
            failed.join(", "),
            dir.join("table.md").display()
        );
    }
    Ok(done)
}

fn write_table(table: u8, rows: &[StudyRow], dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let paper_base = paper_efficiency(table).map_or(f64::NAN, |p| p[0]);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "row",
        "variables",
        "paper_efficiency",
        "paper_gain",
        "baseline_efficiency",
        "efficiency",
        "gain",
        "CL",
        "CT",
        "CP",
        "feasible",
        "iterations",
        "gradient_runs",
        "plain_simulations",
        "seconds",
        "title",
        "error",
    ])?;
    let mut md = format!(
        "# Table {table}: flapwing beside Stanford & Beran (2010)\n\n\
         | row | variables | paper η | paper gain | our baseline η | our η | our gain | C_L | C_T | C_P | feasible | iterations | gradient runs | plain simulations | s |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let (pg, g) = (r.paper - paper_base, r.efficiency - r.baseline);
        w.write_record([
            r.row.to_string(),
            r.variables.to_string(),
            format!("{:.3}", r.paper),
            format!("{pg:.3}"),
            format!("{:.4}", r.baseline),
            format!("{:.4}", r.efficiency),
            format!("{g:.4}"),
            format!("{:.4}", r.cl),
            format!("{:.4}", r.ct),
            format!("{:.4}", r.cp),
            r.feasible.to_string(),
            r.iterations.to_string(),
            r.gradients.to_string(),
            r.simulations.to_string(),
            format!("{:.1}", r.seconds),
            r.title.clone(),
            r.error.clone().unwrap_or_default(),
        ])?;
        md.push_str(&format!(
            "| {} | {} | {:.3} | {:+.3} | {:.4} | {:.4} | {:+.4} | {:.4} | {:.4} | {:.4} | {} | {} | {} | {} | {:.1} |\n",
            r.row,
            r.variables,
            r.paper,
            pg,
            r.baseline,
            r.efficiency,
            g,
            r.cl,
            r.ct,
            r.cp,
            if r.error.is_some() {
                "FAILED"
            } else if r.feasible {
                "yes"
            } else {
                "NO"
            },
            r.iterations,
            r.gradients,
            r.simulations,
            r.seconds
        ));
    }
    for r in rows {
        if let Some(e) = &r.error {
            md.push_str(&format!("\nRow {} failed: {e}\n", r.row));
        }
    }
    output::write_atomic(&dir.join("table.csv"), &w.into_inner().map_err(|e| e.into_error())?)
        .with_context(|| format!("{}: cannot write", dir.join("table.csv").display()))?;
    output::write_atomic(&dir.join("table.md"), md.as_bytes())
        .with_context(|| format!("{}: cannot write", dir.join("table.md").display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoid_carries_into_spline_knots() {
        let text = "[wing]\naspect_ratio = 6.0\n[flight]\nreduced_frequency = 0.75\n[flapping]\namplitude_deg = 45.0\n\
                    [morphing.twist1]\namplitude_deg = 40.0\nphase_deg = 90.0\n";
        let from = Case::from_toml_str(text, "from", &[]).expect("case");
        let mut into = Case::from_toml_str(text, "into", &["morphing.twist1={knots_deg=[0,0,0,0]}".into()]).expect("c");
        into.morphing.bend1.knots_chords = Some(vec![0.1; 4]);
        carry_schedules(&from, &mut into);
        let k = into.morphing.twist1.knots_deg.expect("knots");
        // 40 sin(2π k/4 + 90°) = 40 cos(π k/2): 40, 0, −40, 0.
        for (got, want) in k.iter().zip([40.0, 0.0, -40.0, 0.0]) {
            assert!((got - want).abs() < 1e-12, "{k:?}");
        }
        assert_eq!(into.morphing.bend1.knots_chords, Some(vec![0.1; 4]), "a mode `from` lacks is left");
    }
}
