//! Save, load and export.

use super::{Action, UiState};
use eframe::egui;
use std::path::PathBuf;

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
    if ui
        .button("Export last cycle (PNG + GIF)")
        .on_hover_text("Ctrl+E: PNG frames and a looping animation.gif")
        .clicked()
    {
        out.push(Action::Export(PathBuf::from(&st.export_dir)));
    }
    out
}
