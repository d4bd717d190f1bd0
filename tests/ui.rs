#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The panels, driven by egui_kittest: what a user's gesture sends to the worker.

mod common;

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

/// One panel of `case` in a `width` x `height` harness, its actions collected.
fn panel_harness(
    width: f32,
    height: f32,
    case: Case,
    panel: fn(&mut egui::Ui, &mut UiState) -> Vec<Action>,
) -> Harness<'static, State> {
    Harness::builder().with_size(egui::Vec2::new(width, height)).build_ui_state(
        move |ui, s: &mut State| {
            let a = panel(ui, &mut s.ui);
            s.actions.extend(a);
        },
        State { ui: UiState::new(case, "case.toml"), actions: Vec::new() },
    )
}

fn morphing_harness(case: Case) -> Harness<'static, State> {
    panel_harness(420.0, 900.0, case, ui::morphing)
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
    let mut h = panel_harness(420.0, 500.0, spline_case(), ui::parameters);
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
            let a = ui::playback(ui, &mut s.ui, None, None);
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

fn optimization_harness() -> Harness<'static, State> {
    panel_harness(420.0, 300.0, spline_case(), ui::optimization)
}

#[test]
fn gradient_and_optimize_buttons_send_their_commands_once() {
    let mut h = optimization_harness();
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

/// The evaluations field follows the Case fields' rule: a count typed outside 1 to
/// 200, or one not whole, is refused with its reason and the count kept (a user's
/// 100000 became 200 and −5 became 1 without a word); a good one is taken.
#[test]
fn the_evaluation_count_is_refused_not_clamped() {
    let mut h = optimization_harness();
    h.run();
    let field = |h: &mut Harness<'static, State>, text: &str| {
        h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Optimize for").type_text(text);
        h.run();
        h.run();
        h.key_press(egui::Key::Enter);
        h.run();
    };
    let first = h.state().ui.optimize_evaluations;
    for (text, why) in [
        ("100000", "100000 is not a whole number from 1 to 200"),
        ("-5", "-5 is not a whole"),
        ("abc", "is not a number"),
    ] {
        h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Optimize for").click();
        h.run();
        field(&mut h, text);
        assert_eq!(h.state().ui.optimize_evaluations, first, "{text}: kept");
        let error = h.state().ui.error.clone().unwrap_or_default();
        assert!(error.starts_with("Optimize for: ") && error.contains(why), "{text}: {error}");
    }
    h.state_mut().ui.error = None;
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Optimize for").click();
    h.run();
    field(&mut h, "50");
    assert_eq!(h.state().ui.optimize_evaluations, 50);
    assert!(h.state().ui.error.is_none());
}

#[test]
fn choosing_how_the_wake_is_drawn_keeps_the_run_and_is_saved() {
    let mut h = parameters_harness(spline_case());
    h.run();
    h.get_by_label("Wake drawn as").click();
    h.run();
    h.get_by_label("filaments").click();
    h.run();
    assert_eq!(h.state().ui.case.view.wake, flapwing::case::WakeDisplay::Filaments);
    // No result changes: nothing is sent, and the design counts as unchanged.
    assert!(set_cases(&h.state().actions).is_empty(), "{:?}", h.state().actions);
    assert_eq!(h.state().ui.committed, h.state().ui.case);
    assert!(h.state().ui.case.to_toml_string().contains("wake = \"filaments\""));
}

fn parameters_harness(case: Case) -> Harness<'static, State> {
    parameters_harness_drawn(case, false)
}

/// The parameters panel; with `wgpu`, one that can render (it needs an adapter).
fn parameters_harness_drawn(case: Case, wgpu: bool) -> Harness<'static, State> {
    let state = State { ui: UiState::new(case, "case.toml"), actions: Vec::new() };
    let builder = Harness::builder().with_size(egui::Vec2::new(420.0, 600.0));
    let builder = if wgpu { builder.wgpu() } else { builder };
    builder.build_ui_state(
        |ui, s: &mut State| {
            let a = ui::parameters(ui, &mut s.ui);
            s.actions.extend(a);
        },
        state,
    )
}

/// Type `text` into the `n`-th number field (from 1) as a user does: Tab to it (it
/// turns into a text field, its text selected), type, press Enter.
fn type_into(h: &mut Harness<'static, State>, n: usize, text: &str) {
    for _ in 0..n {
        h.key_press(egui::Key::Tab);
        h.run();
    }
    h.get_all_by_role(egui::accesskit::Role::SpinButton).nth(n - 1).expect("the field").type_text(text);
    h.run();
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
}

