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
mod overrides;
mod resolve;
pub(crate) mod shape;
pub use overrides::set_by_overrides;
pub use shape::cut;

use overrides::{apply_override, overrides_under, syntax_error};

use crate::core::params::{FlapAxis, ForceModel, LastRing, Params, PowerModel, Spacing};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A case-file problem: which file, which key, why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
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

/// The largest case file read (1 MiB; the shipped ones are under 2 KiB).
pub const MAX_CASE_BYTES: u64 = 1 << 20;

/// The 1-based line of byte `at` of `text` (an error's span start; a key at the start
/// of line 2 is on line 2).
pub fn line_of(text: &str, at: usize) -> usize {
    let at = at.min(text.len());
    text.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1
}

impl CaseError {
    /// An [`CaseError::Invalid`] with the key and the reason cut to a readable length
    /// (a message never echoes a long input whole).
    pub fn invalid(file: &str, key: &str, reason: &str) -> Self {
        Self::Invalid { file: shape::cut(file, 200), key: shape::cut(key, 80), reason: shape::cut(reason, 300) }
    }

    /// This error with `--set` named as its source where its key, or a table above it,
    /// is one that `overrides` (`key=value`, as given to [`Case::load`]) set: the
    /// value came from the command line, not from the file.
    pub fn blamed_on_overrides(self, overrides: &[String]) -> Self {
        match self {
            Self::Invalid { file, key, reason } => {
                let file = if set_by_overrides(overrides, &key) {
                    "--set".into()
                } else if overrides_under(overrides, &key) {
                    // A key under the one refused came from --set (a new mode's amplitude,
                    // a mode's knots), the rest of it perhaps from the file.
                    format!("{file} with --set")
                } else {
                    file
                };
                Self::Invalid { file, key, reason }
            }
            other => other,
        }
    }
}

/// 1.0: the default chord (m), taper ratio, speed (m/s) and density (kg/m³) of the
/// two sections that have required keys (`[wing]`, `[flight]`); every other section's
/// defaults are its `Default` impl (`#[serde(default)]` on the section).
fn one() -> f64 {
    1.0
}

/// `"flat"`: the default camber.
fn flat() -> CamberCode {
    CamberCode::Text("flat".into())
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
    #[serde(default = "one")]
    pub chord_m: f64,
    /// `"flat"` or a NACA 4-digit code (`"8312"`: 8 % camber at 30 % chord).
    #[serde(default = "flat")]
    pub camber: CamberCode,
    /// Tip chord over root chord.
    #[serde(default = "one")]
    pub taper_ratio: f64,
    /// Leading-edge sweep (deg, positive aft).
    #[serde(default)]
    pub sweep_deg: f64,
}

/// `[mesh]`: panels on the semispan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshCase {
    /// Chordwise panels M.
    pub chordwise: usize,
    /// Spanwise panels N on the semispan.
    pub spanwise: usize,
    /// `"uniform"` or `"cosine"`.
    pub chordwise_spacing: Spacing,
    /// `"uniform"` or `"cosine"`.
    pub spanwise_spacing: Spacing,
    /// `"katz_plotkin"` (last ring a quarter panel past the trailing edge) or
    /// `"trailing_edge"`.
    pub last_ring: LastRing,
}

impl Default for MeshCase {
    /// The paper's Sec. IV resolution: 6 x 10 uniform panels, the Katz & Plotkin last ring.
    fn default() -> Self {
        Self {
            chordwise: 6,
            spanwise: 10,
            chordwise_spacing: Spacing::Uniform,
            spanwise_spacing: Spacing::Uniform,
            last_ring: LastRing::KatzPlotkin,
        }
    }
}

/// `[flight]`: forward flight and fluid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightCase {
    /// Forward speed U (m/s).
    #[serde(default = "one")]
    pub speed_m_s: f64,
    /// Fluid density ρ (kg/m³).
    #[serde(default = "one")]
    pub density_kg_m3: f64,
    /// k = ω c / (2U).
    pub reduced_frequency: f64,
    /// Constant root pitch (deg, nose up).
    #[serde(default)]
    pub root_pitch_deg: f64,
}

