//! The workbench's panels: each a function of the UI state and the newest snapshot
//! that draws with egui and returns the [`Action`]s the user asked for. Nothing here
//! talks to the worker, the GPU or the disk, so egui_kittest drives the panels alone
//! and checks what they return.
//!
//! Committing edits: a number field sends the design when its edit ends (drag
//! released, focus lost or a click), a knot sends it when its drag is released; while
//! dragging only the drawn curve follows. So a drag is one restart, not hundreds.

use crate::case::Case;
use crate::case::edit::{mode_bound, schedule_fields};
use crate::core::params::Mode;
use crate::core::schedule::periodic_spline_weights;
use crate::core::sensitivity::{Coefficient, Gradients};
use crate::gui::worker::{Command, RunState, Snapshot};
use eframe::egui;
use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use std::path::PathBuf;

/// What the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// A command for the solver thread.
    Worker(Command),
    /// Write the design as a case file.
    Save(PathBuf),
    /// Read a case file and run it.
    Load(PathBuf),
    /// Render the last computed cycle as PNG frames into a folder.
    Export(PathBuf),
    /// Fit the camera to the scene again.
    ResetCamera,
    /// End a running optimization after its current simulation.
    StopOptimizing,
}

/// The x axis of the load plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XAxis {
    /// t/T.
    Time,
    /// Flapping angle (deg).
    Flap,
}

/// Everything the panels edit.
#[derive(Clone, Debug)]
pub struct UiState {
    /// The design being edited (what the worker runs once committed).
    pub case: Case,
    /// Path typed for save/load.
    pub case_path: String,
    /// Folder typed for PNG export.
    pub export_dir: String,
    /// The design last sent to the worker (an edit that ends without a change sends nothing).
    pub committed: Case,
    /// The step shown (`None`: the newest).
    pub view: Option<usize>,
    /// Replay the last computed cycle once the run is done.
    pub loop_cycle: bool,
    /// X axis of the load plots.
    pub x_axis: XAxis,
    /// The last message for the user.
    pub status: String,
    /// The last error, shown in red until dismissed.
    pub error: Option<String>,
    /// The last gradient (drawn on the spline knots) and the design it belongs to.
    pub gradient: Option<(u64, Gradients)>,
    /// Simulations per optimization request.
    pub optimize_evaluations: u32,
    /// The running optimization's last report: (evaluation, of, efficiency, violation).
    pub optimizing: Option<(usize, u32, f64, f64)>,
    /// The last optimization's outcome, in words.
    pub optimized: Option<String>,
    /// A gradient was asked for and has not arrived.
    pub gradient_pending: bool,
}

impl UiState {
    /// State for a design loaded from `path`.
    pub fn new(case: Case, path: &str) -> Self {
        Self {
            committed: case.clone(),
            case,
            case_path: path.to_string(),
            export_dir: "runs/frames".into(),
            view: None,
            loop_cycle: true,
            x_axis: XAxis::Time,
            status: String::new(),
            error: None,
            gradient: None,
            optimize_evaluations: 20,
            optimizing: None,
            optimized: None,
            gradient_pending: false,
        }
    }

    /// Validate the edited design and, if it resolves, the action that runs it.
    fn commit(&mut self) -> Option<Action> {
        if self.case == self.committed {
            return None;
        }
        match self.case.resolve() {
            Ok(_) => {
                self.error = None;
                self.view = None;
                self.gradient = None;
                self.committed = self.case.clone();
                Some(Action::Worker(Command::SetCase(Box::new(self.case.clone()))))
            }
            Err(e) => {
                self.error = Some(e.to_string());
                None
            }
        }
    }
}

/// Knots a new spline starts with (the paper's 7).
pub const DEFAULT_KNOTS: usize = 7;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    None,
    Sinusoid,
    Spline,
}