/// Pixels of the error red within a few pixels of `rect`.
fn red_around(img: &image::RgbaImage, rect: egui::Rect, ppp: f32) -> usize {
    let r = rect.expand(3.0);
    let (x0, y0) = ((r.min.x * ppp).max(0.0) as u32, (r.min.y * ppp).max(0.0) as u32);
    let (x1, y1) = (((r.max.x * ppp) as u32).min(img.width()), ((r.max.y * ppp) as u32).min(img.height()));
    let mut n = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = img.get_pixel(x, y).0;
            if p[0] > 170 && p[1] < 110 && p[2] < 110 {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn an_out_of_range_or_unreadable_edit_is_red_with_its_reason_and_not_sent() {
    let drawn = common::has_adapter("an_out_of_range_or_unreadable_edit_is_red (its red outline)");
    let mut h = parameters_harness_drawn(spline_case(), drawn);
    h.run();
    let k = "Reduced frequency k";
    type_into(&mut h, 1, "1e9");
    // Not clamped and sent: the field is back at the running design's value, red.
    assert!(set_cases(&h.state().actions).is_empty(), "{:?}", h.state().actions);
    assert_eq!(h.state().ui.case.flight.reduced_frequency, 0.75);
    let why = h.state().ui.invalid.get(k).cloned().unwrap_or_default();
    assert!(why.contains("1e9 is outside the accepted 0.01 to 5"), "{why}");
    // The reason goes to the status bar (where every message is).
    let error = h.state().ui.error.clone().unwrap_or_default();
    assert_eq!(error, "Reduced frequency k: 1e9 is outside the accepted 0.01 to 5; not sent");
    if drawn {
        let img = h.render().expect("render");
        let field = h.get_by_role_and_label(egui::accesskit::Role::SpinButton, k).rect();
        assert!(red_around(&img, field, h.ctx.pixels_per_point()) > 20, "no red outline");
        let other = h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Root pitch").rect();
        assert_eq!(red_around(&img, other, h.ctx.pixels_per_point()), 0, "only the refused field is red");
    }
    // Text that is not a number: refused the same way, with its own reason.
    type_into(&mut h, 8, "abc");
    let why = h.state().ui.invalid.get("Periods").cloned().unwrap_or_default();
    assert!(why.contains("\u{201c}abc\u{201d} is not a finite number (accepted: 0.25 to 100)"), "{why}");
    assert!(set_cases(&h.state().actions).is_empty());
    // A count takes whole numbers only: 2.5 chordwise panels is refused, not cut to 2.
    type_into(&mut h, 5, "2.5");
    let why = h.state().ui.invalid.get("Chordwise panels").cloned().unwrap_or_default();
    assert!(why.contains("2.5 is not a whole number (accepted: 2 to 40)"), "{why}");
    assert_eq!(h.state().ui.case.mesh.chordwise, 6);
    assert!(set_cases(&h.state().actions).is_empty());
    // A good value is sent once, and the refusals (of the design replaced) go.
    type_into(&mut h, 1, "0.5");
    assert!(h.state().ui.invalid.is_empty(), "{:?}", h.state().ui.invalid);
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1);
    assert_eq!(sent[0].flight.reduced_frequency, 0.5);
}

fn status_harness(st: UiState) -> Harness<'static, State> {
    Harness::builder().with_size(egui::Vec2::new(900.0, 30.0)).build_ui_state(
        |ui, s: &mut State| {
            let a = ui::status_bar(ui, &mut s.ui, None);
            s.actions.extend(a);
        },
        State { ui: st, actions: Vec::new() },
    )
}

