//! What is drawn: one computed step as plain f32 geometry, and the triangle and line
//! meshes built from it. Shared by the window and the headless renderer, so both show
//! the same scene; no GPU code here.
//!
//! Frame of reference: the solver's inertial frame has the wing flying towards −X
//! through fluid at rest. The scene follows the wing (adds `U t` to X), so the wing
//! stays in view and its wake streams away towards +X. Symmetric cases are mirrored to
//! the full span.

use crate::case::WakeDisplay;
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
    /// The wake column on the symmetry plane when the case is mirrored (its trailing
    /// edges carry no vortex: the image cancels them).
    pub root_col: Option<usize>,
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
            root_col: mirror.then(|| wake.cols.saturating_sub(1)),
        }
    }

    /// The wing's nodes (full span, the frames' scene frame) at every step of one
    /// period: the space its flapping and morphing sweep over the run, so that a view
    /// fitted to them holds the wing in every frame.
    pub fn swept_wing<T: Scalar>(sim: &Simulation<T>) -> Vec<[f32; 3]> {
        let p = sim.params();
        let cols = sim.lattice().cols;
        let mirror = p.wake.symmetry;
        let steps = p.time.steps_per_period.clamp(1, p.time.steps.max(1));
        let mut out = Vec::new();
        for i in 0..=steps {
            let shift = (p.motion.speed_m_s * i as f64 * p.dt_s()) as f32;
            let nodes: Vec<[f32; 3]> = sim
                .surface_nodes_at(i)
                .iter()
                .map(|v| [(v.x.value() as f32) + shift, v.y.value() as f32, v.z.value() as f32])
                .collect();
            out.extend(full_span_nodes(&nodes, cols, mirror).0);
        }
        out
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

/// A vertex: position (m), normal (zero for lines: unlit), colour (sRGB, 0–1) and
/// opacity.
pub type Vertex = [f32; 10];

/// Colour scales, fixed across the frames of one run so colours compare.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// |ΔCp| drawn at full colour.
    pub dcp: f32,
    /// |Γ/(U c)| drawn at full colour.
    pub gamma: f32,
    /// Vortex-sheet strength |ΔΓ|/(U c) (the circulation jump across ring edges)
    /// drawn at full colour and opacity.
    pub sheet: f32,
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
        Self::from_values(wing, last)
    }

    /// The same from the values themselves: every ΔCp that counts (of each step's
    /// wing, say, where only some steps are drawn) and the last frame (its wake).
    pub fn from_values(wing_dcp: Vec<f32>, last: Option<&Frame>) -> Self {
        let wing: Vec<f32> = wing_dcp.into_iter().filter(|x| x.is_finite()).map(f32::abs).collect();
        let (gamma, sheet) = match last {
            Some(f) => {
                let wake = f.wake_gamma.iter().filter(|x| x.is_finite()).map(|x| x.abs()).collect();
                let sheet = Jumps::of(f).panel_strengths().into_iter().filter(|x| x.is_finite()).collect();
                (percentile(wake, 0.98), percentile(sheet, 0.98))
            }
            None => (0.0, 0.0),
        };
        Self { dcp: percentile(wing, 0.98).max(1e-6), gamma: gamma.max(1e-6), sheet: sheet.max(1e-6) }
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

/// The sheet's sequential colour map, 0 (weak: pale blue-grey) to 1 (strong: deep
/// indigo), for the light background.
pub fn sequential(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 3] = [[0.72, 0.76, 0.86], [0.36, 0.32, 0.72], [0.12, 0.04, 0.32]];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let (a, b, u) = if t < 0.5 { (STOPS[0], STOPS[1], 2.0 * t) } else { (STOPS[1], STOPS[2], 2.0 * t - 1.0) };
    [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u, a[2] + (b[2] - a[2]) * u]
}

/// Opacity of a sheet panel of strength `t` (0–1 of the scale): faint where the sheet
/// is weak, nearly opaque in the rolled-up cores.
pub fn sheet_alpha(t: f32) -> f32 {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    0.06 + 0.5 * t
}

