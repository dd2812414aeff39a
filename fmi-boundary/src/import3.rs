#![allow(non_upper_case_globals)]
//! The import side for FMI 3.0: load a co-simulation shared library through fmi-sys's
//! `fmi3` binding and drive its instances through typed, owning wrappers, as
//! [`crate::import`] does for FMI 2.0 (the same [`CallError`], [`Status`] and
//! [`LogSink`]). Every slice length is checked before it crosses the boundary; an
//! array's values are counted by the caller (`values.len()` is fmi3's nValues).
//! fmi3Boolean values are passed as bytes, so that an FMU writing another value than 0
//! or 1 cannot create an invalid Rust `bool`.

use crate::import::{CallError, LoadError, LogMessage, LogSink, Status, text_of};
use fmi_sys::fmi3::*;
use std::ffi::{CString, c_char, c_void};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The fmi3 functions a co-simulation master needs; a library missing any is refused.
pub const REQUIRED_SYMBOLS: &[&str] = &[
    "fmi3GetVersion",
    "fmi3InstantiateCoSimulation",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat64",
    "fmi3SetFloat64",
    "fmi3DoStep",
];

fn status(raw: fmi3Status) -> Status {
    match raw {
        fmi3Status_fmi3OK => Status::Ok,
        fmi3Status_fmi3Warning => Status::Warning,
        fmi3Status_fmi3Discard => Status::Discard,
        fmi3Status_fmi3Error => Status::Error,
        fmi3Status_fmi3Fatal => Status::Fatal,
        other => Status::Unknown(other),
    }
}

/// A loaded FMI 3.0 shared library.
pub struct Library3 {
    binding: Fmi3Binding,
    pub path: PathBuf,
}

