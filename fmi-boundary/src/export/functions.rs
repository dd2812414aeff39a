//! The bodies of the other fmi2* functions: instantiation, the experiment,
//! initialisation, stepping, status and the FMU state.

use crate::model::{Events, Fresh, Model, StepError};
use crate::registry;
use crate::sys::*;
use std::ffi::{CString, c_char};

use super::entry::{check_experiment, check_step, enter, guard};
use super::instance::{Index, ModelInstance};
use super::pointers::{slice, text};
use super::snapshots::{FMI2_STATE_FUNCTIONS, Snapshots};
use super::state::{Function, MachineState};
use super::status::{DISCARD, ERROR, OK, WARNING};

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
        let index = Index::new(M::variables());
        let instance = ModelInstance::<M> {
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
            snapshots: Snapshots::new(),
            events: Events::default(),
            strings_out: Vec::new(),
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
        if !registry::FMI2.insert(pointer as usize) {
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
        if registry::FMI2.remove(c as usize) {
            let mut instance = unsafe { Box::from_raw(c as *mut ModelInstance<M>) };
            instance.model.change(|m| m.release());
            // the instance's FMU states are freed with it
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
        let stop = check_experiment(
            "fmi2SetupExperiment",
            start_time,
            stop_time_defined != 0,
            stop_time,
        )?;
        instance.start_time = start_time;
        instance.time = start_time;
        instance.stop_time = stop;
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
        instance
            .run()
            .exit_initialization("fmi2ExitInitializationMode", MachineState::StepComplete)?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::Terminate, |instance| {
        instance.run().terminate(MachineState::Terminated);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    enter::<M>(c, Function::Reset, |instance| {
        instance.run().reset(MachineState::Instantiated);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        let snapshot = instance.snapshot();
        unsafe {
            instance
                .snapshots
                .get_state(state, snapshot, &FMI2_STATE_FUNCTIONS)
        }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        let snapshot = instance
            .snapshots
            .get(state as usize, "fmi2SetFMUstate")?
            .clone();
        instance.restore(&snapshot);
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        unsafe { instance.snapshots.free_state(state, &FMI2_STATE_FUNCTIONS) }?;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    enter::<M>(c, Function::FmuState, |instance| {
        unsafe {
            instance
                .snapshots
                .serialized_size(state, size, &FMI2_STATE_FUNCTIONS)
        }?;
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
        unsafe {
            instance.snapshots.serialize_into(
                state,
                serialized_state as *mut u8,
                size,
                &FMI2_STATE_FUNCTIONS,
            )
        }?;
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
        unsafe {
            instance.snapshots.deserialize_state(
                serialized_state as *const u8,
                size,
                state,
                &FMI2_STATE_FUNCTIONS,
                &crate::description::guid::<M>(),
                (
                    &crate::description::instantiation_token::<M>(),
                    "it is a state of this model's FMI 3.0 API: an FMI 3.0 state cannot be restored into an FMI 2.0 instance",
                ),
            )
        }?;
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
        check_step("fmi2DoStep", instance.time, instance.stop_time, t, h)?;
        instance.events.enabled = instance.log_events;
        let outcome = instance.model.do_step(t, h, &mut instance.events);
        if !(instance.events.messages.is_empty() && instance.events.warnings.is_empty()) {
            instance.flush_events();
        }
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
