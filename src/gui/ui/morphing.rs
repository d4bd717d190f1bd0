//! The morphing panel: per mode its schedule kind, a sinusoid's amplitude and phase,
//! or a spline editor whose knots are dragged.

use super::parameters::Field;
use super::{Action, DEFAULT_KNOTS, UiState};
use crate::case::edit::{mode_bound, schedule_fields};
use crate::core::params::Mode;
use crate::core::schedule::periodic_spline_weights;
use crate::core::sensitivity::Coefficient;
use eframe::egui;
use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    None,
    Sinusoid,
    Spline,
}

/// Per mode: the schedule kind, a sinusoid's amplitude and phase, or a spline editor.
pub fn morphing(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    super::unless_locked(ui, st, draw)
}

fn draw(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut commit = false;
    let grad = st.gradient.as_ref().map(|(_, g)| g.clone());
    // One bar scale per unit (the twists' dη/deg, the bends' dη/chord), so bars of
    // two editors in one unit compare: the largest |dη| among their knots.
    let scale_of = |unit: &str| {
        grad.as_ref().map_or(0.0, |g| {
            g.variables
                .iter()
                .zip(&g.efficiency.gradient)
                .filter(|(v, _)| v.mode.case_unit() == unit && matches!(v.coefficient, Coefficient::Knot(_)))
                .fold(0.0f64, |m, (_, d)| m.max(d.abs()))
        })
    };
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
            set_kind(chosen, (amp, phase, knots), *bound);
        }
        match chosen {
            Kind::None => {}
            // The Case fields' rule: a value outside the range (the amplitude's Table 1
            // bound, a phase past ±360°) or text that is not a number is refused with
            // its reason, never clamped or dropped in silence.
            Kind::Sinusoid => {
                let fields = sinusoid_fields(m, *bound);
                egui::Grid::new(("sinusoid", m.index())).num_columns(2).show(ui, |ui| {
                    for f in &fields {
                        commit |= super::parameters::row(ui, st, f);
                    }
                });
            }
            Kind::Spline => {
                if let Some(k) = knots.as_mut() {
                    let bars = knot_gradient.as_deref().map(|g| (g, scale_of(unit)));
                    commit |= spline_editor(ui, name, k, *bound, unit, bars);
                }
            }
        }
        ui.separator();
    }
    if commit { st.commit().into_iter().collect() } else { Vec::new() }
}

/// A sinusoid's amplitude (within the mode's bound `bound`) and phase fields.
fn sinusoid_fields(m: Mode, bound: f64) -> [Field<f64>; 2] {
    let amplitude = |label, value, suffix| Field { label, value, range: (-bound, bound), speed: bound / 200.0, suffix };
    let phase = |label, value| Field { label, value, range: (-360.0, 360.0), speed: 1.0, suffix: "°" };
    match m {
        Mode::Twist1 => [
            amplitude("twist1 amplitude", |c| c.morphing.twist1.amplitude_deg.get_or_insert(0.0), "°"),
            phase("twist1 phase", |c| c.morphing.twist1.phase_deg.get_or_insert(0.0)),
        ],
        Mode::Twist2 => [
            amplitude("twist2 amplitude", |c| c.morphing.twist2.amplitude_deg.get_or_insert(0.0), "°"),
            phase("twist2 phase", |c| c.morphing.twist2.phase_deg.get_or_insert(0.0)),
        ],
        Mode::Bend1 => [
            amplitude("bend1 amplitude", |c| c.morphing.bend1.amplitude_chords.get_or_insert(0.0), " chords"),
            phase("bend1 phase", |c| c.morphing.bend1.phase_deg.get_or_insert(0.0)),
        ],
        Mode::Bend2 => [
            amplitude("bend2 amplitude", |c| c.morphing.bend2.amplitude_chords.get_or_insert(0.0), " chords"),
            phase("bend2 phase", |c| c.morphing.bend2.phase_deg.get_or_insert(0.0)),
        ],
    }
}

