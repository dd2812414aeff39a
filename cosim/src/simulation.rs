//! From a system description to a running [`Execution`]: load the FMUs, instantiate
//! and initialise them, resolve connections and recorded signals once.

use cosim_algorithm::observer::Progress;
use cosim_algorithm::{
    self, Connection, Execution, Feedthrough, Observer, Ordering, Recorder, Recording, RunConfig,
    RunEnd, Slave, SlaveError, StepResult, VariableRef, VariableType,
};
use cosim_base::error::Error;
use cosim_fmu::archive::FmuLibrary;
use cosim_fmu::archive::{self, ConfiguredValue, LoadedFmu};
use cosim_fmu::description::{Causality, ModelDescription};
use cosim_fmu::description::{Fmi3Place, Fmi3Type};
use cosim_system::system::System;
use cosim_system::value::Value;
use fmi_boundary::import::{CallError, FmuInstance, LogSink, StepOutcome};
use fmi_boundary::import3::{Fmu3Instance, StepReport};
use std::collections::HashMap;
use std::collections::HashSet;
use std::sync::Arc;

/// An FMU instance of either FMI version, with the calls a master makes outside the
/// step (FMI 3.0 folds fmi2SetupExperiment into fmi3EnterInitializationMode: the
/// experiment is kept until then).
pub enum Instance {
    V2(FmuInstance),
    V3(Fmu3Instance),
}

impl Instance {
    pub fn name(&self) -> &str {
        match self {
            Instance::V2(i) => &i.name,
            Instance::V3(i) => &i.name,
        }
    }

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.setup_experiment(start, stop),
            Instance::V3(i) => {
                i.setup_experiment(start, stop);
                Ok(())
            }
        }
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.enter_initialization_mode(),
            Instance::V3(i) => i.enter_initialization_mode(),
        }
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.exit_initialization_mode(),
            Instance::V3(i) => i.exit_initialization_mode(),
        }
    }

    pub fn terminate(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.terminate(),
            Instance::V3(i) => i.terminate(),
        }
    }
}

/// An FMU instance as a master's [`Slave`].
pub struct FmuSlave {
    pub instance: Instance,
    pub fmu: Arc<LoadedFmu>,
    /// fmi2Boolean and fmi2Integer scratch, so a step allocates nothing
    booleans: Vec<i32>,
    /// FMI 3.0: each array's values as last set or given as start values (an element
    /// is set by writing its whole array, FMI 3.0 has no element access)
    arrays: HashMap<u32, Vec<f64>>,
    /// FMI 3.0: what the last fmi3DoStep reported
    last_step: Option<StepReport>,
}

#[cold]
#[inline(never)]
fn slave_error(e: CallError) -> SlaveError {
    SlaveError {
        message: e.to_string(),
    }
}

/// One FMI 3.0 value of any numeric type, as the number the master exchanges.
fn get3(
    instance: &mut Fmu3Instance,
    kind: Fmi3Type,
    vr: u32,
    n: usize,
) -> Result<Vec<f64>, CallError> {
    macro_rules! read {
        ($get:ident, $t:ty) => {{
            let mut values: Vec<$t> = vec![Default::default(); n];
            instance.$get(&[vr], &mut values)?;
            values.into_iter().map(|v| v as f64).collect()
        }};
    }
    Ok(match kind {
        Fmi3Type::Float64 => {
            let mut values = vec![0.0; n];
            instance.get_float64(&[vr], &mut values)?;
            values
        }
        Fmi3Type::Float32 => read!(get_float32, f32),
        Fmi3Type::Int8 => read!(get_int8, i8),
        Fmi3Type::UInt8 => read!(get_uint8, u8),
        Fmi3Type::Int16 => read!(get_int16, i16),
        Fmi3Type::UInt16 => read!(get_uint16, u16),
        Fmi3Type::Int32 => read!(get_int32, i32),
        Fmi3Type::UInt32 => read!(get_uint32, u32),
        Fmi3Type::Int64 | Fmi3Type::Enumeration => read!(get_int64, i64),
        Fmi3Type::UInt64 => read!(get_uint64, u64),
        Fmi3Type::Boolean => {
            let mut values = vec![0u8; n];
            instance.get_boolean(&[vr], &mut values)?;
            values.into_iter().map(|b| (b != 0) as i32 as f64).collect()
        }
        Fmi3Type::String => {
            return Err(CallError {
                function: "fmi3GetString",
                status: fmi_boundary::import::Status::Error,
                message: Some("String variables cannot be exchanged as numbers".into()),
            });
        }
    })
}

/// Write numbers to an FMI 3.0 variable of any numeric type (Integers truncated toward
/// zero and saturated to the type, Booleans true when nonzero).
fn set3(
    instance: &mut Fmi3InstanceRef,
    kind: Fmi3Type,
    vr: u32,
    values: &[f64],
) -> Result<(), CallError> {
    macro_rules! write {
        ($set:ident, $t:ty) => {{
            let converted: Vec<$t> = values.iter().map(|v| *v as $t).collect();
            instance.$set(&[vr], &converted)
        }};
    }
    match kind {
        Fmi3Type::Float64 => instance.set_float64(&[vr], values),
        Fmi3Type::Float32 => write!(set_float32, f32),
        Fmi3Type::Int8 => write!(set_int8, i8),
        Fmi3Type::UInt8 => write!(set_uint8, u8),
        Fmi3Type::Int16 => write!(set_int16, i16),
        Fmi3Type::UInt16 => write!(set_uint16, u16),
        Fmi3Type::Int32 => write!(set_int32, i32),
        Fmi3Type::UInt32 => write!(set_uint32, u32),
        Fmi3Type::Int64 | Fmi3Type::Enumeration => write!(set_int64, i64),
        Fmi3Type::UInt64 => write!(set_uint64, u64),
        Fmi3Type::Boolean => {
            let converted: Vec<bool> = values.iter().map(|v| *v != 0.0).collect();
            instance.set_boolean(&[vr], &converted)
        }
        Fmi3Type::String => Err(CallError {
            function: "fmi3SetString",
            status: fmi_boundary::import::Status::Error,
            message: Some("String variables cannot be exchanged as numbers".into()),
        }),
    }
}

type Fmi3InstanceRef = Fmu3Instance;

