//! Morphing optimization (paper Sec. V): maximise the propulsive efficiency η subject
//! to mean C_L ≥ baseline C_L, mean C_T ≥ baseline C_T, KS_i ≤ 0 at every step of the
//! averaging window (but its last when the window is a whole number of periods: KS at
//! its first and last step then coincide, the morphing being periodic, and a duplicated
//! active constraint troubles SLSQP), and the bounds of Table 1. The baseline is the
//! same wing and motion without morphing.
//!
//! The solver is SLSQP (the closest to the paper's fmincon SQP): the `slsqp` crate,
//! a pure-Rust translation of NLopt's SLSQP, with NLopt's convergence test applied
//! here with a non-zero constraint tolerance (the crate's is fixed at zero, and a
//! test at strictly feasible points alone never fires on an active constraint; see
//! `Convergence`); variables are scaled by their bounds to [−1, 1].
//! SLSQP asks for gradients at the start and at the first trial point of each
//! line search (the full step); after a backtrack the shorter trial points come
//! without, so they get a plain simulation, and the one accepted gets its gradients
//! then (the direct method, see [`super::sensitivity`]). Each evaluation is cached for
//! the objective and the constraint callbacks.

use super::loads::Means;
use super::params::Params;
use super::schedule::Schedule;
use super::sensitivity::{DesignVariable, Gradients, Method, design_variables, gradients, values};
use super::solver::{Simulation, SolveError};
use std::cell::RefCell;

/// Why an optimization could not start.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// No mode is scheduled.
    #[error("no design variable: schedule at least one morphing mode")]
    NoVariables,
    /// `optimize.variables` names something the case's schedules do not have.
    #[error("optimize.variables: `{name}` is not a design variable of this case; it has: {have}")]
    UnknownVariable {
        /// The name asked for.
        name: String,
        /// The ones there are, comma-separated.
        have: String,
    },
    /// Only one of a sinusoid's amplitude and phase is free under `sin_cos`.
    #[error(
        "optimize.variables: {mode}'s amplitude and phase are one pair under sinusoids = \"sin_cos\"; \
         free both or neither (or use sinusoids = \"amplitude_phase\")"
    )]
    HalfPair {
        /// The mode.
        mode: String,
    },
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
    /// Largest constraint violation (lift and thrust relative to their limits, KS
    /// as the constraint function); 0 when feasible.
    pub violation: f64,
    /// Whether `g` holds gradients (a line-search trial point has values only, and
    /// empty gradient vectors).
    pub gradient: bool,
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
    /// The optimizer's variables (case units): the free design variables, a free
    /// sinusoid as `mode.sin_*` and `mode.cos_*` under [`Settings::sin_cos`].
    pub variables: Vec<DesignVariable>,
    /// Bounds in case units.
    pub lower: Vec<f64>,
    /// Bounds in case units.
    pub upper: Vec<f64>,
    /// The unmorphed wing's cycle means.
    pub baseline: Means<f64>,
    /// What is optimized, within which bounds and constraints.
    pub settings: Settings,
    /// Every design variable of the case's schedules (the free ones and the fixed).
    pub design: Vec<DesignVariable>,
    /// How each optimizer variable sets the design variables.
    slots: Vec<Slot>,
}

/// How one optimizer variable maps onto the design variables (indices into
/// `Problem::design`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    /// The design variable itself.
    Plain(usize),
    /// `a` (`sin: true`) or `b` of `A sin(ωt + φ) = a sin ωt + b cos ωt`:
    /// `A = √(a² + b²)`, `φ = atan2(b, a)`.
    Harmonic { amplitude: usize, phase: usize, sin: bool },
}

/// Table 1 of the paper: twist1 ±45°, twist2 ±20°, bend1 ±0.7c, bend2 ±0.3c (on the
/// amplitude of a sinusoid, on every knot of a spline); phases within ±360°.
pub const TABLE1_BOUNDS: [f64; 4] = [45.0, 20.0, 0.7, 0.3];

/// The optimization section of a case (`[optimize]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Free variables by name (`None`: every scheduled coefficient).
    pub free: Option<Vec<String>>,
    /// Bounds on amplitudes and knots per mode (deg, deg, chords, chords).
    pub bounds: [f64; 4],
    /// Mean C_L at least this (`None`: the baseline's), if constrained at all.
    pub lift: Option<Option<f64>>,
    /// Mean C_T at least this (`None`: the baseline's), if constrained at all.
    pub thrust: Option<Option<f64>>,
    /// KS_i ≤ 0 over the averaging window (Eq 34).
    pub deflection: bool,
    /// Optimize a sinusoid as `a sin ωt + b cos ωt` with `a² + b² ≤ bound²` instead
    /// of amplitude and phase (the phase of a small amplitude is ill-conditioned, and
    /// its derivative vanishes at zero amplitude).
    pub sin_cos: bool,
}

