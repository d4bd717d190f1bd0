//! The load plots: C_L, C_T and C_P against t/T or the flapping angle.

use super::{UiState, XAxis};
use crate::gui::worker::Snapshot;
use eframe::egui;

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
        // No fill under the plot: the panel colour shows through (a software
        // rasterizer spends a tenth of a frame blending that rectangle).
        .show_background(false)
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
