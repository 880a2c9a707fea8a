//! An imported Model Exchange FMU as a plant: the roles name which FMU
//! variables are the actuator command, the lever, the flight load and the
//! measured outputs. [`FmuDesignModel`] is what the design trims
//! (`trim::equilibrium_newton`) and linearises; [`FmuTruth`] is what the
//! simulations integrate (RK4 at the configured substeps, every state).
//!
//! The lever variable is driven with `lever_min + PLA·(lever_max − lever_min)/100`:
//! PLA is a percentage of the lever's travel everywhere above this module.
//! With a wrapped actuator (`plant.actuator = "config"`) the command input
//! takes the actuator position and the actuator's states follow the FMU's.
//!
//! `DesignModel` evaluates without a `Result`: an FMU call that fails makes
//! that evaluation's values NaN (so a trim stops as not converged) and keeps
//! the first error for [`FmuDesignModel::take_error`] to report.

use crate::engine::{self, ActuatorKind, hydraulic, reduced_hydraulic};
use crate::plant::fmu::{Causality, Fmu, FmuError, Instance};
use crate::plant::trim::{self, TrimError};
use crate::plant::truth::{Column, Inputs, Reading, TruthError, TruthPlant};
use crate::plant::{DesignModel, Equilibrium};
use std::cell::RefCell;

/// Which FMU variables play which part.
pub struct Roles<'a> {
    /// The actuator command u [mil] (an input), or its position with a wrapped actuator.
    pub command: &'a str,
    /// The lever (an input, or a parameter of a model without one).
    pub lever: &'a str,
    /// The lever variable's values at 0 % and 100 % of the travel.
    pub lever_range: (f64, f64),
    /// The flight-load clearance closure [mil] (an input), if the FMU has one.
    pub flight_load: Option<&'a str>,
    /// The measured outputs, in the order the design uses.
    pub outputs: &'a [String],
    /// Append the applied command [mil] as a last measured output (the FMU has no read-back of it).
    pub append_command: bool,
    /// Parameters set before initialisation.
    pub parameters: &'a [(String, f64)],
    /// The config's actuator model wrapped around the command input, if any.
    pub actuator: Option<ActuatorKind>,
}

/// An initialised instance with its roles resolved.
struct Session<'fmu> {
    instance: Instance<'fmu>,
    n_fmu: usize,
    command_vr: u32,
    lever_vr: u32,
    lever_range: (f64, f64),
    load_vr: Option<u32>,
    output_vrs: Vec<u32>,
    recorded_vrs: Vec<u32>,
    append_command: bool,
}

