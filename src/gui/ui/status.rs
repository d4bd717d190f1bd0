//! The status bar: the window's one place for messages (saved, loaded, run and export
//! progress, optimizer results, errors), and the confirmation a long design waits for.

use super::{Action, UiState};
use crate::gui::worker::{RunState, Snapshot};
use eframe::egui;

/// Seconds "saved FILE" stays in the status bar over an optimization's progress.
const SAVED_SHOWN_S: f32 = 4.0;

/// Red, for errors and invalid input.
pub const ERROR_RED: egui::Color32 = egui::Color32::from_rgb(215, 45, 45);

/// The status bar's line: the error or warning (red, with "dismiss") if there is one, else the
/// design waiting for a confirmation, else a running optimization's progress (a save
/// said over it for a few seconds), else a gradient being computed, else the run's
/// progress while it computes, else the last message.
pub fn status_bar(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal_centered(|ui| {
        if let Some(e) = st.error.clone() {
            if ui.small_button("dismiss").clicked() {
                st.error = None;
            }
            // A warning about a run's means is not an error of the window's.
            let said = e.strip_prefix("warning: ").map_or_else(|| format!("Error: {e}"), |w| format!("Warning: {w}"));
            // Cut at the window's edge, whole under the pointer.
            ui.add(egui::Label::new(egui::RichText::new(said).color(ERROR_RED)).truncate()).on_hover_text(e);
        } else if let Some((_, summary)) = &st.large {
            let summary = summary.clone();
            let run = ui.add_enabled(!st.design_locked(), egui::Button::new("Run it"));
            if run.on_disabled_hover_text(super::LOCKED).clicked() {
                out.extend(st.run_large());
            }
            if ui.button("Keep the last design").clicked() {
                st.cancel_large();
            }
            ui.label(format!("This design is large: {summary}."));
        } else if let Some(p) = &st.optimizing {
            // A save while it runs is said over its progress for a few seconds.
            let saved = st.saved_at.is_some_and(|t| t.elapsed().as_secs_f32() < SAVED_SHOWN_S);
            if saved {
                ui.label(&st.status);
                ui.ctx().request_repaint_after(std::time::Duration::from_secs_f32(SAVED_SHOWN_S));
            } else {
                ui.label(format!("{}; {}", p.line(), super::LOCKED));
            }
        } else if st.gradient_pending {
            // An edit sent meanwhile runs once the gradient is done (one worker).
            ui.label("computing the gradient (a design edited meanwhile runs once it is done)");
        } else if let Some(s) = snap.filter(|s| s.state == RunState::Running) {
            ui.label(format!("computing: step {} of {}", s.step(), s.total_steps));
        } else if st.status.is_empty() {
            ui.weak(match snap.map(|s| s.state) {
                None => "starting...",
                Some(RunState::Paused) => "paused",
                _ => "ready",
            });
        } else {
            ui.add(egui::Label::new(&st.status).truncate()).on_hover_text(&st.status);
        }
    });
    out
}