/// A value edited by a widget is committed when the edit ends, not while it runs.
fn ended(r: &egui::Response) -> bool {
    r.drag_stopped() || r.lost_focus() || (r.changed() && !r.dragged() && !r.has_focus())
}

/// The playback row: run/pause, step, restart, scrub, loop.
pub fn playback(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal(|ui| {
        let running = snap.is_some_and(|s| s.state == RunState::Running);
        if ui.button(if running { "Pause" } else { "Run" }).on_hover_text("Space").clicked() {
            out.push(Action::Worker(if running { Command::Pause } else { Command::Run }));
        }
        if ui.button("Step").on_hover_text("→ / S: compute one step").clicked() {
            out.push(Action::Worker(Command::Step));
        }
        if ui.button("Restart").on_hover_text("R: run the design from step 0").clicked() {
            st.view = None;
            out.push(Action::Worker(Command::Reset));
        }
        ui.checkbox(&mut st.loop_cycle, "Loop last cycle").on_hover_text("L");
    });
    let last = snap.map_or(0, |s| s.step());
    let mut shown = st.view.unwrap_or(last).min(last);
    ui.horizontal(|ui| {
        let l = ui.label(format!("Shown step {shown}"));
        let r = ui.add(
            egui::Slider::new(&mut shown, 0..=last.max(1)).show_value(false).clamping(egui::SliderClamping::Always),
        );
        let r = r.labelled_by(l.id);
        if r.changed() {
            st.view = Some(shown.min(last));
            st.loop_cycle = false;
        }
        if ui.button("Newest").clicked() {
            st.view = None;
        }
    });
    if let Some(s) = snap {
        let state = match s.state {
            RunState::Running => "computing",
            RunState::Paused => "paused",
            RunState::Done => "done",
            RunState::Failed => "failed",
        };
        ui.label(format!(
            "step {}/{} · {state} · {:.0} ms/step · {} wake panels",
            s.step(),
            s.total_steps,
            1e3 * s.last_step_seconds,
            s.frames.last().map_or(0, |f| f.wake_panels())
        ));
    }
    out
}

/// Case parameters: flight, kinematics, resolution, wake.
pub fn parameters(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut commit = false;
    egui::Grid::new("parameters").num_columns(2).show(ui, |ui| {
        let c = &mut st.case;
        let mut row = |ui: &mut egui::Ui, label: &str, w: egui::DragValue<'_>| {
            let l = ui.label(label);
            // A loaded value outside the widget's range stays as it is until edited.
            commit |= ended(&ui.add(w.clamp_existing_to_range(false)).labelled_by(l.id));
            ui.end_row();
        };
        row(
            ui,
            "Reduced frequency k",
            egui::DragValue::new(&mut c.flight.reduced_frequency).range(0.01..=5.0).speed(0.01),
        );
        row(
            ui,
            "Flapping amplitude",
            egui::DragValue::new(&mut c.flapping.amplitude_deg).range(0.0..=80.0).suffix("°"),
        );
        row(
            ui,
            "Root pitch",
            egui::DragValue::new(&mut c.flight.root_pitch_deg).range(-30.0..=30.0).speed(0.2).suffix("°"),
        );
        row(ui, "Aspect ratio", egui::DragValue::new(&mut c.wing.aspect_ratio).range(0.5..=400.0).speed(0.05));
        row(ui, "Chordwise panels", egui::DragValue::new(&mut c.mesh.chordwise).range(2..=40));
        row(ui, "Spanwise panels (half)", egui::DragValue::new(&mut c.mesh.spanwise).range(1..=80));
        row(ui, "Steps per period", egui::DragValue::new(&mut c.time.steps_per_period).range(4..=1000));
        row(ui, "Periods", egui::DragValue::new(&mut c.time.periods).range(0.25..=100.0).speed(0.05));
        ui.label("Free wake");
        commit |= ui.checkbox(&mut c.wake.free, "roll up").changed();
        ui.end_row();
    });
    if commit { st.commit().into_iter().collect() } else { Vec::new() }
}

