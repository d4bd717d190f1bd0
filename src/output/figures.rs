//! The optimum's figures (`flapwing optimize`): the schedules, the loads, the
//! sectional normal force and the wing's shape over the cycle, with the
//! post-processing they need (Figs 13–21).

use super::plot::{Panel, Series, figure};
use crate::core::params::Params;
use crate::core::schedule::Schedule;
use crate::core::solver::Simulation;
use anyhow::{Context, Result};
use std::path::Path;

/// The files [`optimum_figures`] writes.
pub const FIGURES: [&str; 4] = ["schedules.png", "loads.png", "normal_force.png", "shape.png"];

/// The optimum's figures: `schedules.png`, each scheduled mode's coordinate against
/// the flapping angle over the averaged cycle (the phase plots of Figs 13, 15, 16), and
/// `loads.png`, C_L, C_T and C_P against the flapping angle for the baseline (no
/// morphing) and the optimum (Figs 18, 19), and `normal_force.png`, the sectional
/// normal force along the semispan at t/T = 0, 1/4, 1/2, 3/4 of the averaged cycle
/// (Figs 20, 21), and `shape.png`, the optimum wing at six instants of the cycle
/// (Figs 14, 17).
pub fn optimum_figures(start: &Params<f64>, optimum: &Params<f64>, dir: &Path) -> Result<()> {
    let baseline = Params { morphing: start.morphing.unmorphed(), ..start.clone() };
    let from = optimum.time.average_from;
    let steps = optimum.time.steps;
    // Instants of the first period of the averaging window, as fractions of a period
    // (the window may hold several periods, or, cut short, less than one).
    let per_period = (optimum.period_s() / optimum.dt_s()).round().max(1.0) as usize;
    let at = |parts: usize| -> Vec<usize> {
        let mut v: Vec<usize> = (0..parts).map(|k| from + k * per_period / parts).filter(|&i| i <= steps).collect();
        v.dedup();
        v
    };
    // Figs 20, 21: four instants; Figs 14, 17: six.
    let instants = Instants { sections: at(4), shapes: at(6) };
    let (b, o) = (FigureRun::of(&baseline, &instants)?, FigureRun::of(optimum, &instants)?);
    let label = |i: usize| format!("t/T = {:.2}", (i - from) as f64 / per_period as f64);
    shape_figure(&o.shapes, &label, dir)?;
    normal_force_figure(b.sections, o.sections, &label, dir)?;
    loads_figure(&b.history, &o.history, dir)?;
    schedules_figure(optimum, dir)
}

/// The steps at which the figures sample the cycle.
struct Instants {
    /// The sectional normal force's (Figs 20, 21).
    sections: Vec<usize>,
    /// The wing shape's (Figs 14, 17).
    shapes: Vec<usize>,
}

/// What one run gives the figures.
struct FigureRun {
    /// Per step of the averaging window: flapping angle (deg), C_L, C_T, C_P.
    history: Vec<[f64; 4]>,
    /// The sectional normal force at each of [`Instants::sections`].
    sections: Vec<(usize, Vec<(f64, f64)>)>,
    /// The wing's shape at each of [`Instants::shapes`].
    shapes: Vec<(usize, Shape)>,
}

impl FigureRun {
    /// Simulate `p`, sampling it at `instants`.
    fn of(p: &Params<f64>, instants: &Instants) -> Result<Self> {
        let mut sim = Simulation::new(p.clone());
        let (mut sections, mut shapes) = (Vec::new(), Vec::new());
        while !sim.is_done() {
            sim.advance().context("simulating for the figures")?;
            if instants.sections.contains(&sim.step()) {
                sections.push((sim.step(), sectional_normal_force(&sim)));
            }
            if instants.shapes.contains(&sim.step()) {
                shapes.push((sim.step(), wing_shape(&sim)));
            }
        }
        let from = p.time.average_from;
        let history = sim.history()[from..].iter().map(|l| [l.flap_rad.to_degrees(), l.cl, l.ct, l.cp]).collect();
        Ok(Self { history, sections, shapes })
    }
}

