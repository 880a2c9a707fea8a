//! Condensed prediction over the horizon and the QP it induces (paper eq. 6–7).
//!
//! Along the prediction horizon the model may change from step to step (the
//! `scheduled` mode follows the predicted fan speed), so the horizon is a
//! sequence of stages `i = 0 … p−1`, each mapping `z_i` to `z_{i+1}`:
//!
//! ```text
//! z_{i+1} = A_i z_i + B_i Δ_i + E_i s + c_i          (Δ_i = 0 for i ≥ m)
//! y_{i+1} = C_{i+1} z_{i+1} + D_{i+1} s + g_{i+1}     (stage i's output matrices)
//! ```
//!
//! with decision moves `Δ_i`, a measured disturbance `s` held over the horizon
//! and affine constants `c`, `g`. Beyond the control horizon `m` nothing moves:
//! what the model integrates (the control *rate* in R-LPV, the command in
//! Jacobian LPV) is held. Eliminating the states gives the condensed form
//!
//! ```text
//! Y = [y_1; …; y_p] = Ψ z_0 + Θ ΔU + Φ s + K,     ΔU = [Δ_0; …; Δ_{m−1}],
//! ```
//!
//! and for `J = (Y − Yr)ᵀ Q̄ (Y − Yr) + ΔUᵀ R̄ ΔU` the QP data
//! `J = ½ ΔUᵀ H ΔU + fᵀ ΔU + const` with `H = 2(Θᵀ Q̄ Θ + R̄)` and
//! `f = 2 Θᵀ Q̄ (Ψ z_0 + Φ s + K − Yr)`.
//!
//! The condensation propagates one stacked coefficient matrix
//! `S_i = [∂z_i/∂z_0 | ∂z_i/∂ΔU | ∂z_i/∂s | affine part]` forward,
//! `S_{i+1} = A_i S_i + [0 | B_i in column block i | E_i | c_i]`, so the whole
//! horizon costs `p` products of `A_i` with an `nz × (nz + m·nu + ns + 1)`
//! matrix and `p` products with `C_{i+1}`: `O(p·(m+1))` block products, instead
//! of forming every `A_i ⋯ A_{j+1}` from scratch.

use nalgebra::{DMatrix, DVector};

/// One step of the horizon: `z+ = a z + b Δ + e s + c_aff`, output `y(z+) = c_out z+ + d_out s + g_out`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// State transition `A_i` (nz×nz).
    pub a: DMatrix<f64>,
    /// Move input `B_i` (nz×nu).
    pub b: DMatrix<f64>,
    /// Measured-disturbance input `E_i` (nz×ns).
    pub e: DMatrix<f64>,
    /// Affine state constant `c_i` (nz).
    pub c_aff: DVector<f64>,
    /// Output matrix `C_{i+1}` applied to the state this stage produces (ny×nz).
    pub c_out: DMatrix<f64>,
    /// Output feed-through of the disturbance `D_{i+1}` (ny×ns).
    pub d_out: DMatrix<f64>,
    /// Affine output constant `g_{i+1}` (ny).
    pub g_out: DVector<f64>,
}

/// The condensed prediction `Y = Ψ z_0 + Θ ΔU + Φ s + K` over `p` steps with `m` moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Condensed {
    /// Prediction horizon (number of stages).
    pub p: usize,
    /// Control horizon (number of moves).
    pub m: usize,
    /// Outputs per step.
    pub ny: usize,
    /// States.
    pub nz: usize,
    /// Move inputs per step.
    pub nu: usize,
    /// Measured disturbances.
    pub ns: usize,
    /// Free response to the initial state, `p·ny × nz`.
    pub psi: DMatrix<f64>,
    /// Response to the moves, `p·ny × m·nu` (block lower triangular).
    pub theta: DMatrix<f64>,
    /// Response to the measured disturbance, `p·ny × ns`.
    pub phi: DMatrix<f64>,
    /// Response to the affine constants, `p·ny`.
    pub k: DVector<f64>,
}

