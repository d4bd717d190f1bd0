//! The case file: every parameter of a run, as TOML.
//!
//! A case is read into a `toml::Table`, `--set key=value` overrides are applied by
//! dotted path (the value parsed as TOML), then it is deserialised with unknown keys
//! refused and validated. Every error names the file, the key and the reason, in one
//! line. [`Case::resolve`] turns it into SI units and radians ([`Params`]).
//!
//! Missing sections and keys take the defaults of the paper's Sec. IV case where the
//! paper fixes one (mesh 6 x 10, 40 steps per period, 1.25 periods, free wake,
//! symmetry), and a neutral value otherwise (no flapping, no plunge, no morphing).

pub mod edit;

use crate::core::params::{
    Camber, FlapAxis, ForceModel, LastRing, MeshParams, Mode, ModeShape, Morphing, Motion, Params, PowerModel, Spacing,
    TimeParams, WakeParams, Wing,
};
use crate::core::schedule::Schedule;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A case-file problem: which file, which key, why.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's reason.
        reason: String,
    },
    /// The file is not valid TOML.
    #[error("{file}: line {line}: invalid TOML: {reason}")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line of the error.
        line: usize,
        /// The parser's message.
        reason: String,
    },
    /// A key is unknown, of the wrong type, or out of range.
    #[error("{file}: {key}: {reason}")]
    Invalid {
        /// The file (or `--set` for an override).
        file: String,
        /// Dotted path of the key.
        key: String,
        /// Why it is refused.
        reason: String,
    },
}

fn default_chord() -> f64 {
    1.0
}
fn default_one() -> f64 {
    1.0
}
fn default_camber() -> CamberCode {
    CamberCode::Text("flat".into())
}
fn default_m() -> usize {
    6
}
fn default_n() -> usize {
    10
}
fn default_spacing() -> String {
    "uniform".into()
}
fn default_axis() -> String {
    "pitched_chord".into()
}
fn default_spp() -> usize {
    40
}
fn default_periods() -> f64 {
    1.25
}
fn default_true() -> bool {
    true
}
fn default_core() -> f64 {
    0.05
}
fn default_forces() -> String {
    "paper".into()
}
fn default_power() -> String {
    "force".into()
}
fn default_ks_rho() -> f64 {
    150.0
}
fn default_ks_limit() -> f64 {
    0.7
}

/// A camber code: `"flat"`, or a NACA 4-digit code as a string or an integer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CamberCode {
    /// `"flat"` or `"8312"`.
    Text(String),
    /// `8312`.
    Code(u32),
}

/// `[wing]`: planform and section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingCase {
    /// Full-span aspect ratio b²/S.
    pub aspect_ratio: f64,
    /// Root chord c (m).
    #[serde(default = "default_chord")]
    pub chord_m: f64,
    /// `"flat"` or a NACA 4-digit code (`"8312"`: 8 % camber at 30 % chord).
    #[serde(default = "default_camber")]
    pub camber: CamberCode,
    /// Tip chord over root chord.
    #[serde(default = "default_one")]
    pub taper_ratio: f64,
    /// Leading-edge sweep (deg, positive aft).
    #[serde(default)]
    pub sweep_deg: f64,
}

/// `[mesh]`: panels on the semispan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshCase {
    /// Chordwise panels M.
    #[serde(default = "default_m")]
    pub chordwise: usize,
    /// Spanwise panels N on the semispan.
    #[serde(default = "default_n")]
    pub spanwise: usize,
    /// `"uniform"` or `"cosine"`.
    #[serde(default = "default_spacing")]
    pub chordwise_spacing: String,
    /// `"uniform"` or `"cosine"`.
    #[serde(default = "default_spacing")]
    pub spanwise_spacing: String,
    /// `"katz_plotkin"` (last ring a quarter panel past the trailing edge) or
    /// `"trailing_edge"`.
    #[serde(default = "default_last_ring")]
    pub last_ring: String,
}

