//! The controller's configuration, one field per FMI parameter (the variable table in
//! `variables.rs` names them), with its defaults: the paper's where it gives one. Read by
//! the controller and by the model-based laws alike.

use crate::lead_compensator::LeadGains;
use crate::plant_model::PlantModel;
use serde::{Deserialize, Serialize};

/// The most samples a trial may have: trialDuration / communicationStep. The learning
/// memory holds five numbers per sample (about 40 MB at this bound); a larger request is
/// refused at fmi2ExitInitializationMode before anything is allocated.
pub const MAX_SAMPLES_PER_TRIAL: usize = 1_000_000;

/// The most samples a trial may have under a model-based learning law, whose lifted
/// model holds three N x N matrices (and the norm-optimal gain one more): 2001 samples
/// is 128 MB.
pub const MAX_SAMPLES_MODEL_BASED: usize = 2001;

/// The controller's configuration: one field per FMI parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    /// 0 PD only, 1 PD + P-ILC, 2 PD + P-ILC + learning velocity constraint
    pub mode: i32,
    pub gains: LeadGains,
    /// 0 bilinear (Tustin), 1 exact zero-order hold
    pub lead_discretisation: i32,
    pub learning_gain: f64,
    /// 0 none, 1 causal low-pass, 2 zero-phase low-pass
    pub q_filter: i32,
    pub q_cutoff: f64,
    pub phase_lead: i32,
    /// 0 peak, 1 paper
    pub constraint_update: i32,
    pub psi: f64,
    /// r_max given by the user (m/s); 0 identifies it in trial 0
    pub velocity_limit: f64,
    /// V_0 given by the user; 0 identifies it in trial 0
    pub initial_constraint: f64,
    pub max_stimulation: f64,
    pub trial_duration: f64,
    pub communication_step: f64,
    pub start_x: f64,
    pub start_y: f64,
    pub end_x: f64,
    pub end_y: f64,
    /// 0 ramp (constant velocity), 1 minimum jerk
    pub reference_profile: i32,
    /// 0 direct, 1 predicted, 2 delayed ([`Feedthrough`])
    pub feedthrough: i32,
    /// the controller's nominal model of the plant, for the predicted feedthrough and
    /// the model-based learning laws
    pub plant_model: PlantModel,
    /// 0 P-ILC (eq 10), 1 norm-optimal, 2 gradient, 3 constrained norm-optimal ([`Law`])
    pub learning_law: i32,
    /// the model-based laws' weights and gradient step
    pub weights: Weights,
    /// the inverse-dynamics linearisation of eq 5.6 after SAT, with the nominal model's
    /// Hill parameters (`plantModel.*`): `stimulation` is then the pulse width for the
    /// Hill muscle, and `torqueDemand` the W_PD it stands for
    pub linearisation: bool,
    /// the rest after each trial's reset step (s): no stimulation, the arm held at rest
    pub rest_duration: f64,
    /// the wall-clock time a constrained update may take before it is left for the next
    /// trial (s); 0: none, the counted work budget only (results the same on every
    /// machine)
    pub update_deadline: f64,
    /// the RMS of the multisine added to the first trial's torque demand, so that the
    /// trial identifies the patient (0: none, the paper's trial 1)
    pub identification_excitation: f64,
    /// identify the patient from trial 0 (published at the end of trial 1)
    pub identify_patient: bool,
    /// learningModel 1: the update at the end of trial k uses the fit of the trials up to
    /// k (waited for), not the one of the trials up to k - 1
    #[serde(default)]
    pub fit_before_update: bool,
    /// the multisine's lowest frequency (rad/s)
    pub excitation_lowest_frequency: f64,
    /// the measured |velocity| (m/s) above which the excitation stops for the rest of
    /// the first trial
    pub excitation_velocity_limit: f64,
    /// the measured |velocity| (m/s) above which the stimulation stops for the rest of
    /// the run, in any trial (0: never; the default, the paper's controller)
    #[serde(default)]
    pub velocity_stop_limit: f64,
    /// the model-based laws' model: 0 the nominal one (`plantModel.*`), 1 the patient
    /// identified from the trials and fitted again after every trial
    /// ([`crate::patient_model`])
    #[serde(default)]
    pub learning_model: i32,
    /// FMI 3.0 `samplesPerTrial`, where the importer set it (it must then equal
    /// trialDuration / communicationStep + 1); None: derived from those two
    #[serde(default)]
    pub samples_per_trial: Option<u64>,
    /// FMI 3.0 `initialLearnedOffset`: U_0 over the trial's samples (a previous
    /// session's learned offset); empty: zeros
    #[serde(default)]
    pub initial_learned_offset: Vec<f64>,
    /// FMI 3.0 `initialConstraintProfile`: V_0 over the trial's samples (a previous
    /// session's constraint); empty or all zeros: none (identified in trial 0, or
    /// initialConstraintGiven)
    #[serde(default)]
    pub initial_constraint_profile: Vec<f64>,
}

