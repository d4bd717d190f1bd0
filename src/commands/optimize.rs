//! `flapwing optimize`: run the optimizer on a case from one or more starts and write
//! the best run's folder (`optimum.toml`, `iterations.csv`, the figures, `summary.json`).

use super::interrupt::{self, Interrupted};
use super::{Budget, open};
use anyhow::{Context, Result, bail};
use flapwing::case::Case;
use flapwing::case::edit::{case_at, case_at_unchecked};
use flapwing::core::optimize::{CONSTRAINT_TOLERANCE, Outcome, Problem, Settings, Warning, optimize_until};
use flapwing::output;
use flapwing::output::figures::{FIGURES, optimum_figures};
use flapwing::output::run_dir::RunDir;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `flapwing optimize`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case (a TOML file or a shipped case's name); its scheduled coefficients are the variables and the start.
    case: PathBuf,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Start from this optimum's variables instead (a case written by optimize).
    #[arg(long)]
    warm_start: Option<PathBuf>,
    /// Most evaluations: gradient runs (the start and each line search's full
    /// step) and plain simulations (shorter trial points after a backtrack). SLSQP
    /// may stop before, at the case's tolerances (optimize.ftol_rel, optimize.xtol_rel).
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
    max_iter: u32,
    /// Starts in all: the case's (or the warm start) and random designs within 60 %
    /// of each bound, each run with up to --max-iter evaluations; the best is kept.
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
    starts: usize,
    /// Seed of the random starts (with --starts above 1) [default: 0].
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder (default: a fresh runs/<case>-optimize-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (as simulate --force).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: Budget,
}

impl Args {
    /// `--seed` with a single start is refused: there is no random start for it to
    /// seed, and it would be ignored.
    pub fn check_together(&self) -> Result<(), String> {
        match self.seed {
            Some(seed) if self.starts == 1 => {
                Err(format!("--seed {seed} seeds the random starts: it needs --starts above 1"))
            }
            _ => Ok(()),
        }
    }
}

/// Optimize the case; write its folder ([`optimize_case`]); print each start's and the
/// kept design's one-line summary and the warnings. Interrupted (Ctrl-C, SIGTERM), it
/// writes the best design so far and exits with [`interrupt::EXIT_CODE`].
pub fn run(Args { case, set, warm_start, max_iter, starts, seed, out, force, budget }: Args) -> Result<()> {
    let starts = Starts { count: starts, seed: seed.unwrap_or(0) };
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let warm = warm_start.as_deref().map(|w| Case::load(w, &[])).transpose()?;
    if let (Some(w), Some(file)) = (&warm, &warm_start)
        && flapwing::core::sensitivity::design_variables(&w.resolve()?).is_empty()
    {
        bail!("--warm-start {}: it has no design variable (no morphing mode has a schedule)", file.display());
    }
    let params = case.resolve()?;
    // The variables it would free, named by where they were given, before any work.
    let design = flapwing::core::sensitivity::design_variables(&params);
    flapwing::core::optimize::check_free(&case.optimize.variables, &design, case.optimize.sin_cos())
        .with_context(|| super::source_of(path, &set, "optimize.variables"))?;
    if let (Some(w), Some(file)) = (&warm, &warm_start) {
        // Before any work: a start that shares nothing with the case, named by its file.
        check_warm_start(path, &case, w).with_context(|| format!("--warm-start {}", file.display()))?;
    }
    let variables = design.len();
    let record = flapwing::core::sensitivity::preferred_method_bytes(&params, variables);
    super::within_budget_with(path, &params, variables, record, budget)?;
    let run = RunDir::new(out.as_deref(), path, "-optimize", force)?;
    interrupt::polled();
    let o = optimize_case(path, &case, warm.as_ref(), max_iter, starts, run.path(), run.target())?;
    let dir = run.commit()?;
    if starts.count > 1 {
        for r in &o.starts {
            say!(
                "start {}: eta {:.4}, {} ({} iterations, {} gradient runs, {} plain simulations, {:.1} s, {}){}",
                r.start,
                r.efficiency,
                if r.feasible { "feasible" } else { "INFEASIBLE" },
                r.iterations,
                r.gradient_runs,
                r.plain_simulations,
                r.seconds,
                r.status,
                if r.start == o.chosen_start { " <- kept" } else { "" }
            )?;
        }
    }
    for w in &o.warnings {
        tell!("warning: {w}");
    }
    let eta = if defined(o.ct, o.cp) { format!("{:.4}", o.efficiency) } else { "n/a".into() };
    say!(
        "{}: eta {eta} (baseline {:.4}), CL {:.4}, CT {:.4}, {} ({} iterations, {} gradient runs, {} plain simulations, {:.1} s, {}) -> {}",
        path.display(),
        o.baseline[0],
        o.cl,
        o.ct,
        if o.feasible { "feasible" } else { "INFEASIBLE" },
        o.iterations,
        o.gradients,
        o.simulations,
        o.seconds,
        o.status,
        dir.display()
    )?;
    if o.interrupted {
        return Err(Interrupted(format!(": the best design so far is {}", dir.join("optimum.toml").display())).into());
    }
    Ok(())
}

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
    /// How many of them were free.
    pub free: usize,
    /// What the user should know about the run, one line each (the start outside its
    /// bounds, design points that could not be simulated, the evaluation limit
    /// reached, no feasible design); also `summary.json`'s `warnings`.
    pub warnings: Vec<String>,
    /// Ctrl-C or SIGTERM ended it (the best design so far is what was written).
    pub interrupted: bool,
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
/// and `summary.json` (last) into `dir` (the folder that will be `target`), with
/// `starts.csv` when there is more than one start. The best run: the highest feasible
/// efficiency, else the least violation. On an interrupt the starts end at once and
/// the best design so far is written, its status `interrupted`.
pub fn optimize_case(
    path: &Path,
    case: &Case,
    warm: Option<&Case>,
    max_iter: u32,
    starts: Starts,
    dir: &Path,
    target: &Path,
) -> Result<Optimized> {
    let settings = case.optimize_settings()?;
    let problem =
        Problem::with_settings(case.resolve()?, settings.clone()).with_context(|| format!("{}", path.display()))?;
    let (x0, start_warnings) = starting_point(&problem, warm, settings).context("the warm start")?;
    let started = Instant::now();
    let name = path.file_stem().map_or("optimize".into(), |s| s.to_string_lossy().into_owned());
    let count = starts.count.max(1);
    let mut runs = run_starts(&problem, &x0, &name, Starts { count, seed: starts.seed }, max_iter);
    let seconds = started.elapsed().as_secs_f64();
    let interrupted = interrupt::interrupted();
    let results: Vec<StartResult> = runs.iter().enumerate().map(|(s, (o, secs))| start_result(s, o, *secs)).collect();
    let Some(chosen) = choose(&results) else {
        if interrupted {
            return Err(Interrupted(" before the first design point was simulated: nothing was written".into()).into());
        }
        let why = runs.iter().find_map(|(o, _)| o.failures.first()).map_or(String::new(), |(_, e)| format!(": {e}"));
        if count > 1 {
            bail!("{}: no start could be simulated{why}", path.display());
        }
        bail!("{}: the start point cannot be simulated{why}", path.display());
    };
    let outcome = runs.swap_remove(chosen).0;
    let feasible = outcome.best.is_some();
    // The gradients the run followed, checked once against central differences (two
    // plain simulations) at its last point with gradients (the start of rows 2–4 has
    // every sinusoid at zero amplitude, where no check runs).
    let check = if interrupted { None } else { problem.check_outcome(&outcome) };
    let mut warnings: Vec<String> = start_warnings
        .iter()
        .chain(&outcome.warnings(&problem, max_iter))
        .chain(&check)
        .map(|w| said(w, feasible, target))
        .collect();
    let best = &outcome.history[outcome.chosen().unwrap_or(0)];
    let (optimum, valid) = match case_at(case, &problem, &best.x) {
        Ok(c) => (c, true),
        Err(e) => {
            warnings.push(format!(
                "the optimum fails the case's checks ({e:#}); it is written as found, and simulate refuses it until that is changed"
            ));
            (case_at_unchecked(case, &problem, &best.x)?, false)
        }
    };
    if interrupted {
        warnings.push(format!(
            "interrupted after {} design points; the best {} design so far is written",
            outcome.history.len(),
            if feasible { "feasible" } else { "(least-violating)" }
        ));
    }
    let write = |name: &str, bytes: &[u8]| {
        output::write_atomic(&dir.join(name), bytes)
            .with_context(|| format!("{}: cannot write", dir.join(name).display()))
    };
    write("optimum.toml", optimum.to_toml_string().as_bytes())?;
    write("iterations.csv", &iterations_csv(&problem, &outcome)?)?;
    if count > 1 {
        write("starts.csv", &starts_csv(&results)?)?;
    }
    // In the case's own terms (a sin/cos pair as amplitude and phase).
    let vars: serde_json::Map<String, serde_json::Value> = problem
        .design
        .iter()
        .zip(problem.design_at(&best.x))
        .map(|(v, x)| (v.name.clone(), serde_json::json!(x)))
        .collect();
    // The figures re-run the baseline and the optimum; a figure that cannot be drawn
    // costs a warning, not the optimization's results.
    let figures = || -> Result<()> {
        if super::test_fault("figures") {
            bail!("failed on purpose (FLAPWING_TEST_FAULT=figures)");
        }
        optimum_figures(&case.resolve()?, &optimum.resolve()?, dir)
    };
    if interrupted || !valid {
        // No figures: they would re-run the baseline and the optimum.
    } else if let Err(e) = figures() {
        // No figure of a set that could not be finished.
        for f in FIGURES {
            let _ = std::fs::remove_file(dir.join(f));
        }
        warnings.push(format!("the figures could not be drawn (none is left in the folder): {e:#}"));
    }
    let b = problem.baseline;
    let summary = serde_json::json!({
        "case": path.display().to_string(),
        "efficiency": defined(best.g.ct.value, best.g.cp.value).then(|| best.efficiency()),
        "CL": best.g.cl.value, "CT": best.g.ct.value, "CP": best.g.cp.value,
        "feasible": feasible, "max_violation": best.violation, "constraint_tolerance": CONSTRAINT_TOLERANCE,
        "iterations": outcome.iterations, "gradient_runs": outcome.gradients,
        "plain_simulations": outcome.simulations, "design_points": outcome.history.len(),
        "seconds": seconds, "status": if interrupted { "interrupted".to_string() } else { outcome.status.to_string() },
        "chosen_start": chosen, "starts": results,
        "design_variables": vars,
        "baseline": { "efficiency": b.efficiency, "CL": b.cl, "CT": b.ct, "CP": b.cp },
        "warnings": warnings,
    });
    write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(Optimized {
        optimum,
        efficiency: best.efficiency(),
        cl: best.g.cl.value,
        ct: best.g.ct.value,
        cp: best.g.cp.value,
        baseline: [b.efficiency, b.cl, b.ct, b.cp],
        feasible,
        iterations: outcome.iterations,
        gradients: outcome.gradients,
        simulations: outcome.simulations,
        seconds,
        status: if interrupted { "interrupted".into() } else { outcome.status.to_string() },
        starts: results,
        chosen_start: chosen,
        free: problem.variables.len(),
        warnings,
        interrupted,
    })
}

/// Whether `warm` can start an optimization of `case` (named `path`): it shares a
/// design variable with it (checked before any work, as the run checks it).
pub fn check_warm_start(path: &Path, case: &Case, warm: &Case) -> Result<()> {
    let settings = case.optimize_settings()?;
    let problem =
        Problem::with_settings(case.resolve()?, settings.clone()).with_context(|| format!("{}", path.display()))?;
    starting_point(&problem, Some(warm), settings).map(|_| ())
}

/// The start: the case's variables, those the warm start names replaced by its
/// values, clamped onto the bounds (with a warning per variable that was outside).
fn starting_point(problem: &Problem, warm: Option<&Case>, settings: Settings) -> Result<(Vec<f64>, Vec<Warning>)> {
    let mut x0: Vec<f64> = problem.variables.iter().map(|v| v.value).collect();
    if let Some(w) = warm {
        let all = Settings { free: None, ..settings };
        let start = Problem::with_settings(w.resolve()?, all)?;
        let mut shared = 0;
        for (k, v) in problem.variables.iter().enumerate() {
            if let Some(s) = start.variables.iter().find(|s| s.name == v.name) {
                x0[k] = s.value;
                shared += 1;
            }
        }
        if shared == 0 {
            // In the case files' names (`twist1.amplitude_deg`), not the optimizer's
            // sine and cosine parts, which neither file holds.
            let names = |p: &Problem| {
                let free = |name: &String| p.settings.free.as_ref().is_none_or(|f| f.contains(name));
                p.design.iter().filter(|v| free(&v.name)).map(|v| v.name.as_str()).collect::<Vec<_>>().join(", ")
            };
            bail!(
                "it shares no design variable with the case (it has {}; the case has {})",
                names(&start),
                names(problem)
            );
        }
    }
    // A start beyond a bound starts at the bound, and the user is told.
    Ok((problem.clamp(&x0), problem.start_warnings(&x0)))
}

/// SLSQP from `x0` and from `starts.count − 1` random designs (within
/// [`RANDOM_START_SPAN`] of each bound), each with a progress bar; each run's outcome
/// and seconds.
fn run_starts(problem: &Problem, x0: &[f64], name: &str, starts: Starts, max_iter: u32) -> Vec<(Outcome, f64)> {
    let stop = interrupt::interrupted;
    let count = starts.count;
    let b = problem.baseline;
    let mut rng = fastrand::Rng::with_seed(starts.seed);
    let mut runs = Vec::with_capacity(count);
    for s in 0..count {
        if s > 0 && stop() {
            break;
        }
        let x = if s == 0 {
            x0.to_vec()
        } else {
            (0..x0.len())
                .map(|k| {
                    let (lo, hi) = (problem.lower[k], problem.upper[k]);
                    0.5 * (lo + hi) + 0.5 * (hi - lo) * RANDOM_START_SPAN * (2.0 * rng.f64() - 1.0)
                })
                .collect()
        };
        let label = if count > 1 { format!("{name} start {s} (of 0-{})", count - 1) } else { name.to_string() };
        let bar = output::progress(u64::from(max_iter), &label);
        let mut best_eta = f64::NEG_INFINITY;
        let run_started = Instant::now();
        let outcome = optimize_until(
            problem,
            &x,
            max_iter,
            &mut |e| {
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
            },
            &stop,
        );
        bar.finish_and_clear();
        runs.push((outcome, run_started.elapsed().as_secs_f64()));
    }
    runs
}

/// Whether efficiency C_T / C_P means one: thrust made, power taken (else
/// `summary.json` has `null`; the optimizer's objective is the ratio all the same).
fn defined(ct: f64, cp: f64) -> bool {
    ct > 0.0 && cp > 0.0
}

/// How start `s` ended.
fn start_result(s: usize, o: &Outcome, seconds: f64) -> StartResult {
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
        seconds,
        status: if o.history.is_empty() { "cannot be simulated".into() } else { o.status.to_string() },
    }
}

