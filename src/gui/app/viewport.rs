//! The 3D view: which step it shows, the camera under the pointer, the scene drawn
//! into a texture only when what it shows changed, and its colour legend.

use super::App;
use super::blit::{self, Blit};
use crate::gui::worker::{RunState, Snapshot};
use crate::view::render::{Camera, Target};
use crate::view::scene::{Frame, LegendBar, Mesh, legend_bars};
use eframe::egui;
use std::time::Instant;

impl App {
    /// The step to show: the chosen one, the loop through the last cycle, or the newest.
    pub(super) fn shown(&self, s: &Snapshot) -> usize {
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

    /// The central panel: the 3D scene of step `shown` with its legend and caption,
    /// the camera driven by the pointer (drag to orbit, right or middle drag to pan,
    /// scroll to zoom, double-click to refit).
    pub(super) fn viewport(&mut self, ui: &mut egui::Ui, shown: Option<usize>) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let Some(s) = self.snap.clone() else {
            centred(ui, rect, "starting...", 18.0);
            return;
        };
        let Some(frame) = shown.and_then(|k| s.frames.get(k)) else { return };
        // Fit once per design (room for the whole run's wake), unless the user moved the view.
        if self.camera.is_none() || (self.fitted != s.generation && !self.user_moved) {
            self.camera =
                Some(Camera::fit(frame, &s.sweep, s.wake_length_m as f32, rect.width() / rect.height().max(1.0)));
            self.fitted = s.generation;
        }
        self.camera_input(ui, &response, rect);
        if response.double_clicked() {
            self.camera = None;
            self.user_moved = false;
            ui.ctx().request_repaint();
            return;
        }
        if self.gpu.is_none() {
            centred(ui, rect, "no GPU device: 3D view off", 16.0);
            return;
        }
        if self.draw_scene(ui, rect, s.generation, frame).is_none() {
            return;
        }
        self.drawn_panels = frame.wake_panels();
        ui.painter().add(blit::shape(rect));
        legend(ui, rect, &legend_bars(self.scales, self.st.case.view.wake));
        ui.painter().text(
            rect.left_top() + egui::vec2(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            format!("t/T = {:.3}   flapping {:+.1}°   step {}", frame.t_over_t, frame.flap_deg, frame.step),
            egui::FontId::proportional(14.0),
            egui::Color32::from_gray(30),
        );
        ui.painter().text(
            rect.left_bottom() + egui::vec2(8.0, -6.0),
            egui::Align2::LEFT_BOTTOM,
            "drag: orbit · right-drag: pan · wheel: zoom · double-click / C: fit view",
            egui::FontId::proportional(12.0),
            egui::Color32::from_gray(90),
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

    /// Orbit, pan and zoom the camera by the pointer over the panel.
    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response, rect: egui::Rect) {
        let Some(cam) = self.camera.as_mut() else { return };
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

    /// Draw `frame` into the scene texture (sized to the panel) unless what it shows is
    /// unchanged; `None` without a GPU device or a camera.
    fn draw_scene(&mut self, ui: &egui::Ui, rect: egui::Rect, generation: u64, frame: &Frame) -> Option<()> {
        let gpu = self.gpu.as_mut()?;
        let cam = self.camera?;
        let ppp = ui.ctx().pixels_per_point();
        let size = ((rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32);
        if gpu.target.size != size {
            gpu.target = Target::new(&gpu.device, size);
            if let Some(blit) = gpu.egui_renderer.write().callback_resources.get_mut::<Blit>() {
                blit.set_texture(&gpu.device, &gpu.target.color_view);
            }
            self.drawn = None;
        }
        let wake = self.st.case.view.wake;
        let key = (generation, frame.step, cam, size, self.scales, wake);
        if self.drawn != Some(key) {
            let t0 = Instant::now();
            gpu.renderer.upload(&gpu.device, &gpu.queue, &Mesh::build(frame, self.scales, wake, cam.eye().into()));
            let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("scene") });
            gpu.renderer.render(&gpu.queue, &mut enc, &gpu.target, &cam);
            gpu.queue.submit([enc.finish()]);
            self.drawn = Some(key);
            if let Some(m) = self.measure.as_mut() {
                m.scene_seconds.push(t0.elapsed().as_secs_f64());
            }
        }
        Some(())
    }
}

/// `text` in the middle of the panel.
fn centred(ui: &egui::Ui, rect: egui::Rect, text: &str, size: f32) {
    ui.painter().text(
        rect.center(),
        egui::Align2::CENTER_CENTER,
        text,
        egui::FontId::proportional(size),
        ui.visuals().text_color(),
    );
}

/// The colour legend: ΔCp on the wing, then what colours the wake; each bar drawn in
/// thin horizontal strips (smooth, no gaps).
fn legend(ui: &egui::Ui, rect: egui::Rect, bars: &[LegendBar]) {
    let painter = ui.painter_at(rect);
    let h = 140.0;
    let font = egui::FontId::proportional(12.0);
    let ink = egui::Color32::from_gray(30);
    let step = crate::view::scene::LEGEND_STEP;
    let left = rect.right() - 68.0 - step * (bars.len() as f32 - 1.0);
    for (i, bar) in bars.iter().enumerate() {
        let x = left + step * i as f32;
        let top = rect.top() + 40.0;
        let n = 70;
        let mut mesh = egui::Mesh::default();
        for k in 0..n {
            let [r, g, b] = bar.colour((k as f32 + 0.5) / n as f32);
            let c = egui::Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8);
            let y0 = top + h * k as f32 / n as f32;
            mesh.add_colored_rect(egui::Rect::from_min_size(egui::pos2(x, y0), egui::vec2(14.0, h / n as f32)), c);
        }
        painter.add(mesh);
        painter.text(egui::pos2(x + 7.0, top - 4.0), egui::Align2::CENTER_BOTTOM, bar.name, font.clone(), ink);
        let [hi, mid, lo] = bar.labels();
        painter.text(egui::pos2(x + 17.0, top), egui::Align2::LEFT_TOP, hi, font.clone(), ink);
        painter.text(egui::pos2(x + 17.0, top + h * 0.5), egui::Align2::LEFT_CENTER, mid, font.clone(), ink);
        painter.text(egui::pos2(x + 17.0, top + h), egui::Align2::LEFT_BOTTOM, lo, font.clone(), ink);
    }
}