/// Per mode: the schedule kind, a sinusoid's amplitude and phase, or a spline editor.
pub fn morphing(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut commit = false;
    let grad = st.gradient.as_ref().map(|(_, g)| g.clone());
    for m in Mode::ALL {
        let (name, unit) = (m.name(), m.case_unit());
        // The case's own bound (its `[optimize]` section; Table 1 by default).
        let bound = &mode_bound(&st.case, m);
        // dη per knot of this mode, in knot order, if the last gradient has them.
        let knot_gradient: Option<Vec<f64>> = grad.as_ref().map(|g| {
            g.variables
                .iter()
                .zip(&g.efficiency.gradient)
                .filter(|(v, _)| v.mode == m && matches!(v.coefficient, Coefficient::Knot(_)))
                .map(|(_, d)| *d)
                .collect()
        });
        let (amp, phase, knots) = schedule_fields(&mut st.case, m);
        let kind = if knots.is_some() {
            Kind::Spline
        } else if amp.is_some() {
            Kind::Sinusoid
        } else {
            Kind::None
        };
        let mut chosen = kind;
        ui.horizontal(|ui| {
            let l = ui.label(format!("{name}:"));
            egui::ComboBox::from_id_salt(("kind", m.index()))
                .selected_text(format!("{chosen:?}"))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen, Kind::None, "None");
                    ui.selectable_value(&mut chosen, Kind::Sinusoid, "Sinusoid");
                    ui.selectable_value(&mut chosen, Kind::Spline, "Spline");
                })
                .response
                .labelled_by(l.id);
        });
        if chosen != kind {
            commit = true;
            match chosen {
                Kind::None => {
                    *amp = None;
                    *phase = None;
                    *knots = None;
                }
                Kind::Sinusoid => {
                    *knots = None;
                    amp.get_or_insert(0.25 * bound);
                    phase.get_or_insert(90.0);
                }
                Kind::Spline => {
                    // Start from the sinusoid's samples (or zero): the shape stays.
                    *knots = Some(crate::case::edit::sinusoid_knots(
                        amp.unwrap_or(0.0),
                        phase.unwrap_or(0.0),
                        DEFAULT_KNOTS,
                    ));
                    *amp = None;
                    *phase = None;
                }
            }
        }
        match chosen {
            Kind::None => {}
            Kind::Sinusoid => {
                ui.horizontal(|ui| {
                    if let Some(a) = amp.as_mut() {
                        let l = ui.label(format!("{name} amplitude"));
                        let r = ui.add(
                            egui::DragValue::new(a)
                                .range(-bound..=*bound)
                                .speed(bound / 200.0)
                                .suffix(unit)
                                .clamp_existing_to_range(false),
                        );
                        commit |= ended(&r.labelled_by(l.id));
                    }
                    if let Some(p) = phase.as_mut() {
                        let l = ui.label("phase");
                        commit |= ended(
                            &ui.add(
                                egui::DragValue::new(p)
                                    .range(-360.0..=360.0)
                                    .suffix("°")
                                    .clamp_existing_to_range(false),
                            )
                            .labelled_by(l.id),
                        );
                    }
                });
            }
            Kind::Spline => {
                if let Some(k) = knots.as_mut() {
                    commit |= spline_editor(ui, name, k, *bound, unit, knot_gradient.as_deref());
                }
            }
        }
        ui.separator();
    }
    if commit { st.commit().into_iter().collect() } else { Vec::new() }
}

/// Height of a spline editor (points).
pub const SPLINE_HEIGHT: f32 = 110.0;
/// Radius of a knot's handle (points).
pub const KNOT_RADIUS: f32 = 6.0;

