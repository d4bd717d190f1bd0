//! The `flapwing` command line: parse, dispatch, map errors to one line and an exit code.
//! Each subcommand is a module of [`commands`] with its arguments and its work.

#[macro_use]
mod commands;

use clap::{Parser, Subcommand};
use commands::{check, converge, gradient, optimize, simulate, study, sweep, window};

/// Unsteady vortex-lattice workbench for flapping-wing design.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    pub(crate) command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: prints a one-line summary, writes summary.json, history.csv, wing.vtp, wake.vtp and case.toml.
    Simulate(simulate::Args),
    /// Gradients of the cycle means (and KS) with respect to the morphing design variables.
    Gradient(gradient::Args),
    /// Maximise propulsive efficiency under lift, thrust and deflection constraints (SLSQP).
    Optimize(optimize::Args),
    /// Run a table of the paper (row 1 simulated, rows 2–6 optimized, each warm-started
    /// from the optima before it) and write table.csv and table.md beside the paper's.
    Study(study::Args),
    /// Run a case at two or more resolutions (panels and time step refined together)
    /// and extrapolate its means to zero spacing, with an error estimate for each.
    Converge(converge::Args),
    /// Validate a case and print its resolved parameters.
    Check(check::Args),
    /// Open the workbench window on a case (default: the paper's k = 0.75 case).
    Gui(window::GuiArgs),
    /// List the shipped cases (each command takes a shipped case's name for CASE).
    Cases,
    /// Run a case offscreen and write every K-th step as PNG plus manifest.json.
    Render(window::RenderArgs),
    /// Run a sweep file's points (a grid or a zip of case keys) here N at a time or as
    /// a Slurm job array, resumable; collect them into results.csv, results.md and maps.
    Sweep(sweep::Args),
}

impl Command {
    /// Arguments the parser takes one by one but that do not go together: one line
    /// naming them, or `Ok` (checked before a command runs, and on a sweep's `args`
    /// before its points run).
    fn check_together(&self) -> Result<(), String> {
        match self {
            Command::Gradient(a) => a.check_together(),
            Command::Optimize(a) => a.check_together(),
            _ => Ok(()),
        }
    }
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => exit_on_argument_error(e),
    };
    if let Some(Err(said)) = cli.command.as_ref().map(Command::check_together) {
        tell!("error: {said}");
        std::process::exit(1);
    }
    commands::interrupt::install();
    if let Err(e) = dispatch(cli.command) {
        tell!("error: {e:#}");
        let interrupted = e.downcast_ref::<commands::interrupt::Interrupted>().is_some();
        std::process::exit(if interrupted { commands::interrupt::EXIT_CODE } else { 1 });
    }
}

/// Run one command (`None`: the window).
fn dispatch(command: Option<Command>) -> anyhow::Result<()> {
    match command {
        Some(Command::Cases) => commands::list_cases(),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Check(args)) => check::run(args),
        Some(Command::Converge(args)) => converge::run(args),
        Some(Command::Study(args)) => study::run(args),
        Some(Command::Optimize(args)) => optimize::run(args),
        Some(Command::Gradient(args)) => gradient::run(args),
        Some(Command::Gui(args)) => window::gui(args),
        None => window::gui(window::GuiArgs::default()),
        Some(Command::Render(args)) => window::render(args),
        Some(Command::Sweep(args)) => sweep::run(args),
    }
}

/// `--help` and `--version` print as clap prints them (exit 0); a wrong argument is one
/// line on stderr and exit 1, as every other error.
fn exit_on_argument_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        e.exit();
    }
    let said = commands::one_line(&e);
    tell!("error: {said} (flapwing help lists the commands, flapwing help COMMAND the arguments)");
    std::process::exit(1);
}
