//! Benchmarks of the sensitivities (issue #3's cost targets): the whole gradient (all
//! functions) by the direct method for 2, 14 and 28 design variables against one
//! simulation of the same case, the dual-number reference, and where the direct
//! method's time goes: the Biot–Savart kernel with its hand-derived derivatives at
//! 2, 4, 16 and 32 tangent directions against the value kernel on the same pairs, and
//! on a wake-sized lattice summed per vertex against per segment; reverse mode's sum
//! and its backward sweep on the same lattices (`kernel_adjoint_wake_rows`).
//!
//! And whole optimizations with their simulation counts (`optimize_row`).
//!
//! Run with `cargo bench --bench gradient`; compare rows of one run (the machine is
//! shared and noisy).

#![allow(clippy::expect_used)] // a benchmark of a shipped case may stop on failure

use flapwing::case::Case;
use flapwing::core::biot_savart::{Points, Segments, Velocities, add_induced, add_induced_tangent};
use flapwing::core::params::Params;
use flapwing::core::sensitivity::tangent::Tangent;
use flapwing::core::sensitivity::{Method, gradients};
use flapwing::core::solver::Simulation;
use flapwing::core::vec3::Vec3;

fn main() {
    divan::main();
}

/// Table 3's rows at k = 0.75 (paper lattice, 50 steps, free wake): row 2 is a twist
/// sinusoid (2 variables), row 5 two 7-knot splines (14), row 6 four (28).
fn row(n: usize) -> Params<f64> {
    let (text, name) = match n {
        2 => (include_str!("../assets/cases/table3-row2.toml"), "table3-row2.toml"),
        5 => (include_str!("../assets/cases/table3-row5.toml"), "table3-row5.toml"),
        _ => (include_str!("../assets/cases/table3-row6.toml"), "table3-row6.toml"),
    };
    Case::from_toml_str(text, name, &[]).expect("shipped case is valid").resolve().expect("resolves")
}

/// One simulation of Table 3 row 6 (the morphing costs nothing measurable: the same
/// for every row).
#[divan::bench(sample_count = 10)]
fn simulation(b: divan::Bencher) {
    let p = row(6);
    b.bench_local(|| divan::black_box(Simulation::new(p.clone()).run().expect("runs")));
}

/// The whole gradient by the direct method: Table 3 rows 2 (2 variables), 5 (14), 6 (28).
#[divan::bench(args = [2, 5, 6], sample_count = 5)]
fn direct_gradient_row(b: divan::Bencher, r: usize) {
    let p = row(r);
    b.bench_local(|| divan::black_box(gradients(&p, Method::Direct).expect("runs")));
}

/// The whole gradient by reverse mode (one recorded run and one backward sweep,
/// whatever the number of variables): the same rows.
#[divan::bench(args = [2, 5, 6], sample_count = 5)]
fn adjoint_gradient_row(b: divan::Bencher, r: usize) {
    let p = row(r);
    b.bench_local(|| divan::black_box(gradients(&p, Method::Adjoint).expect("runs")));
}

/// The dual-number reference for Table 3 row 2 (one dual run per variable).
#[divan::bench(sample_count = 3)]
fn dual_gradient_row2(b: divan::Bencher) {
    let p = row(2);
    b.bench_local(|| divan::black_box(gradients(&p, Method::Dual).expect("runs")));
}

/// A roll-up-sized problem: 550 wake corners under 2400 segments (step 50's free wake).
fn pairs<T: flapwing::core::real::Real>(lift: impl Fn(f64, usize) -> T) -> (Segments<T>, Points<T>) {
    let mut segs = Segments::new();
    let mut pts = Points::default();
    let v = |x: f64, y: f64, z: f64, k: usize| Vec3::new(lift(x, k), lift(y, k + 1), lift(z, k + 2));
    for k in 0..2400 {
        let t = k as f64 * 0.01;
        segs.push(v(t, t.sin(), 0.1, k), v(t + 0.01, (t + 0.01).sin(), 0.1, k + 3), lift(1.0, k + 6));
    }
    for k in 0..550 {
        let t = k as f64 * 0.02;
        pts.push(v(t.cos(), 0.5 * t, t.sin(), k + 9));
    }
    (segs, pts)
}

/// The value kernel on the roll-up-sized problem (1.3e6 pairs).
#[divan::bench]
fn kernel_value(b: divan::Bencher) {
    let (segs, pts) = pairs(|x, _| x);
    let mut out = Velocities::default();
    b.bench_local(|| {
        out.zeroed(pts.len());
        add_induced(&segs, &pts, 1e-6, &mut out);
        divan::black_box(out.u[0])
    });
}

