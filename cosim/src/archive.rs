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
    /// The resources folder as a file URI (RFC 3986), every byte outside the unreserved
    /// set and '/' percent-encoded, so that a space or '#' in the path survives.
    pub fn resource_location(&self) -> String {
        file_uri(&self.directory.path().join("resources"))
    }
}

/// `file://` URI of an absolute path, percent-encoded.
pub fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file://");
    for byte in path.to_string_lossy().bytes() {
        if byte.is_ascii_alphanumeric() || b"-._~/".contains(&byte) {
            uri.push(byte as char);
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri
}

/// Whether `name` is a C identifier, as FMI 2.0 requires of modelIdentifier (it names
/// the binary and prefixes its functions): nothing that could walk out of binaries/.
pub fn is_c_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// The name of the file each temporary FMU folder holds with its owner's process id,
/// so that folders left by a killed process can be found and removed.
const OWNER_FILE: &str = ".fes-ilc-owner-pid";
const FOLDER_PREFIX: &str = "fes-ilc-fmu-";

/// The temporary folders of this process, for clean-up on SIGINT and SIGTERM.
static LIVE_FOLDERS: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Remove the temporary FMU folders of this process (on SIGINT or SIGTERM, before exit).
pub fn remove_live_folders() {
    let folders = LIVE_FOLDERS.lock().unwrap_or_else(|e| e.into_inner());
    for folder in folders.iter() {
        let _ = std::fs::remove_dir_all(folder);
    }
}

/// Remove temporary FMU folders whose owner process no longer runs (left by a SIGKILL
/// or an abort). Folders without an owner file, or of a live process, are left alone.
pub fn remove_stale_folders() -> usize {
    let mut removed = 0;
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return 0;
    };
    for entry in entries.filter_map(|e| e.ok()) {
        let path = entry.path();
        let is_ours = entry
            .file_name()
            .to_string_lossy()
            .starts_with(FOLDER_PREFIX);
        if !is_ours || !path.is_dir() {
            continue;
        }
        let Some(pid) = std::fs::read_to_string(path.join(OWNER_FILE))
            .ok()
            .and_then(|t| t.trim().parse::<u32>().ok())
        else {
            continue;
        };
        let alive = Path::new(&format!("/proc/{pid}")).exists();
        if !alive && std::fs::remove_dir_all(&path).is_ok() {
            removed += 1;
        }
    }
    removed
}

fn refuse(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: refused: {reason}", path.display()))
}

