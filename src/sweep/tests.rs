use super::*;

fn spec(text: &str) -> Result<Spec, SweepError> {
    Spec::from_toml_str(text, Path::new("map.toml"), |base| {
        let text = crate::cases::shipped(base).ok_or_else(|| format!("{base}: no such case"))?;
        Ok((format!("{base} (shipped)"), text.to_string()))
    })
}

fn err(text: &str) -> String {
    match spec(text).and_then(|s| s.points()) {
        Ok(p) => panic!("accepted, {} points", p.len()),
        Err(e) => e.to_string(),
    }
}

const ISSUE_EXAMPLE: &str = r#"
base = "paper-k0.75.toml"
command = "simulate"
combine = "product"
[axes]
"flight.reduced_frequency" = [0.25, 0.5, 0.75]
"flapping.amplitude_deg" = { from = 15.0, to = 45.0, count = 3 }
"#;

#[test]
fn a_product_runs_the_last_axis_fastest_in_the_files_order() {
    let s = spec(ISSUE_EXAMPLE).expect("the issue's example");
    assert_eq!(s.axes[0].key, "flight.reduced_frequency", "the file's order, not sorted");
    let points = s.points().expect("valid points");
    assert_eq!(points.len(), 9);
    let texts: Vec<String> = points.iter().map(|p| s.describe(&p.values)).collect();
    assert_eq!(texts[0], "flight.reduced_frequency = 0.25, flapping.amplitude_deg = 15.0");
    assert_eq!(texts[1], "flight.reduced_frequency = 0.25, flapping.amplitude_deg = 30.0");
    assert_eq!(texts[8], "flight.reduced_frequency = 0.75, flapping.amplitude_deg = 45.0");
    // Each point's case is the base with its values set: the same case `--set` makes.
    let by_hand = Case::from_toml_str(
        crate::cases::shipped("paper-k0.75").unwrap(),
        "x",
        &["flight.reduced_frequency=0.5".into(), "flapping.amplitude_deg=45.0".into()],
    )
    .unwrap();
    assert_eq!(points[5].case.to_toml_string(), by_hand.to_toml_string());
    assert_eq!(points[5].index, 6);
}

#[test]
fn a_zip_pairs_the_values() {
    let s = spec(
        r#"base = "paper-k0.75"
combine = "zip"
[axes]
"flight.reduced_frequency" = [0.25, 0.5]
"mesh.chordwise" = [4, 6]
"#,
    )
    .unwrap();
    let p = s.points().unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(s.describe(&p[1].values), "flight.reduced_frequency = 0.5, mesh.chordwise = 6");
}

#[test]
fn a_range_of_whole_numbers_is_whole() {
    let s = spec("base = \"paper-k0.75\"\n[axes]\n\"mesh.chordwise\" = { from = 4, to = 8, count = 3 }\n").unwrap();
    let p = s.points().expect("whole numbers for an integer key");
    let v: Vec<String> = p.iter().map(|p| s.describe(&p.values)).collect();
    assert_eq!(v, ["mesh.chordwise = 4", "mesh.chordwise = 6", "mesh.chordwise = 8"]);
}

