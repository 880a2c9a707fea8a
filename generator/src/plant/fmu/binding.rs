//! The FMI 2.0 and 3.0 Model Exchange C API, bound by hand over `libloading`
//! from the standard's header signatures (`fmi2FunctionTypes.h`,
//! `fmi3FunctionTypes.h`). Every `unsafe` block of the importer is in this
//! file; what leaves it is safe: a loaded library with every function the
//! importer calls resolved, and an instance whose calls return the FMU's raw
//! status.
//!
//! The FMI 2 logger is variadic in C (`fmi2CallbackLogger(..., fmi2String
//! message, ...)`), and stable Rust cannot define a variadic function. It is
//! defined here with only the five fixed parameters. That is sound on the
//! supported ABIs: on x86-64 System V (and Windows x64) and on AArch64
//! (AAPCS64, including Apple's variant), a variadic call passes the named
//! arguments exactly as a non-variadic call with those parameters would
//! (registers in order; x86-64 SysV only adds the vector-register count in
//! `%al`, which a non-variadic callee ignores), and the caller cleans up, so a
//! callee that reads only the named ones sees them intact and never touches
//! the rest. The consequence: the message is collected as its format string,
//! unformatted (`%s`, `%g`, … stay as written).

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::path::Path;
use std::sync::Mutex;

/// Which version of the API a library implements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Version {
    Fmi2,
    Fmi3,
}

/// What one discrete-state update (`fmi2NewDiscreteStates` /
/// `fmi3UpdateDiscreteStates`) reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct DiscreteUpdate {
    /// The FMU needs another update round.
    pub again: bool,
    /// The FMU asks to stop the simulation.
    pub terminate: bool,
    /// The update changed the continuous states' values.
    pub states_changed: bool,
}

/// A status code as the FMU returned it (`fmi2Status` / `fmi3Status`; the
/// first five values agree, FMI 2 adds `fmi2Pending`).
pub(super) type RawStatus = c_int;

type Ptr = *mut c_void;
type Fmi2Bool = c_int;
type Fmi3Bool = bool; // C99 `_Bool`, as fmi3PlatformTypes.h declares it

const FMI2_MODEL_EXCHANGE: c_int = 0;
const FMI2_TRUE: Fmi2Bool = 1;
const FMI2_FALSE: Fmi2Bool = 0;

#[repr(C)]
struct Fmi2Callbacks {
    logger: extern "C" fn(Ptr, *const c_char, RawStatus, *const c_char, *const c_char),
    allocate_memory: unsafe extern "C" fn(usize, usize) -> Ptr,
    free_memory: unsafe extern "C" fn(Ptr),
    step_finished: Option<extern "C" fn(Ptr, RawStatus)>,
    component_environment: Ptr,
}

#[repr(C)]
#[derive(Default)]
struct Fmi2EventInfo {
    new_discrete_states_needed: Fmi2Bool,
    terminate_simulation: Fmi2Bool,
    nominals_of_continuous_states_changed: Fmi2Bool,
    values_of_continuous_states_changed: Fmi2Bool,
    next_event_time_defined: Fmi2Bool,
    next_event_time: f64,
}

unsafe extern "C" {
    fn calloc(count: usize, size: usize) -> Ptr;
    fn free(ptr: Ptr);
}

/// Declares the function table of one FMI version: a struct of function
/// pointers and the list of their C names, resolved in one place.
macro_rules! api {
    (
        $name:ident {
            $($field:ident = $symbol:literal : fn($($arg:ty),*) $(-> $ret:ty)?;)*
        }
        optional {
            $($ofield:ident = $osymbol:literal : fn($($oarg:ty),*) $(-> $oret:ty)?;)*
        }
    ) => {
        struct $name {
            $($field: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
            $($ofield: Option<unsafe extern "C" fn($($oarg),*) $(-> $oret)?>,)*
        }
        impl $name {
            /// Every required function of the table, or the name of the first one the
            /// library lacks; the optional ones where the library has them.
            fn resolve(library: &libloading::Library) -> Result<Self, &'static str> {
                Ok(Self {
                    $($field: {
                        // SAFETY: the symbol is declared in the FMI header with exactly this
                        // signature; the pointer is copied out and only called while
                        // `library` is loaded (`Library` owns both and drops the table first).
                        let symbol = unsafe {
                            library.get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>($symbol.as_bytes())
                        };
                        *symbol.map_err(|_| $symbol)?
                    },)*
                    $($ofield: {
                        // SAFETY: as above.
                        let symbol = unsafe {
                            library.get::<unsafe extern "C" fn($($oarg),*) $(-> $oret)?>($osymbol.as_bytes())
                        };
                        symbol.ok().map(|s| *s)
                    },)*
                })
            }

            /// The first optional function the library lacks.
            fn missing_optional(&self) -> Option<&'static str> {
                $(if self.$ofield.is_none() {
                    return Some($osymbol);
                })*
                None
            }
        }
    };
}

