//! The FMI 2.0 Model Exchange C API (signatures of `fmi2FunctionTypes.h`):
//! the common functions and the Model Exchange ones.

use crate::{
    ERROR, Instance, Logger, OK, Ptr, Status, free_instance, instantiate, no_variables_of_type, put, slice, slice_mut,
    unsupported, with_instance,
};
use mpcgen::plant::fmu::FmiVersion;
use std::ffi::{c_char, c_int, c_uint};

type Fmi2Bool = c_int;
const FMI2_TRUE: Fmi2Bool = 1;
const FMI2_FALSE: Fmi2Bool = 0;
const FMI2_MODEL_EXCHANGE: c_int = 0;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<crate::Fmi2Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> Ptr>,
    free_memory: Option<unsafe extern "C" fn(Ptr)>,
    step_finished: Option<unsafe extern "C" fn(Ptr, Status)>,
    component_environment: Ptr,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct EventInfo {
    new_discrete_states_needed: Fmi2Bool,
    terminate_simulation: Fmi2Bool,
    nominals_of_continuous_states_changed: Fmi2Bool,
    values_of_continuous_states_changed: Fmi2Bool,
    next_event_time_defined: Fmi2Bool,
    next_event_time: f64,
}

fn flag(b: bool) -> Fmi2Bool {
    if b { FMI2_TRUE } else { FMI2_FALSE }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Fmi2Bool,
    logging_on: Fmi2Bool,
) -> Ptr {
    let logger = if functions.is_null() {
        Logger::None
    } else {
        // SAFETY: non-null, and the standard makes it a valid fmi2CallbackFunctions; the
        // fields are copied out here.
        let f = unsafe { &*functions };
        f.logger.map_or(Logger::None, |callback| Logger::Fmi2 { callback, env: f.component_environment })
    };
    if fmu_type != FMI2_MODEL_EXCHANGE {
        let name = crate::string_arg(instance_name, "instanceName").unwrap_or_default();
        logger.log(
            &name,
            ERROR,
            "logStatusError",
            "fmi2Instantiate: this FMU implements Model Exchange only (fmuType 0)",
        );
        return std::ptr::null_mut();
    }
    instantiate(FmiVersion::Fmi2, instance_name, guid, resource_location, logger, logging_on != FMI2_FALSE)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Ptr) {
    free_instance(c);
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Ptr,
    logging_on: Fmi2Bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    with_instance(c, "fmi2SetDebugLogging", |i| {
        i.logging_on = logging_on != FMI2_FALSE;
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Ptr,
    _tolerance_defined: Fmi2Bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: Fmi2Bool,
    _stop_time: f64,
) -> Status {
    with_instance(c, "fmi2SetupExperiment", |i| {
        i.start_time_s = start_time;
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Ptr) -> Status {
    with_instance(c, "fmi2EnterInitializationMode", |i: &mut Instance| {
        let t = i.start_time_s;
        i.model.enter_initialization_mode("fmi2EnterInitializationMode", t).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Ptr) -> Status {
    with_instance(c, "fmi2ExitInitializationMode", |i| {
        i.model.exit_initialization_mode("fmi2ExitInitializationMode").map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Ptr) -> Status {
    with_instance(c, "fmi2Terminate", |i| i.model.terminate("fmi2Terminate").map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Ptr) -> Status {
    with_instance(c, "fmi2Reset", |i| {
        i.model.reset();
        i.start_time_s = 0.0;
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(c: Ptr, vr: *const c_uint, nvr: usize, value: *mut f64) -> Status {
    with_instance(c, "fmi2GetReal", |i| {
        // SAFETY: the FMI contract: `vr` holds `nvr` references and `value` room for `nvr` values.
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        i.model.get_reals("fmi2GetReal", vrs, out).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(c: Ptr, vr: *const c_uint, nvr: usize, value: *const f64) -> Status {
    with_instance(c, "fmi2SetReal", |i| {
        // SAFETY: the FMI contract: `vr` and `value` hold `nvr` elements each.
        let (vrs, values) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        i.model.set_reals("fmi2SetReal", vrs, values).map(|()| OK)
    })
}

no_variables_of_type! {
    fmi2GetInteger(value: *mut c_int) => "Integer";
    fmi2GetBoolean(value: *mut Fmi2Bool) => "Boolean";
    fmi2GetString(value: *mut *const c_char) => "String";
    fmi2SetInteger(value: *const c_int) => "Integer";
    fmi2SetBoolean(value: *const Fmi2Bool) => "Boolean";
    fmi2SetString(value: *const *const c_char) => "String";
}

unsupported! {
    fmi2GetFMUstate(state: *mut Ptr) => "canGetAndSetFMUstate is false";
    fmi2SetFMUstate(state: Ptr) => "canGetAndSetFMUstate is false";
    fmi2FreeFMUstate(state: *mut Ptr) => "canGetAndSetFMUstate is false";
    fmi2SerializedFMUstateSize(state: Ptr, size: *mut usize) => "canSerializeFMUstate is false";
    fmi2SerializeFMUstate(state: Ptr, bytes: *mut c_char, size: usize) => "canSerializeFMUstate is false";
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, state: *mut Ptr) => "canSerializeFMUstate is false";
    fmi2GetDirectionalDerivative(
        unknowns: *const c_uint,
        n_unknowns: usize,
        knowns: *const c_uint,
        n_knowns: usize,
        dv_known: *const f64,
        dv_unknown: *mut f64
    ) => "providesDirectionalDerivative is false";
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterEventMode(c: Ptr) -> Status {
    with_instance(c, "fmi2EnterEventMode", |i| i.model.enter_event_mode("fmi2EnterEventMode").map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Ptr, info: *mut EventInfo) -> Status {
    with_instance(c, "fmi2NewDiscreteStates", |i| {
        if info.is_null() {
            return Err("fmi2EventInfo is NULL".into());
        }
        let changed = i.model.update_discrete_states("fmi2NewDiscreteStates")?;
        let event_info = EventInfo {
            new_discrete_states_needed: FMI2_FALSE,
            terminate_simulation: FMI2_FALSE,
            nominals_of_continuous_states_changed: FMI2_FALSE,
            values_of_continuous_states_changed: flag(changed),
            next_event_time_defined: FMI2_FALSE,
            next_event_time: 0.0,
        };
        // SAFETY: non-null, and the standard makes it a writable fmi2EventInfo.
        unsafe { put(info, event_info, "fmi2EventInfo") }.map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Ptr) -> Status {
    with_instance(c, "fmi2EnterContinuousTimeMode", |i| {
        i.model.enter_continuous_time_mode("fmi2EnterContinuousTimeMode").map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: Ptr,
    _no_set_fmu_state_prior: Fmi2Bool,
    enter_event_mode: *mut Fmi2Bool,
    terminate_simulation: *mut Fmi2Bool,
) -> Status {
    with_instance(c, "fmi2CompletedIntegratorStep", |i| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return Err("enterEventMode or terminateSimulation is NULL".into());
        }
        let event = i.model.completed_integrator_step("fmi2CompletedIntegratorStep")?;
        // SAFETY: both non-null, and the standard makes them writable fmi2Booleans.
        unsafe {
            put(enter_event_mode, flag(event), "enterEventMode")?;
            put(terminate_simulation, FMI2_FALSE, "terminateSimulation")?;
        }
        Ok(OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetTime(c: Ptr, time: f64) -> Status {
    with_instance(c, "fmi2SetTime", |i| i.model.set_time("fmi2SetTime", time).map(|()| OK))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: Ptr, x: *const f64, nx: usize) -> Status {
    with_instance(c, "fmi2SetContinuousStates", |i| {
        // SAFETY: the FMI contract: `x` holds `nx` values.
        let x = unsafe { slice(x, nx, "x") }?;
        i.model.set_continuous_states("fmi2SetContinuousStates", x).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: Ptr, x: *mut f64, nx: usize) -> Status {
    with_instance(c, "fmi2GetContinuousStates", |i| {
        // SAFETY: the FMI contract: `x` has room for `nx` values.
        let x = unsafe { slice_mut(x, nx, "x") }?;
        i.model.get_continuous_states("fmi2GetContinuousStates", x).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDerivatives(c: Ptr, derivatives: *mut f64, nx: usize) -> Status {
    with_instance(c, "fmi2GetDerivatives", |i| {
        // SAFETY: the FMI contract: `derivatives` has room for `nx` values.
        let dx = unsafe { slice_mut(derivatives, nx, "derivatives") }?;
        i.model.get_derivatives("fmi2GetDerivatives", dx).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Ptr, x_nominal: *mut f64, nx: usize) -> Status {
    with_instance(c, "fmi2GetNominalsOfContinuousStates", |i| {
        // SAFETY: the FMI contract: `x_nominal` has room for `nx` values.
        let out = unsafe { slice_mut(x_nominal, nx, "x_nominal") }?;
        i.model.get_nominals("fmi2GetNominalsOfContinuousStates", out).map(|()| OK)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: Ptr, _indicators: *mut f64, ni: usize) -> Status {
    with_instance(c, "fmi2GetEventIndicators", |i| {
        i.model.check_event_indicators("fmi2GetEventIndicators", ni).map(|()| OK)
    })
}