fn default_last_ring() -> String {
    "katz_plotkin".into()
}

impl Default for MeshCase {
    fn default() -> Self {
        Self {
            chordwise: 6,
            spanwise: 10,
            chordwise_spacing: default_spacing(),
            spanwise_spacing: default_spacing(),
            last_ring: default_last_ring(),
        }
    }
}

/// `[flight]`: forward flight and fluid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightCase {
    /// Forward speed U (m/s).
    #[serde(default = "default_one")]
    pub speed_m_s: f64,
    /// Fluid density ρ (kg/m³).
    #[serde(default = "default_one")]
    pub density_kg_m3: f64,
    /// k = ω c / (2U).
    pub reduced_frequency: f64,
    /// Constant root pitch (deg, nose up).
    #[serde(default)]
    pub root_pitch_deg: f64,
}

/// `[flapping]`: φ(t) = A sin(ωt + phase), positive raises the tip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlappingCase {
    /// Amplitude A (deg).
    #[serde(default)]
    pub amplitude_deg: f64,
    /// Phase (deg).
    #[serde(default)]
    pub phase_deg: f64,
    /// `"pitched_chord"` (flap about the pitched root chord, the default) or
    /// `"inertial_x"` (pitch the wing, then flap about the inertial X axis).
    #[serde(default = "default_axis")]
    pub axis: String,
}

impl Default for FlappingCase {
    fn default() -> Self {
        Self { amplitude_deg: 0.0, phase_deg: 0.0, axis: default_axis() }
    }
}

/// `[plunge]`: h(t) = A sin(ωt + phase) along +Z.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlungeCase {
    /// Amplitude A in root chords.
    #[serde(default)]
    pub amplitude_chords: f64,
    /// Phase (deg).
    #[serde(default)]
    pub phase_deg: f64,
}

/// A twisting mode: a sinusoid (`amplitude_deg`, `phase_deg`) or a periodic spline
/// (`knots_deg` at t/T = k/n), or absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwistCase {
    /// Sinusoid amplitude at s = 1 (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_deg: Option<f64>,
    /// Sinusoid phase (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_deg: Option<f64>,
    /// Spline knot values (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knots_deg: Option<Vec<f64>>,
    /// Spanwise shape: polynomial coefficients in s, lowest power first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Vec<f64>>,
}

/// A bending mode, like [`TwistCase`] in root chords.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BendCase {
    /// Sinusoid amplitude (root chords).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_chords: Option<f64>,
    /// Sinusoid phase (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_deg: Option<f64>,
    /// Spline knot values (root chords).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knots_chords: Option<Vec<f64>>,
    /// Spanwise shape: polynomial coefficients in s, lowest power first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Vec<f64>>,
}

/// `[morphing]`: the four modes of Eqs 29–31.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MorphingCase {
    /// First twist (shape s).
    #[serde(default)]
    pub twist1: TwistCase,
    /// Second twist (shape P2).
    #[serde(default)]
    pub twist2: TwistCase,
    /// First bend (shape s²: the tip moves by the amplitude).
    #[serde(default)]
    pub bend1: BendCase,
    /// Second bend (shape P2).
    #[serde(default)]
    pub bend2: BendCase,
}

/// `[time]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeCase {
    /// Steps per flapping period.
    #[serde(default = "default_spp")]
    pub steps_per_period: usize,
    /// Periods to run (steps = periods x steps_per_period, an integer).
    #[serde(default = "default_periods")]
    pub periods: f64,
    /// Periods averaged at the end of the run (Eq 13).
    #[serde(default = "default_one")]
    pub average_periods: f64,
}

impl Default for TimeCase {
    fn default() -> Self {
        Self { steps_per_period: 40, periods: 1.25, average_periods: 1.0 }
    }
}

