//! The export of the last cycle as PNG frames and a looping `animation.gif`: one frame
//! drawn and written per UI frame, so the window stays responsive.

use super::App;
use crate::output::plot::{Inset, frame_inset};
use crate::output::run_dir::{RunDir, RunDirError};
use crate::view::headless::{ANIMATION, Animation, encode_png, frame_delay_ms, frame_image, means_text};
use crate::view::render::Target;
use crate::view::scene::{Frame, Mesh};
use anyhow::Context;
use std::path::PathBuf;
use std::sync::Arc;

/// The PNG export of the last cycle, one frame per UI frame.
pub(super) struct Export {
    /// The frames' folder, moved into place once the last frame is written.
    pub(super) run: Option<RunDir>,
    pub(super) frames: Vec<Arc<Frame>>,
    pub(super) next: usize,
    pub(super) target: Option<Target>,
    /// The animation, each frame shown one time step of the case.
    pub(super) gif: Option<Animation>,
    pub(super) delay_ms: u32,
    /// The loads and means inset, if asked for.
    pub(super) inset: Option<Inset>,
}

impl App {
    pub(super) fn start_export(&mut self, dir: PathBuf) {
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
        // A folder that holds files (an earlier export) is kept: the frames go to the
        // first free DIR-NNN beside it.
        let run = match RunDir::at(&dir, false) {
            Err(RunDirError::Occupied { .. }) => {
                let parent = dir.parent().map_or_else(|| PathBuf::from("."), PathBuf::from);
                let name = dir.file_name().map_or_else(|| PathBuf::from("frames"), PathBuf::from);
                RunDir::fresh(&parent, &name.with_extension(""), "")
            }
            other => other,
        };
        let run = match run {
            Ok(run) => run,
            Err(e) => {
                self.st.error = Some(format!("export: {e}"));
                return;
            }
        };
        self.st.status = format!("exporting {} frames to {}", frames.len(), run.target().display());
        let delay_ms = frame_delay_ms(s.dt_s, 1);
        let inset = self.st.export_inset.then(|| Inset {
            loads: s.history.iter().skip(1).map(|r| [r.t_over_t, r.cl, r.ct, r.cp]).collect(),
            average_from: s.average_from as f64 / spp as f64,
            means: s.means.as_ref().map_or_else(|| "the run is not done: no means yet".into(), means_text),
        });
        self.export = Some(Export { run: Some(run), frames, next: 0, target: None, gif: None, delay_ms, inset });
    }

    pub(super) fn export_one(&mut self) {
        let (Some(ex), Some(gpu), Some(cam)) = (self.export.as_mut(), self.gpu.as_mut(), self.camera) else {
            self.export = None;
            return;
        };
        let (Some(frame), Some(run)) = (ex.frames.get(ex.next), ex.run.as_ref()) else {
            let count = ex.frames.len();
            if let Some(Err(e)) = ex.gif.take().map(Animation::finish) {
                // The folder is not committed: its private copy goes with the RunDir.
                self.st.error = Some(format!("export stopped: {e:#}"));
                self.export = None;
                return;
            }
            match ex.run.take().map(RunDir::commit) {
                Some(Ok(dir)) => {
                    self.st.status = format!("exported {count} frames and {ANIMATION} to {}", dir.display());
                }
                Some(Err(e)) => self.st.error = Some(format!("export: {e}")),
                None => {}
            }
            self.export = None;
            self.drawn = None;
            return;
        };
        let target = ex.target.get_or_insert_with(|| Target::new(&gpu.device, (1280, 720)));
        let wake = self.st.case.view.wake;
        gpu.renderer.upload(&gpu.device, &gpu.queue, &Mesh::build(frame, self.scales, wake, cam.eye().into()));
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("export") });
        gpu.renderer.render(&gpu.queue, &mut enc, target, &cam);
        gpu.queue.submit([enc.finish()]);
        let name = format!("frame_{:05}.png", ex.next);
        if ex.gif.is_none() {
            match Animation::create(&run.path().join(ANIMATION), ex.delay_ms) {
                Ok(g) => ex.gif = Some(g),
                Err(e) => {
                    self.st.error = Some(format!("export stopped: {e:#}"));
                    self.export = None;
                    return;
                }
            }
        }
        let gif = ex.gif.as_mut();
        let written = target
            .read_rgba(&gpu.device, &gpu.queue)
            .and_then(|img| frame_image(img, frame, self.scales, wake))
            .and_then(|mut img| {
                if let Some(inset) = &ex.inset {
                    frame_inset(&mut img, inset, f64::from(frame.t_over_t))?;
                }
                Ok(img)
            })
            .and_then(|img| {
                if let Some(g) = gif {
                    g.push(&img)?;
                }
                encode_png(&img)
            })
            .and_then(|png| run.write(&name, &png).context("cannot write"));
        if let Err(e) = written {
            self.st.error = Some(format!("export stopped: {e:#}"));
            self.export = None;
        } else {
            ex.next += 1;
            self.st.status =
                format!("exporting frame {} of {} to {}", ex.next, ex.frames.len(), run.target().display());
        }
        self.drawn = None;
    }
}