/// Opacity of a filament of strength `t` (0–1 of the scale).
pub fn filament_alpha(t: f32) -> f32 {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    0.1 + 0.9 * t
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

/// How a legend bar maps values to colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BarKind {
    /// [`diverging`], −scale to +scale (wing ΔCp, wake ring Γ).
    Diverging,
    /// [`diverging`] darkened as the vortex cores are drawn.
    Cores,
    /// [`sequential`] at the sheet's opacity over the background, 0 to scale.
    Sheet,
    /// [`sequential`] at the filaments' opacity over the background, 0 to scale.
    Filaments,
}

/// One colour legend bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegendBar {
    /// What it shows.
    pub name: &'static str,
    /// The magnitude at its ends.
    pub scale: f32,
    /// Its colours.
    pub kind: BarKind,
}

impl LegendBar {
    /// The colour (sRGB, 0–1) at `f` from the bar's top (0) to its bottom (1).
    pub fn colour(&self, f: f32) -> [f32; 3] {
        match self.kind {
            BarKind::Diverging => diverging(1.0 - 2.0 * f),
            BarKind::Cores => diverging(1.0 - 2.0 * f).map(|x| 0.8 * x),
            BarKind::Sheet | BarKind::Filaments => {
                let t = 1.0 - f;
                let a = if self.kind == BarKind::Sheet { sheet_alpha(t) } else { filament_alpha(t) };
                let c = sequential(t);
                let bg = crate::view::render::BACKGROUND;
                [0, 1, 2].map(|k| a * c[k] + (1.0 - a) * bg[k] as f32)
            }
        }
    }

    /// Its end and middle labels, top to bottom.
    pub fn labels(&self) -> [String; 3] {
        let m = scale_label(self.scale);
        match self.kind {
            BarKind::Sheet | BarKind::Filaments => [m, scale_label(0.5 * self.scale), "0".into()],
            _ => [format!("+{m}"), "0".into(), format!("-{m}")],
        }
    }
}

/// Pixels from one legend bar to the next (their names are up to ~70 pixels wide).
pub const LEGEND_STEP: f32 = 74.0;

/// The legend bars of a frame drawn with `wake`: the wing's ΔCp, then what colours
/// the wake.
pub fn legend_bars(scales: Scales, wake: WakeDisplay) -> Vec<LegendBar> {
    let wing = LegendBar { name: "wing \u{394}Cp", scale: scales.dcp, kind: BarKind::Diverging };
    let sheet = LegendBar { name: "sheet |\u{394}\u{393}|/Uc", scale: scales.sheet, kind: BarKind::Sheet };
    let edges = LegendBar { name: "edges |\u{394}\u{393}|/Uc", scale: scales.sheet, kind: BarKind::Filaments };
    let cores = LegendBar { name: "cores \u{393}/Uc", scale: scales.gamma, kind: BarKind::Cores };
    match wake {
        WakeDisplay::Panels => {
            vec![wing, LegendBar { name: "rings \u{393}/Uc", scale: scales.gamma, kind: BarKind::Diverging }]
        }
        WakeDisplay::Sheet => vec![wing, sheet, cores],
        WakeDisplay::Filaments => vec![wing, edges, cores],
        WakeDisplay::Cores => vec![wing, cores],
    }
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

/// Triangles and lines of one frame: opaque ones, then translucent ones (drawn after,
/// blended, without writing depth).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Opaque triangle list.
    pub triangles: Vec<Vertex>,
    /// Opaque line list.
    pub lines: Vec<Vertex>,
    /// Translucent triangle list, far to near from the eye it was built for.
    pub sheet: Vec<Vertex>,
    /// Translucent line list.
    pub filaments: Vec<Vertex>,
}

/// A wake panel or edge stretched longer than this many root chords starts to fade;
/// at twice it, it is gone (long panels of a rolled-up wake are spikes, not sheet).
pub const FADE_CHORDS: f32 = 1.0;

