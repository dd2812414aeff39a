//! Trial sequencing: one FMU runs PD, P-ILC and the velocity constraint over
//! repeated trials (reset-test-run) at a fixed communication step.
//!
//! A trial is `trialDuration + h` long: the samples t = 0, h, ..., trialDuration
//! (S + 1 of them, S = trialDuration / h), the last of which starts a step in which
//! `resetPlant` is raised and the plant returns to rest. At the end of that step the
//! controller learns (U, V), clears its lead state and starts the next trial. The
//! sample index is derived from the communication point by rounding, never by
//! accumulating time.

use crate::active_set::{ActiveBound, Budget, Status};
use crate::lead_compensator::LeadCompensator;
use crate::learning::{LearningLaw, QFilter};
use crate::lifted::{
    CONSTRAINED_WORK_BUDGET, ConstrainedProblem, Law, ModelBasedLaw, StimulationBounds,
};
pub use crate::parameters::Feedthrough;
use crate::parameters::{
    MAX_SAMPLES_MODEL_BASED, MAX_SAMPLES_PER_TRIAL, Parameters, derived_samples,
};
use crate::patient_identification::{PatientIdentification, Worker, start_of};
use crate::patient_model::{PatientModel, PreviousUpdate, RecordedTrial, without_excitation};
use crate::plant_model::PositionPredictor;
use crate::reference::{Profile, TaskLine};
use crate::velocity_constraint::{UpdateRule, VelocityConstraint};
use fes_plant::identification::TrialData;
use fmi_boundary::model::{DefaultExperiment, Events, Model, StepError, Unit, Variable};
use linear_dynamics::Discretisation;
use serde::{Deserialize, Serialize};

/// Zeros for the array getters of learning that has not happened (as many as a trial
/// may have samples; all-zero, so it costs no file size and no memory until read).
static ZEROS: [f64; MAX_SAMPLES_PER_TRIAL + 1] = [0.0; MAX_SAMPLES_PER_TRIAL + 1];

/// What the controller is running, built from the parameters at fmi2ExitInitializationMode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Runtime {
    pub line: TaskLine,
    pub lead: LeadCompensator,
    pub law: LearningLaw,
    /// communication points per trial: S + 1
    pub samples: usize,
    /// communication points of rest after each trial (restDuration / h)
    pub rest_samples: usize,
    pub step: f64,
    pub start_time: f64,
    /// index of the current communication point since the start
    pub index: u64,
    /// the same point as a trial and a sample in it (`index / period()` and
    /// `index % period()`), kept by [`Runtime::advance`] so that no getter divides
    pub trial_index: u64,
    pub sample_index: usize,
    /// U_k over the trial's samples
    pub offset: Vec<f64>,
    /// e_k, |velocity| and the PD output recorded during the current trial
    pub errors: Vec<f64>,
    pub speeds: Vec<f64>,
    pub pd_outputs: Vec<f64>,
    /// the first trial's excitation was stopped: the measured |velocity| exceeded
    /// excitationVelocityLimit (for the rest of the trial)
    pub excitation_stopped: bool,
    /// the stimulation was stopped for the rest of the run: the measured |velocity|
    /// exceeded velocityStopLimit (at `velocity_stop_time`)
    #[serde(default)]
    pub velocity_stopped: bool,
    #[serde(default)]
    pub velocity_stop_time: f64,
    /// the constraint learner, once its limits are known (set through
    /// [`Runtime::set_constraint`] only)
    pub constraint: Option<VelocityConstraint>,
    /// r_max and V_0 of `constraint` once it exists, 0 before: kept beside it (by
    /// [`Runtime::set_constraint`]) as plain fields for the getters
    pub identified_velocity_limit: f64,
    pub identified_initial_constraint: f64,
    /// r_max given by the user, waiting for V_0 to be identified
    pub pending_limit: Option<f64>,
    pub feedthrough: Feedthrough,
    /// the position predictor (feedthrough predicted only)
    pub predictor: Option<PositionPredictor>,
    /// the PD output for the current communication point, fixed at the end of the
    /// previous fmi2DoStep (feedthrough predicted and delayed)
    pub held_pd_output: f64,
    /// the position and velocity of the previous communication point, which the
    /// linearisation uses under feedthrough predicted and delayed (so that
    /// `stimulation` keeps not depending on the inputs of its own point)
    pub held_measurement: (f64, f64),
    /// the patient identified from the first trial (identifyPatient), its measured
    /// positions recorded while it runs, and the fit's thread (not part of the state)
    pub patient_identification: PatientIdentification,
    pub identification_positions: Vec<f64>,
    #[serde(skip)]
    pub identification_worker: Worker,
    /// the learning law between trials
    pub learning_law: Law,
    /// the stimulation emitted and the (signed) velocity measured during the trial, for
    /// the constrained law
    pub stimulations: Vec<f64>,
    pub velocities: Vec<f64>,
    /// the velocity limit of the constrained law: `velocityLimit`, or the peak |velocity|
    /// of trial 0 (under PD alone: U = 0 there); with learningModel 1, the largest
    /// measured peak of the trials before the first change taken
    pub law_velocity_limit: Option<f64>,
    /// the lifted model and the law's matrices, built at initialisation (and again
    /// after a state restore, from the parameters: they are not part of the state)
    #[serde(skip)]
    pub model_based: Option<Box<ModelBasedLaw>>,
    /// the bounds active at the last solved constrained update: the next one's warm
    /// start (part of the state, so that a restored run solves as the original did)
    #[serde(default)]
    pub constrained_active: Vec<ActiveBound>,
    /// learningModel 1: the patient's model, its fits and the excitation added at each
    /// sample of the current trial (empty otherwise)
    #[serde(default)]
    pub patient_model: PatientModel,
    #[serde(default)]
    pub excitations: Vec<f64>,
    /// learningModel 1: the step of the last update (0: none taken)
    #[serde(default)]
    pub learning_step: f64,
    /// fitBeforeUpdate at the rig: the trial ended, its update waits in the rest for the
    /// fit of the trial (taken by the rest's last point at the latest)
    #[serde(default)]
    pub update_pending: bool,
    /// learningModel 1 behind the linearisation: the torque demands the muscle could
    /// give at each sample (`Outputs::deliverable`), the constrained law's stimulation
    /// bounds
    #[serde(default)]
    pub deliverable_low: Vec<f64>,
    #[serde(default)]
    pub deliverable_high: Vec<f64>,
}

