//! The export macro: the `extern "C"` fmi3* symbols of one model.

/// Export the FMI 3.0 co-simulation API for a model type (every function of
/// fmi3Functions.h; those of Model Exchange, Scheduled Execution, Event Mode and clocks
/// refuse with a message). [`crate::export_fmu!`] calls it, so that one line per FMU
/// crate exports both versions.
#[macro_export]
macro_rules! export_fmu3 {
    ($model:ty) => {
        #[allow(
            unsafe_code,
            non_snake_case,
            clippy::missing_safety_doc,
            clippy::too_many_arguments
        )]
        mod fmi3_exports {
            use super::*;
            use ::std::ffi::c_char;
            use $crate::export3 as e;
            use $crate::export3::Boolean;
            use $crate::sys3::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                e::get_version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                i: fmi3Instance,
                on: Boolean,
                n: usize,
                categories: *const fmi3String,
            ) -> fmi3Status {
                unsafe { e::set_debug_logging::<M>(i, on, n, categories) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                _name: fmi3String,
                _token: fmi3String,
                _resources: fmi3String,
                _visible: Boolean,
                _logging: Boolean,
                environment: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
            ) -> fmi3Instance {
                unsafe { e::instantiate_other::<M>("ModelExchange", environment, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: Boolean,
                logging: Boolean,
                event_mode_used: Boolean,
                early_return_allowed: Boolean,
                required: *const fmi3ValueReference,
                n_required: usize,
                environment: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
                intermediate: fmi3IntermediateUpdateCallback,
            ) -> fmi3Instance {
                unsafe {
                    e::instantiate_co_simulation::<M>(
                        name,
                        token,
                        resources,
                        visible,
                        logging,
                        event_mode_used,
                        early_return_allowed,
                        required,
                        n_required,
                        environment,
                        log,
                        intermediate,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                _name: fmi3String,
                _token: fmi3String,
                _resources: fmi3String,
                _visible: Boolean,
                _logging: Boolean,
                environment: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
                _clock_update: fmi3ClockUpdateCallback,
                _lock: fmi3LockPreemptionCallback,
                _unlock: fmi3UnlockPreemptionCallback,
            ) -> fmi3Instance {
                unsafe { e::instantiate_other::<M>("ScheduledExecution", environment, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(i: fmi3Instance) {
                unsafe { e::free_instance::<M>(i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                i: fmi3Instance,
                tolerance_defined: Boolean,
                tolerance: f64,
                start: f64,
                stop_defined: Boolean,
                stop: f64,
            ) -> fmi3Status {
                unsafe {
                    e::enter_initialization_mode::<M>(
                        i,
                        tolerance_defined,
                        tolerance,
                        start,
                        stop_defined,
                        stop,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(i: fmi3Instance) -> fmi3Status {
                unsafe { e::exit_initialization_mode::<M>(i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(i: fmi3Instance) -> fmi3Status {
                unsafe { e::terminate::<M>(i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(i: fmi3Instance) -> fmi3Status {
                unsafe { e::reset::<M>(i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(i: fmi3Instance) -> fmi3Status {
                unsafe { e::enter_configuration_mode::<M>(i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(i: fmi3Instance) -> fmi3Status {
                unsafe { e::exit_configuration_mode::<M>(i) }
            }
            $crate::fmi3_not_provided!(fmi3EnterEventMode() => e::NO_EVENT_MODE);
            $crate::fmi3_values!(fmi3GetFloat64, fmi3SetFloat64, f64);
            $crate::fmi3_values!(fmi3GetInt32, fmi3SetInt32, i32);
            $crate::fmi3_values!(fmi3GetUInt64, fmi3SetUInt64, u64);
            $crate::fmi3_values!(fmi3GetBoolean, fmi3SetBoolean, Boolean);
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetString(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *mut fmi3String,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::get_string::<M>(i, vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetString(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *const fmi3String,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::set_string::<M>(i, vr, nvr, values, n) }
            }
            $crate::fmi3_absent_type!(fmi3GetFloat32, *mut f32, "Float32", true);
            $crate::fmi3_absent_type!(fmi3SetFloat32, *const f32, "Float32", false);
            $crate::fmi3_absent_type!(fmi3GetInt8, *mut i8, "Int8", true);
            $crate::fmi3_absent_type!(fmi3SetInt8, *const i8, "Int8", false);
            $crate::fmi3_absent_type!(fmi3GetUInt8, *mut u8, "UInt8", true);
            $crate::fmi3_absent_type!(fmi3SetUInt8, *const u8, "UInt8", false);
            $crate::fmi3_absent_type!(fmi3GetInt16, *mut i16, "Int16", true);
            $crate::fmi3_absent_type!(fmi3SetInt16, *const i16, "Int16", false);
            $crate::fmi3_absent_type!(fmi3GetUInt16, *mut u16, "UInt16", true);
            $crate::fmi3_absent_type!(fmi3SetUInt16, *const u16, "UInt16", false);
            $crate::fmi3_absent_type!(fmi3GetUInt32, *mut u32, "UInt32", true);
            $crate::fmi3_absent_type!(fmi3SetUInt32, *const u32, "UInt32", false);
            $crate::fmi3_absent_type!(fmi3GetInt64, *mut i64, "Int64", true);
            $crate::fmi3_absent_type!(fmi3SetInt64, *const i64, "Int64", false);
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _sizes: *mut usize,
                _values: *mut fmi3Binary,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetBinary", "Binary", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _sizes: *const usize,
                _values: *const fmi3Binary,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::no_variables_of_type::<M>(i, "fmi3SetBinary", "Binary", vr, nvr, false)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetClock(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut Boolean,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetClock", "Clock", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetClock(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const Boolean,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3SetClock", "Clock", vr, nvr, false) }
            }
            $crate::fmi3_not_provided!(fmi3GetNumberOfVariableDependencies(_vr: fmi3ValueReference, _n: *mut usize) => "the dependencies are in the modelDescription's ModelStructure");
            $crate::fmi3_not_provided!(fmi3GetVariableDependencies(_dependent: fmi3ValueReference, _a: *mut usize, _b: *mut fmi3ValueReference, _c: *mut usize, _d: *mut fmi3DependencyKind, _n: usize) => "the dependencies are in the modelDescription's ModelStructure");
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(
                i: fmi3Instance,
                s: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { e::get_fmu_state::<M>(i, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(
                i: fmi3Instance,
                s: fmi3FMUState,
            ) -> fmi3Status {
                unsafe { e::set_fmu_state::<M>(i, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(
                i: fmi3Instance,
                s: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { e::free_fmu_state::<M>(i, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                i: fmi3Instance,
                s: fmi3FMUState,
                size: *mut usize,
            ) -> fmi3Status {
                unsafe { e::serialized_fmu_state_size::<M>(i, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                i: fmi3Instance,
                s: fmi3FMUState,
                bytes: *mut fmi3Byte,
                size: usize,
            ) -> fmi3Status {
                unsafe { e::serialize_fmu_state::<M>(i, s, bytes, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                i: fmi3Instance,
                bytes: *const fmi3Byte,
                size: usize,
                s: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { e::deserialize_fmu_state::<M>(i, bytes, size, s) }
            }
            $crate::fmi3_not_provided!(fmi3GetDirectionalDerivative(_u: *const fmi3ValueReference, _nu: usize, _k: *const fmi3ValueReference, _nk: usize, _seed: *const f64, _ns: usize, _s: *mut f64, _nsens: usize) => "providesDirectionalDerivatives=\"false\"");
            $crate::fmi3_not_provided!(fmi3GetAdjointDerivative(_u: *const fmi3ValueReference, _nu: usize, _k: *const fmi3ValueReference, _nk: usize, _seed: *const f64, _ns: usize, _s: *mut f64, _nsens: usize) => "providesAdjointDerivatives=\"false\"");
            $crate::fmi3_not_provided!(fmi3GetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _a: *mut f64, _q: *mut fmi3IntervalQualifier) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3GetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _a: *mut u64, _b: *mut u64, _q: *mut fmi3IntervalQualifier) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3GetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _a: *mut f64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3GetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _a: *mut u64, _b: *mut u64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3SetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _a: *const f64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3SetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _a: *const u64, _b: *const u64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3SetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _a: *const f64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3SetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _a: *const u64, _b: *const u64) => e::NO_CLOCKS);
            $crate::fmi3_not_provided!(fmi3EvaluateDiscreteStates() => "providesEvaluateDiscreteStates=\"false\"");
            $crate::fmi3_not_provided!(fmi3UpdateDiscreteStates(_a: *mut Boolean, _b: *mut Boolean, _c: *mut Boolean, _d: *mut Boolean, _e: *mut Boolean, _f: *mut f64) => e::NO_EVENT_MODE);
            $crate::fmi3_not_provided!(fmi3EnterContinuousTimeMode() => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3CompletedIntegratorStep(_a: Boolean, _b: *mut Boolean, _c: *mut Boolean) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3SetTime(_t: f64) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3SetContinuousStates(_x: *const f64, _n: usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetContinuousStateDerivatives(_x: *mut f64, _n: usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetEventIndicators(_x: *mut f64, _n: usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetContinuousStates(_x: *mut f64, _n: usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetNominalsOfContinuousStates(_x: *mut f64, _n: usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetNumberOfEventIndicators(_n: *mut usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3GetNumberOfContinuousStates(_n: *mut usize) => e::NO_MODEL_EXCHANGE);
            $crate::fmi3_not_provided!(fmi3EnterStepMode() => e::NO_EVENT_MODE);
            $crate::fmi3_not_provided!(fmi3GetOutputDerivatives(_vr: *const fmi3ValueReference, _nvr: usize, _orders: *const i32, _values: *mut f64, _n: usize) => "maxOutputDerivativeOrder=\"0\"");
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(
                i: fmi3Instance,
                t: f64,
                h: f64,
                no_prior: Boolean,
                event_handling_needed: *mut Boolean,
                terminate_simulation: *mut Boolean,
                early_return: *mut Boolean,
                last_successful_time: *mut f64,
            ) -> fmi3Status {
                unsafe {
                    e::do_step::<M>(
                        i,
                        t,
                        h,
                        no_prior,
                        event_handling_needed,
                        terminate_simulation,
                        early_return,
                        last_successful_time,
                    )
                }
            }
            $crate::fmi3_not_provided!(fmi3ActivateModelPartition(_clock: fmi3ValueReference, _t: f64) => "the FMU has no ScheduledExecution interface");
        }
    };
}

/// One fmi3* function that this FMU does not provide (`$name`, its arguments after the
/// instance): it refuses with fmi3Error and says why (`$why`). Used inside
/// [`export_fmu3!`], where `e` is this crate's `export3` and `M` the model.
#[doc(hidden)]
#[macro_export]
macro_rules! fmi3_not_provided {
    ($name:ident($($arg:ident: $ty:ty),* $(,)?) => $why:expr) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(i: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
            unsafe { e::not_provided::<M>(i, stringify!($name), $why) }
        }
    };
}

/// A getter or setter (`$get` true for a getter) of an FMI 3.0 type no variable of
/// these FMUs has (`$values` the C type of its values array): any value reference is
/// refused by name. Used inside [`export_fmu3!`].
#[doc(hidden)]
#[macro_export]
macro_rules! fmi3_absent_type {
    ($name:ident, $values:ty, $type_name:literal, $get:literal) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            i: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            _values: $values,
            _n: usize,
        ) -> fmi3Status {
            unsafe { e::no_variables_of_type::<M>(i, stringify!($name), $type_name, vr, nvr, $get) }
        }
    };
}

/// The getter and setter of one FMI 3.0 type these FMUs have (`$t` its Rust type).
/// Used inside [`export_fmu3!`].
#[doc(hidden)]
#[macro_export]
macro_rules! fmi3_values {
    ($get:ident, $set:ident, $t:ty) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            i: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            values: *mut $t,
            n: usize,
        ) -> fmi3Status {
            unsafe { e::get_values::<M, $t>(i, stringify!($get), vr, nvr, values, n) }
        }
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            i: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            values: *const $t,
            n: usize,
        ) -> fmi3Status {
            unsafe { e::set_values::<M, $t>(i, stringify!($set), vr, nvr, values, n) }
        }
    };
}
