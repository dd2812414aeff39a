//! `cosim`: a general FMI 2.0 and FMI 3.0 co-simulation master, usable without the paper's
//! application (which lives in the `orchestrator` crate, the `fes-ilc` binary).
//!
//! Layers, top to bottom:
//! - [`simulation`]: a system description made runnable ([`simulation::LoadedSystem`]),
//!   and [`simulate`], one FMU alone as fmpy's `simulate_fmu` runs it;
//! - [`system`] (TOML) and [`ssp`] (SSP 1.0): system descriptions, every error naming
//!   the file, the line and the variable;
//! - [`master`]: the fixed-step algorithm over a [`master::Slave`] trait (FMUs, or mocks
//!   in tests), Gauss-Seidel in dependency order or Jacobi;
//! - [`archive`] and [`model_description`]: opening an FMU, refusing anything unsafe;
//!   `fmi_boundary::import` and `import3` are the only code that touches the FMI C API.
//!
//! ```no_run
//! use cosim::simulation::{LoadedSystem, RunOptions};
//! use cosim::system::System;
//!
//! # fn main() -> Result<(), cosim::Error> {
//! let path = std::path::Path::new("orchestrator/systems/paper.toml");
//! let limit = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES;
//! let loaded = LoadedSystem::load(System::load_any(path, limit)?, limit)?;
//! let result = loaded.run(&RunOptions::default(), |_step| {})?;
//! let position = result.recording.column("plant.position").unwrap();
//! println!("{} points, last position {} m", position.len(), position[position.len() - 1]);
//! # Ok(())
//! # }
//! ```
// unsafe code only where the operating system is called for a real-time run (the
// monotonic clock, absolute sleeps, memory locking, the scheduler: `realtime`)
#![deny(unsafe_code)]

pub mod archive;
pub mod csv;
pub mod info;
pub mod limits;
pub mod master;
pub mod metrics;
pub mod model_description;
pub mod model_description3;
pub mod output;
pub mod process;
pub mod realtime;
pub mod simulate;
pub mod simulation;
pub mod ssp;
pub mod system;

/// Errors by kind: bad input (exit status 2) or a failed simulation (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Simulation(String),
    /// the run was stopped from outside (a signal): its exit status is the reason's
    /// (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP)
    #[error("{message}")]
    Stopped {
        reason: master::StopReason,
        message: String,
    },
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            Error::Simulation(_) => 1,
            Error::Stopped { reason, .. } => reason.exit_status(),
        }
    }

    /// The same error with `suffix` added to its message.
    pub fn with_suffix(self, suffix: &str) -> Error {
        match self {
            Error::Input(m) => Error::Input(m + suffix),
            Error::Simulation(m) => Error::Simulation(m + suffix),
            Error::Stopped { reason, message } => Error::Stopped {
                reason,
                message: message + suffix,
            },
        }
    }

    /// A run's failure as an error: [`Error::Stopped`] when the process was asked to
    /// stop (the message is then the run's own, which names the reason and the point),
    /// otherwise [`Error::Simulation`].
    pub fn of_run(message: String) -> Error {
        match master::StopFlag::process().reason() {
            Some(reason) => Error::Stopped { reason, message },
            None => Error::Simulation(message),
        }
    }
}

/// Write a line to stderr, never failing the command: a closed stderr (`... 2>&1 |
/// true`) must not turn a finished run into a panic.
pub fn say(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.write_all(b"\n");
}

/// An I/O error in the same words on every platform: the operating system's own text
/// differs ("No such file or directory (os error 2)" on Linux, "The system cannot find
/// the file specified. (os error 2)" on Windows), and a message should read alike
/// wherever fes-ilc runs. Kinds without a word of ours keep the system's text.
pub fn io_error_text(e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::NotFound => "no such file or folder".into(),
        ErrorKind::PermissionDenied => "permission denied".into(),
        ErrorKind::AlreadyExists => "already exists".into(),
        ErrorKind::IsADirectory => "is a folder, not a file".into(),
        ErrorKind::NotADirectory => "a part of the path is not a folder".into(),
        _ => e.to_string(),
    }
}

/// A bad-input error for an I/O failure on `path`, in [`io_error_text`]'s words.
pub fn io_error(path: &std::path::Path, e: &std::io::Error) -> Error {
    Error::Input(format!("{}: {}", path.display(), io_error_text(e)))
}

/// The most a text input (a system description, a sweep file, the paper's tables) may
/// hold: far above any real one, far below what would exhaust memory.
pub const MAX_TEXT_INPUT_BYTES: u64 = 64 << 20;

/// Check that `path`, a file the command reads, is a regular file (links followed),
/// before anything is read: a folder, a device (`/dev/zero` never ends) or a FIFO (which
/// blocks) is refused by name. Returns its length.
pub fn check_input_file(path: &std::path::Path) -> Result<u64, Error> {
    let metadata = std::fs::metadata(path).map_err(|e| io_error(path, &e))?;
    if metadata.is_dir() {
        return Err(Error::Input(format!(
            "{}: is a folder, not a file",
            path.display()
        )));
    }
    if !metadata.is_file() {
        return Err(Error::Input(format!(
            "{}: is not a regular file (a device, a FIFO or a socket)",
            path.display()
        )));
    }
    Ok(metadata.len())
}

/// Read an input: a regular file of at most [`MAX_TEXT_INPUT_BYTES`]; `label` names it
/// in the size error (an SSD inside an unpacked archive is named by the archive).
pub fn read_input_bytes(path: &std::path::Path, label: &str) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    let length = check_input_file(path)?;
    let refuse_size = || {
        Error::Input(format!(
            "{label}: is larger than {} MiB, more than any description fes-ilc reads",
            MAX_TEXT_INPUT_BYTES >> 20
        ))
    };
    if length > MAX_TEXT_INPUT_BYTES {
        return Err(refuse_size());
    }
    let file = std::fs::File::open(path).map_err(|e| io_error(path, &e))?;
    let mut bytes = Vec::new();
    // the length may grow while it is read
    file.take(MAX_TEXT_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(path, &e))?;
    if bytes.len() as u64 > MAX_TEXT_INPUT_BYTES {
        return Err(refuse_size());
    }
    Ok(bytes)
}

/// Read a text input: a regular file of at most [`MAX_TEXT_INPUT_BYTES`], in UTF-8.
pub fn read_input_text(path: &std::path::Path) -> Result<String, Error> {
    let bytes = read_input_bytes(path, &path.display().to_string())?;
    String::from_utf8(bytes).map_err(|e| {
        Error::Input(format!(
            "{}: is not UTF-8 text (byte {} is invalid)",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Write `bytes` to `path` whole or not at all, through a partial file of this process
/// and a rename, so that a reader or a kill never sees half a file (see
/// [`output::write_file`]).
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<(), Error> {
    output::write_file(path, bytes)
}
