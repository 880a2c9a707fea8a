//! Runtime validation of emitted controllers.
//!
//! Every controller in `generated/` is compiled into this crate: the Rust
//! modules as modules, the C through `cc` (see `build.rs`). The generated
//! Rust, the generated C behind FFI and the reference controller all
//! implement [`OnlineController`], so tests and the closed loop treat them
//! alike.

use mpcgen::sim::{ControlRecord, Controller};

/// What one controller step reports, whatever the implementation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Actuator command UACT [mil].
    pub command_mil: f64,
    /// 0 optimal, 1 QP iteration limit, 2 QP failed, 3 bad input, 4 safe mode (the emitted code's statuses).
    pub status: u8,
    /// QP iterations.
    pub iterations: u32,
    /// Constraint slack [mil].
    pub slack_mil: f64,
    /// Input-fault bits (`mpcgen::design::fault_policy`).
    pub faults: u32,
    /// The controller's clearance estimate ŷ_CLR,k|k [mil].
    pub clr_estimate_mil: f64,
}

impl StepReport {
    /// The six doubles a C shim writes: command, status, iterations, slack, faults, clearance estimate.
    pub fn from_shim(out: &[f64; 6]) -> StepReport {
        StepReport {
            command_mil: out[0],
            status: out[1] as u8,
            iterations: out[2] as u32,
            slack_mil: out[3],
            faults: out[4] as u32,
            clr_estimate_mil: out[5],
        }
    }

    /// Every field's bits, for bitwise comparisons.
    pub fn bits(&self) -> (u64, u8, u32, u64, u32, u64) {
        (
            self.command_mil.to_bits(),
            self.status,
            self.iterations,
            self.slack_mil.to_bits(),
            self.faults,
            self.clr_estimate_mil.to_bits(),
        )
    }
}

/// A controller that runs once per sample on an engine control unit.
pub trait OnlineController {
    /// One sample: measured outputs `[XN2 rpm, WF kg/s, T5 K, CLR mil, XACT mil, UACT mil]`,
    /// PLA [%], optional set point [mil].
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport;

    /// Lower the QP iteration cap at run time (the generated Rust controller; others ignore it).
    fn set_max_iterations(&mut self, _cap: u32) {}
}

/// C entry points of one generated controller (through the build script's shim).
#[derive(Clone, Copy)]
pub struct CEntry {
    pub create: unsafe extern "C" fn() -> *mut core::ffi::c_void,
    pub destroy: unsafe extern "C" fn(*mut core::ffi::c_void),
    pub state_bytes: unsafe extern "C" fn() -> core::ffi::c_ulong,
    pub step: unsafe extern "C" fn(*mut core::ffi::c_void, *const f64, f64, *const f64, *mut f64),
}

/// The C shim of controller `prefix`: f64 entry points `<prefix>_shim_*` that
/// [`CEntry`] calls (the source `build.rs` compiles for every controller).
pub fn shim_source(prefix: &str) -> String {
    include_str!("../shim.c.in").replace("PREFIX", prefix).replace("UPPER", &prefix.to_uppercase())
}

/// A generated C controller, owned safely.
pub struct CController {
    entry: CEntry,
    state: *mut core::ffi::c_void,
}

impl CController {
    /// Create the C controller with `prefix`, if it was generated.
    pub fn new(prefix: &str) -> Option<CController> {
        // SAFETY: the entry points are this crate's own, linked in for good.
        unsafe { CController::from_entry(generated::c_entry(prefix)?) }
    }

    /// A controller behind shim entry points from elsewhere (a loaded library).
    ///
    /// # Safety
    /// `entry` must be a [`shim_source`] shim's functions, valid as long as the controller lives.
    pub unsafe fn from_entry(entry: CEntry) -> Option<CController> {
        // SAFETY: the shim allocates and initialises a state of the right size, or returns null.
        let state = unsafe { (entry.create)() };
        (!state.is_null()).then_some(CController { entry, state })
    }

    /// sizeof the caller-owned state struct [bytes].
    pub fn state_bytes(&self) -> usize {
        // SAFETY: a pure function of the compiled type.
        unsafe { (self.entry.state_bytes)() as usize }
    }
}

impl Drop for CController {
    fn drop(&mut self) {
        // SAFETY: `state` came from `create` and is freed once.
        unsafe { (self.entry.destroy)(self.state) }
    }
}

