//! A sweep's figures: for two numeric axes of a product, heat maps with contours of
//! each mean (η, C_T, C_L; for `optimize` also the optimum's η); for one axis, the
//! means against it; for optimizations, the spread of their optima.

use crate::output::plot::{Panel, Series, figure};
use crate::sweep::results::{Manifest, Row};
use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;
use std::path::Path;

/// A quantity of a row: its title, its file-name part, and its value.
type Quantity = (&'static str, &'static str, fn(&Row) -> Option<f64>);

fn quantities(optimize: bool) -> Vec<Quantity> {
    let mut q: Vec<Quantity> = vec![
        ("efficiency η", "efficiency", |r| r.means.and_then(|m| m[3])),
        ("thrust C_T", "CT", |r| r.means.and_then(|m| m[1])),
        ("lift C_L", "CL", |r| r.means.and_then(|m| m[0])),
    ];
    if optimize {
        q.push(("optimum η", "optimum-efficiency", |r| r.optimum.and_then(|m| m[3])));
    }
    q
}

/// Draw the figures the sweep in `dir` has axes for; returns their file names and,
/// where none fits, a note saying why.
pub fn draw(m: &Manifest, rows: &[Row], dir: &Path) -> Result<(Vec<String>, Vec<String>)> {
    let optimize = m.command == "optimize";
    let numeric: Vec<Option<Vec<f64>>> =
        (0..m.axes.len()).map(|a| rows.iter().map(|r| r.values[a].parse::<f64>().ok()).collect()).collect();
    let mut figures = Vec::new();
    let mut notes = Vec::new();
    let label = |a: usize| m.axes[a].clone();
    // The axes whose value changes from point to point (a product's other axes are
    // constant over the sweep).
    let varying: Vec<usize> =
        (0..m.axes.len()).filter(|&a| rows.iter().any(|r| r.values[a] != rows[0].values[a])).collect();
    let numbers = |a: usize| numeric[a].as_ref();
    if rows.len() < 2 || varying.is_empty() {
        notes.push("No figure: the sweep has a single point.".to_string());
    } else if m.combine == "product" && varying.len() == 2 && varying.iter().all(|&a| numbers(a).is_some()) {
        let (a, b) = (varying[0], varying[1]);
        let xs = distinct(numbers(a).context("numbers")?);
        let ys = distinct(numbers(b).context("numbers")?);
        match (xs, ys) {
            (Some(xs), Some(ys)) => {
                // Each cell's point, found by its two values.
                let mut cells: Vec<Vec<Option<&Row>>> = vec![vec![None; ys.len()]; xs.len()];
                for r in rows {
                    let (x, y) = (r.values[a].parse::<f64>().ok(), r.values[b].parse::<f64>().ok());
                    let i = xs.iter().position(|v| Some(*v) == x);
                    let j = ys.iter().position(|v| Some(*v) == y);
                    if let (Some(i), Some(j)) = (i, j) {
                        cells[i][j] = Some(r);
                    }
                }
                let qs = quantities(optimize);
                heat_maps(&dir.join("maps.png"), &qs, &cells, (&xs, &ys), (&label(a), &label(b)))?;
                figures.push("maps.png".to_string());
                notes.push(
                    "In maps.png a dot marks each point, white lines are contours at the colour bar's marks, and a grey \
                     cell has no value (η where C_T ≤ 0 or C_P ≤ 0, or a point that has not run)."
                        .to_string(),
                );
            }
            _ => notes.push("No heat map: an axis's values are not in increasing or decreasing order.".to_string()),
        }
    } else if let Some(&a) = varying.iter().find(|&&a| numbers(a).is_some())
        && (varying.len() == 1 || m.combine == "zip")
    {
        // The means against the (first numeric) varying axis, in its order; a point
        // without a value leaves a gap.
        let xs = numbers(a).context("numbers")?;
        let mut order: Vec<usize> = (0..rows.len()).collect();
        order.sort_by(|p, q| xs[*p].total_cmp(&xs[*q]));
        let panels: Vec<Panel> = quantities(optimize)
            .into_iter()
            .map(|(title, _, get)| Panel {
                title: title.to_string(),
                x_label: label(a),
                y_label: title.to_string(),
                series: vec![Series::line_with_dots(
                    title,
                    order.iter().map(|&k| (xs[k], get(&rows[k]).unwrap_or(f64::NAN))).collect(),
                )],
            })
            .collect();
        figure(&dir.join("lines.png"), &panels, 2, (560, 380))?;
        figures.push("lines.png".to_string());
    } else {
        notes.push(format!(
            "No figure: maps are drawn for a product of two numeric axes, lines for one numeric axis or a zip; \
             this sweep varies {} axes ({}), {} of them numeric.",
            varying.len(),
            m.combine,
            varying.iter().filter(|&&a| numbers(a).is_some()).count()
        ));
    }
    if optimize && rows.len() >= 2 {
        let n = |k: usize| (k + 1) as f64;
        let series = |name: &str, get: fn(&Row) -> Option<f64>| {
            Series::markers(name, rows.iter().enumerate().map(|(k, r)| (n(k), get(r).unwrap_or(f64::NAN))).collect())
        };
        let panel = Panel {
            title: "the optima's spread".to_string(),
            x_label: "point".to_string(),
            y_label: "efficiency η".to_string(),
            series: vec![
                series("start η", |r| r.means.and_then(|m| m[3])),
                series("optimum η", |r| r.optimum.and_then(|m| m[3])),
            ],
        };
        figure(&dir.join("optima.png"), &[panel], 1, (720, 420))?;
        figures.push("optima.png".to_string());
    }
    Ok((figures, notes))
}

