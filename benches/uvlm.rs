//! Benchmarks: the Biot–Savart kernel, one step, the whole paper case at growing
//! step counts (with direct sums the cost grows with the cube of the steps: the
//! wake–wake roll-up), and the far-field tree against direct sums on the 12 x 20
//! panel, 80 steps a period case and on the paper case's long runs.
//!
//! Run with `cargo bench --bench uvlm`.

#![allow(clippy::expect_used)] // a benchmark of a shipped case may stop on failure

use flapwing::case::Case;
use flapwing::core::biot_savart::{Points, Segments, Velocities, add_induced};
use flapwing::core::solver::Simulation;
use flapwing::core::vec3::Vec3;

fn main() {
    divan::main();
}

fn paper_case(steps: usize) -> flapwing::core::params::Params<f64> {
    paper_case_with(steps, "auto")
}

fn paper_case_with(steps: usize, method: &str) -> flapwing::core::params::Params<f64> {
    let text = include_str!("../assets/cases/paper-k0.75.toml");
    let periods = format!("time.periods={}", steps as f64 / 40.0);
    let method = format!("biot_savart.method=\"{method}\"");
    let case = Case::from_toml_str(text, "paper-k0.75.toml", &[periods, method]).expect("shipped case is valid");
    case.resolve().expect("shipped case resolves")
}

/// 1000 segments on 1000 points: 1e6 segment–point pairs per iteration.
#[divan::bench]
fn kernel_1e6_pairs(b: divan::Bencher) {
    let mut segs = Segments::new();
    let mut pts = Points::default();
    for k in 0..1000 {
        let t = k as f64 * 0.01;
        segs.push(Vec3::new(t, t.sin(), 0.1), Vec3::new(t + 0.01, (t + 0.01).sin(), 0.1), 1.0);
        pts.push(Vec3::new(t.cos(), 0.5 * t, t.sin()));
    }
    let mut out = Velocities::default();
    b.bench_local(|| {
        out.zeroed(pts.len());
        add_induced(&segs, &pts, 1e-6, &mut out);
        divan::black_box(out.u[0])
    });
}

/// Step 50 of the paper case (the costliest step of the run: the longest wake).
#[divan::bench]
fn one_step_at_50(b: divan::Bencher) {
    let p = paper_case(51);
    b.with_inputs(|| {
        let mut sim = Simulation::new(p.clone());
        for _ in 0..49 {
            sim.advance().expect("paper case runs");
        }
        sim
    })
    .bench_local_values(|mut sim| {
        sim.advance().expect("paper case runs");
        sim
    });
}

/// The whole paper case (k = 0.75, free wake, mirror images) at 50..400 steps, with
/// the default `biot_savart.method = "auto"` (exact direct sums at 50 steps, mixed
/// precision from the first step in the longer runs).
#[divan::bench(args = [50, 100, 200, 400], sample_count = 5)]
fn paper_case_steps(b: divan::Bencher, steps: usize) {
    let p = paper_case(steps);
    b.bench_local(|| {
        let mut sim = Simulation::new(p.clone());
        divan::black_box(sim.run().expect("paper case runs"))
    });
}

/// The paper case at 200 and 400 steps with direct sums only (`"direct"`): beside
/// `paper_case_steps`, what `auto`'s mixed precision and tree save in the long runs.
#[divan::bench(args = [200, 400], sample_count = 3)]
fn paper_case_steps_direct(b: divan::Bencher, steps: usize) {
    let p = paper_case_with(steps, "direct");
    b.bench_local(|| {
        let mut sim = Simulation::new(p.clone());
        divan::black_box(sim.run().expect("paper case runs"))
    });
}

