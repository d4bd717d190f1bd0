//! `flapwing sweep` (docs/sweeps.md): a grid of points run here or as a Slurm job
//! array gives the same numbers as the points run one by one; a killed sweep resumes
//! without recomputing what finished; a failing point is recorded and the others run;
//! a duplicated task cannot corrupt a point.

#![allow(clippy::expect_used)] // test helpers stop the test on failure

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

fn command(args: &[&str], cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flapwing"));
    c.args(args).current_dir(cwd).stdout(Stdio::piped()).stderr(Stdio::piped());
    c.env_remove("FLAPWING_TEST_FAULT");
    c
}

fn flapwing(args: &[&str], cwd: &Path) -> Output {
    command(args, cwd).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A sweep file in `dir` over the shipped paper k = 0.75 case (0.1 s a point).
fn sweep_file(dir: &Path, name: &str, axes: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!("base = \"paper-k0.75\"\ncommand = \"simulate\"\ncombine = \"product\"\n[axes]\n{axes}"),
    )
    .expect("write sweep");
    path
}

const TWO_BY_TWO: &str =
    "\"flight.reduced_frequency\" = [0.5, 0.75]\n\"flapping.amplitude_deg\" = { from = 30.0, to = 45.0, count = 2 }\n";

/// Sweep file `name` with `text`, run into `out`: refused in one line with exit 1 and
/// nothing written; its line.
fn refused_sweep(root: &Path, name: &str, text: &str) -> String {
    std::fs::write(root.join(name), text).expect("write");
    let out = format!("{name}.out");
    let o = flapwing(&["sweep", name, "--out", &out], root);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{name}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
    assert!(!root.join(&out).exists(), "{name}: nothing written");
    err
}

fn csv(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head: Vec<String> = r.headers().expect("header").iter().map(String::from).collect();
    let mut rows = vec![head];
    rows.extend(r.records().map(|rec| rec.expect("record").iter().map(String::from).collect()));
    rows
}

/// `rows` without the column named `name`.
fn without(rows: &[Vec<String>], name: &str) -> Vec<Vec<String>> {
    let k = rows[0].iter().position(|h| h == name).expect("column");
    rows.iter().map(|r| r.iter().enumerate().filter(|(j, _)| *j != k).map(|(_, v)| v.clone()).collect()).collect()
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("json")
}

#[test]
fn a_sweep_equals_its_points_run_one_by_one() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let spec = sweep_file(root, "map.toml", TWO_BY_TWO);
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "map", "--jobs", "2"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv(&root.join("map/results.csv"));
    assert_eq!(
        rows[0],
        [
            "point",
            "flight.reduced_frequency",
            "flapping.amplitude_deg",
            "CL",
            "CT",
            "CP",
            "efficiency",
            "seconds",
            "status",
            "error",
            "warnings"
        ]
    );
    assert_eq!(rows.len(), 5, "a header and four points");
    let values: Vec<(&str, &str)> = rows[1..].iter().map(|r| (r[1].as_str(), r[2].as_str())).collect();
    assert_eq!(values, [("0.5", "30.0"), ("0.5", "45.0"), ("0.75", "30.0"), ("0.75", "45.0")]);
    assert!(root.join("map/maps.png").is_file(), "a heat map for two axes");
    for (k, row) in rows[1..].iter().enumerate() {
        assert_eq!((row[8].as_str(), row[10].as_str()), ("done", ""), "no warning");
        // The point's case, simulated by hand with the axis values set on the base case.
        let by_hand = format!("one-{k}");
        let set_k = format!("flight.reduced_frequency={}", row[1]);
        let set_a = format!("flapping.amplitude_deg={}", row[2]);
        let o = flapwing(&["simulate", "paper-k0.75", "--set", &set_k, "--set", &set_a, "--out", &by_hand], root);
        assert!(o.status.success(), "{}", stderr(&o));
        let alone = std::fs::read_to_string(root.join(&by_hand).join("summary.json")).expect("summary.json");
        for (col, key) in [(3, "CL"), (4, "CT"), (5, "CP"), (6, "efficiency")] {
            // Both texts read by Rust's own parser, not through a JSON library.
            let mine: f64 = row[col].parse().expect("a number");
            let theirs: f64 = number_in(&alone, key).parse().expect("a number");
            assert_eq!(
                mine.to_bits(),
                theirs.to_bits(),
                "point {} {key}: {} against {}",
                row[0],
                row[col],
                number_in(&alone, key)
            );
        }
        let point = root.join(format!("map/points/{:04}/result", k + 1));
        for file in ["history.csv", "wake.vtp", "case.toml"] {
            let a = std::fs::read(point.join(file)).expect("sweep's file");
            let b = std::fs::read(root.join(&by_hand).join(file)).expect("own file");
            assert!(a == b, "point {}: {file} differs from the point run alone", k + 1);
        }
    }
}