api!(Fmi2Api {
    instantiate = "fmi2Instantiate": fn(*const c_char, c_int, *const c_char, *const c_char, *const Fmi2Callbacks, Fmi2Bool, Fmi2Bool) -> Ptr;
    free_instance = "fmi2FreeInstance": fn(Ptr);
    setup_experiment = "fmi2SetupExperiment": fn(Ptr, Fmi2Bool, f64, f64, Fmi2Bool, f64) -> RawStatus;
    enter_initialization_mode = "fmi2EnterInitializationMode": fn(Ptr) -> RawStatus;
    exit_initialization_mode = "fmi2ExitInitializationMode": fn(Ptr) -> RawStatus;
    new_discrete_states = "fmi2NewDiscreteStates": fn(Ptr, *mut Fmi2EventInfo) -> RawStatus;
    enter_continuous_time_mode = "fmi2EnterContinuousTimeMode": fn(Ptr) -> RawStatus;
    set_real = "fmi2SetReal": fn(Ptr, *const c_uint, usize, *const f64) -> RawStatus;
    get_real = "fmi2GetReal": fn(Ptr, *const c_uint, usize, *mut f64) -> RawStatus;
    set_time = "fmi2SetTime": fn(Ptr, f64) -> RawStatus;
    set_continuous_states = "fmi2SetContinuousStates": fn(Ptr, *const f64, usize) -> RawStatus;
    get_continuous_states = "fmi2GetContinuousStates": fn(Ptr, *mut f64, usize) -> RawStatus;
    get_derivatives = "fmi2GetDerivatives": fn(Ptr, *mut f64, usize) -> RawStatus;
}
optional {
    // step events: only a master that integrates needs them
    enter_event_mode = "fmi2EnterEventMode": fn(Ptr) -> RawStatus;
    completed_integrator_step = "fmi2CompletedIntegratorStep": fn(Ptr, Fmi2Bool, *mut Fmi2Bool, *mut Fmi2Bool) -> RawStatus;
});

api!(Fmi3Api {
    instantiate = "fmi3InstantiateModelExchange": fn(*const c_char, *const c_char, *const c_char, Fmi3Bool, Fmi3Bool, Ptr, extern "C" fn(Ptr, RawStatus, *const c_char, *const c_char)) -> Ptr;
    free_instance = "fmi3FreeInstance": fn(Ptr);
    enter_initialization_mode = "fmi3EnterInitializationMode": fn(Ptr, Fmi3Bool, f64, f64, Fmi3Bool, f64) -> RawStatus;
    exit_initialization_mode = "fmi3ExitInitializationMode": fn(Ptr) -> RawStatus;
    update_discrete_states = "fmi3UpdateDiscreteStates": fn(Ptr, *mut Fmi3Bool, *mut Fmi3Bool, *mut Fmi3Bool, *mut Fmi3Bool, *mut Fmi3Bool, *mut f64) -> RawStatus;
    enter_continuous_time_mode = "fmi3EnterContinuousTimeMode": fn(Ptr) -> RawStatus;
    set_float64 = "fmi3SetFloat64": fn(Ptr, *const u32, usize, *const f64, usize) -> RawStatus;
    get_float64 = "fmi3GetFloat64": fn(Ptr, *const u32, usize, *mut f64, usize) -> RawStatus;
    set_time = "fmi3SetTime": fn(Ptr, f64) -> RawStatus;
    set_continuous_states = "fmi3SetContinuousStates": fn(Ptr, *const f64, usize) -> RawStatus;
    get_continuous_states = "fmi3GetContinuousStates": fn(Ptr, *mut f64, usize) -> RawStatus;
    get_derivatives = "fmi3GetContinuousStateDerivatives": fn(Ptr, *mut f64, usize) -> RawStatus;
}
optional {
    enter_event_mode = "fmi3EnterEventMode": fn(Ptr) -> RawStatus;
    completed_integrator_step = "fmi3CompletedIntegratorStep": fn(Ptr, Fmi3Bool, *mut Fmi3Bool, *mut Fmi3Bool) -> RawStatus;
});