/// Values of the outputs at the current communication point.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Outputs {
    pub reference: f64,
    pub learned_offset: f64,
    pub pd_output: f64,
    /// W_PD: the PD output after SAT and the hard limit
    pub torque_demand: f64,
    pub stimulation: f64,
    pub constraint: f64,
    pub constraint_applied: bool,
    /// the first trial's excitation in torque_demand (after the hard limit)
    pub excitation: f64,
    /// with the linearisation and learningModel 1, the W_PD the controller's own muscle
    /// model says the pulse width sent gives (`HillParameters::delivered`): torque_demand
    /// where the muscle can give it, the nearest it can where not (a muscle cannot
    /// push); else torque_demand
    pub delivered_demand: f64,
    /// with the linearisation and learningModel 1, what the excitation added to
    /// delivered_demand (the delivered demand with it less the one without); else
    /// `excitation`
    pub delivered_excitation: f64,
    /// with the linearisation and learningModel 1, the torque demands the controller's
    /// muscle model can give at this point, from no stimulation to the largest (F_mp,
    /// F_mp + F_ma H_irc(max)); else +-maxStimulation
    pub deliverable: (f64, f64),
}

/// The outputs as the FMI getters read them, computed once per change of the
/// inputs or the state ([`Model::refresh`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CachedOutputs {
    pub outputs: Outputs,
    pub reference_point: (f64, f64),
    pub plant_point: (f64, f64),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FesController {
    pub parameters: Parameters,
    pub position: f64,
    pub velocity: f64,
    /// after an error the stimulation is held at 0 until fmi2Reset
    pub halted: bool,
    pub runtime: Runtime,
    #[serde(skip)]
    pub cached: CachedOutputs,
}

impl Default for FesController {
    fn default() -> Self {
        let parameters = Parameters::default();
        let runtime = Runtime::new(&parameters, 0.0).expect("the default parameters are valid");
        let mut controller = FesController {
            parameters,
            position: 0.0,
            velocity: 0.0,
            halted: false,
            runtime,
            cached: CachedOutputs::default(),
        };
        controller.refresh();
        controller
    }
}

fn initial_or_zeros(values: &[f64], samples: u64) -> &[f64] {
    if values.is_empty() {
        &ZEROS[..(samples as usize).min(ZEROS.len())]
    } else {
        values
    }
}

fn positive(name: &str, value: f64) -> Result<(), String> {
    if value > 0.0 {
        Ok(())
    } else {
        Err(format!("parameter {name} must be > 0, got {value}"))
    }
}

fn non_negative(name: &str, value: f64) -> Result<(), String> {
    if value >= 0.0 {
        Ok(())
    } else {
        Err(format!("parameter {name} must be >= 0, got {value}"))
    }
}

impl Runtime {
    /// The lifted model and the law's matrices, when a model-based law has none (a
    /// state restored from its serialized form): rebuilt from the same parameters.
    fn build_model_based(&mut self, p: &Parameters) -> Result<(), String> {
        if self.learning_law != Law::Proportional && self.model_based.is_none() {
            let q = self.patient_model.parameters(p);
            let built = ModelBasedLaw::new(self.learning_law, &q, self.samples, p.weights)?;
            self.model_based = Some(Box::new(built));
        }
        Ok(())
    }

    /// Check the parameters (naming the offending one) and build the runtime.
    pub fn new(p: &Parameters, start_time: f64) -> Result<Runtime, String> {
        Self::build(p, start_time, true)
    }

