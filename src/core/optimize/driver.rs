//! The SLSQP driver: the `slsqp` crate's callbacks over a [`Problem`] (variables
//! scaled by their bounds to [−1, 1], the objective by the baseline's efficiency), a
//! cache of evaluations shared by the objective and the constraints, NLopt's
//! convergence test with a constraint tolerance ([`Convergence`]) and the count of
//! accepted steps from the order of the requests ([`Steps`]).

use super::problem::magnitude;
use super::{CONSTRAINT_TOLERANCE, Evaluation, Evaluator, Outcome, Problem, Status};
use crate::core::sensitivity::Function;
use std::cell::RefCell;

/// [`super::optimize_until`] with the evaluations made by `evaluate` instead of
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
    run(problem, x0, max_evals, None, on_eval, stop, evaluate)
}

/// [`super::optimize_until`] ending after `iterations` accepted SLSQP steps (each
/// with its gradients: the accepted point is an iterate, and the run ends before the
/// next line search's first trial point): the window's "One step".
pub fn optimize_iterations(
    problem: &Problem,
    x0: &[f64],
    max_evals: u32,
    iterations: usize,
    on_eval: &mut dyn FnMut(&Evaluation),
    stop: &dyn Fn() -> bool,
) -> Outcome {
    let evaluate = |x: &[f64], gradient: bool| problem.evaluate_as(x, gradient);
    run(problem, x0, max_evals, Some(iterations), on_eval, stop, &evaluate)
}

