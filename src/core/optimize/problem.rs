//! The optimization problem: the design variables a case's schedules give (a
//! sinusoid optionally as its sine and cosine parts), their bounds (Table 1), the
//! baseline, and the objective and constraints at a design point.

use super::{Evaluation, OptimizeError};
use crate::core::loads::Means;
use crate::core::params::Params;
use crate::core::sensitivity::{
    Coefficient, DesignVariable, Function, Gradients, design_variables, gradients, preferred_method, values,
};
use crate::core::solver::{Simulation, SolveError};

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

/// A lower limit on a cycle mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    /// Unconstrained.
    None,
    /// At least the baseline's (the unmorphed wing's) mean.
    Baseline,
    /// At least this coefficient.
    AtLeast(f64),
}

impl Limit {
    /// The limit's value given the baseline's mean; `None` when unconstrained.
    pub fn value(self, baseline: f64) -> Option<f64> {
        match self {
            Limit::None => None,
            Limit::Baseline => Some(baseline),
            Limit::AtLeast(x) => Some(x),
        }
    }
}

/// The default of [`Settings::ftol_rel`]: tight against the means' roundoff, so that
/// the paper's tables reach their optima to every printed digit.
pub const FTOL_REL: f64 = 1e-7;
/// The default of [`Settings::xtol_rel`].
pub const XTOL_REL: f64 = 1e-4;

/// The optimization section of a case (`[optimize]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Free variables by name (`None`: every scheduled coefficient).
    pub free: Option<Vec<String>>,
    /// Bounds on amplitudes and knots per mode (deg, deg, chords, chords).
    pub bounds: [f64; 4],
    /// The lower limit on the mean C_L.
    pub lift: Limit,
    /// The lower limit on the mean C_T.
    pub thrust: Limit,
    /// KS_i ≤ 0 over the averaging window (Eq 34).
    pub deflection: bool,
    /// Optimize a sinusoid as `a sin ωt + b cos ωt` with `a² + b² ≤ bound²` instead
    /// of amplitude and phase (the phase of a small amplitude is ill-conditioned, and
    /// its derivative vanishes at zero amplitude).
    pub sin_cos: bool,
    /// SLSQP stops when the objective moves by less than this, relative, between
    /// accepted steps (NLopt's `ftol_rel`).
    pub ftol_rel: f64,
    /// SLSQP stops when the scaled variables move by less than this, relative, between
    /// accepted steps (NLopt's `xtol_rel`).
    pub xtol_rel: f64,
}

impl Default for Settings {
    /// The paper's problem: every coefficient free, Table 1, lift and thrust at least
    /// the baseline's, the deflection constraint; sinusoids as sine and cosine parts.
    fn default() -> Self {
        Self {
            free: None,
            bounds: TABLE1_BOUNDS,
            lift: Limit::Baseline,
            thrust: Limit::Baseline,
            deflection: true,
            sin_cos: true,
            ftol_rel: FTOL_REL,
            xtol_rel: XTOL_REL,
        }
    }
}

impl Settings {
    /// The checks a case file's `[optimize]` keys get, for settings made in code:
    /// positive finite bounds, finite limits, tolerances strictly between 0 and 1
    /// (NaN refused).
    fn check(&self) -> Result<(), OptimizeError> {
        let keys = ["twist1_bound_deg", "twist2_bound_deg", "bend1_bound_chords", "bend2_bound_chords"];
        for (key, value) in keys.into_iter().zip(self.bounds) {
            if !(value.is_finite() && value > 0.0) {
                return Err(OptimizeError::Setting { key, value, reason: "must be positive and finite" });
            }
        }
        for (key, value) in [("ftol_rel", self.ftol_rel), ("xtol_rel", self.xtol_rel)] {
            if !(value > 0.0 && value < 1.0) {
                return Err(OptimizeError::Setting { key, value, reason: "must lie between 0 and 1" });
            }
        }
        for (key, limit) in [("min_lift", self.lift), ("min_thrust", self.thrust)] {
            if let Limit::AtLeast(value) = limit
                && !value.is_finite()
            {
                return Err(OptimizeError::Setting { key, value, reason: "must be finite" });
            }
        }
        Ok(())
    }
}