    /// As [`Runtime::new`]; without `lifted`, the model-based law's matrices are left to
    /// be built when first needed (for outputs read in Initialization Mode, which do not
    /// depend on them).
    fn build(p: &Parameters, start_time: f64, lifted: bool) -> Result<Runtime, String> {
        positive("trialDuration", p.trial_duration)?;
        positive("communicationStep", p.communication_step)?;
        positive("maxStimulation", p.max_stimulation)?;
        non_negative("psi", p.psi)?;
        non_negative("velocityLimit", p.velocity_limit)?;
        non_negative("initialConstraint", p.initial_constraint)?;
        non_negative("identificationExcitation", p.identification_excitation)?;
        positive("excitationVelocityLimit", p.excitation_velocity_limit)?;
        non_negative("velocityStopLimit", p.velocity_stop_limit)?;
        if !(p.excitation_lowest_frequency > 0.0
            && p.excitation_lowest_frequency < crate::excitation::HIGHEST)
        {
            return Err(format!(
                "parameter excitationLowestFrequency must be above 0 and below {} rad/s, got {}",
                crate::excitation::HIGHEST,
                p.excitation_lowest_frequency
            ));
        }
        if !(p.update_deadline >= 0.0 && p.update_deadline.is_finite()) {
            return Err(format!(
                "parameter updateDeadline must be a finite number >= 0 s, got {}",
                p.update_deadline
            ));
        }
        if p.fit_before_update && p.update_deadline > 0.0 && p.rest_duration == 0.0 {
            return Err(format!(
                "parameter fitBeforeUpdate with updateDeadline = {} s (the rig) needs restDuration > 0: the fit of the trial just ended runs during the rest, the trial never waits for it",
                p.update_deadline
            ));
        }
        if !(p.rest_duration >= 0.0 && p.rest_duration.is_finite()) {
            return Err(format!(
                "parameter restDuration must be >= 0 s, got {}",
                p.rest_duration
            ));
        }
        p.gains.validate()?;
        for (name, value, max) in [
            ("mode", p.mode, 2),
            ("leadDiscretisation", p.lead_discretisation, 1),
            ("qFilter", p.q_filter, 2),
            ("constraintUpdate", p.constraint_update, 1),
            ("referenceProfile", p.reference_profile, 1),
            ("feedthrough", p.feedthrough, 2),
            ("learningLaw", p.learning_law, 3),
            ("learningModel", p.learning_model, 1),
        ] {
            if !(0..=max).contains(&value) {
                return Err(format!(
                    "parameter {name} must be one of 0..={max}, got {value}"
                ));
            }
        }
        let ratio = p.trial_duration / p.communication_step;
        // the per-trial memory (errors, speeds, PD outputs, U and V) is sized by
        // trialDuration / communicationStep: bound it before anything is allocated
        if !(ratio <= MAX_SAMPLES_PER_TRIAL as f64) {
            return Err(format!(
                "parameters trialDuration = {} and communicationStep = {} give {ratio:e} samples per trial; \
                 at most {MAX_SAMPLES_PER_TRIAL} are allowed (the learning memory holds every sample of a trial)",
                p.trial_duration, p.communication_step
            ));
        }
        let intervals = ratio.round();
        if intervals < 1.0 || (ratio - intervals).abs() > 1e-9 * ratio.max(1.0) {
            return Err(format!(
                "parameter communicationStep = {} must divide trialDuration = {} into a whole number of steps",
                p.communication_step, p.trial_duration
            ));
        }
        let samples = intervals as usize + 1;
        let rest_ratio = p.rest_duration / p.communication_step;
        let rest_samples = rest_ratio.round();
        if !(rest_ratio <= MAX_SAMPLES_PER_TRIAL as f64)
            || (rest_ratio - rest_samples).abs() > 1e-9 * rest_ratio.max(1.0)
        {
            return Err(format!(
                "parameter restDuration = {} must be a whole number of communication steps ({}), at most {MAX_SAMPLES_PER_TRIAL}",
                p.rest_duration, p.communication_step
            ));
        }
        let rest_samples = rest_samples as usize;
        if p.phase_lead < 0 {
            return Err(format!(
                "parameter phaseLead must be >= 0, got {}",
                p.phase_lead
            ));
        }
        let law = LearningLaw {
            gain: p.learning_gain,
            q_filter: QFilter::from_index(p.q_filter),
            cutoff: p.q_cutoff,
            phase_lead: p.phase_lead as usize,
        };
        law.validate(samples)?;
        let line = TaskLine {
            start: (p.start_x, p.start_y),
            end: (p.end_x, p.end_y),
            duration: p.trial_duration,
            profile: Profile::from_index(p.reference_profile),
        };
        if !(line.magnitude() > 1e-12) {
            return Err(format!(
                "parameters startX, startY, endX, endY: the start point ({}, {}) equals the end point",
                p.start_x, p.start_y
            ));
        }
        let method = if p.lead_discretisation == 1 {
            Discretisation::ZeroOrderHold
        } else {
            Discretisation::Tustin
        };
        let feedthrough = Feedthrough::from_index(p.feedthrough);
        // the nominal model is checked in every mode, so that a bad value is refused
        // whatever mode is chosen later; the predictor is only built when it is used
        p.plant_model.validate()?;
        let predictor = match feedthrough {
            Feedthrough::Predicted => Some(PositionPredictor::new(
                &p.plant_model,
                p.communication_step,
            )?),
            _ => None,
        };
        let learning_law = Law::from_index(p.learning_law);
        if p.learning_model == 1
            && !(p.mode >= 1 && matches!(learning_law, Law::NormOptimal | Law::Constrained))
        {
            return Err(format!(
                "parameter learningModel = 1 needs mode >= 1 and learningLaw 1 or 3 (the laws built on a lifted model), got mode = {} and learningLaw = {}",
                p.mode, p.learning_law
            ));
        }
        let model_based = if learning_law == Law::Proportional {
            None
        } else {
            if feedthrough == Feedthrough::Delayed {
                return Err(format!(
                    "parameter learningLaw = {} needs feedthrough 0 or 1: its lifted model is the loop without the delay",
                    p.learning_law
                ));
            }
            if samples > MAX_SAMPLES_MODEL_BASED {
                return Err(format!(
                    "parameter learningLaw = {}: trialDuration / communicationStep gives {samples} samples per trial; the lifted model allows at most {MAX_SAMPLES_MODEL_BASED}",
                    p.learning_law
                ));
            }
            if lifted {
                Some(Box::new(ModelBasedLaw::new(
                    learning_law,
                    p,
                    samples,
                    p.weights,
                )?))
            } else {
                None
            }
        };
        if let Some(n) = p.samples_per_trial {
            if n != samples as u64 {
                return Err(format!(
                    "structural parameter samplesPerTrial = {n}, but trialDuration = {} and communicationStep = {} give {samples} samples per trial (trialDuration / communicationStep + 1)",
                    p.trial_duration, p.communication_step
                ));
            }
        }
        for (name, values) in [
            ("initialLearnedOffset", &p.initial_learned_offset),
            ("initialConstraintProfile", &p.initial_constraint_profile),
        ] {
            if !values.is_empty() && values.len() != samples {
                return Err(format!(
                    "parameter {name} has {} values but a trial has {samples} samples (trialDuration / communicationStep + 1)",
                    values.len()
                ));
            }
            if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                return Err(format!(
                    "parameter {name} holds {bad}: expected finite values"
                ));
            }
        }
        if let Some(bad) = p.initial_constraint_profile.iter().find(|v| **v < 0.0) {
            return Err(format!(
                "parameter initialConstraintProfile holds {bad}: a constraint is >= 0"
            ));
        }
        let carried_constraint = p.initial_constraint_profile.iter().any(|v| *v > 0.0);
        if carried_constraint && !(p.velocity_limit > 0.0) {
            return Err(
                "parameter initialConstraintProfile is given, so velocityLimit must be too (> 0 m/s: the identifiedVelocityLimit of the session the profile comes from)"
                    .into(),
            );
        }
        let rule = UpdateRule::from_index(p.constraint_update);
        let (constraint, pending_limit) = if carried_constraint {
            // a previous session's constraint, carried on as it was
            let level = p
                .initial_constraint_profile
                .iter()
                .fold(0.0f64, |m, v| m.max(*v));
            let initial = if p.initial_constraint > 0.0 {
                p.initial_constraint
            } else {
                level
            };
            let mut c = VelocityConstraint::new(rule, p.psi, p.velocity_limit, initial, samples);
            c.level = level;
            c.profile.copy_from_slice(&p.initial_constraint_profile);
            (Some(c), None)
        } else {
            match (p.velocity_limit > 0.0, p.initial_constraint > 0.0) {
                (true, true) => (
                    Some(VelocityConstraint::new(
                        rule,
                        p.psi,
                        p.velocity_limit,
                        p.initial_constraint,
                        samples,
                    )),
                    None,
                ),
                (true, false) => (None, Some(p.velocity_limit)),
                _ => (None, None),
            }
        };
        let mut runtime = Runtime {
            line,
            lead: LeadCompensator::new(&p.gains, p.communication_step, method)?,
            law,
            samples,
            rest_samples,
            step: p.communication_step,
            start_time,
            index: 0,
            trial_index: 0,
            sample_index: 0,
            offset: if p.initial_learned_offset.is_empty() {
                vec![0.0; samples]
            } else {
                p.initial_learned_offset.clone()
            },
            errors: vec![0.0; samples],
            speeds: vec![0.0; samples],
            pd_outputs: vec![0.0; samples],
            excitation_stopped: false,
            velocity_stopped: false,
            velocity_stop_time: 0.0,
            constraint: None,
            identified_velocity_limit: 0.0,
            identified_initial_constraint: 0.0,
            pending_limit,
            feedthrough,
            predictor,
            held_pd_output: 0.0,
            held_measurement: (0.0, 0.0),
            patient_identification: PatientIdentification::Waiting,
            identification_positions: Vec::new(),
            identification_worker: Worker::default(),
            learning_law,
            stimulations: vec![0.0; samples],
            velocities: vec![0.0; samples],
            law_velocity_limit: (p.velocity_limit > 0.0).then_some(p.velocity_limit),
            model_based,
            constrained_active: Vec::new(),
            patient_model: PatientModel::default(),
            excitations: if p.learning_model == 1 {
                vec![0.0; samples]
            } else {
                Vec::new()
            },
            learning_step: 0.0,
            update_pending: false,
            deliverable_low: Vec::new(),
            deliverable_high: Vec::new(),
        };
        if p.learning_model == 1 && p.linearisation {
            runtime.deliverable_low = vec![0.0; samples];
            runtime.deliverable_high = vec![0.0; samples];
        }
        if let Some(c) = constraint {
            runtime.set_constraint(c);
        }
        runtime.held_pd_output = runtime.trial_start_pd_output(p.mode >= 1);
        Ok(runtime)
    }

    /// The constraint learner, with its r_max and V_0 kept beside it.
    fn set_constraint(&mut self, c: VelocityConstraint) {
        self.identified_velocity_limit = c.velocity_limit;
        self.identified_initial_constraint = c.initial_constraint;
        self.constraint = Some(c);
    }

    /// The learned offset and the constraint still finite numbers after trial `trial`'s
    /// update (else the run ends: a non-finite memory is not stimulated on).
    fn check_learning_memory(&self, trial: u64) -> Result<(), StepError> {
        let finite = self.offset.iter().all(|v| v.is_finite())
            && self.constraint.as_ref().is_none_or(|c| c.level.is_finite());
        if finite {
            Ok(())
        } else {
            Err(StepError::Error(format!(
                "the learning memory became non-finite at the end of trial {trial}"
            )))
        }
    }

    /// The feedback input r + U - y at sample j for the position y.
    fn feedback_input(&self, j: usize, learns: bool, position: f64) -> f64 {
        let learned_offset = if learns { self.offset[j] } else { 0.0 };
        self.line.along(j as f64 * self.step) + learned_offset - position
    }

    /// The PD output at the first sample of a trial: the plant is at rest at the start
    /// of the line and the lead state is cleared, so it needs no measurement and every
    /// feedthrough gives the direct one.
    fn trial_start_pd_output(&self, learns: bool) -> f64 {
        self.lead.output(self.feedback_input(0, learns, 0.0))
    }

    /// Communication points from one trial's start to the next's.
    pub fn period(&self) -> u64 {
        (self.samples + self.rest_samples) as u64
    }

    pub fn trial(&self) -> u64 {
        self.trial_index
    }

    /// The point's index in its trial: 0 to S the trial, S + 1 onwards the rest.
    pub fn sample(&self) -> usize {
        self.sample_index
    }

    /// On to the next communication point.
    pub fn advance(&mut self) {
        self.index += 1;
        self.sample_index += 1;
        if self.sample_index as u64 == self.period() {
            self.sample_index = 0;
            self.trial_index += 1;
        }
    }

    pub fn is_reset_step(&self) -> bool {
        self.sample() == self.samples - 1
    }

    /// A point of the rest after a trial's reset step.
    pub fn is_resting(&self) -> bool {
        self.sample() >= self.samples
    }

    /// The plant is held at rest: in the reset step and through the rest.
    pub fn holds_plant(&self) -> bool {
        self.sample() >= self.samples - 1
    }
}