/// The first name that the archive's central directory holds twice (a file and a
/// folder of one name count as the same), read from the raw records: the ZIP reader
/// keeps only one entry per name, so it cannot tell. None when there is none, or when
/// the directory cannot be read this way (ZIP64: the reader's own checks apply).
fn duplicate_entry(archive: &Path) -> Option<String> {
    let bytes = std::fs::read(archive).ok()?;
    let u16_at = |i: usize| {
        bytes
            .get(i..i + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
    };
    let u32_at = |i: usize| {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let search_from = bytes.len().saturating_sub(22 + 65_535);
    let end = (search_from..bytes.len().saturating_sub(21))
        .rev()
        .find(|i| u32_at(*i) == Some(0x0605_4b50))?;
    let (count, offset) = (u16_at(end + 10)?, u32_at(end + 16)?);
    let mut seen = std::collections::HashSet::new();
    let mut at = offset;
    for _ in 0..count {
        if u32_at(at)? != 0x0201_4b50 {
            return None;
        }
        let (name_length, extra, comment) = (u16_at(at + 28)?, u16_at(at + 30)?, u16_at(at + 32)?);
        let name = String::from_utf8_lossy(bytes.get(at + 46..at + 46 + name_length)?);
        let key = name.trim_end_matches('/').to_string();
        if !seen.insert(key.clone()) {
            return Some(key);
        }
        at += 46 + name_length + extra + comment;
    }
    None
}

/// Unpack `archive` into `into`, refusing entries that would escape it, links, and
/// archives whose unpacked size exceeds `max_bytes`. Nothing is written before every
/// entry has been checked.
pub fn unpack(archive: &Path, into: &Path, max_bytes: u64) -> Result<(), Error> {
    if let Some(name) = duplicate_entry(archive) {
        return Err(refuse(
            archive,
            format!("the archive has two entries for {name:?}"),
        ));
    }
    let file = std::fs::File::open(archive)
        .map_err(|e| Error::Input(format!("{}: {e}", archive.display())))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| refuse(archive, format!("not a ZIP archive ({e})")))?;
    let mut declared: u64 = 0;
    let mut names = Vec::with_capacity(zip.len());
    let mut seen = std::collections::HashSet::new();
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
        // one entry per path: two of the same name (or a file and a folder) would leave
        // the archive's meaning to the order of unpacking
        let key = name.trim_end_matches('/').to_string();
        if !seen.insert(key.clone()) {
            return Err(refuse(
                archive,
                format!("the archive has two entries for {key:?}"),
            ));
        }
        if name == OWNER_FILE {
            return Err(refuse(archive, format!("entry {name:?} is reserved")));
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

/// A private temporary folder for an unpacked archive, marked with this process's id and
/// removed on SIGINT and SIGTERM (and by [`remove_stale_folders`] after a kill).
pub fn private_folder() -> Result<tempfile::TempDir, Error> {
    let directory = tempfile::Builder::new()
        .prefix(FOLDER_PREFIX)
        .tempdir()
        .map_err(|e| Error::Input(format!("cannot create a temporary folder: {e}")))?;
    let _ = std::fs::write(
        directory.path().join(OWNER_FILE),
        std::process::id().to_string(),
    );
    LIVE_FOLDERS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(directory.path().to_path_buf());
    Ok(directory)
}

/// Open an FMU: unpack, parse and check the modelDescription, load the binary.
pub fn load(path: &Path, max_unpacked_bytes: u64) -> Result<LoadedFmu, Error> {
    if path.is_dir() {
        return Err(Error::Input(format!(
            "{}: is a folder, not an FMU archive (.fmu)",
            path.display()
        )));
    }
    let directory = private_folder()?;
    unpack(path, directory.path(), max_unpacked_bytes)?;
    let description_path = directory.path().join("modelDescription.xml");
    let bytes = std::fs::read(&description_path)
        .map_err(|_| refuse(path, "no modelDescription.xml at the root of the archive"))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        refuse(
            path,
            format!(
                "modelDescription.xml is not UTF-8 (byte {} is invalid; FMI 2.0 requires UTF-8)",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    let description = model_description::parse(&text).map_err(|e| refuse(path, e))?;
    let identifier = &description.co_simulation.model_identifier;
    if !is_c_identifier(identifier) {
        return Err(refuse(
            path,
            format!(
                "modelIdentifier {identifier:?} is not a C identifier (letters, digits and '_', not starting with a digit)"
            ),
        ));
    }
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
    // the library must lie inside the unpacked archive once every link is resolved
    let inside = match (binary.canonicalize(), directory.path().canonicalize()) {
        (Ok(b), Ok(d)) => b.starts_with(&d),
        _ => false,
    };
    if !inside {
        return Err(refuse(
            path,
            format!("{relative} does not resolve to a file inside the archive"),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_are_percent_encoded() {
        assert_eq!(
            file_uri(Path::new("/tmp/a b/#c/é/resources")),
            "file:///tmp/a%20b/%23c/%C3%A9/resources"
        );
        assert_eq!(file_uri(Path::new("/x/y_z-1.2~")), "file:///x/y_z-1.2~");
    }

    #[test]
    fn model_identifiers_must_be_c_identifiers() {
        for good in ["FesPlant", "_x1", "a"] {
            assert!(is_c_identifier(good), "{good}");
        }
        for bad in ["", "1a", "../../tmp/x/evil", "a b", "a.so", "é"] {
            assert!(!is_c_identifier(bad), "{bad}");
        }
    }
}