/// QP data for `J = ½ ΔUᵀ H ΔU + fᵀ ΔU + const`, with `f` affine in `(z_0, s, Yr)`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpMaps {
    /// `H = 2(Θᵀ Q̄ Θ + R̄)`, symmetric positive definite (`m·nu × m·nu`).
    pub hessian: DMatrix<f64>,
    /// `2 Θᵀ Q̄ Ψ` (`m·nu × nz`).
    pub grad_z: DMatrix<f64>,
    /// `2 Θᵀ Q̄ Φ` (`m·nu × ns`).
    pub grad_s: DMatrix<f64>,
    /// `2 Θᵀ Q̄ K` (`m·nu`).
    pub grad_k: DVector<f64>,
    /// `−2 Θᵀ Q̄` (`m·nu × p·ny`), so `f = grad_z z + grad_s s + grad_k + grad_ref Yr`.
    pub grad_ref: DMatrix<f64>,
}

/// Why a prediction could not be condensed or weighted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictError {
    /// No stages: the prediction horizon is zero.
    #[error("prediction: no stages (prediction horizon p = 0)")]
    EmptyHorizon,
    /// The control horizon is not in `1 ..= p`.
    #[error("prediction: control horizon m = {m} must satisfy 1 <= m <= p = {p}")]
    ControlHorizon {
        /// Requested control horizon.
        m: usize,
        /// Prediction horizon.
        p: usize,
    },
    /// The model has no states, moves or outputs.
    #[error("prediction: the model has no {what}")]
    EmptyDimension {
        /// `"states"`, `"inputs"` or `"outputs"`.
        what: &'static str,
    },
    /// A stage matrix has a shape inconsistent with stage 0's dimensions.
    #[error("prediction: stage {stage} field `{field}` must be {}x{}, got {}x{}", expected.0, expected.1, found.0, found.1)]
    Dimension {
        /// Stage index.
        stage: usize,
        /// Field name (`"a"`, `"b"`, …).
        field: &'static str,
        /// Expected `(rows, cols)`.
        expected: (usize, usize),
        /// Actual `(rows, cols)`.
        found: (usize, usize),
    },
    /// A stage entry is NaN or infinite.
    #[error("prediction: stage {stage} field `{field}` has a NaN or infinite entry")]
    NonFinite {
        /// Stage index.
        stage: usize,
        /// Field name.
        field: &'static str,
    },
    /// A weight vector has the wrong length.
    #[error("prediction: {weights} must have {expected} entries, got {found}")]
    WeightLength {
        /// `"q_diag"` or `"r_diag"`.
        weights: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// A weight is out of range (`q ≥ 0`, `r > 0`, both finite).
    #[error("prediction: {weights}[{index}] = {value} must be {}", weight_rule(weights))]
    InvalidWeight {
        /// `"q_diag"` or `"r_diag"`.
        weights: &'static str,
        /// Index of the weight.
        index: usize,
        /// Its value.
        value: f64,
    },
}

/// What a weight of `weights` must be: moves are penalised (`r > 0`), outputs may be free (`q ≥ 0`).
fn weight_rule(weights: &str) -> &'static str {
    if weights == "r_diag" { "finite and > 0" } else { "finite and >= 0" }
}

