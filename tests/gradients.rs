//! Gradients of the cycle means and KS with respect to the morphing design variables:
//! forward-mode dual numbers through the whole free-wake simulation against central
//! finite differences through the same code path.
#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;
use flapwing::core::sensitivity::{Gradients, Method, gradients, gradients_of};

/// Largest difference over every gradient entry of every function, relative to that
/// function's largest gradient entry, or to 1e-8 per unit where that is smaller (a KS
/// dominated by undeflected leading-edge nodes has gradients of 1e-19, pure roundoff).
fn worst(a: &Gradients, b: &Gradients) -> f64 {
    let mut worst: f64 = 0.0;
    let mut pairs = vec![
        (&a.cl.gradient, &b.cl.gradient),
        (&a.ct.gradient, &b.ct.gradient),
        (&a.cp.gradient, &b.cp.gradient),
        (&a.efficiency.gradient, &b.efficiency.gradient),
    ];
    pairs.extend(a.ks.iter().zip(&b.ks).map(|(x, y)| (&x.1.gradient, &y.1.gradient)));
    for (x, y) in pairs {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-8);
        for (p, q) in x.iter().zip(y) {
            worst = worst.max((p - q).abs() / scale);
        }
    }
    worst
}

/// Dual numbers and the direct method against central differences, step 1e-5 deg or
/// chord: at k = 0.75 the near wake makes the response strongly nonlinear, and the
/// difference between the two falls as h² towards the dual value (untwisted C_L: 7.7e-2, 3.6e-3, 3.9e-5, 3.4e-7
/// at h = 1e-2 … 1e-5, then roundoff, 8.5e-8 at 1e-6). Agreement to 1e-6 relative for
/// C_L, C_T, C_P, efficiency and every KS_i, at k = 0.1 and 0.75, twisted and
/// untwisted (the gradient at zero twist amplitude), with a free wake and with five
/// free rows.
#[test]
fn analytical_matches_finite_differences_for_sinusoids() {
    let untwisted = ["morphing.twist1.amplitude_deg=0", "morphing.twist1.phase_deg=90"];
    let cases: [(&str, &[&str]); 5] = [
        ("paper-k0.1-twist.toml", &[]),
        ("paper-k0.1.toml", &untwisted),
        ("paper-k0.75-twist.toml", &[]),
        ("paper-k0.75.toml", &untwisted),
        ("paper-k0.75-twist.toml", &["wake.free_rows=5"]),
    ];
    for (case, sets) in cases {
        let p = shipped(case, sets);
        let dual = gradients(&p, Method::Dual).expect("dual run");
        let fd = gradients(&p, Method::FiniteDifference { step: 1e-5 }).expect("fd runs");
        assert_eq!(dual.variables.len(), 2);
        let w = worst(&dual, &fd);
        assert!(w < 1e-6, "{case} {sets:?}: dual vs fd {w:.2e}");
        let direct = gradients(&p, Method::Direct).expect("direct run");
        let w = worst(&direct, &fd);
        assert!(w < 1e-6, "{case} {sets:?}: direct vs fd {w:.2e}");
        // The dual run's real part is the simulation itself, up to the roundoff of its
        // own LU (faer factors the f64 runs).
        assert!(rel(dual.cl.value, fd.cl.value) < 1e-12, "values {} vs {}", dual.cl.value, fd.cl.value);
    }
}

/// Kutta–Joukowski means are smooth in the design: C_L at four twist amplitudes 1e-6°
/// apart (a fixed wake, whose roll-up cannot amplify differences) moves in equal
/// steps, its second differences under 1 % of its first (measured 7.379e-9 a step,
/// second differences under 1e-15). Before each bound midpoint left out its own
/// segment, the steps were about 3e-6 and of either sign (C_L 1.6743929691,
/// 1.6743897129, 1.6743916907, 1.6743922986). And the direct method agrees with
/// central differences to 1e-6 there (measured 5.7e-9), as for the paper's forces.
#[test]
fn kutta_joukowski_means_are_smooth_in_the_design() {
    let kj = ["wake.free=false", "loads.forces=\"kutta_joukowski\""];
    let cl: Vec<f64> = ["45", "45.000001", "45.000002", "45.000003"]
        .iter()
        .map(|a| {
            let amplitude = format!("morphing.twist1.amplitude_deg={a}");
            run(shipped("paper-k0.75-twist.toml", &[kj[0], kj[1], &amplitude])).0.cl
        })
        .collect();
    let steps: Vec<f64> = cl.windows(2).map(|w| w[1] - w[0]).collect();
    eprintln!("C_L {cl:?}, steps {steps:?}");
    for w in steps.windows(2) {
        assert!(w[0] != 0.0 && (w[1] - w[0]).abs() < 1e-2 * w[0].abs(), "C_L {cl:?}: steps {steps:?}");
    }
    let p = shipped("paper-k0.75-twist.toml", &[kj[1], "time.periods=0.75", "time.average_periods=0.5"]);
    let direct = gradients(&p, Method::Direct).expect("direct run");
    let fd = gradients(&p, Method::FiniteDifference { step: 1e-5 }).expect("fd runs");
    let w = worst(&direct, &fd);
    eprintln!("kutta_joukowski: direct vs fd {w:.2e}");
    assert!(w < 1e-6, "kutta_joukowski: direct vs fd {w:.2e}");
}