enum Api {
    Fmi2(Fmi2Api),
    Fmi3(Fmi3Api),
}

/// Why a library could not be used.
pub(super) enum LoadError {
    /// The dynamic loader refused it (its message).
    Load(String),
    /// A function the importer calls is not exported (its C name).
    MissingSymbol(&'static str),
}

/// A loaded FMU binary with every function the importer calls resolved.
pub(super) struct Library {
    api: Api,
    // dropped after `api`: the function pointers stay valid while it lives
    _library: libloading::Library,
}

impl Library {
    pub(super) fn load(path: &Path, version: Version) -> Result<Self, LoadError> {
        // SAFETY: loading runs the library's initialisers. An FMU binary is
        // code the user chose to run (as every FMI importer does); the
        // importer makes no assumption about it beyond the FMI API.
        let library = unsafe { libloading::Library::new(path) }.map_err(|e| LoadError::Load(e.to_string()))?;
        let api = match version {
            Version::Fmi2 => Api::Fmi2(Fmi2Api::resolve(&library).map_err(LoadError::MissingSymbol)?),
            Version::Fmi3 => Api::Fmi3(Fmi3Api::resolve(&library).map_err(LoadError::MissingSymbol)?),
        };
        Ok(Self { api, _library: library })
    }
}

impl Library {
    /// The first step-event function (`fmi*EnterEventMode`,
    /// `fmi*CompletedIntegratorStep`) the library does not export.
    pub(super) fn missing_step_event_function(&self) -> Option<&'static str> {
        match &self.api {
            Api::Fmi2(api) => api.missing_optional(),
            Api::Fmi3(api) => api.missing_optional(),
        }
    }
}

/// Where an instance's logged messages go; the FMU gets a pointer to it as
/// its environment.
struct Log {
    messages: Mutex<Vec<String>>,
}

fn text(ptr: *const c_char) -> String {
    if ptr.is_null() {
        return String::new();
    }
    // SAFETY: the FMU passes a NUL-terminated string (FMI 2.0 §2.1.5, FMI 3.0
    // §2.3.1), valid for the duration of the callback; it is copied here.
    unsafe { CStr::from_ptr(ptr) }.to_string_lossy().into_owned()
}

fn record(env: Ptr, status: RawStatus, category: *const c_char, message: *const c_char) {
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the `Log` this file handed the FMU at instantiation; it
    // is boxed, so it does not move, and it outlives the instance (freed after
    // `fmi*FreeInstance`).
    let log = unsafe { &*(env as *const Log) };
    let line = format!("[{}] {}: {}", status_name(status), text(category), text(message));
    if let Ok(mut messages) = log.messages.lock() {
        messages.push(line);
    }
}

/// `fmi2CallbackLogger` without its variadic tail (see the module doc).
extern "C" fn log_fmi2(
    env: Ptr,
    _instance: *const c_char,
    status: RawStatus,
    category: *const c_char,
    message: *const c_char,
) {
    record(env, status, category, message);
}

/// `fmi3LogMessageCallback` (not variadic).
extern "C" fn log_fmi3(env: Ptr, status: RawStatus, category: *const c_char, message: *const c_char) {
    record(env, status, category, message);
}

/// The standard's name of a status code.
pub(super) fn status_name(status: RawStatus) -> &'static str {
    match status {
        0 => "OK",
        1 => "Warning",
        2 => "Discard",
        3 => "Error",
        4 => "Fatal",
        5 => "Pending",
        _ => "an undefined status",
    }
}

/// A live FMU instance; freed on drop.
pub(super) struct RawInstance<'lib> {
    library: &'lib Library,
    handle: Ptr,
    log: Box<Log>,
    // FMI 2 lets the FMU keep the pointer to the callbacks until it is freed
    _callbacks: Option<Box<Fmi2Callbacks>>,
}

