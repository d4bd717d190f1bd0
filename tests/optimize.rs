//! Morphing optimization (paper Sec. V) on coarse versions of the table cases.
#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;
use flapwing::core::optimize::{CONSTRAINT_TOLERANCE, Problem, Settings, optimize, optimize_with};
use flapwing::core::solver::SolveError;

const COARSE: [&str; 4] = ["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"];

/// Table 3 row 2 (k = 0.75, first twist as a sinusoid): the optimum is feasible and
/// more efficient than the baseline, with the amplitude pushed towards its 45° bound
/// as in the paper (which found 45° sin(ωt + 1.33)).
#[test]
fn twist_sinusoid_beats_the_baseline_at_k075() {
    let problem = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let outcome = optimize(&problem, &problem.start(), 40, &mut |_| {});
    let best = &outcome.history[outcome.best.expect("a feasible design")];
    assert!(best.violation <= CONSTRAINT_TOLERANCE);
    // The lift constraint is relative to the baseline's: (C_L0 − C_L)/C_L0 ≤ tolerance.
    assert!(best.g.cl.value >= problem.baseline.cl * (1.0 - CONSTRAINT_TOLERANCE));
    assert!(
        best.efficiency() > problem.baseline.efficiency + 0.1,
        "{} vs {}",
        best.efficiency(),
        problem.baseline.efficiency
    );
    let amplitude = problem.design_at(&best.x)[0];
    assert!(amplitude > 30.0 && amplitude <= 45.0 + 1e-3, "amplitude {amplitude}");
}

/// An infeasible start (a bending amplitude whose tip deflection breaks a tightened KS
/// limit) ends feasible: the optimizer pulls the deflection back under the limit.
#[test]
fn infeasible_start_ends_feasible() {
    let mut sets = COARSE.to_vec();
    sets.extend(["ks.limit_chords=0.05", "morphing.bend1.amplitude_chords=0.5"]);
    let problem = Problem::new(shipped("table3-row3.toml", &sets)).expect("problem");
    let start = problem.evaluate(&problem.start()).expect("start runs");
    assert!(start.violation > 0.01, "the start must be infeasible: {}", start.violation);
    let outcome = optimize(&problem, &problem.start(), 40, &mut |_| {});
    let best = &outcome.history[outcome.best.expect("a feasible design")];
    let amplitude = problem.design_at(&best.x)[0];
    assert!(amplitude < 0.5, "bend amplitude {amplitude}");
}

/// The sin/cos variables' gradients (the direct method's amplitude and phase gradients
/// through the chain rule of A = √(a² + b²), φ = atan2(b, a)) against central
/// differences of the same evaluations, step 1e-5 deg: 1e-6 relative, as the direct
/// method against differences. At zero amplitude the phase gradient vanishes (the
/// amplitude/phase parametrisation cannot turn there) while the cos part's does not.
#[test]
fn sin_cos_gradients_match_differences_and_live_at_zero_amplitude() {
    let p = shipped("table3-row2.toml", &COARSE);
    let problem = Problem::new(p.clone()).expect("problem");
    let names: Vec<&str> = problem.variables.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["twist1.sin_deg", "twist1.cos_deg"]);
    let x = [12.0, -7.0];
    let e = problem.evaluate(&x).expect("runs");
    let h = 1e-5;
    for k in 0..2 {
        let shifted = |s: f64| {
            let mut y = x;
            y[k] += s * h;
            problem.evaluate(&y).expect("runs")
        };
        let (plus, minus) = (shifted(1.0), shifted(-1.0));
        for (name, d, fd) in [
            ("efficiency", e.g.efficiency.gradient[k], (plus.efficiency() - minus.efficiency()) / (2.0 * h)),
            ("CL", e.g.cl.gradient[k], (plus.g.cl.value - minus.g.cl.value) / (2.0 * h)),
        ] {
            assert!((d - fd).abs() < 1e-6 * d.abs().max(1e-6), "{name} d/d{}: {d} vs {fd}", names[k]);
        }
    }
    // At zero amplitude: the phase gradient is zero, the sin/cos ones are not.
    let polar = Problem::with_settings(p, Settings { sin_cos: false, ..Settings::default() }).expect("problem");
    let zero = polar.evaluate(&[0.0, 60.0]).expect("runs");
    assert_eq!(zero.g.efficiency.gradient[1], 0.0, "phase gradient at zero amplitude");
    let z = problem.evaluate(&[0.0, 0.0]).expect("runs");
    assert!(z.g.efficiency.gradient.iter().all(|d| d.abs() > 1e-4), "{:?}", z.g.efficiency.gradient);
}

