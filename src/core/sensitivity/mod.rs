//! Sensitivities of the cycle-averaged loads with respect to the design variables of
//! the morphing schedules (paper Sec. III).
//!
//! The design variables (Eq 33: a sinusoid's amplitude and phase, a periodic
//! spline's knots) and four ways to differentiate the whole free-wake time march
//! through the same code path as the simulation:
//! - [`Method::Direct`]: the direct method of Eqs 14–28 ([`tangent`]): one run carries
//!   the derivatives along every design variable (the modal chain rule applied first,
//!   so the cost scales with the variables, not with the lattice nodes per step), with
//!   hand-derived Biot–Savart derivatives and the step's factorised `C1` reused for
//!   every right-hand side (Eq 21); [`modal_sensitivity`] seeds one step per
//!   direction instead (Eq 14's dG/dx^j, Figs 10–12);
//! - [`Method::Adjoint`]: reverse mode ([`reverse`]): one run recorded on a tape and
//!   one backward sweep for mean C_L, C_T and C_P along every variable at once, with
//!   the hand-derived adjoint of each Biot–Savart pair and the transposed solve of
//!   Eq 21 ([`preferred_method`] says which of it and the direct method is faster);
//! - [`Method::Dual`]: forward-mode dual numbers, one derivative direction per run
//!   ([`crate::core::real::Real`] for `num_dual::Dual64`), no hand-derived part: the
//!   reference the direct method is tested against (1e-10);
//! - [`Method::FiniteDifference`]: central differences, for users to check.
//!
//! Functions: mean C_L, C_T, C_P, efficiency (Eq 10, a ratio of means) and KS at every
//! step of the averaging window (Eq 34).

pub mod reverse;
pub mod tangent;

use super::biot_savart::Method as FarMethod;
use super::loads::Means;
use super::params::{Mode, Params};
use super::schedule::Schedule;
use super::solver::{Simulation, SolveError};
use num_dual::Dual64;
use rayon::prelude::*;

/// Which coefficient of a mode's schedule a design variable is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coefficient {
    /// A sinusoid's amplitude (or, as the optimizer's variable, one of its sine and
    /// cosine parts).
    Amplitude,
    /// A sinusoid's phase.
    Phase,
    /// A spline's knot.
    Knot(usize),
}

impl Coefficient {
    /// Its place in the schedule's coefficients (amplitude 0, phase 1; or the knot).
    pub fn index(self) -> usize {
        match self {
            Coefficient::Amplitude => 0,
            Coefficient::Phase => 1,
            Coefficient::Knot(k) => k,
        }
    }
}

/// One design variable: a coefficient of one mode's schedule.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignVariable {
    /// Name in the case's units, `twist1.amplitude_deg`, `bend1.knots_chords[3]`.
    pub name: String,
    /// Its mode.
    pub mode: Mode,
    /// Which coefficient of the mode's schedule.
    pub coefficient: Coefficient,
    /// Internal units (rad or m) per case unit (deg or chord).
    pub scale: f64,
    /// Current value in case units.
    pub value: f64,
}

/// The design variables of every scheduled mode of `p`, in mode order.
pub fn design_variables(p: &Params<f64>) -> Vec<DesignVariable> {
    let chord = p.wing.root_chord_m;
    let deg = 1f64.to_radians();
    let mut out = Vec::new();
    for mode in Mode::ALL {
        let (name, unit) = (mode.name(), mode.case_unit());
        let scale = if mode.is_twist() { deg } else { chord };
        let dv = |name: String, coefficient: Coefficient, value: f64, scale: f64| DesignVariable {
            name,
            mode,
            coefficient,
            scale,
            value: value / scale,
        };
        match &p.morphing.mode(mode).schedule {
            Schedule::None => {}
            Schedule::Sinusoid { amplitude, phase_rad } => {
                out.push(dv(format!("{name}.amplitude_{unit}"), Coefficient::Amplitude, *amplitude, scale));
                out.push(dv(format!("{name}.phase_deg"), Coefficient::Phase, *phase_rad, deg));
            }
            Schedule::Spline { knots } => {
                for (k, q) in knots.iter().enumerate() {
                    out.push(dv(format!("{name}.knots_{unit}[{k}]"), Coefficient::Knot(k), *q, scale));
                }
            }
        }
    }
    out
}

