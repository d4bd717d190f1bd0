//! The `flapwing` command line: parse, dispatch, map errors to one line and an exit code.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use flapwing::case::Case;
use flapwing::core::solver::Simulation;
use flapwing::output;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Unsteady vortex-lattice workbench for flapping-wing design.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: prints a one-line summary, writes summary.json, history.csv, wing.vtp, wake.vtp.
    Simulate {
        /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
        case: PathBuf,
        /// Override a key by its dotted path, the value parsed as TOML (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (default: a fresh runs/<case>-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Allow writing into a folder that already holds a run.
        #[arg(long)]
        force: bool,
    },
    /// Gradients of the cycle means (and KS) with respect to the morphing design variables.
    Gradient {
        /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
        case: PathBuf,
        /// Override a key by its dotted path (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// `direct` (the direct method, Eqs 14–28: one run carrying every variable's
        /// tangent), `dual` (forward-mode dual numbers through the whole run, one run per
        /// variable: the reference) or `fd` (central differences).
        #[arg(long, default_value = "direct")]
        method: String,
        /// Finite-difference step in the variables' units (deg or chords).
        #[arg(long, default_value_t = 1e-5)]
        step: f64,
        /// Also write modal_sensitivity.csv and step_sensitivity.csv (Figs 10–12: the
        /// direct method seeded per step, one run per mode and 32 steps).
        #[arg(long)]
        modal: bool,
        /// Only these variables (repeatable); default: every scheduled coefficient.
        #[arg(long = "variable", value_name = "NAME")]
        variables: Vec<String>,
        /// Output folder (default: a fresh runs/<case>-gradient-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Maximise propulsive efficiency under lift, thrust and deflection constraints (SLSQP).
    Optimize {
        /// The case (a TOML file or a shipped case's name); its scheduled coefficients are the variables and the start.
        case: PathBuf,
        /// Override a key by its dotted path (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Start from this optimum's variables instead (a case written by optimize).
        #[arg(long)]
        warm_start: Option<PathBuf>,
        /// Most evaluations: gradient runs (the start and each line search's full
        /// step) and plain simulations (shorter trial points after a backtrack).
        #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
        max_iter: u32,
        /// Starts in all: the case's (or the warm start) and random designs within 60 %
        /// of each bound, each run with up to --max-iter evaluations; the best is kept.
        #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
        starts: usize,
        /// Seed of the random starts.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (default: a fresh runs/<case>-optimize-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a table of the paper (row 1 simulated, rows 2–6 optimized, each warm-started
    /// from the optima before it) and write table.csv and table.md beside the paper's.
    Study {
        /// `table2` (k = 0.1) or `table3` (k = 0.75).
        table: String,
        /// Most evaluations per row (as optimize --max-iter).
        #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
        max_iter: u32,
        /// Rows to run, in order.
        #[arg(long, default_value = "1,2,3,4,5,6")]
        rows: String,
        /// Output folder (default: a fresh runs/<table>-study-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Validate a case and print its resolved parameters.
    Check {
        /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
        case: PathBuf,
        /// Override a key by its dotted path (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Open the workbench window on a case (default: the paper's k = 0.75 case).
    Gui {
        /// The case to open: a TOML file or a shipped case's name (default paper-k0.75).
        case: Option<PathBuf>,
        /// Override a key by its dotted path (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Take a screenshot of the window through egui after --after seconds, write it
        /// here as PNG, then close.
        #[arg(long, value_name = "PNG")]
        screenshot: Option<PathBuf>,
        /// Seconds before the screenshot.
        #[arg(long, default_value_t = 5.0)]
        after: f64,
        /// Measure for this many seconds (the case rerun continuously, one design change
        /// half way), print frame times and the edit-to-new-frame latency as JSON, close.
        #[arg(long, value_name = "SECONDS")]
        measure: Option<f64>,
        /// With --measure: leave the worker idle after its first run (the window's own cost).
        #[arg(long)]
        idle: bool,
    },
    /// List the shipped cases (each command takes a shipped case's name for CASE).
    Cases,
    /// Run a case offscreen and write every K-th step as PNG plus manifest.json.
    Render {
        /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
        case: PathBuf,
        /// Override a key by its dotted path (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (default: a fresh runs/<case>-render-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Frame size, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x720")]
        size: String,
        /// Write one frame every K steps (and the last step).
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// AZIMUTH,ELEVATION,DISTANCE (deg, deg, root chords); default: fitted to the wake.
        #[arg(long)]
        camera: Option<String>,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Cases) => {
            cases();
            Ok(())
        }
        Some(Command::Simulate { case, set, out, force }) => simulate(&case, &set, out, force),
        Some(Command::Check { case, set }) => check(&case, &set),
        Some(Command::Study { table, max_iter, rows, out }) => study(&table, max_iter, &rows, out),
        Some(Command::Optimize { case, set, warm_start, max_iter, starts, seed, out }) => {
            let starts = flapwing::study::Starts { count: starts, seed };
            optimize(&case, &set, warm_start.as_deref(), max_iter, starts, out)
        }
        Some(Command::Gradient { case, set, method, step, modal, variables, out }) => {
            gradient(&case, &set, &method, step, modal, &variables, out)
        }
        Some(Command::Gui { case, set, screenshot, after, measure, idle }) => {
            let seconds = |flag: &str, s: f64| {
                if s.is_finite() && (0.0..=86_400.0).contains(&s) {
                    Ok(Duration::from_secs_f64(s))
                } else {
                    Err(anyhow::anyhow!("{flag} {s}: expected seconds in 0..=86400"))
                }
            };
            let options = flapwing::app::Options {
                screenshot: screenshot.map(|p| seconds("--after", after).map(|d| (p, d))).transpose()?,
                measure: measure.map(|m| seconds("--measure", m.max(0.1))).transpose()?,
                measure_idle: idle,
            };
            gui(case, &set, options)
        }
        None => gui(None, &[], flapwing::app::Options::default()),
        Some(Command::Render { case, set, out, size, every, camera }) => {
            render(&case, &set, out, &size, every, camera.as_deref())
        }
    }
}

/// The main job: the workbench window. Where no display exists it says so and renders
/// the case headless instead (`flapwing render`).
fn gui(case: Option<PathBuf>, set: &[String], options: flapwing::app::Options) -> Result<()> {
    let (loaded, path) = open(&case.unwrap_or_else(|| PathBuf::from(DEFAULT_CASE)), set)?;
    let has_display = std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if !has_display {
        eprintln!(
            "note: no display (neither DISPLAY nor WAYLAND_DISPLAY is set), so the window cannot open.\n\
             note: rendering the case headless instead: `flapwing render {} --out DIR` writes PNG frames \
             (run under Xvfb, e.g. `xvfb-run flapwing`, for the window).",
            path.display()
        );
        return render(&path, set, None, "1280x720", 1, None);
    }
    flapwing::app::run(loaded, &path.display().to_string(), options)
        .context("use `flapwing render CASE --out DIR` for headless PNG frames")
}

fn render(
    path: &Path,
    set: &[String],
    out: Option<PathBuf>,
    size: &str,
    every: usize,
    camera: Option<&str>,
) -> Result<()> {
    use flapwing::headless;
    let (case, path) = open(path, set)?;
    let path = path.as_path();
    let size = headless::parse_size(size)?;
    let camera = camera.map(headless::parse_camera).transpose()?;
    if every == 0 {
        bail!("--every 0: must be at least 1");
    }
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(path, "-render"));
    if dir.join("manifest.json").exists() {
        bail!("{}: already holds a render (manifest.json); choose another --out", dir.display());
    }
    let opts =
        headless::RenderOptions { size, every, camera, progress: std::io::IsTerminal::is_terminal(&std::io::stderr()) };
    let m = headless::render(path, &case, &dir, &opts)?;
    println!(
        "{}: {} frames {}x{} on {} (simulate {:.2} s, render {:.2} s = {:.1} frames/s) -> {}",
        path.display(),
        m.frames.len(),
        m.size[0],
        m.size[1],
        m.adapter,
        m.simulate_seconds,
        m.render_seconds,
        m.frames_per_second,
        dir.display()
    );
    Ok(())
}

/// The case the workbench opens by default (shipped: built into the binary).
const DEFAULT_CASE: &str = "paper-k0.75";

/// The case `arg` names (a file, else a shipped case) and the path that names it.
fn open(arg: &Path, set: &[String]) -> Result<(Case, PathBuf)> {
    Ok(flapwing::cases::open(arg, set)?)
}

/// `flapwing cases`: each shipped case's name and title, one a line.
fn cases() {
    for (name, text) in flapwing::cases::SHIPPED {
        let title = Case::from_toml_str(text, name, &[]).ok().and_then(|c| c.title).unwrap_or_default();
        println!("{name:<26} {title}");
    }
}

fn gradient(
    path: &Path,
    set: &[String],
    method: &str,
    step: f64,
    modal: bool,
    only: &[String],
    out: Option<PathBuf>,
) -> Result<()> {
    use flapwing::core::sensitivity::{Method, design_variables, gradients};
    let (case, path) = open(path, set)?;
    let path = path.as_path();
    let params = case.resolve()?;
    let method = match method {
        "direct" => Method::Direct,
        "dual" => Method::Dual,
        "fd" if step.is_finite() && step > 0.0 => Method::FiniteDifference { step },
        "fd" => bail!("--step: must be a positive number, got {step}"),
        other => bail!("--method: `{other}` is not one of direct, dual, fd"),
    };
    let all = design_variables(&params);
    if all.is_empty() {
        bail!(
            "{}: morphing: no mode has a schedule, so there is no design variable; \
             give one, e.g. --set morphing.twist1.amplitude_deg=0 --set morphing.twist1.phase_deg=90",
            path.display()
        );
    }
    let names: Vec<&str> = all.iter().map(|v| v.name.as_str()).collect();
    if let Some(bad) = only.iter().find(|n| !names.contains(&n.as_str())) {
        bail!("--variable {bad}: no such design variable in {}; it has: {}", path.display(), names.join(", "));
    }
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(path, "-gradient"));
    let started = Instant::now();
    let g = gradients(&params, method).with_context(|| format!("{}: simulation failed", path.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    let keep: Vec<usize> =
        (0..g.variables.len()).filter(|&k| only.is_empty() || only.contains(&g.variables[k].name)).collect();
    let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let func = |(value, grad): &(f64, Vec<f64>)| serde_json::json!({ "value": value, "gradient": pick(grad) });
    let ks: Vec<_> =
        g.ks.iter()
            .map(|(step, value, grad)| serde_json::json!({ "step": step, "value": value, "gradient": pick(grad) }))
            .collect();
    let json = serde_json::json!({
        "case": path.display().to_string(),
        "method": match method {
            Method::Direct => "direct".to_string(),
            Method::Dual => "dual".to_string(),
            Method::FiniteDifference { step } => format!("fd (central, step {step})"),
        },
        "design_variables": keep.iter().map(|&k| g.variables[k].name.clone()).collect::<Vec<_>>(),
        "values": keep.iter().map(|&k| g.variables[k].value).collect::<Vec<_>>(),
        "functions": {
            "CL": func(&g.cl), "CT": func(&g.ct), "CP": func(&g.cp), "efficiency": func(&g.efficiency), "KS": ks,
        },
        "seconds": seconds,
    });
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    if modal {
        write_modal(&params, &dir).with_context(|| format!("{}: modal sensitivity failed", path.display()))?;
    }
    let file = dir.join("gradient.json");
    output::write_atomic(&file, serde_json::to_string_pretty(&json)?.as_bytes())
        .with_context(|| format!("{}: cannot write", file.display()))?;
    println!(
        "{}: {} design variables, dCL {:.4e}, dCT {:.4e}, deta {:.4e} (first variable, per unit), {:.2} s -> {}",
        path.display(),
        keep.len(),
        g.cl.1[keep[0]],
        g.ct.1[keep[0]],
        g.efficiency.1[keep[0]],
        seconds,
        file.display()
    );
    Ok(())
}

fn optimize(
    path: &Path,
    set: &[String],
    warm: Option<&Path>,
    max_iter: u32,
    starts: flapwing::study::Starts,
    out: Option<PathBuf>,
) -> Result<()> {
    let (case, path) = open(path, set)?;
    let path = path.as_path();
    let warm = warm.map(|w| Case::load(w, &[])).transpose()?;
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(path, "-optimize"));
    let o = flapwing::study::optimize_case(path, &case, warm.as_ref(), max_iter, starts, &dir)?;
    if starts.count > 1 {
        for r in &o.starts {
            println!(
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
            );
        }
    }
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{}: eta {:.4} (baseline {:.4}), CL {:.4}, CT {:.4}, {} ({} iterations, {} gradient runs, {} plain simulations, {:.1} s, {}) -> {}",
        path.display(),
        o.efficiency,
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
    );
    Ok(())
}