/// `[optimize]` decides the problem: free variables (the others keep their values),
/// bounds, which constraints; a name that is not a design variable, and a sinusoid
/// half free under sin/cos, are refused with the key named.
#[test]
fn the_optimize_section_sets_variables_bounds_and_constraints() {
    use flapwing::case::Case;
    let text = std::fs::read_to_string(format!("{}/assets/cases/table3-row4.toml", env!("CARGO_MANIFEST_DIR")))
        .expect("shipped case");
    let mut sets: Vec<String> = COARSE.iter().map(|s| s.to_string()).collect();
    sets.extend([
        "optimize.variables=[\"twist1.amplitude_deg\", \"twist1.phase_deg\"]".to_string(),
        "optimize.twist1_bound_deg=20".to_string(),
        "optimize.min_thrust=\"none\"".to_string(),
        "morphing.bend1.amplitude_chords=0.05".to_string(),
    ]);
    let case = Case::from_toml_str(&text, "row4", &sets).expect("valid");
    let problem =
        Problem::with_settings(case.resolve().expect("resolves"), case.optimize_settings().expect("settings"))
            .expect("problem");
    assert_eq!(problem.variables.len(), 2, "bend1 is fixed");
    assert_eq!(problem.settings.thrust, flapwing::core::optimize::Limit::None);
    let outcome = optimize(&problem, &problem.start(), 25, &mut |_| {});
    let best = &outcome.history[outcome.best.expect("a feasible design")];
    let d = problem.design_at(&best.x);
    // twist1 amplitude, phase, bend1 amplitude, phase (design order).
    assert!(d[0] <= 20.0 * (1.0 + 1e-6) + 1e-6, "amplitude {} within the section's bound", d[0]);
    assert!(d[0] > 5.0, "the twist moved: {}", d[0]);
    // (The phase went through radians and back: roundoff.)
    assert!((d[2] - 0.05).abs() < 1e-12 && (d[3] - 60.0).abs() < 1e-9, "the fixed bend keeps its values: {d:?}");
    for (set, says) in [
        ("optimize.variables=[\"twist3.amplitude_deg\"]", "optimize.variables: `twist3.amplitude_deg` is not"),
        ("optimize.variables=[\"twist1.amplitude_deg\"]", "free both or neither"),
        ("optimize.variables=[\"twist1.phase_deg\"]", "free both or neither"),
    ] {
        let case = Case::from_toml_str(&text, "row4", &[set.to_string()]).expect("valid syntax");
        let err =
            Problem::with_settings(case.resolve().expect("resolves"), case.optimize_settings().expect("settings"))
                .expect_err("refused")
                .to_string();
        assert!(err.contains(says), "{err}");
    }
    let err = Case::from_toml_str(&text, "row4.toml", &["optimize.sinusoids=\"polar\"".to_string()])
        .expect_err("refused")
        .to_string();
    assert!(err.contains("row4.toml") && err.contains("optimize.sinusoids"), "{err}");
}

