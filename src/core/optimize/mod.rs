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

mod driver;
mod problem;

pub use driver::{optimize_iterations, optimize_with};
pub use problem::{FTOL_REL, Limit, Problem, Settings, TABLE1_BOUNDS, XTOL_REL, check_free, known_variables};

use super::sensitivity::Gradients;
use super::solver::SolveError;

/// Why an optimization could not start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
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
    /// A setting out of its range (for library callers; a case file's keys are
    /// checked when it is read, naming the file).
    #[error("optimize.{key}: {reason}, got {value:?}")]
    Setting {
        /// The setting, as its case key under `[optimize]`.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The baseline or the start point cannot be simulated.
    #[error("the baseline or the start point cannot be simulated: {0}")]
    Solve(SolveError),
}

// By hand, not `#[from]`: that would make the `SolveError` the error's source too, and
// a printed chain (`{:#}`) would say its message twice.
impl From<SolveError> for OptimizeError {
    fn from(e: SolveError) -> Self {
        Self::Solve(e)
    }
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
        self.g.efficiency.value
    }
}

/// How SLSQP's run ended; shown in NLopt's words (`FtolReached`, `MaxEvalReached`,
/// `stopped: RoundoffLimited`, …), as `summary.json` and the window write it.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Converged: NLopt's tolerance test (`FtolReached`, `XtolReached`) or SLSQP's
    /// own (`Success`).
    Converged(String),
    /// The evaluation limit came first (`MaxEvalReached`).
    EvaluationLimit,
    /// SLSQP ended early for this reason (`RoundoffLimited`, `InvalidArgs (…)`, …).
    EndedEarly(String),
    /// The caller's stop came first.
    Stopped,
    /// The asked-for number of accepted steps was taken ([`optimize_iterations`]).
    IterationLimit,
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Converged(why) => f.write_str(why),
            Status::EvaluationLimit => f.write_str("MaxEvalReached"),
            Status::EndedEarly(why) => write!(f, "stopped: {why}"),
            Status::Stopped => f.write_str("stopped by the user"),
            Status::IterationLimit => f.write_str("iteration limit"),
        }
    }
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
    /// How SLSQP's run ended.
    pub status: Status,
    /// Evaluations that could not be simulated (NaN to SLSQP, which steps back from
    /// such points), in order: the optimizer's point (case units) and why. Not in
    /// `history`, unless the point's plain simulation ran and its gradient run failed.
    pub failures: Vec<(Vec<f64>, String)>,
}

impl Outcome {
    /// Whether it stopped at the evaluation limit.
    pub fn at_evaluation_limit(&self) -> bool {
        self.status == Status::EvaluationLimit
    }

    /// The design to report: the best feasible point, else the least-violating one
    /// (`None` only when nothing could be simulated).
    pub fn chosen(&self) -> Option<usize> {
        self.best.or_else(|| {
            (0..self.history.len()).min_by(|&a, &b| self.history[a].violation.total_cmp(&self.history[b].violation))
        })
    }
}

/// What the user should know about an optimization, one item each: the command line
/// prints them as warnings (adding what it wrote) and keeps them in `summary.json`,
/// the window shows them as notices.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// A start variable outside its bounds ([`Problem::out_of_bounds`]'s line): the
    /// run started from the bound.
    StartOutsideBounds(String),
    /// Design points that could not be simulated (NaN to SLSQP).
    Unsimulatable {
        /// How many.
        count: usize,
        /// The first one's reason.
        first: String,
    },
    /// SLSQP ended early, for this reason.
    EndedEarly(String),
    /// The evaluation limit came before SLSQP's tolerances were met.
    EvaluationLimit(u32),
    /// No design satisfies every constraint; the least-violating is the result.
    Infeasible,
    /// The gradient check ([`Problem::gradient_check`]) found the direct method and
    /// central differences apart: the means are rough in the design here, and the
    /// gradients the optimizer followed say little about which way it improves.
    RoughGradient {
        /// The variable checked (the optimizer's, in case units).
        variable: String,
        /// The function whose derivatives disagree (`C_L`, `C_T`, `C_P` or `efficiency`).
        function: &'static str,
        /// Its derivative by the direct method.
        direct: f64,
        /// Its central difference, step [`GRADIENT_CHECK_STEP`].
        central: f64,
    },
    /// SLSQP converged at a design whose efficiency is the start's (to 1e-6
    /// relative): it found no ascent from the start that keeps the constraints. Where
    /// the start satisfies the first-order optimality conditions, `held_by` names the
    /// constraints that hold it: Table 3 row 2 at a root pitch of 6° (lift and thrust
    /// at their baseline limits, both active at the unmorphed start, and every
    /// direction of the two sinusoid parts that raises η lowers one of them; at 5° it
    /// climbs to η 0.47).
    NoProgress {
        /// The start's efficiency.
        start: f64,
        /// The chosen design's.
        chosen: f64,
        /// Where the start is a first-order optimum ([`Problem::first_order_optimum`]),
        /// the active constraints that hold it there (empty: η's gradient vanishes).
        held_by: Option<Vec<String>>,
    },
    /// The gradient check's simulations failed, for this reason.
    GradientCheckFailed(String),
}