/// How to differentiate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The direct method (Eqs 14–28): one run carrying the tangents of every design
    /// variable ([`tangent::Tangent`]), hand-derived Biot–Savart derivatives, and the
    /// step's factorised `C1` reused for all right-hand sides. Variables beyond 32 go
    /// in further runs of up to 32.
    Direct,
    /// Reverse mode, the adjoint ([`reverse`]): one run recorded on a tape and one
    /// backward sweep for mean C_L, C_T and C_P together, whatever the number of
    /// variables (the efficiency by the chain rule of its ratio, KS from the geometry's
    /// tangents). The same gradients as [`Method::Direct`] to rounding. A case whose
    /// sums run on the tree (`biot_savart.method = "tree"`) takes the direct method.
    Adjoint,
    /// Forward-mode dual numbers through the whole simulation.
    Dual,
    /// Central finite differences.
    FiniteDifference {
        /// Step in case units (deg or chords).
        step: f64,
    },
}

/// From this many variables on, [`preferred_method`] takes reverse mode (measured: at
/// 14 variables the direct method is as fast or a little faster, at 28 reverse mode
/// is 1.1–1.2x faster; docs/performance.md, "Reverse mode").
pub const ADJOINT_FROM: usize = 20;

/// The most memory reverse mode's record may take for [`preferred_method`] to choose
/// it (bytes, [`super::estimate::adjoint_bytes`]; Table 3 row 6 at 12 x 20 / 80 over
/// 1.25 periods: 0.9 GB by the estimate, 0.76 GB measured at its peak); a larger run takes the direct method, whose memory
/// does not grow with the run's length. The commands count the record in their
/// budget checks ([`preferred_method_bytes`]).
pub const ADJOINT_MAX_BYTES: f64 = 1e9;

/// The faster exact method for `variables` variables of `p`: reverse mode from
/// [`ADJOINT_FROM`] variables on where its record fits [`ADJOINT_MAX_BYTES`] and the
/// sums are not the tree's, else the direct method. Both give the same gradients to
/// rounding.
pub fn preferred_method(p: &Params<f64>, variables: usize) -> Method {
    let tape = super::estimate::adjoint_bytes(super::estimate::Size::of(p));
    let tree = p.biot_savart.method == FarMethod::Tree;
    if variables >= ADJOINT_FROM && tape <= ADJOINT_MAX_BYTES && !tree { Method::Adjoint } else { Method::Direct }
}

/// The memory (bytes) that [`preferred_method`]'s choice keeps beside a run of `p`:
/// reverse mode's record, or nothing for the direct method (whose tangents the
/// estimate's directions count).
pub fn preferred_method_bytes(p: &Params<f64>, variables: usize) -> f64 {
    match preferred_method(p, variables) {
        Method::Adjoint => super::estimate::adjoint_bytes(super::estimate::Size::of(p)),
        _ => 0.0,
    }
}

/// A function of the design variables at one design: its value and its gradient.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    /// The value.
    pub value: f64,
    /// The derivative along each variable (per case unit), in the variables' order;
    /// empty where only the value was computed.
    pub gradient: Vec<f64>,
}

/// The functions and their gradients (per case unit of each variable).
#[derive(Clone, Debug, PartialEq)]
pub struct Gradients {
    /// The variables, in gradient order.
    pub variables: Vec<DesignVariable>,
    /// Mean C_L.
    pub cl: Function,
    /// Mean C_T.
    pub ct: Function,
    /// Mean C_P.
    pub cp: Function,
    /// Efficiency.
    pub efficiency: Function,
    /// KS (in chords) at each step of the averaging window: (step, KS there).
    pub ks: Vec<(usize, Function)>,
}

impl Gradients {
    /// The cycle means' values (C_P for both power models, which the gradients do not
    /// keep apart), to judge them as a run's ([`crate::core::sanity::judge`]).
    pub fn means(&self) -> Means<f64> {
        let (cl, ct, cp) = (self.cl.value, self.ct.value, self.cp.value);
        Means { cl, ct, cp, cp_force: cp, cp_pressure: cp, efficiency: self.efficiency.value }
    }
}