/// The same pairs with the hand-derived derivatives along N directions.
#[divan::bench(consts = [2, 4, 16, 28, 32])]
fn kernel_tangent<const N: usize>(b: divan::Bencher) {
    let (segs, pts) = pairs(|x, k| {
        let mut t = Tangent::<N>::constant(x);
        t.d = std::array::from_fn(|d| ((k + d) as f64).sin());
        t
    });
    let mut out = Velocities::default();
    b.bench_local(|| {
        out.zeroed(pts.len());
        add_induced_tangent(&[&segs], &pts, 1e-6, &mut out);
        divan::black_box(out.u[0].d[0])
    });
}

/// A wake-sized lattice in both forms: 50 x 11 corners (550, the points too) with their
/// mirror images, 2078 segments, as lattice sets (vertices recorded) and as the same
/// segments pushed one by one.
fn lattice<const N: usize>() -> ([Segments<Tangent<N>>; 2], [Segments<Tangent<N>>; 2], Points<Tangent<N>>) {
    lattice_of(50, 11)
}

/// [`lattice`] with `rows` x `cols` corners.
fn lattice_of<const N: usize>(
    rows: usize,
    cols: usize,
) -> ([Segments<Tangent<N>>; 2], [Segments<Tangent<N>>; 2], Points<Tangent<N>>) {
    use flapwing::core::lattice::push_lattice_segments;
    let t = |x: f64, k: usize| {
        let mut t = Tangent::<N>::constant(x);
        t.d = std::array::from_fn(|d| ((k + d) as f64).sin());
        t
    };
    let corners: Vec<Vec3<Tangent<N>>> = (0..rows * cols)
        .map(|k| {
            let (i, j) = ((k / cols) as f64, (k % cols) as f64);
            Vec3::new(t(0.1 * i, k), t(0.3 * j + 0.01 * i, k + 1), t(0.1 * (0.3 * i).sin(), k + 2))
        })
        .collect();
    let gamma: Vec<Tangent<N>> = (0..(rows - 1) * (cols - 1)).map(|k| t((0.1 * k as f64).cos(), k + 3)).collect();
    let (mut span, mut chord) = (Segments::new(), Segments::new());
    push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
    let loose = |s: &Segments<Tangent<N>>| {
        let mut l = Segments::new();
        for k in 0..s.len() {
            l.push(s.a(k), s.b(k), s.gamma(k));
        }
        l
    };
    let plain = [loose(&span), loose(&chord)];
    let mut pts = Points::default();
    for &c in &corners {
        pts.push(c);
    }
    ([span, chord], plain, pts)
}

/// The tangent kernel on the wake-sized lattice: summed per vertex (`lattice`) and per
/// segment (`segments`, the same segments without their vertices), side by side.
#[divan::bench(consts = [8, 16, 28, 32], args = ["lattice", "segments"])]
fn kernel_tangent_wake<const N: usize>(b: divan::Bencher, form: &str) {
    let (lat, plain, pts) = lattice::<N>();
    let sets = if form == "lattice" { [&lat[0], &lat[1]] } else { [&plain[0], &plain[1]] };
    let mut out = Velocities::default();
    b.bench_local(|| {
        out.zeroed(pts.len());
        add_induced_tangent(&sets, &pts, 1e-6, &mut out);
        divan::black_box(out.u[0].d[0])
    });
}

/// The lattice kernel, 28 directions, on lattices of 11 corners across and 25, 50, 100
/// and 200 rows (the 12 x 20 / 80 run's wake reaches 101 x 21): the time per
/// segment–point pair against the size of the vertex tables.
#[divan::bench(args = [25, 50, 100, 200])]
fn kernel_tangent_wake_rows(b: divan::Bencher, rows: usize) {
    let (lat, _, pts) = lattice_of::<28>(rows, 11);
    let sets = [&lat[0], &lat[1]];
    let pairs = pts.len() * (lat[0].len() + lat[1].len());
    let mut out = Velocities::default();
    b.counter(divan::counter::ItemsCount::new(pairs)).bench_local(|| {
        out.zeroed(pts.len());
        add_induced_tangent(&sets, &pts, 1e-6, &mut out);
        divan::black_box(out.u[0].d[0])
    });
}