impl Default for Settings {
    /// The paper's problem: every coefficient free, Table 1, lift and thrust at least
    /// the baseline's, the deflection constraint; sinusoids as sine and cosine parts.
    fn default() -> Self {
        Self {
            free: None,
            bounds: TABLE1_BOUNDS,
            lift: Some(None),
            thrust: Some(None),
            deflection: true,
            sin_cos: true,
        }
    }
}

impl Problem {
    /// Set up from a case with the paper's problem ([`Settings::default`]).
    pub fn new(params: Params<f64>) -> Result<Self, OptimizeError> {
        Self::with_settings(params, Settings::default())
    }

    /// Set up from a case and its optimization section.
    pub fn with_settings(params: Params<f64>, settings: Settings) -> Result<Self, OptimizeError> {
        let design = design_variables(&params);
        if design.is_empty() {
            return Err(OptimizeError::NoVariables);
        }
        if let Some(free) = &settings.free {
            if let Some(bad) = free.iter().find(|n| !design.iter().any(|v| &v.name == *n)) {
                let have = design.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", ");
                return Err(OptimizeError::UnknownVariable { name: bad.clone(), have });
            }
            if free.is_empty() {
                return Err(OptimizeError::NoVariables);
            }
        }
        let is_free = |v: &DesignVariable| settings.free.as_ref().is_none_or(|f| f.contains(&v.name));
        let (mut variables, mut slots, mut lower, mut upper) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (j, v) in design.iter().enumerate() {
            if !is_free(v) {
                continue;
            }
            let b = settings.bounds[v.mode];
            let is_phase = v.name.ends_with("phase_deg");
            let is_amplitude = v.name.contains(".amplitude_");
            if settings.sin_cos && (is_phase || is_amplitude) {
                // The pair is handled at its amplitude (which comes first).
                let phase = j + 1;
                if is_phase {
                    // Free with its amplitude (handled there), or half a pair.
                    if !is_free(&design[j - 1]) {
                        return Err(OptimizeError::HalfPair {
                            mode: v.name.split('.').next().unwrap_or("").to_string(),
                        });
                    }
                    continue;
                }
                if !is_free(&design[phase]) {
                    return Err(OptimizeError::HalfPair { mode: v.name.split('.').next().unwrap_or("").to_string() });
                }
                let (base, unit) = v.name.split_once(".amplitude_").unwrap_or((&v.name, "deg"));
                let (amp, ph) = (v.value, design[phase].value.to_radians());
                for (sin, part, value) in [(true, "sin", amp * ph.cos()), (false, "cos", amp * ph.sin())] {
                    variables.push(DesignVariable { name: format!("{base}.{part}_{unit}"), value, ..v.clone() });
                    slots.push(Slot::Harmonic { amplitude: j, phase, sin });
                    lower.push(-b);
                    upper.push(b);
                }
                continue;
            }
            variables.push(v.clone());
            slots.push(Slot::Plain(j));
            lower.push(if is_phase {
                -360.0
            } else if is_amplitude {
                0.0
            } else {
                -b
            });
            upper.push(if is_phase { 360.0 } else { b });
        }
        if variables.is_empty() {
            return Err(OptimizeError::NoVariables);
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
        Ok(Self { params, variables, lower, upper, baseline, settings, design, slots })
    }

    /// The bound on design variable `j` (a sinusoid's amplitude, a knot): its mode's.
    fn bound_of(&self, j: usize) -> f64 {
        self.settings.bounds[self.design[j].mode]
    }

    /// The start point (the case's own values), clamped into the bounds (see
    /// [`Problem::out_of_bounds`] for what was clamped).
    pub fn start(&self) -> Vec<f64> {
        self.clamp(&self.variables.iter().map(|v| v.value).collect::<Vec<_>>())
    }

    /// `x` moved into the bounds: each variable into its own, a sinusoid's sine and
    /// cosine parts scaled back onto their amplitude bound (the phase kept).
    pub fn clamp(&self, x: &[f64]) -> Vec<f64> {
        let mut y: Vec<f64> = x.iter().enumerate().map(|(k, v)| v.clamp(self.lower[k], self.upper[k])).collect();
        for (k, slot) in self.slots.iter().enumerate() {
            if let Slot::Harmonic { amplitude, sin: true, .. } = *slot {
                let (a, bound) = (x[k].hypot(x[k + 1]), self.bound_of(amplitude));
                if a > bound {
                    y[k] = x[k] * bound / a;
                    y[k + 1] = x[k + 1] * bound / a;
                }
            }
        }
        y
    }

