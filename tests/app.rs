#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The whole window (panels, worker, 3D view) driven headless by egui_kittest on a
//! software wgpu adapter. Where none can be had the tests say on stderr that they were
//! skipped and pass, unless `FLAPWING_REQUIRE_ADAPTER=1` (as `.ci/run` sets).

mod common;

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use flapwing::case::Case;
use flapwing::gui::app::{App, Options};
use flapwing::gui::worker::RunState;
use std::time::{Duration, Instant};

fn coarse() -> Case {
    let text = "[wing]\naspect_ratio = 6.0\n[mesh]\nchordwise = 2\nspanwise = 4\n[flight]\nreduced_frequency = 0.75\n\
                root_pitch_deg = 5.0\n[flapping]\namplitude_deg = 15.0\n[time]\nsteps_per_period = 12\nperiods = 1.5\n";
    Case::from_toml_str(text, "coarse", &[]).expect("case")
}

fn harness() -> Harness<'static, App> {
    Harness::builder()
        // The window's default size.
        .with_size(egui::Vec2::new(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| App::new(cc, coarse(), "coarse.toml", Options::default()).expect("app"))
}

/// Step the UI until `pred` holds (the worker runs on its own thread).
fn until(h: &mut Harness<'static, App>, what: &str, pred: impl Fn(&App) -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !pred(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for: {what}; at {:?}",
            h.state().snapshot().map(|s| (s.generation, s.designs_received, s.state, s.step(), s.error.clone()))
        );
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn state(app: &App) -> Option<RunState> {
    app.snapshot().map(|s| s.state)
}

#[test]
fn the_window_runs_the_case_and_shows_the_means() {
    if !common::has_adapter("the_window_runs_the_case_and_shows_the_means") {
        return;
    }
    let mut h = harness();
    until(&mut h, "the run to finish", |a| state(a) == Some(RunState::Done));
    h.step();
    h.step();
    assert!(h.query_by_label_contains("cycle means: CL").is_some(), "the means are shown");
    let snap = h.state().snapshot().expect("snapshot");
    assert_eq!(snap.designs_received, 1, "opening the window sends no design of its own");
    let img = h.render().expect("render");
    assert_eq!(img.dimensions(), (1280, 800));
    // Loading a case (as Load does) drops a large design still waiting for "Run it":
    // it belonged to the design replaced.
    h.state_mut().ui_state_mut().large = Some((coarse(), "about 52 s".into()));
    h.state_mut().set_case(coarse());
    assert!(h.state().ui_state().large.is_none());
}

#[test]
fn pause_reaches_the_worker_and_run_resumes() {
    if !common::has_adapter("pause_reaches_the_worker_and_run_resumes") {
        return;
    }
    let mut h = harness();
    let mut case = coarse();
    case.time.periods = 30.0; // long enough to pause mid-run
    h.state_mut().set_case(case);
    until(&mut h, "the long run to start", |a| a.snapshot().is_some_and(|s| s.generation == 2 && s.step() > 2));
    h.get_by_label("Pause").click();
    until(&mut h, "the worker to pause", |a| state(a) == Some(RunState::Paused));
    let at = h.state().snapshot().expect("snap").step();
    h.get_by_label("Run").click();
    until(&mut h, "the worker to resume", |a| a.snapshot().is_some_and(|s| s.step() > at));
}

#[test]
fn a_parameter_edit_in_the_window_starts_a_new_run() {
    if !common::has_adapter("a_parameter_edit_in_the_window_starts_a_new_run") {
        return;
    }
    let mut h = harness();
    until(&mut h, "the first run", |a| state(a) == Some(RunState::Done));
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("reduced frequency field");
    field.set_value_accesskit(0.4);
    until(&mut h, "a new run of the edited design", |a| {
        a.snapshot().is_some_and(|s| s.generation == 2 && s.designs_received == 2)
    });
    assert_eq!(h.state().ui_state().case.flight.reduced_frequency, 0.4);
}

