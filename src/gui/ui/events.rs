//! What the worker's events do to the UI state: a function of the state and the
//! event alone, so it is tested without a window.

use super::{Progress, UiState};
use crate::core::sanity::Shown;
use crate::gui::worker::Event;

/// The end of the optimizer's result line while the optimum runs.
const RUNNING_IT: &str = "; now running it";

/// What the window does beyond the state after an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reaction {
    /// Nothing.
    None,
    /// A run completed: the replay of its last cycle starts over.
    RunDone,
}

impl UiState {
    /// Take the worker's event `e`; `shown` is the design the window shows (a
    /// gradient of a design replaced meanwhile is not drawn on the new one).
    pub fn on_event(&mut self, e: Event, shown: Option<u64>) -> Reaction {
        match e {
            Event::Finished { means, seconds, warnings, .. } => {
                self.status = format!(
                    "run done in {seconds:.2} s: CL {}  CT {}  CP {}  efficiency {}",
                    Shown(means.cl),
                    Shown(means.ct),
                    Shown(means.cp),
                    super::efficiency_text(means.ct, means.cp, means.efficiency)
                );
                // The optimum's run (the result is cleared by any other design): the
                // optimizer's line stays, its run done.
                if let Some(line) = self.optimized.as_deref().and_then(|r| r.strip_suffix(RUNNING_IT)) {
                    let line = line.to_string();
                    self.status = format!("{line}; its {}", self.status);
                    self.optimized = Some(line);
                }
                // Impossible means are said, as the command line says them.
                if !warnings.is_empty() {
                    self.error = Some(format!("warning: {}", warnings.join("; ")));
                }
                return Reaction::RunDone;
            }
            Event::Failed { error, .. } => self.error = Some(error.to_string()),
            // The job is over: the window stops looking busy.
            Event::JobEnded { job, error } => {
                self.error = Some(format!("{job}: {error}"));
                self.gradient_pending = false;
                self.optimizing = None;
            }
            // The job goes on, or has its result: the window stays as it is.
            // A warning, not an error of the window's.
            Event::Notice(message) => self.error = Some(format!("warning: {message}")),
            Event::Gradient { generation, gradients, seconds } => {
                self.gradient_pending = false;
                self.status = format!("gradient of {} variables in {seconds:.2} s", gradients.variables.len());
                if shown.is_none_or(|g| g == generation) {
                    self.gradient = Some((generation, *gradients));
                }
            }
            Event::OptimizerStep { evaluation, of, efficiency, violation, best_feasible, constraints } => {
                let one_step = self.optimizing.as_ref().is_some_and(|p| p.one_step);
                self.optimizing =
                    Some(Progress { evaluation, of, one_step, efficiency, violation, best_feasible, constraints });
            }
            Event::Optimized { case, efficiency, baseline, feasible, status } => {
                self.optimizing = None;
                self.committed = (*case).clone();
                self.case = *case;
                self.view = None;
                self.gradient = None;
                let result = format!(
                    "optimized: efficiency {efficiency:.4} (baseline {baseline:.4}), {} ({status}){RUNNING_IT}",
                    if feasible { "feasible" } else { "INFEASIBLE: least-violating design" }
                );
                self.status = result.clone();
                self.optimized = Some(result);
            }
        }
        Reaction::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Case;
    use crate::gui::worker::{Job, WorkerError};

    fn state() -> UiState {
        let text = "[wing]\naspect_ratio = 6.0\n[flight]\nreduced_frequency = 0.75\n";
        UiState::new(Case::from_toml_str(text, "test", &[]).expect("case"), "test.toml")
    }

    /// The optimizer's result stays in the status bar when the optimum's run is done,
    /// and no longer says it is running; a run of an edited design (whose sending
    /// clears the result) reads as any run.
    #[test]
    fn the_optimizers_line_stays_when_its_optimum_has_run() {
        use crate::core::loads::Means;
        let mut st = state();
        let optimized = Event::Optimized {
            case: Box::new(st.case.clone()),
            efficiency: 0.5,
            baseline: 0.25,
            feasible: true,
            status: crate::core::optimize::Status::Converged("converged".into()),
        };
        st.on_event(optimized, Some(1));
        assert!(st.status.ends_with("(converged); now running it"), "{}", st.status);
        let means = Means { cl: 1.2, ct: 0.3, cp: 1.1, cp_force: 1.1, cp_pressure: 1.2, efficiency: 0.27 };
        let done = || Event::Finished { generation: 2, means, seconds: 1.0, warnings: Vec::new() };
        st.on_event(done(), Some(2));
        let line = "optimized: efficiency 0.5000 (baseline 0.2500), feasible (converged)";
        assert!(st.status.starts_with(&format!("{line}; its run done in 1.00 s: CL 1.2000")), "{}", st.status);
        assert_eq!(st.optimized.as_deref(), Some(line));
        st.optimized = None;
        st.on_event(done(), Some(2));
        assert!(st.status.starts_with("run done in 1.00 s"), "{}", st.status);
    }

    /// A job that ends without its result clears what made the window look busy; a
    /// notice (the job goes on) leaves it.
    #[test]
    fn a_job_that_ended_stops_looking_busy_and_a_notice_does_not() {
        let mut st = state();
        st.gradient_pending = true;
        st.optimizing = Some(Progress::starting(20, false));
        st.on_event(Event::Notice("optimize: the start's ...".into()), Some(1));
        assert!(st.gradient_pending && st.optimizing.is_some());
        let error = WorkerError::NoDesignVariable;
        assert_eq!(st.on_event(Event::JobEnded { job: Job::Gradient, error }, Some(1)), Reaction::None);
        assert!(!st.gradient_pending && st.optimizing.is_none());
        assert!(st.error.as_deref().is_some_and(|e| e.starts_with("gradient: no morphing mode")), "{:?}", st.error);
    }

    /// A run whose means are physically impossible says so in the status bar, with
    /// the likely cause, as the command line does (a user loaded a case with
    /// k = 1e9 and saw C_L 4.7e17 without a word).
    #[test]
    fn a_finished_run_with_impossible_means_warns() {
        use crate::core::loads::Means;
        let mut st = state();
        let means = Means { cl: 1.2, ct: 0.3, cp: 1.1, cp_force: 1.1, cp_pressure: 1.2, efficiency: 0.27 };
        let done = |warnings: Vec<String>| Event::Finished { generation: 1, means, seconds: 1.0, warnings };
        assert_eq!(st.on_event(done(Vec::new()), Some(1)), Reaction::RunDone);
        assert!(st.error.is_none() && st.status.starts_with("run done"), "{:?} {}", st.error, st.status);
        let why = "mean lift coefficient C_L 4.7e17 is beyond a lifting surface's 2 pi: likely cause: …".to_string();
        st.on_event(done(vec![why.clone()]), Some(1));
        assert_eq!(st.error.as_deref(), Some(format!("warning: {why}").as_str()));
    }
}
