//! A results folder as a transaction: a run writes into a private folder beside its
//! target and moves it into place with one rename, so the target holds one whole run
//! or nothing, whatever happens to the process.
//!
//! - [`RunDir::at`] (an `--out` folder) refuses a folder that already holds files
//!   unless `force`; with `force`, [`RunDir::commit`] moves the old folder aside, the
//!   new one in, then deletes what the old run wrote (its [`FILES`] list) and keeps
//!   anything else the user had put there.
//! - [`RunDir::fresh`] claims `runs/<case>-NNN` by creating it (the next number on a
//!   clash), so parallel runs never share one.
//! - The private folder is created before any work, which proves the target's parent
//!   writable; a run that fails or is dropped removes it; [`abandon_all`] removes every
//!   live one (the interrupt handler's last act).

use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The list of what a run wrote, one name a line, in every folder it commits.
pub const FILES: &str = ".flapwing-files";

/// Private folders of runs not yet committed (removed on an interrupt), and the lock
/// that makes a commit and an interrupt exclude each other.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Names claimed by runs not yet committed (`base/<name>-NNN`, empty until the commit),
/// removed on an interrupt as their private folders are.
static CLAIMED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Folders above runs not yet committed that those runs created (`runs/` on a first
/// run), removed on an interrupt while empty.
static MADE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Unique suffixes within this process (the process id makes them unique across).
static NEXT: AtomicU64 = AtomicU64::new(0);

/// Why a results folder cannot be prepared or committed.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The target holds files of another run (or the user's) and `force` was not given.
    #[error("{}: already holds files ({}); choose another --out or pass --force to replace it", .path.display(), .files)]
    Occupied {
        /// The target.
        path: PathBuf,
        /// A few of its entries.
        files: String,
    },
    /// The target exists and is not a folder, or names none of its own (`.`, `..`, `/`).
    #[error("{}: is not a folder of its own (a file, `.`, `..` or a root); give a folder's name", .0.display())]
    NotAFolder(PathBuf),
    /// The target is a symbolic link (a run replaces its target by renaming, which would
    /// replace the link, not the folder it points to).
    #[error("{}: is a symbolic link; give the folder it points to", .0.display())]
    Link(PathBuf),
    /// Another run filled the target while this one ran; this run's results are kept
    /// elsewhere.
    #[error("{}: another run wrote it while this one ran; this run's results are in {}", .target.display(), .kept.display())]
    Raced {
        /// The target.
        target: PathBuf,
        /// Where this run's folder is.
        kept: PathBuf,
    },
    /// A file-system operation failed.
    #[error("{}: cannot {what}: {reason}", .path.display())]
    Io {
        /// What was being done ("create", "write", "move into place").
        what: &'static str,
        /// The path it was done to.
        path: PathBuf,
        /// The operating system's reason.
        reason: std::io::Error,
    },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> RunDirError + 'a {
    move |reason| RunDirError::Io { what, path: path.to_path_buf(), reason }
}

/// A results folder being written: files go into [`RunDir::path`], a private folder
/// beside [`RunDir::target`], until [`RunDir::commit`] moves it into place. Dropped
/// without a commit, it removes what it wrote.
#[derive(Debug)]
pub struct RunDir {
    target: PathBuf,
    tmp: PathBuf,
    force: bool,
    /// `target` is an empty folder this run created to claim the name.
    claimed: bool,
    /// The folder above `target`, where this run created it (`runs/` on a first
    /// run): removed again, if still empty, when the run ends without a commit.
    made_parent: Option<PathBuf>,
    committed: bool,
}

impl RunDir {
    /// `out` when given (see [`RunDir::at`]), else a fresh `runs/<case stem><suffix>-NNN`.
    pub fn new(out: Option<&Path>, case: &Path, suffix: &str, force: bool) -> Result<Self, RunDirError> {
        match out {
            Some(out) => Self::at(out, force),
            None => Self::fresh(Path::new("runs"), case, suffix),
        }
    }

