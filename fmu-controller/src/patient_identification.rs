//! The patient identified by the controller itself from its first trial
//! (`identifyPatient`), as `fes-ilc identify` does from a record of it.
//!
//! The fit takes about 0.1 s (0.6 s at worst on the study's patients): far more than one
//! step's 5 ms. So the first trial's boundary starts it on a thread of its own and the
//! next boundary (the end of trial 2) publishes it: at the rig the thread has the ten
//! seconds of trial 2, and the result is the same whenever it finishes (the fit is
//! deterministic), published at the same point of every run. An FMU state saved while
//! the fit runs holds its data, not the thread: restored, the fit is computed again at
//! the publication point, with the same result.

use crate::plant_model::PlantModel;
use fes_plant::identification::{Identification, LinearPatient, Settings, TrialData, identify};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Where the controller's own identification stands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum PatientIdentification {
    /// not switched on, or the first trial not over yet
    #[default]
    Waiting,
    /// the first trial's data, being fitted
    Running {
        step: f64,
        stimulation: Vec<f64>,
        position: Vec<f64>,
    },
    /// the estimates [inertia, K_B2, wn, zeta] with their 95 % intervals
    Identified {
        values: [f64; 4],
        low: [f64; 4],
        high: [f64; 4],
    },
    /// the trial could not identify the patient: the previous model is kept
    Refused(String),
}

/// A fit's thread (not part of the FMU state; a clone shares it, and whoever joins it
/// first takes its result, the other computes it again).
pub struct Worker<T = Result<Identification, String>>(Arc<Slot<T>>);

/// The thread's handle. When the last instance holding it goes (fmi2FreeInstance,
/// fmi2Reset), the thread is waited for: no thread of ours outlives its instance, so a
/// host that unloads the library after freeing the instance never unloads code a thread
/// still runs (the wait is at most the fit's time, 0.6 s on the study's patients).
pub struct Slot<T>(Mutex<Option<JoinHandle<T>>>);

impl<T> Drop for Slot<T> {
    fn drop(&mut self) {
        let handle = match self.0.get_mut() {
            Ok(slot) => slot.take(),
            Err(poisoned) => poisoned.into_inner().take(),
        };
        if let Some(handle) = handle {
            let _ = handle.join();
        }
    }
}

impl<T> Default for Worker<T> {
    fn default() -> Self {
        Worker(Arc::new(Slot(Mutex::new(None))))
    }
}

impl<T> Clone for Worker<T> {
    fn clone(&self) -> Self {
        Worker(Arc::clone(&self.0))
    }
}

impl<T> std::fmt::Debug for Worker<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Worker")
    }
}

impl<T> PartialEq for Worker<T> {
    /// The thread is how the result is computed, not what it is.
    fn eq(&self, _other: &Worker<T>) -> bool {
        true
    }
}

impl<T: Send + 'static> Worker<T> {
    /// Run `job` on a thread of its own (named `name`); if no thread can be started, the
    /// result is computed when it is taken.
    pub fn start(&self, name: &str, job: impl FnOnce() -> T + Send + 'static) {
        let handle = std::thread::Builder::new().name(name.into()).spawn(job);
        if let (Ok(handle), Ok(mut slot)) = (handle, self.0.0.lock()) {
            *slot = Some(handle);
        }
    }

    /// Whether taking the result would not wait: the thread is done, or there is none.
    pub fn finished(&self) -> bool {
        match self.0.0.lock() {
            Ok(slot) => slot.as_ref().is_none_or(|h| h.is_finished()),
            Err(_) => true,
        }
    }

    /// The thread's result, waited for; None if there is no thread (a restored state,
    /// or none could be started) or it panicked: the caller computes it again.
    pub fn take(&self) -> Option<T> {
        let handle = self.0.0.lock().ok().and_then(|mut slot| slot.take());
        handle.and_then(|h| h.join().ok())
    }
}

/// The search's start: the controller's nominal model.
pub fn start_of(model: &PlantModel) -> LinearPatient {
    LinearPatient::from_models(&model.arm_robot, &model.muscle)
}

impl PatientIdentification {
    /// The first trial is over: start fitting its data.
    pub fn begin(data: TrialData, start: LinearPatient, worker: &Worker) -> PatientIdentification {
        let copy = data.clone();
        worker.start("patient identification", move || {
            identify(&copy, start, &Settings::default())
        });
        PatientIdentification::Running {
            step: data.step,
            stimulation: data.stimulation,
            position: data.position,
        }
    }

    /// The publication point: the fit's result, waited for if it is still running, or
    /// computed here if the thread is gone (a restored state).
    pub fn publish(&mut self, start: LinearPatient, worker: &Worker) -> Option<String> {
        let PatientIdentification::Running {
            step,
            stimulation,
            position,
        } = self
        else {
            return None;
        };
        let result = match worker.take() {
            Some(result) => result,
            None => identify(
                &TrialData {
                    step: *step,
                    stimulation: stimulation.clone(),
                    position: position.clone(),
                },
                start,
                &Settings::default(),
            ),
        };
        let message = match &result {
            Ok(id) => format!(
                "the patient identified from trial 0: inertia {:.4} [{:.4}, {:.4}] kg.m2, K_B2 {:.4} [{:.4}, {:.4}], wn {:.4} [{:.4}, {:.4}] rad/s, zeta {:.4} [{:.4}, {:.4}]",
                id.estimates[0].value,
                id.estimates[0].low,
                id.estimates[0].high,
                id.estimates[1].value,
                id.estimates[1].low,
                id.estimates[1].high,
                id.estimates[2].value,
                id.estimates[2].low,
                id.estimates[2].high,
                id.estimates[3].value,
                id.estimates[3].low,
                id.estimates[3].high
            ),
            Err(reason) => format!(
                "trial 0 did not identify the patient, the previous model is kept: {reason}"
            ),
        };
        *self = match result {
            Ok(id) => PatientIdentification::Identified {
                values: std::array::from_fn(|i| id.estimates[i].value),
                low: std::array::from_fn(|i| id.estimates[i].low),
                high: std::array::from_fn(|i| id.estimates[i].high),
            },
            Err(reason) => PatientIdentification::Refused(reason),
        };
        Some(message)
    }

    /// identificationStatus: 0 waiting or running, 1 identified, 2 refused.
    pub fn status(&self) -> i32 {
        match self {
            PatientIdentification::Waiting | PatientIdentification::Running { .. } => 0,
            PatientIdentification::Identified { .. } => 1,
            PatientIdentification::Refused(_) => 2,
        }
    }

    /// Parameter `i`'s estimate, low or high end (0 until identified).
    pub fn value(&self, i: usize, which: Bound) -> f64 {
        match self {
            PatientIdentification::Identified { values, low, high } => match which {
                Bound::Estimate => values[i],
                Bound::Low => low[i],
                Bound::High => high[i],
            },
            _ => 0.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    Estimate,
    Low,
    High,
}