impl OnlineController for CController {
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport {
        let mut out = [0.0f64; 6];
        let sp = setpoint_mil.unwrap_or(0.0);
        let sp_ptr = if setpoint_mil.is_some() { &sp as *const f64 } else { core::ptr::null() };
        // SAFETY: `state` is live and exclusively borrowed; `y` holds 6 values and `out` 6, as the shim expects.
        unsafe { (self.entry.step)(self.state, y.as_ptr(), pla_pct, sp_ptr, out.as_mut_ptr()) };
        StepReport::from_shim(&out)
    }
}

/// Wrap a generated Rust module's controller.
#[macro_export]
macro_rules! rust_wrapper {
    ($m:ident) => {{
        struct Wrapped(Box<$crate::generated::$m::Controller>);
        impl $crate::OnlineController for Wrapped {
            fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> $crate::StepReport {
                use $crate::generated::$m as g;
                let yr: [g::Real; 6] = y.map(|v| v as g::Real);
                let o = self.0.step(&yr, pla_pct as g::Real, setpoint_mil.map(|s| s as g::Real));
                let status = match o.status {
                    g::Status::Optimal => 0,
                    g::Status::IterationLimit => 1,
                    g::Status::QpFailed => 2,
                    g::Status::BadInput => 3,
                    g::Status::SafeMode => 4,
                };
                $crate::StepReport {
                    command_mil: o.command_mil as f64,
                    status,
                    iterations: o.qp_iterations,
                    slack_mil: o.slack_mil as f64,
                    faults: o.faults,
                    clr_estimate_mil: o.clr_estimate_mil as f64,
                }
            }

            fn set_max_iterations(&mut self, cap: u32) {
                self.0.set_max_iterations(cap);
            }
        }
        Box::new(Wrapped(Box::new($crate::generated::$m::Controller::new()))) as Box<dyn $crate::OnlineController>
    }};
}

/// The generated controllers, compiled from `generated/`.
#[allow(clippy::all, missing_docs)]
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/generated_modules.rs"));
}

/// The reference controller (Clarabel) as an online controller.
pub struct Reference(pub mpcgen::reference::controller::ReferenceController);

impl OnlineController for Reference {
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport {
        if let Some(sp) = setpoint_mil {
            self.0.set_setpoint(sp);
        }
        let command_mil = self.0.step(y, pla_pct);
        let status = status_code(self.0.last_status);
        let (iterations, slack_mil) = match &self.0.last {
            None => (0, 0.0),
            Some(d) => (d.iterations, self.0.tables().layout.slack_scale * d.solution[self.0.tables().m]),
        };
        let clr_estimate_mil = self.0.last.as_ref().map_or(0.0, |d| d.estimate[mpcgen::engine::modelled::CLR]);
        StepReport { command_mil, status, iterations, slack_mil, faults: self.0.last_faults, clr_estimate_mil }
    }
}

/// A reference status as the emitted code's status number.
pub fn status_code(s: mpcgen::reference::controller::StepStatus) -> u8 {
    use mpcgen::reference::controller::StepStatus;
    match s {
        StepStatus::Optimal | StepStatus::ReducedAccuracy => 0,
        StepStatus::SolverFailed => 2,
        StepStatus::BadMeasurement => 3,
        StepStatus::SafeMode => 4,
    }
}

/// Any online controller closes the simulator's loop.
pub struct InLoop<'a> {
    pub controller: &'a mut dyn OnlineController,
    pub last: Option<StepReport>,
}

impl Controller for InLoop<'_> {
    fn command_mil(&mut self, _t_s: f64, m: &[f64], pla_pct: f64) -> f64 {
        let mut y = [0.0; 6];
        y.copy_from_slice(m);
        let r = self.controller.step(&y, pla_pct, None);
        self.last = Some(r);
        r.command_mil
    }

    fn record(&self) -> Option<ControlRecord> {
        self.last.map(|r| ControlRecord {
            clr_estimate_mil: r.clr_estimate_mil,
            qp_status: ["Optimal", "IterationLimit", "QpFailed", "BadInput", "SafeMode"]
                .get(r.status as usize)
                .unwrap_or(&"Unknown")
                .to_string(),
            qp_iterations: r.iterations,
            slack_mil: r.slack_mil,
            predicted_clr_mil: vec![],
        })
    }
}