impl<'fmu> Session<'fmu> {
    fn new(fmu: &'fmu Fmu, roles: &Roles, name: &str) -> Result<(Self, Vec<f64>), FmuError> {
        let command_vr = fmu.variable_by_name(roles.command, Causality::Input)?.value_reference;
        let lever_vr = fmu
            .variable_by_name(roles.lever, Causality::Input)
            .or_else(|_| fmu.variable_by_name(roles.lever, Causality::Parameter))?
            .value_reference;
        let load_vr = match roles.flight_load {
            Some(n) => Some(fmu.variable_by_name(n, Causality::Input)?.value_reference),
            None => None,
        };
        let output_vrs = roles
            .outputs
            .iter()
            .map(|name| fmu.variable_by_name(name, Causality::Output).map(|v| v.value_reference))
            .collect::<Result<Vec<_>, _>>()?;
        let recorded_vrs =
            fmu.description().variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.value_reference);
        let recorded_vrs = recorded_vrs.collect();
        let parameters = roles
            .parameters
            .iter()
            .map(|(n, v)| fmu.variable_by_name(n, Causality::Parameter).map(|p| (p.value_reference, *v)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut instance = fmu.instantiate(name)?;
        instance.enter_initialization_mode(0.0)?;
        instance.set_reals(&parameters)?;
        instance.exit_initialization_mode()?;
        instance.enter_continuous_time_mode()?;
        let start = instance.get_continuous_states()?;
        let n_fmu = start.len();
        let lever_range = roles.lever_range;
        let append_command = roles.append_command;
        let session = Session {
            instance,
            n_fmu,
            command_vr,
            lever_vr,
            lever_range,
            load_vr,
            output_vrs,
            recorded_vrs,
            append_command,
        };
        Ok((session, start))
    }

    /// Set time, inputs and the FMU's states.
    fn set(&mut self, t_s: f64, x: &[f64], command: f64, pla_pct: f64, load_mil: f64) -> Result<(), FmuError> {
        let (lo, hi) = self.lever_range;
        let lever = lo + pla_pct * ((hi - lo) / 100.0);
        let inputs = [(self.command_vr, command), (self.lever_vr, lever), (self.load_vr.unwrap_or(0), load_mil)];
        self.instance.set_time(t_s)?;
        self.instance.set_reals(&inputs[..2 + usize::from(self.load_vr.is_some())])?;
        self.instance.set_continuous_states(&x[..self.n_fmu])
    }

    /// The measured outputs (the applied command appended when the FMU has no read-back).
    fn measured(&mut self, applied_mil: f64) -> Result<Vec<f64>, FmuError> {
        let mut y = self.instance.get_reals(&self.output_vrs)?;
        if self.append_command {
            y.push(applied_mil);
        }
        Ok(y)
    }
}

/// The wrapped actuator's position [mil] from its states (the last of the design model's).
fn position(a: Option<ActuatorKind>, truth: bool, xa: &[f64], command: f64) -> f64 {
    match a {
        None => command,
        Some(ActuatorKind::Hydraulic) if truth => xa[2],
        Some(_) => xa[xa.len() - 1],
    }
}

/// The wrapped actuator's derivatives.
fn actuator_derivatives(a: Option<ActuatorKind>, truth: bool, xa: &[f64], command: f64) -> Vec<f64> {
    match a {
        None => vec![],
        Some(ActuatorKind::Hydraulic) if truth => {
            let mut s = [0.0; hydraulic::N_STATES];
            s.copy_from_slice(xa);
            hydraulic::derivatives(&s, command).to_vec()
        }
        Some(ActuatorKind::Hydraulic) => {
            let mut s = [0.0; reduced_hydraulic::N_STATES];
            s.copy_from_slice(xa);
            reduced_hydraulic::derivatives(&s, command).to_vec()
        }
        Some(ActuatorKind::Thermal { tau_s }) if truth => vec![engine::thermal::derivative(xa[0], command, tau_s)],
        Some(ActuatorKind::Thermal { tau_s }) => vec![(command - xa[0]) / tau_s],
    }
}

/// The wrapped actuator's equilibrium holding `command`.
fn actuator_equilibrium(a: Option<ActuatorKind>, truth: bool, command: f64) -> Vec<f64> {
    match a {
        None => vec![],
        Some(ActuatorKind::Hydraulic) if truth => hydraulic::equilibrium(command).to_vec(),
        Some(ActuatorKind::Hydraulic) => reduced_hydraulic::equilibrium(command).to_vec(),
        Some(ActuatorKind::Thermal { .. }) if truth => vec![command.clamp(0.0, hydraulic::STROKE_MAX_MIL)],
        Some(ActuatorKind::Thermal { .. }) => vec![command],
    }
}

fn actuator_names(a: Option<ActuatorKind>, truth: bool) -> Vec<String> {
    match a {
        None => vec![],
        Some(ActuatorKind::Hydraulic) if truth => hydraulic::STATE_NAMES.iter().map(|s| s.to_string()).collect(),
        Some(ActuatorKind::Hydraulic) => ["act_lag1_mil", "act_lag2_mil", "xact_mil"].map(String::from).to_vec(),
        Some(ActuatorKind::Thermal { .. }) => vec!["xact_mil".into()],
    }
}

/// An FMU plant with its (optional) wrapped actuator: one instance, either
/// the design's view (reduced actuator model, no flight load) or the truth's.
struct FmuPlant<'fmu> {
    session: Session<'fmu>,
    state_names: Vec<String>,
    start: Vec<f64>,
    /// The FMU states' declared nominal values.
    nominals: Vec<Option<f64>>,
    actuator: Option<ActuatorKind>,
    truth: bool,
}

