//! `flapwing gradient`: the gradients of the cycle means (and KS) with respect to the
//! design variables, and with `--modal` the per-step modal sensitivities (Figs 10–12).

use super::{Budget, open};
use anyhow::{Context, Result, bail};
use flapwing::budget::Runs;
use flapwing::core::params::{Mode, Params};
use flapwing::core::sensitivity::{Function, Method, ModalSensitivity, design_variables, gradients_of};
use flapwing::core::solver::Simulation;
use flapwing::output;
use flapwing::output::run_dir::RunDir;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `flapwing gradient`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// `direct` (the direct method, Eqs 14–28: one run carrying every variable's
    /// tangent), `adjoint` (reverse mode: one recorded run and one backward sweep for
    /// every variable), `dual` (forward-mode dual numbers through the whole run, one
    /// run per variable: the reference) or `fd` (central differences).
    #[arg(long, default_value = "direct", value_parser = ["direct", "adjoint", "dual", "fd"])]
    method: String,
    /// Finite-difference step of `--method fd`, in the variables' units (deg or
    /// chords) [default: 1e-5].
    #[arg(long, value_parser = positive_step)]
    step: Option<f64>,
    /// Also write modal_sensitivity.csv and step_sensitivity.csv, and their figures
    /// modal_sensitivity.png and step_sensitivity.png (Figs 10–12: the direct method
    /// seeded per step, one run per mode and 32 steps).
    #[arg(long)]
    modal: bool,
    /// Differentiate only these variables (repeatable); default: every scheduled coefficient.
    #[arg(long = "variable", value_name = "NAME")]
    variables: Vec<String>,
    /// Output folder (default: a fresh runs/<case>-gradient-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (as simulate --force).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: Budget,
}

/// Central differences' step when `--step` is not given (deg or chords).
const FD_STEP: f64 = 1e-5;

impl Args {
    /// `--step` with a method other than `fd` is refused: the exact methods take no
    /// step, and a step given there would be ignored.
    pub fn check_together(&self) -> Result<(), String> {
        match self.step {
            Some(h) if self.method != "fd" => Err(format!(
                "--step {h} applies to --method fd only (--method {} is exact and takes no step)",
                self.method
            )),
            _ => Ok(()),
        }
    }
}

/// `--step`: a positive finite number (checked by the parser, so that a sweep's
/// `args` are checked before its points run).
fn positive_step(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(h) if h.is_finite() && h > 0.0 => Ok(h),
        _ => Err(format!("must be a positive number, got {s:?}")),
    }
}

/// `--step h` of central differences: refused where `x ± h` is a design the case
/// refuses (a twist past ±90°: the runs would difference designs no case may have) or
/// where `h` is lost in the rounding of a variable's value (the difference would be
/// of nothing, its gradient zero).
fn check_step(case: &flapwing::case::Case, vars: &[flapwing::core::sensitivity::DesignVariable], h: f64) -> Result<()> {
    use flapwing::core::sensitivity::Coefficient;
    let h_said = short(h);
    for v in vars {
        if h <= 1e-13 * v.value.abs().max(1.0) {
            bail!(
                "--step {h_said}: too small to difference {} (its value {}: a step below 1e-13 of it is lost in \
                 rounding)",
                v.name,
                v.value
            );
        }
        for x in [v.value + h, v.value - h] {
            let mut shifted = case.clone();
            let (amplitude, phase, knots) = flapwing::case::edit::schedule_fields(&mut shifted, v.mode);
            match v.coefficient {
                Coefficient::Amplitude => *amplitude = Some(x),
                Coefficient::Phase => *phase = Some(x),
                Coefficient::Knot(k) => {
                    if let Some(q) = knots.as_mut().and_then(|q| q.get_mut(k)) {
                        *q = x
                    }
                }
            }
            if let Err(e) = shifted.resolve() {
                let e = e.to_string();
                let reason = e.strip_prefix("case: ").unwrap_or(&e);
                bail!(
                    "--step {h_said}: {} ± {h_said} reaches {}, a design the case refuses: {reason}",
                    v.name,
                    short(x)
                );
            }
        }
    }
    Ok(())
}

/// [`check_step`] for the variables `only` names (all where empty) of `case`: a
/// sweep's points, before any of them runs.
pub fn check_step_of(case: &flapwing::case::Case, only: &[String], h: f64) -> Result<()> {
    let vars: Vec<_> =
        design_variables(&case.resolve()?).into_iter().filter(|v| only.is_empty() || only.contains(&v.name)).collect();
    check_step(case, &vars, h)
}

/// A number as typed (`100`, `0.001`), or with an exponent where that runs long
/// (`1e300`, `1e-300`).
fn short(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) { format!("{x:e}") } else { format!("{x}") }
}