    /// The free design variables whose values in `x` (the optimizer's variables,
    /// before clamping) lie outside their bounds, in the case's terms: a plain
    /// variable beyond its bounds, a sinusoid's amplitude above its bound. One line
    /// each, naming the variable, its value and its bounds.
    pub fn out_of_bounds(&self, x: &[f64]) -> Vec<String> {
        let mut out = Vec::new();
        for (k, slot) in self.slots.iter().enumerate() {
            match *slot {
                Slot::Plain(_) if x[k] < self.lower[k] || x[k] > self.upper[k] => out.push(format!(
                    "{} = {} is outside its bounds [{}, {}]",
                    self.variables[k].name,
                    shown(x[k]),
                    self.lower[k],
                    self.upper[k]
                )),
                Slot::Harmonic { amplitude, sin: true, .. } => {
                    // The amplitude comes back from its sine and cosine parts: 1e-12
                    // relative absorbs that roundoff (40° at 60° gives 40.000000000000004).
                    let (a, bound) = (x[k].hypot(x[k + 1]), self.bound_of(amplitude));
                    if a > bound * (1.0 + 1e-12) {
                        out.push(format!("{} = {} is above its bound {bound}", self.design[amplitude].name, shown(a)));
                    }
                }
                _ => {}
            }
        }
        out
    }

    /// The steps whose KS_i is constrained (empty without the deflection
    /// constraint): the averaging window, but its last step when the window spans a
    /// whole number of periods (KS there repeats the first step's).
    pub fn deflection_steps(&self) -> Vec<usize> {
        if !self.settings.deflection {
            return Vec::new();
        }
        let t = &self.params.time;
        let whole = t.steps_per_period > 0 && (t.steps - t.average_from).is_multiple_of(t.steps_per_period);
        (t.average_from..if whole { t.steps } else { t.steps + 1 }).collect()
    }

    /// Every design variable's value (case units) at the optimizer's point `x`: the
    /// fixed ones at the case's values, a `sin_cos` pair turned back into amplitude
    /// and phase. Below 1e-6 of its bound a sinusoid's amplitude is held there: at
    /// zero amplitude the phase is undefined and the chain rule of [`Problem::evaluate`]
    /// divides by the amplitude (the values differ by 1e-6 of the bound).
    pub fn design_at(&self, x: &[f64]) -> Vec<f64> {
        let mut d: Vec<f64> = self.design.iter().map(|v| v.value).collect();
        for (k, slot) in self.slots.iter().enumerate() {
            match *slot {
                Slot::Plain(j) => d[j] = x[k],
                Slot::Harmonic { amplitude, phase, sin: true } => {
                    let (a, b) = (x[k], x[k + 1]);
                    let floor = 1e-6 * self.bound_of(amplitude);
                    d[amplitude] = a.hypot(b).max(floor);
                    d[phase] = if a == 0.0 && b == 0.0 { self.design[phase].value } else { b.atan2(a).to_degrees() };
                }
                Slot::Harmonic { sin: false, .. } => {}
            }
        }
        d
    }

    /// The case's parameters with the variables set to `x` (case units).
    pub fn params_at(&self, x: &[f64]) -> Params<f64> {
        let d = self.design_at(x);
        let vars = &self.design;
        self.params.map_morphing(|mode, index, &old| {
            vars.iter().position(|v| v.mode == mode && v.index == index).map_or(old, |k| d[k] * vars[k].scale)
        })
    }

    /// [`Problem::evaluate`] with `gradient`, else [`Problem::evaluate_value`]: what
    /// [`optimize_until`] asks of each point.
    pub fn evaluate_as(&self, x: &[f64], gradient: bool) -> Result<Evaluation, SolveError> {
        if gradient { self.evaluate(x) } else { self.evaluate_value(x) }
    }

    /// Simulate at `x` without gradients (one plain simulation).
    pub fn evaluate_value(&self, x: &[f64]) -> Result<Evaluation, SolveError> {
        let g = Gradients { variables: self.variables.clone(), ..values(&self.params_at(x))? };
        let violation = self.constraints(x, &g).iter().fold(0.0f64, |m, c| m.max(c.0));
        Ok(Evaluation { x: x.to_vec(), g, violation, gradient: false })
    }

