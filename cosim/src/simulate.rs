//! `fes-ilc simulate`: one FMU alone, as fmpy's `simulate_fmu` runs a co-simulation
//! FMU: default experiment where options are absent, start values applied before
//! initialisation, inputs from a CSV applied at each communication point (continuous
//! Real inputs interpolated linearly, discrete ones held, the value after an event at
//! a repeated time), regular points start + n h, a variable-step FMU also stepped to
//! input events and to the stop time, every output recorded at each communication
//! point, fmi2Discard with fmi2Terminated ending the run cleanly at the FMU's last
//! successful time. A Discard without it is an error, never a silent retry.

use crate::simulation::{FmuSlave, exchanged_as};
use cosim_algorithm::{
    Connection, Execution, Ordering, Recorder, RunConfig, RunEnd, Slave, SlaveError, StepResult,
    Transformation, VariableRef,
};
use cosim_base::error::Error;
use cosim_fmu::archive;
use cosim_fmu::description::{Causality, Variability};
use cosim_fmu::description::{ScalarVariable, VariableType};
use cosim_system::value::{Value, parse_value};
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

/// Python's math.isclose with its defaults, as fmpy compares times.
fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

impl InputTable {
    /// Value of signal `s` at `time`, as fmpy's Input.interpolate computes it with
    /// after_event: the first value before the table, the last after it; discrete
    /// signals hold the last row at or before `time`; continuous ones take the value
    /// after a time event (a repeated time) and interpolate linearly otherwise.
    fn value(&self, s: usize, time: f64) -> f64 {
        let (_, v, discrete) = &self.signals[s];
        let t = &self.time;
        let n = t.len();
        if n < 2 {
            return v[0];
        }
        let i0 = t.partition_point(|x| *x < time);
        if i0 == 0 {
            return v[0];
        }
        if i0 == n {
            return v[n - 1];
        }
        if *discrete {
            let mut i = i0 - 1;
            while i + 1 < n && (t[i + 1] < time || isclose(time, t[i + 1])) {
                i += 1;
            }
            return v[i];
        }
        if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
            let mut i = i0;
            while i < n - 1 && isclose(t[i], t[i + 1]) {
                i += 1;
            }
            return v[i];
        }
        let (a, b) = (i0 - 1, i0);
        let w0 = (t[b] - time) / (t[b] - t[a]);
        let w1 = 1.0 - w0;
        w0 * v[a] + w1 * v[b]
    }

    /// Times of input events, as fmpy finds them: repeated times, and the rows where
    /// a discrete input changes.
    fn events(&self) -> Vec<f64> {
        let t = &self.time;
        let mut events: Vec<f64> = (0..t.len().saturating_sub(1))
            .filter(|i| t[i + 1] == t[*i])
            .map(|i| t[i])
            .collect();
        for (_, v, discrete) in &self.signals {
            if *discrete {
                events.extend(
                    (0..v.len().saturating_sub(1))
                        .filter(|i| v[i + 1] != v[*i])
                        .map(|i| t[i + 1]),
                );
            }
        }
        events.push(f64::INFINITY);
        events.sort_by(f64::total_cmp);
        events.dedup();
        events
    }

    fn next_event(events: &[f64], time: f64) -> f64 {
        events
            .iter()
            .copied()
            .find(|e| *e > time && !isclose(*e, time))
            .unwrap_or(f64::INFINITY)
    }
}

/// Whether `--set` may set `v` (parameters and inputs that are not constants).
fn settable(assignment: &str, v: &ScalarVariable) -> Result<(), Error> {
    if !matches!(v.causality, Causality::Parameter | Causality::Input)
        || v.variability == Variability::Constant
    {
        return Err(Error::Input(format!(
            "--set {assignment}: {} is a {} {} and cannot be set",
            v.name, v.variability, v.causality
        )));
    }
    Ok(())
}

