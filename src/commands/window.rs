//! `flapwing gui` (the main job: the workbench window) and `flapwing render` (headless
//! PNG frames). Both need the `gui` feature; built without it they say so.

use std::path::PathBuf;

/// `flapwing gui`'s arguments.
#[derive(clap::Args)]
pub struct GuiArgs {
    /// The case to open: a TOML file or a shipped case's name (default paper-k0.75).
    case: Option<PathBuf>,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Take a screenshot of the window through egui after --after seconds, write it
    /// here as PNG, then close.
    #[arg(long, value_name = "PNG")]
    screenshot: Option<PathBuf>,
    /// Seconds before the screenshot.
    #[arg(long, default_value_t = 5.0, requires = "screenshot")]
    after: f64,
    /// Measure for this many seconds (the case rerun continuously, one design change
    /// half way), print frame times and the edit-to-new-frame latency as JSON, close.
    #[arg(long, value_name = "SECONDS")]
    measure: Option<f64>,
    /// With --measure: leave the worker idle after its first run (the window's own cost).
    #[arg(long, requires = "measure")]
    idle: bool,
}

impl Default for GuiArgs {
    /// `flapwing` alone: the default case, no screenshot, no measurement.
    fn default() -> Self {
        Self { case: None, set: Vec::new(), screenshot: None, after: 5.0, measure: None, idle: false }
    }
}

/// `flapwing render`'s arguments.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The case: a TOML file, or a shipped case's name (`flapwing cases`).
    case: PathBuf,
    /// Override a key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output folder (default: a fresh runs/<case>-render-NNN).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the folder --out names if it holds files (as simulate --force).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    budget: super::Budget,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Write one frame every K steps (and the last step).
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// AZIMUTH,ELEVATION,DISTANCE (deg, deg, root chords); default: fitted to the wake.
    /// (A value may start with a minus sign: `--camera -140,28,12`.)
    #[arg(long, allow_hyphen_values = true)]
    camera: Option<String>,
    /// Also write the frames as an animated, looping animation.gif (each frame shown
    /// for the case's time between frames, K steps of Δt, within 20 ms to 1 s).
    #[arg(long)]
    gif: bool,
    /// How to draw the wake (default: the case's `view.wake`, "sheet").
    #[arg(long, value_enum, value_name = "MODE")]
    wake: Option<flapwing::case::WakeDisplay>,
    /// Draw an inset in each frame: C_L, C_T, C_P against t/T with the frame's instant
    /// marked, and the cycle means.
    #[arg(long)]
    inset: bool,
}

#[cfg(feature = "gui")]
pub use with_gui::{gui, render};

#[cfg(not(feature = "gui"))]
pub use without_gui::{gui, render};

#[cfg(not(feature = "gui"))]
mod without_gui {
    use super::{GuiArgs, RenderArgs};
    use anyhow::{Result, bail};

    /// What a build without the window says.
    const NO_GUI: &str = "this flapwing was built without the `gui` feature (cargo build --no-default-features); \
                          build it with the default features for the window and headless frames";

    /// The window is not in this build: one clear error.
    pub fn gui(_: GuiArgs) -> Result<()> {
        bail!("gui: {NO_GUI}")
    }

    /// Headless frames are not in this build: one clear error.
    pub fn render(_: RenderArgs) -> Result<()> {
        bail!("render: {NO_GUI}")
    }
}

#[cfg(feature = "gui")]
mod with_gui {
    use super::super::open;
    use super::{GuiArgs, RenderArgs};
    use anyhow::{Context, Result, bail};
    use flapwing::gui::app::Options;
    use flapwing::output::run_dir::RunDir;
    use flapwing::view::headless;
    use std::time::Duration;

    /// The case the workbench opens by default (shipped: built into the binary).
    const DEFAULT_CASE: &str = "paper-k0.75";