impl FesController {
    fn learns(&self) -> bool {
        self.parameters.mode >= 1
    }

    fn constrains(&self) -> bool {
        self.parameters.mode >= 2
    }

    /// The position the controller acts on. At the first sample of every trial the
    /// plant is at rest at the start of the line by construction (the reset step just
    /// ended), so the controller uses 0 there whatever its input holds: a Jacobi
    /// master delivers the post-reset position one step late, and acting on the
    /// previous trial's final position would kick the muscle at every trial start.
    /// With a Gauss-Seidel master the input is exactly 0 there anyway.
    pub fn measured_position(&self) -> f64 {
        if self.runtime.sample() == 0 {
            0.0
        } else {
            self.position
        }
    }

    pub fn measured_velocity(&self) -> f64 {
        if self.runtime.sample() == 0 {
            0.0
        } else {
            self.velocity
        }
    }

    /// The outputs at the current communication point, from the state and the inputs.
    pub fn outputs(&self) -> Outputs {
        let r = &self.runtime;
        let j = r.sample();
        if r.is_resting() {
            // the rest: no stimulation, no learning, the arm held at the line's start
            return Outputs {
                constraint: self.parameters.max_stimulation,
                ..Outputs::default()
            };
        }
        let reference = r.line.along(j as f64 * r.step);
        let learned_offset = if self.learns() { r.offset[j] } else { 0.0 };
        let pd_output = match r.feedthrough {
            Feedthrough::Direct => r
                .lead
                .output(reference + learned_offset - self.measured_position()),
            Feedthrough::Predicted | Feedthrough::Delayed => r.held_pd_output,
        };
        let max = self.parameters.max_stimulation;
        let (saturated, constraint, constraint_applied) = match (&r.constraint, self.constrains()) {
            (Some(c), true) => (c.saturate(pd_output), c.level.min(max), true),
            _ => (pd_output, max, false),
        };
        // the first trial's designed excitation, on top of the PD output after SAT
        let excitation = self.parameters.identification_excitation;
        // it fades as the measured |velocity| nears excitationVelocityLimit, and stops
        // for the rest of the trial once it has been exceeded
        let headroom =
            1.0 - self.measured_velocity().abs() / self.parameters.excitation_velocity_limit;
        let before_excitation = saturated;
        let saturated =
            if excitation > 0.0 && r.trial_index == 0 && !r.excitation_stopped && headroom > 0.0 {
                saturated
                    + excitation
                        * headroom.min(1.0)
                        * crate::excitation::multisine(
                            j as f64 * r.step,
                            r.line.duration,
                            self.parameters.excitation_lowest_frequency,
                        )
            } else {
                saturated
            };
        // The hard limit of the stimulator, whatever the learners did; never NaN. None at
        // all once the velocity stop has tripped, from the very point whose measured
        // |velocity| exceeds velocityStopLimit.
        let stopped = self.velocity_stopped();
        let torque_demand = if self.halted || stopped || !saturated.is_finite() {
            0.0
        } else {
            saturated.clamp(-max, max)
        };
        let added_excitation = if torque_demand == 0.0 || !before_excitation.is_finite() {
            0.0
        } else {
            torque_demand - before_excitation.clamp(-max, max)
        };
        let (stimulation, delivered_demand, delivered_excitation, deliverable) =
            if self.parameters.linearisation && !self.halted && !stopped {
                // eq 5.6 after SAT (Fig 2 then Fig 3): the pulse width, within [0, 1] and
                // the hard limit, that the nominal Hill muscle turns into torque_demand
                let (position, velocity) = match r.feedthrough {
                    Feedthrough::Direct => (self.measured_position(), self.measured_velocity()),
                    Feedthrough::Predicted | Feedthrough::Delayed => r.held_measurement,
                };
                let hill = &self.parameters.plant_model.muscle.hill;
                let pulse_width = |demand: f64| {
                    hill.linearise(demand, position, velocity)
                        .clamp(0.0, max.min(1.0))
                };
                let stimulation = pulse_width(torque_demand);
                if self.parameters.learning_model != 1 {
                    // only learningModel 1 reads what the muscle was given: no work for
                    // it in every other step
                    (stimulation, torque_demand, added_excitation, (-max, max))
                } else {
                    let delivered = hill.delivered(stimulation, position, velocity);
                    let delivered_excitation = if added_excitation == 0.0 {
                        0.0
                    } else {
                        let without = pulse_width(before_excitation.clamp(-max, max));
                        delivered - hill.delivered(without, position, velocity)
                    };
                    let deliverable = (
                        hill.delivered(0.0, position, velocity),
                        hill.delivered(max.min(1.0), position, velocity),
                    );
                    (stimulation, delivered, delivered_excitation, deliverable)
                }
            } else {
                (torque_demand, torque_demand, added_excitation, (-max, max))
            };
        Outputs {
            reference,
            learned_offset,
            pd_output,
            torque_demand,
            stimulation,
            constraint,
            constraint_applied,
            excitation: added_excitation,
            delivered_demand,
            delivered_excitation,
            deliverable,
        }
    }