/// Every name in `free` is one of `design`'s variables (`optimize.variables` against
/// a case's [`design_variables`]); else the first that is not, with the ones there are.
pub fn known_variables(free: &[String], design: &[DesignVariable]) -> Result<(), OptimizeError> {
    match free.iter().find(|n| !design.iter().any(|v| &v.name == *n)) {
        None => Ok(()),
        Some(bad) => {
            let have = design.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", ");
            let have = if have.is_empty() { "none (no mode has a schedule)".to_string() } else { have };
            Err(OptimizeError::UnknownVariable { name: bad.clone(), have })
        }
    }
}

/// The checks [`Problem::with_settings`] makes of `free` (`optimize.variables`; empty:
/// every variable) before it simulates anything: every name one of `design`'s
/// ([`known_variables`]) and, under `sin_cos`, a sinusoid's amplitude and phase freed
/// together. For `check` and the commands that refuse a case before any work.
pub fn check_free(free: &[String], design: &[DesignVariable], sin_cos: bool) -> Result<(), OptimizeError> {
    known_variables(free, design)?;
    if free.is_empty() || !sin_cos {
        return Ok(());
    }
    let is_free = |v: &DesignVariable| free.contains(&v.name);
    for (j, v) in design.iter().enumerate() {
        // A pair is an amplitude and the phase after it.
        if v.coefficient == Coefficient::Amplitude
            && let Some(phase) = design.get(j + 1).filter(|p| p.coefficient == Coefficient::Phase)
            && is_free(v) != is_free(phase)
        {
            return Err(OptimizeError::HalfPair { mode: v.mode.name().to_string() });
        }
    }
    Ok(())
}

impl Problem {
    /// Set up from a case with the paper's problem ([`Settings::default`]).
    pub fn new(params: Params<f64>) -> Result<Self, OptimizeError> {
        Self::with_settings(params, Settings::default())
    }

