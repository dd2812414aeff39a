//! The master algorithm: a fixed-step co-simulation over [`Slave`]s, which it knows
//! only through this trait (FMUs, or mocks in tests). Connections are resolved once
//! to value references; time is the step index times h, never accumulated.
//!
//! - [`schedule`]: the connections in dependency levels (Gauss-Seidel order);
//! - `batch`: one call per slave and type for the values of a level;
//! - [`execution`]: the run, which reads the observed signals in the same calls as the
//!   exchange where their values are final, and hands each point to [`observer`]s
//!   (the time-series [`observer::Recorder`], per-trial metrics, progress).

mod batch;
pub mod execution;
pub mod observer;
pub mod schedule;
pub mod stop;
#[cfg(test)]
mod tests;

pub use execution::Execution;
pub use observer::{Column, Observed, Observer, Recorder, Recording};
pub use schedule::exchange_order;
pub use stop::{StopFlag, StopReason};

/// The type a value is exchanged as (an Enumeration as an Integer).
pub use fmi_boundary::model::VariableType;

/// A variable of one slave: (slave index, type, value reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VariableRef {
    pub slave: usize,
    pub kind: VariableType,
    pub vr: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SlaveError {
    pub message: String,
}

impl SlaveError {
    /// String values are never exchanged or observed as numbers (refused on loading).
    pub fn strings_are_not_numbers() -> SlaveError {
        SlaveError {
            message: "String variables cannot be exchanged as numbers".into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepResult {
    Completed,
    Discarded { terminate: bool },
}

/// What the master needs of a simulator.
pub trait Slave {
    fn name(&self) -> &str;
    fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError>;
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), SlaveError>;
    fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), SlaveError>;
    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), SlaveError>;
    fn get_boolean(&mut self, vr: &[u32], values: &mut [bool]) -> Result<(), SlaveError>;
    fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), SlaveError>;
    fn do_step(&mut self, time: f64, step: f64) -> Result<StepResult, SlaveError>;
    /// The end of the run (fmi2Terminate), before the slave is freed; a slave that
    /// cannot terminate (it failed) is left to be freed.
    fn terminate(&mut self) {}
    /// Read values of type `kind` as numbers (Booleans as 0 and 1, Enumerations as
    /// Integers): the master's one call per slave and type. A slave may override it to
    /// convert in place of the typed calls' buffers.
    fn get_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.get_real(vrs, out),
            VariableType::Integer | VariableType::Enumeration => {
                let mut values = vec![0; vrs.len()];
                self.get_integer(vrs, &mut values)?;
                for (o, v) in out.iter_mut().zip(&values) {
                    *o = *v as f64;
                }
                Ok(())
            }
            VariableType::Boolean => {
                let mut values = vec![false; vrs.len()];
                self.get_boolean(vrs, &mut values)?;
                for (o, v) in out.iter_mut().zip(&values) {
                    *o = if *v { 1.0 } else { 0.0 };
                }
                Ok(())
            }
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    /// Write numbers to values of type `kind` (Integers truncated toward zero as the
    /// master has always written them, Booleans true when nonzero).
    fn set_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.set_real(vrs, values),
            VariableType::Integer | VariableType::Enumeration => {
                let v: Vec<i32> = values.iter().map(|x| *x as i32).collect();
                self.set_integer(vrs, &v)
            }
            VariableType::Boolean => {
                let v: Vec<bool> = values.iter().map(|x| *x != 0.0).collect();
                self.set_boolean(vrs, &v)
            }
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    /// After a step the slave ended (fmi2Discard with fmi2Terminated): the time it
    /// reached (fmi2GetRealStatus(fmi2LastSuccessfulTime)), where it says.
    fn last_successful_time(&mut self) -> Option<f64> {
        None
    }
}

/// What a connection does to the value on its way (SSP 1.0's transformations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Transformation {
    /// the value as it is
    #[default]
    Identity,
    /// `factor * value + offset` (ssc:LinearTransformation; Real connections)
    Linear { factor: f64, offset: f64 },
    /// a table from the source's value to the destination's
    /// (ssc:BooleanMappingTransformation; Boolean connections)
    BooleanMapping { when_false: bool, when_true: bool },
}

