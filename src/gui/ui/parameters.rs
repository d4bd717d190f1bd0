//! The case's parameters that are not the morphing: flight, flapping, mesh, time.

use super::{Action, UiState, ended};
use eframe::egui;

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