    /// FMI 3.0 `samplesPerTrial`: as set, else derived from trialDuration and
    /// communicationStep.
    pub fn samples_per_trial(&self) -> u64 {
        self.parameters
            .samples_per_trial
            .unwrap_or_else(|| derived_samples(&self.parameters))
    }

    /// FMI 3.0 `trialLearnedOffset`: U over the samples of the trial in progress (after
    /// a trial's reset step, the one learned for the next).
    pub fn trial_learned_offset(&self) -> &[f64] {
        &self.runtime.offset
    }

    /// FMI 3.0 `trialConstraint`: V over the trial's samples (the peak rule's level at
    /// every sample); zeros until the constraint is known.
    pub fn trial_constraint(&self) -> &[f64] {
        match &self.runtime.constraint {
            Some(c) => &c.profile,
            None => &ZEROS[..self.runtime.samples.min(ZEROS.len())],
        }
    }

    /// FMI 3.0 `initialLearnedOffset` as set, zeros (samplesPerTrial of them) where not.
    pub fn initial_learned_offset(&self) -> &[f64] {
        initial_or_zeros(
            &self.parameters.initial_learned_offset,
            self.samples_per_trial(),
        )
    }

    /// FMI 3.0 `initialConstraintProfile` as set, zeros where not.
    pub fn initial_constraint_profile(&self) -> &[f64] {
        initial_or_zeros(
            &self.parameters.initial_constraint_profile,
            self.samples_per_trial(),
        )
    }

    pub fn identified_velocity_limit(&self) -> f64 {
        self.runtime.identified_velocity_limit
    }

    pub fn identified_initial_constraint(&self) -> f64 {
        self.runtime.identified_initial_constraint
    }

    /// velocityStopped: the velocity stop tripped earlier in the run, or trips on the
    /// measured velocity now (the stimulation is then 0 from this point on).
    pub fn velocity_stopped(&self) -> bool {
        let limit = self.parameters.velocity_stop_limit;
        self.runtime.velocity_stopped
            || (limit > 0.0 && self.measured_velocity().abs() > limit)
            || (limit > 0.0 && !self.measured_velocity().is_finite())
    }

    /// The first point of a trial: the plant is at rest at the line's start.
    fn start_trial(&mut self) {
        let learns = self.learns();
        let r = &mut self.runtime;
        if let Some(p) = r.predictor.as_mut() {
            p.clear();
        }
        r.held_measurement = (0.0, 0.0);
        r.held_pd_output = r.trial_start_pd_output(learns);
    }

