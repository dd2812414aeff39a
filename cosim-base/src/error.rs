//! The errors of the whole master, by kind: bad input (exit status 2), a failed
//! simulation (1), or a run stopped from outside (128 + the signal).

use crate::stop::{StopFlag, StopReason};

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
    Stopped { reason: StopReason, message: String },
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
        match StopFlag::process().reason() {
            Some(reason) => Error::Stopped { reason, message },
            None => Error::Simulation(message),
        }
    }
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
