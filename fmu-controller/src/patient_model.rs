//! Learning with the patient at hand (`learningModel = 1`): the model-based laws'
//! lifted model built from the patient the controller identifies, fitted again after
//! every trial from the trials so far.
//!
//! The sequence, trial k ending at its reset step:
//! - trial k's stimulation and measured positions join the fit's window (the last
//!   [`FIT_WINDOW`] trials; each trial's learned input is new excitation);
//! - the fit started at the end of trial k - 1 is published: its patient, its 95 %
//!   intervals and the law's matrices rebuilt from that patient (on the fit's thread:
//!   the step only swaps them in). A refused fit keeps the previous model (logged);
//! - the update for trial k + 1 is computed with the model in force, times a step
//!   alpha (below);
//! - the next fit starts on its thread: trial 0 alone by [`identify`] (the first
//!   identification, from the nominal model; where one trial cannot determine every
//!   parameter, the trial refitted as below from the nominal model), later the window by
//!   [`refine`] from the model in force. The refit is a maximum a posteriori estimate:
//!   a log-normal prior about the nominal model ([`PRIOR_LOG_SD`]) holds what the
//!   trials hardly see, an undetermined parameter is kept with its wide interval, and a
//!   fit further than [`PLAUSIBLE_DISTANCE`] prior standard deviations from the nominal
//!   model is refused (a plant the linear model does not describe). The fit has all of
//!   trial k + 1 to finish; the result is the same however long it takes (the fit is
//!   deterministic), so offline runs repeat exactly (they wait for it). At the rig
//!   (updateDeadline > 0) a fit not finished is not waited for: the model in force
//!   stays one more trial, and the trial never waits.
//!
//! The step alpha: before the patient is identified (the update at the end of trial 0,
//! on the nominal model, which may be 50 % wrong) [`CAUTIOUS_STEP`]. Afterwards the
//! share of the error the model can explain: the model predicts this trial's error from
//! the previous trial's and the change taken; what it misses, m, is the non-repeating
//! part of two trials (sensor noise, the random torque) and what is left of the model's
//! error. With floor^2 = mean(m^2) / 2, alpha = 1 - floor^2 / mean(e^2), at least
//! [`LEAST_STEP`]: a full step while the error is far above the floor, small steps near
//! it, so that the noise does not accumulate in the learned offset (with alpha the
//! non-repeating error's variance in the learned offset settles at alpha / (2 - alpha)
//! of the floor's), and a model that predicts badly gets small steps too.
//!
//! The first trial's excitation (identificationExcitation) is not repeated: the error,
//! stimulation and velocity of trial 0 are learned from as the model predicts them
//! without it (the excitation's own response through the loop taken out).

use crate::lifted::{Law, ModelBasedLaw, excitation_response};
use crate::parameters::Parameters;
use crate::patient_identification::{Worker, start_of};
use fes_plant::identification::{
    FitStart, Identification, LinearPatient, PARAMETER_NAMES, PARAMETERS, Prior, Settings,
    TrialData, identify, refine,
};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The trials the refit uses at most (the latest): the fit's cost grows with them.
pub const FIT_WINDOW: usize = 4;
/// The step taken while the model is still the nominal one.
pub const CAUTIOUS_STEP: f64 = 0.5;
/// The least step once identified.
pub const LEAST_STEP: f64 = 0.1;
/// The prior's spread about the nominal model, in ln(parameter): the standard deviation
/// of a parameter uniform within +-50 % of its nominal value is 0.32.
pub const PRIOR_LOG_SD: f64 = 0.35;
/// A fit further than this many prior standard deviations from the nominal model in
/// any parameter (a factor of 2.86) is refused: the population's +-50 % is 2 of them.
pub const PLAUSIBLE_DISTANCE: f64 = 3.0;
/// The measurement noise (m) assumed by a refit that starts from the nominal model (the
/// first identification refused, so no noise model was estimated): the population's.
pub const NOMINAL_POSITION_NOISE: f64 = 0.0005;