    /// A run into `target`: refused if `target` holds any file and `force` is false.
    pub fn at(target: &Path, force: bool) -> Result<Self, RunDirError> {
        if target.file_name().is_none() {
            return Err(RunDirError::NotAFolder(target.into()));
        }
        if std::fs::symlink_metadata(target).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(RunDirError::Link(target.into()));
        }
        recover(target);
        match std::fs::read_dir(target) {
            Ok(entries) if !force => {
                let names: Vec<String> =
                    entries.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect();
                if !names.is_empty() {
                    let mut files: Vec<&str> = names.iter().map(String::as_str).take(3).collect();
                    files.sort_unstable();
                    let more = if names.len() > 3 { format!(", … {} in all", names.len()) } else { String::new() };
                    return Err(RunDirError::Occupied {
                        path: target.into(),
                        files: format!("{}{more}", files.join(", ")),
                    });
                }
            }
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(_) if target.exists() && !target.is_dir() => return Err(RunDirError::NotAFolder(target.into())),
            Err(e) => return Err(io("read", target)(e)),
        }
        let parent = parent_of(target);
        let made_parent = (!parent.exists()).then_some(parent);
        let tmp = private_beside(target)?;
        note_made(&made_parent);
        Ok(Self { target: target.into(), tmp, force, claimed: false, made_parent, committed: false })
    }

    /// A run into the first `base/<case stem><suffix>-NNN` (NNN from 001) that this
    /// call creates: the name is claimed at once, so parallel runs get different ones.
    pub fn fresh(base: &Path, case: &Path, suffix: &str) -> Result<Self, RunDirError> {
        // `wing.toml` names `wing-NNN`; a case file without `.toml` keeps its whole
        // name (`paper-k0.75`, not `paper-k0`).
        let name = if case.extension().is_some_and(|e| e == "toml") { case.file_stem() } else { case.file_name() };
        let stem = name.map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        let made_parent = (!base.exists()).then(|| base.to_path_buf());
        let target = claim(base, &format!("{stem}{suffix}"))?;
        match private_beside(&target) {
            Ok(tmp) => {
                CLAIMED.lock().unwrap_or_else(|e| e.into_inner()).push(target.clone());
                note_made(&made_parent);
                Ok(Self { target, tmp, force: false, claimed: true, made_parent, committed: false })
            }
            Err(e) => {
                let _ = std::fs::remove_dir(&target);
                if let Some(p) = &made_parent {
                    let _ = std::fs::remove_dir(p);
                }
                Err(e)
            }
        }
    }

    /// Where the run's files are written until the commit.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Where the run's folder will be.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Write `name` (a file name, no folder) into the run's folder.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), RunDirError> {
        let path = self.tmp.join(name);
        std::fs::write(&path, bytes).map_err(|e| RunDirError::Io {
            what: "write",
            path: self.target.join(name),
            reason: e,
        })
    }

    /// Move the run's folder into place: one rename, or with `force` over an existing
    /// folder, a rename aside, a rename in, and the old run's files deleted (others
    /// moved into the new folder). Returns the target.
    pub fn commit(mut self) -> Result<PathBuf, RunDirError> {
        let mut names = Vec::new();
        walk(&self.tmp, Path::new(""), &mut |rel, _| names.push(rel.to_string_lossy().into_owned()));
        names.sort();
        names.push(FILES.into());
        std::fs::write(self.tmp.join(FILES), names.join("\n") + "\n").map_err(io("write", &self.target))?;
        let live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
        let result = if self.force { self.swap_in() } else { self.move_in() };
        self.committed = result.is_ok() || matches!(result, Err(RunDirError::Raced { .. }));
        drop(live);
        unregister(&self.tmp);
        unclaim(&self.target);
        result.map(|()| self.target.clone())
    }

    /// No `force`: one rename, over nothing or over an empty folder (the claimed name).
    fn move_in(&self) -> Result<(), RunDirError> {
        match std::fs::rename(&self.tmp, &self.target) {
            Ok(()) => Ok(()),
            Err(e)
                if self.target.is_dir()
                    && matches!(e.kind(), ErrorKind::DirectoryNotEmpty | ErrorKind::AlreadyExists) =>
            {
                // Someone filled it meanwhile: keep this run beside it, never over it.
                let name = self.target.file_name().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
                let kept = claim(&parent_of(&self.target), &name)?;
                std::fs::rename(&self.tmp, &kept).map_err(io("move into place", &kept))?;
                Err(RunDirError::Raced { target: self.target.clone(), kept })
            }
            Err(e) => Err(io("move into place", &self.target)(e)),
        }
    }

    /// `force`: the old folder aside, the new one in (at every instant the target is one
    /// whole run or absent), then the old run's files deleted.
    fn swap_in(&self) -> Result<(), RunDirError> {
        let mut asides = Vec::new();
        for _ in 0..100 {
            let aside = unique_beside(&self.target, "old");
            match std::fs::rename(&self.target, &aside) {
                Ok(()) => asides.push(aside),
                Err(e) if e.kind() == ErrorKind::NotFound => {}
                Err(e) => return Err(io("move aside", &self.target)(e)),
            }
            if let Some(ms) = std::env::var("FLAPWING_TEST_PAUSE_BETWEEN_RENAMES_MS").ok().and_then(|s| s.parse().ok())
            {
                std::thread::sleep(std::time::Duration::from_millis(ms));
            }
            match std::fs::rename(&self.tmp, &self.target) {
                Ok(()) => break,
                // Another forced run moved in between the two renames: move it aside too.
                Err(e)
                    if self.target.exists()
                        && matches!(e.kind(), ErrorKind::DirectoryNotEmpty | ErrorKind::AlreadyExists) => {}
                Err(e) => {
                    // The new run cannot go in: the old one goes back, as it was.
                    if let Some(last) = asides.last()
                        && !self.target.exists()
                    {
                        let _ = std::fs::rename(last, &self.target);
                    }
                    return Err(io("move into place", &self.target)(e));
                }
            }
        }
        for aside in asides {
            retire(&aside, &self.target);
        }
        Ok(())
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
            if self.claimed {
                let _ = std::fs::remove_dir(&self.target);
                unclaim(&self.target);
            }
            unregister(&self.tmp);
            // Only if empty: another run may have written into it since.
            if let Some(p) = &self.made_parent {
                let _ = std::fs::remove_dir(p);
            }
        }
        forget_made(&self.made_parent);
    }
}

