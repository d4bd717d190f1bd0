//! `flapwing study`: run a whole table of the paper, each row warm-started from the
//! optima before it, and write the table beside the paper's.

use super::interrupt::{self, Interrupted};
use super::optimize::{Optimized, Starts, optimize_case};
use anyhow::{Context, Result, bail};
use flapwing::case::Case;
use flapwing::case::edit::carry_schedules;
use flapwing::core::solver::Simulation;
use flapwing::output;
use flapwing::output::run_dir::RunDir;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `flapwing study`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// `table2` (k = 0.1) or `table3` (k = 0.75).
    table: String,
    /// Most evaluations per row (as optimize --max-iter).
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
    max_iter: u32,
    /// Rows to run, in order.
    #[arg(long, default_value = "1,2,3,4,5,6")]
    rows: String,
    /// Override a key of every row's case by its dotted path (repeatable), e.g. a finer
    /// resolution: --set mesh.chordwise=12 --set mesh.spanwise=20 --set time.steps_per_period=80,
    /// and for it a looser stopping tolerance on η: --set optimize.ftol_rel=1e-5.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Start each optimized row from the optimum an earlier study wrote in this folder
    /// (`DIR/rowN/optimum.toml`), e.g. one at the paper's resolution before a refined one.
    #[arg(long, value_name = "DIR")]
    warm_start: Option<PathBuf>,
    /// Output folder (default: a fresh runs/<table>-study-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (as simulate --force).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: super::Budget,
}

/// Run the table's rows ([`study`]); print each row's one-line summary.
pub fn run(Args { table, max_iter, rows, set, warm_start, out, force, budget }: Args) -> Result<()> {
    let t = match table.as_str() {
        "table2" => 2,
        "table3" => 3,
        _ => bail!("study {}: expected table2 or table3", flapwing::case::cut(&format!("{table:?}"), 40)),
    };
    let said = flapwing::case::cut(&format!("{rows:?}"), 40);
    let rows: Vec<usize> = rows
        .split(',')
        .map(|r| r.trim().parse().map_err(|_| anyhow::anyhow!("--rows {said}: expected row numbers like 1,2,3")))
        .collect::<Result<_>>()?;
    if let Some(bad) = rows.iter().find(|r| !(1..=6).contains(*r)) {
        bail!("--rows: row {bad} does not exist (1..=6)");
    }
    if let Some((k, r)) = rows.iter().enumerate().find(|(k, r)| rows[..*k].contains(r)) {
        bail!(
            "--rows: row {r} is given twice (at places {} and {})",
            rows.iter().position(|x| x == r).map_or(0, |p| p + 1),
            k + 1
        );
    }
    // In the table's order whatever the order given: each row carries the optima of
    // the rows before it.
    let mut rows = rows;
    rows.sort_unstable();
    let warm = match &warm_start {
        Some(from) => warm_starts(from, t, &rows)?,
        None => Vec::new(),
    };
    // `--set` is checked on every row's case, and each row's run against the resource
    // budget (a row's optimization carries its variables' tangents), before anything
    // is written; a warm start at another reduced frequency than its row's case (an
    // earlier study of the other table?) starts the row with a warning. Each row's case
    // gets the schedules of the rows before it, as the study carries their optima in
    // (the same modes and knots, other values), so that the variables `--set
    // optimize.variables` names are checked against the ones the row will have.
    let mut earlier: Vec<Case> = Vec::new();
    for &r in &rows {
        let (mut case, path) = shipped_row(t, r, &set)?;
        if r != 1 {
            for e in &earlier {
                carry_schedules(e, &mut case);
            }
            earlier.push(case.clone());
        }
        if let Some(said) = warm_for(&warm, r).and_then(|w| other_frequency(w, &case)) {
            tell!("row {r}: warning: {said}");
        }
        let params = case.resolve()?;
        let variables = flapwing::core::sensitivity::design_variables(&params);
        if r != 1 {
            flapwing::core::optimize::check_free(&case.optimize.variables, &variables, case.optimize.sin_cos())
                .with_context(|| format!("{} (row {r})", path.display()))?;
        }
        let directions = if r == 1 { 0 } else { variables.len() };
        let record = flapwing::core::sensitivity::preferred_method_bytes(&params, directions);
        super::within_budget_with(&path, &params, directions, record, budget)?;
    }
    let run = RunDir::new(out.as_deref(), Path::new(&table), "-study", force)?;
    interrupt::polled();
    let done = study(t, max_iter, &rows, &set, &warm, run.path(), run.target());
    // A study that failed or was interrupted keeps the rows it finished.
    let dir = run.commit()?;
    let interrupted = || Interrupted(format!(": the rows so far are in {}", dir.join("table.md").display())).into();
    let done = match done {
        Err(_) if interrupt::interrupted() => return Err(interrupted()),
        done => done?,
    };
    for r in &done {
        say!(
            "row {}: eta {:.4} (baseline {:.4}; paper {:.3}) {} in {} iterations ({} gradient runs, {} plain simulations), {:.1} s",
            r.row,
            r.efficiency,
            r.baseline,
            r.paper,
            if r.feasible { "feasible" } else { "INFEASIBLE" },
            r.iterations,
            r.gradients,
            r.simulations,
            r.seconds
        )?;
    }
    say!("-> {}/table.md", dir.display())?;
    if interrupt::interrupted() {
        return Err(interrupted());
    }
    Ok(())
}