/// One trial's data for the fit: `stimulation[k]` held over step k, `position[k]`
/// measured at point k.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedTrial {
    pub stimulation: Vec<f64>,
    pub position: Vec<f64>,
}

/// The model in force.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurrentModel {
    pub start: FitStart,
    /// the 95 % intervals of [inertia, K_B2, wn, zeta]
    pub low: [f64; PARAMETERS],
    pub high: [f64; PARAMETERS],
    /// the trials it was fitted on
    pub first_trial: u64,
    pub last_trial: u64,
}

/// A fit under way: its data (so that a restored state computes it again).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Job {
    pub trial_numbers: Vec<u64>,
    pub trials: Vec<RecordedTrial>,
    pub start: Option<FitStart>,
}

/// What a fit's thread returns: the identification and, from it, the law rebuilt.
pub type FitResult = (
    Result<Identification, String>,
    Option<Result<ModelBasedLaw, String>>,
);

/// The update before the last: the error it learned from (as measured), that trial's
/// excitation and the change taken.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct PreviousUpdate {
    pub error: Vec<f64>,
    pub excitation: Vec<f64>,
    pub change: Vec<f64>,
}

/// The state of learning with the patient at hand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct PatientModel {
    /// (trial number, its data), the latest last
    pub window: VecDeque<(u64, RecordedTrial)>,
    pub current: Option<CurrentModel>,
    pub job: Option<Job>,
    pub previous: Option<PreviousUpdate>,
    /// the trial boundaries whose fit was not finished (the model in force kept)
    #[serde(default)]
    pub not_ready: u64,
    #[serde(skip)]
    pub worker: Worker<FitResult>,
}

/// The controller's parameters with the patient's model in place of the nominal one.
pub fn with_patient(p: &Parameters, patient: &LinearPatient) -> Parameters {
    let mut q = p.clone();
    let (arm_robot, muscle) = patient.models(&p.plant_model.arm_robot, &p.plant_model.muscle);
    q.plant_model.arm_robot = arm_robot;
    q.plant_model.muscle = muscle;
    q
}

/// The refit's settings: the identification's, with the nominal model as a log-normal
/// prior of the population's spread ([`PRIOR_LOG_SD`]) and an undetermined parameter
/// kept with its wide interval (see [`Settings::keep_undetermined`]).
pub fn refit_settings(p: &Parameters) -> Settings {
    Settings {
        keep_undetermined: true,
        prior: Some(Prior {
            centre: start_of(&p.plant_model),
            log_sd: PRIOR_LOG_SD,
        }),
        ..Settings::default()
    }
}

/// The fit of a job and the law rebuilt from its patient.
pub fn compute(job: &Job, p: &Parameters, law: Law, samples: usize, step: f64) -> FitResult {
    let data: Vec<TrialData> = job
        .trials
        .iter()
        .map(|t| TrialData {
            step,
            stimulation: t.stimulation.clone(),
            position: t.position.clone(),
        })
        .collect();
    let fitted = match (&job.start, data.last()) {
        (_, None) => Err("no trial to fit".to_string()),
        // the first identification; where one trial cannot determine every parameter
        // (a stiff, overdamped patient's inertia), the trial fitted from the nominal
        // model with the prior instead
        (None, Some(last)) => identify(last, start_of(&p.plant_model), &Settings::default())
            .or_else(|refused| {
                let nominal = FitStart::nominal(
                    start_of(&p.plant_model),
                    &Settings::default(),
                    NOMINAL_POSITION_NOISE,
                );
                refine(&data, &nominal, &refit_settings(p))
                    .map_err(|e| format!("{refused}; fitted with the prior: {e}"))
            }),
        (Some(start), Some(_)) => refine(&data, start, &refit_settings(p)),
    };
    // a patient outside the population's range is a fit gone wrong (a muscle the
    // linear model cannot hold), not a patient: refused, the model in force kept
    let nominal = start_of(&p.plant_model).as_array();
    let fitted = fitted.and_then(|id| {
        let values = id.patient.as_array();
        for (i, name) in PARAMETER_NAMES.iter().enumerate() {
            let distance = (values[i] / nominal[i]).ln().abs() / PRIOR_LOG_SD;
            if !(distance <= PLAUSIBLE_DISTANCE) {
                return Err(format!(
                    "the fitted {name} {:.4} is {distance:.1} prior standard deviations from the nominal {:.4} (at most {PLAUSIBLE_DISTANCE}): not a patient the population holds, the linear model does not describe this plant",
                    values[i], nominal[i]
                ));
            }
        }
        Ok(id)
    });
    let rebuilt = fitted
        .as_ref()
        .ok()
        .map(|id| ModelBasedLaw::new(law, &with_patient(p, &id.patient), samples, p.weights));
    (fitted, rebuilt)
}