impl Mesh {
    /// The wing (coloured by ΔCp, with its panel edges), the wake as `wake` says, a
    /// ground grid below the wing and the axes at the root leading edge. `eye` (m)
    /// orders the translucent sheet far to near.
    pub fn build(frame: &Frame, scales: Scales, wake: WakeDisplay, eye: [f32; 3]) -> Self {
        let mut m = Self::default();
        let c = frame.chord_m.max(1e-6);
        grid_and_axes(&mut m, frame, c);
        if wake == WakeDisplay::Panels {
            quads(&mut m.triangles, &frame.wake_nodes, frame.wake_cols, &frame.wake_gamma, scales.gamma);
        } else {
            let jumps = Jumps::of(frame);
            match wake {
                WakeDisplay::Sheet => sheet(&mut m.sheet, frame, &jumps, scales.sheet, eye),
                WakeDisplay::Filaments => filaments(&mut m.filaments, frame, &jumps, scales.sheet),
                WakeDisplay::Cores | WakeDisplay::Panels => {}
            }
            for core in cores(frame, &jumps) {
                tube(&mut m.triangles, &core, 0.04 * c, scales.gamma);
            }
        }
        quads(&mut m.triangles, &frame.wing_nodes, frame.wing_cols, &frame.wing_dcp, scales.dcp);
        edges(&mut m.lines, &frame.wing_nodes, frame.wing_cols, [0.1, 0.1, 0.1]);
        m
    }
}

fn vertex(p: [f32; 3], n: [f32; 3], c: [f32; 3]) -> Vertex {
    vertex_a(p, n, c, 1.0)
}

fn vertex_a(p: [f32; 3], n: [f32; 3], c: [f32; 3], a: f32) -> Vertex {
    [p[0], p[1], p[2], n[0], n[1], n[2], c[0], c[1], c[2], a]
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = sub(a, b);
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Opacity factor of a panel or edge `len` long: 1 up to [`FADE_CHORDS`] chords, 0
/// from twice that.
fn fade(len: f32, c: f32) -> f32 {
    if len.is_finite() { (2.0 - len / (FADE_CHORDS * c)).clamp(0.0, 1.0) } else { 0.0 }
}

/// The circulation jumps of a frame's wake grid, Γ/(U c): across each streamwise
/// edge (trailing vorticity) and each spanwise edge (shed vorticity). What the sheet
/// carries is these jumps, not the rings' circulation; they are what rolls up.
pub struct Jumps {
    /// Panel rows.
    rows: usize,
    /// Corner columns.
    cols: usize,
    /// `trailing[r * cols + j]`: across the streamwise edge of panel row `r` at corner
    /// column `j`, Γ(r, j) − Γ(r, j − 1) (a ring outside the grid has Γ = 0).
    trailing: Vec<f32>,
    /// `shed[r * (cols − 1) + j]`: across the spanwise edge on corner row `r`,
    /// Γ(r, j) − Γ(r − 1, j); zero on the trailing edge (row 0), where the wing's
    /// bound vortex cancels the first ring's edge (Kutta condition).
    shed: Vec<f32>,
}

impl Jumps {
    /// The jumps of `frame`'s wake.
    pub fn of(frame: &Frame) -> Self {
        let cols = frame.wake_cols;
        let pc = cols.saturating_sub(1);
        let rows = match (frame.wake_gamma.len().checked_div(pc), frame.wake_nodes.len().checked_div(cols)) {
            (Some(panels), Some(corners)) => panels.min(corners.saturating_sub(1)),
            _ => 0,
        };
        let g = |r: usize, j: usize| frame.wake_gamma[r * pc + j];
        let mut trailing = vec![0.0; rows * cols];
        for r in 0..rows {
            for j in 0..cols {
                let right = if j < pc { g(r, j) } else { 0.0 };
                let left = if j > 0 { g(r, j - 1) } else { 0.0 };
                trailing[r * cols + j] = right - left;
            }
        }
        let mut shed = vec![0.0; (rows + 1) * pc];
        for r in 1..=rows {
            for j in 0..pc {
                let behind = if r < rows { g(r, j) } else { 0.0 };
                shed[r * pc + j] = behind - g(r - 1, j);
            }
        }
        Self { rows, cols, trailing, shed }
    }

    /// Each panel's sheet strength: half the sum of |jump| over its four edges.
    pub fn panel_strengths(&self) -> Vec<f32> {
        let pc = self.cols.saturating_sub(1);
        let mut out = Vec::with_capacity(self.rows * pc);
        for r in 0..self.rows {
            for j in 0..pc {
                let t = self.trailing[r * self.cols + j].abs() + self.trailing[r * self.cols + j + 1].abs();
                let s = self.shed[r * pc + j].abs() + self.shed[(r + 1) * pc + j].abs();
                out.push(0.5 * (t + s));
            }
        }
        out
    }
}

/// The translucent sheet: each panel coloured and made opaque by its strength, faded
/// where stretched, sorted far to near from `eye`.
fn sheet(out: &mut Vec<Vertex>, frame: &Frame, jumps: &Jumps, scale: f32, eye: [f32; 3]) {
    let (cols, nodes) = (frame.wake_cols, &frame.wake_nodes);
    let c = frame.chord_m.max(1e-6);
    let strengths = jumps.panel_strengths();
    let pc = cols.saturating_sub(1);
    // (distance from the eye, corners, normal, opacity, colour)
    type Panel = (f32, [[f32; 3]; 4], [f32; 3], f32, [f32; 3]);
    let mut panels: Vec<Panel> = Vec::with_capacity(strengths.len());
    for r in 0..jumps.rows {
        for j in 0..pc {
            let q = [
                nodes[r * cols + j],
                nodes[r * cols + j + 1],
                nodes[(r + 1) * cols + j + 1],
                nodes[(r + 1) * cols + j],
            ];
            if q.iter().flatten().any(|x| !x.is_finite()) {
                continue;
            }
            let longest = (0..4).map(|k| dist(q[k], q[(k + 1) % 4])).fold(0.0, f32::max);
            let t = strengths[r * pc + j] / scale;
            let alpha = sheet_alpha(t) * fade(longest, c);
            if alpha < 0.01 {
                continue;
            }
            let centre = [0, 1, 2].map(|k| 0.25 * (q[0][k] + q[1][k] + q[2][k] + q[3][k]));
            let n = normalised(cross(sub(q[2], q[0]), sub(q[1], q[3])));
            panels.push((dist(centre, eye), q, n, alpha, sequential(t)));
        }
    }
    panels.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, [a, b, cc, d], n, alpha, col) in panels {
        for p in [a, b, cc, a, cc, d] {
            out.push(vertex_a(p, n, col, alpha));
        }
    }
}