impl FmuSlave {
    /// fmi2Instantiate or fmi3InstantiateCoSimulation, with a logger that forwards to
    /// this program's log.
    pub fn instantiate(
        fmu: Arc<LoadedFmu>,
        name: &str,
        logging_on: bool,
    ) -> Result<FmuSlave, Error> {
        let refused = |function: &str, e: CallError| {
            // an archive whose binary refuses its own modelDescription (a GUID that does
            // not match, say) is bad input, not a failed simulation
            Error::Input(format!(
                "{}: {function} was refused: {e}",
                fmu.path.display()
            ))
        };
        let instance = match &fmu.library {
            FmuLibrary::V2(library) => Instance::V2(
                FmuInstance::instantiate(
                    library.clone(),
                    name,
                    &fmu.description.guid,
                    &fmu.resource_location(),
                    LogSink::to_log(),
                    logging_on,
                )
                .map_err(|e| refused("fmi2Instantiate", e))?,
            ),
            FmuLibrary::V3(library) => Instance::V3(
                Fmu3Instance::instantiate(
                    library.clone(),
                    name,
                    &fmu.description.guid,
                    &fmu.resource_path(),
                    LogSink::to_log(),
                    logging_on,
                )
                .map_err(|e| refused("fmi3InstantiateCoSimulation", e))?,
            ),
        };
        // the arrays' start values, for element-wise setting (an array without start
        // values, one resized in Configuration Mode say, is read from the FMU when an
        // element of it is first set)
        // (an array's elements have start values all or none: model_description3)
        let mut arrays: HashMap<u32, Vec<f64>> = HashMap::new();
        if let Some(layout) = &fmu.description.fmi3 {
            for (v, place) in fmu.description.variables.iter().zip(&layout.places) {
                if let (Some((index, count)), Some(_)) = (place.element, &v.start) {
                    let values = arrays.entry(place.vr).or_insert_with(|| vec![0.0; count]);
                    values[index] = start_number(v);
                }
            }
        }
        let mut slave = FmuSlave {
            instance,
            fmu: fmu.clone(),
            booleans: Vec::new(),
            arrays,
            last_step: None,
        };
        if !fmu.configuration.is_empty() {
            slave.configure()?;
        }
        Ok(slave)
    }

    /// FMI 3.0's Configuration Mode: the structural parameters of the FMU's
    /// configuration set between fmi3EnterConfigurationMode and
    /// fmi3ExitConfigurationMode, right after instantiation.
    fn configure(&mut self) -> Result<(), Error> {
        let fmu = self.fmu.clone();
        let name = self.instance.name().to_string();
        let refused = |function: &str, e: CallError| {
            Error::Input(format!("{name}: {function} was refused: {e}"))
        };
        let Instance::V3(instance) = &mut self.instance else {
            unreachable!("only FMI 3.0 FMUs are configured")
        };
        instance
            .enter_configuration_mode()
            .map_err(|e| refused("fmi3EnterConfigurationMode", e))?;
        for parameter in &fmu.configuration {
            // the value as the copy parsed it, in the system's kinds (no text read again)
            let value = match &parameter.value {
                ConfiguredValue::Integer(x) => Value::Integer(i64::try_from(*x).map_err(|_| {
                    Error::Input(format!(
                        "{name}: structural parameter {} = {x} is beyond what a system value holds (2^63 - 1)",
                        parameter.name
                    ))
                })?),
                ConfiguredValue::Real(x) => Value::Real(*x),
                ConfiguredValue::Boolean(b) => Value::Boolean(*b),
                ConfiguredValue::String(text) => Value::String(text.clone()),
            };
            self.set_value(parameter.variable, &value)?;
        }
        let Instance::V3(instance) = &mut self.instance else {
            unreachable!()
        };
        instance
            .exit_configuration_mode()
            .map_err(|e| refused("fmi3ExitConfigurationMode", e))
    }

    /// The FMI 3.0 place of variable `i`.
    fn place(&self, variable: usize) -> Fmi3Place {
        self.fmu
            .description
            .fmi3
            .as_ref()
            .map(|l| l.places[variable])
            .expect("an FMI 3.0 FMU has a place for every variable")
    }

    /// Set a start value or parameter by variable index (before initialisation ends).
    pub fn set_value(&mut self, variable: usize, value: &Value) -> Result<(), Error> {
        let v = &self.fmu.description.variables[variable];
        let name = v.name.clone();
        if let Instance::V3(_) = self.instance {
            return self.set_value3(variable, value).map_err(|e| match e {
                Err(message) => Error::Input(message),
                Ok(e) => Error::Input(format!(
                    "{}: setting {name} = {value} was refused: {e}",
                    self.instance.name()
                )),
            });
        }
        let Instance::V2(instance) = &mut self.instance else {
            unreachable!()
        };
        let vr = [v.value_reference];
        let result = match (v.kind, value) {
            (VariableType::Real, Value::Real(x)) => instance.set_real(&vr, &[*x]),
            (VariableType::Real, Value::Integer(x)) => instance.set_real(&vr, &[*x as f64]),
            (VariableType::Integer | VariableType::Enumeration, Value::Integer(x)) => {
                let x = i32::try_from(*x).map_err(|_| {
                    Error::Input(format!("{} = {x} does not fit an Integer", v.name))
                })?;
                instance.set_integer(&vr, &[x])
            }
            (VariableType::Boolean, Value::Boolean(b)) => instance.set_boolean(&vr, &[*b as i32]),
            (VariableType::String, Value::String(text)) => {
                if text.contains('\0') {
                    return Err(Error::Input(format!(
                        "{} = {text:?} holds a NUL character",
                        v.name
                    )));
                }
                instance.set_string(&vr, &[text.as_str()])
            }
            _ => {
                return Err(Error::Input(format!(
                    "{} is {} but the value {value} is not",
                    v.name,
                    v.kind.name()
                )));
            }
        };
        result.map_err(|e| {
            Error::Input(format!(
                "{}: setting {} = {value} was refused: {e}",
                instance.name, v.name
            ))
        })
    }

