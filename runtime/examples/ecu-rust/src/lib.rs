//! ECU integration example: a `#![no_std]` crate whose 50 Hz task owns the
//! generated controller. Copy `<prefix>.rs` from `mpcgen build` next to this
//! file (here it is included straight from `generated/`).
#![no_std]
#![forbid(unsafe_code)]

#[path = "../../../../generated/transient-hydraulic/tcc_transient_hydraulic.rs"]
pub mod tcc_transient_hydraulic;

use tcc_transient_hydraulic::{Controller, Real, Status};

/// What the I/O layer hands the task each 20 ms.
pub struct Sensors {
    pub xn2_rpm: Real,
    pub wf_kg_s: Real,
    pub t5_k: Real,
    pub clr_mil: Real,
    pub xact_mil: Real,
    pub pla_pct: Real,
}

/// The clearance task: the controller and the command it applied last.
pub struct ClearanceTask {
    controller: Controller,
    applied_mil: Option<Real>,
}

impl ClearanceTask {
    /// A task at rest (const: it can live in a `static` cell of the RTOS).
    pub const fn new() -> Self {
        ClearanceTask { controller: Controller::new(), applied_mil: None }
    }

    /// One 20 ms tick: returns the actuator command [mil] and whether the
    /// controller is healthy this sample.
    pub fn tick(&mut self, s: &Sensors) -> (Real, bool) {
        let applied = self.applied_mil.unwrap_or(s.xact_mil);
        let y = [s.xn2_rpm, s.wf_kg_s, s.t5_k, s.clr_mil, s.xact_mil, applied];
        let out = self.controller.step(&y, s.pla_pct, None);
        self.applied_mil = Some(out.command_mil);
        (out.command_mil, out.status == Status::Optimal)
    }
}

impl Default for ClearanceTask {
    fn default() -> Self {
        Self::new()
    }
}
