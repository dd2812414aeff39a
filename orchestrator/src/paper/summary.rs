//! What each run gives: per-trial metrics (RMSE at the paper's instants, peaks), the
//! configuration, summary.json, and one CSV of signals per scenario.

use super::scenarios::Scenario;
use super::settings::*;
use cosim::Error;
use cosim::master::Recording;
use cosim::metrics;
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Clone, Serialize)]
pub struct TrialSummary {
    pub trial: usize,
    pub rmse: f64,
    pub nrmse: f64,
    pub peak_velocity: f64,
    pub peak_pd_output: f64,
    pub peak_stimulation: f64,
    pub constraint: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ScenarioSummary {
    pub name: String,
    pub mode: String,
    pub feedthrough: Feedthrough,
    #[serde(rename = "L")]
    pub gain: Option<f64>,
    pub update: Option<String>,
    pub constrained: bool,
    pub csv: String,
    pub trials: Vec<TrialSummary>,
    pub velocity_limit: Option<f64>,
    pub initial_constraint: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Configuration {
    pub step: f64,
    pub ordering: String,
    pub feedthrough: Feedthrough,
    pub kp: f64,
    pub kd: f64,
    pub varpi: f64,
    pub lead_discretisation: String,
    pub q_filter: String,
    pub psi: f64,
    pub trials: usize,
    /// the controller's trialDuration (s)
    pub trial_duration: f64,
    pub rmse_instants: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub configuration: Configuration,
    pub scenarios: Vec<ScenarioSummary>,
}

/// The signals of one scenario run, restricted to its complete trials.
pub struct ScenarioRun {
    pub scenario: Scenario,
    pub recording: Recording,
    /// the recording's series, copied out once for the tables and figures
    pub columns: Vec<Vec<f64>>,
    pub rows: usize,
    pub points_per_trial: usize,
}

impl ScenarioRun {
    pub fn column(&self, name: &str) -> &[f64] {
        let i = self
            .recording
            .names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("the paper system records {name}"));
        &self.columns[i][..self.rows]
    }

    /// Rows of trial k (0-based).
    pub fn trial_rows(&self, k: usize) -> std::ops::Range<usize> {
        k * self.points_per_trial..((k + 1) * self.points_per_trial).min(self.rows)
    }
}

pub(crate) fn summarise(run: &ScenarioRun, step: f64) -> ScenarioSummary {
    let trial = run.column("controller.trial");
    let reference = run.column("controller.reference");
    let position = run.column("plant.position");
    // RMSE at the paper's instants t = 0, 0.05, ..., the trial duration of each trial
    let stride = ((PAPER_SAMPLING / step).round() as usize).max(1);
    let keep: Vec<usize> = (0..run.rows)
        .filter(|n| (n % run.points_per_trial) % stride == 0)
        .collect();
    let pick = |c: &[f64]| keep.iter().map(|n| c[*n]).collect::<Vec<f64>>();
    let per_trial = metrics::per_trial(&pick(trial), &pick(reference), &pick(position));
    let velocity = metrics::peaks(trial, run.column("plant.velocity"));
    let pd = metrics::peaks(trial, run.column("controller.pdOutput"));
    let stimulation = metrics::peaks(trial, run.column("controller.stimulation"));
    let applied = run.column("controller.constraintApplied");
    let constraint = run.column("controller.constraint");
    let trials = per_trial
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let first = run.trial_rows(k).start;
            TrialSummary {
                trial: m.trial,
                rmse: m.rmse,
                nrmse: m.nrmse,
                peak_velocity: velocity[k],
                peak_pd_output: pd[k],
                peak_stimulation: stimulation[k],
                constraint: (applied[first] != 0.0).then_some(constraint[first]),
            }
        })
        .collect();
    let last = run.rows - 1;
    let limit = run.column("controller.identifiedVelocityLimit")[last];
    let initial = run.column("controller.initialConstraint")[last];
    ScenarioSummary {
        name: run.scenario.name.clone(),
        mode: run.scenario.mode.name().to_string(),
        feedthrough: run.scenario.feedthrough,
        gain: run.scenario.gain,
        update: run.scenario.update.map(str::to_string),
        constrained: run.scenario.constrained(),
        csv: format!("{}.csv", run.scenario.name),
        trials,
        velocity_limit: (run.scenario.constrained() && limit > 0.0).then_some(limit),
        initial_constraint: (run.scenario.constrained() && initial > 0.0).then_some(initial),
    }
}

pub(crate) fn write_csv(run: &ScenarioRun, path: &Path) -> Result<(), Error> {
    let time = &run.recording.time[..run.rows];
    let sample: Vec<f64> = (0..run.rows)
        .map(|n| (n % run.points_per_trial) as f64)
        .collect();
    let columns: Vec<&[f64]> = vec![
        time,
        run.column("controller.trial"),
        &sample,
        run.column("controller.reference"),
        run.column("plant.position"),
        run.column("plant.velocity"),
        run.column("controller.pdOutput"),
        run.column("controller.stimulation"),
        run.column("controller.learnedOffset"),
        run.column("controller.constraint"),
        run.column("controller.torqueDemand"),
        run.column("plant.torque"),
    ];
    let header = [
        "time",
        "trial",
        "sample",
        "reference",
        "position",
        "velocity",
        "pd_output",
        "stimulation",
        "learned_offset",
        "constraint",
        "torque_demand",
        "torque",
    ];
    cosim::csv::write_columns(path, &header, &columns, false)
}

pub(crate) fn find<'a>(summary: &'a Summary, name: &str) -> &'a ScenarioSummary {
    summary
        .scenarios
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("scenario {name} is run"))
}