#[test]
fn a_solver_failure_is_shown_and_the_window_and_design_live_on() {
    if !common::has_adapter("a_solver_failure_is_shown_and_the_window_and_design_live_on") {
        return;
    }
    let mut h = harness();
    until(&mut h, "the first run", |a| state(a) == Some(RunState::Done));
    let mut bad = coarse();
    bad.flight.speed_m_s = 1e200; // valid input, non-finite loads at step 1
    h.state_mut().set_case(bad.clone());
    until(&mut h, "the failure", |a| state(a) == Some(RunState::Failed));
    for _ in 0..3 {
        h.step();
    }
    let error = h.state().ui_state().error.clone().expect("an error is shown");
    assert!(error.contains("non-finite"), "{error}");
    assert!(h.query_by_label_contains("non-finite").is_some(), "the message is on screen");
    assert_eq!(h.state().ui_state().case, bad, "the design is kept for the user to fix");
    // The window still works: a good design runs.
    h.state_mut().set_case(coarse());
    until(&mut h, "a good run after the failure", |a| state(a) == Some(RunState::Done));
}

/// The export writes the last cycle's frames into a folder that appears whole; a second
/// export to the same folder keeps the first and goes to the next free `frames-NNN`.
#[test]
fn the_export_is_a_whole_folder_and_never_overwrites_one() {
    if !common::has_adapter("the_export_is_a_whole_folder_and_never_overwrites_one") {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let frames = dir.path().join("frames");
    let mut h = harness();
    until(&mut h, "the run to finish", |a| state(a) == Some(RunState::Done));
    h.state_mut().ui_state_mut().export_dir = frames.display().to_string();
    for (k, expected) in [frames.clone(), dir.path().join("frames-001")].into_iter().enumerate() {
        // The button, then its shortcut (Ctrl+E).
        if k == 0 {
            h.get_by_label("Export last cycle (PNG + GIF)").click();
        } else {
            h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::E);
        }
        until(&mut h, "the export to end", |a| {
            a.ui_state().status.starts_with("exported") || a.ui_state().error.is_some()
        });
        let status = h.state().ui_state().status.clone();
        assert_eq!(h.state().ui_state().error, None, "{status}");
        assert!(status.ends_with(&expected.display().to_string()), "{status}");
        h.state_mut().ui_state_mut().status.clear();
        let files: Vec<String> = std::fs::read_dir(&expected)
            .expect("the folder")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        // The case has 12 steps a period: one frame each.
        assert_eq!(files.iter().filter(|f| f.ends_with(".png")).count(), 12, "{files:?}");
        // And the same frames as one looping animation.
        use image::AnimationDecoder;
        let gif = std::fs::File::open(expected.join("animation.gif")).expect("animation.gif");
        let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(gif)).expect("a GIF");
        assert_eq!(decoder.into_frames().collect_frames().expect("frames").len(), 12);
    }
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .expect("read")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "no private folder left: {left:?}");
}

/// The rectangle of the button labelled `label`.
fn button_rect(h: &Harness<'static, App>, label: &str) -> egui::Rect {
    h.get_by_role_and_label(egui::accesskit::Role::Button, label).rect()
}

/// The buttons stay where they are when a gradient (a long list) and a status
/// message appear: nothing moves under the pointer.
#[test]
fn buttons_keep_their_place_when_the_gradient_appears() {
    if !common::has_adapter("buttons_keep_their_place_when_the_gradient_appears") {
        return;
    }
    let mut h = harness();
    let mut case = coarse();
    case.morphing.twist1.knots_deg = Some(vec![0.0, 5.0, 10.0, 5.0, 0.0, -5.0, -10.0]);
    h.state_mut().set_case(case);
    until(&mut h, "the spline design's run", |a| {
        a.snapshot().is_some_and(|s| s.generation == 2 && s.state == RunState::Done)
    });
    h.step();
    let labels = ["Gradient", "One step", "Optimize", "Save", "Export last cycle (PNG + GIF)", "Restart"];
    let before: Vec<egui::Rect> = labels.iter().map(|l| button_rect(&h, l)).collect();
    h.get_by_label("Gradient").click();
    until(&mut h, "the gradient", |a| a.ui_state().gradient.is_some());
    h.step();
    h.step();
    assert!(h.query_by_label_contains("dη per variable").is_some(), "the gradient is listed");
    assert!(h.state().ui_state().status.starts_with("gradient of 7 variables"), "{}", h.state().ui_state().status);
    for (label, rect) in labels.iter().zip(before) {
        assert_eq!(button_rect(&h, label), rect, "{label} moved");
    }
}

