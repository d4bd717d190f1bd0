//! PNG line charts (plotters, drawn into memory, encoded with `image`), for the
//! paper's figures: sensitivities per step (Figs 10–12), and an optimum's schedules
//! and loads against the flapping angle (Figs 13, 15, 16, 18, 19).

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// One curve or set of points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Draw as markers rather than a line.
    pub markers: bool,
    /// Draw a marker at each point on the line too.
    pub dots: bool,
}

impl Series {
    /// A line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, markers: false, dots: false }
    }
    /// A line with a marker at each point (samples, not a curve).
    pub fn line_with_dots(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, markers: false, dots: true }
    }
    /// Markers.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, markers: true, dots: false }
    }
}

/// One panel of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

pub(crate) fn font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT).is_ok()
    });
    if ok { Ok(()) } else { Err(anyhow!("the plot font could not be loaded")) }
}

fn range(series: &[Series], pick: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter().map(&pick))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12 * lo.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// Draw `panels` in a grid of `cols` columns, each `panel_size` pixels, into `path`.
pub fn figure(path: &Path, panels: &[Panel], cols: usize, panel_size: (u32, u32)) -> Result<()> {
    font()?;
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (panel_size.0 * cols as u32, panel_size.1 * rows as u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas) {
            let (x0, x1) = range(&panel.series, |p| p.0);
            let (y0, y1) = range(&panel.series, |p| p.1);
            let mut chart = ChartBuilder::on(&area)
                .caption(&panel.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
            for (k, s) in panel.series.iter().enumerate() {
                let c = COLOURS[k % COLOURS.len()];
                let pts = s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite());
                if s.dots {
                    chart
                        .draw_series(pts.clone().map(|p| Circle::new(p, 4, c.filled())))
                        .map_err(|e| anyhow!("plot: {e}"))?;
                }
                let drawn = if s.markers {
                    chart.draw_series(pts.map(|p| Circle::new(p, 3, c.filled())))
                } else if s.dots {
                    // Samples: a missing one (not finite) leaves a gap in the line.
                    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                    for &(x, y) in &s.points {
                        match runs.last_mut() {
                            Some(run) if x.is_finite() && y.is_finite() => run.push((x, y)),
                            _ => runs.push(Vec::new()),
                        }
                    }
                    let segments = runs.into_iter().filter(|r| r.len() > 1);
                    chart.draw_series(segments.map(|r| PathElement::new(r, c.stroke_width(2))))
                } else {
                    chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))
                };
                drawn
                    .map_err(|e| anyhow!("plot: {e}"))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
        }
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("plot: buffer size")?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).context("PNG encoding failed")?;
    crate::output::write_atomic(path, &bytes).with_context(|| format!("{}: cannot write", path.display()))
}

/// What a frame's inset shows ([`frame_inset`]): the loads of every computed step,
/// the averaging window and the means.
#[cfg(feature = "gui")]
#[derive(Clone, Debug, Default)]
pub struct Inset {
    /// (t/T, C_L, C_T, C_P) of each step from step 1.
    pub loads: Vec<[f64; 4]>,
    /// t/T where the averaging window starts.
    pub average_from: f64,
    /// The means in words ("means CL 1.405  CT 1.756  CP 6.608  η 0.266").
    pub means: String,
}

/// Draw `inset` in the bottom left of a 3D frame: C_L, C_T and C_P against t/T on a
/// white card, the y range the averaging window's (the impulsive start clipped, as in
/// the window's plot), `t_now` marked, the means written above it. An image too
/// small for it is left as it is.
#[cfg(feature = "gui")]
pub fn frame_inset(img: &mut image::RgbaImage, inset: &Inset, t_now: f64) -> Result<()> {
    let (w, h) = img.dimensions();
    let (iw, ih) = ((w as f64 * 0.34) as u32, (h as f64 * 0.3) as u32);
    if iw < 200 || ih < 100 || inset.loads.len() < 2 {
        return Ok(());
    }
    font()?;
    let (x0, y0) = (10u32, h - ih - 10);
    // The card: the frame's pixels under it lightened, so the scene still shows.
    let mut buf: Vec<u8> = Vec::with_capacity((iw * ih * 3) as usize);
    for y in y0..y0 + ih {
        for x in x0..x0 + iw {
            let p = img.get_pixel(x, y).0;
            buf.extend(p[..3].iter().map(|&c| (255.0 - 0.12 * (255.0 - c as f64)) as u8));
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (iw, ih)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| anyhow!("frame inset: {e}");
        let t_end = inset.loads.last().map_or(1.0, |r| r[0]);
        let window: Vec<&[f64; 4]> = inset.loads.iter().filter(|r| r[0] >= inset.average_from - 1e-9).collect();
        let rows: Vec<&[f64; 4]> = if window.len() >= 2 { window } else { inset.loads.iter().collect() };
        let (lo, hi) = rows
            .iter()
            .flat_map(|r| r[1..].iter().copied())
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo < hi { (lo, hi) } else { (-1.0, 1.0) };
        let pad = 0.1 * (hi - lo);
        // The caption in the largest size from 13 px down to 9 that fits the card (a
        // 640-pixel frame's card is 217 wide), else without its "cycle means" prefix.
        let fits = |text: &str, size: u32| {
            root.estimate_text_size(text, &TextStyle::from(("sans-serif", size).into_font()))
                .is_ok_and(|(tw, _)| tw + 12 <= iw)
        };
        let short = inset.means.trim_start_matches("cycle means").trim_start();
        let (caption, size) = (9..=13)
            .rev()
            .map(|s| (inset.means.as_str(), s))
            .chain((9..=13).rev().map(|s| (short, s)))
            .find(|(t, s)| fits(t, *s))
            .unwrap_or((short, 9));
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", size))
            .margin(6)
            .x_label_area_size(22)
            .y_label_area_size(36)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t/T")
            .label_style(("sans-serif", 11))
            .light_line_style(TRANSPARENT)
            .x_labels(6)
            .y_labels(4)
            .draw()
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(inset.average_from, lo - pad), (t_end, hi + pad)],
                RGBColor(120, 160, 255).mix(0.15).filled(),
            )))
            .map_err(err)?;
        for (k, name) in ["CL", "CT", "CP"].into_iter().enumerate() {
            let c = COLOURS[(k + 1) % COLOURS.len()];
            let pts = inset.loads.iter().map(|r| (r[0], r[k + 1])).filter(|(_, y)| y.is_finite());
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], c.stroke_width(2)));
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(t_now, lo - pad), (t_now, hi + pad)],
                BLACK.stroke_width(1),
            )))
            .map_err(err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(err)?;
        root.present().map_err(|e| anyhow!("frame inset: {e}"))?;
    }
    for (k, rgb) in buf.chunks_exact(3).enumerate() {
        let (x, y) = (x0 + k as u32 % iw, y0 + k as u32 / iw);
        img.put_pixel(x, y, image::Rgba([rgb[0], rgb[1], rgb[2], 255]));
    }
    Ok(())
}
