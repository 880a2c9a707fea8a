//! Runtime validation of emitted controllers.
//!
//! Every controller the project can run in closed loop — the generated Rust,
//! the generated C behind FFI, the reference controller, or the open-loop
//! hold — is driven through one trait, so tests and simulations treat them
//! alike. The generated modules are compiled into this crate as they appear
//! in `generated/`.

use mpcgen::engine::EngineOutputs;

/// A controller that runs once per sample on an engine control unit.
pub trait OnlineController {
    /// One sample: measured outputs and PLA [%] in, actuator command UACT [mil] out.
    fn step(&mut self, measured: &EngineOutputs, pla_pct: f64) -> f64;
}

/// Any closed-loop controller of the simulator is an online controller.
impl<C: mpcgen::sim::Controller> OnlineController for C {
    fn step(&mut self, measured: &EngineOutputs, pla_pct: f64) -> f64 {
        self.command_mil(0.0, measured, pla_pct)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_loop_holds_its_command_through_the_trait() {
        let mut c = mpcgen::sim::OpenLoop { uact_mil: 42.0 };
        let y = EngineOutputs::default();
        assert_eq!(OnlineController::step(&mut c, &y, 50.0), 42.0);
    }
}