impl<'lib> RawInstance<'lib> {
    /// Instantiates for Model Exchange; when the FMU returns NULL, what it logged.
    pub(super) fn new(
        library: &'lib Library,
        name: &str,
        token: &str,
        resource_uri: &str,
    ) -> Result<Self, Vec<String>> {
        let cstr = |s: &str| CString::new(s.replace('\0', "")).unwrap_or_default();
        let (name, token, resources) = (cstr(name), cstr(token), cstr(resource_uri));
        let log = Box::new(Log { messages: Mutex::new(vec![]) });
        let env = &*log as *const Log as Ptr;
        let (handle, callbacks) = match &library.api {
            Api::Fmi2(api) => {
                let callbacks = Box::new(Fmi2Callbacks {
                    logger: log_fmi2,
                    allocate_memory: calloc,
                    free_memory: free,
                    step_finished: None,
                    component_environment: env,
                });
                // SAFETY: the strings are NUL-terminated and live across the call; the
                // callbacks struct is boxed and kept with the instance until it is freed,
                // as FMI 2.0 §2.1.5 requires.
                let handle = unsafe {
                    (api.instantiate)(
                        name.as_ptr(),
                        FMI2_MODEL_EXCHANGE,
                        token.as_ptr(),
                        resources.as_ptr(),
                        &*callbacks,
                        FMI2_FALSE,
                        FMI2_TRUE,
                    )
                };
                (handle, Some(callbacks))
            }
            Api::Fmi3(api) => {
                // SAFETY: as above; the logger and its environment outlive the instance.
                let handle = unsafe {
                    (api.instantiate)(name.as_ptr(), token.as_ptr(), resources.as_ptr(), false, true, env, log_fmi3)
                };
                (handle, None)
            }
        };
        if handle.is_null() {
            // nothing to free: the log and callbacks drop here
            return Err(log.messages.lock().map(|m| m.clone()).unwrap_or_default());
        }
        Ok(Self { library, handle, log, _callbacks: callbacks })
    }

