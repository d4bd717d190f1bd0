//! The load plots: C_L, C_T and C_P against t/T or the flapping angle.
//!
//! The y range is that of the averaging window (the cycle the means are taken over),
//! so the impulsive start's spike (C_P of tens) does not squash the cycle; the
//! start-up is drawn but clipped, and a toggle takes it in.

use super::{UiState, XAxis, efficiency_text};
use crate::core::sanity::Shown;
use crate::gui::worker::{LoadRow, Snapshot};
use eframe::egui;

/// The y range that shows `rows` with a 10 % margin (`None` without a finite value).
pub fn y_range(rows: &[LoadRow]) -> Option<(f64, f64)> {
    let (lo, hi) = rows
        .iter()
        .flat_map(|r| [r.cl, r.ct, r.cp])
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return None;
    }
    let pad = 0.1 * (hi - lo).max(1e-3);
    Some((lo - pad, hi + pad))
}

/// A y tick's label: as many decimals as the ticks' spacing needs (egui_plot's own
/// rule), with an exponent from 1e5 on, so that a diverged run's ticks stay short.
fn y_tick(mark: egui_plot::GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    if mark.value.abs() >= 1e5 {
        return format!("{:.1e}", mark.value);
    }
    let decimals = (-mark.step_size.log10().round()).clamp(0.0, 12.0) as usize;
    egui::emath::format_with_decimals_in_range(mark.value, decimals..=decimals)
}

/// The y grid's three line spacings in steps of 1, 2 and 5 (egui_plot's default steps
/// by 10, so a range of about 90, the impulsive start's, got one labelled line: 0),
/// each a multiple of the one before: 2 then 5 labelled 2, 4, 5, 6 together on a
/// tall plot.
fn one_two_five(input: egui_plot::GridInput) -> [f64; 3] {
    let a = nice_at_least(input.base_step_size);
    let b = coarser(a);
    [a, b, coarser(b)]
}

/// The next spacing of 1, 2 and 5 times a power of ten that is a multiple of `a` (one
/// of them): 1 → 2, 2 → 10, 5 → 10.
fn coarser(a: f64) -> f64 {
    let p = 10f64.powf(a.log10().floor());
    if (a / p - 2.0).abs() < 1e-9 { 5.0 * a } else { 2.0 * a }
}

/// The least of 1, 2 and 5 times a power of ten that is at least `x` (> 0).
fn nice_at_least(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|&v| v >= x * (1.0 - 1e-12)).unwrap_or(10.0 * p)
}