fn study(table: &str, max_iter: u32, rows: &str, out: Option<PathBuf>) -> Result<()> {
    let t = match table {
        "table2" => 2,
        "table3" => 3,
        _ => bail!("study {table:?}: expected table2 or table3"),
    };
    let rows: Vec<usize> = rows
        .split(',')
        .map(|r| r.trim().parse().map_err(|_| anyhow::anyhow!("--rows {rows:?}: expected row numbers like 1,2,3")))
        .collect::<Result<_>>()?;
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(Path::new(table), "-study"));
    let done = flapwing::study::study(t, max_iter, &rows, &dir)?;
    for r in &done {
        println!(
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
        );
    }
    println!("-> {}/table.md", dir.display());
    Ok(())
}

/// `modal_sensitivity.csv` (Figs 10–11) and `step_sensitivity.csv` (Fig. 12).
fn write_modal(params: &flapwing::core::params::Params<f64>, dir: &Path) -> Result<()> {
    let s = flapwing::core::sensitivity::modal_sensitivity(params)?;
    let spp = params.time.steps_per_period as f64;
    let from = params.time.average_from;
    let names = ["twist1", "twist2", "bend1", "bend2"];
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["step", "t_over_T", "cycle_t_over_T", "mode", "dCL", "dCT", "dCP", "defficiency"])?;
    for (m, name) in names.iter().enumerate() {
        for (&j, d) in s.steps.iter().zip(&s.d[m]) {
            let mut row =
                vec![j.to_string(), format!("{:.6}", j as f64 / spp), format!("{:.6}", (j as f64 - from as f64) / spp)];
            row.push(name.to_string());
            row.extend(d.iter().map(|x| format!("{x:.9e}")));
            w.write_record(&row)?;
        }
    }
    output::write_atomic(&dir.join("modal_sensitivity.csv"), &w.into_inner().map_err(|e| e.into_error())?)?;
    // Fig. 12: C_L at the middle and the end of the averaged cycle against θ1 at step j.
    let steps = params.time.steps;
    let (mid, end) = ((from + steps) / 2, steps);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["step", "cycle_t_over_T", &format!("dCL_step{mid}_dtheta1"), &format!("dCL_step{end}_dtheta1")])?;
    for (&j, row) in s.steps.iter().zip(&s.dcl_step[0]) {
        w.write_record(&[
            j.to_string(),
            format!("{:.6}", (j as f64 - from as f64) / spp),
            format!("{:.9e}", row[mid]),
            format!("{:.9e}", row[end]),
        ])?;
    }
    output::write_atomic(&dir.join("step_sensitivity.csv"), &w.into_inner().map_err(|e| e.into_error())?)?;
    sensitivity_figures(params, &s, dir)
}