/// `[wake]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WakeCase {
    /// Free wake (roll-up) or fixed where shed.
    #[serde(default = "default_true")]
    pub free: bool,
    /// Only the newest rows move (0: all).
    #[serde(default)]
    pub free_rows: usize,
    /// Vortex core radius (root chords).
    #[serde(default = "default_core")]
    pub core_radius_chords: f64,
    /// Model one half with mirror images.
    #[serde(default = "default_true")]
    pub symmetry: bool,
}

impl Default for WakeCase {
    fn default() -> Self {
        Self { free: true, free_rows: 0, core_radius_chords: default_core(), symmetry: true }
    }
}

/// `[loads]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadsCase {
    /// `"paper"` (Eqs 7–8) or `"kutta_joukowski"`.
    #[serde(default = "default_forces")]
    pub forces: String,
    /// `"force"` (−Σ F·V_f) or `"pressure"` (Eq 9 as printed).
    #[serde(default = "default_power")]
    pub power: String,
}

impl Default for LoadsCase {
    fn default() -> Self {
        Self { forces: default_forces(), power: default_power() }
    }
}

/// `[ks]`: the deflection constraint of Eq 34.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KsCase {
    /// ρ_KS per root chord.
    #[serde(default = "default_ks_rho")]
    pub rho_per_chord: f64,
    /// w_max in root chords.
    #[serde(default = "default_ks_limit")]
    pub limit_chords: f64,
}

impl Default for KsCase {
    fn default() -> Self {
        Self { rho_per_chord: 150.0, limit_chords: 0.7 }
    }
}

/// A lower limit on a cycle mean in `[optimize]`: `"baseline"` (the unmorphed wing's
/// mean), `"none"` (unconstrained) or a number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LimitCase {
    /// A coefficient.
    Value(f64),
    /// `"baseline"` or `"none"`.
    Word(String),
}

impl Default for LimitCase {
    fn default() -> Self {
        Self::Word("baseline".into())
    }
}

/// `[optimize]`: the problem `flapwing optimize` and `study` solve (paper Sec. V).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeCase {
    /// Free design variables by name (`twist1.amplitude_deg`, `bend1.knots_chords[3]`);
    /// empty: every scheduled coefficient. The others keep the case's values.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variables: Vec<String>,
    /// Bound on twist1's amplitude or knots (deg; Table 1: 45).
    #[serde(default = "default_bound_twist1")]
    pub twist1_bound_deg: f64,
    /// Bound on twist2 (deg; Table 1: 20).
    #[serde(default = "default_bound_twist2")]
    pub twist2_bound_deg: f64,
    /// Bound on bend1 (root chords; Table 1: 0.7).
    #[serde(default = "default_bound_bend1")]
    pub bend1_bound_chords: f64,
    /// Bound on bend2 (root chords; Table 1: 0.3).
    #[serde(default = "default_bound_bend2")]
    pub bend2_bound_chords: f64,
    /// Mean C_L at least: `"baseline"`, `"none"` or a number.
    #[serde(default)]
    pub min_lift: LimitCase,
    /// Mean C_T at least: `"baseline"`, `"none"` or a number.
    #[serde(default)]
    pub min_thrust: LimitCase,
    /// KS_i ≤ 0 over the averaging window (the `[ks]` limit and sharpness).
    #[serde(default = "default_true")]
    pub deflection: bool,
    /// A sinusoid's variables: `"sin_cos"` (`a sin ωt + b cos ωt`, `a² + b² ≤ bound²`)
    /// or `"amplitude_phase"`.
    #[serde(default = "default_sinusoids")]
    pub sinusoids: String,
}

fn default_bound_twist1() -> f64 {
    crate::core::optimize::TABLE1_BOUNDS[0]
}
fn default_bound_twist2() -> f64 {
    crate::core::optimize::TABLE1_BOUNDS[1]
}
fn default_bound_bend1() -> f64 {
    crate::core::optimize::TABLE1_BOUNDS[2]
}
fn default_bound_bend2() -> f64 {
    crate::core::optimize::TABLE1_BOUNDS[3]
}
fn default_sinusoids() -> String {
    "sin_cos".into()
}

