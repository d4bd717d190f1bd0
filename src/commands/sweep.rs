//! `flapwing sweep`: expand a sweep file into points, run them here N at a time or as a
//! Slurm job array, and collect them into `results.csv`, `results.md` and maps.
//!
//! Every point runs as `flapwing sweep point DIR N` (a child process here, a task of
//! the array on a cluster): it runs the sweep's command on `points/NNNN/case.toml`
//! into `points/NNNN/result` with the same transactional rule as every command, so a
//! point is complete exactly when that folder exists, and a requeued or duplicated
//! task cannot mix two runs.

use super::interrupt::{self, Interrupted};
use super::{Budget, tell_lines};
use anyhow::{Context, Result, anyhow, bail};
use flapwing::output::run_dir::RunDirError;
use flapwing::sweep::results::{self, Manifest, ManifestPoint, State};
use flapwing::sweep::{Command as SweepCommand, Spec, folder};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// `flapwing sweep`'s arguments.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    /// The sweep file (TOML: base, command, combine, [axes]; docs/sweeps.md).
    #[arg(required = true)]
    spec: Option<PathBuf>,
    /// The sweep's folder: points/NNNN/ (each point's case.toml and result/),
    /// sweep.json, results.csv, results.md and the maps. Rerun on the same folder, a
    /// sweep skips the points that are complete.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Points run at once here (default: one per core); each point's Biot–Savart
    /// pool gets an equal share of the cores.
    #[arg(long, conflicts_with = "slurm", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1024))]
    jobs: Option<usize>,
    /// Run the points as a Slurm job array (one task a point) instead of here: writes
    /// DIR/sweep.sbatch and submits it with sbatch.
    #[arg(long)]
    slurm: bool,
    /// Slurm partition (sbatch --partition).
    #[arg(long, requires = "slurm")]
    partition: Option<String>,
    /// Slurm time limit of each task (sbatch --time, e.g. 00:30:00).
    #[arg(long, requires = "slurm")]
    time: Option<String>,
    /// Slurm memory of each task (sbatch --mem, e.g. 2G).
    #[arg(long, requires = "slurm")]
    mem: Option<String>,
    /// Cores of each task (sbatch --cpus-per-task; its Biot–Savart pool's size).
    #[arg(long, requires = "slurm", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    cpus_per_task: u32,
    /// Most tasks of the array running at once (sbatch --array=…%K).
    #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u32).range(1..))]
    array_limit: Option<u32>,
    /// Block until the array ends (sbatch --wait), then collect.
    #[arg(long, requires = "slurm")]
    wait: bool,
    /// Write DIR/sweep.sbatch and print the sbatch command, without submitting.
    #[arg(long, requires = "slurm")]
    dry_run: bool,
    #[command(flatten)]
    budget: Budget,
}

#[derive(clap::Subcommand)]
enum Action {
    /// Gather every point of the sweep folder DIR into results.csv, results.md and
    /// the maps (as a sweep does at its end; for a Slurm array, once it has ended).
    Collect {
        /// The sweep's folder.
        dir: PathBuf,
    },
    /// Run one point of the sweep folder DIR (what each Slurm task runs): skip it if
    /// it is complete; record a failure in its failed.json.
    Point {
        /// The sweep's folder.
        dir: PathBuf,
        /// The point's number (default: $SLURM_ARRAY_TASK_ID).
        index: Option<usize>,
    },
}

/// Run `flapwing sweep`.
pub fn run(args: Args) -> Result<()> {
    match args.action {
        Some(Action::Collect { dir }) => {
            let c = collect(&dir)?;
            c.report(&dir)
        }
        Some(Action::Point { dir, index }) => point(&dir, index),
        None => {
            let (spec, dir) = (args.spec.clone().context("a sweep file")?, args.out.clone().context("--out")?);
            sweep(&spec, &dir, &args)
        }
    }
}