/// The same for all four modes as 7-knot splines (28 variables), on a coarse lattice
/// and a short run to keep the test quick (4 x 6 panels, 30 steps).
#[test]
fn analytical_matches_finite_differences_for_splines() {
    let p = shipped(
        "paper-k0.75-spline28.toml",
        &["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"],
    );
    let dual = gradients(&p, Method::Dual).expect("dual run");
    let fd = gradients(&p, Method::FiniteDifference { step: 1e-5 }).expect("fd runs");
    assert_eq!(dual.variables.len(), 28);
    assert_eq!(dual.variables[7].name, "twist2.knots_deg[0]");
    let w = worst(&dual, &fd);
    assert!(w < 1e-6, "dual vs fd {w:.2e}");
    let direct = gradients(&p, Method::Direct).expect("direct run");
    let w = worst(&direct, &fd);
    assert!(w < 1e-6, "direct vs fd {w:.2e}");
}

/// The direct method (hand-derived kernel derivatives, Eq 21 through faer's factors,
/// tangents of the wake carried step to step) against dual numbers of the whole
/// simulation: 1e-10 relative (both exact; they differ by roundoff in a different
/// order of operations) for C_L, C_T, C_P, efficiency and every KS_i, at k = 0.1 and
/// 0.75, twisted and untwisted, with a free wake, five free rows and a fixed wake; the
/// values equal the f64 simulation's; and with Kutta–Joukowski forces, whose bound
/// midpoints leave out their own segments (`push_split_lattice_segments`; before
/// they did, the pair at a segment's own midpoint was roundoff over the guard core,
/// and the methods agreed to 4e-8 there).
#[test]
fn direct_matches_dual_numbers_for_sinusoids() {
    let untwisted = ["morphing.twist1.amplitude_deg=0", "morphing.twist1.phase_deg=90"];
    let cases: [(&str, &[&str]); 7] = [
        ("paper-k0.1-twist.toml", &[]),
        ("paper-k0.1.toml", &untwisted),
        ("paper-k0.75-twist.toml", &[]),
        ("paper-k0.75.toml", &untwisted),
        ("paper-k0.75-twist.toml", &["wake.free_rows=5"]),
        ("paper-k0.1-twist.toml", &["wake.free=false"]),
        (
            "paper-k0.75-twist.toml",
            &["loads.forces=\"kutta_joukowski\"", "time.periods=0.75", "time.average_periods=0.5"],
        ),
    ];
    for (case, sets) in cases {
        let p = shipped(case, sets);
        let direct = gradients(&p, Method::Direct).expect("direct run");
        let dual = gradients(&p, Method::Dual).expect("dual run");
        let w = worst(&direct, &dual);
        eprintln!("{case} {sets:?}: direct vs dual {w:.2e}");
        assert!(w < 1e-10, "{case} {sets:?}: direct vs dual {w:.2e}");
        let (m, _) = run(p.clone());
        assert!(rel(direct.cl.value, m.cl) < 1e-12 && rel(direct.efficiency.value, m.efficiency) < 1e-12);
    }
}

