//! `fes-ilc simulate`: one FMU alone, as fmpy's `simulate_fmu` runs a co-simulation
//! FMU: default experiment where options are absent, start values applied before
//! initialisation, inputs from a CSV applied at each communication point (continuous
//! Real inputs interpolated linearly, discrete ones held), every output recorded at
//! each communication point, fmi2Discard with fmi2Terminated ending the run cleanly
//! at the FMU's last successful time.

use crate::Error;
use crate::archive;
use crate::model_description::{ScalarVariable, VariableType};
use crate::simulation::FmuSlave;
use crate::system::Value;
use fmi_boundary::import::StepOutcome;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Clone)]
pub struct SimulateOptions {
    pub fmu: PathBuf,
    pub start: Option<f64>,
    pub stop: Option<f64>,
    pub step: Option<f64>,
    pub set: Vec<String>,
    pub input: Option<PathBuf>,
    pub output: Option<Vec<String>>,
    pub out: Option<PathBuf>,
    pub logging_on: bool,
    pub max_unpacked_bytes: u64,
}

/// A table of input signals over time.
struct InputTable {
    time: Vec<f64>,
    /// (variable index, values, held)
    signals: Vec<(usize, Vec<f64>, bool)>,
}

impl InputTable {
    /// Value of signal `s` at `t`: after an event (a repeated time) the later value.
    fn value(&self, s: usize, t: f64) -> f64 {
        let (_, values, held) = &self.signals[s];
        let n = self.time.len();
        if t <= self.time[0] {
            // at a repeated first time, take the value after the event
            let last_at_start = (0..n)
                .take_while(|i| self.time[*i] == self.time[0])
                .last()
                .unwrap_or(0);
            return if t == self.time[0] {
                values[last_at_start]
            } else {
                values[0]
            };
        }
        if t >= self.time[n - 1] {
            return values[n - 1];
        }
        // last row with time <= t
        let i = self.time.partition_point(|x| *x <= t) - 1;
        if *held || self.time[i] == t {
            return values[i];
        }
        let (t0, t1) = (self.time[i], self.time[i + 1]);
        values[i] + (values[i + 1] - values[i]) * (t - t0) / (t1 - t0)
    }
}

fn parse_value(variable: &ScalarVariable, text: &str) -> Result<Value, Error> {
    let bad = || {
        Error::Input(format!(
            "--set {}={text}: expected a {} value",
            variable.name,
            variable.kind.name()
        ))
    };
    Ok(match variable.kind {
        VariableType::Real => Value::Real(text.trim().parse().map_err(|_| bad())?),
        VariableType::Integer | VariableType::Enumeration => {
            Value::Integer(text.trim().parse().map_err(|_| bad())?)
        }
        VariableType::Boolean => Value::Boolean(match text.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad()),
        }),
        VariableType::String => {
            return Err(Error::Input(format!(
                "--set {}: String variables are not supported",
                variable.name
            )));
        }
    })
}

/// Result of a simulation: a time column and one column per output.
pub struct SimulationResult {
    pub names: Vec<String>,
    pub time: Vec<f64>,
    pub columns: Vec<Vec<f64>>,
    pub terminated_early: bool,
}

