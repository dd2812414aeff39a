#![allow(non_upper_case_globals)]
//! The import side: load an FMI 2.0 co-simulation shared library and drive its
//! instances through typed, owning wrappers. Statuses become `Result`s: Warning is
//! Ok (and logged), Discard and Error are [`CallError`]s carrying the FMU's last
//! message. Every slice length is checked before it crosses the boundary.

use crate::sys::*;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The fmi2 functions a co-simulation master needs; a library missing any is refused.
pub const REQUIRED_SYMBOLS: &[&str] = &[
    "fmi2GetVersion",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2DoStep",
];

/// Why a library could not be used.
#[derive(Debug)]
pub enum LoadError {
    Open { path: PathBuf, message: String },
    MissingSymbols { path: PathBuf, symbols: Vec<String> },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Open { path, message } => {
                write!(f, "cannot load {}: {message}", path.display())
            }
            LoadError::MissingSymbols { path, symbols } => {
                write!(
                    f,
                    "{} does not export the required functions {}",
                    path.display(),
                    symbols.join(", ")
                )
            }
        }
    }
}

impl std::error::Error for LoadError {}

/// An FMI call that did not return fmi2OK or fmi2Warning.
#[derive(Debug, Clone, PartialEq)]
pub struct CallError {
    pub function: &'static str,
    pub status: Status,
    /// the last message the FMU logged with status Discard, Error or Fatal, if any
    pub message: Option<String>,
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} returned {:?}", self.function, self.status)?;
        if let Some(m) = &self.message {
            write!(f, ": {m}")?;
        }
        Ok(())
    }
}

impl std::error::Error for CallError {}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
    Unknown(u32),
}

impl Status {
    fn from_raw(status: fmi2Status) -> Status {
        match status {
            fmi2Status_fmi2OK => Status::Ok,
            fmi2Status_fmi2Warning => Status::Warning,
            fmi2Status_fmi2Discard => Status::Discard,
            fmi2Status_fmi2Error => Status::Error,
            fmi2Status_fmi2Fatal => Status::Fatal,
            fmi2Status_fmi2Pending => Status::Pending,
            other => Status::Unknown(other),
        }
    }
}

/// One message an FMU logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    pub instance: String,
    pub status: Status,
    pub category: String,
    pub message: String,
}

/// Where an instance's log messages go: its component environment. Keeps the last
/// error message for [`CallError`]s and forwards everything to the `log` crate.
pub struct LogSink {
    last_error: Mutex<Option<String>>,
    forward: Box<dyn Fn(&LogMessage) + Send + Sync>,
}

impl LogSink {
    pub fn new(forward: impl Fn(&LogMessage) + Send + Sync + 'static) -> Self {
        LogSink {
            last_error: Mutex::new(None),
            forward: Box::new(forward),
        }
    }

    /// Forward to the `log` crate, target `fmu`, with the instance name.
    pub fn to_log() -> Self {
        LogSink::new(|m| {
            let level = match m.status {
                Status::Ok | Status::Pending => log::Level::Info,
                Status::Warning | Status::Discard => log::Level::Warn,
                _ => log::Level::Error,
            };
            log::log!(target: "fmu", level, "[{}] {}: {}", m.instance, m.category, m.message);
        })
    }

    fn take_error(&self) -> Option<String> {
        self.last_error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
    }

    /// The last Discard, Error or Fatal message, taken (for a [`CallError`]).
    pub(crate) fn take_last_error(&self) -> Option<String> {
        self.take_error()
    }

    /// One message from the FMU: kept when it reports a failure, and forwarded.
    pub(crate) fn receive(&self, entry: LogMessage) {
        if matches!(
            entry.status,
            Status::Discard | Status::Error | Status::Fatal
        ) {
            *self.last_error.lock().unwrap_or_else(|e| e.into_inner()) =
                Some(entry.message.clone());
        }
        (self.forward)(&entry);
    }
}

unsafe extern "C" {
    fn fmi_boundary_logger(
        environment: *mut c_void,
        instance_name: *const c_char,
        status: c_int,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

#[unsafe(no_mangle)]
extern "C" fn fmi_boundary_log_sink(
    environment: *mut c_void,
    instance_name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if environment.is_null() {
            return;
        }
        let sink = unsafe { &*(environment as *const LogSink) };
        let text = |p: *const c_char| unsafe { text_of(p) };
        sink.receive(LogMessage {
            instance: text(instance_name),
            status: Status::from_raw(status as fmi2Status),
            category: text(category),
            message: text(message),
        });
    });
}

