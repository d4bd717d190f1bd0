//! The window: eframe (winit + egui + egui-wgpu) around the panels of [`ui`], the
//! solver thread of [`worker`](crate::gui::worker) and the 3D scene of [`render`](crate::view::render).
//!
//! Each frame: read the worker's events and newest snapshot, draw the panels (they
//! return actions), carry out the actions, and draw the scene into a texture that the
//! central panel shows. The scene is redrawn only when what it shows changed (a new
//! step, the camera, the panel's size), so a paused window costs nothing.

pub mod blit;
mod export;
mod measure;
mod viewport;

use export::Export;
use measure::Measure;

use crate::case::Case;
use crate::gui::ui::{self, Action, Reaction, UiState};
use crate::gui::worker::{Command, RunState, Snapshot, Worker};
use crate::output;
use crate::view::render::{Camera, Renderer, Target};
use crate::view::scene::Scales;
use anyhow::{Context, Result};
use eframe::egui;
use eframe::egui_wgpu;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How the window was asked to run.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Take a screenshot through egui after this long, write it here, then close.
    pub screenshot: Option<(PathBuf, Duration)>,
    /// Measure frame times for this long (the case rerun continuously, one design
    /// change half way), print them as JSON, then close.
    pub measure: Option<Duration>,
    /// Measure with the worker idle after its first run (the window's own cost).
    pub measure_idle: bool,
}

struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    renderer: Renderer,
    target: Target,
}

/// What the 3D texture shows: design, step, camera, pixels, colour scales, wake drawing.
type DrawnKey = (u64, usize, Camera, (u32, u32), Scales, crate::case::WakeDisplay);

/// The workbench.
pub struct App {
    worker: Worker,
    st: UiState,
    snap: Option<Arc<Snapshot>>,
    camera: Option<Camera>,
    fitted: u64,
    user_moved: bool,
    drawn_panels: usize,
    gpu: Option<Gpu>,
    scales: Scales,
    drawn: Option<DrawnKey>,
    loop_clock: Instant,
    export: Option<Export>,
    options: Options,
    measure: Option<Measure>,
    started: Instant,
    screenshot_requested: bool,
    screenshot: Arc<std::sync::Mutex<Option<Arc<egui::ColorImage>>>>,
    /// The design as the window opened it, or as it was last saved or loaded.
    saved: Case,
    /// A close was asked for with work that would be lost: the prompt is up.
    close_prompt: bool,
    /// A Load waiting for the user's word: the design has changes not saved.
    load_prompt: Option<PathBuf>,
    /// The user chose to close: the next close request goes through.
    closing: bool,
    /// The loads panel's height as the user last chose it (or its default): a window
    /// made small squeezes the panel, and growing the window gives this back.
    plots_wanted: f32,
    /// The loads panel's height in the last frame.
    plots_height: f32,
}

impl App {
    /// Set up on the window's wgpu device and start the worker on `case`.
    pub fn new(cc: &eframe::CreationContext<'_>, case: Case, path: &str, options: Options) -> Result<Self> {
        let ctx = cc.egui_ctx.clone();
        let worker = Worker::spawn(case.clone(), Arc::new(move || ctx.request_repaint()))
            .context("cannot start the solver thread")?;
        let gpu = cc.wgpu_render_state.as_ref().map(|rs| {
            let target = Target::new(&rs.device, (640, 480));
            let mut blit = blit::Blit::new(&rs.device, rs.target_format);
            blit.set_texture(&rs.device, &target.color_view);
            rs.renderer.write().callback_resources.insert(blit);
            Gpu {
                device: rs.device.clone(),
                queue: rs.queue.clone(),
                egui_renderer: Arc::clone(&rs.renderer),
                renderer: Renderer::new(&rs.device),
                target,
            }
        });
        let now = Instant::now();
        let measure = options.measure.map(|d| Measure {
            until: now + d,
            change_at: now + d / 2,
            changed: None,
            first_new_frame_s: None,
            new_cycle_done_s: None,
            intervals: Vec::new(),
            panels: Vec::new(),
            ui_seconds: Vec::new(),
            scene_seconds: Vec::new(),
            last: None,
            max_wake_panels: 0,
            reported: false,
        });
        Ok(Self {
            worker,
            saved: case.clone(),
            st: UiState::new(case, path),
            snap: None,
            camera: None,
            fitted: 0,
            user_moved: false,
            drawn_panels: 0,
            gpu,
            scales: Scales { dcp: 1.0, gamma: 1.0, sheet: 1.0 },
            drawn: None,
            loop_clock: now,
            export: None,
            options,
            measure,
            started: now,
            screenshot_requested: false,
            screenshot: Arc::default(),
            close_prompt: false,
            load_prompt: None,
            plots_wanted: PLOTS_HEIGHT,
            plots_height: 0.0,
            closing: false,
        })
    }