/// What one run gives: the four means and the KS values of the averaging window.
#[derive(Clone)]
struct Outputs {
    means: [f64; 4],
    ks: Vec<(usize, f64)>,
}

/// Run `p`; the outputs' values and their `pick`ed parts (the tangents of a dual run).
fn outputs<T: super::solver::Scalar>(p: Params<T>, pick: impl Fn(T) -> f64) -> Result<(Outputs, Outputs), SolveError> {
    let chord = p.wing.root_chord_m;
    let mut sim = Simulation::new(p);
    let m: Means<T> = sim.run()?;
    let from = sim.params().time.average_from;
    let window = &sim.history()[from..];
    let collect = |f: &dyn Fn(T) -> f64| Outputs {
        means: [f(m.cl), f(m.ct), f(m.cp), f(m.efficiency)],
        ks: window.iter().map(|s| (s.step, f(s.ks_m) / chord)).collect(),
    };
    Ok((collect(&|x: T| x.value()), collect(&pick)))
}

/// The most directions one direct run carries.
pub const MAX_DIRECTIONS: usize = 32;

/// `p` in tangents of width `N`, direction `k` seeded at `vars[k]`'s coefficient.
fn seeded_tangents<const N: usize>(p: &Params<f64>, vars: &[DesignVariable]) -> Params<tangent::Tangent<N>> {
    p.map_morphing(|mode, i, &x| {
        let k = vars.iter().position(|v| v.mode == mode && v.coefficient.index() == i);
        tangent::Tangent::<N>::seeded(x, k.unwrap_or(N))
    })
}

/// One direct run seeded with `vars` (at most `N`): the values and one column per
/// variable (per case unit).
fn direct_columns<const N: usize>(
    p: &Params<f64>,
    vars: &[DesignVariable],
) -> Result<(Outputs, Vec<Outputs>), SolveError> {
    debug_assert!(vars.len() <= N);
    let chord = p.wing.root_chord_m;
    let mut sim = Simulation::new(seeded_tangents::<N>(p, vars));
    let m = sim.run()?;
    let window = &sim.history()[p.time.average_from..];
    let collect = |f: &dyn Fn(tangent::Tangent<N>) -> f64| Outputs {
        means: [f(m.cl), f(m.ct), f(m.cp), f(m.efficiency)],
        ks: window.iter().map(|s| (s.step, f(s.ks_m) / chord)).collect(),
    };
    let columns = vars.iter().enumerate().map(|(k, v)| collect(&|x| x.d[k] * v.scale)).collect();
    Ok((collect(&|x| x.v), columns))
}

/// [`direct_columns`] with the smallest tangent width that holds `vars`.
fn direct_run(p: &Params<f64>, vars: &[DesignVariable]) -> Result<(Outputs, Vec<Outputs>), SolveError> {
    match vars.len() {
        0..=2 => direct_columns::<2>(p, vars),
        3..=4 => direct_columns::<4>(p, vars),
        5..=8 => direct_columns::<8>(p, vars),
        9..=16 => direct_columns::<16>(p, vars),
        // The 28 spline knots of Table 2 and 3 row 6: 7 whole SIMD widths of 4.
        17..=28 => direct_columns::<28>(p, vars),
        _ => direct_columns::<MAX_DIRECTIONS>(p, vars),
    }
}

/// [`Method::Direct`] with the variables taken `group` at a time (`1..=32`), one run per
/// group (the runs repeat the value computation, so fewer, wider runs cost less).
pub fn direct_gradients(p: &Params<f64>, group: usize) -> Result<Gradients, SolveError> {
    direct_in_groups(p, design_variables(p), group)
}

/// [`Method::Direct`] along `vars`, `group` of them a run.
fn direct_in_groups(p: &Params<f64>, vars: Vec<DesignVariable>, group: usize) -> Result<Gradients, SolveError> {
    let mut base = None;
    let mut columns = Vec::with_capacity(vars.len());
    for g in vars.chunks(group.clamp(1, MAX_DIRECTIONS)) {
        let (values, cols) = direct_run(p, g)?;
        base.get_or_insert(values);
        columns.extend(cols);
    }
    let base = match base {
        Some(b) => b,
        None => outputs(p.clone(), |x| x)?.0,
    };
    Ok(assemble(vars, base, columns))
}

