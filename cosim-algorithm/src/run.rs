//! A run's settings, its pacing to a clock and how it ended.

use cosim_base::stop::StopFlag;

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

/// What paces a run to a clock (the wall clock in `cosim::realtime`): the master calls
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
