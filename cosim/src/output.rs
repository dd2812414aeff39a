//! Outputs a user can trust: a results folder is written whole or not at all, and a
//! named output file replaces only a regular file that is none of the command's inputs.
//!
//! A results folder (`fes-ilc paper`, `run`, `session`, ... `--out D`) is written into a
//! private staging folder beside it, `.D.partial-<pid>`, and swapped in by two renames
//! when the command has succeeded: D then holds exactly this command's outputs, and a
//! failed or interrupted command leaves D as it was. Writers of one D are serialised by
//! a lock on `.D.lock` beside it (the second is refused, naming the holder); under the
//! lock, what a killed writer left (`.D.partial-*`, `.D.previous-*`) is removed. D is
//! replaced only when it is empty or marked as ours (its `.fes-ilc-results` file), so
//! that `--out ~/Documents` cannot wipe a folder of the user's.

use crate::{Error, io_error};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file that marks a folder as a fes-ilc results folder: what wrote it and the files
/// it holds, one per line.
pub const MARKER: &str = ".fes-ilc-results";

/// For a command with no input files to protect.
pub const NO_INPUTS: &[&Path] = &[];

/// Staging folders and partial files of this process, removed on SIGINT and SIGTERM.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn keep_live(path: &Path) {
    LIVE.lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(path.to_path_buf());
}

fn forget_live(path: &Path) {
    LIVE.lock()
        .unwrap_or_else(|e| e.into_inner())
        .retain(|p| p != path);
}

/// Remove this process's staging folders and partial files (on an interrupt, before exit).
pub fn remove_live_outputs() {
    for path in LIVE.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        if path.is_dir() {
            let _ = std::fs::remove_dir_all(path);
        } else {
            let _ = std::fs::remove_file(path);
        }
    }
}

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

/// The sibling `.<name>.<what>-<pid>` of `path`.
fn sibling(path: &Path, what: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.{what}-{}", std::process::id()))
}

/// Write `bytes` to the file `path` whole or not at all: through a partial file of this
/// process beside it and a rename; a failure removes the partial file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_file_with(path, |file| file.write_all(bytes))
}

/// As [`write_file`], the content written by `fill`.
pub fn write_file_with(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), Error> {
    let partial = sibling(path, "partial");
    keep_live(&partial);
    let written = (|| {
        let file = std::fs::File::create(&partial)?;
        let mut out = std::io::BufWriter::new(file);
        fill(&mut out)?;
        out.flush()?;
        drop(out);
        std::fs::rename(&partial, path)
    })();
    forget_live(&partial);
    written.map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        io_error(path, &e)
    })
}

/// The folder that holds `target` (made if missing) and `target`'s own name.
fn parent_and_name(target: &Path) -> Result<(PathBuf, String), Error> {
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
/// with the holder's process and command in it. A second writer is refused, naming the
/// holder; the operating system releases the lock when the holder ends, however it ends.
pub struct FolderLock {
    _file: std::fs::File,
    /// the folder holding the locked one, and the locked one's name
    parent: PathBuf,
    name: String,
}

impl FolderLock {
    pub fn take(target: &Path, command: &str) -> Result<FolderLock, Error> {
        let (parent, name) = parent_and_name(target)?;
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&lock_path)
            .map_err(|e| io_error(&lock_path, &e))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&lock_path).unwrap_or_default();
                return Err(Error::Input(format!(
                    "--out {}: another command is writing this folder{}; wait for it, or give another folder",
                    target.display(),
                    if holder.trim().is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", holder.trim())
                    }
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_error(&lock_path, &e)),
        }
        let mut holder = &lock;
        let _ = lock.set_len(0);
        let _ = write!(holder, "process {}: fes-ilc {command}", std::process::id());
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
        if target.is_dir() && !is_replaceable(&target)? {
            return Err(Error::Input(format!(
                "--out {}: the folder holds files that fes-ilc did not write (it has no {MARKER}); \
                 give a new or empty folder, so that nothing of yours is replaced",
                target.display()
            )));
        }
        let lock = FolderLock::take(&target, command)?;
        let (parent, name) = (&lock.parent, &lock.name);
        // under the lock, whatever a killed writer left is stale
        if let Ok(entries) = std::fs::read_dir(parent) {
            for entry in entries.filter_map(|e| e.ok()) {
                let file_name = entry.file_name().to_string_lossy().into_owned();
                if file_name.starts_with(&format!(".{name}.partial-"))
                    || file_name.starts_with(&format!(".{name}.previous-"))
                {
                    let _ = std::fs::remove_dir_all(entry.path());
                }
            }
        }
        let staging = if streaming {
            let unfinished = target.with_file_name(format!("{name}.unfinished"));
            if std::fs::symlink_metadata(&unfinished).is_ok() {
                return Err(Error::Input(format!(
                    "{}: holds an earlier real-time run that did not finish (its {} file names its last point on disk); move it away or remove it first",
                    unfinished.display(),
                    crate::realtime::UNFINISHED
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
            Ok(m) => m.is_dir() && is_replaceable(&failed).unwrap_or(false),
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
        let mut files: Vec<String> = std::fs::read_dir(&self.staging)
            .map_err(|e| io_error(&self.staging, &e))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let marker = format!(
            "written by fes-ilc {} {}\n{}\n",
            env!("CARGO_PKG_VERSION"),
            self.command,
            files.join("\n")
        );
        write_file(&self.staging.join(MARKER), marker.as_bytes())?;
        let previous = sibling(target, "previous");
        let had_target = target.exists();
        if had_target {
            std::fs::rename(target, &previous).map_err(|e| io_error(target, &e))?;
        }
        if let Err(e) = std::fs::rename(&self.staging, target) {
            if had_target {
                let _ = std::fs::rename(&previous, target);
            }
            return Err(io_error(target, &e));
        }
        forget_live(&self.staging);
        self.committed = true;
        if had_target {
            let _ = std::fs::remove_dir_all(&previous);
        }
        Ok(())
    }
}

impl Drop for ResultsFolder {
    fn drop(&mut self) {
        if !self.committed && !self.keep_unfinished {
            let _ = std::fs::remove_dir_all(&self.staging);
            forget_live(&self.staging);
        }
    }
}

/// Whether an existing folder may be replaced: it is empty, or it is ours.
fn is_replaceable(folder: &Path) -> Result<bool, Error> {
    let mut entries = std::fs::read_dir(folder).map_err(|e| io_error(folder, &e))?;
    if entries.next().is_none() {
        return Ok(true);
    }
    Ok(folder.join(MARKER).is_file())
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
        assert!(
            e.contains("another command is writing this folder")
                && e.contains(&format!(
                    "process {}: fes-ilc run a.toml",
                    std::process::id()
                )),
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
    fn a_failed_file_write_leaves_the_old_file_and_no_partial() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "good").unwrap();
        let e = write_file_with(&path, |_| Err(std::io::Error::other("disk full")));
        assert!(e.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "good");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