    /// The learning update from trial `trial`'s data (at its reset step, or in the rest
    /// that follows, see fitBeforeUpdate): the patient's model published (learningModel
    /// 1), then the law's change to the learned offset.
    fn learn_from_trial(&mut self, trial: u64, events: &mut Events) -> Result<(), StepError> {
        let learns = self.learns();
        let p = &self.parameters;
        let r = &mut self.runtime;
        // learningModel 1: the patient's model published, trial 0's excitation taken out
        // of what is learned from, and the update's step
        let learning_model = p.learning_model == 1 && learns;
        let mut corrected = None;
        let mut step = 1.0;
        let mut excitation = Vec::new();
        if learning_model {
            let deferred = std::mem::take(&mut r.update_pending);
            if p.fit_before_update && !deferred {
                // the fit of the trials up to this one, for this boundary's update
                // (offline: waited for here)
                r.patient_model.begin(p, r.learning_law, r.samples, r.step);
            }
            // waited for offline; at the rig a fit not finished leaves the model in force
            if let Some((message, built)) = r.patient_model.publish(
                p,
                r.learning_law,
                r.samples,
                r.step,
                p.update_deadline == 0.0,
            ) {
                if let Some(built) = built {
                    r.model_based = Some(Box::new(built));
                }
                events.log(|| format!("trial {trial}: {message}"));
                r.patient_identification = match &r.patient_model.current {
                    Some(c) => PatientIdentification::Identified {
                        values: c.start.patient.as_array(),
                        low: c.low,
                        high: c.high,
                    },
                    None => PatientIdentification::Refused(message),
                };
            }
            r.build_model_based(p).map_err(StepError::Error)?;
            excitation = std::mem::replace(&mut r.excitations, vec![0.0; r.samples]);
            let model = r.patient_model.parameters(p);
            if excitation.iter().any(|x| *x != 0.0) {
                match without_excitation(&model, &excitation, &r.errors, &r.stimulations, &r.velocities) {
                    Ok(signals) => corrected = Some(signals),
                    Err(reason) => events.log(|| format!("trial {trial}: the excitation's response could not be taken out, learned from as measured: {reason}")),
                }
            }
            if let Some(m) = &r.model_based {
                let error = corrected.as_ref().map_or(&r.errors, |c| &c.error);
                step = if r.learning_law == Law::Constrained && r.patient_model.current.is_none() {
                    // the constrained law keeps the velocity bound as its model predicts
                    // it; the nominal model may be 50 % off the patient (a light one
                    // moved 3.7 times trial 1's peak after a half step on it), so no
                    // change until a model of the patient is in force
                    0.0
                } else {
                    r.patient_model
                        .step(m, p, error)
                        .unwrap_or(crate::patient_model::CAUTIOUS_STEP)
                };
            }
        }
        if learns {
            match r.learning_law {
                Law::Proportional => r.law.update(&mut r.offset, &r.errors, r.step),
                law => {
                    // built at fmi2SetFMUstate already, unless that failed: reported here
                    r.build_model_based(p).map_err(StepError::Error)?;
                    let (errors, stimulations, velocities) = match &corrected {
                        Some(c) => (&c.error, &c.stimulation, &c.velocity),
                        None => (&r.errors, &r.stimulations, &r.velocities),
                    };
                    let limit = if learning_model
                        && law == Law::Constrained
                        && p.velocity_limit == 0.0
                        && r.offset.iter().all(|u| *u == 0.0)
                    {
                        // learningModel 1, the constrained law, no velocityLimit given: the
                        // bound is the largest measured peak of the trials before its first
                        // change (trial 0 with its excitation, then PD alone: the paper's
                        // r_max), the speeds this patient has moved at before any learned
                        // input. Trial 0's peak with the excitation's response taken out on
                        // the nominal model (50 % off the patient, perhaps) is not one: one
                        // patient's PD-alone trial 1 moved 1.23 times it
                        let measured = r.velocities.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                        r.law_velocity_limit
                            .map_or(measured, |known| known.max(measured))
                    } else {
                        *r.law_velocity_limit.get_or_insert_with(|| {
                            velocities.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                        })
                    };
                    r.law_velocity_limit = Some(limit);
                    if let Some(m) = &r.model_based {
                        let change = if law == Law::Constrained {
                            // the counted work always; a wall-clock deadline where the
                            // system asks for one (the rig: updateDeadline), so that an
                            // offline run's results do not depend on the machine's speed
                            let budget = Budget {
                                work: CONSTRAINED_WORK_BUDGET,
                                deadline: (p.update_deadline > 0.0).then(|| {
                                    std::time::Instant::now()
                                        + std::time::Duration::from_secs_f64(p.update_deadline)
                                }),
                            };
                            let problem = ConstrainedProblem {
                                error: errors,
                                stimulation: stimulations,
                                velocity: velocities,
                                stimulation_limit: p.max_stimulation,
                                velocity_limit: limit,
                            };
                            // behind the linearisation, what the muscle can give
                            let bounds = (learning_model && !r.deliverable_low.is_empty())
                                .then_some(StimulationBounds {
                                    low: &r.deliverable_low,
                                    high: &r.deliverable_high,
                                });
                            let (change, outcome) = m.constrained_change_within(
                                &problem,
                                bounds,
                                &r.constrained_active,
                                budget,
                            );
                            events.log(|| {
                                format!(
                                    "trial {trial}: constrained update {} in {} steps ({} multiply-adds), {} bounds active (velocity limit {limit} m/s)",
                                    match outcome.status {
                                        Status::Solved => "solved",
                                        Status::Infeasible => "infeasible: no change",
                                        Status::BudgetExceeded => "not finished within its budget: no change, left for the next trial",
                                    },
                                    outcome.steps,
                                    outcome.work,
                                    outcome.active.len(),
                                )
                            });
                            if outcome.solved() {
                                r.constrained_active = outcome.active;
                            }
                            change
                        } else {
                            m.change(errors)
                        };
                        if learning_model {
                            // the step scales the change; for the constrained law the
                            // scaled change keeps the bounds (between the change and none)
                            let change = change * step;
                            r.learning_step = if change.iter().all(|d| *d == 0.0) {
                                0.0
                            } else {
                                step
                            };
                            for (u, d) in r.offset.iter_mut().zip(change.iter()) {
                                *u += d;
                            }
                            let taken = r.learning_step > 0.0;
                            events.log(|| {
                                let model = if r.patient_model.current.is_some() {
                                    "the identified model"
                                } else {
                                    "the nominal model, cautious"
                                };
                                if taken {
                                    format!(
                                        "trial {trial}: update taken with step {step:.3} ({model})"
                                    )
                                } else {
                                    format!("trial {trial}: no change taken ({model})")
                                }
                            });
                            r.patient_model.previous = Some(PreviousUpdate {
                                error: r.errors.clone(),
                                excitation: std::mem::take(&mut excitation),
                                change: change.as_slice().to_vec(),
                            });
                        } else {
                            for (u, d) in r.offset.iter_mut().zip(change.iter()) {
                                *u += d;
                            }
                        }
                    }
                }
            }
        }
        if learning_model && !p.fit_before_update {
            r.patient_model.begin(p, r.learning_law, r.samples, r.step);
        }
        Ok(())
    }

