//! `fes-ilc sweep`: many full multi-trial runs of one system over a grid or a seeded
//! Monte-Carlo sample of FMU parameters, in parallel, resumable and shardable.
//!
//! ```toml
//! system = "paper.toml"        # relative to this file
//! trials = 16                  # optional: overrides the system's
//!
//! [[grid]]                     # a full grid over every [[grid]] entry (first varies slowest)
//! parameter = "controller.L"
//! range = { from = 0.05, to = 1.0, count = 20 }     # or: values = [0.1, 0.2]
//!
//! [monte_carlo]                # or a seeded Monte-Carlo sample
//! samples = 1000
//! seed = 1
//! [[monte_carlo.parameter]]
//! parameter = "plant.K_B2"
//! distribution = "uniform"     # or "normal"
//! relative = 0.3               # +-30 % of the start value (normal: standard deviation 30 %)
//! # absolute: low = 1.0, high = 2.0 (uniform) or mean = 1.5, sd = 0.1 (normal)
//!
//! [evaluate]                   # optional: what the row's figures are computed on
//! output = "plant.truePosition"         # every RMSE (default: the system's [metrics] output)
//! velocity = "plant.trueVelocity"       # the peak velocity (default: [metrics] velocity)
//! stimulation = "controller.stimulation" # peak_stimulation, the largest |value| of the run
//! target_rmse = 0.002                   # trials_to_target: the first trial at or below it (m)
//! velocity_limit = "controller.velocityBound" # its last value divides peak_velocity_ratio
//!                                       # (default: [metrics] velocity_limit, else trial 1's peak)
//! velocity_from_trial = 3               # the first trial the ratio counts (default 1)
//! ```
//!
//! Each row of sweep.csv gives, after the metrics, `trials_to_target` (empty without a
//! target, `never` when no trial reaches it), `peak_stimulation` (empty without the
//! signal) and `rmse_trial_1` ... `rmse_trial_N`, the RMSE of every trial of the system.

mod design;
mod execute;
mod figures;
mod spec;
mod store;

pub use execute::*;
pub use figures::*;
pub use spec::*;
pub use store::*;
