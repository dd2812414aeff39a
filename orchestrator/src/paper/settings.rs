//! What the paper's study is: its trials, sampling, options, the signals it reads and
//! the files it writes, shared by the runs, the summary, the figures and the report.

use cosim::master::Ordering;
use serde::Serialize;
use std::path::PathBuf;

/// The instants at which the paper evaluates RMSE (its sampling time).
pub const PAPER_SAMPLING: f64 = 0.05;
pub const TRIALS: usize = 16;

#[derive(Debug, Clone)]
pub struct PaperOptions {
    pub system: PathBuf,
    pub out: PathBuf,
    pub step: f64,
    pub ordering: Ordering,
    pub tables: Option<PathBuf>,
    pub feedthrough: Feedthrough,
    pub progress: bool,
    pub logging_on: bool,
    pub max_unpacked_bytes: u64,
}

/// The controller's `feedthrough` parameter: when `stimulation` is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Feedthrough {
    /// from the position at the same communication point (the paper's loop; needs
    /// dependency (Gauss-Seidel) ordering)
    Direct,
    /// at the end of each step, with a one-step position prediction by the controller's
    /// nominal plant model (ordering-independent)
    Predicted,
    /// at the end of each step, from the step's start: a one-sample computation delay
    /// (ordering-independent)
    Delayed,
}

impl Feedthrough {
    /// The FMU parameter's value.
    pub fn index(self) -> i64 {
        match self {
            Feedthrough::Direct => 0,
            Feedthrough::Predicted => 1,
            Feedthrough::Delayed => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Feedthrough::Direct => "direct",
            Feedthrough::Predicted => "predicted",
            Feedthrough::Delayed => "delayed",
        }
    }
}

/// The signals the report, the CSVs and the figures read.
pub const REQUIRED_SIGNALS: [&str; 15] = [
    "controller.trial",
    "controller.reference",
    "plant.position",
    "plant.velocity",
    "controller.pdOutput",
    "controller.stimulation",
    "controller.learnedOffset",
    "controller.constraint",
    "controller.constraintApplied",
    "controller.identifiedVelocityLimit",
    "controller.initialConstraint",
    "controller.referenceX",
    "controller.referenceY",
    "controller.plantX",
    "controller.plantY",
];

/// The signals the whole muscle's section reads besides: recorded for the paper's runs
/// whether the system records them or not (the system file stays as it is for `run`).
pub const HILL_SIGNALS: [&str; 2] = ["controller.torqueDemand", "plant.torque"];

/// The most samples a trial may have for the report's model-based runs (Table 4b) and
/// convergence analysis: 401 (h = 0.025 s).
pub const MODEL_BASED_SAMPLES: usize = 401;

/// The convergence analysis figure of the report.
pub const CONVERGENCE_FIGURE: &str = "fig16_convergence.svg";

/// The SSP archive of scenario 2 at L = 0.1 that `fes-ilc paper` writes.
pub const PAPER_SSP: &str = "paper.ssp";