/// `a`, `a and b`, `a, b and c`.
fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::StartOutsideBounds(what) => write!(f, "the start's {what}: started from within the bounds"),
            Warning::Unsimulatable { count, first } => write!(
                f,
                "{count} evaluations could not be simulated (NaN to SLSQP, which steps back from such points); \
                 the first: {first}"
            ),
            Warning::EndedEarly(why) => write!(f, "SLSQP ended early ({why})"),
            Warning::EvaluationLimit(limit) => {
                write!(f, "stopped at the evaluation limit ({limit}) before SLSQP's tolerances were met")
            }
            Warning::Infeasible => f.write_str("no feasible design found"),
            Warning::RoughGradient { variable, function, direct, central } => write!(
                f,
                "gradient check: the derivative of {function} along {variable} is {direct:.4e} by the direct \
                 method but {central:.4e} by central differences (step {GRADIENT_CHECK_STEP:e} in the variable's \
                 units): the means are rough in the \
                 design here and the gradients follow the roughness, so this optimum may not be one (at high \
                 reduced frequency a larger wake.core_radius_chords smooths them; docs/paper-results.md, \
                 \"Gradients at refined resolutions\")"
            ),
            Warning::NoProgress { start, chosen, held_by: None } => write!(
                f,
                "the optimum is the start (efficiency {start:.6} there, {chosen:.6} at the optimum): SLSQP found no \
                 better design from it that keeps the constraints; unless the start is known to be an optimum, \
                 other starts may find one (optimize --starts N, or a start off the unmorphed wing)"
            ),
            Warning::NoProgress { start, held_by: Some(held), .. } if held.is_empty() => write!(
                f,
                "the optimum is the start (efficiency {start:.6}): the efficiency's gradient vanishes there; other \
                 starts may find a better design (optimize --starts N, or a start off the unmorphed wing)"
            ),
            Warning::NoProgress { start, held_by: Some(held), .. } => {
                let (verb, whose, which, of) = match held.len() {
                    1 => ("is", "its limit", "it", "its"),
                    _ => ("are", "their limits", "one of them", "theirs"),
                };
                write!(
                    f,
                    "the optimum is the start (efficiency {start:.6}), a local optimum to first order: {} {verb} at \
                     {whose} there, and every direction that raises the efficiency takes {which} past its limit (the \
                     efficiency's gradient is a positive combination of {of}); other starts may find a better \
                     design (optimize --starts N, or a start off the unmorphed wing)",
                    and_list(held)
                )
            }
            Warning::GradientCheckFailed(why) => write!(f, "the gradient check could not simulate: {why}"),
        }
    }
}

impl Problem {
    /// Variable `k`'s scale in the optimizer (the larger of its bounds' magnitudes):
    /// SLSQP works in `x[k] / scale(k)`, within [−1, 1].
    pub fn scale(&self, k: usize) -> f64 {
        self.upper[k].abs().max(self.lower[k].abs())
    }

    /// The warnings about start `x` (before clamping): each variable outside its bounds.
    pub fn start_warnings(&self, x: &[f64]) -> Vec<Warning> {
        self.out_of_bounds(x).into_iter().map(Warning::StartOutsideBounds).collect()
    }

