//! The solver thread behind the window.
//!
//! A named thread owns the simulation. The UI sends [`Command`]s on a bounded channel
//! (matched exhaustively); the worker publishes immutable [`Snapshot`]s into a
//! latest-wins slot (the UI reads whichever is newest, never a queue of stale ones) and
//! sends [`Event`]s that must not be lost (finished, failed) on a second channel, then
//! wakes the UI. Commands that arrive together are coalesced: of several designs only
//! the last one is run, so a burst of edits costs one restart. A design that is
//! invalid, or a step that fails (NaN, singular matrix, even a panic in the solver),
//! ends that run with an [`Event::Failed`]; the thread and the UI's design live on.
//! Dropping the [`Worker`] sends [`Command::Shutdown`] and joins the thread.

use crate::case::{Case, CaseError};
use crate::core::loads::Means;
use crate::core::optimize::{CONSTRAINT_TOLERANCE, OptimizeError, Problem, Status, optimize_until};
use crate::core::sensitivity::{Gradients, gradients, preferred_method};
use crate::core::solver::Simulation;
use crate::core::solver::SolveError;
use crate::view::scene::Frame;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the UI asks of the worker.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Replace the design and restart the run from step 0.
    SetCase(Box<Case>),
    /// Compute steps continuously.
    Run,
    /// Stop computing (the computed steps stay).
    Pause,
    /// Compute one step, then pause.
    Step,
    /// Restart the current design from step 0.
    Reset,
    /// Differentiate the cycle means with respect to every scheduled coefficient of
    /// the current design (the direct method; answered by [`Event::Gradient`]).
    Gradient,
    /// Optimize the current design for at most this many evaluations (SLSQP, as
    /// `flapwing optimize`), then run the result ([`Event::Optimized`]); progress comes
    /// as [`Event::OptimizerStep`]. [`Worker::stop_optimizing`] ends it early.
    Optimize(u32),
    /// One accepted SLSQP iteration from the current design (its line search may
    /// take several simulations, at most [`ONE_STEP_EVALUATIONS`]), then run the
    /// result, as [`Command::Optimize`] does.
    OptimizeStep,
    /// End the thread.
    Shutdown,
}

/// Messages that must reach the UI.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The gradients of the current design.
    Gradient {
        /// The design's number.
        generation: u64,
        /// Values and gradients (per case unit of each variable).
        gradients: Box<Gradients>,
        /// Seconds it took.
        seconds: f64,
    },
    /// One simulation of an optimization.
    OptimizerStep {
        /// 1, 2, …
        evaluation: usize,
        /// Its limit.
        of: u32,
        /// Efficiency there.
        efficiency: f64,
        /// Largest constraint violation (0: feasible).
        violation: f64,
        /// The best efficiency of a feasible point so far.
        best_feasible: Option<f64>,
        /// Each constraint there with its margin (≥ 0 where it holds), as
        /// [`Problem::constraint_margins`] names them.
        constraints: Vec<(String, f64)>,
    },
    /// An optimization ended; its design (the best feasible point, else the
    /// least-violating) is now the worker's design and is running.
    Optimized {
        /// The new design.
        case: Box<Case>,
        /// Its efficiency.
        efficiency: f64,
        /// The baseline's.
        baseline: f64,
        /// Whether it satisfies every constraint.
        feasible: bool,
        /// How SLSQP's run ended.
        status: Status,
    },
    /// A gradient or an optimization ended without its result; the run of the design
    /// goes on.
    JobEnded {
        /// Which job.
        job: Job,
        /// Why.
        error: WorkerError,
    },
    /// Something the user should read about a job that goes on or has its result (an
    /// optimization's [`Warning`](crate::core::optimize::Warning)s: its start clamped
    /// into its bounds, its points that could not be simulated, its end, its gradient
    /// check).
    Notice(String),
    /// A run of design `generation` completed every step.
    Finished {
        /// The design's number.
        generation: u64,
        /// Cycle means.
        means: Means<f64>,
        /// Seconds it computed (its steps; not the time it stood paused).
        seconds: f64,
        /// What is physically impossible about the means, with the likely cause
        /// ([`crate::core::sanity::judge`], as the command line warns).
        warnings: Vec<String>,
    },
    /// The design could not be run, or a step failed.
    Failed {
        /// The design's number.
        generation: u64,
        /// Why.
        error: WorkerError,
    },
}

