//! Morphing optimization (paper Sec. V): maximise the propulsive efficiency η subject
//! to mean C_L ≥ baseline C_L, mean C_T ≥ baseline C_T, KS_i ≤ 0 at every step of the
//! averaging window but its last (KS at the first and the last step coincide for
//! periodic morphing, and a duplicated active constraint troubles SLSQP), and the bounds
//! of Table 1. The baseline is the same wing and motion without morphing.
//!
//! The solver is NLopt's SLSQP (the closest to the paper's fmincon SQP), with a
//! non-zero constraint tolerance; variables are scaled by their bounds to [−1, 1]. Each
//! design point is simulated once with its gradients (the direct method, see
//! [`super::sensitivity`]), cached for the objective and the constraint callbacks.

use super::loads::Means;
use super::params::Params;
use super::schedule::Schedule;
use super::sensitivity::{DesignVariable, Gradients, Method, design_variables, gradients};
use super::solver::{Simulation, SolveError};
use std::cell::RefCell;

/// Why an optimization could not start.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// No mode is scheduled.
    #[error("no design variable: schedule at least one morphing mode")]
    NoVariables,
    /// The baseline or the start point cannot be simulated.
    #[error("the baseline or the start point cannot be simulated: {0}")]
    Solve(#[from] SolveError),
}

/// One evaluated design point.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Variables in case units.
    pub x: Vec<f64>,
    /// The functions and gradients there.
    pub g: Gradients,
    /// Largest constraint violation (lift and thrust as coefficients, KS in chords);
    /// 0 when feasible.
    pub violation: f64,
}

impl Evaluation {
    /// Efficiency.
    pub fn efficiency(&self) -> f64 {
        self.g.efficiency.0
    }
}

/// The problem: variables, bounds, baseline.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The case (its schedules give the start point).
    pub params: Params<f64>,
    /// The design variables.
    pub variables: Vec<DesignVariable>,
    /// Bounds in case units.
    pub lower: Vec<f64>,
    /// Bounds in case units.
    pub upper: Vec<f64>,
    /// The unmorphed wing's cycle means.
    pub baseline: Means<f64>,
}

/// Table 1 of the paper: twist1 ±45°, twist2 ±20°, bend1 ±0.7c, bend2 ±0.3c (on the
/// amplitude of a sinusoid, on every knot of a spline); phases within ±360°.
pub const TABLE1_BOUNDS: [f64; 4] = [45.0, 20.0, 0.7, 0.3];

impl Problem {
    /// Set up from a case: its scheduled coefficients are the variables.
    pub fn new(params: Params<f64>) -> Result<Self, OptimizeError> {
        let variables = design_variables(&params);
        if variables.is_empty() {
            return Err(OptimizeError::NoVariables);
        }
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        for v in &variables {
            let b = TABLE1_BOUNDS[v.mode];
            let is_phase = v.name.ends_with("phase_deg");
            let is_amplitude = v.name.contains(".amplitude_");
            lower.push(if is_phase {
                -360.0
            } else if is_amplitude {
                0.0
            } else {
                -b
            });
            upper.push(if is_phase { 360.0 } else { b });
        }
        let mut rigid = params.clone();
        for m in [
            &mut rigid.morphing.twist1,
            &mut rigid.morphing.twist2,
            &mut rigid.morphing.bend1,
            &mut rigid.morphing.bend2,
        ] {
            m.schedule = Schedule::None;
        }
        let baseline = Simulation::new(rigid).run()?;
        Ok(Self { params, variables, lower, upper, baseline })
    }

    /// The start point (the case's own values), clamped into the bounds.
    pub fn start(&self) -> Vec<f64> {
        self.variables.iter().enumerate().map(|(k, v)| v.value.clamp(self.lower[k], self.upper[k])).collect()
    }

    /// The case's parameters with the variables set to `x` (case units).
    pub fn params_at(&self, x: &[f64]) -> Params<f64> {
        let vars = &self.variables;
        self.params.map_morphing(|mode, index, &old| {
            vars.iter().position(|v| v.mode == mode && v.index == index).map_or(old, |k| x[k] * vars[k].scale)
        })
    }

    /// Simulate with gradients at `x`.
    pub fn evaluate(&self, x: &[f64]) -> Result<Evaluation, SolveError> {
        let g = gradients(&self.params_at(x), Method::Direct)?;
        let violation = self.constraints(&g).iter().fold(0.0f64, |m, c| m.max(c.0));
        Ok(Evaluation { x: x.to_vec(), g, violation })
    }

    /// Constraint values (≤ 0 feasible) and gradients (case units): lift, thrust, KS.
    fn constraints(&self, g: &Gradients) -> Vec<(f64, Vec<f64>)> {
        let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<f64>>();
        let mut c = vec![(self.baseline.cl - g.cl.0, neg(&g.cl.1)), (self.baseline.ct - g.ct.0, neg(&g.ct.1))];
        let last = g.ks.len().saturating_sub(1);
        c.extend(g.ks[..last].iter().map(|(_, v, d)| (*v, d.clone())));
        c
    }
}

