//! The command line as users script against it (docs/cli.md): outputs, the fresh
//! default folder, and one clear line for every kind of bad input.

#![allow(clippy::expect_used)] // test helpers stop the test on failure

use std::path::Path;
use std::process::{Command, Output};

fn flapwing(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flapwing")).args(args).current_dir(cwd).output().expect("binary runs")
}

fn case(name: &str) -> String {
    format!("{}/assets/cases/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn simulate_writes_summary_history_and_vtk() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let o = flapwing(&["simulate", &case("paper-k0.1.toml"), "--out", out.to_str().expect("utf-8")], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert_eq!(line.lines().count(), 1, "one-line summary: {line}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
    for key in ["CL", "CT", "CP", "efficiency", "steps", "wing_panels", "wake_panels", "seconds"] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["steps"], 50);
    assert_eq!(summary["wing_panels"], 120);
    assert_eq!(summary["wake_panels"], 1000);
    let history = std::fs::read_to_string(out.join("history.csv")).expect("history");
    assert!(history.starts_with("step,t_s,t_over_T,flap_deg,CL,CT,CP"));
    assert_eq!(history.lines().count(), 52, "header + steps 0..=50");
    for f in ["wing.vtp", "wake.vtp"] {
        let vtp = std::fs::read_to_string(out.join(f)).expect("vtp");
        assert!(vtp.contains("<PolyData>") && vtp.contains("Name=\"circulation\""), "{f}");
    }
    // The resolved case runs as is and gives the same answer.
    let again = dir.path().join("again");
    let o = flapwing(
        &["simulate", out.join("case.toml").to_str().expect("utf-8"), "--out", again.to_str().expect("utf-8")],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["CL"], s2["CL"]);
}

#[test]
fn default_output_folder_is_fresh_and_runs_are_not_overwritten() {
    let dir = tempfile::tempdir().expect("temp dir");
    for _ in 0..2 {
        let o = flapwing(
            &["simulate", &case("paper-k0.1.toml"), "--set", "time.periods=0.5", "--set", "time.average_periods=0.25"],
            dir.path(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(dir.path().join("runs/paper-k0.1-001/summary.json").exists());
    assert!(dir.path().join("runs/paper-k0.1-002/summary.json").exists());
    let o = flapwing(&["simulate", &case("paper-k0.1.toml"), "--out", "runs/paper-k0.1-001"], dir.path());
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("already holds files"));
}

/// Each bad input: exit code 1, one line on stderr naming the culprit, no panic,
/// no summary written.
/// Run `args` with `--out` a folder named after `what` in `dir`: it must exit 1 with
/// one line on stderr. That line, and the folder.
fn refused_in_one_line(dir: &Path, what: &str, args: &[&str]) -> (String, std::path::PathBuf) {
    let out = dir.join(what.replace(' ', "_"));
    let mut args = args.to_vec();
    args.extend(["--out", out.to_str().expect("utf-8")]);
    let o = flapwing(&args, dir);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{what}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{what}: one line, got {err}");
    (err, out)
}

#[test]
fn bad_input_gives_one_clear_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "[wing\naspect_ratio = 6\n").expect("write");
    let paper = case("paper-k0.1.toml");
    let long = "y".repeat(3000);
    let cases: [(&str, &[&str], &str); 13] = [
        // A 3000-character name cut in the message (it printed a 3120-byte line).
        ("long name", &["simulate", &long], "… (3000 characters): cannot read"),
        ("missing file", &["simulate", "no-such-case.toml"], "no-such-case.toml"),
        // Arguments that would be ignored where they were given.
        ("step without fd", &["gradient", &paper, "--step", "1e-4"], "--step 0.0001 applies to --method fd only"),
        (
            "step with direct",
            &["gradient", &paper, "--method", "adjoint", "--step", "1e-4"],
            "--method adjoint is exact",
        ),
        ("seed of one start", &["optimize", &paper, "--seed", "3"], "--seed 3 seeds the random starts"),
        ("broken TOML", &["simulate", broken.to_str().expect("utf-8")], "line 1"),
        ("unknown key", &["simulate", &paper, "--set", "wing.span=3"], "wing.span"),
        ("wrong type", &["simulate", &paper, "--set", "mesh.chordwise=\"six\""], "mesh.chordwise"),
        ("non-positive", &["simulate", &paper, "--set", "wing.aspect_ratio=0"], "wing.aspect_ratio"),
        ("negative count", &["simulate", &paper, "--set", "mesh.spanwise=-3"], "mesh.spanwise"),
        ("non-finite", &["simulate", &paper, "--set", "flight.speed_m_s=inf"], "flight.speed_m_s"),
        ("unknown camber", &["simulate", &paper, "--set", "wing.camber=\"9z12\""], "wing.camber"),
        ("half a step", &["simulate", &paper, "--set", "time.periods=1.2626"], "time.periods"),
    ];
    for (what, args, culprit) in cases {
        let (err, out) = refused_in_one_line(dir.path(), what, args);
        assert!(err.contains(culprit), "{what}: names {culprit}: {err}");
        assert!(err.len() < 600, "{what}: {} bytes", err.len());
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(!out.join("summary.json").exists(), "{what}: no summary");
    }
}

#[test]
fn check_prints_the_resolved_case() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["check", &case("paper-k0.75.toml"), "--set", "morphing.twist1.amplitude_deg=20"], dir.path());
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("valid") && text.contains("amplitude_deg = 20"), "{text}");
    // A shipped case says so (a user's local copy of the same name had silently lost to it).
    let o = flapwing(&["check", "paper-k0.75"], dir.path());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("# paper-k0.75.toml (shipped): valid"));
    // A variable `optimize` would refuse is refused here too.
    let bad = ["check", "paper-k0.75-twist", "--set", "optimize.variables=[\"twist1.amplitud_deg\"]"];
    let o = flapwing(&bad, dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("optimize.variables: `twist1.amplitud_deg` is not a design variable"), "{err}");
    assert!(err.contains("twist1.amplitude_deg, twist1.phase_deg"), "{err}");
}