/// A job the worker runs beside the design's simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Job {
    /// [`Command::Gradient`].
    Gradient,
    /// [`Command::Optimize`].
    Optimize,
}

impl std::fmt::Display for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Job::Gradient => "gradient",
            Job::Optimize => "optimize",
        })
    }
}

/// Why a run or a job failed in the worker.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorkerError {
    /// The design does not resolve (its case is invalid).
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A step of the run failed.
    #[error("simulation failed: {0}")]
    Simulation(SolveError),
    /// The gradient's runs failed.
    #[error(transparent)]
    Gradient(SolveError),
    /// The design has no design variable.
    #[error("no morphing mode is scheduled: give one a sinusoid or a spline first")]
    NoDesignVariable,
    /// The optimization could not start.
    #[error(transparent)]
    Optimize(#[from] OptimizeError),
    /// No design of the optimization could be simulated.
    #[error("no design could be simulated ({0})")]
    NothingSimulated(Status),
    /// The optimum could not be made into a case.
    #[error("{0}")]
    Optimum(String),
    /// The design's run would not fit this machine ([`crate::budget`]).
    #[error("not run: {0}; reduce mesh or time")]
    TooLarge(crate::budget::TooLarge),
    /// The solver panicked (a bug); the thread lives on.
    #[error("the solver stopped unexpectedly: {0}")]
    Panicked(String),
}

/// Where a run stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// Computing steps.
    Running,
    /// Waiting for Run or Step.
    Paused,
    /// Every step computed.
    Done,
    /// Stopped by a failure.
    Failed,
}

/// One row of the load history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadRow {
    /// t/T.
    pub t_over_t: f64,
    /// Flapping angle (deg).
    pub flap_deg: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Thrust coefficient.
    pub ct: f64,
    /// Power coefficient.
    pub cp: f64,
}

/// The state of the run at one instant, immutable once published.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The design's number (1 for the first design, +1 for every design run).
    pub generation: u64,
    /// Designs the worker has received (after coalescing): a test counter.
    pub designs_received: u64,
    /// Where the run stands.
    pub state: RunState,
    /// Steps of the case.
    pub total_steps: usize,
    /// Steps per period.
    pub steps_per_period: usize,
    /// The time step Δt (s).
    pub dt_s: f64,
    /// First step of the averaging window.
    pub average_from: usize,
    /// Frames of steps `0..=step`.
    pub frames: Vec<Arc<Frame>>,
    /// Loads of steps `0..=step`.
    pub history: Vec<LoadRow>,
    /// Cycle means, once done.
    pub means: Option<Means<f64>>,
    /// The failure, if the run failed.
    pub error: Option<WorkerError>,
    /// Seconds of the last computed step.
    pub last_step_seconds: f64,
    /// Length of the wake at the end of the run (m): U times the run's duration.
    pub wake_length_m: f64,
    /// The wing's nodes over one period of its motion ([`Frame::swept_wing`]): the
    /// space the view is fitted to.
    pub sweep: Arc<Vec<[f32; 3]>>,
}

impl Snapshot {
    /// The last computed step.
    pub fn step(&self) -> usize {
        self.frames.len().saturating_sub(1)
    }
}

/// The UI's handle on the solver thread.
pub struct Worker {
    tx: SyncSender<Command>,
    stop: Arc<AtomicBool>,
    slot: Arc<Mutex<Option<Arc<Snapshot>>>>,
    events: Receiver<Event>,
    thread: Option<JoinHandle<()>>,
}

/// Capacity of the command channel (the UI sends a few commands per user action).
const COMMANDS: usize = 64;
/// Capacity of the event channel; the worker blocks rather than drop an event.
const EVENTS: usize = 256;