/// Figs 10–12 as PNG: dG/dθ1 per step (the direct method's curve, central differences at
/// every 4th step over it) and dC_L(i)/dθ1(j) for i in the middle and at the end.
fn sensitivity_figures(
    params: &flapwing::core::params::Params<f64>,
    s: &flapwing::core::sensitivity::ModalSensitivity,
    dir: &Path,
) -> Result<()> {
    use flapwing::plot::{Panel, Series, figure};
    use rayon::prelude::*;
    let spp = params.time.steps_per_period as f64;
    let from = params.time.average_from as f64;
    let x = |j: usize| (j as f64 - from) / spp;
    // Central differences in θ1 at step j alone (h = 1e-4 rad): two runs per point.
    let h = 1e-4;
    let fd_steps: Vec<usize> = s.steps.iter().copied().filter(|j| j % 4 == 0).collect();
    let fd: Vec<(usize, [f64; 4])> = fd_steps
        .par_iter()
        .map(|&j| {
            let run = |d: f64| {
                Simulation::with_offset(params.clone(), (j, [d, 0.0, 0.0, 0.0]))
                    .run()
                    .map(|m| [m.cl, m.ct, m.cp, m.efficiency])
            };
            let (p, m) = (run(h)?, run(-h)?);
            Ok((j, std::array::from_fn(|k| (p[k] - m[k]) / (2.0 * h))))
        })
        .collect::<Result<_, flapwing::core::solver::SolveError>>()?;
    let names = ["C_L", "C_T", "C_P", "efficiency"];
    let panels: Vec<Panel> = names
        .iter()
        .enumerate()
        .map(|(k, n)| Panel {
            title: format!("d{n}/d theta1 at each step (per rad)"),
            x_label: "t/T in the averaged cycle".into(),
            y_label: format!("d{n}/d theta1"),
            series: vec![
                Series::line(
                    "analytical (direct method)",
                    s.steps.iter().zip(&s.d[0]).map(|(&j, d)| (x(j), d[k])).collect(),
                ),
                Series::markers("central difference", fd.iter().map(|(j, d)| (x(*j), d[k])).collect()),
            ],
        })
        .collect();
    figure(&dir.join("modal_sensitivity.png"), &panels, 2, (640, 400))?;
    let steps = params.time.steps;
    let mid = (params.time.average_from + steps) / 2;
    let panels: Vec<Panel> = [mid, steps]
        .iter()
        .map(|&i| Panel {
            title: format!("dC_L(step {i}) / d theta1(step j)"),
            x_label: "step j".into(),
            y_label: "per rad".into(),
            series: vec![Series::line(
                format!("i = {i}"),
                s.steps.iter().zip(&s.dcl_step[0]).map(|(&j, row)| (j as f64, row[i])).collect(),
            )],
        })
        .collect();
    figure(&dir.join("step_sensitivity.png"), &panels, 2, (640, 400))
}

