//! What is drawn: one computed step as plain f32 geometry, and the triangle and line
//! meshes built from it. Shared by the window and the headless renderer, so both show
//! the same scene; no GPU code here.
//!
//! Frame of reference: the solver's inertial frame has the wing flying towards −X
//! through fluid at rest. The scene follows the wing (adds `U t` to X), so the wing
//! stays in view and its wake streams away towards +X. Symmetric cases are mirrored to
//! the full span.

use crate::core::solver::Scalar;
use crate::core::solver::Simulation;

/// One computed step, ready to draw (full span, body-following frame, metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// The step.
    pub step: usize,
    /// t/T.
    pub t_over_t: f32,
    /// Flapping angle (deg).
    pub flap_deg: f32,
    /// Wing surface nodes, row-major, `wing_cols` per row (leading edge first).
    pub wing_nodes: Vec<[f32; 3]>,
    /// Nodes per wing row.
    pub wing_cols: usize,
    /// Pressure coefficient jump ΔCp = Δp/q per wing panel, row-major.
    pub wing_dcp: Vec<f32>,
    /// Wake corners, row-major, `wake_cols` per row (row 0 at the trailing edge).
    pub wake_nodes: Vec<[f32; 3]>,
    /// Corners per wake row.
    pub wake_cols: usize,
    /// Wake ring circulation Γ/(U c) per panel, row-major.
    pub wake_gamma: Vec<f32>,
    /// Root chord (m), the length unit of the camera.
    pub chord_m: f32,
}

impl Frame {
    /// The wing's ΔCp per panel (full span, as [`Frame::wing_dcp`]) at the current
    /// step, without the rest of a frame (the wake's copy).
    pub fn wing_dcp_of<T: Scalar>(sim: &Simulation<T>) -> Vec<f32> {
        let p = sim.params();
        let q = p.dynamic_pressure_pa();
        let dcp: Vec<f32> = sim.pressure().iter().map(|x| (x.value() / q) as f32).collect();
        full_span_cells(&dcp, sim.lattice().cols - 1, p.wake.symmetry)
    }

    /// Capture the simulation's last step.
    pub fn capture<T: Scalar>(sim: &Simulation<T>) -> Self {
        let p = sim.params();
        let step = sim.step();
        let loads = &sim.history()[step];
        let shift = (p.motion.speed_m_s * loads.t_s) as f32;
        let uc = p.motion.speed_m_s * p.wing.root_chord_m;
        let mirror = p.wake.symmetry;
        let to_f32 =
            |v: &crate::core::vec3::Vec3<T>| [(v.x.value() as f32) + shift, v.y.value() as f32, v.z.value() as f32];
        let lat = sim.lattice();
        let cols = lat.cols;
        let nodes: Vec<[f32; 3]> = sim.surface_nodes().iter().map(to_f32).collect();
        let (wing_nodes, wing_cols) = full_span_nodes(&nodes, cols, mirror);
        let wing_dcp = Self::wing_dcp_of(sim);
        let wake = sim.wake();
        let wn: Vec<[f32; 3]> = wake.corners.iter().map(to_f32).collect();
        let wg: Vec<f32> = wake.gamma.iter().map(|g| (g.value() / uc) as f32).collect();
        let (wake_nodes, wake_cols) = full_span_nodes(&wn, wake.cols, mirror);
        let wake_gamma = full_span_cells(&wg, wake.cols - 1, mirror);
        let period = p.period_s();
        Self {
            step,
            t_over_t: (loads.t_s / period) as f32,
            flap_deg: loads.flap_rad.to_degrees() as f32,
            wing_nodes,
            wing_cols,
            wing_dcp,
            wake_nodes,
            wake_cols,
            wake_gamma,
            chord_m: p.wing.root_chord_m as f32,
        }
    }

    /// Wake panels drawn (full span).
    pub fn wake_panels(&self) -> usize {
        self.wake_gamma.len()
    }

    /// Centre of the wing's nodes (the camera's default target).
    pub fn wing_centre(&self) -> [f32; 3] {
        let n = self.wing_nodes.len().max(1) as f32;
        let mut c = [0.0f32; 3];
        for v in &self.wing_nodes {
            for k in 0..3 {
                c[k] += v[k] / n;
            }
        }
        c
    }

    /// Span of the drawn wing (max |y| x 2), metres.
    pub fn span(&self) -> f32 {
        2.0 * self.wing_nodes.iter().fold(0.0f32, |m, v| m.max(v[1].abs()))
    }
}

/// Mirror a half-span node grid (column 0 on the plane y = 0) to the full span:
/// columns run from the mirrored tip to the real tip.
fn full_span_nodes(half: &[[f32; 3]], cols: usize, mirror: bool) -> (Vec<[f32; 3]>, usize) {
    if !mirror || cols == 0 {
        return (half.to_vec(), cols);
    }
    let rows = half.len() / cols;
    let full = 2 * cols - 1;
    let mut out = Vec::with_capacity(rows * full);
    for r in 0..rows {
        let row = &half[r * cols..(r + 1) * cols];
        out.extend(row[1..].iter().rev().map(|v| [v[0], -v[1], v[2]]));
        out.extend_from_slice(row);
    }
    (out, full)
}