impl Worker {
    /// Start the thread on `case` (it starts running). `wake` is called after every
    /// publish (the window passes egui's `request_repaint`).
    pub fn spawn(case: Case, wake: Arc<dyn Fn() + Send + Sync>) -> std::io::Result<Self> {
        let (tx, rx) = std::sync::mpsc::sync_channel(COMMANDS);
        let (etx, erx) = std::sync::mpsc::sync_channel(EVENTS);
        let slot = Arc::new(Mutex::new(None));
        let stop = Arc::new(AtomicBool::new(false));
        let mut state = Solver::new(Arc::clone(&slot), etx, wake);
        state.stop = Arc::clone(&stop);
        let thread = std::thread::Builder::new().name("flapwing-solver".into()).spawn(move || state.run(case, rx))?;
        Ok(Self { tx, stop, slot, events: erx, thread: Some(thread) })
    }

    /// Send a command; fails (without blocking) only if the queue is full or the
    /// thread is gone.
    pub fn send(&self, command: Command) -> Result<(), String> {
        if matches!(command, Command::Optimize(_) | Command::OptimizeStep) {
            // A Stop pressed before this optimization starts must not carry over;
            // cleared here, not by the worker, so a Stop (or a Drop) after this point
            // is never erased.
            self.stop.store(false, Ordering::Relaxed);
        }
        self.tx.try_send(command).map_err(|e| match e {
            TrySendError::Full(_) => "the solver is busy: command queue full".to_string(),
            TrySendError::Disconnected(_) => "the solver thread has stopped".to_string(),
        })
    }

