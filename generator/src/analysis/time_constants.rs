//! The time constant of each design-model state at each grid point, so that
//! a user can choose which states to treat as quasi-steady (residualise)
//! in the design model: a state whose mode is much faster than the sample
//! time, or than the closed loop, can be.
//!
//! At each grid point the continuous linear model dx/dt = A x + … has modes
//! λ_i (eigenvalues of A). A state is assigned the mode it participates in
//! most: the participation factor of state k in mode i is |l_ik r_ki| / Σ_j
//! |l_ij r_ji|, with r_i and l_i the right and left eigenvectors of λ_i (A r =
//! λ r, Aᵀ l = λ l; Pérez-Arriaga, Verghese and Schweppe, 1982; the usual
//! normalisation lᵀ r = 1 cancels in the ratio). The state's time constant
//! is that mode's −1/Re λ_i [s] (infinite for a mode on or right of the
//! imaginary axis), and its period 2π/|Im λ_i| [s] when the mode oscillates.
//!
//! nalgebra has no eigenvectors for general real matrices, so each one is
//! found by inverse iteration on A − μ I (and Aᵀ − μ̄ I for the left one),
//! μ the eigenvalue nudged by a relative 1e-10 so that the shifted matrix is
//! invertible.

use crate::design::tables::ControllerTables;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// The mode one state participates in most, at one grid point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StateMode {
    /// −1/Re λ [s] (`f64::INFINITY` for a mode that does not decay).
    pub tau_s: f64,
    /// 2π/|Im λ| [s] of an oscillating mode, else 0.
    pub period_s: f64,
    /// The state's participation in that mode (0..=1 of the mode's total).
    pub participation: f64,
}

/// The report: per state, per grid point.
#[derive(Clone, Debug, Serialize)]
pub struct TimeConstants {
    pub states: Vec<String>,
    pub grid_pla_pct: Vec<f64>,
    /// `modes[k][g]`: state k at grid point g.
    pub modes: Vec<Vec<StateMode>>,
}

type C = Complex<f64>;

/// An eigenvector of `m` for eigenvalue `lambda` by inverse iteration.
fn eigenvector(m: &DMatrix<C>, lambda: C) -> DVector<C> {
    let n = m.nrows();
    let mu = lambda + C::new(1e-10 * (1.0 + lambda.norm()), 1e-10 * (1.0 + lambda.norm()));
    let shifted = m - DMatrix::from_diagonal_element(n, n, mu);
    let lu = shifted.lu();
    let mut v = DVector::from_fn(n, |i, _| C::new(1.0 + 0.1 * i as f64, 0.0));
    for _ in 0..3 {
        let Some(w) = lu.solve(&v) else { break };
        let norm = w.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        v = w / C::new(norm, 0.0);
    }
    v
}

/// The modes each state participates in most, for one matrix A (n × n).
pub fn state_modes(a: &DMatrix<f64>) -> Vec<StateMode> {
    let n = a.nrows();
    let ac = a.map(|x| C::new(x, 0.0));
    let at = ac.transpose();
    let lambdas = a.clone().complex_eigenvalues();
    // participation[k][i] of state k in mode i
    let mut participation = vec![vec![0.0; n]; n];
    for (i, &lambda) in lambdas.iter().enumerate() {
        let (r, l) = (eigenvector(&ac, lambda), eigenvector(&at, lambda));
        let p: Vec<f64> = (0..n).map(|k| l[k].norm() * r[k].norm()).collect();
        let total: f64 = p.iter().sum();
        for k in 0..n {
            participation[k][i] = if total > 0.0 { p[k] / total } else { 0.0 };
        }
    }
    (0..n)
        .map(|k| {
            let (i, &share) =
                participation[k].iter().enumerate().max_by(|x, y| x.1.total_cmp(y.1)).unwrap_or((0, &0.0));
            let lambda = lambdas[i];
            StateMode {
                tau_s: if lambda.re < 0.0 { -1.0 / lambda.re } else { f64::INFINITY },
                period_s: if lambda.im.abs() > 1e-12 * (1.0 + lambda.re.abs()) {
                    2.0 * std::f64::consts::PI / lambda.im.abs()
                } else {
                    0.0
                },
                participation: share,
            }
        })
        .collect()
}

/// The time constants of a design's states over its grid (the linear
/// models of the plant, before the R-LPV or Jacobian augmentation).
pub fn of_tables(t: &ControllerTables) -> TimeConstants {
    let per_point: Vec<Vec<StateMode>> = t.points.iter().map(|g| state_modes(&g.linear.a)).collect();
    TimeConstants {
        states: t.state_names.clone(),
        grid_pla_pct: t.grid_pla_pct.clone(),
        modes: (0..t.state_names.len()).map(|k| per_point.iter().map(|p| p[k]).collect()).collect(),
    }
}

impl TimeConstants {
    /// CSV: one row per state, its time constant [s] at each grid point.
    pub fn csv(&self) -> String {
        let mut out = String::from("state");
        for pla in &self.grid_pla_pct {
            out += &format!(",tau_s_at_pla_{pla}_pct");
        }
        out += ",fastest_tau_s,slowest_tau_s\n";
        for (name, modes) in self.states.iter().zip(&self.modes) {
            out += name;
            for m in modes {
                out += &format!(",{}", m.tau_s);
            }
            let taus = modes.iter().map(|m| m.tau_s);
            let fastest = taus.clone().fold(f64::INFINITY, f64::min);
            let slowest = taus.fold(0.0, f64::max);
            out += &format!(",{fastest},{slowest}\n");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_triangular_model_gives_each_state_its_own_diagonal_time_constant() {
        // eigenvalues -1, -10, -0.2 on the diagonal; weak coupling above it
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 0.05, 0.01, 0.0, -10.0, 0.02, 0.0, 0.0, -0.2]);
        let m = state_modes(&a);
        for (k, tau) in [1.0, 0.1, 5.0].into_iter().enumerate() {
            assert!((m[k].tau_s - tau).abs() <= 1e-9 * tau, "state {k}: {:?} vs {tau}", m[k]);
            assert!(m[k].participation > 0.9, "state {k}: {:?}", m[k]);
            assert_eq!(m[k].period_s, 0.0);
        }
    }

    #[test]
    fn an_oscillating_pair_reports_its_decay_and_period_and_a_pure_integrator_never_decays() {
        // x'' + 2 ζ ω x' + ω² x = 0 with ω = 2, ζ = 0.1: λ = −0.2 ± 1.98i; and an integrator
        let (w, z) = (2.0, 0.1);
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -w * w, -2.0 * z * w, 0.0, 0.0, 0.0, 0.0]);
        let m = state_modes(&a);
        let wd = w * (1.0f64 - z * z).sqrt();
        for mode in &m[..2] {
            assert!((mode.tau_s - 1.0 / (z * w)).abs() < 1e-9, "{mode:?}");
            assert!((mode.period_s - 2.0 * std::f64::consts::PI / wd).abs() < 1e-9, "{mode:?}");
        }
        assert!(m[2].tau_s.is_infinite());
    }
}