/// FMI 3.0: the variables (indices) of the array `name`'s elements, in order.
pub(crate) fn array_elements(
    d: &cosim_fmu::description::ModelDescription,
    name: &str,
) -> Option<Vec<usize>> {
    let layout = d.fmi3.as_ref()?;
    let array = layout.arrays.iter().find(|a| a.name == name)?;
    Some(
        layout
            .places
            .iter()
            .enumerate()
            .filter(|(_, p)| p.vr == array.value_reference)
            .map(|(i, _)| i)
            .collect(),
    )
}

/// Result of a simulation: a time column and one column per output.
pub struct SimulationResult {
    pub names: Vec<String>,
    pub time: Vec<f64>,
    pub columns: Vec<Vec<f64>>,
    pub terminated_early: bool,
}

pub fn simulate(options: &SimulateOptions) -> Result<SimulationResult, Error> {
    // the result file is checked before anything runs: never the FMU, the input, a
    // device, a FIFO or a link
    let mut inputs = vec![options.fmu.as_path()];
    inputs.extend(options.input.as_deref());
    crate::output::check_output_file(&output_path(options), &inputs)?;
    let mut fmu = Arc::new(archive::load(&options.fmu, options.max_unpacked_bytes)?);
    // FMI 3.0: structural parameters are set in Configuration Mode, and the arrays they
    // size (their elements, which --set, --output and --input name) take the new sizes
    let mut structural = Vec::new();
    let mut set: Vec<&String> = Vec::new();
    for s in &options.set {
        match s.split_once('=') {
            Some((name, value))
                if fmu
                    .description
                    .variable(name.trim())
                    .is_some_and(|v| v.causality == Causality::StructuralParameter) =>
            {
                structural.push((name.trim().to_string(), value.trim().to_string()))
            }
            _ => set.push(s),
        }
    }
    if !structural.is_empty() {
        fmu = Arc::new(fmu.configured(&structural)?);
    }
    let d = &fmu.description;
    let start = options
        .start
        .or(d.default_experiment.start_time)
        .unwrap_or(0.0);
    let stop = options
        .stop
        .or(d.default_experiment.stop_time)
        .unwrap_or(start + 1.0);
    let step = options
        .step
        .or(d.default_experiment.step_size)
        .unwrap_or((stop - start) / 500.0);
    let steps = cosim_fmu::limits::steps("--start/--stop/--step", start, stop, step)?;
    let outputs: Vec<usize> = match &options.output {
        // by default every output but the String ones, as fmpy records by default
        None => (0..d.variables.len())
            .filter(|i| {
                d.variables[*i].causality == Causality::Output
                    && d.variables[*i].kind != VariableType::String
            })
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
    cosim_fmu::limits::recorded("--start/--stop/--step", steps, outputs.len())?;
    let mut assignments = Vec::new();
    for s in set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| Error::Input(format!("--set {s}: expected name=value")))?;
        // FMI 3.0: a whole array, its values separated by spaces or commas (one value
        // for every element, or one for all), as fmpy's start_values take a list
        if let Some(elements) = array_elements(d, name.trim()) {
            let values: Vec<&str> = value
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|t| !t.is_empty())
                .collect();
            if !(values.len() == 1 || values.len() == elements.len()) {
                return Err(Error::Input(format!(
                    "--set {s}: {} is an array of {} values but {} were given",
                    name.trim(),
                    elements.len(),
                    values.len()
                )));
            }
            for (k, i) in elements.iter().enumerate() {
                let v = &d.variables[*i];
                settable(s, v)?;
                let text = values[if values.len() == 1 { 0 } else { k }];
                assignments.push((*i, parse_value(v, text)?));
            }
            continue;
        }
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
        settable(s, v)?;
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
                if d.variables[i].causality != Causality::Input {
                    return Err(Error::Input(format!(
                        "{}: column {name} is not an input of {}",
                        path.display(),
                        d.model_name
                    )));
                }
                let held = d.variables[i].kind != VariableType::Real
                    || d.variables[i].variability == Variability::Discrete;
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
    // the inputs at the start, before initialisation ends (as fmpy applies them)
    if let Some(table) = &inputs {
        for (s, (i, _, _)) in table.signals.iter().enumerate() {
            slave
                .set_value(*i, &input_value(&d.variables[*i], table.value(s, start)))
                .map_err(|e| Error::Simulation(format!("t = {start}: {e}")))?;
        }
    }
    slave
        .instance
        .exit_initialization_mode()
        .map_err(|e| Error::Input(e.to_string()))?;
    // fmpy's co-simulation loop: regular points start + n h; a variable-step FMU
    // also stops at input events and at the stop time
    let times = communication_points(
        start,
        stop,
        step,
        d.co_simulation.can_handle_variable_communication_step_size,
        &inputs
            .as_ref()
            .map(|t| t.events())
            .unwrap_or_else(|| vec![f64::INFINITY]),
    );
    // the master runs the FMU with the input table as a slave of its own, connected
    // to the FMU's inputs; Jacobi ordering: the outputs are observed before the inputs
    // of each point are set, as fmpy records them
    let variable = |i: usize| VariableRef {
        slave: 0,
        kind: exchanged_as(d.variables[i].kind),
        vr: d.variables[i].value_reference,
    };
    let mut connections = Vec::new();
    let mut kinds = Vec::new();
    if let Some(table) = &inputs {
        for (s, (i, _, _)) in table.signals.iter().enumerate() {
            let to = variable(*i);
            kinds.push(to.kind);
            connections.push(Connection {
                from: VariableRef {
                    slave: 1,
                    kind: to.kind,
                    vr: s as u32,
                },
                to,
                label: format!("input.{} -> {}", d.variables[*i].name, d.variables[*i].name),
                transformation: Transformation::Identity,
            });
        }
    }
    let source = InputSource {
        table: inputs,
        kinds,
        time: start,
    };
    let observed: Vec<(String, VariableRef)> = outputs
        .iter()
        .map(|i| (d.variables[*i].name.clone(), variable(*i)))
        .collect();
    let mut execution = Execution {
        order: vec![(0..connections.len()).collect()],
        slaves: vec![Box::new(slave) as Box<dyn Slave>, Box::new(source)],
        connections,
        feedthrough: Vec::new(),
        outputs: observed.iter().map(|(_, v)| *v).collect(),
        observed,
    };
    let config = RunConfig {
        start_time: start,
        step,
        steps: (times.len() - 1) as u64,
        ordering: Ordering::Jacobi,
        times: Some(times),
        stop: Some(cosim_algorithm::StopFlag::process()),
    };
    let mut recorder = Recorder::default();
    let end = execution.run(&config, &mut [&mut recorder]);
    let recording = recorder.recording;
    let mut columns = recording.columns();
    let mut times = recording.time;
    let terminated_early = match &end {
        RunEnd::Completed => false,
        RunEnd::Terminated { time, .. } => {
            // the outputs where the FMU stopped
            let fmu = execution.slaves[0].as_mut();
            let last = fmu.last_successful_time().unwrap_or(*time);
            let mut row = Vec::with_capacity(outputs.len());
            for i in &outputs {
                let v = variable(*i);
                let mut x = [0.0];
                fmu.get_numbers(v.kind, &[v.vr], &mut x)
                    .map_err(|e| Error::Simulation(format!("t = {last}: {}", e.message)))?;
                row.push(x[0]);
            }
            times.push(last);
            for (column, x) in columns.iter_mut().zip(row) {
                column.push(x);
            }
            log::info!("the FMU ended the simulation at t = {last}");
            true
        }
        RunEnd::Failed { .. } | RunEnd::Stopped { .. } => false,
    };
    let result = SimulationResult {
        names: recording.names,
        time: times,
        columns,
        terminated_early,
    };
    if let RunEnd::Failed { time, message } = end {
        // a failed simulation replaces no earlier result
        return Err(Error::Simulation(format!(
            "t = {time}: {message} ({} was not written)",
            output_path(options).display()
        )));
    }
    execution.terminate();
    write(options, &result)?;
    Ok(result)
}