fn check(path: &Path, set: &[String]) -> Result<()> {
    let (case, path) = open(path, set)?;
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

fn simulate(path: &Path, set: &[String], out: Option<PathBuf>, force: bool) -> Result<()> {
    let (case, path) = open(path, set)?;
    let path = path.as_path();
    let params = case.resolve()?;
    let dir = out.unwrap_or_else(|| output::fresh_run_dir(path, ""));
    if dir.join("summary.json").exists() && !force {
        bail!("{}: already holds a run (summary.json); choose another --out or pass --force", dir.display());
    }
    let started = Instant::now();
    let mut sim = Simulation::new(params);
    let means = sim.run().with_context(|| format!("{}: simulation failed", path.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        output::write_atomic(&dir.join(name), bytes)
            .with_context(|| format!("{}: cannot write", dir.join(name).display()))
    };
    write("history.csv", &output::history_csv(&sim)?)?;
    let lat = sim.lattice();
    let wing = output::lattice_vtp(
        sim.surface_nodes(),
        lat.cols,
        &[("circulation", sim.gamma()), ("pressure_jump", sim.pressure())],
    );
    write("wing.vtp", &wing)?;
    let wake = sim.wake();
    write("wake.vtp", &output::lattice_vtp(&wake.corners, wake.cols, &[("circulation", &wake.gamma)]))?;
    write("case.toml", case.to_toml_string().as_bytes())?;
    let halves = if sim.params().wake.symmetry { 2 } else { 1 };
    let summary = serde_json::json!({
        "case": path.display().to_string(),
        "CL": means.cl,
        "CT": means.ct,
        "CP": means.cp,
        "CP_force": means.cp_force,
        "CP_pressure": means.cp_pressure,
        "efficiency": if means.cp.abs() > 1e-12 { Some(means.efficiency) } else { None },
        "steps": sim.step(),
        "average_from_step": sim.params().time.average_from,
        "wing_panels": sim.wing_panels() * halves,
        "wake_panels": wake.panels() * halves,
        "seconds": seconds,
    });
    write("summary.json", serde_json::to_string_pretty(&summary)?.as_bytes())?;
    // With no flapping there is no power and no efficiency.
    let eta = if means.cp.abs() > 1e-12 { format!("{:.4}", means.efficiency) } else { "n/a".into() };
    println!(
        "{}: CL {:.4}  CT {:.4}  CP {:.4}  eta {eta}  ({} steps, {} wake panels, {:.3} s) -> {}",
        path.display(),
        means.cl,
        means.ct,
        means.cp,
        sim.step(),
        wake.panels() * halves,
        seconds,
        dir.display()
    );
    Ok(())
}