/// The functions' values alone (one `f64` simulation): a [`Gradients`] with no
/// variables and empty gradient vectors.
pub fn values(p: &Params<f64>) -> Result<Gradients, SolveError> {
    Ok(assemble(Vec::new(), outputs(p.clone(), |x| x)?.0, Vec::new()))
}

/// The method that [`gradients_of`] runs for `method` on `p`: reverse mode takes the
/// direct method where the sums run on the tree (`biot_savart.method = "tree"`),
/// every other method itself.
pub fn method_run(p: &Params<f64>, method: Method) -> Method {
    if method == Method::Adjoint && p.biot_savart.method.for_derivatives() == FarMethod::Tree {
        Method::Direct
    } else {
        method
    }
}

/// Values and gradients of all functions with respect to every design variable.
pub fn gradients(p: &Params<f64>, method: Method) -> Result<Gradients, SolveError> {
    gradients_of(p, method, design_variables(p))
}

/// Values and gradients of all functions with respect to `vars` alone (some of
/// [`design_variables`], each at most once, in any order): the runs differentiate only those, so one
/// variable costs one direct run of width 2, one dual run or three simulations,
/// whatever the number of variables the case has. Each column is the one
/// [`gradients`] gives for that variable.
pub fn gradients_of(p: &Params<f64>, method: Method, vars: Vec<DesignVariable>) -> Result<Gradients, SolveError> {
    // Under `auto` and `mixed` the tangents and dual numbers run direct sums, so the
    // simulations differenced and the centre run do too (differences of
    // mixed-precision sums would difference their rounding).
    let mut direct = p.clone();
    direct.biot_savart.method = p.biot_savart.method.for_derivatives();
    let p = &direct;
    let method = method_run(p, method);
    if method == Method::Direct {
        return direct_in_groups(p, vars, MAX_DIRECTIONS);
    }
    if method == Method::Adjoint {
        return adjoint_gradients(p, vars);
    }
    let runs: Vec<(Outputs, Outputs)> =
        vars.par_iter()
            .map(|v| match method {
                Method::Direct | Method::Adjoint => unreachable!("handled above"),
                Method::Dual => {
                    let seeded = p.map_morphing(|mode, i, &x| {
                        Dual64::new(x, if mode == v.mode && i == v.coefficient.index() { 1.0 } else { 0.0 })
                    });
                    outputs(seeded, |x| x.eps * v.scale)
                }
                Method::FiniteDifference { step: h } => {
                    let shifted = |s: f64| {
                        p.map_morphing(|mode, i, &x| {
                            if mode == v.mode && i == v.coefficient.index() { x + s * h * v.scale } else { x }
                        })
                    };
                    let (plus, minus) = (outputs(shifted(1.0), |x| x)?.0, outputs(shifted(-1.0), |x| x)?.0);
                    let d = |a: f64, b: f64| (a - b) / (2.0 * h);
                    let column = Outputs {
                        means: std::array::from_fn(|k| d(plus.means[k], minus.means[k])),
                        ks: plus.ks.iter().zip(&minus.ks).map(|(a, b)| (a.0, d(a.1, b.1))).collect(),
                    };
                    Ok((Outputs { means: [0.0; 4], ks: Vec::new() }, column))
                }
            })
            .collect::<Result<_, SolveError>>()?;
    // Values: the dual runs carry them; differences need the centre run.
    let base = match (method, runs.first()) {
        (Method::Dual, Some((values, _))) => values.clone(),
        _ => outputs(p.clone(), |x| x)?.0,
    };
    let columns: Vec<Outputs> = runs.into_iter().map(|(_, c)| c).collect();
    Ok(assemble(vars, base, columns))
}

/// The gradients from the centre values and one column per variable.
fn assemble(vars: Vec<DesignVariable>, base: Outputs, columns: Vec<Outputs>) -> Gradients {
    let grad = |k: usize| Function { value: base.means[k], gradient: columns.iter().map(|c| c.means[k]).collect() };
    let ks = base
        .ks
        .iter()
        .enumerate()
        .map(|(i, &(step, value))| (step, Function { value, gradient: columns.iter().map(|c| c.ks[i].1).collect() }))
        .collect();
    Gradients { variables: vars, cl: grad(0), ct: grad(1), cp: grad(2), efficiency: grad(3), ks }
}