    /// The main job: the workbench window. Where no display exists it says so and
    /// renders the case headless instead (`flapwing render`).
    pub fn gui(args: GuiArgs) -> Result<()> {
        let seconds = |flag: &str, s: f64| {
            if s.is_finite() && (0.0..=86_400.0).contains(&s) {
                Ok(Duration::from_secs_f64(s))
            } else {
                Err(anyhow::anyhow!("{flag} {s}: expected seconds in 0..=86400"))
            }
        };
        let options = Options {
            screenshot: args.screenshot.map(|p| seconds("--after", args.after).map(|d| (p, d))).transpose()?,
            measure: args.measure.map(|m| seconds("--measure", m.max(0.1))).transpose()?,
            measure_idle: args.idle,
        };
        // No case named: the shipped one, even where the window saved a file of its
        // name here (`paper-k0.75.toml`, the default save path).
        let (loaded, path) = match &args.case {
            Some(case) => open(case, &args.set)?,
            None => flapwing::cases::open_shipped(DEFAULT_CASE, &args.set)?,
        };
        let has_display = std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
        if !has_display {
            // A screenshot or a measurement is of the window: without one, refuse
            // rather than render frames and report success.
            let wanted = [(options.screenshot.is_some(), "--screenshot"), (options.measure.is_some(), "--measure")];
            if let Some((_, flag)) = wanted.iter().find(|(asked, _)| *asked) {
                bail!(
                    "{flag} needs the window, and there is no display (neither DISPLAY nor WAYLAND_DISPLAY is \
                     set): run it under Xvfb (`xvfb-run flapwing gui … {flag} …`)"
                );
            }
            let sets: String = args.set.iter().map(|s| format!(" --set '{s}'")).collect();
            tell!(
                "note: no display (neither DISPLAY nor WAYLAND_DISPLAY is set), so the window cannot open.\n\
                 note: rendering the case headless instead: `flapwing render {}{sets} --out DIR` writes PNG \
                 frames (run under Xvfb, e.g. `xvfb-run flapwing`, for the window).",
                path.display()
            );
            let args = RenderArgs {
                case: path,
                set: args.set,
                out: None,
                force: false,
                budget: super::super::Budget::default(),
                size: "1280x720".into(),
                every: 1,
                camera: None,
                gif: false,
                wake: None,
                inset: false,
            };
            return render(args);
        }
        flapwing::gui::app::run(loaded, &path.display().to_string(), options)
            .context("use `flapwing render CASE --out DIR` for headless PNG frames")
    }

    /// Run the case offscreen; write its frames and `manifest.json`; print a summary.
    pub fn render(args: RenderArgs) -> Result<()> {
        let (case, path) = open(&args.case, &args.set)?;
        let path = path.as_path();
        let size = headless::parse_size(&args.size)?;
        let camera = args.camera.as_deref().map(headless::parse_camera).transpose()?;
        if args.every == 0 {
            bail!("--every 0: must be at least 1");
        }
        super::super::within_budget(path, &case.resolve()?, 0, args.budget)?;
        let run = RunDir::new(args.out.as_deref(), path, "-render", args.force)?;
        let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let opts = headless::RenderOptions {
            size,
            every: args.every,
            camera,
            progress,
            gif: args.gif,
            wake: args.wake,
            inset: args.inset,
        };
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
            // Mesa's Vulkan device-select layer probes for a Wayland display while
            // the adapters are listed, and libwayland reports the missing runtime
            // folder on stderr itself ("error: …", though nothing failed).
            tell!(
                "note: Mesa's Vulkan layer may print \"XDG_RUNTIME_DIR is invalid or not set\" below: \
                 harmless here (NODEVICE_SELECT=1 silences it)."
            );
        }
        let m = headless::render(path, &case, run.path(), &opts)?;
        let dir = run.commit()?;
        say!(
            "{}: {} frames {}x{} on {} (simulate {:.2} s, render {:.2} s = {:.1} frames/s) -> {}",
            path.display(),
            m.frames.len(),
            m.size[0],
            m.size[1],
            m.adapter,
            m.simulate_seconds,
            m.render_seconds,
            m.frames_per_second,
            dir.display()
        )?;
        Ok(())
    }
}
