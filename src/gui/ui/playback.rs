//! The playback row (run, pause, step, restart, scrub, loop) and the keyboard shortcuts.

use super::{Action, UiState};
use crate::gui::worker::{Command, RunState, Snapshot};
use eframe::egui;
use std::path::PathBuf;

/// Whether the run is over (done or failed): Step and Space then play the stored
/// steps instead of the computation.
fn over(snap: Option<&Snapshot>) -> bool {
    snap.is_some_and(|s| matches!(s.state, RunState::Done | RunState::Failed))
}

/// Step: the next computed step while the run goes on; once it is over, the next
/// stored step (`by` = 1, or −1 for ←), which ends the loop's replay.
fn step(st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>, by: isize) -> Option<Action> {
    if !over(snap) {
        return (by > 0).then_some(Action::Worker(Command::Step));
    }
    let last = snap.map_or(0, |s| s.step());
    let at = shown.unwrap_or(last) as isize + by;
    st.view = Some(at.rem_euclid(last as isize + 1) as usize);
    st.loop_cycle = false;
    None
}

/// Space: pause or run the computation; once it is over, pause or resume the replay
/// of the last cycle (paused on the step shown).
fn play_pause(st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>) -> Option<Action> {
    if over(snap) {
        if st.loop_cycle && st.view.is_none() {
            st.view = shown;
            st.loop_cycle = false;
        } else {
            st.view = None;
            st.loop_cycle = true;
        }
        return None;
    }
    let running = snap.is_some_and(|s| s.state == RunState::Running);
    Some(Action::Worker(if running { Command::Pause } else { Command::Run }))
}

/// The playback row: run/pause, step, restart, scrub, loop; `shown` is the step the
/// 3D view shows (the loop's, while it replays).
pub fn playback(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal(|ui| {
        let running = snap.is_some_and(|s| s.state == RunState::Running);
        let replaying = over(snap) && st.loop_cycle && st.view.is_none();
        let label = if running || replaying { "Pause" } else { "Run" };
        if ui.button(label).on_hover_text("Space: the computation, or the replay once it is done").clicked() {
            out.extend(play_pause(st, snap, shown));
        }
        if ui
            .button("Step")
            .on_hover_text("→ / S: one step (computed, or the next stored one once done); ←: back")
            .clicked()
        {
            out.extend(step(st, snap, shown, 1));
        }
        if ui.button("Restart").on_hover_text("R: run the design from step 0").clicked() {
            st.view = None;
            out.push(Action::Worker(Command::Reset));
        }
        ui.checkbox(&mut st.loop_cycle, "Loop last cycle").on_hover_text("L");
    });
    let last = snap.map_or(0, |s| s.step());
    let mut shown = shown.unwrap_or(last).min(last);
    ui.horizontal(|ui| {
        // A fixed width, so the slider does not move as the number grows.
        let l = ui.add_sized([110.0, 18.0], egui::Label::new(format!("Shown step {shown}")));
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

/// Keyboard shortcuts (ignored while a text field has focus); `shown` as for
/// [`playback`].
pub fn shortcuts(ctx: &egui::Context, st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>) -> Vec<Action> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    ctx.input_mut(|i| {
        use egui::{Key, KeyboardShortcut, Modifiers};
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S)) {
            out.push(Action::Save(PathBuf::from(&st.case_path)));
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::O)) {
            if st.design_locked() {
                st.error = Some(format!("Load: {}", super::LOCKED));
            } else {
                out.push(Action::Load(PathBuf::from(&st.case_path)));
            }
        }
        if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::E)) {
            out.push(Action::Export(PathBuf::from(&st.export_dir)));
        }
        if i.consume_key(Modifiers::NONE, Key::Space) {
            out.extend(play_pause(st, snap, shown));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowRight) || i.consume_key(Modifiers::NONE, Key::S) {
            out.extend(step(st, snap, shown, 1));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowLeft) {
            out.extend(step(st, snap, shown, -1));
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
            st.optimizing = Some(super::Progress::starting(st.optimize_evaluations, false));
            out.push(Action::Worker(Command::Optimize(st.optimize_evaluations)));
        }
    });
    out
}
