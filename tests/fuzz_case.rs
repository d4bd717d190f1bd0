//! The case parser under fuzzing: shipped cases mutated at random (bytes, lines, keys
//! set to values of every kind and size) must be accepted or refused with an error,
//! never a panic; an accepted case must resolve, estimate its cost and, where that is
//! small, compute its first step without one either.

#![allow(clippy::expect_used)] // test helpers stop the test on failure

use flapwing::case::Case;
use flapwing::cases::SHIPPED;
use flapwing::core::estimate::{Estimate, Size};
use flapwing::core::solver::Simulation;
use proptest::prelude::*;

/// Keys of the case schema (and a few that are not), the targets of `--set` mutations.
const KEYS: &[&str] = &[
    "wing",
    "wing.aspect_ratio",
    "wing.chord_m",
    "wing.camber",
    "wing.taper_ratio",
    "wing.sweep_deg",
    "mesh",
    "mesh.chordwise",
    "mesh.spanwise",
    "mesh.chordwise_spacing",
    "mesh.last_ring",
    "flight",
    "flight.speed_m_s",
    "flight.density_kg_m3",
    "flight.reduced_frequency",
    "flight.root_pitch_deg",
    "flapping.amplitude_deg",
    "flapping.phase_deg",
    "flapping.axis",
    "plunge.amplitude_chords",
    "morphing",
    "morphing.twist1",
    "morphing.twist1.amplitude_deg",
    "morphing.twist1.knots_deg",
    "morphing.bend1.knots_chords",
    "morphing.bend1.shape",
    "morphing.twist2.phase_deg",
    "time",
    "time.steps_per_period",
    "time.periods",
    "time.average_periods",
    "wake.free",
    "wake.free_rows",
    "wake.core_radius_chords",
    "wake.symmetry",
    "biot_savart.method",
    "biot_savart.theta",
    "loads.forces",
    "loads.power",
    "ks.rho_per_chord",
    "ks.limit_chords",
    "optimize.variables",
    "optimize.min_lift",
    "optimize.twist1_bound_deg",
    "optimize.sinusoids",
    "optimize.ftol_rel",
    "optimize.xtol_rel",
    "title",
    "nonsense",
    "wing.nonsense",
    "a.b.c.d",
];

/// Values of every TOML kind, sizes from zero to absurd.
const VALUES: &[&str] = &[
    "0",
    "1",
    "-1",
    "3",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "0.5",
    "2.5",
    "true",
    "false",
    "\"\"",
    "\"flat\"",
    "\"8312\"",
    "\"9x12\"",
    "\"cosine\"",
    "\"baseline\"",
    "[]",
    "[3]",
    "[1, 2, 3, 4, 5, 6, 7]",
    "[[1]]",
    "{}",
    "{ a = 1 }",
    "[1e300, -1e300]",
    "\"none\"",
    "1979-05-27",
    "[\"x\"]",
    "12345678",
];

/// Parse, resolve, estimate and (when small) take the first step; panics only if the
/// code under test does.
fn exercise(text: &str, sets: &[String]) {
    let Ok(case) = Case::from_toml_str(text, "fuzz.toml", sets) else { return };
    let Ok(params) = case.resolve() else { panic!("a parsed case resolves") };
    let _ = case.optimize_settings();
    let _ = case.to_toml_string();
    let e = Estimate::of(Size::of(&params));
    if e.pairs < 5e7 && e.memory_bytes < 1e9 {
        let _ = Simulation::new(params).advance();
    }
}

fn shipped_case() -> impl Strategy<Value = &'static str> {
    (0..SHIPPED.len()).prop_map(|k| SHIPPED[k].1)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Byte edits: a character replaced, deleted or inserted at random places.
    #[test]
    fn byte_edits_never_panic(text in shipped_case(), edits in prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, prop::sample::select(vec!['0', '9', '.', '-', '=', '[', ']', '"', '\n', 'e', ' ', '{', ','])), 1..6)) {
        let mut chars: Vec<char> = text.chars().collect();
        for (at, op, c) in edits {
            if chars.is_empty() { break; }
            let i = at.index(chars.len());
            match op {
                0 => chars[i] = c,
                1 => { chars.remove(i); }
                _ => chars.insert(i, c),
            }
        }
        exercise(&chars.into_iter().collect::<String>(), &[]);
    }

    /// Whole lines dropped or duplicated.
    #[test]
    fn line_edits_never_panic(text in shipped_case(), drop in prop::collection::vec(any::<prop::sample::Index>(), 0..4), dup in prop::collection::vec(any::<prop::sample::Index>(), 0..3)) {
        let mut lines: Vec<&str> = text.lines().collect();
        for d in drop { if !lines.is_empty() { let i = d.index(lines.len()); lines.remove(i); } }
        for d in dup { if !lines.is_empty() { let i = d.index(lines.len()); lines.insert(i, lines[i]); } }
        exercise(&lines.join("\n"), &[]);
    }

    /// Keys set to values of any kind (`--set KEY=VALUE`).
    #[test]
    fn overrides_never_panic(text in shipped_case(), sets in prop::collection::vec((prop::sample::select(KEYS), prop::sample::select(VALUES)), 1..4)) {
        let sets: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
        exercise(text, &sets);
    }
}