/// `optimize.ftol_rel` and `optimize.xtol_rel` are SLSQP's stopping tolerances: they
/// only decide when it stops (the crate's own accuracy is fixed; the tolerances enter
/// its stop tests and ours), so a looser one takes the same points, bit for bit, and
/// stops sooner. Table 3 row 4 on the coarse lattice, in this test's first run:
/// `ftol_rel` 1e-7 (the default) took 13 iterations and 14 gradient runs, 1e-3 11 and
/// 12, both at η = 0.41556; 1e-3 saves only two runs because the stop test runs only
/// at accepted steps feasible within the constraint tolerance, and the steps before
/// were not. `xtol_rel` = 0.5 stops at the first feasible step that follows another
/// accepted one. Values outside (0, 1) and NaN are refused with the key named.
#[test]
fn a_looser_tolerance_stops_sooner_on_the_same_path() {
    use flapwing::case::Case;
    use flapwing::core::optimize::Status;
    let text = std::fs::read_to_string(format!("{}/assets/cases/table3-row4.toml", env!("CARGO_MANIFEST_DIR")))
        .expect("shipped case");
    let run = |set: &str| {
        let mut sets: Vec<String> = COARSE.iter().map(|s| s.to_string()).collect();
        sets.push(set.to_string());
        let case = Case::from_toml_str(&text, "row4.toml", &sets).expect("valid");
        let problem =
            Problem::with_settings(case.resolve().expect("resolves"), case.optimize_settings().expect("settings"))
                .expect("problem");
        let outcome = optimize(&problem, &problem.start(), 40, &mut |_| {});
        let best = outcome.history[outcome.best.expect("a feasible design")].efficiency();
        (outcome, best)
    };
    let (tight, tight_eta) = run("optimize.ftol_rel=1e-7");
    let converged = |o: &flapwing::core::optimize::Outcome, why: &str| {
        assert!(matches!(&o.status, Status::Converged(w) if w == why), "{:?}, not {why}", o.status);
    };
    converged(&tight, "FtolReached");
    for (set, why) in [("optimize.ftol_rel=1e-3", "FtolReached"), ("optimize.xtol_rel=0.5", "XtolReached")] {
        let (loose, loose_eta) = run(set);
        converged(&loose, why);
        assert!(
            loose.gradients < tight.gradients,
            "{set}: {} gradient runs against {}",
            loose.gradients,
            tight.gradients
        );
        assert!(loose.history.len() < tight.history.len(), "{set}");
        for (k, (a, b)) in loose.history.iter().zip(&tight.history).enumerate() {
            assert_eq!(a.x, b.x, "{set}: point {k} left the tight run's path");
        }
        // The best of the first points of the tight run's history.
        assert!(loose_eta <= tight_eta, "{set}: {loose_eta} above the tight optimum {tight_eta}");
        if why == "FtolReached" {
            // What a stop leaves is of the order of the last step's gain (SLSQP's steps
            // shrink faster than linearly near the end): within five times 1e-3.
            assert!(loose_eta > tight_eta * (1.0 - 5e-3), "{set}: {loose_eta} against {tight_eta}");
        }
    }
    for (key, value) in [
        ("optimize.ftol_rel", "0"),
        ("optimize.ftol_rel", "1.5"),
        ("optimize.ftol_rel", "nan"),
        ("optimize.xtol_rel", "1"),
        ("optimize.xtol_rel", "-1e-4"),
    ] {
        let err =
            Case::from_toml_str(&text, "row4.toml", &[format!("{key}={value}")]).expect_err("refused").to_string();
        assert!(err.contains("row4.toml") && err.contains(key) && err.contains("between 0 and 1"), "{err}");
    }
}

/// The first bending mode moves the tip by its amplitude (B1 = s²), so Table 1's
/// bend1 bound of 0.7c is the KS limit w_max = 0.7c (Eq 34): the paper's "intermediate
/// time steps [of a spline] will be limited by the KS function" needs that. At 0.7c
/// the largest KS_i is positive but within the aggregate's conservatism ln(nodes)/ρ_KS
/// (it is at least max deflection − w_max = 0); at 0.6c it is negative.
#[test]
fn bend1_bound_reaches_the_deflection_limit() {
    let max_ks = |amplitude: &str| {
        let mut sets = COARSE.to_vec();
        let set = format!("morphing.bend1.amplitude_chords={amplitude}");
        sets.push(&set);
        let (_, sim) = common::run(shipped("table2-row3.toml", &sets));
        sim.history().iter().map(|s| s.ks_m).fold(f64::NEG_INFINITY, f64::max)
    };
    // Coarse lattice: 5 x 7 = 35 body-frame nodes, ρ_KS = 150 per chord (c = 1 m).
    let conservatism = (35f64).ln() / 150.0;
    let at_bound = max_ks("0.7");
    assert!(at_bound > 0.0 && at_bound <= conservatism + 1e-12, "KS at 0.7c: {at_bound}");
    let below = max_ks("0.6");
    assert!(below < 0.0, "KS at 0.6c: {below}");
}