/// Once the run is done the loop replays the last cycle and "Shown step" follows it;
/// Space pauses the replay on the step shown, → and ← step through the stored steps,
/// Space again resumes the loop.
#[test]
fn playback_follows_the_loop_and_the_keys_step_through_stored_steps() {
    if !common::has_adapter("playback_follows_the_loop_and_the_keys_step_through_stored_steps") {
        return;
    }
    let mut h = harness();
    until(&mut h, "the run to finish", |a| state(a) == Some(RunState::Done));
    let last = h.state().snapshot().expect("snapshot").step();
    // The step the "Shown step N" label names.
    let shown_label = |h: &Harness<'static, App>| {
        (0..=last)
            .find(|k| h.query_all_by_label(&format!("Shown step {k}")).next().is_some())
            .map(|k| format!("Shown step {k}"))
    };
    // The loop moves (12 steps a period, about 2 s a cycle): the label follows.
    let first = shown_label(&h);
    let t0 = Instant::now();
    while shown_label(&h) == first {
        assert!(t0.elapsed() < Duration::from_secs(10), "the shown step stays at {first:?}");
        h.step();
        std::thread::sleep(Duration::from_millis(20));
    }
    h.key_press(egui::Key::Space);
    h.step();
    let paused = h.state().ui_state().view.expect("paused on a step");
    assert!(!h.state().ui_state().loop_cycle);
    assert_eq!(shown_label(&h), Some(format!("Shown step {paused}")));
    h.key_press(egui::Key::ArrowRight);
    h.step();
    assert_eq!(h.state().ui_state().view, Some((paused + 1) % (last + 1)));
    h.key_press(egui::Key::ArrowLeft);
    h.key_press(egui::Key::ArrowLeft);
    h.step();
    assert_eq!(h.state().ui_state().view, Some((paused + last) % (last + 1)));
    // Nothing went to the worker: the run stays done, the same design.
    assert_eq!(state(h.state()), Some(RunState::Done));
    assert_eq!(h.state().snapshot().expect("snapshot").designs_received, 1);
    h.key_press(egui::Key::Space);
    h.step();
    assert!(h.state().ui_state().loop_cycle && h.state().ui_state().view.is_none(), "the loop resumes");
}

/// The window with its case path a file `name` in a fresh folder (kept while the
/// returned folder lives).
fn harness_with_file(name: &str) -> (tempfile::TempDir, std::path::PathBuf, Harness<'static, App>) {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join(name);
    let mut h = harness();
    h.state_mut().ui_state_mut().case_path = file.display().to_string();
    h.run();
    (dir, file, h)
}

/// Ask to close the window, as its close button does; the viewport commands of that
/// frame.
fn close(h: &mut Harness<'static, App>) -> Vec<egui::ViewportCommand> {
    h.input_mut().viewports.entry(egui::ViewportId::ROOT).or_default().events.push(egui::ViewportEvent::Close);
    h.step();
    h.output().viewport_output[&egui::ViewportId::ROOT].commands.clone()
}