#[test]
fn the_status_bar_shows_the_message_the_error_and_a_large_design_to_confirm() {
    let mut st = UiState::new(spline_case(), "case.toml");
    st.status = "saved case.toml".into();
    let mut h = status_harness(st);
    h.run();
    h.get_by_label("saved case.toml");
    // An error takes the bar, in red, until dismissed; then the message is back.
    h.state_mut().ui.error = Some("case.toml: cannot write: denied".into());
    h.run();
    h.get_by_label("Error: case.toml: cannot write: denied");
    h.get_by_label("dismiss").click();
    h.run();
    assert_eq!(h.state().ui.error, None);
    h.get_by_label("saved case.toml");
    // A large design waits for "Run it" (then it is sent) or goes back.
    let mut big = h.state().ui.case.clone();
    big.mesh.spanwise = 70;
    h.state_mut().ui.large = Some((big.clone(), "about 9 s".into()));
    h.run();
    h.get_by_label_contains("This design is large: about 9 s");
    h.get_by_label("Run it").click();
    h.run();
    assert_eq!(set_cases(&h.state().actions), [&big]);
    assert_eq!(h.state().ui.committed, big);
    assert!(h.state().ui.large.is_none());
    // A running optimization: its progress, and why the design's panels are locked.
    h.state_mut().ui.optimizing = Some(ui::Progress::starting(20, false));
    h.run();
    h.get_by_label(&format!("optimizing: evaluating the start...; {}", ui::LOCKED));
    // A save while it runs is said over the progress for a few seconds (a user's
    // Ctrl+S wrote the file without a word), then the progress is back.
    h.state_mut().ui.status = "saved case.toml".into();
    h.state_mut().ui.saved_at = Some(std::time::Instant::now());
    h.run();
    h.get_by_label("saved case.toml");
    h.state_mut().ui.saved_at = std::time::Instant::now().checked_sub(std::time::Duration::from_secs(5));
    h.run();
    h.get_by_label(&format!("optimizing: evaluating the start...; {}", ui::LOCKED));
    // A gradient being computed says so (an edit made meanwhile waits behind it).
    h.state_mut().ui.optimizing = None;
    h.state_mut().ui.gradient_pending = true;
    h.run();
    h.get_by_label_contains("computing the gradient");
}

#[test]
fn a_design_change_clears_the_stale_messages() {
    let mut h = parameters_harness(spline_case());
    h.state_mut().ui.status = "optimized: efficiency 0.4686 ...; now running it".into();
    h.state_mut().ui.optimized = Some("optimized: efficiency 0.4686".into());
    h.run();
    type_into(&mut h, 2, "40");
    assert_eq!(set_cases(&h.state().actions).len(), 1);
    assert_eq!(h.state().ui.status, "");
    assert_eq!(h.state().ui.optimized, None);
}

/// A refused field's red outline and reason go once a later edit is accepted, also
/// when that edit waits as a large design for "Run it" (a user's stayed red).
#[test]
fn a_refusal_goes_when_a_later_edit_waits_as_a_large_design() {
    let mut h = parameters_harness(spline_case());
    h.run();
    type_into(&mut h, 1, "1e9");
    assert!(h.state().ui.invalid.contains_key("Reduced frequency k"));
    // 400 steps a period over 1.25 periods: past the 5 s a design runs without asking.
    type_into(&mut h, 7, "400");
    assert!(h.state().ui.large.is_some(), "the design waits for Run it");
    assert!(h.state().ui.invalid.is_empty(), "{:?}", h.state().ui.invalid);
}

#[test]
fn one_step_asks_for_one_accepted_iteration() {
    let mut h = optimization_harness();
    h.run();
    h.get_by_label("One step").click();
    h.run();
    assert_eq!(h.state().actions, [Action::Worker(Command::OptimizeStep)]);
    assert!(h.state().ui.optimizing.as_ref().is_some_and(|p| p.one_step));
    // Its report: evaluation, best feasible efficiency, each constraint's margin.
    h.state_mut().ui.optimizing = Some(ui::Progress {
        evaluation: 2,
        of: 20,
        one_step: true,
        efficiency: 0.31,
        violation: 0.0,
        best_feasible: Some(0.30),
        constraints: vec![("lift".into(), 0.0), ("thrust".into(), 0.4), ("deflection KS".into(), -0.2)],
    });
    h.run();
    h.get_by_label("one step: evaluation 2 of at most 20, efficiency 0.3100");
    h.get_by_label("best feasible efficiency so far 0.3000");
    assert_eq!(h.get_all_by_label("+0.00e0 active").count(), 1, "lift, on its bound");
    let violated = h.get_by_label("-2.00e-1 violated").rect();
    // Within the window's side panel (360 points, its margins inside): a user saw
    // "violated" cut at the panel's edge when it had a column of its own.
    assert!(violated.right() < 340.0, "{violated:?}");
}

