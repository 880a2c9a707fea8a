//! Reduced servohydraulic actuator model used inside the controller (paper
//! eq. 8): G = 1283/((s+223.2)(s+4.035)(s+1.424)), realised as a cascade of
//! three first-order lags (slowest first), the last carrying the residual
//! DC gain 1283/(223.2·4.035·1.424) = 1.0004.

/// Number of states.
pub const N_STATES: usize = 3;
/// Poles [rad/s], in cascade order.
pub const POLES_RAD_S: [f64; N_STATES] = [1.424, 4.035, 223.2];
/// Numerator gain of eq. 8 [rad³/s³].
pub const NUMERATOR: f64 = 1283.0;

fn dc_gain() -> f64 {
    NUMERATOR / POLES_RAD_S.iter().product::<f64>()
}

/// State derivatives for a command [mil] (not clamped: this is the linear model).
pub fn derivatives(s: &[f64; N_STATES], command_mil: f64) -> [f64; N_STATES] {
    let [a, b, c] = POLES_RAD_S;
    [a * (command_mil - s[0]), b * (s[0] - s[1]), c * (dc_gain() * s[1] - s[2])]
}

/// Equilibrium for a constant command [mil].
pub fn equilibrium(command_mil: f64) -> [f64; N_STATES] {
    [command_mil, command_mil, dc_gain() * command_mil]
}