    /// FMI 3.0's set_value: Err(Err(message)) for a value of the wrong type or range,
    /// Err(Ok(call error)) for a refusal by the FMU.
    fn set_value3(
        &mut self,
        variable: usize,
        value: &Value,
    ) -> Result<(), Result<CallError, String>> {
        let v = &self.fmu.description.variables[variable];
        let place = self.place(variable);
        let number = match (place.kind.exchanged(), value) {
            (VariableType::Real, Value::Real(x)) => *x,
            (VariableType::Real, Value::Integer(x)) => *x as f64,
            (VariableType::Integer | VariableType::Enumeration, Value::Integer(x)) => {
                let (min, max) = place.kind.integer_range().unwrap_or((f64::MIN, f64::MAX));
                if (*x as f64) < min || (*x as f64) > max {
                    return Err(Err(format!(
                        "{} = {x} does not fit its type {}",
                        v.name,
                        place.kind.name()
                    )));
                }
                if matches!(
                    place.kind,
                    Fmi3Type::Int64 | Fmi3Type::Enumeration | Fmi3Type::UInt64
                ) && place.element.is_none()
                {
                    // exactly, not through a double
                    let Instance::V3(instance) = &mut self.instance else {
                        unreachable!()
                    };
                    return match place.kind {
                        Fmi3Type::UInt64 => instance.set_uint64(&[place.vr], &[*x as u64]),
                        _ => instance.set_int64(&[place.vr], &[*x]),
                    }
                    .map_err(Ok);
                }
                *x as f64
            }
            (VariableType::Boolean, Value::Boolean(b)) => *b as i32 as f64,
            (VariableType::String, Value::String(text)) => {
                if text.contains('\0') {
                    return Err(Err(format!("{} = {text:?} holds a NUL character", v.name)));
                }
                if place.element.is_some() {
                    return Err(Err(format!(
                        "{}: String array elements cannot be set one by one",
                        v.name
                    )));
                }
                let Instance::V3(instance) = &mut self.instance else {
                    unreachable!()
                };
                return instance
                    .set_string(&[place.vr], &[text.as_str()])
                    .map_err(Ok);
            }
            _ => {
                return Err(Err(format!(
                    "{} is {} ({}) but the value {value} is not",
                    v.name,
                    v.kind.name(),
                    place.kind.name()
                )));
            }
        };
        self.set_numbers3(&[v.value_reference], &[number], Some(variable))
            .map_err(Ok)
    }

    /// FMI 3.0: write numbers to the variables with exchange ids `ids` (array elements
    /// through their whole array). `known` is the variable index of a single id, when
    /// the caller has it.
    fn set_numbers3(
        &mut self,
        ids: &[u32],
        values: &[f64],
        known: Option<usize>,
    ) -> Result<(), CallError> {
        let fmu = self.fmu.clone();
        let layout = fmu.description.fmi3.as_ref().expect("FMI 3.0");
        let Instance::V3(instance) = &mut self.instance else {
            unreachable!()
        };
        for (k, (id, value)) in ids.iter().zip(values).enumerate() {
            let variable = match (known, k) {
                (Some(i), 0) => i,
                _ => fmu.index_of_exchange_id(*id).ok_or_else(|| CallError {
                    function: "fmi3Set",
                    status: fmi_boundary::import::Status::Error,
                    message: Some(format!("no variable has exchange id {id}")),
                })?,
            };
            let place = layout.places[variable];
            match place.element {
                None => set3(instance, place.kind, place.vr, &[*value])?,
                Some((index, count)) => {
                    let array = match self.arrays.entry(place.vr) {
                        std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                        std::collections::hash_map::Entry::Vacant(e) => {
                            e.insert(get3(instance, place.kind, place.vr, count)?)
                        }
                    };
                    array[index] = *value;
                    set3(instance, place.kind, place.vr, array)?;
                }
            }
        }
        Ok(())
    }

    /// FMI 3.0: read the variables with exchange ids `ids` as numbers (an array read
    /// once per call, whatever number of its elements is asked for).
    fn get_numbers3(&mut self, ids: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        let fmu = self.fmu.clone();
        let layout = fmu.description.fmi3.as_ref().expect("FMI 3.0");
        let Instance::V3(instance) = &mut self.instance else {
            unreachable!()
        };
        let mut read: HashMap<u32, Vec<f64>> = HashMap::new();
        for (id, o) in ids.iter().zip(out.iter_mut()) {
            let variable = fmu.index_of_exchange_id(*id).ok_or_else(|| CallError {
                function: "fmi3Get",
                status: fmi_boundary::import::Status::Error,
                message: Some(format!("no variable has exchange id {id}")),
            })?;
            let place = layout.places[variable];
            *o = match place.element {
                None => get3(instance, place.kind, place.vr, 1)?[0],
                Some((index, count)) => {
                    if !read.contains_key(&place.vr) {
                        read.insert(place.vr, get3(instance, place.kind, place.vr, count)?);
                    }
                    read[&place.vr][index]
                }
            };
        }
        Ok(())
    }

    /// The C integers for a batch of `n` Integers or Booleans (the scratch grows to the
    /// largest batch and is neither shrunk nor cleared).
    fn scratch(booleans: &mut Vec<i32>, n: usize) -> &mut [i32] {
        if booleans.len() < n {
            booleans.resize(n, 0);
        }
        &mut booleans[..n]
    }

    /// Booleans (`boolean`) or Integers, converted straight from the C integers.
    #[inline(never)]
    fn get_discrete(
        &mut self,
        boolean: bool,
        vrs: &[u32],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        let Instance::V2(instance) = &mut self.instance else {
            return self.get_numbers3(vrs, out).map_err(slave_error);
        };
        let values = Self::scratch(&mut self.booleans, vrs.len());
        if boolean {
            instance.get_boolean(vrs, values)
        } else {
            instance.get_integer(vrs, values)
        }
        .map_err(slave_error)?;
        for (o, v) in out.iter_mut().zip(values.iter()) {
            *o = if boolean {
                (*v != 0) as i32 as f64
            } else {
                *v as f64
            };
        }
        Ok(())
    }

    /// Booleans (`boolean`: true when nonzero) or Integers (truncated toward zero).
    #[inline(never)]
    fn set_discrete(
        &mut self,
        boolean: bool,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<(), SlaveError> {
        let Instance::V2(instance) = &mut self.instance else {
            return self.set_numbers3(vrs, values, None).map_err(slave_error);
        };
        let scratch = Self::scratch(&mut self.booleans, values.len());
        for (s, v) in scratch.iter_mut().zip(values) {
            *s = if boolean {
                (*v != 0.0) as i32
            } else {
                *v as i32
            };
        }
        if boolean {
            instance.set_boolean(vrs, scratch)
        } else {
            instance.set_integer(vrs, scratch)
        }
        .map_err(slave_error)
    }

    /// Reals: one fmi2GetReal; FMI 3.0: one fmi3GetFloat64 when every id is a scalar
    /// Float64 (its own value reference), else value by value.
    #[inline(always)]
    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), SlaveError> {
        match &mut self.instance {
            Instance::V2(instance) => instance.get_real(vrs, out).map_err(slave_error),
            Instance::V3(instance) => {
                if self.fmu.all_scalar_float64(vrs) {
                    instance.get_float64(vrs, out).map_err(slave_error)
                } else {
                    self.get_numbers3(vrs, out).map_err(slave_error)
                }
            }
        }
    }

