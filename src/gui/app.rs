//! The window: eframe (winit + egui + egui-wgpu) around the panels of [`ui`], the
//! solver thread of [`worker`](crate::gui::worker) and the 3D scene of [`render`](crate::view::render).
//!
//! Each frame: read the worker's events and newest snapshot, draw the panels (they
//! return actions), carry out the actions, and draw the scene into a texture that the
//! central panel shows. The scene is redrawn only when what it shows changed (a new
//! step, the camera, the panel's size), so a paused window costs nothing.

use crate::case::Case;
use crate::gui::ui::{self, Action, UiState};
use crate::gui::worker::{Command, Event, RunState, Snapshot, Worker};
use crate::output;
use crate::view::headless::{encode_png, frame_png};
use crate::view::render::{Camera, Renderer, Target};
use crate::view::scene::{Frame, Mesh, Scales, diverging, scale_label};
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
    texture: egui::TextureId,
}

/// The PNG export of the last cycle, one frame per UI frame.
struct Export {
    dir: PathBuf,
    frames: Vec<Arc<Frame>>,
    next: usize,
    target: Option<Target>,
}

/// Frame-time measurement (`--measure`).
struct Measure {
    until: Instant,
    change_at: Instant,
    changed: Option<(Instant, u64)>,
    first_new_frame_s: Option<f64>,
    new_cycle_done_s: Option<f64>,
    intervals: Vec<f64>,
    /// Wake panels shown at each interval's end.
    panels: Vec<usize>,
    ui_seconds: Vec<f64>,
    scene_seconds: Vec<f64>,
    last: Option<Instant>,
    max_wake_panels: usize,
    reported: bool,
}

/// What the 3D texture shows: design, step, camera, pixels, colour scales.
type DrawnKey = (u64, usize, Camera, (u32, u32), Scales);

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
}