impl Library3 {
    /// Load `path` and check that every [`REQUIRED_SYMBOLS`] is exported.
    pub fn load(path: &Path) -> Result<Arc<Library3>, LoadError> {
        let library = crate::import::open_checked(path, REQUIRED_SYMBOLS)?;
        let binding =
            unsafe { Fmi3Binding::from_library(library) }.map_err(|e| LoadError::Open {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(Arc::new(Library3 {
            binding,
            path: path.to_path_buf(),
        }))
    }

    pub fn version(&self) -> String {
        match &self.binding.fmi3GetVersion {
            Ok(f) => unsafe { text_of(f()) },
            Err(_) => String::new(),
        }
    }
}

/// What fmi3DoStep reported besides its status.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// fmi3Discard: the step was not completed
    pub discarded: bool,
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// An fmi3FMUState owned by an [`Fmu3Instance`].
pub struct Fmu3State(fmi3FMUState);

/// The instance's environment: where its log messages go, with its name (FMI 3.0's
/// callback carries no instance name).
struct Environment {
    sink: LogSink,
    name: String,
}

unsafe extern "C" fn log_message(
    environment: fmi3InstanceEnvironment,
    raw_status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    let _ = std::panic::catch_unwind(|| {
        if environment.is_null() {
            return;
        }
        let environment = unsafe { &*(environment as *const Environment) };
        let text = |p: *const c_char| unsafe { text_of(p) };
        environment.sink.receive(LogMessage {
            instance: environment.name.clone(),
            status: status(raw_status),
            category: text(category),
            message: text(message),
        });
    });
}

/// One instantiated FMI 3.0 co-simulation FMU; freed on drop.
pub struct Fmu3Instance {
    library: Arc<Library3>,
    instance: fmi3Instance,
    pub name: String,
    environment: Box<Environment>,
    /// startTime and stopTime for fmi3EnterInitializationMode (FMI 2.0's
    /// fmi2SetupExperiment, which FMI 3.0 folds into it)
    experiment: (f64, Option<f64>),
    _strings: (CString, CString, CString),
}

// The instance is only used through &mut self, from one thread at a time.
unsafe impl Send for Fmu3Instance {}

macro_rules! call {
    ($self:ident, $name:ident $(, $arg:expr)*) => {{
        let f = $self.library.binding.$name.as_ref().map_err(|_| CallError {
            function: stringify!($name), status: Status::Error, message: Some("not exported by the library".into()),
        })?;
        let raw = unsafe { f($self.instance $(, $arg)*) };
        $self.check(stringify!($name), raw)
    }};
}

macro_rules! numbers {
    ($get:ident, $set:ident, $t:ty, $fmi_get:ident, $fmi_set:ident) => {
        /// fmi3Get of this type: `values.len()` is nValues (more than the value
        /// references when some are arrays).
        pub fn $get(&mut self, vr: &[u32], values: &mut [$t]) -> Result<(), CallError> {
            call!(
                self,
                $fmi_get,
                vr.as_ptr(),
                vr.len(),
                values.as_mut_ptr(),
                values.len()
            )
        }
        pub fn $set(&mut self, vr: &[u32], values: &[$t]) -> Result<(), CallError> {
            call!(
                self,
                $fmi_set,
                vr.as_ptr(),
                vr.len(),
                values.as_ptr(),
                values.len()
            )
        }
    };
}

impl Fmu3Instance {
    /// fmi3InstantiateCoSimulation without Event Mode, early return or intermediate
    /// updates (a master that knows none of them).
    pub fn instantiate(
        library: Arc<Library3>,
        name: &str,
        instantiation_token: &str,
        resource_path: &str,
        sink: LogSink,
        logging_on: bool,
    ) -> Result<Fmu3Instance, CallError> {
        let fail = |message: String| CallError {
            function: "fmi3InstantiateCoSimulation",
            status: Status::Error,
            message: Some(message),
        };
        let f = library
            .binding
            .fmi3InstantiateCoSimulation
            .as_ref()
            .map_err(|_| fail("not exported".into()))?;
        let strings = (
            CString::new(name).map_err(|_| fail("the instance name contains a NUL".into()))?,
            CString::new(instantiation_token)
                .map_err(|_| fail("the instantiationToken contains a NUL".into()))?,
            CString::new(resource_path)
                .map_err(|_| fail("the resource path contains a NUL".into()))?,
        );
        let environment = Box::new(Environment {
            sink,
            name: name.to_string(),
        });
        let instance = unsafe {
            f(
                strings.0.as_ptr(),
                strings.1.as_ptr(),
                strings.2.as_ptr(),
                false,
                logging_on,
                false,
                false,
                std::ptr::null(),
                0,
                &*environment as *const Environment as *mut c_void,
                Some(log_message),
                None,
            )
        };
        if instance.is_null() {
            return Err(fail(environment.sink.take_last_error().unwrap_or_else(
                || "fmi3InstantiateCoSimulation returned NULL".into(),
            )));
        }
        Ok(Fmu3Instance {
            library,
            instance,
            name: name.to_string(),
            environment,
            experiment: (0.0, None),
            _strings: strings,
        })
    }

    #[inline]
    fn check(&self, function: &'static str, raw: fmi3Status) -> Result<(), CallError> {
        match status(raw) {
            Status::Ok | Status::Warning => Ok(()),
            other => Err(CallError {
                function,
                status: other,
                message: self.environment.sink.take_last_error(),
            }),
        }
    }

    /// The start and stop time fmi3EnterInitializationMode will pass.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) {
        self.experiment = (start, stop);
    }

    pub fn enter_configuration_mode(&mut self) -> Result<(), CallError> {
        call!(self, fmi3EnterConfigurationMode)
    }

    pub fn exit_configuration_mode(&mut self) -> Result<(), CallError> {
        call!(self, fmi3ExitConfigurationMode)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), CallError> {
        let (start, stop) = self.experiment;
        call!(
            self,
            fmi3EnterInitializationMode,
            false,
            0.0,
            start,
            stop.is_some(),
            stop.unwrap_or(0.0)
        )
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        call!(self, fmi3ExitInitializationMode)
    }

    pub fn terminate(&mut self) -> Result<(), CallError> {
        call!(self, fmi3Terminate)
    }

    pub fn reset(&mut self) -> Result<(), CallError> {
        call!(self, fmi3Reset)
    }

    numbers!(
        get_float64,
        set_float64,
        f64,
        fmi3GetFloat64,
        fmi3SetFloat64
    );
    numbers!(
        get_float32,
        set_float32,
        f32,
        fmi3GetFloat32,
        fmi3SetFloat32
    );
    numbers!(get_int8, set_int8, i8, fmi3GetInt8, fmi3SetInt8);
    numbers!(get_uint8, set_uint8, u8, fmi3GetUInt8, fmi3SetUInt8);
    numbers!(get_int16, set_int16, i16, fmi3GetInt16, fmi3SetInt16);
    numbers!(get_uint16, set_uint16, u16, fmi3GetUInt16, fmi3SetUInt16);
    numbers!(get_int32, set_int32, i32, fmi3GetInt32, fmi3SetInt32);
    numbers!(get_uint32, set_uint32, u32, fmi3GetUInt32, fmi3SetUInt32);
    numbers!(get_int64, set_int64, i64, fmi3GetInt64, fmi3SetInt64);
    numbers!(get_uint64, set_uint64, u64, fmi3GetUInt64, fmi3SetUInt64);

    /// fmi3GetBoolean into bytes (nonzero true).
    pub fn get_boolean(&mut self, vr: &[u32], values: &mut [u8]) -> Result<(), CallError> {
        call!(
            self,
            fmi3GetBoolean,
            vr.as_ptr(),
            vr.len(),
            values.as_mut_ptr() as *mut bool,
            values.len()
        )
    }

    /// fmi3SetBoolean of bools (only 0 and 1 are passed).
    pub fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), CallError> {
        call!(
            self,
            fmi3SetBoolean,
            vr.as_ptr(),
            vr.len(),
            values.as_ptr(),
            values.len()
        )
    }