/// [`Method::Adjoint`] along `vars`.
fn adjoint_gradients(p: &Params<f64>, vars: Vec<DesignVariable>) -> Result<Gradients, SolveError> {
    use super::real::Real;
    use reverse::{Recording, Rev};
    use std::cell::RefCell;
    let rec = Recording::start();
    let seeds = RefCell::new(vec![Rev::constant(0.0); vars.len()]);
    let seeded =
        p.map_morphing(|mode, i, &x| match vars.iter().position(|v| v.mode == mode && v.coefficient.index() == i) {
            Some(k) => {
                let x = rec.input(x);
                seeds.borrow_mut()[k] = x;
                x
            }
            None => Rev::constant(x),
        });
    let mut sim = Simulation::new(seeded);
    let m = sim.run()?;
    let chord = p.wing.root_chord_m;
    let from = p.time.average_from;
    let base = Outputs {
        means: [m.cl, m.ct, m.cp, m.efficiency].map(|x| x.value()),
        ks: sim.history()[from..].iter().map(|s| (s.step, s.ks_m.value() / chord)).collect(),
    };
    drop(sim);
    let Some(adj) = rec.finish([m.cl, m.ct, m.cp], &seeds.into_inner()) else {
        // The run outgrew the tape's indices (2^32 variables), or its record has a
        // hole: the direct method.
        return direct_in_groups(p, vars, MAX_DIRECTIONS);
    };
    let ks = ks_columns(p, &vars);
    let (ct, cp) = (m.ct.value(), m.cp.value());
    let columns = vars
        .iter()
        .zip(adj)
        .zip(ks)
        .map(|((v, [dl, dt, dp]), ks)| {
            // η = C_T / C_P, differentiated as the tangent's division is.
            let inv = 1.0 / cp;
            let de = (dt - ct * inv * dp) * inv;
            Outputs { means: [dl, dt, dp, de].map(|d| d * v.scale), ks }
        })
        .collect();
    Ok(assemble(vars, base, columns))
}

/// KS's derivatives over the averaging window along each of `vars` (per case unit):
/// the geometry alone in tangents, no flow.
fn ks_columns(p: &Params<f64>, vars: &[DesignVariable]) -> Vec<Vec<(usize, f64)>> {
    let mut out = Vec::with_capacity(vars.len());
    for g in vars.chunks(MAX_DIRECTIONS) {
        out.extend(match g.len() {
            0..=4 => ks_group::<4>(p, g),
            5..=8 => ks_group::<8>(p, g),
            9..=16 => ks_group::<16>(p, g),
            _ => ks_group::<MAX_DIRECTIONS>(p, g),
        });
    }
    out
}

/// [`ks_columns`] for at most `N` variables.
fn ks_group<const N: usize>(p: &Params<f64>, vars: &[DesignVariable]) -> Vec<Vec<(usize, f64)>> {
    let chord = p.wing.root_chord_m;
    let ks = super::solver::ks_steps(seeded_tangents::<N>(p, vars), p.time.average_from);
    vars.iter()
        .enumerate()
        .map(|(k, v)| ks.iter().map(|(step, x)| (*step, x.d[k] * v.scale / chord)).collect())
        .collect()
}

/// The per-step modal sensitivity (the content of the paper's Figs 10–12).
#[derive(Clone, Debug, PartialEq)]
pub struct ModalSensitivity {
    /// Steps j = 0..=steps.
    pub steps: Vec<usize>,
    /// `d[mode][j] = [dC_L, dC_T, dC_P, dη]` with respect to the modal coordinate of
    /// `mode` at step j alone, per radian (twists) or per root chord (bends).
    pub d: Vec<Vec<[f64; 4]>>,
    /// `dcl_step[mode][j][i]`: d C_L(step i) / d q_mode(step j), same units.
    pub dcl_step: Vec<Vec<Vec<f64>>>,
}