/// Reverse mode's sum on lattices of 11 corners across and 50 and 100 rows with their
/// images (the f64 sum and its record, then the backward sweep of three functions of
/// the velocities; the loop also records the inputs and builds the sets, work that
/// grows with the segments only): the time per segment–point pair of a roll-up's
/// adjoint.
#[divan::bench(args = [50, 100], sample_count = 20)]
fn kernel_adjoint_wake_rows(b: divan::Bencher, rows: usize) {
    use flapwing::core::biot_savart::add_induced_reverse;
    use flapwing::core::lattice::push_lattice_segments;
    use flapwing::core::sensitivity::reverse::{Recording, Rev};
    let cols = 11;
    let corners: Vec<Vec3<f64>> = (0..rows * cols)
        .map(|k| {
            let (i, j) = ((k / cols) as f64, (k % cols) as f64);
            Vec3::new(0.1 * i, 0.3 * j + 0.01 * i, 0.1 * (0.3 * i).sin())
        })
        .collect();
    let gamma: Vec<f64> = (0..(rows - 1) * (cols - 1)).map(|k| (0.1 * k as f64).cos()).collect();
    // The mirror images double the lattice's edges (as the run's sums count them).
    let edges = rows * (cols - 1) + (rows - 1) * cols;
    let pairs = corners.len() * 2 * edges;
    b.counter(divan::counter::ItemsCount::new(pairs)).bench_local(|| {
        let rec = Recording::start();
        let c: Vec<Vec3<Rev>> =
            corners.iter().map(|p| Vec3::new(rec.input(p.x), rec.input(p.y), rec.input(p.z))).collect();
        let g: Vec<Rev> = gamma.iter().map(|&x| rec.input(x)).collect();
        let (mut span, mut chord) = (Segments::new(), Segments::new());
        push_lattice_segments(&c, &g, rows, cols, true, Some(&mut span), Some(&mut chord));
        let mut pts = Points::default();
        pts.assign(&c);
        assert_eq!(span.len() + chord.len(), 2 * edges);
        let mut out = Velocities::default();
        out.zeroed(pts.len());
        add_induced_reverse(&[&span, &chord], &pts, 1e-6, &mut out);
        let (mut l, mut t, mut p) = (Rev::constant(0.0), Rev::constant(0.0), Rev::constant(0.0));
        for k in 0..pts.len() {
            let w = Rev::constant((k as f64).sin());
            l += out.w[k] * w;
            t += out.u[k];
            p += out.v[k] * w + out.w[k];
        }
        divan::black_box(rec.finish([l, t, p], &g).expect("sweeps"))
    });
}

/// A whole optimization (SLSQP, at most 60 evaluations) of Table 3 rows 2 (a twist
/// sinusoid, 2 variables) and 4 (twist and bend sinusoids, 4), from the unmorphed wing.
/// The counter is the number of SLSQP iterations, counted in a first run (printed with
/// the gradient runs and plain simulations): divan reports them per second beside the
/// time.
#[divan::bench(args = [2, 4], sample_count = 2)]
fn optimize_row(b: divan::Bencher, r: usize) {
    use flapwing::core::optimize::{Problem, optimize};
    let text = match r {
        2 => include_str!("../assets/cases/table3-row2.toml"),
        _ => include_str!("../assets/cases/table3-row4.toml"),
    };
    let case = Case::from_toml_str(text, "table3", &[]).expect("shipped case is valid");
    let problem =
        Problem::with_settings(case.resolve().expect("resolves"), case.optimize_settings().expect("settings"))
            .expect("problem");
    let o = optimize(&problem, &problem.start(), 60, &mut |_| {});
    eprintln!(
        "table3 row {r}: {} iterations, {} gradient runs, {} plain simulations",
        o.iterations, o.gradients, o.simulations
    );
    b.counter(divan::counter::ItemsCount::new(o.iterations))
        .bench_local(|| divan::black_box(optimize(&problem, &problem.start(), 60, &mut |_| {}).history.len()));
}

/// Table 3 row 6 refined to 12 x 20 panels and 80 steps a period: one simulation with
/// `auto` (the default: mixed precision in the large sums) and with exact direct sums,
/// and the 28-variable gradient by the direct method and by reverse mode (both take
/// exact direct sums under `auto`), the ratio of issue #17's target.
fn fine_row6(method: &str) -> Params<f64> {
    let mut sets = ["mesh.chordwise=12", "mesh.spanwise=20", "time.steps_per_period=80"].map(String::from).to_vec();
    sets.push(format!("biot_savart.method=\"{method}\""));
    Case::from_toml_str(include_str!("../assets/cases/table3-row6.toml"), "table3-row6.toml", &sets)
        .expect("shipped case is valid")
        .resolve()
        .expect("resolves")
}

#[divan::bench(args = ["auto", "direct"], sample_count = 3)]
fn fine_simulation(b: divan::Bencher, method: &str) {
    let p = fine_row6(method);
    b.bench_local(|| divan::black_box(Simulation::new(p.clone()).run().expect("runs")));
}

#[divan::bench(sample_count = 2)]
fn fine_direct_gradient_row6(b: divan::Bencher) {
    let p = fine_row6("auto");
    b.bench_local(|| divan::black_box(gradients(&p, Method::Direct).expect("runs")));
}

/// The same gradient by reverse mode.
#[divan::bench(sample_count = 2)]
fn fine_adjoint_gradient_row6(b: divan::Bencher) {
    let p = fine_row6("auto");
    b.bench_local(|| divan::black_box(gradients(&p, Method::Adjoint).expect("runs")));
}