    #[inline(always)]
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), SlaveError> {
        match &mut self.instance {
            Instance::V2(instance) => instance.set_real(vrs, values).map_err(slave_error),
            Instance::V3(instance) => {
                if self.fmu.all_scalar_float64(vrs) {
                    instance.set_float64(vrs, values).map_err(slave_error)
                } else {
                    self.set_numbers3(vrs, values, None).map_err(slave_error)
                }
            }
        }
    }
}

/// A number from a variable's start value text (0 where it has none or it is not one).
fn start_number(v: &cosim_fmu::description::ScalarVariable) -> f64 {
    match v.start.as_deref().map(str::trim) {
        Some("true") => 1.0,
        Some("false") => 0.0,
        Some(text) => text.parse().unwrap_or(0.0),
        None => 0.0,
    }
}

impl Slave for FmuSlave {
    fn name(&self) -> &str {
        self.instance.name()
    }

    fn terminate(&mut self) {
        // refused (and logged by the FMU) only in states where it is not allowed,
        // after a failure: the instance is freed either way
        let _ = self.instance.terminate();
    }
    fn last_successful_time(&mut self) -> Option<f64> {
        match &mut self.instance {
            Instance::V2(i) => i.last_successful_time(),
            Instance::V3(_) => self.last_step.map(|r| r.last_successful_time),
        }
    }
    #[inline(always)]
    fn get_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.get_reals(vrs, out),
            VariableType::Boolean => self.get_discrete(true, vrs, out),
            VariableType::Integer | VariableType::Enumeration => self.get_discrete(false, vrs, out),
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    #[inline(always)]
    fn set_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.set_reals(vrs, values),
            VariableType::Boolean => self.set_discrete(true, vrs, values),
            VariableType::Integer | VariableType::Enumeration => {
                self.set_discrete(false, vrs, values)
            }
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        self.get_reals(vr, values)
    }
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), SlaveError> {
        self.set_reals(vr, values)
    }
    fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), SlaveError> {
        let mut numbers = vec![0.0; vr.len()];
        self.get_discrete(false, vr, &mut numbers)?;
        for (v, n) in values.iter_mut().zip(numbers) {
            *v = n as i32;
        }
        Ok(())
    }
    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), SlaveError> {
        let numbers: Vec<f64> = values.iter().map(|v| *v as f64).collect();
        self.set_discrete(false, vr, &numbers)
    }
    fn get_boolean(&mut self, vr: &[u32], values: &mut [bool]) -> Result<(), SlaveError> {
        let mut numbers = vec![0.0; vr.len()];
        self.get_discrete(true, vr, &mut numbers)?;
        for (v, n) in values.iter_mut().zip(numbers) {
            *v = n != 0.0;
        }
        Ok(())
    }
    fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), SlaveError> {
        let numbers: Vec<f64> = values.iter().map(|b| *b as i32 as f64).collect();
        self.set_discrete(true, vr, &numbers)
    }
    #[inline(always)]
    fn do_step(&mut self, time: f64, step: f64) -> Result<StepResult, SlaveError> {
        match &mut self.instance {
            Instance::V2(instance) => match instance.do_step(time, step).map_err(slave_error)? {
                StepOutcome::Completed => Ok(StepResult::Completed),
                StepOutcome::Discarded { terminate } => Ok(StepResult::Discarded { terminate }),
            },
            Instance::V3(instance) => {
                let report = instance.do_step(time, step).map_err(slave_error)?;
                self.last_step = Some(report);
                if report.event_handling_needed {
                    return Err(SlaveError {
                        message: "fmi3DoStep asked for event handling (eventHandlingNeeded), but the FMU was instantiated without Event Mode".into(),
                    });
                }
                Ok(if report.discarded || report.terminate_simulation {
                    // an FMU that asks to stop ends the run at the time it reached
                    StepResult::Discarded {
                        terminate: report.terminate_simulation,
                    }
                } else {
                    StepResult::Completed
                })
            }
        }
    }
}

/// The type a variable's value is exchanged as: an Enumeration as an Integer (FMI 2.0
/// has no fmi2GetEnumeration).
pub fn exchanged_as(t: VariableType) -> VariableType {
    match t {
        VariableType::Enumeration => VariableType::Integer,
        other => other,
    }
}

/// Options that are not in the system file.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub ordering: Option<Ordering>,
    pub step: Option<f64>,
    /// extra parameters per FMU name, applied after the file's
    pub overrides: Vec<(String, String, Value)>,
    pub logging_on: bool,
    /// record only these of the system's signals (None: all)
    pub record_only: Option<Vec<String>>,
}

/// A loaded system, ready to be run any number of times (with different overrides).
pub struct LoadedSystem {
    pub system: System,
    pub fmus: Vec<Arc<LoadedFmu>>,
    /// connections, schedule and observed signals, resolved once for every run
    pub resolved: Resolved,
}

/// What every run of a loaded system shares: its connections to value references, the
/// exchange schedule, the feedthrough and the signals observed.
#[derive(Debug, Clone, Default)]
pub struct Resolved {
    pub connections: Vec<Connection>,
    pub order: Vec<Vec<usize>>,
    pub feedthrough: Vec<Feedthrough>,
    pub outputs: HashSet<VariableRef>,
    pub observed: Vec<(String, VariableRef)>,
    /// `safe_inputs`: the name, the input and its value
    pub safe_inputs: Vec<(String, VariableRef, f64)>,
}

/// The outcome of one run.
pub struct RunResult {
    pub recording: Recording,
    pub end: RunEnd,
    pub step: f64,
    pub steps: u64,
    /// seconds spent in the master loop (stepping and exchanging)
    pub stepping_seconds: f64,
}

/// The model identifiers of FMUs that drive a device at a patient (FesStimulator: a
/// RehaStim 2): a system with one runs only paced to the wall clock.
pub const DEVICE_MODELS: [&str; 1] = ["FesStimulator"];

impl LoadedSystem {
    /// The system's FMUs that drive a device ([`DEVICE_MODELS`]), by their names.
    pub fn devices(&self) -> Vec<String> {
        self.fmus
            .iter()
            .zip(&self.system.spec.fmu)
            .filter(|(f, _)| {
                DEVICE_MODELS.contains(&f.description.co_simulation.model_identifier.as_str())
            })
            .map(|(_, e)| e.name.get_ref().clone())
            .collect()
    }

    /// Refuse to run a system that drives a device faster than the wall clock (every
    /// command but a paced one): before any FMU is instantiated, so before any port
    /// is opened.
    pub fn refuse_devices_unpaced(&self, command: &str) -> Result<(), Error> {
        let devices = self.devices();
        if devices.is_empty() {
            return Ok(());
        }
        Err(Error::Input(format!(
            "{}: {} drives a stimulator at a patient ({}), which {command} would run faster than the wall clock; run it with --real-time (fes-ilc run or session)",
            self.system.file.display(),
            devices.join(", "),
            DEVICE_MODELS.join(", ")
        )))
    }

