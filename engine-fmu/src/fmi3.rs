//! The FMI 3.0 C API (signatures of `fmi3FunctionTypes.h`): every function,
//! those of Model Exchange implemented, the Co-Simulation, Scheduled
//! Execution, clock and FMU-state ones refusing with a message.

use crate::{
    Logger, OK, Ptr, Status, free_instance, instantiate, no_variables_of_type, put, slice, slice_mut, unsupported,
    with_instance,
};
use mpcgen::plant::fmu::FmiVersion;
use std::ffi::c_char;

type Fmi3Bool = bool; // C99 `_Bool` (fmi3PlatformTypes.h)

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: Ptr,
    logging_on: Fmi3Bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    with_instance(instance, "fmi3SetDebugLogging", |i| {
        i.logging_on = logging_on;
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: Fmi3Bool,
    logging_on: Fmi3Bool,
    instance_environment: Ptr,
    log_message: Option<crate::Fmi3Logger>,
) -> Ptr {
    let logger = log_message.map_or(Logger::None, |callback| Logger::Fmi3 { callback, env: instance_environment });
    instantiate(FmiVersion::Fmi3, instance_name, instantiation_token, resource_path, logger, logging_on)
}

/// Logs through the given callback that an interface is not provided, and returns NULL.
fn not_provided(name: *const c_char, env: Ptr, log: Option<crate::Fmi3Logger>, call: &str) -> Ptr {
    let name = crate::string_arg(name, "instanceName").unwrap_or_default();
    if let Some(callback) = log {
        Logger::Fmi3 { callback, env }.log(
            &name,
            crate::ERROR,
            "logStatusError",
            &format!("{call}: this FMU implements Model Exchange only"),
        );
    }
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: Fmi3Bool,
    _logging_on: Fmi3Bool,
    _event_mode_used: Fmi3Bool,
    _early_return_allowed: Fmi3Bool,
    _required_intermediate_variables: *const u32,
    _n_required_intermediate_variables: usize,
    instance_environment: Ptr,
    log_message: Option<crate::Fmi3Logger>,
    _intermediate_update: Ptr,
) -> Ptr {
    not_provided(instance_name, instance_environment, log_message, "fmi3InstantiateCoSimulation")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: Fmi3Bool,
    _logging_on: Fmi3Bool,
    instance_environment: Ptr,
    log_message: Option<crate::Fmi3Logger>,
    _clock_update: Ptr,
    _lock_preemption: Ptr,
    _unlock_preemption: Ptr,
) -> Ptr {
    not_provided(instance_name, instance_environment, log_message, "fmi3InstantiateScheduledExecution")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: Ptr) {
    free_instance(instance);
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: Ptr,
    _tolerance_defined: Fmi3Bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: Fmi3Bool,
    _stop_time: f64,
) -> Status {
    with_instance(instance, "fmi3EnterInitializationMode", |i| {
        i.model.enter_initialization_mode("fmi3EnterInitializationMode", start_time).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: Ptr) -> Status {
    with_instance(instance, "fmi3ExitInitializationMode", |i| {
        i.model.exit_initialization_mode("fmi3ExitInitializationMode").map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: Ptr) -> Status {
    with_instance(instance, "fmi3EnterEventMode", |i| i.model.enter_event_mode("fmi3EnterEventMode").map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: Ptr) -> Status {
    with_instance(instance, "fmi3Terminate", |i| i.model.terminate("fmi3Terminate").map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: Ptr) -> Status {
    with_instance(instance, "fmi3Reset", |i| {
        i.model.reset();
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: Ptr,
    value_references: *const u32,
    n_value_references: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    with_instance(instance, "fmi3GetFloat64", |i| {
        // SAFETY: the FMI contract: `value_references` holds `n_value_references` references
        // and `values` has room for `n_values` values.
        let (vrs, out) = unsafe {
            (slice(value_references, n_value_references, "valueReferences")?, slice_mut(values, n_values, "values")?)
        };
        i.model.get_reals("fmi3GetFloat64", vrs, out).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: Ptr,
    value_references: *const u32,
    n_value_references: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    with_instance(instance, "fmi3SetFloat64", |i| {
        // SAFETY: the FMI contract: the arrays hold `n_value_references` and `n_values` elements.
        let (vrs, values) = unsafe {
            (slice(value_references, n_value_references, "valueReferences")?, slice(values, n_values, "values")?)
        };
        i.model.set_reals("fmi3SetFloat64", vrs, values).map(|()| OK)
    })
}

no_variables_of_type! {
    fmi3GetFloat32(values: *mut f32, n_values: usize) => "Float32";
    fmi3GetInt8(values: *mut i8, n_values: usize) => "Int8";
    fmi3GetUInt8(values: *mut u8, n_values: usize) => "UInt8";
    fmi3GetInt16(values: *mut i16, n_values: usize) => "Int16";
    fmi3GetUInt16(values: *mut u16, n_values: usize) => "UInt16";
    fmi3GetInt32(values: *mut i32, n_values: usize) => "Int32";
    fmi3GetUInt32(values: *mut u32, n_values: usize) => "UInt32";
    fmi3GetInt64(values: *mut i64, n_values: usize) => "Int64";
    fmi3GetUInt64(values: *mut u64, n_values: usize) => "UInt64";
    fmi3GetBoolean(values: *mut Fmi3Bool, n_values: usize) => "Boolean";
    fmi3GetString(values: *mut *const c_char, n_values: usize) => "String";
    fmi3GetBinary(value_sizes: *mut usize, values: *mut *const u8, n_values: usize) => "Binary";
    fmi3GetClock(values: *mut Fmi3Bool) => "Clock";
    fmi3SetFloat32(values: *const f32, n_values: usize) => "Float32";
    fmi3SetInt8(values: *const i8, n_values: usize) => "Int8";
    fmi3SetUInt8(values: *const u8, n_values: usize) => "UInt8";
    fmi3SetInt16(values: *const i16, n_values: usize) => "Int16";
    fmi3SetUInt16(values: *const u16, n_values: usize) => "UInt16";
    fmi3SetInt32(values: *const i32, n_values: usize) => "Int32";
    fmi3SetUInt32(values: *const u32, n_values: usize) => "UInt32";
    fmi3SetInt64(values: *const i64, n_values: usize) => "Int64";
    fmi3SetUInt64(values: *const u64, n_values: usize) => "UInt64";
    fmi3SetBoolean(values: *const Fmi3Bool, n_values: usize) => "Boolean";
    fmi3SetString(values: *const *const c_char, n_values: usize) => "String";
    fmi3SetBinary(value_sizes: *const usize, values: *const *const u8, n_values: usize) => "Binary";
    fmi3SetClock(values: *const Fmi3Bool) => "Clock";
    fmi3GetIntervalDecimal(intervals: *mut f64, qualifiers: *mut i32) => "Clock";
    fmi3GetIntervalFraction(counters: *mut u64, resolutions: *mut u64, qualifiers: *mut i32) => "Clock";
    fmi3GetShiftDecimal(shifts: *mut f64) => "Clock";
    fmi3GetShiftFraction(counters: *mut u64, resolutions: *mut u64) => "Clock";
    fmi3SetIntervalDecimal(intervals: *const f64) => "Clock";
    fmi3SetIntervalFraction(counters: *const u64, resolutions: *const u64) => "Clock";
    fmi3SetShiftDecimal(shifts: *const f64) => "Clock";
    fmi3SetShiftFraction(counters: *const u64, resolutions: *const u64) => "Clock";
    fmi3GetOutputDerivatives(orders: *const i32, values: *mut f64, n_values: usize) => "Co-Simulation output";
}

unsupported! {
    fmi3GetNumberOfVariableDependencies(value_reference: u32, n_dependencies: *mut usize)
        => "the model description declares no dependencies";
    fmi3GetVariableDependencies(
        dependent: u32,
        element_indices_of_dependent: *mut usize,
        independents: *mut u32,
        element_indices_of_independents: *mut usize,
        dependency_kinds: *mut i32,
        n_dependencies: usize
    ) => "the model description declares no dependencies";
    fmi3GetFMUState(state: *mut Ptr) => "canGetAndSetFMUState is false";
    fmi3SetFMUState(state: Ptr) => "canGetAndSetFMUState is false";
    fmi3FreeFMUState(state: *mut Ptr) => "canGetAndSetFMUState is false";
    fmi3SerializedFMUStateSize(state: Ptr, size: *mut usize) => "canSerializeFMUState is false";
    fmi3SerializeFMUState(state: Ptr, bytes: *mut u8, size: usize) => "canSerializeFMUState is false";
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut Ptr) => "canSerializeFMUState is false";
    fmi3GetDirectionalDerivative(
        unknowns: *const u32,
        n_unknowns: usize,
        knowns: *const u32,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize
    ) => "providesDirectionalDerivatives is false";
    fmi3GetAdjointDerivative(
        unknowns: *const u32,
        n_unknowns: usize,
        knowns: *const u32,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize
    ) => "providesAdjointDerivatives is false";
    fmi3EnterConfigurationMode() => "the model has no structural parameters";
    fmi3ExitConfigurationMode() => "the model has no structural parameters";
    fmi3EnterStepMode() => "this FMU implements Model Exchange only";
    fmi3DoStep(
        current_communication_point: f64,
        communication_step_size: f64,
        no_set_fmu_state_prior: Fmi3Bool,
        event_handling_needed: *mut Fmi3Bool,
        terminate_simulation: *mut Fmi3Bool,
        early_return: *mut Fmi3Bool,
        last_successful_time: *mut f64
    ) => "this FMU implements Model Exchange only";
    fmi3ActivateModelPartition(clock_reference: u32, activation_time: f64)
        => "this FMU implements Model Exchange only";
}

/// The model has no discrete states (`providesEvaluateDiscreteStates` is
/// false): there is nothing to evaluate.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: Ptr) -> Status {
    with_instance(instance, "fmi3EvaluateDiscreteStates", |_| Ok(OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: Ptr,
    discrete_states_need_update: *mut Fmi3Bool,
    terminate_simulation: *mut Fmi3Bool,
    nominals_changed: *mut Fmi3Bool,
    values_changed: *mut Fmi3Bool,
    next_event_time_defined: *mut Fmi3Bool,
    next_event_time: *mut f64,
) -> Status {
    with_instance(instance, "fmi3UpdateDiscreteStates", |i| {
        let outs = [
            discrete_states_need_update,
            terminate_simulation,
            nominals_changed,
            values_changed,
            next_event_time_defined,
        ];
        if outs.iter().any(|p| p.is_null()) || next_event_time.is_null() {
            return Err("an out-argument is NULL".into());
        }
        let changed = i.model.update_discrete_states("fmi3UpdateDiscreteStates")?;
        // SAFETY: every pointer is non-null, and the standard makes each a writable out-argument.
        unsafe {
            put(discrete_states_need_update, false, "discreteStatesNeedUpdate")?;
            put(terminate_simulation, false, "terminateSimulation")?;
            put(nominals_changed, false, "nominalsOfContinuousStatesChanged")?;
            put(values_changed, changed, "valuesOfContinuousStatesChanged")?;
            put(next_event_time_defined, false, "nextEventTimeDefined")?;
            put(next_event_time, 0.0, "nextEventTime")?;
        }
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: Ptr) -> Status {
    with_instance(instance, "fmi3EnterContinuousTimeMode", |i| {
        i.model.enter_continuous_time_mode("fmi3EnterContinuousTimeMode").map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: Ptr,
    _no_set_fmu_state_prior: Fmi3Bool,
    enter_event_mode: *mut Fmi3Bool,
    terminate_simulation: *mut Fmi3Bool,
) -> Status {
    with_instance(instance, "fmi3CompletedIntegratorStep", |i| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return Err("enterEventMode or terminateSimulation is NULL".into());
        }
        let event = i.model.completed_integrator_step("fmi3CompletedIntegratorStep")?;
        // SAFETY: both non-null, and the standard makes them writable fmi3Booleans.
        unsafe {
            put(enter_event_mode, event, "enterEventMode")?;
            put(terminate_simulation, false, "terminateSimulation")?;
        }
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetTime(instance: Ptr, time: f64) -> Status {
    with_instance(instance, "fmi3SetTime", |i| i.model.set_time("fmi3SetTime", time).map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetContinuousStates(instance: Ptr, x: *const f64, nx: usize) -> Status {
    with_instance(instance, "fmi3SetContinuousStates", |i| {
        // SAFETY: the FMI contract: `x` holds `nx` values.
        let x = unsafe { slice(x, nx, "continuousStates") }?;
        i.model.set_continuous_states("fmi3SetContinuousStates", x).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStates(instance: Ptr, x: *mut f64, nx: usize) -> Status {
    with_instance(instance, "fmi3GetContinuousStates", |i| {
        // SAFETY: the FMI contract: `x` has room for `nx` values.
        let x = unsafe { slice_mut(x, nx, "continuousStates") }?;
        i.model.get_continuous_states("fmi3GetContinuousStates", x).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(instance: Ptr, derivatives: *mut f64, nx: usize) -> Status {
    with_instance(instance, "fmi3GetContinuousStateDerivatives", |i| {
        // SAFETY: the FMI contract: `derivatives` has room for `nx` values.
        let dx = unsafe { slice_mut(derivatives, nx, "derivatives") }?;
        i.model.get_derivatives("fmi3GetContinuousStateDerivatives", dx).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(instance: Ptr, nominals: *mut f64, nx: usize) -> Status {
    with_instance(instance, "fmi3GetNominalsOfContinuousStates", |i| {
        // SAFETY: the FMI contract: `nominals` has room for `nx` values.
        let out = unsafe { slice_mut(nominals, nx, "nominals") }?;
        i.model.get_nominals("fmi3GetNominalsOfContinuousStates", out).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetEventIndicators(instance: Ptr, _indicators: *mut f64, n: usize) -> Status {
    with_instance(instance, "fmi3GetEventIndicators", |i| {
        i.model.check_event_indicators("fmi3GetEventIndicators", n).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(instance: Ptr, n: *mut usize) -> Status {
    with_instance(instance, "fmi3GetNumberOfEventIndicators", |_| {
        // SAFETY: a non-null `n` is a writable size_t (the FMI contract).
        unsafe { put(n, 0, "nEventIndicators") }.map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(instance: Ptr, n: *mut usize) -> Status {
    with_instance(instance, "fmi3GetNumberOfContinuousStates", |i| {
        let count = i.model.n_states();
        // SAFETY: a non-null `n` is a writable size_t (the FMI contract).
        unsafe { put(n, count, "nContinuousStates") }.map(|()| OK)
    })
}
