//! Files written whole or not at all: through a partial file of this process beside the
//! target and a rename, so that a reader or a kill never sees half a file; and the
//! registry of this process's partial files and staging folders, removed on an
//! interrupt before the process exits.

use crate::error::{Error, io_error};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Staging folders (`cosim::output`) and partial files of this process, removed on SIGINT and SIGTERM.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

pub fn keep_live(path: &Path) {
    LIVE.lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(path.to_path_buf());
}

pub fn forget_live(path: &Path) {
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

/// The sibling `.<name>.<what>-<pid>` of `path`.
pub fn sibling(path: &Path, what: &str) -> PathBuf {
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

#[cfg(test)]
mod tests {
    use super::*;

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