/// Every ring edge as a line coloured and made opaque by its jump, faded where long.
fn filaments(out: &mut Vec<Vertex>, frame: &Frame, jumps: &Jumps, scale: f32) {
    let (cols, nodes) = (frame.wake_cols, &frame.wake_nodes);
    let c = frame.chord_m.max(1e-6);
    let pc = cols.saturating_sub(1);
    let z = [0.0; 3];
    let mut seg = |a: [f32; 3], b: [f32; 3], jump: f32| {
        if a.iter().chain(&b).any(|x| !x.is_finite()) {
            return;
        }
        let t = (jump.abs() / scale).min(1.0);
        let alpha = filament_alpha(t) * fade(dist(a, b), c);
        if alpha >= 0.01 {
            let col = sequential(t);
            out.push(vertex_a(a, z, col, alpha));
            out.push(vertex_a(b, z, col, alpha));
        }
    };
    for r in 0..jumps.rows {
        for j in 0..cols {
            seg(nodes[r * cols + j], nodes[(r + 1) * cols + j], jumps.trailing[r * cols + j]);
        }
    }
    for r in 0..=jumps.rows {
        for j in 0..pc {
            seg(nodes[r * cols + j], nodes[r * cols + j + 1], jumps.shed[r * pc + j]);
        }
    }
}

/// A traced vortex core: its centre on each panel row, with the circulation it
/// carries there (Γ/(U c)); `None` where the row has none.
pub type Core = Vec<Option<([f32; 3], f32)>>;