/// How an optimization ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Every evaluation in order.
    pub history: Vec<Evaluation>,
    /// Index into `history` of the best feasible point (highest η with violation ≤ tol).
    pub best: Option<usize>,
    /// NLopt's verdict, in words.
    pub status: String,
}

impl Outcome {
    /// The design to report: the best feasible point, else the least-violating one
    /// (`None` only when nothing could be simulated).
    pub fn chosen(&self) -> Option<usize> {
        self.best.or_else(|| {
            (0..self.history.len()).min_by(|&a, &b| self.history[a].violation.total_cmp(&self.history[b].violation))
        })
    }
}

/// Constraint tolerance: SLSQP needs a non-zero one (with zero it returns the start).
pub const CONSTRAINT_TOLERANCE: f64 = 1e-6;

/// Run SLSQP from `x0` for at most `max_evals` evaluations; `on_eval` sees each one.
pub fn optimize(problem: &Problem, x0: &[f64], max_evals: u32, on_eval: &mut dyn FnMut(&Evaluation)) -> Outcome {
    optimize_until(problem, x0, max_evals, on_eval, &|| false)
}

/// [`optimize`], stopping early once `stop()` is true: every later evaluation fails at
/// once (NaN to SLSQP, which ends within its evaluation limit); the history so far
/// and its best feasible point are kept.
pub fn optimize_until(
    problem: &Problem,
    x0: &[f64],
    max_evals: u32,
    on_eval: &mut dyn FnMut(&Evaluation),
    stop: &dyn Fn() -> bool,
) -> Outcome {
    let n = problem.variables.len();
    let scale: Vec<f64> = (0..n).map(|k| problem.upper[k].abs().max(problem.lower[k].abs())).collect();
    let state = RefCell::new((Vec::<Evaluation>::new(), None::<usize>, on_eval));
    // Evaluate at the unscaled point, reusing the last evaluation for the same y.
    let eval_at = |y: &[f64]| -> Option<usize> {
        let mut st = state.borrow_mut();
        let x: Vec<f64> = y.iter().zip(&scale).map(|(a, s)| a * s).collect();
        if let Some(i) = st.0.iter().rposition(|e| e.x == x) {
            return Some(i);
        }
        if stop() {
            return None;
        }
        let e = problem.evaluate(&x).ok()?;
        (st.2)(&e);
        st.0.push(e);
        let i = st.0.len() - 1;
        let feasible = st.0[i].violation <= CONSTRAINT_TOLERANCE;
        if feasible && st.1.is_none_or(|b| st.0[b].efficiency() < st.0[i].efficiency()) {
            st.1 = Some(i);
        }
        Some(i)
    };
    let objective = |y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
        let Some(i) = eval_at(y) else { return f64::NAN };
        let st = state.borrow();
        let e = &st.0[i];
        if let Some(g) = grad {
            for k in 0..n {
                g[k] = -e.g.efficiency.1[k] * scale[k];
            }
        }
        -e.efficiency()
    };
    let mut opt = nlopt::Nlopt::new(nlopt::Algorithm::Slsqp, n, objective, nlopt::Target::Minimize, ());
    let lower: Vec<f64> = (0..n).map(|k| problem.lower[k] / scale[k]).collect();
    let upper: Vec<f64> = (0..n).map(|k| problem.upper[k] / scale[k]).collect();
    let _ = opt.set_lower_bounds(&lower);
    let _ = opt.set_upper_bounds(&upper);
    let _ = opt.set_maxeval(max_evals);
    let _ = opt.set_xtol_rel(1e-4);
    let _ = opt.set_ftol_rel(1e-7);
    let m = 2 + problem.params.time.steps - problem.params.time.average_from;
    let constraint = |result: &mut [f64], y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
        let Some(i) = eval_at(y) else {
            result.iter_mut().for_each(|r| *r = f64::NAN);
            return;
        };
        let st = state.borrow();
        let c = problem.constraints(&st.0[i].g);
        for (r, (v, _)) in result.iter_mut().zip(&c) {
            *r = *v;
        }
        if let Some(g) = grad {
            for (row, (_, d)) in c.iter().enumerate() {
                for k in 0..n {
                    g[row * n + k] = d[k] * scale[k];
                }
            }
        }
    };
    let _ = opt.add_inequality_mconstraint(m, constraint, (), &vec![CONSTRAINT_TOLERANCE; m]);
    let mut y: Vec<f64> = (0..n).map(|k| x0[k] / scale[k]).collect();
    let status = match opt.optimize(&mut y) {
        _ if stop() => "stopped by the user".to_string(),
        Ok((s, _)) => format!("{s:?}"),
        Err((f, _)) => format!("stopped: {f:?}"),
    };
    drop(opt);
    let (history, best, _) = state.into_inner();
    Outcome { history, best, status }
}