    /// End of a trial: learn U and V, clear the lead state.
    fn end_trial(&mut self, events: &mut Events) -> Result<(), StepError> {
        let trial = self.runtime.trial();
        if self.parameters.identify_patient && self.parameters.learning_model == 0 {
            let start = start_of(&self.parameters.plant_model);
            let r = &mut self.runtime;
            match trial {
                0 => {
                    // the points 0 ..= samples - 1 and the steps between them (the last
                    // point's step is this reset step, not fitted)
                    let data = TrialData {
                        step: r.step,
                        stimulation: r.stimulations[..r.samples - 1].to_vec(),
                        position: std::mem::take(&mut r.identification_positions),
                    };
                    r.patient_identification =
                        PatientIdentification::begin(data, start, &r.identification_worker);
                }
                1 => {
                    if let Some(message) = r
                        .patient_identification
                        .publish(start, &r.identification_worker)
                    {
                        events.log(|| format!("trial {trial}: {message}"));
                    }
                }
                _ => {}
            }
        }
        let constrains = self.constrains();
        let learns = self.learns();
        let p = &self.parameters;
        let r = &mut self.runtime;
        if constrains {
            match &mut r.constraint {
                Some(c) => c.update(&r.speeds),
                None => {
                    // trial 0 under PD alone identifies r_max and V_0 (unless given)
                    let peak_speed = r.speeds.iter().fold(0.0f64, |m, v| m.max(*v));
                    let peak_pd = r.pd_outputs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let limit = r.pending_limit.unwrap_or(peak_speed);
                    let initial = if p.initial_constraint > 0.0 {
                        p.initial_constraint
                    } else {
                        peak_pd
                    };
                    let mut c = VelocityConstraint::new(
                        UpdateRule::from_index(p.constraint_update),
                        p.psi,
                        limit,
                        initial,
                        r.samples,
                    );
                    c.update(&r.speeds);
                    events.log(|| format!("trial {trial}: identified velocity limit {limit} m/s and initial constraint {initial}"));
                    r.set_constraint(c);
                }
            }
        }
        let learning_model = p.learning_model == 1 && learns;
        if learning_model {
            record_trial(r, trial, events);
        }
        if learning_model && p.fit_before_update && p.update_deadline > 0.0 {
            // at the rig the fit of this trial runs on its thread during the rest, and
            // the update is taken in the rest once it is finished (at the rest's last
            // point whatever it is, with the model in force): the trial never waits
            r.patient_model.begin(p, r.learning_law, r.samples, r.step);
            r.update_pending = true;
        } else {
            self.learn_from_trial(trial, events)?;
        }
        let r = &mut self.runtime;
        r.lead.clear();
        r.check_learning_memory(trial)?;
        events.log(|| {
            let rmse = (r.errors.iter().map(|e| e * e).sum::<f64>() / r.samples as f64).sqrt();
            format!(
                "trial {trial} done: RMSE {rmse:.6} m, constraint for the next trial {}",
                r.constraint
                    .as_ref()
                    .map_or("none".to_string(), |c| format!("{:.6}", c.level))
            )
        });
        Ok(())
    }
}

/// learningModel 1: trial `trial`'s stimulation and measured positions join the
/// patient's fit (a trial whose stimulation never changed is left out, logged).
fn record_trial(r: &mut Runtime, trial: u64, events: &mut Events) {
    let data = RecordedTrial {
        stimulation: r.stimulations[..r.samples - 1].to_vec(),
        position: std::mem::take(&mut r.identification_positions),
    };
    if !r.patient_model.record(trial, data) {
        events.log(|| format!("trial {trial}: its stimulation never changed (stopped?), left out of the patient's fit"));
    }
}

/// The controller's variable table, the single truth for its modelDescription.
static VARIABLES: &[Variable<FesController>] = crate::variables::variable_table!(FesController);