/// Differentiate with respect to each mode's coordinate at each step separately:
/// Eq 14's dG/dx^j in modal coordinates, and Fig. 12's dC_L(i)/dθ1(j). The direct
/// method, with direction `j` seeded at step `j` alone: per mode one run per 32
/// steps (8 runs for the paper's 51 steps).
pub fn modal_sensitivity(p: &Params<f64>) -> Result<ModalSensitivity, SolveError> {
    use tangent::Tangent;
    const W: usize = MAX_DIRECTIONS;
    let steps: Vec<usize> = (0..=p.time.steps).collect();
    let lifted = p.map_morphing(|_, _, &x| Tangent::<W>::constant(x));
    let chord = p.wing.root_chord_m;
    let jobs: Vec<(Mode, usize)> =
        Mode::ALL.into_iter().flat_map(|m| (0..steps.len()).step_by(W).map(move |j0| (m, j0))).collect();
    let results: Vec<Vec<([f64; 4], Vec<f64>)>> = jobs
        .par_iter()
        .map(|&(mode, j0)| {
            let zero = Tangent::<W>::constant(0.0);
            let offsets: Vec<[Tangent<W>; 4]> = (0..steps.len().min(j0 + W))
                .map(|j| {
                    let mut dq = [zero; 4];
                    if j >= j0 {
                        dq[mode.index()] = Tangent::seeded(0.0, j - j0);
                    }
                    dq
                })
                .collect();
            let mut sim = Simulation::with_offsets(lifted.clone(), offsets);
            let m = sim.run()?;
            let unit = if mode.is_twist() { 1.0 } else { chord };
            Ok((0..W.min(steps.len() - j0))
                .map(|k| {
                    let d = [m.cl.d[k], m.ct.d[k], m.cp.d[k], m.efficiency.d[k]].map(|x| x * unit);
                    (d, sim.history().iter().map(|s| s.cl.d[k] * unit).collect())
                })
                .collect())
        })
        .collect::<Result<_, SolveError>>()?;
    let mut d: Vec<Vec<[f64; 4]>> = vec![Vec::new(); 4];
    let mut dcl_step: Vec<Vec<Vec<f64>>> = vec![Vec::new(); 4];
    for (&(mode, _), columns) in jobs.iter().zip(results) {
        for (dd, per_step) in columns {
            d[mode.index()].push(dd);
            dcl_step[mode.index()].push(per_step);
        }
    }
    Ok(ModalSensitivity { steps, d, dcl_step })
}

/// [`modal_sensitivity`] by dual numbers, one run per mode and step (4 x (steps + 1)
/// runs): the reference the direct method is tested against.
pub fn modal_sensitivity_dual(p: &Params<f64>) -> Result<ModalSensitivity, SolveError> {
    let steps: Vec<usize> = (0..=p.time.steps).collect();
    let lifted = p.map_morphing(|_, _, &x| Dual64::from_re(x));
    let chord = p.wing.root_chord_m;
    let jobs: Vec<(Mode, usize)> = Mode::ALL.into_iter().flat_map(|m| steps.iter().map(move |&j| (m, j))).collect();
    let results: Vec<([f64; 4], Vec<f64>)> = jobs
        .par_iter()
        .map(|&(mode, j)| {
            let mut dq = [Dual64::from_re(0.0); 4];
            dq[mode.index()] = Dual64::new(0.0, 1.0);
            let mut sim = Simulation::with_offset(lifted.clone(), (j, dq));
            let m = sim.run()?;
            let unit = if mode.is_twist() { 1.0 } else { chord };
            let d = [m.cl.eps, m.ct.eps, m.cp.eps, m.efficiency.eps].map(|x| x * unit);
            let per_step = sim.history().iter().map(|s| s.cl.eps * unit).collect();
            Ok((d, per_step))
        })
        .collect::<Result<_, SolveError>>()?;
    let n = steps.len();
    let mut d: Vec<Vec<[f64; 4]>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    let mut dcl_step: Vec<Vec<Vec<f64>>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    for (k, (dd, per_step)) in results.into_iter().enumerate() {
        d[k / n].push(dd);
        dcl_step[k / n].push(per_step);
    }
    Ok(ModalSensitivity { steps, d, dcl_step })
}