impl PatientModel {
    /// The patient the laws use now (None: the nominal model).
    pub fn patient(&self) -> Option<LinearPatient> {
        self.current.as_ref().map(|c| c.start.patient)
    }

    /// The parameters the law is built from: the current patient's, else the nominal.
    pub fn parameters(&self, p: &Parameters) -> Parameters {
        match self.patient() {
            Some(patient) => with_patient(p, &patient),
            None => p.clone(),
        }
    }

    /// No fit under way, or the one under way is finished (publishing it waits for
    /// nothing).
    pub fn fit_finished(&self) -> bool {
        self.job.is_none() || self.worker.finished()
    }

    /// Trial `trial` is over: keep its data in the window.
    /// A trial whose stimulation never changes (stopped, or halted) tells nothing about
    /// the patient and is left out (returns false).
    pub fn record(&mut self, trial: u64, data: RecordedTrial) -> bool {
        let first = data.stimulation.first().copied().unwrap_or(0.0);
        if data.stimulation.iter().all(|s| *s == first) {
            return false;
        }
        self.window.push_back((trial, data));
        while self.window.len() > FIT_WINDOW {
            self.window.pop_front();
        }
        true
    }

    /// Start the next fit on its thread (unless one is still running): the first
    /// identification (trial 0), else the window refitted from the model in force (from
    /// the nominal model while none was identified).
    pub fn begin(&mut self, p: &Parameters, law: Law, samples: usize, step: f64) {
        if self.window.is_empty() || self.job.is_some() {
            return;
        }
        // the first trial alone by identify; once that was refused, the window refitted
        // from the nominal model (the learned input of the later trials is excitation
        // too, and more trials narrow the intervals)
        let start = match &self.current {
            Some(c) => Some(c.start.clone()),
            None if self.window.len() > 1 => Some(FitStart::nominal(
                start_of(&p.plant_model),
                &Settings::default(),
                NOMINAL_POSITION_NOISE,
            )),
            None => None,
        };
        let job = Job {
            trial_numbers: self.window.iter().map(|(k, _)| *k).collect(),
            trials: self.window.iter().map(|(_, t)| t.clone()).collect(),
            start,
        };
        let (copy, q) = (job.clone(), p.clone());
        self.worker.start("patient model", move || {
            compute(&copy, &q, law, samples, step)
        });
        self.job = Some(job);
    }

