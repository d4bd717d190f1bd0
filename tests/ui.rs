#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The panels, driven by egui_kittest: what a user's gesture sends to the worker.

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use flapwing::case::Case;
use flapwing::gui::ui::{self, Action, UiState};
use flapwing::gui::worker::Command;

fn spline_case() -> Case {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/cases/paper-k0.75.toml");
    let mut case = Case::load(std::path::Path::new(path), &[]).expect("case");
    case.morphing.twist1.knots_deg = Some(vec![0.0, 10.0, 20.0, 10.0, 0.0, -10.0, -20.0]);
    case
}

struct State {
    ui: UiState,
    actions: Vec<Action>,
}

fn morphing_harness(case: Case) -> Harness<'static, State> {
    let state = State { ui: UiState::new(case, "case.toml"), actions: Vec::new() };
    Harness::builder().with_size(egui::Vec2::new(420.0, 900.0)).build_ui_state(
        |ui, s: &mut State| {
            let a = ui::morphing(ui, &mut s.ui);
            s.actions.extend(a);
        },
        state,
    )
}

fn set_cases(actions: &[Action]) -> Vec<&Case> {
    actions
        .iter()
        .filter_map(|a| match a {
            Action::Worker(Command::SetCase(c)) => Some(c.as_ref()),
            _ => None,
        })
        .collect()
}

#[test]
fn dragging_a_knot_sends_exactly_one_design_on_release() {
    let mut h = morphing_harness(spline_case());
    h.run();
    let knot = h.get_by_label("twist1 knot 2").rect().center();
    h.drag_at(knot);
    h.run();
    // Thirty pointer moves downwards, as a real drag delivers them.
    for i in 1..=30 {
        h.hover_at(knot + egui::vec2(0.0, i as f32));
        h.run();
    }
    assert!(set_cases(&h.state().actions).is_empty(), "nothing is sent while dragging");
    let dragged = h.state().ui.case.morphing.twist1.knots_deg.clone().expect("knots");
    assert!(dragged[2] < 20.0 - 5.0, "the knot follows the pointer down: {}", dragged[2]);
    h.drop_at(knot + egui::vec2(0.0, 30.0));
    h.run();
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1, "one design per drag");
    let knots = sent[0].morphing.twist1.knots_deg.as_ref().expect("knots");
    assert_eq!(knots[2], dragged[2]);
    assert_eq!(knots[0], 0.0, "other knots untouched");
}

#[test]
fn a_knot_cannot_leave_its_bounds() {
    let mut h = morphing_harness(spline_case());
    h.run();
    let knot = h.get_by_label("twist1 knot 1").rect().center();
    h.drag_at(knot);
    h.run();
    for i in 1..=20 {
        h.hover_at(knot - egui::vec2(0.0, 20.0 * i as f32));
        h.run();
    }
    h.drop_at(knot - egui::vec2(0.0, 400.0));
    h.run();
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1);
    assert_eq!(sent[0].morphing.twist1.knots_deg.as_ref().expect("knots")[1], 45.0, "Table 1: ±45°");
}

#[test]
fn switching_a_mode_to_a_spline_sends_one_design_with_seven_knots() {
    let mut h = morphing_harness(spline_case());
    h.run();
    // The second ComboBox belongs to twist2 (None by default).
    let combos: Vec<_> = h.query_all_by_role(egui::accesskit::Role::ComboBox).collect();
    assert_eq!(combos.len(), 4);
    combos[1].click();
    h.run();
    h.get_by_label("Spline").click();
    h.run();
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1);
    assert_eq!(sent[0].morphing.twist2.knots_deg.as_ref().map(Vec::len), Some(ui::DEFAULT_KNOTS));
}

#[test]
fn a_parameter_edit_sends_a_new_design_once() {
    let case = spline_case();
    let state = State { ui: UiState::new(case, "case.toml"), actions: Vec::new() };
    let mut h = Harness::builder().with_size(egui::Vec2::new(420.0, 500.0)).build_ui_state(
        |ui, s: &mut State| {
            let a = ui::parameters(ui, &mut s.ui);
            s.actions.extend(a);
        },
        state,
    );
    h.run();
    // The first number field is the reduced frequency.
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("a number field");
    field.set_value_accesskit(0.5);
    h.run();
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1, "{:?}", h.state().actions);
    assert_eq!(sent[0].flight.reduced_frequency, 0.5);
}

#[test]
fn an_invalid_edit_is_shown_and_not_sent() {
    let mut st = UiState::new(spline_case(), "case.toml");
    st.case.mesh.chordwise = 0;
    let mut h = Harness::builder().build_ui_state(
        |ui, s: &mut State| {
            let a = ui::parameters(ui, &mut s.ui);
            s.actions.extend(a);
        },
        State { ui: st, actions: Vec::new() },
    );
    h.run();
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("field");
    field.set_value_accesskit(0.6);
    h.run();
    assert!(set_cases(&h.state().actions).is_empty());
    assert!(h.state().ui.error.as_deref().is_some_and(|e| e.contains("mesh.chordwise")), "{:?}", h.state().ui.error);
}

#[test]
fn play_pause_and_step_buttons_send_their_commands() {
    let mut h = Harness::builder().build_ui_state(
        |ui, s: &mut State| {
            let a = ui::playback(ui, &mut s.ui, None);
            s.actions.extend(a);
        },
        State { ui: UiState::new(spline_case(), "c.toml"), actions: Vec::new() },
    );
    h.run();
    h.get_by_label("Run").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    h.get_by_label("Restart").click();
    h.run();
    let cmds: Vec<&Command> =
        h.state().actions.iter().filter_map(|a| if let Action::Worker(c) = a { Some(c) } else { None }).collect();
    assert_eq!(cmds, [&Command::Run, &Command::Step, &Command::Reset]);
}

#[test]
fn gradient_and_optimize_buttons_send_their_commands_once() {
    let mut h = Harness::builder().with_size(egui::Vec2::new(420.0, 300.0)).build_ui_state(
        |ui, s: &mut State| {
            let a = ui::optimization(ui, &mut s.ui);
            s.actions.extend(a);
        },
        State { ui: UiState::new(spline_case(), "c.toml"), actions: Vec::new() },
    );
    h.run();
    h.get_by_label("Gradient").click();
    h.run();
    // While the gradient is pending, the buttons are disabled: a second click sends nothing.
    h.get_by_label("Gradient").click();
    h.run();
    assert_eq!(h.state().actions, [Action::Worker(Command::Gradient)]);
    h.state_mut().ui.gradient_pending = false;
    h.run();
    h.get_by_label("Optimize").click();
    h.run();
    assert_eq!(h.state().actions.last(), Some(&Action::Worker(Command::Optimize(20))));
    h.get_by_label("Stop").click();
    h.run();
    assert_eq!(h.state().actions.last(), Some(&Action::StopOptimizing));
}
