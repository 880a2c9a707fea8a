//! The plant a config describes: what the design linearises and the
//! simulation integrates. Today that is the built-in truth engine, built
//! here from the config's `[engine]` and `[actuator]` sections, so that no
//! layer above has to know how a config maps onto an engine.

pub mod fmu;

use crate::config::{ActuatorChoice, Condition, Config};
use crate::engine::core::Degradation;
use crate::engine::{ActuatorKind, TruthEngine};

/// The actuator of the config's engine.
pub fn actuator_kind(config: &Config) -> ActuatorKind {
    match config.actuator.kind {
        ActuatorChoice::Hydraulic => ActuatorKind::Hydraulic,
        ActuatorChoice::Thermal => ActuatorKind::Thermal { tau_s: config.actuator.tau_s.unwrap_or(1.6) },
    }
}

/// The engine's deterioration (percent in the config, a fraction in the physics).
pub fn degradation(config: &Config) -> Degradation {
    match config.engine.condition {
        Condition::Nominal => Degradation::NOMINAL,
        Condition::Degraded => Degradation {
            efficiency_loss: config.engine.efficiency_loss_pct() / 100.0,
            fuel_flow_sensitivity: config.engine.fuel_flow_sensitivity(),
        },
    }
}

/// The truth engine described by a config.
pub fn truth_engine(config: &Config) -> TruthEngine {
    TruthEngine { actuator: actuator_kind(config), degradation: degradation(config) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_degraded_config_gives_the_engine_its_losses_as_fractions() {
        let c = Config::parse("[engine]\ncondition = \"degraded\"\n", Path::new("c.toml")).unwrap();
        assert_eq!(degradation(&c), Degradation { efficiency_loss: 0.02, fuel_flow_sensitivity: 0.95 });
        let c = Config::parse("[engine]\ncondition = \"degraded\"\nefficiency_loss_pct = 1.0\n", Path::new("c.toml"));
        assert_eq!(degradation(&c.unwrap()).efficiency_loss, 0.01);
        assert_eq!(degradation(&Config::default()), Degradation::NOMINAL);
    }
}
