//! An imported Model Exchange FMU as a [`DesignModel`]: the roles name which
//! FMU variables are the actuator command, the lever and the outputs, and the
//! design trims (`trim::equilibrium_newton`) and linearises it like the
//! built-in engine. Not yet reachable from a config (`plant.kind = "fmu"` is
//! the next step).
//!
//! `DesignModel` evaluates without a `Result`: an FMU call that fails makes
//! that evaluation's values NaN (so a trim stops as not converged) and keeps
//! the first error for [`FmuDesignModel::take_error`] to report.

use crate::plant::fmu::{Causality, Fmu, FmuError, Instance};
use crate::plant::trim::{self, TrimError};
use crate::plant::{DesignModel, Equilibrium};
use std::cell::RefCell;

/// Which FMU variables play which part.
pub struct Roles<'a> {
    /// The actuator command u [mil] (an input).
    pub command: &'a str,
    /// The lever v = PLA [%] (an input, or a parameter of a model without one).
    pub lever: &'a str,
    /// The outputs y, in the order the design uses.
    pub outputs: &'a [&'a str],
}

/// A running FMU instance seen as a design model.
pub struct FmuDesignModel<'fmu> {
    instance: RefCell<Instance<'fmu>>,
    state_names: Vec<String>,
    start: Vec<f64>,
    command_vr: u32,
    lever_vr: u32,
    output_vrs: Vec<u32>,
    error: RefCell<Option<FmuError>>,
}

impl<'fmu> FmuDesignModel<'fmu> {
    /// Instantiate and initialise `fmu`, and resolve the roles (each must exist with a fitting causality).
    pub fn new(fmu: &'fmu Fmu, roles: &Roles) -> Result<Self, FmuError> {
        let command_vr = fmu.variable_by_name(roles.command, Causality::Input)?.value_reference;
        let lever_vr = fmu
            .variable_by_name(roles.lever, Causality::Input)
            .or_else(|_| fmu.variable_by_name(roles.lever, Causality::Parameter))?
            .value_reference;
        let output_vrs = roles
            .outputs
            .iter()
            .map(|name| fmu.variable_by_name(name, Causality::Output).map(|v| v.value_reference))
            .collect::<Result<Vec<_>, _>>()?;
        let state_names = fmu.states().map(|v| v.name.clone()).collect();
        let mut instance = fmu.instantiate("mpcgen-design")?;
        instance.initialize(0.0)?;
        let start = instance.get_continuous_states()?;
        Ok(FmuDesignModel {
            instance: RefCell::new(instance),
            state_names,
            start,
            command_vr,
            lever_vr,
            output_vrs,
            error: RefCell::new(None),
        })
    }

    /// The first FMU error an evaluation met, if any (and clear it).
    pub fn take_error(&self) -> Option<FmuError> {
        self.error.borrow_mut().take()
    }

    /// Evaluate at (x, u, v) with `read`, or NaN values of length `len` when the FMU fails.
    fn at(
        &self,
        x: &[f64],
        u: f64,
        v: f64,
        len: usize,
        read: impl FnOnce(&mut Instance<'fmu>) -> Result<Vec<f64>, FmuError>,
    ) -> Vec<f64> {
        let mut instance = self.instance.borrow_mut();
        let result = instance
            .set_reals(&[(self.command_vr, u), (self.lever_vr, v)])
            .and_then(|()| instance.set_continuous_states(x))
            .and_then(|()| read(&mut instance));
        result.unwrap_or_else(|e| {
            self.error.borrow_mut().get_or_insert(e);
            vec![f64::NAN; len]
        })
    }
}

impl DesignModel for FmuDesignModel<'_> {
    fn state_names(&self) -> Vec<String> {
        self.state_names.clone()
    }

    /// The FMU's start values set the scale (at least 1 in the state's unit).
    fn state_scales(&self) -> Vec<f64> {
        self.start.iter().map(|s| s.abs().max(1.0)).collect()
    }

    fn derivatives(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        self.at(x, uact_mil, pla_pct, x.len(), |i| i.derivatives())
    }

    fn outputs(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        self.at(x, uact_mil, pla_pct, self.output_vrs.len(), |i| i.get_reals(&self.output_vrs))
    }

    /// Newton on every state from the FMU's own start values.
    fn equilibrium(&self, pla_pct: f64, uact_mil: f64) -> Result<Equilibrium, TrimError> {
        trim::equilibrium_newton(self, pla_pct, uact_mil, &self.start)
    }
}
