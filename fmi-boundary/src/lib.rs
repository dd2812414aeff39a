//! The FMI 2.0 C boundary of the project, in one crate.
//!
//! * [`model`]: the small pure-Rust trait a co-simulation model implements, and its
//!   variable table (the single source of truth for names, value references,
//!   causality, variability, start values and units).
//! * [`description`]: modelDescription.xml generated from that table.
//! * [`export`]: every `fmi2*` function of the co-simulation API, generic over a
//!   [`model::Model`], with the state machine, argument checks, logging through the
//!   environment's logger callback and `catch_unwind` at each entry. An FMU crate
//!   exports them with one line: [`export_fmu!`].
//! * [`import`]: loading an FMU's shared library and calling it, for a master.
//!
//! Model crates and the orchestrator forbid `unsafe`; it is confined here.

pub mod description;
pub mod export;
pub mod export3;
#[cfg(feature = "import")]
pub mod import;
#[cfg(feature = "import")]
pub mod import3;
pub mod model;
mod registry;

pub use fmi_sys::fmi2 as sys;
pub use fmi_sys::fmi3 as sys3;
