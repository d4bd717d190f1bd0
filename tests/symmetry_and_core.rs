//! Consistency of the model: half span with images equals the full span, the root
//! stays on the symmetry plane, the result does not depend on the vortex core, and
//! the flapping case becomes periodic.

#![allow(clippy::expect_used)] // tests stop on a failed run

mod common;
use common::*;

/// Half span with mirror images against the full span modelled explicitly: the same
/// physics summed in a different order. Fixed wake: agreement to roundoff (1e-10).
/// Free wake at k = 0.75 (the roll-up amplifies roundoff through 50 steps): 1e-6.
/// Both on exact sums (with a free wake the full span's estimated last roll-up, 2.4e6
/// pairs, is past `auto`'s limit for exact sums, the half span's is not).
#[test]
fn half_span_with_images_equals_full_span() {
    let direct = "biot_savart.method=\"direct\"";
    for (free, tol) in [("wake.free=false", 1e-10), ("wake.free=true", 1e-6)] {
        let half = run(shipped("paper-k0.75.toml", &[free, direct])).0;
        let full = run(shipped("paper-k0.75.toml", &[free, "wake.symmetry=false", direct])).0;
        for (a, b, what) in [(half.cl, full.cl, "CL"), (half.ct, full.ct, "CT"), (half.cp, full.cp, "CP")] {
            assert!(rel(a, b) < tol, "{free}: {what} half {a} vs full {b}");
        }
    }
}

/// The root column of the wing and of the wake stays on the symmetry plane (the
/// remedy for the unpaired root vortices of docs/method.md, "The root on the symmetry plane").
#[test]
fn root_stays_on_symmetry_plane() {
    let (_, sim) = run(shipped("paper-k0.75.toml", &[]));
    let w = sim.wake();
    for r in 0..w.rows() {
        assert_eq!(w.corners[r * w.cols].y, 0.0, "wake row {r}");
    }
    let lat = sim.lattice();
    for i in 0..lat.rows {
        assert_eq!(lat.ring(i, 0).y, 0.0);
    }
}

/// With the root on the plane, the k = 0.75 free-wake means change by less than 1 %
/// when the core radius changes tenfold (0.01c to 0.1c; measured 0.6 % in C_L). The
/// core acts only where wake vorticity is involved; the wing's own bound vortices at
/// its collocation points are singular, exact Biot–Savart.
#[test]
fn result_does_not_depend_on_core_size() {
    let a = run(shipped("paper-k0.75.toml", &["wake.core_radius_chords=0.01"])).0;
    let b = run(shipped("paper-k0.75.toml", &["wake.core_radius_chords=0.1"])).0;
    for (x, y, what) in [(a.cl, b.cl, "CL"), (a.ct, b.ct, "CT"), (a.cp, b.cp, "CP")] {
        assert!(rel(x, y) < 0.01, "{what}: {x} vs {y}");
    }
}

/// Periodicity: the means over the third and the fourth cycle agree. At k = 0.1 within
/// 1 %. At k = 0.75 the free wake stays close behind the wing and rolls up
/// irregularly, so cycle means wander: measured over cycles 2–5, C_L by ±3 %, C_T and
/// C_P by ±1 %; tolerances 5 % and 2 %.
#[test]
fn flapping_becomes_periodic() {
    for (case, tol_cl, tol) in [("paper-k0.1.toml", 0.01, 0.01), ("paper-k0.75.toml", 0.05, 0.02)] {
        let a = run(shipped(case, &["time.periods=3"])).0;
        let b = run(shipped(case, &["time.periods=4"])).0;
        assert!(rel(a.cl, b.cl) < tol_cl, "{case} CL: {} vs {}", a.cl, b.cl);
        for (x, y, what) in [(a.ct, b.ct, "CT"), (a.cp, b.cp, "CP")] {
            assert!(rel(x, y) < tol, "{case} {what}: {x} vs {y}");
        }
    }
}