    /// Simulate with gradients at `x` (gradients with respect to the optimizer's
    /// variables: the design gradients through the chain rule of `a`, `b` → `A`, `φ`).
    pub fn evaluate(&self, x: &[f64]) -> Result<Evaluation, SolveError> {
        let d = self.design_at(x);
        let g = gradients(&self.params_at(x), Method::Direct)?;
        let chain = |grad: &[f64]| -> Vec<f64> {
            self.slots
                .iter()
                .map(|slot| match *slot {
                    Slot::Plain(j) => grad[j],
                    Slot::Harmonic { amplitude, phase, sin } => {
                        let (amp, ph) = (d[amplitude], d[phase].to_radians());
                        let (s, c) = ph.sin_cos();
                        // ∂A/∂a = cos φ, ∂A/∂b = sin φ; ∂φ/∂a = −sin φ / A, ∂φ/∂b = cos φ / A (rad).
                        let (da, dp) = if sin { (c, -s / amp) } else { (s, c / amp) };
                        grad[amplitude] * da + grad[phase] * dp.to_degrees()
                    }
                })
                .collect()
        };
        let g = Gradients {
            variables: self.variables.clone(),
            cl: (g.cl.0, chain(&g.cl.1)),
            ct: (g.ct.0, chain(&g.ct.1)),
            cp: (g.cp.0, chain(&g.cp.1)),
            efficiency: (g.efficiency.0, chain(&g.efficiency.1)),
            ks: g.ks.iter().map(|(i, v, d)| (*i, *v, chain(d))).collect(),
        };
        let violation = self.constraints(x, &g).iter().fold(0.0f64, |m, c| m.max(c.0));
        Ok(Evaluation { x: x.to_vec(), g, violation, gradient: true })
    }

    /// How many constraints [`Problem::constraints`] returns.
    fn constraint_count(&self) -> usize {
        let harmonic = self.slots.iter().filter(|s| matches!(s, Slot::Harmonic { sin: true, .. })).count();
        usize::from(self.settings.lift.is_some())
            + usize::from(self.settings.thrust.is_some())
            + self.deflection_steps().len()
            + harmonic
    }

    /// Constraint values (≤ 0 feasible) and gradients (case units): lift and thrust
    /// relative to their limits, `(limit − C)/|limit|` (`|baseline|` for a limit of
    /// zero), KS, and for each `sin_cos`
    /// pair `(a² + b²)/bound² − 1` (the amplitude bound). Dimensionless and of order
    /// one, as the objective: SLSQP starts its Hessian at the identity and applies one
    /// tolerance to every constraint.
    fn constraints(&self, x: &[f64], g: &Gradients) -> Vec<(f64, Vec<f64>)> {
        // (limit − value)/|limit|: the gradient −d/|limit|.
        let below = |min: f64, base: f64, (value, d): &(f64, Vec<f64>)| {
            let r = magnitude(min, base);
            ((min - value) / r, d.iter().map(|x| -x / r).collect::<Vec<f64>>())
        };
        let mut c = Vec::new();
        if let Some(min) = self.settings.lift {
            c.push(below(min.unwrap_or(self.baseline.cl), self.baseline.cl, &g.cl));
        }
        if let Some(min) = self.settings.thrust {
            c.push(below(min.unwrap_or(self.baseline.ct), self.baseline.ct, &g.ct));
        }
        let steps = self.deflection_steps();
        c.extend(g.ks.iter().filter(|(i, _, _)| steps.contains(i)).map(|(_, v, d)| (*v, d.clone())));
        for (k, slot) in self.slots.iter().enumerate() {
            if let Slot::Harmonic { amplitude, sin: true, .. } = *slot {
                let b2 = self.bound_of(amplitude).powi(2);
                let mut d = vec![0.0; if g.cl.1.is_empty() { 0 } else { x.len() }];
                if !d.is_empty() {
                    d[k] = 2.0 * x[k] / b2;
                    d[k + 1] = 2.0 * x[k + 1] / b2;
                }
                c.push(((x[k] * x[k] + x[k + 1] * x[k + 1]) / b2 - 1.0, d));
            }
        }
        c
    }
}