    /// What closing the window now would lose, in words: the design's changes since
    /// it was opened, saved or loaded, and a running optimization's result.
    pub fn unsaved(&self) -> Vec<String> {
        let mut lost = Vec::new();
        if self.st.case != self.saved {
            lost.push(format!("the design has changes not saved to {}", self.st.case_path));
        }
        if self.st.optimizing.is_some() {
            lost.push("an optimization is running, and its result would be lost".into());
        }
        lost
    }

    /// A close request (the window's close button, Alt+F4): with nothing to lose, or
    /// once the user chose, it goes through; else it is held and the prompt asks.
    /// Screenshots and measurements close themselves, without asking.
    fn on_close_request(&mut self, ctx: &egui::Context) {
        if !ctx.input(|i| i.viewport().close_requested()) {
            return;
        }
        let automatic = self.options.screenshot.is_some() || self.options.measure.is_some();
        if self.closing || automatic || self.unsaved().is_empty() {
            return;
        }
        ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
        self.close_prompt = true;
    }

    /// The prompt: save and close, close anyway, or keep working.
    fn ask_before_closing(&mut self, ctx: &egui::Context) {
        if !self.close_prompt {
            return;
        }
        let lost = self.unsaved();
        if lost.is_empty() {
            // Saved (or the optimization ended) meanwhile: nothing is lost any more.
            self.close_prompt = false;
            return;
        }
        let mut chosen = None;
        egui::Modal::new(egui::Id::unique("close prompt")).show(ctx, |ui| {
            ui.heading("Close flapwing?");
            for l in &lost {
                ui.label(format!("{}{}.", l[..1].to_uppercase(), &l[1..]));
            }
            ui.horizontal(|ui| {
                if ui.button(format!("Save to {} and close", self.st.case_path)).clicked() {
                    chosen = Some(CloseChoice::Save);
                }
                if ui.button("Close without saving").clicked() {
                    chosen = Some(CloseChoice::Discard);
                }
                if ui.button("Keep working").clicked() {
                    chosen = Some(CloseChoice::Keep);
                }
            });
        });
        match chosen {
            Some(CloseChoice::Save) => {
                self.apply(vec![Action::Save(PathBuf::from(&self.st.case_path))]);
                // A save that failed leaves its error in the status bar and the prompt up.
                if self.st.case == self.saved {
                    self.close_now(ctx);
                }
            }
            Some(CloseChoice::Discard) => self.close_now(ctx),
            Some(CloseChoice::Keep) => self.close_prompt = false,
            None => {}
        }
    }

    /// The prompt before a Load would replace a design with changes not saved: load
    /// anyway, or keep working (as closing asks).
    fn ask_before_loading(&mut self, ctx: &egui::Context) {
        let Some(path) = self.load_prompt.clone() else { return };
        if self.st.case == self.saved {
            self.load_prompt = None;
            self.load(&path);
            return;
        }
        let mut chosen = None;
        egui::Modal::new(egui::Id::unique("load prompt")).show(ctx, |ui| {
            ui.heading(format!("Load {}?", path.display()));
            ui.label(format!("The design has changes not saved to {}; loading replaces them.", self.st.case_path));
            ui.horizontal(|ui| {
                if ui.button("Load without saving").clicked() {
                    chosen = Some(true);
                }
                if ui.button("Keep working").clicked() {
                    chosen = Some(false);
                }
            });
        });
        match chosen {
            Some(true) => {
                self.load_prompt = None;
                self.load(&path);
            }
            Some(false) => self.load_prompt = None,
            None => {}
        }
    }

    /// Load `path` as the design (saved as it is on disk).
    fn load(&mut self, path: &std::path::Path) {
        match Case::load(path, &[]) {
            Ok(case) => {
                self.saved = case.clone();
                self.set_case(case);
                self.st.status = format!("loaded {}", path.display());
            }
            Err(e) => self.st.error = Some(e.to_string()),
        }
    }