impl Default for OptimizeCase {
    fn default() -> Self {
        Self {
            variables: Vec::new(),
            twist1_bound_deg: default_bound_twist1(),
            twist2_bound_deg: default_bound_twist2(),
            bend1_bound_chords: default_bound_bend1(),
            bend2_bound_chords: default_bound_bend2(),
            min_lift: LimitCase::default(),
            min_thrust: LimitCase::default(),
            deflection: true,
            sinusoids: default_sinusoids(),
        }
    }
}

/// A whole case file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub title: Option<String>,
    /// Planform and section.
    pub wing: WingCase,
    /// Resolution.
    #[serde(default)]
    pub mesh: MeshCase,
    /// Flight and fluid.
    pub flight: FlightCase,
    /// Flapping.
    #[serde(default)]
    pub flapping: FlappingCase,
    /// Plunge.
    #[serde(default)]
    pub plunge: PlungeCase,
    /// Morphing.
    #[serde(default)]
    pub morphing: MorphingCase,
    /// Time.
    #[serde(default)]
    pub time: TimeCase,
    /// Wake.
    #[serde(default)]
    pub wake: WakeCase,
    /// Loads.
    #[serde(default)]
    pub loads: LoadsCase,
    /// Deflection constraint.
    #[serde(default)]
    pub ks: KsCase,
    /// The optimization problem.
    #[serde(default)]
    pub optimize: OptimizeCase,
}