/// A value for a message: nine decimals at most, trailing zeros dropped (an amplitude
/// rebuilt from its sine and cosine parts reads 40, not 39.99999999999999).
fn shown(v: f64) -> String {
    let s = format!("{v:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The size a limit or an objective is measured against: `|v|`, else `|fallback|`
/// (a limit of zero), else 1.
fn magnitude(v: f64, fallback: f64) -> f64 {
    [v, fallback, 1.0].into_iter().map(f64::abs).find(|m| m.is_finite() && *m > 1e-12).unwrap_or(1.0)
}

/// How an optimization ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Every evaluated design point in order (a trial point that became an iterate is
    /// one entry, its values from the gradient run).
    pub history: Vec<Evaluation>,
    /// SLSQP iterations: the accepted steps, counted from the order of the
    /// evaluations (see `Steps`).
    pub iterations: usize,
    /// Plain simulations (trial points after a backtrack, without gradients).
    pub simulations: usize,
    /// Gradient runs (the start, each line search's full step, each accepted
    /// shorter step).
    pub gradients: usize,
    /// Index into `history` of the best feasible point (highest η with violation ≤ tol).
    pub best: Option<usize>,
    /// SLSQP's verdict, in NLopt's words (`FtolReached`, `MaxEvalReached`,
    /// `stopped: RoundoffLimited`, …).
    pub status: String,
    /// Evaluations that could not be simulated (NaN to SLSQP, which steps back from
    /// such points), in order: the optimizer's point (case units) and why. Not in
    /// `history`, unless the point's plain simulation ran and its gradient run failed.
    pub failures: Vec<(Vec<f64>, String)>,
}

impl Outcome {
    /// Whether it stopped at the evaluation limit.
    pub fn at_evaluation_limit(&self) -> bool {
        self.status == "MaxEvalReached"
    }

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

/// Run SLSQP from `x0` for at most `max_evals` evaluations (0 counts as 1: the start);
/// `on_eval` sees each one.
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
    optimize_with(problem, x0, max_evals, on_eval, stop, &|x, gradient| problem.evaluate_as(x, gradient))
}

/// How [`optimize_with`] evaluates a point (case units): with gradients (`true`) or
/// values only.
pub type Evaluator<'a> = dyn Fn(&[f64], bool) -> Result<Evaluation, SolveError> + 'a;

/// [`optimize_until`] with the evaluations made by `evaluate` instead of
/// [`Problem::evaluate`] and [`Problem::evaluate_value`]: to wrap them (a cache, a
/// log, a region of the design space where the simulation is known to fail). A failed
/// evaluation is NaN to SLSQP and is kept in [`Outcome::failures`].
pub fn optimize_with(
    problem: &Problem,
    x0: &[f64],
    max_evals: u32,
    on_eval: &mut dyn FnMut(&Evaluation),
    stop: &dyn Fn() -> bool,
    evaluate: &Evaluator,
) -> Outcome {
    let n = problem.variables.len();
    let scale: Vec<f64> = (0..n).map(|k| problem.upper[k].abs().max(problem.lower[k].abs())).collect();
    let bounds: Vec<(f64, f64)> = (0..n).map(|k| (problem.lower[k] / scale[k], problem.upper[k] / scale[k])).collect();
    let y0: Vec<f64> = (0..n.min(x0.len())).map(|k| x0[k] / scale[k]).collect();
    if let Err(why) = check_setup(&bounds, &y0) {
        return Outcome::unstarted(format!("stopped: InvalidArgs ({why})"));
    }
    // −η/|η_baseline|: of order one, as the scaled variables and constraints are
    // (with −η alone, k = 0.1's η ≈ 0.2 made the identity start of SLSQP's Hessian
    // too stiff: Table 2 row 5 took 30 iterations against 19).
    let per = 1.0 / magnitude(problem.baseline.efficiency, 1.0);
    let state = RefCell::new(State {
        history: Vec::new(),
        best: None,
        on_eval,
        simulations: 0,
        gradients: 0,
        steps: Steps::default(),
        failures: Vec::new(),
        last_full_step: None,
        test: Convergence::new(per),
        constraints: None,
    });
    // Evaluate at the unscaled point, reusing an evaluation of the same point (and
    // adding the gradients to a trial point's values when they are asked for).
    let eval_at = |y: &[f64], want_gradient: bool| -> Option<usize> {
        let mut guard = state.borrow_mut();
        let st = &mut *guard;
        let x: Vec<f64> = y.iter().zip(&scale).map(|(a, s)| a * s).collect();
        let known = st.history.iter().rposition(|e| e.x == x);
        if let Some(i) = known
            && (st.history[i].gradient || !want_gradient)
        {
            return Some(i);
        }
        if st.test.ended.is_some() || stop() {
            return None;
        }
        match (want_gradient, known) {
            (true, None) => {
                // A line search's full step: the previous full step, if pending, was
                // accepted, and NLopt's convergence test runs on it before SLSQP asks
                // for the next one.
                if st.steps.pending
                    && let Some(p) = st.last_full_step
                    && st.test.accept(&st.history[p], &scale)
                {
                    st.steps.end_before_next_step();
                    return None;
                }
                st.steps.full_step();
            }
            (true, Some(_)) => st.steps.shorter_step_accepted(),
            (false, _) => st.steps.backtracked(),
        }
        let result = evaluate(&x, want_gradient);
        if want_gradient {
            st.gradients += 1;
        } else {
            st.simulations += 1;
        }
        let e = match result {
            Ok(e) => e,
            Err(why) => {
                st.failures.push((x, why.to_string()));
                return None;
            }
        };
        let i = match known {
            Some(i) => {
                st.history[i] = e;
                i
            }
            None => {
                (st.on_eval)(&e);
                st.history.push(e);
                st.history.len() - 1
            }
        };
        if want_gradient && known.is_none() {
            st.last_full_step = Some(i);
        }
        if known.is_some() {
            // An accepted shorter step: NLopt's test runs once its gradients are in.
            st.test.accept(&st.history[i], &scale);
        }
        // The best feasible point (rescanned: a replaced entry's values can move by
        // roundoff, the gradient run's arithmetic differing from the plain run's).
        st.best = (0..st.history.len())
            .filter(|&k| st.history[k].violation <= CONSTRAINT_TOLERANCE && st.history[k].efficiency().is_finite())
            .max_by(|&a, &b| st.history[a].efficiency().total_cmp(&st.history[b].efficiency()));
        Some(i)
    };
    let objective = |y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
        let Some(i) = eval_at(y, grad.is_some()) else { return f64::NAN };
        let st = state.borrow();
        let e = &st.history[i];
        if let Some(g) = grad {
            for k in 0..n {
                g[k] = -e.g.efficiency.1[k] * scale[k] * per;
            }
        }
        -e.efficiency() * per
    };
    // One callback per constraint (the crate's form); the point's constraint values
    // and gradients are computed once and shared by them.
    let constraint = |row: usize, y: &[f64], grad: Option<&mut [f64]>| -> f64 {
        let Some(i) = eval_at(y, grad.is_some()) else { return f64::NAN };
        let mut guard = state.borrow_mut();
        let st = &mut *guard;
        let with_gradient = st.history[i].gradient;
        if !matches!(&st.constraints, Some((k, g, _)) if *k == i && *g == with_gradient) {
            let e = &st.history[i];
            st.constraints = Some((i, with_gradient, problem.constraints(&e.x, &e.g)));
        }
        let Some((_, _, c)) = &st.constraints else { return f64::NAN };
        let (value, d) = &c[row];
        if let Some(g) = grad {
            for k in 0..n {
                g[k] = d[k] * scale[k];
            }
        }
        *value
    };
    let m = problem.constraint_count();
    let rows: Vec<_> =
        (0..m).map(|row| move |y: &[f64], g: Option<&mut [f64]>, _: &mut ()| constraint(row, y, g)).collect();
    let cons: Vec<&dyn slsqp::Func<()>> = rows.iter().map(|c| c as &dyn slsqp::Func<()>).collect();
    // The crate's own tests run only at strictly feasible points (its constraint
    // tolerance is 0) and its relative x test never fires (its x weights are 0);
    // `Convergence` runs NLopt's tests with the tolerance. Passing ftol here too keeps
    // NLopt's behaviour at a roundoff-limited end.
    let tolerances = slsqp::StopTols { ftol_rel: FTOL_REL, xtol_rel: XTOL_REL, ..slsqp::StopTols::default() };
    // NLopt reads a limit of 0 as none; at least the start is evaluated.
    let limit = max_evals.max(1) as usize;
    let result = slsqp::minimize(objective, &y0, &bounds, &cons, (), limit, Some(tolerances));
    let st = state.into_inner();
    // NLopt checks ftol and xtol only on completing a line search.
    let (converged, status) = match (&st.test.ended, &result) {
        _ if stop() => (false, "stopped by the user".to_string()),
        (Some(why), _) => (true, why.to_string()),
        (None, Ok((s, _, _))) => {
            use slsqp::SuccessStatus::{FtolReached, Success, XtolReached};
            (matches!(s, Success | FtolReached | XtolReached), format!("{s:?}"))
        }
        (None, Err((f, _, _))) => (false, format!("stopped: {f:?}")),
    };
    Outcome {
        iterations: st.steps.finish(converged),
        simulations: st.simulations,
        gradients: st.gradients,
        history: st.history,
        best: st.best,
        status,
        failures: st.failures,
    }
}