/// The paper case at k = 0.75 refined to 12 x 20 panels and 80 steps a period (1.25
/// periods, 100 steps, 2000 wake panels at the end), free wake: direct sums, `auto`
/// (the default), the tree for every wake sum and mixed precision for every wake sum.
#[divan::bench(args = ["direct", "auto", "tree", "mixed"], sample_count = 5)]
fn fine_12x20_80(b: divan::Bencher, method: &str) {
    let text = include_str!("../assets/cases/paper-k0.75.toml");
    let sets = ["mesh.chordwise=12", "mesh.spanwise=20", "time.steps_per_period=80"].map(String::from);
    let mut sets = sets.to_vec();
    sets.push(format!("biot_savart.method=\"{method}\""));
    let p = Case::from_toml_str(text, "paper-k0.75.toml", &sets).expect("valid").resolve().expect("resolves");
    b.bench_local(|| divan::black_box(Simulation::new(p.clone()).run().expect("runs")));
}

/// The wing's influence matrix at 12 x 20 panels with images (240 x 240, built every
/// step): the edge-shared, vectorised production code against its ring-by-ring
/// definition (the same bits; the code before the edge sharing).
#[divan::bench(args = ["edges", "rings"])]
fn influence_matrix_12x20(b: divan::Bencher, how: &str) {
    use flapwing::core::biot_savart::{influence_matrix, influence_matrix_by_rings};
    use flapwing::core::lattice::Lattice;
    let (rows, cols) = (101, 21);
    let mut nodes = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            let (x, y) = (0.1 * i as f64 / 12.0, 0.5 * j as f64 / 20.0);
            nodes.push(Vec3::new(x, y, 0.02 * (30.0 * x).sin() + 0.05 * x * y));
        }
    }
    let mut lat = Lattice::default();
    lat.build(&nodes, rows, cols, flapwing::core::params::LastRing::KatzPlotkin);
    let mut matrix = Vec::new();
    b.bench_local(|| {
        if how == "rings" {
            influence_matrix_by_rings(&lat, true, 1e-8, &mut matrix);
        } else {
            influence_matrix(&lat, true, 1e-8, &mut matrix);
        }
        divan::black_box(matrix[0])
    });
}

/// A rolled-up wake's roll-up sum in miniature: a 100 x 20 ring lattice and its
/// mirror image (8,240 segments) at its own 2,121 corners, 1.7e7 pairs, by the `f64`
/// production kernel (each point's distance to each segment end once) against the
/// per-segment kernel of the dual numbers (two distances a segment): the same bits.
#[divan::bench(args = ["production", "per_segment", "mixed"], sample_count = 10)]
fn lattice_roll_up_sum(b: divan::Bencher, kernel: &str) {
    use flapwing::core::biot_savart::{add_induced_sets, add_induced_sets_generic, add_induced_sets_mixed};
    let (rows, cols) = (101, 21);
    let mut corners = Vec::new();
    for r in 0..rows {
        for j in 0..cols {
            let (x, y) = (0.05 * r as f64, 0.04 * j as f64);
            corners.push(Vec3::new(x, y, 0.1 * (x * 3.0).sin() * (1.0 + y)));
        }
    }
    let gamma: Vec<f64> = (0..(rows - 1) * (cols - 1)).map(|k| (k as f64 * 0.37).sin()).collect();
    let (mut span, mut chord) = (Segments::new(), Segments::new());
    flapwing::core::lattice::push_lattice_segments(
        &corners,
        &gamma,
        rows,
        cols,
        true,
        Some(&mut span),
        Some(&mut chord),
    );
    let mut pts = Points::default();
    pts.assign(&corners);
    let mut out = Velocities::default();
    b.bench_local(|| {
        out.zeroed(pts.len());
        if kernel == "per_segment" {
            add_induced_sets_generic(&[&span, &chord], &pts, 1e-6, &mut out);
        } else if kernel == "mixed" {
            add_induced_sets_mixed(&[&span, &chord], &pts, 1e-6, &mut out);
        } else {
            add_induced_sets(&[&span, &chord], &pts, 1e-6, &mut out);
        }
        divan::black_box(out.u[0])
    });
}
