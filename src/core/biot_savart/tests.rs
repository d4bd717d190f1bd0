//! Kernel identities (docs/method.md, "The validation ladder", first rung).
use super::lattice::vertex_forms;
use super::tangent::{FACTOR_FROM, LATTICE_FROM};
use super::*;
use std::f64::consts::PI;

fn v3(x: f64, y: f64, z: f64) -> Vec3<f64> {
    Vec3::new(x, y, z)
}

/// A long straight segment approaches the infinite line: |u| = Γ/(2πh) (Katz &
/// Plotkin, Low-Speed Aerodynamics, Eq 2.68 with both angles → 0, π). Half-length
/// 1e4 h: the finite-length error is below 1e-8 relative.
#[test]
fn long_segment_matches_infinite_line() {
    let h = 0.3;
    let u = segment_velocity(v3(0.0, 0.0, h), v3(-3e3, 0.0, 0.0), v3(3e3, 0.0, 0.0), 2.0, 0.0);
    let exact = 2.0 / (2.0 * PI * h);
    // r0 along +x, P above: (r1 × r2) points along −y by the right-hand rule.
    assert!((u.y + exact).abs() < 1e-8 * exact, "{u:?} vs {exact}");
    assert!(u.x.abs() < 1e-12 && u.z.abs() < 1e-12);
}

/// Finite segment against the angle form Γ/(4πh)(cos β1 − cos β2) (K&P Eq 2.68).
#[test]
fn finite_segment_matches_angle_form() {
    let (a, b, p) = (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0), v3(0.2, 0.5, 0.0));
    let h = 0.5;
    let cos1 = 0.2 / (0.2f64 * 0.2 + 0.25).sqrt();
    let cos2 = -0.8 / (0.8f64 * 0.8 + 0.25).sqrt();
    let exact = (cos1 - cos2) / (4.0 * PI * h);
    let u = segment_velocity(p, a, b, 1.0, 0.0);
    assert!((u.z - exact).abs() < 1e-14, "{} vs {exact}", u.z);
}

/// A square ring of side L induces 2√2 Γ/(πL) at its centre, along its normal
/// (four segments of Eq 2.68 with β = 45°, 135°).
#[test]
fn square_ring_centre() {
    let l = 0.7;
    let c = [v3(0.0, 0.0, 0.0), v3(l, 0.0, 0.0), v3(l, l, 0.0), v3(0.0, l, 0.0)];
    let mut segs = Segments::new();
    for k in 0..4 {
        segs.push(c[k], c[(k + 1) % 4], 1.0);
    }
    let mut pts = Points::default();
    pts.push(v3(l / 2.0, l / 2.0, 0.0));
    let mut out = Velocities::default();
    out.zeroed(1);
    add_induced(&segs, &pts, 0.0, &mut out);
    let exact = 2.0 * 2f64.sqrt() / (PI * l);
    assert!((out.w[0] - exact).abs() < 1e-13 * exact, "{} vs {exact}", out.w[0]);
}

/// The image of a segment is its mirror with reversed direction: the y-velocity
/// of a segment and its image cancels on the symmetry plane, the x and z add.
#[test]
fn mirror_image_keeps_symmetry_plane_free_of_crossflow() {
    let mut segs = Segments::new();
    segs.push_mirrored(v3(0.1, 0.3, 0.2), v3(0.9, 0.7, -0.1), 1.3, true);
    let mut pts = Points::default();
    pts.push(v3(0.4, 0.0, 0.5));
    let mut out = Velocities::default();
    out.zeroed(1);
    add_induced(&segs, &pts, 0.0, &mut out);
    assert!(out.v[0].abs() < 1e-15, "crossflow {}", out.v[0]);
    assert!(out.u[0].abs() > 1e-3 || out.w[0].abs() > 1e-3);
}

