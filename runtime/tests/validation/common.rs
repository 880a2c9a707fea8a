//! Shared helpers of the runtime tests.
#![allow(dead_code)]

use mpcgen::config::Config;
use mpcgen::design::tables::ControllerTables;
use mpcgen::sim::closed_loop;
use mpcgen::sim::scenarios::Scenario;
use mpcgen::sim::{self, Trajectory};
use runtime::{CController, InLoop, OnlineController, Reference, StepReport};
use std::path::{Path, PathBuf};

/// Path of a shipped config by its generated folder name.
pub fn config_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(format!("{name}.toml"))
}

pub fn config(name: &str) -> Config {
    Config::load(&config_path(name)).expect("shipped config loads")
}

/// Which implementation closes the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Impl {
    Reference,
    Rust,
    C,
}

/// A controller of an implementation for a generated folder.
pub fn controller(name: &str, prefix: &str, which: Impl) -> Box<dyn OnlineController> {
    match which {
        Impl::Reference => {
            let cfg = config(name);
            let t = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
            Box::new(Reference(mpcgen::reference::controller::ReferenceController::new(t, true)))
        }
        Impl::Rust => runtime::generated::rust_controller(prefix).expect("generated Rust"),
        Impl::C => Box::new(CController::new(prefix).expect("generated C")),
    }
}

/// Closed loop of a scenario from equilibrium at the set point.
pub fn run(name: &str, prefix: &str, which: Impl, scenario: &Scenario) -> Trajectory {
    let cfg = config(name);
    let mut c = controller(name, prefix, which);
    let mut l = InLoop { controller: c.as_mut(), last: None };
    closed_loop::run_with_controller(&cfg, scenario, sim::Faults::NONE, &mut l).unwrap()
}

/// Closes the loop and keeps every step's report.
pub struct Recorder<'a> {
    pub controller: &'a mut dyn OnlineController,
    pub reports: Vec<StepReport>,
}

impl sim::Controller for Recorder<'_> {
    fn command_mil(&mut self, _t_s: f64, m: &[f64], pla_pct: f64) -> f64 {
        let mut y = [0.0; 6];
        y.copy_from_slice(m);
        let r = self.controller.step(&y, pla_pct, None);
        self.reports.push(r);
        r.command_mil
    }
}

/// Closed loop of a scenario from equilibrium at the set point, with sensor
/// faults, the controller prepared by `setup`; the trajectory and every report.
pub fn run_faulted(
    name: &str,
    prefix: &str,
    which: Impl,
    scenario: &Scenario,
    faults: sim::Faults,
    setup: impl FnOnce(&mut dyn OnlineController),
) -> (Trajectory, Vec<StepReport>) {
    let mut c = controller(name, prefix, which);
    setup(c.as_mut());
    run_controller(name, c.as_mut(), scenario, faults)
}

/// Closed loop of a scenario from equilibrium at the set point with any
/// controller of config `name`: the trajectory and every report.
pub fn run_controller(
    name: &str,
    controller: &mut dyn OnlineController,
    scenario: &Scenario,
    faults: sim::Faults,
) -> (Trajectory, Vec<StepReport>) {
    let cfg = config(name);
    let mut l = Recorder { controller, reports: vec![] };
    let t = closed_loop::run_with_controller(&cfg, scenario, faults, &mut l).unwrap();
    (t, l.reports)
}