    /// The files this system was loaded from (its description and its FMUs), which a
    /// command's outputs must not replace.
    pub fn input_files(&self) -> Vec<std::path::PathBuf> {
        let mut files = vec![self.system.file.clone()];
        files.extend(self.fmus.iter().map(|f| f.path.clone()));
        files
    }

    pub fn load(system: System, max_unpacked_bytes: u64) -> Result<LoadedSystem, Error> {
        let mut fmus: Vec<Arc<LoadedFmu>> = Vec::new();
        // one unpacked copy (and one loaded library) per distinct archive: 2,000
        // instances of one FMU need one, not 2,000 (an FMU that can be instantiated only
        // once per process gets a copy of its own for each)
        let mut unpacked: std::collections::HashMap<std::path::PathBuf, Arc<LoadedFmu>> =
            std::collections::HashMap::new();
        for i in 0..system.spec.fmu.len() {
            let path = system.fmu_path(i);
            // missing, a folder or not a regular file: named at the entry's line
            if let Err(problem) = cosim_base::input::check_input_file(&path) {
                let entry = &system.spec.fmu[i];
                return Err(system.error(entry.path.span(), format!("FMU file {problem}")));
            }
            let key = path.canonicalize().unwrap_or_else(|_| path.clone());
            if let Some(shared) = unpacked.get(&key) {
                fmus.push(shared.clone());
                continue;
            }
            let fmu = archive::load(&path, max_unpacked_bytes).map_err(|e| {
                // inside an unpacked SSP the path means nothing to the user: name the
                // component and its line instead, and the FMU by its place in the archive
                match &system.unpacked {
                    Some(folder) => {
                        let inside = folder.path().display().to_string();
                        let message = e
                            .to_string()
                            .replace(&format!("{inside}/"), "")
                            .replace(&inside, "");
                        system.error(
                            system.spec.fmu[i].path.span(),
                            format!("component {}: {message}", system.spec.fmu[i].name.get_ref()),
                        )
                    }
                    None => e,
                }
            })?;
            let fmu = Arc::new(fmu);
            if !fmu
                .description
                .co_simulation
                .can_be_instantiated_only_once_per_process
            {
                unpacked.insert(key, fmu.clone());
            }
            fmus.push(fmu);
        }
        // FMI 3.0: an FMU whose structural parameters the system sets is configured
        // (its arrays resized) before anything is resolved against its description
        for (i, fmu) in fmus.iter_mut().enumerate() {
            let values = system.structural_parameters(i, &fmu.description)?;
            if !values.is_empty() {
                *fmu = Arc::new(fmu.configured(&values).map_err(|e| {
                    let entry = &system.spec.fmu[i];
                    system.error(
                        entry.path.span(),
                        format!("component {}: {e}", entry.name.get_ref()),
                    )
                })?);
            }
        }
        let mut loaded = LoadedSystem {
            system,
            fmus,
            resolved: Resolved::default(),
        };
        // check everything that can be checked before running, and resolve it once
        let descriptions = loaded.descriptions();
        loaded.system.check_connectors(&descriptions)?;
        for (i, d) in descriptions.iter().enumerate() {
            loaded.system.parameters(i, d)?;
        }
        let resolved = loaded.resolve(&descriptions)?;
        loaded.resolved = resolved;
        Ok(loaded)
    }

    fn resolve(&self, descriptions: &[&ModelDescription]) -> Result<Resolved, Error> {
        let spec = &self.system.spec;
        let reference = |e: &cosim_system::system::Endpoint| {
            let v = &descriptions[e.component].variables[e.variable];
            VariableRef {
                slave: e.component,
                kind: exchanged_as(v.kind),
                vr: v.value_reference,
            }
        };
        let connections: Vec<Connection> = self
            .system
            .connections(descriptions)?
            .iter()
            .map(|c| Connection {
                from: reference(&c.from),
                to: reference(&c.to),
                label: c.label.clone(),
                transformation: c.transformation,
            })
            .collect();
        let mut feedthrough = Vec::new();
        let mut outputs = HashSet::new();
        for (c, d) in descriptions.iter().enumerate() {
            let make = |i: usize| VariableRef {
                slave: c,
                kind: exchanged_as(d.variables[i].kind),
                vr: d.variables[i].value_reference,
            };
            for (i, v) in d.variables.iter().enumerate() {
                if v.causality == Causality::Output {
                    outputs.insert(make(i));
                }
            }
            for (output, inputs) in d.feedthrough() {
                for input in inputs {
                    feedthrough.push(Feedthrough {
                        input: make(input),
                        output: make(output),
                    });
                }
            }
        }
        let name_of = |v: VariableRef| {
            let d = descriptions[v.slave];
            let var = d
                .variables
                .iter()
                .find(|x| x.value_reference == v.vr && exchanged_as(x.kind) == v.kind);
            format!(
                "{}.{}",
                spec.fmu[v.slave].name.get_ref(),
                var.map_or("?", |x| x.name.as_str())
            )
        };
        let order = cosim_algorithm::exchange_order(&connections, &feedthrough, &name_of)
            .map_err(|e| Error::Input(format!("{}: {e}", self.system.file.display())))?;
        Ok(Resolved {
            connections,
            order,
            feedthrough,
            outputs,
            observed: self.recorded(descriptions)?,
            safe_inputs: self.safe_inputs(descriptions)?,
        })
    }

    /// A parameter's value as runs use it before overrides: the system file's value,
    /// else the FMU's start value; None when neither is a number.
    pub fn value_in_force(&self, fmu: usize, name: &str) -> Option<f64> {
        let configured = self.system.spec.fmu[fmu]
            .parameters
            .iter()
            .find(|(k, _)| k.get_ref() == name)
            .and_then(|(_, v)| match v.get_ref() {
                Value::Real(x) => Some(*x),
                Value::Integer(x) => Some(*x as f64),
                Value::Boolean(b) => Some(*b as i32 as f64),
                Value::String(_) => None,
            });
        configured.or_else(|| {
            self.fmus[fmu]
                .description
                .variable(name)
                .and_then(|v| v.start.as_deref())
                .and_then(|s| s.parse().ok())
        })
    }

