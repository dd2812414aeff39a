//! SSP 1.0 system descriptions read ([`mod@read`]: an `.ssp` archive, an `.ssd`, or a
//! folder holding SystemStructure.ssd) into the [`System`](crate::system::System) every
//! run takes, over a namespace-aware XML reader and writer ([`xml`]). Writing an `.ssp`
//! needs a loaded system and lives a floor up (`cosim::ssp::export`).

pub mod read;
pub mod xml;

pub use read::{is_ssp, read};
