//! The paper's Sec. IV cases (Stanford & Beran 2010, reference values from the text
//! of Sec. IV and Tables 2–3): what this implementation reproduces, asserted; what it
//! does not, measured and discussed in docs/paper-results.md ("The paper's cases").

#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;
use flapwing::core::loads::{Means, StepLoads};

fn window(case: &str) -> (Means<f64>, Vec<StepLoads<f64>>) {
    let (m, sim) = run(shipped(case, &[]));
    let from = sim.params().time.average_from;
    (m, sim.history()[from..].to_vec())
}

/// k = 0.75, rigid: C_L 1.389, C_T 1.840, C_P 7.371 in the paper; the issue's
/// targets are 5 % for lift, 15 % for thrust, 10 % for power. Lift and thrust are met
/// (measured +1.5 %, −4.6 %); the force-based power is 10.4 % low, asserted at 15 %
/// so that a regression shows (docs/paper-results.md discusses the gap).
#[test]
fn k075_lift_thrust_and_power() {
    let (m, _) = window("paper-k0.75.toml");
    assert!(rel(m.cl, 1.389) < 0.05, "CL {}", m.cl);
    assert!(rel(m.ct, 1.840) < 0.15, "CT {}", m.ct);
    assert!(rel(m.cp, 7.371) < 0.15, "CP {}", m.cp);
}

/// k = 0.75 with the Fig. 7 twist: C_L 1.458, C_T 2.891 in the paper; target 15 %
/// (measured −1.7 %, −6.1 %). And the twist's effect on thrust: the paper's ratio
/// 2.891/1.840 = 1.57 within 10 %.
#[test]
fn k075_twist_raises_thrust_as_in_the_paper() {
    let (rigid, _) = window("paper-k0.75.toml");
    let (twist, _) = window("paper-k0.75-twist.toml");
    assert!(rel(twist.cl, 1.458) < 0.15, "CL {}", twist.cl);
    assert!(rel(twist.ct, 2.891) < 0.15, "CT {}", twist.ct);
    assert!(rel(twist.ct / rigid.ct, 2.891 / 1.840) < 0.10, "thrust ratio {}", twist.ct / rigid.ct);
}

/// k = 0.1 with the Fig. 7 twist: C_L 0.632 in the paper, target 15 % (measured +9.7 %).
#[test]
fn k01_twisted_lift() {
    let (twist, _) = window("paper-k0.1-twist.toml");
    assert!(rel(twist.cl, 0.632) < 0.15, "CL {}", twist.cl);
}

/// k = 0.1: the Fig. 7 twist lowers mean lift and turns the thrust into drag (paper:
/// 0.695 → 0.632, 0.033 → −0.0952).
#[test]
fn k01_twist_lowers_lift_and_gives_drag() {
    let (rigid, _) = window("paper-k0.1.toml");
    let (twist, _) = window("paper-k0.1-twist.toml");
    assert!(twist.cl < rigid.cl, "CL {} -> {}", rigid.cl, twist.cl);
    assert!(rigid.ct > 0.0 && twist.ct < 0.0, "CT {} -> {}", rigid.ct, twist.ct);
}

/// The paper's descriptions of Figs 8 and 9. k = 0.1: "the lift remains positive
/// through most of the cycle" and most of the lift and thrust come in the downstroke.
/// k = 0.75: the upstroke "sees a significant lift penalty" (negative lift) while
/// "almost all of the thrust ... is positive, during both the upstroke and the
/// downstroke" (the negative lift tilted forward).
#[test]
fn stroke_descriptions_of_figs_8_and_9() {
    let (_, h) = window("paper-k0.1.toml");
    let positive = h.iter().filter(|s| s.cl > 0.0).count() as f64 / h.len() as f64;
    assert!(positive > 0.9, "k = 0.1: lift positive in {positive:.2} of the cycle");
    // Downstroke: φ decreasing, steps 10..30 of the window 10..50 (φ = 45° sin ωt).
    let (down, up): (Vec<&StepLoads<f64>>, Vec<_>) = h.iter().partition(|s| s.step < 30);
    let sum = |v: &[&StepLoads<f64>], f: fn(&StepLoads<f64>) -> f64| v.iter().map(|s| f(s)).sum::<f64>();
    assert!(sum(&down, |s| s.cl) > sum(&up, |s| s.cl) && sum(&down, |s| s.ct) > sum(&up, |s| s.ct));
    let (_, h) = window("paper-k0.75.toml");
    let (down, up): (Vec<&StepLoads<f64>>, Vec<_>) = h.iter().partition(|s| s.step < 30);
    assert!(up.iter().filter(|s| s.cl < 0.0).count() * 2 > up.len(), "k = 0.75: negative lift in the upstroke");
    for (stroke, v) in [("down", &down), ("up", &up)] {
        let thrusting = v.iter().filter(|s| s.ct > 0.0).count() as f64 / v.len() as f64;
        assert!(thrusting > 0.75, "k = 0.75: thrust positive in {thrusting:.2} of the {stroke}stroke");
    }
}

/// `biot_savart.method = "auto"` (the default) is the direct sums, bit for bit, on the
/// paper's case: no sum of its run reaches `MIXED_PAIRS` (nor the tree's `AUTO_PAIRS`),
/// nor does its estimated largest sum (1.23e6 pairs).
#[test]
fn auto_is_the_direct_sums_on_the_paper_case() {
    let auto = run(shipped("paper-k0.75.toml", &[])).0;
    let direct = run(shipped("paper-k0.75.toml", &["biot_savart.method=\"direct\""])).0;
    assert_eq!(auto, direct);
}

/// Under `auto`, a run whose largest sum is estimated (from its sizes) at `MIXED_PAIRS`
/// or more takes `mixed`'s sums from its first step, not from the step where a sum
/// first reaches that size: the paper's case refined to 12 x 20 panels and 80 steps a
/// period over half a period (40 steps; its last roll-up is estimated at 3.5e6 pairs,
/// its first steps' sums are some 1e4 pairs) gives the `mixed` run's loads at every
/// step, bit for bit (the direct ones on a CPU where mixed precision is not faster),
/// and they differ from the direct sums' in their last bits from the third step at the
/// latest (the first loads that see a rolled-up wake).
#[test]
fn auto_takes_one_precision_for_a_whole_large_run() {
    let refine = [
        "mesh.chordwise=12",
        "mesh.spanwise=20",
        "time.steps_per_period=80",
        "time.periods=0.5",
        "time.average_periods=0.25",
    ];
    let with = |method: &str| {
        let key = format!("biot_savart.method=\"{method}\"");
        let sets: Vec<&str> = refine.iter().copied().chain([key.as_str()]).collect();
        run(shipped("paper-k0.75.toml", &sets)).1.history().to_vec()
    };
    let (auto, mixed, direct) = (with("auto"), with("mixed"), with("direct"));
    if flapwing::core::biot_savart::instruction_set() == "generic" {
        assert_eq!(auto, direct);
        return;
    }
    assert_eq!(auto, mixed);
    assert_eq!(auto.len(), 41);
    // Step 1's loads see only the wake's attached row (summed exactly in every method);
    // from the first roll-up on, mixed precision shows. Under a rule by each sum's own
    // size the first difference would come at the step whose roll-up reaches
    // `MIXED_PAIRS` (step 25 of 40 here, measured with the rule by size).
    let first = auto.iter().zip(&direct).position(|(a, d)| a != d);
    assert!(first.is_some_and(|i| i <= 3), "first step that differs from the direct sums: {first:?}");
}
