//! The gradient and optimizer controls and their results.
//!
//! Everything below the buttons lives in a block of fixed height, so nothing under
//! it moves when a gradient or an optimizer report appears or goes.

use super::{ACTIVE_MARGIN, Action, ERROR_RED, Progress, UiState, efficiency_text};
use crate::gui::worker::Command;
use eframe::egui;

/// The most evaluations "Optimize" takes in the window.
pub const MAX_EVALUATIONS: u32 = 200;

/// Lines of the results block (an optimizer's report, or a gradient's list).
pub const RESULT_LINES: f32 = 6.0;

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
        // As the Case fields: a typed count outside 1 to 200, or text that is not a
        // whole number, is refused with its reason, not clamped in silence.
        let typed: std::cell::RefCell<Option<Option<f64>>> = std::cell::RefCell::new(None);
        let parser = |s: &str| {
            let v = s.trim().trim_end_matches("evaluations").trim().parse::<f64>().ok().filter(|v| v.is_finite());
            *typed.borrow_mut() = Some(v);
            v
        };
        let before = st.optimize_evaluations;
        let r = ui
            .add(
                egui::DragValue::new(&mut st.optimize_evaluations)
                    .range(1..=MAX_EVALUATIONS)
                    .suffix(" evaluations")
                    .update_while_editing(false)
                    .custom_parser(parser),
            )
            .labelled_by(l.id)
            .on_hover_text(format!("1 to {MAX_EVALUATIONS}"));
        if super::ended(&r) {
            let why = match typed.into_inner() {
                Some(None) => Some("is not a number".to_string()),
                Some(Some(v)) if !(1.0..=f64::from(MAX_EVALUATIONS)).contains(&v) || v.fract() != 0.0 => {
                    Some(format!("{v} is not a whole number from 1 to {MAX_EVALUATIONS}"))
                }
                _ => None,
            };
            if let Some(why) = why {
                st.optimize_evaluations = before;
                st.error = Some(format!("Optimize for: {why}; kept {before} evaluations"));
            }
        }
    });
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!busy, egui::Button::new("One step"))
            .on_hover_text("one accepted SLSQP iteration from this design (its line search: a few simulations)")
            .clicked()
        {
            st.optimizing = Some(Progress::starting(crate::gui::worker::ONE_STEP_EVALUATIONS, true));
            out.push(Action::Worker(Command::OptimizeStep));
        }
        if ui.add_enabled(!busy, egui::Button::new("Optimize")).on_hover_text("O").clicked() {
            st.optimizing = Some(Progress::starting(st.optimize_evaluations, false));
            out.push(Action::Worker(Command::Optimize(st.optimize_evaluations)));
        }
        if ui.add_enabled(st.optimizing.is_some(), egui::Button::new("Stop")).clicked() {
            out.push(Action::StopOptimizing);
        }
    });
    let line = ui.text_style_height(&egui::TextStyle::Body) + ui.spacing().item_spacing.y;
    egui::ScrollArea::vertical()
        .id_salt("optimization results")
        .auto_shrink([false, false])
        .max_height(RESULT_LINES * line)
        .min_scrolled_height(RESULT_LINES * line)
        .show(ui, |ui| results(ui, st));
    out
}

/// The optimizer's report while it runs, else its last result and the gradient.
fn results(ui: &mut egui::Ui, st: &UiState) {
    if let Some(p) = &st.optimizing {
        progress(ui, p);
        return;
    }
    if let Some(s) = &st.optimized {
        ui.label(s);
    }
    if st.gradient_pending {
        ui.label("computing the gradient...");
    } else if let Some((_, g)) = &st.gradient {
        ui.label(format!(
            "efficiency {}; dη per variable:",
            efficiency_text(g.ct.value, g.cp.value, g.efficiency.value)
        ));
        egui::Grid::new("gradient list").num_columns(2).show(ui, |ui| {
            for (v, d) in g.variables.iter().zip(&g.efficiency.gradient) {
                ui.label(&v.name);
                ui.label(format!("{d:+.3e}"));
                ui.end_row();
            }
        });
    } else if st.optimized.is_none() {
        ui.weak("Gradient: dη for every design variable, drawn on the knots. One step: one accepted SLSQP iteration.");
    }
}

/// A running optimization: evaluation, efficiency, best feasible efficiency, and
/// each constraint's margin (red where violated, marked where active).
fn progress(ui: &mut egui::Ui, p: &Progress) {
    ui.label(p.line());
    if p.evaluation == 0 {
        return;
    }
    ui.label(match p.best_feasible {
        Some(b) => format!("best feasible efficiency so far {b:.4}"),
        None => "no feasible point yet".to_string(),
    });
    // Two columns, the margin and its mark in one, so the widest row ("deflection
    // KS", a violated margin) fits the side panel.
    egui::Grid::new("constraints").num_columns(2).show(ui, |ui| {
        ui.weak("constraint");
        ui.weak("margin");
        ui.end_row();
        for (name, margin) in &p.constraints {
            ui.label(name);
            if *margin < -crate::core::optimize::CONSTRAINT_TOLERANCE {
                ui.colored_label(ERROR_RED, format!("{margin:+.2e} violated"));
            } else if *margin < ACTIVE_MARGIN {
                ui.label(format!("{margin:+.2e} active"));
            } else {
                ui.label(format!("{margin:+.2e}"));
            }
            ui.end_row();
        }
    });
}