    /// Check the gradients of `e` (an evaluation with gradients) against central
    /// differences of step [`GRADIENT_CHECK_STEP`] along the variable that the
    /// efficiency's gradient is largest in, each derivative times the variable's
    /// [`Problem::scale`] as the optimizer sees it (two plain simulations; not a
    /// `sin_cos` part near zero amplitude, where the amplitude is held at its floor;
    /// none at all where every variable is such a part):
    /// [`Warning::RoughGradient`] for the function that disagrees most, where the two
    /// differ by more than [`GRADIENT_CHECK_TOLERANCE`] of the larger (derivatives
    /// below 1e-5 of the function's value per case unit are not compared: there the
    /// difference's own error may be the larger). Where the means are smooth the two
    /// agree to O(step²) (to 1e-6 on the paper's cases); where a free wake with too
    /// small a vortex core for its resolution makes them rough at every scale, not even
    /// in sign.
    pub fn gradient_check(&self, e: &Evaluation) -> Result<Option<Warning>, SolveError> {
        let de = &e.g.efficiency.gradient;
        let smooth = |k: &usize| self.smooth_along(&e.x, *k, GRADIENT_CHECK_STEP);
        let Some(k) = (0..de.len())
            .filter(|&k| de[k].is_finite())
            .filter(smooth)
            .max_by(|&a, &b| (de[a] * self.scale(a)).abs().total_cmp(&(de[b] * self.scale(b)).abs()))
        else {
            return Ok(None);
        };
        let at = |s: f64| {
            let mut x = e.x.clone();
            x[k] += s * GRADIENT_CHECK_STEP;
            self.evaluate_value(&x)
        };
        let (plus, minus) = (at(1.0)?, at(-1.0)?);
        Ok(disagreement(&self.variables[k].name, &e.g, k, &plus.g, &minus.g))
    }

    /// [`Problem::gradient_check`] at `outcome`'s last point with gradients (none where
    /// it has none), a failed simulation as [`Warning::GradientCheckFailed`]: what the
    /// command line and the window report after an optimization.
    pub fn check_outcome(&self, outcome: &Outcome) -> Option<Warning> {
        let e = outcome.history.iter().rev().find(|e| e.gradient)?;
        self.gradient_check(e).unwrap_or_else(|err| Some(Warning::GradientCheckFailed(err.to_string())))
    }
}

/// [`Problem::gradient_check`] for gradients in the case's own design variables (the
/// window's Gradient, of amplitudes, phases and knots; `g` computed at `p`): central
/// differences (two plain simulations, step [`GRADIENT_CHECK_STEP`] in case units)
/// along the variable whose dη times its Table 1 bound (360° for a phase) is
/// largest, a sinusoid's amplitude within twice the step of zero left out (the means
/// are not smooth in it there), and a warning where they and `g` differ by more
/// than [`GRADIENT_CHECK_TOLERANCE`] in any of C_L, C_T, C_P and η.
pub fn check_design_gradient(
    p: &crate::core::params::Params<f64>,
    g: &Gradients,
) -> Result<Option<Warning>, SolveError> {
    use crate::core::sensitivity::Coefficient;
    let de = &g.efficiency.gradient;
    let bound = |k: usize| {
        let v = &g.variables[k];
        if v.coefficient == Coefficient::Phase { 360.0 } else { TABLE1_BOUNDS[v.mode.index()] }
    };
    let smooth = |k: &usize| {
        let v = &g.variables[*k];
        v.coefficient != Coefficient::Amplitude || v.value.abs() > 2.0 * GRADIENT_CHECK_STEP
    };
    let Some(k) = (0..de.len().min(g.variables.len()))
        .filter(|&k| de[k].is_finite())
        .filter(smooth)
        .max_by(|&a, &b| (de[a] * bound(a)).abs().total_cmp(&(de[b] * bound(b)).abs()))
    else {
        return Ok(None);
    };
    let v = &g.variables[k];
    let at = |s: f64| {
        let shifted = p.map_morphing(|mode, i, &x| {
            if mode == v.mode && i == v.coefficient.index() { x + s * GRADIENT_CHECK_STEP * v.scale } else { x }
        });
        crate::core::sensitivity::values(&shifted)
    };
    let (plus, minus) = (at(1.0)?, at(-1.0)?);
    Ok(disagreement(&v.name, g, k, &plus, &minus))
}

