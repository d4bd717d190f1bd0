//! Validating a case and resolving it into [`Params`] (SI units, radians) and the
//! optimizer's [`Settings`]: every refused value named by its dotted key.

use super::{BendCase, CamberCode, Case, CaseError, LimitCase, TwistCase};
use crate::core::biot_savart::FarField;
use crate::core::optimize::{Limit, Settings};
use crate::core::params::{
    Camber, MeshParams, ModeShape, MorphMode, Morphing, Motion, Params, TimeParams, WakeParams, Wing,
};
use crate::core::schedule::Schedule;

impl Case {
    pub(super) fn settings_in(&self, file: &str) -> Result<Settings, CaseError> {
        let v = Validator { file };
        let o = &self.optimize;
        let bounds = [o.twist1_bound_deg, o.twist2_bound_deg, o.bend1_bound_chords, o.bend2_bound_chords];
        let keys = [
            "optimize.twist1_bound_deg",
            "optimize.twist2_bound_deg",
            "optimize.bend1_bound_chords",
            "optimize.bend2_bound_chords",
        ];
        // A twist beyond 90° turns a section backwards. (A bend bound beyond the
        // semispan is left to the morphing check of each design point: the default
        // bounds exceed a short wing's semispan.)
        for (k, b) in keys.iter().zip(bounds) {
            v.positive(k, b)?;
            if k.ends_with("_deg") && b > 90.0 {
                return Err(v.err(k, &format!("must be at most 90 deg, got {b:?}")));
            }
        }
        let limit = |key: &str, l: &LimitCase| match l {
            LimitCase::Value(x) if x.is_finite() => Ok(Limit::AtLeast(*x)),
            LimitCase::Word(w) if w == "baseline" => Ok(Limit::Baseline),
            LimitCase::Word(w) if w == "none" => Ok(Limit::None),
            LimitCase::Value(x) => Err(v.err(key, &format!("must be a finite number, got {x}"))),
            _ => Err(v.err(key, "must be \"baseline\", \"none\" or a number")),
        };
        if let Some((i, name)) = o.variables.iter().enumerate().find(|(i, n)| o.variables[..*i].contains(n)) {
            return Err(v.err(&format!("optimize.variables[{i}]"), &format!("`{name}` is named twice")));
        }
        let sin_cos = o.sin_cos();
        v.fraction("optimize.ftol_rel", o.ftol_rel, "a relative tolerance")?;
        v.fraction("optimize.xtol_rel", o.xtol_rel, "a relative tolerance")?;
        Ok(Settings {
            free: (!o.variables.is_empty()).then(|| o.variables.clone()),
            bounds,
            lift: limit("optimize.min_lift", &o.min_lift)?,
            thrust: limit("optimize.min_thrust", &o.min_thrust)?,
            deflection: o.deflection,
            sin_cos,
            ftol_rel: o.ftol_rel,
            xtol_rel: o.xtol_rel,
        })
    }

    pub(super) fn resolve_in(&self, file: &str) -> Result<Params<f64>, CaseError> {
        let v = Validator { file };
        let wing = self.wing_in(&v)?;
        let (c, span) = (wing.root_chord_m, wing.span_m);
        let m = &self.mesh;
        v.count("mesh.chordwise", m.chordwise, 2)?;
        v.count("mesh.spanwise", m.spanwise, 1)?;
        self.countable("mesh.chordwise", &v, m.chordwise as f64, MAX_PANELS, "panels")?;
        self.countable("mesh.spanwise", &v, m.spanwise as f64, MAX_PANELS, "panels")?;
        let motion = self.motion_in(&v, c)?;
        let time = self.time_in(&v)?;
        let wk = &self.wake;
        v.positive("wake.core_radius_chords", wk.core_radius_chords)?;
        v.positive("ks.rho_per_chord", self.ks.rho_per_chord)?;
        v.positive("ks.limit_chords", self.ks.limit_chords)?;
        v.fraction("biot_savart.theta", self.biot_savart.theta, "the tree's opening ratio")?;
        let morphing = self.morphing(&v, c, span)?;
        Ok(Params {
            wing,
            mesh: MeshParams {
                chordwise: m.chordwise,
                spanwise: m.spanwise,
                chordwise_spacing: m.chordwise_spacing,
                spanwise_spacing: m.spanwise_spacing,
                last_ring: m.last_ring,
            },
            motion,
            morphing,
            time,
            wake: WakeParams {
                free: wk.free,
                free_rows: wk.free_rows,
                core_radius_m: wk.core_radius_chords * c,
                symmetry: wk.symmetry,
            },
            forces: self.loads.forces,
            power: self.loads.power,
            ks_rho_per_m: self.ks.rho_per_chord / c,
            ks_limit_m: self.ks.limit_chords * c,
            biot_savart: FarField { method: self.biot_savart.method, theta: self.biot_savart.theta },
        })
    }