/// `[flapping]`: φ(t) = A sin(ωt + phase), positive raises the tip.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlappingCase {
    /// Amplitude A (deg).
    pub amplitude_deg: f64,
    /// Phase (deg).
    pub phase_deg: f64,
    /// `"pitched_chord"` (flap about the pitched root chord, the default) or
    /// `"inertial_x"` (pitch the wing, then flap about the inertial X axis).
    pub axis: FlapAxis,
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
#[serde(deny_unknown_fields, default)]
pub struct TimeCase {
    /// Steps per flapping period.
    pub steps_per_period: usize,
    /// Periods to run (steps = periods x steps_per_period, an integer).
    pub periods: f64,
    /// Periods averaged at the end of the run (Eq 13).
    pub average_periods: f64,
}

impl Default for TimeCase {
    /// The paper's: 40 steps per period, 1.25 periods, the last one averaged.
    fn default() -> Self {
        Self { steps_per_period: 40, periods: 1.25, average_periods: 1.0 }
    }
}

/// `[wake]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WakeCase {
    /// Free wake (roll-up) or fixed where shed.
    pub free: bool,
    /// Only the newest rows move (0: all).
    pub free_rows: usize,
    /// Vortex core radius (root chords).
    pub core_radius_chords: f64,
    /// Model one half with mirror images.
    pub symmetry: bool,
}

impl Default for WakeCase {
    /// A free wake, every row moving, a core of 0.05 chords, symmetry.
    fn default() -> Self {
        Self { free: true, free_rows: 0, core_radius_chords: 0.05, symmetry: true }
    }
}

/// `[loads]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadsCase {
    /// `"paper"` (Eqs 7–8) or `"kutta_joukowski"`.
    pub forces: ForceModel,
    /// `"force"` (−Σ F·V_f) or `"pressure"` (Eq 9 as printed).
    pub power: PowerModel,
}

/// `[ks]`: the deflection constraint of Eq 34.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KsCase {
    /// ρ_KS per root chord.
    pub rho_per_chord: f64,
    /// w_max in root chords.
    pub limit_chords: f64,
}

impl Default for KsCase {
    /// The paper's: ρ_KS = 150 per chord, w_max = 0.7 chords.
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
#[serde(deny_unknown_fields, default)]
pub struct OptimizeCase {
    /// Free design variables by name (`twist1.amplitude_deg`, `bend1.knots_chords[3]`);
    /// empty: every scheduled coefficient. The others keep the case's values.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variables: Vec<String>,
    /// Bound on twist1's amplitude or knots (deg; Table 1: 45).
    pub twist1_bound_deg: f64,
    /// Bound on twist2 (deg; Table 1: 20).
    pub twist2_bound_deg: f64,
    /// Bound on bend1 (root chords; Table 1: 0.7).
    pub bend1_bound_chords: f64,
    /// Bound on bend2 (root chords; Table 1: 0.3).
    pub bend2_bound_chords: f64,
    /// Mean C_L at least: `"baseline"`, `"none"` or a number.
    pub min_lift: LimitCase,
    /// Mean C_T at least: `"baseline"`, `"none"` or a number.
    pub min_thrust: LimitCase,
    /// KS_i ≤ 0 over the averaging window (the `[ks]` limit and sharpness).
    pub deflection: bool,
    /// A sinusoid's variables: `"sin_cos"` (`a sin ωt + b cos ωt`, `a² + b² ≤ bound²`)
    /// or `"amplitude_phase"`.
    pub sinusoids: Sinusoids,
    /// SLSQP stops when η moves by less than this, relative, between accepted steps.
    /// (Written out only where it is not the default, so that a case written before
    /// the key existed reads back as the same text: a sweep resumes over it.)
    #[serde(skip_serializing_if = "is_default_ftol")]
    pub ftol_rel: f64,
    /// SLSQP stops when the variables (scaled by their bounds) move by less than this,
    /// relative, between accepted steps (written out as `ftol_rel` is).
    #[serde(skip_serializing_if = "is_default_xtol")]
    pub xtol_rel: f64,
}

fn is_default_ftol(x: &f64) -> bool {
    *x == crate::core::optimize::FTOL_REL
}

fn is_default_xtol(x: &f64) -> bool {
    *x == crate::core::optimize::XTOL_REL
}

/// How `[optimize]` makes a sinusoid's variables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sinusoids {
    /// `a sin ωt + b cos ωt` with `a² + b² ≤ bound²`.
    #[default]
    SinCos,
    /// The amplitude and the phase.
    AmplitudePhase,
}