impl<'fmu> FmuPlant<'fmu> {
    fn new(fmu: &'fmu Fmu, roles: &Roles, truth: bool) -> Result<Self, FmuError> {
        let name = if truth { "mpcgen-truth" } else { "mpcgen-design" };
        let (session, mut start) = Session::new(fmu, roles, name)?;
        let mut state_names: Vec<String> = fmu.states().map(|v| v.name.clone()).collect();
        state_names.extend(actuator_names(roles.actuator, truth));
        start.extend(actuator_equilibrium(roles.actuator, truth, 0.0));
        let nominals = fmu.states().map(|v| v.nominal).collect();
        Ok(FmuPlant { session, state_names, start, nominals, actuator: roles.actuator, truth })
    }

    /// The FMU's command input at the state: the position of a wrapped actuator, else the command.
    fn fmu_command(&self, x: &[f64], command: f64) -> f64 {
        position(self.actuator, self.truth, &x[self.session.n_fmu..], command)
    }

    fn derivatives(&mut self, t_s: f64, x: &[f64], inputs: &Inputs) -> Result<Vec<f64>, FmuError> {
        let u = self.fmu_command(x, inputs.uact_mil);
        self.session.set(t_s, x, u, inputs.pla_pct, inputs.flight_load_mil)?;
        let mut dx = self.session.instance.derivatives()?;
        dx.extend(actuator_derivatives(self.actuator, self.truth, &x[self.session.n_fmu..], inputs.uact_mil));
        Ok(dx)
    }

    /// The outputs at a state; `echo_mil` is the appended command read-back, if the FMU has none.
    fn read(&mut self, t_s: f64, x: &[f64], inputs: &Inputs, echo_mil: f64) -> Result<Reading, FmuError> {
        let u = self.fmu_command(x, inputs.uact_mil);
        self.session.set(t_s, x, u, inputs.pla_pct, inputs.flight_load_mil)?;
        let measured = self.session.measured(echo_mil)?;
        let s = &mut self.session;
        let mut recorded = s.instance.get_reals(&s.recorded_vrs)?;
        recorded.push(echo_mil);
        recorded.push(inputs.flight_load_mil);
        Ok(Reading { recorded, measured })
    }
}

/// A running FMU instance seen as a design model (no flight load).
pub struct FmuDesignModel<'fmu> {
    plant: RefCell<FmuPlant<'fmu>>,
    error: RefCell<Option<FmuError>>,
}

impl<'fmu> FmuDesignModel<'fmu> {
    /// Instantiate and initialise `fmu`, and resolve the roles (each must exist with a fitting causality).
    pub fn new(fmu: &'fmu Fmu, roles: &Roles) -> Result<Self, FmuError> {
        Ok(FmuDesignModel { plant: RefCell::new(FmuPlant::new(fmu, roles, false)?), error: RefCell::new(None) })
    }

    /// The first FMU error an evaluation met, if any (and clear it).
    pub fn take_error(&self) -> Option<FmuError> {
        self.error.borrow_mut().take()
    }

    /// The value of an evaluation, or NaN values of length `len` (the error kept).
    fn or_nan(&self, result: Result<Vec<f64>, FmuError>, len: usize) -> Vec<f64> {
        result.unwrap_or_else(|e| {
            self.error.borrow_mut().get_or_insert(e);
            vec![f64::NAN; len]
        })
    }
}

