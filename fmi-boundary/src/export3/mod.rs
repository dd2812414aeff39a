//! The FMI 3.0 co-simulation API, generic over the same [`Model`] as the FMI 2.0 layer
//! ([`crate::export`]), so that each model is written once.
//!
//! Each public function here is the body of one `fmi3*` export; [`crate::export_fmu3!`]
//! generates the `extern "C"` symbols. Every entry, as in the FMI 2.0 layer:
//! 1. catches panics (a panic never crosses into the host),
//! 2. checks that the instance pointer is a live FMI 3.0 instance of this library (its
//!    own registry: an fmi2Component is refused too),
//! 3. checks the call against FMI 3.0's co-simulation state machine ([`Function`]),
//! 4. checks its arguments (null pointers, value references, types, value counts of
//!    arrays, finiteness, declared ranges),
//! 5. logs every error through the environment's `logMessage` callback, and puts the
//!    instance in the error state (FMI 3.0, 2.3.1: after fmi3Error only getters,
//!    fmi3SetFMUState, fmi3Reset and fmi3FreeInstance).
//!
//! The FMUs have no Event Mode (`hasEventMode="false"`), no intermediate update, no
//! early return and no clocks: the functions of those features are exported (fmpy and
//! other importers bind them all) and return fmi3Error with a message naming what is not
//! provided.
//!
//! fmi3Boolean is C's `bool`; it crosses this boundary as a byte (`u8`, nonzero true),
//! so that a host passing another value cannot create an invalid Rust `bool`.

use crate::export::{
    FMI3_STATE_FUNCTIONS, Run, Snapshot, Snapshots, guard, slice, slice_mut, text,
};
use crate::model::{Access, Causality, Events, Fresh, Model, StepError, Variability, Variable};
use crate::registry;
use fmi_sys::fmi3::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::ffi::{CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

mod macros;

pub(crate) const OK: fmi3Status = fmi3Status_fmi3OK;
pub(crate) const DISCARD: fmi3Status = fmi3Status_fmi3Discard;
pub(crate) const WARNING: fmi3Status = fmi3Status_fmi3Warning;
pub(crate) const ERROR: fmi3Status = fmi3Status_fmi3Error;

/// fmi3Boolean as it crosses the boundary.
pub type Boolean = u8;

/// The FMI 3.0 co-simulation states this layer uses (FMI 3.0, section 4.2.1, without
/// Event Mode, Intermediate Update Mode and Reconfiguration Mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MachineState {
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    StepMode,
    Terminated,
    Error,
}

/// The functions whose use depends on the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterConfigurationMode,
    ExitConfigurationMode,
    Terminate,
    Reset,
    GetVariable,
    SetVariable,
    FmuState,
    DoStep,
    /// a function of a feature the FMU does not have (always refused with its name)
    NotProvided(&'static str),
}

impl Function {
    /// Whether the function may be called in `state`.
    pub fn allowed(self, state: MachineState) -> bool {
        use MachineState::*;
        match self {
            Function::SetDebugLogging | Function::Reset | Function::FmuState => true,
            Function::EnterInitializationMode | Function::EnterConfigurationMode => {
                state == Instantiated
            }
            Function::ExitInitializationMode => state == InitializationMode,
            Function::ExitConfigurationMode => state == ConfigurationMode,
            Function::Terminate => state == StepMode,
            Function::GetVariable => matches!(
                state,
                ConfigurationMode | InitializationMode | StepMode | Terminated | Error
            ),
            Function::SetVariable => matches!(
                state,
                Instantiated | ConfigurationMode | InitializationMode | StepMode
            ),
            Function::DoStep => state == StepMode,
            Function::NotProvided(_) => true,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Function::SetDebugLogging => "fmi3SetDebugLogging",
            Function::EnterInitializationMode => "fmi3EnterInitializationMode",
            Function::ExitInitializationMode => "fmi3ExitInitializationMode",
            Function::EnterConfigurationMode => "fmi3EnterConfigurationMode",
            Function::ExitConfigurationMode => "fmi3ExitConfigurationMode",
            Function::Terminate => "fmi3Terminate",
            Function::Reset => "fmi3Reset",
            Function::GetVariable => "fmi3Get{Float64,Int32,UInt64,Boolean,String}",
            Function::SetVariable => "fmi3Set{Float64,Int32,UInt64,Boolean,String}",
            Function::FmuState => "fmi3{Get,Set,Free,Serialize,Deserialize}FMUState",
            Function::DoStep => "fmi3DoStep",
            Function::NotProvided(name) => name,
        }
    }
}