impl OptimizeCase {
    /// Whether sinusoids are optimized as sine and cosine parts (`sinusoids = "sin_cos"`).
    pub fn sin_cos(&self) -> bool {
        self.sinusoids == Sinusoids::SinCos
    }
}

impl Default for OptimizeCase {
    /// The paper's problem: every coefficient free, the bounds of Table 1, lift and
    /// thrust at least the baseline's, the deflection constraint, sinusoids as sine and
    /// cosine parts.
    fn default() -> Self {
        let [twist1, twist2, bend1, bend2] = crate::core::optimize::TABLE1_BOUNDS;
        Self {
            variables: Vec::new(),
            twist1_bound_deg: twist1,
            twist2_bound_deg: twist2,
            bend1_bound_chords: bend1,
            bend2_bound_chords: bend2,
            min_lift: LimitCase::default(),
            min_thrust: LimitCase::default(),
            deflection: true,
            sinusoids: Sinusoids::SinCos,
            ftol_rel: crate::core::optimize::FTOL_REL,
            xtol_rel: crate::core::optimize::XTOL_REL,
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
    /// How the Biot–Savart sums over the wake are evaluated.
    #[serde(default, skip_serializing_if = "BiotSavartCase::is_default")]
    pub biot_savart: BiotSavartCase,
    /// How the window and `render` draw the case (no effect on any result).
    #[serde(default, skip_serializing_if = "ViewCase::is_default")]
    pub view: ViewCase,
}

/// `[biot_savart]`: exact direct sums, mixed precision or the far-field tree
/// (docs/case-file.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BiotSavartCase {
    /// `"auto"` (direct in a run whose largest sum is small; in a larger one mixed
    /// precision from the first step, and the tree where it pays), `"direct"`,
    /// `"tree"` or `"mixed"`.
    pub method: crate::core::biot_savart::Method,
    /// The tree's opening ratio θ, between 0 and 1 (smaller: more accurate, slower).
    pub theta: f64,
}

impl Default for BiotSavartCase {
    /// `auto`, with the default opening ratio.
    fn default() -> Self {
        Self { method: crate::core::biot_savart::Method::Auto, theta: crate::core::biot_savart::DEFAULT_THETA }
    }
}

impl BiotSavartCase {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// `[view]`: how the case is drawn.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViewCase {
    /// How the wake is drawn.
    pub wake: WakeDisplay,
}

impl ViewCase {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// How the wake is drawn (`[view] wake`, `render --wake`, the window's choice).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum WakeDisplay {
    /// A translucent sheet coloured by the local vortex-sheet strength (the circulation
    /// jump across ring edges), with the vortex cores as tubes.
    #[default]
    Sheet,
    /// Every ring edge as a line coloured by its circulation jump, with the cores.
    Filaments,
    /// The tip (and, where the loading makes one, root) vortex cores alone.
    Cores,
    /// Opaque panels coloured by ring circulation (the drawing before the sheet).
    Panels,
}

impl WakeDisplay {
    /// Every mode, in the window's order.
    pub const ALL: [Self; 4] = [Self::Sheet, Self::Filaments, Self::Cores, Self::Panels];

    /// The name used in case files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sheet => "sheet",
            Self::Filaments => "filaments",
            Self::Cores => "cores",
            Self::Panels => "panels",
        }
    }
}