/// Compute the gradients; write `gradient.json` (and with `--modal` the modal
/// sensitivities and their figures); print a one-line summary.
pub fn run(Args { case, set, method, step, modal, variables: only, out, force, budget }: Args) -> Result<()> {
    let (case, path) = open(&case, &set)?;
    let path = path.as_path();
    let params = case.resolve()?;
    let method = match method.as_str() {
        "direct" => Method::Direct,
        "adjoint" => Method::Adjoint,
        "dual" => Method::Dual,
        "fd" => Method::FiniteDifference { step: step.unwrap_or(FD_STEP) },
        other => bail!("--method: `{other}` is not one of direct, adjoint, dual, fd"),
    };
    let asked = method;
    let method = flapwing::core::sensitivity::method_run(&params, method);
    if asked != method {
        tell!(
            "note: {}: --method adjoint runs the direct method on the tree's sums (biot_savart.method = \"tree\"); \
             gradient.json says so",
            path.display()
        );
    }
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
        let bad = flapwing::case::cut(bad, 60);
        bail!("--variable {bad}: no such design variable in {}; it has: {}", path.display(), names.join(", "));
    }
    // Only the variables asked for are differentiated (in the case's order).
    let total = all.len();
    let vars: Vec<_> = all.into_iter().filter(|v| only.is_empty() || only.contains(&v.name)).collect();
    if let Method::FiniteDifference { step } = method {
        check_step(&case, &vars, step)?;
    }
    if method == Method::Adjoint {
        // The record beside the run, and the time of about 7 tangent directions (the
        // recorded run and its sweep take 7x a simulation at 12 x 20 / 80).
        let tape = flapwing::core::estimate::adjoint_bytes(flapwing::core::estimate::Size::of(&params));
        super::within_budget_with(path, &params, 7, tape, budget)?;
    } else {
        // The direct method: one run of every direction (of 32 at most, then more
        // runs). Dual numbers: a run a variable, as many at once as the threads;
        // central differences: two plain runs a variable and the centre run.
        let (n, at_once) = (vars.len(), rayon::current_num_threads());
        let (directions, runs) = match method {
            Method::Direct => (n, Runs::ONE),
            Method::Dual => (1, Runs { count: n, at_once }),
            _ => (0, Runs { count: 2 * n + 1, at_once }),
        };
        super::within_budget_runs(path, &params, directions, runs, 0.0, budget)?;
    }
    let run = RunDir::new(out.as_deref(), path, "-gradient", force)?;
    let started = Instant::now();
    let g = gradients_of(&params, method, vars).with_context(|| format!("{}: simulation failed", path.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    // The means judged as simulate judges them: η (and its gradient) only where it is
    // defined, a warning for what is physically impossible.
    let verdict = flapwing::core::sanity::judge(&g.means(), &params);
    let func = |f: &Function| serde_json::json!({ "value": f.value, "gradient": f.gradient });
    let ks: Vec<_> =
        g.ks.iter()
            .map(|(step, f)| serde_json::json!({ "step": step, "value": f.value, "gradient": f.gradient }))
            .collect();
    let json = serde_json::json!({
        "case": path.display().to_string(),
        "method": match method {
            Method::Direct => "direct".to_string(),
            Method::Adjoint => "adjoint".to_string(),
            Method::Dual => "dual".to_string(),
            Method::FiniteDifference { step } => format!("fd (central, step {})", short(step)),
        },
        "design_variables": g.variables.iter().map(|v| v.name.clone()).collect::<Vec<_>>(),
        "values": g.variables.iter().map(|v| v.value).collect::<Vec<_>>(),
        "functions": {
            "CL": func(&g.cl), "CT": func(&g.ct), "CP": func(&g.cp),
            "efficiency": verdict.efficiency.map(|_| func(&g.efficiency)), "KS": ks,
        },
        "no_efficiency": verdict.no_efficiency,
        "warnings": verdict.warnings,
        "seconds": seconds,
    });
    if modal {
        write_modal(&params, run.path()).with_context(|| format!("{}: modal sensitivity failed", path.display()))?;
    }
    run.write("gradient.json", serde_json::to_string_pretty(&json)?.as_bytes())?;
    let file = run.commit()?.join("gradient.json");
    for w in &verdict.warnings {
        tell!("warning: {}: {w}", path.display());
    }
    // As simulate says `eta n/a` where the efficiency is not defined (no thrust or no
    // power), so its derivative.
    let deta = match verdict.efficiency {
        Some(_) => format!("{:.4e}", g.efficiency.gradient[0]),
        None => "n/a".to_string(),
    };
    say!(
        "{}: {} of {} design variables, along {}: dCL {:.4e}, dCT {:.4e}, deta {deta} (per unit), {:.2} s -> {}",
        path.display(),
        g.variables.len(),
        total,
        g.variables[0].name,
        g.cl.gradient[0],
        g.ct.gradient[0],
        seconds,
        file.display()
    )?;
    Ok(())
}

/// `modal_sensitivity.csv` (Figs 10–11) and `step_sensitivity.csv` (Fig. 12).
fn write_modal(params: &Params<f64>, dir: &Path) -> Result<()> {
    let s = flapwing::core::sensitivity::modal_sensitivity(params)?;
    let spp = params.time.steps_per_period as f64;
    let from = params.time.average_from;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["step", "t_over_T", "cycle_t_over_T", "mode", "dCL", "dCT", "dCP", "defficiency"])?;
    for mode in Mode::ALL {
        for (&j, d) in s.steps.iter().zip(&s.d[mode.index()]) {
            let mut row =
                vec![j.to_string(), format!("{:.6}", j as f64 / spp), format!("{:.6}", (j as f64 - from as f64) / spp)];
            row.push(mode.name().to_string());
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
fn sensitivity_figures(params: &Params<f64>, s: &ModalSensitivity, dir: &Path) -> Result<()> {
    use flapwing::output::plot::{Panel, Series, figure};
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