/// One FMI 3.0 instance: the model and what the layer needs around it.
pub struct ModelInstance<M: Model> {
    pub(crate) model: Fresh<M>,
    pub(crate) state: MachineState,
    pub(crate) log_message: fmi3LogMessageCallback,
    pub(crate) environment: fmi3InstanceEnvironment,
    pub(crate) log_events: bool,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) time: f64,
    pub(crate) terminate_requested: bool,
    /// FMI 3.0 value reference -> variable (unique over all types in FMI 3.0)
    pub(crate) index: HashMap<u32, &'static Variable<M>>,
    pub(crate) snapshots: Snapshots<M, MachineState>,
    pub(crate) events: Events,
    /// what the last fmi3GetString handed out, valid until the next one
    pub(crate) strings_out: Vec<CString>,
}

impl<M: Model> ModelInstance<M> {
    fn log(&self, status: fmi3Status, category: &str, message: &str) {
        if let Some(log) = self.log_message {
            let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
            let category = CString::new(category).unwrap_or_default();
            unsafe {
                log(
                    self.environment,
                    status,
                    category.as_ptr(),
                    message.as_ptr(),
                )
            };
        }
    }

    fn log_error(&self, message: &str) {
        self.log(ERROR, "logStatusError", message);
    }

    fn enter_error(&mut self) {
        self.state = MachineState::Error;
        self.model.change(|m| m.fail_safe());
    }

    fn flush_events(&mut self) {
        let messages = std::mem::take(&mut self.events.messages);
        for message in &messages {
            self.log(OK, "logEvents", message);
        }
        let warnings = std::mem::take(&mut self.events.warnings);
        for message in &warnings {
            self.log(WARNING, "logStatusWarning", message);
        }
    }

    /// The variable at FMI 3.0 value reference `vr`, of FMI 3.0 type `kind`.
    fn variable(&self, vr: u32, kind: &str) -> Result<&'static Variable<M>, String> {
        match self.index.get(&vr) {
            Some(v) if v.fmi3_type() == kind => Ok(v),
            Some(v) => Err(format!(
                "value reference {vr} is a {} variable ({}), not {kind}",
                v.fmi3_type(),
                v.name
            )),
            None if vr == M::TIME_VALUE_REFERENCE && kind == "Float64" => Err(String::new()),
            None if vr == M::TIME_VALUE_REFERENCE => Err(format!(
                "value reference {vr} is the Float64 variable time, not {kind}"
            )),
            None => Err(format!("unknown value reference {vr}")),
        }
    }

    /// Whether `variable` may be set now (FMI 3.0, the table of section 4.2.1, for a
    /// co-simulation FMU without Event Mode).
    fn check_settable(&self, variable: &Variable<M>) -> Result<(), String> {
        use MachineState::*;
        let state = self.state;
        let ok = match variable.causality {
            Causality::Input => matches!(state, Instantiated | InitializationMode | StepMode),
            Causality::Parameter => match variable.variability {
                Variability::Tunable => {
                    matches!(state, Instantiated | InitializationMode | StepMode)
                }
                _ => matches!(state, Instantiated | InitializationMode),
            },
            Causality::StructuralParameter => {
                if state != ConfigurationMode {
                    return Err(format!(
                        "{} is a structural parameter: it is set in Configuration Mode (fmi3EnterConfigurationMode after fmi3Instantiate*), not in {state:?}",
                        variable.name
                    ));
                }
                true
            }
            other => {
                return Err(format!(
                    "{} has causality {other} and cannot be set",
                    variable.name
                ));
            }
        };
        if state == ConfigurationMode && variable.causality != Causality::StructuralParameter {
            return Err(format!(
                "{}: only structural parameters may be set in Configuration Mode",
                variable.name
            ));
        }
        if ok {
            Ok(())
        } else {
            Err(format!(
                "{} ({} {}) cannot be set in {state:?}",
                variable.name, variable.variability, variable.causality
            ))
        }
    }

    /// The fields both API versions use alike, lent for one call.
    fn run(&mut self) -> Run<'_, M, MachineState> {
        Run {
            model: &mut self.model,
            state: &mut self.state,
            start_time: &mut self.start_time,
            stop_time: &mut self.stop_time,
            time: &mut self.time,
            terminate_requested: &mut self.terminate_requested,
        }
    }

    fn snapshot(&mut self) -> Snapshot<M, MachineState> {
        self.run()
            .snapshot(crate::description::instantiation_token::<M>())
    }

    fn restore(&mut self, snapshot: &Snapshot<M, MachineState>) {
        self.run().restore(snapshot)
    }
}