impl Case {
    /// Read `path` (at most [`MAX_CASE_BYTES`]), apply `overrides` (`key=value`),
    /// deserialise and validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, CaseError> {
        use std::io::Read;
        // A path past 300 characters cut in messages (the docs' promise for long inputs).
        let file = cut(&path.display().to_string(), 300);
        let io = |reason: String| CaseError::Io { file: file.clone(), reason };
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_CASE_BYTES + 1).read_to_end(&mut bytes))
            .map_err(|e| io(e.to_string()))?;
        if bytes.len() as u64 > MAX_CASE_BYTES {
            return Err(io(format!("larger than {} KiB, which no case file is", MAX_CASE_BYTES / 1024)));
        }
        let text = String::from_utf8(bytes).map_err(|_| io("not UTF-8 text".into()))?;
        Self::from_toml_str(&text, &file, overrides)
    }

    /// Parse case text (`file` names it in errors).
    pub fn from_toml_str(text: &str, file: &str, overrides: &[String]) -> Result<Self, CaseError> {
        let case = Self::from_toml_str_unchecked(text, file, overrides)?;
        case.resolve_in(file)?;
        case.settings_in(file)?;
        Ok(case)
    }

    /// Parse case text into its sections, without the checks of values that
    /// [`Case::from_toml_str`] makes after it (ranges, the mesh, the time).
    pub fn from_toml_str_unchecked(text: &str, file: &str, overrides: &[String]) -> Result<Self, CaseError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| syntax_error(file, text, &e))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        shape::check(&table, file)?;
        let copy = table.clone();
        let case: Case = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let mut key = e.path().to_string();
            let mut message = e.into_inner().message().to_string();
            // "missing field `wing`" at the root, whose path is ".": the missing key
            // itself is named.
            if let Some(field) = message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
                key = if key == "." { field.to_string() } else { format!("{key}.{field}") };
                message = "missing: a case must give it (docs/case-file.md lists every key)".into();
            }
            let reason = shape::named_variants(copy, &key, &message).unwrap_or_else(|| shape::plain(&message));
            CaseError::invalid(file, &key, &reason)
        })?;
        Ok(case)
    }

    /// The `[optimize]` section as the optimizer's settings (validated; whether the
    /// named variables exist is checked against the schedules by
    /// [`crate::core::optimize::Problem::with_settings`]).
    pub fn optimize_settings(&self) -> Result<crate::core::optimize::Settings, CaseError> {
        self.settings_in("case")
    }

    /// The case as TOML text (its defaults written out, but those serialized only where
    /// set), a file `simulate` runs as is.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise case: {e}\n"))
    }

    /// Resolve into SI units and radians.
    pub fn resolve(&self) -> Result<Params<f64>, CaseError> {
        self.resolve_in("case")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::params::Camber;
    use crate::core::schedule::Schedule;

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
        let e = Case::from_toml_str(MIN, "t.toml", &["biot_savart.theta=1.5".into()]).unwrap_err().to_string();
        assert!(e.contains("biot_savart.theta") && e.contains("between 0 and 1"), "{e}");
        let e = Case::from_toml_str(MIN, "t.toml", &["biot_savart.method=\"fast\"".into()]).unwrap_err().to_string();
        assert!(e.contains("biot_savart.method") && e.contains("auto"), "{e}");
        // Angles past the perpendicular: refused as the optimizer's twist bounds are.
        for (set, key, within) in [
            ("flight.root_pitch_deg=1e300", "flight.root_pitch_deg", "±180"),
            ("morphing.twist1.amplitude_deg=-91", "morphing.twist1.amplitude_deg", "±90"),
            ("morphing.twist2.knots_deg=[0, 1e300, 0]", "morphing.twist2.knots_deg", "±90"),
        ] {
            let e = Case::from_toml_str(MIN, "t.toml", &[set.into()]).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(&format!("within {within} deg")), "{set}: {e}");
        }
        let ok = ["morphing.twist1.amplitude_deg=90".into(), "flight.root_pitch_deg=-180".into()];
        assert!(Case::from_toml_str(MIN, "t.toml", &ok).is_ok());
    }

    #[test]
    fn case_round_trips_through_toml() {
        let c = Case::from_toml_str(MIN, "t.toml", &["morphing.bend1.knots_chords=[0.1,0.2,0.0,-0.1,0,0,0]".into()])
            .expect("valid");
        let again = Case::from_toml_str(&c.to_toml_string(), "again.toml", &[]).expect("round trip");
        assert_eq!(c, again);
    }

    /// The stopping tolerances are written only where they are not the defaults: a
    /// case written before the keys existed is the same text (a sweep resumes over its
    /// points' files), and a set one reads back.
    #[test]
    fn stopping_tolerances_are_written_only_when_set() {
        let plain = Case::from_toml_str(MIN, "t.toml", &[]).expect("valid").to_toml_string();
        assert!(!plain.contains("ftol_rel") && !plain.contains("xtol_rel"), "{plain}");
        let c = Case::from_toml_str(MIN, "t.toml", &["optimize.ftol_rel=1e-5".into()]).expect("valid");
        let text = c.to_toml_string();
        assert!(text.contains("ftol_rel = 0.00001") && !text.contains("xtol_rel"), "{text}");
        let again = Case::from_toml_str(&text, "again.toml", &[]).expect("round trip");
        assert_eq!(again.optimize_settings().expect("settings").ftol_rel, 1e-5);
        assert_eq!(c, again);
    }
}
