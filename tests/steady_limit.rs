//! The steady limit: an impulsively started flat rectangular wing run to steady state
//! against lifting-surface theory (docs/method.md, "The validation ladder", second rung).

#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;

/// Steady CL_α of flat rectangular wings, per radian. Reference: a converged
/// horseshoe vortex-lattice solution computed independently for this project
/// (spanwise N = 60…240 Richardson-extrapolated, cross-checked with Hough's tip-inset
/// lattice, agreeing to four digits), which matches the lifting-surface values of
/// Lawrence (1951) and Falkner quoted for AR 1 and 2 (1.46, 2.47). Helmbold's formula
/// overshoots rectangular wings by 5–7.5 %, so it is not used.
const REFERENCE: [(f64, f64); 4] = [(1.0, 1.459), (2.0, 2.473), (4.0, 3.611), (8.0, 4.585)];

fn lift_slope(ar: f64, spanwise: usize) -> f64 {
    let ar = format!("wing.aspect_ratio={ar}");
    let n = format!("mesh.spanwise={spanwise}");
    // 80 steps of 0.79 chords: the wake is 63 chords long, the lift steady to 1e-4.
    let p = params(PLATE, &[&ar, &n, "mesh.chordwise=8", "time.periods=2"]);
    let (_, sim) = run(p);
    let last = sim.history().last().expect("steps").cl;
    last / 5f64.to_radians()
}

/// Within 4 % at 8 x 16 panels: a uniform lattice converges as O(1/N) in span
/// (the reference computation found +1.8 % at this resolution for AR 4), and the
/// error must shrink when the spanwise panels double.
#[test]
fn lift_slope_matches_lifting_surface_theory() {
    for (ar, reference) in REFERENCE {
        let cla = lift_slope(ar, 16);
        assert!(rel(cla, reference) < 0.04, "AR {ar}: CL_alpha {cla:.4} vs {reference}");
    }
    let coarse = rel(lift_slope(4.0, 16), 3.611);
    let fine = rel(lift_slope(4.0, 32), 3.611);
    assert!(fine < coarse, "refining the span must converge: {coarse:.4} -> {fine:.4}");
}

/// Steady: the paper's force model (Eqs 7–8) and Kutta–Joukowski agree, and the
/// induced drag gives a span efficiency e = C_L²/(π AR C_Di) between 0.9 and 1
/// (lifting-line theory for a rectangular AR 6 wing: e ≈ 0.95, Glauert's δ ≈ 0.05).
#[test]
fn steady_forces_agree_and_induced_drag_is_elliptic_like() {
    let base = ["mesh.chordwise=8", "mesh.spanwise=16", "time.periods=2"];
    let paper = run(params(PLATE, &base)).1;
    let mut kj_sets = base.to_vec();
    kj_sets.push("loads.forces=\"kutta_joukowski\"");
    let kj = run(params(PLATE, &kj_sets)).1;
    let (a, b) = (paper.history().last().expect("steps"), kj.history().last().expect("steps"));
    assert!(rel(a.cl, b.cl) < 0.01, "paper CL {} vs KJ {}", a.cl, b.cl);
    let cdi = -a.ct;
    let e = a.cl * a.cl / (std::f64::consts::PI * 6.0 * cdi);
    assert!((0.9..1.0).contains(&e), "span efficiency {e}");
}
