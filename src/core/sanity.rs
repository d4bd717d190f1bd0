//! Whether a run's cycle means are physically possible, and if not, what in the case is
//! the likely cause.
//!
//! Propulsive efficiency η = C_T / C_P (Eq 10) is defined only for a wing that makes
//! thrust and takes power; above 1, with negative power, or with a mean lift beyond
//! what a lifting surface in attached flow can make, the numbers are an artefact of a
//! discretisation outside the range the method was validated on (the shipped cases:
//! the paper's Sec. IV wing and the Theodorsen and Wagner checks), and the verdict says
//! which sizes are outside it.

use super::loads::Means;
use super::params::Params;

/// A coefficient as the means are written: four decimals, or four significant digits
/// with an exponent from 1e5 on (a diverged run's C_P of 6.9e27 in full digits runs
/// past a terminal line and out of the window).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_finite() && self.0.abs() >= 1e5 { write!(f, "{:.3e}", self.0) } else { write!(f, "{:.4}", self.0) }
    }
}

/// A size in a message: four significant digits, trailing zeros dropped (`90`,
/// `0.05236`, `1.5`), with an exponent below 1e-3 and from 1e5 on (`1.000e9`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Digits(pub f64);

impl std::fmt::Display for Digits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() {
            return write!(f, "{x}");
        }
        if !(1e-3..1e5).contains(&x.abs()) {
            return write!(f, "{x:.3e}");
        }
        // Decimals for four significant digits: 3 at 1.x, 0 from 1000, 5 at 0.00x.
        let decimals = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
        f.write_str(s)
    }
}

/// Mean lift beyond this is beyond a lifting surface in attached flow: thin-airfoil
/// theory's 2π sin α is at most 2π, and a finite wing makes less.
pub const LIFT_BOUND: f64 = 2.0 * std::f64::consts::PI;

/// The range of one quantity the shipped, validated cases span (widened about twofold).
#[derive(Clone, Copy, Debug)]
struct Range {
    what: &'static str,
    low: f64,
    high: f64,
}

/// Reduced frequency: the shipped cases run k = 0.1 to 0.75.
const REDUCED_FREQUENCY: Range = Range { what: "reduced frequency k", low: 0.05, high: 1.5 };
/// The wake's step U dt over a chordwise panel: 0.63 to 6.3 in the shipped cases.
const WAKE_STEP: Range = Range { what: "wake step U dt over the chordwise panel length", low: 0.3, high: 12.0 };
/// A panel's span over its chord: 1.5 to 80 in the shipped cases.
const PANEL_SHAPE: Range = Range { what: "panel span over panel chord", low: 0.5, high: 160.0 };
/// Aspect ratio: 6 to 200 in the shipped cases.
const ASPECT_RATIO: Range = Range { what: "aspect ratio", low: 2.0, high: 400.0 };
/// Tip chord over root chord: 1 in the shipped cases.
const TAPER_RATIO: Range = Range { what: "taper ratio", low: 0.1, high: 2.0 };
/// Root pitch (deg): 0 to 5 in the shipped cases.
const ROOT_PITCH_DEG: Range = Range { what: "root pitch (deg)", low: -20.0, high: 20.0 };

/// Flapping amplitude (deg): 0 to 45 in the shipped cases. Toward ±90 the wing comes
/// down onto its other half (or its mirror image) at the stroke's ends, closer than
/// the lattice resolves: the paper lattice's means jump from 89° on.
const FLAP_AMPLITUDE_DEG: Range = Range { what: "flapping amplitude (deg)", low: -80.0, high: 80.0 };

/// What a run's means are, judged.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// η, or `None` where it is not defined.
    pub efficiency: Option<f64>,
    /// Why η is `None`.
    pub no_efficiency: Option<String>,
    /// What is physically impossible about the means, one sentence each, with the
    /// likely cause.
    pub warnings: Vec<String>,
}

impl Verdict {
    /// Whether the means are possible (no warning): the optimizer keeps only such points.
    pub fn is_physical(&self) -> bool {
        self.warnings.is_empty()
    }
}