    /// `[wing]`, validated, in metres and radians.
    fn wing_in(&self, v: &Validator) -> Result<Wing, CaseError> {
        let w = &self.wing;
        v.positive("wing.aspect_ratio", w.aspect_ratio)?;
        v.positive("wing.chord_m", w.chord_m)?;
        v.positive("wing.taper_ratio", w.taper_ratio)?;
        v.finite("wing.sweep_deg", w.sweep_deg)?;
        if w.sweep_deg.abs() >= 80.0 {
            return Err(v.err("wing.sweep_deg", "must lie strictly within ±80 deg"));
        }
        let camber = parse_camber(&w.camber).map_err(|r| v.err("wing.camber", &r))?;
        let c = w.chord_m;
        Ok(Wing {
            span_m: w.aspect_ratio * c * 0.5 * (1.0 + w.taper_ratio),
            root_chord_m: c,
            taper_ratio: w.taper_ratio,
            sweep_rad: w.sweep_deg.to_radians(),
            camber,
        })
    }

    /// `[flight]`, `[flapping]` and `[plunge]`, validated, in SI units and radians
    /// (`c`: the root chord, m).
    fn motion_in(&self, v: &Validator, c: f64) -> Result<Motion, CaseError> {
        let f = &self.flight;
        v.positive("flight.speed_m_s", f.speed_m_s)?;
        v.positive("flight.density_kg_m3", f.density_kg_m3)?;
        v.positive("flight.reduced_frequency", f.reduced_frequency)?;
        v.finite("flight.root_pitch_deg", f.root_pitch_deg)?;
        // Every orientation is within a half turn either way (a wing flying trailing
        // edge first, at 180°, runs, and its impossible means are warned of).
        if f.root_pitch_deg.abs() > 180.0 {
            return Err(
                v.err("flight.root_pitch_deg", &format!("must lie within ±180 deg, got {:?}", f.root_pitch_deg))
            );
        }
        v.finite("flapping.amplitude_deg", self.flapping.amplitude_deg)?;
        v.finite("flapping.phase_deg", self.flapping.phase_deg)?;
        if self.flapping.amplitude_deg.abs() > 90.0 {
            return Err(v.err("flapping.amplitude_deg", "must lie within ±90 deg"));
        }
        v.finite("plunge.amplitude_chords", self.plunge.amplitude_chords)?;
        v.finite("plunge.phase_deg", self.plunge.phase_deg)?;
        Ok(Motion {
            speed_m_s: f.speed_m_s,
            density_kg_m3: f.density_kg_m3,
            omega_rad_s: 2.0 * f.speed_m_s * f.reduced_frequency / c,
            root_pitch_rad: f.root_pitch_deg.to_radians(),
            flap_amplitude_rad: self.flapping.amplitude_deg.to_radians(),
            flap_phase_rad: self.flapping.phase_deg.to_radians(),
            flap_axis: self.flapping.axis,
            plunge_amplitude_m: self.plunge.amplitude_chords * c,
            plunge_phase_rad: self.plunge.phase_deg.to_radians(),
        })
    }

    /// `[time]`, validated: whole steps, the averaging window inside the run.
    fn time_in(&self, v: &Validator) -> Result<TimeParams, CaseError> {
        let t = &self.time;
        v.count("time.steps_per_period", t.steps_per_period, 4)?;
        v.positive("time.periods", t.periods)?;
        v.positive("time.average_periods", t.average_periods)?;
        self.countable("time.steps_per_period", v, t.steps_per_period as f64, MAX_STEPS, "steps")?;
        let steps = t.periods * t.steps_per_period as f64;
        self.countable("time.periods", v, steps, MAX_STEPS, "steps (time.periods x time.steps_per_period)")?;
        let steps = whole_steps(t.periods, t.steps_per_period)
            .ok_or_else(|| v.err("time.periods", "periods x steps_per_period must be a whole number of steps"))?;
        let window = whole_steps(t.average_periods, t.steps_per_period).ok_or_else(|| {
            v.err("time.average_periods", "average_periods x steps_per_period must be a whole number of steps")
        })?;
        if window >= steps {
            return Err(
                v.err("time.average_periods", "the averaging window must start after step 0 (shorter than the run)")
            );
        }
        Ok(TimeParams { steps_per_period: t.steps_per_period, steps, average_from: steps - window })
    }