/// NLopt's SLSQP asks for gradients at the start and at each line search's full step
/// only: after a backtrack, the shorter trial points get plain simulations (one run
/// instead of a gradient run), with the gradient run's values at the same point; the
/// accepted one gets its gradients added to its entry. Fewer iterations than gradient
/// runs once a full step was rejected.
#[test]
fn trial_points_are_plain_simulations() {
    // Coarse Table 3 row 3 (bending alone at k = 0.75) backtracks in its line searches.
    let problem = Problem::new(shipped("table3-row3.toml", &COARSE)).expect("problem");
    let outcome = optimize(&problem, &problem.start(), 40, &mut |_| {});
    assert!(outcome.simulations > 0, "no backtrack: the test needs one");
    assert!(outcome.iterations < outcome.gradients, "{outcome:?}");
    let plain: Vec<_> = outcome.history.iter().filter(|e| !e.gradient).collect();
    assert!(!plain.is_empty(), "no trial point left plain: the test needs one");
    for e in &outcome.history {
        let n = if e.gradient { problem.variables.len() } else { 0 };
        assert_eq!(e.g.efficiency.gradient.len(), n);
        assert!(e.g.ks.iter().all(|(_, f)| f.gradient.len() == n));
    }
    // A trial point's values against a gradient run there: the same simulation in
    // other arithmetic (the tangent kernel orders its operations differently), so
    // equal to roundoff amplified by the march, well within 1e-9.
    let t = plain[0];
    let full = problem.evaluate(&t.x).expect("runs");
    for (a, b) in [(t.efficiency(), full.efficiency()), (t.g.cl.value, full.g.cl.value), (t.violation, full.violation)]
    {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-3), "{a} vs {b}");
    }
}

/// A simulation that fails at a trial point (here SLSQP's first full step, standing
/// in for a design the solver cannot run) is NaN to SLSQP, which steps back from it:
/// the optimization goes on, keeps the failure with its reason, and ends as it would
/// have without it, feasible and well above the baseline (coarse Table 3 row 2, as in
/// `twist_sinusoid_beats_the_baseline_at_k075`).
#[test]
fn a_design_that_cannot_be_simulated_is_stepped_back_from() {
    let problem = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let calls = std::cell::Cell::new(0);
    let failed_with_gradient = std::cell::Cell::new(false);
    let evaluate = |x: &[f64], gradient: bool| {
        calls.set(calls.get() + 1);
        if calls.get() == 2 {
            failed_with_gradient.set(gradient);
            return Err(SolveError::NonFinite { step: 7, what: "circulation" });
        }
        problem.evaluate_as(x, gradient)
    };
    let outcome = optimize_with(&problem, &problem.start(), 40, &mut |_| {}, &|| false, &evaluate);
    assert_eq!(outcome.failures.len(), 1, "{:?}", outcome.failures);
    let (failed, why) = &outcome.failures[0];
    assert_eq!(why, "step 7: non-finite circulation (the design or the time step is unphysical)");
    assert!(outcome.history.iter().all(|e| &e.x != failed), "the failed point is in the history");
    let best = &outcome.history[outcome.best.expect("a feasible design")];
    assert!(best.violation <= CONSTRAINT_TOLERANCE);
    let undisturbed = optimize(&problem, &problem.start(), 40, &mut |_| {});
    let reference = undisturbed.history[undisturbed.best.expect("a feasible design")].efficiency();
    // Both end by NLopt's ftol_rel (1e-7) at the same optimum (measured: 0.41291762
    // against 0.41291766); 1e-5 leaves room for a different path's last step, and is
    // far below the gain over the baseline (about 0.11).
    assert!(
        (best.efficiency() - reference).abs() < 1e-5 * reference,
        "{} against {reference} without the failure",
        best.efficiency()
    );
    assert!(reference > problem.baseline.efficiency + 0.1, "{reference} vs {}", problem.baseline.efficiency);
    assert!(failed_with_gradient.get(), "the failed evaluation was not SLSQP's first full step");
}

