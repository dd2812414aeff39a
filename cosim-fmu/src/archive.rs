//! Opening an FMU archive: unpack it, refusing anything unsafe, into a private
//! temporary folder; read its modelDescription.xml; load its binary for this platform.

use crate::description::{self, Causality, Fmi3Type, ModelDescription};
use cosim_base::error::{Error, io_error};
use cosim_base::input::check_input_file;
use fmi_boundary::import::Library;
use fmi_boundary::import3::Library3;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The platform folder under binaries/ for the platform this build runs on: FMI 2.0's
/// names (section 2.3: `win64`, `linux64`, `darwin64`, and their 32-bit forms) where
/// the standard has one, and FMI 3.0's platform tuple (`aarch64-linux`) where it has
/// none, as the 2.0.x text recommends.
pub const PLATFORM: &str = platform_folder(std::env::consts::ARCH, std::env::consts::OS);

/// FMI 3.0's platform tuple for the platform this build runs on (section 2.5.1.1:
/// `x86_64-linux`, `x86_64-windows`, `aarch64-linux`, `x86_64-darwin`, ...).
pub const PLATFORM_TUPLE: &str = platform_tuple(std::env::consts::ARCH, std::env::consts::OS);

/// FMI 3.0's platform tuple for an architecture and an operating system as Rust names
/// them.
pub const fn platform_tuple(arch: &str, os: &str) -> &'static str {
    match (arch.as_bytes(), os.as_bytes()) {
        (b"x86_64", b"windows") => "x86_64-windows",
        (b"x86", b"windows") => "x86-windows",
        (b"x86_64", b"linux") => "x86_64-linux",
        (b"x86", b"linux") => "x86-linux",
        (b"x86_64", b"macos") => "x86_64-darwin",
        (b"aarch64", b"linux") => "aarch64-linux",
        (b"aarch64", b"macos") => "aarch64-darwin",
        (b"aarch64", b"windows") => "aarch64-windows",
        _ => "unsupported-platform",
    }
}

/// The loaded binary, behind the API of the FMU's FMI version.
#[derive(Clone)]
pub enum FmuLibrary {
    V2(Arc<Library>),
    V3(Arc<Library3>),
}

impl FmuLibrary {
    /// What fmi2GetVersion or fmi3GetVersion says.
    pub fn version(&self) -> String {
        match self {
            FmuLibrary::V2(l) => l.version(),
            FmuLibrary::V3(l) => l.version(),
        }
    }
}

/// The shared library suffix of this platform (`.dll`, `.so`, `.dylib`).
pub const LIBRARY_SUFFIX: &str = std::env::consts::DLL_SUFFIX;

/// The binaries/ folder for an architecture and an operating system as Rust names them
/// (`std::env::consts::ARCH` and `OS`).
pub const fn platform_folder(arch: &str, os: &str) -> &'static str {
    match (arch.as_bytes(), os.as_bytes()) {
        (b"x86_64", b"windows") => "win64",
        (b"x86", b"windows") => "win32",
        (b"x86_64", b"linux") => "linux64",
        (b"x86", b"linux") => "linux32",
        (b"x86_64", b"macos") => "darwin64",
        (b"aarch64", b"linux") => "aarch64-linux",
        (b"aarch64", b"macos") => "aarch64-darwin",
        (b"aarch64", b"windows") => "aarch64-windows",
        _ => "unsupported-platform",
    }
}

/// Default limit on the unpacked size of an archive.
pub const DEFAULT_MAX_UNPACKED_BYTES: u64 = 1 << 30;

/// An unpacked, checked and loaded FMU. The temporary folder lives as long as this.
pub struct LoadedFmu {
    pub path: PathBuf,
    pub description: ModelDescription,
    // declared before the folder, so that the library is unloaded first: Windows does
    // not delete a loaded DLL, and the folder would be left behind
    pub library: FmuLibrary,
    /// shared with the configured copies of this FMU ([`LoadedFmu::configured`])
    pub directory: Arc<PrivateFolder>,
    /// the loaded binary, relative to the archive's root (`binaries/win64/X.dll`)
    pub binary: String,
    /// every platform the archive has a binary for, sorted
    pub platforms: Vec<String>,
    /// FMI 3.0: the structural parameters an instance is given in Configuration Mode,
    /// each parsed once when the copy was made and already applied to `description`;
    /// empty when the structural parameters keep their start values
    pub configuration: Vec<StructuralValue>,
    /// the modelDescription.xml as read, for configured copies
    description_text: Arc<str>,
}

