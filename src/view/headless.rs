//! `flapwing render`: run a case and write every K-th step as a PNG, offscreen, with
//! the window's scene code ([`scene`](crate::view::scene), [`render`](crate::view::render)).
//!
//! The case runs first (the frames are kept, a few MB even for long wakes), then the
//! camera is fitted to the last frame and the colour scales to all frames, so the
//! sequence is steady: no camera jumps, colours comparable from frame to frame.

use crate::case::Case;
use crate::case::WakeDisplay;
use crate::core::solver::Simulation;
use crate::output;
use crate::output::plot::Inset;
use crate::view::render::{Camera, Renderer, Target, headless_device};
use crate::view::scene::{Frame, Mesh, Scales, legend_bars};
use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Pixels (width, height).
    pub size: (u32, u32),
    /// Render every K-th step (the last step always).
    pub every: usize,
    /// `(azimuth_deg, elevation_deg, distance in root chords)`; `None` fits the view.
    pub camera: Option<(f32, f32, f32)>,
    /// Show progress bars (off in tests).
    pub progress: bool,
    /// Also write the frames as `animation.gif`.
    pub gif: bool,
    /// How the wake is drawn (`None`: as the case's `view.wake` says).
    pub wake: Option<WakeDisplay>,
    /// Draw the loads and means inset in each frame ([`plot::frame_inset`](crate::output::plot::frame_inset)).
    pub inset: bool,
}

/// One written frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameEntry {
    /// File name inside the output folder.
    pub file: String,
    /// The step drawn.
    pub step: usize,
    /// t/T of that step.
    pub t_over_t: f32,
    /// Wake panels drawn (full span).
    pub wake_panels: usize,
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// The case file rendered.
    pub case_file: String,
    /// The resolved case (every default written out).
    pub case: Case,
    /// Pixels `[width, height]`.
    pub size: [u32; 2],
    /// The camera used.
    pub camera: CameraEntry,
    /// The adapter that drew the frames.
    pub adapter: String,
    /// The colour scales (the legend's): |ΔCp|, |Γ/(U c)| and |ΔΓ|/(U c) drawn at
    /// full colour.
    pub colour_scales: ColourScales,
    /// How the wake was drawn (`view.wake` or `--wake`).
    pub wake: String,
    /// Frames, in order.
    pub frames: Vec<FrameEntry>,
    /// Seconds simulating.
    pub simulate_seconds: f64,
    /// Seconds drawing, reading back and writing PNG.
    pub render_seconds: f64,
    /// Frames per second of the drawing phase.
    pub frames_per_second: f64,
    /// `animation.gif` when it was written (`--gif`).
    pub animation: Option<String>,
    /// With `animation`: how long it shows each frame, in milliseconds, as stored (the
    /// time between frames, K steps of Δt, to the nearest 10 ms, GIF's unit, within
    /// 20 ms to 1 s).
    pub frame_delay_ms: Option<u32>,
}

/// The colour scales, as written in the manifest.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ColourScales {
    /// |ΔCp| on the wing drawn at full colour (98th percentile over every step).
    pub dcp: f32,
    /// |Γ/(U c)| in the wake drawn at full colour (98th percentile over the last wake).
    pub gamma: f32,
    /// Sheet strength |ΔΓ|/(U c) drawn at full colour and opacity (98th percentile
    /// of the last wake's panels).
    pub sheet: f32,
}

/// The camera, as written in the manifest.
#[derive(Clone, Debug, Serialize)]
pub struct CameraEntry {
    /// Azimuth (deg).
    pub azimuth_deg: f32,
    /// Elevation (deg).
    pub elevation_deg: f32,
    /// Distance (root chords).
    pub distance_chords: f32,
    /// Target (m, scene frame).
    pub target_m: [f32; 3],
}

/// Parse `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let parse = || -> Option<(u32, u32)> {
        let (w, h) = s.split_once(['x', 'X'])?;
        let (w, h) = (w.trim().parse().ok()?, h.trim().parse().ok()?);
        (w > 0 && h > 0 && w <= 8192 && h <= 8192).then_some((w, h))
    };
    let said = crate::case::cut(&format!("{s:?}"), 40);
    parse().with_context(|| format!("--size {said}: expected WIDTHxHEIGHT, each 1..=8192, e.g. 1280x720"))
}

/// Parse `azimuth,elevation,distance` (degrees, degrees, root chords).
pub fn parse_camera(s: &str) -> Result<(f32, f32, f32)> {
    let v: Vec<f32> = s.split(',').map(|x| x.trim().parse().unwrap_or(f32::NAN)).collect();
    match v[..] {
        [a, e, d] if a.is_finite() && (-90.0..=90.0).contains(&e) && d > 0.0 && d.is_finite() => Ok((a, e, d)),
        _ => bail!(
            "--camera {s:?}: expected AZIMUTH,ELEVATION,DISTANCE (degrees, degrees in -90..90, root chords > 0), \
             e.g. -140,28,12"
        ),
    }
}

