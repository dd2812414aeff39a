//! Loading a system description in either format, by what the path is.

use crate::ssp;
use crate::system::System;
use cosim_base::error::Error;
use std::path::Path;

impl System {
    /// Load a system description in either format: SSP 1.0 (an `.ssp` archive, an
    /// `.ssd`, or a folder holding SystemStructure.ssd) or this program's TOML.
    pub fn load_any(path: &Path, max_unpacked_bytes: u64) -> Result<System, Error> {
        if ssp::read::is_ssp(path) {
            ssp::read::read(path, max_unpacked_bytes)
        } else {
            Self::load(path)
        }
    }
}
