//! The playback row (run, pause, step, restart, scrub, loop) and the keyboard shortcuts.

use super::{Action, UiState};
use crate::gui::worker::{Command, RunState, Snapshot};
use eframe::egui;
use std::path::PathBuf;

/// The playback row: run/pause, step, restart, scrub, loop.
pub fn playback(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal(|ui| {
        let running = snap.is_some_and(|s| s.state == RunState::Running);
        if ui.button(if running { "Pause" } else { "Run" }).on_hover_text("Space").clicked() {
            out.push(Action::Worker(if running { Command::Pause } else { Command::Run }));
        }
        if ui.button("Step").on_hover_text("→ / S: compute one step").clicked() {
            out.push(Action::Worker(Command::Step));
        }
        if ui.button("Restart").on_hover_text("R: run the design from step 0").clicked() {
            st.view = None;
            out.push(Action::Worker(Command::Reset));
        }
        ui.checkbox(&mut st.loop_cycle, "Loop last cycle").on_hover_text("L");
    });
    let last = snap.map_or(0, |s| s.step());
    let mut shown = st.view.unwrap_or(last).min(last);
    ui.horizontal(|ui| {
        let l = ui.label(format!("Shown step {shown}"));
        let r = ui.add(
            egui::Slider::new(&mut shown, 0..=last.max(1)).show_value(false).clamping(egui::SliderClamping::Always),
        );
        let r = r.labelled_by(l.id);
        if r.changed() {
            st.view = Some(shown.min(last));
            st.loop_cycle = false;
        }
        if ui.button("Newest").clicked() {
            st.view = None;
        }
    });
    if let Some(s) = snap {
        let state = match s.state {
            RunState::Running => "computing",
            RunState::Paused => "paused",
            RunState::Done => "done",
            RunState::Failed => "failed",
        };
        ui.label(format!(
            "step {}/{} · {state} · {:.0} ms/step · {} wake panels",
            s.step(),
            s.total_steps,
            1e3 * s.last_step_seconds,
            s.frames.last().map_or(0, |f| f.wake_panels())
        ));
    }
    out
}

/// Keyboard shortcuts (ignored while a text field has focus).
pub fn shortcuts(ctx: &egui::Context, st: &mut UiState, snap: Option<&Snapshot>) -> Vec<Action> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    let running = snap.is_some_and(|s| s.state == RunState::Running);
    ctx.input_mut(|i| {
        use egui::{Key, KeyboardShortcut, Modifiers};
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S)) {
            out.push(Action::Save(PathBuf::from(&st.case_path)));
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::O)) {
            out.push(Action::Load(PathBuf::from(&st.case_path)));
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::E)) {
            out.push(Action::Export(PathBuf::from(&st.export_dir)));
        }
        if i.consume_key(Modifiers::NONE, Key::Space) {
            out.push(Action::Worker(if running { Command::Pause } else { Command::Run }));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowRight) || i.consume_key(Modifiers::NONE, Key::S) {
            out.push(Action::Worker(Command::Step));
        }
        if i.consume_key(Modifiers::NONE, Key::R) {
            st.view = None;
            out.push(Action::Worker(Command::Reset));
        }
        if i.consume_key(Modifiers::NONE, Key::L) {
            st.loop_cycle = !st.loop_cycle;
        }
        if i.consume_key(Modifiers::NONE, Key::C) {
            out.push(Action::ResetCamera);
        }
        let idle = st.optimizing.is_none() && !st.gradient_pending;
        if i.consume_key(Modifiers::NONE, Key::G) && idle {
            st.gradient_pending = true;
            out.push(Action::Worker(Command::Gradient));
        }
        if i.consume_key(Modifiers::NONE, Key::O) && idle {
            st.optimizing = Some((0, st.optimize_evaluations, f64::NAN, f64::NAN));
            out.push(Action::Worker(Command::Optimize(st.optimize_evaluations)));
        }
    });
    out
}
