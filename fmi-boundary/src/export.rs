//! The FMI 2.0 co-simulation API, generic over a [`Model`].
//!
//! Each public function here is the body of one `fmi2*` export; [`crate::export_fmu!`]
//! generates the `extern "C"` symbols that call them. Every entry:
//! 1. catches panics (a panic never crosses into the host),
//! 2. checks that the component pointer is a live instance of this library (a freed
//!    or foreign pointer gets fmi2Error instead of undefined behaviour),
//! 3. checks the call against the state machine table ([`Function::allowed`]),
//! 4. checks its arguments (null pointers, value references, types, finiteness),
//! 5. logs every error through the environment's logger callback.

use crate::model::{
    Access, Causality, Events, Fresh, Model, StepError, Variability, Variable, VariableType,
};
use crate::sys::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

const OK: fmi2Status = fmi2Status_fmi2OK;
const WARNING: fmi2Status = fmi2Status_fmi2Warning;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

/// The FMI 2.0 co-simulation states (standard, section 4.2.4) this layer uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MachineState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

/// The API functions that depend on the state, for the state table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetVariable,
    SetVariable,
    FmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

impl Function {
    /// The state table: in which states each function may be called, as a bit mask
    /// over [`MachineState`] (checked on every call, so one AND).
    pub const fn states(self) -> u8 {
        use MachineState::*;
        const fn bits(states: &[MachineState]) -> u8 {
            let mut mask = 0;
            let mut i = 0;
            while i < states.len() {
                mask |= 1 << states[i] as u8;
                i += 1;
            }
            mask
        }
        match self {
            Function::SetDebugLogging | Function::Reset | Function::FmuState => bits(&[
                Instantiated,
                InitializationMode,
                StepComplete,
                StepFailed,
                Terminated,
                Error,
            ]),
            Function::SetupExperiment | Function::EnterInitializationMode => bits(&[Instantiated]),
            Function::ExitInitializationMode => bits(&[InitializationMode]),
            Function::Terminate => bits(&[StepComplete, StepFailed]),
            Function::GetVariable | Function::GetDirectionalDerivative => bits(&[
                InitializationMode,
                StepComplete,
                StepFailed,
                Terminated,
                Error,
            ]),
            Function::SetVariable | Function::SetRealInputDerivatives => {
                bits(&[Instantiated, InitializationMode, StepComplete])
            }
            Function::GetRealOutputDerivatives => {
                bits(&[StepComplete, StepFailed, Terminated, Error])
            }
            Function::DoStep => bits(&[StepComplete]),
            Function::CancelStep => 0,
            Function::GetStatus => bits(&[StepComplete, StepFailed, Terminated]),
        }
    }

    pub fn allowed(self, state: MachineState) -> bool {
        self.states() & (1 << state as u8) != 0
    }

    pub fn name(self) -> &'static str {
        match self {
            Function::SetDebugLogging => "fmi2SetDebugLogging",
            Function::SetupExperiment => "fmi2SetupExperiment",
            Function::EnterInitializationMode => "fmi2EnterInitializationMode",
            Function::ExitInitializationMode => "fmi2ExitInitializationMode",
            Function::Terminate => "fmi2Terminate",
            Function::Reset => "fmi2Reset",
            Function::GetVariable => "fmi2Get{Real,Integer,Boolean,String}",
            Function::SetVariable => "fmi2Set{Real,Integer,Boolean,String}",
            Function::FmuState => "fmi2{Get,Set,Free,Serialize,DeSerialize}FMUstate",
            Function::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Function::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Function::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Function::DoStep => "fmi2DoStep",
            Function::CancelStep => "fmi2CancelStep",
            Function::GetStatus => "fmi2Get*Status",
        }
    }
}

use crate::model::short_number;
use crate::registry;

/// The layout of a serialized FMU state (fmi2SerializeFMUstate): raised whenever the
/// snapshot's fields change, so that an old state is refused with a message instead of
/// being misread.
pub const SNAPSHOT_FORMAT: u32 = 1;

