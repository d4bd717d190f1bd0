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

pub use events::Reaction;
pub use files::files;
pub use loads::loads;
pub use morphing::{KNOT_RADIUS, SPLINE_HEIGHT, knot_position, morphing, spline_editor};
pub use optimization::optimization;
pub use parameters::parameters;
pub use playback::{playback, shortcuts};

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
    /// The running optimization's last report: (evaluation, of, efficiency, violation).
    pub optimizing: Option<(usize, u32, f64, f64)>,
    /// The last optimization's outcome, in words.
    pub optimized: Option<String>,
    /// A gradient was asked for and has not arrived.
    pub gradient_pending: bool,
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
        }
    }

    /// Validate the edited design and, if it resolves, the action that runs it.
    pub(super) fn commit(&mut self) -> Option<Action> {
        if self.case == self.committed {
            return None;
        }
        match self.case.resolve() {
            Ok(_) => {
                self.error = None;
                self.view = None;
                self.gradient = None;
                self.committed = self.case.clone();
                Some(Action::Worker(Command::SetCase(Box::new(self.case.clone()))))
            }
            Err(e) => {
                self.error = Some(e.to_string());
                None
            }
        }
    }
}

/// Knots a new spline starts with (the paper's 7).
pub const DEFAULT_KNOTS: usize = 7;

/// A value edited by a widget is committed when the edit ends, not while it runs.
pub(super) fn ended(r: &egui::Response) -> bool {
    r.drag_stopped() || r.lost_focus() || (r.changed() && !r.dragged() && !r.has_focus())
}
