#![allow(clippy::expect_used)]
#![cfg(feature = "gui")]
//! The solver thread: coalescing, pause/step, failures that leave it alive.

use flapwing::case::Case;
use flapwing::core::solver::Simulation;
use flapwing::gui::worker::{Command, Event, RunState, Worker};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// A coarse flapping case (2x4 panels, 12 steps): fast, but every stage runs.
fn coarse(k: f64) -> Case {
    let text = format!(
        "[wing]\naspect_ratio = 6.0\n[mesh]\nchordwise = 2\nspanwise = 4\n[flight]\nreduced_frequency = {k}\nroot_pitch_deg = 5.0\n\
         [flapping]\namplitude_deg = 15.0\n[time]\nsteps_per_period = 12\nperiods = 1.5\n"
    );
    Case::from_toml_str(&text, "coarse", &[]).expect("coarse case")
}

const LONG: Duration = Duration::from_secs(60);

#[test]
fn runs_to_the_end_and_matches_a_direct_run() {
    let wakes = Arc::new(AtomicUsize::new(0));
    let w = Arc::clone(&wakes);
    let worker = Worker::spawn(
        coarse(0.5),
        Arc::new(move || {
            w.fetch_add(1, Ordering::Relaxed);
        }),
    )
    .expect("spawn");
    let snap = worker.wait_for(LONG, |s| s.state == RunState::Done).expect("done");
    let mut sim = Simulation::new(coarse(0.5).resolve().expect("resolve"));
    let direct = sim.run().expect("run");
    let means = snap.means.expect("means");
    // The worker runs the same code in the same order: equal to the last bit.
    assert_eq!(means, direct);
    assert_eq!(snap.frames.len(), 19);
    assert_eq!(snap.history.len(), 19);
    assert!(wakes.load(Ordering::Relaxed) >= 19, "the UI is woken after every step");
    let events = worker.events();
    assert!(matches!(events.as_slice(), [Event::Finished { generation: 1, .. }]), "{events:?}");
}

#[test]
fn a_burst_of_designs_is_coalesced_and_the_last_one_runs() {
    let worker = Worker::spawn(coarse(0.5), Arc::new(|| {})).expect("spawn");
    for i in 0..40 {
        worker.send(Command::SetCase(Box::new(coarse(0.3 + 0.01 * i as f64)))).expect("send");
    }
    let last = coarse(0.3 + 0.01 * 39.0);
    let snap = worker.wait_for(LONG, |s| s.state == RunState::Done && s.designs_received > 1).expect("done");
    // 41 designs were sent (the first included); the worker drains the queue between
    // steps, so it runs far fewer than that.
    assert!(snap.designs_received < 41, "designs run: {}", snap.designs_received);
    let direct = Simulation::new(last.resolve().expect("resolve")).run().expect("run");
    let snap =
        worker.wait_for(LONG, |s| s.state == RunState::Done && s.means == Some(direct)).expect("last design ran");
    assert_eq!(snap.means, Some(direct));
}

#[test]
fn pause_and_step_advance_one_step_at_a_time() {
    let mut case = coarse(0.5);
    case.time.periods = 100.0; // far from done when Pause arrives, even on a loaded machine
    let worker = Worker::spawn(case, Arc::new(|| {})).expect("spawn");
    worker.send(Command::Pause).expect("send");
    let paused = worker.wait_for(LONG, |s| s.state == RunState::Paused).expect("paused");
    std::thread::sleep(Duration::from_millis(100));
    let still = worker.latest().expect("snapshot");
    assert_eq!(still.step(), paused.step(), "no step while paused");
    worker.send(Command::Step).expect("send");
    let stepped = worker.wait_for(LONG, |s| s.step() == paused.step() + 1).expect("stepped");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(worker.latest().expect("snapshot").step(), stepped.step(), "one step per Step");
    worker.send(Command::Run).expect("send");
    worker.wait_for(LONG, |s| s.step() > stepped.step() + 1).expect("running again");
}

/// A run's "done in" seconds are the seconds it computed, not the time it stood
/// paused (a user's 18 s run read 47 s after a 20 s pause).
#[test]
fn a_runs_seconds_leave_out_the_time_it_stood_paused() {
    let mut case = coarse(0.5);
    // 240 steps: not done when Pause arrives, done a fraction of a second after Run.
    case.time.periods = 20.0;
    let worker = Worker::spawn(case, Arc::new(|| {})).expect("spawn");
    let begun = std::time::Instant::now();
    worker.send(Command::Pause).expect("send");
    worker.wait_for(LONG, |s| s.state == RunState::Paused).expect("paused");
    std::thread::sleep(Duration::from_millis(1500));
    worker.send(Command::Run).expect("send");
    worker.wait_for(LONG, |s| s.state == RunState::Done).expect("done");
    let wall = begun.elapsed().as_secs_f64();
    let seconds = worker
        .events()
        .iter()
        .find_map(|e| if let Event::Finished { seconds, .. } = e { Some(*seconds) } else { None })
        .expect("finished");
    // The pause alone was 1.5 s of the wall time.
    assert!(seconds < wall - 1.4, "computed {seconds} s of {wall} s, 1.5 s of it paused");
}