    /// fmi3GetString of scalar Strings.
    pub fn get_string(&mut self, vr: &[u32]) -> Result<Vec<String>, CallError> {
        let mut pointers: Vec<fmi3String> = vec![std::ptr::null(); vr.len()];
        call!(
            self,
            fmi3GetString,
            vr.as_ptr(),
            vr.len(),
            pointers.as_mut_ptr(),
            pointers.len()
        )?;
        Ok(pointers.iter().map(|p| unsafe { text_of(*p) }).collect())
    }

    /// fmi3SetString (each value without NUL).
    pub fn set_string(&mut self, vr: &[u32], values: &[&str]) -> Result<(), CallError> {
        let owned: Vec<CString> = values
            .iter()
            .map(|v| CString::new(*v))
            .collect::<Result<_, _>>()
            .map_err(|_| CallError {
                function: "fmi3SetString",
                status: Status::Error,
                message: Some("a value holds a NUL character".into()),
            })?;
        let pointers: Vec<fmi3String> = owned.iter().map(|s| s.as_ptr()).collect();
        call!(
            self,
            fmi3SetString,
            vr.as_ptr(),
            vr.len(),
            pointers.as_ptr(),
            pointers.len()
        )
    }

    /// fmi3DoStep; Discard is a report (with terminateSimulation), not an error.
    pub fn do_step(&mut self, time: f64, step: f64) -> Result<StepReport, CallError> {
        let f = self
            .library
            .binding
            .fmi3DoStep
            .as_ref()
            .map_err(|_| CallError {
                function: "fmi3DoStep",
                status: Status::Error,
                message: Some("not exported".into()),
            })?;
        // bytes, read as bytes: whatever the FMU writes, no invalid bool is made
        let (mut event, mut terminate, mut early) = (0u8, 0u8, 0u8);
        let mut last = f64::NAN;
        let raw = unsafe {
            f(
                self.instance,
                time,
                step,
                true,
                &mut event as *mut u8 as *mut bool,
                &mut terminate as *mut u8 as *mut bool,
                &mut early as *mut u8 as *mut bool,
                &mut last,
            )
        };
        match status(raw) {
            Status::Ok | Status::Warning | Status::Discard => Ok(StepReport {
                discarded: status(raw) == Status::Discard,
                event_handling_needed: event != 0,
                terminate_simulation: terminate != 0,
                early_return: early != 0,
                last_successful_time: last,
            }),
            other => Err(CallError {
                function: "fmi3DoStep",
                status: other,
                message: self.environment.sink.take_last_error(),
            }),
        }
    }

    pub fn get_state(&mut self) -> Result<Fmu3State, CallError> {
        let mut state: fmi3FMUState = std::ptr::null_mut();
        call!(self, fmi3GetFMUState, &mut state)?;
        Ok(Fmu3State(state))
    }

    pub fn set_state(&mut self, state: &Fmu3State) -> Result<(), CallError> {
        call!(self, fmi3SetFMUState, state.0)
    }

    pub fn free_state(&mut self, mut state: Fmu3State) -> Result<(), CallError> {
        call!(self, fmi3FreeFMUState, &mut state.0)
    }

    pub fn serialize_state(&mut self, state: &Fmu3State) -> Result<Vec<u8>, CallError> {
        let mut size = 0usize;
        call!(self, fmi3SerializedFMUStateSize, state.0, &mut size)?;
        let mut bytes = vec![0u8; size];
        call!(
            self,
            fmi3SerializeFMUState,
            state.0,
            bytes.as_mut_ptr(),
            size
        )?;
        Ok(bytes)
    }

    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<Fmu3State, CallError> {
        let mut state: fmi3FMUState = std::ptr::null_mut();
        call!(
            self,
            fmi3DeserializeFMUState,
            bytes.as_ptr(),
            bytes.len(),
            &mut state
        )?;
        Ok(Fmu3State(state))
    }
}

impl Fmu3Instance {
    /// Raw access for tests of the FMU's own argument checks (null pointers, foreign
    /// instances and the like).
    ///
    /// # Safety
    /// The caller passes whatever it wants to test to the FMU.
    pub unsafe fn raw(&self) -> (&Fmi3Binding, fmi3Instance) {
        (&self.library.binding, self.instance)
    }
}

impl Drop for Fmu3Instance {
    fn drop(&mut self) {
        if let Ok(f) = self.library.binding.fmi3FreeInstance.as_ref() {
            unsafe { f(self.instance) };
        }
    }
}
