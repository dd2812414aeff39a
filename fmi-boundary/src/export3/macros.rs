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
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterEventMode(i: fmi3Instance) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3EnterEventMode", e::NO_EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *mut f64,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::get_values::<M, f64>(i, "fmi3GetFloat64", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *const f64,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::set_values::<M, f64>(i, "fmi3SetFloat64", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *mut i32,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::get_values::<M, i32>(i, "fmi3GetInt32", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *const i32,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::set_values::<M, i32>(i, "fmi3SetInt32", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *mut u64,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::get_values::<M, u64>(i, "fmi3GetUInt64", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *const u64,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::set_values::<M, u64>(i, "fmi3SetUInt64", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBoolean(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *mut Boolean,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::get_values::<M, Boolean>(i, "fmi3GetBoolean", vr, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBoolean(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                values: *const Boolean,
                n: usize,
            ) -> fmi3Status {
                unsafe { e::set_values::<M, Boolean>(i, "fmi3SetBoolean", vr, nvr, values, n) }
            }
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
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut f32,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::no_variables_of_type::<M>(i, "fmi3GetFloat32", "Float32", vr, nvr, true)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const f32,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::no_variables_of_type::<M>(i, "fmi3SetFloat32", "Float32", vr, nvr, false)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt8(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut i8,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetInt8", "Int8", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt8(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const i8,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3SetInt8", "Int8", vr, nvr, false) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt8(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut u8,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetUInt8", "UInt8", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt8(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const u8,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3SetUInt8", "UInt8", vr, nvr, false) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt16(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut i16,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetInt16", "Int16", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt16(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const i16,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3SetInt16", "Int16", vr, nvr, false) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt16(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut u16,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetUInt16", "UInt16", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt16(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const u16,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::no_variables_of_type::<M>(i, "fmi3SetUInt16", "UInt16", vr, nvr, false)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut u32,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetUInt32", "UInt32", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt32(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const u32,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::no_variables_of_type::<M>(i, "fmi3SetUInt32", "UInt32", vr, nvr, false)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *mut i64,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3GetInt64", "Int64", vr, nvr, true) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt64(
                i: fmi3Instance,
                vr: *const fmi3ValueReference,
                nvr: usize,
                _values: *const i64,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::no_variables_of_type::<M>(i, "fmi3SetInt64", "Int64", vr, nvr, false) }
            }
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
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                i: fmi3Instance,
                _vr: fmi3ValueReference,
                _n: *mut usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetNumberOfVariableDependencies",
                        "the dependencies are in the modelDescription's ModelStructure",
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                i: fmi3Instance,
                _dependent: fmi3ValueReference,
                _a: *mut usize,
                _b: *mut fmi3ValueReference,
                _c: *mut usize,
                _d: *mut fmi3DependencyKind,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetVariableDependencies",
                        "the dependencies are in the modelDescription's ModelStructure",
                    )
                }
            }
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
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                i: fmi3Instance,
                _u: *const fmi3ValueReference,
                _nu: usize,
                _k: *const fmi3ValueReference,
                _nk: usize,
                _seed: *const f64,
                _ns: usize,
                _s: *mut f64,
                _nsens: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetDirectionalDerivative",
                        "providesDirectionalDerivatives=\"false\"",
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                i: fmi3Instance,
                _u: *const fmi3ValueReference,
                _nu: usize,
                _k: *const fmi3ValueReference,
                _nk: usize,
                _seed: *const f64,
                _ns: usize,
                _s: *mut f64,
                _nsens: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetAdjointDerivative",
                        "providesAdjointDerivatives=\"false\"",
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalDecimal(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *mut f64,
                _q: *mut fmi3IntervalQualifier,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetIntervalDecimal", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalFraction(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *mut u64,
                _b: *mut u64,
                _q: *mut fmi3IntervalQualifier,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetIntervalFraction", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftDecimal(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *mut f64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetShiftDecimal", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftFraction(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *mut u64,
                _b: *mut u64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetShiftFraction", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalDecimal(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *const f64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetIntervalDecimal", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalFraction(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *const u64,
                _b: *const u64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetIntervalFraction", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftDecimal(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *const f64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetShiftDecimal", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftFraction(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _a: *const u64,
                _b: *const u64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetShiftFraction", e::NO_CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(i: fmi3Instance) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3EvaluateDiscreteStates",
                        "providesEvaluateDiscreteStates=\"false\"",
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                i: fmi3Instance,
                _a: *mut Boolean,
                _b: *mut Boolean,
                _c: *mut Boolean,
                _d: *mut Boolean,
                _e: *mut Boolean,
                _f: *mut f64,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3UpdateDiscreteStates", e::NO_EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(i: fmi3Instance) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(i, "fmi3EnterContinuousTimeMode", e::NO_MODEL_EXCHANGE)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
                i: fmi3Instance,
                _a: Boolean,
                _b: *mut Boolean,
                _c: *mut Boolean,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(i, "fmi3CompletedIntegratorStep", e::NO_MODEL_EXCHANGE)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetTime(i: fmi3Instance, _t: f64) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetTime", e::NO_MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(
                i: fmi3Instance,
                _x: *const f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3SetContinuousStates", e::NO_MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
                i: fmi3Instance,
                _x: *mut f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetContinuousStateDerivatives",
                        e::NO_MODEL_EXCHANGE,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(
                i: fmi3Instance,
                _x: *mut f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetEventIndicators", e::NO_MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(
                i: fmi3Instance,
                _x: *mut f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3GetContinuousStates", e::NO_MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
                i: fmi3Instance,
                _x: *mut f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetNominalsOfContinuousStates",
                        e::NO_MODEL_EXCHANGE,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
                i: fmi3Instance,
                _n: *mut usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(i, "fmi3GetNumberOfEventIndicators", e::NO_MODEL_EXCHANGE)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
                i: fmi3Instance,
                _n: *mut usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(i, "fmi3GetNumberOfContinuousStates", e::NO_MODEL_EXCHANGE)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(i: fmi3Instance) -> fmi3Status {
                unsafe { e::not_provided::<M>(i, "fmi3EnterStepMode", e::NO_EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(
                i: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _nvr: usize,
                _orders: *const i32,
                _values: *mut f64,
                _n: usize,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3GetOutputDerivatives",
                        "maxOutputDerivativeOrder=\"0\"",
                    )
                }
            }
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
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(
                i: fmi3Instance,
                _clock: fmi3ValueReference,
                _t: f64,
            ) -> fmi3Status {
                unsafe {
                    e::not_provided::<M>(
                        i,
                        "fmi3ActivateModelPartition",
                        "the FMU has no ScheduledExecution interface",
                    )
                }
            }
        }
    };
}