/// The tip vortex cores, one per free tip, and the root ones where the loading makes
/// them (circulation falling towards the root, so the trailing vorticity next to the
/// root has the other sign to the tip's): on each panel row, the centroid of the
/// |trailing jumps| of the run of same-signed jumps that starts at the tip (or next
/// to the root), the run's summed jump its strength. Rows whose run is weaker than
/// 2 % of the strongest row's are left out, and the line is broken where it would
/// jump more than [`FADE_CHORDS`] chords.
pub fn cores(frame: &Frame, jumps: &Jumps) -> Vec<Core> {
    let (cols, nodes) = (jumps.cols, &frame.wake_nodes);
    if cols < 2 || jumps.rows == 0 {
        return Vec::new();
    }
    // Each half as (tip column, direction inwards, root column if any).
    let halves: Vec<(usize, isize, Option<usize>)> = match frame.root_col {
        Some(m) if m > 0 && m + 1 < cols => vec![(0, 1, Some(m)), (cols - 1, -1, Some(m))],
        _ => vec![(0, 1, None), (cols - 1, -1, None)],
    };
    let run = |r: usize, start: usize, dir: isize, stop: usize| -> Option<(usize, usize, f32)> {
        let t = |j: usize| jumps.trailing[r * cols + j];
        let sign = t(start).signum();
        if t(start) == 0.0 || !t(start).is_finite() {
            return None;
        }
        let (mut j, mut sum) = (start, 0.0);
        loop {
            sum += t(j);
            let next = j as isize + dir;
            if next < 0 || next as usize >= cols || next as usize == stop || t(next as usize).signum() != sign {
                return Some((start, j, sum));
            }
            j = next as usize;
        }
    };
    let centroid = |r: usize, a: usize, b: usize| -> [f32; 3] {
        let (lo, hi) = (a.min(b), a.max(b));
        let mut p = [0.0f32; 3];
        let mut w = 0.0f32;
        for j in lo..=hi {
            let x = jumps.trailing[r * cols + j].abs();
            let mid = [0, 1, 2].map(|k| 0.5 * (nodes[r * cols + j][k] + nodes[(r + 1) * cols + j][k]));
            for k in 0..3 {
                p[k] += x * mid[k];
            }
            w += x;
        }
        p.map(|v| v / w.max(1e-30))
    };
    let mut out = Vec::new();
    for (tip, dir, root) in halves {
        let stop = root.unwrap_or(if dir > 0 { cols } else { usize::MAX });
        let mut tip_core: Core = Vec::with_capacity(jumps.rows);
        let mut root_core: Core = Vec::with_capacity(jumps.rows);
        for r in 0..jumps.rows {
            let tip_run = run(r, tip, dir, stop);
            tip_core.push(tip_run.map(|(a, b, s)| (centroid(r, a, b), s)));
            let root_run = root.and_then(|m| {
                let start = (m as isize - dir) as usize;
                let (a, b, s) = run(r, start, -dir, tip.wrapping_add_signed(-dir))?;
                // Of the tip's sign, it is the tip's run (the loading falls all the
                // way from the root) or a weaker one beside it: no root vortex.
                tip_run.is_some_and(|(_, _, ts)| ts.signum() != s.signum()).then(|| (centroid(r, a, b), s))
            });
            root_core.push(root_run);
        }
        out.push(tip_core);
        out.push(root_core);
    }
    let strongest = out.iter().flatten().flatten().fold(0.0f32, |m, (_, s)| m.max(s.abs()));
    let c = frame.chord_m.max(1e-6);
    for core in &mut out {
        for p in core.iter_mut() {
            if p.is_some_and(|(x, s)| s.abs() < 0.02 * strongest || x.iter().any(|v| !v.is_finite())) {
                *p = None;
            }
        }
        // Break the line where consecutive centres are far apart.
        for r in 1..core.len() {
            if let (Some((a, _)), Some((b, _))) = (core[r - 1], core[r])
                && dist(a, b) > FADE_CHORDS * c
            {
                core[r] = None;
            }
        }
    }
    out.retain(|core| core.iter().filter(|p| p.is_some()).count() >= 2);
    out
}