/// The part of a serialized state read before the rest, to refuse other formats clearly.
#[derive(Deserialize)]
struct SnapshotHeader {
    format_version: Option<u32>,
}

/// What fmi2GetFMUstate saves: the model (with its learning memory) and the
/// instance's time and state.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "M: Model")]
struct Snapshot<M: Model> {
    /// [`SNAPSHOT_FORMAT`]: a serialized state of another layout is refused by name
    format_version: u32,
    guid: String,
    model: M,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    machine_state: MachineState,
    terminate_requested: bool,
}

/// One FMU instance: the model and what the FMI layer needs around it.
pub struct Instance<M: Model> {
    model: Fresh<M>,
    state: MachineState,
    name: CString,
    logger: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    log_events: bool,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    terminate_requested: bool,
    /// value reference -> row of the variable table, one map per base type
    index: [Vec<Option<usize>>; 4],
    snapshots: HashSet<usize>,
    events: Events,
}

/// The slot of a type in the value-reference index: an enumeration is read and
/// written as an Integer (FMI 2.0), and this layer has no String variables (slot 3,
/// always empty).
fn type_slot(t: VariableType) -> usize {
    match t {
        VariableType::Real => 0,
        VariableType::Integer | VariableType::Enumeration => 1,
        VariableType::Boolean => 2,
        VariableType::String => 3,
    }
}

impl<M: Model> Instance<M> {
    fn log(&self, status: fmi2Status, category: &str, message: &str) {
        if let Some(logger) = self.logger {
            let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
            let category = CString::new(category).unwrap_or_default();
            // The message goes as an argument of "%s", never as the format itself.
            unsafe {
                logger(
                    self.environment,
                    self.name.as_ptr(),
                    status,
                    category.as_ptr(),
                    c"%s".as_ptr(),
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

    /// After fmi2Set*: a parameter set before initialisation ends may change outputs
    /// that derive from it (see [`Model::parameters_changed`]).
    fn after_set(&mut self, parameter: bool) {
        if parameter
            && matches!(
                self.state,
                MachineState::Instantiated | MachineState::InitializationMode
            )
        {
            self.model.change(|m| m.parameters_changed());
        }
    }

    fn flush_events(&mut self) {
        let messages = std::mem::take(&mut self.events.messages);
        for message in &messages {
            self.log(OK, "logEvents", message);
        }
    }

    fn variable(
        &self,
        base_type: VariableType,
        vr: fmi2ValueReference,
    ) -> Result<&'static Variable<M>, String> {
        self.index[type_slot(base_type)]
            .get(vr as usize)
            .copied()
            .flatten()
            .map(|i| &M::variables()[i])
            .ok_or_else(|| {
                let other = [
                    VariableType::Real,
                    VariableType::Integer,
                    VariableType::Boolean,
                ]
                .into_iter()
                .find(|t| {
                    self.index[type_slot(*t)]
                        .get(vr as usize)
                        .copied()
                        .flatten()
                        .is_some()
                });
                match other {
                    Some(t) => format!(
                        "value reference {vr} is a {} variable ({}), not {}",
                        t.name(),
                        M::variables()[self.index[type_slot(t)][vr as usize].unwrap_or(0)].name,
                        base_type.name()
                    ),
                    None => format!("unknown {} value reference {vr}", base_type.name()),
                }
            })
    }

    fn check_settable(&self, variable: &Variable<M>) -> Result<(), String> {
        let allowed = match variable.causality {
            Causality::Input => true,
            Causality::Parameter => match variable.variability {
                Variability::Tunable => true,
                _ => matches!(
                    self.state,
                    MachineState::Instantiated | MachineState::InitializationMode
                ),
            },
            Causality::CalculatedParameter | Causality::Output => {
                return Err(format!(
                    "{} is a {} and cannot be set",
                    variable.name,
                    if variable.causality == Causality::Output {
                        "calculated output"
                    } else {
                        "calculated parameter"
                    }
                ));
            }
        };
        if allowed {
            Ok(())
        } else {
            Err(format!(
                "{} is a fixed parameter and can only be set before fmi2ExitInitializationMode",
                variable.name
            ))
        }
    }

    fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            format_version: SNAPSHOT_FORMAT,
            guid: crate::description::guid::<M>(),
            model: self.model.state().clone(),
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            machine_state: self.state,
            terminate_requested: self.terminate_requested,
        }
    }

    fn restore(&mut self, snapshot: &Snapshot<M>) {
        self.model = Fresh::new(snapshot.model.clone());
        self.time = snapshot.time;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        self.state = snapshot.machine_state;
        self.terminate_requested = snapshot.terminate_requested;
    }
}

thread_local! {
    /// The message of the last panic on this thread, for the log (see [`silence_panics`]).
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// The FMU runs inside someone else's process: a panic must neither cross the C
/// boundary (every entry catches it) nor print to the host's stderr. The default hook
/// prints a message and maybe a backtrace; this one keeps the message for the logger.
/// The hook belongs to this library's copy of std, so the host's own is untouched.
fn silence_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let text = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let place = info
                .location()
                .map(|l| format!(" at {}:{}", l.file(), l.line()))
                .unwrap_or_default();
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{text}{place}")));
        }));
    });
}

