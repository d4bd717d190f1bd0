//! The workbench's panels: each a function of the UI state and the newest snapshot
//! that draws with egui and returns the [`Action`]s the user asked for. Nothing here
//! talks to the worker, the GPU or the disk, so egui_kittest drives the panels alone
//! and checks what they return.
//!
//! Committing edits: a number field sends the design when its edit ends (drag
//! released, focus lost or a click), a knot sends it when its drag is released; while
//! dragging only the drawn curve follows. So a drag is one restart, not hundreds.

mod events;
mod files;
mod loads;
mod morphing;
mod optimization;
mod parameters;
mod playback;
mod status;

pub use events::Reaction;
pub use files::files;
pub use loads::loads;
pub use morphing::{KNOT_RADIUS, SPLINE_HEIGHT, knot_position, morphing, spline_editor};
pub use optimization::optimization;
pub use parameters::parameters;
pub use playback::{playback, shortcuts};
pub use status::{ERROR_RED, status_bar};

use crate::case::Case;
use crate::core::sensitivity::Gradients;
use crate::gui::worker::Command;
use eframe::egui;
use std::path::PathBuf;

/// What the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// A command for the solver thread.
    Worker(Command),
    /// Write the design as a case file.
    Save(PathBuf),
    /// Read a case file and run it.
    Load(PathBuf),
    /// Render the last computed cycle as PNG frames into a folder.
    Export(PathBuf),
    /// Fit the camera to the scene again.
    ResetCamera,
    /// End a running optimization after its current simulation.
    StopOptimizing,
}

/// The x axis of the load plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XAxis {
    /// t/T.
    Time,
    /// Flapping angle (deg).
    Flap,
}

/// Everything the panels edit.
#[derive(Clone, Debug)]
pub struct UiState {
    /// The design being edited (what the worker runs once committed).
    pub case: Case,
    /// Path typed for save/load.
    pub case_path: String,
    /// Folder typed for PNG export.
    pub export_dir: String,
    /// The design last sent to the worker (an edit that ends without a change sends nothing).
    pub committed: Case,
    /// The step shown (`None`: the newest).
    pub view: Option<usize>,
    /// Replay the last computed cycle once the run is done.
    pub loop_cycle: bool,
    /// X axis of the load plots.
    pub x_axis: XAxis,
    /// The last message for the user.
    pub status: String,
    /// The last error, shown in red until dismissed.
    pub error: Option<String>,
    /// The last gradient (drawn on the spline knots) and the design it belongs to.
    pub gradient: Option<(u64, Gradients)>,
    /// Simulations per optimization request.
    pub optimize_evaluations: u32,
    /// The running optimization's last report.
    pub optimizing: Option<Progress>,
    /// The last optimization's outcome, in words.
    pub optimized: Option<String>,
    /// A gradient was asked for and has not arrived.
    pub gradient_pending: bool,
    /// When the design was last saved (the status bar says so for a few seconds,
    /// over a running optimization's progress too).
    pub saved_at: Option<std::time::Instant>,
    /// Fields whose last edit was refused (outside the field's range, or not a
    /// number), by label, with the reason: drawn in red, not sent.
    pub invalid: std::collections::BTreeMap<&'static str, String>,
    /// A design whose run would take long, waiting for "Run it" in the status bar:
    /// the design and its estimate in words.
    pub large: Option<(Case, String)>,
    /// The loads plot's y range takes in the start-up transient too.
    pub show_startup: bool,
    /// Exported frames carry the loads and means inset.
    pub export_inset: bool,
    /// The best feasible efficiency of the running optimization so far.
    pub best_feasible: Option<f64>,
}

impl UiState {
    /// State for a design loaded from `path`.
    pub fn new(case: Case, path: &str) -> Self {
        Self {
            committed: case.clone(),
            case,
            case_path: path.to_string(),
            export_dir: "runs/frames".into(),
            view: None,
            loop_cycle: true,
            x_axis: XAxis::Time,
            status: String::new(),
            error: None,
            gradient: None,
            optimize_evaluations: 20,
            optimizing: None,
            optimized: None,
            gradient_pending: false,
            saved_at: None,
            invalid: Default::default(),
            large: None,
            show_startup: false,
            export_inset: false,
            best_feasible: None,
        }
    }

    /// Whether the design is locked: an optimization runs, and its result becomes the
    /// design when it ends, so an edit made meanwhile would be dropped from the panels
    /// or run in place of the result. Its panels, Load and "Run it" wait for the end.
    pub fn design_locked(&self) -> bool {
        self.optimizing.is_some()
    }