/// The same for splines: all four modes as 7-knot splines (28 variables, one run of
/// 28 directions) on the paper's lattice and run at k = 0.75. And the grouping of
/// variables into runs: 28 variables in runs of at most 5 (six runs, widths 8 and 4)
/// give the one run's gradients to roundoff (coarse lattice, short run).
#[test]
fn direct_matches_dual_numbers_for_splines() {
    use flapwing::core::sensitivity::direct_gradients;
    let p = shipped("paper-k0.75-spline28.toml", &[]);
    let direct = gradients(&p, Method::Direct).expect("direct run");
    let dual = gradients(&p, Method::Dual).expect("dual run");
    assert_eq!(direct.variables.len(), 28);
    let w = worst(&direct, &dual);
    eprintln!("spline28: direct vs dual {w:.2e}");
    assert!(w < 1e-10, "spline28: direct vs dual {w:.2e}");
    let q = shipped(
        "paper-k0.75-spline28.toml",
        &["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"],
    );
    let one = gradients(&q, Method::Direct).expect("direct run");
    let grouped = direct_gradients(&q, 5).expect("direct runs");
    let w = worst(&one, &grouped);
    assert!(w < 1e-13, "grouped vs one run {w:.2e}");
    // A few variables alone (`gradient --variable`), out of the case's order: each
    // column is the full gradient's for that variable. Dual numbers and differences run
    // the same arithmetic per variable (bit for bit); the direct run is narrower (width 4
    // instead of 28, another kernel below 8 directions), so to roundoff.
    let all = flapwing::core::sensitivity::design_variables(&q);
    let picked = [27, 3, 14];
    let some: Vec<_> = picked.iter().map(|&k| all[k].clone()).collect();
    // Every function's gradient, the KS values' included.
    let functions = |g: &Gradients| {
        let mut f = vec![g.cl.clone(), g.ct.clone(), g.cp.clone(), g.efficiency.clone()];
        f.extend(g.ks.iter().map(|(_, f)| f.clone()));
        f
    };
    for method in [Method::Direct, Method::Dual, Method::FiniteDifference { step: 1e-5 }] {
        let full = if method == Method::Direct { one.clone() } else { gradients(&q, method).expect("runs") };
        let part = gradients_of(&q, method, some.clone()).expect("runs");
        assert_eq!(part.variables, some);
        assert_eq!(part.ks.len(), full.ks.len());
        for (a, b) in functions(&part).iter().zip(&functions(&full)) {
            assert_eq!(a.value, b.value, "{method:?}: the values are the same simulation's");
            // Relative to the function's largest gradient entry, as `worst` does.
            let scale = b.gradient.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-8);
            for (j, &k) in picked.iter().enumerate() {
                let (x, y) = (a.gradient[j], b.gradient[k]);
                let tol = if method == Method::Direct { 1e-13 * scale } else { 0.0 };
                assert!((x - y).abs() <= tol, "{method:?} {}: {x} vs {y}", some[j].name);
            }
        }
    }
}

/// Units: a gradient per degree is the gradient per radian times π/180. The twist
/// amplitude of 45° scaled by (1 + ε) changes C_T by ε · 45 · dC_T/dA.
#[test]
fn gradient_units_are_per_degree() {
    let p = shipped(
        "paper-k0.75-twist.toml",
        &["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"],
    );
    let g = gradients(&p, Method::Dual).expect("dual run");
    assert_eq!(g.variables[0].name, "twist1.amplitude_deg");
    assert!((g.variables[0].value - 45.0).abs() < 1e-12);
    let eps = 1e-5;
    let mut q = p.clone();
    if let flapwing::core::schedule::Schedule::Sinusoid { amplitude, .. } = &mut q.morphing.twist1.schedule {
        *amplitude *= 1.0 + eps;
    }
    let (m, _) = run(q);
    let predicted = g.ct.value + eps * 45.0 * g.ct.gradient[0];
    assert!((m.ct - predicted).abs() < 1e-8 * m.ct.abs().max(1.0), "{} vs {predicted}", m.ct);
}