/// Where knot `k` of `n` sits in an editor drawn in `rect` with bounds ±`bound`.
pub fn knot_position(rect: Rect, k: usize, n: usize, value: f64, bound: f64) -> Pos2 {
    let x = rect.left() + rect.width() * (k as f32 / n as f32);
    let y = rect.center().y - (value / bound) as f32 * 0.5 * rect.height();
    Pos2::new(x, y)
}

/// A periodic spline over t/T in [0, 1] with draggable knots, clamped to ±`bound`
/// (the bounds are the editor's top and bottom); knot `k` is labelled `"{name} knot {k}"`
/// for accessibility (and tests). `gradient` (one value per knot)
/// draws as bars at the knots. Returns true when a drag ends (commit).
pub fn spline_editor(
    ui: &mut egui::Ui,
    name: &str,
    knots: &mut [f64],
    bound: f64,
    unit: &str,
    gradient: Option<&[f64]>,
) -> bool {
    let n = knots.len();
    let id = egui::Id::unique(("spline", name));
    let width = ui.available_width().max(120.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, SPLINE_HEIGHT), Sense::hover());
    let inner = rect.shrink2(Vec2::new(KNOT_RADIUS + 2.0, KNOT_RADIUS + 2.0));
    let mut committed = false;
    // Interaction first, so the curve drawn this frame follows the pointer.
    for k in 0..n {
        let p = knot_position(inner, k, n, knots[k], bound);
        let hit = Rect::from_center_size(p, Vec2::splat(3.0 * KNOT_RADIUS));
        let r = ui.interact(hit, id.with(k), Sense::drag());
        if r.dragged()
            && let Some(pos) = r.interact_pointer_pos()
        {
            let v = -((pos.y - inner.center().y) / (0.5 * inner.height())) as f64 * bound;
            knots[k] = v.clamp(-bound, bound);
        }
        if r.drag_stopped() {
            committed = true;
        }
        let label = format!("{name} knot {k}");
        r.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, &label));
        r.on_hover_text(format!("knot {k} at t/T = {:.3}: {:.3} {unit}", k as f64 / n as f64, knots[k]));
    }
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 3.0, visuals.extreme_bg_color);
    let grid = Stroke::new(1.0, visuals.weak_text_color().gamma_multiply(0.4));
    painter.line_segment([Pos2::new(inner.left(), inner.center().y), Pos2::new(inner.right(), inner.center().y)], grid);
    for y in [inner.top(), inner.bottom()] {
        painter.line_segment(
            [Pos2::new(inner.left(), y), Pos2::new(inner.right(), y)],
            Stroke::new(1.0, Color32::from_rgb(200, 80, 80)),
        );
    }
    let font = egui::FontId::proportional(10.0);
    painter.text(
        inner.left_top(),
        egui::Align2::LEFT_TOP,
        format!("+{bound} {unit}"),
        font.clone(),
        visuals.text_color(),
    );
    painter.text(
        inner.left_bottom(),
        egui::Align2::LEFT_BOTTOM,
        format!("-{bound} {unit}"),
        font.clone(),
        visuals.text_color(),
    );
    painter.text(inner.right_bottom(), egui::Align2::RIGHT_BOTTOM, "t/T = 1", font, visuals.text_color());
    if let Some(g) = gradient.filter(|g| g.len() == n) {
        let gmax = g.iter().fold(1e-12f64, |m, x| m.max(x.abs()));
        for k in 0..n {
            let base = knot_position(inner, k, n, 0.0, bound);
            let tip = Pos2::new(base.x + 4.0, base.y - (g[k] / gmax) as f32 * 0.45 * inner.height());
            painter.line_segment(
                [Pos2::new(base.x + 4.0, base.y), tip],
                Stroke::new(4.0, Color32::from_rgb(240, 160, 40)),
            );
        }
    }
    let samples = 120;
    let curve: Vec<Pos2> = (0..=samples)
        .map(|i| {
            let tau = i as f64 / samples as f64;
            let w = periodic_spline_weights(n.max(3), tau);
            let v: f64 = knots.iter().zip(w).map(|(q, w)| q * w).sum();
            let x = inner.left() + inner.width() * tau as f32;
            Pos2::new(x, inner.center().y - (v / bound) as f32 * 0.5 * inner.height())
        })
        .collect();
    painter.add(egui::Shape::line(curve, Stroke::new(2.0, Color32::from_rgb(40, 110, 220))));
    for k in 0..=n {
        let p = knot_position(inner, k, n, knots[k % n], bound);
        if k < n {
            painter.circle_filled(p, KNOT_RADIUS, Color32::from_rgb(20, 70, 170));
        } else {
            // t/T = 1 repeats knot 0 (periodic): drawn hollow, not draggable.
            painter.circle_stroke(p, KNOT_RADIUS, Stroke::new(1.5, Color32::from_rgb(20, 70, 170)));
        }
    }
    committed
}