/// Mirror per-panel values like [`full_span_nodes`] (`cols` panels per row).
fn full_span_cells(half: &[f32], cols: usize, mirror: bool) -> Vec<f32> {
    if !mirror || cols == 0 {
        return half.to_vec();
    }
    let rows = half.len() / cols;
    let mut out = Vec::with_capacity(2 * half.len());
    for r in 0..rows {
        let row = &half[r * cols..(r + 1) * cols];
        out.extend(row.iter().rev());
        out.extend_from_slice(row);
    }
    out
}

/// A vertex: position (m), normal (zero for lines: unlit), colour (sRGB, 0–1).
pub type Vertex = [f32; 9];

/// Colour scales, fixed across the frames of one run so colours compare.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// |ΔCp| drawn at full colour.
    pub dcp: f32,
    /// |Γ/(U c)| drawn at full colour.
    pub gamma: f32,
}

impl Scales {
    /// Robust magnitudes over `frames`: the 98th percentile of |ΔCp| over every
    /// frame's wing (the impulsive first step would otherwise wash the colours out)
    /// and of |Γ| over the last frame's wake (which holds every ring ever shed).
    /// Never zero.
    pub fn of<'a>(frames: impl IntoIterator<Item = &'a Frame>) -> Self {
        let mut wing = Vec::new();
        let mut last = None;
        for f in frames {
            wing.extend_from_slice(&f.wing_dcp);
            last = Some(f);
        }
        Self::from_values(wing, last.map_or(&[][..], |f| &f.wake_gamma))
    }

    /// The same from the values themselves: every ΔCp that counts (of each step's
    /// wing, say, where only some steps are drawn) and the last wake's Γ/(U c).
    pub fn from_values(wing_dcp: Vec<f32>, wake_gamma: &[f32]) -> Self {
        let wing: Vec<f32> = wing_dcp.into_iter().filter(|x| x.is_finite()).map(f32::abs).collect();
        let wake: Vec<f32> = wake_gamma.iter().filter(|x| x.is_finite()).map(|x| x.abs()).collect();
        Self { dcp: percentile(wing, 0.98).max(1e-6), gamma: percentile(wake, 0.98).max(1e-6) }
    }
}

fn percentile(mut v: Vec<f32>, p: f64) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let k = (((v.len() - 1) as f64) * p).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, f32::total_cmp);
    *x
}

/// The diverging colour map (Moreland's cool-warm): −1 blue, 0 light grey, +1 red.
pub fn diverging(v: f32) -> [f32; 3] {
    const BLUE: [f32; 3] = [0.230, 0.299, 0.754];
    const MID: [f32; 3] = [0.865, 0.865, 0.865];
    const RED: [f32; 3] = [0.706, 0.016, 0.150];
    let v = if v.is_finite() { v.clamp(-1.0, 1.0) } else { 0.0 };
    let (a, b, t) = if v < 0.0 { (MID, BLUE, -v) } else { (MID, RED, v) };
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// A colour scale's magnitude as the legends write it (they add the sign): two or
/// three significant digits in at most six characters, so a label never runs into the
/// next bar (`{:.2}` gave "123.45").
pub fn scale_label(m: f32) -> String {
    let a = m.abs();
    if !a.is_finite() {
        format!("{a}")
    } else if a >= 999.5 || (a > 0.0 && a < 0.00995) {
        format!("{a:.1e}")
    } else if a >= 99.95 {
        format!("{a:.0}")
    } else if a >= 9.995 {
        format!("{a:.1}")
    } else if a >= 0.0995 {
        format!("{a:.2}")
    } else {
        format!("{a:.3}")
    }
}

/// Triangles and lines of one frame.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Triangle list.
    pub triangles: Vec<Vertex>,
    /// Line list.
    pub lines: Vec<Vertex>,
}

impl Mesh {
    /// The wing (coloured by ΔCp, with its panel edges), the wake (coloured by Γ),
    /// a ground grid below the wing and the axes at the root leading edge.
    pub fn build(frame: &Frame, scales: Scales) -> Self {
        let mut m = Self::default();
        let c = frame.chord_m.max(1e-6);
        grid_and_axes(&mut m, frame, c);
        quads(&mut m.triangles, &frame.wake_nodes, frame.wake_cols, &frame.wake_gamma, scales.gamma);
        quads(&mut m.triangles, &frame.wing_nodes, frame.wing_cols, &frame.wing_dcp, scales.dcp);
        edges(&mut m.lines, &frame.wing_nodes, frame.wing_cols, [0.1, 0.1, 0.1]);
        m
    }
}

