//! `cosim-system`: a system of FMUs as a user describes it, before anything is loaded:
//! the TOML description ([`system`]), SSP 1.0 ([`ssp`]), the values given to variables
//! ([`value`]) and the name index; every error names the file, the line and the
//! variable. It reads FMU archives (an `.ssp` holds them) through `cosim-fmu`, and
//! gives connections the algorithm's transformations.
#![forbid(unsafe_code)]

pub mod load;
pub mod ssp;
pub mod system;
pub mod value;

pub use system::System;
pub use value::Value;