#[test]
fn a_failing_design_reports_and_the_worker_lives_on() {
    let worker = Worker::spawn(coarse(0.5), Arc::new(|| {})).expect("spawn");
    worker.wait_for(LONG, |s| s.state == RunState::Done).expect("done");
    // A flight speed of 1e200 m/s passes validation (positive, finite) but its
    // dynamic pressure overflows: the first step's loads are not finite.
    let mut bad = coarse(0.5);
    bad.flight.speed_m_s = 1e200;
    worker.send(Command::SetCase(Box::new(bad))).expect("send");
    let failed = worker.wait_for(LONG, |s| s.state == RunState::Failed).expect("failed");
    assert!(failed.error.as_ref().is_some_and(|e| e.to_string().contains("non-finite")), "{:?}", failed.error);
    let events = worker.events();
    assert!(events.iter().any(|e| matches!(e, Event::Failed { generation: 2, .. })), "{events:?}");
    worker.send(Command::SetCase(Box::new(coarse(0.4)))).expect("send");
    let ok = worker.wait_for(LONG, |s| s.state == RunState::Done && s.generation == 3).expect("alive");
    assert!(ok.error.is_none());
}

#[test]
fn dropping_the_handle_joins_the_thread_mid_run() {
    let mut case = coarse(0.5);
    // 1800 steps of free wake: minutes to finish (and within the window's 12-hour
    // budget), so a Drop that waited for the run to end would fail the bound below.
    case.time.periods = 150.0;
    let worker = Worker::spawn(case, Arc::new(|| {})).expect("spawn");
    worker.wait_for(LONG, |s| s.step() >= 3).expect("running");
    let t = std::time::Instant::now();
    drop(worker);
    assert!(t.elapsed() < Duration::from_secs(10), "joined within a step or so");
}

fn twisted(k: f64) -> Case {
    let mut c = coarse(k);
    c.morphing.twist1.amplitude_deg = Some(10.0);
    c.morphing.twist1.phase_deg = Some(90.0);
    c
}

