//! The mpcgen built-in truth engine as an FMI 2.0 and FMI 3.0 Model Exchange
//! FMU binary. One library serves both versions (their C symbols differ by
//! prefix, `fmi2*` / `fmi3*`); `mpcgen export-fmu` zips it with a generated
//! `modelDescription.xml` and the config, which the library reads at
//! instantiation from `<resources>/config.toml`. A `<resources>/actuator.txt`
//! (`export-fmu --actuator position`) makes it the engine without its
//! actuator: no actuator states, the position an input.
//!
//! The model (`model.rs`) is safe Rust over `mpcgen::engine::TruthEngine`.
//! The C boundary (this file, `fmi2.rs`, `fmi3.rs`) is the only `unsafe`:
//! every entry point checks its pointers, catches any panic
//! (`catch_unwind`, so none crosses into C), and turns every error into an
//! FMI status with a message through the importer's logger.
//!
//! The constraints `TruthEngine::advance` applies after each RK4 step
//! (integrator limits, actuator hard stops) are FMI *step events*:
//! `fmi*CompletedIntegratorStep` asks for Event Mode when projecting the
//! state would change it, and the discrete-state update in Event Mode
//! projects it and reports that the continuous states changed.
//!
//! Safety contract of every exported function: the one the FMI standard
//! states for it (pointers valid for the sizes passed, an instance pointer
//! returned by this library's instantiate and not yet freed).
#![allow(clippy::missing_safety_doc)]

mod fmi2;
mod fmi3;
mod model;

use model::Model;
use mpcgen::config::Config;
use mpcgen::engine::variables::{self, ActuatorExport};
use mpcgen::plant::fmu::{FmiVersion, platform_binary};
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

type Ptr = *mut c_void;
type Status = c_int;

// fmi2Status and fmi3Status agree on these
const OK: Status = 0;
const ERROR: Status = 3;
const FATAL: Status = 4;

/// `fmi2CallbackLogger`: variadic, the message is a printf format.
type Fmi2Logger = unsafe extern "C" fn(Ptr, *const c_char, Status, *const c_char, *const c_char, ...);
/// `fmi3LogMessageCallback`.
type Fmi3Logger = unsafe extern "C" fn(Ptr, Status, *const c_char, *const c_char);

#[derive(Clone, Copy)]
enum Logger {
    None,
    Fmi2 { callback: Fmi2Logger, env: Ptr },
    Fmi3 { callback: Fmi3Logger, env: Ptr },
}

impl Logger {
    fn log(&self, instance_name: &str, status: Status, category: &str, message: &str) {
        let text = |s: &str| CString::new(s.replace('\0', " ")).unwrap_or_default();
        let (name, category) = (text(instance_name), text(category));
        match *self {
            Logger::None => {}
            Logger::Fmi2 { callback, env } => {
                // the message is a format: a literal '%' is written "%%"
                let message = text(&message.replace('%', "%%"));
                // SAFETY: the importer gave this callback for this purpose; every string is
                // NUL-terminated and outlives the call; the format has no conversions.
                unsafe { callback(env, name.as_ptr(), status, category.as_ptr(), message.as_ptr()) };
            }
            Logger::Fmi3 { callback, env } => {
                let message = text(message);
                // SAFETY: as above (FMI 3 messages are plain text).
                unsafe { callback(env, status, category.as_ptr(), message.as_ptr()) };
            }
        }
    }
}

/// What an instance pointer points to.
struct Instance {
    model: Model,
    name: String,
    logger: Logger,
    logging_on: bool,
    /// `fmi2SetupExperiment`'s start time (FMI 3 passes it to enter-initialisation).
    start_time_s: f64,
    /// A panic was caught in a call on this instance: only freeing it is allowed.
    broken: bool,
}

impl Instance {
    fn error(&self, call: &str, message: &str) {
        self.logger.log(&self.name, ERROR, "logStatusError", &format!("{call}: {message}"));
    }
}

/// A C string argument, or an error naming it.
fn string_arg(ptr: *const c_char, what: &str) -> Result<String, String> {
    if ptr.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: non-null, and the standard makes it a NUL-terminated string valid during the call.
    Ok(unsafe { CStr::from_ptr(ptr) }.to_string_lossy().into_owned())
}

