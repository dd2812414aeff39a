//! `fes-ilc`: the paper's experiment (FES + ILC of a rehabilitation robot) on the general
//! FMI 2.0 master of the `cosim` crate: the paper's scenarios, tables, figures and
//! report ([`paper`]), parameter sweeps ([`sweep`]) and the step-cost benchmark
//! ([`bench`], which alone knows the two model crates, for the in-process floor).
#![forbid(unsafe_code)]

pub mod bench;
pub mod bench_real_time;
pub mod convergence;
pub mod identification_study;
pub mod identify;
pub mod logging;
pub mod monitor;
pub mod operator_keys;
pub mod paper;
pub mod paper_tables;
pub mod plots;
pub mod report;
pub mod run;
pub mod session;
pub mod stopping;
pub mod sweep;
pub mod terminal;

pub use cosim::{Error, write_atomically};
