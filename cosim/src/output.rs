//! Outputs a user can trust: a results folder is written whole or not at all, and a
//! named output file replaces only a regular file that is none of the command's inputs.
//!
//! A results folder (`fes-ilc paper`, `run`, `session`, ... `--out D`) is written into a
//! private staging folder beside it, `.D.partial-<pid>`, and swapped in when the command
//! has succeeded (one atomic exchange on Linux, two renames elsewhere): D then holds
//! exactly this command's outputs, and a failed or interrupted command leaves D as it
//! was. Writers of one D are serialised by a lock on `.D.lock` beside it (the second is
//! refused, naming the holder); under the lock, what a killed writer of D left
//! (`.D.partial-PID`, `.D.previous-PID`) is removed or put back. D is replaced only when
//! it is empty or holds exactly what its `.fes-ilc-results` file lists (names and
//! sizes), so that `--out ~/Documents` cannot wipe a folder of the user's.

use cosim_base::atomic::{forget_live, keep_live, sibling, write_file};
use cosim_base::error::{Error, io_error};
use std::path::{Path, PathBuf};

/// The file that marks a folder as a fes-ilc results folder: what wrote it and the files
/// it holds, one per line.
pub const MARKER: &str = ".fes-ilc-results";

/// The file in a real-time run's folder while it is not finished: the last point on disk.
pub const UNFINISHED: &str = "UNFINISHED";

/// Remove this process's staging folders and partial files (on an interrupt, before exit).
pub use cosim_base::atomic::remove_live_outputs;

/// For a command with no input files to protect.
pub const NO_INPUTS: &[&Path] = &[];

/// `path` made absolute and with its links resolved as far as it exists, so that two
/// spellings of one file compare equal.
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    match (absolute.parent(), absolute.file_name()) {
        (Some(parent), Some(name)) => resolved(parent).join(name),
        _ => absolute,
    }
}

/// What an output is: a file, or a folder (which must also not hold an input).
#[derive(Clone, Copy, PartialEq)]
enum Output {
    File,
    Folder,
}