/// `n` values at `ptr` (any pointer when `n` is 0), or an error naming the argument.
///
/// # Safety
/// When `n > 0` and `ptr` is non-null, `ptr` points to `n` readable values that
/// outlive the returned slice.
unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{what} is NULL but {n} values were passed"));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// `n` writable values at `ptr`, as [`slice`].
///
/// # Safety
/// When `n > 0` and `ptr` is non-null, `ptr` points to `n` writable values,
/// not aliased elsewhere while the returned slice lives.
unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(format!("{what} is NULL but room for {n} values was promised"));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// Writes one out-value, or an error naming it.
///
/// # Safety
/// A non-null `ptr` points to a writable `T`.
unsafe fn put<T>(ptr: *mut T, value: T, what: &str) -> Result<(), String> {
    if ptr.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// Runs `body` on the instance behind `handle`: a NULL handle is an error, a
/// panic is caught (status Fatal, the instance unusable), an `Err` is logged
/// with the call's name and returned as Error.
fn with_instance(handle: Ptr, call: &str, body: impl FnOnce(&mut Instance) -> Result<Status, String>) -> Status {
    if handle.is_null() {
        return ERROR;
    }
    let instance = handle as *mut Instance;
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a non-null handle is an instance this library created (Box::into_raw in
        // `instantiate`) and the importer has not freed; FMI calls on one instance do not overlap.
        let instance = unsafe { &mut *instance };
        if instance.broken {
            instance.error(call, "the instance failed fatally before; only fmi*FreeInstance is allowed");
            return FATAL;
        }
        match body(instance) {
            Ok(status) => status,
            Err(message) => {
                instance.error(call, &message);
                ERROR
            }
        }
    }));
    result.unwrap_or_else(|_| {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: as above; the panicking borrow ended when the closure unwound.
            let instance = unsafe { &mut *instance };
            instance.broken = true;
            instance.logger.log(&instance.name, FATAL, "logStatusFatal", &format!("{call}: internal error (panic)"));
        }));
        FATAL
    })
}

/// Frees an instance (`fmi*FreeInstance`); NULL is ignored.
fn free_instance(handle: Ptr) {
    if handle.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a non-null handle came from Box::into_raw in `instantiate` and is freed once
        // (the importer must not use it afterwards).
        drop(unsafe { Box::from_raw(handle as *mut Instance) });
    }));
}

/// The unpacked FMU's `resources` directory from FMI 2's `fmuResourceLocation`
/// (a `file:` URI, percent-encoded).
fn resources_from_uri(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://")
        .map(|r| if r.starts_with('/') { r } else { r.strip_prefix("localhost").unwrap_or(r) })
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation \"{uri}\" is not a file: URI"))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            let byte = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
            let Some(byte) = byte else {
                return Err(format!(
                    "fmuResourceLocation \"{uri}\": '%' at byte {i} is not followed by two hex digits"
                ));
            };
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let path = String::from_utf8(out).map_err(|_| format!("fmuResourceLocation \"{uri}\" decodes to invalid UTF-8"))?;
    Ok(PathBuf::from(path))
}

/// Whether the FMU unpacked around `resources` carries the actuator: the
/// marker `resources/actuator.txt` says it does not.
fn actuator_export(resources: &Path) -> Result<ActuatorExport, String> {
    let path = resources.join(variables::ACTUATOR_RESOURCE);
    match std::fs::read(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(ActuatorExport::Model),
        Err(e) => Err(format!("cannot read {}: {e}", path.display())),
        Ok(text) if text == variables::ACTUATOR_RESOURCE_POSITION.as_bytes() => Ok(ActuatorExport::Position),
        Ok(_) => Err(format!("{} is not one export-fmu writes", path.display())),
    }
}

