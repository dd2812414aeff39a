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
//! ```

mod design;
mod execute;
mod figures;
mod spec;
mod store;

pub use execute::*;
pub use figures::*;
pub use spec::*;
pub use store::*;
