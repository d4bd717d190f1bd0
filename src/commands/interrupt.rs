//! Ctrl-C and SIGTERM. A command that checks [`interrupted`] between its steps (it
//! called [`polled`]) ends itself and keeps what it can; any other is ended by the
//! handler at once, which first removes every results folder not yet committed. A
//! second signal ends the process at once, unless it comes within half a second of
//! the first: `timeout -s INT` signals its command and then the command's whole
//! process group, so one interrupt arrives twice.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

static POLLED: AtomicBool = AtomicBool::new(false);
static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static FIRST: OnceLock<Instant> = OnceLock::new();

/// Signals this close after the first are the same interrupt.
const ECHO: Duration = Duration::from_millis(500);

/// The exit code of an interrupted run (128 + SIGINT, as a shell reports it).
pub const EXIT_CODE: i32 = 130;

/// Install the handler (once, in `main`).
pub fn install() {
    let handled = ctrlc::set_handler(|| {
        if POLLED.load(Ordering::SeqCst) {
            let first = !INTERRUPTED.swap(true, Ordering::SeqCst);
            let at = *FIRST.get_or_init(Instant::now);
            if first || at.elapsed() < ECHO {
                return;
            }
        }
        let _no_commit = flapwing::output::run_dir::abandon_all();
        tell!("error: interrupted: nothing was written");
        std::process::exit(EXIT_CODE);
    });
    if let Err(e) = handled {
        tell!("warning: no interrupt handler ({e}); Ctrl-C ends the run without cleaning up");
    }
}

/// This command checks [`interrupted`] and ends itself.
pub fn polled() {
    POLLED.store(true, Ordering::SeqCst);
}

/// Whether Ctrl-C or SIGTERM came.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Pass the interrupt on to the child process `pid`, which ends as its command does on
/// Ctrl-C. (From a terminal or `timeout`, the child's process group may have had the
/// same signal already; the two arrive within [`ECHO`] of each other, one interrupt
/// to the child.)
pub fn forward(pid: u32) {
    #[cfg(unix)]
    if let Ok(pid) = i32::try_from(pid) {
        use nix::sys::signal::{Signal, kill};
        let _ = kill(nix::unistd::Pid::from_raw(pid), Signal::SIGINT);
    }
    #[cfg(not(unix))]
    let _ = pid;
}

/// The error of a run that was interrupted (main exits with [`EXIT_CODE`] on it).
#[derive(Debug, thiserror::Error)]
#[error("interrupted{0}")]
pub struct Interrupted(pub String);
