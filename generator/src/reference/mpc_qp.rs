//! The MPC quadratic programme of one sample (paper eq. 5–7),
//! assembled from a condensed prediction:
//!
//!   variables  x = [ΔU (m moves); ε̃ = ε / σ (scaled slack)]
//!   minimise   ½ xᵀ H x + fᵀ x,   H = [[H_u, 0], [0, 1]],  f = [f_u; σ ρ_l]
//!   (the slack ε [mil] costs ρ_q ε² + ρ_l ε; σ = 1/√(2 ρ_q) scales it so that its
//!   Hessian entry is 1 instead of ~1e4, which keeps the QP well conditioned in f32)
//!   subject to G x ≤ w, rows in this order:
//!     CLR_i + ε ≥ CLR_min            i = 1..p   (omitted when unconstrained)
//!     c_i + ε ≥ stroke_min           i ∈ I      (command stroke, see below)
//!     c_i − ε ≤ stroke_max           i ∈ I
//!     −r ≤ rate_j ≤ r                j = 0..m−1 (optional, hard)
//!     ε ≥ 0
//!
//! The single slack softens every limit, so the QP is feasible for every
//! state. H_u and f_u are the condensed QP maps; the predicted clearance
//! comes as CLR = Y_free + Θ ΔU (one row per step: only the clearance is
//! weighted or constrained, so it is the only predicted output).
//!
//! The stroke limits the *command* c_i applied over stage i, which is what
//! the actuator saturates, not a modelled output; the stages bounded and
//! their command maps are the design's `QpLayout`.

use crate::config::ModelKind;
use crate::design::tables::{ControllerTables, FrozenTable};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One QP, ready for any solver.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QpData {
    /// Hessian (nv × nv), symmetric positive definite.
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub hessian: DMatrix<f64>,
    /// Linear term (nv).
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub gradient: DVector<f64>,
    /// Inequality rows G (nc × nv).
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub g: DMatrix<f64>,
    /// Right-hand sides w (nc).
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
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
    /// Command applied over the last sample c_{−1} [mil].
    pub command_mil: f64,
    /// Clearance set point [mil].
    pub setpoint_mil: f64,
    /// Whether the clearance lower bound is imposed.
    pub clearance_constraint: bool,
}

/// Free response Y_free = Ψ z + Φ s + K.
pub fn free_response(f: &FrozenTable, z: &DVector<f64>, s: f64) -> DVector<f64> {
    &f.psi * z + &f.phi * s + &f.k
}

