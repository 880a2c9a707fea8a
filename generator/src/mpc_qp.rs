//! The MPC quadratic programme of one sample (DESIGN §3.5, paper eq. 5–7),
//! assembled from a condensed prediction:
//!
//!   variables  x = [ΔU (m moves); ε̃ = ε / σ (scaled slack)]
//!   minimise   ½ xᵀ H x + fᵀ x,   H = [[H_u, 0], [0, 1]],  f = [f_u; σ ρ_l]
//!   (the slack ε [mil] costs ρ_q ε² + ρ_l ε; σ = 1/√(2 ρ_q) scales it so that its
//!   Hessian entry is 1 instead of ~1e4, which keeps the QP well conditioned in f32)
//!   subject to G x ≤ w, rows in this order:
//!     CLR_i + ε ≥ CLR_min            i = 1..p   (omitted when unconstrained)
//!     UACT_i + ε ≥ stroke_min        i = 1..p
//!     UACT_i − ε ≤ stroke_max        i = 1..p
//!     −r ≤ rate_j ≤ r                j = 0..m−1 (optional, hard)
//!     ε ≥ 0
//!
//! The single slack softens every limit, so the QP is feasible for every
//! state. H_u and f_u are the condensed QP maps; predicted outputs come as
//! Y = Y_free + Θ ΔU with rows [CLR_1, UACT_1, CLR_2, …].

use crate::config::ModelKind;
use crate::tables::{ControllerTables, FrozenTable};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One QP, ready for any solver.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QpData {
    /// Hessian (nv × nv), symmetric positive definite.
    #[serde(serialize_with = "crate::tables::ser_matrix")]
    pub hessian: DMatrix<f64>,
    /// Linear term (nv).
    #[serde(serialize_with = "crate::tables::ser_vector")]
    pub gradient: DVector<f64>,
    /// Inequality rows G (nc × nv).
    #[serde(serialize_with = "crate::tables::ser_matrix")]
    pub g: DMatrix<f64>,
    /// Right-hand sides w (nc).
    #[serde(serialize_with = "crate::tables::ser_vector")]
    pub w: DVector<f64>,
}

/// What the QP is built from at one sample.
pub struct QpInputs<'a> {
    /// Condensed prediction and QP maps (interpolated or built online).
    pub prediction: &'a FrozenTable,
    /// Velocity-form state [estimator state; last input].
    pub z: &'a DVector<f64>,
    /// Measured disturbance held over the horizon (v' or v).
    pub s: f64,
    /// Clearance set point [mil].
    pub setpoint_mil: f64,
    /// Whether the clearance lower bound is imposed.
    pub clearance_constraint: bool,
}

/// Scale σ of the slack variable: ε [mil] = σ · x_slack.
pub fn slack_scale(t: &ControllerTables) -> f64 {
    1.0 / (2.0 * t.slack_quadratic).sqrt()
}

/// Free response Y_free = Ψ z + Φ s + K.
pub fn free_response(f: &FrozenTable, z: &DVector<f64>, s: f64) -> DVector<f64> {
    &f.psi * z + &f.phi * s + &f.k
}

/// Number of rows of the QP for a table set.
pub fn row_count(t: &ControllerTables, clearance_constraint: bool) -> usize {
    let clr = if clearance_constraint { t.p } else { 0 };
    clr + 2 * t.p + if t.rate_limit_mil_s.is_some() { 2 * t.m } else { 0 } + 1
}

/// Assemble the QP.
pub fn assemble(t: &ControllerTables, q: &QpInputs) -> QpData {
    let (p, m) = (t.p, t.m);
    let nv = m + 1;
    let eps = m;
    let f = q.prediction;
    let y_free = free_response(f, q.z, q.s);
    let y_ref = DVector::from_fn(2 * p, |i, _| if i % 2 == 0 { q.setpoint_mil } else { 0.0 });
    let grad_u = &f.grad_z * q.z + &f.grad_s * q.s + &f.grad_k + &f.grad_ref * &y_ref;
    let mut hessian = DMatrix::zeros(nv, nv);
    hessian.view_mut((0, 0), (m, m)).copy_from(&f.hessian);
    let sigma = slack_scale(t);
    hessian[(eps, eps)] = 1.0;
    let mut gradient = DVector::zeros(nv);
    gradient.rows_mut(0, m).copy_from(&grad_u);
    gradient[eps] = sigma * t.slack_linear;
    let nc = row_count(t, q.clearance_constraint);
    let mut g = DMatrix::zeros(nc, nv);
    let mut w = DVector::zeros(nc);
    let mut r = 0;
    let mut row = |sign: f64, output_row: usize, bound: f64, g: &mut DMatrix<f64>, w: &mut DVector<f64>| {
        // sign·(Y_free + Θ ΔU) − ε ≤ sign·bound
        for j in 0..m {
            g[(r, j)] = sign * f.theta[(output_row, j)];
        }
        g[(r, eps)] = -sigma;
        w[r] = sign * (bound - y_free[output_row]);
        r += 1;
    };
    if q.clearance_constraint {
        for i in 0..p {
            row(-1.0, 2 * i, t.clearance_limit_mil, &mut g, &mut w);
        }
    }
    for i in 0..p {
        row(-1.0, 2 * i + 1, t.stroke_min_mil, &mut g, &mut w);
    }
    for i in 0..p {
        row(1.0, 2 * i + 1, t.stroke_max_mil, &mut g, &mut w);
    }
    if let Some(rate) = t.rate_limit_mil_s {
        let last_input = q.z[t.nz];
        for j in 0..m {
            // R-LPV: rate u'_j = u'_{-1} + Σ_{l≤j} Δ_l; Jacobian: the move Δ_j is the command step
            let (offset, bound) = match t.model_kind {
                ModelKind::Rlpv => (last_input, rate),
                ModelKind::Jacobian => (0.0, rate * t.sample_time_s),
            };
            for sign in [1.0, -1.0] {
                for l in 0..=j {
                    if t.model_kind == ModelKind::Rlpv || l == j {
                        g[(r, l)] = sign;
                    }
                }
                w[r] = bound - sign * offset;
                r += 1;
            }
        }
    }
    g[(r, eps)] = -1.0;
    w[r] = 0.0;
    QpData { hessian, gradient, g, w }
}

impl QpData {
    /// Objective ½ xᵀHx + fᵀx.
    pub fn objective(&self, x: &DVector<f64>) -> f64 {
        0.5 * x.dot(&(&self.hessian * x)) + self.gradient.dot(x)
    }

    /// Largest constraint violation max(Gx − w, 0).
    pub fn max_violation(&self, x: &DVector<f64>) -> f64 {
        (&self.g * x - &self.w).iter().fold(0.0, |a: f64, v| a.max(*v))
    }
}