/// Lift, thrust and power of the computed steps, the shown step marked, the
/// averaging window shaded; the means.
pub fn loads(ui: &mut egui::Ui, st: &mut UiState, snap: Option<&Snapshot>, shown: Option<usize>) {
    ui.horizontal(|ui| {
        ui.label("x axis:");
        ui.selectable_value(&mut st.x_axis, XAxis::Time, "t/T");
        ui.selectable_value(&mut st.x_axis, XAxis::Flap, "flapping angle");
        ui.checkbox(&mut st.show_startup, "whole start-up")
            .on_hover_text("the y range takes in the impulsive start too (else: the averaging window's)");
        if let Some(m) = snap.and_then(|s| s.means) {
            ui.separator();
            let means = format!(
                "cycle means: CL {}  CT {}  CP {}  efficiency {}",
                Shown(m.cl),
                Shown(m.ct),
                Shown(m.cp),
                efficiency_text(m.ct, m.cp, m.efficiency)
            );
            // Cut at the panel's edge, whole under the pointer.
            ui.add(egui::Label::new(egui::RichText::new(&means).strong()).truncate()).on_hover_text(means);
        }
    });
    let x_axis = st.x_axis;
    let xs = |r: &LoadRow| if x_axis == XAxis::Time { r.t_over_t } else { r.flap_deg };
    // Step 0 has no loads (Γ = 0): start at step 1.
    let rows = snap.and_then(|s| s.history.get(1..)).unwrap_or(&[]);
    let from = snap.map_or(usize::MAX, |s| s.average_from.max(1));
    let window = snap.and_then(|s| s.history.get(from..)).unwrap_or(&[]);
    // The averaging window's, once it has two steps; before, all but the first few
    // steps (the impulsive start); with the toggle, everything.
    let range = if st.show_startup {
        y_range(rows)
    } else if window.len() >= 2 {
        y_range(window)
    } else {
        y_range(rows.get(3..).unwrap_or(&[])).or_else(|| y_range(rows))
    };
    let x_range = snap.map(|s| {
        let total = s.total_steps.max(1) as f64 / s.steps_per_period.max(1) as f64;
        match x_axis {
            XAxis::Time => (0.0, total),
            XAxis::Flap => {
                let (lo, hi) = rows
                    .iter()
                    .map(|r| r.flap_deg)
                    .filter(|v| v.is_finite())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
                if lo < hi { (lo - 2.0, hi + 2.0) } else { (-1.0, 1.0) }
            }
        }
    });
    egui_plot::Plot::new("loads")
        .legend(egui_plot::Legend::default())
        .x_axis_label(if x_axis == XAxis::Time { "t/T" } else { "flapping angle (deg)" })
        .y_axis_label("CL, CT, CP (–)")
        .allow_drag(false)
        .allow_scroll(false)
        .allow_zoom(false)
        .allow_boxed_zoom(false)
        // No fill under the plot: the panel colour shows through (a software
        // rasterizer spends a tenth of a frame blending that rectangle).
        .show_background(false)
        .y_axis_formatter(y_tick)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(one_two_five))
        .show(ui, |p| {
            let Some(s) = snap else { return };
            if let (Some((y0, y1)), Some((x0, x1))) = (range, x_range) {
                p.set_plot_bounds(egui_plot::PlotBounds::from_min_max([x0, y0], [x1, y1]));
            }
            // The averaging window, in time: from its first step to the run's end.
            if x_axis == XAxis::Time && s.average_from < s.total_steps.max(1) {
                let spp = s.steps_per_period.max(1) as f64;
                let span = s.average_from as f64 / spp..=s.total_steps as f64 / spp;
                p.span(
                    egui_plot::Span::new("averaging window", span)
                        .fill(egui::Color32::from_rgba_unmultiplied(120, 160, 255, 28)),
                );
            }
            for (name, f) in [("CL", (|r: &LoadRow| r.cl) as fn(&LoadRow) -> f64), ("CT", |r| r.ct), ("CP", |r| r.cp)] {
                let pts: Vec<[f64; 2]> = rows.iter().map(|r| [xs(r), f(r)]).collect();
                p.line(egui_plot::Line::new(name, pts));
            }
            if let Some(r) = shown.and_then(|k| s.history.get(k)) {
                p.vline(egui_plot::VLine::new("shown step", xs(r)));
            }
        });
}

#[cfg(test)]
mod tests {
    use super::{coarser, nice_at_least};

    /// Each coarser spacing is a multiple of the finer (so the labels of two levels
    /// never mix, as 2, 4, 5, 6 did).
    #[test]
    fn grid_levels_nest() {
        for (a, b) in [(1.0, 2.0), (2.0, 10.0), (5.0, 10.0), (0.02, 0.1), (50.0, 100.0), (10.0, 20.0)] {
            assert!((coarser(a) - b).abs() < 1e-9 * b, "{a}: {}", coarser(a));
            let k = coarser(a) / a;
            assert!((k - k.round()).abs() < 1e-9, "{a}");
        }
    }

    #[test]
    fn grid_steps_go_one_two_five() {
        let steps: Vec<f64> = [0.7, 1.0, 1.2, 2.0, 3.0, 4.8, 7.0, 11.0, 0.013].into_iter().map(nice_at_least).collect();
        assert_eq!(steps, [1.0, 1.0, 2.0, 2.0, 5.0, 5.0, 10.0, 20.0, 0.02]);
        assert_eq!(nice_at_least(f64::NAN), 1.0);
        assert_eq!(nice_at_least(0.0), 1.0);
    }
}