/// Gradient and optimization controls.
pub fn optimization(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut out = Vec::new();
    let busy = st.optimizing.is_some() || st.gradient_pending;
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!busy, egui::Button::new("Gradient"))
            .on_hover_text("G: dη per design variable, drawn on the knots")
            .clicked()
        {
            st.gradient_pending = true;
            out.push(Action::Worker(Command::Gradient));
        }
        let l = ui.label("Optimize for");
        ui.add(egui::DragValue::new(&mut st.optimize_evaluations).range(1..=200).suffix(" evaluations"))
            .labelled_by(l.id);
    });
    ui.horizontal(|ui| {
        if ui.add_enabled(!busy, egui::Button::new("One step")).on_hover_text("one SLSQP simulation").clicked() {
            st.optimizing = Some((0, 1, f64::NAN, f64::NAN));
            out.push(Action::Worker(Command::Optimize(1)));
        }
        if ui.add_enabled(!busy, egui::Button::new("Optimize")).on_hover_text("O").clicked() {
            st.optimizing = Some((0, st.optimize_evaluations, f64::NAN, f64::NAN));
            out.push(Action::Worker(Command::Optimize(st.optimize_evaluations)));
        }
        if ui.add_enabled(st.optimizing.is_some(), egui::Button::new("Stop")).clicked() {
            out.push(Action::StopOptimizing);
        }
    });
    if let Some((i, n, eta, v)) = st.optimizing {
        let status = if v.is_nan() {
            "starting".to_string()
        } else if v <= crate::core::optimize::CONSTRAINT_TOLERANCE {
            "constraints met".into()
        } else {
            format!("constraints violated by {v:.2e}")
        };
        ui.label(format!("optimizing: simulation {i}/{n}, efficiency {eta:.4}, {status}"));
    }
    if let Some(s) = &st.optimized {
        ui.label(s);
    }
    if st.gradient_pending {
        ui.label("computing the gradient...");
    } else if let Some((_, g)) = &st.gradient {
        ui.label(format!("efficiency {:.4}; dη per variable:", g.efficiency.value));
        for (v, d) in g.variables.iter().zip(&g.efficiency.gradient).take(8) {
            ui.small(format!("{}: {d:+.3e}", v.name));
        }
        if g.variables.len() > 8 {
            ui.small(format!("(and {} more, drawn as bars on the knots)", g.variables.len() - 8));
        }
    }
    out
}

/// Save, load, export.
pub fn files(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal(|ui| {
        let l = ui.label("Case file");
        ui.text_edit_singleline(&mut st.case_path).labelled_by(l.id);
    });
    ui.horizontal(|ui| {
        if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
            out.push(Action::Save(PathBuf::from(&st.case_path)));
        }
        if ui.button("Load").on_hover_text("Ctrl+O").clicked() {
            out.push(Action::Load(PathBuf::from(&st.case_path)));
        }
    });
    ui.horizontal(|ui| {
        let l = ui.label("PNG folder");
        ui.text_edit_singleline(&mut st.export_dir).labelled_by(l.id);
    });
    if ui.button("Export last cycle as PNG").on_hover_text("Ctrl+E").clicked() {
        out.push(Action::Export(PathBuf::from(&st.export_dir)));
    }
    out
}