/// Condenses `stages` (the prediction horizon `p = stages.len()`) with `m` moves into `Y = Ψ z_0 + Θ ΔU + Φ s + K`.
pub fn condense(stages: &[Stage], m: usize) -> Result<Condensed, PredictError> {
    let first = stages.first().ok_or(PredictError::EmptyHorizon)?;
    let p = stages.len();
    if m == 0 || m > p {
        return Err(PredictError::ControlHorizon { m, p });
    }
    let nz = first.a.nrows();
    let nu = first.b.ncols();
    let ns = first.e.ncols();
    let ny = first.c_out.nrows();
    for (what, size) in [("states", nz), ("inputs", nu), ("outputs", ny)] {
        if size == 0 {
            return Err(PredictError::EmptyDimension { what });
        }
    }
    for (index, stage) in stages.iter().enumerate() {
        validate_stage(index, stage, nz, nu, ns, ny)?;
    }

    // Column blocks of the stacked coefficient matrix S = [z_0 | ΔU | s | 1].
    let col_u = nz;
    let col_s = nz + m * nu;
    let col_1 = col_s + ns;
    let width = col_1 + 1;

    let mut coefficients = DMatrix::<f64>::zeros(nz, width);
    coefficients.view_mut((0, 0), (nz, nz)).fill_with_identity();

    let mut psi = DMatrix::zeros(p * ny, nz);
    let mut theta = DMatrix::zeros(p * ny, m * nu);
    let mut phi = DMatrix::zeros(p * ny, ns);
    let mut k = DVector::zeros(p * ny);

    for (i, stage) in stages.iter().enumerate() {
        // z_{i+1} = A_i z_i + B_i Δ_i + E_i s + c_i, in coefficient form.
        coefficients = &stage.a * &coefficients;
        if i < m {
            let mut block = coefficients.view_mut((0, col_u + i * nu), (nz, nu));
            block += &stage.b;
        }
        {
            let mut block = coefficients.view_mut((0, col_s), (nz, ns));
            block += &stage.e;
        }
        {
            let mut column = coefficients.column_mut(col_1);
            column += &stage.c_aff;
        }

        // y_{i+1} = C_{i+1} z_{i+1} + D_{i+1} s + g_{i+1}.
        let mut output = &stage.c_out * &coefficients;
        {
            let mut block = output.view_mut((0, col_s), (ny, ns));
            block += &stage.d_out;
        }
        {
            let mut column = output.column_mut(col_1);
            column += &stage.g_out;
        }

        let row = i * ny;
        psi.view_mut((row, 0), (ny, nz)).copy_from(&output.view((0, 0), (ny, nz)));
        theta.view_mut((row, 0), (ny, m * nu)).copy_from(&output.view((0, col_u), (ny, m * nu)));
        phi.view_mut((row, 0), (ny, ns)).copy_from(&output.view((0, col_s), (ny, ns)));
        k.rows_mut(row, ny).copy_from(&output.column(col_1));
    }

    Ok(Condensed { p, m, ny, nz, nu, ns, psi, theta, phi, k })
}