/// Expand, prepare the folder, run (here or on Slurm), collect.
fn sweep(spec_path: &Path, dir: &Path, args: &Args) -> Result<()> {
    let spec = Spec::load(spec_path)?;
    let points = spec.points()?;
    let file = spec_path.display();
    let abs = std::path::absolute(dir).with_context(|| format!("{}: cannot resolve", dir.display()))?;
    let (extra, warm) = command_args(&spec, spec_path, &abs, args.budget.allow_large)?;
    let variables = values_of(&extra, "--variable");
    let warm_given = values_of(&spec.args, "--warm-start").pop().map(|(_, g)| g).unwrap_or_default();
    let warm_case = match &warm {
        Some(bytes) => Some(
            flapwing::case::Case::from_toml_str(&String::from_utf8_lossy(bytes), "--warm-start", &[])
                .with_context(|| format!("{file}: args"))?,
        ),
        None => None,
    };
    // A central-difference step, checked against every point's design.
    let fd_step = (spec.command == SweepCommand::Gradient
        && values_of(&extra, "--method").pop().is_some_and(|(_, m)| m == "fd"))
    .then(|| values_of(&extra, "--step").pop().and_then(|(_, h)| h.trim().parse::<f64>().ok()))
    .flatten();
    let only: Vec<String> = variables.iter().map(|(_, v)| v.clone()).collect();
    let mut seconds = 0.0;
    for p in &points {
        let name = || format!("{file}: point {} ({})", folder(p.index), spec.describe(&p.values));
        let params = p.case.resolve().with_context(name)?;
        if let Some(w) = &warm_case {
            super::optimize::check_warm_start(Path::new("case.toml"), &p.case, w)
                .with_context(|| format!("{}: args: --warm-start {warm_given}", name()))?;
        }
        if let Some(h) = fd_step {
            super::gradient::check_step_of(&p.case, &only, h).with_context(|| format!("{}: args", name()))?;
        }
        let directions = match spec.command {
            SweepCommand::Simulate => 0,
            _ => {
                let all = flapwing::core::sensitivity::design_variables(&params);
                if all.is_empty() {
                    bail!(
                        "{}: morphing: no mode has a schedule, so {} has no design variable",
                        name(),
                        spec.command.name()
                    );
                }
                if spec.command == SweepCommand::Optimize {
                    flapwing::core::optimize::check_free(&p.case.optimize.variables, &all, p.case.optimize.sin_cos())
                        .with_context(name)?;
                }
                if let Some((_, bad)) = variables.iter().find(|(_, v)| !all.iter().any(|d| d.name == *v)) {
                    let names: Vec<&str> = all.iter().map(|d| d.name.as_str()).collect();
                    let bad = flapwing::case::cut(bad, 60);
                    bail!("{}: args: --variable {bad}: no such design variable; it has: {}", name(), names.join(", "));
                }
                all.len()
            }
        };
        let planned = super::plan_or_refuse(&name(), &params, directions, args.budget)?;
        seconds += planned.seconds.unwrap_or(0.0);
    }
    let manifest = Manifest {
        spec: spec_path.display().to_string(),
        command: spec.command.name().into(),
        combine: format!("{:?}", spec.combine).to_lowercase(),
        args: extra,
        title: spec.title.clone(),
        axes: spec.axes.iter().map(|a| a.key.clone()).collect(),
        points: points
            .iter()
            .map(|p| ManifestPoint {
                point: p.index,
                values: p.values.iter().map(flapwing::sweep::value_text).collect(),
            })
            .collect(),
    };
    if args.slurm {
        let exe = std::env::current_exe().context("cannot find this program's path for the tasks")?;
        for (what, p) in [("the sweep folder", &abs), ("this program", &exe)] {
            let s = p.to_string_lossy();
            if s.chars().any(|c| c.is_whitespace() || c.is_control() || "'\"\\%$`".contains(c)) {
                bail!(
                    "{}: {what}'s path has a space, a quote or a % sign, which a Slurm script cannot name safely; \
                     choose another --out",
                    p.display()
                );
            }
        }
    }
    let texts: Vec<String> = points.iter().map(|p| spec.case_text(p)).collect();
    prepare(dir, &manifest, &texts, &std::fs::read(spec_path).unwrap_or_default(), warm.as_deref())?;
    let pending: Vec<usize> = points
        .iter()
        .map(|p| p.index)
        .filter(|&i| results::state(&results::point_dir(dir, i), spec.command) != State::Done)
        .collect();
    let done = points.len() - pending.len();
    let verb = if args.slurm { "submitting" } else { "running" };
    if done > 0 && pending.is_empty() {
        tell!("{}: all {done} points are complete already", dir.display());
    } else if done > 0 {
        tell!(
            "{}: {done} of {} points complete already; {verb} the other {}",
            dir.display(),
            points.len(),
            pending.len()
        );
    }
    if seconds > 60.0 {
        tell!(
            "note: {file}: about {} of computing in all (the estimate of every point)",
            flapwing::core::estimate::duration(seconds)
        );
    }
    if args.slurm {
        return slurm(dir, &pending, args);
    }
    let jobs = args.jobs.unwrap_or_else(cores);
    let ran = local(dir, &pending, jobs, spec.command);
    let c = collect(dir)?;
    if let Err(e) = ran {
        if e.downcast_ref::<Interrupted>().is_some() {
            let _ = c.report(dir);
        }
        return Err(e);
    }
    c.report(dir)
}