/// Make a mode's schedule of kind `kind`: none, a sinusoid (a quarter of the bound at
/// 90°, or what it had), or a spline sampled from the sinusoid (or zero), so the shape
/// stays.
fn set_kind(kind: Kind, (amp, phase, knots): (&mut Option<f64>, &mut Option<f64>, &mut Option<Vec<f64>>), bound: f64) {
    match kind {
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
            *knots = Some(crate::case::edit::sinusoid_knots(amp.unwrap_or(0.0), phase.unwrap_or(0.0), DEFAULT_KNOTS));
            *amp = None;
            *phase = None;
        }
    }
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
/// for accessibility (and tests). `gradient` (dη per knot, and the |dη| drawn at
/// the full bar height, shared by the editors of one unit) draws as bars beside the
/// knots, labelled with their scale, and goes into each knot's tooltip. Returns true
/// when a drag ends (commit).
pub fn spline_editor(
    ui: &mut egui::Ui,
    name: &str,
    knots: &mut [f64],
    bound: f64,
    unit: &str,
    gradient: Option<(&[f64], f64)>,
) -> bool {
    let gradient = gradient.filter(|(g, _)| g.len() == knots.len());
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
        let slope = gradient
            .map_or(String::new(), |(g, _)| format!("; dη/d(knot) {:+.3e} per {}", g[k], unit.trim_end_matches('s')));
        r.on_hover_text(format!("knot {k} at t/T = {:.3}: {:.3} {unit}{slope}", k as f64 / n as f64, knots[k]));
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
    let font = egui::FontId::proportional(12.0);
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
    if let Some((g, scale)) = gradient {
        let gmax = scale.max(1e-300);
        // Beside the knot (its radius and a gap), so the knot does not hide the bar.
        let dx = KNOT_RADIUS + 4.0;
        for k in 0..n {
            let base = knot_position(inner, k, n, 0.0, bound);
            let tip = Pos2::new(base.x + dx, base.y - (g[k] / gmax) as f32 * 0.45 * inner.height());
            painter
                .line_segment([Pos2::new(base.x + dx, base.y), tip], Stroke::new(4.0, Color32::from_rgb(240, 160, 40)));
        }
        // Per unit in the singular ("dη per chord", the case unit being "chords").
        let text = format!("bars: dη per {}, full height {gmax:.2e}", unit.trim_end_matches('s'));
        // Between the bounds' labels in the corners (centred in what they leave, so a
        // narrow editor's label does not run over "+0.7 chords"), at the top unless
        // more knots sit there than at the bottom: a knot at its bound would cover it.
        let colour = Color32::from_rgb(240, 160, 40);
        let galley = painter.layout_no_wrap(text.clone(), egui::FontId::proportional(12.0), colour);
        let width = |s: String| painter.layout_no_wrap(s, egui::FontId::proportional(12.0), colour).size().x + 6.0;
        let left = inner.left() + width(format!("+{bound} {unit}"));
        let (right_top, right_bottom) = (inner.right(), inner.right() - width("t/T = 1".into()));
        let centre = |from: f32, to: f32| (0.5 * (from + to)).max(from + 0.5 * galley.size().x);
        let covered = |r: Rect| {
            (0..n).filter(|&k| r.expand(KNOT_RADIUS).contains(knot_position(inner, k, n, knots[k], bound))).count()
        };
        let top = egui::Align2::CENTER_TOP.anchor_size(Pos2::new(centre(left, right_top), inner.top()), galley.size());
        let bottom = egui::Align2::CENTER_BOTTOM
            .anchor_size(Pos2::new(centre(left, right_bottom), inner.bottom()), galley.size());
        let at = if covered(bottom) < covered(top) { bottom } else { top };
        painter.galley(at.min, galley, colour);
        // Painted text has no accessibility node of its own: give it one.
        ui.interact(at, id.with("scale"), Sense::hover())
            .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, true, &text));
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