    /// Validate the edited design and, if it resolves, the action that runs it. A
    /// design whose run is estimated to take longer than [`LONG_RUN_S`] waits in the
    /// status bar for "Run it" instead (the estimate is the command line's).
    pub(super) fn commit(&mut self) -> Option<Action> {
        if self.case == self.committed {
            return None;
        }
        match self.case.resolve() {
            Ok(params) => match crate::budget::plan(&params, 0, crate::gui::worker::frames_bytes(&params), false) {
                Ok(p) if p.seconds.is_some_and(|s| s > LONG_RUN_S) => {
                    self.error = None;
                    // As a sent design does: the refused edits were of the design before.
                    self.invalid.clear();
                    self.large = Some((self.case.clone(), p.summary));
                    None
                }
                Ok(_) => Some(self.send_design()),
                Err(e) => {
                    self.error = Some(format!("{e}; the last design runs on"));
                    None
                }
            },
            Err(e) => {
                self.error = Some(e.to_string());
                None
            }
        }
    }

    /// Send the edited design: what was said about the last one is stale now.
    fn send_design(&mut self) -> Action {
        self.error = None;
        self.large = None;
        // The refused edits were of the design replaced.
        self.invalid.clear();
        self.status.clear();
        self.optimized = None;
        self.view = None;
        self.gradient = None;
        self.committed = self.case.clone();
        Action::Worker(Command::SetCase(Box::new(self.case.clone())))
    }

    /// "Run it": send the large design waiting for confirmation.
    pub fn run_large(&mut self) -> Option<Action> {
        let (case, _) = self.large.take()?;
        self.case = case;
        Some(self.send_design())
    }

    /// "Keep the last design": the edit goes back to the design that runs.
    pub fn cancel_large(&mut self) {
        self.large = None;
        self.case = self.committed.clone();
        self.status = "kept the last design".into();
    }
}

/// A running optimization as its last evaluation left it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    /// Evaluations so far (0: starting).
    pub evaluation: usize,
    /// The evaluation limit.
    pub of: u32,
    /// "One step": one accepted SLSQP iteration.
    pub one_step: bool,
    /// The last evaluation's efficiency.
    pub efficiency: f64,
    /// Its largest constraint violation (0: feasible).
    pub violation: f64,
    /// The best feasible efficiency so far.
    pub best_feasible: Option<f64>,
    /// Each constraint with its margin there (≥ 0 where it holds).
    pub constraints: Vec<(String, f64)>,
}

impl Progress {
    /// An optimization asked for and not yet reported on.
    pub fn starting(of: u32, one_step: bool) -> Self {
        Self { of, one_step, efficiency: f64::NAN, violation: f64::NAN, ..Self::default() }
    }

    /// Where it is, in one line (the panel's first line and the status bar's).
    pub fn line(&self) -> String {
        let what = if self.one_step { "one step" } else { "optimizing" };
        match self.evaluation {
            0 => format!("{what}: evaluating the start..."),
            n => format!("{what}: evaluation {n} of at most {}, efficiency {:.4}", self.of, self.efficiency),
        }
    }
}

/// A constraint whose margin is below this (its own dimensionless units) is drawn
/// as active: on its bound, or past it.
pub const ACTIVE_MARGIN: f64 = 1e-3;

/// A design edit estimated to run longer than this (seconds) asks first.
pub const LONG_RUN_S: f64 = 5.0;

pub use crate::output::efficiency_text;

/// Knots a new spline starts with (the paper's 7).
pub const DEFAULT_KNOTS: usize = 7;

/// A value edited by a widget is committed when the edit ends, not while it runs.
pub(super) fn ended(r: &egui::Response) -> bool {
    r.drag_stopped() || r.lost_focus() || (r.changed() && !r.dragged() && !r.has_focus())
}

/// A panel that edits the design, drawn by `draw`: while the design is locked
/// ([`UiState::design_locked`]) disabled, with [`LOCKED`] on hover, and whatever it
/// changed in the state undone and unsent (an accessibility action reaches a
/// disabled widget too). It adds no line, so nothing below it moves when the lock
/// comes and goes; the status bar and the panels' headers say why.
fn unless_locked(
    ui: &mut egui::Ui,
    st: &mut UiState,
    draw: impl FnOnce(&mut egui::Ui, &mut UiState) -> Vec<Action>,
) -> Vec<Action> {
    if !st.design_locked() {
        return draw(ui, st);
    }
    let before = st.clone();
    ui.add_enabled_ui(false, |ui| draw(ui, st)).response.on_disabled_hover_text(LOCKED);
    *st = before;
    Vec::new()
}

/// Why the design's panels are disabled while an optimization runs.
pub const LOCKED: &str =
    "the design is locked while the optimization runs (Stop ends it): its result becomes the design";

/// A header of a panel that edits the design, marked while the design is locked.
pub fn design_header(title: &str, st: &UiState) -> String {
    if st.design_locked() { format!("{title} (locked while optimizing)") } else { title.to_string() }
}