    fn morphing(&self, v: &Validator, c: f64, span: f64) -> Result<Morphing<f64>, CaseError> {
        let p2 = vec![0.0, 0.0, 15.0, -28.0, 12.0];
        let mo = &self.morphing;
        let twist = |name: &str, t: &TwistCase, default: Vec<f64>| -> Result<MorphMode<f64>, CaseError> {
            let key = format!("morphing.{name}");
            let schedule =
                schedule(v, &key, t.amplitude_deg, t.phase_deg, t.knots_deg.as_deref(), "_deg", 1f64.to_radians())?;
            // As the optimizer's twist bounds: beyond 90° a section turns backwards.
            // The value with the largest magnitude, as given.
            let peak = match (t.amplitude_deg, t.knots_deg.as_deref()) {
                (Some(a), _) => Some(("amplitude_deg", a, "")),
                (None, Some(k)) => {
                    k.iter().copied().max_by(|a, b| a.abs().total_cmp(&b.abs())).map(|x| ("knots_deg", x, "a knot of "))
                }
                (None, None) => None,
            };
            if let Some((field, x, what)) = peak.filter(|(_, x, _)| x.abs() > 90.0) {
                return Err(v.err(&format!("{key}.{field}"), &format!("must lie within ±90 deg, got {what}{x:?}")));
            }
            Ok(MorphMode { shape: shape(v, &key, t.shape.as_ref(), default)?, schedule })
        };
        let bend = |name: &str, b: &BendCase, default: Vec<f64>| -> Result<MorphMode<f64>, CaseError> {
            let key = format!("morphing.{name}");
            let schedule = schedule(v, &key, b.amplitude_chords, b.phase_deg, b.knots_chords.as_deref(), "_chords", c)?;
            Ok(MorphMode { shape: shape(v, &key, b.shape.as_ref(), default)?, schedule })
        };
        let out = Morphing {
            twist1: twist("twist1", &mo.twist1, vec![0.0, 1.0])?,
            twist2: twist("twist2", &mo.twist2, p2.clone())?,
            bend1: bend("bend1", &mo.bend1, vec![0.0, 0.0, 1.0])?,
            bend2: bend("bend2", &mo.bend2, p2)?,
        };
        // Foreshortening needs the tip deflection below the semispan (modes docs).
        let peak = |m: &MorphMode<f64>| {
            let a = match &m.schedule {
                Schedule::None => 0.0,
                Schedule::Sinusoid { amplitude, .. } => amplitude.abs(),
                Schedule::Spline { knots } => knots.iter().fold(0.0f64, |a, k| a.max(k.abs())) * 1.5,
            };
            a * m.shape.eval(1.0).abs()
        };
        if peak(&out.bend1) + peak(&out.bend2) >= 0.9 * 0.5 * span {
            return Err(v.err("morphing.bend1", "tip bending deflection must stay well below the semispan"));
        }
        Ok(out)
    }
}

fn schedule(
    v: &Validator,
    key: &str,
    amplitude: Option<f64>,
    phase_deg: Option<f64>,
    knots: Option<&[f64]>,
    unit: &str,
    scale: f64,
) -> Result<Schedule<f64>, CaseError> {
    match (amplitude, knots) {
        (Some(_), Some(_)) => Err(v.err(
            &format!("{key}.knots{unit}"),
            &format!("give either amplitude{unit} (a sinusoid) or knots{unit} (a spline), not both"),
        )),
        (Some(a), None) => {
            v.finite(&format!("{key}.amplitude{unit}"), a)?;
            let ph = phase_deg.unwrap_or(0.0);
            v.finite(&format!("{key}.phase_deg"), ph)?;
            Ok(Schedule::Sinusoid { amplitude: a * scale, phase_rad: ph.to_radians() })
        }
        (None, Some(k)) => {
            if k.len() < 3 {
                return Err(v.err(&format!("{key}.knots{unit}"), "a periodic spline needs at least 3 knots"));
            }
            if let Some(x) = k.iter().find(|x| !x.is_finite()) {
                return Err(v.err(&format!("{key}.knots{unit}"), &format!("knot value {x} is not finite")));
            }
            if phase_deg.is_some() {
                return Err(v.err(&format!("{key}.phase_deg"), "a spline has no phase (its knots sit at t/T = k/n)"));
            }
            Ok(Schedule::Spline { knots: k.iter().map(|x| x * scale).collect() })
        }
        (None, None) => match phase_deg {
            Some(_) => Err(v.err(&format!("{key}.phase_deg"), &format!("phase_deg given without amplitude{unit}"))),
            None => Ok(Schedule::None),
        },
    }
}