fn last_panic() -> String {
    LAST_PANIC
        .with(|p| p.borrow_mut().take())
        .unwrap_or_else(|| "no message".into())
}

fn guard<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    silence_panics();
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

/// Common entry: panic guard, live-instance check, state table, error handling.
fn enter<M: Model>(
    c: fmi2Component,
    function: Function,
    body: impl FnOnce(&mut Instance<M>) -> Result<fmi2Status, String>,
) -> fmi2Status {
    silence_panics();
    {
        if c.is_null() || !registry::contains(c as usize) {
            return ERROR;
        }
        let instance = unsafe { &mut *(c as *mut Instance<M>) };
        if !function.allowed(instance.state) {
            // FMI 2.0, section 2.1.3: after fmi2Error "the simulation cannot be continued
            // with this FMU instance"; only fmi2SetFMUstate (of a state saved before),
            // fmi2Reset and fmi2FreeInstance (and getters, for debugging) may follow.
            // A call out of sequence is such an error: the instance enters the error
            // state rather than carrying on as if nothing happened.
            instance.log_error(&format!(
                "{} may not be called in state {:?}; the instance is now in the error state (fmi2Reset or fmi2FreeInstance)",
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
                    last_panic()
                ));
                instance.enter_error();
                ERROR
            }
        }
    }
}

unsafe fn text(pointer: fmi2String) -> Option<String> {
    if pointer.is_null() {
        None
    } else {
        Some(
            unsafe { CStr::from_ptr(pointer) }
                .to_string_lossy()
                .into_owned(),
        )
    }
}

unsafe fn slice<'a, T>(pointer: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if pointer.is_null() {
        Err(format!(
            "{what} is a null pointer but {n} values were announced"
        ))
    } else {
        Ok(unsafe { std::slice::from_raw_parts(pointer, n) })
    }
}

unsafe fn slice_mut<'a, T>(pointer: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if pointer.is_null() {
        Err(format!(
            "{what} is a null pointer but {n} values were announced"
        ))
    } else {
        Ok(unsafe { std::slice::from_raw_parts_mut(pointer, n) })
    }
}

pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// Pointers as the FMI 2.0 standard defines them for fmi2Instantiate.
pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    _resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    guard(std::ptr::null_mut(), || {
        let (logger, environment) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            let f = unsafe { &*functions };
            (f.logger, f.componentEnvironment)
        };
        let name = unsafe { text(instance_name) }.unwrap_or_default();
        let mut index: [Vec<Option<usize>>; 4] = Default::default();
        for (row, variable) in M::variables().iter().enumerate() {
            let slot = &mut index[type_slot(variable.base_type())];
            let vr = variable.value_reference as usize;
            if slot.len() <= vr {
                slot.resize(vr + 1, None);
            }
            slot[vr] = Some(row);
        }
        let instance = Instance::<M> {
            model: Fresh::new(M::default()),
            state: MachineState::Instantiated,
            name: CString::new(if name.is_empty() {
                M::MODEL_IDENTIFIER.to_string()
            } else {
                name.clone()
            })
            .unwrap_or_default(),
            logger,
            environment,
            log_events: logging_on != 0,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            terminate_requested: false,
            index,
            snapshots: HashSet::new(),
            events: Events::default(),
        };
        let refuse = |message: String| {
            instance.log_error(&message);
            std::ptr::null_mut()
        };
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        if name.is_empty() {
            return refuse("fmi2Instantiate: instanceName must be a non-empty string".into());
        }
        if fmu_type != fmi2Type_fmi2CoSimulation {
            return refuse(format!(
                "fmi2Instantiate: {} supports only fmi2CoSimulation (fmuType 1), got fmuType {fmu_type}",
                M::MODEL_IDENTIFIER
            ));
        }
        match unsafe { text(guid) } {
            Some(g) if g == crate::description::guid::<M>() => {}
            other => {
                return refuse(format!(
                    "fmi2Instantiate: expected GUID {} but got {}",
                    crate::description::guid::<M>(),
                    other.unwrap_or_else(|| "a null pointer".into())
                ));
            }
        }
        let pointer = Box::into_raw(Box::new(instance));
        if !registry::insert(pointer as usize) {
            let instance = unsafe { Box::from_raw(pointer) };
            instance.log_error("fmi2Instantiate: too many live instances in this process (4096)");
            return std::ptr::null_mut();
        }
        pointer as fmi2Component
    })
}