/// The parallel path and the serial kernel agree bit for bit (each point's sum
/// runs over segments in the same order).
#[test]
fn parallel_equals_serial() {
    let mut segs = Segments::new();
    for k in 0..200 {
        let t = k as f64 * 0.1;
        segs.push(v3(t.cos(), t.sin(), 0.1 * t), v3((t + 0.1).cos(), (t + 0.1).sin(), 0.1 * t + 0.01), 0.5 + 0.01 * t);
    }
    let mut pts = Points::default();
    for k in 0..300 {
        let t = k as f64 * 0.037;
        pts.push(v3(0.5 * t.sin(), 0.3 * t.cos(), 0.05 * t));
    }
    let mut par = Velocities::default();
    par.zeroed(pts.len());
    add_induced(&segs, &pts, 1e-4, &mut par);
    let mut ser = Velocities::default();
    ser.zeroed(pts.len());
    kernel(&segs, 0..segs.len(), &pts.x, &pts.y, &pts.z, 1e-4, &mut ser.u, &mut ser.v, &mut ser.w);
    assert_eq!(par.u, ser.u);
    assert_eq!(par.w, ser.w);
}

/// A value with made-up, smooth tangents (`salt` tells the coordinates apart).
fn test_tangent<const N: usize>(v: f64, salt: f64) -> Tangent<N> {
    let mut x = Tangent::<N>::constant(v);
    x.d = std::array::from_fn(|d| ((d as f64 + 1.0) * v + salt).sin());
    x
}

/// A curved `rows` x `cols` lattice moving along every direction, and its rings'
/// circulations.
fn test_lattice<const N: usize>(rows: usize, cols: usize) -> (Vec<Vec3<Tangent<N>>>, Vec<Tangent<N>>) {
    let t = test_tangent::<N>;
    let corners = (0..rows * cols)
        .map(|k| {
            let (i, j) = ((k / cols) as f64, (k % cols) as f64);
            Vec3::new(t(0.3 * i + 0.02 * j, 0.0), t(0.25 * j + 0.1, 1.0), t(0.05 * (i * j).sin(), 2.0))
        })
        .collect();
    let gamma = (0..(rows - 1) * (cols - 1)).map(|k| t(0.4 + 0.1 * k as f64, 3.0)).collect();
    (corners, gamma)
}

/// The tangent kernel gives the same bits on 1 and on 3 threads (chunks of 32 and
/// 16 points, and the points' blocks with them): a lattice with images and enough
/// pairs to split the points. (It passes with the chunks not rounded to whole
/// blocks, too: faer sums every row of the product in the same order.)
#[test]
fn tangent_kernel_does_not_depend_on_thread_count() {
    use crate::core::lattice::push_lattice_segments;
    const N: usize = 9;
    let (rows, cols) = (8, 9);
    let t = test_tangent::<N>;
    let (corners, gamma) = test_lattice::<N>(rows, cols);
    let (mut span, mut chord) = (Segments::new(), Segments::new());
    push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
    let mut pts = Points::default();
    for k in 0..101 {
        let x = k as f64;
        pts.push(Vec3::new(t(0.03 * x - 0.2, 4.0), t(0.02 * x - 0.6, 5.0), t(0.2 + 0.001 * x, 6.0)));
    }
    assert!(pts.len() * (span.len() + chord.len()) * (1 + N / 4) >= SERIAL_PAIRS, "several chunks");
    let on = |threads: usize| {
        let mut out = Velocities::default();
        out.zeroed(pts.len());
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        pool.install(|| add_induced_tangent(&[&span, &chord], &pts, 1e-3, &mut out));
        out
    };
    let (one, three) = (on(1), on(3));
    for i in 0..pts.len() {
        for (a, b) in [(&one.u[i], &three.u[i]), (&one.v[i], &three.v[i]), (&one.w[i], &three.w[i])] {
            assert_eq!(a.v.to_bits(), b.v.to_bits(), "point {i} value");
            assert!(a.d.iter().zip(&b.d).all(|(x, y)| x.to_bits() == y.to_bits()), "point {i} tangents");
        }
    }
}