    /// Publish the fit under way (waited for; computed here if its thread is gone):
    /// the new model and the law rebuilt from it, or the reason it was refused (the
    /// previous model kept). Returns the log's line, and the law when rebuilt.
    ///
    /// With `wait` false (the rig: updateDeadline > 0) a fit not finished yet is left
    /// running and the model in force kept for one more trial: the trial never waits.
    /// Offline runs wait, so that their results do not depend on the machine's speed.
    pub fn publish(
        &mut self,
        p: &Parameters,
        law: Law,
        samples: usize,
        step: f64,
        wait: bool,
    ) -> Option<(String, Option<ModelBasedLaw>)> {
        if !wait && self.job.is_some() && !self.worker.finished() {
            self.not_ready += 1;
            return Some((
                "the patient's fit is not finished, the model in force is kept for one more trial"
                    .into(),
                None,
            ));
        }
        let job = self.job.take()?;
        let (fitted, rebuilt) = match self.worker.take() {
            Some(result) => result,
            None => compute(&job, p, law, samples, step),
        };
        let first_trial = job.trial_numbers.first().copied().unwrap_or(0);
        let last_trial = job.trial_numbers.last().copied().unwrap_or(0);
        let trials = if job.trial_numbers.len() == 1 {
            format!("trial {last_trial}")
        } else {
            format!(
                "trials {}",
                job.trial_numbers
                    .iter()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let outcome = match (fitted, rebuilt) {
            (Ok(id), Some(Ok(built))) => {
                let text = id
                    .estimates
                    .iter()
                    .map(|e| format!("{} {:.4} [{:.4}, {:.4}]", e.name, e.value, e.low, e.high))
                    .collect::<Vec<_>>()
                    .join(", ");
                self.current = Some(CurrentModel {
                    start: FitStart::from(&id),
                    low: std::array::from_fn(|i| id.estimates[i].low),
                    high: std::array::from_fn(|i| id.estimates[i].high),
                    first_trial,
                    last_trial,
                });
                (
                    format!("the patient's model from {trials}: {text}; the law rebuilt from it"),
                    Some(built),
                )
            }
            (Ok(_), Some(Err(reason))) | (Err(reason), _) => (
                format!(
                    "{trials} did not identify the patient, the model in force is kept: {reason}"
                ),
                None,
            ),
            (Ok(_), None) => (format!("{trials}: no law rebuilt"), None),
        };
        Some(outcome)
    }

    /// The step alpha for the update from trial k's error `error` (see the module).
    pub fn step(&self, law: &ModelBasedLaw, p: &Parameters, error: &[f64]) -> Result<f64, String> {
        let (Some(_), Some(previous)) = (&self.current, &self.previous) else {
            return Ok(CAUTIOUS_STEP);
        };
        let n = error.len();
        let mut predicted = DVector::from_column_slice(&previous.error)
            - &law.model.position * DVector::from_column_slice(&previous.change);
        if previous.excitation.iter().any(|x| *x != 0.0) {
            let response = excitation_response(&self.parameters(p), n, &previous.excitation)?;
            for (e, y) in predicted.iter_mut().zip(&response.position) {
                *e += y;
            }
        }
        let missed: f64 = error
            .iter()
            .zip(predicted.iter())
            .map(|(e, q)| (e - q).powi(2))
            .sum::<f64>()
            / n as f64;
        let energy = error.iter().map(|e| e * e).sum::<f64>() / n as f64;
        if !(energy > 0.0) {
            return Ok(LEAST_STEP);
        }
        Ok((1.0 - 0.5 * missed / energy).clamp(LEAST_STEP, 1.0))
    }
}

/// A trial's error, stimulation and velocity, one value per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialSignals {
    pub error: Vec<f64>,
    pub stimulation: Vec<f64>,
    pub velocity: Vec<f64>,
}

/// Trial k's error, stimulation and velocity as the model predicts them without the
/// trial's excitation: e + y_x, s - s_x, v - v_x for the loop's response (y_x, s_x,
/// v_x) to the excitation alone.
pub fn without_excitation(
    p: &Parameters,
    excitation: &[f64],
    error: &[f64],
    stimulation: &[f64],
    velocity: &[f64],
) -> Result<TrialSignals, String> {
    let response = excitation_response(p, error.len(), excitation)?;
    Ok(TrialSignals {
        error: error
            .iter()
            .zip(&response.position)
            .map(|(e, y)| e + y)
            .collect(),
        stimulation: stimulation
            .iter()
            .zip(&response.stimulation)
            .map(|(s, x)| s - x)
            .collect(),
        velocity: velocity
            .iter()
            .zip(&response.velocity)
            .map(|(v, x)| v - x)
            .collect(),
    })
}