/// When the optimum lies where the simulation fails (twist amplitudes above 30° fail
/// here; coarse Table 3 row 2's optimum is near 45°), SLSQP keeps stepping back from
/// the failing points until its evaluation limit: no crash, every failure kept, none
/// of them in the history, and the best feasible design so far reported.
#[test]
fn an_optimum_that_cannot_be_simulated_ends_at_the_best_feasible_design_so_far() {
    let problem = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let fails = |x: &[f64]| x[0].hypot(x[1]) > 30.0;
    let evaluate = |x: &[f64], gradient: bool| {
        if fails(x) {
            return Err(SolveError::NonFinite { step: 7, what: "circulation" });
        }
        problem.evaluate_as(x, gradient)
    };
    let outcome = optimize_with(&problem, &problem.start(), 30, &mut |_| {}, &|| false, &evaluate);
    assert!(!outcome.failures.is_empty(), "SLSQP never reached the failing region: the test needs it");
    assert!(outcome.failures.iter().all(|(x, _)| fails(x)), "a failure outside the failing region");
    assert!(outcome.history.iter().all(|e| !fails(&e.x)), "a failed point in the history");
    let best = outcome.best.expect("the start is feasible");
    let feasible = outcome.history.iter().filter(|e| e.violation <= CONSTRAINT_TOLERANCE);
    let top = feasible.map(|e| e.efficiency()).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(outcome.history[best].efficiency(), top);
    assert!(outcome.at_evaluation_limit(), "{}", outcome.status);
}

/// KS_i is constrained at every step of the averaging window, but its last when the
/// window spans whole periods (KS there repeats the first step's, the morphing being
/// periodic): the paper's window 10..=50 at 40 steps a period constrains steps
/// 10..=49; a half-period window keeps its last step.
#[test]
fn the_deflection_constraint_covers_the_window() {
    let paper = Problem::new(shipped("table3-row2.toml", &[])).expect("problem");
    assert_eq!(paper.deflection_steps(), (10..50).collect::<Vec<_>>());
    let half = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let t = &half.params.time;
    assert!(!(t.steps - t.average_from).is_multiple_of(t.steps_per_period), "the window must not be whole periods");
    assert_eq!(half.deflection_steps(), (t.average_from..=t.steps).collect::<Vec<_>>());
    // The two steps a whole window's ends share give the same KS (periodic morphing).
    let mut twisted = paper.start();
    twisted[0] = 30.0;
    let e = paper.evaluate_value(&twisted).expect("runs");
    let (first, middle, last) = (&e.g.ks[0], &e.g.ks[e.g.ks.len() / 2], &e.g.ks[e.g.ks.len() - 1]);
    assert_eq!((first.0, last.0), (10, 50));
    // The same body-frame shape at t and t + T, up to the roundoff of the schedule's
    // sin(ωt) one period apart (about 1e-15 relative; KS in chords is of order 0.1).
    assert!(
        (first.1.value - last.1.value).abs() < 1e-12,
        "KS at steps 10 and 50: {} vs {}",
        first.1.value,
        last.1.value
    );
    assert!(
        (first.1.value - middle.1.value).abs() > 1e-3,
        "KS does not vary over the window: the check above proves nothing"
    );
    let none = Problem::with_settings(paper.params.clone(), Settings { deflection: false, ..Settings::default() })
        .expect("problem");
    assert!(none.deflection_steps().is_empty());
}