impl App {
    /// Set up on the window's wgpu device and start the worker on `case`.
    pub fn new(cc: &eframe::CreationContext<'_>, case: Case, path: &str, options: Options) -> Result<Self> {
        let ctx = cc.egui_ctx.clone();
        let worker = Worker::spawn(case.clone(), Arc::new(move || ctx.request_repaint()))
            .context("cannot start the solver thread")?;
        let gpu = cc.wgpu_render_state.as_ref().map(|rs| {
            let target = Target::new(&rs.device, (640, 480));
            let texture =
                rs.renderer.write().register_native_texture(&rs.device, &target.color_view, wgpu::FilterMode::Linear);
            Gpu {
                device: rs.device.clone(),
                queue: rs.queue.clone(),
                egui_renderer: Arc::clone(&rs.renderer),
                renderer: Renderer::new(&rs.device),
                target,
                texture,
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
            st: UiState::new(case, path),
            snap: None,
            camera: None,
            fitted: 0,
            user_moved: false,
            drawn_panels: 0,
            gpu,
            scales: Scales { dcp: 1.0, gamma: 1.0 },
            drawn: None,
            loop_clock: now,
            export: None,
            options,
            measure,
            started: now,
            screenshot_requested: false,
            screenshot: Arc::default(),
        })
    }

    /// The newest snapshot the window has read.
    pub fn snapshot(&self) -> Option<&Arc<Snapshot>> {
        self.snap.as_ref()
    }

    /// The panels' state (the design being edited, errors, playback).
    pub fn ui_state(&self) -> &UiState {
        &self.st
    }

    /// Make `case` the design and run it, as loading a file does (the view is
    /// fitted again, the shown step follows the run, old errors and gradients go).
    pub fn set_case(&mut self, case: Case) {
        self.st.case = case.clone();
        self.st.committed = case.clone();
        self.st.view = None;
        self.st.error = None;
        self.st.gradient = None;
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
                    let text = self.st.case.to_toml_string();
                    match output::write_atomic(&path, text.as_bytes()) {
                        Ok(()) => self.st.status = format!("saved {}", path.display()),
                        Err(e) => self.st.error = Some(format!("{}: cannot write: {e}", path.display())),
                    }
                }
                Action::Load(path) => match Case::load(&path, &[]) {
                    Ok(case) => {
                        self.set_case(case);
                        self.st.status = format!("loaded {}", path.display());
                    }
                    Err(e) => self.st.error = Some(e.to_string()),
                },
                Action::Export(dir) => self.start_export(dir),
                Action::StopOptimizing => self.worker.stop_optimizing(),
                Action::ResetCamera => {
                    self.camera = None;
                    self.user_moved = false;
                }
            }
        }
    }

    fn start_export(&mut self, dir: PathBuf) {
        if self.gpu.is_none() || self.camera.is_none() {
            self.st.error = Some("export needs the 3D view, and this window has no GPU device".into());
            return;
        }
        let Some(s) = &self.snap else { return };
        let spp = s.steps_per_period.max(1);
        let last = s.step();
        // The last period, its first instant once (t/T = 0 and 1 are the same phase).
        let first = last.saturating_sub(spp - 1);
        let Some(frames) = s.frames.get(first..=last).filter(|f| !f.is_empty()).map(<[_]>::to_vec) else {
            self.st.error = Some("nothing to export yet: no step has been computed".into());
            return;
        };
        if let Err(e) = std::fs::create_dir_all(&dir) {
            self.st.error = Some(format!("{}: cannot create: {e}", dir.display()));
            return;
        }
        self.st.status = format!("exporting {} frames to {}", frames.len(), dir.display());
        self.export = Some(Export { dir, frames, next: 0, target: None });
    }

    fn export_one(&mut self) {
        let (Some(ex), Some(gpu), Some(cam)) = (self.export.as_mut(), self.gpu.as_mut(), self.camera) else {
            self.export = None;
            return;
        };
        let Some(frame) = ex.frames.get(ex.next) else {
            self.st.status = format!("exported {} frames to {}", ex.frames.len(), ex.dir.display());
            self.export = None;
            self.drawn = None;
            return;
        };
        let target = ex.target.get_or_insert_with(|| Target::new(&gpu.device, (1280, 720)));
        gpu.renderer.upload(&gpu.device, &gpu.queue, &Mesh::build(frame, self.scales));
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("export") });
        gpu.renderer.render(&gpu.queue, &mut enc, target, &cam);
        gpu.queue.submit([enc.finish()]);
        let path = ex.dir.join(format!("frame_{:05}.png", ex.next));
        let written =
            target.read_rgba(&gpu.device, &gpu.queue).and_then(|img| frame_png(img, frame, self.scales)).and_then(
                |png| output::write_atomic(&path, &png).with_context(|| format!("{}: cannot write", path.display())),
            );
        if let Err(e) = written {
            self.st.error = Some(format!("export stopped: {e:#}"));
            self.export = None;
        } else {
            ex.next += 1;
        }
        self.drawn = None;
    }

    /// The step to show: the chosen one, the loop through the last cycle, or the newest.
    fn shown(&self, s: &Snapshot) -> usize {
        let last = s.step();
        if let Some(v) = self.st.view {
            return v.min(last);
        }
        if self.st.loop_cycle && s.state == RunState::Done {
            let spp = s.steps_per_period.max(1);
            // One period, each phase once (t/T = 0 and 1 coincide).
            let first = last.saturating_sub(spp - 1);
            // About two seconds per cycle.
            let per = 2.0 / spp as f64;
            let k = (self.loop_clock.elapsed().as_secs_f64() / per) as usize % (last - first + 1).max(1);
            return first + k;
        }
        last
    }

    fn viewport(&mut self, ui: &mut egui::Ui, shown: Option<usize>) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let Some(s) = self.snap.clone() else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "starting...",
                egui::FontId::proportional(18.0),
                ui.visuals().text_color(),
            );
            return;
        };
        let Some(frame) = shown.and_then(|k| s.frames.get(k)) else { return };
        // Fit once per design (room for the whole run's wake), unless the user moved the view.
        if self.camera.is_none() || (self.fitted != s.generation && !self.user_moved) {
            self.camera = Some(Camera::fit(frame, s.wake_length_m as f32));
            self.fitted = s.generation;
        }
        if let Some(cam) = self.camera.as_mut() {
            let d = response.drag_delta();
            if response.dragged_by(egui::PointerButton::Primary) {
                cam.orbit(d.x, d.y);
                self.user_moved = true;
            } else if response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
            {
                cam.pan(d.x, d.y, rect.height());
                self.user_moved = true;
            }
            if response.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    cam.zoom((scroll * 0.003).exp());
                    self.user_moved = true;
                }
            }
        }
        if response.double_clicked() {
            self.camera = None;
            self.user_moved = false;
            ui.ctx().request_repaint();
            return;
        }
        let Some(gpu) = self.gpu.as_mut() else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no GPU device: 3D view off",
                egui::FontId::proportional(16.0),
                ui.visuals().text_color(),
            );
            return;
        };
        let Some(cam) = self.camera else { return };
        let ppp = ui.ctx().pixels_per_point();
        let size = ((rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32);
        if gpu.target.size != size {
            gpu.target = Target::new(&gpu.device, size);
            gpu.egui_renderer.write().update_egui_texture_from_wgpu_texture(
                &gpu.device,
                &gpu.target.color_view,
                wgpu::FilterMode::Linear,
                gpu.texture,
            );
            self.drawn = None;
        }
        let key = (s.generation, frame.step, cam, size, self.scales);
        if self.drawn != Some(key) {
            let t0 = Instant::now();
            gpu.renderer.upload(&gpu.device, &gpu.queue, &Mesh::build(frame, self.scales));
            let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("scene") });
            gpu.renderer.render(&gpu.queue, &mut enc, &gpu.target, &cam);
            gpu.queue.submit([enc.finish()]);
            self.drawn = Some(key);
            if let Some(m) = self.measure.as_mut() {
                m.scene_seconds.push(t0.elapsed().as_secs_f64());
            }
        }
        self.drawn_panels = frame.wake_panels();
        ui.painter().image(
            gpu.texture,
            rect,
            egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            egui::Color32::WHITE,
        );
        legend(ui, rect, self.scales);
        ui.painter().text(
            rect.left_top() + egui::vec2(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            format!("t/T = {:.3}   flapping {:+.1}°   step {}", frame.t_over_t, frame.flap_deg, frame.step),
            egui::FontId::proportional(14.0),
            egui::Color32::from_gray(30),
        );
        if let Some(e) = &s.error {
            ui.painter().text(
                rect.center_top() + egui::vec2(0.0, 30.0),
                egui::Align2::CENTER_TOP,
                format!("solver failure: {e}"),
                egui::FontId::proportional(15.0),
                egui::Color32::from_rgb(190, 20, 20),
            );
        }
    }

    fn measure_tick(&mut self, ctx: &egui::Context, ui_seconds: f64) {
        let Some(m) = self.measure.as_mut() else { return };
        let now = Instant::now();
        if let Some(last) = m.last {
            m.intervals.push((now - last).as_secs_f64());
            m.panels.push(self.drawn_panels);
        }
        m.last = Some(now);
        m.ui_seconds.push(ui_seconds);
        ctx.request_repaint();
        if let Some(s) = &self.snap {
            m.max_wake_panels = m.max_wake_panels.max(s.frames.last().map_or(0, |f| f.wake_panels()));
            let idle = self.options.measure_idle;
            match m.changed {
                None if now >= m.change_at && !idle => {
                    // A knot release: the first twist knot (or amplitude) moves by 5°.
                    let mut case = self.st.case.clone();
                    let t = &mut case.morphing.twist1;
                    if let Some(k) = t.knots_deg.as_mut() {
                        k[0] += 5.0;
                    } else {
                        t.amplitude_deg = Some(t.amplitude_deg.unwrap_or(0.0) + 5.0);
                        t.phase_deg.get_or_insert(90.0);
                    }
                    let _ = self.worker.send(Command::SetCase(Box::new(case)));
                    m.changed = Some((now, s.generation));
                }
                Some((t0, g)) if s.generation > g => {
                    if m.first_new_frame_s.is_none() && s.step() >= 1 {
                        m.first_new_frame_s = Some((now - t0).as_secs_f64());
                    }
                    if m.new_cycle_done_s.is_none() && s.state == RunState::Done {
                        m.new_cycle_done_s = Some((now - t0).as_secs_f64());
                    }
                }
                _ => {}
            }
            // Keep the worker busy: rerun the design when it is done (before the change).
            if s.state == RunState::Done && m.changed.is_none() && !idle {
                let _ = self.worker.send(Command::Reset);
            }
        }
        if now >= m.until {
            let stats = |v: &[f64]| {
                let mut v = v.to_vec();
                v.sort_by(f64::total_cmp);
                let q = |p: f64| v.get(((v.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(f64::NAN);
                serde_json::json!({"n": v.len(), "median_ms": 1e3 * q(0.5), "p90_ms": 1e3 * q(0.9), "max_ms": 1e3 * q(1.0)})
            };
            let secs = (now - self.started).as_secs_f64();
            // Frames that showed at least 90 % of the longest wake.
            let long: Vec<f64> = m
                .intervals
                .iter()
                .zip(&m.panels)
                .filter(|(_, p)| 10 * **p >= 9 * m.max_wake_panels)
                .map(|(t, _)| *t)
                .collect();
            let report = serde_json::json!({
                "frames": m.intervals.len() + 1,
                "seconds": secs,
                "frames_per_second": m.intervals.len() as f64 / m.intervals.iter().sum::<f64>().max(1e-9),
                "frame_interval": stats(&m.intervals),
                "ui_cpu": stats(&m.ui_seconds),
                "scene_draw": stats(&m.scene_seconds),
                "long_wake_frame_interval": stats(&long),
                "release_to_first_new_frame_s": m.first_new_frame_s,
                "release_to_recomputed_cycle_s": m.new_cycle_done_s,
                "max_wake_panels": m.max_wake_panels,
            });
            if !m.reported {
                m.reported = true;
                println!("{}", serde_json::to_string_pretty(&report).unwrap_or_default());
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn screenshot_tick(&mut self, ui: &mut egui::Ui) {
        let Some((path, after)) = self.options.screenshot.clone() else { return };
        let image = self.screenshot.lock().ok().and_then(|mut s| s.take());
        if let Some(img) = image {
            let [w, h] = img.size;
            let bytes: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_array()).collect();
            let result = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
                .context("screenshot: wrong pixel count")
                .and_then(|i| encode_png(&i))
                .and_then(|png| {
                    output::write_atomic(&path, &png).with_context(|| format!("{}: cannot write", path.display()))
                });
            match result {
                Ok(()) => eprintln!("screenshot {}x{} written to {}", w, h, path.display()),
                Err(e) => eprintln!("error: {e:#}"),
            }
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        } else if !self.screenshot_requested && self.started.elapsed() >= after {
            self.screenshot_requested = true;
            let slot = Arc::clone(&self.screenshot);
            let ctx = ui.ctx().clone();
            ui.ctx().request_screenshot(move |img| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(img);
                }
                ctx.request_repaint();
            });
        }
        ui.ctx().request_repaint_after(Duration::from_millis(50));
    }
}

/// The colour legend: ΔCp on the wing, Γ/(U c) in the wake.
fn legend(ui: &egui::Ui, rect: egui::Rect, scales: Scales) {
    let painter = ui.painter_at(rect);
    let h = 140.0;
    let font = egui::FontId::proportional(12.0);
    let ink = egui::Color32::from_gray(30);
    for (i, (name, s)) in [("wing ΔCp", scales.dcp), ("wake Γ/(U c)", scales.gamma)].into_iter().enumerate() {
        let x = rect.right() - 130.0 + 62.0 * i as f32;
        let top = rect.top() + 40.0;
        let n = 32;
        for k in 0..n {
            let v = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
            let [r, g, b] = diverging(v);
            let c = egui::Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8);
            let y0 = top + h * k as f32 / n as f32;
            painter.rect_filled(
                egui::Rect::from_min_size(egui::pos2(x, y0), egui::vec2(14.0, h / n as f32 + 0.5)),
                0.0,
                c,
            );
        }
        painter.text(egui::pos2(x + 7.0, top - 4.0), egui::Align2::CENTER_BOTTOM, name, font.clone(), ink);
        painter.text(
            egui::pos2(x + 17.0, top),
            egui::Align2::LEFT_TOP,
            format!("+{}", scale_label(s)),
            font.clone(),
            ink,
        );
        painter.text(egui::pos2(x + 17.0, top + h * 0.5), egui::Align2::LEFT_CENTER, "0", font.clone(), ink);
        painter.text(
            egui::pos2(x + 17.0, top + h),
            egui::Align2::LEFT_BOTTOM,
            format!("-{}", scale_label(s)),
            font.clone(),
            ink,
        );
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let t0 = Instant::now();
        for e in self.worker.events() {
            match e {
                Event::Finished { means, seconds, .. } => {
                    self.loop_clock = Instant::now();
                    self.st.status = format!(
                        "run done in {seconds:.2} s: CL {:.4}  CT {:.4}  CP {:.4}  efficiency {:.4}",
                        means.cl, means.ct, means.cp, means.efficiency
                    );
                }
                Event::Failed { message, .. } => self.st.error = Some(message),
                Event::Warning(message) => {
                    self.st.error = Some(message);
                    self.st.gradient_pending = false;
                    self.st.optimizing = None;
                }
                // The job goes on: the window stays busy.
                Event::Notice(message) => self.st.error = Some(message),
                Event::Gradient { generation, gradients, seconds } => {
                    self.st.gradient_pending = false;
                    self.st.status = format!("gradient of {} variables in {seconds:.2} s", gradients.variables.len());
                    // A gradient of a design replaced meanwhile is not drawn on the new one.
                    if self.snap.as_ref().is_none_or(|s| s.generation == generation) {
                        self.st.gradient = Some((generation, *gradients));
                    }
                }
                Event::OptimizerStep { evaluation, of, efficiency, violation } => {
                    self.st.optimizing = Some((evaluation, of, efficiency, violation));
                }
                Event::Optimized { case, efficiency, baseline, feasible, status } => {
                    self.st.optimizing = None;
                    self.st.committed = (*case).clone();
                    self.st.case = *case;
                    self.st.view = None;
                    self.st.gradient = None;
                    self.st.optimized = Some(format!(
                        "optimized: efficiency {efficiency:.4} (baseline {baseline:.4}), {} ({status}); now running it",
                        if feasible { "feasible" } else { "INFEASIBLE: least-violating design" }
                    ));
                }
            }
        }
        let snap = self.worker.latest();
        if let Some(s) = &snap
            && self.snap.as_ref().is_none_or(|old| old.generation != s.generation || old.frames.len() != s.frames.len())
        {
            // Colour scales over the whole run, so colours compare from step to step.
            self.scales = Scales::of(s.frames.iter().map(|f| f.as_ref()));
        }
        self.snap = snap;
        let snap = self.snap.clone();
        let shown = snap.as_deref().map(|s| self.shown(s));
        let mut actions = ui::shortcuts(ui.ctx(), &mut self.st, snap.as_deref());
        egui::Panel::left("controls").default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("flapwing");
                if let Some(e) = &self.st.error {
                    ui.colored_label(egui::Color32::from_rgb(190, 20, 20), format!("Error: {e}"));
                    if ui.small_button("dismiss").clicked() {
                        self.st.error = None;
                    }
                }
                if !self.st.status.is_empty() {
                    ui.label(&self.st.status);
                }
                ui.separator();
                actions.extend(ui::playback(ui, &mut self.st, snap.as_deref()));
                egui::CollapsingHeader::new("Case").default_open(true).show(ui, |ui| {
                    actions.extend(ui::parameters(ui, &mut self.st));
                });
                egui::CollapsingHeader::new("Morphing (bounds in red)").default_open(true).show(ui, |ui| {
                    actions.extend(ui::morphing(ui, &mut self.st));
                });
                egui::CollapsingHeader::new("Gradient and optimization").default_open(true).show(ui, |ui| {
                    actions.extend(ui::optimization(ui, &mut self.st));
                });
                egui::CollapsingHeader::new("Files").default_open(true).show(ui, |ui| {
                    actions.extend(ui::files(ui, &mut self.st));
                });
                ui.small("drag: orbit · right-drag: pan · wheel: zoom · double-click / C: fit view");
            });
        });
        egui::Panel::bottom("plots").default_size(220.0).resizable(true).show(ui, |ui| {
            ui::loads(ui, &mut self.st, snap.as_deref(), shown);
        });
        egui::CentralPanel::no_frame().show(ui, |ui| self.viewport(ui, shown));
        self.apply(actions);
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