impl Case {
    /// Read `path`, apply `overrides` (`key=value`), deserialise and validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, CaseError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| CaseError::Io { file: file.clone(), reason: e.to_string() })?;
        Self::from_toml_str(&text, &file, overrides)
    }

    /// Parse case text (`file` names it in errors).
    pub fn from_toml_str(text: &str, file: &str, overrides: &[String]) -> Result<Self, CaseError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| syntax_error(file, text, &e))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let case: Case = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            CaseError::Invalid { file: file.into(), key, reason: e.into_inner().message().trim().to_string() }
        })?;
        case.resolve_in(file)?;
        case.settings_in(file)?;
        Ok(case)
    }

    /// The `[optimize]` section as the optimizer's settings (validated; whether the
    /// named variables exist is checked against the schedules by
    /// [`crate::core::optimize::Problem::with_settings`]).
    pub fn optimize_settings(&self) -> Result<crate::core::optimize::Settings, CaseError> {
        self.settings_in("case")
    }

    fn settings_in(&self, file: &str) -> Result<crate::core::optimize::Settings, CaseError> {
        let v = Validator { file };
        let o = &self.optimize;
        let bounds = [o.twist1_bound_deg, o.twist2_bound_deg, o.bend1_bound_chords, o.bend2_bound_chords];
        let keys = [
            "optimize.twist1_bound_deg",
            "optimize.twist2_bound_deg",
            "optimize.bend1_bound_chords",
            "optimize.bend2_bound_chords",
        ];
        for (k, b) in keys.iter().zip(bounds) {
            v.positive(k, b)?;
        }
        let limit = |key: &str, l: &LimitCase| match l {
            LimitCase::Value(x) if x.is_finite() => Ok(Some(Some(*x))),
            LimitCase::Word(w) if w == "baseline" => Ok(Some(None)),
            LimitCase::Word(w) if w == "none" => Ok(None),
            _ => Err(v.err(key, "must be \"baseline\", \"none\" or a number")),
        };
        let sin_cos = match o.sinusoids.as_str() {
            "sin_cos" => true,
            "amplitude_phase" => false,
            other => {
                return Err(v.err("optimize.sinusoids", &format!("`{other}` is not one of sin_cos, amplitude_phase")));
            }
        };
        Ok(crate::core::optimize::Settings {
            free: (!o.variables.is_empty()).then(|| o.variables.clone()),
            bounds,
            lift: limit("optimize.min_lift", &o.min_lift)?,
            thrust: limit("optimize.min_thrust", &o.min_thrust)?,
            deflection: o.deflection,
            sin_cos,
        })
    }

    /// The case as TOML text (every default written out), a file `simulate` runs as is.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise case: {e}\n"))
    }

    /// Resolve into SI units and radians.
    pub fn resolve(&self) -> Result<Params<f64>, CaseError> {
        self.resolve_in("case")
    }

    fn resolve_in(&self, file: &str) -> Result<Params<f64>, CaseError> {
        let v = Validator { file };
        let w = &self.wing;
        v.positive("wing.aspect_ratio", w.aspect_ratio)?;
        v.positive("wing.chord_m", w.chord_m)?;
        v.positive("wing.taper_ratio", w.taper_ratio)?;
        v.finite("wing.sweep_deg", w.sweep_deg)?;
        if w.sweep_deg.abs() >= 80.0 {
            return Err(v.err("wing.sweep_deg", "must lie within ±80 deg"));
        }
        let camber = parse_camber(&w.camber).map_err(|r| v.err("wing.camber", &r))?;
        let c = w.chord_m;
        let span = w.aspect_ratio * c * 0.5 * (1.0 + w.taper_ratio);
        let m = &self.mesh;
        v.count("mesh.chordwise", m.chordwise, 2)?;
        v.count("mesh.spanwise", m.spanwise, 1)?;
        let cs = parse_spacing(&m.chordwise_spacing).map_err(|r| v.err("mesh.chordwise_spacing", &r))?;
        let ss = parse_spacing(&m.spanwise_spacing).map_err(|r| v.err("mesh.spanwise_spacing", &r))?;
        let last_ring = match m.last_ring.as_str() {
            "katz_plotkin" => LastRing::KatzPlotkin,
            "trailing_edge" => LastRing::TrailingEdge,
            o => {
                return Err(
                    v.err("mesh.last_ring", &format!("`{o}` is not one of \"katz_plotkin\", \"trailing_edge\""))
                );
            }
        };
        let f = &self.flight;
        v.positive("flight.speed_m_s", f.speed_m_s)?;
        v.positive("flight.density_kg_m3", f.density_kg_m3)?;
        v.positive("flight.reduced_frequency", f.reduced_frequency)?;
        v.finite("flight.root_pitch_deg", f.root_pitch_deg)?;
        v.finite("flapping.amplitude_deg", self.flapping.amplitude_deg)?;
        v.finite("flapping.phase_deg", self.flapping.phase_deg)?;
        if self.flapping.amplitude_deg.abs() > 90.0 {
            return Err(v.err("flapping.amplitude_deg", "must lie within ±90 deg"));
        }
        let axis = match self.flapping.axis.as_str() {
            "inertial_x" => FlapAxis::InertialX,
            "pitched_chord" => FlapAxis::PitchedChord,
            other => {
                return Err(
                    v.err("flapping.axis", &format!("`{other}` is not one of \"inertial_x\", \"pitched_chord\""))
                );
            }
        };
        v.finite("plunge.amplitude_chords", self.plunge.amplitude_chords)?;
        v.finite("plunge.phase_deg", self.plunge.phase_deg)?;
        let t = &self.time;
        v.count("time.steps_per_period", t.steps_per_period, 4)?;
        v.positive("time.periods", t.periods)?;
        v.positive("time.average_periods", t.average_periods)?;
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
        let wk = &self.wake;
        v.positive("wake.core_radius_chords", wk.core_radius_chords)?;
        let forces = match self.loads.forces.as_str() {
            "paper" => ForceModel::Paper,
            "kutta_joukowski" => ForceModel::KuttaJoukowski,
            o => return Err(v.err("loads.forces", &format!("`{o}` is not one of \"paper\", \"kutta_joukowski\""))),
        };
        let power = match self.loads.power.as_str() {
            "force" => PowerModel::Force,
            "pressure" => PowerModel::Pressure,
            o => return Err(v.err("loads.power", &format!("`{o}` is not one of \"force\", \"pressure\""))),
        };
        v.positive("ks.rho_per_chord", self.ks.rho_per_chord)?;
        v.finite("ks.limit_chords", self.ks.limit_chords)?;
        let morphing = self.morphing(&v, c, span)?;
        Ok(Params {
            wing: Wing {
                span_m: span,
                root_chord_m: c,
                taper_ratio: w.taper_ratio,
                sweep_rad: w.sweep_deg.to_radians(),
                camber,
            },
            mesh: MeshParams {
                chordwise: m.chordwise,
                spanwise: m.spanwise,
                chordwise_spacing: cs,
                spanwise_spacing: ss,
                last_ring,
            },
            motion: Motion {
                speed_m_s: f.speed_m_s,
                density_kg_m3: f.density_kg_m3,
                omega_rad_s: 2.0 * f.speed_m_s * f.reduced_frequency / c,
                root_pitch_rad: f.root_pitch_deg.to_radians(),
                flap_amplitude_rad: self.flapping.amplitude_deg.to_radians(),
                flap_phase_rad: self.flapping.phase_deg.to_radians(),
                flap_axis: axis,
                plunge_amplitude_m: self.plunge.amplitude_chords * c,
                plunge_phase_rad: self.plunge.phase_deg.to_radians(),
            },
            morphing,
            time: TimeParams { steps_per_period: t.steps_per_period, steps, average_from: steps - window },
            wake: WakeParams {
                free: wk.free,
                free_rows: wk.free_rows,
                core_radius_m: wk.core_radius_chords * c,
                symmetry: wk.symmetry,
            },
            forces,
            power,
            ks_rho_per_m: self.ks.rho_per_chord / c,
            ks_limit_m: self.ks.limit_chords * c,
        })
    }

    fn morphing(&self, v: &Validator, c: f64, span: f64) -> Result<Morphing<f64>, CaseError> {
        let p2 = vec![0.0, 0.0, 15.0, -28.0, 12.0];
        let mo = &self.morphing;
        let twist = |name: &str, t: &TwistCase, default: Vec<f64>| -> Result<Mode<f64>, CaseError> {
            let key = format!("morphing.{name}");
            let schedule =
                schedule(v, &key, t.amplitude_deg, t.phase_deg, t.knots_deg.as_deref(), "_deg", 1f64.to_radians())?;
            Ok(Mode { shape: shape(v, &key, t.shape.as_ref(), default)?, schedule })
        };
        let bend = |name: &str, b: &BendCase, default: Vec<f64>| -> Result<Mode<f64>, CaseError> {
            let key = format!("morphing.{name}");
            let schedule = schedule(v, &key, b.amplitude_chords, b.phase_deg, b.knots_chords.as_deref(), "_chords", c)?;
            Ok(Mode { shape: shape(v, &key, b.shape.as_ref(), default)?, schedule })
        };
        let out = Morphing {
            twist1: twist("twist1", &mo.twist1, vec![0.0, 1.0])?,
            twist2: twist("twist2", &mo.twist2, p2.clone())?,
            bend1: bend("bend1", &mo.bend1, vec![0.0, 0.0, 1.0])?,
            bend2: bend("bend2", &mo.bend2, p2)?,
        };
        // Foreshortening needs the tip deflection below the semispan (modes docs).
        let peak = |m: &Mode<f64>| {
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
        CaseError::Invalid { file: self.file.into(), key: key.into(), reason: reason.into() }
    }
    fn finite(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x.is_finite() { Ok(()) } else { Err(self.err(key, &format!("must be finite, got {x}"))) }
    }
    fn positive(&self, key: &str, x: f64) -> Result<(), CaseError> {
        self.finite(key, x)?;
        if x > 0.0 { Ok(()) } else { Err(self.err(key, &format!("must be positive, got {x}"))) }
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

fn parse_spacing(s: &str) -> Result<Spacing, String> {
    match s {
        "uniform" => Ok(Spacing::Uniform),
        "cosine" => Ok(Spacing::Cosine),
        o => Err(format!("`{o}` is not one of \"uniform\", \"cosine\"")),
    }
}

fn syntax_error(file: &str, text: &str, e: &toml::de::Error) -> CaseError {
    let line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1)).unwrap_or(1);
    CaseError::Syntax { file: file.into(), line, reason: e.message().trim().replace('\n', " ") }
}

