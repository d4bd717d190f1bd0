//! The window's measurement and screenshot modes (`flapwing gui --measure`,
//! `--screenshot`).

use super::App;
use crate::gui::worker::{Command, RunState};
use crate::output;
use crate::view::headless::encode_png;
use anyhow::Context;
use eframe::egui;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Frame-time measurement (`--measure`).
pub(super) struct Measure {
    pub(super) until: Instant,
    pub(super) change_at: Instant,
    pub(super) changed: Option<(Instant, u64)>,
    pub(super) first_new_frame_s: Option<f64>,
    pub(super) new_cycle_done_s: Option<f64>,
    pub(super) intervals: Vec<f64>,
    /// Wake panels shown at each interval's end.
    pub(super) panels: Vec<usize>,
    pub(super) ui_seconds: Vec<f64>,
    pub(super) scene_seconds: Vec<f64>,
    pub(super) last: Option<Instant>,
    pub(super) max_wake_panels: usize,
    pub(super) reported: bool,
}

impl App {
    pub(super) fn measure_tick(&mut self, ctx: &egui::Context, ui_seconds: f64) {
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

    pub(super) fn screenshot_tick(&mut self, ui: &mut egui::Ui) {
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