/// A structural parameter of a configured copy ([`LoadedFmu::configured`]): which
/// variable, its value parsed once in the parameter's type, and the text it was given.
#[derive(Debug, Clone, PartialEq)]
pub struct StructuralValue {
    pub name: String,
    /// the variable's index in the description
    pub variable: usize,
    pub value: ConfiguredValue,
    /// as given, trimmed (what the configured description was read with)
    pub text: String,
}

/// A structural parameter's value in its FMI 3.0 type's kind.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfiguredValue {
    /// any of the integer types (a UInt64 up to 2^64 - 1)
    Integer(i128),
    Real(f64),
    Boolean(bool),
    String(String),
}

/// `text` as a value of FMI 3.0 type `kind`, None when it is not one.
fn structural_value(kind: Fmi3Type, text: &str) -> Option<ConfiguredValue> {
    let text = text.trim();
    Some(match kind.integer_range() {
        Some((min, _)) if min == 0.0 => ConfiguredValue::Integer(text.parse::<u64>().ok()?.into()),
        Some(_) => ConfiguredValue::Integer(text.parse::<i64>().ok()?.into()),
        None => match kind {
            Fmi3Type::Float32 | Fmi3Type::Float64 => {
                ConfiguredValue::Real(text.parse::<f64>().ok().filter(|x| x.is_finite())?)
            }
            Fmi3Type::Boolean => ConfiguredValue::Boolean(match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return None,
            }),
            _ => ConfiguredValue::String(text.to_string()),
        },
    })
}

impl LoadedFmu {
    /// The resources folder as a file URI (RFC 3986), every byte outside the unreserved
    /// set and '/' percent-encoded, so that a space or '#' in the path survives.
    pub fn resource_location(&self) -> String {
        file_uri(&self.directory.path().join("resources"))
    }

    /// FMI 3.0: the variable exchanged under `id` (see [`crate::description::fmi3`]).
    pub fn index_of_exchange_id(&self, id: u32) -> Option<usize> {
        self.description.fmi3.as_ref()?.variable_of(id)
    }

    /// FMI 3.0: whether every id is a scalar Float64.
    pub fn all_scalar_float64(&self, ids: &[u32]) -> bool {
        self.description
            .fmi3
            .as_ref()
            .is_some_and(|l| l.all_scalar_float64(ids))
    }

    /// FMI 3.0: this FMU as instances see it when `values` (structural parameters by
    /// name, values as text) are set in Configuration Mode: the arrays they size get
    /// their new sizes (and element names, exchange ids) in the description, and every
    /// instance made from the copy enters Configuration Mode to set them. It shares the
    /// unpacked folder and the loaded library. Values of the wrong type, names of other
    /// variables and FMI 2.0 FMUs are refused, naming the archive and the variable.
    pub fn configured(&self, values: &[(String, String)]) -> Result<LoadedFmu, Error> {
        let bad = |message: String| Error::Input(format!("{}: {message}", self.path.display()));
        if !self.description.is_fmi3() {
            let names: Vec<&str> = values.iter().map(|(n, _)| n.as_str()).collect();
            return Err(bad(format!(
                "{} cannot be configured: FMI {} has no structural parameters",
                names.join(", "),
                self.description.fmi_version
            )));
        }
        let layout = self.description.fmi3.as_ref().expect("FMI 3.0");
        let mut all = self.configuration.clone();
        for (name, text) in values {
            let Some(i) = self
                .description
                .variables
                .iter()
                .position(|v| &v.name == name)
            else {
                return Err(bad(format!(
                    "{} has no variable {name}",
                    self.description.model_name
                )));
            };
            let variable = &self.description.variables[i];
            if variable.causality != Causality::StructuralParameter {
                return Err(bad(format!(
                    "{name} is a {} {}, not a structural parameter",
                    variable.variability, variable.causality
                )));
            }
            let kind = layout.places[i].kind;
            let Some(value) = structural_value(kind, text) else {
                return Err(bad(format!(
                    "structural parameter {name} = {text}: expected a {} value",
                    kind.name()
                )));
            };
            all.retain(|p| &p.name != name);
            all.push(StructuralValue {
                name: name.clone(),
                variable: i,
                value,
                text: text.trim().to_string(),
            });
        }
        let texts: Vec<(String, String)> = all
            .iter()
            .map(|p| (p.name.clone(), p.text.clone()))
            .collect();
        let description = description::fmi3::parse_configured(&self.description_text, &texts)
            .map_err(|e| bad(format!("configuring {}: {e}", self.description.model_name)))?;
        Ok(LoadedFmu {
            path: self.path.clone(),
            description,
            library: self.library.clone(),
            directory: self.directory.clone(),
            binary: self.binary.clone(),
            platforms: self.platforms.clone(),
            configuration: all,
            description_text: self.description_text.clone(),
        })
    }

