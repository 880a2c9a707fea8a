//! Closed-loop runs of a config: the truth engine with the reference MPC
//! (or open loop), started in equilibrium with the clearance at its set point.

use crate::config::{Config, ModelKind};
use crate::design::tables::{ControllerTables, TablesError};
use crate::plant::truth::{Inputs, TruthError, TruthPlant};
use crate::plant::{Plant, PlantError};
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
/// commanded so that the clearance sits at the set point: (state, command [mil]).
pub fn initial_state_at_setpoint(
    config: &Config,
    truth: &mut dyn TruthPlant,
    scenario: &Scenario,
) -> Result<(Vec<f64>, f64), TruthError> {
    let k = &config.constraints;
    let inputs =
        Inputs { pla_pct: scenario.pla_pct.at(0.0), uact_mil: 0.0, flight_load_mil: scenario.flight_load_mil.at(0.0) };
    let uact = truth.command_for_clearance(&inputs, k.clearance_setpoint_mil, (k.stroke_min_mil, k.stroke_max_mil))?;
    Ok((truth.equilibrium(inputs.pla_pct, uact)?, uact))
}

/// Why a closed-loop run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Plant(Box<PlantError>),
    #[error(transparent)]
    Truth(Box<TruthError>),
    #[error(transparent)]
    Tables(#[from] TablesError),
}

impl From<PlantError> for RunError {
    fn from(e: PlantError) -> Self {
        RunError::Plant(Box::new(e))
    }
}

impl From<TruthError> for RunError {
    fn from(e: TruthError) -> Self {
        RunError::Truth(Box::new(e))
    }
}

/// Run a scenario from equilibrium at the set point with any controller.
pub fn run_with_controller(
    config: &Config,
    scenario: &Scenario,
    faults: Faults,
    controller: &mut dyn sim::Controller,
) -> Result<Trajectory, RunError> {
    run_on(config, &Plant::load(config)?, scenario, faults, controller)
}

/// Run a scenario on a loaded plant from equilibrium at the set point.
pub fn run_on(
    config: &Config,
    plant: &Plant,
    scenario: &Scenario,
    faults: Faults,
    controller: &mut dyn sim::Controller,
) -> Result<Trajectory, RunError> {
    let mut truth = plant.truth()?;
    let (x0, uact) = initial_state_at_setpoint(config, truth.as_mut(), scenario)?;
    let t = timing(config);
    Ok(sim::run_with_faults(truth.as_mut(), &plant.outputs, scenario, t, x0, uact, controller, faults)?)
}

/// Run a scenario open loop from the equilibrium holding `uact_mil`.
pub fn open_loop(
    config: &Config,
    plant: &Plant,
    scenario: &Scenario,
    uact_mil: f64,
    faults: Faults,
) -> Result<Trajectory, RunError> {
    let mut truth = plant.truth()?;
    let x0 = truth.equilibrium(scenario.pla_pct.at(0.0), uact_mil)?;
    let mut hold = sim::OpenLoop { uact_mil };
    Ok(sim::run_with_faults(truth.as_mut(), &plant.outputs, scenario, timing(config), x0, uact_mil, &mut hold, faults)?)
}

/// The simulator's timing of a config.
pub fn timing(config: &Config) -> Timing {
    Timing { sample_time_s: config.timing.sample_time_s, substeps: config.timing.engine_substeps }
}

/// Run a scenario with tables already built for the model kind (saves
/// rebuilding them across a sweep); without tables the actuator holds the
/// command of the starting equilibrium.
pub fn run_with_tables(
    config: &Config,
    tables: Option<&ControllerTables>,
    constrained: bool,
    scenario: &Scenario,
    faults: Faults,
) -> Result<Trajectory, RunError> {
    let plant = Plant::load(config)?;
    match tables {
        None => {
            let mut truth = plant.truth()?;
            let (x0, uact) = initial_state_at_setpoint(config, truth.as_mut(), scenario)?;
            let mut open_loop = sim::OpenLoop { uact_mil: uact };
            let t = timing(config);
            Ok(sim::run_with_faults(truth.as_mut(), &plant.outputs, scenario, t, x0, uact, &mut open_loop, faults)?)
        }
        Some(t) => run_on(config, &plant, scenario, faults, &mut ReferenceController::new(t.clone(), constrained)),
    }
}

/// Run a scenario with a controller kind.
pub fn run(
    config: &Config,
    controller: ControllerKind,
    scenario: &Scenario,
    faults: Faults,
) -> Result<Trajectory, RunError> {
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
    fn command_mil(&mut self, _t_s: f64, measured: &[f64], pla_pct: f64) -> f64 {
        self.step(measured, pla_pct)
    }

    fn record(&self) -> Option<ControlRecord> {
        self.last.as_ref().map(|d| ControlRecord {
            clr_estimate_mil: d.estimate[self.tables().clearance],
            qp_status: format!("{:?}", d.status),
            qp_iterations: d.iterations,
            slack_mil: self.tables().layout.slack_scale * d.solution[self.tables().m],
            predicted_clr_mil: d.predicted_clr_mil.clone(),
        })
    }
}