/// An optimized row's start from an earlier study's optimum (`study --warm-start`).
pub struct WarmStart {
    /// The row, 2–6.
    row: usize,
    /// The optimum's file, absolute (as `table.md` and `table.csv` name it).
    file: PathBuf,
    /// Its case.
    case: Case,
}

/// The warning for a warm start at another reduced frequency than its row's case.
fn other_frequency(w: &WarmStart, case: &Case) -> Option<String> {
    let (k, own) = (w.case.flight.reduced_frequency, case.flight.reduced_frequency);
    (k != own).then(|| format!("the warm start {} is at k = {k}, the row at k = {own}", w.file.display()))
}

/// Row `r`'s warm start, if it has one.
fn warm_for(warm: &[WarmStart], r: usize) -> Option<&WarmStart> {
    warm.iter().find(|w| w.row == r)
}

/// The optimum each of `rows` (but row 1, which is not optimized) starts from: the
/// earlier study's `from/rowN/optimum.toml`, each read before anything runs. A folder
/// that is not one, or that lacks a row's optimum, is refused; an optimum its
/// `summary.json` marks interrupted or infeasible starts the row with a warning.
fn warm_starts(from: &Path, t: u8, rows: &[usize]) -> Result<Vec<WarmStart>> {
    if !from.is_dir() {
        bail!(
            "--warm-start {}: {} (the folder of an earlier study, e.g. runs/table{t}-study-001)",
            from.display(),
            if from.exists() { "not a folder" } else { "does not exist" }
        );
    }
    let mut warm = Vec::new();
    for &r in rows.iter().filter(|&&r| r != 1) {
        let row = from.join(format!("row{r}"));
        let file = row.join("optimum.toml");
        if !file.exists() {
            bail!(
                "--warm-start {}: {} does not exist (the folder of an earlier study with row {r}, e.g. runs/table{t}-study-001)",
                from.display(),
                file.display()
            );
        }
        let case = Case::load(&file, &[]).with_context(|| format!("--warm-start {}", from.display()))?;
        if let Some(summary) = std::fs::read_to_string(row.join("summary.json"))
            .ok()
            .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        {
            if summary["status"] == "interrupted" {
                tell!("row {r}: warning: the warm start {} is an interrupted run's best design so far", file.display());
            }
            if summary["feasible"] == false {
                tell!("row {r}: warning: the warm start {} is infeasible (its least-violating design)", file.display());
            }
        }
        warm.push(WarmStart { row: r, file: std::path::absolute(&file).unwrap_or(file), case });
    }
    Ok(warm)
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
    /// What its optimization warned of (an evaluation limit, an early end, a warm
    /// start at another frequency), as the command line said it.
    pub warnings: Vec<String>,
    /// Ctrl-C or SIGTERM ended its optimization: its design is the best so far.
    pub interrupted: bool,
}