/// Events up to and including the first that satisfies `pred`, which comes last.
fn events_until(worker: &Worker, pred: impl Fn(&Event) -> bool) -> Vec<Event> {
    let end = std::time::Instant::now() + LONG;
    let mut seen = Vec::new();
    loop {
        for e in worker.events() {
            let hit = pred(&e);
            seen.push(e);
            if hit {
                return seen;
            }
        }
        assert!(std::time::Instant::now() < end, "no such event in {seen:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn next_event(worker: &Worker, pred: impl Fn(&Event) -> bool) -> Event {
    events_until(worker, pred).pop().expect("an event")
}

#[test]
fn the_gradient_command_answers_with_the_library_gradient() {
    let worker = Worker::spawn(twisted(0.5), Arc::new(|| {})).expect("spawn");
    worker.send(Command::Gradient).expect("send");
    let Event::Gradient { gradients, .. } = next_event(&worker, |e| matches!(e, Event::Gradient { .. })) else {
        unreachable!()
    };
    let direct = flapwing::core::sensitivity::gradients(
        &twisted(0.5).resolve().expect("resolve"),
        flapwing::core::sensitivity::Method::Direct,
    )
    .expect("gradients");
    assert_eq!(*gradients, direct);
    // With no scheduled mode the answer is a warning, and the worker carries on.
    worker.send(Command::SetCase(Box::new(coarse(0.5)))).expect("send");
    worker.send(Command::Gradient).expect("send");
    let w = next_event(&worker, |e| matches!(e, Event::JobEnded { .. }));
    assert!(matches!(&w, Event::JobEnded { error, .. } if error.to_string().contains("no morphing mode")), "{w:?}");
    worker.wait_for(LONG, |s| s.state == RunState::Done && s.generation >= 2).expect("alive");
}

#[test]
fn optimize_reports_each_simulation_then_runs_the_optimum() {
    let worker = Worker::spawn(twisted(0.75), Arc::new(|| {})).expect("spawn");
    worker.send(Command::Optimize(4)).expect("send");
    let mut seen = events_until(&worker, |e| matches!(e, Event::Optimized { .. }));
    let steps: Vec<usize> = seen
        .iter()
        .filter_map(|e| if let Event::OptimizerStep { evaluation, of: 4, .. } = e { Some(*evaluation) } else { None })
        .collect();
    assert!(!steps.is_empty() && steps.len() <= 4, "{steps:?}");
    assert_eq!(steps, (1..=steps.len()).collect::<Vec<_>>(), "every simulation reported, in order");
    let Some(Event::Optimized { case, efficiency, baseline, feasible, .. }) = seen.pop() else { unreachable!() };
    assert!(feasible, "the start is feasible (baseline lift and thrust), so the best is too");
    assert!(efficiency.is_finite() && baseline.is_finite());
    let snap = worker.wait_for(LONG, |s| s.state == RunState::Done && s.generation >= 2).expect("optimum runs");
    let direct = Simulation::new(case.resolve().expect("resolve")).run().expect("run");
    assert_eq!(snap.means, Some(direct), "the worker now runs the optimum");
    assert!((direct.efficiency - efficiency).abs() < 1e-12);
}

/// A start outside the bounds is a notice, not a warning: the optimization goes on
/// (a warning ends the job in the window, which would stop looking busy), from the
/// bound, to its optimum.
#[test]
fn a_start_outside_the_bounds_is_a_notice_and_the_optimization_goes_on() {
    let mut case = twisted(0.75);
    case.morphing.twist1.amplitude_deg = Some(60.0);
    let worker = Worker::spawn(case, Arc::new(|| {})).expect("spawn");
    worker.send(Command::Optimize(3)).expect("send");
    let seen = events_until(&worker, |e| matches!(e, Event::Optimized { .. }));
    let notice = seen
        .iter()
        .position(|e| matches!(e, Event::Notice(m) if m.contains("twist1.amplitude_deg = 60 is above its bound 45")));
    let first_step = seen.iter().position(|e| matches!(e, Event::OptimizerStep { .. }));
    assert!(notice.is_some() && notice < first_step, "{seen:?}");
    assert!(!seen.iter().any(|e| matches!(e, Event::JobEnded { .. })), "{seen:?}");
}

#[test]
fn stop_ends_an_optimization_early_and_keeps_its_best() {
    let worker = Worker::spawn(twisted(0.75), Arc::new(|| {})).expect("spawn");
    worker.send(Command::Optimize(200)).expect("send");
    next_event(&worker, |e| matches!(e, Event::OptimizerStep { evaluation: 2, .. }));
    worker.stop_optimizing();
    let mut seen = events_until(&worker, |e| matches!(e, Event::Optimized { .. }));
    let Some(Event::Optimized { status, feasible, .. }) = seen.pop() else { unreachable!() };
    assert_eq!(status.to_string(), "stopped by the user");
    assert!(feasible, "the feasible start (or better) is kept");
    let ran = seen.iter().filter(|e| matches!(e, Event::OptimizerStep { .. })).count();
    assert!(ran < 10, "stopped after {ran} of 200 simulations");
}

#[test]
fn dropping_the_handle_mid_optimization_stops_it_and_joins() {
    let worker = Worker::spawn(twisted(0.75), Arc::new(|| {})).expect("spawn");
    worker.send(Command::Optimize(200)).expect("send");
    next_event(&worker, |e| matches!(e, Event::OptimizerStep { .. }));
    let t = std::time::Instant::now();
    drop(worker);
    // 200 simulations would take minutes; the stop takes effect after the current one.
    assert!(t.elapsed() < Duration::from_secs(30), "joined after {:?}", t.elapsed());
}

/// A design too large for any machine (1000 x 1000 panels: its matrix alone is 8 TB)
/// is refused with the estimate before anything is allocated, and
/// the worker runs the next design.
#[test]
fn a_design_too_large_for_the_machine_is_refused_with_its_estimate() {
    let worker = Worker::spawn(coarse(0.5), Arc::new(|| {})).expect("spawn");
    worker.wait_for(LONG, |s| s.state == RunState::Done).expect("done");
    let mut big = coarse(0.5);
    big.mesh.chordwise = 1000;
    big.mesh.spanwise = 1000;
    worker.send(Command::SetCase(Box::new(big))).expect("send");
    let failed = worker.wait_for(LONG, |s| s.state == RunState::Failed).expect("failed");
    let e = failed.error.as_ref().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("needs more memory than this machine has") && e.contains("TB of memory"), "{e}");
    worker.send(Command::SetCase(Box::new(coarse(0.4)))).expect("send");
    worker.wait_for(LONG, |s| s.state == RunState::Done && s.generation == 3).expect("alive");
}