/// Settings made in code get the checks a case file's keys get: each bad value is
/// refused naming its `[optimize]` key, and the good ones still set up.
#[test]
fn settings_out_of_range_are_refused_by_key() {
    use flapwing::core::optimize::{Limit, OptimizeError};
    let params = shipped("table3-row2.toml", &COARSE);
    let bad: [(&str, Settings); 7] = [
        ("ftol_rel", Settings { ftol_rel: 0.0, ..Settings::default() }),
        ("ftol_rel", Settings { ftol_rel: f64::NAN, ..Settings::default() }),
        ("xtol_rel", Settings { xtol_rel: 1.0, ..Settings::default() }),
        ("twist1_bound_deg", Settings { bounds: [-1.0, 20.0, 0.7, 0.3], ..Settings::default() }),
        ("bend2_bound_chords", Settings { bounds: [45.0, 20.0, 0.7, f64::INFINITY], ..Settings::default() }),
        ("min_lift", Settings { lift: Limit::AtLeast(f64::NAN), ..Settings::default() }),
        ("min_thrust", Settings { thrust: Limit::AtLeast(f64::NEG_INFINITY), ..Settings::default() }),
    ];
    for (want, settings) in bad {
        match Problem::with_settings(params.clone(), settings) {
            Err(e @ OptimizeError::Setting { key, .. }) => {
                assert_eq!(key, want);
                assert!(e.to_string().starts_with(&format!("optimize.{want}: ")), "{e}");
            }
            other => panic!("{want}: expected a refusal, got {:?}", other.map(|_| ())),
        }
    }
    let good = Settings { ftol_rel: 1e-3, xtol_rel: 0.5, lift: Limit::AtLeast(0.1), ..Settings::default() };
    assert!(Problem::with_settings(params, good).is_ok());
}

/// The shipped table rows have the paper's numbers of design variables: row 1 none,
/// rows 2 and 3 one sinusoid (2), row 4 two (4), row 5 first bending and twisting as
/// 7-knot splines (14), row 6 all four modes (28).
#[test]
fn shipped_rows_have_the_papers_design_variables() {
    for table in [2, 3] {
        assert!(Problem::new(shipped(&format!("table{table}-row1.toml"), &COARSE)).is_err(), "row 1 is the baseline");
        for (row, count) in [(2, 2), (3, 2), (4, 4), (5, 14), (6, 28)] {
            let problem = Problem::new(shipped(&format!("table{table}-row{row}.toml"), &COARSE)).expect("problem");
            assert_eq!(problem.variables.len(), count, "table {table} row {row}");
        }
    }
}

/// A start outside the bounds starts inside them, and says which variable was out:
/// a knot beyond its bound at the bound, a sinusoid's amplitude above its bound on
/// the bound with its phase kept.
#[test]
fn a_start_outside_the_bounds_is_clamped_and_named() {
    let problem = Problem::new(shipped(
        "table3-row4.toml",
        &[COARSE.as_slice(), &["morphing.twist1.amplitude_deg=60", "morphing.twist1.phase_deg=60"]].concat(),
    ))
    .expect("problem");
    let raw: Vec<f64> = problem.variables.iter().map(|v| v.value).collect();
    assert_eq!(problem.out_of_bounds(&raw), ["twist1.amplitude_deg = 60 is above its bound 45"]);
    let d = problem.design_at(&problem.start());
    assert!((d[0] - 45.0).abs() < 1e-9 && (d[1] - 60.0).abs() < 1e-9, "twist1 {} sin(wt + {})", d[0], d[1]);
    assert!(problem.out_of_bounds(&problem.start()).is_empty());
    // The amplitude comes back from its sine and cosine parts with roundoff
    // (hypot(50 cos 10°, 50 sin 10°) need not be 50); the message shows 50.
    let other = Problem::new(shipped(
        "table3-row2.toml",
        &[COARSE.as_slice(), &["morphing.twist1.amplitude_deg=50", "morphing.twist1.phase_deg=10"]].concat(),
    ))
    .expect("problem");
    let raw: Vec<f64> = other.variables.iter().map(|v| v.value).collect();
    assert_eq!(other.out_of_bounds(&raw), ["twist1.amplitude_deg = 50 is above its bound 45"]);
    // An optimum's amplitude may lie above its bound by what SLSQP's constraint
    // tolerance lets through (a²/45² − 1 ≤ 1e-6): Table 3 row 4's optimum at the
    // paper's resolution wrote 45.000000000210974, not reported; 45.0001 is, and the
    // limit is half that tolerance, relative (45 (1 + 4e-7) not reported, 45 (1 + 6e-7) reported).
    for (amplitude, reported) in
        [("45.000000000210974", false), ("45.000018", false), ("45.000027", true), ("45.0001", true)]
    {
        let written = Problem::new(shipped(
            "table3-row2.toml",
            &[
                COARSE.as_slice(),
                &[&format!("morphing.twist1.amplitude_deg={amplitude}"), "morphing.twist1.phase_deg=72.6"],
            ]
            .concat(),
        ))
        .expect("problem");
        let raw: Vec<f64> = written.variables.iter().map(|v| v.value).collect();
        assert_eq!(!written.out_of_bounds(&raw).is_empty(), reported, "amplitude {amplitude}");
    }
    let knots = Problem::new(shipped(
        "table3-row5.toml",
        &[COARSE.as_slice(), &["morphing.bend1.knots_chords=[0, 0.9, 0, 0, -0.2, 0, 0]"]].concat(),
    ))
    .expect("problem");
    let raw: Vec<f64> = knots.variables.iter().map(|v| v.value).collect();
    assert_eq!(knots.out_of_bounds(&raw), ["bend1.knots_chords[1] = 0.9 is outside its bounds [-0.7, 0.7]"]);
    let k = knots.variables.iter().position(|v| v.name == "bend1.knots_chords[1]").expect("the knot");
    assert_eq!(knots.start()[k], 0.7);
}

