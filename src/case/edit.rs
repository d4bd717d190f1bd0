//! Typed edits of a case: what the study carries from one row's optimum into the next
//! row's case, and the case at a design point of the optimizer (used by the CLI and
//! the window alike).

use super::{BendCase, Case, TwistCase};
use crate::core::optimize::Problem;
use crate::core::params::Mode;
use anyhow::Result;

/// `n` spline knots sampling `amp sin(2π t/T + phase)` at t/T = k/n.
pub fn sinusoid_knots(amp: f64, phase_deg: f64, n: usize) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    (0..n).map(|k| amp * (tau * k as f64 / n as f64 + phase_deg.to_radians()).sin()).collect()
}

/// The bound on mode `m`'s amplitude or knots in `case`'s `[optimize]` section (deg or
/// chords; Table 1 by default).
pub fn mode_bound(case: &Case, m: Mode) -> f64 {
    let o = &case.optimize;
    [o.twist1_bound_deg, o.twist2_bound_deg, o.bend1_bound_chords, o.bend2_bound_chords][m.index()]
}

/// Mode `m`'s schedule fields in `case`: (amplitude, phase, knots).
pub fn schedule_fields(case: &mut Case, m: Mode) -> (&mut Option<f64>, &mut Option<f64>, &mut Option<Vec<f64>>) {
    let mo = &mut case.morphing;
    match m {
        Mode::Twist1 => (&mut mo.twist1.amplitude_deg, &mut mo.twist1.phase_deg, &mut mo.twist1.knots_deg),
        Mode::Twist2 => (&mut mo.twist2.amplitude_deg, &mut mo.twist2.phase_deg, &mut mo.twist2.knots_deg),
        Mode::Bend1 => (&mut mo.bend1.amplitude_chords, &mut mo.bend1.phase_deg, &mut mo.bend1.knots_chords),
        Mode::Bend2 => (&mut mo.bend2.amplitude_chords, &mut mo.bend2.phase_deg, &mut mo.bend2.knots_chords),
    }
}

/// Copy the schedules of `from` into `into` for every mode `into` schedules, converting
/// a sinusoid into a spline's knots (sampled at t/T = k/n) where the kinds differ; a
/// mode `from` does not schedule, or a spline where `into` wants a sinusoid, is left.
pub fn carry_schedules(from: &Case, into: &mut Case) {
    fn twist(f: &TwistCase, t: &mut TwistCase) {
        match (&f.knots_deg, f.amplitude_deg, t.knots_deg.as_mut()) {
            (Some(k), _, Some(tk)) if k.len() == tk.len() => tk.clone_from(k),
            (None, Some(a), Some(tk)) => *tk = sinusoid_knots(a, f.phase_deg.unwrap_or(0.0), tk.len()),
            (None, Some(a), None) if t.amplitude_deg.is_some() => {
                t.amplitude_deg = Some(a);
                t.phase_deg = f.phase_deg;
            }
            _ => {}
        }
    }
    fn bend(f: &BendCase, t: &mut BendCase) {
        match (&f.knots_chords, f.amplitude_chords, t.knots_chords.as_mut()) {
            (Some(k), _, Some(tk)) if k.len() == tk.len() => tk.clone_from(k),
            (None, Some(a), Some(tk)) => *tk = sinusoid_knots(a, f.phase_deg.unwrap_or(0.0), tk.len()),
            (None, Some(a), None) if t.amplitude_chords.is_some() => {
                t.amplitude_chords = Some(a);
                t.phase_deg = f.phase_deg;
            }
            _ => {}
        }
    }
    twist(&from.morphing.twist1, &mut into.morphing.twist1);
    twist(&from.morphing.twist2, &mut into.morphing.twist2);
    bend(&from.morphing.bend1, &mut into.morphing.bend1);
    bend(&from.morphing.bend2, &mut into.morphing.bend2);
}

/// `case` with the variables of `problem` (made from it) set to `x` (case units),
/// validated.
pub fn case_at(case: &Case, problem: &Problem, x: &[f64]) -> Result<Case> {
    Ok(Case::from_toml_str(&case.to_toml_string(), "optimum", &design_sets(problem, x))?)
}

/// [`case_at`] without the validation: a design the case's checks refuse (say, a bend
/// that folds a short wing too far), to be written for the user to see.
pub fn case_at_unchecked(case: &Case, problem: &Problem, x: &[f64]) -> Result<Case> {
    Ok(Case::from_toml_str_unchecked(&case.to_toml_string(), "optimum", &design_sets(problem, x))?)
}

/// The `--set` overrides that put `x` into a case (numbers in Rust's shortest
/// round-trip form, which TOML reads back as the same float: `1e300`, `45.0`).
fn design_sets(problem: &Problem, x: &[f64]) -> Vec<String> {
    let mut sets = Vec::new();
    let d = problem.design_at(x);
    for (k, v) in problem.design.iter().enumerate() {
        match v.name.split_once('[') {
            None => sets.push(format!("morphing.{}={:?}", v.name, d[k])),
            Some((base, _)) => {
                let knots: Vec<String> = problem
                    .design
                    .iter()
                    .zip(&d)
                    .filter(|(w, _)| w.name.starts_with(&format!("{base}[")))
                    .map(|(_, x)| format!("{x:?}"))
                    .collect();
                let s = format!("morphing.{base}=[{}]", knots.join(", "));
                if !sets.contains(&s) {
                    sets.push(s);
                }
            }
        }
    }
    sets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoid_carries_into_spline_knots() {
        let text = "[wing]\naspect_ratio = 6.0\n[flight]\nreduced_frequency = 0.75\n[flapping]\namplitude_deg = 45.0\n\
                    [morphing.twist1]\namplitude_deg = 40.0\nphase_deg = 90.0\n";
        let from = Case::from_toml_str(text, "from", &[]).expect("case");
        let mut into = Case::from_toml_str(text, "into", &["morphing.twist1={knots_deg=[0,0,0,0]}".into()]).expect("c");
        into.morphing.bend1.knots_chords = Some(vec![0.1; 4]);
        carry_schedules(&from, &mut into);
        let k = into.morphing.twist1.knots_deg.expect("knots");
        // 40 sin(2π k/4 + 90°) = 40 cos(π k/2): 40, 0, −40, 0.
        for (got, want) in k.iter().zip([40.0, 0.0, -40.0, 0.0]) {
            assert!((got - want).abs() < 1e-12, "{k:?}");
        }
        assert_eq!(into.morphing.bend1.knots_chords, Some(vec![0.1; 4]), "a mode `from` lacks is left");
    }
}