pub fn simulate(options: &SimulateOptions) -> Result<SimulationResult, Error> {
    let fmu = Arc::new(archive::load(&options.fmu, options.max_unpacked_bytes)?);
    let d = &fmu.description;
    let start = options
        .start
        .or(d.default_experiment.start_time)
        .unwrap_or(0.0);
    let stop = options
        .stop
        .or(d.default_experiment.stop_time)
        .unwrap_or(start + 1.0);
    if !(stop > start) {
        return Err(Error::Input(format!(
            "--stop {stop} must be after --start {start}"
        )));
    }
    let step = match options.step.or(d.default_experiment.step_size) {
        Some(h) if h > 0.0 && h.is_finite() => h,
        Some(h) => {
            return Err(Error::Input(format!(
                "--step must be a positive number, got {h}"
            )));
        }
        None => (stop - start) / 500.0,
    };
    let outputs: Vec<usize> = match &options.output {
        None => (0..d.variables.len())
            .filter(|i| d.variables[*i].causality == "output")
            .collect(),
        Some(names) => names
            .iter()
            .map(|n| {
                d.variables
                    .iter()
                    .position(|v| &v.name == n)
                    .ok_or_else(|| {
                        Error::Input(format!(
                            "--output {n}: {} has no variable {n}",
                            d.model_name
                        ))
                    })
            })
            .collect::<Result<_, _>>()?,
    };
    if let Some(i) = outputs
        .iter()
        .find(|i| d.variables[**i].kind == VariableType::String)
    {
        return Err(Error::Input(format!(
            "--output {}: String variables cannot be recorded",
            d.variables[*i].name
        )));
    }
    let mut assignments = Vec::new();
    for s in &options.set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| Error::Input(format!("--set {s}: expected name=value")))?;
        let i = d
            .variables
            .iter()
            .position(|v| v.name == name.trim())
            .ok_or_else(|| {
                Error::Input(format!(
                    "--set {s}: {} has no variable {}",
                    d.model_name,
                    name.trim()
                ))
            })?;
        let v = &d.variables[i];
        if !matches!(v.causality.as_str(), "parameter" | "input") || v.variability == "constant" {
            return Err(Error::Input(format!(
                "--set {s}: {} is a {} {} and cannot be set",
                v.name, v.variability, v.causality
            )));
        }
        assignments.push((i, parse_value(v, value)?));
    }
    let inputs = match &options.input {
        None => None,
        Some(path) => {
            let (header, columns) = crate::csv::read_columns(path)?;
            if header.first().map(String::as_str) != Some("time") {
                return Err(Error::Input(format!(
                    "{}: the first column must be time",
                    path.display()
                )));
            }
            let time = columns[0].clone();
            if time.is_empty() || time.windows(2).any(|w| w[1] < w[0]) {
                return Err(Error::Input(format!(
                    "{}: time must be non-empty and non-decreasing",
                    path.display()
                )));
            }
            let mut signals = Vec::new();
            for (name, values) in header.iter().zip(columns).skip(1) {
                let i = d
                    .variables
                    .iter()
                    .position(|v| &v.name == name)
                    .ok_or_else(|| {
                        Error::Input(format!(
                            "{}: column {name}: {} has no variable {name}",
                            path.display(),
                            d.model_name
                        ))
                    })?;
                if d.variables[i].causality != "input" {
                    return Err(Error::Input(format!(
                        "{}: column {name} is not an input of {}",
                        path.display(),
                        d.model_name
                    )));
                }
                let held = d.variables[i].kind != VariableType::Real
                    || d.variables[i].variability == "discrete";
                signals.push((i, values, held));
            }
            Some(InputTable { time, signals })
        }
    };
    let mut slave = FmuSlave::instantiate(
        fmu.clone(),
        d.co_simulation.model_identifier.as_str(),
        options.logging_on,
    )?;
    let fail = |e: fmi_boundary::import::CallError| Error::Simulation(e.to_string());
    slave
        .instance
        .setup_experiment(start, Some(stop))
        .map_err(fail)?;
    slave.instance.enter_initialization_mode().map_err(fail)?;
    for (i, value) in &assignments {
        slave.set_value(*i, value)?;
    }
    let apply = |slave: &mut FmuSlave, t: f64| -> Result<(), Error> {
        if let Some(table) = &inputs {
            for (s, (i, _, _)) in table.signals.iter().enumerate() {
                let v = &d.variables[*i];
                let x = table.value(s, t);
                let value = match v.kind {
                    VariableType::Real => Value::Real(x),
                    VariableType::Boolean => Value::Boolean(x != 0.0),
                    _ => Value::Integer(x.round() as i64),
                };
                slave
                    .set_value(*i, &value)
                    .map_err(|e| Error::Simulation(format!("t = {t}: {e}")))?;
            }
        }
        Ok(())
    };
    apply(&mut slave, start)?;
    slave
        .instance
        .exit_initialization_mode()
        .map_err(|e| Error::Input(e.to_string()))?;
    let mut result = SimulationResult {
        names: outputs
            .iter()
            .map(|i| d.variables[*i].name.clone())
            .collect(),
        time: Vec::new(),
        columns: vec![Vec::new(); outputs.len()],
        terminated_early: false,
    };
    let sample =
        |slave: &mut FmuSlave, t: f64, result: &mut SimulationResult| -> Result<(), Error> {
            result.time.push(t);
            for (c, i) in outputs.iter().enumerate() {
                let v = &d.variables[*i];
                let vr = [v.value_reference];
                let x = match v.kind {
                    VariableType::Real => {
                        let mut x = [0.0];
                        slave.instance.get_real(&vr, &mut x).map(|_| x[0])
                    }
                    VariableType::Boolean => {
                        let mut x = [0];
                        slave
                            .instance
                            .get_boolean(&vr, &mut x)
                            .map(|_| (x[0] != 0) as i32 as f64)
                    }
                    _ => {
                        let mut x = [0];
                        slave.instance.get_integer(&vr, &mut x).map(|_| x[0] as f64)
                    }
                }
                .map_err(|e| Error::Simulation(format!("t = {t}: {e}")))?;
                result.columns[c].push(x);
            }
            Ok(())
        };
    sample(&mut slave, start, &mut result)?;
    let steps = ((stop - start) / step - 1e-9).ceil() as u64;
    for n in 0..steps {
        let t = start + n as f64 * step;
        let next = (start + (n + 1) as f64 * step).min(stop);
        apply(&mut slave, t)?;
        match slave.instance.do_step(t, next - t) {
            Ok(StepOutcome::Completed) => sample(&mut slave, next, &mut result)?,
            Ok(StepOutcome::Discarded { terminate: true }) => {
                let last = slave.instance.last_successful_time().unwrap_or(t);
                sample(&mut slave, last, &mut result)?;
                result.terminated_early = true;
                log::info!("the FMU ended the simulation at t = {last}");
                break;
            }
            Ok(StepOutcome::Discarded { terminate: false }) => {
                write(options, &result)?;
                return Err(Error::Simulation(format!(
                    "fmi2DoStep at t = {t} returned fmi2Discard"
                )));
            }
            Err(e) => {
                write(options, &result)?;
                return Err(Error::Simulation(format!("t = {t}: {e}")));
            }
        }
    }
    let _ = slave.instance.terminate();
    write(options, &result)?;
    Ok(result)
}

fn write(options: &SimulateOptions, result: &SimulationResult) -> Result<(), Error> {
    let out = options.out.clone().unwrap_or_else(|| {
        let stem = options
            .fmu
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "result".into());
        PathBuf::from(format!("{stem}_out.csv"))
    });
    let mut header: Vec<&str> = vec!["time"];
    header.extend(result.names.iter().map(String::as_str));
    let mut columns: Vec<&[f64]> = vec![&result.time];
    columns.extend(result.columns.iter().map(Vec::as_slice));
    crate::csv::write_columns(&out, &header, &columns, true)
}
