//! Thermal-deformation clearance actuator (paper eq. 9): G = 1/(τ s + 1).
//! A proportional air valve heats or cools the shroud flange; the truth and
//! the controller's internal model are the same first-order lag, as in the
//! paper. The command is clamped to the 0–100 mil stroke.

use super::hydraulic::STROKE_MAX_MIL;

/// Derivative of the position [mil/s].
pub fn derivative(position_mil: f64, command_mil: f64, tau_s: f64) -> f64 {
    (command_mil.clamp(0.0, STROKE_MAX_MIL) - position_mil) / tau_s
}