/// Every shipped case validates and resolves.
#[test]
fn shipped_cases_are_valid() {
    let dir = format!("{}/assets/cases", env!("CARGO_MANIFEST_DIR"));
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("cases folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let case = flapwing::case::Case::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            case.resolve().unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 8, "found {count} cases");
}

#[test]
fn gradient_writes_json_and_refuses_what_does_not_exist() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("g");
    let twist = case("paper-k0.75-twist.toml");
    let short = ["--set", "time.periods=0.5", "--set", "time.average_periods=0.25"];
    let mut args = vec!["gradient", twist.as_str(), "--out", out.to_str().expect("utf-8")];
    args.extend(short);
    let o = flapwing(&args, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("gradient.json")).expect("gradient")).expect("json");
    assert_eq!(g["design_variables"], serde_json::json!(["twist1.amplitude_deg", "twist1.phase_deg"]));
    for f in ["CL", "CT", "CP", "efficiency"] {
        assert_eq!(g["functions"][f]["gradient"].as_array().map(|a| a.len()), Some(2), "{f}");
        assert!(g["functions"][f]["value"].is_number(), "{f}");
    }
    assert_eq!(g["functions"]["KS"].as_array().map(|a| a.len()), Some(11), "KS at steps 10..=20");
    // `--method adjoint`: the same values and, to rounding, the same gradients.
    let adj = dir.path().join("a");
    let mut args = vec!["gradient", twist.as_str(), "--method", "adjoint", "--out", adj.to_str().expect("utf-8")];
    args.extend(short);
    let o = flapwing(&args, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(adj.join("gradient.json")).expect("gradient")).expect("json");
    assert_eq!(a["method"], "adjoint");
    for f in ["CL", "CT", "CP", "efficiency"] {
        let (x, y) = (&a["functions"][f], &g["functions"][f]);
        let (gx, gy) = (x["gradient"].as_array().expect("gradient"), y["gradient"].as_array().expect("gradient"));
        for (p, q) in gx.iter().zip(gy) {
            let (p, q) = (p.as_f64().expect("number"), q.as_f64().expect("number"));
            // Agreement of the two methods: 1e-10 relative (tests/gradients.rs).
            assert!((p - q).abs() <= 1e-10 * q.abs().max(1e-8), "{f}: adjoint {p} vs direct {q}");
        }
    }
    // On the tree's sums reverse mode takes the direct method, and says so.
    let tree = dir.path().join("t");
    let mut args = vec!["gradient", twist.as_str(), "--method", "adjoint", "--out", tree.to_str().expect("utf-8")];
    args.extend(short);
    args.extend(["--set", "biot_savart.method=\"tree\""]);
    let o = flapwing(&args, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("runs the direct method on the tree's sums"));
    let t = json_at(&tree.join("gradient.json"));
    assert_eq!(t["method"], "direct", "the method that ran");
    let refusals: [(&[&str], &str); 3] = [
        (&["gradient", &case("paper-k0.75.toml")], "no design variable"),
        (&["gradient", &twist, "--variable", "bend1.amplitude_chords"], "no such design variable"),
        (&["gradient", &twist, "--method", "reverse"], "possible values: direct, adjoint, dual, fd"),
    ];
    for (args, says) in refusals {
        let o = flapwing(args, dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(says) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
}

/// The gradient check's warning reaches stderr and `summary.json`: Table 3 row 2 with a
/// vortex core of 0.001 chords, where the k = 0.75 free wake makes the means rough
/// (docs/method.md, the vortex core); with the default core, no such warning.
#[test]
fn optimize_warns_where_its_gradients_disagree_with_differences() {
    let dir = tempfile::tempdir().expect("temp dir");
    let row = case("table3-row2.toml");
    for (core, rough) in [("0.001", true), ("0.05", false)] {
        let out = dir.path().join(core);
        let set = format!("wake.core_radius_chords={core}");
        let args = ["optimize", &row, "--max-iter", "3", "--set", &set, "--out", out.to_str().expect("utf-8")];
        let o = flapwing(&args, dir.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stderr = String::from_utf8_lossy(&o.stderr);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
        let warned = s["warnings"].as_array().expect("warnings").iter().any(|w| {
            w.as_str().is_some_and(|w| w.starts_with("gradient check:") && w.contains("wake.core_radius_chords"))
        });
        assert_eq!(warned, rough, "core {core}: {}", s["warnings"]);
        assert_eq!(stderr.contains("warning: gradient check:"), rough, "core {core}: {stderr}");
    }
}

#[test]
fn optimize_writes_a_runnable_optimum() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("o");
    let row = case("table3-row2.toml");
    let coarse = ["--set", "mesh.chordwise=4", "--set", "mesh.spanwise=6", "--set", "time.periods=0.75"];
    let mut args = vec!["optimize", row.as_str(), "--max-iter", "8", "--out", out.to_str().expect("utf-8")];
    args.extend(coarse);
    args.extend(["--set", "time.average_periods=0.5"]);
    let o = flapwing(&args, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
    for key in ["efficiency", "CL", "CT", "CP", "feasible", "iterations", "seconds", "design_variables"] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    for key in ["efficiency", "CL", "CT", "CP"] {
        assert!(s["baseline"][key].is_number(), "baseline lacks {key}");
    }
    let iterations = std::fs::read_to_string(out.join("iterations.csv")).expect("iterations");
    assert!(
        iterations.starts_with("iteration,efficiency,CL,CT,CP,max_violation,twist1.amplitude_deg,twist1.phase_deg")
    );
    // The figures: phase plots, loads, the sectional normal force at four instants
    // (two by two panels of 560 x 400) and the wing's shape (three panels of 520 x 420).
    let figures = [
        ("schedules.png", None),
        ("loads.png", None),
        ("normal_force.png", Some((1120, 800))),
        ("shape.png", Some((1560, 420))),
    ];
    for (name, size) in figures {
        let img = image::open(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        if let Some((w, h)) = size {
            assert_eq!((img.width(), img.height()), (w, h), "{name}");
        }
    }
    // Baseline and optimum both drawn in every panel of the loads (three panels in a
    // row) and of the normal force (two by two; this half-period window has the
    // instants t/T = 0, 1/4, 1/2 only, so three panels): pixels of the first two
    // series colours (src/output/plot.rs COLOURS: blue, red), more of each in a panel than
    // its legend's sample line alone has (about 20).
    for (name, cols, rows, panels) in [("loads.png", 3, 1, 3), ("normal_force.png", 2, 2, 3)] {
        let img = image::open(out.join(name)).expect("figure").to_rgb8();
        let (pw, ph) = (img.width() / cols, img.height() / rows);
        for (c, r) in (0..rows).flat_map(|r| (0..cols).map(move |c| (c, r))).take(panels) {
            for rgb in [[31u8, 119, 180], [214, 39, 40]] {
                let n = (c * pw..(c + 1) * pw)
                    .flat_map(|x| (r * ph..(r + 1) * ph).map(move |y| (x, y)))
                    .filter(|&(x, y)| img.get_pixel(x, y).0 == rgb)
                    .count();
                assert!(n > 100, "{name} panel ({c}, {r}): {n} pixels of {rgb:?}");
            }
        }
    }
    // The optimum runs as is and reproduces the reported efficiency.
    let again = dir.path().join("again");
    let o = flapwing(
        &["simulate", out.join("optimum.toml").to_str().expect("utf-8"), "--out", again.to_str().expect("utf-8")],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("summary.json")).expect("summary")).expect("json");
    let (a, b) = (s["efficiency"].as_f64().expect("number"), r["efficiency"].as_f64().expect("number"));
    assert!((a - b).abs() < 1e-9 * a.abs(), "{a} vs {b}");
    let o = flapwing(&["optimize", &case("table3-row1.toml")], dir.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no design variable"));
    // No evaluations at all is refused (NLopt would read a limit of 0 as none).
    let o = flapwing(&["optimize", &row, "--max-iter", "0"], dir.path());
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--max-iter"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn study_writes_the_table_and_warm_starts_each_row_from_the_earlier_optima() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("study");
    let o = flapwing(
        &["study", "table3", "--rows", "1,2,4", "--max-iter", "3", "--out", out.to_str().expect("utf-8")],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Each row is named as the other commands name a shipped case (an installed
    // binary has no assets/ folder to point at).
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("table3-row2.toml") && !said.contains("assets/"), "{said}");
    let table = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 4, "header + rows 1, 2, 4: {table}");
    assert!(rows[0].starts_with("row,variables,paper_efficiency,paper_gain,baseline_efficiency,efficiency,gain"));
    // Paper Table 3 η: 0.249 (row 1), 0.522 (rows 2 and 4).
    assert!(
        rows[1].starts_with("1,0,0.249,") && rows[2].starts_with("2,2,0.522,") && rows[3].starts_with("4,4,0.522,")
    );
    let md = std::fs::read_to_string(out.join("table.md")).expect("table.md");
    assert!(md.contains("| paper η |") && md.lines().filter(|l| l.starts_with("| ")).count() == 4, "{md}");
    // Row 4 starts from row 2's optimum twist (and row 4's own bend).
    let optimum2 = std::fs::read_to_string(out.join("row2/optimum.toml")).expect("row 2 optimum");
    let twist: toml::Table = toml::from_str(&optimum2).expect("toml");
    let amp2 = twist["morphing"]["twist1"]["amplitude_deg"].as_float().expect("amplitude");
    let it4 = std::fs::read_to_string(out.join("row4/iterations.csv")).expect("row 4 iterations");
    let mut r = csv::Reader::from_reader(it4.as_bytes());
    let header = r.headers().expect("header").clone();
    let col = header.iter().position(|h| h == "twist1.amplitude_deg").expect("column");
    let first = r.records().next().expect("a row").expect("record");
    let amp4: f64 = first[col].parse().expect("number");
    assert!((amp4 - amp2).abs() < 1e-9 * amp2.abs().max(1.0), "row 4 started at {amp4}, row 2 ended at {amp2}");
    let o = flapwing(&["study", "table9"], dir.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("table2 or table3"));
}

/// `study --warm-start DIR` starts each optimized row from the optimum an earlier
/// study wrote (here at another resolution), says so in table.md, and refuses a
/// folder without a row's optimum before anything is written.
#[test]
fn study_warm_starts_rows_from_an_earlier_study() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let o = flapwing(&["study", "table3", "--rows", "2", "--max-iter", "3", "--out", "coarse"], root);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let optimum: toml::Table =
        toml::from_str(&std::fs::read_to_string(root.join("coarse/row2/optimum.toml")).expect("optimum"))
            .expect("toml");
    let amplitude = optimum["morphing"]["twist1"]["amplitude_deg"].as_float().expect("amplitude");
    assert!(amplitude > 1.0, "row 2 moved off the unmorphed wing: {amplitude}");
    let finer = ["--set", "mesh.spanwise=12"];
    let o = flapwing(
        &[
            // Given out of order, the rows run in the table's (a user's 2,1 ran row 2 first).
            &["study", "table3", "--rows", "2,1", "--max-iter", "2", "--warm-start", "coarse", "--out", "fine"],
            &finer[..],
        ]
        .concat(),
        root,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let it = std::fs::read_to_string(root.join("fine/row2/iterations.csv")).expect("row 2 iterations");
    let mut r = csv::Reader::from_reader(it.as_bytes());
    let col = r.headers().expect("header").iter().position(|h| h == "twist1.amplitude_deg").expect("column");
    let first: f64 = r.records().next().expect("a row").expect("record")[col].parse().expect("number");
    // The start is the optimum's amplitude, back from its sine and cosine parts.
    assert!((first - amplitude).abs() < 1e-9 * amplitude, "row 2 started at {first}, the optimum is {amplitude}");
    let md = std::fs::read_to_string(root.join("fine/table.md")).expect("table.md");
    let file = root.join("coarse").join("row2").join("optimum.toml");
    assert!(md.contains(&format!("Row 2 started from the optimum in {}.", file.display())), "{md}");
    let csv = std::fs::read_to_string(root.join("fine/table.csv")).expect("table.csv");
    let mut r = csv::Reader::from_reader(csv.as_bytes());
    let col = r.headers().expect("header").iter().position(|h| h == "warm_start").expect("warm_start column");
    let starts: Vec<String> = r.records().map(|rec| rec.expect("record")[col].to_string()).collect();
    assert_eq!(starts, ["".to_string(), file.display().to_string()], "row 1 none, row 2 the file, in that order");
    // An optimum of the other table (here k = 0.75 for Table 2's k = 0.1) starts the
    // row with a warning naming both (the row then fails: that twist at k = 0.1 takes
    // in power, a negative mean C_P).
    let o =
        flapwing(&["study", "table2", "--rows", "2", "--max-iter", "1", "--warm-start", "coarse", "--out", "t2"], root);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("row 2: warning: the warm start") && stderr.contains("is at k = 0.75, the row at k = 0.1"),
        "{stderr}"
    );
    // The failed row keeps the warning, its likely cause, in the tables, and its
    // variables (a user found the column empty and the count 0).
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let table = std::fs::read_to_string(root.join("t2/table.csv")).expect("table.csv");
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let head = r.headers().expect("header").clone();
    let at = |name: &str| head.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name} column"));
    let row = r.records().next().expect("row 2").expect("record");
    assert!(row[at("error")].len() > 1, "row 2 failed: {table}");
    assert!(row[at("warnings")].contains("is at k = 0.75, the row at k = 0.1"), "{table}");
    assert_eq!(&row[at("variables")], "2", "{table}");
    let md = std::fs::read_to_string(root.join("t2/table.md")).expect("table.md");
    assert!(md.contains("is at k = 0.75, the row at k = 0.1"), "{md}");
    let o = flapwing(&["study", "table3", "--rows", "1", "--warm-start", "nowhere", "--out", "none"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--warm-start nowhere: does not exist"));
    // Row 4 has no optimum in `coarse`: refused, nothing written.
    let o = flapwing(&["study", "table3", "--rows", "1,4", "--warm-start", "coarse", "--out", "none"], root);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("--warm-start coarse:") && stderr.contains("row4") && stderr.contains("does not exist"),
        "{stderr}"
    );
    assert!(!root.join("none").exists(), "refused before any row");
}

/// A row that fails (here its folder cannot be made: a file stands in the way) is
/// marked failed in the table with its reason, the later rows still run, and the
/// study ends with an error naming the row.
#[test]
fn a_failed_study_row_is_marked_and_the_others_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("study");
    // Row 2 fails as a row whose folder cannot be written did, before every run wrote
    // into a private folder of its own.
    let o = Command::new(env!("CARGO_BIN_EXE_flapwing"))
        .args(["study", "table3", "--rows", "1,2,4", "--max-iter", "2", "--out", out.to_str().expect("utf-8")])
        .env("FLAPWING_TEST_FAULT", "row2")
        .current_dir(dir.path())
        .output()
        .expect("binary runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("row 2: error:") && stderr.contains("study table3: row 2 failed"), "{stderr}");
    let table = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let header = r.headers().expect("header").clone();
    let col = |name: &str| header.iter().position(|h| h == name).expect("column");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.expect("record")).collect();
    assert_eq!(rows.len(), 3, "{table}");
    assert!(rows[1][col("error")].contains("on purpose") && &rows[1][col("efficiency")] == "NaN", "{table}");
    for k in [0, 2] {
        let eta: f64 = rows[k][col("efficiency")].parse().expect("number");
        assert!(eta.is_finite() && rows[k][col("error")].is_empty(), "{table}");
    }
    let md = std::fs::read_to_string(out.join("table.md")).expect("table.md");
    assert!(md.contains("| FAILED |") && md.contains("Row 2 failed:"), "{md}");
}

/// `optimize --starts 3`: the case's start and two random ones, each optimized; the
/// kept design is the best feasible of the three, `starts.csv` lists all three, and
/// the same seed draws the same starts (the runs are deterministic).
#[test]
fn optimize_from_several_starts_keeps_the_best() {
    let dir = tempfile::tempdir().expect("temp dir");
    let row = case("table3-row2.toml");
    let run = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        let mut args = vec!["optimize", row.as_str(), "--starts", "3", "--seed", seed, "--max-iter", "6"];
        args.extend(["--out", out.to_str().expect("utf-8")]);
        for s in ["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"] {
            args.extend(["--set", s]);
        }
        let o = flapwing(&args, dir.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let starts = std::fs::read_to_string(out.join("starts.csv")).expect("starts.csv");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
        (starts, summary)
    };
    let (starts, summary) = run("a", "7");
    let mut r = csv::Reader::from_reader(starts.as_bytes());
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.expect("record")).collect();
    assert_eq!(rows.len(), 3, "{starts}");
    let eta: Vec<f64> = rows.iter().map(|x| x[1].parse().expect("number")).collect();
    let feasible: Vec<bool> = rows.iter().map(|x| &x[2] == "true").collect();
    let best = (0..3).filter(|&k| feasible[k]).max_by(|&a, &b| eta[a].total_cmp(&eta[b])).expect("a feasible start");
    assert_eq!(summary["chosen_start"], best);
    assert_eq!(summary["efficiency"].as_f64().expect("number"), eta[best]);
    assert_eq!(summary["starts"].as_array().expect("starts").len(), 3);
    assert!(eta[1] != eta[0] || eta[2] != eta[0], "the random starts ran as the case's: {eta:?}");
    // The same seed: the same starts and results (the seconds aside).
    let (again, _) = run("b", "7");
    let strip = |s: &str| s.lines().map(|l| l.split(',').take(7).collect::<Vec<_>>().join(",")).collect::<Vec<_>>();
    assert_eq!(strip(&starts), strip(&again));
    let o = flapwing(&["optimize", &row, "--starts", "0"], dir.path());
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--starts"));
}