impl DesignModel for FmuDesignModel<'_> {
    fn state_names(&self) -> Vec<String> {
        self.plant.borrow().state_names.clone()
    }

    /// A state's declared `nominal` is its scale; without one its start value
    /// (at least 1 in the state's unit); 100 mil for a wrapped actuator's states.
    fn state_scales(&self) -> Vec<f64> {
        let p = self.plant.borrow();
        let n = p.session.n_fmu;
        let of = |(i, s): (usize, &f64)| if i < n { p.nominals[i].unwrap_or(s.abs().max(1.0)) } else { 100.0 };
        p.start.iter().enumerate().map(of).collect()
    }

    fn derivatives(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        let inputs = Inputs { pla_pct, uact_mil, flight_load_mil: 0.0 };
        let r = self.plant.borrow_mut().derivatives(0.0, x, &inputs);
        self.or_nan(r, x.len())
    }

    fn outputs(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        let inputs = Inputs { pla_pct, uact_mil, flight_load_mil: 0.0 };
        let mut plant = self.plant.borrow_mut();
        let len = plant.session.output_vrs.len() + usize::from(plant.session.append_command);
        // the design's read-back is the command itself (no stroke clamp inside the linear model)
        let r = plant.read(0.0, x, &inputs, uact_mil).map(|r| r.measured);
        drop(plant);
        self.or_nan(r, len)
    }

    /// Newton on every state from the FMU's own start values (a wrapped
    /// actuator's states at their equilibrium for the command).
    fn equilibrium(&self, pla_pct: f64, uact_mil: f64) -> Result<Equilibrium, TrimError> {
        let start = {
            let p = self.plant.borrow();
            let mut s = p.start[..p.session.n_fmu].to_vec();
            s.extend(actuator_equilibrium(p.actuator, false, uact_mil));
            s
        };
        trim::equilibrium_newton(self, pla_pct, uact_mil, &start)
    }

    fn failure(&self) -> Option<String> {
        self.take_error().map(|e| e.to_string())
    }
}

/// A running FMU instance as the simulations' truth: every state, the flight
/// load, the truth actuator model when one is wrapped.
pub struct FmuTruth<'fmu> {
    plant: FmuPlant<'fmu>,
    /// The design-model view, for the trims the runs start from.
    trim: FmuDesignModel<'fmu>,
    columns: Vec<Column>,
    /// The measured output that is the clearance.
    clearance: usize,
}

impl<'fmu> FmuTruth<'fmu> {
    /// Instantiate `fmu` for a simulation (and once more for its trims);
    /// `clearance` is the index of the clearance among the measured outputs.
    pub fn new(fmu: &'fmu Fmu, roles: &Roles, clearance: usize) -> Result<Self, FmuError> {
        let plant = FmuPlant::new(fmu, roles, true)?;
        let mut columns: Vec<Column> = fmu
            .description()
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| Column { name: v.name.clone(), unit: v.unit.clone().unwrap_or_default(), decimals: 6 })
            .collect();
        columns.push(Column { name: "command_mil".into(), unit: "mil".into(), decimals: 5 });
        columns.push(Column { name: "flight_load_mil".into(), unit: "mil".into(), decimals: 5 });
        // the FMU alone, its command input at the wrapped actuator's resting position
        let trim = FmuDesignModel::new(fmu, &Roles { actuator: None, ..*roles })?;
        Ok(FmuTruth { plant, trim, columns, clearance })
    }

    fn rk4(&mut self, x: &mut [f64], t: f64, h: f64, inputs_at: &dyn Fn(f64) -> Inputs) -> Result<(), TruthError> {
        let axpy = |a: f64, d: &[f64]| -> Vec<f64> { x.iter().zip(d).map(|(x, d)| x + a * d).collect() };
        let k1 = self.plant.derivatives(t, x, &inputs_at(t))?;
        let k2 = self.plant.derivatives(t + 0.5 * h, &axpy(0.5 * h, &k1), &inputs_at(t + 0.5 * h))?;
        let k3 = self.plant.derivatives(t + 0.5 * h, &axpy(0.5 * h, &k2), &inputs_at(t + 0.5 * h))?;
        let k4 = self.plant.derivatives(t + h, &axpy(h, &k3), &inputs_at(t + h))?;
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let what = format!("state {}", self.plant.state_names[i]);
            return Err(TruthError::NotFinite { call: "RK4 step", t_s: t + h, what, state: x.to_vec() });
        }
        let n = self.plant.session.n_fmu;
        let instance = &mut self.plant.session.instance;
        if instance.has_step_events() {
            // the step is accepted: the FMU may ask for a step event (state constraints, say)
            instance.set_time(t + h)?;
            instance.set_continuous_states(&x[..n])?;
            if instance.completed_integrator_step()? && instance.event_update()? {
                x[..n].copy_from_slice(&instance.get_continuous_states()?);
            }
        }
        if matches!(self.plant.actuator, Some(ActuatorKind::Hydraulic)) {
            let mut s = [0.0; hydraulic::N_STATES];
            s.copy_from_slice(&x[n..]);
            hydraulic::project(&mut s);
            x[n..].copy_from_slice(&s);
        }
        Ok(())
    }
}