/// Closing with work that would be lost asks first (a user lost an edited design
/// to the close button without a word): with nothing changed the close goes
/// through; with an edit it is held and the prompt says what would be lost; "Keep
/// working" keeps the window; "Save to … and close" writes the design, then closes.
#[test]
fn closing_with_unsaved_work_asks_first_and_can_save() {
    if !common::has_adapter("closing_with_unsaved_work_asks_first_and_can_save") {
        return;
    }
    let (_dir, file, mut h) = harness_with_file("mine.toml");
    let cancelled = |c: &[egui::ViewportCommand]| c.contains(&egui::ViewportCommand::CancelClose);
    assert!(!cancelled(&close(&mut h)), "nothing to lose: the window closes");
    h.run();
    assert!(h.query_by_label("Close flapwing?").is_none());
    h.state_mut().ui_state_mut().case.flight.root_pitch_deg = 8.0;
    assert!(cancelled(&close(&mut h)), "an edit not saved: the close is held");
    h.run();
    assert!(h.query_by_label("Close flapwing?").is_some(), "the prompt is up");
    let lost = format!("The design has changes not saved to {}.", file.display());
    assert!(h.query_by_label(&lost).is_some(), "it says what would be lost");
    h.get_by_label("Keep working").click();
    h.run();
    assert!(h.query_by_label("Close flapwing?").is_none(), "kept working");
    assert!(cancelled(&close(&mut h)));
    h.run();
    h.get_by_label(&format!("Save to {} and close", file.display())).click();
    h.step();
    let commands = h.output().viewport_output[&egui::ViewportId::ROOT].commands.clone();
    assert!(commands.contains(&egui::ViewportCommand::Close), "{commands:?}");
    let saved = Case::load(&file, &[]).expect("the design was saved");
    assert_eq!(saved.flight.root_pitch_deg, 8.0);
    assert!(h.state().unsaved().is_empty());
}

/// Save never writes a design the case check rejects (a user's saved file then
/// failed to open, the window with it): the last good design, the one running, is
/// written and the status bar says so, the rejected edit stays in the panels.
#[test]
fn save_writes_the_last_good_design_not_a_rejected_edit() {
    if !common::has_adapter("save_writes_the_last_good_design_not_a_rejected_edit") {
        return;
    }
    let (_dir, file, mut h) = harness_with_file("mine.toml");
    // 0.5 periods: the averaging window (1 period) would start before step 0.
    h.state_mut().ui_state_mut().case.time.periods = 0.5;
    assert!(h.state().ui_state().case.resolve().is_err(), "the edit is one the check rejects");
    h.get_by_label("Save").click();
    h.run();
    let saved = Case::load(&file, &[]).expect("the saved file opens");
    assert_eq!(saved.time.periods, 1.5, "the design that runs was saved");
    let error = h.state().ui_state().error.clone().unwrap_or_default();
    assert!(error.contains("saved the last good design"), "{error}");
    assert_eq!(h.state().ui_state().case.time.periods, 0.5, "the edit stays to be fixed");
    assert!(!h.state().unsaved().is_empty(), "the edit itself is not saved");
}

/// Load asks first when the design has changes not saved, as closing does (a user's
/// edit was gone without a word): "Keep working" keeps it, "Load without saving"
/// loads.
#[test]
fn load_with_unsaved_changes_asks_first() {
    if !common::has_adapter("load_with_unsaved_changes_asks_first") {
        return;
    }
    let (_dir, file, mut h) = harness_with_file("other.toml");
    let mut other = coarse();
    other.flight.root_pitch_deg = 3.0;
    std::fs::write(&file, other.to_toml_string()).expect("write");
    h.state_mut().ui_state_mut().case.flight.root_pitch_deg = 8.0;
    h.get_by_label("Load").click();
    h.run();
    let title = format!("Load {}?", file.display());
    assert!(h.query_by_label(&title).is_some(), "the prompt is up");
    h.get_by_label("Keep working").click();
    h.run();
    assert!(h.query_by_label(&title).is_none(), "kept working");
    assert_eq!(h.state().ui_state().case.flight.root_pitch_deg, 8.0, "the edit is kept");
    h.get_by_label("Load").click();
    h.run();
    h.get_by_label("Load without saving").click();
    h.run();
    assert_eq!(h.state().ui_state().case.flight.root_pitch_deg, 3.0, "loaded");
    assert!(h.state().unsaved().is_empty());
    // With nothing to lose it loads at once.
    h.get_by_label("Load").click();
    h.run();
    assert!(h.query_by_label(&title).is_none(), "no prompt with nothing to lose");
}