/// SLSQP's relative tolerance on the objective between accepted steps.
const FTOL_REL: f64 = 1e-7;
/// SLSQP's relative tolerance on the (scaled) variables between accepted steps.
const XTOL_REL: f64 = 1e-4;

/// Why the bounds or the start cannot be handed to SLSQP (the crate panics on
/// mismatched lengths): every bound finite and ordered, the start within them.
fn check_setup(bounds: &[(f64, f64)], y0: &[f64]) -> Result<(), String> {
    if y0.len() != bounds.len() {
        return Err(format!("{} start values for {} variables", y0.len(), bounds.len()));
    }
    for (k, (&(lo, hi), &y)) in bounds.iter().zip(y0).enumerate() {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(format!("variable {k}: bounds [{lo}, {hi}] (scaled)"));
        }
        if !(lo..=hi).contains(&y) {
            return Err(format!("variable {k}: start {y} outside [{lo}, {hi}] (scaled)"));
        }
    }
    Ok(())
}

impl Outcome {
    /// An optimization that evaluated nothing, ended for `status`.
    fn unstarted(status: String) -> Self {
        Self {
            history: Vec::new(),
            iterations: 0,
            simulations: 0,
            gradients: 0,
            best: None,
            status,
            failures: Vec::new(),
        }
    }
}

