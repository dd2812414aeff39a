//! The FMI 2.0 co-simulation API, generic over a [`Model`](crate::model::Model).
//!
//! Each public function here is the body of one `fmi2*` export; [`crate::export_fmu!`]
//! generates the `extern "C"` symbols that call them. Every entry:
//! 1. catches panics (a panic never crosses into the host),
//! 2. checks that the component pointer is a live instance of this library (a freed
//!    or foreign pointer gets fmi2Error instead of undefined behaviour),
//! 3. checks the call against the state machine table ([`Function::allowed`]),
//! 4. checks its arguments (null pointers, value references, types, finiteness),
//! 5. logs every error through the environment's logger callback.

mod entry;
mod functions;
mod instance;
mod lifecycle;
mod macros;
mod pointers;
mod snapshots;
mod state;
mod status;
mod variables;

#[allow(unused_imports)]
pub(crate) use entry::*;
pub use functions::*;
pub use instance::ModelInstance;
#[allow(unused_imports)]
pub(crate) use instance::*;
pub(crate) use lifecycle::Run;
pub(crate) use pointers::{slice, slice_mut, text};
pub use snapshots::SNAPSHOT_FORMAT;
pub(crate) use snapshots::{FMI3_STATE_FUNCTIONS, Snapshot, Snapshots};
pub use state::{Function, MachineState};
pub use variables::*;