/// Checks one stage's shapes against the horizon's dimensions and its entries for finiteness.
fn validate_stage(index: usize, stage: &Stage, nz: usize, nu: usize, ns: usize, ny: usize) -> Result<(), PredictError> {
    let matrices: [(&'static str, &DMatrix<f64>, (usize, usize)); 5] = [
        ("a", &stage.a, (nz, nz)),
        ("b", &stage.b, (nz, nu)),
        ("e", &stage.e, (nz, ns)),
        ("c_out", &stage.c_out, (ny, nz)),
        ("d_out", &stage.d_out, (ny, ns)),
    ];
    for (field, matrix, expected) in matrices {
        if matrix.shape() != expected {
            return Err(PredictError::Dimension { stage: index, field, expected, found: matrix.shape() });
        }
        if matrix.iter().any(|x| !x.is_finite()) {
            return Err(PredictError::NonFinite { stage: index, field });
        }
    }
    let vectors: [(&'static str, &DVector<f64>, usize); 2] = [("c_aff", &stage.c_aff, nz), ("g_out", &stage.g_out, ny)];
    for (field, vector, expected) in vectors {
        if vector.len() != expected {
            return Err(PredictError::Dimension {
                stage: index,
                field,
                expected: (expected, 1),
                found: (vector.len(), 1),
            });
        }
        if vector.iter().any(|x| !x.is_finite()) {
            return Err(PredictError::NonFinite { stage: index, field });
        }
    }
    Ok(())
}

/// Returns the QP data of `J = (Y − Yr)ᵀ diag(q_diag) (Y − Yr) + ΔUᵀ diag(r_diag) ΔU`.
///
/// `q_diag` (length `p·ny`) weights the outputs `y_1 … y_p` and must be `≥ 0`;
/// `r_diag` (length `m·nu`) weights the moves and must be `> 0`, which makes the
/// Hessian positive definite.
pub fn qp_maps(c: &Condensed, q_diag: &DVector<f64>, r_diag: &DVector<f64>) -> Result<QpMaps, PredictError> {
    let n_outputs = c.p * c.ny;
    let n_moves = c.m * c.nu;
    check_weights("q_diag", q_diag, n_outputs, |q| q >= 0.0)?;
    check_weights("r_diag", r_diag, n_moves, |r| r > 0.0)?;

    // 2 Θᵀ Q̄ = (2 Q̄ Θ)ᵀ: scale the rows of Θ by the output weights.
    let mut weighted_theta = c.theta.clone();
    for (mut row, q) in weighted_theta.row_iter_mut().zip(q_diag.iter()) {
        row *= 2.0 * q;
    }
    let two_theta_t_q = weighted_theta.transpose();

    let mut hessian = &two_theta_t_q * &c.theta;
    for (index, r) in r_diag.iter().enumerate() {
        hessian[(index, index)] += 2.0 * r;
    }
    // Exact symmetry for the Cholesky factorisations downstream.
    let hessian = (&hessian + hessian.transpose()) * 0.5;

    Ok(QpMaps {
        hessian,
        grad_z: &two_theta_t_q * &c.psi,
        grad_s: &two_theta_t_q * &c.phi,
        grad_k: &two_theta_t_q * &c.k,
        grad_ref: -two_theta_t_q,
    })
}

/// Checks a weight vector's length and that every entry is finite and accepted by `valid`.
fn check_weights(
    weights: &'static str,
    values: &DVector<f64>,
    expected: usize,
    valid: impl Fn(f64) -> bool,
) -> Result<(), PredictError> {
    if values.len() != expected {
        return Err(PredictError::WeightLength { weights, expected, found: values.len() });
    }
    match values.iter().position(|&value| !(value.is_finite() && valid(value))) {
        Some(index) => Err(PredictError::InvalidWeight { weights, index, value: values[index] }),
        None => Ok(()),
    }
}

impl QpMaps {
    /// Returns the linear term `f = grad_z z + grad_s s + grad_k + grad_ref y_ref`.
    ///
    /// # Panics
    /// If `z`, `s` or `y_ref` do not have `nz`, `ns` or `p·ny` entries.
    pub fn gradient(&self, z: &DVector<f64>, s: &DVector<f64>, y_ref: &DVector<f64>) -> DVector<f64> {
        assert_eq!(z.len(), self.grad_z.ncols(), "gradient: z must have nz entries");
        assert_eq!(s.len(), self.grad_s.ncols(), "gradient: s must have ns entries");
        assert_eq!(y_ref.len(), self.grad_ref.ncols(), "gradient: y_ref must have p·ny entries");
        &self.grad_z * z + &self.grad_s * s + &self.grad_k + &self.grad_ref * y_ref
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Simulates the stage recursion directly: `moves[i]` is applied at stage `i`
    /// (the caller passes zeros beyond the control horizon). Returns `[y_1; …; y_p]`.
    fn simulate(stages: &[Stage], z0: &DVector<f64>, moves: &[DVector<f64>], s: &DVector<f64>) -> DVector<f64> {
        let ny = stages[0].c_out.nrows();
        let mut y = DVector::zeros(stages.len() * ny);
        let mut z = z0.clone();
        for (i, stage) in stages.iter().enumerate() {
            z = &stage.a * &z + &stage.b * &moves[i] + &stage.e * s + &stage.c_aff;
            let out = &stage.c_out * &z + &stage.d_out * s + &stage.g_out;
            y.rows_mut(i * ny, ny).copy_from(&out);
        }
        y
    }

    /// Splits `ΔU` into per-stage moves, zero beyond the control horizon.
    fn stage_moves(delta_u: &DVector<f64>, nu: usize, m: usize, p: usize) -> Vec<DVector<f64>> {
        (0..p).map(|i| if i < m { delta_u.rows(i * nu, nu).into_owned() } else { DVector::zeros(nu) }).collect()
    }

    /// `J = (Y − Yr)ᵀ Q̄ (Y − Yr) + ΔUᵀ R̄ ΔU` from a direct simulation.
    #[allow(clippy::too_many_arguments)]
    fn direct_cost(
        stages: &[Stage],
        m: usize,
        z0: &DVector<f64>,
        s: &DVector<f64>,
        y_ref: &DVector<f64>,
        q: &DVector<f64>,
        r: &DVector<f64>,
        delta_u: &DVector<f64>,
    ) -> f64 {
        let nu = stages[0].b.ncols();
        let y = simulate(stages, z0, &stage_moves(delta_u, nu, m, stages.len()), s);
        let error = y - y_ref;
        error.component_mul(&error).dot(q) + delta_u.component_mul(delta_u).dot(r)
    }

    fn scalar_stage(a: f64, b: f64, e: f64, c_aff: f64, c_out: f64, d_out: f64, g_out: f64) -> Stage {
        Stage {
            a: DMatrix::from_element(1, 1, a),
            b: DMatrix::from_element(1, 1, b),
            e: DMatrix::from_element(1, 1, e),
            c_aff: DVector::from_element(1, c_aff),
            c_out: DMatrix::from_element(1, 1, c_out),
            d_out: DMatrix::from_element(1, 1, d_out),
            g_out: DVector::from_element(1, g_out),
        }
    }

    #[test]
    fn integrator_holds_after_the_control_horizon() {
        // z+ = z + Δ, y = z, p = 4, m = 2: moves accumulate, then the level is held.
        let stages = vec![scalar_stage(1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0); 4];
        let c = condense(&stages, 2).expect("valid horizon");
        let theta = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(c.theta, theta);
        assert_eq!(c.psi, DMatrix::from_element(4, 1, 1.0));
        assert_eq!(c.k, DVector::zeros(4));
        assert_eq!((c.p, c.m, c.ny, c.nz, c.nu, c.ns), (4, 2, 1, 1, 1, 1));
    }

    #[test]
    fn scalar_time_varying_by_hand() {
        // Stage i: a_i = i + 2, b_i = 10^i, e_i = 1, c_i = 0.5, C = i + 1, D = 3, g = 0.25.
        let stages: Vec<Stage> = (0..3)
            .map(|i| {
                let i = i as f64;
                scalar_stage(i + 2.0, 10f64.powf(i), 1.0, 0.5, i + 1.0, 3.0, 0.25)
            })
            .collect();
        let c = condense(&stages, 2).expect("valid horizon");
        // z1 = 2 z0 + Δ0 + s + 0.5;  z2 = 3 z1 + 10 Δ1 + s + 0.5;  z3 = 4 z2 + s + 0.5 (Δ2 = 0).
        // y1 = z1 + 3s + 0.25, y2 = 2 z2 + 3s + 0.25, y3 = 3 z3 + 3s + 0.25.
        assert_eq!(c.psi, DMatrix::from_column_slice(3, 1, &[2.0, 12.0, 72.0]));
        assert_eq!(c.theta, DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 6.0, 20.0, 36.0, 120.0]));
        // ∂z1/∂s = 1, ∂z2/∂s = 4, ∂z3/∂s = 17 → Φ = [1 + 3, 8 + 3, 51 + 3].
        assert_eq!(c.phi, DMatrix::from_column_slice(3, 1, &[4.0, 11.0, 54.0]));
        // Affine part of z: 0.5, 2.0, 8.5 → K = [0.75, 4.25, 25.75].
        assert_eq!(c.k, DVector::from_vec(vec![0.75, 4.25, 25.75]));
    }

    #[test]
    fn rejects_inconsistent_horizons() {
        let stage = scalar_stage(1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        assert_eq!(condense(&[], 1), Err(PredictError::EmptyHorizon));
        assert_eq!(condense(&[stage.clone(), stage.clone()], 0), Err(PredictError::ControlHorizon { m: 0, p: 2 }));
        assert_eq!(condense(&[stage.clone(), stage.clone()], 3), Err(PredictError::ControlHorizon { m: 3, p: 2 }));
        let mut wide_b = stage.clone();
        wide_b.b = DMatrix::zeros(1, 2);
        assert_eq!(
            condense(&[stage.clone(), wide_b], 2),
            Err(PredictError::Dimension { stage: 1, field: "b", expected: (1, 1), found: (1, 2) })
        );
        let mut short_g = stage.clone();
        short_g.g_out = DVector::zeros(0);
        assert_eq!(
            condense(&[stage.clone(), short_g], 1),
            Err(PredictError::Dimension { stage: 1, field: "g_out", expected: (1, 1), found: (0, 1) })
        );
        let mut no_outputs = stage.clone();
        no_outputs.c_out = DMatrix::zeros(0, 1);
        no_outputs.d_out = DMatrix::zeros(0, 1);
        no_outputs.g_out = DVector::zeros(0);
        assert_eq!(condense(&[no_outputs], 1), Err(PredictError::EmptyDimension { what: "outputs" }));
        let mut nan_a = stage.clone();
        nan_a.a[(0, 0)] = f64::NAN;
        assert_eq!(condense(&[stage.clone(), nan_a], 1), Err(PredictError::NonFinite { stage: 1, field: "a" }));
    }

    #[test]
    fn rejects_bad_weights() {
        let stages = vec![scalar_stage(0.9, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0); 3];
        let c = condense(&stages, 2).expect("valid horizon");
        let q = DVector::from_element(3, 1.0);
        let r = DVector::from_element(2, 0.1);
        assert!(qp_maps(&c, &q, &r).is_ok());
        assert_eq!(
            qp_maps(&c, &DVector::from_element(2, 1.0), &r),
            Err(PredictError::WeightLength { weights: "q_diag", expected: 3, found: 2 })
        );
        assert_eq!(
            qp_maps(&c, &q, &DVector::from_element(3, 1.0)),
            Err(PredictError::WeightLength { weights: "r_diag", expected: 2, found: 3 })
        );
        let q_negative = DVector::from_vec(vec![1.0, -0.5, 1.0]);
        assert_eq!(
            qp_maps(&c, &q_negative, &r),
            Err(PredictError::InvalidWeight { weights: "q_diag", index: 1, value: -0.5 })
        );
        // Zero output weight is allowed, zero move weight is not.
        assert!(qp_maps(&c, &DVector::zeros(3), &r).is_ok());
        assert_eq!(
            qp_maps(&c, &q, &DVector::from_vec(vec![0.1, 0.0])),
            Err(PredictError::InvalidWeight { weights: "r_diag", index: 1, value: 0.0 })
        );
        assert!(matches!(
            qp_maps(&c, &q, &DVector::from_vec(vec![f64::NAN, 1.0])),
            Err(PredictError::InvalidWeight { weights: "r_diag", index: 0, .. })
        ));
        let text = PredictError::InvalidWeight { weights: "r_diag", index: 1, value: 0.0 }.to_string();
        assert!(text.contains("r_diag[1] = 0") && text.contains("> 0"), "{text}");
    }

    /// Everything one random prediction problem needs.
    #[derive(Debug, Clone)]
    struct Problem {
        stages: Vec<Stage>,
        m: usize,
        z0: DVector<f64>,
        s: DVector<f64>,
        delta_u: DVector<f64>,
        y_ref: DVector<f64>,
        q: DVector<f64>,
        r: DVector<f64>,
    }

    fn matrix(rows: usize, cols: usize, bound: f64) -> impl Strategy<Value = DMatrix<f64>> {
        proptest::collection::vec(-bound..bound, rows * cols).prop_map(move |data| DMatrix::from_vec(rows, cols, data))
    }

    fn vector(len: usize, bound: f64) -> impl Strategy<Value = DVector<f64>> {
        proptest::collection::vec(-bound..bound, len).prop_map(DVector::from_vec)
    }

    fn random_stage(nz: usize, nu: usize, ns: usize, ny: usize) -> impl Strategy<Value = Stage> {
        // Entries of A scaled so its spectral radius is about 1: a 25-step
        // horizon neither explodes nor vanishes.
        let a_bound = (3.0 / nz as f64).sqrt();
        (
            matrix(nz, nz, a_bound),
            matrix(nz, nu, 1.0),
            matrix(nz, ns, 1.0),
            vector(nz, 1.0),
            matrix(ny, nz, 1.0),
            matrix(ny, ns, 1.0),
            vector(ny, 1.0),
        )
            .prop_map(|(a, b, e, c_aff, c_out, d_out, g_out)| Stage { a, b, e, c_aff, c_out, d_out, g_out })
    }

    fn problem() -> impl Strategy<Value = Problem> {
        (1usize..=6, 1usize..=2, 0usize..=2, 1usize..=3, 1usize..=25)
            .prop_flat_map(|(nz, nu, ns, ny, p)| {
                (
                    proptest::collection::vec(random_stage(nz, nu, ns, ny), p),
                    1..=p,
                    vector(nz, 2.0),
                    vector(ns, 2.0),
                    vector(p * nu, 2.0),
                    vector(p * ny, 2.0),
                    proptest::collection::vec(0.0f64..5.0, p * ny),
                    proptest::collection::vec(0.01f64..2.0, p * nu),
                )
            })
            .prop_map(|(stages, m, z0, s, moves, y_ref, q, r)| {
                let nu = stages[0].b.ncols();
                Problem {
                    m,
                    z0,
                    s,
                    delta_u: moves.rows(0, m * nu).into_owned(),
                    y_ref,
                    q: DVector::from_vec(q),
                    r: DVector::from_vec(r[..m * nu].to_vec()),
                    stages,
                }
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn condensed_prediction_matches_simulation(pr in problem()) {
            let c = condense(&pr.stages, pr.m).expect("consistent stages");
            let (p, nu) = (pr.stages.len(), pr.stages[0].b.ncols());
            prop_assert_eq!((c.p, c.m, c.nu, c.ns), (p, pr.m, nu, pr.s.len()));
            prop_assert_eq!(c.theta.shape(), (p * c.ny, pr.m * nu));
            let predicted = &c.psi * &pr.z0 + &c.theta * &pr.delta_u + &c.phi * &pr.s + &c.k;
            let simulated = simulate(&pr.stages, &pr.z0, &stage_moves(&pr.delta_u, nu, pr.m, p), &pr.s);
            let error = (&predicted - &simulated).amax();
            prop_assert!(error <= 1e-10 * simulated.amax().max(1.0),
                "error {error}, |Y| {}", simulated.amax());
        }

        /// Θ is block lower triangular: move j cannot affect outputs y_1 … y_j.
        #[test]
        fn moves_are_causal(pr in problem()) {
            let c = condense(&pr.stages, pr.m).expect("consistent stages");
            for i in 0..c.p {
                for j in (i + 1)..c.m {
                    let block = c.theta.view((i * c.ny, j * c.nu), (c.ny, c.nu));
                    prop_assert!(block.iter().all(|&x| x == 0.0), "Θ[{i},{j}] = {}", block);
                }
            }
        }

        #[test]
        fn quadratic_form_matches_direct_cost(pr in problem()) {
            let c = condense(&pr.stages, pr.m).expect("consistent stages");
            let maps = qp_maps(&c, &pr.q, &pr.r).expect("valid weights");
            let f = maps.gradient(&pr.z0, &pr.s, &pr.y_ref);
            let cost = |du: &DVector<f64>| {
                direct_cost(&pr.stages, pr.m, &pr.z0, &pr.s, &pr.y_ref, &pr.q, &pr.r, du)
            };
            let zero = DVector::zeros(pr.delta_u.len());
            let (j_du, j_0) = (cost(&pr.delta_u), cost(&zero));
            let quadratic = 0.5 * pr.delta_u.dot(&(&maps.hessian * &pr.delta_u)) + f.dot(&pr.delta_u);
            prop_assert!(((j_du - j_0) - quadratic).abs() <= 1e-9 * (j_du.abs() + j_0.abs()).max(1.0),
                "J(ΔU) − J(0) = {}, quadratic form {quadratic}", j_du - j_0);
            prop_assert!((&maps.hessian - maps.hessian.transpose()).amax() == 0.0);
            prop_assert!(maps.hessian.clone().cholesky().is_some(), "H must be positive definite");
        }

        #[test]
        fn gradient_matches_central_differences(pr in problem()) {
            let c = condense(&pr.stages, pr.m).expect("consistent stages");
            let maps = qp_maps(&c, &pr.q, &pr.r).expect("valid weights");
            let analytic = &maps.hessian * &pr.delta_u + maps.gradient(&pr.z0, &pr.s, &pr.y_ref);
            let cost = |du: &DVector<f64>| {
                direct_cost(&pr.stages, pr.m, &pr.z0, &pr.s, &pr.y_ref, &pr.q, &pr.r, du)
            };
            let h = 1e-3;
            let j_here = cost(&pr.delta_u);
            for index in 0..pr.delta_u.len() {
                let mut up = pr.delta_u.clone();
                up[index] += h;
                let mut down = pr.delta_u.clone();
                down[index] -= h;
                let numeric = (cost(&up) - cost(&down)) / (2.0 * h);
                // J is quadratic, so central differences are exact up to rounding (≈ ε·J/h).
                let tolerance = 1e-8 * (j_here.abs() + analytic.amax()).max(1.0);
                prop_assert!((numeric - analytic[index]).abs() <= tolerance,
                    "∂J/∂ΔU[{index}]: numeric {numeric}, analytic {}", analytic[index]);
            }
        }
    }
}