/// NLopt's convergence test (`nlopt_slsqp` in `slsqp.c`, NLopt 2.9–2.10) with the
/// constraint tolerance: at each accepted step that is feasible within
/// [`CONSTRAINT_TOLERANCE`] and follows another accepted step, converged when the
/// objective moved by less than [`FTOL_REL`] relative (`|Δf| < ftol (|f| + |f_prev|)/2`,
/// or no change), else when the scaled variables moved by less than [`XTOL_REL`] of
/// their size in the L1 norm. Once converged, SLSQP is answered no more points.
#[derive(Debug)]
struct Convergence {
    /// The objective's factor (1/|η_baseline|).
    per: f64,
    /// The last accepted step: objective and scaled variables.
    previous: Option<(f64, Vec<f64>)>,
    /// Why it ended (NLopt's names), once it has.
    ended: Option<&'static str>,
}

impl Convergence {
    fn new(per: f64) -> Self {
        Self { per, previous: None, ended: None }
    }

    /// Take `e` as an accepted step; whether that ends the optimization.
    fn accept(&mut self, e: &Evaluation, scale: &[f64]) -> bool {
        let f = -e.efficiency() * self.per;
        let y: Vec<f64> = e.x.iter().zip(scale).map(|(x, s)| x / s).collect();
        if let Some((f_prev, y_prev)) = &self.previous
            && f_prev.is_finite()
            && e.violation <= CONSTRAINT_TOLERANCE
        {
            let df = (f - f_prev).abs();
            let dy: f64 = y.iter().zip(y_prev).map(|(a, b)| (a - b).abs()).sum();
            let size: f64 = y.iter().map(|a| a.abs()).sum();
            if df < FTOL_REL * (f.abs() + f_prev.abs()) * 0.5 || f == *f_prev {
                self.ended = Some("FtolReached");
            } else if dy < XTOL_REL * size {
                self.ended = Some("XtolReached");
            }
        }
        self.previous = Some((f, y));
        self.ended.is_some()
    }
}

/// What the callbacks of [`optimize_until`] share.
struct State<'a> {
    history: Vec<Evaluation>,
    best: Option<usize>,
    on_eval: &'a mut dyn FnMut(&Evaluation),
    /// Plain simulations (trial points).
    simulations: usize,
    /// Gradient runs.
    gradients: usize,
    /// SLSQP's accepted steps.
    steps: Steps,
    /// Points that could not be simulated, and why.
    failures: Vec<(Vec<f64>, String)>,
    /// The last line search's full step (index into `history`).
    last_full_step: Option<usize>,
    /// NLopt's convergence test with the constraint tolerance.
    test: Convergence,
    /// The constraints of one history entry (and whether with gradients), shared by
    /// the per-constraint callbacks.
    constraints: Option<(usize, bool, Constraints)>,
}

/// Constraint values and their gradients, as [`Problem::constraints`] gives them.
type Constraints = Vec<(f64, Vec<f64>)>;

/// SLSQP's accepted steps, counted from the order of the evaluations its driver asks
/// for (NLopt's `slsqp.c`, 2.9 and the 2.10.1 that the `slsqp` crate translates; the
/// test `the_crate_asks_as_steps_assumes` checks the crate against it): the start and
/// the first trial point of each line search (the full step) with gradients; if the
/// full step is accepted, the next request is the next line search's full step; if
/// not, shorter trial points follow without gradients, and the accepted one is asked
/// for again with gradients.
#[derive(Debug, Default)]
struct Steps {
    accepted: usize,
    /// A full step was evaluated last (accepted if the next request is a full step).
    pending: bool,
    started: bool,
}

impl Steps {
    /// Gradients at a new point: the start, or a line search's full step.
    fn full_step(&mut self) {
        self.accepted += usize::from(self.pending);
        self.pending = self.started;
        self.started = true;
    }
    /// A trial point without gradients: the last full step was rejected.
    fn backtracked(&mut self) {
        self.pending = false;
    }
    /// Gradients asked for at a trial point: it is the accepted step.
    fn shorter_step_accepted(&mut self) {
        self.accepted += 1;
        self.pending = false;
    }
    /// The pending full step was accepted and ended the run (converged) before the
    /// next full step was evaluated.
    fn end_before_next_step(&mut self) {
        self.accepted += usize::from(self.pending);
        self.pending = false;
    }
    /// The count, the last full step included if the run converged (NLopt tests ftol
    /// and xtol only after accepting a step; at the evaluation limit it is unknown).
    fn finish(&self, converged: bool) -> usize {
        self.accepted + usize::from(self.pending && converged)
    }
}

