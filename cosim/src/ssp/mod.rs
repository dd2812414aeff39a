//! SSP 1.0 (System Structure and Parameterization, Modelica Association): systems of
//! FMUs in the format co-simulation tools exchange. [`read`] turns an `.ssp` (or an
//! `.ssd` in a folder) into the [`System`](crate::system::System) every run takes;
//! [`write`] exports a loaded system, FMUs and parameters included.

pub mod read;
pub mod write;
pub mod xml;

pub use read::{is_ssp, read};
pub use write::{Exported, export};