/// Assemble the QP.
pub fn assemble(t: &ControllerTables, q: &QpInputs) -> QpData {
    let (p, m) = (t.p, t.m);
    let nv = m + 1;
    let eps = m;
    let f = q.prediction;
    let y_free = free_response(f, q.z, q.s);
    let y_ref = DVector::from_element(p, q.setpoint_mil);
    let grad_u = &f.grad_z * q.z + &f.grad_s * q.s + &f.grad_k + &f.grad_ref * &y_ref;
    let mut hessian = DMatrix::zeros(nv, nv);
    hessian.view_mut((0, 0), (m, m)).copy_from(&f.hessian);
    let layout = &t.layout;
    let sigma = layout.slack_scale;
    hessian[(eps, eps)] = 1.0;
    let mut gradient = DVector::zeros(nv);
    gradient.rows_mut(0, m).copy_from(&grad_u);
    gradient[eps] = sigma * t.slack_linear;
    let nc = layout.rows(q.clearance_constraint);
    let mut g = DMatrix::zeros(nc, nv);
    let mut w = DVector::zeros(nc);
    let mut r = 0;
    if q.clearance_constraint {
        for i in 0..p {
            // −(CLR_free + Θ ΔU) − ε ≤ −CLR_min
            for j in 0..m {
                g[(r, j)] = -f.theta[(i, j)];
            }
            g[(r, eps)] = -sigma;
            w[r] = y_free[i] - t.clearance_limit_mil;
            r += 1;
        }
    }
    let last_input = q.z[t.nz];
    for (sign, bound) in [(-1.0, t.stroke_min_mil), (1.0, t.stroke_max_mil)] {
        for s in &layout.stroke {
            // sign·(c_{−1} + a u'_{−1} + g ΔU) − ε ≤ sign·bound
            for (j, gj) in s.moves.iter().enumerate() {
                g[(r, j)] = sign * gj;
            }
            g[(r, eps)] = -sigma;
            w[r] = sign * (bound - (q.command_mil + s.rate * last_input));
            r += 1;
        }
    }
    if let Some(rate) = t.rate_limit_mil_s {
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

    /// A KKT certificate that `x` is *the* optimum (the QP is strictly
    /// convex): `x` is feasible and multipliers λ ≥ 0 on the rows active at
    /// `x` make it stationary, H x + f + Gᵀλ = 0. λ comes from non-negative
    /// least squares (Lawson–Hanson), so many weakly active rows (riding the
    /// limit, every clearance row sits on it) are no obstacle. `tol` is
    /// relative to the size of the data. Returns λ (all rows) if certified.
    /// Independent of any solver: the check for QPs where Clarabel stalls.
    pub fn optimality_certificate(&self, x: &DVector<f64>, tol: f64) -> Option<DVector<f64>> {
        let scale = 1.0 + self.w.amax() + (&self.g * x).amax();
        if !x.iter().all(|v| v.is_finite()) || self.max_violation(x) > tol * scale {
            return None;
        }
        let active: Vec<usize> =
            (0..self.g.nrows()).filter(|&i| self.w[i] - self.g.row(i).dot(&x.transpose()) <= tol * scale).collect();
        let residual = &self.hessian * x + &self.gradient;
        let a = DMatrix::from_fn(x.len(), active.len(), |j, k| self.g[(active[k], j)]);
        let b = -&residual;
        let lambda = nnls(&a, &b)?;
        let size = 1.0 + (&self.hessian * x).amax() + self.gradient.amax();
        if (&a * &lambda - &b).amax() > tol * size {
            return None;
        }
        let mut all = DVector::zeros(self.g.nrows());
        for (k, &i) in active.iter().enumerate() {
            all[i] = lambda[k];
        }
        Some(all)
    }
}

/// Non-negative least squares min ‖A λ − b‖, λ ≥ 0 (Lawson and Hanson, 1974).
fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let n = a.ncols();
    let mut lambda = DVector::zeros(n);
    let mut passive = vec![false; n];
    let tol = 1e-12 * (1.0 + a.amax()) * (1.0 + b.amax());
    for _ in 0..3 * n + 10 {
        let w = a.transpose() * (b - a * &lambda);
        let Some(j) = (0..n).filter(|&j| !passive[j] && w[j] > tol).max_by(|&i, &k| w[i].total_cmp(&w[k])) else {
            return Some(lambda);
        };
        passive[j] = true;
        loop {
            let cols: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
            let ap = DMatrix::from_fn(a.nrows(), cols.len(), |r, k| a[(r, cols[k])]);
            let sp = ap.svd(true, true).solve(b, 1e-14).ok()?;
            if sp.iter().all(|v| *v > 0.0) {
                for (k, &c) in cols.iter().enumerate() {
                    lambda[c] = sp[k];
                }
                break;
            }
            // step back to the boundary and drop the columns that reach zero
            let alpha = cols
                .iter()
                .enumerate()
                .filter(|&(k, _)| sp[k] <= 0.0)
                .map(|(k, &c)| lambda[c] / (lambda[c] - sp[k]))
                .fold(f64::INFINITY, f64::min);
            for (k, &c) in cols.iter().enumerate() {
                lambda[c] += alpha * (sp[k] - lambda[c]);
                if lambda[c] <= 1e-15 {
                    lambda[c] = 0.0;
                    passive[c] = false;
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certificate_accepts_the_optimum_and_rejects_other_points() {
        // min ½‖x‖² − x0 − x1 s.t. x0 + x1 ≤ 1 and x0 ≤ 2: optimum (½, ½), λ = ½ on the first row
        let qp = QpData {
            hessian: DMatrix::identity(2, 2),
            gradient: DVector::from_row_slice(&[-1.0, -1.0]),
            g: DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 0.0]),
            w: DVector::from_row_slice(&[1.0, 2.0]),
        };
        let lambda = qp.optimality_certificate(&DVector::from_row_slice(&[0.5, 0.5]), 1e-12).unwrap();
        assert!((lambda[0] - 0.5).abs() < 1e-12 && lambda[1] == 0.0, "{lambda}");
        assert!(
            qp.optimality_certificate(&DVector::from_row_slice(&[0.4, 0.6]), 1e-9).is_none(),
            "feasible, not optimal"
        );
        assert!(qp.optimality_certificate(&DVector::from_row_slice(&[0.6, 0.6]), 1e-9).is_none(), "infeasible");
        assert!(
            qp.optimality_certificate(&DVector::from_row_slice(&[0.0, 0.0]), 1e-9).is_none(),
            "interior, not stationary"
        );
        // a row active at the point but pushing the wrong way gets no negative multiplier
        let wrong = QpData { gradient: DVector::from_row_slice(&[1.0, 1.0]), ..qp.clone() };
        assert!(wrong.optimality_certificate(&DVector::from_row_slice(&[0.5, 0.5]), 1e-9).is_none());
        assert!(wrong.optimality_certificate(&DVector::from_row_slice(&[-1.0, -1.0]), 1e-12).is_some());
    }
}