impl TruthPlant for FmuTruth<'_> {
    fn columns(&self) -> Vec<Column> {
        self.columns.clone()
    }

    /// The truth actuator at its equilibrium for the command, and the FMU's
    /// states trimmed with its command input at that actuator's position.
    fn equilibrium(&mut self, pla_pct: f64, uact_mil: f64) -> Result<Vec<f64>, TruthError> {
        let actuator = actuator_equilibrium(self.plant.actuator, true, uact_mil);
        let resting = position(self.plant.actuator, true, &actuator, uact_mil);
        let eq = self.trim.equilibrium(pla_pct, resting);
        if let Some(e) = self.trim.take_error() {
            return Err(e.into());
        }
        let mut x = eq?.state;
        x.extend(actuator);
        Ok(x)
    }

    /// The clearance at equilibrium is solved for the command by the secant
    /// method over the stroke (clamped to it when out of reach).
    fn command_for_clearance(
        &mut self,
        inputs: &Inputs,
        clr_mil: f64,
        (lo, hi): (f64, f64),
    ) -> Result<f64, TruthError> {
        let clearance = self.clearance;
        let mut at = |u: f64| -> Result<f64, TruthError> {
            let x = self.equilibrium(inputs.pla_pct, u)?;
            Ok(self.read(&x, &Inputs { uact_mil: u, ..*inputs })?.measured[clearance] - clr_mil)
        };
        let (mut a, mut b) = (lo, hi);
        let (mut fa, mut fb) = (at(a)?, at(b)?);
        if fa.signum() == fb.signum() {
            return Ok(if fa.abs() < fb.abs() { a } else { b });
        }
        for _ in 0..60 {
            let c = b - fb * (b - a) / (fb - fa);
            let c = if c.is_finite() && c > a.min(b) && c < a.max(b) { c } else { 0.5 * (a + b) };
            let fc = at(c)?;
            if fc.abs() <= 1e-12 * clr_mil.abs().max(1.0) {
                return Ok(c);
            }
            if fc.signum() == fa.signum() {
                (a, fa) = (c, fc);
            } else {
                (b, fb) = (c, fc);
            }
        }
        Ok(if fa.abs() < fb.abs() { a } else { b })
    }

    fn read(&mut self, x: &[f64], inputs: &Inputs) -> Result<Reading, TruthError> {
        // the command as applied: clamped to the stroke, as the built-in engine's UACT
        let applied = inputs.uact_mil.clamp(0.0, hydraulic::STROKE_MAX_MIL);
        Ok(self.plant.read(0.0, x, inputs, applied)?)
    }

    fn advance(
        &mut self,
        x: &mut [f64],
        t0_s: f64,
        dt_s: f64,
        substeps: usize,
        inputs_at: &dyn Fn(f64) -> Inputs,
    ) -> Result<(), TruthError> {
        let h = dt_s / substeps as f64;
        for k in 0..substeps {
            self.rk4(x, t0_s + k as f64 * h, h, inputs_at)?;
        }
        Ok(())
    }
}