/// The text of the number after `"key": ` in pretty-printed JSON.
fn number_in<'a>(json: &'a str, key: &str) -> &'a str {
    let at = json.find(&format!("\"{key}\": ")).unwrap_or_else(|| panic!("{key} in {json}")) + key.len() + 4;
    json[at..].split([',', '\n']).next().expect("a number").trim()
}

/// A sweep's progress: the points whose result folders are complete.
fn complete(out: &Path, n: usize) -> Vec<usize> {
    (1..=n).filter(|i| out.join(format!("points/{i:04}/result/.flapwing-files")).is_file()).collect()
}

#[test]
fn a_killed_sweep_resumes_without_recomputing_finished_points() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    // Eight points of 2.5 periods (about 0.4 s each), one at a time.
    let spec = sweep_file(
        root,
        "pitch.toml",
        "\"time.periods\" = [2.5]\n\"flight.root_pitch_deg\" = { from = 0.0, to = 7.0, count = 8 }\n",
    );
    let out = root.join("pitch");
    let mut c = command(&["sweep", spec.to_str().expect("path"), "--out", "pitch", "--jobs", "1"], root);
    std::os::unix::process::CommandExt::process_group(&mut c, 0);
    let mut child: Child = c.spawn().expect("spawn");
    let started = Instant::now();
    while complete(&out, 8).len() < 2 {
        assert!(child.try_wait().expect("wait").is_none(), "the sweep ended before it was killed");
        assert!(started.elapsed() < Duration::from_secs(120), "no two points after 120 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    // The sweep and the point it is running, killed at once (kill -9 of the group).
    let script = format!("kill -9 -{}", child.id());
    assert!(Command::new("sh").args(["-c", &script]).status().expect("sh").success());
    let _ = child.wait();
    let finished = complete(&out, 8);
    assert!(finished.len() < 8, "killed mid-way: {finished:?}");
    let stamp = |i: usize| {
        let f = out.join(format!("points/{i:04}/result/summary.json"));
        let t: SystemTime = std::fs::metadata(&f).and_then(|m| m.modified()).expect("mtime");
        (t, std::fs::read(&f).expect("summary"))
    };
    let before: Vec<_> = finished.iter().map(|&i| stamp(i)).collect();
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "pitch", "--jobs", "1"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stderr(&o);
    assert!(
        said.contains(&format!(
            "{} of 8 points complete already; running the other {}",
            finished.len(),
            8 - finished.len()
        )),
        "{said}"
    );
    for (&i, b) in finished.iter().zip(&before) {
        assert!(stamp(i) == *b, "point {i}'s summary.json was rewritten");
        assert!(!said.contains(&format!("point {i:04} done")), "point {i} ran again: {said}");
    }
    assert_eq!(complete(&out, 8).len(), 8);
    assert!(running_points(&out).is_empty());
    let rows = csv(&out.join("results.csv"));
    let status = rows[0].iter().position(|h| h == "status").expect("status column");
    assert!(rows[1..].iter().all(|r| r[status] == "done"), "{rows:?}");
    // What the killed point left (its private folder) is gone.
    for i in 1..=8 {
        let names: Vec<String> = std::fs::read_dir(out.join(format!("points/{i:04}")))
            .expect("point folder")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.iter().all(|n| !n.starts_with('.')), "point {i}: {names:?}");
    }
}

