//! `FesController`: the paper's controller (sections 3.3.1 to 3.3.3, Fig. 16) and task.
//!
//! * [`reference`]: the straight task line of eqs 20 to 22 and its time profile.
//! * [`lead_compensator`]: the feedback lead/PD of eqs 6 to 8, discretised at h.
//! * [`learning`]: the P-ILC update of eq 10 with its Q filter (eq 13) and phase lead.
//! * [`lifted`]: the lifted model of the nominal loop and the model-based learning
//!   laws (norm-optimal, gradient, constrained norm-optimal).
//! * [`active_set`]: the constrained law's QP solver (dual active set, H factored once).
//! * [`velocity_constraint`]: the learning velocity constraint, eqs 15 to 19.
//! * [`excitation`]: the first trial's multisine for identifying the patient.
//! * [`patient_identification`]: the patient identified from the first trial by the controller itself.
//! * [`patient_model`]: learning with the patient at hand (`learningModel`): the laws'
//!   model identified from the trials and fitted again after every one.
//! * [`plant_model`]: the controller's nominal plant model and its one-step position
//!   prediction (the `predicted` feedthrough, for masters of any ordering).
//! * [`closed_loop`]: the pair stepped in process (tests and the benchmark's floor).
//! * [`controller`]: the trial sequencing that ties them together as one FMU.
//! * [`variables`]: the FMI variable table.
#![forbid(unsafe_code)]

pub mod active_set;
pub mod closed_loop;
pub mod controller;
pub mod excitation;
pub mod lead_compensator;
pub mod learning;
pub mod lifted;
pub mod parameters;
pub mod patient_identification;
pub mod patient_model;
pub mod plant_model;
pub mod reference;
pub mod variables;
pub mod velocity_constraint;

pub use controller::FesController;

/// The FMU documentation (documentation/index.html), before the generated variable table.
pub const DOCUMENTATION: &str = include_str!("../documentation.html");