/// Refuse an output that is one of `inputs` or (for a folder) holds one of them.
fn refuse_inputs<P: AsRef<Path>>(out: &Path, inputs: &[P], kind: Output) -> Result<(), Error> {
    let target = resolved(out);
    for input in inputs {
        let input = input.as_ref();
        let input_path = resolved(input);
        if input_path == target {
            return Err(Error::Input(format!(
                "--out {}: is the input {}; the output would destroy it",
                out.display(),
                input.display()
            )));
        }
        if kind == Output::Folder && input_path.starts_with(&target) {
            return Err(Error::Input(format!(
                "--out {}: holds the input {}; replacing the folder would destroy it",
                out.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

/// Check that `out` may be written as a file: a new path or a regular file, none of the
/// command's `inputs`. A device, a FIFO, a socket, a folder or a symbolic link is
/// refused: replacing it would destroy it (a rename replaces `/dev/null` itself).
pub fn check_output_file<P: AsRef<Path>>(out: &Path, inputs: &[P]) -> Result<(), Error> {
    if out.as_os_str().is_empty() {
        return Err(Error::Input("--out: give a file name".into()));
    }
    match std::fs::symlink_metadata(out) {
        Ok(m) if m.file_type().is_symlink() => {
            return Err(Error::Input(format!(
                "--out {}: is a symbolic link; give the file it points to, or a new name",
                out.display()
            )));
        }
        Ok(m) if m.is_dir() => {
            return Err(Error::Input(format!(
                "--out {}: is a folder; give a file name",
                out.display()
            )));
        }
        Ok(m) if !m.is_file() => {
            return Err(Error::Input(format!(
                "--out {}: is not a regular file (a device, a FIFO or a socket); fes-ilc writes only regular files",
                out.display()
            )));
        }
        _ => {}
    }
    refuse_inputs(out, inputs, Output::File)
}

/// `path` with each `x/..` whose `x` does not exist taken out (`newparent/../F` is `F`):
/// a missing name cannot be a link, so the result names what the system would reach,
/// and making the parent folders makes no folder that the path only passes through.
fn without_missing_detours(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    let mut made_up = 0usize;
    for c in path.components() {
        match c {
            Component::ParentDir if made_up > 0 => {
                out.pop();
                made_up -= 1;
            }
            Component::Normal(name) => {
                out.push(name);
                if made_up > 0 || !out.exists() {
                    made_up += 1;
                }
            }
            other => {
                out.push(other.as_os_str());
                made_up = 0;
            }
        }
    }
    out
}

/// The folder that holds `target` (made if missing) and `target`'s own name.
fn parent_and_name(target: &Path) -> Result<(PathBuf, String), Error> {
    let target = &without_missing_detours(target);
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| io_error(&parent, &e))?;
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::Input(format!("--out {}: give a folder name", target.display())))?;
    Ok((parent, name))
}

/// A lock on a folder that a command writes, held until dropped: `.D.lock` beside D,
/// empty (nothing is ever written into it). A second writer is refused, naming the
/// holder's process and command line as the system records them; the operating system
/// releases the lock when the holder ends, however it ends.
pub struct FolderLock {
    _file: std::fs::File,
    /// the folder holding the locked one, and the locked one's name
    parent: PathBuf,
    name: String,
}

/// Open (or make) the lock file without following a link and without writing into it:
/// a link planted as `.D.lock` (to a user's file, to a block device) is refused, as is
/// anything but a regular file.
fn open_lock(lock_path: &Path) -> Result<std::fs::File, Error> {
    let refuse = |what: &str| {
        Error::Input(format!(
            "{}: {what}; fes-ilc locks only a regular file of its own there (remove it)",
            lock_path.display()
        ))
    };
    let mut options = std::fs::OpenOptions::new();
    options.create(true).truncate(false).read(true).write(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // O_NONBLOCK: a FIFO planted there does not hang the open
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC);
    }
    #[cfg(not(unix))]
    if std::fs::symlink_metadata(lock_path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(refuse("is a symbolic link"));
    }
    let lock = match options.open(lock_path) {
        Ok(f) => f,
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(refuse("is a symbolic link"));
        }
        Err(e) => return Err(io_error(lock_path, &e)),
    };
    match lock.metadata() {
        Ok(m) if m.is_file() => Ok(lock),
        Ok(_) => Err(refuse(
            "is not a regular file (a device, a FIFO or a socket)",
        )),
        Err(e) => Err(io_error(lock_path, &e)),
    }
}

/// Who holds the lock on `lock`: its process and command line, read from the system
/// (Linux: /proc/locks and /proc/PID/cmdline), so that nothing is written into the lock.
fn holder_of(lock: &std::fs::File) -> Option<String> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::MetadataExt;
        let inode = lock.metadata().ok()?.ino();
        let locks = std::fs::read_to_string("/proc/locks").ok()?;
        let pid = locks.lines().find_map(|line| {
            let fields: Vec<&str> = line.split_whitespace().collect();
            // "1: FLOCK ADVISORY WRITE 1234 08:01:5678 0 EOF"
            let at = fields.iter().position(|f| *f == "FLOCK")?;
            let pid = fields.get(at + 3)?;
            let device_inode = fields.get(at + 4)?;
            (device_inode.rsplit(':').next()? == inode.to_string()).then(|| pid.to_string())
        })?;
        let command = std::fs::read(format!("/proc/{pid}/cmdline"))
            .ok()
            .map(|c| {
                c.split(|b| *b == 0)
                    .filter(|a| !a.is_empty())
                    .map(|a| String::from_utf8_lossy(a).into_owned())
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default();
        Some(format!("process {pid}: {command}"))
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = lock;
        None
    }
}

impl FolderLock {
    pub fn take(target: &Path) -> Result<FolderLock, Error> {
        let (parent, name) = parent_and_name(target)?;
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = open_lock(&lock_path)?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::Input(format!(
                    "--out {}: another command is writing this folder{}; wait for it, or give another folder",
                    target.display(),
                    holder_of(&lock).map_or(String::new(), |h| format!(" ({h})"))
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_error(&lock_path, &e)),
        }
        Ok(FolderLock {
            _file: lock,
            parent,
            name,
        })
    }
}

/// A results folder being written: the command writes into [`ResultsFolder::path`],
/// then [`ResultsFolder::commit`] swaps it in. Dropped without a commit, it removes what
/// was written and leaves the target as it was.
pub struct ResultsFolder {
    target: PathBuf,
    staging: PathBuf,
    command: String,
    committed: bool,
    /// a real-time run's record: kept when the folder is dropped without a commit
    keep_unfinished: bool,
    // held until the folder is committed or dropped
    _lock: FolderLock,
}

impl ResultsFolder {
    /// Begin writing the results folder `target` for `command` (its words, for the
    /// marker and for a refused second writer); `inputs` are the command's input files,
    /// which must not lie inside the folder.
    pub fn begin<P: AsRef<Path>>(
        target: &Path,
        command: &str,
        inputs: &[P],
    ) -> Result<ResultsFolder, Error> {
        Self::begin_as(target, command, inputs, false)
    }

    /// Begin a real-time run's folder: its record streams into `<target>.unfinished`, a
    /// visible folder beside the target that is kept whatever happens to the process
    /// (killed, out of power), with its `UNFINISHED` file naming the last point on disk;
    /// only a finished run is swapped in for the target. An earlier `.unfinished` folder
    /// is never replaced: the run is refused until the user has moved it away.
    pub fn begin_streaming<P: AsRef<Path>>(
        target: &Path,
        command: &str,
        inputs: &[P],
    ) -> Result<ResultsFolder, Error> {
        Self::begin_as(target, command, inputs, true)
    }

    fn begin_as<P: AsRef<Path>>(
        target: &Path,
        command: &str,
        inputs: &[P],
        streaming: bool,
    ) -> Result<ResultsFolder, Error> {
        if target.as_os_str().is_empty() {
            return Err(Error::Input("--out: give a folder name".into()));
        }
        let target = &without_missing_detours(target);
        // a link to a folder (results -> /data/results) is followed, not replaced
        let target = match std::fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => match target.canonicalize() {
                Ok(t) if t.is_dir() => t,
                _ => {
                    return Err(Error::Input(format!(
                        "--out {}: is a symbolic link that does not lead to a folder",
                        target.display()
                    )));
                }
            },
            Ok(m) if !m.is_dir() => {
                return Err(Error::Input(format!(
                    "--out {}: exists and is not a folder",
                    target.display()
                )));
            }
            _ => target.to_path_buf(),
        };
        refuse_inputs(&target, inputs, Output::Folder)?;
        if target.is_dir() {
            if let Err(why) = replaceable(&target)? {
                return Err(Error::Input(format!(
                    "--out {}: {why}; fes-ilc replaces only a folder that is empty or holds exactly what it wrote there, so that nothing of yours is lost: move that away, or give a new or empty folder",
                    target.display()
                )));
            }
            refuse_mount_point(&target)?;
        }
        let lock = FolderLock::take(&target)?;
        recover_stale(&target, &lock.parent, &lock.name);
        let name = lock.name.clone();
        let staging = if streaming {
            let unfinished = target.with_file_name(format!("{name}.unfinished"));
            if std::fs::symlink_metadata(&unfinished).is_ok() {
                return Err(Error::Input(format!(
                    "{}: holds an earlier real-time run that did not finish (its {} file names its last point on disk); move it away or remove it first",
                    unfinished.display(),
                    UNFINISHED
                )));
            }
            unfinished
        } else {
            sibling(&target, "partial")
        };
        std::fs::create_dir(&staging).map_err(|e| io_error(&staging, &e))?;
        if !streaming {
            keep_live(&staging);
        }
        Ok(ResultsFolder {
            target,
            staging,
            command: command.to_string(),
            committed: false,
            keep_unfinished: streaming,
            _lock: lock,
        })
    }

    /// Remove what was written (a real-time run refused before its first point).
    pub fn discard(mut self) {
        self.keep_unfinished = false;
    }

    /// Where the command writes its outputs until the commit.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the outputs will be in after the commit.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Swap the written folder in for the target, whole: the target then holds exactly
    /// what this command wrote.
    pub fn commit(mut self) -> Result<PathBuf, Error> {
        let target = self.target.clone();
        self.swap_into(&target)?;
        Ok(target)
    }

    /// For a command that failed: leave the target as it was, and swap what was written
    /// (the record up to the failure) in for `<target>.failed` beside it, when that is
    /// new or ours. Returns where it went, or None when it was discarded.
    pub fn commit_failed(mut self) -> Option<PathBuf> {
        let name = self.target.file_name()?.to_string_lossy().into_owned();
        let failed = self.target.with_file_name(format!("{name}.failed"));
        let replaceable = match std::fs::symlink_metadata(&failed) {
            Err(_) => true,
            Ok(m) => m.is_dir() && matches!(replaceable(&failed), Ok(Ok(()))),
        };
        if !replaceable {
            return None;
        }
        self.command
            .push_str(" (failed: the record up to the failure)");
        self.swap_into(&failed).ok()?;
        Some(failed)
    }

    fn swap_into(&mut self, target: &Path) -> Result<(), Error> {
        let files = listing(&self.staging)?;
        let marker = format!(
            "written by fes-ilc {} {}\n{}",
            env!("CARGO_PKG_VERSION"),
            self.command,
            files
                .iter()
                .map(|(name, size)| format!("{name}\t{size}\n"))
                .collect::<String>()
        );
        write_file(&self.staging.join(MARKER), marker.as_bytes())?;
        if target.exists() {
            // one atomic exchange where the system has it: D is never missing
            match exchange(&self.staging, target) {
                Ok(()) => {
                    forget_live(&self.staging);
                    self.committed = true;
                    // the staging path now holds the previous D
                    let _ = std::fs::remove_dir_all(&self.staging);
                    return Ok(());
                }
                Err(e) if !exchange_unsupported(&e) => return Err(io_error(target, &e)),
                Err(_) => {}
            }
            // the fallback (no RENAME_EXCHANGE: not Linux, or a file system without it):
            // two renames; a process killed between them leaves .D.previous-PID, which
            // the next command into D puts back (see recover_stale)
            let previous = sibling(target, "previous");
            std::fs::rename(target, &previous).map_err(|e| io_error(target, &e))?;
            if let Err(e) = std::fs::rename(&self.staging, target) {
                let _ = std::fs::rename(&previous, target);
                return Err(io_error(target, &e));
            }
            forget_live(&self.staging);
            self.committed = true;
            let _ = std::fs::remove_dir_all(&previous);
            return Ok(());
        }
        std::fs::rename(&self.staging, target).map_err(|e| io_error(target, &e))?;
        forget_live(&self.staging);
        self.committed = true;
        Ok(())
    }
}

/// Swap two existing paths in one step (Linux: renameat2 with RENAME_EXCHANGE).
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let a = std::ffi::CString::new(a.as_os_str().as_bytes())?;
    let b = std::ffi::CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: two NUL-terminated paths that live across the call
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

/// Whether an exchange failed only because the system or file system lacks it.
fn exchange_unsupported(e: &std::io::Error) -> bool {
    #[cfg(target_os = "linux")]
    if matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
        return true;
    }
    e.kind() == std::io::ErrorKind::Unsupported
}