/// The process ids of `flapwing sweep point` processes of the sweep in `out` (Linux;
/// `out` as the sweep's working folder resolves it).
fn running_points(out: &Path) -> Vec<u32> {
    let mut pids = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let cmdline = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
        let args: Vec<String> = cmdline.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        // The sweep names its folder as it was given (relative to the test's folder).
        let cwd = std::fs::read_link(e.path().join("cwd")).unwrap_or_default();
        let same = |p: &Path| std::fs::canonicalize(p).ok() == std::fs::canonicalize(out).ok();
        if args.windows(3).any(|w| w[0] == "sweep" && w[1] == "point" && same(&cwd.join(&w[2]))) {
            pids.push(pid);
        }
    }
    pids
}

/// `kill -9` of the sweep alone (not its process group): its running point stops too
/// instead of running on unseen, and the sweep again finishes the rest.
#[test]
fn a_point_stops_when_its_sweep_is_killed() {
    if !Path::new("/proc/self").exists() {
        return; // the test finds the points' processes in /proc
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    // Two points of 5 periods, about 4 s each: the first is killed early in its run.
    let spec = sweep_file(root, "slow.toml", "\"time.periods\" = [5.0]\n\"flight.root_pitch_deg\" = [0.0, 1.0]\n");
    let out = root.join("slow");
    let mut child =
        command(&["sweep", spec.to_str().expect("path"), "--out", "slow", "--jobs", "1"], root).spawn().expect("spawn");
    let started = Instant::now();
    while running_points(&out).is_empty() {
        assert!(child.try_wait().expect("wait").is_none(), "the sweep ended before a point was seen running");
        assert!(started.elapsed() < Duration::from_secs(60), "no point running after 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill -9 the sweep");
    let _ = child.wait();
    let killed = Instant::now();
    while !running_points(&out).is_empty() {
        // Well before the point would end by itself.
        assert!(killed.elapsed() < Duration::from_secs(2), "a point still runs 2 s after its sweep was killed");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(complete(&out, 2).is_empty(), "the killed point did not run on to its end");
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "slow"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(complete(&out, 2).len(), 2);
}

/// Ctrl-C of the sweep alone (not its process group) is passed on to its running
/// point: an optimization ends as `optimize` does on Ctrl-C, its best design so far
/// written and marked interrupted, and nothing private is left in the point's folder.
#[test]
fn an_interrupted_sweep_keeps_its_optimizations_best_design() {
    if !Path::new("/proc/self").exists() {
        return; // the test finds the points' processes in /proc
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    // Table 3 row 6: 28 variables, about 0.4 s a design point here, minutes to the end.
    std::fs::write(
        root.join("opt.toml"),
        "base = \"table3-row6\"\ncommand = \"optimize\"\n[axes]\n\"flight.root_pitch_deg\" = [4.0, 6.0]\n",
    )
    .expect("write");
    let mut child = command(&["sweep", "opt.toml", "--out", "opt", "--jobs", "1"], root).spawn().expect("spawn");
    let out = root.join("opt");
    let started = Instant::now();
    while running_points(&out).is_empty() {
        assert!(child.try_wait().expect("wait").is_none(), "the sweep ended before a point was seen running");
        assert!(started.elapsed() < Duration::from_secs(60), "no point running after 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    // Its first design points (the baseline and the start), however loaded the machine.
    std::thread::sleep(Duration::from_secs(6));
    let script = format!("kill -INT {}", child.id());
    assert!(Command::new("sh").args(["-c", &script]).status().expect("sh").success());
    let o = child.wait_with_output().expect("wait");
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let point = out.join("points/0001");
    let summary = json(&point.join("result/summary.json"));
    assert_eq!(summary["status"], "interrupted", "{summary}");
    assert!(point.join("result/optimum.toml").is_file());
    let names: Vec<String> = std::fs::read_dir(&point)
        .expect("point folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "a private folder left behind: {names:?}");
    assert!(!out.join("points/0002/result").exists(), "no point after the interrupted one runs");
    // The line counts the points as the tables do (a user saw "0 done, 0 failed,
    // 2 pending" beside a table with one interrupted).
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("2 points: 0 done, 0 failed, 1 interrupted, 1 pending"), "{said}");
}

/// A point whose means are impossible (k = 1e9: a time step of 5e-10 panel lengths)
/// is done, and its warning is in both tables: a user read a "done" C_P of −186 as a
/// result.
#[test]
fn a_points_warnings_are_in_the_tables() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let spec = sweep_file(root, "k.toml", "\"flight.reduced_frequency\" = [0.75, 1e9]\n");
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "k", "--jobs", "1"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv(&root.join("k/results.csv"));
    let col = rows[0].iter().position(|h| h == "warnings").expect("warnings column");
    assert_eq!((rows[1][col - 2].as_str(), rows[1][col].as_str()), ("done", ""));
    assert_eq!(rows[2][col - 2], "done");
    assert!(rows[2][col].contains("validated"), "the likely cause: {:?}", rows[2]);
    let md = std::fs::read_to_string(root.join("k/results.md")).expect("results.md");
    assert!(md.contains("| done (warned) |") && md.contains("Point 0002: warning: "), "{md}");
    assert!(md.contains("e27 |") && !md.contains("6892456"), "a diverged point's C_P with an exponent: {md}");
}

/// A warm start that shares no design variable with the points (Table 3 row 2's
/// twist for row 3's bend) is refused before anything runs, as a missing one is: a
/// user's sweep ran every point to that failure and drew its figures from nothing.
#[test]
fn a_warm_start_that_fits_no_point_is_refused_up_front() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let row2 = format!("{}/assets/cases/table3-row2.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(row2, root.join("twist.toml")).expect("copy");
    let err = refused_sweep(
        root,
        "warm.toml",
        "base = \"table3-row3\"\ncommand = \"optimize\"\nargs = [\"--warm-start\", \"twist.toml\"]\n[axes]\n\"flight.root_pitch_deg\" = [4.0, 6.0]\n",
    );
    assert!(
        err.contains("point 0001") && err.contains("args: --warm-start twist.toml") && err.contains("shares no design"),
        "{err}"
    );
}

/// A point whose `optimize.variables` frees half a sinusoid (as `optimize` refuses
/// it) is refused before anything runs: a user's sweep ran both points to that
/// failure and drew empty figures.
#[test]
fn a_point_freeing_half_a_sinusoid_is_refused_up_front() {
    let dir = tempfile::tempdir().expect("temp dir");
    let err = refused_sweep(
        dir.path(),
        "half.toml",
        "base = \"paper-k0.75-twist\"\ncommand = \"optimize\"\n[axes]\n\"optimize.variables\" = \
         [[\"twist1.amplitude_deg\", \"twist1.phase_deg\"], [\"twist1.amplitude_deg\"]]\n",
    );
    assert!(err.contains("point 0002") && err.contains("amplitude and phase are one pair"), "{err}");
}

#[test]
fn a_failing_point_is_recorded_and_the_others_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let spec = sweep_file(root, "map.toml", TWO_BY_TWO);
    let mut c = command(&["sweep", spec.to_str().expect("path"), "--out", "map"], root);
    c.env("FLAPWING_TEST_FAULT", "point2");
    let o = c.output().expect("runs");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let said = stderr(&o);
    assert!(said.contains("1 of 4 points failed; point 0002: "), "{said}");
    assert!(said.contains("failed on purpose"), "{said}");
    let rows = csv(&root.join("map/results.csv"));
    let status: Vec<&str> = rows[1..].iter().map(|r| r[8].as_str()).collect();
    assert_eq!(status, ["done", "failed", "done", "done"]);
    assert!(rows[2][9].contains("failed on purpose"), "the reason is recorded: {:?}", rows[2]);
    assert!(rows[2][3].is_empty(), "no numbers for a failed point");
    let failed = json(&root.join("map/points/0002/failed.json"));
    assert_eq!(failed["status"], "failed");
    // Rerun without the fault: only the failed point runs.
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "map"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("3 of 4 points complete already; running the other 1"), "{}", stderr(&o));
    assert!(!root.join("map/points/0002/failed.json").exists(), "a stale failure record is removed");
    let rows = csv(&root.join("map/results.csv"));
    assert!(rows[1..].iter().all(|r| r[8] == "done"));
    // A result damaged by hand is a failure, and the sweep again replaces it.
    std::fs::remove_file(root.join("map/points/0003/result/summary.json")).expect("remove");
    let o = flapwing(&["sweep", "collect", "map"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("point 0003: ") && stderr(&o).contains("summary.json"), "{}", stderr(&o));
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "map"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("3 of 4 points complete already; running the other 1"), "{}", stderr(&o));
    assert!(root.join("map/points/0003/result/summary.json").is_file());
}

#[test]
fn bad_sweeps_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    for (axes, expect) in [
        ("\"flight.reduced_frequncy\" = [0.5]\n", "axes.\"flight.reduced_frequncy\"[0] = 0.5: "),
        ("\"flight.reduced_frequency\" = [0.5, -2.0]\n", "axes.\"flight.reduced_frequency\"[1] = -2.0: "),
        (
            "\"mesh.chordwise\" = [6, 400]\n\"mesh.spanwise\" = [10, 400]\n",
            "point 0004 (mesh.chordwise = 400, mesh.spanwise = 400): ",
        ),
        ("\"flight.reduced_frequency\" = \"fast\"\n", "must be a list of values"),
    ] {
        let spec = sweep_file(root, "bad.toml", axes);
        let o = flapwing(&["sweep", "bad.toml", "--out", "bad"], root);
        assert_eq!(o.status.code(), Some(1), "{axes}");
        let said = stderr(&o);
        assert_eq!(said.lines().count(), 1, "one line: {said}");
        assert!(said.starts_with(&format!("error: {}: ", spec.file_name().expect("name").to_string_lossy())), "{said}");
        assert!(said.contains(expect), "{axes}: {said}");
        assert!(!root.join("bad").exists(), "nothing written for {axes}");
    }
    // The command's arguments, values included, are checked by its parser first.
    let gradient = |args: &str| {
        format!(
            "base = \"paper-k0.75-twist\"\ncommand = \"gradient\"\nargs = [{args}]\n[axes]\n\"flight.root_pitch_deg\" = [4.0, 6.0]\n"
        )
    };
    let err = refused_sweep(root, "step.toml", &gradient("\"--method\", \"fd\", \"--step\", \"0\""));
    assert!(err.contains("--step") && err.contains("positive"), "{err}");
    // And the arguments that only go together: a step for an exact method.
    let err = refused_sweep(root, "step.toml", &gradient("\"--step\", \"1e-4\""));
    assert!(err.contains("step.toml: args: --step 0.0001 applies to --method fd only"), "{err}");
    // A step that takes a point's variable where no case may go, as `gradient` refuses it.
    let err = refused_sweep(root, "step.toml", &gradient("\"--method\", \"fd\", \"--step\", \"100\""));
    assert!(err.contains("point 0001") && err.contains("args: --step 100: twist1.amplitude_deg ± 100"), "{err}");
    // A base case changed since: refused before anything is written, so the folder
    // stays as the first sweep left it.
    let base = root.join("base.toml");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cases/paper-k0.75.toml"))
        .expect("case");
    std::fs::write(&base, &text).expect("write");
    let on = |b: &str| format!("base = \"{b}\"\n[axes]\n\"flight.reduced_frequency\" = [0.5, 0.75]\n");
    std::fs::write(root.join("own.toml"), on("base.toml")).expect("write");
    let o = flapwing(&["sweep", "own.toml", "--out", "own"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(root.join("own/points/0001")).expect("remove a point");
    std::fs::write(&base, text.replace("root_pitch_deg = 5.0", "root_pitch_deg = 6.0")).expect("edit the base");
    let o = flapwing(&["sweep", "own.toml", "--out", "own"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("differs from the case this sweep makes now"), "{}", stderr(&o));
    assert!(!root.join("own/points/0001").exists(), "nothing written by a refused sweep");
    // Another sweep's folder is not mixed with this one's.
    let a = sweep_file(root, "a.toml", "\"flight.reduced_frequency\" = [0.5]\n");
    let o = flapwing(&["sweep", a.to_str().expect("path"), "--out", "ab"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = sweep_file(root, "b.toml", "\"flight.reduced_frequency\" = [0.75]\n");
    let o = flapwing(&["sweep", b.to_str().expect("path"), "--out", "ab"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("holds another sweep"), "{}", stderr(&o));
}

#[test]
fn a_duplicated_or_requeued_task_cannot_corrupt_a_point() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let spec = sweep_file(root, "one.toml", "\"flight.reduced_frequency\" = [0.75]\n");
    // Expanded and submitted nowhere: the folder alone, as a Slurm array would find it.
    let o = flapwing(&["sweep", spec.to_str().expect("path"), "--out", "one", "--slurm", "--dry-run"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = std::fs::read_to_string(root.join("one/sweep.sbatch")).expect("sweep.sbatch");
    assert!(script.contains("#SBATCH --array=1\n"), "{script}");
    assert!(script.contains("sweep point"), "{script}");
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("sbatch --parsable "), "the command is printed");
    // Two tasks of the same point at once: one result, whole, and nothing left over.
    let tasks: Vec<Child> =
        (0..2).map(|_| command(&["sweep", "point", "one", "1"], root).spawn().expect("spawn")).collect();
    for t in tasks {
        let o = t.wait_with_output().expect("task");
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let names: Vec<String> = std::fs::read_dir(root.join("one/points/0001"))
        .expect("point folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, ["case.toml", "result"], "one result folder, no copy beside it");
    let summary = root.join("one/points/0001/result/summary.json");
    let before = std::fs::read(&summary).expect("summary");
    // A requeued task of a complete point changes nothing.
    let o = flapwing(&["sweep", "point", "one", "1"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("complete already"));
    assert_eq!(std::fs::read(&summary).expect("summary"), before);
    let o = flapwing(&["sweep", "collect", "one"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv(&root.join("one/results.csv"));
    assert_eq!(rows.len(), 2);
    let status = rows[0].iter().position(|h| h == "status").expect("status column");
    assert_eq!(rows[1][status], "done");
}

/// Whether a Slurm cluster answers here (`sinfo`); without one the test is skipped,
/// unless `FLAPWING_REQUIRE_SLURM=1` (CI starts one: `.ci/slurm`).
fn slurm_here() -> bool {
    let up = Command::new("sinfo").arg("-h").output().is_ok_and(|o| o.status.success());
    if !up && std::env::var("FLAPWING_REQUIRE_SLURM").is_ok_and(|v| v == "1") {
        panic!("FLAPWING_REQUIRE_SLURM=1 but no Slurm cluster answers sinfo (is SLURM_CONF set?)");
    }
    if !up {
        eprintln!("skipped: no Slurm cluster here (sinfo); .ci/slurm up DIR starts one");
    }
    up
}

#[test]
fn a_slurm_array_gives_the_local_sweeps_results() {
    if !slurm_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    let spec = sweep_file(root, "map.toml", TWO_BY_TWO);
    let spec = spec.to_str().expect("path");
    let local = flapwing(&["sweep", spec, "--out", "local"], root);
    assert!(local.status.success(), "{}", stderr(&local));
    let o = flapwing(&["sweep", spec, "--out", "cluster", "--slurm", "--wait", "--time", "00:10:00"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("submitted Slurm job"), "{}", stderr(&o));
    let (a, b) = (csv(&root.join("local/results.csv")), csv(&root.join("cluster/results.csv")));
    assert_eq!(a.len(), 5);
    assert_eq!(without(&a, "seconds"), without(&b, "seconds"), "every column but seconds, to the last digit");
    // Each point's output went to its log by Slurm's --output pattern.
    let log = std::fs::read_to_string(root.join("cluster/points/0004/log.txt")).expect("log.txt");
    assert!(log.contains("CL "), "{log}");
}

#[test]
fn optimize_and_gradient_sweeps_collect_their_own_columns() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    // Two short optimizations (Table 3 row 2, two variables, four evaluations each).
    std::fs::write(
        root.join("opt.toml"),
        "base = \"table3-row2\"\ncommand = \"optimize\"\nargs = [\"--max-iter\", \"4\"]\n[axes]\n\"flight.root_pitch_deg\" = [4.0, 6.0]\n",
    )
    .expect("write");
    let o = flapwing(&["sweep", "opt.toml", "--out", "opt"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv(&root.join("opt/results.csv"));
    let col = |name: &str| rows[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("column {name}"));
    for (k, r) in rows[1..].iter().enumerate() {
        let summary = json(&root.join(format!("opt/points/{:04}/result/summary.json", k + 1)));
        let number = |c: &str| r[col(c)].parse::<f64>().expect("a number").to_bits();
        let from = |v: &serde_json::Value| v.as_f64().expect("a number").to_bits();
        assert_eq!(number("efficiency"), from(&summary["baseline"]["efficiency"]), "the start's η");
        assert_eq!(number("optimum_efficiency"), from(&summary["efficiency"]), "the optimum's η");
        assert_eq!(r[col("feasible")], summary["feasible"].as_bool().expect("bool").to_string());
    }
    assert!(root.join("opt/optima.png").is_file() && root.join("opt/lines.png").is_file());
    // Gradients: the means from gradient.json.
    std::fs::write(
        root.join("grad.toml"),
        "base = \"paper-k0.75-twist\"\ncommand = \"gradient\"\n[axes]\n\"flight.reduced_frequency\" = [0.5, 0.75]\n",
    )
    .expect("write");
    let o = flapwing(&["sweep", "grad.toml", "--out", "grad"], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv(&root.join("grad/results.csv"));
    let g = json(&root.join("grad/points/0002/result/gradient.json"));
    assert_eq!(
        rows[2][2].parse::<f64>().expect("CL").to_bits(),
        g["functions"]["CL"]["value"].as_f64().expect("CL").to_bits()
    );
    // A command that has no design variable is refused before anything runs.
    std::fs::write(
        root.join("nograd.toml"),
        "base = \"paper-k0.75\"\ncommand = \"gradient\"\n[axes]\n\"flight.reduced_frequency\" = [0.5]\n",
    )
    .expect("write");
    let o = flapwing(&["sweep", "nograd.toml", "--out", "nograd"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("point 0001 (flight.reduced_frequency = 0.5): morphing: no mode has a schedule"),
        "{}",
        stderr(&o)
    );
    assert!(!root.join("nograd").exists());
}

/// Every shipped sweep file (assets/sweeps, the docs' commands) loads, and each of
/// its points is a case that resolves: a sweep a user copies from the docs runs.
#[test]
fn the_shipped_sweeps_are_valid() {
    use flapwing::sweep::Spec;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sweeps");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("assets/sweeps")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    for file in files {
        let spec = Spec::load(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let points = spec.points().unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(!points.is_empty(), "{}", file.display());
        for p in &points {
            p.case.resolve().unwrap_or_else(|e| panic!("{} point {}: {e}", file.display(), p.index));
        }
    }
}