/// Row `r` of table `t`, a shipped case (built into the binary, `flapwing::cases`, so
/// an installed `flapwing` runs the study anywhere), with `set` applied, and the path
/// that names it in messages and summaries (`table3-row2.toml`, as the other commands
/// name a shipped case).
fn shipped_row(t: u8, r: usize, set: &[String]) -> Result<(Case, PathBuf)> {
    let path = PathBuf::from(format!("table{t}-row{r}.toml"));
    let text = flapwing::cases::shipped(&path.display().to_string())
        .with_context(|| format!("{}: not a shipped case", path.display()))?;
    let case = Case::from_toml_str(text, &format!("{} (shipped)", path.display()), set)
        .map_err(|e| e.blamed_on_overrides(set))?;
    Ok((case, path))
}

/// Run `table` (2 or 3): row 1 simulated, rows 2–6 optimized in order, each started
/// from its case with the schedules of the earlier optima carried in (the latest
/// optimum of each mode; sinusoids sampled into spline knots). Writes
/// `dir/rowN/…`, then `dir/table.csv` and `dir/table.md` (`dir` is the folder that
/// will be `target`). A row with an entry in `warm` starts
/// from that optimum's variables instead (the case's, with the earlier optima carried
/// in, keeps the rest). An interrupt ends the row it is in (its best design so far
/// kept) and the study with it.
pub fn study(
    table: u8,
    max_iter: u32,
    rows: &[usize],
    set: &[String],
    warm: &[WarmStart],
    dir: &Path,
    target: &Path,
) -> Result<Vec<StudyRow>> {
    let paper = paper_efficiency(table).with_context(|| format!("study table{table}: only table2 and table3 exist"))?;
    let mut done: Vec<StudyRow> = Vec::new();
    let mut optima: Vec<Case> = Vec::new();
    for &r in rows {
        if interrupt::interrupted() {
            break;
        }
        if !(1..=6).contains(&r) {
            bail!("--rows: row {r} does not exist (1..=6)");
        }
        let (mut case, path) = shipped_row(table, r, set)?;
        let title = case.title.clone().unwrap_or_else(|| format!("row {r}"));
        let row = format!("row{r}");
        let row_dir = dir.join(&row);
        let started = Instant::now();
        if r != 1 {
            for o in &optima {
                carry_schedules(o, &mut case);
            }
        }
        // The warm start's frequency warning, which a failed row keeps too.
        let warned = if r == 1 { None } else { warm_for(warm, r).and_then(|w| other_frequency(w, &case)) };
        let result = if super::test_fault(&row) {
            Err(anyhow::anyhow!("{}: failed on purpose (FLAPWING_TEST_FAULT={row})", target.join(&row).display()))
        } else if r == 1 {
            simulated_row(r, &title, paper[0], &path, &case, started)
        } else {
            let warm = warm_for(warm, r);
            match warm {
                Some(w) => tell!("{} from {}: {}", path.display(), w.file.display(), title),
                None => tell!("{}: {}", path.display(), title),
            }
            std::fs::create_dir_all(&row_dir)
                .with_context(|| format!("{}: cannot create", target.join(&row).display()))
                .and_then(|()| {
                    optimize_case(
                        &path,
                        &case,
                        warm.map(|w| &w.case),
                        max_iter,
                        Starts::default(),
                        &row_dir,
                        &target.join(&row),
                    )
                    .map(|o| {
                        for w in &o.warnings {
                            tell!("row {r}: warning: {w}");
                        }
                        optima.push(o.optimum.clone());
                        let mut row = optimized_row(r, &title, paper[r - 1], &o);
                        row.warnings.splice(0..0, warned.clone());
                        row
                    })
                })
        };
        // Interrupted before its first design point: nothing of the row to keep.
        if result.is_err() && interrupt::interrupted() {
            let _ = std::fs::remove_dir_all(&row_dir);
            break;
        }
        // A row that fails is marked so in the table, and the later rows still run
        // (from the optima there are); the study then ends with an error naming it.
        let row = result.unwrap_or_else(|e| {
            tell!("row {r}: error: {e:#}");
            // Its variables, as an optimized row counts them.
            let variables = if r == 1 {
                0
            } else {
                case.resolve().map_or(0, |p| flapwing::core::sensitivity::design_variables(&p).len())
            };
            StudyRow {
                variables,
                warnings: warned.into_iter().collect(),
                ..failed_row(r, title, paper[r - 1], started, &e)
            }
        });
        if row.error.is_none() {
            tell!(
                "row {r}: eta {:.4} (paper {:.3}), {} iterations, {} gradient runs, {} plain simulations, {:.1} s",
                row.efficiency,
                row.paper,
                row.iterations,
                row.gradients,
                row.simulations,
                row.seconds
            );
        }
        done.push(row);
        write_table(table, &done, set, warm, dir, target)?;
    }
    let failed: Vec<String> = done.iter().filter(|r| r.error.is_some()).map(|r| r.row.to_string()).collect();
    if !failed.is_empty() {
        bail!(
            "study table{table}: row {} failed (see above); {} has every row, the failed marked so",
            failed.join(", "),
            target.join("table.md").display()
        );
    }
    Ok(done)
}