/// What `optimize` tells the user, on stderr and in `summary.json`'s `warnings`: a
/// start outside the bounds (started on the bound, its phase kept), the evaluation
/// limit reached (the best feasible design so far written), a problem with no
/// feasible design (the least-violating one written), a figure that cannot be written
/// (the summary still written, no figure left); and `--warm-start` starts from an
/// earlier optimum.
#[test]
fn optimize_tells_the_user_and_writes_the_best_design_so_far() {
    let dir = tempfile::tempdir().expect("temp dir");
    let row = case("table3-row2.toml");
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec!["optimize", row.as_str(), "--out", out.to_str().expect("utf-8")];
        for s in ["mesh.chordwise=4", "mesh.spanwise=6", "time.periods=0.75", "time.average_periods=0.5"] {
            args.extend(["--set", s]);
        }
        args.extend(extra);
        // The figures fail as they did with a folder where loads.png goes, before every
        // run wrote into a private folder of its own.
        let fault = if name == "figures" { "figures" } else { "" };
        let o = Command::new(env!("CARGO_BIN_EXE_flapwing"))
            .args(&args)
            .env("FLAPWING_TEST_FAULT", fault)
            .current_dir(dir.path())
            .output()
            .expect("binary runs");
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{stderr}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
        let csv = std::fs::read_to_string(out.join("iterations.csv")).expect("iterations");
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let header = r.headers().expect("header").clone();
        let rows: Vec<Vec<f64>> =
            r.records().map(|x| x.expect("record").iter().map(|v| v.parse().expect("number")).collect()).collect();
        let col = |name: &str| header.iter().position(|h| h == name).expect("column");
        (stderr, summary, rows, [col("efficiency"), col("max_violation"), col("twist1.amplitude_deg")])
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-8 * b.abs().max(1e-6);
    // A 40° twist against a bound of 30°, lift free: the start on the bound is
    // feasible, and the next points (just outside the bound) are not.
    let sets = ["--set", "morphing.twist1.amplitude_deg=40", "--set", "morphing.twist1.phase_deg=60"];
    let problem = ["--set", "optimize.twist1_bound_deg=30", "--set", "optimize.min_lift=\"none\"", "--max-iter", "3"];
    let (stderr, s, rows, [eta, viol, amp]) = run("limit", &[&sets[..], &problem].concat());
    assert!(stderr.contains("warning: the start's twist1.amplitude_deg = 40 is above its bound 30"), "{stderr}");
    assert!(stderr.contains("warning: stopped at the evaluation limit (3)"), "{stderr}");
    assert_eq!(s["status"], "MaxEvalReached");
    assert_eq!(s["warnings"].as_array().expect("warnings").len(), 2, "{}", s["warnings"]);
    assert!(close(rows[0][amp], 30.0), "started at amplitude {}", rows[0][amp]);
    // The design written is the best feasible one evaluated.
    let best = rows.iter().filter(|r| r[viol] <= 1e-6).map(|r| r[eta]).fold(f64::NEG_INFINITY, f64::max);
    let last = &rows[rows.len() - 1];
    assert!(last[viol] > 1e-6 && last[eta] > best, "the last point must be infeasible and better for this check");
    assert!(s["feasible"].as_bool().expect("bool") && close(s["efficiency"].as_f64().expect("number"), best));
    // Warm-started from it: the first design point is its optimum.
    let optimum = dir.path().join("limit/optimum.toml");
    let (_, _, warm, _) = run("warm", &["--warm-start", optimum.to_str().expect("utf-8"), "--max-iter", "1"]);
    let written = s["design_variables"]["twist1.amplitude_deg"].as_f64().expect("number");
    assert!(close(warm[0][amp], written), "warm start at {}, the optimum at {written}", warm[0][amp]);
    // No feasible design: lift can never reach 100.
    let (stderr, s, rows, [_, viol, _]) = run("infeasible", &["--set", "optimize.min_lift=100", "--max-iter", "3"]);
    assert!(stderr.contains("warning: no feasible design found; wrote the least-violating one"), "{stderr}");
    assert_eq!(s["feasible"], false);
    let least = rows.iter().map(|r| r[viol]).fold(f64::INFINITY, f64::min);
    assert!(close(s["max_violation"].as_f64().expect("number"), least));
    // A figure that cannot be drawn is a warning: the summary is still written, and no
    // figure is left.
    let figures = dir.path().join("figures");
    let (stderr, s, _, _) = run("figures", &["--max-iter", "2"]);
    assert!(stderr.contains("warning: the figures could not be drawn"), "{stderr}");
    assert!(
        s["warnings"].as_array().expect("warnings").iter().any(|w| w.as_str().is_some_and(|w| w.contains("figures")))
    );
    for f in ["loads.png", "normal_force.png", "shape.png", "schedules.png"] {
        assert!(!figures.join(f).exists(), "{f} left behind");
    }
    assert!(figures.join("optimum.toml").exists());
    // A warm start that does not exist: one line naming it.
    let o = flapwing(&["optimize", &row, "--warm-start", "no-such-optimum.toml"], dir.path());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("no-such-optimum.toml") && stderr.lines().count() == 1, "{stderr}");
}

