//! The FMI 2.0 co-simulation API, generic over a [`Model`].
//!
//! Each public function here is the body of one `fmi2*` export; [`crate::export_fmu!`]
//! generates the `extern "C"` symbols that call them. Every entry:
//! 1. catches panics (a panic never crosses into the host),
//! 2. checks that the component pointer is a live instance of this library (a freed
//!    or foreign pointer gets fmi2Error instead of undefined behaviour),
//! 3. checks the call against the state machine table ([`Function::allowed`]),
//! 4. checks its arguments (null pointers, value references, types, finiteness),
//! 5. logs every error through the environment's logger callback.

use crate::model::{
    Access, Causality, Events, Field, Fresh, Model, StepError, Variability, Variable, VariableType,
    non_finite_sign, short_number,
};
use crate::registry;
use crate::sys::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

pub(crate) const OK: fmi2Status = fmi2Status_fmi2OK;
pub(crate) const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub(crate) const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub(crate) const ERROR: fmi2Status = fmi2Status_fmi2Error;

mod entry;
mod functions;
mod instance;
mod macros;
mod snapshots;
mod state;
mod variables;

#[allow(unused_imports)]
pub(crate) use entry::*;
pub use functions::*;
#[allow(unused_imports)]
pub(crate) use instance::*;
pub use instance::{ModelInstance, SNAPSHOT_FORMAT};
pub(crate) use snapshots::Snapshots;
pub use state::{Function, MachineState};
pub use variables::*;
