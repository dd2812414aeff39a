//! `cosim`: a general FMI 2.0 and FMI 3.0 co-simulation master, usable without the paper's
//! application (which lives in the `orchestrator` crate, the `fes-ilc` binary).
//!
//! The master is five crates, one a floor, each of which Cargo keeps from importing the
//! ones above it (the README's Layout section draws them):
//! - `cosim` (this crate): a system description made runnable
//!   ([`simulation::LoadedSystem`], each FMU as a [`simulation::FmuSlave`]), [`simulate`]
//!   (one FMU alone as fmpy's `simulate_fmu` runs it), [`realtime`] pacing, results
//!   folders written whole ([`output`]), [`csv`], and the SSP export ([`ssp::export`]);
//! - `cosim-system` ([`system`], [`ssp`], [`value`]): system descriptions in TOML and
//!   SSP 1.0, every error naming the file, the line and the variable;
//! - `cosim-algorithm` ([`master`], [`metrics`]): the fixed-step algorithm over a
//!   [`master::Slave`] trait (FMUs, or mocks in tests), Gauss-Seidel in dependency order
//!   or Jacobi, and its observers;
//! - `cosim-fmu` ([`archive`], [`description`], [`limits`], [`info`]): opening an FMU,
//!   refusing anything unsafe; `fmi_boundary::import` and `import3` are the only code
//!   that touches the FMI C API;
//! - `cosim-base`: errors by kind, bounded inputs, files written whole, the stop request.
//!
//! The modules below are those crates' under the names programs use.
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

pub mod csv;
pub mod output;
pub mod realtime;
pub mod simulate;
pub mod simulation;
mod ssp_export;

pub use cosim_algorithm as master;
pub use cosim_algorithm::metrics;
pub use cosim_base::process;
pub use cosim_base::{
    Error, MAX_TEXT_INPUT_BYTES, check_input_file, io_error, io_error_text, read_input_bytes,
    read_input_text, say,
};
pub use cosim_fmu::{archive, description, info, limits};
pub use cosim_system::{system, value};

/// SSP 1.0: reading (`cosim-system`) and writing a loaded system as an `.ssp`.
pub mod ssp {
    pub use crate::ssp_export::{Exported, export};
    pub use cosim_system::ssp::*;
}

/// Write `bytes` to `path` whole or not at all, through a partial file of this process
/// and a rename, so that a reader or a kill never sees half a file.
pub use cosim_base::atomic::write_file as write_atomically;