/// Under the lock on D: what a writer killed mid-command left beside D. Only this
/// name's own `.D.partial-PID` and `.D.previous-PID` (PID all digits: a run into
/// `D.partial-1` stages in `.D.partial-1.partial-PID`, which is not D's), of processes
/// that are gone; a `.D.previous-PID` whose D is missing (killed between the fallback's
/// two renames) is put back as D.
fn recover_stale(target: &Path, parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.filter_map(|e| e.ok()) {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some((what, pid)) = [".partial-", ".previous-"].iter().find_map(|what| {
            let pid = file_name.strip_prefix(&format!(".{name}{what}"))?;
            let pid: u32 = (!pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
                .then(|| pid.parse().ok())??;
            Some((*what, pid))
        }) else {
            continue;
        };
        if pid == std::process::id() || cosim_base::process::alive(pid) == Some(true) {
            continue;
        }
        if what == ".previous-" && !target.exists() {
            if std::fs::rename(entry.path(), target).is_ok() {
                log::warn!(
                    "{}: put back from {} (a command was stopped while it swapped the folder in)",
                    target.display(),
                    entry.path().display()
                );
            }
            continue;
        }
        let _ = std::fs::remove_dir_all(entry.path());
    }
}

/// A mount point cannot be swapped by a rename (EBUSY), which would fail only after the
/// whole run: refused before it.
fn refuse_mount_point(target: &Path) -> Result<(), Error> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let parent = resolved(target).parent().map(Path::to_path_buf);
        if let (Ok(t), Some(Ok(p))) = (
            std::fs::metadata(target),
            parent.as_ref().map(std::fs::metadata),
        ) {
            if t.dev() != p.dev() {
                return Err(Error::Input(format!(
                    "--out {}: is a mount point, which a results folder cannot replace (it is swapped in by a rename); give a folder inside it",
                    target.display()
                )));
            }
        }
    }
    let _ = target;
    Ok(())
}