/// # Safety
/// `c` as returned by [`instantiate`]; a foreign or freed pointer is ignored.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    guard((), || {
        if registry::remove(c as usize) {
            let instance = unsafe { Box::from_raw(c as *mut Instance<M>) };
            for snapshot in &instance.snapshots {
                drop(unsafe { Box::from_raw(*snapshot as *mut Snapshot<M>) });
            }
        }
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n_categories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::SetDebugLogging, |instance| {
        let names = unsafe { slice(categories, n_categories, "categories") }?;
        for pointer in names {
            let name = unsafe { text(*pointer) }
                .ok_or("fmi2SetDebugLogging: a category is a null pointer")?;
            if !crate::description::LOG_CATEGORIES
                .iter()
                .any(|(c, _)| *c == name)
            {
                return Err(format!("fmi2SetDebugLogging: unknown log category {name}"));
            }
        }
        let events_named = names.is_empty()
            || names
                .iter()
                .any(|p| unsafe { text(*p) }.as_deref() == Some("logEvents"));
        if events_named {
            instance.log_events = logging_on != 0;
        }
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    enter::<M>(c, Function::SetupExperiment, |instance| {
        if !start_time.is_finite() {
            return Err(format!(
                "fmi2SetupExperiment: startTime must be finite, got {start_time}"
            ));
        }
        if stop_time_defined != 0 && !(stop_time.is_finite() && stop_time >= start_time) {
            return Err(format!(
                "fmi2SetupExperiment: expected stopTime >= startTime = {start_time} but got {stop_time}"
            ));
        }
        instance.start_time = start_time;
        instance.time = start_time;
        instance.stop_time = (stop_time_defined != 0).then_some(stop_time);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::EnterInitializationMode, |instance| {
        instance.state = MachineState::InitializationMode;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::ExitInitializationMode, |instance| {
        let (start, stop) = (instance.start_time, instance.stop_time);
        instance
            .model
            .change(|m| m.exit_initialization(start, stop))
            .map_err(|e| format!("fmi2ExitInitializationMode: {e}"))?;
        instance.time = instance.start_time;
        instance.state = MachineState::StepComplete;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::Terminate, |instance| {
        instance.state = MachineState::Terminated;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::Reset, |instance| {
        instance.model = Fresh::new(M::default());
        instance.state = MachineState::Instantiated;
        instance.start_time = 0.0;
        instance.stop_time = None;
        instance.time = 0.0;
        instance.terminate_requested = false;
        Ok(OK)
    })
}

macro_rules! getter {
    ($name:ident, $c_type:ty, $base:expr, $variant:ident, $convert:expr) => {
        /// # Safety
        /// FMI 2.0 pointers; lengths are checked against null.
        pub unsafe fn $name<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *mut $c_type,
        ) -> fmi2Status {
            enter::<M>(c, Function::GetVariable, |instance| {
                let references = unsafe { slice(vr, nvr, "vr") }?;
                let values = unsafe { slice_mut(value, nvr, "value") }?;
                // outputs computed once after the last change, then only read
                instance.model.read();
                for (r, out) in references.iter().zip(values.iter_mut()) {
                    let variable = instance.variable($base, *r)?;
                    if let Access::$variant { get, .. } = variable.access {
                        let value = get(instance.model.state());
                        check_output(variable, &value)?;
                        *out = $convert(value);
                    }
                }
                Ok(OK)
            })
        }
    };
}

/// A value leaves the FMU only if it is a number: a non-finite Real is an error named
/// after its variable, never an fmi2OK.
trait CheckedValue {
    fn non_finite(&self) -> bool;
}

impl CheckedValue for f64 {
    fn non_finite(&self) -> bool {
        !self.is_finite()
    }
}

impl CheckedValue for i32 {
    fn non_finite(&self) -> bool {
        false
    }
}

impl CheckedValue for bool {
    fn non_finite(&self) -> bool {
        false
    }
}

fn check_output<M, T: CheckedValue + std::fmt::Display>(
    variable: &Variable<M>,
    value: &T,
) -> Result<(), String> {
    if value.non_finite() {
        Err(format!(
            "fmi2GetReal: {} is {value}, not a finite number",
            variable.name
        ))
    } else {
        Ok(())
    }
}

/// A value a setter would store must lie within the variable's declared min and max
/// (modelDescription), so that no model sees a value outside its documented range.
fn check_range<M>(function: &str, variable: &Variable<M>, value: f64) -> Result<(), String> {
    if let Some(min) = variable.min {
        if value < min {
            return Err(format!(
                "{function}: {} = {} is below its minimum {}",
                variable.name,
                short_number(value),
                short_number(min)
            ));
        }
    }
    if let Some(max) = variable.max {
        if value > max {
            return Err(format!(
                "{function}: {} = {} is above its maximum {}",
                variable.name,
                short_number(value),
                short_number(max)
            ));
        }
    }
    Ok(())
}

getter!(get_real, fmi2Real, VariableType::Real, Real, |v: f64| v);
getter!(
    get_integer,
    fmi2Integer,
    VariableType::Integer,
    Integer,
    |v: i32| v
);
getter!(
    get_boolean,
    fmi2Boolean,
    VariableType::Boolean,
    Boolean,
    |v: bool| v as fmi2Boolean
);

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |instance| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        let values = unsafe { slice(value, nvr, "value") }?;
        let mut parameter = false;
        for (r, v) in references.iter().zip(values) {
            let variable = instance.variable(VariableType::Real, *r)?;
            instance.check_settable(variable)?;
            if !v.is_finite() {
                return Err(format!(
                    "fmi2SetReal: {} = {v} is not a finite number",
                    variable.name
                ));
            }
            check_range("fmi2SetReal", variable, *v)?;
            if let Access::Real { set: Some(set), .. } = variable.access {
                instance.model.change(|m| set(m, *v));
            }
            parameter |= variable.causality == Causality::Parameter;
        }
        instance.after_set(parameter);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |instance| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        let values = unsafe { slice(value, nvr, "value") }?;
        let mut parameter = false;
        for (r, v) in references.iter().zip(values) {
            let variable = instance.variable(VariableType::Integer, *r)?;
            instance.check_settable(variable)?;
            check_range("fmi2SetInteger", variable, *v as f64)?;
            if let Access::Integer { set: Some(set), .. } = variable.access {
                instance.model.change(|m| set(m, *v));
            }
            parameter |= variable.causality == Causality::Parameter;
        }
        instance.after_set(parameter);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |instance| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        let values = unsafe { slice(value, nvr, "value") }?;
        let mut parameter = false;
        for (r, v) in references.iter().zip(values) {
            let variable = instance.variable(VariableType::Boolean, *r)?;
            instance.check_settable(variable)?;
            if let Access::Boolean { set: Some(set), .. } = variable.access {
                instance.model.change(|m| set(m, *v != 0));
            }
            parameter |= variable.causality == Causality::Parameter;
        }
        instance.after_set(parameter);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers. This model has no String variables.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::GetVariable, |_| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        match references.first() {
            Some(r) => Err(format!(
                "unknown String value reference {r}: {} has no String variables",
                M::MODEL_NAME
            )),
            None => Ok(OK),
        }
    })
}