/// Common entry: panic guard, live-instance check, state table, error handling.
fn enter<M: Model>(
    instance: fmi3Instance,
    function: Function,
    body: impl FnOnce(&mut ModelInstance<M>) -> Result<fmi3Status, String>,
) -> fmi3Status {
    guard(ERROR, || {
        if instance.is_null() || !registry::FMI3.contains(instance as usize) {
            return ERROR;
        }
        let instance = unsafe { &mut *(instance as *mut ModelInstance<M>) };
        if !function.allowed(instance.state) {
            instance.log_error(&format!(
                "{} may not be called in state {:?}; the instance is now in the error state (fmi3Reset or fmi3FreeInstance)",
                function.name(),
                instance.state
            ));
            if instance.state != MachineState::Error {
                instance.enter_error();
            }
            return ERROR;
        }
        match catch_unwind(AssertUnwindSafe(|| body(instance))) {
            Ok(Ok(status)) => status,
            Ok(Err(message)) => {
                instance.log_error(&message);
                instance.enter_error();
                ERROR
            }
            Err(_) => {
                instance.log_error(&format!(
                    "internal error (panic) in {}: {}",
                    function.name(),
                    crate::export::last_panic()
                ));
                instance.enter_error();
                ERROR
            }
        }
    })
}

pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
/// Pointers as FMI 3.0 defines them for fmi3InstantiateCoSimulation.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: Boolean,
    logging_on: Boolean,
    _event_mode_used: Boolean,
    _early_return_allowed: Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    _n_required_intermediate_variables: usize,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    guard(std::ptr::null_mut(), || {
        let name = unsafe { text(instance_name) }.unwrap_or_default();
        let mut index = HashMap::new();
        for variable in M::variables() {
            index.insert(variable.fmi3_vr(), variable);
        }
        let instance = ModelInstance::<M> {
            model: Fresh::new(M::default()),
            state: MachineState::Instantiated,
            log_message,
            environment,
            log_events: logging_on != 0,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            terminate_requested: false,
            index,
            snapshots: Snapshots::new(),
            events: Events::default(),
            strings_out: Vec::new(),
        };
        let refuse = |message: String| {
            instance.log_error(&message);
            std::ptr::null_mut()
        };
        if name.is_empty() {
            return refuse(
                "fmi3InstantiateCoSimulation: instanceName must be a non-empty string".into(),
            );
        }
        let token = crate::description::instantiation_token::<M>();
        match unsafe { text(instantiation_token) } {
            Some(t) if t == token => {}
            other => {
                return refuse(format!(
                    "fmi3InstantiateCoSimulation: expected instantiationToken {token} but got {}",
                    other.unwrap_or_else(|| "a null pointer".into())
                ));
            }
        }
        // eventModeUsed and earlyReturnAllowed are permissions of the importer: an FMU
        // without Event Mode and early return (hasEventMode="false") simply never uses
        // them, so they are accepted either way
        let pointer = Box::into_raw(Box::new(instance));
        if !registry::FMI3.insert(pointer as usize) {
            let instance = unsafe { Box::from_raw(pointer) };
            instance.log_error(
                "fmi3InstantiateCoSimulation: too many live instances in this process (4096)",
            );
            return std::ptr::null_mut();
        }
        pointer as fmi3Instance
    })
}

/// fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution: these FMUs are
/// co-simulation only; the refusal is logged through the callback given.
///
/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn instantiate_other<M: Model>(
    interface: &str,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    guard(std::ptr::null_mut(), || {
        if let Some(log) = log_message {
            let message = CString::new(format!(
                "fmi3Instantiate{interface}: {} is a co-simulation FMU only (no <{interface}> in its modelDescription)",
                M::MODEL_IDENTIFIER
            ))
            .unwrap_or_default();
            unsafe {
                log(
                    environment,
                    ERROR,
                    c"logStatusError".as_ptr(),
                    message.as_ptr(),
                )
            };
        }
        std::ptr::null_mut()
    })
}

/// # Safety
/// `instance` as returned by [`instantiate_co_simulation`]; a foreign or freed pointer
/// is ignored.
pub unsafe fn free_instance<M: Model>(instance: fmi3Instance) {
    guard((), || {
        if registry::FMI3.remove(instance as usize) {
            let mut instance = unsafe { Box::from_raw(instance as *mut ModelInstance<M>) };
            instance.model.change(|m| m.release());
            // the instance's FMU states are freed with it
        }
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn set_debug_logging<M: Model>(
    instance: fmi3Instance,
    logging_on: Boolean,
    n_categories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    enter::<M>(instance, Function::SetDebugLogging, |instance| {
        let names = unsafe { slice(categories, n_categories, "categories") }?;
        let mut events_named = names.is_empty();
        for pointer in names {
            let name = unsafe { text(*pointer) }
                .ok_or("fmi3SetDebugLogging: a category is a null pointer")?;
            if !crate::description::LOG_CATEGORIES
                .iter()
                .any(|(c, _)| *c == name)
            {
                return Err(format!("fmi3SetDebugLogging: unknown log category {name}"));
            }
            events_named |= name == "logEvents";
        }
        if events_named {
            instance.log_events = logging_on != 0;
        }
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn enter_initialization_mode<M: Model>(
    instance: fmi3Instance,
    _tolerance_defined: Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Boolean,
    stop_time: f64,
) -> fmi3Status {
    enter::<M>(instance, Function::EnterInitializationMode, |instance| {
        let stop = crate::export::check_experiment(
            "fmi3EnterInitializationMode",
            start_time,
            stop_time_defined != 0,
            stop_time,
        )?;
        instance.start_time = start_time;
        instance.stop_time = stop;
        instance.time = start_time;
        instance.state = MachineState::InitializationMode;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn exit_initialization_mode<M: Model>(instance: fmi3Instance) -> fmi3Status {
    enter::<M>(instance, Function::ExitInitializationMode, |instance| {
        instance
            .run()
            .exit_initialization("fmi3ExitInitializationMode", MachineState::StepMode)?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn enter_configuration_mode<M: Model>(instance: fmi3Instance) -> fmi3Status {
    enter::<M>(instance, Function::EnterConfigurationMode, |instance| {
        if !M::variables()
            .iter()
            .any(|v| v.causality == Causality::StructuralParameter)
        {
            return Err(format!(
                "fmi3EnterConfigurationMode: {} has no structural parameters",
                M::MODEL_NAME
            ));
        }
        instance.state = MachineState::ConfigurationMode;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn exit_configuration_mode<M: Model>(instance: fmi3Instance) -> fmi3Status {
    enter::<M>(instance, Function::ExitConfigurationMode, |instance| {
        instance.state = MachineState::Instantiated;
        instance.model.change(|m| m.parameters_changed());
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn terminate<M: Model>(instance: fmi3Instance) -> fmi3Status {
    enter::<M>(instance, Function::Terminate, |instance| {
        instance.run().terminate(MachineState::Terminated);
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn reset<M: Model>(instance: fmi3Instance) -> fmi3Status {
    enter::<M>(instance, Function::Reset, |instance| {
        instance.run().reset(MachineState::Instantiated);
        Ok(OK)
    })
}

/// Why the functions of an interface the FMUs do not have are refused (for
/// [`not_provided`]).
pub const NO_MODEL_EXCHANGE: &str = "the FMU is co-simulation only (no ModelExchange interface)";
pub const NO_EVENT_MODE: &str = "the FMU has no Event Mode (hasEventMode=\"false\")";
pub const NO_CLOCKS: &str = "the FMU has no clocks";

/// A function of a feature these FMUs do not have: fmi3Error, logged with its name and
/// the modelDescription attribute that says so.
///
/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn not_provided<M: Model>(
    instance: fmi3Instance,
    function: &'static str,
    why: &'static str,
) -> fmi3Status {
    enter::<M>(instance, Function::NotProvided(function), |_| {
        Err(format!(
            "{function} is not provided by {}: {why}",
            M::MODEL_NAME
        ))
    })
}

/// A getter of a type the model has no variables of: fmi3OK for no value references,
/// else the first one named.
///
/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn no_variables_of_type<M: Model>(
    instance: fmi3Instance,
    function: &'static str,
    kind: &'static str,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    get: bool,
) -> fmi3Status {
    let f = if get {
        Function::GetVariable
    } else {
        Function::SetVariable
    };
    enter::<M>(instance, f, |instance| {
        let references = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        match references.first() {
            None => Ok(OK),
            Some(vr) => Err(format!(
                "{function}: {}",
                instance
                    .variable(*vr, kind)
                    .err()
                    .filter(|e| !e.is_empty())
                    .unwrap_or_else(|| format!("no {kind} variable has value reference {vr}"))
            )),
        }
    })
}

/// The values one FMI 3.0 getter or setter moves for a type, and how they meet the
/// model's [`Access`].
pub trait Scalar: Copy + std::fmt::Display {
    const KIND: &'static str;
    fn get<M>(access: &Access<M>, model: &M, out: &mut Vec<Self>) -> bool;
    fn set<M>(access: &Access<M>, model: &mut M, values: &[Self]) -> bool;
    /// finite and within [min, max] (the finite extremes where none is declared)
    fn within(self, min: f64, max: f64) -> bool;
    /// a value may leave the FMU: never a non-finite Float64
    fn finite(self) -> bool {
        true
    }
    /// the independent variable time as this type (Float64 only)
    fn time(_time: f64) -> Option<Self> {
        None
    }
}

impl Scalar for f64 {
    const KIND: &'static str = "Float64";
    fn get<M>(access: &Access<M>, model: &M, out: &mut Vec<f64>) -> bool {
        match access {
            Access::Real { get, .. } => out.push(get(model)),
            Access::RealArray { get, .. } => out.extend_from_slice(get(model)),
            _ => return false,
        }
        true
    }
    fn set<M>(access: &Access<M>, model: &mut M, values: &[f64]) -> bool {
        match access {
            Access::Real { set: Some(set), .. } => set(model, values[0]),
            Access::RealArray { set: Some(set), .. } => set(model, values),
            _ => return false,
        }
        true
    }
    fn within(self, min: f64, max: f64) -> bool {
        self >= min && self <= max
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
    fn time(time: f64) -> Option<f64> {
        Some(time)
    }
}

impl Scalar for i32 {
    const KIND: &'static str = "Int32";
    fn get<M>(access: &Access<M>, model: &M, out: &mut Vec<i32>) -> bool {
        match access {
            Access::Integer { get, .. } => out.push(get(model)),
            _ => return false,
        }
        true
    }
    fn set<M>(access: &Access<M>, model: &mut M, values: &[i32]) -> bool {
        match access {
            Access::Integer { set: Some(set), .. } => set(model, values[0]),
            _ => return false,
        }
        true
    }
    fn within(self, min: f64, max: f64) -> bool {
        (self as f64) >= min && (self as f64) <= max
    }
}

impl Scalar for u64 {
    const KIND: &'static str = "UInt64";
    fn get<M>(access: &Access<M>, model: &M, out: &mut Vec<u64>) -> bool {
        match access {
            Access::UInt64 { get, .. } => out.push(get(model)),
            _ => return false,
        }
        true
    }
    fn set<M>(access: &Access<M>, model: &mut M, values: &[u64]) -> bool {
        match access {
            Access::UInt64 { set: Some(set), .. } => set(model, values[0]),
            _ => return false,
        }
        true
    }
    fn within(self, min: f64, max: f64) -> bool {
        (self as f64) >= min && (self as f64) <= max
    }
}

/// fmi3Boolean as a byte.
impl Scalar for Boolean {
    const KIND: &'static str = "Boolean";
    fn get<M>(access: &Access<M>, model: &M, out: &mut Vec<u8>) -> bool {
        match access {
            Access::Boolean { get, .. } => out.push(get(model) as u8),
            _ => return false,
        }
        true
    }
    fn set<M>(access: &Access<M>, model: &mut M, values: &[u8]) -> bool {
        match access {
            Access::Boolean { set: Some(set), .. } => set(model, values[0] != 0),
            _ => return false,
        }
        true
    }
    fn within(self, _: f64, _: f64) -> bool {
        true
    }
}

/// How many values a setter of an array must be given: the value of its structural
/// parameter.
fn dimension_value<M: Model>(variable: &Variable<M>, model: &M) -> usize {
    let Some(dimension) = variable.dimension() else {
        return 1;
    };
    M::variables()
        .iter()
        .find(|v| v.name == dimension)
        .and_then(|v| match v.access {
            Access::UInt64 { get, .. } => Some(get(model) as usize),
            _ => None,
        })
        .unwrap_or(0)
}

/// fmi3Get{Float64,Int32,UInt64,Boolean}.
///
/// # Safety
/// FMI 3.0 pointers; counts are checked against null.
pub unsafe fn get_values<M: Model, T: Scalar>(
    instance: fmi3Instance,
    function: &'static str,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut T,
    n_values: usize,
) -> fmi3Status {
    enter::<M>(instance, Function::GetVariable, |instance| {
        let references = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        let out = unsafe { slice_mut(values, n_values, "values") }?;
        let time = instance.time;
        let mut collected: Vec<T> = Vec::with_capacity(n_values);
        let model = instance.model.read();
        for vr in references {
            let variable = match instance.index.get(vr) {
                Some(v) if v.fmi3_type() == T::KIND => *v,
                _ if *vr == M::TIME_VALUE_REFERENCE && T::time(time).is_some() => {
                    // the independent variable: the current communication point
                    collected.extend(T::time(time));
                    continue;
                }
                _ => {
                    let message = match instance.index.get(vr) {
                        Some(v) => format!(
                            "value reference {vr} is a {} variable ({}), not {}",
                            v.fmi3_type(),
                            v.name,
                            T::KIND
                        ),
                        None if *vr == M::TIME_VALUE_REFERENCE => format!(
                            "value reference {vr} is the Float64 variable time, not {}",
                            T::KIND
                        ),
                        None => format!("unknown value reference {vr}"),
                    };
                    return Err(format!("{function}: {message}"));
                }
            };
            let before = collected.len();
            T::get(&variable.access, model, &mut collected);
            if let Some(bad) = collected[before..].iter().find(|v| !v.finite()) {
                return Err(format!(
                    "{function}: {} is not a number ({bad})",
                    variable.name
                ));
            }
        }
        if collected.len() != n_values {
            return Err(format!(
                "{function}: the value references hold {} values but nValues is {n_values}",
                collected.len()
            ));
        }
        out.copy_from_slice(&collected);
        Ok(OK)
    })
}

/// fmi3Set{Float64,Int32,UInt64,Boolean}.
///
/// # Safety
/// FMI 3.0 pointers; counts are checked against null.
pub unsafe fn set_values<M: Model, T: Scalar>(
    instance: fmi3Instance,
    function: &'static str,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const T,
    n_values: usize,
) -> fmi3Status {
    enter::<M>(instance, Function::SetVariable, |instance| {
        let references = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        let given = unsafe { slice(values, n_values, "values") }?;
        // every check first, then every change: a refused call changes nothing
        let mut plan: Vec<(&'static Variable<M>, std::ops::Range<usize>)> = Vec::new();
        let mut at = 0;
        {
            let model = instance.model.state();
            for vr in references {
                let variable = instance.variable(*vr, T::KIND).map_err(|e| {
                    if e.is_empty() {
                        format!("{function}: time (value reference {vr}) cannot be set")
                    } else {
                        format!("{function}: {e}")
                    }
                })?;
                instance
                    .check_settable(variable)
                    .map_err(|e| format!("{function}: {e}"))?;
                let n = dimension_value(variable, model);
                let range = at..at + n;
                at += n;
                if at > given.len() {
                    break;
                }
                let min = variable.min.unwrap_or(f64::MIN).max(f64::MIN);
                let max = variable.max.unwrap_or(f64::MAX).min(f64::MAX);
                if let Some(bad) = given[range.clone()].iter().find(|v| !v.within(min, max)) {
                    let expected = match (variable.min, variable.max) {
                        (None, None) => "a finite number".to_string(),
                        (Some(min), None) => {
                            format!("a finite value >= {}", crate::model::short_number(min))
                        }
                        (None, Some(max)) => {
                            format!("a finite value <= {}", crate::model::short_number(max))
                        }
                        (Some(min), Some(max)) => format!(
                            "a finite value in [{}, {}]",
                            crate::model::short_number(min),
                            crate::model::short_number(max)
                        ),
                    };
                    return Err(format!(
                        "{function}: {} = {bad} is refused: expected {expected}",
                        variable.name
                    ));
                }
                plan.push((variable, range));
            }
        }
        if at != given.len() {
            return Err(format!(
                "{function}: the value references take {at} values but nValues is {}",
                given.len()
            ));
        }
        let mut parameter = false;
        for (variable, range) in plan {
            parameter |= variable.causality != Causality::Input;
            instance
                .model
                .change(|m| T::set(&variable.access, m, &given[range]));
        }
        if parameter && instance.state != MachineState::StepMode {
            instance.model.change(|m| m.parameters_changed());
        }
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers. The strings handed out stay valid until the instance's next
/// fmi3GetString, or its freeing.
pub unsafe fn get_string<M: Model>(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut fmi3String,
    n_values: usize,
) -> fmi3Status {
    enter::<M>(instance, Function::GetVariable, |instance| {
        let references = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        let out = unsafe { slice_mut(values, n_values, "values") }?;
        if n_values != references.len() {
            return Err(format!(
                "fmi3GetString: the value references hold {} values but nValues is {n_values}",
                references.len()
            ));
        }
        let mut getters = Vec::with_capacity(references.len());
        for vr in references {
            let variable = instance
                .variable(*vr, "String")
                .map_err(|e| format!("fmi3GetString: {e}"))?;
            let Access::String { get, .. } = variable.access else {
                return Err(format!("fmi3GetString: {} is not a String", variable.name));
            };
            getters.push(get);
        }
        let model = instance.model.read();
        let strings: Vec<CString> = getters
            .iter()
            .map(|get| CString::new(get(model).replace('\0', " ")).unwrap_or_default())
            .collect();
        for (o, s) in out.iter_mut().zip(&strings) {
            *o = s.as_ptr();
        }
        instance.strings_out = strings;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn set_string<M: Model>(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const fmi3String,
    n_values: usize,
) -> fmi3Status {
    enter::<M>(instance, Function::SetVariable, |instance| {
        let references = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        let given = unsafe { slice(values, n_values, "values") }?;
        if n_values != references.len() {
            return Err(format!(
                "fmi3SetString: {} value references but nValues is {n_values}",
                references.len()
            ));
        }
        let mut plan = Vec::new();
        for (vr, pointer) in references.iter().zip(given) {
            let variable = instance
                .variable(*vr, "String")
                .map_err(|e| format!("fmi3SetString: {e}"))?;
            instance
                .check_settable(variable)
                .map_err(|e| format!("fmi3SetString: {e}"))?;
            let value = unsafe { text(*pointer) }.ok_or_else(|| {
                format!(
                    "fmi3SetString: the value of {} is a null pointer",
                    variable.name
                )
            })?;
            let Access::String { set: Some(set), .. } = variable.access else {
                return Err(format!("fmi3SetString: {} cannot be set", variable.name));
            };
            plan.push((set, value));
        }
        for (set, value) in plan {
            instance.model.change(|m| set(m, &value));
        }
        if instance.state != MachineState::StepMode {
            instance.model.change(|m| m.parameters_changed());
        }
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    instance: fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: Boolean,
    event_handling_needed: *mut Boolean,
    terminate_simulation: *mut Boolean,
    early_return: *mut Boolean,
    last_successful_time: *mut f64,
) -> fmi3Status {
    enter::<M>(instance, Function::DoStep, |instance| {
        if event_handling_needed.is_null()
            || terminate_simulation.is_null()
            || early_return.is_null()
            || last_successful_time.is_null()
        {
            return Err("fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn and lastSuccessfulTime must not be null pointers".into());
        }
        let report = |terminate: bool, reached: f64| unsafe {
            // no events, no early return (hasEventMode and
            // canReturnEarlyAfterIntermediateUpdate are false)
            *event_handling_needed = 0;
            *early_return = 0;
            *terminate_simulation = terminate as u8;
            *last_successful_time = reached;
        };
        report(false, instance.time);
        let (t, h) = (current_communication_point, communication_step_size);
        crate::export::check_step("fmi3DoStep", instance.time, instance.stop_time, t, h)?;
        instance.events.enabled = instance.log_events;
        let outcome = instance.model.do_step(t, h, &mut instance.events);
        if !(instance.events.messages.is_empty() && instance.events.warnings.is_empty()) {
            instance.flush_events();
        }
        match outcome {
            Ok(()) => {
                instance.time = t + h;
                report(false, instance.time);
                Ok(OK)
            }
            Err(StepError::Discard { message, terminate }) => {
                instance.log(
                    DISCARD,
                    "logStatusWarning",
                    &format!("fmi3DoStep at t = {t}: {message}"),
                );
                instance.terminate_requested = terminate;
                // the step was not completed: the FMU is still at its start
                report(terminate, t);
                Ok(DISCARD)
            }
            Err(StepError::Error(message)) => Err(format!("fmi3DoStep at t = {t}: {message}")),
        }
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn get_fmu_state<M: Model>(
    instance: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        let snapshot = instance.snapshot();
        unsafe {
            instance
                .snapshots
                .get_state(state, snapshot, &FMI3_STATE_FUNCTIONS)
        }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn set_fmu_state<M: Model>(instance: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        let snapshot = instance
            .snapshots
            .get(state as usize, "fmi3SetFMUState")?
            .clone();
        instance.restore(&snapshot);
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn free_fmu_state<M: Model>(
    instance: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        unsafe { instance.snapshots.free_state(state, &FMI3_STATE_FUNCTIONS) }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    instance: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        unsafe {
            instance
                .snapshots
                .serialized_size(state, size, &FMI3_STATE_FUNCTIONS)
        }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers; `serialized_state` must hold `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    instance: fmi3Instance,
    state: fmi3FMUState,
    serialized_state: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        unsafe {
            instance
                .snapshots
                .serialize_into(state, serialized_state, size, &FMI3_STATE_FUNCTIONS)
        }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 3.0 pointers; `serialized_state` must hold `size` bytes.
pub unsafe fn deserialize_fmu_state<M: Model>(
    instance: fmi3Instance,
    serialized_state: *const fmi3Byte,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    enter::<M>(instance, Function::FmuState, |instance| {
        unsafe {
            instance.snapshots.deserialize_state(
                serialized_state,
                size,
                state,
                &FMI3_STATE_FUNCTIONS,
                &crate::description::instantiation_token::<M>(),
                (
                    &crate::description::guid::<M>(),
                    "it is a state of this model's FMI 2.0 API: an FMI 2.0 state cannot be restored into an FMI 3.0 instance",
                ),
            )
        }?;
        Ok(OK)
    })
}