/// The hand-derived kernel derivatives (Eqs 18–19) against forward-mode dual
/// numbers of the value kernel, one direction at a time: points, both ends and the
/// circulation all moving, with and without a core, including a point on a
/// segment's end (zero velocity, the `r/|r|` convention) and one inside the core.
/// 1e-10 relative: both are exact up to roundoff in different operation orders.
/// Three directions run the pairwise kernel, nine the factored one.
#[test]
fn tangent_kernel_matches_dual_numbers() {
    const { assert!(3 < FACTOR_FROM && 9 >= FACTOR_FROM) };
    tangent_kernel_matches_dual_numbers_along::<3>();
    tangent_kernel_matches_dual_numbers_along::<9>();
}

fn tangent_kernel_matches_dual_numbers_along<const N: usize>() {
    use num_dual::Dual64;
    let seg = |k: usize| {
        let t = k as f64 * 0.37;
        (v3(t.cos(), t.sin(), 0.1 * t), v3((t + 0.4).cos(), (t + 0.3).sin(), 0.1 * t - 0.05), 0.5 + 0.1 * t)
    };
    let pt = |k: usize| {
        let t = k as f64 * 0.23;
        v3(0.5 * t.sin(), 0.3 * t.cos(), 0.05 * t)
    };
    // Tangent along direction d of every input: a smooth made-up field.
    let dir = |d: usize, x: f64, salt: f64| ((d as f64 + 1.0) * x + salt).sin();
    let lift = |x: Vec3<f64>, salt: f64| {
        let c = |v: f64, s: f64| {
            let mut t = Tangent::<N>::constant(v);
            for d in 0..N {
                t.d[d] = dir(d, v, s);
            }
            t
        };
        Vec3::new(c(x.x, salt), c(x.y, salt + 1.0), c(x.z, salt + 2.0))
    };
    let lift_dual = |x: Vec3<f64>, salt: f64, d: usize| {
        let c = |v: f64, s: f64| Dual64::new(v, dir(d, v, s));
        Vec3::new(c(x.x, salt), c(x.y, salt + 1.0), c(x.z, salt + 2.0))
    };
    for core2 in [0.0, 1e-3] {
        let (mut segs, mut pts) = (Segments::<Tangent<N>>::new(), Points::default());
        for k in 0..40 {
            let (a, b, g) = seg(k);
            let mut gt = Tangent::<N>::constant(g);
            gt.d = std::array::from_fn(|d| dir(d, g, 7.0));
            segs.push(lift(a, 0.0), lift(b, 3.0), gt);
        }
        for k in 0..30 {
            pts.push(lift(pt(k), 5.0));
        }
        // On segment 0's start (moving with it) and inside segment 1's core.
        pts.push(segs.a(0));
        let (a1, b1, _) = seg(1);
        pts.push(lift((a1 + b1) * 0.5 + v3(0.0, 0.0, 1e-2), 9.0));
        let mut out = Velocities::default();
        out.zeroed(pts.len());
        add_induced_tangent(&[&segs], &pts, core2, &mut out);
        for d in 0..N {
            let (mut ds, mut dp) = (Segments::<Dual64>::new(), Points::default());
            for k in 0..40 {
                let (a, b, g) = seg(k);
                ds.push(lift_dual(a, 0.0, d), lift_dual(b, 3.0, d), Dual64::new(g, dir(d, g, 7.0)));
            }
            for k in 0..30 {
                dp.push(lift_dual(pt(k), 5.0, d));
            }
            dp.push(ds.a(0));
            dp.push(lift_dual((a1 + b1) * 0.5 + v3(0.0, 0.0, 1e-2), 9.0, d));
            let mut dout = Velocities::default();
            dout.zeroed(dp.len());
            add_induced_sets_generic(&[&ds], &dp, Dual64::from_re(core2), &mut dout);
            for i in 0..dp.len() {
                for (t, r) in [(&out.u[i], &dout.u[i]), (&out.v[i], &dout.v[i]), (&out.w[i], &dout.w[i])] {
                    let scale = r.eps.abs().max(1e-3);
                    assert!((t.v - r.re).abs() < 1e-12 * r.re.abs().max(1.0), "value {i}: {} vs {}", t.v, r.re);
                    assert!(
                        (t.d[d] - r.eps).abs() < 1e-10 * scale,
                        "core2 {core2} point {i} dir {d}: {} vs {}",
                        t.d[d],
                        r.eps
                    );
                }
            }
        }
    }
}