/// The per-step modal sensitivity (Figs 10–12) and Eq 33's chain rule: the sum over
/// steps of dG/dθ1(j) · dθ1(j)/dA equals the amplitude gradient dG/dA, to roundoff.
/// On the untwisted k = 0.1 wing, dC_L/dθ1 is positive through both strokes and
/// C_L(i) is most sensitive to the twist of its own step (j = i), as the paper's
/// Figs 10 and 12 show. (Coarse lattice, 30 steps, to keep the test quick.)
#[test]
fn modal_sensitivity_sums_to_the_design_gradient() {
    use flapwing::core::sensitivity::modal_sensitivity;
    let sets = [
        "morphing.twist1.amplitude_deg=0",
        "morphing.twist1.phase_deg=90",
        "mesh.chordwise=4",
        "mesh.spanwise=6",
        "time.periods=0.75",
        "time.average_periods=0.5",
    ];
    let p = shipped("paper-k0.1.toml", &sets);
    let modal = modal_sensitivity(&p).expect("direct runs");
    // The direct method's per-step derivatives equal the dual numbers', 1e-10 relative
    // to each function's largest entry.
    let dual = flapwing::core::sensitivity::modal_sensitivity_dual(&p).expect("dual runs");
    for mode in 0..4 {
        for k in 0..4 {
            let scale = dual.d[mode].iter().fold(1e-12f64, |m, v| m.max(v[k].abs()));
            for (a, b) in modal.d[mode].iter().zip(&dual.d[mode]) {
                assert!((a[k] - b[k]).abs() < 1e-10 * scale, "mode {mode} function {k}: {} vs {}", a[k], b[k]);
            }
        }
        assert_eq!(modal.dcl_step[mode].len(), dual.dcl_step[mode].len());
        let scale = dual.dcl_step[mode].iter().flatten().fold(1e-12f64, |m, v| m.max(v.abs()));
        for (a, b) in modal.dcl_step[mode].iter().flatten().zip(dual.dcl_step[mode].iter().flatten()) {
            assert!((a - b).abs() < 1e-10 * scale, "mode {mode}: dC_L(i)/dq(j) {a} vs {b}");
        }
    }
    let g = gradients(&p, Method::Dual).expect("dual run");
    let (dt, period) = (p.dt_s(), p.period_s());
    let phase = 90f64.to_radians();
    for (k, flapwing::core::sensitivity::Function { value, gradient: grad }) in
        [&g.cl, &g.ct, &g.cp, &g.efficiency].into_iter().enumerate()
    {
        let chain: f64 = modal
            .steps
            .iter()
            .map(|&j| {
                let wt = 2.0 * std::f64::consts::PI * j as f64 * dt / period;
                modal.d[0][j][k] * (wt + phase).sin()
            })
            .sum::<f64>()
            * 1f64.to_radians();
        assert!(
            (chain - grad[0]).abs() < 1e-9 * grad[0].abs().max(1e-6),
            "function {k} ({value}): {chain} vs {}",
            grad[0]
        );
    }
    let from = p.time.average_from;
    for j in from..=p.time.steps {
        assert!(modal.d[0][j][0] > 0.0, "dCL/dtheta1 at step {j}: {}", modal.d[0][j][0]);
    }
    for i in [20, 30] {
        let col: Vec<f64> = modal.dcl_step[0].iter().map(|row| row[i].abs()).collect();
        let argmax = (0..col.len()).max_by(|&a, &b| col[a].total_cmp(&col[b])).expect("steps");
        assert_eq!(argmax, i, "dCL({i})/dtheta1(j) peaks at j = {argmax}");
    }
}

/// Fig. 12 at k = 0.75 (the paper's lattice and run, untwisted): C_L at step 30 is
/// most sensitive to the twist one step earlier (j = i − 1), as the paper found, and
/// the per-step sensitivities at k = 0.75 are larger and rougher than at k = 0.1: the
/// largest |dC_L/dθ1(j)| over the averaging window exceeds the k = 0.1 one by more
/// than 100x (measured: 19.7 against 0.044 per rad). What the paper does not show:
/// C_L at step 50 is most sensitive to the twist around step 10, a period earlier
/// (|dC_L(50)/dθ1(9)| ≈ 740 per rad), through the wake (docs/paper-results.md, "Sensitivities against the paper's Figs 10–12").
#[test]
fn fig12_at_k075_peaks_one_step_back() {
    use flapwing::core::sensitivity::modal_sensitivity;
    let untwisted = ["morphing.twist1.amplitude_deg=0", "morphing.twist1.phase_deg=90"];
    let fast = modal_sensitivity(&shipped("paper-k0.75.toml", &untwisted)).expect("direct runs");
    let i = 30;
    let col: Vec<f64> = fast.dcl_step[0].iter().map(|row| row[i].abs()).collect();
    let argmax = (0..col.len()).max_by(|&a, &b| col[a].total_cmp(&col[b])).expect("steps");
    assert_eq!(argmax, i - 1, "dCL({i})/dtheta1(j) peaks at j = {argmax}");
    let slow = modal_sensitivity(&shipped("paper-k0.1.toml", &untwisted)).expect("direct runs");
    let peak = |m: &flapwing::core::sensitivity::ModalSensitivity| {
        m.d[0].iter().skip(10).fold(0.0f64, |a, d| a.max(d[0].abs()))
    };
    assert!(peak(&fast) > 100.0 * peak(&slow), "{} vs {}", peak(&fast), peak(&slow));
}