    /// Set up from a case and its optimization section.
    pub fn with_settings(mut params: Params<f64>, settings: Settings) -> Result<Self, OptimizeError> {
        settings.check()?;
        // `auto` and `mixed` keep the gradient runs on direct sums (see
        // `Induce::TREE_IN_AUTO`), so the plain simulations do too: every evaluation of
        // one problem is the same function. `tree` puts both on the tree.
        params.biot_savart.method = params.biot_savart.method.for_derivatives();
        let design = design_variables(&params);
        if design.is_empty() {
            return Err(OptimizeError::NoVariables);
        }
        if let Some(free) = &settings.free {
            check_free(free, &design, settings.sin_cos)?;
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
            let b = settings.bounds[v.mode.index()];
            let is_phase = v.coefficient == Coefficient::Phase;
            let is_amplitude = v.coefficient == Coefficient::Amplitude;
            if settings.sin_cos && (is_phase || is_amplitude) {
                // The pair is handled at its amplitude (which comes first); `check_free`
                // refused half a pair above.
                let phase = j + 1;
                if is_phase {
                    continue;
                }
                let (base, unit) = (v.mode.name(), v.mode.case_unit());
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
        let rigid = Params { morphing: params.morphing.unmorphed(), ..params.clone() };
        let baseline = Simulation::new(rigid.clone()).run()?;
        if let Some(w) = crate::core::sanity::judge(&baseline, &rigid).warnings.first() {
            return Err(SolveError::Unphysical(format!("the baseline (unmorphed wing): {w}")).into());
        }
        Ok(Self { params, variables, lower, upper, baseline, settings, design, slots })
    }

    /// The bound on design variable `j` (a sinusoid's amplitude, a knot): its mode's.
    fn bound_of(&self, j: usize) -> f64 {
        self.settings.bounds[self.design[j].mode.index()]
    }

    /// Whether the means are the smooth function of variable `k` between `x ∓ h`
    /// that [`Problem::design_at`] makes them: not for a `sin_cos` part whose
    /// amplitude comes within twice its floor on the way (there the amplitude is
    /// held and the phase jumps).
    pub(super) fn smooth_along(&self, x: &[f64], k: usize, h: f64) -> bool {
        match self.slots[k] {
            Slot::Plain(_) => true,
            Slot::Harmonic { amplitude, sin, .. } => {
                // The pair's other part: the cosine follows its sine.
                let other = if sin { x[k + 1] } else { x[k - 1] };
                // The least amplitude on the segment x_k ∓ h, the other part fixed.
                let near = if (x[k] - h..=x[k] + h).contains(&0.0) { 0.0 } else { x[k].abs() - h };
                near.hypot(other) > 2e-6 * self.bound_of(amplitude)
            }
        }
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
                    // SLSQP holds a²/bound² − 1 ≤ 0 to CONSTRAINT_TOLERANCE, so an
                    // optimum read back as a start may lie above the bound by up to half
                    // that, relative (Table 3 row 4's: 45.000000000210974 degrees at 45),
                    // as may the amplitude that comes back from its sine and cosine parts
                    // (40° at 60° gives 40.000000000000004): neither is reported (both
                    // are clamped).
                    let (a, bound) = (x[k].hypot(x[k + 1]), self.bound_of(amplitude));
                    if a > bound * (1.0 + 0.5 * super::CONSTRAINT_TOLERANCE) {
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
            vars.iter()
                .position(|v| v.mode == mode && v.coefficient.index() == index)
                .map_or(old, |k| d[k] * vars[k].scale)
        })
    }

    /// [`Problem::evaluate`] with `gradient`, else [`Problem::evaluate_value`]: what
    /// [`optimize_until`](super::optimize_until) asks of each point.
    pub fn evaluate_as(&self, x: &[f64], gradient: bool) -> Result<Evaluation, SolveError> {
        if gradient { self.evaluate(x) } else { self.evaluate_value(x) }
    }

    /// Simulate at `x` without gradients (one plain simulation).
    pub fn evaluate_value(&self, x: &[f64]) -> Result<Evaluation, SolveError> {
        let params = self.params_at(x);
        let g = Gradients { variables: self.variables.clone(), ..values(&params)? };
        physical(&params, &g)?;
        let violation = self.constraints(x, &g).iter().fold(0.0f64, |m, c| m.max(c.value));
        Ok(Evaluation { x: x.to_vec(), g, violation, gradient: false })
    }

    /// Simulate with gradients at `x` (gradients with respect to the optimizer's
    /// variables: the design gradients through the chain rule of `a`, `b` → `A`, `φ`).
    pub fn evaluate(&self, x: &[f64]) -> Result<Evaluation, SolveError> {
        let d = self.design_at(x);
        let params = self.params_at(x);
        let g = gradients(&params, preferred_method(&params, design_variables(&params).len()))?;
        physical(&params, &g)?;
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
        let chained = |f: &Function| Function { value: f.value, gradient: chain(&f.gradient) };
        let g = Gradients {
            variables: self.variables.clone(),
            cl: chained(&g.cl),
            ct: chained(&g.ct),
            cp: chained(&g.cp),
            efficiency: chained(&g.efficiency),
            ks: g.ks.iter().map(|(i, f)| (*i, chained(f))).collect(),
        };
        let violation = self.constraints(x, &g).iter().fold(0.0f64, |m, c| m.max(c.value));
        Ok(Evaluation { x: x.to_vec(), g, violation, gradient: true })
    }

    /// How many constraints [`Problem::constraints`] returns.
    pub(super) fn constraint_count(&self) -> usize {
        let harmonic = self.slots.iter().filter(|s| matches!(s, Slot::Harmonic { sin: true, .. })).count();
        usize::from(self.settings.lift != Limit::None)
            + usize::from(self.settings.thrust != Limit::None)
            + self.deflection_steps().len()
            + harmonic
    }

    /// Constraint values (≤ 0 feasible) and gradients (case units): lift and thrust
    /// relative to their limits, `(limit − C)/|limit|` (`|baseline|` for a limit of
    /// zero), KS, and for each `sin_cos`
    /// pair `(a² + b²)/bound² − 1` (the amplitude bound). Dimensionless and of order
    /// one, as the objective: SLSQP starts its Hessian at the identity and applies one
    /// tolerance to every constraint.
    pub(super) fn constraints(&self, x: &[f64], g: &Gradients) -> Vec<Function> {
        // (limit − value)/|limit|: the gradient −d/|limit|.
        let below = |min: f64, base: f64, f: &Function| {
            let r = magnitude(min, base);
            Function { value: (min - f.value) / r, gradient: f.gradient.iter().map(|x| -x / r).collect() }
        };
        let mut c = Vec::new();
        if let Some(min) = self.settings.lift.value(self.baseline.cl) {
            c.push(below(min, self.baseline.cl, &g.cl));
        }
        if let Some(min) = self.settings.thrust.value(self.baseline.ct) {
            c.push(below(min, self.baseline.ct, &g.ct));
        }
        let steps = self.deflection_steps();
        c.extend(g.ks.iter().filter(|(i, _)| steps.contains(i)).map(|(_, f)| f.clone()));
        for (k, slot) in self.slots.iter().enumerate() {
            if let Slot::Harmonic { amplitude, sin: true, .. } = *slot {
                let b2 = self.bound_of(amplitude).powi(2);
                let mut d = vec![0.0; if g.cl.gradient.is_empty() { 0 } else { x.len() }];
                if !d.is_empty() {
                    d[k] = 2.0 * x[k] / b2;
                    d[k + 1] = 2.0 * x[k + 1] / b2;
                }
                c.push(Function { value: (x[k] * x[k] + x[k + 1] * x[k + 1]) / b2 - 1.0, gradient: d });
            }
        }
        c
    }
}

impl Problem {
    /// Each constraint at a point, by name, with its margin: minus its value in
    /// the dimensionless form SLSQP sees (≥ 0 where it holds). "lift" and
    /// "thrust" relative to their limits, "deflection KS" the largest over the
    /// constrained steps, "amplitude NAME" for each `sin_cos` pair (`NAME` its
    /// amplitude variable). For the window's optimization panel.
    pub fn constraint_margins(&self, x: &[f64], g: &Gradients) -> Vec<(String, f64)> {
        let values = self.constraints(x, g);
        let mut out = Vec::new();
        let mut k = 0;
        for (name, on) in [("lift", self.settings.lift != Limit::None), ("thrust", self.settings.thrust != Limit::None)]
        {
            if on {
                out.push((name.to_string(), -values[k].value));
                k += 1;
            }
        }
        let steps = self.deflection_steps().len();
        if steps > 0 {
            let worst = values[k..k + steps].iter().map(|f| f.value).fold(f64::NEG_INFINITY, f64::max);
            out.push(("deflection KS".to_string(), -worst));
            k += steps;
        }
        for slot in &self.slots {
            if let Slot::Harmonic { amplitude, sin: true, .. } = *slot {
                out.push((format!("amplitude {}", self.design[amplitude].name), -values[k].value));
                k += 1;
            }
        }
        out
    }
}

/// A constraint counts as active in [`Problem::first_order_optimum`] where its value
/// (dimensionless, ≤ 0 where it holds) lies above −1e-4: lift and thrust within 1e-4
/// of their limits, relative; a variable within 1e-4 of its scale from a bound.
const ACTIVE: f64 = 1e-4;
/// [`Problem::first_order_optimum`] takes η's gradient for a combination of the active
/// constraints' where the least-squares residual is at most 1e-2 of it: SLSQP's own
/// optima, within its tolerances, leave a few parts in 1e3 (Table 3 row 4's, warm
/// started: 3.5e-3), and a direction the residual leaves raises η by at most 1 % of
/// what the gradient's full length would.
const STATIONARY: f64 = 1e-2;
/// The most active constraints [`Problem::first_order_optimum`] tries the subsets of.
const MOST_ACTIVE: usize = 12;

impl Problem {
    /// A name for each of [`Problem::constraints`] at `g`, in its order: "lift",
    /// "thrust", "deflection KS at step i", "amplitude NAME".
    fn constraint_names(&self, g: &Gradients) -> Vec<String> {
        let mut out = Vec::new();
        for (name, on) in [("lift", self.settings.lift != Limit::None), ("thrust", self.settings.thrust != Limit::None)]
        {
            if on {
                out.push(name.to_string());
            }
        }
        let steps = self.deflection_steps();
        out.extend(g.ks.iter().filter(|(i, _)| steps.contains(i)).map(|(i, _)| format!("deflection KS at step {i}")));
        for slot in &self.slots {
            if let Slot::Harmonic { amplitude, sin: true, .. } = *slot {
                out.push(format!("amplitude {}", self.design[amplitude].name));
            }
        }
        out
    }