/// A core as a lit tube of `radius` (eight sides) through its consecutive centres,
/// coloured by the sign and strength of its circulation (the diverging map, at the
/// rings' circulation scale `scale`: a core gathers the jumps from the tip to about
/// the bound circulation).
fn tube(out: &mut Vec<Vertex>, core: &Core, radius: f32, scale: f32) {
    const SIDES: usize = 8;
    for w in core.windows(2) {
        let (Some((a, ga)), Some((b, gb))) = (w[0], w[1]) else { continue };
        let axis = sub(b, a);
        if dist(a, b) <= 0.0 {
            continue;
        }
        let t = normalised(axis);
        let helper = if t[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] };
        let u = normalised(cross(t, helper));
        let v = cross(t, u);
        let colour = |g: f32| diverging(g / scale.max(1e-6)).map(|x| 0.8 * x);
        let (ca, cb) = (colour(ga), colour(gb));
        let ring = |k: usize| {
            let th = std::f32::consts::TAU * k as f32 / SIDES as f32;
            let (s, co) = th.sin_cos();
            [0, 1, 2].map(|i| co * u[i] + s * v[i])
        };
        for k in 0..SIDES {
            let (n0, n1) = (ring(k), ring(k + 1));
            let p = |c: [f32; 3], n: [f32; 3]| [0, 1, 2].map(|i| c[i] + radius * n[i]);
            let (a0, a1, b0, b1) = (p(a, n0), p(a, n1), p(b, n0), p(b, n1));
            out.push(vertex(a0, n0, ca));
            out.push(vertex(b0, n0, cb));
            out.push(vertex(b1, n1, cb));
            out.push(vertex(a0, n0, ca));
            out.push(vertex(b1, n1, cb));
            out.push(vertex(a1, n1, ca));
        }
    }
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

    /// A flat wake of `rows` panel rows (0.1 chord long) by the given ring
    /// circulations per panel column (0.3 chord wide), every row alike; mirrored
    /// (the middle corner column on y = 0) when `root` is given.
    fn flat_wake(rows: usize, gamma: &[f32], root: Option<usize>) -> Frame {
        let cols = gamma.len() + 1;
        let y0 = -0.15 * gamma.len() as f32;
        let wake_nodes =
            (0..=rows).flat_map(|r| (0..cols).map(move |j| [0.1 * r as f32, y0 + 0.3 * j as f32, 0.0])).collect();
        let wake_gamma = (0..rows).flat_map(|_| gamma.iter().copied()).collect();
        Frame { wake_nodes, wake_cols: cols, wake_gamma, chord_m: 1.0, root_col: root, ..Frame::default() }
    }

    #[test]
    fn jumps_are_the_circulation_differences_across_edges() {
        // Two rows of rings: [1, 3, 2] then [2, 2, 2].
        let mut f = flat_wake(2, &[1.0, 3.0, 2.0], None);
        f.wake_gamma = vec![1.0, 3.0, 2.0, 2.0, 2.0, 2.0];
        let j = Jumps::of(&f);
        // Trailing, by hand: row 0: 1 − 0, 3 − 1, 2 − 3, 0 − 2; row 1: 2, 0, 0, −2.
        assert_eq!(j.trailing, vec![1.0, 2.0, -1.0, -2.0, 2.0, 0.0, 0.0, -2.0]);
        // Shed: the trailing edge none; between the rows 2 − 1, 2 − 3, 2 − 2; the
        // oldest edge (starting vortex) 0 − 2.
        assert_eq!(j.shed, vec![0.0, 0.0, 0.0, 1.0, -1.0, 0.0, -2.0, -2.0, -2.0]);
        // Panel (0, 1): half of |2| + |−1| + |0| + |−1|.
        assert_eq!(j.panel_strengths()[1], 2.0);
    }

    #[test]
    fn a_root_loaded_wing_sheds_tip_cores_only() {
        // Mirrored, circulation falling from the root to each tip.
        let g = [1.0, 2.0, 3.0, 3.0, 2.0, 1.0];
        let f = flat_wake(4, &g, Some(3));
        let cores = cores(&f, &Jumps::of(&f));
        assert_eq!(cores.len(), 2, "two tip cores");
        for core in &cores {
            assert_eq!(core.len(), 4);
            for (p, s) in core.iter().map(|p| p.expect("a centre on every row")) {
                // The run from a tip to the root carries the root's circulation, 3.
                assert!((s.abs() - 3.0).abs() < 1e-6, "strength {s}");
                // Its centroid: |jumps| 1, 1, 1 at y = ±0.9, ±0.6, ±0.3 → ±0.6.
                assert!((p[1].abs() - 0.6).abs() < 1e-5, "centre y {}", p[1]);
            }
        }
        assert!(cores[0][0].unwrap().1 * cores[1][0].unwrap().1 < 0.0, "opposite signs");
    }

    #[test]
    fn loading_that_dips_at_the_root_sheds_root_cores_too() {
        // Circulation highest mid-span: the jumps next to the root have the other sign.
        let g = [1.0, 3.0, 2.0, 2.0, 3.0, 1.0];
        let f = flat_wake(3, &g, Some(3));
        let cores = cores(&f, &Jumps::of(&f));
        assert_eq!(cores.len(), 4, "tip and root cores on each side");
        let root: Vec<f32> = cores.iter().map(|c| c[0].unwrap().0[1]).filter(|y| y.abs() < 0.5).collect();
        // The root runs: the jump −1 at y = ±0.3 alone.
        assert_eq!(root.len(), 2, "{root:?}");
        assert!(root.iter().all(|y| (y.abs() - 0.3).abs() < 1e-5), "{root:?}");
    }

    #[test]
    fn the_sheet_is_sorted_far_to_near_and_long_panels_fade_out() {
        let mut f = flat_wake(3, &[1.0, 2.0, 1.0], None);
        let eye = [-5.0, 0.0, 1.0];
        let mut m = Vec::new();
        sheet(&mut m, &f, &Jumps::of(&f), 1.0, eye);
        assert_eq!(m.len(), 9 * 6);
        // Each panel's centre: the mean of its corners a, b, c (vertices 0–2) and d (5).
        let centre = |t: &[Vertex]| [0, 1, 2].map(|k| 0.25 * (t[0][k] + t[1][k] + t[2][k] + t[5][k]));
        let far: Vec<f32> = m.chunks(6).map(|t| dist(centre(t), eye)).collect();
        assert!(far.windows(2).all(|w| w[0] >= w[1]), "not far to near: {far:?}");
        // Stretch the oldest row to 3 chords: its panels are gone; to 1.5: half opacity.
        let cols = f.wake_cols;
        for j in 0..cols {
            f.wake_nodes[3 * cols + j][0] = 3.2;
        }
        let mut m = Vec::new();
        sheet(&mut m, &f, &Jumps::of(&f), 1.0, eye);
        assert_eq!(m.len(), 6 * 6, "the stretched row is left out");
        assert_eq!(fade(1.5, 1.0), 0.5);
        assert_eq!(fade(0.9, 1.0), 1.0);
    }

    #[test]
    fn legend_bars_run_smoothly_from_end_to_end() {
        for bar in legend_bars(Scales { dcp: 2.0, gamma: 1.0, sheet: 0.5 }, WakeDisplay::Sheet) {
            let mut last = bar.colour(0.0);
            for k in 1..=140 {
                let c = bar.colour(k as f32 / 140.0);
                let step = (0..3).map(|i| (c[i] - last[i]).abs()).fold(0.0, f32::max);
                assert!(step < 0.03, "{}: a jump of {step} at {k}/140", bar.name);
                last = c;
            }
        }
    }

    #[test]
    fn colour_map_ends_and_middle() {
        assert!(diverging(-1.0)[2] > 0.7 && diverging(-1.0)[0] < 0.3);
        assert!(diverging(1.0)[0] > 0.7 && diverging(1.0)[2] < 0.2);
        assert_eq!(diverging(0.0), diverging(f32::NAN));
        assert_eq!(diverging(5.0), diverging(1.0));
    }
}