/// This machine's cores.
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Make `dir` this sweep's folder: a new one, or one this same sweep made before (its
/// complete points are kept). A folder of another sweep, or of anything else, is
/// refused: a point's results must be of the case in its folder.
fn prepare(dir: &Path, manifest: &Manifest, texts: &[String], spec_text: &[u8], warm: Option<&[u8]>) -> Result<()> {
    let d = dir.display();
    if std::fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink()) {
        bail!("{d}: is a symbolic link; give the folder it points to");
    }
    if dir.exists() && !dir.is_dir() {
        bail!("{d}: is not a folder");
    }
    match Manifest::read(dir) {
        Ok(old) => {
            let same = old.command == manifest.command
                && old.combine == manifest.combine
                && same_args(&old.args, &manifest.args)
                && old.axes == manifest.axes
                && old.points == manifest.points;
            if !same {
                bail!(
                    "{d}: holds another sweep (its sweep.json has other axes, values, command or arguments); \
                     choose another --out, or delete it to start over"
                );
            }
        }
        Err(_) if dir.join("sweep.json").exists() => {
            bail!("{d}/sweep.json: unreadable; choose another --out, or delete it to start over")
        }
        Err(_) => {
            if std::fs::read_dir(dir).is_ok_and(|mut e| e.next().is_some()) {
                bail!("{d}: already holds files and is not a sweep's folder; choose another --out");
            }
        }
    }
    // Everything is checked before anything is written.
    let mut missing = Vec::new();
    for (p, text) in manifest.points.iter().zip(texts) {
        let case = results::point_dir(dir, p.point).join("case.toml");
        match std::fs::read_to_string(&case) {
            Ok(old) if body(&old) == body(text) => {}
            Ok(_) => bail!(
                "{}: differs from the case this sweep makes now (has the base case changed?); \
                 choose another --out, or delete the folder to start over",
                case.display()
            ),
            Err(_) => missing.push((p.point, text)),
        }
    }
    let warm_file = dir.join(WARM_START);
    if let Some(w) = warm
        && std::fs::read(&warm_file).is_ok_and(|old| old != w)
    {
        bail!(
            "{}: differs from the --warm-start this sweep gives now; choose another --out, or delete the folder to start over",
            warm_file.display()
        );
    }
    if let Some(w) = warm {
        std::fs::create_dir_all(dir).with_context(|| format!("{d}: cannot create"))?;
        flapwing::output::write_atomic(&warm_file, w)
            .with_context(|| format!("{}: cannot write", warm_file.display()))?;
    }
    for (point, text) in missing {
        let pdir = results::point_dir(dir, point);
        let case = pdir.join("case.toml");
        std::fs::create_dir_all(&pdir).with_context(|| format!("{}: cannot create", pdir.display()))?;
        flapwing::output::write_atomic(&case, text.as_bytes())
            .with_context(|| format!("{}: cannot write", case.display()))?;
    }
    flapwing::output::write_atomic(&dir.join("sweep.toml"), spec_text)
        .with_context(|| format!("{d}/sweep.toml: cannot write"))?;
    // Last: a folder with a sweep.json has every point's case.
    let json = serde_json::to_string_pretty(manifest)?;
    flapwing::output::write_atomic(&dir.join("sweep.json"), json.as_bytes())
        .with_context(|| format!("{d}/sweep.json: cannot write"))?;
    Ok(())
}