fn run(
    problem: &Problem,
    x0: &[f64],
    max_evals: u32,
    max_iterations: Option<usize>,
    on_eval: &mut dyn FnMut(&Evaluation),
    stop: &dyn Fn() -> bool,
    evaluate: &Evaluator,
) -> Outcome {
    let n = problem.variables.len();
    let scale: Vec<f64> = (0..n).map(|k| problem.scale(k)).collect();
    let bounds: Vec<(f64, f64)> = (0..n).map(|k| (problem.lower[k] / scale[k], problem.upper[k] / scale[k])).collect();
    let y0: Vec<f64> = (0..n.min(x0.len())).map(|k| x0[k] / scale[k]).collect();
    if let Err(why) = check_setup(&bounds, &y0) {
        return Outcome::unstarted(Status::EndedEarly(format!("InvalidArgs ({why})")));
    }
    // −η/|η_baseline|: of order one, as the scaled variables and constraints are
    // (with −η alone, k = 0.1's η ≈ 0.2 made the identity start of SLSQP's Hessian
    // too stiff: Table 2 row 5 took 30 iterations against 19).
    let per = 1.0 / magnitude(problem.baseline.efficiency, 1.0);
    let driver = Driver {
        problem,
        per,
        stop,
        evaluate,
        max_iterations,
        state: RefCell::new(State {
            history: Vec::new(),
            best: None,
            on_eval,
            simulations: 0,
            gradients: 0,
            steps: Steps::default(),
            failures: Vec::new(),
            last_full_step: None,
            test: Convergence::new(per, problem.settings.ftol_rel, problem.settings.xtol_rel),
            constraints: None,
        }),
        scale,
    };
    let objective = |y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| driver.objective(y, grad);
    let m = problem.constraint_count();
    let d = &driver;
    let rows: Vec<_> =
        (0..m).map(|row| move |y: &[f64], g: Option<&mut [f64]>, _: &mut ()| d.constraint(row, y, g)).collect();
    let cons: Vec<&dyn slsqp::Func<()>> = rows.iter().map(|c| c as &dyn slsqp::Func<()>).collect();
    // The crate's own tests run only at strictly feasible points (its constraint
    // tolerance is 0) and its relative x test never fires (its x weights are 0);
    // `Convergence` runs NLopt's tests with the tolerance. Passing ftol here too keeps
    // NLopt's behaviour at a roundoff-limited end.
    let (ftol_rel, xtol_rel) = (problem.settings.ftol_rel, problem.settings.xtol_rel);
    let tolerances = slsqp::StopTols { ftol_rel, xtol_rel, ..slsqp::StopTols::default() };
    // NLopt reads a limit of 0 as none; at least the start is evaluated.
    let limit = max_evals.max(1) as usize;
    let result = slsqp::minimize(objective, &y0, &bounds, &cons, (), limit, Some(tolerances));
    let st = driver.state.into_inner();
    // NLopt checks ftol and xtol only on completing a line search.
    let status = match (&st.test.ended, &result) {
        _ if stop() => Status::Stopped,
        (Some(why), _) => Status::Converged(why.to_string()),
        _ if max_iterations.is_some_and(|m| st.steps.accepted >= m) => Status::IterationLimit,
        (None, Ok((s, _, _))) => {
            use slsqp::SuccessStatus::{FtolReached, MaxEvalReached, Success, XtolReached};
            match s {
                Success | FtolReached | XtolReached => Status::Converged(format!("{s:?}")),
                MaxEvalReached => Status::EvaluationLimit,
                // Not asked for (no stopval, no time limit).
                _ => Status::EndedEarly(format!("{s:?}")),
            }
        }
        (None, Err((f, _, _))) => Status::EndedEarly(format!("{f:?}")),
    };
    let converged = matches!(status, Status::Converged(_));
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

/// What SLSQP's callbacks share: the problem, the scaling, how to evaluate, and the
/// evaluations so far.
struct Driver<'a, 'e> {
    problem: &'a Problem,
    /// Each variable's scale (its larger bound's magnitude).
    scale: Vec<f64>,
    /// The objective's factor (1/|η_baseline|).
    per: f64,
    stop: &'a dyn Fn() -> bool,
    evaluate: &'a Evaluator<'e>,
    /// End after this many accepted steps ([`optimize_iterations`]).
    max_iterations: Option<usize>,
    state: RefCell<State<'a>>,
}

impl Driver<'_, '_> {
    /// The objective at scaled `y`: −η/|η_baseline| (NaN where it cannot be
    /// evaluated), and its gradient when asked for.
    fn objective(&self, y: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let Some(i) = self.eval_at(y, grad.is_some()) else { return f64::NAN };
        let st = self.state.borrow();
        let e = &st.history[i];
        if let Some(g) = grad {
            for (k, g) in g.iter_mut().enumerate() {
                *g = -e.g.efficiency.gradient[k] * self.scale[k] * self.per;
            }
        }
        -e.efficiency() * self.per
    }

    /// Constraint `row` at scaled `y` (the crate's form: one callback per
    /// constraint); the point's constraint values and gradients are computed once and
    /// shared by them.
    fn constraint(&self, row: usize, y: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let Some(i) = self.eval_at(y, grad.is_some()) else { return f64::NAN };
        let mut guard = self.state.borrow_mut();
        let st = &mut *guard;
        let with_gradient = st.history[i].gradient;
        if !matches!(&st.constraints, Some((k, g, _)) if *k == i && *g == with_gradient) {
            let e = &st.history[i];
            st.constraints = Some((i, with_gradient, self.problem.constraints(&e.x, &e.g)));
        }
        let Some((_, _, c)) = &st.constraints else { return f64::NAN };
        let f = &c[row];
        if let Some(g) = grad {
            for (k, g) in g.iter_mut().enumerate() {
                *g = f.gradient[k] * self.scale[k];
            }
        }
        f.value
    }

    /// Evaluate at the unscaled point, reusing an evaluation of the same point (and
    /// adding the gradients to a trial point's values when they are asked for); the
    /// index into the history, `None` where it cannot be evaluated or the run has
    /// ended.
    fn eval_at(&self, y: &[f64], want_gradient: bool) -> Option<usize> {
        let mut guard = self.state.borrow_mut();
        let st = &mut *guard;
        let x: Vec<f64> = y.iter().zip(&self.scale).map(|(a, s)| a * s).collect();
        let known = st.history.iter().rposition(|e| e.x == x);
        if let Some(i) = known
            && (st.history[i].gradient || !want_gradient)
        {
            return Some(i);
        }
        let enough = |st: &State<'_>| self.max_iterations.is_some_and(|m| st.steps.accepted >= m);
        if st.test.ended.is_some()
            || (self.stop)()
            || enough(st)
            || !st.count_request(want_gradient, known, &self.scale)
        {
            return None;
        }
        // The request was the next line search's first trial point, which showed the
        // last one's step accepted: the limit is reached before evaluating it.
        if enough(st) && want_gradient && known.is_none() {
            return None;
        }
        let result = (self.evaluate)(&x, want_gradient);
        if want_gradient {
            st.gradients += 1;
        } else {
            st.simulations += 1;
        }
        match result {
            Ok(e) => Some(st.record(e, known, want_gradient, &self.scale)),
            Err(why) => {
                st.failures.push((x, why.to_string()));
                None
            }
        }
    }
}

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
    fn unstarted(status: Status) -> Self {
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
/// objective moved by less than `ftol` relative (`|Δf| < ftol (|f| + |f_prev|)/2`, or
/// no change; [`Settings::ftol_rel`](super::Settings::ftol_rel)), else when the scaled
/// variables moved by less than `xtol` ([`Settings::xtol_rel`](super::Settings::xtol_rel)) of
/// their size in the L1 norm. Once converged, SLSQP is answered no more points.
#[derive(Debug)]
struct Convergence {
    /// The objective's factor (1/|η_baseline|).
    per: f64,
    /// The relative tolerances on the objective and on the scaled variables.
    ftol: f64,
    xtol: f64,
    /// The last accepted step: objective and scaled variables.
    previous: Option<(f64, Vec<f64>)>,
    /// Why it ended (NLopt's names), once it has.
    ended: Option<&'static str>,
}

impl Convergence {
    fn new(per: f64, ftol: f64, xtol: f64) -> Self {
        Self { per, ftol, xtol, previous: None, ended: None }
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
            if df < self.ftol * (f.abs() + f_prev.abs()) * 0.5 || f == *f_prev {
                self.ended = Some("FtolReached");
            } else if dy < self.xtol * size {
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
type Constraints = Vec<Function>;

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

impl State<'_> {
    /// Count a request that needs an evaluation (a full step, a backtrack, an accepted
    /// shorter step); `false` when it is a full step that comes after a converged one
    /// (NLopt's test runs on the previous full step, if pending, before SLSQP asks for
    /// the next).
    fn count_request(&mut self, want_gradient: bool, known: Option<usize>, scale: &[f64]) -> bool {
        match (want_gradient, known) {
            (true, None) => {
                if self.steps.pending
                    && let Some(p) = self.last_full_step
                    && self.test.accept(&self.history[p], scale)
                {
                    self.steps.end_before_next_step();
                    return false;
                }
                self.steps.full_step();
            }
            (true, Some(_)) => self.steps.shorter_step_accepted(),
            (false, _) => self.steps.backtracked(),
        }
        true
    }

    /// Keep evaluation `e` (replacing a trial point's values-only entry at `known`);
    /// its index into the history.
    fn record(&mut self, e: Evaluation, known: Option<usize>, want_gradient: bool, scale: &[f64]) -> usize {
        let i = match known {
            Some(i) => {
                self.history[i] = e;
                i
            }
            None => {
                (self.on_eval)(&e);
                self.history.push(e);
                self.history.len() - 1
            }
        };
        if want_gradient && known.is_none() {
            self.last_full_step = Some(i);
        }
        if known.is_some() {
            // An accepted shorter step: NLopt's test runs once its gradients are in.
            self.test.accept(&self.history[i], scale);
        }
        // The best feasible point (rescanned: a replaced entry's values can move by
        // roundoff, the gradient run's arithmetic differing from the plain run's).
        self.best = (0..self.history.len())
            .filter(|&k| self.history[k].violation <= CONSTRAINT_TOLERANCE && self.history[k].efficiency().is_finite())
            .max_by(|&a, &b| self.history[a].efficiency().total_cmp(&self.history[b].efficiency()));
        i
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