fn vertex(p: [f32; 3], n: [f32; 3], c: [f32; 3]) -> Vertex {
    [p[0], p[1], p[2], n[0], n[1], n[2], c[0], c[1], c[2]]
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalised(a: [f32; 3]) -> [f32; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if l > 0.0 && l.is_finite() { [a[0] / l, a[1] / l, a[2] / l] } else { [0.0, 0.0, 1.0] }
}

/// Two triangles per quad of a node grid; non-finite quads are skipped.
fn quads(out: &mut Vec<Vertex>, nodes: &[[f32; 3]], cols: usize, values: &[f32], scale: f32) {
    if cols < 2 {
        return;
    }
    let rows = nodes.len() / cols;
    for r in 0..rows.saturating_sub(1) {
        for j in 0..cols - 1 {
            let a = nodes[r * cols + j];
            let b = nodes[r * cols + j + 1];
            let cc = nodes[(r + 1) * cols + j + 1];
            let d = nodes[(r + 1) * cols + j];
            if [a, b, cc, d].iter().flatten().any(|x| !x.is_finite()) {
                continue;
            }
            let n = normalised(cross(sub(cc, a), sub(b, d)));
            let col = diverging(values.get(r * (cols - 1) + j).copied().unwrap_or(0.0) / scale);
            for p in [a, b, cc, a, cc, d] {
                out.push(vertex(p, n, col));
            }
        }
    }
}

/// The edges of a node grid as lines.
fn edges(out: &mut Vec<Vertex>, nodes: &[[f32; 3]], cols: usize, colour: [f32; 3]) {
    if cols < 2 {
        return;
    }
    let rows = nodes.len() / cols;
    let z = [0.0; 3];
    let mut seg = |a: [f32; 3], b: [f32; 3]| {
        if a.iter().chain(&b).all(|x| x.is_finite()) {
            out.push(vertex(a, z, colour));
            out.push(vertex(b, z, colour));
        }
    };
    for r in 0..rows {
        for j in 0..cols - 1 {
            seg(nodes[r * cols + j], nodes[r * cols + j + 1]);
        }
    }
    for r in 0..rows.saturating_sub(1) {
        for j in 0..cols {
            seg(nodes[r * cols + j], nodes[(r + 1) * cols + j]);
        }
    }
}

/// A ground grid one span below the wing, one chord spacing, reaching downstream
/// past the wake; axes (X red, Y green, Z blue, one chord long) at the origin.
fn grid_and_axes(m: &mut Mesh, frame: &Frame, c: f32) {
    let half = (0.5 * frame.span()).max(c);
    let z0 = -1.2 * half;
    let x_far = frame.wake_nodes.iter().fold(4.0 * c, |m, v| if v[0].is_finite() { m.max(v[0]) } else { m });
    let (x0, x1) = (-2.0 * c, (x_far / c).ceil() * c);
    let (y0, y1) = (-(half / c).ceil() * c - c, (half / c).ceil() * c + c);
    let g = [0.55, 0.55, 0.58];
    let zn = [0.0; 3];
    let mut x = x0;
    while x <= x1 + 1e-3 {
        m.lines.push(vertex([x, y0, z0], zn, g));
        m.lines.push(vertex([x, y1, z0], zn, g));
        x += c;
    }
    let mut y = y0;
    while y <= y1 + 1e-3 {
        m.lines.push(vertex([x0, y, z0], zn, g));
        m.lines.push(vertex([x1, y, z0], zn, g));
        y += c;
    }
    for (k, col) in [[0.85, 0.1, 0.1], [0.1, 0.65, 0.1], [0.1, 0.2, 0.9]].into_iter().enumerate() {
        let mut e = [0.0; 3];
        e[k] = c;
        m.lines.push(vertex([0.0; 3], zn, col));
        m.lines.push(vertex(e, zn, col));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_labels_keep_two_or_three_digits_in_six_characters() {
        // Each case: the value and what a reader should see.
        for (m, want) in [
            (51.29, "51.3"),
            (4.383, "4.38"),
            (0.5, "0.50"),
            (0.0137, "0.014"),
            (0.00999, "0.010"),
            (-51.29, "51.3"),
            (123.45, "123"),
            (99.97, "100"),
            (9.996, "10.0"),
            (1234.0, "1.2e3"),
            (0.004, "4.0e-3"),
            (0.0, "0.000"),
        ] {
            assert_eq!(scale_label(m), want, "scale {m}");
        }
        // From 1e-9 to 1e6, every eighth of a decade.
        for k in -72..48 {
            let m = 1.37f32 * 10f32.powf(k as f32 / 8.0);
            assert!(scale_label(m).len() <= 6, "{m}: {}", scale_label(m));
        }
    }

    #[test]
    fn mirrored_grid_has_the_image_half_first() {
        let half = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let (full, cols) = full_span_nodes(&half, 2, true);
        assert_eq!(cols, 3);
        assert_eq!(full[0], [0.0, -1.0, 0.0]);
        assert_eq!(full[1], [0.0, 0.0, 0.0]);
        assert_eq!(full[2], [0.0, 1.0, 0.0]);
        assert_eq!(full_span_cells(&[5.0], 1, true), vec![5.0, 5.0]);
    }

    #[test]
    fn colour_map_ends_and_middle() {
        assert!(diverging(-1.0)[2] > 0.7 && diverging(-1.0)[0] < 0.3);
        assert!(diverging(1.0)[0] > 0.7 && diverging(1.0)[2] < 0.2);
        assert_eq!(diverging(0.0), diverging(f32::NAN));
        assert_eq!(diverging(5.0), diverging(1.0));
    }
}