/// The copy of an optimization sweep's `--warm-start` in its folder (the points name it).
const WARM_START: &str = "warm-start.toml";

/// The values of `flag` in `args` (`--flag v` and `--flag=v`), with the place of each.
fn values_of(args: &[String], flag: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (k, a) in args.iter().enumerate() {
        if a == flag {
            if let Some(v) = args.get(k + 1) {
                out.push((k + 1, v.clone()));
            }
        } else if let Some(v) = a.strip_prefix(&format!("{flag}=")) {
            out.push((k, v.to_string()));
        }
    }
    out
}

/// The command's further arguments as every point gives them (checked by the command's
/// own parser, with `--allow-large` added where given), and the text of a
/// `--warm-start` file (read relative to the sweep file, as `base` is; the points name
/// its copy in the sweep folder `abs`).
fn command_args(
    spec: &Spec,
    spec_path: &Path,
    abs: &Path,
    allow_large: bool,
) -> Result<(Vec<String>, Option<Vec<u8>>)> {
    let file = spec_path.display();
    let mut extra = spec.args.clone();
    if let Some(h) = extra.iter().find(|a| ["-h", "--help", "-V", "--version"].contains(&a.as_str())) {
        bail!(
            "{file}: args: `{h}` prints help, not a run; `flapwing {} --help` lists the arguments",
            spec.command.name()
        );
    }
    if allow_large {
        extra.push("--allow-large".into());
    }
    let mut warm = None;
    if let Some((k, given)) = values_of(&extra, "--warm-start").pop() {
        let at = spec_path.parent().unwrap_or(Path::new("")).join(&given);
        flapwing::case::Case::load(&at, &[]).map_err(|e| anyhow!("{file}: args: --warm-start {given}: {e}"))?;
        warm = Some(std::fs::read(&at).with_context(|| format!("{}: cannot read", at.display()))?);
        let copy = abs.join(WARM_START).display().to_string();
        extra[k] = if extra[k].starts_with("--warm-start=") { format!("--warm-start={copy}") } else { copy };
    }
    if let Some((_, m)) = values_of(&extra, "--method").pop()
        && !["direct", "adjoint", "dual", "fd"].contains(&m.as_str())
    {
        bail!("{file}: args: --method {m}: not one of direct, adjoint, dual, fd");
    }
    // The command's own parser, as a point will run it.
    let mut argv: Vec<String> =
        vec!["flapwing".into(), spec.command.name().into(), "case.toml".into(), "--out".into(), "result".into()];
    argv.extend(extra.iter().cloned());
    match <crate::Cli as clap::Parser>::try_parse_from(&argv) {
        Err(e) => bail!("{file}: args: {}", super::one_line(&e)),
        Ok(cli) => {
            if let Some(Err(said)) = cli.command.as_ref().map(crate::Command::check_together) {
                bail!("{file}: args: {said}");
            }
        }
    }
    Ok((extra, warm))
}

/// The arguments that change a point's results (`--allow-large` only lets it run).
fn same_args(a: &[String], b: &[String]) -> bool {
    let keep = |v: &[String]| v.iter().filter(|x| *x != "--allow-large").cloned().collect::<Vec<_>>();
    keep(a) == keep(b)
}

/// A case file without its comment lines (which name the files as they were given).
fn body(text: &str) -> String {
    text.lines().filter(|l| !l.trim_start().starts_with('#')).collect::<Vec<_>>().join("\n")
}

/// How long an interrupted sweep waits for its running points to end as their commands
/// do (an optimization finishing its evaluation to keep its best design) before it
/// kills them.
const POINT_GRACE: Duration = Duration::from_secs(30);

