//! `fes-ilc identify`: the patient's linear model from one recorded trial, written as a
//! parameter file a system includes (patient.toml) and as JSON.

use cosim::Error;
use fes_plant::arm_robot::ArmRobotParameters;
use fes_plant::hill_identification::{HillIdentification, HillPatient, identify_hill};
use fes_plant::identification::{self, Identification, LinearPatient, Settings, TrialData};
use fes_plant::muscle::MuscleParameters;
use std::path::Path;

/// Which columns of the CSV hold what (each the first of its names that the file has,
/// unless given).
#[derive(Debug, Clone, Default)]
pub struct Columns {
    pub stimulation: Option<String>,
    pub position: Option<String>,
    pub trial: Option<String>,
}

const STIMULATION: [&str; 2] = ["controller.stimulation", "stimulation"];
const POSITION: [&str; 2] = ["plant.position", "position"];
const TRIAL: [&str; 2] = ["controller.trial", "trial"];
const RESET: [&str; 3] = ["controller.resetPlant", "plant.reset", "reset"];

/// The trial's data read from a signals.csv: the rows of trial `trial` (1-based) or,
/// when the file holds one trial, all of them.
pub fn read_trial(
    path: &Path,
    columns: &Columns,
    trial: Option<usize>,
) -> Result<(TrialData, usize), Error> {
    let text = cosim::read_input_text(path)?;
    let refuse = |m: String| Error::Input(format!("{}: {m}", path.display()));
    let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| refuse(e.to_string()))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let find = |given: &Option<String>, names: &[&str], what: &str| -> Result<usize, Error> {
        match given {
            Some(name) => header.iter().position(|h| h == name).ok_or_else(|| {
                refuse(format!(
                    "has no column {name} (the {what}); its columns: {}",
                    header.join(", ")
                ))
            }),
            None => names
                .iter()
                .find_map(|n| header.iter().position(|h| h == n))
                .ok_or_else(|| {
                    refuse(format!(
                        "has no {what} column ({}); name it with --{what}",
                        names.join(" or ")
                    ))
                }),
        }
    };
    let time_at = header
        .iter()
        .position(|h| h == "time")
        .ok_or_else(|| refuse("has no time column".into()))?;
    let stimulation_at = find(&columns.stimulation, &STIMULATION, "stimulation")?;
    let position_at = find(&columns.position, &POSITION, "position")?;
    let trial_at = match &columns.trial {
        Some(_) => Some(find(&columns.trial, &TRIAL, "trial")?),
        None => TRIAL
            .iter()
            .find_map(|n| header.iter().position(|h| h == n)),
    };
    let reset_at = RESET
        .iter()
        .find_map(|n| header.iter().position(|h| h == n));
    let mut rows: Vec<(f64, f64, f64, f64, bool)> = Vec::new();
    for (number, record) in reader.records().enumerate() {
        let line = number + 2;
        let record = record.map_err(|e| refuse(format!("line {line}: {e}")))?;
        let number_in = |at: usize, what: &str| -> Result<f64, Error> {
            let field = record.get(at).unwrap_or("").trim();
            match field {
                "true" => Ok(1.0),
                "false" => Ok(0.0),
                _ => field.parse::<f64>().map_err(|_| {
                    refuse(format!("line {line}: the {what} {field:?} is not a number"))
                }),
            }
        };
        let reset = match reset_at {
            Some(at) => number_in(at, "reset")? != 0.0,
            None => false,
        };
        rows.push((
            number_in(time_at, "time")?,
            number_in(stimulation_at, "stimulation")?,
            number_in(position_at, "position")?,
            match trial_at {
                Some(at) => number_in(at, "trial")?,
                None => 0.0,
            },
            reset,
        ));
    }
    if rows.is_empty() {
        return Err(refuse("holds no rows".into()));
    }
    let trials: std::collections::BTreeSet<i64> = rows.iter().map(|r| r.3 as i64).collect();
    let chosen = match trial {
        Some(n) => {
            let index = n as i64 - 1;
            if !trials.contains(&index) {
                return Err(refuse(format!(
                    "has no trial {n} (its trials: {})",
                    trials
                        .iter()
                        .map(|t| (t + 1).to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            index
        }
        None if trials.len() > 1 => {
            return Err(refuse(format!(
                "holds trials {} to {}: a reset inside; choose one with --trial",
                trials.first().map_or(0, |t| t + 1),
                trials.last().map_or(0, |t| t + 1)
            )));
        }
        None => *trials.first().unwrap_or(&0),
    };
    let selected: Vec<&(f64, f64, f64, f64, bool)> =
        rows.iter().filter(|r| r.3 as i64 == chosen).collect();
    // the trial's points must be one run of consecutive rows
    let first = rows.iter().position(|r| r.3 as i64 == chosen).unwrap_or(0);
    if rows[first..first + selected.len()]
        .iter()
        .any(|r| r.3 as i64 != chosen)
    {
        return Err(refuse(format!(
            "trial {} is not one run of rows: another trial's rows lie inside it",
            chosen + 1
        )));
    }
    // a reset raised before the trial's last point returns the arm to rest inside it
    if let Some(k) = selected[..selected.len().saturating_sub(1)]
        .iter()
        .position(|r| r.4)
    {
        return Err(refuse(format!(
            "the reset is raised at t = {} s inside trial {}: the trial does not run from rest to its end",
            selected[k].0,
            chosen + 1
        )));
    }
    if selected.len() < 3 {
        return Err(refuse(format!(
            "trial {} has {} points: too short",
            chosen + 1,
            selected.len()
        )));
    }
    let step = selected[1].0 - selected[0].0;
    if let Some(w) = selected
        .windows(2)
        .find(|w| ((w[1].0 - w[0].0) - step).abs() > 1e-6 * step.abs().max(1e-12))
    {
        return Err(refuse(format!(
            "the time steps are not even: {} s then {} s at t = {} s; identify needs a fixed communication step",
            step,
            w[1].0 - w[0].0,
            w[0].0
        )));
    }
    // the position at each point; the stimulation of each point held over the step after
    // it (the trial's last point's is held over the reset step, which is not fitted)
    let position: Vec<f64> = selected.iter().map(|r| r.2).collect();
    let stimulation: Vec<f64> = selected[..selected.len() - 1].iter().map(|r| r.1).collect();
    Ok((
        TrialData {
            step,
            stimulation,
            position,
        },
        (chosen + 1) as usize,
    ))
}

/// The controller's nominal model as a linear patient: the search's start.
pub fn nominal() -> LinearPatient {
    LinearPatient::from_models(&ArmRobotParameters::default(), &MuscleParameters::default())
}

/// What either fit (the linear muscle's, the whole muscle's) reports, as patient.toml,
/// the table and patient.json show it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// "linear (eq 5.8)" or "whole (eq 5)"
    pub muscle: &'static str,
    /// the controller's `plantModel.*` parameters, in order
    pub parameters: Vec<(String, f64)>,
    pub estimates: Vec<identification::Estimate>,
    pub effort: Vec<identification::Estimate>,
    pub samples: usize,
    pub measurement_noise: f64,
    pub disturbance_torque: f64,
    pub disturbance_bandwidth: f64,
    pub random_torque_floor: f64,
    pub random_torque_floor_bandwidth: f64,
    pub equivalent_patients: usize,
    pub fit_percent: f64,
    pub validation_fit_percent: f64,
    pub whiteness: identification::Whiteness,
}

impl Report {
    pub fn linear(result: &Identification) -> Report {
        let b_a3 = ArmRobotParameters::default().b_a3();
        let p = &result.patient;
        Report {
            muscle: "linear (eq 5.8)",
            parameters: vec![
                ("plantModel.K_M2".into(), p.inertia - b_a3),
                ("plantModel.K_B2".into(), p.damping),
                ("plantModel.wn".into(), p.natural_frequency),
                ("plantModel.zeta".into(), p.damping_ratio),
            ],
            estimates: result.estimates.clone(),
            effort: result.effort.clone(),
            samples: result.samples,
            measurement_noise: result.residual_sd,
            disturbance_torque: result.disturbance_torque,
            disturbance_bandwidth: result.disturbance_bandwidth,
            random_torque_floor: result.random_torque_floor,
            random_torque_floor_bandwidth: result.random_torque_floor_bandwidth,
            equivalent_patients: p.equivalents().len(),
            fit_percent: result.fit_percent,
            validation_fit_percent: result.validation_fit_percent,
            whiteness: result.whiteness.clone(),
        }
    }

    pub fn whole(result: &HillIdentification) -> Report {
        let b_a3 = ArmRobotParameters::default().b_a3();
        let p = &result.patient;
        Report {
            muscle: "whole (eq 5)",
            parameters: vec![
                ("plantModel.K_M2".into(), p.linear.inertia - b_a3),
                ("plantModel.K_B2".into(), p.linear.damping),
                ("plantModel.wn".into(), p.linear.natural_frequency),
                ("plantModel.zeta".into(), p.linear.damping_ratio),
                ("plantModel.a1".into(), result.a1),
                ("plantModel.a2".into(), p.a2),
                ("plantModel.a3".into(), p.a3),
            ],
            estimates: result.estimates.clone(),
            effort: result.effort.clone(),
            samples: result.samples,
            measurement_noise: result.residual_sd,
            disturbance_torque: result.disturbance_torque,
            disturbance_bandwidth: result.disturbance_bandwidth,
            random_torque_floor: result.random_torque_floor,
            random_torque_floor_bandwidth: result.random_torque_floor_bandwidth,
            equivalent_patients: 1,
            fit_percent: result.fit_percent,
            validation_fit_percent: result.validation_fit_percent,
            whiteness: result.whiteness.clone(),
        }
    }
}

/// patient.toml: the `[parameters]` a system's controller includes (`parameters_file`)
/// and, for people and scripts, `[identification]`.
pub fn patient_toml(report: &Report, source: &Path, trial: usize, step: f64) -> String {
    let b_a3 = ArmRobotParameters::default().b_a3();
    let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut out = format!(
        "# The patient's model, identified by `fes-ilc identify` from {} (trial {trial}, {} steps of {step} s):\n\
         # a prediction-error fit of the {} muscle in series with eq 4 to the measured position.\n\
         # A system includes it beside the controller's other parameters:\n\
         #   [[fmu]]\n\
         #   name = \"controller\"\n\
         #   path = \"...FesController.fmu\"\n\
         #   parameters_file = \"patient.toml\"\n\
         # The inertia is b_a3 + K_M2 with the default anthropometry's b_a3 = {b_a3:?} kg.m2.\n",
        source.display(),
        report.samples,
        report.muscle,
    );
    if report
        .parameters
        .iter()
        .any(|(name, _)| name == "plantModel.a1")
    {
        out.push_str(
            "# The whole muscle's a1 is held at its default: one trial determines J / a1, K_B2 / a1, wn, zeta,\n\
             # a2 and a3, so J and K_B2 are those of the patient with the default a1 that moves as this one.\n",
        );
    }
    out.push_str("[parameters]\n");
    for (name, value) in &report.parameters {
        out.push_str(&format!("\"{name}\" = {value:?}\n"));
    }
    let w = &report.whiteness;
    out.push_str(&format!(
        "\n[identification]\n\
         muscle = {}\n\
         source = {}\n\
         trial = {trial}\n\
         samples = {}\n\
         step = {step:?}\n\
         measurement_noise = {:?}\n\
         disturbance_torque = {:?}\n\
         disturbance_bandwidth = {:?}\n\
         random_torque_floor = {:?}\n\
         random_torque_floor_bandwidth = {:?}\n\
         equivalent_patients = {}\n\
         fit_percent = {:?}\n\
         validation_fit_percent = {:?}\n\
         whiteness_lags = {}\n\
         whiteness_statistic = {:?}\n\
         whiteness_p_value = {:?}\n\
         white = {}\n",
        quoted(report.muscle),
        quoted(&source.display().to_string()),
        report.samples,
        report.measurement_noise,
        report.disturbance_torque,
        report.disturbance_bandwidth,
        report.random_torque_floor,
        report.random_torque_floor_bandwidth,
        report.equivalent_patients,
        report.fit_percent,
        report.validation_fit_percent,
        w.lags,
        w.statistic,
        w.p_value,
        w.white,
    ));
    for e in report.estimates.iter().chain(&report.effort) {
        out.push_str(&format!(
            "\n[identification.{}]\nvalue = {:?}\nstandard_error = {:?}\nlow = {:?}\nhigh = {:?}\n",
            e.name, e.value, e.standard_error, e.low, e.high
        ));
    }
    out
}

/// What the clinician reads: each estimate with its interval, the fits and the test.
pub fn table(report: &Report, trial: usize) -> String {
    let mut out = format!(
        "patient identified from trial {trial} ({} steps, the {} muscle)\n\
         | parameter | estimate | standard error | 95 % interval | relative half-width |\n\
         |---|---|---|---|---|\n",
        report.samples, report.muscle
    );
    for e in &report.estimates {
        out.push_str(&format!(
            "| {} | {:.5} | {:.2e} | [{:.5}, {:.5}] | {:.2} % |\n",
            e.name,
            e.value,
            e.standard_error,
            e.low,
            e.high,
            50.0 * (e.high - e.low) / e.value.abs()
        ));
    }
    if report.equivalent_patients > 1 {
        out.push_str(
            "the muscle is overdamped (zeta >= 1): its two poles and the arm's K_B2 / J are three real poles, \
             and two other patients with the same transfer function exist (the one nearest the paper's is given; \
             to a controller they are the same patient)\n",
        );
    }
    if report
        .parameters
        .iter()
        .any(|(name, _)| name == "plantModel.a1")
    {
        out.push_str(
            "a1 is held at its default: the inertia and K_B2 are those of the patient with the default a1 who moves as this one\n",
        );
    }
    let effort = |i: usize| report.effort.get(i).map_or(0.0, |e| e.value);
    out.push_str(&format!(
        "patient's own torque: {:.4} + {:.4} cos + {:.4} sin over the trial (N.m); random torque {:.2e} N.m at {:.2} Hz (assumed at least {:.2e} N.m at {:.2} Hz); ",
        effort(0),
        effort(1),
        effort(2),
        report.disturbance_torque,
        report.disturbance_bandwidth,
        report.random_torque_floor,
        report.random_torque_floor_bandwidth,
    ));
    let w = &report.whiteness;
    out.push_str(&format!(
        "measurement noise sd {:.3e} m; fit {:.2} % (whole trial), {:.2} % on its last 30 % predicted by the fit of its first 70 %; \
         Ljung-Box over {} lags: Q = {:.1}, p = {:.3} ({})\n",
        report.measurement_noise,
        report.fit_percent,
        report.validation_fit_percent,
        w.lags,
        w.statistic,
        w.p_value,
        if w.white {
            "white: the model explains the data down to noise"
        } else {
            "not white: something the model lacks is in the residuals (an effort, a disturbance, the muscle's nonlinearity)"
        }
    ));
    out
}

/// How well the identified model predicts another trial of the same file: its
/// position simulated from the trial's stimulation against a column (the true position
/// of a virtual patient, or the measured one).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Prediction {
    pub trial: usize,
    pub against: String,
    pub rmse: f64,
    pub fit_percent: f64,
}

pub fn predict(
    path: &Path,
    columns: &Columns,
    result: &Fitted,
    trial: usize,
    against: Option<&str>,
) -> Result<Prediction, Error> {
    let against = match against {
        Some(name) => name.to_string(),
        None => columns
            .position
            .clone()
            .unwrap_or_else(|| "plant.position".into()),
    };
    let other = Columns {
        position: Some(against.clone()),
        ..columns.clone()
    };
    let (data, trial) = read_trial(path, &other, Some(trial))?;
    let predicted = result
        .predict(data.step, &data.stimulation)
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    let n = data.position.len() - 1;
    let rmse = ((1..=n)
        .map(|k| (data.position[k] - predicted[k]).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    Ok(Prediction {
        trial,
        against,
        rmse,
        fit_percent: identification::fit_percent(&data.position[1..], &predicted[1..]),
    })
}

/// The random torque the fit assumes at least (`--random-torque`, N.m, and
/// `--random-torque-bandwidth`, Hz): see `Settings::random_torque_floor`.
#[derive(Clone, Copy, Debug)]
pub struct RandomTorqueFloor {
    pub torque: f64,
    pub bandwidth: f64,
}

impl Default for RandomTorqueFloor {
    fn default() -> Self {
        RandomTorqueFloor {
            torque: identification::DEFAULT_RANDOM_TORQUE_FLOOR,
            bandwidth: identification::DEFAULT_RANDOM_TORQUE_FLOOR_BANDWIDTH,
        }
    }
}

impl RandomTorqueFloor {
    fn check(&self) -> Result<(), Error> {
        if !(self.torque.is_finite() && (0.0..=10.0).contains(&self.torque)) {
            return Err(Error::Input(format!(
                "--random-torque {}: give the random torque assumed at least, 0 to 10 N.m",
                self.torque
            )));
        }
        if !(self.bandwidth.is_finite() && self.bandwidth > 0.0 && self.bandwidth <= 100.0) {
            return Err(Error::Input(format!(
                "--random-torque-bandwidth {}: give its corner frequency, above 0 and at most 100 Hz",
                self.bandwidth
            )));
        }
        Ok(())
    }
}

/// The muscle model a trial is fitted with (`--muscle`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Muscle {
    /// eq 5.8 (the plant's default): inertia, K_B2, wn, zeta from W_PD
    Linear,
    /// eq 5, the Hill-type muscle: also the recruitment curve's a2 and a3 (a1 held), from
    /// the pulse width the muscle received
    Whole,
}

/// Either fit's result.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(untagged)]
pub enum Fitted {
    Linear(Identification),
    Whole(HillIdentification),
}

impl Fitted {
    pub fn report(&self) -> Report {
        match self {
            Fitted::Linear(r) => Report::linear(r),
            Fitted::Whole(r) => Report::whole(r),
        }
    }

    pub fn predict(&self, step: f64, stimulation: &[f64]) -> Result<Vec<f64>, String> {
        match self {
            Fitted::Linear(r) => r.predict(step, stimulation),
            Fitted::Whole(r) => r.predict(step, stimulation),
        }
    }
}

/// Identify from `path` and write patient.toml and patient.json into `out`; with
/// `predict_trial`, also how well the model predicts that trial (against `truth`).
#[allow(clippy::too_many_arguments)]
pub fn run(
    path: &Path,
    columns: &Columns,
    trial: Option<usize>,
    predict_trial: Option<usize>,
    truth: Option<&str>,
    random_torque: RandomTorqueFloor,
    muscle: Muscle,
    out: &Path,
) -> Result<(Fitted, usize, String), Error> {
    random_torque.check()?;
    let (data, trial) = read_trial(path, columns, trial)?;
    let settings = Settings {
        random_torque_floor: random_torque.torque,
        random_torque_floor_bandwidth: random_torque.bandwidth,
        ..Settings::default()
    };
    let result = match muscle {
        Muscle::Linear => identification::identify(&data, nominal(), &settings).map(Fitted::Linear),
        Muscle::Whole => identify_hill(&data, HillPatient::nominal(), &settings).map(Fitted::Whole),
    }
    .map_err(|e| {
        Error::Input(format!(
            "{}, trial {trial}: cannot identify the patient: {e}",
            path.display()
        ))
    })?;
    let report = result.report();
    let prediction = predict_trial
        .map(|other| predict(path, columns, &result, other, truth))
        .transpose()?;
    let folder = cosim::output::ResultsFolder::begin(out, "identify", &[path.to_path_buf()])?;
    let staging = folder.path();
    crate::write_atomically(
        &staging.join("patient.toml"),
        patient_toml(&report, path, trial, data.step).as_bytes(),
    )?;
    let parameters: serde_json::Map<String, serde_json::Value> = report
        .parameters
        .iter()
        .map(|(name, value)| (name.clone(), serde_json::json!(value)))
        .collect();
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "source": path.display().to_string(),
        "trial": trial,
        "step": data.step,
        "muscle": report.muscle,
        "identification": result,
        "prediction": prediction,
        "parameters": parameters,
    }))
    .map_err(|e| Error::Input(e.to_string()))?;
    crate::write_atomically(&staging.join("patient.json"), json.as_bytes())?;
    folder.commit()?;
    let mut text = table(&report, trial);
    if let Some(p) = &prediction {
        text.push_str(&format!(
            "predicts trial {} ({}): RMSE {:.3e} m, fit {:.2} %\n",
            p.trial, p.against, p.rmse, p.fit_percent
        ));
    }
    Ok((result, trial, text))
}