/// "One step" (`optimize_iterations` with 1): the run ends after exactly one accepted
/// SLSQP step, at the point a longer run reaches as its second iterate: the same
/// evaluations, in the same order, up to there.
#[test]
fn one_iteration_takes_exactly_one_accepted_step() {
    let problem = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let one = flapwing::core::optimize::optimize_iterations(&problem, &problem.start(), 40, 1, &mut |_| {}, &|| false);
    assert_eq!(one.iterations, 1, "{:?}", one.status);
    assert_eq!(one.status, flapwing::core::optimize::Status::IterationLimit);
    assert!(one.history.len() >= 2, "the start and the accepted step");
    let long = optimize(&problem, &problem.start(), 40, &mut |_| {});
    assert!(long.iterations > 1);
    // The same evaluations (a deterministic run) as the longer run, up to there.
    for (a, b) in one.history.iter().zip(&long.history) {
        assert_eq!(a.x, b.x);
    }
    // It moved: the accepted step is not the start.
    assert_ne!(one.history.last().expect("points").x, one.history[0].x);
}

/// The window's constraint margins are the constraints' values negated, named.
#[test]
fn constraint_margins_name_each_constraint() {
    let problem = Problem::new(shipped("table3-row2.toml", &COARSE)).expect("problem");
    let start = problem.evaluate_as(&problem.start(), false).expect("start");
    let margins = problem.constraint_margins(&start.x, &start.g);
    let names: Vec<&str> = margins.iter().map(|(n, _)| n.as_str()).collect();
    // Table 3: lift and thrust at least the baseline's, the KS deflection limit, and
    // the twist sinusoid's amplitude bound (sin_cos).
    assert_eq!(names, ["lift", "thrust", "deflection KS", "amplitude twist1.amplitude_deg"], "{margins:?}");
    // The start is the baseline wing with a twist: its lift margin is (C_L − C_L0)/|C_L0|.
    let lift = (start.g.cl.value - problem.baseline.cl) / problem.baseline.cl.abs();
    assert!((margins[0].1 - lift).abs() < 1e-12, "{} vs {lift}", margins[0].1);
}