/// The lattice kernel (vertex sums) equals the factored kernel on the same
/// segments pushed one by one: a mirrored lattice, split as the wake's attached
/// row is, against 13 points (a short last block) that include a lattice vertex and
/// an image vertex. 1e-12 relative: the same terms summed in another order.
/// At 3 directions against the pairwise kernel, at 9 against the factored one.
#[test]
fn lattice_kernel_equals_segment_kernel() {
    const { assert!(3 >= LATTICE_FROM && 3 < FACTOR_FROM && 9 >= FACTOR_FROM) };
    lattice_kernel_equals_segment_kernel_along::<3>();
    lattice_kernel_equals_segment_kernel_along::<9>();
}

fn lattice_kernel_equals_segment_kernel_along<const N: usize>() {
    use crate::core::lattice::push_lattice_segments;
    let (rows, cols) = (4, 5);
    let t = test_tangent::<N>;
    let (corners, gamma) = test_lattice::<N>(rows, cols);
    let (mut span, mut chord, mut front) = (Segments::new(), Segments::new(), Segments::new());
    push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
    span.split_front_into(2 * (cols - 1), &mut front);
    // The same segments, pushed plainly.
    let loose = |s: &Segments<Tangent<N>>| {
        let mut l = Segments::new();
        for k in 0..s.len() {
            l.push(s.a(k), s.b(k), s.gamma(k));
        }
        l
    };
    let (lspan, lchord, lfront) = (loose(&span), loose(&chord), loose(&front));
    // A second lattice numbered from 0 as well, moving otherwise: its own table.
    let other: Vec<Vec3<Tangent<N>>> =
        corners.iter().map(|c| Vec3::new(c.x, c.y, t(c.z.v + 0.3 * c.x.v + 0.4, 7.0))).collect();
    let mut ospan = Segments::new();
    push_lattice_segments(&other, &gamma, rows, cols, true, Some(&mut ospan), None);
    let lospan = loose(&ospan);
    let (forms, others) = vertex_forms(&[&front, &ospan, &span, &chord, &lspan]);
    let members: Vec<Vec<usize>> = forms.iter().map(|f| f.sets.clone()).collect();
    assert_eq!(members, [vec![0, 2, 3], vec![1]], "one lattice's sets share a table, the other's apart");
    assert_eq!(forms[0].dv.len(), rows * cols, "each vertex of the shared table once");
    assert_eq!(others, [4], "plain pushes keep the segment kernel");
    let mut pts = Points::default();
    for k in 0..11 {
        let x = k as f64;
        pts.push(Vec3::new(t(0.1 * x - 0.2, 4.0), t(0.13 * x - 0.6, 5.0), t(0.2 + 0.01 * x, 6.0)));
    }
    pts.push(corners[7]);
    pts.push(corners[12].mirror_y());
    for core2 in [0.0, 1e-3] {
        let (mut a, mut b) = (Velocities::default(), Velocities::default());
        a.zeroed(pts.len());
        b.zeroed(pts.len());
        add_induced_tangent(&[&front, &ospan, &span, &chord], &pts, core2, &mut a);
        add_induced_tangent(&[&lfront, &lospan, &lspan, &lchord], &pts, core2, &mut b);
        for i in 0..pts.len() {
            for (x, y) in [(&a.u[i], &b.u[i]), (&a.v[i], &b.v[i]), (&a.w[i], &b.w[i])] {
                let scale = y.d.iter().fold(y.v.abs(), |m, d| m.max(d.abs())).max(1e-3);
                assert!((x.v - y.v).abs() < 1e-12 * scale, "point {i} value: {} vs {}", x.v, y.v);
                for d in 0..N {
                    assert!((x.d[d] - y.d[d]).abs() < 1e-12 * scale, "point {i} dir {d}: {} vs {}", x.d[d], y.d[d]);
                }
            }
        }
    }
}