    /// Whether `e` (an evaluation with gradients) satisfies the first-order optimality
    /// conditions (Karush–Kuhn–Tucker): η's gradient a combination, with positive
    /// weights, of the gradients of constraints active at `e` (variables scaled by
    /// their bounds, as SLSQP sees them), so that to first order every direction that
    /// raises η takes one of them past its limit. `Some` with those constraints'
    /// names (empty where η's gradient vanishes); `None` where some direction raises η
    /// and keeps them all, where `e` has no gradients, or where more than 12
    /// constraints are active (the subsets are tried one by one).
    pub fn first_order_optimum(&self, e: &Evaluation) -> Option<Vec<String>> {
        use faer::Mat;
        use faer::linalg::solvers::SolveLstsq;
        let n = self.variables.len();
        if !e.gradient || e.g.efficiency.gradient.len() != n {
            return None;
        }
        let scale: Vec<f64> = (0..n).map(|k| self.scale(k)).collect();
        let scaled = |g: &[f64]| -> Vec<f64> { g.iter().zip(&scale).map(|(g, s)| g * s).collect() };
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let objective = scaled(&e.g.efficiency.gradient);
        let size = norm(&objective);
        if !size.is_finite() {
            return None;
        }
        if size == 0.0 {
            return Some(Vec::new());
        }
        let mut active: Vec<(String, Vec<f64>)> = Vec::new();
        for (name, c) in self.constraint_names(&e.g).into_iter().zip(self.constraints(&e.x, &e.g)) {
            if c.value > -ACTIVE && c.gradient.len() == n {
                active.push((name, scaled(&c.gradient)));
            }
        }
        for (k, v) in self.variables.iter().enumerate() {
            for (lower, gap) in [(true, e.x[k] - self.lower[k]), (false, self.upper[k] - e.x[k])] {
                if gap < ACTIVE * scale[k] {
                    // x ≥ lower as lower − x ≤ 0 (gradient −1), x ≤ upper as x − upper ≤ 0.
                    let mut g = vec![0.0; n];
                    g[k] = if lower { -scale[k] } else { scale[k] };
                    active.push((format!("{} at its {} bound", v.name, if lower { "lower" } else { "upper" }), g));
                }
            }
        }
        if active.len() > MOST_ACTIVE {
            return None;
        }
        // The subset whose positive combination comes nearest η's gradient.
        let mut best: Option<(f64, Vec<usize>)> = None;
        for mask in 1u32..1 << active.len() {
            let cols: Vec<usize> = (0..active.len()).filter(|i| mask >> i & 1 == 1).collect();
            if cols.len() > n {
                continue;
            }
            let a = Mat::from_fn(n, cols.len(), |i, j| active[cols[j]].1[i]);
            let b = Mat::from_fn(n, 1, |i, _| objective[i]);
            let weights = a.qr().solve_lstsq(&b);
            if (0..cols.len()).any(|j| !(weights[(j, 0)] > 0.0 && weights[(j, 0)].is_finite())) {
                continue;
            }
            let residual = &b - &a * &weights;
            let r = (0..n).map(|i| residual[(i, 0)].powi(2)).sum::<f64>().sqrt();
            if r <= STATIONARY * size && best.as_ref().is_none_or(|(br, _)| r < *br) {
                best = Some((r, cols));
            }
        }
        best.map(|(_, cols)| cols.into_iter().map(|i| active[i].0.clone()).collect())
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
pub(super) fn magnitude(v: f64, fallback: f64) -> f64 {
    [v, fallback, 1.0].into_iter().map(f64::abs).find(|m| m.is_finite() && *m > 1e-12).unwrap_or(1.0)
}

/// A design point whose means are physically impossible (efficiency above 1, negative
/// power, lift beyond a lifting surface's) is a failed evaluation, never an optimum.
fn physical(params: &Params<f64>, g: &Gradients) -> Result<(), SolveError> {
    let verdict = crate::core::sanity::judge(&g.means(), params);
    match verdict.warnings.first() {
        None => Ok(()),
        Some(w) => Err(SolveError::Unphysical(w.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::Problem;
    use crate::core::optimize::Evaluation;
    use crate::core::sensitivity::{Function, Gradients};

    fn table3_row2() -> Problem {
        let text = crate::cases::shipped("table3-row2").expect("shipped case");
        let params = crate::case::Case::from_toml_str(text, "table3-row2.toml", &[])
            .expect("valid")
            .resolve()
            .expect("resolves");
        Problem::new(params).expect("problem")
    }

    /// The first-order optimality test on made-up gradients at the unmorphed start of
    /// Table 3 row 2 (two variables, twist1's sine and cosine parts; lift and thrust
    /// at least the baseline's): which active constraints, if any, make up η's
    /// gradient with positive weights.
    #[test]
    fn a_start_is_a_first_order_optimum_where_etas_gradient_is_in_the_active_cone() {
        let p = table3_row2();
        let f = |value: f64, gradient: [f64; 2]| Function { value, gradient: gradient.to_vec() };
        // `lift_above`: C_L above its baseline limit by this much (0: active).
        let at = |eta: [f64; 2], dcl: [f64; 2], dct: [f64; 2], lift_above: f64| {
            let g = Gradients {
                variables: p.variables.clone(),
                cl: f(p.baseline.cl + lift_above, dcl),
                ct: f(p.baseline.ct, dct),
                cp: f(p.baseline.cp, [0.0, 0.0]),
                efficiency: f(p.baseline.efficiency, eta),
                // Far from the deflection limit.
                ks: p.deflection_steps().into_iter().map(|i| (i, f(-0.5, [0.3, -0.2]))).collect(),
            };
            p.first_order_optimum(&Evaluation { x: vec![0.0, 0.0], g, violation: 0.0, gradient: true })
        };
        let both = Some(vec!["lift".to_string(), "thrust".to_string()]);
        // Raising η lowers C_L along (1, 1) and C_T along (1, −1): held by both.
        assert_eq!(at([1.0, 0.0], [-1.0, -1.0], [-1.0, 1.0], 0.0), both);
        // With C_L 1 % above its limit, (1, −1) raises η and keeps C_T: no optimum.
        assert_eq!(at([1.0, 0.0], [-1.0, -1.0], [-1.0, 1.0], 0.014), None);
        // η's gradient along lift's alone: held by lift (thrust's weight would be 0).
        assert_eq!(at([2.0, 2.0], [-1.0, -1.0], [-1.0, 1.0], 0.0), Some(vec!["lift".to_string()]));
        // A negative weight on thrust: (0, 1) raises η, keeps C_L to first order and
        // raises C_T.
        assert_eq!(at([1.0, 0.0], [-1.0, -1.0], [1.0, -1.0], 0.0), None);
        // No gradient at all.
        assert_eq!(at([0.0, 0.0], [-1.0, -1.0], [1.0, -1.0], 0.0), Some(Vec::new()));
        // An evaluation without gradients (a line search's trial point) says nothing.
        let value = |v: f64| Function { value: v, gradient: Vec::new() };
        let b = &p.baseline;
        let g = Gradients {
            variables: p.variables.clone(),
            cl: value(b.cl),
            ct: value(b.ct),
            cp: value(b.cp),
            efficiency: value(b.efficiency),
            ks: Vec::new(),
        };
        assert_eq!(p.first_order_optimum(&Evaluation { x: vec![0.0, 0.0], g, violation: 0.0, gradient: false }), None);
    }

    /// Which variables the gradient check may step along: a spline knot always; a
    /// sin/cos part where its pair's amplitude stays above twice the floor (1e-6 of the
    /// 45° bound) on the step, whichever part is zero.
    #[test]
    fn smooth_along_skips_only_steps_near_zero_amplitude() {
        let p = table3_row2();
        let h = 1e-5;
        // Variables 0 and 1: twist1's sine and cosine parts.
        for (x, smooth) in [
            ([0.0, 0.0], [false, false]),
            ([0.0, 12.0], [true, true]),
            ([12.0, 0.0], [true, true]),
            ([9.5e-5, 0.0], [false, true]),
            ([0.0, -9.5e-5], [true, false]),
            ([5e-5, 0.0], [false, false]),
            ([2e-4, 0.0], [true, true]),
        ] {
            for k in 0..2 {
                assert_eq!(p.smooth_along(&x, k, h), smooth[k], "x {x:?}, variable {k}");
            }
        }
    }
}