/// The communication points of fmpy's loop: start + n h; for a variable-step FMU also
/// every input event and the stop time; a fixed-step FMU ends at the last regular
/// point that does not pass the stop time.
fn communication_points(
    start: f64,
    stop: f64,
    step: f64,
    variable_step: bool,
    events: &[f64],
) -> Vec<f64> {
    let mut times = vec![start];
    let mut time = start;
    let mut regular = 0u64;
    loop {
        if time > stop || isclose(time, stop) {
            break;
        }
        let next_regular = start + (regular + 1) as f64 * step;
        let mut next = next_regular;
        let event = InputTable::next_event(events, time);
        if variable_step && next > event && !isclose(next, event) {
            next = event;
        }
        if next > stop && !isclose(next, stop) {
            if variable_step {
                next = stop;
            } else {
                break;
            }
        }
        time = next;
        times.push(time);
        if isclose(time, next_regular) {
            regular += 1;
        }
    }
    times
}

/// An input value of a variable's type (Integers rounded, Booleans from nonzero).
fn input_value(v: &ScalarVariable, x: f64) -> Value {
    match v.kind {
        VariableType::Real => Value::Real(x),
        VariableType::Boolean => Value::Boolean(x != 0.0),
        _ => Value::Integer(x.round() as i64),
    }
}