    /// Everything the FMU logged so far.
    pub(super) fn messages(&self) -> Vec<String> {
        self.log.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    /// FMI 2: `fmi2SetupExperiment` then `fmi2EnterInitializationMode`; FMI 3:
    /// `fmi3EnterInitializationMode`. Returns the failing call's name with its status.
    pub(super) fn enter_initialization_mode(&mut self, start_time_s: f64) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            Api::Fmi2(api) => {
                // SAFETY: `handle` is a live instance of this library (non-null, not yet freed).
                let status =
                    unsafe { (api.setup_experiment)(self.handle, FMI2_FALSE, 0.0, start_time_s, FMI2_FALSE, 0.0) };
                ok("fmi2SetupExperiment", status)?;
                // SAFETY: as above.
                ok("fmi2EnterInitializationMode", unsafe { (api.enter_initialization_mode)(self.handle) })
            }
            // SAFETY: as above.
            Api::Fmi3(api) => ok("fmi3EnterInitializationMode", unsafe {
                (api.enter_initialization_mode)(self.handle, false, 0.0, start_time_s, false, 0.0)
            }),
        }
    }

    pub(super) fn exit_initialization_mode(&mut self) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            // SAFETY: `handle` is a live instance of this library.
            Api::Fmi2(api) => ok("fmi2ExitInitializationMode", unsafe { (api.exit_initialization_mode)(self.handle) }),
            // SAFETY: as above.
            Api::Fmi3(api) => ok("fmi3ExitInitializationMode", unsafe { (api.exit_initialization_mode)(self.handle) }),
        }
    }

    /// One event-iteration step in Event Mode.
    pub(super) fn update_discrete_states(&mut self) -> Result<DiscreteUpdate, (&'static str, RawStatus)> {
        match &self.library.api {
            Api::Fmi2(api) => {
                let mut info = Fmi2EventInfo::default();
                // SAFETY: `handle` is live; `info` is a valid, writable fmi2EventInfo.
                ok("fmi2NewDiscreteStates", unsafe { (api.new_discrete_states)(self.handle, &mut info) })?;
                Ok(DiscreteUpdate {
                    again: info.new_discrete_states_needed != FMI2_FALSE,
                    terminate: info.terminate_simulation != FMI2_FALSE,
                    states_changed: info.values_of_continuous_states_changed != FMI2_FALSE,
                })
            }
            Api::Fmi3(api) => {
                let (mut again, mut terminate, mut nominals, mut values, mut timed) =
                    (false, false, false, false, false);
                let mut next_time = 0.0;
                // SAFETY: `handle` is live; every out-pointer is a valid, writable local.
                let status = unsafe {
                    (api.update_discrete_states)(
                        self.handle,
                        &mut again,
                        &mut terminate,
                        &mut nominals,
                        &mut values,
                        &mut timed,
                        &mut next_time,
                    )
                };
                ok("fmi3UpdateDiscreteStates", status)?;
                Ok(DiscreteUpdate { again, terminate, states_changed: values })
            }
        }
    }

    pub(super) fn enter_event_mode(&mut self) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            // SAFETY: `handle` is a live instance of this library.
            Api::Fmi2(api) => ok("fmi2EnterEventMode", unsafe { (optional(api.enter_event_mode)?)(self.handle) }),
            // SAFETY: as above.
            Api::Fmi3(api) => ok("fmi3EnterEventMode", unsafe { (optional(api.enter_event_mode)?)(self.handle) }),
        }
    }

    /// After an accepted integrator step (no FMU state is ever restored to an
    /// earlier point): whether the FMU asks for Event Mode, and whether it asks to stop.
    pub(super) fn completed_integrator_step(&mut self) -> Result<(bool, bool), (&'static str, RawStatus)> {
        match &self.library.api {
            Api::Fmi2(api) => {
                let (mut event, mut terminate) = (FMI2_FALSE, FMI2_FALSE);
                // SAFETY: `handle` is live; both out-pointers are valid, writable locals.
                let step = optional(api.completed_integrator_step)?;
                // SAFETY: as above.
                let status = unsafe { step(self.handle, FMI2_TRUE, &mut event, &mut terminate) };
                ok("fmi2CompletedIntegratorStep", status)?;
                Ok((event != FMI2_FALSE, terminate != FMI2_FALSE))
            }
            Api::Fmi3(api) => {
                let (mut event, mut terminate) = (false, false);
                let step = optional(api.completed_integrator_step)?;
                // SAFETY: as above.
                let status = unsafe { step(self.handle, true, &mut event, &mut terminate) };
                ok("fmi3CompletedIntegratorStep", status)?;
                Ok((event, terminate))
            }
        }
    }

    pub(super) fn enter_continuous_time_mode(&mut self) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            // SAFETY: `handle` is a live instance of this library.
            Api::Fmi2(api) => {
                ok("fmi2EnterContinuousTimeMode", unsafe { (api.enter_continuous_time_mode)(self.handle) })
            }
            // SAFETY: as above.
            Api::Fmi3(api) => {
                ok("fmi3EnterContinuousTimeMode", unsafe { (api.enter_continuous_time_mode)(self.handle) })
            }
        }
    }

    pub(super) fn set_time(&mut self, time_s: f64) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            // SAFETY: `handle` is a live instance of this library.
            Api::Fmi2(api) => ok("fmi2SetTime", unsafe { (api.set_time)(self.handle, time_s) }),
            // SAFETY: as above.
            Api::Fmi3(api) => ok("fmi3SetTime", unsafe { (api.set_time)(self.handle, time_s) }),
        }
    }

    /// Sets real (FMI 2) / Float64 (FMI 3) scalars by value reference.
    pub(super) fn set_reals(&mut self, values: &[(u32, f64)]) -> Result<(), (&'static str, RawStatus)> {
        let (vrs, xs): (Vec<u32>, Vec<f64>) = values.iter().copied().unzip();
        match &self.library.api {
            // SAFETY: `handle` is live; both arrays hold `vrs.len()` elements.
            Api::Fmi2(api) => {
                ok("fmi2SetReal", unsafe { (api.set_real)(self.handle, vrs.as_ptr(), vrs.len(), xs.as_ptr()) })
            }
            // SAFETY: as above (scalars: nValues = nvr).
            Api::Fmi3(api) => ok("fmi3SetFloat64", unsafe {
                (api.set_float64)(self.handle, vrs.as_ptr(), vrs.len(), xs.as_ptr(), xs.len())
            }),
        }
    }

    /// Gets real (FMI 2) / Float64 (FMI 3) scalars by value reference.
    pub(super) fn get_reals(&mut self, vrs: &[u32]) -> Result<Vec<f64>, (&'static str, RawStatus)> {
        let mut xs = vec![0.0; vrs.len()];
        match &self.library.api {
            // SAFETY: `handle` is live; `vrs` and `xs` hold `vrs.len()` elements, `xs` writable.
            Api::Fmi2(api) => {
                ok("fmi2GetReal", unsafe { (api.get_real)(self.handle, vrs.as_ptr(), vrs.len(), xs.as_mut_ptr()) })?
            }
            // SAFETY: as above (scalars: nValues = nvr).
            Api::Fmi3(api) => ok("fmi3GetFloat64", unsafe {
                (api.get_float64)(self.handle, vrs.as_ptr(), vrs.len(), xs.as_mut_ptr(), xs.len())
            })?,
        }
        Ok(xs)
    }

    pub(super) fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), (&'static str, RawStatus)> {
        match &self.library.api {
            // SAFETY: `handle` is live; `x` holds `x.len()` readable elements.
            Api::Fmi2(api) => {
                ok("fmi2SetContinuousStates", unsafe { (api.set_continuous_states)(self.handle, x.as_ptr(), x.len()) })
            }
            // SAFETY: as above.
            Api::Fmi3(api) => {
                ok("fmi3SetContinuousStates", unsafe { (api.set_continuous_states)(self.handle, x.as_ptr(), x.len()) })
            }
        }
    }

    pub(super) fn get_continuous_states(&mut self, n: usize) -> Result<Vec<f64>, (&'static str, RawStatus)> {
        let mut x = vec![0.0; n];
        match &self.library.api {
            // SAFETY: `handle` is live; `x` holds `n` writable elements.
            Api::Fmi2(api) => {
                ok("fmi2GetContinuousStates", unsafe { (api.get_continuous_states)(self.handle, x.as_mut_ptr(), n) })?
            }
            // SAFETY: as above.
            Api::Fmi3(api) => {
                ok("fmi3GetContinuousStates", unsafe { (api.get_continuous_states)(self.handle, x.as_mut_ptr(), n) })?
            }
        }
        Ok(x)
    }

    /// The derivatives of the `n` continuous states, and the name of the call that gave them.
    pub(super) fn get_derivatives(&mut self, n: usize) -> Result<(Vec<f64>, &'static str), (&'static str, RawStatus)> {
        let mut dx = vec![0.0; n];
        let call = match &self.library.api {
            Api::Fmi2(api) => {
                // SAFETY: `handle` is live; `dx` holds `n` writable elements.
                ok("fmi2GetDerivatives", unsafe { (api.get_derivatives)(self.handle, dx.as_mut_ptr(), n) })?;
                "fmi2GetDerivatives"
            }
            Api::Fmi3(api) => {
                // SAFETY: as above.
                ok("fmi3GetContinuousStateDerivatives", unsafe {
                    (api.get_derivatives)(self.handle, dx.as_mut_ptr(), n)
                })?;
                "fmi3GetContinuousStateDerivatives"
            }
        };
        Ok((dx, call))
    }
}

/// An optional function the caller checked for (`Library::missing_step_event_function`);
/// absent anyway, it reads as an undefined status of no call.
fn optional<F>(f: Option<F>) -> Result<F, (&'static str, RawStatus)> {
    f.ok_or(("an unexported function", -1))
}

/// OK and Warning let the importer go on; Discard, Error, Fatal, Pending and
/// undefined codes do not (their results cannot be used).
fn ok(call: &'static str, status: RawStatus) -> Result<(), (&'static str, RawStatus)> {
    if status == 0 || status == 1 { Ok(()) } else { Err((call, status)) }
}

impl Drop for RawInstance<'_> {
    fn drop(&mut self) {
        match &self.library.api {
            // SAFETY: `handle` is a live, non-null instance of this library, freed once,
            // here; the log and callbacks it may use are dropped only after this.
            Api::Fmi2(api) => unsafe { (api.free_instance)(self.handle) },
            // SAFETY: as above.
            Api::Fmi3(api) => unsafe { (api.free_instance)(self.handle) },
        }
    }
}