/// The point at a segment's own end gets zero, and the core term keeps a point on
/// the segment's interior finite.
#[test]
fn self_influence_is_zero_and_core_is_finite() {
    let (a, b) = (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0));
    assert_eq!(segment_velocity(a, a, b, 1.0, 1e-4), Vec3::zero());
    let on = segment_velocity(v3(0.5, 0.0, 0.0), a, b, 1.0, 1e-4);
    assert!(on.norm().is_finite());
    let near = segment_velocity(v3(0.5, 0.0, 1e-6), a, b, 1.0, 1e-4);
    assert!(near.norm() < 1.0, "core bounds the velocity: {near:?}");
}

/// The edge-shared, vectorised influence matrix is the ring-by-ring definition to the
/// last bit (the direct sums' results must not move): a cambered, twisted grid, panel
/// counts below, at and between the block size, with and without images and core.
#[test]
fn influence_matrix_is_the_ring_by_ring_sum_bit_for_bit() {
    use crate::core::lattice::Lattice;
    use crate::core::params::LastRing;
    for (rows, cols) in [(2, 3), (3, 4), (4, 6), (7, 11)] {
        let mut nodes = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                let (x, y) = (0.1 * i as f64, 0.13 * j as f64 + 0.02 * i as f64);
                nodes.push(v3(x + 0.01 * y * y, y, 0.05 * (3.0 * x).sin() + 0.1 * x * y));
            }
        }
        for last in [LastRing::KatzPlotkin, LastRing::TrailingEdge] {
            let mut lat = Lattice::default();
            lat.build(&nodes, rows, cols, last);
            for mirror in [false, true] {
                for core2 in [0.0, 1e-4] {
                    let (mut fast, mut reference) = (Vec::new(), Vec::new());
                    influence_matrix(&lat, mirror, core2, &mut fast);
                    influence_matrix_by_rings(&lat, mirror, core2, &mut reference);
                    assert_eq!(fast.len(), reference.len());
                    for (k, (a, b)) in fast.iter().zip(&reference).enumerate() {
                        assert_eq!(a.to_bits(), b.to_bits(), "{rows}x{cols} mirror {mirror} core {core2}: entry {k}");
                    }
                    assert!(reference.iter().any(|x| *x != 0.0), "a matrix to compare");
                }
            }
        }
    }
}

