//! The gradient and optimizer controls and their results.

use super::{Action, UiState};
use crate::gui::worker::Command;
use eframe::egui;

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