/// The gradient check: on the paper's cases (Table 3 row 2 at a twisted design, row
/// 6 at its start) the direct method and central differences agree; with a vortex core
/// of 0.001 chords, where the k = 0.75 free wake makes the means rough (docs/method.md,
/// the vortex core), the check names the variable and the two derivatives. At zero
/// amplitude (row 2's start) the sin/cos parts are held at the amplitude's floor, so
/// no variable is checked; with one part zero and the other not, both are.
#[test]
fn the_gradient_check_passes_smooth_cases_and_flags_rough_ones() {
    use flapwing::core::optimize::{GRADIENT_CHECK_TOLERANCE, Warning};
    let twisted = [12.0, -7.0];
    let row2 = Problem::new(shipped("table3-row2.toml", &[])).expect("problem");
    let row6 = Problem::new(shipped("table3-row6.toml", &[])).expect("problem");
    // (One part zero and the other not: the zero part is checked, its pair's amplitude
    // is 12°.)
    let points = [twisted.to_vec(), vec![0.0, 12.0], vec![12.0, 0.0]];
    for (problem, x) in points.into_iter().map(|x| (&row2, x)).chain([(&row6, row6.start()), (&row2, row2.start())]) {
        let e = problem.evaluate(&x).expect("runs");
        assert_eq!(problem.gradient_check(&e).expect("check runs"), None, "{x:?}");
    }
    // The variable checked is the one the efficiency's gradient is largest in as the
    // optimizer scales the variables (by their bounds): a doctored derivative of 1 per
    // degree of twist (bound 45°) against 10 per chord of bending (a bound of a chord
    // or less) checks the twist, where the doctored derivative is far off (by raw size
    // it would check the bending, whose derivative is doctored too).
    let row4 = Problem::new(shipped("table3-row4.toml", &[])).expect("problem");
    let at = |name: &str| row4.variables.iter().position(|v| v.name == name).expect(name);
    let (twist, bend) = (at("twist1.sin_deg"), at("bend1.sin_chords"));
    assert!(
        row4.scale(twist) == 45.0 && 10.0 * row4.scale(bend) < 45.0,
        "scales {} and {}",
        row4.scale(twist),
        row4.scale(bend)
    );
    let mut x = vec![0.0; row4.variables.len()];
    (x[twist], x[at("twist1.cos_deg")], x[bend], x[at("bend1.cos_chords")]) = (12.0, -7.0, 0.1, 0.05);
    let mut e = row4.evaluate(&x).expect("runs");
    for (k, d) in e.g.efficiency.gradient.iter_mut().enumerate() {
        *d = if k == twist {
            1.0
        } else if k == bend {
            10.0
        } else {
            0.0
        };
    }
    match row4.gradient_check(&e).expect("check runs") {
        Some(Warning::RoughGradient { variable, function, .. }) => {
            assert_eq!((variable.as_str(), function), ("twist1.sin_deg", "efficiency"))
        }
        other => panic!("expected the doctored twist derivative to be caught, got {other:?}"),
    }
    let rough = Problem::new(shipped("table3-row2.toml", &["wake.core_radius_chords=0.001"])).expect("problem");
    let e = rough.evaluate(&twisted).expect("runs");
    match rough.gradient_check(&e).expect("check runs") {
        Some(Warning::RoughGradient { variable, direct, central, .. }) => {
            assert!(rough.variables.iter().any(|v| v.name == variable), "{variable}");
            assert!((direct - central).abs() > GRADIENT_CHECK_TOLERANCE * direct.abs().max(central.abs()));
        }
        other => panic!("expected a rough gradient, got {other:?}"),
    }
}

/// The window's gradient check (central differences in the case's own variables): the
/// exact gradient of the Fig. 7 twisted case passes it; the same gradient with its
/// largest dη made 100 times larger and of the other sign, as a rough free wake's
/// can be, is warned of, naming the variable.
#[test]
fn a_design_gradient_far_from_its_central_difference_is_warned_of() {
    use flapwing::core::optimize::{Warning, check_design_gradient};
    use flapwing::core::sensitivity::{Method, gradients};
    let p = shipped("paper-k0.75-twist.toml", &[]);
    let g = gradients(&p, Method::Direct).expect("gradient");
    assert_eq!(check_design_gradient(&p, &g).expect("check"), None, "the exact gradient is smooth here");
    let mut rough = g.clone();
    let k = (0..rough.efficiency.gradient.len())
        .max_by(|&a, &b| rough.efficiency.gradient[a].abs().total_cmp(&rough.efficiency.gradient[b].abs()))
        .expect("a variable");
    rough.efficiency.gradient[k] *= -100.0;
    match check_design_gradient(&p, &rough).expect("check") {
        Some(Warning::RoughGradient { variable, function, .. }) => {
            assert_eq!((variable.as_str(), function), (g.variables[k].name.as_str(), "efficiency"));
        }
        other => panic!("no warning: {other:?}"),
    }
}