/// Every file under `dir` (not folders), by its path relative to `dir` (`rel` is where
/// `dir` is in the walk), with its full path.
fn walk(dir: &Path, rel: &Path, each: &mut dyn FnMut(&Path, &Path)) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.filter_map(|e| e.ok()) {
        let (path, rel) = (e.path(), rel.join(e.file_name()));
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            walk(&path, &rel, each);
        } else {
            each(&rel, &path);
        }
    }
}

/// Delete what the old run in `aside` wrote (the files its [`FILES`] list names, the
/// list last), move every other file into `new` at the same place (a file of the same
/// name as the new run's as `NAME.before-force`, `NAME.before-force-2`, …), and
/// remove `aside` with its emptied folders. Nothing of the user's is deleted.
fn retire(aside: &Path, new: &Path) {
    let listed: Vec<String> =
        std::fs::read_to_string(aside.join(FILES)).map(|t| t.lines().map(str::to_string).collect()).unwrap_or_default();
    walk(aside, Path::new(""), &mut |rel, path| {
        let name = rel.to_string_lossy();
        if name == FILES {
            return;
        }
        if listed.iter().any(|l| *l == name) {
            let _ = std::fs::remove_file(path);
            return;
        }
        let mut theirs = new.join(rel);
        for k in 1.. {
            if !theirs.exists() {
                break;
            }
            let suffix = if k == 1 { "before-force".to_string() } else { format!("before-force-{k}") };
            theirs = new.join(format!("{name}.{suffix}"));
        }
        if let Some(parent) = theirs.parent() {
            let _ = std::fs::create_dir_all(parent);
        }
        let _ = std::fs::rename(path, &theirs);
    });
    let _ = std::fs::remove_file(aside.join(FILES));
    remove_empty(aside);
}

/// Remove `dir` and the folders under it that hold no file.
fn remove_empty(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.filter_map(|e| e.ok()) {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                remove_empty(&e.path());
            }
        }
    }
    let _ = std::fs::remove_dir(dir);
}