/// Apply one `key=value` override (the value parsed as TOML, a bare word as a string).
fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), CaseError> {
    let bad =
        |key: &str, reason: &str| CaseError::Invalid { file: "--set".into(), key: key.into(), reason: reason.into() };
    let (key, raw) = spec.split_once('=').ok_or_else(|| bad(spec, "expected key=value"))?;
    let key = key.trim();
    let value = parse_value(raw.trim()).ok_or_else(|| bad(key, &format!("`{raw}` is not a TOML value")))?;
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(key, "empty key segment"));
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| bad(key, &format!("`{p}` is not a table")))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

fn parse_value(raw: &str) -> Option<toml::Value> {
    let parsed: Result<toml::Table, _> = toml::from_str(&format!("v = {raw}"));
    match parsed {
        Ok(mut t) => t.remove("v"),
        Err(_) if !raw.is_empty() && raw.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') => {
            Some(toml::Value::String(raw.to_string()))
        }
        Err(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "[wing]\naspect_ratio = 6\n[flight]\nreduced_frequency = 0.1\n";

    #[test]
    fn defaults_are_the_paper_case_resolution() {
        let c = Case::from_toml_str(MIN, "t.toml", &[]).expect("valid");
        let p = c.resolve().expect("valid");
        assert_eq!((p.mesh.chordwise, p.mesh.spanwise, p.time.steps, p.time.average_from), (6, 10, 50, 10));
        assert!((p.wing.span_m - 6.0).abs() < 1e-15);
    }

    #[test]
    fn overrides_set_nested_keys() {
        let sets = [
            "morphing.twist1.amplitude_deg=45".to_string(),
            "wing.camber=8312".to_string(),
            "wake.free=false".to_string(),
        ];
        let c = Case::from_toml_str(MIN, "t.toml", &sets).expect("valid");
        let p = c.resolve().expect("valid");
        assert!(matches!(p.morphing.twist1.schedule, Schedule::Sinusoid { .. }));
        assert_eq!(p.wing.camber, Camber::Naca4 { m: 0.08, p: 0.3 });
        assert!(!p.wake.free);
    }

    #[test]
    fn errors_name_the_key() {
        let e = Case::from_toml_str(MIN, "t.toml", &["wing.aspect_ratio=-1".into()]).unwrap_err().to_string();
        assert!(e.contains("wing.aspect_ratio") && e.contains("positive"), "{e}");
        let e = Case::from_toml_str(MIN, "t.toml", &["mesh.chordwise=\"six\"".into()]).unwrap_err().to_string();
        assert!(e.contains("mesh.chordwise"), "{e}");
        let e = Case::from_toml_str(MIN, "t.toml", &["wing.camber=\"9x12\"".into()]).unwrap_err().to_string();
        assert!(e.contains("wing.camber"), "{e}");
        let e = Case::from_toml_str(MIN, "t.toml", &["flight.speed_m_s=nan".into()]).unwrap_err().to_string();
        assert!(e.contains("flight.speed_m_s") && e.contains("finite"), "{e}");
    }

    #[test]
    fn case_round_trips_through_toml() {
        let c = Case::from_toml_str(MIN, "t.toml", &["morphing.bend1.knots_chords=[0.1,0.2,0.0,-0.1,0,0,0]".into()])
            .expect("valid");
        let again = Case::from_toml_str(&c.to_toml_string(), "again.toml", &[]).expect("round trip");
        assert_eq!(c, again);
    }
}