/// The start kept: the highest feasible efficiency, else the least violation; `None`
/// when no start could be simulated.
fn choose(results: &[StartResult]) -> Option<usize> {
    results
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
}

/// Warning `w` as the command line says it: what it means for the folder written
/// (`dir`; `feasible`: whether the kept design satisfies every constraint).
fn said(w: &Warning, feasible: bool, dir: &Path) -> String {
    let kind = if feasible { "feasible" } else { "(least-violating)" };
    match w {
        Warning::EndedEarly(_) => format!("{w}; the best {kind} design so far is written"),
        Warning::EvaluationLimit(_) => format!(
            "{w}; the best {kind} design so far is written (go on from it with --warm-start {})",
            dir.join("optimum.toml").display()
        ),
        Warning::Infeasible => format!("{w}; wrote the least-violating one"),
        _ => w.to_string(),
    }
}

/// `starts.csv`: how each start ended.
fn starts_csv(results: &[StartResult]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in results {
        w.serialize(r)?;
    }
    Ok(w.into_inner().map_err(|e| e.into_error())?)
}

/// `iterations.csv`: each design point's efficiency, means, violation and design
/// variables in the case's terms (a sin/cos pair as amplitude and phase).
fn iterations_csv(problem: &Problem, outcome: &Outcome) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = ["iteration", "efficiency", "CL", "CT", "CP", "max_violation"]
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>();
    header.extend(problem.design.iter().map(|v| v.name.clone()));
    w.write_record(&header)?;
    for (i, e) in outcome.history.iter().enumerate() {
        let mut row = vec![(i + 1).to_string()];
        row.extend(
            [e.efficiency(), e.g.cl.value, e.g.ct.value, e.g.cp.value, e.violation].iter().map(|x| format!("{x:.9e}")),
        );
        row.extend(problem.design_at(&e.x).iter().map(|x| format!("{x:.9e}")));
        w.write_record(&row)?;
    }
    Ok(w.into_inner().map_err(|e| e.into_error())?)
}