impl Transformation {
    pub fn apply(self, value: f64) -> f64 {
        match self {
            Transformation::Identity => value,
            Transformation::Linear { factor, offset } => factor * value + offset,
            Transformation::BooleanMapping {
                when_false,
                when_true,
            } => {
                let mapped = if value != 0.0 { when_true } else { when_false };
                if mapped { 1.0 } else { 0.0 }
            }
        }
    }

    /// The transformation that applies `self` first, then `then`.
    pub fn and_then(self, then: Transformation) -> Transformation {
        use Transformation::*;
        match (self, then) {
            (Identity, t) | (t, Identity) => t,
            (
                Linear {
                    factor: a,
                    offset: b,
                },
                Linear {
                    factor: c,
                    offset: d,
                },
            ) => Linear {
                factor: c * a,
                offset: c * b + d,
            },
            (
                BooleanMapping {
                    when_false: f1,
                    when_true: t1,
                },
                BooleanMapping {
                    when_false: f2,
                    when_true: t2,
                },
            ) => {
                let second = |v: bool| if v { t2 } else { f2 };
                BooleanMapping {
                    when_false: second(f1),
                    when_true: second(t1),
                }
            }
            // mixed kinds cannot meet: a connection chain has one type
            (first, _) => first,
        }
    }
}

/// A connection from an output to an input, with a label for messages.
#[derive(Debug, Clone)]
pub struct Connection {
    pub from: VariableRef,
    pub to: VariableRef,
    pub label: String,
    pub transformation: Transformation,
}

/// Direct feedthrough inside a slave: `output` depends on `input` at the same point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feedthrough {
    pub input: VariableRef,
    pub output: VariableRef,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ordering {
    /// exchange in dependency order at each communication point (no added delay)
    GaussSeidel,
    /// every input from the outputs read before any input is set at that point
    Jacobi,
}

#[derive(Debug, Clone)]
pub struct RunConfig {
    pub start_time: f64,
    pub step: f64,
    pub steps: u64,
    pub ordering: Ordering,
    /// the communication points, when they are not start + n step (an FMU stepped to
    /// input events): steps + 1 times, increasing
    pub times: Option<Vec<f64>>,
    /// read before every point and every slave's step: a request ends the run as
    /// [`RunEnd::Stopped`] before anything more is exchanged or stepped
    pub stop: Option<StopFlag>,
}

impl RunConfig {
    /// Communication point n.
    pub fn time(&self, n: u64) -> f64 {
        match &self.times {
            Some(t) => t[n as usize],
            None => self.start_time + n as f64 * self.step,
        }
    }
}

/// What paces a run to a clock (the wall clock in [`crate::realtime`]): the master calls
/// it around every communication point, and the algorithm stays free of any clock.
pub trait Pacer {
    /// Before point `n` (at simulated `time`; `next` the next point's, None for the
    /// last): wait until the point is due, returning early when `stop` is requested.
    /// An error stops the run before the point's exchange ([`RunEnd::Stopped`]): a
    /// point that begins too late to be of use sends nothing.
    fn begin_point(
        &mut self,
        n: u64,
        time: f64,
        next: Option<f64>,
        stop: Option<&StopFlag>,
    ) -> Result<(), String>;
    /// After point `n`'s exchange, observers and fmi2DoSteps; `next` is the next
    /// point's simulated time (None after the last point). An error stops the run
    /// ([`RunEnd::Stopped`]).
    fn end_point(&mut self, n: u64, time: f64, next: Option<f64>) -> Result<(), String>;
}

impl RunEnd {
    /// A run that did not reach its end, stopped by the master or failed by a slave:
    /// when, why, and which in words ("was stopped", "failed").
    pub fn cut_short(&self) -> Option<(f64, &str, &'static str)> {
        match self {
            RunEnd::Stopped { time, message } => Some((*time, message, "was stopped")),
            RunEnd::Failed { time, message } => Some((*time, message, "failed")),
            RunEnd::Completed | RunEnd::Terminated { .. } => None,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    Completed,
    /// the master stopped the run (a real-time overrun under `--on-overrun stop`, a
    /// stop request such as a signal); the FMUs are in no error state: they get their
    /// safe inputs and fmi2Terminate
    Stopped {
        time: f64,
        message: String,
    },
    /// a slave asked to terminate (fmi2Discard with fmi2Terminated); the run stops cleanly
    Terminated {
        time: f64,
        slave: String,
    },
    /// a slave failed, or a value became NaN or infinite
    Failed {
        time: f64,
        message: String,
    },
}