/// An installed binary carries its cases: copied to a scratch folder and run from
/// another, far from the source tree, `cases` lists every shipped case, a name opens
/// one (`runs/NAME-001` keeps the whole name), a file of that name wins over the
/// shipped case (a folder does not), and the binary holds no path into the source tree's cases.
#[test]
fn an_installed_binary_carries_its_cases() {
    let bin_dir = tempfile::tempdir().expect("temp dir");
    let bin = bin_dir.path().join("flapwing");
    std::fs::copy(env!("CARGO_BIN_EXE_flapwing"), &bin).expect("copy the binary");
    let bytes = std::fs::read(&bin).expect("binary");
    let tree = format!("{}/assets", env!("CARGO_MANIFEST_DIR"));
    assert!(!bytes.windows(tree.len()).any(|w| w == tree.as_bytes()), "the binary names {tree}");
    let cwd = tempfile::tempdir().expect("temp dir");
    let run = |args: &[&str]| Command::new(&bin).args(args).current_dir(cwd.path()).output().expect("binary runs");

    let o = run(&["cases"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed = String::from_utf8_lossy(&o.stdout).to_string();
    for (name, _) in flapwing::cases::SHIPPED {
        assert!(listed.lines().any(|l| l.split_whitespace().next() == Some(name)), "{name} not in:\n{listed}");
    }
    assert_eq!(listed.lines().count(), flapwing::cases::SHIPPED.len());

    let o = run(&["simulate", "paper-k0.75", "--set", "time.periods=0.5", "--set", "time.average_periods=0.25"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(cwd.path().join("runs/paper-k0.75-001/summary.json").exists(), "{}", String::from_utf8_lossy(&o.stdout));

    // A folder named like a shipped case (a run written with `--out paper-k0.1`) is
    // not a case file: the shipped case is opened.
    std::fs::create_dir(cwd.path().join("paper-k0.1")).expect("mkdir");
    let o = run(&["check", "paper-k0.1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("reduced_frequency = 0.1"));

    // A file named like a shipped case is the one opened.
    let shipped = flapwing::cases::shipped("paper-k0.75").expect("shipped");
    let own: String = shipped.lines().filter(|l| !l.starts_with("title")).map(|l| format!("{l}\n")).collect();
    std::fs::write(cwd.path().join("paper-k0.75"), format!("title = \"my own\"\n{own}")).expect("write");
    let o = run(&["check", "paper-k0.75"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("title = \"my own\""));

    let o = run(&["check", "paper-k0.76"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("paper-k0.76") && err.contains("flapwing cases"), "{err}");
}

/// The Biot–Savart kernels' baseline variant (`FLAPWING_SIMD=generic`) and the one
/// this CPU gets give the same bits: the means of a free-wake run (value kernel), of
/// one in mixed precision and of a 28-variable gradient (the lattice tangent kernel)
/// alike.
#[test]
fn every_kernel_variant_gives_the_same_bits() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = |simd: Option<&str>, args: &[&str], out: &str, file: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_flapwing"));
        c.args(args).args(["--out", out]).current_dir(dir.path());
        if let Some(s) = simd {
            c.env("FLAPWING_SIMD", s);
        }
        let o = c.output().expect("binary runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(dir.path().join(out).join(file)).expect("output");
        let mut json: serde_json::Value = serde_json::from_str(&text).expect("json");
        json.as_object_mut().expect("object").remove("seconds");
        json
    };
    let simulate = ["simulate", "paper-k0.75"];
    let (generic, best) =
        (run(Some("generic"), &simulate, "s1", "summary.json"), run(None, &simulate, "s2", "summary.json"));
    assert!(generic["efficiency"].as_f64().is_some_and(|e| e > 0.1));
    assert_eq!(generic, best, "the generic and the dispatched value kernels differ");
    let mixed = [&simulate[..], &["--set", "biot_savart.method=\"mixed\""]].concat();
    let (generic, best) = (run(Some("generic"), &mixed, "m1", "summary.json"), run(None, &mixed, "m2", "summary.json"));
    assert!(generic["efficiency"].as_f64().is_some_and(|e| e > 0.1));
    assert_eq!(generic, best, "the generic and the dispatched mixed-precision kernels differ");
    let short = ["--set", "time.periods=0.5", "--set", "time.average_periods=0.25"];
    let gradient = [&["gradient", "paper-k0.75-spline28"][..], &short].concat();
    let (generic, best) =
        (run(Some("generic"), &gradient, "g1", "gradient.json"), run(None, &gradient, "g2", "gradient.json"));
    assert!(generic["functions"]["efficiency"]["gradient"].as_array().is_some_and(|g| g.len() == 28));
    assert_eq!(generic, best, "the generic and the dispatched tangent kernels differ");
}

fn json_at(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .expect("json")
}

/// `converge` runs each level as `simulate` would with the refined sizes, and its
/// two-level extrapolation is F = f₂ + (f₂ − f₁)·h₂/(h₁ − h₂) (order 1 assumed).
#[test]
fn converge_extrapolates_the_means_of_refined_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let o = flapwing(&["converge", "paper-k0.75", "--levels", "1,1.5", "--out", "cv"], root);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("9x15/60") && out.contains("extrapolated"), "{out}");
    let s = json_at(&root.join("cv/summary.json"));
    let sets = ["mesh.chordwise=9", "mesh.spanwise=15", "time.steps_per_period=60"];
    let mut args = vec!["simulate", "paper-k0.75", "--out", "fine"];
    for set in &sets {
        args.extend(["--set", set]);
    }
    let o = flapwing(&args, root);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fine = json_at(&root.join("fine/summary.json"));
    for key in ["CL", "CT", "CP"] {
        let (f1, f2) = (s["levels"][0][key].as_f64().expect(key), s["levels"][1][key].as_f64().expect(key));
        assert_eq!(f2.to_bits(), fine[key].as_f64().expect(key).to_bits(), "{key}: the level is simulate's run");
        let e = &s["extrapolated"][key];
        let (h1, h2) = (1.0, 1.0 / 1.5);
        let want = f2 + (f2 - f1) * h2 / (h1 - h2);
        // Rounding of the two formulas' operations only.
        assert!((e["value"].as_f64().expect("value") - want).abs() < 1e-12, "{key}: {e}");
        assert_eq!(e["order_assumed"], true);
        assert!((e["error_of_finest"].as_f64().expect("error") - (f2 - want).abs()).abs() < 1e-12);
    }
    assert!(root.join("cv/converge.csv").is_file());
    // Levels that do not give whole counts are refused before any run.
    let o = flapwing(&["converge", "paper-k0.75", "--levels", "1,1.3", "--out", "bad"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1.3 times 6 x 10 panels and 40 steps a period is not whole"));
    assert!(!root.join("bad").exists());
}

/// `study --set` changes every row's case, says so in table.md, and is checked first.
#[test]
fn study_set_changes_every_row() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let o = flapwing(&["study", "table3", "--rows", "1", "--set", "time.periods=1.5", "--out", "st"], root);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(root.join("st/table.md")).expect("table.md");
    assert!(md.contains("Every row's case with `--set time.periods=1.5`."), "{md}");
    let o = flapwing(&["simulate", "table3-row1", "--set", "time.periods=1.5", "--out", "one"], root);
    assert!(o.status.success());
    let eta = json_at(&root.join("one/summary.json"))["efficiency"].as_f64().expect("eta");
    assert!(md.contains(&format!("| {eta:.4} |")), "row 1 is the case with the set: {eta:.4} in {md}");
    let o = flapwing(&["study", "table3", "--rows", "1,2", "--set", "mesh.chordwise=abc", "--out", "bad"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--set: mesh.chordwise: must be a whole number"));
    assert!(!root.join("bad").exists(), "refused before any row");
    // A resolution beyond the resource budget is refused as `simulate` refuses it.
    let o = flapwing(&["study", "table3", "--rows", "1,2", "--set", "time.periods=500", "--out", "big"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("too long a run"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!root.join("big").exists(), "refused before any row");
    // Variables that a later row does not have (row 3 optimizes the first bending
    // mode) are refused before row 2 runs.
    let vars = "optimize.variables=[\"twist1.amplitude_deg\", \"twist1.phase_deg\"]";
    let o = flapwing(&["study", "table3", "--rows", "1,2,3", "--set", vars, "--out", "vars"], root);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("(row 3): optimize.variables: `twist1.amplitude_deg` is not a design variable"), "{err}");
    assert!(!root.join("vars").exists(), "refused before any row");
}

/// An impossible result names the sizes outside the validated range as its likely
/// cause: a taper ratio of 100 (a tip chord 100 root chords long) gives a mean C_L of
/// about −300, beyond any lifting surface's.
#[test]
fn an_impossible_result_names_an_absurd_taper_ratio() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["simulate", "paper-k0.75", "--set", "wing.taper_ratio=100", "--out", "t"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json_at(&dir.path().join("t/summary.json"));
    let warnings = s["warnings"].as_array().expect("warnings");
    assert!(!warnings.is_empty(), "no warning for C_L {}", s["CL"]);
    let named = warnings.iter().filter_map(|w| w.as_str()).all(|w| w.contains("taper ratio 100 is outside"));
    assert!(named, "{warnings:?}");
}

/// A diverged run's means (k = 1e9: a time step of 5e-10 panel lengths) are written
/// with an exponent, not in 28 digits: the result line and its warning stay readable.
#[test]
fn huge_means_are_written_with_an_exponent() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["simulate", "paper-k0.75", "--set", "flight.reduced_frequency=1e9", "--out", "k"], dir.path());
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{err}");
    let cp = json_at(&dir.path().join("k/summary.json"))["CP"].as_f64().expect("CP");
    assert!(cp.abs() > 1e20, "the case no longer diverges (C_P {cp}): pick another");
    assert!(out.contains(&format!("CP {}", flapwing::core::sanity::Shown(cp))), "{out}");
    assert!(out.contains(&format!("CP {cp:.3e}")), "{out}");
    assert!(err.contains("warning:") && err.contains("e1") && !err.contains("00000000"), "{err}");
}

/// A step of central differences that takes a variable where no case may go (a twist
/// amplitude of 45 ± 100 degrees: a user got dC_L −2.4e-3 for −7.6e-3), or one lost
/// in the rounding of its value (1e-300: every gradient zero), is refused with the
/// variable named, before anything runs.
#[test]
fn a_finite_difference_step_outside_the_design_space_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (step, expected) in [
        (
            "100",
            "--step 100: twist1.amplitude_deg ± 100 reaches 145, a design the case refuses: morphing.twist1.amplitude_deg: must lie within ±90 deg",
        ),
        ("1e-300", "--step 1e-300: too small to difference twist1.amplitude_deg"),
    ] {
        let args = ["gradient", "paper-k0.75-twist", "--method", "fd", "--step", step];
        let (err, out) = refused_in_one_line(dir.path(), &format!("step {step}"), &args);
        assert!(err.contains(expected), "{step}: {err}");
        assert!(!out.exists(), "{step}: nothing written");
    }
    let o = flapwing(&["gradient", "paper-k0.75-twist", "--method", "fd", "--step", "1e-3", "--out", "g"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let method = json_at(&dir.path().join("g/gradient.json"))["method"].as_str().expect("method").to_string();
    assert_eq!(method, "fd (central, step 0.001)");
}

/// The wing flapped to 90° lies on its mirror image at the stroke's ends, and the
/// paper lattice's means blow up (C_L about 3e94 on a flat wing): the warning names
/// the amplitude as the likely cause.
#[test]
fn an_impossible_result_names_a_flapping_amplitude_of_90_degrees() {
    let dir = tempfile::tempdir().expect("temp dir");
    let flat = dir.path().join("flat.toml");
    std::fs::write(
        &flat,
        "[wing]\naspect_ratio = 6\n[flight]\nreduced_frequency = 0.75\n[flapping]\namplitude_deg = 90\n",
    )
    .expect("write");
    let o = flapwing(&["simulate", flat.to_str().expect("utf-8"), "--out", "f"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json_at(&dir.path().join("f/summary.json"));
    let warnings = s["warnings"].as_array().expect("warnings");
    assert!(!warnings.is_empty(), "no warning for C_L {}: pick a case that still fails", s["CL"]);
    let named =
        warnings.iter().filter_map(|w| w.as_str()).all(|w| w.contains("flapping amplitude (deg) 90 is outside"));
    assert!(named, "{warnings:?}");
}

/// Where the efficiency is not defined (a 3° flap, unmorphed, makes drag: C_T < 0), `gradient`
/// writes it as null and its one line says `deta n/a`, as `simulate` says `eta n/a`;
/// it printed a derivative of the undefined ratio.
#[test]
fn gradient_says_n_a_for_an_undefined_efficiency() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(
        &[
            "gradient",
            "paper-k0.75-twist",
            "--set",
            "flapping.amplitude_deg=3",
            "--set",
            "morphing.twist1.amplitude_deg=0",
            "--out",
            "g",
        ],
        dir.path(),
    );
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{err}");
    let g = json_at(&dir.path().join("g/gradient.json"));
    assert!(g["functions"]["CT"]["value"].as_f64().expect("C_T") < 0.0, "the case makes thrust now: {g}");
    assert!(g["functions"]["efficiency"].is_null() && g["no_efficiency"].is_string(), "{g}");
    assert!(out.contains("deta n/a (per unit)"), "{out}");
}

/// What `optimize` refuses, `check` refuses too (a user's case was "valid" and its
/// optimization was not): half a sinusoid freed under sin_cos; a deflection limit
/// that is not positive (every morphed design infeasible, said only as "no feasible
/// design").
#[test]
fn check_refuses_what_optimize_refuses() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (set, says) in [
        (
            "optimize.variables=[\"twist1.amplitude_deg\"]",
            "--set: optimize.variables: twist1's amplitude and phase are one pair under sinusoids = \"sin_cos\"",
        ),
        ("ks.limit_chords=0", "--set: ks.limit_chords: must be positive, got 0.0"),
        ("ks.limit_chords=-1", "--set: ks.limit_chords: must be positive, got -1.0"),
    ] {
        let o = flapwing(&["check", "paper-k0.75-twist", "--set", set], dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{set}: {err}");
        assert!(err.contains(says) && err.trim().lines().count() == 1, "{set}: {err}");
        assert!(o.stdout.is_empty(), "{set}: no \"valid\"");
    }
}

/// Refusals a user's try found unclear: a negative level read as a flag, a warm
/// start that shares nothing with the case without its file's name, a limit of NaN
/// called "not a number or a word", a variable named twice taken silently.
#[test]
fn optimize_and_converge_refusals_name_what_is_wrong() {
    let dir = tempfile::tempdir().expect("temp dir");
    let row2 = case("table3-row2.toml");
    let cases: [(&str, &[&str], &str); 5] = [
        (
            "unknown variable",
            &["optimize", "table3-row2", "--set", "optimize.variables=[\"twist1.sin_deg\"]"],
            "--set: optimize.variables: `twist1.sin_deg` is not a design variable",
        ),
        ("negative level", &["converge", "paper-k0.75", "--levels", "-1,1"], "--levels \"-1,1\": expected positive"),
        (
            "warm start",
            &["optimize", "table3-row3", "--warm-start", &row2],
            "table3-row2.toml: it shares no design variable with the case (it has twist1.amplitude_deg, \
             twist1.phase_deg; the case has bend1.amplitude_chords, bend1.phase_deg)",
        ),
        (
            "nan limit",
            &["optimize", "table3-row2", "--set", "optimize.min_lift=nan"],
            "must be a finite number, got NaN",
        ),
        (
            "variable twice",
            &[
                "optimize",
                "table3-row5",
                "--set",
                "optimize.variables=[\"twist1.knots_deg[0]\", \"twist1.knots_deg[0]\"]",
            ],
            "--set: optimize.variables[1]: `twist1.knots_deg[0]` is named twice",
        ),
    ];
    for (what, args, says) in cases {
        let (err, out) = refused_in_one_line(dir.path(), what, args);
        assert!(err.contains(says), "{what}: {err}");
        assert!(!out.exists(), "{what}: nothing written");
    }
}

/// An optimization that ends where it started says so: Table 3 row 2 at a root pitch
/// of 6° stays at the unmorphed wing, and a user read its "feasible, FtolReached" as
/// an optimum. It is one, to first order: lift and thrust are both at their baseline
/// limits there, and η's gradient is a positive combination of theirs (at 5° it
/// climbs to η 0.47; at 6° other starts find η 0.475).
#[test]
fn an_optimum_that_is_its_start_is_warned_of() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["optimize", "table3-row2", "--set", "flight.root_pitch_deg=6", "--out", "s"], dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let s = json_at(&dir.path().join("s/summary.json"));
    let (eta, start) = (s["efficiency"].as_f64().expect("eta"), s["baseline"]["efficiency"].as_f64().expect("start"));
    assert!((eta - start).abs() <= 1e-6 * start, "it moved now ({start} to {eta}): pick a case that stays");
    assert!(err.contains("warning: ") && err.contains("the optimum is the start"), "{err}");
    assert!(err.contains("a local optimum to first order: lift and thrust are at their limits"), "{err}");
    let warnings = s["warnings"].as_array().expect("warnings");
    assert!(warnings.iter().any(|w| w.as_str().is_some_and(|w| w.contains("the optimum is the start"))), "{s}");
    // Where it climbs, no such warning.
    let o = flapwing(&["optimize", "table3-row2", "--out", "c"], dir.path());
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("the optimum is the start"));
}

/// A row that stopped at the evaluation limit says so in the tables, not only on
/// stderr (a user read its "done" as an optimum).
#[test]
fn a_study_rows_warnings_are_in_its_tables() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["study", "table3", "--rows", "2", "--max-iter", "2", "--out", "st"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(dir.path().join("st/table.csv")).expect("table.csv");
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let col = r.headers().expect("header").iter().position(|h| h == "warnings").expect("warnings column");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.expect("record")).collect();
    assert!(rows[0][col].contains("stopped at the evaluation limit (2)"), "{table}");
    let md = std::fs::read_to_string(dir.path().join("st/table.md")).expect("table.md");
    assert!(md.contains("Row 2: warning: stopped at the evaluation limit (2)"), "{md}");
}

/// A value thousands of characters long is cut in the error that names it (as the
/// case keys and `--set` values are): one line, the value's start and its length.
#[test]
fn long_values_are_cut_in_messages() {
    let dir = tempfile::tempdir().expect("temp dir");
    let long = "7,".repeat(2000);
    let paper = case("paper-k0.75-twist.toml");
    let cases: [(&str, &[&str], &str); 5] = [
        ("study rows", &["study", "table3", "--rows", &long], "--rows \"7,7,"),
        ("study table", &["study", &long], "study \"7,7,"),
        ("converge levels", &["converge", &paper, "--levels", &long], "--levels \"7,7,"),
        ("gradient variable", &["gradient", &paper, "--variable", &long], "--variable 7,7,"),
        ("render size", &["render", &paper, "--size", &long], "--size \"7,7,"),
    ];
    for (what, args, start) in cases {
        let (err, _) = refused_in_one_line(dir.path(), what, args);
        assert!(err.contains(start) && err.contains("characters)"), "{what}: {err}");
        assert!(err.len() < 500, "{what}: {} characters: {err}", err.len());
    }
}