/// Run `pending` here, `jobs` at a time, each a child process `flapwing sweep point`
/// with its output in its `log.txt`. An interrupt is passed on to the running points,
/// which end as their commands do on Ctrl-C (an optimization writes its best design so
/// far, marked interrupted; any other run writes nothing); those still running after
/// [`POINT_GRACE`] are killed. They are pending again; the finished ones stay.
fn local(dir: &Path, pending: &[usize], jobs: usize, command: SweepCommand) -> Result<()> {
    if pending.is_empty() {
        return Ok(());
    }
    let exe = std::env::current_exe().context("cannot find this program's path to run the points")?;
    let jobs = jobs.min(pending.len());
    // The user's own RAYON_NUM_THREADS stands; else the cores are shared out.
    let threads = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .filter(|t| t.parse::<usize>().is_ok_and(|t| t > 0))
        .unwrap_or_else(|| (cores() / jobs).max(1).to_string());
    interrupt::polled();
    let bar = flapwing::output::progress(pending.len() as u64, &format!("{} points", dir.display()));
    let mut running: Vec<(usize, Child, Instant)> = Vec::new();
    let mut next = 0;
    let mut finished = 0;
    let mut completed = 0;
    while next < pending.len() || !running.is_empty() {
        if interrupt::interrupted() {
            for (_, c, _) in &running {
                interrupt::forward(c.id());
            }
            let deadline = Instant::now() + POINT_GRACE;
            while running.iter_mut().any(|(_, c, _)| matches!(c.try_wait(), Ok(None))) && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(20));
            }
            for (_, c, _) in &mut running {
                if matches!(c.try_wait(), Ok(None)) {
                    let _ = c.kill();
                }
                let _ = c.wait();
            }
            bar.finish_and_clear();
            return Err(Interrupted(format!(
                ": {completed} of the {} points to run completed; the same sweep again on {} runs the rest",
                pending.len(),
                dir.display()
            ))
            .into());
        }
        while running.len() < jobs && next < pending.len() {
            let i = pending[next];
            next += 1;
            let pdir = results::point_dir(dir, i);
            let log = std::fs::File::create(pdir.join("log.txt"))
                .with_context(|| format!("{}: cannot write", pdir.join("log.txt").display()))?;
            let child = std::process::Command::new(&exe)
                .args(["sweep", "point"])
                .arg(dir)
                .arg(i.to_string())
                .env("RAYON_NUM_THREADS", &threads)
                .env(PARENT_WATCH, std::process::id().to_string())
                .stdin(Stdio::null())
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .with_context(|| format!("cannot start {}", exe.display()))?;
            running.push((i, child, Instant::now()));
        }
        std::thread::sleep(Duration::from_millis(20));
        let mut k = 0;
        while k < running.len() {
            match running[k].1.try_wait() {
                Ok(Some(status)) => {
                    let (i, _, started) = running.swap_remove(k);
                    finished += 1;
                    bar.inc(1);
                    let s = started.elapsed().as_secs_f64();
                    let state = results::state(&results::point_dir(dir, i), command);
                    let line = match &state {
                        State::Done => {
                            completed += 1;
                            format!("point {} done ({s:.1} s)", folder(i))
                        }
                        State::Failed(e) => format!("point {} failed: {e}", folder(i)),
                        _ if status.code() == Some(interrupt::EXIT_CODE) => format!("point {} interrupted", folder(i)),
                        _ => format!("point {} ended without a result ({status}); see its log.txt", folder(i)),
                    };
                    if bar.is_hidden() {
                        tell!("[{finished}/{}] {line}", pending.len());
                    } else if !matches!(state, State::Done) {
                        bar.println(line);
                    }
                }
                Ok(None) => k += 1,
                Err(e) => bail!("point {}: cannot wait for it: {e}", folder(running[k].0)),
            }
        }
    }
    bar.finish_and_clear();
    Ok(())
}

/// Set (to the sweep's process id) for the points a local sweep runs: a point whose
/// sweep has gone (killed with `kill -9`, so it could not stop its points) stops too,
/// within a fifth of a second.
const PARENT_WATCH: &str = "FLAPWING_SWEEP_PARENT_WATCH";