/// # Safety
/// FMI 2.0 pointers. This model has no String variables.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |_| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        match references.first() {
            Some(r) => Err(format!(
                "unknown String value reference {r}: {} has no String variables",
                M::MODEL_NAME
            )),
            None => Ok(OK),
        }
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        if state.is_null() {
            return Err("fmi2GetFMUstate: FMUstate is a null pointer".into());
        }
        let existing = unsafe { *state } as usize;
        let snapshot = instance.snapshot();
        if existing != 0 && instance.snapshots.contains(&existing) {
            unsafe { *(existing as *mut Snapshot<M>) = snapshot };
        } else {
            let pointer = Box::into_raw(Box::new(snapshot));
            instance.snapshots.insert(pointer as usize);
            unsafe { *state = pointer as fmi2FMUstate };
        }
        Ok(OK)
    })
}

fn known_snapshot<M: Model>(
    instance: &Instance<M>,
    state: fmi2FMUstate,
    function: &str,
) -> Result<usize, String> {
    let address = state as usize;
    if address == 0 || !instance.snapshots.contains(&address) {
        return Err(format!(
            "{function}: the FMUstate was not created by this instance or was already freed"
        ));
    }
    Ok(address)
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        let address = known_snapshot(instance, state, "fmi2SetFMUstate")?;
        let snapshot = unsafe { &*(address as *const Snapshot<M>) }.clone();
        instance.restore(&snapshot);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        if state.is_null() || unsafe { *state }.is_null() {
            return Ok(OK);
        }
        let address = known_snapshot(instance, unsafe { *state }, "fmi2FreeFMUstate")?;
        instance.snapshots.remove(&address);
        drop(unsafe { Box::from_raw(address as *mut Snapshot<M>) });
        unsafe { *state = std::ptr::null_mut() };
        Ok(OK)
    })
}