/// A parameter file's `[parameters]` as (name, value) pairs (the controller's
/// `plantModel.*` from patient.toml), for `convergence --patient`.
pub fn read_parameters(path: &Path) -> Result<Vec<(String, f64)>, Error> {
    let text = cosim::read_input_text(path)?;
    let file: cosim::system::ParameterFile = cosim::system::parse_toml(path, &text)?;
    let mut out = Vec::new();
    for (name, value) in file.parameters {
        let x = match value.get_ref() {
            cosim::system::Value::Real(x) => *x,
            cosim::system::Value::Integer(i) => *i as f64,
            cosim::system::Value::Boolean(b) => *b as i32 as f64,
            cosim::system::Value::String(_) => {
                return Err(cosim::system::error_at(
                    path,
                    &text,
                    value.span(),
                    format!(
                        "{}: a string; the controller's parameters are numbers",
                        name.get_ref()
                    ),
                ));
            }
        };
        out.push((name.get_ref().clone(), x));
    }
    Ok(out)
}

/// The 95 % intervals of [inertia, K_B2, wn, zeta] a patient.toml holds
/// (`[identification.<name>]`'s low and high), for `convergence --patient`; None when
/// the file has none (a parameter file written by hand).
pub fn read_intervals(path: &Path) -> Result<Option<([f64; 4], [f64; 4])>, Error> {
    let text = cosim::read_input_text(path)?;
    let value: toml::Value =
        toml::from_str(&text).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    let Some(identification) = value.get("identification") else {
        return Ok(None);
    };
    let mut low = [0.0; 4];
    let mut high = [0.0; 4];
    for (i, name) in fes_plant::identification::PARAMETER_NAMES
        .iter()
        .enumerate()
    {
        let Some(table) = identification.get(name) else {
            return Ok(None);
        };
        let end = |key: &str| -> Result<f64, Error> {
            table
                .get(key)
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::Input(format!(
                        "{}: [identification.{name}] has no finite number {key}",
                        path.display()
                    ))
                })
        };
        low[i] = end("low")?;
        high[i] = end("high")?;
        if !(low[i] <= high[i]) {
            return Err(Error::Input(format!(
                "{}: [identification.{name}] low {} is above high {}",
                path.display(),
                low[i],
                high[i]
            )));
        }
    }
    Ok(Some((low, high)))
}
