//! The status bar: the window's one place for messages (saved, loaded, run and export
//! progress, optimizer results, errors), and the confirmation a long design waits for.

use super::{Action, UiState};
use eframe::egui;

/// Red, for errors and invalid input.
pub const ERROR_RED: egui::Color32 = egui::Color32::from_rgb(215, 45, 45);

/// The status bar's line: the error (red, with "dismiss") if there is one, else the
/// design waiting for a confirmation, else the last message.
pub fn status_bar(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal_centered(|ui| {
        if let Some(e) = st.error.clone() {
            if ui.small_button("dismiss").clicked() {
                st.error = None;
            }
            ui.colored_label(ERROR_RED, format!("Error: {e}")).on_hover_text(e);
        } else if let Some((_, summary)) = &st.large {
            let summary = summary.clone();
            if ui.button("Run it").clicked() {
                out.extend(st.run_large());
            }
            if ui.button("Keep the last design").clicked() {
                st.cancel_large();
            }
            ui.label(format!("This design is large: {summary}."));
        } else if st.status.is_empty() {
            ui.weak("ready");
        } else {
            ui.label(&st.status).on_hover_text(&st.status);
        }
    });
    out
}