/// `shape.png`: the optimum wing's edges in front view and its tip section (Figs 14, 17).
fn shape_figure(shapes: &[(usize, Shape)], label: &dyn Fn(usize) -> String, dir: &Path) -> Result<()> {
    type View = (&'static str, &'static str, &'static str, fn(&Shape) -> Vec<(f64, f64)>);
    let views: [View; 3] = [
        ("front view: leading edge", "Y / c", "Z / c", |s| s.leading.clone()),
        ("front view: trailing edge", "Y / c", "Z / c", |s| s.trailing.clone()),
        ("tip section, body frame (twist and bending)", "x / c", "z / c", |s| s.tip.clone()),
    ];
    let panels: Vec<Panel> = views
        .iter()
        .map(|(title, xl, yl, pick)| Panel {
            title: format!("optimum wing {title}"),
            x_label: xl.to_string(),
            y_label: yl.to_string(),
            series: shapes.iter().map(|(i, s)| Series::line(label(*i), pick(s))).collect(),
        })
        .collect();
    figure(&dir.join("shape.png"), &panels, 3, (520, 420))
}

/// `normal_force.png`: baseline and optimum sectional normal force at each instant
/// (Figs 20, 21).
fn normal_force_figure(
    baseline: Vec<(usize, Vec<(f64, f64)>)>,
    optimum: Vec<(usize, Vec<(f64, f64)>)>,
    label: &dyn Fn(usize) -> String,
    dir: &Path,
) -> Result<()> {
    let panels: Vec<Panel> = baseline
        .into_iter()
        .zip(optimum)
        .map(|((i, b), (_, o))| Panel {
            title: format!("sectional normal force, {}", label(i)),
            x_label: "y / (b/2)".into(),
            y_label: "N' / (q c)".into(),
            series: vec![Series::line("baseline", b), Series::line("optimum", o)],
        })
        .collect();
    figure(&dir.join("normal_force.png"), &panels, 2, (560, 400))
}

/// `loads.png`: baseline and optimum C_L, C_T, C_P against the flapping angle (Figs
/// 18, 19).
fn loads_figure(baseline: &[[f64; 4]], optimum: &[[f64; 4]], dir: &Path) -> Result<()> {
    let names = ["C_L", "C_T", "C_P"];
    let panels: Vec<Panel> = names
        .iter()
        .enumerate()
        .map(|(k, n)| Panel {
            title: format!("{n} against the flapping angle"),
            x_label: "flapping angle (deg)".into(),
            y_label: n.to_string(),
            series: vec![
                Series::line("baseline", baseline.iter().map(|r| (r[0], r[k + 1])).collect()),
                Series::line("optimum", optimum.iter().map(|r| (r[0], r[k + 1])).collect()),
            ],
        })
        .collect();
    figure(&dir.join("loads.png"), &panels, 3, (520, 400))
}

/// `schedules.png`: each scheduled mode's coordinate against the flapping angle over
/// the averaged cycle (Figs 13, 15, 16); none when no mode is scheduled.
fn schedules_figure(optimum: &Params<f64>, dir: &Path) -> Result<()> {
    let from = optimum.time.average_from;
    let period = optimum.period_s();
    let dt = optimum.dt_s();
    let modes = [
        ("twist1 (deg)", &optimum.morphing.twist1, 180.0 / std::f64::consts::PI),
        ("twist2 (deg)", &optimum.morphing.twist2, 180.0 / std::f64::consts::PI),
        ("bend1 (chords)", &optimum.morphing.bend1, 1.0 / optimum.wing.root_chord_m),
        ("bend2 (chords)", &optimum.morphing.bend2, 1.0 / optimum.wing.root_chord_m),
    ];
    let panels: Vec<Panel> = modes
        .iter()
        .filter(|(_, m, _)| m.schedule != Schedule::None)
        .map(|(name, m, unit)| Panel {
            title: format!("optimum {name} against the flapping angle"),
            x_label: "flapping angle (deg)".into(),
            y_label: name.to_string(),
            series: vec![Series::line(
                "optimum",
                (from..=optimum.time.steps)
                    .map(|i| {
                        let t = i as f64 * dt;
                        let flap = crate::core::kinematics::Pose::at(&optimum.motion, t).flap_rad.to_degrees();
                        (flap, m.schedule.value(t / period) * unit)
                    })
                    .collect(),
            )],
        })
        .collect();
    if !panels.is_empty() {
        figure(&dir.join("schedules.png"), &panels, panels.len().min(2), (560, 420))?;
    }
    Ok(())
}

/// The wing's shape at one step (root chords): the semispan's leading and trailing
/// edges in the world's front view (Y, Z), and the tip section in the body frame
/// (x, z), where twist and bending show without the flapping rotation.
struct Shape {
    leading: Vec<(f64, f64)>,
    trailing: Vec<(f64, f64)>,
    tip: Vec<(f64, f64)>,
}

fn wing_shape(sim: &Simulation<f64>) -> Shape {
    let p = sim.params();
    let c = p.wing.root_chord_m;
    let (n, rows) = (p.mesh.spanwise, p.mesh.chordwise + 1);
    let nodes = sim.surface_nodes();
    let cols = nodes.len() / rows;
    let first = semispan_start(cols, n);
    let edge = |r: usize| (first..cols).map(|j| (nodes[r * cols + j].y / c, nodes[r * cols + j].z / c)).collect();
    let body = sim.body_nodes();
    let tip = (0..rows).map(|r| (body[r * (n + 1) + n].x / c, body[r * (n + 1) + n].z / c)).collect();
    Shape { leading: edge(0), trailing: edge(rows - 1), tip }
}

/// The first node column of the right semispan in a modelled surface of `cols`
/// columns (0 with symmetry; the root column when the model spans both halves).
fn semispan_start(cols: usize, n: usize) -> usize {
    cols - 1 - n
}

/// The sectional normal force along the semispan at the simulation's last step (Figs
/// 20, 21): `N'/(q c) = Σ_i p_ij c_ij / (q c_root)` over the chordwise panels of each
/// spanwise strip, `p` the pressure jump of Eq 9 and `c_ij` the panel chord (world
/// frame), at the strip's station `y/(b/2)`: the mean body-frame y of its leading-edge
/// nodes over the tip's.
fn sectional_normal_force(sim: &Simulation<f64>) -> Vec<(f64, f64)> {
    let p = sim.params();
    let (lat, pressure, nodes) = (sim.lattice(), sim.pressure(), sim.surface_nodes());
    let (cols, n) = (lat.cols, p.mesh.spanwise);
    let pc = cols - 1;
    let first = semispan_start(cols, n);
    let le = &sim.body_nodes()[..=n];
    let station = |k: usize| 0.5 * (le[k].y + le[k + 1].y) / le[n].y;
    let qc = p.dynamic_pressure_pa() * p.wing.root_chord_m;
    (first..pc)
        .map(|j| {
            let force: f64 = (0..lat.rows - 1)
                .map(|i| {
                    let at = |r: usize, c: usize| nodes[r * cols + c];
                    let chord = 0.5 * ((at(i + 1, j) - at(i, j)).norm() + (at(i + 1, j + 1) - at(i, j + 1)).norm());
                    pressure[i * pc + j] * chord
                })
                .sum();
            (station(j - first), force / qc)
        })
        .collect()
}