/// Row 1: the case simulated, its baseline its result.
fn simulated_row(r: usize, title: &str, paper: f64, path: &Path, case: &Case, started: Instant) -> Result<StudyRow> {
    // The sums the optimized rows' evaluations take (exact under `auto` and `mixed`),
    // so that the rows compare like for like.
    let mut params = case.resolve()?;
    params.biot_savart.method = params.biot_savart.method.for_derivatives();
    let mut sim = Simulation::new(params);
    let m = sim.run().with_context(|| format!("{}: simulation failed", path.display()))?;
    Ok(StudyRow {
        row: r,
        title: title.to_string(),
        variables: 0,
        paper,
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
        warnings: Vec::new(),
        interrupted: false,
    })
}

/// A row 2–6 from its optimization.
fn optimized_row(r: usize, title: &str, paper: f64, o: &Optimized) -> StudyRow {
    StudyRow {
        row: r,
        title: title.to_string(),
        variables: o.free,
        paper,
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
        warnings: o.warnings.clone(),
        interrupted: o.interrupted,
    }
}

/// A row that failed: NaN numbers and the reason.
fn failed_row(r: usize, title: String, paper: f64, started: Instant, e: &anyhow::Error) -> StudyRow {
    StudyRow {
        row: r,
        title,
        variables: 0,
        paper,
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
        warnings: Vec::new(),
        interrupted: false,
    }
}

/// `table.csv` and `table.md`: the rows so far beside the paper's.
fn write_table(
    table: u8,
    rows: &[StudyRow],
    set: &[String],
    warm: &[WarmStart],
    dir: &Path,
    target: &Path,
) -> Result<()> {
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
        "warm_start",
        "status",
        "warnings",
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
            warm_for(warm, r.row).map_or(String::new(), |w| w.file.display().to_string()),
            // As a sweep's results.csv says it: an interrupted row's design is the best
            // so far, not an optimum.
            match (&r.error, r.interrupted) {
                (Some(_), _) => "failed",
                (None, true) => "interrupted",
                (None, false) => "done",
            }
            .to_string(),
            r.warnings.join("; "),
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
    if !set.is_empty() {
        md.push_str(&format!("\nEvery row's case with `--set {}`.\n", set.join(" --set ")));
    }
    for (r, w) in rows.iter().filter_map(|d| Some((d.row, warm_for(warm, d.row)?))) {
        md.push_str(&format!("\nRow {r} started from the optimum in {}.\n", w.file.display()));
    }
    for r in rows {
        if let Some(e) = &r.error {
            md.push_str(&format!("\nRow {} failed: {e}\n", r.row));
        }
        if r.interrupted {
            md.push_str(&format!("\nRow {} was interrupted: its design is the best so far, not an optimum.\n", r.row));
        }
        for w in &r.warnings {
            md.push_str(&format!("\nRow {}: warning: {w}\n", r.row));
        }
    }
    output::write_atomic(&dir.join("table.csv"), &w.into_inner().map_err(|e| e.into_error())?)
        .with_context(|| format!("{}: cannot write", target.join("table.csv").display()))?;
    output::write_atomic(&dir.join("table.md"), md.as_bytes())
        .with_context(|| format!("{}: cannot write", target.join("table.md").display()))?;
    Ok(())
}
