//! `FesPlant`: the paper's plant, muscle and arm-robot in series (eqs 2 to 5.8).
//!
//! * [`arm_robot`]: eq 3 (b_a3 from the anthropometric data of Table 1) and the
//!   arm-robot transfer function of eqs 2 and 4, 1 / ((b_a3 + K_M2) s^2 + K_B2 s).
//! * [`muscle`]: the linearised Hill muscle of eqs 5.7 and 5.8, wn^2 / (s^2 + 2 zeta wn s + wn^2).
//! * [`hill`]: the whole Hill-type muscle of eq 5 (eqs 5.1 to 5.5), the linearisation
//!   of eq 5.6 and the muscle fitness of Riener and Veltink's fatigue model.
//! * [`plant`]: both in series as one state-space model, integrated exactly over each
//!   communication step for a held stimulation (ZOH via the matrix exponential).
//! * [`identification`]: the linear patient fitted to one trial (output error, Levenberg-Marquardt).
//! * [`patient`]: the virtual patient's noisy sensors, voluntary effort and random torque.
//! * [`variables`]: the FMI variable table, the single truth for the modelDescription.
#![forbid(unsafe_code)]

pub mod arm_robot;
pub mod hill;
pub mod hill_identification;
pub mod identification;
pub mod muscle;
pub mod patient;
pub mod plant;
pub mod variables;

pub use plant::FesPlant;

/// The FMU documentation (documentation/index.html), before the generated variable table.
pub const DOCUMENTATION: &str = include_str!("../documentation.html");