/// Clean up after runs into `target` that were killed (their process is gone): remove
/// their private folders, and put back an old run that a killed `--force` had moved
/// aside (or, where the new run did arrive, retire the old one as the commit would
/// have). Only where a process's liveness can be told (Linux, `/proc`).
fn recover(target: &Path) {
    let Some(name) = target.file_name().map(|s| s.to_string_lossy().into_owned()) else { return };
    let Ok(entries) = std::fs::read_dir(parent_of(target)) else { return };
    for e in entries.filter_map(|e| e.ok()) {
        let entry = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = entry.strip_prefix(&format!(".{name}.")) else { continue };
        let Some((what, tail)) = rest.split_once('-') else { continue };
        if !left_by_ended_run(tail) {
            continue;
        }
        match what {
            "tmp" => {
                let _ = std::fs::remove_dir_all(e.path());
            }
            "old" if !target.exists() => {
                let _ = std::fs::rename(e.path(), target);
            }
            "old" => retire(&e.path(), target),
            _ => {}
        }
    }
}

/// Whether `PID-N` (the tail of a name [`unique_beside`] made) names a process that
/// has ended.
fn left_by_ended_run(tail: &str) -> bool {
    let mut parts = tail.split('-');
    let pid = parts.next().and_then(|p| p.parse::<u32>().ok());
    // A name with another machine's tag (a sweep folder shared by a cluster's nodes)
    // is of a process this machine cannot see: left alone.
    let here = match parts.nth(1) {
        Some(tag) => Some(tag) == host_tag().as_deref(),
        None => true,
    };
    here && pid.is_some_and(gone)
}

/// A tag of this machine's host name (`h` and 8 hex digits of its FNV-1a hash), in the
/// private folders' names, so that a folder on a file system shared by several machines
/// is cleaned up only by the machine whose process made it. `None` where the name
/// cannot be read (then names carry no tag).
fn host_tag() -> Option<String> {
    static TAG: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    TAG.get_or_init(|| {
        let name = std::fs::read_to_string("/proc/sys/kernel/hostname").ok()?;
        let hash = name.trim().bytes().fold(0x811c_9dc5_u32, |h, b| (h ^ u32::from(b)).wrapping_mul(0x0100_0193));
        Some(format!("h{hash:08x}"))
    })
    .clone()
}

/// Whether process `pid` has ended (false where that cannot be told): no such process,
/// or a zombie (ended, not yet reaped: a killed run's process whose parent was killed
/// with it).
fn gone(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return false;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name, which is in parentheses.
        Ok(stat) => {
            stat.rsplit_once(')').is_some_and(|(_, rest)| matches!(rest.trim_start().chars().next(), Some('Z' | 'X')))
        }
        Err(_) => !Path::new(&format!("/proc/{pid}")).exists(),
    }
}

/// Create the first `base/<name>-NNN` (NNN from 001) that does not exist yet, after
/// removing what killed runs left in `base` (their private folders and the empty
/// folders they had claimed).
fn claim(base: &Path, name: &str) -> Result<PathBuf, RunDirError> {
    std::fs::create_dir_all(base).map_err(io("create", base))?;
    if let Ok(entries) = std::fs::read_dir(base) {
        for e in entries.filter_map(|e| e.ok()) {
            let entry = e.file_name().to_string_lossy().into_owned();
            let stale = entry
                .strip_prefix('.')
                .and_then(|r| r.rsplit_once(".tmp-"))
                .filter(|(_, tail)| left_by_ended_run(tail))
                .map(|(claimed, _)| claimed.to_string());
            if let Some(claimed) = stale {
                let _ = std::fs::remove_dir_all(e.path());
                let _ = std::fs::remove_dir(base.join(claimed));
            }
        }
    }
    for n in 1..=1_000_000 {
        let target = base.join(format!("{name}-{n:03}"));
        match std::fs::create_dir(&target) {
            Ok(()) => return Ok(target),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io("create", &target)(e)),
        }
    }
    Err(io("create", base)(std::io::Error::other("a million folders of this name; clean some up")))
}

/// A new private folder beside `target` (created, so its parent is writable), registered
/// as live.
fn private_beside(target: &Path) -> Result<PathBuf, RunDirError> {
    let parent = parent_of(target);
    std::fs::create_dir_all(&parent).map_err(io("create", &parent))?;
    loop {
        let tmp = unique_beside(target, "tmp");
        match std::fs::create_dir(&tmp) {
            Ok(()) => {
                LIVE.lock().unwrap_or_else(|e| e.into_inner()).push(tmp.clone());
                return Ok(tmp);
            }
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io("write beside", target)(e)),
        }
    }
}