    fn close_now(&mut self, ctx: &egui::Context) {
        self.close_prompt = false;
        self.closing = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// The newest snapshot the window has read.
    pub fn snapshot(&self) -> Option<&Arc<Snapshot>> {
        self.snap.as_ref()
    }

    /// The loads panel's height in the last frame (points).
    pub fn plots_height(&self) -> f32 {
        self.plots_height
    }

    /// The panels' state (the design being edited, errors, playback).
    pub fn ui_state(&self) -> &UiState {
        &self.st
    }

    /// The UI state, to change (as a user's typing would).
    pub fn ui_state_mut(&mut self) -> &mut UiState {
        &mut self.st
    }

    /// Make `case` the design and run it, as loading a file does (the view is
    /// fitted again, the shown step follows the run, old errors and gradients go).
    pub fn set_case(&mut self, case: Case) {
        self.st.case = case.clone();
        self.st.committed = case.clone();
        self.st.view = None;
        self.st.error = None;
        self.st.gradient = None;
        // What was waiting or refused belonged to the design replaced.
        self.st.large = None;
        self.st.invalid.clear();
        self.st.optimized = None;
        self.camera = None;
        self.user_moved = false;
        if let Err(e) = self.worker.send(Command::SetCase(Box::new(case))) {
            self.st.error = Some(e);
        }
    }

    fn apply(&mut self, actions: Vec<Action>) {
        for a in actions {
            match a {
                Action::Worker(c) => {
                    if let Err(e) = self.worker.send(c) {
                        self.st.error = Some(e);
                    }
                }
                Action::Save(path) => {
                    // A design the case check rejects is not written (the file would
                    // not open again): the last good one, the one that runs, is, and
                    // the panels keep the rejected edit to fix.
                    let rejected = self.st.case.resolve().err();
                    let design = if rejected.is_some() { self.st.committed.clone() } else { self.st.case.clone() };
                    match output::write_atomic(&path, design.to_toml_string().as_bytes()) {
                        Ok(()) => {
                            self.st.status = format!("saved {}", path.display());
                            self.st.saved_at = Some(Instant::now());
                            if let Some(e) = rejected {
                                self.st.error = Some(format!(
                                    "saved the last good design (the one running) to {}, not the edit: {e}",
                                    path.display()
                                ));
                            }
                            self.saved = design;
                        }
                        Err(e) => self.st.error = Some(format!("{}: cannot write: {e}", path.display())),
                    }
                }
                // With changes not saved, the user says first (`ask_before_loading`).
                Action::Load(path) if self.st.case != self.saved => self.load_prompt = Some(path),
                Action::Load(path) => self.load(&path),
                Action::Export(dir) => self.start_export(dir),
                Action::StopOptimizing => self.worker.stop_optimizing(),
                Action::ResetCamera => {
                    self.camera = None;
                    self.user_moved = false;
                }
            }
        }
    }
}

impl eframe::App for App {
    /// The panels' colour: the side and bottom panels are drawn without a fill (see
    /// `panel_frame`), over this.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let t0 = Instant::now();
        self.on_close_request(&ui.ctx().clone());
        for e in self.worker.events() {
            let current = self.snap.as_ref().map(|s| s.generation);
            if self.st.on_event(e, current) == Reaction::RunDone {
                self.loop_clock = Instant::now();
            }
        }
        let snap = self.worker.latest();
        if let Some(s) = &snap
            && self.snap.as_ref().is_none_or(|old| old.generation != s.generation || old.frames.len() != s.frames.len())
        {
            // Colour scales over the whole run, so colours compare from step to step.
            self.scales = Scales::of(s.frames.iter().map(|f| f.as_ref()));
            // A gradient of another design (one computed while an edit waited) goes.
            if self.st.gradient.as_ref().is_some_and(|(g, _)| *g != s.generation) {
                self.st.gradient = None;
            }
        }
        self.snap = snap;
        let snap = self.snap.clone();
        let shown = snap.as_deref().map(|s| self.shown(s));
        let mut actions = ui::shortcuts(ui.ctx(), &mut self.st, snap.as_deref(), shown);
        let frame = panel_frame(ui.style());
        // Every message in one place, below everything: nothing above the controls
        // appears or goes, so nothing moves under the pointer.
        egui::Panel::bottom("status").frame(frame).exact_size(26.0).show(ui, |ui| {
            actions.extend(ui::status_bar(ui, &mut self.st, snap.as_deref()));
        });
        // A fixed width: a wider line (a long number, a constraint's name) must not
        // widen the panel and move the 3D view and the plot under the pointer.
        egui::Panel::left("controls").frame(frame).exact_size(SIDE_PANEL_WIDTH).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("flapwing");
                ui.separator();
                actions.extend(ui::playback(ui, &mut self.st, snap.as_deref(), shown));
                // The headers say when the design is locked; a fixed id keeps each
                // open or closed as its title changes.
                let case = ui::design_header("Case", &self.st);
                egui::CollapsingHeader::new(case).id_salt("case").default_open(true).show(ui, |ui| {
                    actions.extend(ui::parameters(ui, &mut self.st));
                });
                let morphing = ui::design_header("Morphing (bounds in red)", &self.st);
                egui::CollapsingHeader::new(morphing).id_salt("morphing").default_open(true).show(ui, |ui| {
                    actions.extend(ui::morphing(ui, &mut self.st));
                });
                egui::CollapsingHeader::new("Gradient and optimization").default_open(true).show(ui, |ui| {
                    actions.extend(ui::optimization(ui, &mut self.st));
                });
                egui::CollapsingHeader::new("Files").default_open(true).show(ui, |ui| {
                    actions.extend(ui::files(ui, &mut self.st));
                });
            });
        });
        // egui keeps a panel's size as a small window squeezed it; unless a button is
        // down (the user dragging its edge), the panel takes back the height the user
        // chose as far as the window allows, the 3D view keeping PLOTS_ROOM.
        let dragging = ui.input(|i| i.pointer.any_down());
        let floor = if dragging { 0.0 } else { self.plots_wanted.min(ui.available_height() - PLOTS_ROOM) };
        // And a window made too small squeezes the panel (down to PLOTS_MIN) before
        // the 3D view goes below PLOTS_ROOM: egui alone keeps the panel's height.
        let ceiling = (ui.available_height() - PLOTS_ROOM).max(PLOTS_MIN);
        let plots = egui::Panel::bottom("plots")
            .frame(frame)
            .default_size(PLOTS_HEIGHT)
            .min_size(floor.max(PLOTS_MIN).min(ceiling))
            .max_size(ceiling)
            .resizable(true)
            .show(ui, |ui| {
                ui::loads(ui, &mut self.st, snap.as_deref(), shown);
            });
        let height = plots.response.rect.height();
        // A change while a button is down is the user's (a window's resize is not).
        if dragging && (height - self.plots_height).abs() > 0.5 {
            self.plots_wanted = height;
        }
        self.plots_height = height;
        egui::CentralPanel::no_frame().show(ui, |ui| self.viewport(ui, shown));
        self.apply(actions);
        self.ask_before_closing(&ui.ctx().clone());
        self.ask_before_loading(&ui.ctx().clone());
        if self.export.is_some() {
            self.export_one();
            ui.ctx().request_repaint();
        }
        if snap.as_ref().is_some_and(|s| s.state == RunState::Done) && self.st.loop_cycle && self.st.view.is_none() {
            ui.ctx().request_repaint_after(Duration::from_millis(30));
        }
        self.screenshot_tick(ui);
        self.measure_tick(ui.ctx(), t0.elapsed().as_secs_f64());
    }
}