#[test]
fn a_range_ends_exactly_at_to() {
    let v =
        axis_values(&toml::from_str::<toml::Table>("r = { from = 0.1, to = 0.7, count = 7 }").unwrap()["r"]).unwrap();
    assert_eq!(v.len(), 7);
    assert_eq!(v[0].as_float(), Some(0.1));
    assert_eq!(v[6].as_float(), Some(0.7));
    let text: Vec<String> = v.iter().map(value_text).collect();
    assert_eq!(text, ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"], "no 0.30000000000000004");
}

#[test]
fn bad_sweeps_are_refused_naming_the_key() {
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequncy\" = [0.25]\n");
    assert!(e.starts_with("map.toml: axes.\"flight.reduced_frequncy\"[0] = 0.25: "), "{e}");
    assert!(e.contains("reduced_frequncy"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = [0.25, -1.0]\n");
    assert!(e.starts_with("map.toml: axes.\"flight.reduced_frequency\"[1] = -1.0: "), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = [0.25, nan]\n");
    assert!(e.starts_with("map.toml: axes.\"flight.reduced_frequency\"[1] = nan: "), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = 0.25\n");
    assert!(e.contains("must be a list of values"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = []\n");
    assert!(e.contains("has no value"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\nk = { from = 1, to = 2 }\n");
    assert!(e.contains("count: missing"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\nk = { from = 1, to = 2, count = 0 }\n");
    assert!(e.contains("count: must be a whole number"), "{e}");
    let e = err("base = \"nowhere\"\n[axes]\n\"flight.reduced_frequency\" = [0.25]\n");
    assert!(e.starts_with("map.toml: base: "), "{e}");
    let e = err("base = \"paper-k0.75\"\ncommand = \"fly\"\n[axes]\n\"flight.reduced_frequency\" = [0.25]\n");
    assert!(e.starts_with("map.toml: command: `fly`"), "{e}");
    let e = err("base = \"paper-k0.75\"\nargs = [\"--out\", \"x\"]\n[axes]\n\"flight.reduced_frequency\" = [0.25]\n");
    assert!(e.starts_with("map.toml: args: `--out`"), "{e}");
    let e = err("base = \"paper-k0.75\"\nextra = 1\n[axes]\n\"flight.reduced_frequency\" = [0.25]\n");
    assert!(e.contains("extra"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n");
    assert!(e.starts_with("map.toml: axes: no axis"), "{e}");
    let e = err("base = \"paper-k0.75\"\ncombine = \"zip\"\n[axes]\na = [1, 2]\nb = [1]\n");
    assert!(e.starts_with("map.toml: axes.\"b\": has 1 values"), "{e}");
    let e = err(
        "base = \"paper-k0.75\"\n[axes]\na = { from = 0.0, to = 1.0, count = 10000 }\nb = { from = 0.0, to = 1.0, count = 10000 }\n",
    );
    assert!(e.contains("1.000e8 points, more than the 100000"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes = 3\n");
    assert!(e.starts_with("map.toml: line 2: "), "{e}");
    let e = err("base = \"paper-k0.75\"\ncomand = 1\n[axes]\na = [1]\n");
    assert!(e.starts_with("map.toml: line 2: "), "the line of the unknown key: {e}");
    let e = err(
        "base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = [0.5]\nflight = [{ reduced_frequency = 0.3 }]\n",
    );
    assert!(e.starts_with("map.toml: axes.\"flight\": overlaps the axis \"flight.reduced_frequency\""), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flight.reduced_frequency\" = [0.5, 0.75, 0.5]\n");
    assert!(e.starts_with("map.toml: axes.\"flight.reduced_frequency\"[2]: 0.5 is given twice"), "{e}");
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"mesh.chordwise\" = { from = 4, to = 8, count = 4 }\n");
    assert!(e.contains("not whole"), "{e}");
}

/// A value the base refuses but its point does not (the base averages over one
/// period, so `time.periods = 1` alone leaves no step before the window): the sweep
/// runs; a number given as an integer and as a float, or a zip's row given twice, is
/// one point twice.
#[test]
fn values_are_judged_in_their_points() {
    let text = "base = \"paper-k0.75\"\n[axes]\n\"time.periods\" = [1.0, 2.0]\n\"time.average_periods\" = [0.5]\n";
    let points = spec(text).expect("valid").points().expect("every point is valid");
    assert_eq!(points.len(), 2);
    let e = err("base = \"paper-k0.75\"\n[axes]\n\"flapping.amplitude_deg\" = [45, 45.0]\n");
    assert!(e.starts_with("map.toml: axes.\"flapping.amplitude_deg\"[1]: 45.0 is given twice"), "{e}");
    let zip = "base = \"paper-k0.75\"\ncombine = \"zip\"\n[axes]\n\"flight.reduced_frequency\" = [0.5, 0.25, 0.5]\n\
               \"flapping.amplitude_deg\" = [30, 45, 30.0]\n";
    let e = err(zip);
    assert!(
        e.contains("point 0003 (flight.reduced_frequency = 0.5, flapping.amplitude_deg = 30.0): is an earlier"),
        "{e}"
    );
}

/// Each value is valid alone, the combination is not: named by its point.
#[test]
fn an_invalid_combination_is_named_by_its_point() {
    let e = err(
        "base = \"paper-k0.75\"\n[axes]\n\"time.periods\" = [1.25, 1000.0]\n\"time.steps_per_period\" = [40, 10000]\n",
    );
    assert!(e.starts_with("map.toml: point 0004 (time.periods = 1000.0, time.steps_per_period = 10000): "), "{e}");
}
