//! The fmi2Status values every entry returns, by their short names.

use crate::sys::*;

pub(crate) const OK: fmi2Status = fmi2Status_fmi2OK;
pub(crate) const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub(crate) const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub(crate) const ERROR: fmi2Status = fmi2Status_fmi2Error;
