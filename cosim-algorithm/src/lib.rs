//! `cosim-algorithm`: the master algorithm, a fixed-step co-simulation over [`Slave`]s,
//! which it knows only through that trait (FMUs, or mocks in tests). Connections are
//! resolved once to value references; time is the step index times h, never accumulated.
//! Nothing here loads an FMU or reads a file: the floors above do.
//!
//! - [`slave`]: the trait and its variables; [`connection`]: connections and
//!   feedthrough; [`run`]: the settings, the pacer and how a run ends;
//! - [`schedule`]: the connections in dependency levels (Gauss-Seidel order);
//! - `batch`: one call per slave and type for the values of a level;
//! - [`execution`]: the run, which reads the observed signals in the same calls as the
//!   exchange where their values are final, and hands each point to [`observer`]s
//!   (the time-series [`observer::Recorder`], per-trial [`metrics`], progress).
// no unsafe code: the algorithm calls nothing but the trait
#![forbid(unsafe_code)]

mod batch;
pub mod connection;
pub mod execution;
pub mod metrics;
pub mod observer;
pub mod run;
pub mod schedule;
pub mod slave;
#[cfg(test)]
mod tests;

pub use connection::{Connection, Feedthrough, Transformation};
/// The process-wide request to stop a run (kept on the ground floor, where the errors'
/// exit statuses read it too).
pub use cosim_base::stop::{self, OperatorControl, StopFlag, StopReason};
pub use execution::Execution;
pub use observer::{Column, Observed, Observer, Recorder, Recording};
pub use run::{Ordering, Pacer, RunConfig, RunEnd};
pub use schedule::exchange_order;
pub use slave::{Slave, SlaveError, StepResult, VariableRef, VariableType};
