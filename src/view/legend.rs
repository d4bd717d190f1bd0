//! The colour legend drawn into a rendered frame (headless PNGs, the window's export).

use super::scene::{LEGEND_STEP, LegendBar};
use crate::output::plot::font;
use anyhow::{Result, anyhow};
use plotters::prelude::*;

/// Draw the colour legend of a 3D frame onto `img` (as the window's, top right): one
/// bar per `(name, magnitude)` on the diverging map, `+m` at the top, 0, `−m` at the
/// bottom; and `caption` (the time) at the top left. Bars and text are drawn over
/// the frame; an image too small for them is left as it is.
pub fn frame_legend(img: &mut image::RgbaImage, bars: &[LegendBar], caption: &str) -> Result<()> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let (w, h) = img.dimensions();
    // 140 pixels tall as in the window, shorter in a small frame.
    let (bar_h, step) = ((h as i32 - 60).min(140), LEGEND_STEP as i32);
    let left = w as i32 - 68 - step * (bars.len() as i32 - 1);
    if left < 8 || bar_h < 40 {
        return Ok(());
    }
    font()?;
    let top = 40;
    let mut buf: Vec<u8> = img.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let ink = RGBColor(30, 30, 30);
        let text = |size: i32, pos: (HPos, VPos)| {
            TextStyle::from(("sans-serif", size).into_font()).color(&ink).pos(Pos::new(pos.0, pos.1))
        };
        let err = |e: DrawingAreaErrorKind<_>| anyhow!("frame legend: {e}");
        // Smaller in a narrow frame, where the 16-pixel caption would reach the bar names.
        let caption_size = if w < 360 { 12 } else { 16 };
        root.draw_text(caption, &text(caption_size, (HPos::Left, VPos::Top)), (12, 10)).map_err(err)?;
        for (i, bar) in bars.iter().enumerate() {
            let x = left + step * i as i32;
            root.draw_text(bar.name, &text(12, (HPos::Center, VPos::Bottom)), (x + 7, top - 4)).map_err(err)?;
            let [hi, mid, lo] = bar.labels();
            let label = |s: String, y: i32, v: VPos| root.draw_text(&s, &text(12, (HPos::Left, v)), (x + 17, y));
            label(hi, top, VPos::Top).map_err(err)?;
            label(mid, top + bar_h / 2, VPos::Center).map_err(err)?;
            label(lo, top + bar_h, VPos::Bottom).map_err(err)?;
        }
        root.present().map_err(|e| anyhow!("frame legend: {e}"))?;
    }
    for (p, rgb) in img.pixels_mut().zip(buf.chunks_exact(3)) {
        p.0[..3].copy_from_slice(rgb);
    }
    // The bars pixel row by pixel row: smooth, no bands or gaps.
    for (i, bar) in bars.iter().enumerate() {
        let x = left + step * i as i32;
        for y in 0..bar_h {
            let c = bar.colour((y as f32 + 0.5) / bar_h as f32).map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
            for dx in 0..14 {
                let (px, py) = ((x + dx) as u32, (top + y) as u32);
                if px < w && py < h {
                    img.put_pixel(px, py, image::Rgba([c[0], c[1], c[2], 255]));
                }
            }
        }
    }
    Ok(())
}
