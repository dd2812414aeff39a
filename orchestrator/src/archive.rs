//! Opening an FMU archive: unpack it, refusing anything unsafe, into a private
//! temporary folder; read its modelDescription.xml; load its binary for this platform.

use crate::Error;
use crate::model_description::{self, ModelDescription};
use fmi_boundary::import::Library;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

/// The platform folder under binaries/ and the library suffix for this build.
pub const PLATFORM: &str = "linux64";
pub const LIBRARY_SUFFIX: &str = ".so";

/// Default limit on the unpacked size of an archive.
pub const DEFAULT_MAX_UNPACKED_BYTES: u64 = 1 << 30;

/// An unpacked, checked and loaded FMU. The temporary folder lives as long as this.
pub struct LoadedFmu {
    pub path: PathBuf,
    pub description: ModelDescription,
    pub directory: tempfile::TempDir,
    pub library: Arc<Library>,
}

impl LoadedFmu {
    pub fn resource_location(&self) -> String {
        format!("file://{}/resources", self.directory.path().display())
    }
}

fn refuse(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: refused: {reason}", path.display()))
}

/// Unpack `archive` into `into`, refusing entries that would escape it, links, and
/// archives whose unpacked size exceeds `max_bytes`. Nothing is written before every
/// entry has been checked.
pub fn unpack(archive: &Path, into: &Path, max_bytes: u64) -> Result<(), Error> {
    let file = std::fs::File::open(archive)
        .map_err(|e| Error::Input(format!("{}: {e}", archive.display())))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| refuse(archive, format!("not a ZIP archive ({e})")))?;
    let mut declared: u64 = 0;
    let mut names = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let entry = zip
            .by_index_raw(i)
            .map_err(|e| refuse(archive, format!("entry {i} is unreadable ({e})")))?;
        let name = entry
            .name()
            .map(|n| n.into_owned())
            .unwrap_or_else(|_| format!("<entry {i} with an undecodable name>"));
        let raw = Path::new(&name);
        let escapes = raw.is_absolute()
            || name.starts_with('/')
            || name.starts_with('\\')
            || name.contains(":\\")
            || raw.components().any(|c| {
                matches!(
                    c,
                    Component::ParentDir | Component::RootDir | Component::Prefix(_)
                )
            })
            || name.split(['/', '\\']).any(|part| part == "..");
        if escapes || entry.enclosed_name().is_none() {
            return Err(refuse(
                archive,
                format!("entry {name:?} has an absolute path or a '..' component"),
            ));
        }
        if entry.is_symlink() {
            return Err(refuse(
                archive,
                format!("entry {name:?} is a symbolic link"),
            ));
        }
        declared = declared.saturating_add(entry.size());
        if declared > max_bytes {
            return Err(refuse(
                archive,
                format!("its unpacked size exceeds the limit of {max_bytes} bytes"),
            ));
        }
        names.push((name, entry.is_dir()));
    }
    let mut written: u64 = 0;
    for (i, (name, is_dir)) in names.iter().enumerate() {
        let target = into.join(name);
        if *is_dir {
            std::fs::create_dir_all(&target)
                .map_err(|e| Error::Input(format!("{}: {e}", target.display())))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| Error::Input(format!("{}: {e}", parent.display())))?;
        }
        let mut entry = zip
            .by_index(i)
            .map_err(|e| refuse(archive, format!("entry {name:?}: {e}")))?;
        let mut out = std::fs::File::create(&target)
            .map_err(|e| Error::Input(format!("{}: {e}", target.display())))?;
        // the declared sizes may lie: count what is really inflated
        let mut limited = (&mut entry).take(max_bytes - written + 1);
        let copied = std::io::copy(&mut limited, &mut out)
            .map_err(|e| refuse(archive, format!("entry {name:?} cannot be unpacked ({e})")))?;
        written += copied;
        if written > max_bytes {
            return Err(refuse(
                archive,
                format!("its unpacked size exceeds the limit of {max_bytes} bytes"),
            ));
        }
        out.flush().ok();
        #[cfg(unix)]
        if let Some(mode) = entry.unix_mode() {
            use std::os::unix::fs::PermissionsExt;
            let _ =
                std::fs::set_permissions(&target, std::fs::Permissions::from_mode(mode & 0o755));
        }
    }
    Ok(())
}

/// Open an FMU: unpack, parse and check the modelDescription, load the binary.
pub fn load(path: &Path, max_unpacked_bytes: u64) -> Result<LoadedFmu, Error> {
    let directory = tempfile::Builder::new()
        .prefix("fes-ilc-fmu-")
        .tempdir()
        .map_err(|e| Error::Input(format!("cannot create a temporary folder: {e}")))?;
    unpack(path, directory.path(), max_unpacked_bytes)?;
    let description_path = directory.path().join("modelDescription.xml");
    let text = std::fs::read_to_string(&description_path)
        .map_err(|_| refuse(path, "no modelDescription.xml at the root of the archive"))?;
    let description = model_description::parse(&text).map_err(|e| refuse(path, e))?;
    let identifier = &description.co_simulation.model_identifier;
    let relative = format!("binaries/{PLATFORM}/{identifier}{LIBRARY_SUFFIX}");
    let binary = directory.path().join(&relative);
    if !binary.is_file() {
        let available: Vec<String> = std::fs::read_dir(directory.path().join("binaries"))
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        return Err(refuse(
            path,
            format!(
                "no binary for this platform: expected {relative}{}",
                if available.is_empty() {
                    String::new()
                } else {
                    format!(" (the archive has binaries for {})", available.join(", "))
                }
            ),
        ));
    }
    let library = Library::load(&binary).map_err(|e| refuse(path, e))?;
    Ok(LoadedFmu {
        path: path.to_path_buf(),
        description,
        directory,
        library,
    })
}