/// The input table as a slave: output `s` (value reference s) is signal `s` at the
/// slave's current time, which its steps advance.
struct InputSource {
    table: Option<InputTable>,
    kinds: Vec<VariableType>,
    time: f64,
}

impl InputSource {
    fn value(&self, s: u32) -> Result<f64, SlaveError> {
        let table = self.table.as_ref().ok_or_else(|| SlaveError {
            message: "no input table".into(),
        })?;
        let s = s as usize;
        if s >= table.signals.len() {
            return Err(SlaveError {
                message: format!("no input signal {s}"),
            });
        }
        let x = table.value(s, self.time);
        Ok(match self.kinds[s] {
            VariableType::Real => x,
            _ => x.round(),
        })
    }
}

fn no_inputs() -> SlaveError {
    SlaveError {
        message: "the input table has no inputs".into(),
    }
}

impl Slave for InputSource {
    fn name(&self) -> &str {
        "input"
    }
    fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        for (r, v) in vr.iter().zip(values.iter_mut()) {
            *v = self.value(*r)?;
        }
        Ok(())
    }
    fn set_real(&mut self, _: &[u32], _: &[f64]) -> Result<(), SlaveError> {
        Err(no_inputs())
    }
    fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), SlaveError> {
        for (r, v) in vr.iter().zip(values.iter_mut()) {
            *v = self.value(*r)? as i32;
        }
        Ok(())
    }
    fn set_integer(&mut self, _: &[u32], _: &[i32]) -> Result<(), SlaveError> {
        Err(no_inputs())
    }
    fn get_boolean(&mut self, vr: &[u32], values: &mut [bool]) -> Result<(), SlaveError> {
        for (r, v) in vr.iter().zip(values.iter_mut()) {
            *v = self.value(*r)? != 0.0;
        }
        Ok(())
    }
    fn set_boolean(&mut self, _: &[u32], _: &[bool]) -> Result<(), SlaveError> {
        Err(no_inputs())
    }
    fn do_step(&mut self, time: f64, step: f64) -> Result<StepResult, SlaveError> {
        self.time = time + step;
        Ok(StepResult::Completed)
    }
}

/// Where the result goes: `--out`, else `<FMU stem>_out.csv` in the working folder.
fn output_path(options: &SimulateOptions) -> PathBuf {
    options.out.clone().unwrap_or_else(|| {
        let stem = options
            .fmu
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "result".into());
        PathBuf::from(format!("{stem}_out.csv"))
    })
}

fn write(options: &SimulateOptions, result: &SimulationResult) -> Result<(), Error> {
    let out = output_path(options);
    let mut header: Vec<&str> = vec!["time"];
    header.extend(result.names.iter().map(String::as_str));
    let mut columns: Vec<&[f64]> = vec![&result.time];
    columns.extend(result.columns.iter().map(Vec::as_slice));
    crate::csv::write_columns(&out, &header, &columns, true)
}