/// `target`'s folder (`.` for a bare name).
fn parent_of(target: &Path) -> PathBuf {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `.<name>.<what>-<pid>-<n>` beside `target`: hidden, and unique to this process.
fn unique_beside(target: &Path, what: &str) -> PathBuf {
    let name = target.file_name().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let tag = host_tag().map_or_else(String::new, |t| format!("-{t}"));
    parent_of(target).join(format!(".{name}.{what}-{}-{n}{tag}", std::process::id()))
}

fn unregister(tmp: &Path) {
    LIVE.lock().unwrap_or_else(|e| e.into_inner()).retain(|p| p != tmp);
}

fn unclaim(target: &Path) {
    CLAIMED.lock().unwrap_or_else(|e| e.into_inner()).retain(|p| p != target);
}

/// Remove every run's private folder not yet committed and the names claimed for them
/// (while empty), then hold the lock forever so that no commit can start: the interrupt
/// handler calls this, then exits.
pub fn abandon_all() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    let mut live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    for tmp in live.drain(..) {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    // Only while empty: a claimed name holds a run once its commit has renamed it in.
    for claimed in CLAIMED.lock().unwrap_or_else(|e| e.into_inner()).drain(..) {
        let _ = std::fs::remove_dir(&claimed);
    }
    for made in MADE.lock().unwrap_or_else(|e| e.into_inner()).drain(..) {
        let _ = std::fs::remove_dir(&made);
    }
    live
}

/// Note `made` (a folder a run created above its own) for [`abandon_all`].
fn note_made(made: &Option<PathBuf>) {
    if let Some(p) = made {
        MADE.lock().unwrap_or_else(|e| e.into_inner()).push(p.clone());
    }
}

/// Forget one note of `made` (the run committed or ended).
fn forget_made(made: &Option<PathBuf>) {
    if let Some(p) = made {
        let mut m = MADE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = m.iter().position(|x| x == p) {
            m.swap_remove(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect())
            .unwrap_or_default();
        v.sort();
        v
    }

    #[test]
    fn a_run_appears_whole_at_commit() {
        let root = tempfile::tempdir().expect("tempdir");
        let target = root.path().join("out");
        let run = RunDir::at(&target, false).expect("prepare");
        run.write("a.txt", b"a").expect("write");
        assert!(!target.exists(), "nothing at the target before the commit");
        let done = run.commit().expect("commit");
        assert_eq!(files(&done), [FILES, "a.txt"]);
        assert_eq!(files(root.path()), ["out"], "no private folder left beside it");
    }

    /// A fresh folder is named after the case file without its `.toml`, and after the
    /// whole name of a file without one.
    #[test]
    fn a_fresh_folder_keeps_a_case_names_dots() {
        let root = tempfile::tempdir().expect("tempdir");
        for (case, name) in [("wing.toml", "wing-001"), ("paper-k0.75", "paper-k0.75-001"), ("a/b.v2.toml", "b.v2-001")]
        {
            let run = RunDir::fresh(root.path(), Path::new(case), "").expect("prepare");
            assert_eq!(run.target(), root.path().join(name), "{case}");
        }
    }

    /// A run that ends without a commit removes the folder above it where it made
    /// that folder (a first run's `runs/`), and keeps one that was there.
    #[test]
    fn an_abandoned_run_removes_the_folder_it_made_above_it() {
        let root = tempfile::tempdir().expect("tempdir");
        let base = root.path().join("runs");
        drop(RunDir::fresh(&base, Path::new("c.toml"), "").expect("prepare"));
        assert!(!base.exists(), "runs/ made by the run is gone");
        drop(RunDir::at(&root.path().join("new/out"), false).expect("prepare"));
        assert!(!root.path().join("new").exists(), "new/ made by the run is gone");
        std::fs::create_dir(&base).expect("mkdir");
        drop(RunDir::fresh(&base, Path::new("c.toml"), "").expect("prepare"));
        assert!(base.is_dir() && files(&base).is_empty(), "the user's runs/ is kept");
        let run = RunDir::fresh(&root.path().join("kept"), Path::new("c.toml"), "").expect("prepare");
        run.write("a.txt", b"a").expect("write");
        run.commit().expect("commit");
        assert_eq!(files(&root.path().join("kept")), ["c-001"], "a committed run keeps its folder");
    }

    #[test]
    fn an_occupied_folder_is_refused_without_force() {
        let root = tempfile::tempdir().expect("tempdir");
        std::fs::write(root.path().join("mine.txt"), "x").expect("write");
        let e = RunDir::at(root.path(), false).expect_err("occupied");
        assert!(e.to_string().contains("mine.txt") && e.to_string().contains("--force"), "{e}");
    }

    #[test]
    fn force_replaces_the_old_run_and_keeps_the_users_files() {
        let root = tempfile::tempdir().expect("tempdir");
        let target = root.path().join("out");
        let old = RunDir::at(&target, false).expect("prepare");
        old.write("history.csv", b"old").expect("write");
        old.write("summary.json", b"old").expect("write");
        old.commit().expect("commit");
        std::fs::write(target.join("notes.txt"), "mine").expect("write");
        let new = RunDir::at(&target, true).expect("prepare");
        new.write("summary.json", b"new").expect("write");
        new.commit().expect("commit");
        assert_eq!(files(&target), [FILES, "notes.txt", "summary.json"], "the old history.csv is gone");
        assert_eq!(std::fs::read_to_string(target.join("summary.json")).expect("read"), "new");
        assert_eq!(files(root.path()), ["out"], "the old folder is removed");
    }

    #[test]
    fn force_keeps_a_users_file_of_a_run_files_name_and_inside_subfolders() {
        let root = tempfile::tempdir().expect("tempdir");
        let target = root.path().join("out");
        let old = RunDir::at(&target, false).expect("prepare");
        std::fs::create_dir(old.path().join("row2")).expect("subfolder");
        old.write("row2/summary.json", b"old").expect("write");
        old.commit().expect("commit");
        std::fs::write(target.join("history.csv"), "mine").expect("a user's file");
        std::fs::write(target.join("row2/notes.txt"), "mine too").expect("a user's file in a run's folder");
        let new = RunDir::at(&target, true).expect("prepare");
        new.write("history.csv", b"new").expect("write");
        new.commit().expect("commit");
        let read = |p: &str| std::fs::read_to_string(target.join(p)).expect(p);
        assert_eq!(read("history.csv"), "new");
        assert_eq!(read("history.csv.before-force"), "mine");
        assert_eq!(read("row2/notes.txt"), "mine too");
        assert!(!target.join("row2/summary.json").exists(), "the old run's file is gone");
        assert_eq!(files(root.path()), ["out"], "no folder aside");
    }

    #[test]
    fn links_and_nameless_targets_are_refused_before_any_work() {
        let root = tempfile::tempdir().expect("tempdir");
        std::fs::create_dir(root.path().join("real")).expect("dir");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(root.path().join("real"), root.path().join("link")).expect("link");
            let e = RunDir::at(&root.path().join("link"), true).expect_err("a link");
            assert!(e.to_string().contains("symbolic link"), "{e}");
        }
        assert!(RunDir::at(&root.path().join(".."), true).is_err());
        assert!(RunDir::at(Path::new("/"), true).is_err());
    }

    #[test]
    fn a_dropped_run_leaves_nothing() {
        let root = tempfile::tempdir().expect("tempdir");
        let run = RunDir::fresh(root.path(), Path::new("case.toml"), "").expect("prepare");
        assert_eq!(run.target(), root.path().join("case-001"));
        run.write("a.txt", b"a").expect("write");
        drop(run);
        assert!(files(root.path()).is_empty(), "{:?}", files(root.path()));
    }

    #[test]
    fn fresh_names_are_claimed_in_turn() {
        let root = tempfile::tempdir().expect("tempdir");
        let a = RunDir::fresh(root.path(), Path::new("c.toml"), "-x").expect("a");
        let b = RunDir::fresh(root.path(), Path::new("c.toml"), "-x").expect("b");
        assert_eq!(
            (a.target().file_name(), b.target().file_name()),
            (Some("c-x-001".as_ref()), Some("c-x-002".as_ref()))
        );
        b.commit().expect("commit b");
        a.commit().expect("commit a");
        assert_eq!(files(root.path()), ["c-x-001", "c-x-002"]);
    }

    /// What a killed run left: its private folder is removed, and an old run a killed
    /// `--force` had moved aside is put back.
    #[test]
    fn what_killed_runs_left_is_cleaned_up_and_an_old_run_put_back() {
        if !Path::new("/proc/self").exists() {
            return; // liveness cannot be told: nothing is cleaned
        }
        let root = tempfile::tempdir().expect("tempdir");
        // Above Linux's largest pid (2^22): never a live process.
        let dead = 4_194_399;
        let target = root.path().join("out");
        std::fs::create_dir(root.path().join(format!(".out.tmp-{dead}-0"))).expect("stale private folder");
        let aside = root.path().join(format!(".out.old-{dead}-1"));
        std::fs::create_dir(&aside).expect("aside");
        std::fs::write(aside.join("summary.json"), "old").expect("write");
        let e = RunDir::at(&target, false).expect_err("the old run is back, so the folder is occupied");
        assert!(matches!(e, RunDirError::Occupied { .. }), "{e}");
        assert_eq!(std::fs::read_to_string(target.join("summary.json")).expect("read"), "old");
        assert_eq!(files(root.path()), ["out"], "nothing stale is left beside it");
        // A fresh folder claimed by a killed run, and its private folder: both go.
        std::fs::create_dir(root.path().join("c-001")).expect("claimed");
        std::fs::create_dir(root.path().join(format!(".c-001.tmp-{dead}-2"))).expect("stale");
        let run = RunDir::fresh(root.path(), Path::new("c.toml"), "").expect("fresh");
        assert_eq!(run.target(), root.path().join("c-001"), "the number is free again");
    }

    /// A run whose process is a zombie (ended, its parent killed with it, not yet
    /// reaped) left its private folder: it is cleaned up as any ended run's.
    #[test]
    fn a_zombies_private_folder_is_cleaned_up() {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let mut child = std::process::Command::new("sh").args(["-c", "exit 0"]).spawn().expect("sh");
        let pid = child.id();
        // Not waited for: a zombie once it exits.
        let zombie = || {
            std::fs::read_to_string(format!("/proc/{pid}/stat"))
                .is_ok_and(|s| s.rsplit_once(')').is_some_and(|(_, r)| r.trim_start().starts_with('Z')))
        };
        let started = std::time::Instant::now();
        while !zombie() {
            assert!(started.elapsed() < std::time::Duration::from_secs(10), "sh did not exit");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let root = tempfile::tempdir().expect("tempdir");
        let tag = host_tag().map_or_else(String::new, |t| format!("-{t}"));
        let left = root.path().join(format!(".out.tmp-{pid}-0{tag}"));
        std::fs::create_dir(&left).expect("left");
        let _run = RunDir::at(&root.path().join("out"), false).expect("a run");
        assert!(!left.exists(), "a zombie's private folder is removed");
        let _ = child.wait();
    }

    /// A private folder made on another machine (a folder shared by a cluster's nodes)
    /// is left alone: its process cannot be seen from here. One of this machine's goes.
    #[test]
    fn another_machines_private_folder_is_left_alone() {
        let Some(here) = host_tag() else { return };
        let root = tempfile::tempdir().expect("tempdir");
        let dead = 4_194_399;
        let other = if here == "h00000000" { "h00000001" } else { "h00000000" };
        let theirs = root.path().join(format!(".out.tmp-{dead}-0-{other}"));
        let ours = root.path().join(format!(".out.tmp-{dead}-1-{here}"));
        std::fs::create_dir(&theirs).expect("theirs");
        std::fs::create_dir(&ours).expect("ours");
        let run = RunDir::at(&root.path().join("out"), false).expect("a run");
        assert!(run.path().file_name().expect("name").to_string_lossy().ends_with(&here), "names carry the tag");
        assert!(theirs.exists(), "another machine's folder is kept");
        assert!(!ours.exists(), "this machine's dead run's folder is removed");
    }

    #[test]
    fn a_folder_filled_meanwhile_keeps_both_runs() {
        let root = tempfile::tempdir().expect("tempdir");
        let target = root.path().join("out");
        let first = RunDir::at(&target, false).expect("first");
        let second = RunDir::at(&target, false).expect("second");
        first.write("a", b"1").expect("write");
        second.write("a", b"2").expect("write");
        first.commit().expect("first commit");
        let e = second.commit().expect_err("raced");
        let RunDirError::Raced { kept, .. } = &e else { panic!("{e}") };
        assert_eq!(std::fs::read_to_string(kept.join("a")).expect("read"), "2", "{e}");
        assert_eq!(std::fs::read_to_string(target.join("a")).expect("read"), "1");
    }
}