fn serialize<M: Model>(
    instance: &Instance<M>,
    state: fmi2FMUstate,
    function: &str,
) -> Result<Vec<u8>, String> {
    let address = known_snapshot(instance, state, function)?;
    let snapshot = unsafe { &*(address as *const Snapshot<M>) };
    serde_json::to_vec(snapshot).map_err(|e| format!("{function}: {e}"))
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        if size.is_null() {
            return Err("fmi2SerializedFMUstateSize: size is a null pointer".into());
        }
        let bytes = serialize(instance, state, "fmi2SerializedFMUstateSize")?;
        unsafe { *size = bytes.len() };
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers; `serialized_state` must hold `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    serialized_state: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        let bytes = serialize(instance, state, "fmi2SerializeFMUstate")?;
        if size < bytes.len() {
            return Err(format!(
                "fmi2SerializeFMUstate: expected a buffer of at least {} bytes but size was {size}",
                bytes.len()
            ));
        }
        let out =
            unsafe { slice_mut(serialized_state as *mut u8, bytes.len(), "serializedState") }?;
        out.copy_from_slice(&bytes);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers; `serialized_state` must hold `size` bytes.
pub unsafe fn de_serialize_fmu_state<M: Model>(
    c: fmi2Component,
    serialized_state: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        if state.is_null() {
            return Err("fmi2DeSerializeFMUstate: FMUstate is a null pointer".into());
        }
        let bytes = unsafe { slice(serialized_state as *const u8, size, "serializedState") }?;
        let header: SnapshotHeader = serde_json::from_slice(bytes).map_err(|e| {
            format!(
                "fmi2DeSerializeFMUstate: not a serialized {} state: {e}",
                M::MODEL_NAME
            )
        })?;
        if header.format_version != Some(SNAPSHOT_FORMAT) {
            return Err(format!(
                "fmi2DeSerializeFMUstate: the serialized state has format version {}, this FMU reads version {SNAPSHOT_FORMAT}",
                header
                    .format_version
                    .map_or("(none)".to_string(), |v| v.to_string())
            ));
        }
        let snapshot: Snapshot<M> = serde_json::from_slice(bytes).map_err(|e| {
            format!(
                "fmi2DeSerializeFMUstate: not a serialized {} state: {e}",
                M::MODEL_NAME
            )
        })?;
        if snapshot.guid != crate::description::guid::<M>() {
            return Err(format!(
                "fmi2DeSerializeFMUstate: the state belongs to GUID {}, expected {}",
                snapshot.guid,
                crate::description::guid::<M>()
            ));
        }
        let existing = unsafe { *state } as usize;
        if existing != 0 && instance.snapshots.contains(&existing) {
            unsafe { *(existing as *mut Snapshot<M>) = snapshot };
        } else {
            let pointer = Box::into_raw(Box::new(snapshot));
            instance.snapshots.insert(pointer as usize);
            unsafe { *state = pointer as fmi2FMUstate };
        }
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_directional_derivative<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::GetDirectionalDerivative, |_| {
        Err(format!(
            "fmi2GetDirectionalDerivative is not provided by {} (providesDirectionalDerivative=\"false\")",
            M::MODEL_NAME
        ))
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_real_input_derivatives<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::SetRealInputDerivatives, |_| {
        Err(format!(
            "fmi2SetRealInputDerivatives: {} cannot interpolate inputs (canInterpolateInputs=\"false\")",
            M::MODEL_NAME
        ))
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_real_output_derivatives<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::GetRealOutputDerivatives, |_| {
        Err(format!(
            "fmi2GetRealOutputDerivatives: {} provides no output derivatives (maxOutputDerivativeOrder=\"0\")",
            M::MODEL_NAME
        ))
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn do_step<M: Model>(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_fmu_state_prior: fmi2Boolean,
) -> fmi2Status {
    enter::<M>(c, Function::DoStep, |instance| {
        let (t, h) = (current_communication_point, communication_step_size);
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "fmi2DoStep: expected communicationStepSize > 0 but was {h}"
            ));
        }
        let tolerance = 1e-9 * instance.time.abs().max(h).max(1.0);
        if !t.is_finite() || (t - instance.time).abs() > tolerance {
            return Err(format!(
                "fmi2DoStep: expected currentCommunicationPoint = {} (the end of the previous step) but was {t}",
                instance.time
            ));
        }
        if let Some(stop) = instance.stop_time {
            if t + h > stop + tolerance {
                return Err(format!(
                    "fmi2DoStep: the step to {} goes past stopTime = {stop}",
                    t + h
                ));
            }
        }
        instance.events.enabled = instance.log_events;
        let mut events = std::mem::take(&mut instance.events);
        let outcome = instance.model.do_step(t, h, &mut events);
        instance.events = events;
        instance.flush_events();
        match outcome {
            Ok(()) => {
                instance.time = t + h;
                Ok(OK)
            }
            Err(StepError::Discard { message, terminate }) => {
                instance.log(
                    DISCARD,
                    "logStatusWarning",
                    &format!("fmi2DoStep at t = {t}: {message}"),
                );
                instance.terminate_requested = terminate;
                instance.state = MachineState::StepFailed;
                Ok(DISCARD)
            }
            Err(StepError::Error(message)) => Err(format!("fmi2DoStep at t = {t}: {message}")),
        }
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::CancelStep, |_| Ok(ERROR))
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    enter::<M>(c, Function::GetStatus, |instance| {
        if value.is_null() {
            return Err("fmi2GetStatus: value is a null pointer".into());
        }
        if kind == fmi2StatusKind_fmi2DoStepStatus {
            // fmi2DoStep is never asynchronous here: report the state it left.
            unsafe {
                *value = if instance.state == MachineState::StepFailed {
                    DISCARD
                } else {
                    OK
                }
            };
            return Ok(OK);
        }
        instance.log(
            WARNING,
            "logStatusWarning",
            &format!("fmi2GetStatus: status kind {kind} is not provided"),
        );
        Ok(DISCARD)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_real_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    enter::<M>(c, Function::GetStatus, |instance| {
        if value.is_null() {
            return Err("fmi2GetRealStatus: value is a null pointer".into());
        }
        if kind == fmi2StatusKind_fmi2LastSuccessfulTime {
            unsafe { *value = instance.time };
            return Ok(OK);
        }
        Ok(DISCARD)
    })
}

/// # Safety
/// FMI 2.0 pointers.
/// fmi2GetStringStatus: only fmi2PendingStatus has a string status, and this FMU never
/// runs a step asynchronously, so every kind gets fmi2Discard (FMI 2.0, 4.2.3) and an
/// empty string where the pointer allows.
///
/// # Safety
/// `value` is null or points to writable storage for one fmi2String.
pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    _kind: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::GetStatus, |_| {
        if !value.is_null() {
            unsafe { *value = c"".as_ptr() };
        }
        Ok(DISCARD)
    })
}

/// # Safety
/// `c` as returned by fmi2Instantiate.
pub unsafe fn get_integer_status<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::GetStatus, |_| Ok(DISCARD))
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    enter::<M>(c, Function::GetStatus, |instance| {
        if value.is_null() {
            return Err("fmi2GetBooleanStatus: value is a null pointer".into());
        }
        if kind == fmi2StatusKind_fmi2Terminated {
            unsafe { *value = instance.terminate_requested as fmi2Boolean };
            return Ok(OK);
        }
        Ok(DISCARD)
    })
}

/// Export the FMI 2.0 co-simulation API for a model type: one line per FMU crate.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        #[allow(unsafe_code, non_snake_case, clippy::missing_safety_doc)]
        mod fmi2_exports {
            use super::*;
            use $crate::export as e;
            use $crate::sys::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
                e::get_types_platform()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
                e::get_version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                kind: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging: fmi2Boolean,
            ) -> fmi2Component {
                unsafe {
                    e::instantiate::<M>(name, kind, guid, resources, functions, visible, logging)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                unsafe { e::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                categories: *const fmi2String,
            ) -> fmi2Status {
                unsafe { e::set_debug_logging::<M>(c, on, n, categories) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tolerance_defined: fmi2Boolean,
                tolerance: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                unsafe {
                    e::setup_experiment::<M>(
                        c,
                        tolerance_defined,
                        tolerance,
                        start,
                        stop_defined,
                        stop,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { e::enter_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { e::exit_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                unsafe { e::terminate::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                unsafe { e::reset::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { e::get_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { e::get_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { e::get_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { e::get_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { e::set_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                unsafe { e::set_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                unsafe { e::set_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2String,
            ) -> fmi2Status {
                unsafe { e::set_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { e::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { e::set_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { e::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                unsafe { e::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                bytes: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                unsafe { e::serialize_fmu_state::<M>(c, s, bytes, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                bytes: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { e::de_serialize_fmu_state::<M>(c, bytes, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _u: *const fmi2ValueReference,
                _nu: usize,
                _z: *const fmi2ValueReference,
                _nz: usize,
                _dv: *const fmi2Real,
                _dz: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { e::get_directional_derivative::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { e::set_real_input_derivatives::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { e::get_real_output_derivatives::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                unsafe { e::do_step::<M>(c, t, h, no_prior) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                unsafe { e::cancel_step::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Status,
            ) -> fmi2Status {
                unsafe { e::get_status::<M>(c, kind, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { e::get_real_status::<M>(c, kind, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                _kind: fmi2StatusKind,
                _v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { e::get_integer_status::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { e::get_boolean_status::<M>(c, kind, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { e::get_string_status::<M>(c, kind, value) }
            }
        }
    };
}