impl Model for FesController {
    const MODEL_NAME: &'static str = "FesController";
    const MODEL_IDENTIFIER: &'static str = "FesController";
    const DESCRIPTION: &'static str = "Lead/PD feedback (eqs 6-8), P-ILC feed-forward (eq 10) and learning velocity constraint (D-ILC + bounded error algorithm + SAT, eqs 15-19) over repeated trials of a straight-line task (eqs 20-22)";
    const VARIABLE_STEP: bool = false;

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn units() -> &'static [Unit] {
        crate::variables::UNITS
    }

    fn default_experiment() -> DefaultExperiment {
        let p = Parameters::default();
        // 16 trials of trialDuration + h (+ restDuration)
        DefaultExperiment {
            start_time: 0.0,
            stop_time: 16.0 * (p.trial_duration + p.communication_step + p.rest_duration),
            step_size: p.communication_step,
        }
    }

    fn exit_initialization(
        &mut self,
        start_time: f64,
        _stop_time: Option<f64>,
    ) -> Result<(), String> {
        self.runtime = Runtime::new(&self.parameters, start_time)?;
        Ok(())
    }

    fn state_restored(&mut self) {
        // a deserialized state has no lifted model: built here, not in the next trial
        // boundary's fmi2DoStep (where it would take tens of milliseconds); a failure
        // leaves it to that boundary, which reports it
        let _ = self.runtime.build_model_based(&self.parameters);
    }

    fn do_step(&mut self, time: f64, step: f64, events: &mut Events) -> Result<(), StepError> {
        let h = self.runtime.step;
        if (step - h).abs() > 1e-9 * h {
            return Err(StepError::Error(format!(
                "expected communicationStepSize = {h} (parameter communicationStep) but got {step}"
            )));
        }
        let elapsed = (time - self.runtime.start_time) / h;
        let index = elapsed.round();
        if index < 0.0 || (elapsed - index).abs() > 1e-6 || index as u64 != self.runtime.index {
            return Err(StepError::Error(format!(
                "expected the communication point {} (sample {} since the start) but got {time}",
                self.runtime.start_time + self.runtime.index as f64 * h,
                self.runtime.index
            )));
        }
        // the outputs at this point, computed after the last change of the inputs:
        // fmi_boundary::model::Fresh (which the FMI layer and in-process callers use)
        // refreshes them before every step that follows a change
        let out = self.cached.outputs;
        let j = self.runtime.sample();
        if self.runtime.is_resting() {
            let r = &self.runtime;
            // fitBeforeUpdate at the rig: the update waits for the trial's fit, at most
            // until the rest's last point
            if r.update_pending
                && (r.sample() as u64 + 1 == r.period() || r.patient_model.fit_finished())
            {
                let trial = r.trial();
                self.learn_from_trial(trial, events)?;
                self.runtime.check_learning_memory(trial)?;
            }
            let r = &mut self.runtime;
            r.advance();
            if r.sample() == 0 {
                self.start_trial();
            }
            return Ok(());
        }
        let learns = self.learns();
        let (position, velocity) = (self.measured_position(), self.measured_velocity());
        let r = &mut self.runtime;
        r.errors[j] = out.reference - position;
        r.speeds[j] = velocity.abs();
        let learning_model = self.parameters.learning_model == 1;
        if (self.parameters.identify_patient && r.trial_index == 0) || learning_model {
            r.identification_positions.push(position);
        }
        if learning_model {
            r.excitations[j] = out.delivered_excitation;
        }
        if let (Some(low), Some(high)) =
            (r.deliverable_low.get_mut(j), r.deliverable_high.get_mut(j))
        {
            (*low, *high) = out.deliverable;
        }
        if velocity.abs() > self.parameters.excitation_velocity_limit {
            r.excitation_stopped = true;
        }
        let limit = self.parameters.velocity_stop_limit;
        if limit > 0.0 && !r.velocity_stopped && velocity.abs() > limit {
            r.velocity_stopped = true;
            r.velocity_stop_time = time;
            let trial = r.trial_index;
            events.warn(format!(
                "trial {trial}, t = {time} s: the measured |velocity| {} m/s exceeded velocityStopLimit {limit} m/s; the stimulation is stopped for the rest of the run (velocityStopped)",
                velocity.abs()
            ));
        }
        // the lifted model and the predictor are the linear loop: the W_PD it asks for;
        // learningModel 1 behind the linearisation fits and learns from the W_PD the
        // pulse width stood for (a demand below the passive torque was not given)
        r.stimulations[j] = if learning_model {
            out.delivered_demand
        } else {
            out.torque_demand
        };
        r.velocities[j] = velocity;
        r.pd_outputs[j] = out.pd_output;
        let measured_input = out.reference + out.learned_offset - position;
        // the direct PD output for this sample's measurement, before the state moves on
        let measured_pd_output = r.lead.output(measured_input);
        let predicted_position = r
            .predictor
            .as_mut()
            .map(|p| p.predict(position, velocity, out.torque_demand));
        r.held_measurement = (position, velocity);
        r.lead.advance(measured_input);
        // an internal value that leaves the doubles ends the run, it is not stimulated on
        if !r.lead.state.is_finite() {
            return Err(StepError::Error(format!(
                "the lead compensator's state is no longer a finite number (its input was {measured_input}) at sample {j}"
            )));
        }
        if r.is_reset_step() {
            self.end_trial(events)?;
        }
        let r = &mut self.runtime;
        r.advance();
        if r.sample() == 0 {
            self.start_trial();
            return Ok(());
        }
        if r.is_resting() {
            return Ok(());
        }
        if r.feedthrough != Feedthrough::Direct {
            let next = r.sample();
            r.held_pd_output = match (r.feedthrough, predicted_position) {
                (Feedthrough::Predicted, Some(y)) => {
                    r.lead.output(r.feedback_input(next, learns, y))
                }
                _ => measured_pd_output,
            };
        }
        Ok(())
    }

    fn fail_safe(&mut self) {
        self.halted = true;
    }

    /// Outputs read in Initialization Mode follow the parameters just set (the reference
    /// line, the lead's direct term, the limits): the runtime is rebuilt when the
    /// parameters are consistent, and kept as it was while they are not (the error is
    /// then reported, naming the parameter, at fmi2ExitInitializationMode).
    fn parameters_changed(&mut self) {
        if let Ok(runtime) = Runtime::build(&self.parameters, self.runtime.start_time, false) {
            self.runtime = runtime;
        }
    }

    fn refresh(&mut self) {
        let outputs = self.outputs();
        self.cached = CachedOutputs {
            outputs,
            reference_point: self.runtime.line.point(outputs.reference),
            plant_point: self.runtime.line.point(self.position),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The identified r_max and V_0 kept beside the constraint learner equal the
    /// learner's own at every point: identified in trial 0, and given as parameters.
    #[test]
    fn the_kept_limits_are_the_constraint_learners() {
        for (velocity_limit, initial_constraint) in [(0.0, 0.0), (0.3, 2.0)] {
            let (controller, plant) = crate::closed_loop::initialised(|c| {
                c.parameters.mode = 2;
                c.parameters.velocity_limit = velocity_limit;
                c.parameters.initial_constraint = initial_constraint;
            })
            .unwrap();
            let mut known = 0;
            crate::closed_loop::run(
                controller,
                plant,
                crate::closed_loop::Ordering::GaussSeidel,
                3,
                |_, c| {
                    let r = &c.runtime;
                    let learner = r
                        .constraint
                        .as_ref()
                        .map_or((0.0, 0.0), |k| (k.velocity_limit, k.initial_constraint));
                    assert_eq!(
                        (r.identified_velocity_limit, r.identified_initial_constraint),
                        learner
                    );
                    known += usize::from(learner.0 > 0.0);
                },
            )
            .unwrap();
            // known from the start when given, from trial 1 on when identified
            let points = 3 * 201;
            assert_eq!(
                known,
                if velocity_limit > 0.0 {
                    points
                } else {
                    points - 201
                }
            );
        }
    }

    /// The kept trial and sample are the division and remainder of the point's index by
    /// the period, over several periods with a rest and without.
    #[test]
    fn the_kept_trial_and_sample_are_the_index_divided_by_the_period() {
        for rest_duration in [0.0, 0.5] {
            let parameters = Parameters {
                trial_duration: 1.0,
                communication_step: 0.1,
                rest_duration,
                ..Parameters::default()
            };
            let mut runtime = Runtime::new(&parameters, 0.0).unwrap();
            let period = runtime.period();
            assert_eq!(period, 11 + (rest_duration / 0.1).round() as u64);
            for _ in 0..5 * period + 3 {
                assert_eq!(runtime.trial(), runtime.index / period);
                assert_eq!(runtime.sample() as u64, runtime.index % period);
                runtime.advance();
            }
            assert_eq!(runtime.index, 5 * period + 3);
            assert_eq!((runtime.trial(), runtime.sample()), (5, 3));
        }
    }
}