/// Judge the cycle means of a run of `params`. The bounds hold for means over whole
/// periods only (over part of one, a downstroke's mean lift or a mean power of either
/// sign is possible): a run averaged over part of a period gets no warning.
pub fn judge(m: &Means<f64>, params: &Params<f64>) -> Verdict {
    let mut warnings = Vec::new();
    let t = &params.time;
    let whole = t.steps_per_period > 0 && (t.steps - t.average_from).is_multiple_of(t.steps_per_period);
    let mut impossible = |what: String| {
        if whole {
            warnings.push(format!("{what}: {}", likely_cause(params)));
        }
    };
    if m.efficiency.is_finite() && m.efficiency > 1.0 && m.ct > 0.0 && m.cp > 0.0 {
        impossible(format!("efficiency {} is above 1", Shown(m.efficiency)));
    }
    if m.cp < -1e-9 {
        impossible(format!("mean power coefficient C_P {} is negative over the averaged periods", Shown(m.cp)));
    }
    if m.cl.abs() > LIFT_BOUND {
        impossible(format!("mean lift coefficient C_L {} is beyond a lifting surface's 2 pi", Shown(m.cl)));
    }
    let no_efficiency = if m.cp.abs() <= 1e-12 {
        Some("no power is taken (C_P = 0: no flapping or morphing), so there is no efficiency".to_string())
    } else if m.cp < 0.0 {
        Some(format!("C_P {} is negative, so efficiency C_T / C_P is not defined", Shown(m.cp)))
    } else if m.ct <= 0.0 {
        Some(format!("C_T {} is not positive (the wing makes drag), so there is no propulsive efficiency", Shown(m.ct)))
    } else if !m.efficiency.is_finite() {
        Some("efficiency is not a number".to_string())
    } else {
        None
    };
    Verdict { efficiency: no_efficiency.is_none().then_some(m.efficiency), no_efficiency, warnings }
}

/// The case's sizes outside the validated range, as a clause ("likely cause: …").
fn likely_cause(p: &Params<f64>) -> String {
    let w = &p.wing;
    let chord_panel = w.root_chord_m / p.mesh.chordwise as f64;
    let span_panel = 0.5 * w.span_m / p.mesh.spanwise as f64;
    let k = p.motion.omega_rad_s * w.root_chord_m / (2.0 * p.motion.speed_m_s);
    let checks = [
        (REDUCED_FREQUENCY, k),
        (WAKE_STEP, p.motion.speed_m_s * p.dt_s() / chord_panel),
        (PANEL_SHAPE, span_panel / chord_panel),
        (ASPECT_RATIO, w.span_m * w.span_m / p.reference_area_m2()),
        (TAPER_RATIO, w.taper_ratio),
        (ROOT_PITCH_DEG, p.motion.root_pitch_rad.to_degrees()),
        (FLAP_AMPLITUDE_DEG, p.motion.flap_amplitude_rad.to_degrees()),
    ];
    let out: Vec<String> = checks
        .iter()
        .filter(|(r, x)| !(r.low..=r.high).contains(x))
        .map(|(r, x)| format!("{} {} is outside the validated {}..{}", r.what, Digits(*x), r.low, r.high))
        .collect();
    if out.is_empty() {
        "every size is within the validated range; check the motion and morphing amplitudes".into()
    } else {
        format!("likely cause: {}", out.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::{Digits, Shown};

    /// Four significant digits, as a person writes them.
    #[test]
    fn digits_are_written_as_typed() {
        for (x, shown) in [
            (90.0, "90"),
            (9.0, "9"),
            (0.05236, "0.05236"),
            (0.0523599, "0.05236"),
            (1.5, "1.5"),
            (100.0, "100"),
            (12345.6, "12346"),
            (-45.25, "-45.25"),
            (1e9, "1.000e9"),
            (2e-4, "2.000e-4"),
            (0.0, "0"),
        ] {
            assert_eq!(Digits(x).to_string(), shown, "{x}");
        }
    }

    /// Four decimals as before below 1e5; four significant digits above.
    #[test]
    fn shown_keeps_four_decimals_and_shortens_huge_values() {
        assert_eq!(Shown(1.38544).to_string(), "1.3854");
        assert_eq!(Shown(-0.00004).to_string(), "-0.0000");
        assert_eq!(Shown(99_999.0).to_string(), "99999.0000");
        assert_eq!(Shown(6.892_456e27).to_string(), "6.892e27");
        assert_eq!(Shown(-1.876e17).to_string(), "-1.876e17");
        assert_eq!(Shown(f64::NAN).to_string(), "NaN");
        assert_eq!(Shown(f64::INFINITY).to_string(), "inf");
    }
}