/// The close prompt's answers.
enum CloseChoice {
    Save,
    Discard,
    Keep,
}

/// The controls' width in points.
pub const SIDE_PANEL_WIDTH: f32 = 360.0;
/// The loads panel's default height (points).
const PLOTS_HEIGHT: f32 = 220.0;
/// The least height the loads panel is given back after a squeeze (points).
const PLOTS_MIN: f32 = 60.0;
/// The height the 3D view keeps when the loads panel takes back its height (points).
const PLOTS_ROOM: f32 = 160.0;

/// A side or bottom panel's frame without its fill: the window is cleared to the
/// panel colour instead ([`App::clear_color`]), so a software rasterizer does not
/// shade and blend a third of the window's pixels twice a frame.
fn panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(egui::Color32::TRANSPARENT)
}

/// Open the window on `case` (blocking until it closes).
pub fn run(case: Case, path: &str, options: Options) -> Result<()> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size(window_size()).with_title("flapwing"),
        renderer: eframe::Renderer::Wgpu,
        // Dithering costs a noise evaluation per pixel in a software rasterizer, and
        // nothing here has gradients that band.
        dithering: false,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            surface: egui_wgpu::SurfaceConfig::LOW_LATENCY,
            ..Default::default()
        },
        ..Default::default()
    };
    let path = path.to_string();
    eframe::run_native(
        "flapwing",
        native,
        Box::new(move |cc| {
            let app = App::new(cc, case, &path, options)
                .map_err(|e| -> Box<dyn std::error::Error + Send + Sync> { e.into() })?;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

/// Window size in points: `FLAPWING_WINDOW=WxH` (default 1280x800; for measuring how
/// the frame time scales with the pixels).
fn window_size() -> [f32; 2] {
    std::env::var("FLAPWING_WINDOW")
        .ok()
        .and_then(|s| crate::view::headless::parse_size(&s).ok())
        .map_or([1280.0, 800.0], |(w, h)| [w as f32, h as f32])
}