/// End this process (as an interrupt does, its private folders removed) when its parent
/// is no longer the sweep `sweep` (the sweep may have been killed before this process
/// got here).
fn watch_parent(sweep: u32) {
    #[cfg(unix)]
    {
        std::thread::spawn(move || {
            loop {
                if std::os::unix::process::parent_id() != sweep {
                    let _no_commit = flapwing::output::run_dir::abandon_all();
                    tell!("error: the sweep that ran this point has ended; nothing of the point was written");
                    std::process::exit(interrupt::EXIT_CODE);
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        });
    }
    #[cfg(not(unix))]
    let _ = sweep;
}

/// `flapwing sweep point DIR N`: run point N's case into its `result` folder, unless
/// it is complete; a failure is recorded in `failed.json` (and the exit is 1).
fn point(dir: &Path, index: Option<usize>) -> Result<()> {
    let index = match index {
        Some(i) => i,
        None => match std::env::var("SLURM_ARRAY_TASK_ID") {
            Ok(s) => s.trim().parse().map_err(|_| anyhow!("SLURM_ARRAY_TASK_ID `{s}`: not a point number"))?,
            Err(_) => bail!("no point number: give INDEX, or run as a task of a Slurm array (SLURM_ARRAY_TASK_ID)"),
        },
    };
    if let Some(sweep) = std::env::var(PARENT_WATCH).ok().and_then(|p| p.parse().ok()) {
        watch_parent(sweep);
    }
    let m = Manifest::read(dir).map_err(|e| anyhow!(e))?;
    let command = m.command().context("unknown command")?;
    if !m.points.iter().any(|p| p.point == index) {
        bail!("{}: the sweep has no point {index} (it has 1 to {})", dir.display(), m.points.len());
    }
    let pdir = results::point_dir(dir, index);
    let state = results::state(&pdir, command);
    if state == State::Done {
        say!("point {}: complete already ({})", folder(index), pdir.join("result").display())?;
        return Ok(());
    }
    let result = pdir.join("result");
    let mut argv: Vec<String> = vec![
        "flapwing".into(),
        m.command.clone(),
        pdir.join("case.toml").display().to_string(),
        "--out".into(),
        result.display().to_string(),
    ];
    argv.extend(m.args.iter().cloned());
    if matches!(state, State::Interrupted | State::Damaged(_)) {
        // An interrupted optimization's best design so far, or a damaged result, is
        // replaced by a whole run.
        argv.push("--force".into());
    }
    let cli = <crate::Cli as clap::Parser>::try_parse_from(&argv).map_err(|e| anyhow!("{}", super::one_line(&e)))?;
    let failed = pdir.join("failed.json");
    let fault = format!("point{index}");
    let ran = if super::test_fault(&fault) {
        Err(anyhow!("{}: failed on purpose (FLAPWING_TEST_FAULT={fault})", pdir.join("case.toml").display()))
    } else {
        crate::dispatch(cli.command)
    };
    match ran {
        Ok(()) => {
            let _ = std::fs::remove_file(&failed);
            Ok(())
        }
        Err(e) if e.downcast_ref::<Interrupted>().is_some() || interrupt::interrupted() => Err(e),
        Err(e) => {
            // A duplicate task finished it first: its result stands, this one's goes.
            if let Some(RunDirError::Raced { kept, .. }) = e.downcast_ref::<RunDirError>()
                && results::state(&pdir, command) == State::Done
            {
                let _ = std::fs::remove_dir_all(kept);
                say!("point {}: another task completed it first; its result is kept", folder(index))?;
                return Ok(());
            }
            let json = serde_json::json!({ "status": "failed", "error": format!("{e:#}") });
            let text = serde_json::to_string_pretty(&json)?;
            if let Err(w) = flapwing::output::write_atomic(&failed, text.as_bytes()) {
                tell!("warning: {}: cannot write: {w}", failed.display());
            }
            Err(e)
        }
    }
}

/// What [`collect`] found.
struct Collected {
    rows: usize,
    done: usize,
    failed: Vec<(usize, String)>,
    /// Points that have not run to their end: interrupted (as the tables say) and
    /// never started.
    interrupted: usize,
    pending: usize,
    figures: Vec<String>,
}

impl Collected {
    /// Print the summary line; an error naming the failed points, if any.
    fn report(&self, dir: &Path) -> Result<()> {
        say!(
            "{}: {} points: {} done, {} failed, {}{} pending{} -> {}",
            dir.display(),
            self.rows,
            self.done,
            self.failed.len(),
            if self.interrupted > 0 { format!("{} interrupted, ", self.interrupted) } else { String::new() },
            self.pending,
            if self.figures.is_empty() { String::new() } else { format!(", figures {}", self.figures.join(", ")) },
            dir.join("results.csv").display()
        )?;
        if let Some((i, e)) = self.failed.first() {
            let more =
                if self.failed.len() > 1 { format!(" (and {} more)", self.failed.len() - 1) } else { String::new() };
            bail!(
                "{}: {} of {} points failed; point {}: {e}{more}; the rest are in {}",
                dir.display(),
                self.failed.len(),
                self.rows,
                folder(*i),
                dir.join("results.md").display()
            );
        }
        Ok(())
    }
}

/// Read every point of the sweep in `dir`; write `results.csv`, the maps and
/// `results.md`.
fn collect(dir: &Path) -> Result<Collected> {
    let (m, rows) = results::read(dir).map_err(|e| anyhow!(e))?;
    let csv = results::csv(&m, &rows)?;
    let d = dir.display();
    flapwing::output::write_atomic(&dir.join("results.csv"), &csv)
        .with_context(|| format!("{d}/results.csv: cannot write"))?;
    let (figures, notes) = match flapwing::sweep::maps::draw(&m, &rows, dir) {
        Ok(drawn) => drawn,
        Err(e) => (Vec::new(), vec![format!("The maps could not be drawn: {e:#}")]),
    };
    let md = results::markdown(&m, &rows, &figures, &notes);
    flapwing::output::write_atomic(&dir.join("results.md"), md.as_bytes())
        .with_context(|| format!("{d}/results.md: cannot write"))?;
    let (done, _, interrupted, pending) = results::counts(&rows);
    let failed = rows
        .iter()
        .filter_map(|r| match &r.state {
            State::Failed(e) | State::Damaged(e) => Some((r.point, e.clone())),
            _ => None,
        })
        .collect();
    Ok(Collected { rows: rows.len(), done, failed, interrupted, pending, figures })
}

/// Quote `s` for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `1-3,5,7-9`: Slurm's array list of `indices` (sorted).
fn ranges(indices: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut k = 0;
    while k < indices.len() {
        let start = indices[k];
        while k + 1 < indices.len() && indices[k + 1] == indices[k] + 1 {
            k += 1;
        }
        out.push(if indices[k] == start { start.to_string() } else { format!("{start}-{}", indices[k]) });
        k += 1;
    }
    out.join(",")
}

/// Write `DIR/sweep.sbatch` for the `pending` points and submit it (or with
/// `--dry-run` print the command); with `--wait`, block until the array ends and
/// collect.
fn slurm(dir: &Path, pending: &[usize], args: &Args) -> Result<()> {
    let d = dir.display();
    if pending.is_empty() {
        tell!("{d}: every point is complete; nothing to submit");
        return collect(dir)?.report(dir);
    }
    let abs = std::fs::canonicalize(dir).with_context(|| format!("{d}: cannot resolve"))?;
    let exe = std::env::current_exe().context("cannot find this program's path for the tasks")?;
    let mut script = String::from(
        "#!/bin/sh\n# Written by flapwing sweep --slurm: one task a point, each running this same\n# binary on its point's case (flapwing sweep point DIR N). Resubmitting runs only\n# the points not yet complete.\n",
    );
    script.push_str("#SBATCH --job-name=flapwing-sweep\n");
    let limit = args.array_limit.map_or_else(String::new, |k| format!("%{k}"));
    script.push_str(&format!("#SBATCH --array={}{limit}\n", ranges(pending)));
    script.push_str(&format!("#SBATCH --output={}/points/%4a/log.txt\n", abs.display()));
    script.push_str(&format!("#SBATCH --cpus-per-task={}\n", args.cpus_per_task));
    for (flag, v) in [("partition", &args.partition), ("time", &args.time), ("mem", &args.mem)] {
        if let Some(v) = v {
            if v.is_empty() || v.chars().any(|c| c.is_whitespace() || c.is_control()) {
                bail!("--{flag} {v:?}: must be one word");
            }
            script.push_str(&format!("#SBATCH --{flag}={v}\n"));
        }
    }
    script.push_str(&format!(
        "export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{}}}\"\nexec {} sweep point {} \"$SLURM_ARRAY_TASK_ID\"\n",
        args.cpus_per_task,
        quote(&exe.to_string_lossy()),
        quote(&abs.to_string_lossy())
    ));
    let file = abs.join("sweep.sbatch");
    flapwing::output::write_atomic(&file, script.as_bytes())
        .with_context(|| format!("{}: cannot write", file.display()))?;
    let mut command = vec!["sbatch".to_string(), "--parsable".into()];
    if args.wait {
        command.push("--wait".into());
    }
    command.push(file.display().to_string());
    if args.dry_run {
        say!("{}", command.join(" "))?;
        tell!("{}: written; not submitted (--dry-run); {} tasks", file.display(), pending.len());
        return Ok(());
    }
    interrupt::polled();
    let mut child = std::process::Command::new(&command[0])
        .args(&command[1..])
        .current_dir(&abs)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                anyhow!(
                    "sbatch: not found; --slurm needs Slurm's sbatch on PATH (--dry-run writes {} without it)",
                    file.display()
                )
            } else {
                anyhow!("sbatch: cannot start: {e}")
            }
        })?;
    // sbatch --parsable prints the job id at submission (then, with --wait, waits).
    let mut out = child.stdout.take().context("sbatch's output")?;
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        let mut line = String::new();
        let _ = std::io::BufReader::new(&mut out).read_line(&mut line);
        let _ = send.send(line.trim().split(';').next().unwrap_or("").to_string());
        let _ = std::io::copy(&mut out, &mut std::io::sink());
    });
    let mut id = String::new();
    let mut err = child.stderr.take().context("sbatch's errors")?;
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut s);
        s
    });
    let status = loop {
        if interrupt::interrupted() {
            let _ = child.kill();
            let _ = child.wait();
            return Err(Interrupted(format!(
                ": the job array goes on in Slurm (scancel stops it); flapwing sweep collect {d} gathers what has ended"
            ))
            .into());
        }
        if let Ok(line) = receive.try_recv()
            && !line.is_empty()
        {
            id = line;
            tell!("submitted Slurm job {id}: {} tasks ({})", pending.len(), file.display());
            if args.wait {
                tell!("waiting for it to end (Ctrl-C stops waiting, not the job)");
            }
        }
        if let Some(s) = child.try_wait()? {
            break s;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    if id.is_empty() {
        id = receive.recv_timeout(Duration::from_secs(5)).unwrap_or_default();
        if !id.is_empty() {
            tell!("submitted Slurm job {id}: {} tasks ({})", pending.len(), file.display());
        }
    }
    let errors = err.join().unwrap_or_default();
    if id.is_empty() {
        bail!("sbatch {}: not submitted: {}", file.display(), tell_lines(&errors, status));
    }
    if !args.wait {
        say!("{id}")?;
        tell!("squeue -j {id} shows them; flapwing sweep collect {d} gathers what has ended");
        return Ok(());
    }
    let c = collect(dir)?;
    c.report(dir)?;
    if c.pending + c.interrupted > 0 || !status.success() {
        let said = if errors.trim().is_empty() { String::new() } else { format!(" ({})", tell_lines(&errors, status)) };
        bail!(
            "Slurm job {id} ended ({status}){said} with {} of {} points not complete (cancelled, timed out or killed: \
             their log.txt says which); the same sweep again submits them",
            c.pending + c.interrupted,
            c.rows
        );
    }
    Ok(())
}
