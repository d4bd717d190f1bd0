//! Unsteady validation at high aspect ratio (AR 200, nearly two-dimensional):
//! the impulsive start against Wagner, the heaving plate against Theodorsen/Garrick.
//!
//! The time step is set so that a wake panel is as long as a chord panel (U Δt =
//! Δx = c/8): the K&P lattice is accurate when the two lengths match (at four times
//! the chord panel the heave lift amplitude is 10 % low; see docs/method.md, "Two properties of the paper's force model").

#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;

const NEAR_2D: &str = r#"
[wing]
aspect_ratio = 200.0
camber = "flat"
[mesh]
chordwise = 8
spanwise = 10
[flight]
reduced_frequency = 0.1
[wake]
free = false
# A fixed, planar wake needs no regularisation; the default core (0.05c, chosen for
# the free wake's gradients) would blur the near wake of this fine lattice (at k = 0.5
# it lifts the heave lift amplitude by 1.4 points).
core_radius_chords = 0.001
"#;

/// R.T. Jones's approximation of Wagner's function, s = 2Ut/c (Katz & Plotkin,
/// Low-Speed Aerodynamics, Eq 13.73a); within 0.007 of the exact function for
/// s ≥ 2 (our numerical integration of Wagner's integral).
fn wagner_jones(s: f64) -> f64 {
    1.0 - 0.165 * (-0.0455 * s).exp() - 0.335 * (-0.3 * s).exp()
}

/// Lift after an impulsive start, over its final value, against Wagner at
/// Ut/c = 1…10. Tolerance 0.025: Jones's fit (≤ 0.007), the AR-200 wing's faster
/// approach than 2D (a finite wing's shed vorticity is weaker; about +0.013 here),
/// and the first steps' discretisation.
#[test]
fn impulsive_start_follows_wagner() {
    // k = π/5 with 40 steps per period gives U Δt = c/8.
    let p =
        params(NEAR_2D, &["flight.root_pitch_deg=5", "flight.reduced_frequency=0.6283185307179586", "time.periods=10"]);
    let (_, sim) = run(p);
    let h = sim.history();
    let steady = h.last().expect("steps").cl;
    for ut in [1.0, 2.0, 4.0, 6.0, 10.0] {
        let i = (ut * 8.0) as usize;
        let ratio = h[i].cl / steady;
        let w = wagner_jones(2.0 * ut);
        assert!((ratio - w).abs() < 0.025, "Ut/c {ut}: {ratio:.4} vs Wagner {w:.4}");
        assert!(ratio > w - 0.005, "a finite wing approaches its steady lift faster than 2D");
    }
}

/// Theodorsen's C(k) = F + iG (values tabulated by Theodorsen, NACA Report 496, and
/// recomputed from Hankel functions for this project).
const THEODORSEN: [(f64, f64, f64); 2] = [(0.25, 0.69255, -0.18525), (0.5, 0.59794, -0.15071)];

/// A plate heaving h = h0 sin ωt (h0 = 0.1c), Kutta–Joukowski forces: lift
/// amplitude against Theodorsen, |C_L|/(h0/c) = |2πk² + 4πkG + i 4πkF|; mean thrust
/// against Garrick, C_T = 4πk²(h0/c)²(F² + G²); mean power against Garrick,
/// C_P = 4πk²(h0/c)² F (Garrick 1936, NACA Report 567; C_L, C_T, C_P on q c).
/// Tolerances: lift 8 % — the lattice's lift amplitude converges as O(1/M) (at
/// k = 0.5 with U Δt = Δx: +7.4 %, +3.9 %, +2.2 % for M = 8, 16, 32 measured); thrust
/// 6 % (measured within 1.5 %); power 10 % — the backward differences of Eqs 4 and 7
/// lag by half a step, a phase error that the power, a product of lift and velocity,
/// feels most (measured +3 %, +7 %).
#[test]
fn heaving_plate_matches_theodorsen_and_garrick() {
    for (k, f, g) in THEODORSEN {
        let spp = (std::f64::consts::PI / (k * 0.125)).round() as usize;
        let sets = [
            format!("flight.reduced_frequency={k}"),
            format!("time.steps_per_period={spp}"),
            "time.periods=3".into(),
            "plunge.amplitude_chords=0.1".into(),
            "loads.forces=\"kutta_joukowski\"".into(),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let (m, sim) = run(params(NEAR_2D, &sets));
        let pi = std::f64::consts::PI;
        let last: Vec<f64> = sim.history().iter().rev().take(spp).map(|s| s.cl).collect();
        let amp = (last.iter().cloned().fold(f64::MIN, f64::max) - last.iter().cloned().fold(f64::MAX, f64::min)) / 2.0;
        let theo = ((2.0 * pi * k * k + 4.0 * pi * k * g).powi(2) + (4.0 * pi * k * f).powi(2)).sqrt() * 0.1;
        assert!(rel(amp, theo) < 0.08, "k {k}: CL amplitude {amp:.5} vs Theodorsen {theo:.5}");
        let ct = 4.0 * pi * k * k * 0.01 * (f * f + g * g);
        assert!(rel(m.ct, ct) < 0.06, "k {k}: CT {:.6} vs Garrick {ct:.6}", m.ct);
        let cp = 4.0 * pi * k * k * 0.01 * f;
        assert!(rel(m.cp, cp) < 0.10, "k {k}: CP {:.6} vs Garrick {cp:.6}", m.cp);
    }
}