    /// FMI 3.0's resourcePath: the resources folder as an absolute path of this
    /// platform with a trailing separator (not a URI).
    pub fn resource_path(&self) -> String {
        let mut path = self
            .directory
            .path()
            .join("resources")
            .to_string_lossy()
            .into_owned();
        path.push(std::path::MAIN_SEPARATOR);
        path
    }
}

/// `file://` URI of an absolute path of this platform, percent-encoded.
pub fn file_uri(path: &Path) -> String {
    file_uri_of(&path.to_string_lossy(), cfg!(windows))
}

/// `file://` URI of an absolute path, written for Windows (`windows`: backslashes and
/// forward slashes separate, `C:\a b` becomes `file:///C:/a%20b` as FMI 2.0 section
/// 2.1.5 prescribes, `\\server\share\x` becomes `file://server/share/x`, and the
/// `\\?\` verbatim prefix of a canonical path is dropped) or for Unix.
pub fn file_uri_of(path: &str, windows: bool) -> String {
    let mut uri = String::from("file://");
    let mut rest = path.to_string();
    if windows {
        rest = rest.replace('\\', "/");
        if let Some(unc) = rest.strip_prefix("//?/UNC/") {
            rest = format!("//{unc}");
        } else if let Some(verbatim) = rest.strip_prefix("//?/") {
            rest = verbatim.to_string();
        }
        if let Some(unc) = rest.strip_prefix("//") {
            // the server is the URI's authority
            rest = unc.to_string();
        } else {
            rest = format!("/{}", rest.trim_start_matches('/'));
        }
    }
    for (i, byte) in rest.bytes().enumerate() {
        // the drive letter's colon stays as it is: `file:///C:/`
        let drive_colon =
            windows && i == 2 && byte == b':' && rest.as_bytes()[1].is_ascii_alphabetic();
        if byte.is_ascii_alphanumeric() || b"-._~/".contains(&byte) || drive_colon {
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

/// End the process with `code` once its work is done (every FMU freed, every file
/// written), without running the exit handlers and destructors of the shared libraries
/// loaded into it. A loaded FMU binary cannot always be unloaded (a C++ library with
/// unique symbols stays until exit), and some tear down badly when the process ends:
/// pythonfmu3's FMUs finalise their embedded Python after the libraries it loaded (numpy's
/// libgfortran) have run their own teardown, and abort in free(). The FMUs' instances are
/// freed by then, so nothing an FMU owes its environment is skipped.
#[allow(unsafe_code)]
pub fn exit_without_library_teardown(code: i32) -> ! {
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    #[cfg(unix)]
    unsafe {
        libc::_exit(code)
    }
    #[cfg(not(unix))]
    std::process::exit(code)
}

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
        if owner_is_alive(&path) == Some(false) && std::fs::remove_dir_all(&path).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Whether the process that made `folder` still runs; None when the folder has no
/// owner file, or when this platform cannot tell (then nothing is removed).
#[cfg(not(windows))]
fn owner_is_alive(folder: &Path) -> Option<bool> {
    let from_name = || {
        let name = folder.file_name()?.to_string_lossy().into_owned();
        let rest = name.strip_prefix(FOLDER_PREFIX)?;
        rest.split_once('-')?.0.parse::<u32>().ok()
    };
    let pid = std::fs::read_to_string(folder.join(OWNER_FILE))
        .ok()
        .and_then(|t| t.trim().parse::<u32>().ok())
        .or_else(from_name)?;
    cosim_base::process::alive(pid)
}

/// On Windows the owner holds its owner file open and shared with no one, so that
/// opening it fails with a sharing violation while the owner runs; the system closes
/// the handle when the process ends, however it ends (no process id is reused).
#[cfg(windows)]
fn owner_is_alive(folder: &Path) -> Option<bool> {
    const ERROR_SHARING_VIOLATION: i32 = 32;
    match std::fs::File::open(folder.join(OWNER_FILE)) {
        Ok(_) => Some(false),
        Err(e) if e.raw_os_error() == Some(ERROR_SHARING_VIOLATION) => Some(true),
        Err(_) => None,
    }
}

fn refuse(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: refused: {reason}", path.display()))
}

/// What is wrong when the archive's central directory holds a name twice (a file and a
/// folder of one name count as the same), read from the raw records: the ZIP reader
/// keeps only one entry per name, so it cannot tell. None when there is none, or when
/// the directory cannot be read this way (ZIP64: the reader's own checks apply).
fn duplicate_entry(archive: &Path) -> Option<String> {
    use std::io::{Seek, SeekFrom};
    // only the end-of-central-directory record (in the last 64 KiB + 22 bytes) and the
    // central directory are read, never the whole archive
    let mut file = std::fs::File::open(archive).ok()?;
    let length = file.metadata().ok()?.len();
    let tail_length = length.min(22 + 65_535);
    file.seek(SeekFrom::Start(length - tail_length)).ok()?;
    let mut tail = vec![0u8; tail_length as usize];
    file.read_exact(&mut tail).ok()?;
    let u16_in = |bytes: &[u8], i: usize| {
        bytes
            .get(i..i + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
    };
    let u32_in = |bytes: &[u8], i: usize| {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let end = (0..tail.len().saturating_sub(21))
        .rev()
        .find(|i| u32_in(&tail, *i) == Some(0x0605_4b50))?;
    let (count, size, offset) = (
        u16_in(&tail, end + 10)?,
        u32_in(&tail, end + 12)?,
        u32_in(&tail, end + 16)?,
    );
    if offset as u64 + size as u64 > length {
        return None;
    }
    file.seek(SeekFrom::Start(offset as u64)).ok()?;
    let mut directory = vec![0u8; size];
    file.read_exact(&mut directory).ok()?;
    let mut seen = Names::default();
    let mut at = 0;
    for _ in 0..count {
        if u32_in(&directory, at)? != 0x0201_4b50 {
            return None;
        }
        let (name_length, extra, comment) = (
            u16_in(&directory, at + 28)?,
            u16_in(&directory, at + 30)?,
            u16_in(&directory, at + 32)?,
        );
        let name = String::from_utf8_lossy(directory.get(at + 46..at + 46 + name_length)?);
        if let Some(problem) = seen.insert(&name) {
            return Some(problem);
        }
        at += 46 + name_length + extra + comment;
    }
    None
}

/// What makes an entry's name unsafe or unportable, the same on every platform, so that
/// an archive refused on Windows is refused on Linux too: an absolute path (`/x`, `\\x`,
/// `C:...`), a `..` component, a name Windows cannot write (a character of `<>:"|?*` or
/// a control character, a component ending in a dot or a space, a device name such as
/// `NUL` or `COM1.txt`, which Windows opens as the device).
pub fn entry_name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        return Some("has an empty name");
    }
    if name.starts_with(['/', '\\']) || name.as_bytes().get(1) == Some(&b':') {
        return Some("has an absolute path or a '..' component");
    }
    let parts: Vec<&str> = name.split(['/', '\\']).collect();
    if parts.iter().any(|part| *part == "..") {
        return Some("has an absolute path or a '..' component");
    }
    // a trailing separator marks a folder; an empty part elsewhere is a doubled one
    let last = parts.len() - 1;
    for (i, part) in parts.iter().enumerate() {
        if part.is_empty() {
            if i == last {
                continue;
            }
            return Some("has an empty path component");
        }
        if *part == "." {
            continue;
        }
        if part
            .chars()
            .any(|c| c.is_control() || "<>:\"|?*".contains(c))
        {
            return Some("has a character that Windows does not allow in a file name");
        }
        if part.ends_with(['.', ' ']) {
            return Some("has a component ending in a dot or a space, which Windows drops");
        }
        let stem = part
            .split('.')
            .next()
            .unwrap_or("")
            .trim_end()
            .to_ascii_uppercase();
        let device = matches!(stem.as_str(), "CON" | "PRN" | "AUX" | "NUL")
            || (stem.len() == 4
                && (stem.starts_with("COM") || stem.starts_with("LPT"))
                && stem.as_bytes()[3].is_ascii_digit());
        if device {
            return Some("has a Windows device name as a component");
        }
    }
    None
}

/// The name under which an entry would land on any platform: separators as '/', no
/// trailing one, letters folded (Windows and macOS compare names without case), so that
/// two entries that would be one file anywhere count as the same.
fn entry_key(name: &str) -> String {
    name.replace('\\', "/").trim_end_matches('/').to_lowercase()
}

/// The entry names of an archive seen so far, by the file they would be on any platform.
#[derive(Default)]
struct Names(std::collections::HashMap<String, String>);

impl Names {
    /// Take `name`; if an earlier entry would be the same file, say so.
    fn insert(&mut self, name: &str) -> Option<String> {
        let written = name.trim_end_matches('/');
        match self.0.entry(entry_key(name)) {
            std::collections::hash_map::Entry::Vacant(slot) => {
                slot.insert(written.to_string());
                None
            }
            std::collections::hash_map::Entry::Occupied(first) if first.get() == written => {
                Some(format!("the archive has two entries for {written:?}"))
            }
            std::collections::hash_map::Entry::Occupied(first) => Some(format!(
                "the archive has two entries for one file on Windows: {:?} and {written:?}",
                first.get()
            )),
        }
    }
}

/// Unpack `archive` into `into`, refusing entries that would escape it, links, and
/// archives whose unpacked size exceeds `max_bytes`. Nothing is written before every
/// entry has been checked.
pub fn unpack(archive: &Path, into: &Path, max_bytes: u64) -> Result<(), Error> {
    check_input_file(archive)?;
    if let Some(problem) = duplicate_entry(archive) {
        return Err(refuse(archive, problem));
    }
    let file = std::fs::File::open(archive).map_err(|e| io_error(archive, &e))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| refuse(archive, format!("not a ZIP archive ({e})")))?;
    let mut declared: u64 = 0;
    let mut names = Vec::with_capacity(zip.len());
    let mut seen = Names::default();
    for i in 0..zip.len() {
        let entry = zip
            .by_index_raw(i)
            .map_err(|e| refuse(archive, format!("entry {i} is unreadable ({e})")))?;
        let name = entry
            .name()
            .map(|n| n.into_owned())
            .unwrap_or_else(|_| format!("<entry {i} with an undecodable name>"));
        if let Some(problem) = entry_name_problem(&name) {
            return Err(refuse(archive, format!("entry {name:?} {problem}")));
        }
        if entry.enclosed_name().is_none() {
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
        if let Some(problem) = seen.insert(&name) {
            return Err(refuse(archive, problem));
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
            std::fs::create_dir_all(&target).map_err(|e| io_error(&target, &e))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io_error(parent, &e))?;
        }
        let mut entry = zip
            .by_index(i)
            .map_err(|e| refuse(archive, format!("entry {name:?}: {e}")))?;
        let mut out = std::fs::File::create(&target).map_err(|e| io_error(&target, &e))?;
        // the declared sizes may lie: count what is really inflated
        // one byte beyond the limit tells a larger entry; saturating, for a limit of u64::MAX
        let mut limited = (&mut entry).take((max_bytes - written).saturating_add(1));
        let copied = std::io::copy(&mut limited, &mut out).map_err(|e| {
            if e.kind() == std::io::ErrorKind::StorageFull || e.raw_os_error() == Some(28) {
                // the archive is fine: the temporary folder is full
                Error::Input(format!(
                    "{}: no space left while unpacking {} into {} ({e}): free space there, or point TMPDIR at a larger disk",
                    archive.display(),
                    name,
                    into.display()
                ))
            } else {
                refuse(archive, format!("entry {name:?} cannot be unpacked ({e})"))
            }
        })?;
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

/// A private temporary folder for an unpacked archive, marked as this process's and
/// removed on drop, on SIGINT and SIGTERM, and by [`remove_stale_folders`] after a kill.
pub struct PrivateFolder {
    // closed before the folder is removed (fields drop in order)
    _owner: Option<std::fs::File>,
    directory: tempfile::TempDir,
}

impl PrivateFolder {
    pub fn path(&self) -> &Path {
        self.directory.path()
    }
}

/// A new [`PrivateFolder`] under the system's temporary folder.
pub fn private_folder() -> Result<PrivateFolder, Error> {
    // the owner's process id in the name too: a folder made just before a signal, whose
    // owner file was not yet written, is still known as this process's
    let directory = tempfile::Builder::new()
        .prefix(&format!("{FOLDER_PREFIX}{}-", std::process::id()))
        .tempdir()
        .map_err(|e| Error::Input(format!("cannot create a temporary folder: {e}")))?;
    let owner = write_owner_file(&directory.path().join(OWNER_FILE));
    LIVE_FOLDERS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(directory.path().to_path_buf());
    Ok(PrivateFolder {
        _owner: owner,
        directory,
    })
}

#[cfg(not(windows))]
fn write_owner_file(path: &Path) -> Option<std::fs::File> {
    let _ = std::fs::write(path, std::process::id().to_string());
    None
}

#[cfg(windows)]
fn write_owner_file(path: &Path) -> Option<std::fs::File> {
    use std::os::windows::fs::OpenOptionsExt;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .share_mode(0)
        .open(path)
        .ok()?;
    let _ = file.write_all(std::process::id().to_string().as_bytes());
    Some(file)
}

/// The platforms under `<unpacked>/binaries/` with a library named for `identifier`
/// (any of the suffixes `.dll`, `.so`, `.dylib`), sorted.
pub fn platforms_of(unpacked: &Path, identifier: &str) -> Vec<String> {
    let mut platforms: Vec<String> = std::fs::read_dir(unpacked.join("binaries"))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter(|e| {
                    [".dll", ".so", ".dylib"]
                        .iter()
                        .any(|suffix| e.path().join(format!("{identifier}{suffix}")).is_file())
                })
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    platforms.sort();
    platforms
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
    let description = description::parse(&text).map_err(|e| refuse(path, e))?;
    let identifier = &description.co_simulation.model_identifier;
    if !is_c_identifier(identifier) {
        return Err(refuse(
            path,
            format!(
                "modelIdentifier {identifier:?} is not a C identifier (letters, digits and '_', not starting with a digit)"
            ),
        ));
    }
    let platform = if description.is_fmi3() {
        PLATFORM_TUPLE
    } else {
        PLATFORM
    };
    let relative = format!("binaries/{platform}/{identifier}{LIBRARY_SUFFIX}");
    let binary = directory.path().join(&relative);
    let platforms = platforms_of(directory.path(), identifier);
    if !binary.is_file() {
        return Err(refuse(
            path,
            format!(
                "no binary for this platform ({platform}): expected {relative}; {}",
                if platforms.is_empty() {
                    "the FMU has no binary for any platform".to_string()
                } else {
                    format!("the FMU has binaries for {}", platforms.join(", "))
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
    let library = if description.is_fmi3() {
        FmuLibrary::V3(Library3::load(&binary).map_err(|e| refuse(path, e))?)
    } else {
        FmuLibrary::V2(Library::load(&binary).map_err(|e| refuse(path, e))?)
    };
    Ok(LoadedFmu {
        path: path.to_path_buf(),
        description,
        directory: Arc::new(directory),
        library,
        binary: relative,
        platforms,
        configuration: Vec::new(),
        description_text: text.into(),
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

    #[test]
    fn windows_paths_become_the_uris_fmi_prescribes() {
        // FMI 2.0 section 2.1.5: "file:///C:/..." for a drive path
        for (path, uri) in [
            (
                r"C:\Users\a b\Temp\x\resources",
                "file:///C:/Users/a%20b/Temp/x/resources",
            ),
            (r"c:/tmp/#1", "file:///c:/tmp/%231"),
            (r"\\?\C:\Temp\r", "file:///C:/Temp/r"),
            (r"\\server\share\r", "file://server/share/r"),
            (r"\\?\UNC\server\share\r", "file://server/share/r"),
            (r"C:\Temp\x:y", "file:///C:/Temp/x%3Ay"),
        ] {
            assert_eq!(file_uri_of(path, true), uri, "{path}");
        }
        // on Unix a backslash is part of a name
        assert_eq!(file_uri_of(r"/tmp/a\b", false), "file:///tmp/a%5Cb");
    }

    #[test]
    fn each_platform_has_its_binaries_folder() {
        assert_eq!(platform_folder("x86_64", "linux"), "linux64");
        assert_eq!(platform_folder("x86_64", "windows"), "win64");
        assert_eq!(platform_folder("aarch64", "linux"), "aarch64-linux");
        assert_eq!(platform_folder("riscv64", "linux"), "unsupported-platform");
        assert_eq!(
            PLATFORM,
            platform_folder(std::env::consts::ARCH, std::env::consts::OS)
        );
    }

    #[test]
    fn entry_names_are_judged_alike_on_every_platform() {
        for good in [
            "modelDescription.xml",
            "binaries/win64/FesPlant.dll",
            "binaries/",
            "resources/./a.txt",
            "documentation/index.html",
            "resources/CONFIG.txt",
            "resources/COM.txt",
        ] {
            assert_eq!(entry_name_problem(good), None, "{good}");
        }
        for bad in [
            "",
            "/etc/passwd",
            r"\evil",
            r"C:\evil.dll",
            "C:evil",
            "a/../../evil",
            r"a\..\evil",
            "a//b",
            "resources/a:stream",
            "resources/a?b",
            "resources/a\u{1}b",
            "resources/trailing.",
            "resources/trailing ",
            "resources/NUL",
            "resources/con.txt",
            "binaries/COM1.dll",
            "lpt9/x",
        ] {
            assert!(entry_name_problem(bad).is_some(), "{bad:?} accepted");
        }
    }

    #[test]
    fn names_that_are_one_file_on_windows_are_one_entry() {
        assert_eq!(entry_key("Resources/A.txt"), entry_key(r"resources\a.TXT"));
        assert_eq!(entry_key("binaries/"), entry_key("binaries"));
        assert_ne!(entry_key("a/b"), entry_key("a/c"));
    }

    #[test]
    fn an_unpacked_folders_resource_location_is_this_platforms_file_uri() {
        let folder = private_folder().unwrap();
        let uri = file_uri(&folder.path().join("resources"));
        assert!(uri.starts_with("file:///"), "{uri}");
        assert!(!uri.contains('\\'), "{uri}");
        if cfg!(windows) {
            // file:///C:/...: a drive letter after the third slash
            let bytes = uri.as_bytes();
            assert!(
                bytes[8].is_ascii_alphabetic() && bytes[9] == b':' && bytes[10] == b'/',
                "{uri}"
            );
        }
        assert!(uri.ends_with("/resources"), "{uri}");
    }

    #[test]
    fn a_live_owners_folder_is_kept_and_a_dead_owners_is_removed() {
        let live = private_folder().unwrap();
        assert_eq!(owner_is_alive(live.path()), Some(true));
        // a folder whose owner is gone: on Linux a process id that no process has, on
        // Windows an owner file that no process holds open
        let dead = tempfile::Builder::new()
            .prefix(FOLDER_PREFIX)
            .tempdir()
            .unwrap();
        std::fs::write(dead.path().join(OWNER_FILE), "4294967295").unwrap();
        assert_eq!(owner_is_alive(dead.path()), Some(false));
        // and one without an owner file is not ours to judge
        let unowned = tempfile::Builder::new()
            .prefix(FOLDER_PREFIX)
            .tempdir()
            .unwrap();
        assert_eq!(owner_is_alive(unowned.path()), None);
        // one made by a process killed before it wrote its owner file: its name says
        // whose it was (Linux)
        #[cfg(not(windows))]
        let unwritten = {
            let unwritten = tempfile::Builder::new()
                .prefix(&format!("{FOLDER_PREFIX}4294967295-"))
                .tempdir()
                .unwrap();
            assert_eq!(owner_is_alive(unwritten.path()), Some(false));
            unwritten
        };
        assert!(remove_stale_folders() >= 1);
        #[cfg(not(windows))]
        assert!(!unwritten.path().exists());
        assert!(!dead.path().exists());
        assert!(live.path().join(OWNER_FILE).exists() && unowned.path().exists());
        let path = live.path().to_path_buf();
        drop(live);
        assert!(!path.exists(), "a dropped folder is removed");
    }
}
