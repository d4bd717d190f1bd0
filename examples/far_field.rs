//! The far-field tree and mixed precision against direct sums (docs/performance.md, "Far-field wake"):
//!
//! 1. accuracy: the cycle means of the 12 x 20 panel, 80 steps a period cases at
//!    k = 0.1 and k = 0.75 with the tree at opening ratios θ = 0.2 … 0.7, against the
//!    direct sums' (relative error, the largest of C_L, C_T, C_P and η), and with
//!    mixed precision for every wake sum and with `auto`;
//! 2. growth: one roll-up-sized sum (every wake corner under every wake segment and
//!    its mirror image) on a synthetic wake of 20 panels across and 50 … 5000 rows
//!    (1e3 … 1e5 panels, the 12 x 20 / 80 wake's spacing and a flapping wave), timed
//!    direct and in mixed precision (up to 3e4 panels) and by the tree at the default
//!    θ, with the largest velocity errors against the direct sum.
//!
//! Prints both as Markdown tables and draws `far-field-accuracy.png` and
//! `far-field-growth.png` into the folder given as the argument (default: `.`). Run
//! with `cargo run --release --example far_field -- docs`.

use flapwing::case::Case;
use flapwing::core::biot_savart::{
    DEFAULT_THETA, Points, Segments, Velocities, add_induced, add_induced_sets_mixed, add_induced_tree,
};
use flapwing::core::lattice::push_lattice_segments;
use flapwing::core::solver::Simulation;
use flapwing::core::vec3::Vec3;
use flapwing::output::plot::{Panel, Series, figure};
use std::time::Instant;

fn means(name: &str, extra: &[String]) -> anyhow::Result<[f64; 4]> {
    let path = format!("{}/assets/cases/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut sets: Vec<String> =
        ["mesh.chordwise=12", "mesh.spanwise=20", "time.steps_per_period=80"].map(String::from).to_vec();
    sets.extend_from_slice(extra);
    let m = Simulation::new(Case::load(path.as_ref(), &sets)?.resolve()?).run()?;
    Ok([m.cl, m.ct, m.cp, m.efficiency])
}

/// A wake of `rows` x 20 panels: rows 0.052 chords apart (k = 0.75 at 80 steps a
/// period), 3 chords of half span, heaving as a 45-degree flap would, circulation
/// falling to the tip and alternating with the stroke.
fn wake(rows: usize) -> (Segments<f64>, Points<f64>) {
    let cols = 20;
    let mut corners = Vec::new();
    for i in 0..=rows {
        for j in 0..=cols {
            let (x, y) = (0.052 * i as f64, 0.15 * j as f64);
            let phase = 2.0 * std::f64::consts::PI * i as f64 / 80.0;
            corners.push(Vec3::new(-x, y, 0.7 * y * phase.sin()));
        }
    }
    let gamma: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            let phase = 2.0 * std::f64::consts::PI * i as f64 / 80.0;
            (1.0 - (j as f64 / cols as f64).powi(2)).sqrt() * phase.cos()
        })
        .collect();
    let (mut span, mut chord) = (Segments::new(), Segments::new());
    push_lattice_segments(&corners, &gamma, rows + 1, cols + 1, true, Some(&mut span), Some(&mut chord));
    for k in 0..chord.len() {
        span.push(chord.a(k), chord.b(k), chord.gamma(k));
    }
    let mut pts = Points::default();
    pts.assign(&corners);
    (span, pts)
}

/// Seconds per call (the best of `reps`) and the velocities.
fn time(reps: usize, f: impl Fn(&mut Velocities<f64>)) -> (f64, Velocities<f64>) {
    let mut best = f64::INFINITY;
    let mut out = Velocities::default();
    for _ in 0..reps {
        let t = Instant::now();
        f(&mut out);
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out)
}

