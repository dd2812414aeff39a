//! `fes-ilc`: a general FMI 2.0 co-simulation master, and the paper's experiment on it.
//!
//! Layers, top to bottom: the commands ([`paper`], [`simulate`], [`info`]) ->
//! [`simulation`] (a system description made runnable) -> [`master`] (the fixed-step
//! algorithm over a `Slave` trait, tested with mocks) -> [`archive`] and
//! `fmi_boundary::import` (the only code that touches the FMI C API).
#![forbid(unsafe_code)]

pub mod archive;
pub mod bench;
pub mod csv;
pub mod info;
pub mod limits;
pub mod logging;
pub mod master;
pub mod metrics;
pub mod model_description;
pub mod paper;
pub mod paper_tables;
pub mod plots;
pub mod simulate;
pub mod simulation;
pub mod ssp;
pub mod sweep;
pub mod system;

/// Errors by kind: bad input (exit status 2) or a failed simulation (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Simulation(String),
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            Error::Simulation(_) => 1,
        }
    }
}

/// Write `bytes` to `path` through a sibling file and a rename, so that a reader or a
/// kill never sees half a file.
pub(crate) fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<(), Error> {
    let partial = path.with_extension("partial");
    std::fs::write(&partial, bytes)
        .map_err(|e| Error::Input(format!("{}: {e}", partial.display())))?;
    std::fs::rename(&partial, path).map_err(|e| Error::Input(format!("{}: {e}", path.display())))
}
