//! A request from outside the master to stop a run: a signal (SIGINT, SIGTERM, SIGHUP)
//! caught by the program, or any other stop a program wires to it. The master looks at
//! it before every point and before every slave's step, so that no step begins after
//! the request; a run that sees it ends as a fault does (`RunEnd::Stopped` in the algorithm: the
//! safe inputs set and read back, every FMU terminated, the record kept).
//!
//! The flag is only read by the algorithm: who sets it (a signal handler in `fes-ilc`,
//! a test) is the program's business. [`StopFlag::process`] is the one a process's
//! signal handler sets; every run of `cosim::simulation` and `cosim::simulate` reads it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Why a run was asked to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// a signal, by its number (2 SIGINT, 15 SIGTERM, 1 SIGHUP)
    Signal(i32),
    /// the operator at the rig: the live page's stop button or the terminal's stop key
    Operator(OperatorControl),
}

/// Where the operator asked for the stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorControl {
    /// the stop button of the live page (`fes-ilc run --monitor`)
    Page,
    /// the stop key in the terminal `fes-ilc` runs in
    Key,
}

impl StopReason {
    /// The exit status of a process that stopped for this reason (128 + the signal's
    /// number, as a shell reports a process its signal ended; 1 for the operator's
    /// stop, as for a fault).
    pub fn exit_status(self) -> i32 {
        match self {
            StopReason::Signal(n) => 128 + n,
            StopReason::Operator(_) => 1,
        }
    }

    /// The flag's encoding: a signal's number, or a negative code for the operator.
    fn code(self) -> i32 {
        match self {
            StopReason::Signal(n) => n.max(1),
            StopReason::Operator(OperatorControl::Page) => -1,
            StopReason::Operator(OperatorControl::Key) => -2,
        }
    }

    fn of_code(code: i32) -> Option<StopReason> {
        match code {
            0 => None,
            -1 => Some(StopReason::Operator(OperatorControl::Page)),
            -2 => Some(StopReason::Operator(OperatorControl::Key)),
            n => Some(StopReason::Signal(n)),
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Signal(1) => f.write_str("SIGHUP"),
            StopReason::Signal(2) => f.write_str("SIGINT"),
            StopReason::Signal(15) => f.write_str("SIGTERM"),
            StopReason::Signal(n) => write!(f, "signal {n}"),
            StopReason::Operator(OperatorControl::Page) => f.write_str("the operator (page)"),
            StopReason::Operator(OperatorControl::Key) => f.write_str("the operator (key)"),
        }
    }
}

/// A stop request that any thread may set and the master reads (lock-free: a signal
/// handler's thread sets it while the master is inside a step).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicI32>);

static PROCESS: std::sync::OnceLock<StopFlag> = std::sync::OnceLock::new();
static ARMED: AtomicBool = AtomicBool::new(false);

impl StopFlag {
    pub fn new() -> StopFlag {
        StopFlag::default()
    }

    /// The process's flag: what its signal handler sets.
    pub fn process() -> StopFlag {
        PROCESS.get_or_init(StopFlag::new).clone()
    }

    /// Ask the run to stop; true for the first request (later ones keep the first
    /// reason, so that a second signal does not change what is being done).
    pub fn request(&self, reason: StopReason) -> bool {
        self.0
            .compare_exchange(0, reason.code(), Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    }

    /// The request, if any.
    pub fn reason(&self) -> Option<StopReason> {
        StopReason::of_code(self.0.load(Ordering::SeqCst))
    }

    #[inline]
    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::Relaxed) != 0
    }
}

/// While a command that answers the process's flag runs (it stops its run and keeps
/// its record), the signal handler sets the flag instead of ending the process.
pub struct Armed(());

/// Arm the process's flag for the rest of a command ([`Armed`] disarms it when dropped).
pub fn arm() -> Armed {
    ARMED.store(true, Ordering::SeqCst);
    Armed(())
}

/// Whether a command that answers the flag is running.
pub fn armed() -> bool {
    ARMED.load(Ordering::SeqCst)
}

impl Drop for Armed {
    fn drop(&mut self) {
        ARMED.store(false, Ordering::SeqCst);
    }
}