#[test]
fn efficiency_is_a_dash_with_its_reason_where_it_means_nothing() {
    assert_eq!(ui::efficiency_text(0.5, 2.0, 0.25), "0.2500");
    // The k = −5 run: negative thrust and power gave "efficiency 11.4".
    assert_eq!(ui::efficiency_text(-1.2, -0.1, 11.4), "— (no thrust: CT ≤ 0)");
    assert_eq!(ui::efficiency_text(0.3, -0.1, -3.0), "— (no power in: CP ≤ 0)");
    assert_eq!(ui::efficiency_text(f64::NAN, 1.0, f64::NAN), "— (no thrust: CT ≤ 0)");
}

/// dη bars: one labelled scale per unit, beside the knots, and dη in each knot's
/// tooltip.
#[test]
fn gradient_bars_carry_their_scale_and_the_tooltip_its_slope() {
    let mut case = spline_case();
    case.mesh.chordwise = 3;
    case.mesh.spanwise = 4;
    case.time.steps_per_period = 16;
    let p = case.resolve().expect("resolves");
    let g = flapwing::core::sensitivity::direct_gradients(&p, 7).expect("gradient");
    let largest = g.efficiency.gradient.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let mut h = morphing_harness(case);
    h.state_mut().ui.gradient = Some((1, g.clone()));
    h.run();
    h.get_by_label(&format!("bars: dη per deg, full height {largest:.2e}"));
    h.get_by_label("twist1 knot 2").hover();
    h.run();
    let slope = format!("dη/d(knot) {:+.3e} per deg", g.efficiency.gradient[2]);
    assert!(h.query_by_label_contains(&slope).is_some(), "no tooltip with {slope}");
    // The scale's label leaves a knot at its bound in the middle uncovered (a user
    // found one under it): at the top, or at the bottom when a knot is at the top.
    let bound = h.state().ui.case.optimize.twist1_bound_deg;
    let label = format!("bars: dη per deg, full height {largest:.2e}");
    for (value, at_top) in [(bound, false), (-bound, true)] {
        for k in [3, 4] {
            h.state_mut().ui.case.morphing.twist1.knots_deg.as_mut().expect("knots")[k] = value;
        }
        h.run();
        let (text, spline) = (h.get_by_label(&label).rect(), h.get_by_label("twist1 knot 0").rect());
        for k in [3, 4] {
            let knot = h.get_by_label(&format!("twist1 knot {k}")).rect();
            assert!(!text.intersects(knot), "knot {k} at {value} under the label: {knot:?} {text:?}");
        }
        assert_eq!(text.center().y < spline.center().y, at_top, "the label at the top: {at_top}; {text:?}");
    }
}

/// While an optimization runs the design is locked: its result becomes the design
/// when it ends, so an edit made meanwhile was dropped from the panels while the
/// solver ran it in place of the result (a user's report). Now a typed value, a
/// knot's drag and Load send nothing, the panels say why, and the design is as it
/// was; once the optimization has ended, the same edit is sent.
#[test]
fn the_design_is_locked_while_an_optimization_runs() {
    let mut st = UiState::new(spline_case(), "case.toml");
    st.optimizing = Some(ui::Progress::starting(20, false));
    let state = State { ui: st, actions: Vec::new() };
    let mut h = Harness::builder().with_size(egui::Vec2::new(420.0, 1400.0)).build_ui_state(
        |ui, s: &mut State| {
            let mut a = ui::parameters(ui, &mut s.ui);
            a.extend(ui::morphing(ui, &mut s.ui));
            a.extend(ui::files(ui, &mut s.ui));
            s.actions.extend(a);
        },
        state,
    );
    h.run();
    let before = h.state().ui.case.clone();
    let load_at = h.get_by_label("Load").rect();
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("a number field");
    field.set_value_accesskit(0.5);
    h.run();
    let knot = h.get_by_label("twist1 knot 2").rect().center();
    h.drag_at(knot);
    h.run();
    for i in 1..=10 {
        h.hover_at(knot + egui::vec2(0.0, 3.0 * i as f32));
        h.run();
    }
    h.drop_at(knot + egui::vec2(0.0, 30.0));
    h.run();
    h.get_by_label("Load").click();
    h.run();
    assert!(h.state().actions.is_empty(), "sent while locked: {:?}", h.state().actions);
    assert_eq!(h.state().ui.case, before, "the design did not change");
    assert_eq!(h.state().ui.committed, before, "nor the design last sent");
    // The optimization ended: the panels take the edit again, and nothing moved as
    // the lock went (a user's click landed on a line the lock had added).
    h.state_mut().ui.optimizing = None;
    h.run();
    assert_eq!(h.get_by_label("Load").rect(), load_at, "the panels keep their layout");
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("a number field");
    field.set_value_accesskit(0.5);
    h.run();
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1, "{:?}", h.state().actions);
    assert_eq!(sent[0].flight.reduced_frequency, 0.5);
}

