//! Runs are transactions (docs/cli.md, "Output folders"): a results folder holds one
//! whole run or none, whatever kills the process and however many run at once;
//! interrupted optimizations keep their best design; oversized and impossible cases
//! are caught before they cost anything or marked when they produce nonsense.

#![allow(clippy::expect_used)] // test helpers stop the test on failure

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn command(args: &[&str], cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flapwing"));
    c.args(args).current_dir(cwd).stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

fn flapwing(args: &[&str], cwd: &Path) -> Output {
    command(args, cwd).output().expect("binary runs")
}

/// Wait for `child`, killing it after `limit` (a hang guard, not a timing).
fn wait(mut child: Child, limit: Duration) -> Output {
    let started = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// Send `sig` (`-INT`) to `child` through the shell's own `kill` (a machine may lack
/// procps' /bin/kill).
fn signal(child: &Child, sig: &str) {
    let script = format!("kill {sig} {}", child.id());
    let ok = Command::new("sh").args(["-c", &script]).status().expect("sh runs").success();
    assert!(ok, "{script}");
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("json")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn six_parallel_runs_make_six_folders() {
    let dir = tempfile::tempdir().expect("temp dir");
    let children: Vec<Child> = (0..6)
        .map(|k| {
            let pitch = format!("flight.root_pitch_deg={k}");
            command(&["simulate", "paper-k0.1", "--set", &pitch], dir.path()).spawn().expect("spawn")
        })
        .collect();
    let mut outs: Vec<String> = Vec::new();
    for c in children {
        let o = wait(c, Duration::from_secs(120));
        assert!(o.status.success(), "{}", stderr(&o));
        let line = String::from_utf8_lossy(&o.stdout).into_owned();
        outs.push(line.rsplit("-> ").next().expect("folder").trim().to_string());
    }
    outs.sort();
    outs.dedup();
    assert_eq!(outs.len(), 6, "six runs said six different folders: {outs:?}");
    let runs = dir.path().join("runs");
    let folders = entries(&runs);
    assert_eq!(folders.len(), 6, "{folders:?}");
    let mut pitches: Vec<String> = folders
        .iter()
        .map(|f| {
            let case = std::fs::read_to_string(runs.join(f).join("case.toml")).expect("case.toml");
            assert!(runs.join(f).join("summary.json").exists(), "{f}: complete");
            case.lines().find(|l| l.starts_with("root_pitch_deg")).expect("pitch").to_string()
        })
        .collect();
    pitches.sort();
    pitches.dedup();
    assert_eq!(pitches.len(), 6, "each folder holds a different run: {pitches:?}");
}

/// A complete run's signature: the pitch its case.toml says, the C_L its summary says,
/// and its whole history.csv.
fn signature(dir: &Path) -> (String, f64, String) {
    let case = std::fs::read_to_string(dir.join("case.toml")).expect("case.toml");
    let pitch = case.lines().find(|l| l.starts_with("root_pitch_deg")).expect("pitch").to_string();
    let cl = json(&dir.join("summary.json"))["CL"].as_f64().expect("CL");
    (pitch, cl, std::fs::read_to_string(dir.join("history.csv")).expect("history.csv"))
}

#[test]
fn a_forced_run_killed_at_any_moment_never_mixes_two_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let run = |out: &str, pitch: &str, force: bool| {
        let set = format!("flight.root_pitch_deg={pitch}");
        let mut args = vec!["simulate", "paper-k0.75", "--set", &set, "--out", out];
        if force {
            args.push("--force");
        }
        let mut c = command(&args, root);
        c.env("FLAPWING_TEST_PAUSE_BETWEEN_RENAMES_MS", "1500");
        c
    };
    for (name, pitch) in [("ref-a", "0"), ("ref-b", "5")] {
        let o = run(name, pitch, false).output().expect("runs");
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (a, b) = (signature(&root.join("ref-a")), signature(&root.join("ref-b")));
    assert_ne!(a.1, b.1, "the two runs differ");
    let hidden = |d: &str| entries(root).into_iter().filter(|e| e.starts_with(&format!(".{d}."))).collect::<Vec<_>>();
    // The moments: at once; once its private folder exists; once that folder holds the
    // history; between the two renames (the target moved aside); once the new run is
    // in place (the old one's files still being deleted, or done).
    type Moment = fn(&Path, &[String]) -> bool;
    let moments: [(&str, Moment); 5] = [
        ("at start", |_, _| true),
        ("private folder made", |_, h| h.iter().any(|e| e.contains(".tmp-"))),
        ("history written", |r, h| h.iter().any(|e| e.contains(".tmp-") && r.join(e).join("history.csv").exists())),
        ("between the renames", |r, _| !r.join("target").exists()),
        ("moved in", |r, _| r.join("target").exists() && signature_pitch(r) == Some("root_pitch_deg = 5.0".into())),
    ];
    for (what, reached) in moments {
        let target = root.join("target");
        let _ = std::fs::remove_dir_all(&target);
        let o = run("target", "0", false).output().expect("runs");
        assert!(o.status.success(), "{}", stderr(&o));
        let mut child = run("target", "5", true).spawn().expect("spawn");
        let started = Instant::now();
        while !reached(root, &hidden("target")) {
            assert!(started.elapsed() < Duration::from_secs(60), "{what}: never reached");
            if child.try_wait().expect("wait").is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let _ = child.kill();
        let _ = child.wait();
        // The target is one whole run (the old or the new), or absent with the old one
        // whole beside it.
        let whole = |d: &Path| {
            let s = signature(d);
            assert!(s == a || s == b, "{what}: {} mixes two runs", d.display());
        };
        if target.exists() {
            whole(&target);
        } else {
            let aside: Vec<String> = hidden("target").into_iter().filter(|e| e.contains(".old-")).collect();
            assert_eq!(aside.len(), 1, "{what}: the old run is kept aside: {:?}", hidden("target"));
            whole(&root.join(&aside[0]));
        }
        for h in hidden("target") {
            let _ = std::fs::remove_dir_all(root.join(h));
        }
    }
}

fn signature_pitch(root: &Path) -> Option<String> {
    let case = std::fs::read_to_string(root.join("target").join("case.toml")).ok()?;
    case.lines().find(|l| l.starts_with("root_pitch_deg")).map(str::to_string)
}

#[test]
fn an_interrupted_simulation_leaves_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let child = command(&["simulate", "paper-k0.75", "--set", "time.periods=20"], dir.path()).spawn().expect("spawn");
    std::thread::sleep(Duration::from_millis(700));
    signal(&child, "-INT");
    let o = wait(child, Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert_eq!(entries(&dir.path().join("runs")), Vec::<String>::new(), "no folder, no private folder");
    // Not even the `runs/` the run created (the docs say "writing nothing").
    assert!(!dir.path().join("runs").exists(), "runs/ left behind");
}

#[test]
fn an_interrupted_optimization_keeps_its_best_design() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("opt");
    let started = Instant::now();
    let child = command(&["optimize", "table3-row6", "--out", "opt"], dir.path()).spawn().expect("spawn");
    std::thread::sleep(Duration::from_secs(8));
    signal(&child, "-INT");
    let o = wait(child, Duration::from_secs(300));
    let elapsed = started.elapsed();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "interrupted", "{summary}");
    assert!(summary["design_points"].as_u64().expect("count") >= 1);
    assert!(out.join("iterations.csv").exists());
    // What it wrote runs as it is.
    let again = flapwing(&["simulate", "opt/optimum.toml", "--out", "again"], dir.path());
    assert!(again.status.success(), "{}", stderr(&again));
    let eta = json(&dir.path().join("again/summary.json"))["efficiency"].as_f64().expect("eta");
    let said = summary["efficiency"].as_f64().expect("eta");
    // The same design simulated again: the same numbers to the solver's repeatability.
    assert!((eta - said).abs() < 1e-9, "{eta} against {said} ({elapsed:?})");
}

#[test]
fn an_interrupted_study_keeps_its_rows_and_marks_the_interrupted_one() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Row 1 is one simulation (a fraction of a second); row 5's optimization (14
    // variables) on 20 spanwise panels takes 10 s on a quiet 2-core machine, so the
    // signal comes during it, after its first design points (a few tenths of a second
    // each). The rows run in the table's order, so the one interrupted is not the last.
    let child =
        command(&["study", "table3", "--rows", "1,5,6", "--set", "mesh.spanwise=20", "--out", "st"], dir.path())
            .spawn()
            .expect("spawn");
    std::thread::sleep(Duration::from_secs(4));
    signal(&child, "-INT");
    let o = wait(child, Duration::from_secs(300));
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let st = dir.path().join("st");
    let md = std::fs::read_to_string(st.join("table.md")).expect("table.md");
    assert!(md.contains("Row 5 was interrupted"), "{md}");
    assert_eq!(json(&st.join("row5/summary.json"))["status"], "interrupted");
    let mut csv = csv::Reader::from_path(st.join("table.csv")).expect("table.csv");
    let status = csv.headers().expect("header").iter().position(|h| h == "status").expect("a status column");
    let rows: Vec<(String, String)> =
        csv.records().map(|r| r.expect("record")).map(|r| (r[0].to_string(), r[status].to_string())).collect();
    assert_eq!(rows, [("1".into(), "done".into()), ("5".into(), "interrupted".into())]);
    assert!(!st.join("row6").exists(), "no row after the interrupted one runs");
    assert_eq!(entries(&st), [".flapwing-files", "row5", "table.csv", "table.md"]);
}

#[test]
fn oversized_cases_are_refused_with_an_estimate() {
    let dir = tempfile::tempdir().expect("temp dir");
    // 200 x 200 panels need about 25.6 GB (a 40000² matrix and its LU), refused where
    // that is above 75 % of the memory; a larger machine would run it (for most of an
    // hour), so there it is left out.
    let memory = flapwing::budget::machine_memory_bytes().unwrap_or(16e9);
    let mut cases = vec![vec!["time.periods=1e300"], vec!["mesh.chordwise=9223372036854775807"]];
    if 0.75 * memory < 25e9 {
        cases.push(vec!["mesh.chordwise=200", "mesh.spanwise=200"]);
    } else {
        eprintln!("note: 200 x 200 panels fit this machine's memory; that case is left out");
    }
    for set in cases {
        for command_name in ["simulate", "check"] {
            let mut args = vec![command_name, "paper-k0.75"];
            for s in &set {
                args.extend(["--set", s]);
            }
            let o = wait(command(&args, dir.path()).spawn().expect("spawn"), Duration::from_secs(60));
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{set:?}: {e}");
            assert_eq!(e.lines().count(), 1, "{set:?}: one line: {e}");
            assert!(e.contains("of memory"), "{set:?}: an estimate: {e}");
        }
    }
    assert!(!dir.path().join("runs").exists(), "nothing written");
    // Beyond the 12-hour budget (20000 steps of free wake: weeks), small in memory:
    // refused, and --allow-large is the way on.
    let o = flapwing(&["simulate", "paper-k0.75", "--set", "time.periods=500"], dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("too long a run") && stderr(&o).contains("--allow-large"), "{}", stderr(&o));
    // Beyond any machine's memory (a 1000 x 1000 mesh's matrix is 8 TB): refused even
    // with --allow-large (the allocation would abort the process).
    let big =
        ["simulate", "paper-k0.75", "--set", "mesh.chordwise=1000", "--set", "mesh.spanwise=1000", "--allow-large"];
    let o = flapwing(&big, dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("needs more memory than this machine has"), "{}", stderr(&o));
}

#[test]
fn impossible_means_are_warned_and_carry_no_efficiency() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["simulate", "paper-k0.75", "--set", "flight.root_pitch_deg=180", "--out", "p"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning:") && stderr(&o).contains("root pitch"), "{}", stderr(&o));
    let s = json(&dir.path().join("p/summary.json"));
    assert!(s["efficiency"].is_null(), "{s}");
    assert!(s["no_efficiency"].as_str().expect("why").contains("C_P"), "{s}");
    assert!(!s["warnings"].as_array().expect("warnings").is_empty(), "{s}");
    // The paper's case is possible: no warning, an efficiency.
    let o = flapwing(&["simulate", "paper-k0.75", "--out", "q"], dir.path());
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let s = json(&dir.path().join("q/summary.json"));
    assert!(s["efficiency"].as_f64().is_some() && s["warnings"].as_array().expect("warnings").is_empty(), "{s}");
}

#[test]
fn every_command_keeps_the_folder_rule() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = flapwing(&["simulate", "paper-k0.75", "--out", "s"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let before = entries(&dir.path().join("s"));
    for args in [
        vec!["gradient", "paper-k0.75-twist", "--out", "s"],
        vec!["optimize", "paper-k0.75-twist", "--max-iter", "1", "--out", "s"],
        vec!["study", "table3", "--rows", "1", "--out", "s"],
        vec!["simulate", "paper-k0.75", "--out", "s"],
    ] {
        let o = flapwing(&args, dir.path());
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(stderr(&o).contains("--force"), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(entries(&dir.path().join("s")), before, "the run is untouched");
    // With --force, gradient replaces it whole: no simulate file is left beside gradient.json.
    let o = flapwing(&["gradient", "paper-k0.75-twist", "--out", "s", "--force"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(entries(&dir.path().join("s")), [".flapwing-files", "gradient.json"]);
}

#[test]
fn an_unwritable_target_is_found_before_any_work() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("file"), "x").expect("write");
    let o = flapwing(&["optimize", "table3-row6", "--out", "file/sub"], dir.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("file") && stderr(&o).contains("cannot"), "{}", stderr(&o));
}

#[test]
fn case_shape_and_argument_errors_are_one_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    for args in [
        vec!["simulate", "paper-k0.75", "--set", "wing=[3]"],
        vec!["simulate", "paper-k0.75", "--set", "mesh=[3,4]"],
        vec!["simulate", "paper-k0.75", "--set", "morphing=[]"],
        vec!["simulate", "paper-k0.75", "--no-such-flag"],
        vec!["simulate"],
        vec!["optimize", "paper-k0.75-twist", "--warm-start", "assets/cases/paper-k0.75-spline28.toml"],
    ] {
        let mut c = command(&args, dir.path());
        c.current_dir(env!("CARGO_MANIFEST_DIR"));
        let o = c.output().expect("runs");
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
        assert!(e.starts_with("error: "), "{args:?}: {e}");
    }
    let o = flapwing(&["check", "paper-k0.75", "--set", "wing=[3]"], dir.path());
    assert!(stderr(&o).contains("wing: must be a table"), "{}", stderr(&o));
}