/// The far-field tree (`biot_savart.method = "tree"`, every wake sum on the tree,
/// θ = 0.6 so that many nodes are far even on this lattice): its gradients are the
/// exact derivatives of the approximated march, so the direct method and dual numbers
/// agree to 1e-10 relative as they do for direct sums (the tree's structure is decided
/// on values, the same for both); central differences at h = 1e-5 agree to 1e-6
/// unless a step of ±h moves a point across one of the tree's decisions (a node near
/// or far, a split), where the approximation jumps by about its own error; on this
/// case none does. And the tree's means differ from the direct sums' by less than 1e-3
/// relative (θ = 0.6: measured 2e-4 on C_T).
#[test]
fn tree_gradients_are_exact_derivatives_of_the_approximated_march() {
    let tree = ["biot_savart.method=\"tree\"", "biot_savart.theta=0.6"];
    let p = shipped("paper-k0.75-twist.toml", &tree);
    let direct = gradients(&p, Method::Direct).expect("direct run");
    let dual = gradients(&p, Method::Dual).expect("dual run");
    let w = worst(&direct, &dual);
    eprintln!("tree: direct vs dual {w:.2e}");
    assert!(w < 1e-10, "tree: direct vs dual {w:.2e}");
    let fd = gradients(&p, Method::FiniteDifference { step: 1e-5 }).expect("fd runs");
    let w = worst(&direct, &fd);
    eprintln!("tree: direct vs fd {w:.2e}");
    assert!(w < 1e-6, "tree: direct vs fd {w:.2e}");
    let (tree_means, _) = run(p);
    let (exact, _) = run(shipped("paper-k0.75-twist.toml", &["biot_savart.method=\"direct\""]));
    for (a, b) in [(tree_means.cl, exact.cl), (tree_means.ct, exact.ct), (tree_means.cp, exact.cp)] {
        assert!(rel(a, b) < 1e-3, "tree {a} vs direct {b}");
        assert!(a != b, "the tree was not used");
    }
}

/// Under `biot_savart.method = "mixed"` the plain simulation runs in mixed precision,
/// while every gradient method differentiates the exact direct sums: the direct
/// method's tangents and the dual numbers always, central differences because
/// `gradients` runs its simulations on direct sums too (differences of
/// mixed-precision sums would difference their rounding). So each method gives the
/// same bits as under `"direct"`.
#[test]
fn mixed_precision_cases_differentiate_the_direct_sums() {
    let mixed = shipped("paper-k0.75-twist.toml", &["biot_savart.method=\"mixed\""]);
    let direct = shipped("paper-k0.75-twist.toml", &["biot_savart.method=\"direct\""]);
    for method in [Method::Direct, Method::FiniteDifference { step: 1e-5 }] {
        let (a, b) = (gradients(&mixed, method).expect("mixed"), gradients(&direct, method).expect("direct"));
        assert_eq!(a.efficiency.value.to_bits(), b.efficiency.value.to_bits(), "{method:?}");
        assert_eq!(a.cl.gradient, b.cl.gradient, "{method:?}");
        assert_eq!(a.efficiency.gradient, b.efficiency.gradient, "{method:?}");
    }
    // The simulation itself is the mixed-precision one: close to, not equal to, direct.
    let (m, d) = (run(mixed).0, run(direct).0);
    assert!(m.cl != d.cl && rel(m.cl, d.cl) < 1e-3, "mixed {} vs direct {}", m.cl, d.cl);
}