/// A sinusoid's fields follow the Case fields' rule (a user found them clamping in
/// silence): an amplitude past its mode's Table 1 bound (twist2: ±20°) or text that
/// is not a number is refused with its reason and not sent, the field back at the
/// running design's value; a good value is sent once.
#[test]
fn a_sinusoids_fields_refuse_what_is_out_of_range_or_not_a_number() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/cases/paper-k0.75.toml");
    let mut case = Case::load(std::path::Path::new(path), &[]).expect("case");
    case.morphing.twist2.amplitude_deg = Some(10.0);
    case.morphing.twist2.phase_deg = Some(90.0);
    let mut h = morphing_harness(case);
    h.run();
    // Tab order: twist1's kind, twist2's kind, its amplitude, its phase.
    let type_at = |h: &mut Harness<'static, State>, tabs: usize, label: &str, text: &str| {
        for _ in 0..tabs {
            h.key_press(egui::Key::Tab);
            h.run();
        }
        h.get_by_role_and_label(egui::accesskit::Role::SpinButton, label).type_text(text);
        h.run();
        h.run();
        h.key_press(egui::Key::Enter);
        h.run();
    };
    type_at(&mut h, 3, "twist2 amplitude", "30");
    assert!(set_cases(&h.state().actions).is_empty(), "{:?}", h.state().actions);
    assert_eq!(h.state().ui.case.morphing.twist2.amplitude_deg, Some(10.0), "not clamped to 20");
    let error = h.state().ui.error.clone().unwrap_or_default();
    assert_eq!(error, "twist2 amplitude: 30 is outside the accepted -20 to 20; not sent");
    type_at(&mut h, 4, "twist2 phase", "abc");
    let why = h.state().ui.invalid.get("twist2 phase").cloned().unwrap_or_default();
    assert!(why.contains("\u{201c}abc\u{201d} is not a finite number (accepted: -360 to 360)"), "{why}");
    assert!(set_cases(&h.state().actions).is_empty());
    type_at(&mut h, 3, "twist2 amplitude", "15");
    let sent = set_cases(&h.state().actions);
    assert_eq!(sent.len(), 1, "{:?}", h.state().actions);
    assert_eq!(sent[0].morphing.twist2.amplitude_deg, Some(15.0));
}

/// The title is edited in the Files panel (a saved design kept its shipped case's
/// "k = 0.75" title after k changed): it goes into the design, and so into the file
/// Save writes, without running anything again; emptied, the design has none; while
/// an optimization runs it is locked with the design.
#[test]
fn the_title_is_edited_without_running_anything() {
    let mut h = panel_harness(420.0, 300.0, spline_case(), ui::files);
    h.run();
    let shipped = h.state().ui.case.title.clone().expect("the shipped case's title");
    assert!(shipped.contains("k = 0.75"), "{shipped}");
    h.get_by_label("Title").focus();
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run();
    h.get_by_label("Title").type_text("k = 0.5, twist spline");
    h.run();
    let st = &h.state().ui;
    assert_eq!(st.case.title.as_deref(), Some("k = 0.5, twist spline"));
    assert_eq!(st.committed, st.case, "the title needs no new run");
    assert!(h.state().actions.is_empty(), "{:?}", h.state().actions);
    let saved = Case::from_toml_str(&st.case.to_toml_string(), "saved", &[]).expect("saved text");
    assert_eq!(saved.title.as_deref(), Some("k = 0.5, twist spline"));
    // Emptied: no title.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run();
    h.key_press(egui::Key::Backspace);
    h.run();
    assert_eq!(h.state().ui.case.title, None);
    // Locked while an optimization runs.
    h.state_mut().ui.optimizing = Some(ui::Progress::starting(20, false));
    h.run();
    h.get_by_label("Title").type_text("during");
    h.run();
    assert_eq!(h.state().ui.case.title, None, "typed into a locked title");
}