/// The samples per trial that trialDuration and communicationStep give (0 when they
/// give none: a bad value, refused at initialisation).
pub fn derived_samples(p: &Parameters) -> u64 {
    let ratio = p.trial_duration / p.communication_step;
    if ratio.is_finite() && ratio >= 0.5 && ratio <= MAX_SAMPLES_PER_TRIAL as f64 {
        ratio.round() as u64 + 1
    } else {
        0
    }
}

/// When `stimulation` is computed, and so whether it depends on the inputs set at the
/// same communication point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedthrough {
    /// From the position at the same communication point: the paper's loop, in a master
    /// that orders the exchange by the declared dependencies (Gauss-Seidel).
    Direct,
    /// At the end of fmi2DoStep, from the inputs of the step's start and a one-step
    /// prediction of the position by the controller's nominal plant model.
    Predicted,
    /// At the end of fmi2DoStep, the output computed from the inputs of the step's start:
    /// a one-sample computation delay.
    Delayed,
}

impl Feedthrough {
    pub fn from_index(index: i32) -> Feedthrough {
        match index {
            1 => Feedthrough::Predicted,
            2 => Feedthrough::Delayed,
            _ => Feedthrough::Direct,
        }
    }
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            mode: 2,
            gains: LeadGains::default(),
            lead_discretisation: 0,
            learning_gain: 0.1,
            q_filter: 0,
            q_cutoff: 0.4,
            phase_lead: 0,
            constraint_update: 0,
            psi: 10.0,
            velocity_limit: 0.0,
            initial_constraint: 0.0,
            max_stimulation: 5.0,
            trial_duration: 10.0,
            communication_step: 0.05,
            start_x: 0.0,
            start_y: 0.1,
            end_x: 0.2,
            end_y: 0.3,
            reference_profile: 0,
            feedthrough: 0,
            plant_model: PlantModel::default(),
            learning_law: 0,
            weights: Weights::default(),
            linearisation: false,
            rest_duration: 0.0,
            update_deadline: 0.0,
            identification_excitation: 0.0,
            identify_patient: false,
            fit_before_update: false,
            excitation_lowest_frequency: 0.5,
            excitation_velocity_limit: 0.1,
            velocity_stop_limit: 0.0,
            learning_model: 0,
            samples_per_trial: None,
            initial_learned_offset: Vec::new(),
            initial_constraint_profile: Vec::new(),
        }
    }
}

/// The weights and step of the model-based laws.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// q: weight of the next trial's tracking error
    pub error: f64,
    /// r: weight of the change of the learned offset
    pub change: f64,
    /// s: weight of the change of the stimulation
    pub stimulation_change: f64,
    /// beta: the gradient law's step
    pub gradient_step: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            error: 1.0,
            change: 1e-5,
            stimulation_change: 1e-4,
            gradient_step: 1.0,
        }
    }
}