/// The config of the FMU unpacked around `resources` and whether it carries
/// the actuator, after checking that `token` is the one `export-fmu` derived
/// from this config, this library and that.
fn load(version: FmiVersion, resources: &Path, token: &str) -> Result<(Config, ActuatorExport), String> {
    let export = actuator_export(resources)?;
    let config_path = resources.join("config.toml");
    let text = std::fs::read(&config_path).map_err(|e| format!("cannot read {}: {e}", config_path.display()))?;
    let (folder, ext) =
        platform_binary(version).ok_or_else(|| format!("{version} defines no binaries folder for this platform"))?;
    let binary =
        resources.join("..").join("binaries").join(folder).join(format!("{}.{ext}", variables::MODEL_IDENTIFIER));
    let library = std::fs::read(&binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
    let expected = variables::token(&text, &library, export);
    if token != expected {
        let hash = |bytes: &[u8]| format!("{:016x}", variables::fnv1a64(&[bytes]));
        let which = if token.contains("-position-") != (export == ActuatorExport::Position) {
            "resources/actuator.txt (present without actuator, absent with it) is not the one it was exported with"
        } else if !token.contains(&hash(&text)) {
            "resources/config.toml is not the config it was exported with"
        } else if !token.contains(&hash(&library)) {
            "the binary is not the library it was exported with"
        } else {
            "the token is not one export-fmu writes"
        };
        return Err(format!(
            "instantiation token \"{token}\" does not match this FMU (expected \"{expected}\"): {which}"
        ));
    }
    let text = String::from_utf8(text).map_err(|_| format!("{} is not UTF-8", config_path.display()))?;
    let config = Config::parse(&text, &config_path)
        .map_err(|errors| errors.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))?;
    Ok((config, export))
}

/// Creates an instance (both versions): checks the arguments and the token,
/// reads the config; on failure logs why and returns NULL.
fn instantiate(
    version: FmiVersion,
    name: *const c_char,
    token: *const c_char,
    resources: *const c_char,
    logger: Logger,
    logging_on: bool,
) -> Ptr {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let name = string_arg(name, "instanceName").unwrap_or_else(|_| "mpcgen_engine".to_string());
        let attempt = || -> Result<Model, String> {
            let token = string_arg(token, "the instantiation token")?;
            let location = string_arg(resources, "the resource location")?;
            let resources = match version {
                FmiVersion::Fmi2 => resources_from_uri(&location)?,
                FmiVersion::Fmi3 => PathBuf::from(location),
            };
            let (config, export) = load(version, &resources, &token)?;
            Ok(Model::new(&config, export))
        };
        match attempt() {
            Ok(model) => {
                let instance = Instance { model, name, logger, logging_on, start_time_s: 0.0, broken: false };
                Box::into_raw(Box::new(instance)) as Ptr
            }
            Err(message) => {
                let call = match version {
                    FmiVersion::Fmi2 => "fmi2Instantiate",
                    FmiVersion::Fmi3 => "fmi3InstantiateModelExchange",
                };
                logger.log(&name, ERROR, "logStatusError", &format!("{call}: {message}"));
                std::ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// Entry points for value types the model has none of: no value reference is
/// valid (an empty request is fine).
macro_rules! no_variables_of_type {
    ($($name:ident($($arg:ident: $ty:ty),*) => $type:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: Ptr, vrs: *const u32, nvr: usize, $($arg: $ty),*) -> Status {
            $(let _ = $arg;)*
            crate::with_instance(instance, stringify!($name), |_| {
                // SAFETY: the FMI contract: `vrs` holds `nvr` value references.
                let vrs = unsafe { crate::slice(vrs, nvr, "valueReferences") }?;
                match vrs.first() {
                    None => Ok(crate::OK),
                    Some(vr) => Err(format!("the model has no {} variables; value reference {vr} is not one", $type)),
                }
            })
        }
    )*};
}

/// Entry points of capabilities the model description declares absent.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*) => $why:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: Ptr, $($arg: $ty),*) -> Status {
            $(let _ = $arg;)*
            crate::with_instance(instance, stringify!($name), |_| Err(format!("not supported: {}", $why)))
        }
    )*};
}

pub(crate) use {no_variables_of_type, unsupported};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris_decode_to_paths() {
        assert_eq!(resources_from_uri("file:///tmp/a%20b/resources").unwrap(), PathBuf::from("/tmp/a b/resources"));
        assert_eq!(resources_from_uri("file://localhost/x/r").unwrap(), PathBuf::from("/x/r"));
        assert_eq!(resources_from_uri("file:/x/r").unwrap(), PathBuf::from("/x/r"));
        assert!(resources_from_uri("http://x/r").is_err());
        assert!(resources_from_uri("file:///x%2").unwrap_err().contains("two hex digits"));
    }
}