/// Open the shared library at `path` and check that it exports every `required`
/// function, naming those it lacks (both API versions load this way).
pub(crate) fn open_checked(
    path: &Path,
    required: &[&str],
) -> Result<libloading::Library, LoadError> {
    let library = unsafe { libloading::Library::new(path) }.map_err(|e| LoadError::Open {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let missing: Vec<String> = required
        .iter()
        .filter(|name| unsafe { library.get::<*const c_void>(name.as_bytes()) }.is_err())
        .map(|s| s.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(LoadError::MissingSymbols {
            path: path.to_path_buf(),
            symbols: missing,
        });
    }
    Ok(library)
}

/// The text of a C string an FMU handed over (empty for a null pointer; bytes that
/// are not UTF-8 replaced).
///
/// # Safety
/// `p` is null or points to a NUL-terminated string.
pub(crate) unsafe fn text_of(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// A loaded FMU shared library.
pub struct Library {
    binding: Fmi2Binding,
    pub path: PathBuf,
}

impl Library {
    /// Load `path` and check that every [`REQUIRED_SYMBOLS`] is exported.
    pub fn load(path: &Path) -> Result<Arc<Library>, LoadError> {
        let library = open_checked(path, REQUIRED_SYMBOLS)?;
        let binding =
            unsafe { Fmi2Binding::from_library(library) }.map_err(|e| LoadError::Open {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(Arc::new(Library {
            binding,
            path: path.to_path_buf(),
        }))
    }

    pub fn version(&self) -> String {
        match &self.binding.fmi2GetVersion {
            Ok(f) => unsafe { text_of(f()) },
            Err(_) => String::new(),
        }
    }
}

/// Outcome of fmi2DoStep that is not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    Completed,
    /// fmi2Discard; `terminate` when the FMU asks the master to stop (fmi2Terminated)
    Discarded {
        terminate: bool,
    },
}

/// An fmi2FMUstate owned by an [`FmuInstance`]; freed with it or by `free_state`.
pub struct FmuState(fmi2FMUstate);

/// One instantiated co-simulation FMU; freed on drop.
pub struct FmuInstance {
    library: Arc<Library>,
    component: fmi2Component,
    pub name: String,
    sink: Box<LogSink>,
    // kept alive for the FMU, which may keep the pointer
    _callbacks: Box<fmi2CallbackFunctions>,
    _strings: (CString, CString, CString),
}

// The component is only used through &mut self, from one thread at a time.
unsafe impl Send for FmuInstance {}

macro_rules! call {
    ($self:ident, $name:ident $(, $arg:expr)*) => {{
        let f = $self.library.binding.$name.as_ref().map_err(|_| CallError {
            function: stringify!($name), status: Status::Error, message: Some("not exported by the library".into()),
        })?;
        let status = unsafe { f($self.component $(, $arg)*) };
        $self.check(stringify!($name), status)
    }};
}

impl FmuInstance {
    /// fmi2Instantiate as a co-simulation slave.
    pub fn instantiate(
        library: Arc<Library>,
        name: &str,
        guid: &str,
        resource_location: &str,
        sink: LogSink,
        logging_on: bool,
    ) -> Result<FmuInstance, CallError> {
        let fail = |message: String| CallError {
            function: "fmi2Instantiate",
            status: Status::Error,
            message: Some(message),
        };
        let f = library
            .binding
            .fmi2Instantiate
            .as_ref()
            .map_err(|_| fail("not exported".into()))?;
        let strings = (
            CString::new(name).map_err(|_| fail("the instance name contains a NUL".into()))?,
            CString::new(guid).map_err(|_| fail("the GUID contains a NUL".into()))?,
            CString::new(resource_location)
                .map_err(|_| fail("the resource location contains a NUL".into()))?,
        );
        let sink = Box::new(sink);
        let logger: unsafe extern "C" fn(
            *mut c_void,
            *const c_char,
            c_int,
            *const c_char,
            *const c_char,
            ...
        ) = fmi_boundary_logger;
        let callbacks = Box::new(fmi2CallbackFunctions {
            // same ABI; fmi2Status is an unsigned int in the binding, int in C
            logger: Some(unsafe { std::mem::transmute(logger) }),
            allocateMemory: Some(allocate),
            freeMemory: Some(free),
            stepFinished: None,
            componentEnvironment: &*sink as *const LogSink as *mut c_void,
        });
        let component = unsafe {
            f(
                strings.0.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                strings.1.as_ptr(),
                strings.2.as_ptr(),
                &*callbacks,
                0,
                logging_on as fmi2Boolean,
            )
        };
        if component.is_null() {
            return Err(fail(
                sink.take_error()
                    .unwrap_or_else(|| "fmi2Instantiate returned NULL".into()),
            ));
        }
        Ok(FmuInstance {
            library,
            component,
            name: name.to_string(),
            sink,
            _callbacks: callbacks,
            _strings: strings,
        })
    }

    #[inline]
    fn check(&self, function: &'static str, status: fmi2Status) -> Result<(), CallError> {
        if status == fmi2Status_fmi2OK {
            return Ok(());
        }
        self.check_other(function, status)
    }

    #[cold]
    #[inline(never)]
    fn check_other(&self, function: &'static str, status: fmi2Status) -> Result<(), CallError> {
        match Status::from_raw(status) {
            Status::Ok | Status::Warning => Ok(()),
            other => Err(CallError {
                function,
                status: other,
                message: self.sink.take_error(),
            }),
        }
    }

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), CallError> {
        call!(
            self,
            fmi2SetupExperiment,
            0,
            0.0,
            start,
            stop.is_some() as fmi2Boolean,
            stop.unwrap_or(0.0)
        )
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), CallError> {
        call!(self, fmi2EnterInitializationMode)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        call!(self, fmi2ExitInitializationMode)
    }

    pub fn terminate(&mut self) -> Result<(), CallError> {
        call!(self, fmi2Terminate)
    }

    pub fn reset(&mut self) -> Result<(), CallError> {
        call!(self, fmi2Reset)
    }

    #[inline]
    fn lengths(function: &'static str, a: usize, b: usize) -> Result<(), CallError> {
        if a != b {
            return Err(Self::length_mismatch(function, a, b));
        }
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn length_mismatch(function: &'static str, a: usize, b: usize) -> CallError {
        CallError {
            function,
            status: Status::Error,
            message: Some(format!(
                "expected as many values as value references ({a}) but got {b}"
            )),
        }
    }

    #[inline]
    pub fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), CallError> {
        Self::lengths("fmi2GetReal", vr.len(), values.len())?;
        call!(
            self,
            fmi2GetReal,
            vr.as_ptr(),
            vr.len(),
            values.as_mut_ptr()
        )
    }

    #[inline]
    pub fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), CallError> {
        Self::lengths("fmi2SetReal", vr.len(), values.len())?;
        call!(self, fmi2SetReal, vr.as_ptr(), vr.len(), values.as_ptr())
    }

    #[inline]
    pub fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), CallError> {
        Self::lengths("fmi2GetInteger", vr.len(), values.len())?;
        call!(
            self,
            fmi2GetInteger,
            vr.as_ptr(),
            vr.len(),
            values.as_mut_ptr()
        )
    }

    #[inline]
    pub fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), CallError> {
        Self::lengths("fmi2SetInteger", vr.len(), values.len())?;
        call!(self, fmi2SetInteger, vr.as_ptr(), vr.len(), values.as_ptr())
    }

    /// Booleans as fmi2Boolean (C int: 0 false, anything else true).
    #[inline]
    pub fn get_boolean(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), CallError> {
        Self::lengths("fmi2GetBoolean", vr.len(), values.len())?;
        call!(
            self,
            fmi2GetBoolean,
            vr.as_ptr(),
            vr.len(),
            values.as_mut_ptr()
        )
    }

    #[inline]
    pub fn set_boolean(&mut self, vr: &[u32], values: &[i32]) -> Result<(), CallError> {
        Self::lengths("fmi2SetBoolean", vr.len(), values.len())?;
        call!(self, fmi2SetBoolean, vr.as_ptr(), vr.len(), values.as_ptr())
    }

    /// fmi2SetString (each value a Rust string without NUL).
    pub fn set_string(&mut self, vr: &[u32], values: &[&str]) -> Result<(), CallError> {
        Self::lengths("fmi2SetString", vr.len(), values.len())?;
        let owned: Vec<std::ffi::CString> = values
            .iter()
            .map(|v| std::ffi::CString::new(*v))
            .collect::<Result<_, _>>()
            .map_err(|_| CallError {
                function: "fmi2SetString",
                status: Status::Error,
                message: Some("a value holds a NUL character".into()),
            })?;
        let pointers: Vec<*const std::os::raw::c_char> = owned.iter().map(|s| s.as_ptr()).collect();
        call!(
            self,
            fmi2SetString,
            vr.as_ptr(),
            vr.len(),
            pointers.as_ptr()
        )
    }

    /// fmi2DoStep. Discard is an outcome (with fmi2Terminated asked when available).
    #[inline]
    pub fn do_step(&mut self, time: f64, step: f64) -> Result<StepOutcome, CallError> {
        let f = self
            .library
            .binding
            .fmi2DoStep
            .as_ref()
            .map_err(|_| CallError {
                function: "fmi2DoStep",
                status: Status::Error,
                message: Some("not exported".into()),
            })?;
        let status = unsafe { f(self.component, time, step, 1) };
        if status == fmi2Status_fmi2OK {
            return Ok(StepOutcome::Completed);
        }
        match Status::from_raw(status) {
            Status::Ok | Status::Warning => Ok(StepOutcome::Completed),
            Status::Discard => {
                let terminate = self.terminated_status().unwrap_or(false);
                Ok(StepOutcome::Discarded { terminate })
            }
            other => Err(CallError {
                function: "fmi2DoStep",
                status: other,
                message: self.sink.take_error(),
            }),
        }
    }

    fn terminated_status(&mut self) -> Option<bool> {
        let f = self.library.binding.fmi2GetBooleanStatus.as_ref().ok()?;
        let mut value: fmi2Boolean = 0;
        let status = unsafe { f(self.component, fmi2StatusKind_fmi2Terminated, &mut value) };
        (status == fmi2Status_fmi2OK).then_some(value != 0)
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&mut self) -> Option<f64> {
        let f = self.library.binding.fmi2GetRealStatus.as_ref().ok()?;
        let mut value = 0.0;
        let status = unsafe {
            f(
                self.component,
                fmi2StatusKind_fmi2LastSuccessfulTime,
                &mut value,
            )
        };
        (status == fmi2Status_fmi2OK).then_some(value)
    }

    pub fn get_state(&mut self) -> Result<FmuState, CallError> {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        call!(self, fmi2GetFMUstate, &mut state)?;
        Ok(FmuState(state))
    }

    pub fn set_state(&mut self, state: &FmuState) -> Result<(), CallError> {
        call!(self, fmi2SetFMUstate, state.0)
    }

    pub fn free_state(&mut self, mut state: FmuState) -> Result<(), CallError> {
        call!(self, fmi2FreeFMUstate, &mut state.0)
    }

    pub fn serialize_state(&mut self, state: &FmuState) -> Result<Vec<u8>, CallError> {
        let mut size = 0usize;
        call!(self, fmi2SerializedFMUstateSize, state.0, &mut size)?;
        let mut bytes = vec![0u8; size];
        call!(
            self,
            fmi2SerializeFMUstate,
            state.0,
            bytes.as_mut_ptr() as *mut fmi2Byte,
            size
        )?;
        Ok(bytes)
    }

    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<FmuState, CallError> {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        call!(
            self,
            fmi2DeSerializeFMUstate,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut state
        )?;
        Ok(FmuState(state))
    }

    /// Raw access for tests of the FMU's own argument checks (null pointers and the like).
    ///
    /// # Safety
    /// The caller passes whatever it wants to test to the FMU.
    pub unsafe fn raw(&self) -> (&Fmi2Binding, fmi2Component) {
        (&self.library.binding, self.component)
    }
}

impl Drop for FmuInstance {
    fn drop(&mut self) {
        if let Ok(f) = self.library.binding.fmi2FreeInstance.as_ref() {
            unsafe { f(self.component) };
        }
    }
}

unsafe extern "C" fn allocate(count: usize, size: usize) -> *mut c_void {
    unsafe extern "C" {
        fn calloc(count: usize, size: usize) -> *mut c_void;
    }
    unsafe { calloc(count, size) }
}

unsafe extern "C" fn free(pointer: *mut c_void) {
    unsafe extern "C" {
        #[link_name = "free"]
        fn c_free(pointer: *mut c_void);
    }
    unsafe { c_free(pointer) }
}