/// Keyboard shortcuts (ignored while a text field has focus).
pub fn shortcuts(ctx: &egui::Context, st: &mut UiState, snap: Option<&Snapshot>) -> Vec<Action> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    let running = snap.is_some_and(|s| s.state == RunState::Running);
    ctx.input_mut(|i| {
        use egui::{Key, KeyboardShortcut, Modifiers};
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S)) {
            out.push(Action::Save(PathBuf::from(&st.case_path)));
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::O)) {
            out.push(Action::Load(PathBuf::from(&st.case_path)));
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::E)) {
            out.push(Action::Export(PathBuf::from(&st.export_dir)));
        }
        if i.consume_key(Modifiers::NONE, Key::Space) {
            out.push(Action::Worker(if running { Command::Pause } else { Command::Run }));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowRight) || i.consume_key(Modifiers::NONE, Key::S) {
            out.push(Action::Worker(Command::Step));
        }
        if i.consume_key(Modifiers::NONE, Key::R) {
            st.view = None;
            out.push(Action::Worker(Command::Reset));
        }
        if i.consume_key(Modifiers::NONE, Key::L) {
            st.loop_cycle = !st.loop_cycle;
        }
        if i.consume_key(Modifiers::NONE, Key::C) {
            out.push(Action::ResetCamera);
        }
        let idle = st.optimizing.is_none() && !st.gradient_pending;
        if i.consume_key(Modifiers::NONE, Key::G) && idle {
            st.gradient_pending = true;
            out.push(Action::Worker(Command::Gradient));
        }
        if i.consume_key(Modifiers::NONE, Key::O) && idle {
            st.optimizing = Some((0, st.optimize_evaluations, f64::NAN, f64::NAN));
            out.push(Action::Worker(Command::Optimize(st.optimize_evaluations)));
        }
    });
    out
}

/// Lift, thrust and power of the computed steps, the shown step marked; the means.
pub fn loads(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>) {
    ui.horizontal(|ui| {
        ui.label("x axis:");
        ui.selectable_value(&mut st.x_axis, XAxis::Time, "t/T");
        ui.selectable_value(&mut st.x_axis, XAxis::Flap, "flapping angle");
        if let Some(m) = snap.and_then(|s| s.means) {
            ui.separator();
            ui.strong(format!(
                "cycle means: CL {:.4}  CT {:.4}  CP {:.4}  efficiency {:.4}",
                m.cl, m.ct, m.cp, m.efficiency
            ));
        }
    });
    let x_axis = st.x_axis;
    let xs = |r: &crate::gui::worker::LoadRow| if x_axis == XAxis::Time { r.t_over_t } else { r.flap_deg };
    egui_plot::Plot::new("loads")
        .legend(egui_plot::Legend::default())
        .x_axis_label(if x_axis == XAxis::Time { "t/T" } else { "flapping angle (deg)" })
        .allow_drag(false)
        .allow_scroll(false)
        .show(ui, |p| {
            let Some(s) = snap else { return };
            // Step 0 has no loads (Γ = 0): start at step 1.
            let rows = s.history.get(1..).unwrap_or(&[]);
            for (name, f) in [
                ("CL", (|r: &crate::gui::worker::LoadRow| r.cl) as fn(&crate::gui::worker::LoadRow) -> f64),
                ("CT", |r| r.ct),
                ("CP", |r| r.cp),
            ] {
                let pts: Vec<[f64; 2]> = rows.iter().map(|r| [xs(r), f(r)]).collect();
                p.line(egui_plot::Line::new(name, pts));
            }
            if let Some(r) = shown.and_then(|k| s.history.get(k)) {
                p.vline(egui_plot::VLine::new("shown step", xs(r)));
            }
        });
}