fn shape(v: &Validator, key: &str, given: Option<&Vec<f64>>, default: Vec<f64>) -> Result<ModeShape, CaseError> {
    let coefficients = given.cloned().unwrap_or(default);
    if coefficients.is_empty() || coefficients.iter().any(|c| !c.is_finite()) {
        return Err(v.err(&format!("{key}.shape"), "must be a non-empty list of finite polynomial coefficients"));
    }
    Ok(ModeShape { coefficients })
}

/// Most panels in either direction (a count beyond it could overflow the solver's
/// sizes; its matrix alone would be 80 GB at 100000 panels, which the run's own memory
/// estimate refuses long before).
const MAX_PANELS: f64 = 100_000.0;

/// Most steps of a run (over 10⁴ times the paper's).
const MAX_STEPS: f64 = 1e6;

impl Case {
    /// `n` (what `key` makes, in `unit`) is at most `max`; else an error that gives the
    /// run's estimated memory and time at the case's sizes.
    fn countable(&self, key: &str, v: &Validator, n: f64, max: f64, unit: &str) -> Result<(), CaseError> {
        if n <= max {
            return Ok(());
        }
        let t = &self.time;
        let size = crate::core::estimate::Size {
            chordwise: self.mesh.chordwise as f64,
            spanwise: self.mesh.spanwise as f64,
            steps: (t.periods * t.steps_per_period as f64).max(1.0),
            symmetry: self.wake.symmetry,
            free_wake: self.wake.free,
            free_rows: self.wake.free_rows as f64,
            directions: 0.0,
        };
        let e = crate::core::estimate::Estimate::of(size);
        use crate::core::estimate::{bytes, duration};
        Err(v.err(
            key,
            &format!(
                "{} {unit}, more than the {max:.0} a run may have: it would need {} of memory and {:.1e} \
                 Biot-Savart evaluations ({} at 1e9 a second)",
                if n < 1e15 { format!("{n:.0}") } else { format!("{n:.3e}") },
                bytes(e.memory_bytes),
                e.pairs,
                duration(e.pairs * 1e-9)
            ),
        ))
    }
}

fn whole_steps(periods: f64, spp: usize) -> Option<usize> {
    let s = periods * spp as f64;
    let r = s.round();
    ((s - r).abs() < 1e-9 && r >= 1.0).then_some(r as usize)
}

struct Validator<'a> {
    file: &'a str,
}

impl Validator<'_> {
    fn err(&self, key: &str, reason: &str) -> CaseError {
        CaseError::invalid(self.file, key, reason)
    }
    fn finite(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x.is_finite() { Ok(()) } else { Err(self.err(key, &format!("must be finite, got {x}"))) }
    }
    fn positive(&self, key: &str, x: f64) -> Result<(), CaseError> {
        self.finite(key, x)?;
        if x > 0.0 { Ok(()) } else { Err(self.err(key, &format!("must be positive, got {x:?}"))) }
    }
    /// `x` strictly between 0 and 1 (NaN refused); `what` says what it is.
    fn fraction(&self, key: &str, x: f64, what: &str) -> Result<(), CaseError> {
        if x > 0.0 && x < 1.0 {
            Ok(())
        } else {
            Err(self.err(key, &format!("must lie between 0 and 1 ({what}), got {x:?}")))
        }
    }
    fn count(&self, key: &str, n: usize, min: usize) -> Result<(), CaseError> {
        if n >= min { Ok(()) } else { Err(self.err(key, &format!("must be at least {min}, got {n}"))) }
    }
}

fn parse_camber(code: &CamberCode) -> Result<Camber, String> {
    let text = match code {
        CamberCode::Text(t) => t.trim().to_string(),
        CamberCode::Code(n) => format!("{n:04}"),
    };
    if text.eq_ignore_ascii_case("flat") {
        return Ok(Camber::Flat);
    }
    let digits = text.strip_prefix("NACA").or_else(|| text.strip_prefix("naca")).unwrap_or(&text).trim();
    if digits.len() != 4 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("`{text}` is not \"flat\" or a NACA 4-digit code such as \"8312\""));
    }
    let d: Vec<f64> = digits.bytes().map(|b| (b - b'0') as f64).collect();
    let (m, p) = (d[0] / 100.0, d[1] / 10.0);
    if m > 0.0 && p == 0.0 {
        return Err(format!("`{text}`: a cambered NACA 4-digit section needs a non-zero position digit"));
    }
    Ok(if m == 0.0 { Camber::Flat } else { Camber::Naca4 { m, p } })
}