fn main() -> anyhow::Result<()> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let thetas = [0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    println!("| case | θ | C_L | C_T | C_P | η | largest relative error |");
    println!("|---|---|---|---|---|---|---|");
    let mut accuracy = Vec::new();
    for name in ["paper-k0.1.toml", "paper-k0.75.toml"] {
        let direct = means(name, &["biot_savart.method=\"direct\"".into()])?;
        println!("| {name} | direct | {:.6} | {:.6} | {:.6} | {:.6} | |", direct[0], direct[1], direct[2], direct[3]);
        let mut points = Vec::new();
        for theta in thetas {
            let m = means(name, &["biot_savart.method=\"tree\"".into(), format!("biot_savart.theta={theta}")])?;
            let e = (0..4).map(|k| ((m[k] - direct[k]) / direct[k]).abs()).fold(0.0, f64::max);
            println!("| {name} | {theta} | {:.6} | {:.6} | {:.6} | {:.6} | {e:.2e} |", m[0], m[1], m[2], m[3]);
            points.push((theta, e.log10()));
        }
        for method in ["mixed", "auto"] {
            let m = means(name, &[format!("biot_savart.method=\"{method}\"")])?;
            let e = (0..4).map(|k| ((m[k] - direct[k]) / direct[k]).abs()).fold(0.0, f64::max);
            println!("| {name} | {method} | {:.6} | {:.6} | {:.6} | {:.6} | {e:.2e} |", m[0], m[1], m[2], m[3]);
        }
        accuracy.push(Series::line_with_dots(name.trim_end_matches(".toml"), points));
    }
    println!();
    println!(
        "| wake panels | segments | direct (s) | mixed (s) | tree (s) | direct / mixed | direct / tree | mixed's largest error | tree's largest error |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let (mut direct_pts, mut mixed_pts, mut tree_pts) = (Vec::new(), Vec::new(), Vec::new());
    for rows in [50, 100, 200, 500, 1000, 1500, 2000, 5000] {
        let (segs, pts) = wake(rows);
        let panels = rows * 20;
        let reps = if panels <= 4000 { 3 } else { 1 };
        let (t_tree, tree) = time(reps, |out| {
            out.zeroed(pts.len());
            add_induced_tree(&[&segs], &pts, 2.5e-3, DEFAULT_THETA, out);
        });
        tree_pts.push(((panels as f64).log10(), t_tree.log10()));
        if panels <= 30_000 {
            let (t_direct, direct) = time(reps, |out| {
                out.zeroed(pts.len());
                add_induced(&segs, &pts, 2.5e-3, out);
            });
            let (t_mixed, mixed) = time(reps, |out| {
                out.zeroed(pts.len());
                add_induced_sets_mixed(&[&segs], &pts, 2.5e-3, out);
            });
            let m = (0..pts.len()).map(|i| direct.get(i).norm()).fold(0.0, f64::max);
            let error =
                |v: &Velocities<f64>| (0..pts.len()).map(|i| (direct.get(i) - v.get(i)).norm()).fold(0.0, f64::max) / m;
            direct_pts.push(((panels as f64).log10(), t_direct.log10()));
            mixed_pts.push(((panels as f64).log10(), t_mixed.log10()));
            println!(
                "| {panels} | {} | {t_direct:.4} | {t_mixed:.4} | {t_tree:.4} | {:.1}x | {:.1}x | {:.1e} | {:.1e} |",
                segs.len(),
                t_direct / t_mixed,
                t_direct / t_tree,
                error(&mixed),
                error(&tree)
            );
        } else {
            println!("| {panels} | {} | | | {t_tree:.4} | | | | |", segs.len());
        }
    }
    figure(
        &dir.join("far-field-accuracy.png"),
        &[Panel {
            title: "Tree against direct sums: 12 x 20 panels, 80 steps a period".into(),
            x_label: "opening ratio θ".into(),
            y_label: "log10 largest relative error of the means".into(),
            series: accuracy,
        }],
        1,
        (760, 420),
    )?;
    figure(
        &dir.join("far-field-growth.png"),
        &[Panel {
            title: "One roll-up sum against wake size (20 panels across, mirrored)".into(),
            x_label: "log10 wake panels".into(),
            y_label: "log10 seconds".into(),
            series: vec![
                Series::line_with_dots("direct", direct_pts),
                Series::line_with_dots("mixed precision", mixed_pts),
                Series::line_with_dots("tree (θ = 0.3)", tree_pts),
            ],
        }],
        1,
        (760, 420),
    )?;
    Ok(())
}
