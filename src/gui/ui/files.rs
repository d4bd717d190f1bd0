//! Save, load and export.

use super::{Action, UiState};
use eframe::egui;
use std::path::PathBuf;

/// Save, load, export.
pub fn files(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut out = Vec::new();
    // The case's free-text title, saved with it: a shipped case's ("…, k = 0.75")
    // would otherwise go on describing a design edited away from it. Not a design
    // change: nothing runs again. Locked with the design (an optimum keeps the title
    // its start had).
    ui.horizontal(|ui| {
        let l = ui.label("Title");
        let mut title = st.case.title.clone().unwrap_or_default();
        let edit =
            egui::TextEdit::singleline(&mut title).desired_width(290.0).hint_text("free text, saved with the case");
        let r = ui.add_enabled(!st.design_locked(), edit).labelled_by(l.id);
        if r.changed() && !st.design_locked() {
            st.case.title = (!title.trim().is_empty()).then_some(title);
            st.committed.title.clone_from(&st.case.title);
        }
    });
    // Two rows, each a path and its buttons, so the panel fits a 800-pixel window.
    ui.horizontal(|ui| {
        let l = ui.label("Case file");
        ui.add(egui::TextEdit::singleline(&mut st.case_path).desired_width(130.0)).labelled_by(l.id);
        if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
            out.push(Action::Save(PathBuf::from(&st.case_path)));
        }
        let load = ui.add_enabled(!st.design_locked(), egui::Button::new("Load"));
        if load.on_hover_text("Ctrl+O").on_disabled_hover_text(super::LOCKED).clicked() && !st.design_locked() {
            out.push(Action::Load(PathBuf::from(&st.case_path)));
        }
    });
    ui.horizontal(|ui| {
        let l = ui.label("Frames to");
        ui.add(egui::TextEdit::singleline(&mut st.export_dir).desired_width(80.0)).labelled_by(l.id);
        if ui
            .button("Export last cycle (PNG + GIF)")
            .on_hover_text("Ctrl+E: the last cycle as PNG frames and a looping animation.gif in this folder")
            .clicked()
        {
            out.push(Action::Export(PathBuf::from(&st.export_dir)));
        }
    });
    ui.checkbox(&mut st.export_inset, "frames with the loads and means inset");
    out
}