/// A gradient of another design (one that finished while an edit waited behind it)
/// is dropped once the edited design's run shows: a user saw the old design's dη
/// listed under the new one's means.
#[test]
fn a_gradient_of_an_earlier_design_goes_when_the_new_run_shows() {
    if !common::has_adapter("a_gradient_of_an_earlier_design_goes_when_the_new_run_shows") {
        return;
    }
    let mut h = harness();
    until(&mut h, "the first run", |a| state(a) == Some(RunState::Done));
    let first = h.state().snapshot().expect("snapshot").generation;
    let field = h.query_all_by_role(egui::accesskit::Role::SpinButton).next().expect("reduced frequency field");
    field.set_value_accesskit(0.4);
    h.step();
    // As if the first design's gradient arrived after the edit was sent (the worker
    // finishing it before it takes the edit).
    let p = coarse().resolve().expect("params");
    let g = flapwing::core::sensitivity::direct_gradients(&p, 1).expect("gradient");
    h.state_mut().ui_state_mut().gradient = Some((first, g));
    until(&mut h, "the edited design's run", |a| a.snapshot().is_some_and(|s| s.generation != first));
    h.step();
    assert!(h.state().ui_state().gradient.is_none(), "the earlier design's gradient is gone");
}

/// A window made very small squeezes the loads panel; grown again, the panel takes back
/// its height (egui alone keeps the squeezed one, about 60 points).
#[test]
fn the_loads_panel_grows_back_after_the_window_shrank() {
    if !common::has_adapter("the_loads_panel_grows_back_after_the_window_shrank") {
        return;
    }
    let mut h = harness();
    h.step();
    h.step();
    let full = h.state().plots_height();
    assert!((full - 220.0).abs() < 1.0, "the default height: {full}");
    // A 640 x 360 window keeps 160 points for the 3D view (the status bar takes 26): a
    // user's kept 114.
    h.set_size(egui::Vec2::new(640.0, 360.0));
    h.step();
    h.step();
    let kept = h.state().plots_height();
    assert!(kept <= 360.0 - 26.0 - 160.0 + 1.0, "the loads panel at 360 points: {kept}");
    h.set_size(egui::Vec2::new(640.0, 120.0));
    h.step();
    h.step();
    let squeezed = h.state().plots_height();
    assert!(squeezed < 100.0, "a 120-point window squeezes the panel: {squeezed}");
    h.set_size(egui::Vec2::new(1280.0, 800.0));
    h.step();
    h.step();
    let back = h.state().plots_height();
    assert!((back - full).abs() < 1.0, "grown back to {back}, not {full}");
    // The height the user drags the panel's edge to, smaller here, is the one given
    // back. (The edge's grab area starts a point below it.)
    let edge = 800.0 - 26.0 - full + 2.0;
    h.hover_at(egui::pos2(800.0, edge));
    h.step();
    h.drag_at(egui::pos2(800.0, edge));
    h.step();
    for dy in [10.0, 40.0, 70.0, 100.0] {
        h.hover_at(egui::pos2(800.0, edge + dy));
        h.step();
    }
    h.drop_at(egui::pos2(800.0, edge + 100.0));
    h.step();
    let dragged = h.state().plots_height();
    assert!((dragged - (full - 100.0)).abs() < 3.0, "dragged to {dragged}");
    h.set_size(egui::Vec2::new(640.0, 120.0));
    h.step();
    h.step();
    assert!(h.state().plots_height() < 100.0, "squeezed again");
    h.set_size(egui::Vec2::new(1280.0, 800.0));
    h.step();
    h.step();
    let back = h.state().plots_height();
    assert!((back - dragged).abs() < 1.0, "grown back to {back}, not the dragged {dragged}");
}
