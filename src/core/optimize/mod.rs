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
pub use problem::{Limit, Problem, Settings, TABLE1_BOUNDS};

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
        }
    }
}

impl Problem {
    /// The warnings about start `x` (before clamping): each variable outside its bounds.
    pub fn start_warnings(&self, x: &[f64]) -> Vec<Warning> {
        self.out_of_bounds(x).into_iter().map(Warning::StartOutsideBounds).collect()
    }
}

impl Outcome {
    /// The warnings about how the run ended (run with at most `max_evals`
    /// evaluations): points that could not be simulated, an early end, the evaluation
    /// limit, no feasible design.
    pub fn warnings(&self, max_evals: u32) -> Vec<Warning> {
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
