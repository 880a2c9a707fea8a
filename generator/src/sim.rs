//! Closed loop at the controller's sample rate: truth engine + controller.
//!
//! At each sample k (t_k = k·Ts) the controller sees the outputs measured at
//! t_k (UACT is the command still applied from the previous sample), returns
//! a new command, and the engine integrates over [t_k, t_k+1) with that
//! command held while PLA and flight loads vary continuously.

use crate::engine::{EngineInputs, EngineOutputs, TruthEngine, TruthState};
use crate::scenarios::Scenario;
use crate::trim::{self, TrimError};
use serde::Serialize;

/// Something that commands the clearance actuator once per sample.
pub trait Controller {
    /// New actuator command UACT [mil] from the measured outputs and PLA [%].
    fn command_mil(&mut self, t_s: f64, measured: &EngineOutputs, pla_pct: f64) -> f64;
}

/// Holds the actuator at a fixed command (the `none` controller).
#[derive(Clone, Copy, Debug)]
pub struct OpenLoop {
    /// The held command [mil].
    pub uact_mil: f64,
}

impl Controller for OpenLoop {
    fn command_mil(&mut self, _t_s: f64, _measured: &EngineOutputs, _pla_pct: f64) -> f64 {
        self.uact_mil
    }
}

/// One recorded sample.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sample {
    /// Time [s].
    pub t_s: f64,
    /// PLA [%].
    pub pla_pct: f64,
    /// Flight-load closure [mil].
    pub flight_load_mil: f64,
    /// Engine outputs at t_s, with the command applied from t_s.
    pub outputs: EngineOutputs,
}

/// A simulated run.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Scenario name.
    pub scenario: String,
    /// Samples at the controller rate.
    pub samples: Vec<Sample>,
}

/// Timing of a simulation.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    /// Controller sample time [s].
    pub sample_time_s: f64,
    /// Truth RK4 steps per sample.
    pub substeps: usize,
}

/// The truth state in equilibrium at the scenario's initial PLA with the
/// actuator holding `uact_mil`.
pub fn initial_state(engine: &TruthEngine, scenario: &Scenario, uact_mil: f64) -> Result<TruthState, TrimError> {
    let core = trim::trim_core(scenario.pla_pct.at(0.0), &engine.degradation)?;
    Ok(engine.assemble_equilibrium(&core.state, uact_mil))
}

/// Run a scenario from `x0` with a controller.
pub fn run(
    engine: &TruthEngine,
    scenario: &Scenario,
    timing: Timing,
    mut x: TruthState,
    controller: &mut dyn Controller,
) -> Trajectory {
    let ts = timing.sample_time_s;
    let n = (scenario.duration_s / ts).round() as usize;
    let mut samples = Vec::with_capacity(n + 1);
    // at equilibrium the first actuator state is the held command (the
    // hydraulic command filter, or the thermal position)
    let mut applied_mil = x[crate::engine::ACTUATOR];
    for k in 0..=n {
        let t = k as f64 * ts;
        let inputs_at = |t: f64, uact_mil: f64| EngineInputs {
            pla_pct: scenario.pla_pct.at(t),
            uact_mil,
            flight_load_mil: scenario.flight_load_mil.at(t),
        };
        let measured = engine.outputs(&x, &inputs_at(t, applied_mil));
        let pla = scenario.pla_pct.at(t);
        applied_mil = controller.command_mil(t, &measured, pla);
        let now = inputs_at(t, applied_mil);
        samples.push(Sample {
            t_s: t,
            pla_pct: pla,
            flight_load_mil: now.flight_load_mil,
            outputs: engine.outputs(&x, &now),
        });
        if k < n {
            let u = applied_mil;
            engine.advance(&mut x, t, ts, timing.substeps, |t| inputs_at(t, u));
        }
    }
    Trajectory { scenario: scenario.name.clone(), samples }
}

/// Headline numbers of a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    pub scenario: String,
    pub duration_s: f64,
    pub min_clearance_mil: f64,
    pub t_min_clearance_s: f64,
    pub clearance_limit_mil: f64,
    /// max(limit − CLR, 0) over the run [mil].
    pub max_violation_mil: f64,
    /// Time spent below the limit [s].
    pub time_below_limit_s: f64,
    pub min_unactuated_clearance_mil: f64,
    pub t_min_unactuated_clearance_s: f64,
    pub max_t5_k: f64,
    pub max_xn2_rpm: f64,
}

impl Trajectory {
    /// Summary against a clearance limit [mil].
    pub fn summary(&self, clearance_limit_mil: f64, sample_time_s: f64) -> Summary {
        let s = &self.samples;
        let argmin = |f: &dyn Fn(&Sample) -> f64| {
            s.iter().fold((f64::INFINITY, 0.0), |(m, t), x| if f(x) < m { (f(x), x.t_s) } else { (m, t) })
        };
        let (min_clr, t_min) = argmin(&|x| x.outputs.clr_mil);
        let (min_un, t_un) = argmin(&|x| x.outputs.clr_unactuated_mil);
        let below = s.iter().filter(|x| x.outputs.clr_mil < clearance_limit_mil).count();
        Summary {
            scenario: self.scenario.clone(),
            duration_s: s.last().map_or(0.0, |x| x.t_s),
            min_clearance_mil: min_clr,
            t_min_clearance_s: t_min,
            clearance_limit_mil,
            max_violation_mil: (clearance_limit_mil - min_clr).max(0.0),
            time_below_limit_s: below as f64 * sample_time_s,
            min_unactuated_clearance_mil: min_un,
            t_min_unactuated_clearance_s: t_un,
            max_t5_k: s.iter().map(|x| x.outputs.t5_k).fold(f64::NEG_INFINITY, f64::max),
            max_xn2_rpm: s.iter().map(|x| x.outputs.xn2_rpm).fold(f64::NEG_INFINITY, f64::max),
        }
    }
}