    /// `fmu.variable=value` as overrides: one, or for an FMI 3.0 array named whole
    /// (`fmu.gains=1 0.5 -2`) one per element, its values in order (or one for all).
    pub fn parse_overrides(&self, text: &str) -> Result<Vec<(String, String, Value)>, Error> {
        let Some((target, value)) = text.split_once('=') else {
            return Ok(vec![self.parse_override(text)?]);
        };
        let target = target.trim();
        let array = self.system.fmu_of(target).and_then(|index| {
            let fmu = self.system.spec.fmu[index].name.get_ref();
            let name = target.get(fmu.len() + 1..)?;
            let description = &self.fmus[index].description;
            description.variable(name).is_none().then_some(())?;
            let layout = description.fmi3.as_ref()?;
            layout.arrays.iter().find(|a| a.name == name)?;
            let prefix = format!("{name}[");
            let elements: Vec<String> = description
                .variables
                .iter()
                .filter(|v| v.name.starts_with(&prefix))
                .map(|v| v.name.clone())
                .collect();
            Some((fmu.clone(), name.to_string(), elements))
        });
        let Some((fmu, name, elements)) = array else {
            return Ok(vec![self.parse_override(text)?]);
        };
        let values: Vec<&str> = value.split_whitespace().collect();
        if !(values.len() == 1 || values.len() == elements.len()) {
            return Err(Error::Input(format!(
                "--set {text}: {fmu}.{name} is an array of {} elements: give one value for all, or {} values",
                elements.len(),
                elements.len()
            )));
        }
        elements
            .iter()
            .enumerate()
            .map(|(k, element)| {
                let v = if values.len() == 1 {
                    values[0]
                } else {
                    values[k]
                };
                self.parse_override(&format!("{fmu}.{element}={v}"))
            })
            .collect()
    }

    /// `fmu.variable=value` as an override, the value read as the variable's type.
    pub fn parse_override(&self, text: &str) -> Result<(String, String, Value), Error> {
        let (target, value) = text
            .split_once('=')
            .ok_or_else(|| Error::Input(format!("--set {text}: expected fmu.variable=value")))?;
        let target = target.trim();
        let (index, fmu) = self
            .system
            .fmu_of(target)
            .map(|i| (i, self.system.spec.fmu[i].name.get_ref().clone()))
            .ok_or_else(|| {
                Error::Input(format!(
                    "--set {text}: no FMU of {} is named by {target}",
                    self.system.file.display()
                ))
            })?;
        let name = &target[fmu.len() + 1..];
        let description = &self.fmus[index].description;
        let variable = description.variable(name).ok_or_else(|| {
            Error::Input(format!(
                "--set {text}: {fmu} ({}) has no variable {name}",
                description.model_name
            ))
        })?;
        // what running the system would refuse, refused here too (an exported system
        // must run): only parameters and inputs are set, with finite values in range
        if variable.causality == Causality::StructuralParameter {
            return Err(Error::Input(format!(
                "--set {text}: {fmu}.{name} is a structural parameter (it sizes arrays, which connections and records name): set it in the parameters of {fmu} in the system file"
            )));
        }
        if !matches!(variable.causality, Causality::Parameter | Causality::Input)
            || variable.variability == cosim_fmu::description::Variability::Constant
        {
            return Err(Error::Input(format!(
                "--set {text}: {fmu}.{name} cannot be set: it is a {} {}",
                variable.variability, variable.causality
            )));
        }
        let value = cosim_system::value::parse_value(variable, value)?;
        let number = match &value {
            Value::Real(x) => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            Value::Boolean(_) | Value::String(_) => None,
        };
        if let Some(x) = number {
            if !x.is_finite() {
                return Err(Error::Input(format!(
                    "--set {text}: {fmu}.{name} must be a finite number"
                )));
            }
            if let Some(min) = variable.min.filter(|min| x < *min) {
                return Err(Error::Input(format!(
                    "--set {text}: {fmu}.{name} = {x} is below its minimum {min}"
                )));
            }
            if let Some(max) = variable.max.filter(|max| x > *max) {
                return Err(Error::Input(format!(
                    "--set {text}: {fmu}.{name} = {x} is above its maximum {max}"
                )));
            }
        }
        Ok((fmu, name.to_string(), value))
    }

    pub fn descriptions(&self) -> Vec<&ModelDescription> {
        self.fmus.iter().map(|f| &f.description).collect()
    }

    /// Observe `name` (an FMU's variable, `fmu.variable`) in every run as well, if it is
    /// not observed already: a sweep's figures on a signal the system does not record.
    pub fn observe(&mut self, name: &str) -> Result<(), Error> {
        let name = name.trim();
        if self.resolved.observed.iter().any(|(n, _)| n == name) {
            return Ok(());
        }
        let descriptions = self.descriptions();
        let e = self.system.endpoint(name, 0..0, &descriptions)?;
        let v = &descriptions[e.component].variables[e.variable];
        if matches!(v.kind, VariableType::String) {
            return Err(Error::Input(format!(
                "{name} is a String and cannot be observed"
            )));
        }
        let reference = VariableRef {
            slave: e.component,
            kind: exchanged_as(v.kind),
            vr: v.value_reference,
        };
        self.resolved.observed.push((name.to_string(), reference));
        Ok(())
    }

    pub(crate) fn recorded(
        &self,
        descriptions: &[&ModelDescription],
    ) -> Result<Vec<(String, VariableRef)>, Error> {
        let mut out = Vec::new();
        for r in &self.system.spec.record {
            let e = self.system.endpoint(r.get_ref(), r.span(), descriptions)?;
            let v = &descriptions[e.component].variables[e.variable];
            if matches!(v.kind, VariableType::String) {
                return Err(self.system.error(
                    r.span(),
                    format!("{} is a String and cannot be recorded", r.get_ref()),
                ));
            }
            out.push((
                r.get_ref().trim().to_string(),
                VariableRef {
                    slave: e.component,
                    kind: exchanged_as(v.kind),
                    vr: v.value_reference,
                },
            ));
        }
        self.check_metrics(descriptions)?;
        Ok(out)
    }