/// The values in order of first appearance, if they are strictly monotonic (a
/// product's axis repeats its values over the others' points).
fn distinct(values: &[f64]) -> Option<Vec<f64>> {
    let mut out: Vec<f64> = Vec::new();
    for &v in values {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    let up = out.windows(2).all(|w| w[0] < w[1]);
    let down = out.windows(2).all(|w| w[0] > w[1]);
    (up || down).then_some(out)
}

/// Edges of the cells around `centres` (half-way between them, half a spacing beyond
/// the ends), in increasing order with the index of each cell's centre.
fn edges(centres: &[f64]) -> Vec<(f64, f64, usize)> {
    let mut order: Vec<usize> = (0..centres.len()).collect();
    order.sort_by(|a, b| centres[*a].total_cmp(&centres[*b]));
    let c: Vec<f64> = order.iter().map(|&k| centres[k]).collect();
    (0..c.len())
        .map(|k| {
            let lo = if k == 0 { c[0] - (c[1] - c[0]) / 2.0 } else { (c[k - 1] + c[k]) / 2.0 };
            let hi = if k + 1 == c.len() { c[k] + (c[k] - c[k - 1]) / 2.0 } else { (c[k] + c[k + 1]) / 2.0 };
            (lo, hi, order[k])
        })
        .collect()
}

/// The sequential colour map (viridis, five anchors interpolated) at `t` in 0..=1.
fn colour(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let k = (t.floor() as usize).min(3);
    let f = t - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Contour segments of `v[i][j]` (at `(xs[i], ys[j])`) at `level`, by marching
/// squares with linear interpolation along the cells' edges.
fn contour(v: &[Vec<f64>], xs: &[f64], ys: &[f64], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for i in 0..xs.len() - 1 {
        for j in 0..ys.len() - 1 {
            // Corners counter-clockwise: (i,j), (i+1,j), (i+1,j+1), (i,j+1).
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let val: Vec<f64> = c.iter().map(|&(a, b)| v[a][b]).collect();
            if val.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let mut cross = Vec::new();
            for e in 0..4 {
                let (p, q) = (e, (e + 1) % 4);
                let (vp, vq) = (val[p], val[q]);
                if (vp < level) != (vq < level) {
                    let t = (level - vp) / (vq - vp);
                    let (xp, yp) = (xs[c[p].0], ys[c[p].1]);
                    let (xq, yq) = (xs[c[q].0], ys[c[q].1]);
                    cross.push((xp + t * (xq - xp), yp + t * (yq - yp)));
                }
            }
            match cross.len() {
                2 => out.push([cross[0], cross[1]]),
                // A saddle: pair the crossings by the cell's mean.
                4 => {
                    let mean = val.iter().sum::<f64>() / 4.0;
                    if (mean < level) == (val[0] < level) {
                        out.push([cross[0], cross[3]]);
                        out.push([cross[1], cross[2]]);
                    } else {
                        out.push([cross[0], cross[1]]);
                        out.push([cross[2], cross[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// One heat map per quantity, side by side, each with its colour bar, contours at
/// seven levels and a dot at every point.
fn heat_maps(
    path: &Path,
    qs: &[Quantity],
    cells: &[Vec<Option<&Row>>],
    (xs, ys): (&[f64], &[f64]),
    (xl, yl): (&str, &str),
) -> Result<()> {
    crate::output::plot::font()?;
    let cols = if qs.len() <= 3 { qs.len() } else { 2 };
    let nrows = qs.len().div_ceil(cols);
    let (pw, ph) = (620u32, 460u32);
    let (w, h) = (pw * cols as u32, ph * nrows as u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("heat map: {e}");
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        for ((title, _, get), area) in qs.iter().zip(root.split_evenly((nrows, cols))) {
            // v[i][j]: axis 0's i-th value, axis 1's j-th (a product: axis 1 fastest).
            let v: Vec<Vec<f64>> = (0..xs.len())
                .map(|i| (0..ys.len()).map(|j| cells[i][j].and_then(get).unwrap_or(f64::NAN)).collect())
                .collect();
            let finite = v.iter().flatten().copied().filter(|x| x.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            let (lo, hi) = if lo.is_finite() {
                (lo, if hi > lo { hi } else { lo + 1e-12_f64.max(lo.abs() * 1e-9) })
            } else {
                (0.0, 1.0)
            };
            let (map_area, bar_area) = area.split_horizontally(pw as i32 - 110);
            let (ex, ey) = (edges(xs), edges(ys));
            let mut chart = ChartBuilder::on(&map_area)
                .caption(*title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(ex[0].0..ex[ex.len() - 1].1, ey[0].0..ey[ey.len() - 1].1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(xl)
                .y_desc(yl)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(err)?;
            for &(x0, x1, i) in &ex {
                for &(y0, y1, j) in &ey {
                    let c =
                        if v[i][j].is_finite() { colour((v[i][j] - lo) / (hi - lo)) } else { RGBColor(200, 200, 200) };
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(x0, y0), (x1, y1)], c.filled())))
                        .map_err(err)?;
                }
            }
            let levels: Vec<f64> = (1..=7).map(|k| lo + (hi - lo) * k as f64 / 8.0).collect();
            for &level in &levels {
                let segments = contour(&v, xs, ys, level);
                chart
                    .draw_series(
                        segments.into_iter().map(|s| PathElement::new(s.to_vec(), WHITE.mix(0.9).stroke_width(2))),
                    )
                    .map_err(err)?;
            }
            let dots =
                xs.iter().flat_map(|&x| ys.iter().map(move |&y| Circle::new((x, y), 2, BLACK.mix(0.6).filled())));
            chart.draw_series(dots).map_err(err)?;
            // The colour bar, its contour levels marked.
            let mut bar = ChartBuilder::on(&bar_area)
                .margin_top(40)
                .margin_bottom(50)
                .margin_right(10)
                .y_label_area_size(0)
                .right_y_label_area_size(62)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(err)?;
            bar.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_labels(6)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            let n = 64;
            bar.draw_series((0..n).map(|k| {
                let (a, b) = (lo + (hi - lo) * k as f64 / n as f64, lo + (hi - lo) * (k + 1) as f64 / n as f64);
                Rectangle::new([(0.0, a), (1.0, b)], colour((k as f64 + 0.5) / n as f64).filled())
            }))
            .map_err(err)?;
            bar.draw_series(levels.iter().map(|&l| PathElement::new(vec![(0.0, l), (1.0, l)], WHITE.stroke_width(2))))
                .map_err(err)?;
        }
        root.present().map_err(|e| anyhow!("heat map: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("heat map: buffer size")?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).context("PNG encoding failed")?;
    crate::output::write_atomic(path, &bytes).with_context(|| format!("{}: cannot write", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane v = x + y: its contour at 1 crosses the unit cell on the anti-diagonal.
    #[test]
    fn contours_of_a_plane_are_straight() {
        let (xs, ys) = ([0.0, 1.0], [0.0, 1.0]);
        let v = vec![vec![0.0, 1.0], vec![1.0, 2.0]];
        let s = contour(&v, &xs, &ys, 1.0 - 1e-9);
        assert_eq!(s.len(), 1);
        for p in s[0] {
            assert!((p.0 + p.1 - 1.0).abs() < 1e-6, "{p:?} is on x + y = 1");
        }
    }

    #[test]
    fn cells_surround_their_centres() {
        let e = edges(&[0.75, 0.25, 0.5]);
        assert_eq!(e, vec![(0.125, 0.375, 1), (0.375, 0.625, 2), (0.625, 0.875, 0)]);
        assert_eq!(distinct(&[1.0, 1.0, 2.0, 2.0]), Some(vec![1.0, 2.0]));
        assert_eq!(distinct(&[1.0, 3.0, 2.0]), None);
    }
}