#[cfg(test)]
mod tests {
    use super::Steps;
    use std::cell::RefCell;

    /// The `slsqp` crate's requests follow the order `Steps` counts from, on a
    /// constrained Rosenbrock problem from several starts: the first is the start
    /// with gradients; a plain (trial) request at a new point follows a full step or
    /// another trial (one at a known point is a cache hit); a gradient request at a
    /// point asked for before is the trial just evaluated (the accepted shorter step).
    /// The starts between them backtrack and accept shorter steps, so every rule is
    /// exercised; most converge (one ends by roundoff, as NLopt's code can).
    #[test]
    fn the_crate_asks_as_steps_assumes() {
        let (mut backtracks, mut shorter, mut converged, mut repeats) = (0, 0, 0, 0);
        for start in [[-1.2, 1.0], [-0.5, -0.5], [0.9, -0.9], [0.0, 1.2], [-1.0, -1.0]] {
            let log = RefCell::new(Vec::<(Vec<f64>, bool)>::new());
            let rosenbrock = |x: &[f64], g: Option<&mut [f64]>, _: &mut ()| {
                log.borrow_mut().push((x.to_vec(), g.is_some()));
                if let Some(g) = g {
                    g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
                    g[1] = 200.0 * (x[1] - x[0] * x[0]);
                }
                (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
            };
            // Inside the disc of radius 1.2 (the unconstrained optimum (1, 1) is not).
            let disc = |x: &[f64], g: Option<&mut [f64]>, _: &mut ()| {
                if let Some(g) = g {
                    g[0] = 2.0 * x[0];
                    g[1] = 2.0 * x[1];
                }
                x[0] * x[0] + x[1] * x[1] - 1.44
            };
            let cons: Vec<&dyn slsqp::Func<()>> = vec![&disc];
            let tol = slsqp::StopTols { ftol_rel: 1e-10, ..slsqp::StopTols::default() };
            let result = slsqp::minimize(rosenbrock, &start, &[(-2.0, 2.0), (-2.0, 2.0)], &cons, (), 200, Some(tol));
            // Roundoff may end a start early, as it can end NLopt's: the requests up to
            // there are what is checked.
            converged += usize::from(result.is_ok());
            let log = log.into_inner();
            assert_eq!(log[0], (start.to_vec(), true), "the start first, with gradients");
            let mut steps = Steps::default();
            for k in 0..log.len() {
                let (x, grad) = &log[k];
                let seen = log[..k].iter().any(|(y, _)| y == x);
                match (grad, seen) {
                    (true, false) => steps.full_step(),
                    (true, true) => {
                        assert_eq!(&log[k - 1], &(x.clone(), false), "request {k} from {start:?}");
                        steps.shorter_step_accepted();
                        shorter += 1;
                    }
                    (false, false) => {
                        assert!(k > 0 && log[k - 1].0 != *x, "request {k} from {start:?}");
                        steps.backtracked();
                        backtracks += 1;
                    }
                    // Answered from the cache (`optimize_with` evaluates it once), not
                    // counted: the crate repeats a trial point as roundoff ends it.
                    (false, true) => repeats += 1,
                }
            }
            assert!(steps.finish(true) >= 2, "from {start:?}: {} steps", steps.finish(true));
        }
        assert!(backtracks > 0 && shorter > 0, "{backtracks} backtracks, {shorter} accepted shorter steps");
        assert!(converged >= 3, "{converged} of 5 starts converged ({repeats} repeated trial points)");
    }

    /// Full steps accepted at once, then convergence: three steps after the start.
    #[test]
    fn full_steps_count_when_the_next_full_step_comes() {
        let mut s = Steps::default();
        for _ in 0..4 {
            s.full_step();
        }
        assert_eq!(s.finish(true), 3);
        assert_eq!(s.finish(false), 2, "at the evaluation limit the last full step is unknown");
    }

    /// start, a rejected full step, two shorter trials, the second accepted, then a
    /// full step accepted and the next one cut off by the evaluation limit: 2 steps.
    #[test]
    fn a_backtrack_counts_once() {
        let mut s = Steps::default();
        s.full_step(); // start
        s.full_step(); // full step, rejected
        s.backtracked();
        s.backtracked();
        s.shorter_step_accepted();
        s.full_step(); // accepted (the next full step follows)
        s.full_step(); // unknown
        assert_eq!(s.finish(false), 2);
    }

    /// The start alone is no step, converged or not.
    #[test]
    fn the_start_is_no_step() {
        let mut s = Steps::default();
        s.full_step();
        assert_eq!(s.finish(true), 0);
    }
}