    /// The [metrics] signals are outputs of the kind each role needs: the trial index an
    /// Integer (a Real such as the stimulation would make every sample a trial), the rest
    /// flag a Boolean, the others Reals.
    fn check_metrics(&self, descriptions: &[&ModelDescription]) -> Result<(), Error> {
        let Some(m) = &self.system.spec.metrics else {
            return Ok(());
        };
        let mut roles: Vec<(&str, &toml::Spanned<String>, VariableType)> = vec![
            ("trial", &m.trial, VariableType::Integer),
            ("reference", &m.reference, VariableType::Real),
            ("output", &m.output, VariableType::Real),
        ];
        roles.extend(
            m.velocity
                .iter()
                .map(|v| ("velocity", v, VariableType::Real)),
        );
        roles.extend(
            m.velocity_limit
                .iter()
                .map(|v| ("velocity_limit", v, VariableType::Real)),
        );
        roles.extend(m.rest.iter().map(|v| ("rest", v, VariableType::Boolean)));
        for (role, signal, kind) in roles {
            let e = self
                .system
                .endpoint(signal.get_ref(), signal.span(), descriptions)?;
            let v = &descriptions[e.component].variables[e.variable];
            if v.kind != kind || v.causality != Causality::Output {
                let article = |k: VariableType| {
                    if k == VariableType::Integer {
                        "an"
                    } else {
                        "a"
                    }
                };
                return Err(self.system.error(
                    signal.span(),
                    format!(
                        "[metrics] {role} = {:?}: expected {} {} output, but {} is {} {} {}",
                        signal.get_ref(),
                        article(kind),
                        kind.name(),
                        signal.get_ref().trim(),
                        article(v.kind),
                        v.kind.name(),
                        v.causality
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The communication step: the option, the file, or the first FMU's default experiment.
    pub fn step(&self, options: &RunOptions) -> Result<f64, Error> {
        options
            .step
            .or(self.system.spec.step)
            .or_else(|| {
                self.fmus
                    .iter()
                    .find_map(|f| f.description.default_experiment.step_size)
            })
            .ok_or_else(|| {
                Error::Input(format!(
                    "{}: no step given and no FMU has a default step size",
                    self.system.file.display()
                ))
            })
    }

    /// The run's start, stop, step and number of steps.
    pub fn timing(&self, options: &RunOptions) -> Result<(f64, f64, f64, u64), Error> {
        let spec = &self.system.spec;
        let step = self.step(options)?;
        // the step first: the stop time of a trial-counted run is computed from it
        cosim_fmu::limits::check_step(&self.system.file.display().to_string(), step)?;
        let start = spec.start_time.unwrap_or(0.0);
        let stop = match (spec.stop_time, spec.trials) {
            (Some(stop), _) => stop,
            (None, Some(0)) => {
                return Err(Error::Input(format!(
                    "{}: trials must be at least 1",
                    self.system.file.display()
                )));
            }
            (None, Some(trials)) => {
                start + trials as f64 * (spec.trial_duration.unwrap_or(0.0) + step)
            }
            (None, None) => self
                .fmus
                .iter()
                .find_map(|f| f.description.default_experiment.stop_time)
                .ok_or_else(|| {
                    Error::Input(format!(
                        "{}: give stop_time or trials",
                        self.system.file.display()
                    ))
                })?,
        };
        let file = self.system.file.display().to_string();
        let count = cosim_fmu::limits::steps(&file, start, stop, step)?;
        cosim_fmu::limits::recorded(&file, count, spec.record.len())?;
        let steps = count as f64;
        if ((stop - start) / step - steps).abs() >= 1e-6 {
            return Err(Error::Input(format!(
                "{}: the step {step} does not divide the run from {start} to {stop} into whole steps",
                self.system.file.display()
            )));
        }
        Ok((start, stop, step, steps as u64))
    }

    /// Instantiate every FMU, apply the parameters and overrides, and initialise.
    pub fn initialise(&self, options: &RunOptions) -> Result<Vec<FmuSlave>, Error> {
        let spec = &self.system.spec;
        let (start, stop, _, _) = self.timing(options)?;
        let mut slaves: Vec<FmuSlave> = Vec::new();
        for (i, fmu) in self.fmus.iter().enumerate() {
            let name = spec.fmu[i].name.get_ref();
            let mut slave = FmuSlave::instantiate(fmu.clone(), name, options.logging_on)?;
            let fail = |e: CallError| Error::Simulation(format!("{name}: {e}"));
            slave
                .instance
                .setup_experiment(start, Some(stop))
                .map_err(fail)?;
            slave.instance.enter_initialization_mode().map_err(fail)?;
            for (variable, value) in self.system.parameters(i, &fmu.description)? {
                // structural parameters were set in Configuration Mode
                if fmu.description.variables[variable].causality != Causality::StructuralParameter {
                    slave.set_value(variable, &value)?;
                }
            }
            for (fmu_name, parameter, value) in &options.overrides {
                if fmu_name == name {
                    let v = fmu
                        .description
                        .variables
                        .iter()
                        .position(|x| &x.name == parameter)
                        .ok_or_else(|| {
                            Error::Input(format!(
                                "{name} ({}) has no parameter {parameter}",
                                fmu.description.model_name
                            ))
                        })?;
                    slave.set_value(v, value)?;
                }
            }
            slave
                .instance
                .exit_initialization_mode()
                .map_err(|e| Error::Input(format!("{name}: {e}")))?;
            slaves.push(slave);
        }
        Ok(slaves)
    }

    /// Instantiate, initialise and run the system once, recording every observed
    /// signal; `progress` sees the index of each communication point.
    pub fn run(&self, options: &RunOptions, progress: impl FnMut(u64)) -> Result<RunResult, Error> {
        let mut recorder = Recorder::default();
        let mut progress = Progress(progress);
        let mut outcome = self.run_observed(options, &mut [&mut recorder, &mut progress])?;
        outcome.recording = recorder.recording;
        Ok(outcome)
    }

    /// Instantiate, initialise and run the system once, handing every communication
    /// point to the observers (the returned recording is empty).
    pub fn run_observed(
        &self,
        options: &RunOptions,
        observers: &mut [&mut dyn Observer],
    ) -> Result<RunResult, Error> {
        let slaves = self.initialise(options)?;
        self.run_initialised(slaves, options, observers)
    }

    /// Run instances that [`LoadedSystem::initialise`] made with the same `options`,
    /// handing every communication point to the observers (so that a caller can tell a
    /// refusal at initialisation from a failure of the run, initialising once).
    pub fn run_initialised(
        &self,
        slaves: Vec<FmuSlave>,
        options: &RunOptions,
        observers: &mut [&mut dyn Observer],
    ) -> Result<RunResult, Error> {
        self.run_initialised_paced(slaves, options, observers, None)
    }

    /// The system's safe inputs (`safe_inputs`), checked once when the system is
    /// loaded: each an input of its FMU (Real, Integer or Boolean) with a value of its
    /// type, a Real one finite.
    fn safe_inputs(
        &self,
        descriptions: &[&ModelDescription],
    ) -> Result<Vec<(String, VariableRef, f64)>, Error> {
        let system = &self.system;
        let mut safe = Vec::new();
        for (name, value) in &system.spec.safe_inputs {
            let e = system.endpoint(name.get_ref(), name.span(), descriptions)?;
            let v = &descriptions[e.component].variables[e.variable];
            let kind = exchanged_as(v.kind);
            if v.causality != Causality::Input || kind == VariableType::String {
                return Err(system.error(
                    name.span(),
                    format!(
                        "safe_inputs: {} is not a Real, Integer or Boolean input (it is a {:?} {:?})",
                        name.get_ref(),
                        v.kind,
                        v.causality
                    ),
                ));
            }
            let number = match value.get_ref() {
                cosim_system::value::Value::Real(x) if kind == VariableType::Real => *x,
                cosim_system::value::Value::Integer(i) if value.get_ref().fits(kind) => *i as f64,
                cosim_system::value::Value::Boolean(b) if kind == VariableType::Boolean => {
                    if *b {
                        1.0
                    } else {
                        0.0
                    }
                }
                other => {
                    return Err(system.error(
                        value.span(),
                        format!(
                            "safe_inputs: {} is a {:?} input, but its safe value {other} is not of that type",
                            name.get_ref(),
                            v.kind
                        ),
                    ));
                }
            };
            if !number.is_finite() {
                return Err(system.error(
                    value.span(),
                    format!("safe_inputs: {} must be a finite number", name.get_ref()),
                ));
            }
            safe.push((
                name.get_ref().trim().to_string(),
                VariableRef {
                    slave: e.component,
                    kind,
                    vr: v.value_reference,
                },
                number,
            ));
        }
        Ok(safe)
    }

    /// A run paced to the wall clock ([`crate::realtime`]), its timing streamed to
    /// `stream`'s timing.csv and, with `stream_signals`, every observed point to its
    /// signals.csv as the run goes, beside `observers`. The stream is finished (on disk)
    /// before the result is returned.
    pub fn run_real_time(
        &self,
        slaves: Vec<FmuSlave>,
        options: &RunOptions,
        pacing: &crate::realtime::PacingOptions,
        stream: crate::realtime::RecordStream,
        stream_signals: bool,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(RunResult, crate::realtime::TimingSummary), Error> {
        self.run_real_time_tapped(
            slaves,
            options,
            pacing,
            stream,
            stream_signals,
            observers,
            None,
        )
    }

    /// The same, every point's timing handed to `tap` too (a live view's feed).
    #[allow(clippy::too_many_arguments)]
    pub fn run_real_time_tapped(
        &self,
        slaves: Vec<FmuSlave>,
        options: &RunOptions,
        pacing: &crate::realtime::PacingOptions,
        stream: crate::realtime::RecordStream,
        stream_signals: bool,
        observers: &mut [&mut dyn Observer],
        tap: Option<crate::realtime::TimingTap>,
    ) -> Result<(RunResult, crate::realtime::TimingSummary), Error> {
        let mut pacer = crate::realtime::RealTimePacer::new(pacing.clone())
            .streaming_to(&stream)
            .tapped(tap);
        let mut signals = stream_signals.then(|| stream.recorder());
        let result = {
            let mut all: Vec<&mut dyn Observer> = Vec::with_capacity(observers.len() + 1);
            if let Some(s) = signals.as_mut() {
                all.push(s);
            }
            for o in observers.iter_mut() {
                all.push(&mut **o);
            }
            self.run_initialised_paced(slaves, options, &mut all, Some(&mut pacer))
        };
        let summary = pacer.summary();
        // the stream's writer ends when every sender is gone
        drop((pacer, signals));
        if summary.record_error.is_some() {
            // the writer failed (a full disk) and the run was stopped: the record stays
            // as its last sync left it, with its UNFINISHED file
            let _ = stream.finish(false);
        } else {
            stream.finish(true)?;
        }
        Ok((result?, summary))
    }

    /// The same, each point paced by `pacer` (a real-time run). A run the pacer stops
    /// ([`RunEnd::Stopped`]) sets the system's safe inputs, reads them back and
    /// terminates every FMU; its message says what was set.
    pub fn run_initialised_paced(
        &self,
        slaves: Vec<FmuSlave>,
        options: &RunOptions,
        observers: &mut [&mut dyn Observer],
        pacer: Option<&mut dyn cosim_algorithm::Pacer>,
    ) -> Result<RunResult, Error> {
        let safe = &self.resolved.safe_inputs;
        let (start, _, step, steps) = self.timing(options)?;
        let r = &self.resolved;
        let mut observed = r.observed.clone();
        if let Some(keep) = &options.record_only {
            observed.retain(|(name, _)| keep.iter().any(|k| k.trim() == name));
        }
        let mut execution = Execution {
            slaves: slaves.into_iter().map(Box::new).collect(),
            connections: r.connections.clone(),
            order: r.order.clone(),
            feedthrough: r.feedthrough.clone(),
            outputs: r.outputs.clone(),
            observed,
        };
        let config = RunConfig {
            start_time: start,
            step,
            steps,
            ordering: options.ordering.unwrap_or(Ordering::GaussSeidel),
            times: None,
            stop: Some(cosim_algorithm::StopFlag::process()),
        };
        let started = std::time::Instant::now();
        let mut end = execution.run_paced(&config, observers, pacer);
        let stepping_seconds = started.elapsed().as_secs_f64();
        if let RunEnd::Stopped { message, .. } = &mut end {
            let mut done = Vec::new();
            for (name, v, value) in safe {
                let slave = &mut execution.slaves[v.slave];
                let mut back = [f64::NAN];
                let result = slave
                    .set_numbers(v.kind, &[v.vr], &[*value])
                    .and_then(|_| slave.get_numbers(v.kind, &[v.vr], &mut back));
                done.push(match result {
                    Ok(()) => {
                        let shown = |x: f64| match v.kind {
                            VariableType::Boolean => (x != 0.0).to_string(),
                            _ => fmi_boundary::model::short_number(x),
                        };
                        format!("{name} = {} (read back {})", shown(*value), shown(back[0]))
                    }
                    Err(e) => format!("{name}: could not be set ({})", e.message),
                });
            }
            execution.terminate();
            message.push_str(&if done.is_empty() {
                "; no safe_inputs in the system; every FMU terminated".to_string()
            } else {
                format!("; set {} and terminated every FMU", done.join(", "))
            });
        }
        // fmi2Terminate after a completed run or one the FMU ended; after a failure the
        // instances are in the error state, from which FMI 2.0 allows only
        // fmi2FreeInstance (or a reset)
        if matches!(end, RunEnd::Completed | RunEnd::Terminated { .. }) {
            execution.terminate();
        }
        Ok(RunResult {
            recording: Recording::default(),
            end,
            step,
            steps,
            stepping_seconds,
        })
    }
}
