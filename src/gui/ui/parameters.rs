//! The case's parameters that are not the morphing: flight, flapping, mesh, time.
//!
//! Each number field has a range. An edit that ends outside it, or that is not a
//! number (or a fraction in a count), is not clamped or dropped in silence: the
//! field goes back to the design that runs, is outlined in red, and the reason with
//! the accepted range goes to the status bar and the field's tooltip; nothing is
//! sent.

use super::{Action, ERROR_RED, UiState, ended};
use crate::case::Case;
use eframe::egui;
use std::cell::RefCell;

/// A number field: its label, where its value lives in a case, its range, drag speed
/// and unit.
pub(super) struct Field<T> {
    pub(super) label: &'static str,
    pub(super) value: fn(&mut Case) -> &mut T,
    pub(super) range: (f64, f64),
    pub(super) speed: f64,
    pub(super) suffix: &'static str,
}

/// Case parameters: flight, kinematics, resolution, wake.
pub fn parameters(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    super::unless_locked(ui, st, draw)
}

fn draw(ui: &mut egui::Ui, st: &mut UiState) -> Vec<Action> {
    let mut commit = false;
    egui::Grid::new("parameters").num_columns(2).show(ui, |ui| {
        let floats: [Field<f64>; 5] = [
            Field {
                label: "Reduced frequency k",
                value: |c| &mut c.flight.reduced_frequency,
                range: (0.01, 5.0),
                speed: 0.01,
                suffix: "",
            },
            Field {
                label: "Flapping amplitude",
                value: |c| &mut c.flapping.amplitude_deg,
                range: (0.0, 80.0),
                speed: 1.0,
                suffix: "°",
            },
            Field {
                label: "Root pitch",
                value: |c| &mut c.flight.root_pitch_deg,
                range: (-30.0, 30.0),
                speed: 0.2,
                suffix: "°",
            },
            Field {
                label: "Aspect ratio",
                value: |c| &mut c.wing.aspect_ratio,
                range: (0.5, 400.0),
                speed: 0.05,
                suffix: "",
            },
            Field { label: "Periods", value: |c| &mut c.time.periods, range: (0.25, 100.0), speed: 0.05, suffix: "" },
        ];
        let counts: [Field<usize>; 3] = [
            Field {
                label: "Chordwise panels",
                value: |c| &mut c.mesh.chordwise,
                range: (2.0, 40.0),
                speed: 1.0,
                suffix: "",
            },
            Field {
                label: "Spanwise panels (half)",
                value: |c| &mut c.mesh.spanwise,
                range: (1.0, 80.0),
                speed: 1.0,
                suffix: "",
            },
            Field {
                label: "Steps per period",
                value: |c| &mut c.time.steps_per_period,
                range: (4.0, 1000.0),
                speed: 1.0,
                suffix: "",
            },
        ];
        let [k, amp, pitch, ar, periods] = &floats;
        for f in [k, amp, pitch, ar] {
            commit |= row(ui, st, f);
        }
        for f in &counts {
            commit |= row(ui, st, f);
        }
        commit |= row(ui, st, periods);
        let c = &mut st.case;
        ui.label("Free wake");
        commit |= ui.checkbox(&mut c.wake.free, "roll up").changed();
        ui.end_row();
        // How the wake is drawn changes no result: the design last sent takes it too,
        // so the run goes on (and a save writes it).
        let l = ui.label("Wake drawn as");
        let before = c.view.wake;
        egui::ComboBox::from_id_salt("wake display")
            .selected_text(c.view.wake.name())
            .show_ui(ui, |ui| {
                for mode in crate::case::WakeDisplay::ALL {
                    ui.selectable_value(&mut c.view.wake, mode, mode.name());
                }
            })
            .response
            .labelled_by(l.id);
        if c.view.wake != before {
            st.committed.view.wake = c.view.wake;
        }
        ui.end_row();
    });
    if commit { st.commit().into_iter().collect() } else { Vec::new() }
}

/// One labelled number field, a row of a grid; whether an accepted edit ended (the
/// design is to be committed). A typed value outside the range, or text that is not
/// a number, is refused: the field goes back to the running design's value, is
/// outlined in red, and the reason goes to the status bar.
pub(super) fn row<T: egui::emath::Numeric>(ui: &mut egui::Ui, st: &mut UiState, f: &Field<T>) -> bool {
    let (lo, hi) = f.range;
    let l = ui.label(f.label);
    // What the user typed, as the field's parser saw it (egui clamps a typed value to
    // the range and ignores what does not parse; both are caught here).
    let typed: RefCell<Option<Result<f64, String>>> = RefCell::new(None);
    let parser = |s: &str| {
        let v = s.trim().trim_end_matches(f.suffix).trim().parse::<f64>().ok().filter(|v| v.is_finite());
        *typed.borrow_mut() = Some(v.ok_or_else(|| s.trim().to_string()));
        v
    };
    let value = (f.value)(&mut st.case);
    let drag = egui::DragValue::new(value)
        .range(lo..=hi)
        .speed(f.speed)
        .suffix(f.suffix)
        // A loaded value outside the range stays as it is until edited.
        .clamp_existing_to_range(false)
        // The typed text is judged when the edit ends, not at every keystroke.
        .update_while_editing(false)
        .custom_parser(parser);
    let mut r = ui.add(drag).labelled_by(l.id);
    r = match st.invalid.get(f.label) {
        Some(why) => r.on_hover_text(format!("{why}; not sent")),
        None => r.on_hover_text(format!("{} to {}{}", number(lo), number(hi), f.suffix)),
    };
    let invalid = st.invalid.contains_key(f.label);
    if invalid {
        ui.painter().rect_stroke(r.rect.expand(1.0), 2.0, egui::Stroke::new(1.5, ERROR_RED), egui::StrokeKind::Outside);
    }
    ui.end_row();
    if !ended(&r) {
        return false;
    }
    // With `update_while_editing(false)` egui parses in the frame the edit ends.
    let last_typed = typed.into_inner();
    let refused = match &last_typed {
        Some(Err(text)) => {
            Some(format!("\u{201c}{text}\u{201d} is not a finite number (accepted: {} to {})", number(lo), number(hi)))
        }
        Some(Ok(v)) if !(lo..=hi).contains(v) => {
            Some(format!("{} is outside the accepted {} to {}", number(*v), number(lo), number(hi)))
        }
        Some(Ok(v)) if T::INTEGRAL && v.fract() != 0.0 => {
            Some(format!("{} is not a whole number (accepted: {} to {})", number(*v), number(lo), number(hi)))
        }
        _ => None,
    };
    match refused {
        Some(why) => {
            // Back to the value of the design that runs (read from a copy: a field of a
            // schedule the running design lacks reads as a zero it must not gain).
            let running = *(f.value)(&mut st.committed.clone());
            *(f.value)(&mut st.case) = running;
            // In the status bar, where every message is (nothing here moves).
            st.error = Some(format!("{}: {why}; not sent", f.label));
            st.invalid.insert(f.label, why);
            false
        }
        // An edit's end is reported again the next frame: nothing was typed or
        // dragged then, and the field's reason stays.
        None if last_typed.is_none() && *(f.value)(&mut st.case) == *(f.value)(&mut st.committed.clone()) => false,
        None => {
            st.invalid.remove(f.label);
            true
        }
    }
}

/// A number as short as it reads (no trailing zeros).
fn number(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-3) { format!("{v:e}") } else { format!("{v}") }
}