/// Where `g`'s derivatives along variable `k` (named `variable`) and the central
/// difference of the values `plus` and `minus` (at ± [`GRADIENT_CHECK_STEP`]) differ by
/// more than [`GRADIENT_CHECK_TOLERANCE`] of the larger in any of C_L, C_T, C_P and η
/// (derivatives below 1e-5 of the function's value not compared), the worst of them.
fn disagreement(variable: &str, g: &Gradients, k: usize, plus: &Gradients, minus: &Gradients) -> Option<Warning> {
    let functions = |g: &Gradients| [&g.cl, &g.ct, &g.cp, &g.efficiency].map(|f| f.value);
    let (fp, fm) = (functions(plus), functions(minus));
    let names = ["C_L", "C_T", "C_P", "efficiency"];
    let mut worst: Option<(f64, Warning)> = None;
    for (j, f) in [&g.cl, &g.ct, &g.cp, &g.efficiency].into_iter().enumerate() {
        let (direct, central) = (f.gradient[k], (fp[j] - fm[j]) / (2.0 * GRADIENT_CHECK_STEP));
        let scale = direct.abs().max(central.abs());
        let off = (direct - central).abs();
        // NaN compares false, so a NaN difference is no verdict either way.
        if scale > 1e-5 * f.value.abs() && off > GRADIENT_CHECK_TOLERANCE * scale {
            let w = Warning::RoughGradient { variable: variable.to_string(), function: names[j], direct, central };
            if worst.as_ref().is_none_or(|(o, _)| off / scale > *o) {
                worst = Some((off / scale, w));
            }
        }
    }
    worst.map(|(_, w)| w)
}

/// The step of [`Problem::gradient_check`]'s central differences, in the variables'
/// case units (degrees or chords), the tests' step: large beside roundoff, small
/// beside the scale over which smooth means curve. (At 1e-3 some smooth paper cases
/// already curve: Table 3 row 6's `bend2.knots_chords[0]` has dC_L 0.66 per chord by
/// the direct method and by differences of 1e-5 and 1e-6, but 0.13 by differences of
/// 1e-3.)
pub const GRADIENT_CHECK_STEP: f64 = 1e-5;

/// How far apart, relative to the larger, [`Problem::gradient_check`] lets the direct
/// method and central differences be.
pub const GRADIENT_CHECK_TOLERANCE: f64 = 0.1;

impl Outcome {
    /// The warnings about how the run ended (run with at most `max_evals`
    /// evaluations): points that could not be simulated, an early end, the evaluation
    /// limit, no feasible design.
    pub fn warnings(&self, problem: &Problem, max_evals: u32) -> Vec<Warning> {
        let mut out = Vec::new();
        if let Some((_, why)) = self.failures.first() {
            out.push(Warning::Unsimulatable { count: self.failures.len(), first: why.clone() });
        }
        if let Status::EndedEarly(why) = &self.status {
            out.push(Warning::EndedEarly(why.clone()));
        }
        if self.at_evaluation_limit() {
            out.push(Warning::EvaluationLimit(max_evals));
        }
        if self.best.is_none() {
            out.push(Warning::Infeasible);
        }
        // Where SLSQP says it converged; after an early end (a warm start from an
        // optimum ends `RoundoffLimited`, its line search finding nothing better) only
        // where the start is a first-order optimum. A limit is warned of above.
        if let (Some(b), Some(first)) = (self.best, self.history.first()) {
            let (start, chosen) = (first.efficiency(), self.history[b].efficiency());
            if (chosen - start).abs() <= 1e-6 * start.abs() {
                let held_by = problem.first_order_optimum(first);
                match self.status {
                    Status::Converged(_) if self.history.len() > 1 => {
                        out.push(Warning::NoProgress { start, chosen, held_by })
                    }
                    Status::EndedEarly(_) if held_by.is_some() => {
                        out.push(Warning::NoProgress { start, chosen, held_by })
                    }
                    _ => {}
                }
            }
        }
        out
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