/// Reverse mode (the adjoint) against the direct method: the same derivatives in a
/// different order of operations, so agreement to 1e-10 relative as between the
/// direct method and dual numbers, for C_L, C_T, C_P, efficiency and every KS_i: at
/// k = 0.1 and 0.75, twisted and untwisted, with a free wake, five free rows, a fixed
/// wake, the full span without images, the pressure power model, Kutta–Joukowski
/// forces (whose bound midpoints leave out their own segments; with them in, the
/// methods agreed to only 1.5e-6 there) and the 28 spline knots. The values are the
/// `f64` simulation's, bit for bit.
#[test]
fn adjoint_matches_the_direct_method() {
    let untwisted = ["morphing.twist1.amplitude_deg=0", "morphing.twist1.phase_deg=90"];
    let short = ["time.periods=0.75", "time.average_periods=0.5"];
    let cases: [(&str, &[&str], f64); 10] = [
        ("paper-k0.1-twist.toml", &[], 1e-10),
        ("paper-k0.1.toml", &untwisted, 1e-10),
        ("paper-k0.75-twist.toml", &[], 1e-10),
        ("paper-k0.75.toml", &untwisted, 1e-10),
        ("paper-k0.75-twist.toml", &["wake.free_rows=5"], 1e-10),
        ("paper-k0.1-twist.toml", &["wake.free=false"], 1e-10),
        ("paper-k0.75-twist.toml", &["wake.symmetry=false", "loads.power=\"pressure\"", short[0], short[1]], 1e-10),
        ("paper-k0.75-twist.toml", &["loads.forces=\"kutta_joukowski\"", short[0], short[1]], 1e-10),
        (
            "paper-k0.75-twist.toml",
            &["loads.forces=\"kutta_joukowski\"", "wake.symmetry=false", short[0], short[1]],
            1e-10,
        ),
        ("paper-k0.75-spline28.toml", &[], 1e-10),
    ];
    let mut differs = false;
    for (case, sets, tol) in cases {
        let p = shipped(case, sets);
        let adjoint = gradients(&p, Method::Adjoint).expect("adjoint run");
        let direct = gradients(&p, Method::Direct).expect("direct run");
        let w = worst(&adjoint, &direct);
        differs |= w > 0.0;
        eprintln!("{case} {sets:?}: adjoint vs direct {w:.2e}");
        assert!(w < tol, "{case} {sets:?}: adjoint vs direct {w:.2e}");
        let (m, _) = run(p.clone());
        assert_eq!(adjoint.cl.value.to_bits(), m.cl.to_bits(), "{case} {sets:?}");
        assert_eq!(adjoint.efficiency.value.to_bits(), m.efficiency.to_bits(), "{case} {sets:?}");
        assert_eq!(adjoint.ks.len(), direct.ks.len());
    }
    // Another order of operations (not the direct method's run behind the name).
    assert!(differs, "every adjoint gradient equals the direct method's bit for bit");
    // On the tree the adjoint is the direct method's (its sums have no record).
    let p = shipped(
        "paper-k0.75-twist.toml",
        &["biot_savart.method=\"tree\"", "biot_savart.theta=0.6", short[0], short[1]],
    );
    assert_eq!(gradients(&p, Method::Adjoint).expect("adjoint"), gradients(&p, Method::Direct).expect("direct"));
}

/// Reverse mode's record is as large as `estimate::adjoint_bytes` says (what the
/// gradient command's budget check counts): within 20 % on Table 3 row 6 at the
/// paper's resolution (one of the three runs the estimate was fitted to) and at
/// 8 x 12 panels, 60 steps a period (not one of them). The factors of each step's
/// matrix are counted by the estimate; the record's numbers at 80 bytes each.
#[test]
fn adjoint_record_size_is_estimated() {
    use flapwing::core::estimate::{Size, adjoint_bytes};
    use flapwing::core::sensitivity::reverse::Recording;
    use flapwing::core::solver::Simulation;
    let finer = ["mesh.chordwise=8", "mesh.spanwise=12", "time.steps_per_period=60"];
    for sets in [&[][..], &finer[..]] {
        let p = shipped("table3-row6.toml", sets);
        let rec = Recording::start();
        let seeded = p.map_morphing(|_, _, &x| rec.input(x));
        let m = Simulation::new(seeded).run().expect("runs");
        let counted = rec.len() as f64;
        // The sweep is made (not refused for a hole in the record, which would send
        // `Method::Adjoint` to the direct method).
        assert!(rec.finish([m.cl, m.ct, m.cp], &[]).is_some(), "{sets:?}: the sweep was refused");
        let s = Size::of(&p);
        let factors = 16.0 * (s.chordwise * s.spanwise).powi(2) * s.steps;
        let estimated = (adjoint_bytes(s) - factors) / 80.0;
        eprintln!("{sets:?}: {counted:.3e} recorded, {estimated:.3e} estimated");
        assert!((estimated / counted - 1.0).abs() < 0.2, "{sets:?}: {counted:.3e} recorded, {estimated:.3e} estimated");
    }
}