    /// End a running optimization after its current simulation (the worker is busy
    /// and reads no commands meanwhile, so this bypasses the queue).
    pub fn stop_optimizing(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// The newest snapshot.
    pub fn latest(&self) -> Option<Arc<Snapshot>> {
        self.slot.lock().map(|s| s.clone()).unwrap_or_else(|p| p.into_inner().clone())
    }

    /// Every event not yet read.
    pub fn events(&self) -> Vec<Event> {
        std::iter::from_fn(|| self.events.try_recv().ok()).collect()
    }

    /// Wait (up to `timeout`) for a snapshot satisfying `pred` (tests, headless use).
    pub fn wait_for(&self, timeout: Duration, pred: impl Fn(&Snapshot) -> bool) -> Option<Arc<Snapshot>> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.latest().filter(|s| pred(s)) {
                return Some(s);
            }
            if Instant::now() > end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Stop an optimization, then ask the thread to end. The worker may be blocked
        // on a full event channel, so keep draining events until it has finished.
        self.stop.store(true, Ordering::Relaxed);
        let mut asked = false;
        if let Some(t) = self.thread.take() {
            while !t.is_finished() {
                while self.events.try_recv().is_ok() {}
                if !asked {
                    asked = !matches!(self.tx.try_send(Command::Shutdown), Err(TrySendError::Full(_)));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            let _ = t.join();
        }
    }
}

/// The thread's state.
struct Solver {
    stop: Arc<AtomicBool>,
    slot: Arc<Mutex<Option<Arc<Snapshot>>>>,
    events: SyncSender<Event>,
    wake: Arc<dyn Fn() + Send + Sync>,
    case: Option<Case>,
    sim: Option<Simulation<f64>>,
    generation: u64,
    designs: u64,
    running: bool,
    step_once: bool,
    frames: Vec<Arc<Frame>>,
    history: Vec<LoadRow>,
    failed: Option<WorkerError>,
    /// Seconds the run of this generation has computed (its steps, not the time it
    /// stood paused).
    computed_s: f64,
    last_step_seconds: f64,
    sweep: Arc<Vec<[f32; 3]>>,
}

impl Solver {
    fn new(
        slot: Arc<Mutex<Option<Arc<Snapshot>>>>,
        events: SyncSender<Event>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> Self {
        Self {
            stop: Arc::default(),
            slot,
            events,
            wake,
            case: None,
            sim: None,
            generation: 0,
            designs: 0,
            running: true,
            step_once: false,
            frames: Vec::new(),
            history: Vec::new(),
            failed: None,
            computed_s: 0.0,
            last_step_seconds: 0.0,
            sweep: Arc::default(),
        }
    }

    fn run(mut self, case: Case, rx: Receiver<Command>) {
        self.restart(Some(case));
        loop {
            let busy = (self.running || self.step_once) && self.sim.as_ref().is_some_and(|s| !s.is_done());
            // Idle: block for the next command (with a timeout, so a vanished UI is noticed).
            let first = if busy {
                match rx.try_recv() {
                    Ok(c) => Some(c),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => return,
                }
            } else {
                match rx.recv_timeout(Duration::from_millis(500)) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            };
            let mut new_case = None;
            let mut reset = false;
            let mut work = Vec::new();
            for cmd in first.into_iter().chain(std::iter::from_fn(|| rx.try_recv().ok())) {
                match cmd {
                    Command::SetCase(c) => new_case = Some(*c),
                    Command::Run => {
                        self.running = true;
                        self.step_once = false;
                    }
                    Command::Pause => {
                        self.running = false;
                        self.step_once = false;
                    }
                    Command::Step => {
                        self.running = false;
                        self.step_once = true;
                    }
                    Command::Reset => reset = true,
                    Command::Gradient | Command::Optimize(_) | Command::OptimizeStep => work.push(cmd),
                    Command::Shutdown => return,
                }
            }
            if new_case.is_some() || reset {
                self.restart(new_case);
            } else if published_state_is_stale(&self) {
                self.publish();
            }
            for w in work {
                let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match w {
                    Command::Gradient => self.gradient(),
                    Command::Optimize(n) => self.optimize(n, None),
                    Command::OptimizeStep => self.optimize(ONE_STEP_EVALUATIONS, Some(1)),
                    _ => {}
                }));
                if let Err(panic) = done {
                    let job = if w == Command::Gradient { Job::Gradient } else { Job::Optimize };
                    let error = WorkerError::Panicked(panic_message(panic.as_ref()));
                    let _ = self.events.send(Event::JobEnded { job, error });
                    (self.wake)();
                }
            }
            if (self.running || self.step_once) && self.sim.as_ref().is_some_and(|s| !s.is_done()) {
                self.step_once = false;
                self.advance();
            }
        }
    }

    /// Start the design from step 0 (`Some`: a new design; `None`: the current one).
    fn restart(&mut self, case: Option<Case>) {
        if let Some(c) = case {
            self.designs += 1;
            self.case = Some(c);
        }
        self.generation += 1;
        self.frames.clear();
        self.history.clear();
        self.failed = None;
        self.sim = None;
        self.computed_s = 0.0;
        let Some(case) = &self.case else { return };
        match case.resolve().map_err(WorkerError::from).and_then(|p| {
            crate::budget::plan(&p, 0, frames_bytes(&p), false)?;
            Ok(p)
        }) {
            Ok(params) => {
                let sim = Simulation::new(params);
                self.record(&sim);
                self.sweep = Arc::new(Frame::swept_wing(&sim));
                self.sim = Some(sim);
            }
            Err(e) => self.fail(e),
        }
        self.publish();
    }

    fn gradient(&mut self) {
        let Some(case) = &self.case else { return };
        let t0 = Instant::now();
        match case.resolve().map_err(WorkerError::from).and_then(|p| {
            let variables = crate::core::sensitivity::design_variables(&p).len();
            if variables == 0 {
                return Err(WorkerError::NoDesignVariable);
            }
            crate::budget::plan(&p, variables, crate::core::sensitivity::preferred_method_bytes(&p, variables), false)?;
            gradients(&p, preferred_method(&p, variables)).map(|g| (p, g)).map_err(WorkerError::Gradient)
        }) {
            Ok((p, g)) => {
                let seconds = t0.elapsed().as_secs_f64();
                // Checked as the command line checks an optimization's last gradient
                // (two plain simulations): at fine time steps with a small vortex core
                // the means are rough, and the bars would draw that roughness as slopes.
                let _ = self.events.send(Event::Gradient {
                    generation: self.generation,
                    gradients: Box::new(g.clone()),
                    seconds,
                });
                (self.wake)();
                match crate::core::optimize::check_design_gradient(&p, &g) {
                    Ok(Some(crate::core::optimize::Warning::RoughGradient { variable, function, direct, central })) => {
                        let _ = self.events.send(Event::Notice(format!(
                            "gradient check: the derivative of {function} along {variable} is {direct:.4e}, but \
                             {central:.4e} by central differences (step {:e}): the means are rough in the design \
                             here, and the bars show that roughness, not a slope (a larger wake.core_radius_chords \
                             smooths them; docs/paper-results.md, \"Gradients at refined resolutions\")",
                            crate::core::optimize::GRADIENT_CHECK_STEP
                        )));
                    }
                    Ok(Some(w)) => {
                        let _ = self.events.send(Event::Notice(format!("gradient: {w}")));
                    }
                    Err(e) => {
                        let _ = self.events.send(Event::Notice(format!("gradient: the check could not simulate: {e}")));
                    }
                    Ok(None) => {}
                }
            }
            Err(error) => {
                let _ = self.events.send(Event::JobEnded { job: Job::Gradient, error });
            }
        }
        (self.wake)();
    }

    fn optimize(&mut self, evaluations: u32, iterations: Option<usize>) {
        let Some(case) = self.case.clone() else { return };
        let problem =
            match case.resolve().and_then(|p| Ok((p, case.optimize_settings()?))).map_err(WorkerError::from).and_then(
                |(p, settings)| {
                    let variables = crate::core::sensitivity::design_variables(&p).len();
                    let record = crate::core::sensitivity::preferred_method_bytes(&p, variables);
                    crate::budget::plan(&p, variables, record, false)?;
                    Problem::with_settings(p, settings).map_err(WorkerError::from)
                },
            ) {
                Ok(p) => p,
                Err(error) => {
                    let _ = self.events.send(Event::JobEnded { job: Job::Optimize, error });
                    (self.wake)();
                    return;
                }
            };
        let start: Vec<f64> = problem.variables.iter().map(|v| v.value).collect();
        for w in problem.start_warnings(&start) {
            let _ = self.events.send(Event::Notice(format!("optimize: {w}")));
        }
        let events = self.events.clone();
        let wake = Arc::clone(&self.wake);
        let stop = Arc::clone(&self.stop);
        let mut count = 0;
        let mut best_feasible: Option<f64> = None;
        let mut on_eval = |e: &crate::core::optimize::Evaluation| {
            count += 1;
            if e.violation <= CONSTRAINT_TOLERANCE && e.efficiency().is_finite() {
                best_feasible = Some(best_feasible.map_or(e.efficiency(), |b| b.max(e.efficiency())));
            }
            let _ = events.send(Event::OptimizerStep {
                evaluation: count,
                of: evaluations,
                efficiency: e.efficiency(),
                violation: e.violation,
                best_feasible,
                constraints: problem.constraint_margins(&e.x, &e.g),
            });
            wake();
        };
        let stopped = || stop.load(Ordering::Relaxed);
        let outcome = match iterations {
            Some(n) => crate::core::optimize::optimize_iterations(
                &problem,
                &problem.start(),
                evaluations,
                n,
                &mut on_eval,
                &stopped,
            ),
            None => optimize_until(&problem, &problem.start(), evaluations, &mut on_eval, &stopped),
        };
        // The same warnings as the command line's (a design is always the result here).
        for w in outcome.warnings(&problem, evaluations) {
            let _ = self.events.send(Event::Notice(format!("optimize: {w}")));
        }
        // And the command line's gradient check (two plain simulations), unless stopped.
        if let Some(w) = if stopped() { None } else { problem.check_outcome(&outcome) } {
            let _ = self.events.send(Event::Notice(format!("optimize: {w}")));
        }
        let Some(best) = outcome.chosen().map(|i| &outcome.history[i]) else {
            let error = WorkerError::NothingSimulated(outcome.status.clone());
            let _ = self.events.send(Event::JobEnded { job: Job::Optimize, error });
            (self.wake)();
            return;
        };
        match crate::case::edit::case_at(&case, &problem, &best.x) {
            Ok(optimum) => {
                let _ = self.events.send(Event::Optimized {
                    case: Box::new(optimum.clone()),
                    efficiency: best.efficiency(),
                    baseline: problem.baseline.efficiency,
                    feasible: best.violation <= CONSTRAINT_TOLERANCE,
                    status: outcome.status.clone(),
                });
                self.restart(Some(optimum));
            }
            Err(e) => {
                let error = WorkerError::Optimum(format!("{e:#}"));
                let _ = self.events.send(Event::JobEnded { job: Job::Optimize, error });
                (self.wake)();
            }
        }
    }

    fn advance(&mut self) {
        let Some(sim) = self.sim.as_mut() else { return };
        let t0 = Instant::now();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| sim.advance().map(|_| ())));
        self.last_step_seconds = t0.elapsed().as_secs_f64();
        match result {
            Ok(Ok(())) => {
                let Some(sim) = self.sim.take() else { return };
                self.record(&sim);
                self.computed_s += t0.elapsed().as_secs_f64();
                let done = sim.is_done();
                let means = sim.means();
                let warnings =
                    if done { crate::core::sanity::judge(&means, sim.params()).warnings } else { Vec::new() };
                self.sim = Some(sim);
                if done {
                    let seconds = self.computed_s;
                    let finished = Event::Finished { generation: self.generation, means, seconds, warnings };
                    let _ = self.events.send(finished);
                }
            }
            Ok(Err(e)) => self.fail(WorkerError::Simulation(e)),
            Err(panic) => self.fail(WorkerError::Panicked(panic_message(panic.as_ref()))),
        }
        self.publish();
    }

    fn record(&mut self, sim: &Simulation<f64>) {
        let period = sim.params().period_s();
        self.frames.push(Arc::new(Frame::capture(sim)));
        if let Some(l) = sim.history().last() {
            self.history.push(LoadRow {
                t_over_t: l.t_s / period,
                flap_deg: l.flap_rad.to_degrees(),
                cl: l.cl,
                ct: l.ct,
                cp: l.cp,
            });
        }
    }

    fn fail(&mut self, error: WorkerError) {
        self.failed = Some(error.clone());
        self.sim = None;
        let _ = self.events.send(Event::Failed { generation: self.generation, error });
    }

    fn state(&self) -> RunState {
        match (&self.failed, &self.sim) {
            (Some(_), _) => RunState::Failed,
            (None, Some(s)) if s.is_done() => RunState::Done,
            _ if self.running => RunState::Running,
            _ => RunState::Paused,
        }
    }

    fn publish(&self) {
        let (total_steps, steps_per_period, average_from, means, wake_length_m, dt_s) = match &self.sim {
            Some(s) => {
                let p = s.params();
                let t = &p.time;
                let length = p.motion.speed_m_s * p.dt_s() * t.steps as f64;
                (t.steps, t.steps_per_period, t.average_from, s.is_done().then(|| s.means()), length, p.dt_s())
            }
            None => (0, 1, 0, None, 0.0, 0.0),
        };
        let snap = Snapshot {
            generation: self.generation,
            designs_received: self.designs,
            state: self.state(),
            total_steps,
            steps_per_period,
            dt_s,
            average_from,
            frames: self.frames.clone(),
            history: self.history.clone(),
            means,
            error: self.failed.clone(),
            last_step_seconds: self.last_step_seconds,
            wake_length_m,
            sweep: Arc::clone(&self.sweep),
        };
        match self.slot.lock() {
            Ok(mut s) => *s = Some(Arc::new(snap)),
            Err(p) => *p.into_inner() = Some(Arc::new(snap)),
        }
        (self.wake)();
    }
}

/// A panic's message.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into())
}

/// Whether the published state is stale (a Run/Pause changed it).
fn published_state_is_stale(s: &Solver) -> bool {
    s.slot.lock().ok().and_then(|g| g.as_ref().map(|snap| snap.state != s.state())).unwrap_or(true)
}

// By hand, not `#[from]`: the message says it already (no source to print twice).
impl From<crate::budget::TooLarge> for WorkerError {
    fn from(e: crate::budget::TooLarge) -> Self {
        Self::TooLarge(e)
    }
}

/// The most simulations "One step" ([`Command::OptimizeStep`]) spends on its line
/// search.
pub const ONE_STEP_EVALUATIONS: u32 = 20;

/// The memory of the frames the window keeps of a run (one per step, each with the
/// wake so far: about 16 bytes a node, both halves).
pub fn frames_bytes(p: &crate::core::params::Params<f64>) -> f64 {
    let (n, steps) = (p.mesh.spanwise as f64 + 1.0, p.time.steps as f64);
    let wing = (p.mesh.chordwise as f64 + 1.0) * n;
    2.0 * 16.0 * (wing * steps + n * steps * (steps + 1.0) / 2.0)
}
