//! Closed-loop runs of a config: the truth engine with the reference MPC
//! (or open loop), started in equilibrium with the clearance at its set point.

use crate::config::{Config, ModelKind};
use crate::design::tables::{ControllerTables, TablesError};
use crate::engine::EngineOutputs;
use crate::engine::{EngineInputs, TruthState};
use crate::reference::controller::ReferenceController;
use crate::sim::scenarios::Scenario;
use crate::sim::{self, ControlRecord, Controller, Faults, Timing, Trajectory};

/// Which controller closes the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// The actuator holds its initial command.
    None,
    /// Reference MPC on a model kind; `constrained = false` is the LQG-like variant.
    Mpc { model: ModelKind, constrained: bool },
}

/// Truth equilibrium at the scenario's initial PLA with the actuator
/// extended so that the clearance sits at the set point.
pub fn initial_state_at_setpoint(
    config: &Config,
    scenario: &Scenario,
) -> Result<TruthState, crate::plant::trim::TrimError> {
    let engine = crate::plant::truth_engine(config);
    let x = sim::initial_state(&engine, scenario, 0.0)?;
    let y = engine.outputs(
        &x,
        &EngineInputs {
            pla_pct: scenario.pla_pct.at(0.0),
            uact_mil: 0.0,
            flight_load_mil: scenario.flight_load_mil.at(0.0),
        },
    );
    let uact = (y.clr_unactuated_mil - config.constraints.clearance_setpoint_mil)
        .clamp(config.constraints.stroke_min_mil, config.constraints.stroke_max_mil);
    sim::initial_state(&engine, scenario, uact)
}

/// Run a scenario from equilibrium at the set point with any controller.
pub fn run_with_controller(
    config: &Config,
    scenario: &Scenario,
    faults: Faults,
    controller: &mut dyn sim::Controller,
) -> Result<Trajectory, crate::plant::trim::TrimError> {
    let engine = crate::plant::truth_engine(config);
    let timing = timing(config);
    let x0 = initial_state_at_setpoint(config, scenario)?;
    Ok(sim::run_with_faults(&engine, scenario, timing, x0, controller, faults))
}

/// The simulator's timing of a config.
pub fn timing(config: &Config) -> Timing {
    Timing { sample_time_s: config.timing.sample_time_s, substeps: config.timing.engine_substeps }
}

/// Run a scenario with tables already built for the model kind (saves
/// rebuilding them across a sweep).
pub fn run_with_tables(
    config: &Config,
    tables: Option<&ControllerTables>,
    constrained: bool,
    scenario: &Scenario,
    faults: Faults,
) -> Result<Trajectory, TablesError> {
    Ok(match tables {
        None => {
            // the actuator holds the command of the starting equilibrium (one trim)
            let x0 = initial_state_at_setpoint(config, scenario)?;
            let timing = timing(config);
            let mut open_loop = sim::OpenLoop { uact_mil: x0[crate::engine::ACTUATOR] };
            sim::run_with_faults(&crate::plant::truth_engine(config), scenario, timing, x0, &mut open_loop, faults)
        }
        Some(t) => {
            run_with_controller(config, scenario, faults, &mut ReferenceController::new(t.clone(), constrained))?
        }
    })
}

/// Run a scenario with a controller kind.
pub fn run(
    config: &Config,
    controller: ControllerKind,
    scenario: &Scenario,
    faults: Faults,
) -> Result<Trajectory, TablesError> {
    match controller {
        ControllerKind::None => run_with_tables(config, None, true, scenario, faults),
        ControllerKind::Mpc { model, constrained } => {
            let t = ControllerTables::build(config, model)?;
            run_with_tables(config, Some(&t), constrained, scenario, faults)
        }
    }
}

/// The reference controller closes the loop like any other.
impl Controller for ReferenceController {
    fn command_mil(&mut self, _t_s: f64, measured: &EngineOutputs, pla_pct: f64) -> f64 {
        self.step(measured, pla_pct)
    }

    fn record(&self) -> Option<ControlRecord> {
        self.last.as_ref().map(|d| ControlRecord {
            clr_estimate_mil: d.estimate[crate::engine::modelled::CLR],
            qp_status: format!("{:?}", d.status),
            qp_iterations: d.iterations,
            slack_mil: self.tables().layout.slack_scale * d.solution[self.tables().m],
            predicted_clr_mil: d.predicted_clr_mil.clone(),
        })
    }
}