/// The `f64` production sums (each point's distance to each lattice vertex once) are
/// the per-segment kernel's to the last bit: two lattices numbered from 0 at different
/// positions side by side (so two vertex groups), a set of plain segments, images,
/// points on vertices and on images, point counts around the block size, serial and
/// parallel work.
/// The sets of the vertex-form tests, moved by `at`: a wing lattice, a wake lattice
/// split into its attached row and its spanwise and chordwise sets (one vertex group),
/// a plain segment; and `count` points on the wake's corners, on their images, on the
/// wing's corners and off them.
fn vertex_fixture(at: Vec3<f64>, count: usize) -> ([Segments<f64>; 5], Points<f64>) {
    use crate::core::lattice::push_lattice_segments;
    let (rows, cols) = (6, 5);
    let grid = |dz: f64| -> Vec<Vec3<f64>> {
        (0..rows * cols)
            .map(|k| {
                let (r, j) = ((k / cols) as f64, (k % cols) as f64);
                at + v3(0.3 * r, 0.25 * j + 0.01 * r * r, dz + 0.05 * (r * j).sin())
            })
            .collect()
    };
    let (wing, wake) = (grid(0.0), grid(0.4));
    let gamma: Vec<f64> = (0..(rows - 1) * (cols - 1)).map(|k| (0.7 * k as f64).cos()).collect();
    let (mut span, mut chord, mut front) = (Segments::new(), Segments::new(), Segments::new());
    push_lattice_segments(&wake, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
    span.split_front_into(2 * (cols - 1), &mut front);
    let mut other = Segments::new();
    push_lattice_segments(&wing, &gamma, rows, cols, true, Some(&mut other), None);
    let mut plain = Segments::new();
    plain.push(at + v3(-1.0, 0.2, 0.1), at + v3(2.0, 0.3, -0.1), 0.8);
    let mut pts = Points::default();
    for k in 0..count {
        let x = k as f64;
        pts.push(match k % 7 {
            0 => wake[k % wake.len()],
            1 => wake[k % wake.len()].mirror_y(),
            2 => wing[k % wing.len()],
            _ => at + v3(0.013 * x - 0.4, 0.011 * x - 1.2, 0.2 + 0.3 * (0.1 * x).sin()),
        });
    }
    ([other, front, span, chord, plain], pts)
}

#[test]
fn vertex_sums_are_the_per_segment_sums_bit_for_bit() {
    let ([other, front, span, chord, plain], _) = vertex_fixture(Vec3::zero(), 0);
    let sets = [&other, &front, &span, &chord, &plain, &other];
    for count in [1, 31, 32, 33, 500] {
        let (_, pts) = vertex_fixture(Vec3::zero(), count);
        for core2 in [0.0, 1e-3] {
            let (mut fast, mut reference) = (Velocities::default(), Velocities::default());
            fast.zeroed(count);
            reference.zeroed(count);
            add_induced_sets(&sets, &pts, core2, &mut fast);
            add_induced_sets_generic(&sets, &pts, core2, &mut reference);
            for (c, (a, b)) in
                [(&fast.u, &reference.u), (&fast.v, &reference.v), (&fast.w, &reference.w)].into_iter().enumerate()
            {
                for (i, (a, b)) in a.iter().zip(b.iter()).enumerate() {
                    assert_eq!(a.to_bits(), b.to_bits(), "{count} points, core {core2}: component {c} at point {i}");
                }
            }
            assert!(reference.u.iter().any(|x| *x != 0.0), "velocities to compare");
        }
    }
    let groups: Vec<usize> = passes(&sets, 0.0)
        .iter()
        .map(|p| match p {
            Pass::Plain(_) => 0,
            Pass::Vertices(g) => g.sets.len(),
        })
        .collect();
    assert_eq!(groups, [1, 3, 0, 1], "the wing's set, the wake's three sets in one group, the plain set, the wing's");
}

#[test]
fn mixed_precision_sums_are_the_direct_sums_to_f32_roundoff() {
    // The vertex-form tests' sets and points, far from the origin so that a rounding
    // of absolute coordinates to `f32` would show.
    let far = v3(40.0, -25.0, 13.0);
    let ([other, front, span, chord, plain], _) = vertex_fixture(far, 0);
    let sets = [&other, &front, &span, &chord, &plain, &other];
    for count in [1, 31, 32, 33, 500] {
        let (_, pts) = vertex_fixture(far, count);
        for core2 in [0.0, 1e-3] {
            let (mut mixed, mut exact) = (Velocities::default(), Velocities::default());
            mixed.zeroed(count);
            exact.zeroed(count);
            add_induced_sets_mixed(&sets, &pts, core2, &mut mixed);
            add_induced_sets(&sets, &pts, core2, &mut exact);
            let largest = (0..count).map(|i| exact.get(i).norm()).fold(0.0, f64::max);
            assert!(largest > 0.0, "velocities to compare");
            let worst = (0..count).map(|i| (mixed.get(i) - exact.get(i)).norm()).fold(0.0, f64::max) / largest;
            // Each pair's terms carry a few f32 roundings (6e-8 relative each) of
            // coordinates up to about 2 m from the block's first point, at points down
            // to 0.04 m beside a 3 m segment; 4.7e-6 at worst when written. Computed
            // with |r1||r2| + r1·r2 as the exact kernel does, the cancellation beside
            // the long segment made it 7.6e-5.
            assert!(worst < 1e-5, "{count} points, core {core2}: off by {worst:e} of the largest, {largest:e}");
            let mut serial = Velocities::default();
            serial.zeroed(count);
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
            one.install(|| add_induced_sets_mixed(&sets, &pts, core2, &mut serial));
            assert!(serial.u == mixed.u && serial.v == mixed.v && serial.w == mixed.w, "one thread or several");
        }
    }
}