/// Every file under `folder` but the marker, as a path relative to it (`/`-separated)
/// and a size, sorted; a folder is listed with size `-` and its files after it.
fn listing(folder: &Path) -> Result<Vec<(String, String)>, Error> {
    fn walk(root: &Path, at: &Path, out: &mut Vec<(String, String)>) -> Result<(), Error> {
        for entry in std::fs::read_dir(at).map_err(|e| io_error(at, &e))? {
            let entry = entry.map_err(|e| io_error(at, &e))?;
            let path = entry.path();
            let relative = path
                .strip_prefix(root)
                .unwrap_or(&path)
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            if relative == MARKER {
                continue;
            }
            let meta = std::fs::symlink_metadata(&path).map_err(|e| io_error(&path, &e))?;
            if meta.is_dir() {
                out.push((relative, "-".into()));
                walk(root, &path, out)?;
            } else {
                out.push((relative, meta.len().to_string()));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(folder, folder, &mut out)?;
    out.sort();
    Ok(out)
}

impl Drop for ResultsFolder {
    fn drop(&mut self) {
        if !self.committed && !self.keep_unfinished {
            let _ = std::fs::remove_dir_all(&self.staging);
            forget_live(&self.staging);
        }
    }
}

/// Whether an existing folder may be replaced: it is empty, or it holds exactly what
/// its marker lists (names and sizes; a marker of an earlier version lists names only).
/// Err names what is in the way.
fn replaceable(folder: &Path) -> Result<Result<(), String>, Error> {
    let mut entries = std::fs::read_dir(folder).map_err(|e| io_error(folder, &e))?;
    if entries.next().is_none() {
        return Ok(Ok(()));
    }
    let marker = folder.join(MARKER);
    let Ok(text) = std::fs::read_to_string(&marker) else {
        return Ok(Err(format!(
            "the folder holds files that fes-ilc did not write (it has no {MARKER})"
        )));
    };
    let listed: Vec<(String, Option<String>)> = text
        .lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .map(|l| match l.rsplit_once('\t') {
            Some((name, size)) => (name.to_string(), Some(size.to_string())),
            None => (l.to_string(), None),
        })
        .collect();
    let sized = listed.iter().all(|(_, size)| size.is_some());
    let present = listing(folder)?;
    for (name, size) in &present {
        // an old marker lists only the top level's names
        if !sized && name.contains('/') {
            continue;
        }
        match listed.iter().find(|(n, _)| n == name) {
            None => {
                return Ok(Err(format!(
                    "it holds {name}, which its {MARKER} does not list"
                )));
            }
            Some((_, Some(expected))) if expected != size => {
                return Ok(Err(format!(
                    "{name} is not what fes-ilc wrote there (its size is {size}, {expected} when written)"
                )));
            }
            _ => {}
        }
    }
    Ok(Ok(()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_folder_holds_exactly_the_new_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results");
        let first = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        std::fs::write(first.path().join("old.csv"), "1").unwrap();
        std::fs::write(first.path().join("kept.json"), "1").unwrap();
        first.commit().unwrap();
        let second = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        std::fs::write(second.path().join("kept.json"), "2").unwrap();
        // before the commit the target is as it was
        assert_eq!(
            std::fs::read_to_string(target.join("old.csv")).unwrap(),
            "1"
        );
        second.commit().unwrap();
        let mut names: Vec<String> = std::fs::read_dir(&target)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, [MARKER, "kept.json"]);
        assert_eq!(
            std::fs::read_to_string(target.join("kept.json")).unwrap(),
            "2"
        );
        // nothing is left beside it but the lock
        let beside: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(beside.len(), 2, "{beside:?}");
    }

    #[test]
    fn a_folder_dropped_without_a_commit_leaves_the_target_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results");
        let first = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        std::fs::write(first.path().join("signals.csv"), "good").unwrap();
        first.commit().unwrap();
        let failed = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        std::fs::write(failed.path().join("signals.csv"), "half").unwrap();
        let staging = failed.path().to_path_buf();
        drop(failed);
        assert!(!staging.exists());
        assert_eq!(
            std::fs::read_to_string(target.join("signals.csv")).unwrap(),
            "good"
        );
    }

    #[test]
    fn a_second_writer_is_refused_naming_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results");
        let first = ResultsFolder::begin(&target, "run a.toml", NO_INPUTS).unwrap();
        let e = ResultsFolder::begin(&target, "run b.toml", NO_INPUTS)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("another command is writing this folder"), "{e}");
        // the holder named from the system's own record of the lock (Linux)
        #[cfg(target_os = "linux")]
        assert!(
            e.contains(&format!("(process {}: ", std::process::id())),
            "{e}"
        );
        first.commit().unwrap();
        ResultsFolder::begin(&target, "run b.toml", NO_INPUTS).unwrap();
    }

    #[test]
    fn a_folder_of_the_users_or_holding_an_input_is_not_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let mine = dir.path().join("documents");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("thesis.tex"), "x").unwrap();
        let e = ResultsFolder::begin(&mine, "paper", NO_INPUTS)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("holds files that fes-ilc did not write"), "{e}");
        assert!(mine.join("thesis.tex").exists());
        let file = dir.path().join("a.csv");
        std::fs::write(&file, "x").unwrap();
        let e = ResultsFolder::begin(&file, "run", NO_INPUTS)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("exists and is not a folder"), "{e}");
        let results = dir.path().join("results");
        let first = ResultsFolder::begin(&results, "run", NO_INPUTS).unwrap();
        std::fs::write(first.path().join("system.toml"), "x").unwrap();
        first.commit().unwrap();
        let system = results.join("system.toml");
        let e = ResultsFolder::begin(&results, "run", &[&system])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("holds the input"), "{e}");
    }

    #[test]
    fn an_output_file_is_never_an_input_a_device_a_fifo_or_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("s.csv");
        std::fs::write(&input, "x").unwrap();
        let other_spelling = dir.path().join(".").join("s.csv");
        let e = check_output_file(&other_spelling, &[&input])
            .unwrap_err()
            .to_string();
        assert!(e.contains("is the input"), "{e}");
        assert!(check_output_file(&dir.path().join("new.csv"), &[&input]).is_ok());
        assert!(check_output_file(&input, NO_INPUTS).is_ok());
        assert!(
            check_output_file(dir.path(), NO_INPUTS)
                .unwrap_err()
                .to_string()
                .contains("folder")
        );
        #[cfg(unix)]
        {
            let e = check_output_file(Path::new("/dev/null"), NO_INPUTS)
                .unwrap_err()
                .to_string();
            assert!(e.contains("not a regular file"), "{e}");
            let link = dir.path().join("link.csv");
            std::os::unix::fs::symlink(&input, &link).unwrap();
            let e = check_output_file(&link, NO_INPUTS).unwrap_err().to_string();
            assert!(e.contains("symbolic link"), "{e}");
        }
    }

    #[test]
    fn a_folder_is_replaced_only_when_it_holds_exactly_what_its_marker_lists() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results");
        let first = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        std::fs::write(first.path().join("signals.csv"), "1,2\n").unwrap();
        std::fs::create_dir(first.path().join("figures")).unwrap();
        std::fs::write(first.path().join("figures/a.svg"), "<svg/>").unwrap();
        first.commit().unwrap();
        let marker = std::fs::read_to_string(target.join(MARKER)).unwrap();
        assert!(
            marker.contains("signals.csv\t4\n") && marker.contains("figures/a.svg\t6\n"),
            "{marker}"
        );
        // as written: replaceable
        ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        // a file the user added, at the top or inside: refused, naming it, and kept
        for added in ["thesis.tex", "figures/notes.txt"] {
            std::fs::write(target.join(added), "mine").unwrap();
            let e = ResultsFolder::begin(&target, "test", NO_INPUTS)
                .err()
                .unwrap()
                .to_string();
            assert!(
                e.contains(&format!(
                    "it holds {added}, which its {MARKER} does not list"
                )),
                "{e}"
            );
            assert!(target.join(added).exists());
            std::fs::remove_file(target.join(added)).unwrap();
        }
        // a file the user edited: refused
        std::fs::write(target.join("signals.csv"), "1,2,3\n").unwrap();
        let e = ResultsFolder::begin(&target, "test", NO_INPUTS)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("signals.csv is not what fes-ilc wrote there"),
            "{e}"
        );
        // a marker copied into a folder of the user's does not make it replaceable
        let thesis = dir.path().join("thesis");
        std::fs::create_dir(&thesis).unwrap();
        std::fs::write(thesis.join("thesis.tex"), "x").unwrap();
        std::fs::copy(target.join(MARKER), thesis.join(MARKER)).unwrap();
        let e = ResultsFolder::begin(&thesis, "test", NO_INPUTS)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("it holds thesis.tex"), "{e}");
        assert!(thesis.join("thesis.tex").exists());
    }

    #[test]
    fn only_this_names_stale_folders_of_gone_processes_are_cleaned_and_a_lost_folder_comes_back() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("r");
        // a process id that no process has (above the kernel's pid_max)
        let gone = 4_194_304 + 17;
        let stale = dir.path().join(format!(".r.partial-{gone}"));
        std::fs::create_dir(&stale).unwrap();
        // the live staging folder of a run into r.partial-1: not r's
        let other = dir.path().join(format!(".r.partial-1.partial-{gone}"));
        std::fs::create_dir(&other).unwrap();
        // a run killed between the fallback's two renames: r is missing, its previous
        // contents are in .r.previous-PID
        let previous = dir.path().join(format!(".r.previous-{gone}"));
        std::fs::create_dir(&previous).unwrap();
        std::fs::write(previous.join("signals.csv"), "good").unwrap();
        std::fs::write(
            previous.join(MARKER),
            "written by fes-ilc test\nsignals.csv\t4\n",
        )
        .unwrap();
        let folder = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
        assert!(!stale.exists());
        assert!(other.exists(), "another folder's staging was removed");
        assert_eq!(
            std::fs::read_to_string(target.join("signals.csv")).unwrap(),
            "good"
        );
        drop(folder);
        assert_eq!(
            std::fs::read_to_string(target.join("signals.csv")).unwrap(),
            "good"
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn the_commit_exchanges_the_folders_in_one_step() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results");
        for k in 0..3 {
            let f = ResultsFolder::begin(&target, "test", NO_INPUTS).unwrap();
            std::fs::write(f.path().join("n.txt"), k.to_string()).unwrap();
            f.commit().unwrap();
        }
        assert_eq!(std::fs::read_to_string(target.join("n.txt")).unwrap(), "2");
        let beside: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "results" && n != ".results.lock")
            .collect();
        assert!(beside.is_empty(), "{beside:?}");
        // the exchange itself: both paths exist throughout, contents swapped
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::create_dir(&a).unwrap();
        std::fs::create_dir(&b).unwrap();
        std::fs::write(a.join("x"), "a").unwrap();
        exchange(&a, &b).unwrap();
        assert!(a.exists() && b.join("x").exists() && !a.join("x").exists());
    }
}