/// Run `case` and write the frames and `manifest.json` into `out`.
pub fn render(case_file: &Path, case: &Case, out: &Path, opts: &RenderOptions) -> Result<Manifest> {
    let params = case.resolve()?;
    let every = opts.every.max(1);
    let (device, queue, info) = headless_device()?;
    let started = Instant::now();
    let mut sim = Simulation::new(params);
    let steps = sim.params().time.steps;
    let bar = progress(opts.progress, steps as u64, "simulate");
    let mut frames = vec![Frame::capture(&sim)];
    // The wing's colour scale from every step, drawn or not, so that it does not
    // depend on `--every` (and matches the window's, which has every step).
    let mut dcp = frames[0].wing_dcp.clone();
    while !sim.is_done() {
        sim.advance().with_context(|| format!("{}: simulation failed", case_file.display()))?;
        if sim.step() % every == 0 || sim.is_done() {
            let frame = Frame::capture(&sim);
            dcp.extend_from_slice(&frame.wing_dcp);
            frames.push(frame);
        } else {
            dcp.extend(Frame::wing_dcp_of(&sim));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let simulate_seconds = started.elapsed().as_secs_f64();

    let last = frames.last().context("no frames")?;
    let mut camera = Camera::fit(last, &Frame::swept_wing(&sim), 0.0, opts.size.0 as f32 / opts.size.1.max(1) as f32);
    let wake = opts.wake.unwrap_or(case.view.wake);
    if let Some((az, el, d)) = opts.camera {
        camera.azimuth_deg = az;
        camera.elevation_deg = el;
        camera.distance_m = d * last.chord_m;
    }
    let scales = Scales::from_values(dcp, Some(last));
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let delay_ms = frame_delay_ms(sim.params().dt_s(), every);
    let mut gif = if opts.gif { Some(Animation::create(&out.join(ANIMATION), delay_ms)?) } else { None };
    let inset = opts.inset.then(|| {
        let period = sim.params().period_s();
        let loads = sim.history().iter().skip(1).map(|l| [l.t_s / period, l.cl, l.ct, l.cp]).collect();
        let t = &sim.params().time;
        let average_from = t.average_from as f64 / t.steps_per_period.max(1) as f64;
        Inset { loads, average_from, means: means_text(&sim.means()) }
    });
    let mut renderer = Renderer::new(&device);
    let target = Target::new(&device, opts.size);
    let bar = progress(opts.progress, frames.len() as u64, "render");
    let started = Instant::now();
    let mut entries = Vec::with_capacity(frames.len());
    for (k, frame) in frames.iter().enumerate() {
        renderer.upload(&device, &queue, &Mesh::build(frame, scales, wake, camera.eye().into()));
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        renderer.render(&queue, &mut enc, &target, &camera);
        queue.submit([enc.finish()]);
        let mut img = frame_image(target.read_rgba(&device, &queue)?, frame, scales, wake)?;
        if let Some(inset) = &inset {
            crate::output::plot::frame_inset(&mut img, inset, f64::from(frame.t_over_t))?;
        }
        if let Some(g) = gif.as_mut() {
            g.push(&img)?;
        }
        let png = encode_png(&img)?;
        let file = format!("frame_{k:05}.png");
        output::write_atomic(&out.join(&file), &png)
            .with_context(|| format!("{}: cannot write", out.join(&file).display()))?;
        entries.push(FrameEntry { file, step: frame.step, t_over_t: frame.t_over_t, wake_panels: frame.wake_panels() });
        bar.inc(1);
    }
    if let Some(g) = gif.take() {
        g.finish()?;
    }
    bar.finish_and_clear();
    let render_seconds = started.elapsed().as_secs_f64();
    let manifest = Manifest {
        case_file: case_file.display().to_string(),
        case: case.clone(),
        size: [target.size.0, target.size.1],
        camera: CameraEntry {
            azimuth_deg: camera.azimuth_deg,
            elevation_deg: camera.elevation_deg,
            distance_chords: camera.distance_m / last.chord_m,
            target_m: camera.target_m,
        },
        adapter: format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type),
        colour_scales: ColourScales { dcp: scales.dcp, gamma: scales.gamma, sheet: scales.sheet },
        wake: wake.name().to_string(),
        frames_per_second: entries.len() as f64 / render_seconds.max(1e-9),
        frames: entries,
        simulate_seconds,
        render_seconds,
        animation: opts.gif.then(|| ANIMATION.to_string()),
        frame_delay_ms: opts.gif.then_some(delay_ms),
    };
    // The manifest last: a folder with a manifest is complete.
    output::write_atomic(&out.join("manifest.json"), serde_json::to_string_pretty(&manifest)?.as_bytes())
        .with_context(|| format!("{}: cannot write", out.join("manifest.json").display()))?;
    Ok(manifest)
}

/// A rendered frame as PNG bytes, with its colour legend (ΔCp and Γ/(U c) at
/// `scales`, as in the window) and its time written in: the `render` command's frames
/// and the window's exported ones.
pub fn frame_png(img: image::RgbaImage, frame: &Frame, scales: Scales, wake: WakeDisplay) -> Result<Vec<u8>> {
    encode_png(&frame_image(img, frame, scales, wake)?)
}

/// A rendered frame with its colour legend (as `wake` colours the wake) and its time
/// written in.
pub fn frame_image(
    mut img: image::RgbaImage,
    frame: &Frame,
    scales: Scales,
    wake: WakeDisplay,
) -> Result<image::RgbaImage> {
    let legend = legend_bars(scales, wake);
    crate::view::legend::frame_legend(&mut img, &legend, &format!("t/T = {:.3}, step {}", frame.t_over_t, frame.step))?;
    Ok(img)
}

/// The means as a frame's inset writes them.
pub fn means_text(m: &crate::core::loads::Means<f64>) -> String {
    format!(
        "cycle means  CL {:.3}  CT {:.3}  CP {:.3}  \u{3b7} {}",
        m.cl,
        m.ct,
        m.cp,
        crate::output::efficiency_text(m.ct, m.cp, m.efficiency)
    )
}

/// The animation's file name in a frames folder.
pub const ANIMATION: &str = "animation.gif";

/// How long an animation shows each frame when frames are `every` steps of `dt_s`
/// apart: the case's own time, in milliseconds, to the nearest 10 ms (a GIF stores
/// hundredths of a second), kept within 20 ms (browsers show shorter GIF delays as
/// 100 ms) and 1 s.
pub fn frame_delay_ms(dt_s: f64, every: usize) -> u32 {
    let cs = dt_s * every.max(1) as f64 * 100.0;
    if cs.is_finite() { cs.round().clamp(2.0, 100.0) as u32 * 10 } else { 100 }
}

/// An animated GIF written frame by frame (looping), for slides and web pages: each
/// frame quantised to 256 colours (NeuQuant, `image`'s GIF encoder).
pub struct Animation {
    encoder: image::codecs::gif::GifEncoder<std::io::BufWriter<std::fs::File>>,
    delay: image::Delay,
    path: std::path::PathBuf,
}

impl Animation {
    /// Start `path`, each frame shown `delay_ms`.
    pub fn create(path: &Path, delay_ms: u32) -> Result<Self> {
        let file = std::fs::File::create(path).with_context(|| format!("{}: cannot write", path.display()))?;
        // Speed 10 of 1..30: a 1280x720 frame in about a tenth of a second.
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
        encoder.set_repeat(image::codecs::gif::Repeat::Infinite).context("GIF encoding failed")?;
        let delay = image::Delay::from_numer_denom_ms(delay_ms, 1);
        Ok(Self { encoder, delay, path: path.to_path_buf() })
    }

    /// Add a frame.
    pub fn push(&mut self, img: &image::RgbaImage) -> Result<()> {
        let frame = image::Frame::from_parts(img.clone(), 0, 0, self.delay);
        self.encoder.encode_frame(frame).with_context(|| format!("{}: GIF encoding failed", self.path.display()))
    }

    /// Write the end of the file, and check that it arrived whole (the encoder writes
    /// its trailer, and flushes, when dropped, without reporting errors).
    pub fn finish(self) -> Result<()> {
        use std::io::{Read, Seek, SeekFrom};
        let path = self.path;
        drop(self.encoder);
        let mut last = [0u8];
        std::fs::File::open(&path)
            .and_then(|mut f| f.seek(SeekFrom::End(-1)).and_then(|_| f.read_exact(&mut last)))
            .with_context(|| format!("{}: cannot read back", path.display()))?;
        if last[0] != 0x3B {
            bail!("{}: was not written whole (no GIF trailer)", path.display());
        }
        Ok(())
    }
}

/// PNG bytes of an RGBA image (fast compression: a 1280x720 frame in a few ms).
pub fn encode_png(img: &image::RgbaImage) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgba8)
    .context("PNG encoding failed")?;
    Ok(bytes)
}

fn progress(show: bool, len: u64, what: &str) -> ProgressBar {
    if show { output::progress(len, what) } else { ProgressBar::hidden() }
}
