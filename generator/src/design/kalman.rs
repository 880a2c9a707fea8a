//! Steady-state Kalman filter from the filter discrete algebraic Riccati equation.
//!
//! Model: `x[k+1] = A x[k] + B u[k] + w[k]`, `y[k] = C x[k] + v[k]`, with
//! `cov(w) = W` (positive semidefinite) and `cov(v) = V` (positive definite).
//! The a-priori (one-step-predicted) error covariance `P` of the steady-state
//! filter solves the filter DARE
//!
//! ```text
//! P = A P Aᵀ − A P Cᵀ (C P Cᵀ + V)⁻¹ C P Aᵀ + W.
//! ```
//!
//! # Estimator convention used throughout mpcgen
//!
//! The *current* estimator: a measurement update, then a time update,
//!
//! ```text
//! x̂[k|k]   = x̂[k|k−1] + M (y[k] − C x̂[k|k−1]),    M = P Cᵀ (C P Cᵀ + V)⁻¹
//! x̂[k+1|k] = A x̂[k|k] + B u[k]
//! ```
//!
//! so the predictor form is `x̂[k+1|k] = A x̂[k|k−1] + B u[k] + L (y[k] − C x̂[k|k−1])`
//! with `L = A M`, and the estimation error evolves by `A − L C = A (I − M C)`.
//! The controller uses `x̂[k|k]`, which already contains the latest measurement.
//!
//! # Solver
//!
//! The structured doubling algorithm (SDA; Chu, Fan & Lin, 2005) applied to the
//! dual (control-form) equation `X = Âᵀ X (I + G X)⁻¹ Â + H` with `Â = Aᵀ`,
//! `G = Cᵀ V⁻¹ C`, `H = W`. Each SDA step doubles the number of Riccati
//! recursion steps it represents, so it converges quadratically when a
//! stabilising solution exists, and it never inverts `A` (which is singular or
//! has unit eigenvalues in the project's models). Its result is then checked:
//! the Riccati residual must be small and `A − L C` must be Schur stable, so an
//! undetectable unstable mode yields an error, never a wrong `P`.
//!
//! SDA started from `H = W` reaches the stabilising solution only if every
//! unstable mode is excited by `W`; with a singular `W` that hides an unstable
//! mode it settles on a non-stabilising solution. In that case (detected by the
//! stability check) the solver falls back to SDA with `W + δI`, whose gain is
//! stabilising whenever `(A, C)` is detectable, and refines it with Newton's
//! method (Hewer 1971) on the original equation.

use nalgebra::{DMatrix, Schur, SymmetricEigen};

/// Maximum number of SDA doubling steps (step `k` stands for `2^k` Riccati recursion steps).
pub const MAX_SDA_ITERATIONS: usize = 100;

/// Residual above which an SDA solution is polished by Newton steps.
const REFINE_ABOVE_RESIDUAL: f64 = 1e-12;

/// Maximum number of Newton (Hewer) steps in the fallback for unstable modes not excited by `W`.
pub const MAX_NEWTON_ITERATIONS: usize = 50;

/// SDA, Newton and Smith iterations stop when the relative change of the iterate,
/// e.g. `‖H_{k+1} − H_k‖_F / ‖H_{k+1}‖_F`, is at most this.
///
/// All three converge quadratically, so the error after that step is about the
/// square of this relative change, i.e. at rounding level.
pub const CONVERGENCE_TOLERANCE: f64 = 1.0e-12;

/// Largest accepted relative Riccati residual `‖P − RHS(P)‖_F / ‖P‖_F` of a returned solution.
pub const MAX_RELATIVE_RESIDUAL: f64 = 1.0e-8;

/// A solution is stabilising only if `ρ(A − L C) ≤ 1 − STABILITY_MARGIN`.
///
/// A closed-loop mode closer to the unit circle would take more than 1e9 samples
/// to decay; in practice it is a unit-circle mode that `W` does not excite, for
/// which no stabilising solution exists and SDA only creeps towards the boundary.
pub const STABILITY_MARGIN: f64 = 1.0e-9;

/// Relative tolerance for the symmetry of `W` and `V` and for `W`'s smallest eigenvalue.
const SYMMETRY_TOLERANCE: f64 = 1.0e-10;

/// Iteration cap for the (symmetric) Schur decompositions used in checks.
const EIGEN_MAX_ITERATIONS: usize = 10_000;

/// Why a Riccati equation or Kalman gain could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// A matrix has the wrong shape.
    #[error("Riccati: {matrix} must be {}x{}, got {}x{}", expected.0, expected.1, found.0, found.1)]
    Shape {
        /// Which matrix (`"A"`, `"C"`, `"W"`, `"V"`).
        matrix: &'static str,
        /// Expected `(rows, cols)`.
        expected: (usize, usize),
        /// Actual `(rows, cols)`.
        found: (usize, usize),
    },
    /// The model has no states or no outputs.
    #[error("Riccati: the model has no {what}")]
    Empty {
        /// `"states"` or `"outputs"`.
        what: &'static str,
    },
    /// A matrix entry is NaN or infinite.
    #[error("Riccati: {matrix}[{row},{col}] is not finite")]
    NonFinite {
        /// Which matrix.
        matrix: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// A covariance matrix is not symmetric.
    #[error("Riccati: covariance {matrix} is not symmetric (relative asymmetry {asymmetry:e})")]
    NotSymmetric {
        /// `"W"` or `"V"`.
        matrix: &'static str,
        /// `‖M − Mᵀ‖_F / ‖M‖_F`.
        asymmetry: f64,
    },
    /// `W` has a negative eigenvalue.
    #[error("Riccati: covariance {matrix} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveSemidefinite {
        /// Always `"W"`.
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// `V` is not positive definite (its Cholesky factorisation failed).
    #[error("Riccati: measurement covariance {matrix} is not positive definite")]
    NotPositiveDefinite {
        /// Always `"V"`.
        matrix: &'static str,
    },
    /// An eigenvalue computation did not converge.
    #[error("Riccati: eigenvalues of {matrix} did not converge")]
    EigenFailed {
        /// Which matrix.
        matrix: &'static str,
    },
    /// An iteration did not converge within its cap.
    #[error("Riccati: {method} did not converge in {iterations} steps (last relative change {relative_change:e})")]
    NotConverged {
        /// Which iteration (`"structured doubling"` or `"Newton-Hewer"`).
        method: &'static str,
        /// Steps taken.
        iterations: usize,
        /// Last relative change of the iterate.
        relative_change: f64,
    },
    /// An iteration became singular or overflowed (no bounded solution, e.g. an undetectable unstable mode).
    #[error("Riccati: {method} diverged at step {iteration} (no bounded solution; is (A, C) detectable?)")]
    Diverged {
        /// Which iteration (`"structured doubling"` or `"Newton-Hewer"`).
        method: &'static str,
        /// Step at which it happened.
        iteration: usize,
    },
    /// The converged matrix does not satisfy the Riccati equation closely enough.
    #[error("Riccati: solution residual {relative_residual:e} exceeds {MAX_RELATIVE_RESIDUAL:e}")]
    InaccurateSolution {
        /// `‖P − RHS(P)‖_F / ‖P‖_F`.
        relative_residual: f64,
    },
    /// The solution does not make `A − L C` Schur stable (`(A, C)` not detectable, or a unit-circle mode not excited by `W`).
    #[error(
        "Riccati: solution is not stabilising, spectral radius of A − L·C is {spectral_radius} \
         (is (A, C) detectable and is every unit-circle mode excited by W?)"
    )]
    NotStabilizing {
        /// `ρ(A − L C)`; `f64::INFINITY` if it could not be computed.
        spectral_radius: f64,
    },
}

/// Steady-state Kalman filter: covariance, gains and the checks that were made on them.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanGain {
    /// A-priori steady-state error covariance `P` (n×n), the stabilising DARE solution.
    pub p: DMatrix<f64>,
    /// Measurement-update gain `M = P Cᵀ (C P Cᵀ + V)⁻¹` (n×ny).
    pub m: DMatrix<f64>,
    /// Predictor gain `L = A M` (n×ny).
    pub l: DMatrix<f64>,
    /// Relative Riccati residual `‖P − RHS(P)‖_F / max(‖P‖_F, f64::MIN_POSITIVE)`.
    pub riccati_residual: f64,
    /// Spectral radius of the error dynamics `A − L C = A (I − M C)`.
    pub spectral_radius: f64,
}

/// Returns the stabilising solution `P` of `P = A P Aᵀ − A P Cᵀ (C P Cᵀ + V)⁻¹ C P Aᵀ + W`.
pub fn dare_filter(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    steady_state_gain(a, c, w, v).map(|gain| gain.p)
}

/// Returns the steady-state Kalman filter for `(A, C, W, V)`, verified to satisfy the DARE and to be stabilising.
pub fn steady_state_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<KalmanGain, RiccatiError> {
    validate(a, c, w, v)?;
    let w = symmetrize(w);
    let v = symmetrize(v);
    let v_chol = v.clone().cholesky().ok_or(RiccatiError::NotPositiveDefinite { matrix: "V" })?;

    // G = Cᵀ V⁻¹ C = (L⁻¹ C)ᵀ (L⁻¹ C) with V = L Lᵀ.
    let whitened_c = v_chol
        .l()
        .solve_lower_triangular(c)
        .expect("invariant: Cholesky factor of a positive definite V has a nonzero diagonal");
    let g = whitened_c.transpose() * &whitened_c;
    let a_hat = a.transpose();

    // SDA started from W converges to the stabilising solution whenever every
    // unstable mode is excited by W (the usual case, and always if W > 0).
    if let Ok(p) = structured_doubling(&a_hat, &g, &w) {
        let first_attempt = verified_gain(a, c, &w, &v, p.clone());
        // SDA can stop short of round-off: slow, lightly observed modes
        // (eigenvalues within 1e-5 of the unit circle) leave a residual of
        // ~1e-9, two chained integrators (a disturbance and its rate) one
        // above the acceptance bound. Newton steps from its gain, when that
        // gain is stabilising, polish it; keep whichever is better.
        let polish = match &first_attempt {
            Ok(gain) => gain.riccati_residual > REFINE_ABOVE_RESIDUAL,
            Err(e) => matches!(e, RiccatiError::InaccurateSolution { .. }),
        };
        if polish {
            let refined = measurement_gain(c, &v, &p)
                .map(|m| newton_hewer(a, c, &w, &v, a * m).and_then(|p| verified_gain(a, c, &w, &v, p)));
            if let Some(Ok(refined)) = refined {
                if first_attempt.as_ref().map_or(true, |gain| refined.riccati_residual < gain.riccati_residual) {
                    return Ok(refined);
                }
            }
        }
        if first_attempt.is_ok() {
            return first_attempt;
        }
    }

    // Otherwise an unstable mode may be hidden from W (SDA then settles on a
    // non-stabilising solution). With W + δI every mode is excited, so if (A, C)
    // is detectable SDA yields a stabilising gain; Newton's method (Hewer) from
    // that gain converges to the stabilising solution of the original equation.
    // Any δ > 0 works; one of the size of the data keeps the problem well scaled.
    let delta = w.norm().max(v.norm());
    let n = a.nrows();
    let regularised_w = &w + DMatrix::identity(n, n) * delta;
    let regularised =
        structured_doubling(&a_hat, &g, &regularised_w).and_then(|p| verified_gain(a, c, &regularised_w, &v, p))?;
    let p = newton_hewer(a, c, &w, &v, regularised.l)?;
    verified_gain(a, c, &w, &v, p)
}

/// Computes the gains for a candidate `P` and checks its residual and that `A − L C` is stable.
fn verified_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
    p: DMatrix<f64>,
) -> Result<KalmanGain, RiccatiError> {
    let n = a.nrows();
    let m = measurement_gain(c, v, &p).ok_or(RiccatiError::InaccurateSolution { relative_residual: f64::INFINITY })?;
    let l = a * &m;

    let rhs = a * (&p - &m * c * &p) * a.transpose() + w;
    let riccati_residual = (&p - &rhs).norm() / p.norm().max(f64::MIN_POSITIVE);
    if riccati_residual.is_nan() || riccati_residual > MAX_RELATIVE_RESIDUAL {
        return Err(RiccatiError::InaccurateSolution { relative_residual: riccati_residual });
    }

    let error_dynamics = a * (DMatrix::identity(n, n) - &m * c);
    let rho = spectral_radius(&error_dynamics);
    // spectral_radius returns +∞, never NaN, when it cannot decide.
    if rho > 1.0 - STABILITY_MARGIN {
        return Err(RiccatiError::NotStabilizing { spectral_radius: rho });
    }

    Ok(KalmanGain { p, m, l, riccati_residual, spectral_radius: rho })
}

/// Diagonal similarity D⁻¹ M D with power-of-two entries that equalises row
/// and column norms (the EISPACK `balanc` iteration without permutations).
fn balance(m: &DMatrix<f64>) -> DMatrix<f64> {
    const RADIX: f64 = 2.0;
    let n = m.nrows();
    let mut b = m.clone();
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&j| j != i).map(|j| b[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| b[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (mut c_scaled, mut f) = (c, 1.0);
            let s = c + r;
            while c_scaled < r / RADIX {
                f *= RADIX;
                c_scaled *= RADIX * RADIX;
            }
            while c_scaled >= r * RADIX {
                f /= RADIX;
                c_scaled /= RADIX * RADIX;
            }
            if (c_scaled + r) / f < 0.95 * s {
                converged = false;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    b
}

/// Returns `M = P Cᵀ (C P Cᵀ + V)⁻¹`, or `None` if `C P Cᵀ + V` is not positive definite.
fn measurement_gain(c: &DMatrix<f64>, v: &DMatrix<f64>, p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let innovation_cov = symmetrize(&(c * p * c.transpose() + v));
    let chol = innovation_cov.cholesky()?;
    Some(chol.solve(&(c * p)).transpose())
}

/// Newton's method for the filter DARE (Hewer, 1971) from a stabilising predictor gain `L₀`.
///
/// Each step solves the Lyapunov equation `P = F P Fᵀ + W + L V Lᵀ` with
/// `F = A − L C` and updates `L = A P Cᵀ (C P Cᵀ + V)⁻¹`; every iterate stays
/// stabilising and `P` decreases monotonically and quadratically to the
/// stabilising solution.
fn newton_hewer(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
    mut l: DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let mut previous: Option<DMatrix<f64>> = None;
    let mut relative_change = f64::INFINITY;
    for iteration in 1..=MAX_NEWTON_ITERATIONS {
        let f = a - &l * c;
        let q = w + &l * v * l.transpose();
        let p = lyapunov_doubling(&f, &q).ok_or(RiccatiError::Diverged { method: "Newton-Hewer", iteration })?;
        if let Some(previous) = &previous {
            let change = (&p - previous).norm();
            let size = p.norm();
            relative_change = if size > 0.0 { change / size } else { change };
            if change <= CONVERGENCE_TOLERANCE * size {
                return Ok(p);
            }
        }
        let m = measurement_gain(c, v, &p).ok_or(RiccatiError::Diverged { method: "Newton-Hewer", iteration })?;
        l = a * m;
        previous = Some(p);
    }
    Err(RiccatiError::NotConverged { method: "Newton-Hewer", iterations: MAX_NEWTON_ITERATIONS, relative_change })
}

/// Solves `X = F X Fᵀ + Q` for Schur-stable `F` by squared Smith doubling, `X = Σ Fⁱ Q Fⁱᵀ`.
///
/// Returns `None` if the sum does not settle within [`MAX_SDA_ITERATIONS`]
/// doublings or overflows (`F` not stable).
fn lyapunov_doubling(f: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut f_k = f.clone();
    let mut x = symmetrize(q);
    for _ in 0..MAX_SDA_ITERATIONS {
        let increment = &f_k * &x * f_k.transpose();
        let change = increment.norm();
        x = symmetrize(&(&x + increment));
        let size = x.norm();
        if !(change.is_finite() && size.is_finite()) {
            return None;
        }
        if change <= CONVERGENCE_TOLERANCE * size {
            return Some(x);
        }
        f_k = &f_k * &f_k;
    }
    None
}

/// SDA for `X = Âᵀ X (I + G X)⁻¹ Â + H`; returns the limit of `H_k`.
///
/// ```text
/// W_k     = I + G_k H_k
/// Â_{k+1} = Â_k W_k⁻¹ Â_k
/// G_{k+1} = G_k + Â_k W_k⁻¹ G_k Â_kᵀ
/// H_{k+1} = H_k + Â_kᵀ H_k W_k⁻¹ Â_k
/// ```
fn structured_doubling(a_hat: &DMatrix<f64>, g: &DMatrix<f64>, h: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a_hat.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let mut a_k = a_hat.clone();
    let mut g_k = g.clone();
    let mut h_k = h.clone();
    let mut relative_change = f64::INFINITY;
    for iteration in 1..=MAX_SDA_ITERATIONS {
        let lu = (&identity + &g_k * &h_k).lu();
        let (Some(w_inv_a), Some(w_inv_g)) = (lu.solve(&a_k), lu.solve(&g_k)) else {
            return Err(RiccatiError::Diverged { method: "structured doubling", iteration });
        };
        let h_next = symmetrize(&(&h_k + a_k.transpose() * &h_k * &w_inv_a));
        let g_next = symmetrize(&(&g_k + &a_k * w_inv_g * a_k.transpose()));
        let a_next = &a_k * w_inv_a;
        if [&h_next, &g_next, &a_next].iter().any(|m| m.iter().any(|x| !x.is_finite())) {
            return Err(RiccatiError::Diverged { method: "structured doubling", iteration });
        }
        let change = (&h_next - &h_k).norm();
        let size = h_next.norm();
        // Entries near f64::MAX overflow the Frobenius norm before they overflow themselves.
        if !(change.is_finite() && size.is_finite()) {
            return Err(RiccatiError::Diverged { method: "structured doubling", iteration });
        }
        relative_change = if size > 0.0 { change / size } else { change };
        h_k = h_next;
        if change <= CONVERGENCE_TOLERANCE * size {
            return Ok(h_k);
        }
        a_k = a_next;
        g_k = g_next;
    }
    Err(RiccatiError::NotConverged { method: "structured doubling", iterations: MAX_SDA_ITERATIONS, relative_change })
}

/// Returns the spectral radius `max |λᵢ(M)|` of a square matrix.
///
/// Returns `0.0` for an empty matrix and `f64::INFINITY` when it cannot be
/// determined — non-square input, any NaN or infinite entry, or a Schur
/// iteration that does not converge — so a stability test `ρ < 1` fails closed.
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    if !m.is_square() || m.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    if m.nrows() == 0 {
        return 0.0;
    }
    // Engine models mix rpm, K and mil: balance first (a similarity, so the
    // eigenvalues are unchanged), then retry with a looser tolerance if the
    // QR iteration still stalls on clustered eigenvalues near 1.
    let balanced = balance(m);
    let Some(schur) = Schur::try_new(balanced.clone(), f64::EPSILON, EIGEN_MAX_ITERATIONS)
        .or_else(|| Schur::try_new(balanced, 64.0 * f64::EPSILON, EIGEN_MAX_ITERATIONS))
    else {
        return f64::INFINITY;
    };
    let moduli: Vec<f64> = schur.complex_eigenvalues().iter().map(|z| z.norm()).collect();
    // f64::max would silently skip a NaN modulus, so check before folding.
    if moduli.iter().all(|r| r.is_finite()) { moduli.into_iter().fold(0.0, f64::max) } else { f64::INFINITY }
}

/// Checks shapes, finiteness, symmetry and semidefiniteness of the DARE data.
fn validate(a: &DMatrix<f64>, c: &DMatrix<f64>, w: &DMatrix<f64>, v: &DMatrix<f64>) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let ny = c.nrows();
    if n == 0 {
        return Err(RiccatiError::Empty { what: "states" });
    }
    if ny == 0 {
        return Err(RiccatiError::Empty { what: "outputs" });
    }
    for (matrix, m, expected) in [("A", a, (n, n)), ("C", c, (ny, n)), ("W", w, (n, n)), ("V", v, (ny, ny))] {
        if m.shape() != expected {
            return Err(RiccatiError::Shape { matrix, expected, found: m.shape() });
        }
        if let Some(index) = m.iter().position(|x| !x.is_finite()) {
            return Err(RiccatiError::NonFinite { matrix, row: index % m.nrows(), col: index / m.nrows() });
        }
    }
    for (matrix, m) in [("W", w), ("V", v)] {
        let asymmetry = (m - m.transpose()).norm() / m.norm().max(f64::MIN_POSITIVE);
        if asymmetry > SYMMETRY_TOLERANCE {
            return Err(RiccatiError::NotSymmetric { matrix, asymmetry });
        }
    }
    let w_eigen = SymmetricEigen::try_new(symmetrize(w), f64::EPSILON, EIGEN_MAX_ITERATIONS)
        .ok_or(RiccatiError::EigenFailed { matrix: "W" })?;
    let min_eigenvalue = w_eigen.eigenvalues.min();
    let max_abs_eigenvalue = w_eigen.eigenvalues.amax();
    if min_eigenvalue < -SYMMETRY_TOLERANCE * max_abs_eigenvalue {
        return Err(RiccatiError::NotPositiveSemidefinite { matrix: "W", min_eigenvalue });
    }
    Ok(())
}

/// Returns `(M + Mᵀ) / 2`.
fn symmetrize(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn scalar(x: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, x)
    }

    /// Positive root of `c² P² + (v(1 − a²) − w c²) P − w v = 0`, the scalar filter DARE
    /// cleared of its denominator.
    fn scalar_dare(a: f64, c: f64, w: f64, v: f64) -> f64 {
        let linear = v * (1.0 - a * a) - w * c * c;
        (-linear + (linear * linear + 4.0 * c * c * w * v).sqrt()) / (2.0 * c * c)
    }

    /// Iterates the Riccati recursion `P ← A P Aᵀ − A P Cᵀ (C P Cᵀ + V)⁻¹ C P Aᵀ + W` from `P = W`.
    fn riccati_recursion(
        a: &DMatrix<f64>,
        c: &DMatrix<f64>,
        w: &DMatrix<f64>,
        v: &DMatrix<f64>,
    ) -> Option<DMatrix<f64>> {
        riccati_recursion_from(a, c, w, v, w.clone())
    }

    /// Iterates the Riccati recursion from `p0`.
    fn riccati_recursion_from(
        a: &DMatrix<f64>,
        c: &DMatrix<f64>,
        w: &DMatrix<f64>,
        v: &DMatrix<f64>,
        p0: DMatrix<f64>,
    ) -> Option<DMatrix<f64>> {
        let mut p = p0;
        for _ in 0..200_000 {
            let s = c * &p * c.transpose() + v;
            let s_inv = s.try_inverse()?;
            let next = a * &p * a.transpose() - a * &p * c.transpose() * s_inv * c * &p * a.transpose() + w;
            let next = (&next + next.transpose()) * 0.5;
            let change = (&next - &p).norm();
            p = next;
            if change <= 1e-13 * p.norm() {
                return Some(p);
            }
        }
        None
    }

    #[test]
    fn scalar_matches_closed_form() {
        // (a, c, w, v): stable, integrator, unstable, unstable without process noise.
        for &(a, c, w, v) in &[
            (0.8, 1.0, 0.5, 2.0),
            (1.0, 2.0, 0.1, 0.3),
            (1.5, 0.7, 1.0, 1.0),
            (-2.0, 1.0, 0.0, 0.5),
            (0.3, 1.0, 0.0, 1.0),
        ] {
            let gain =
                steady_state_gain(&scalar(a), &scalar(c), &scalar(w), &scalar(v)).expect("scalar system is detectable");
            let p = scalar_dare(a, c, w, v);
            assert_relative_eq!(gain.p[(0, 0)], p, max_relative = 1e-12, epsilon = 1e-14);
            let m = p * c / (c * c * p + v);
            assert_relative_eq!(gain.m[(0, 0)], m, max_relative = 1e-12, epsilon = 1e-14);
            assert_relative_eq!(gain.l[(0, 0)], a * m, max_relative = 1e-12, epsilon = 1e-14);
            assert_relative_eq!(gain.spectral_radius, (a * (1.0 - m * c)).abs(), max_relative = 1e-12);
        }
        // Unstable without process noise: P = v (a² − 1) / c², an independent closed form.
        let p = dare_filter(&scalar(-2.0), &scalar(1.0), &scalar(0.0), &scalar(0.5)).expect("detectable");
        assert_relative_eq!(p[(0, 0)], 0.5 * 3.0, max_relative = 1e-12);
    }

    #[test]
    fn matches_riccati_recursion_on_fixed_systems() {
        // A lightly damped oscillator plus an output integrator, observed only through the integrator.
        let a = DMatrix::from_row_slice(3, 3, &[0.95, 0.2, 0.0, -0.2, 0.95, 0.0, 0.1, 0.05, 1.0]);
        let c = DMatrix::from_row_slice(1, 3, &[0.0, 0.0, 1.0]);
        let g = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.5, 0.0, 0.0, 0.3]);
        let w = &g * g.transpose();
        let v = scalar(0.04);
        let expected = riccati_recursion(&a, &c, &w, &v).expect("recursion converges");
        let gain = steady_state_gain(&a, &c, &w, &v).expect("detectable system");
        assert!((&gain.p - &expected).norm() <= 1e-10 * expected.norm());
        assert!(gain.spectral_radius < 1.0);
    }

    #[test]
    fn unstable_mode_hidden_from_w_still_gets_the_stabilising_solution() {
        // W excites only x2; x1 (eigenvalue 1.5) is unstable, seen by C, unexcited.
        // SDA from W (like the recursion from W) would stop at a non-stabilising
        // solution; the recursion from a positive definite P₀ reaches the stabilising one.
        let a = DMatrix::from_row_slice(2, 2, &[1.5, 0.0, 0.3, 0.5]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let w = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let v = scalar(0.2);
        let expected =
            riccati_recursion_from(&a, &c, &w, &v, DMatrix::identity(2, 2)).expect("recursion from P₀ > 0 converges");
        let gain = steady_state_gain(&a, &c, &w, &v).expect("detectable system");
        assert!((&gain.p - &expected).norm() <= 1e-10 * expected.norm(), "{} vs {}", gain.p, expected);
        assert!(gain.spectral_radius < 1.0);
        // The recursion from W itself goes elsewhere (proving the fallback was needed).
        let from_w = riccati_recursion(&a, &c, &w, &v).expect("converges");
        assert!((&from_w - &expected).norm() > 1e-3);
    }

    #[test]
    fn undetectable_unstable_mode_is_an_error() {
        // Mode 1.2 is unstable and C does not see it.
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.2]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let w = DMatrix::identity(2, 2);
        let v = scalar(1.0);
        let result = steady_state_gain(&a, &c, &w, &v);
        assert!(
            matches!(
                result,
                Err(RiccatiError::NotStabilizing { .. })
                    | Err(RiccatiError::Diverged { .. })
                    | Err(RiccatiError::NotConverged { .. })
            ),
            "{result:?}"
        );
        assert!(dare_filter(&a, &c, &w, &v).is_err());

        // Coupled, with y = x2 and x1 unstable (1.1):
        // x1 feeding x2 makes x1 visible in y (detectable, must succeed) ...
        let c = DMatrix::from_row_slice(1, 2, &[0.0, 1.0]);
        let a_visible = DMatrix::from_row_slice(2, 2, &[1.1, 0.0, 0.7, 0.5]);
        assert!(steady_state_gain(&a_visible, &c, &w, &v).is_ok());
        // ... while x2 feeding x1 leaves x1 invisible (undetectable, must fail).
        let a_hidden = DMatrix::from_row_slice(2, 2, &[1.1, 0.7, 0.0, 0.5]);
        assert!(steady_state_gain(&a_hidden, &c, &w, &v).is_err());
        // Also with a singular W that excites only the hidden mode.
        let w_hidden_only = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        assert!(steady_state_gain(&a_hidden, &c, &w_hidden_only, &v).is_err());
    }

    #[test]
    fn unexcited_unit_circle_mode_is_an_error() {
        // An observed integrator with no process noise: P → 0 on it, error dynamics keep eigenvalue 1.
        let result = steady_state_gain(&scalar(1.0), &scalar(1.0), &scalar(0.0), &scalar(1.0));
        assert!(result.is_err(), "{result:?}");
    }

    #[test]
    fn rejects_bad_data() {
        let a = DMatrix::identity(2, 2) * 0.5;
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let w = DMatrix::identity(2, 2);
        let v = scalar(1.0);
        assert!(matches!(
            steady_state_gain(&DMatrix::zeros(2, 3), &c, &w, &v),
            Err(RiccatiError::Shape { matrix: "A", .. })
        ));
        assert!(matches!(
            steady_state_gain(&a, &DMatrix::zeros(1, 3), &w, &v),
            Err(RiccatiError::Shape { matrix: "C", .. })
        ));
        assert!(matches!(
            steady_state_gain(&a, &c, &DMatrix::identity(3, 3), &v),
            Err(RiccatiError::Shape { matrix: "W", .. })
        ));
        assert!(matches!(
            steady_state_gain(&a, &c, &w, &DMatrix::identity(2, 2)),
            Err(RiccatiError::Shape { matrix: "V", .. })
        ));
        assert!(matches!(
            steady_state_gain(&a, &DMatrix::zeros(0, 2), &w, &DMatrix::zeros(0, 0)),
            Err(RiccatiError::Empty { what: "outputs" })
        ));
        let mut a_nan = a.clone();
        a_nan[(0, 1)] = f64::NAN;
        assert_eq!(steady_state_gain(&a_nan, &c, &w, &v), Err(RiccatiError::NonFinite { matrix: "A", row: 0, col: 1 }));
        assert!(matches!(
            steady_state_gain(&a, &c, &w, &scalar(0.0)),
            Err(RiccatiError::NotPositiveDefinite { matrix: "V" })
        ));
        assert!(matches!(
            steady_state_gain(&a, &c, &w, &scalar(-1.0)),
            Err(RiccatiError::NotPositiveDefinite { matrix: "V" })
        ));
        let w_indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -0.5]);
        assert!(matches!(
            steady_state_gain(&a, &c, &w_indefinite, &v),
            Err(RiccatiError::NotPositiveSemidefinite { matrix: "W", .. })
        ));
        let w_asymmetric = DMatrix::from_row_slice(2, 2, &[1.0, 0.3, 0.0, 1.0]);
        assert!(matches!(
            steady_state_gain(&a, &c, &w_asymmetric, &v),
            Err(RiccatiError::NotSymmetric { matrix: "W", .. })
        ));
    }

    #[test]
    fn spectral_radius_of_known_matrices() {
        // Rotation by 0.3 rad scaled by 0.9: eigenvalues 0.9·e^{±0.3i}.
        let (s, co) = 0.3f64.sin_cos();
        let rot = DMatrix::from_row_slice(2, 2, &[co, -s, s, co]) * 0.9;
        assert_relative_eq!(spectral_radius(&rot), 0.9, max_relative = 1e-14);
        // Triangular: eigenvalues on the diagonal, the largest in modulus is −3.
        let tri = DMatrix::from_row_slice(3, 3, &[1.0, 5.0, 7.0, 0.0, -3.0, 2.0, 0.0, 0.0, 0.5]);
        assert_relative_eq!(spectral_radius(&tri), 3.0, max_relative = 1e-14);
        // Companion matrix of (z − 0.5)(z² + 0.64): radius 0.8 from the complex pair.
        let companion = DMatrix::from_row_slice(3, 3, &[0.5, -0.64, 0.32, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        assert_relative_eq!(spectral_radius(&companion), 0.8, max_relative = 1e-12);
        assert_eq!(spectral_radius(&DMatrix::zeros(0, 0)), 0.0);
        assert_eq!(spectral_radius(&DMatrix::zeros(2, 3)), f64::INFINITY);
        let mut nan = DMatrix::identity(3, 3);
        nan[(2, 1)] = f64::NAN;
        assert_eq!(spectral_radius(&nan), f64::INFINITY);
    }

    /// Smallest PBH margin of a random system, an independent certificate that the
    /// DARE has a well-conditioned stabilising solution:
    /// detectability, `σ_min([λI − A; C])` over eigenvalues `|λ| ≥ 1 − 1e-3`, and
    /// excitation of near-unit-circle modes, `σ_min([λI − A, G])` over
    /// `||λ| − 1| ≤ 1e-3`, where `W = G Gᵀ`.
    fn pbh_margin(a: &DMatrix<f64>, c: &DMatrix<f64>, g: &DMatrix<f64>) -> f64 {
        use nalgebra::Complex;
        let n = a.nrows();
        let to_complex = |m: &DMatrix<f64>| m.map(|x| Complex::new(x, 0.0));
        let a_c = to_complex(a);
        let mut margin = f64::INFINITY;
        for lambda in a.complex_eigenvalues().iter() {
            let shifted = DMatrix::<Complex<f64>>::identity(n, n) * *lambda - &a_c;
            let sigma_min = |m: DMatrix<Complex<f64>>| {
                m.try_svd(false, false, f64::EPSILON, 10_000).map_or(0.0, |svd| svd.singular_values.min())
            };
            if lambda.norm() >= 1.0 - 1e-3 {
                let mut stacked = DMatrix::zeros(n + c.nrows(), n);
                stacked.view_mut((0, 0), (n, n)).copy_from(&shifted);
                stacked.view_mut((n, 0), (c.nrows(), n)).copy_from(&to_complex(c));
                margin = margin.min(sigma_min(stacked));
            }
            if (lambda.norm() - 1.0).abs() <= 1e-3 {
                let mut side = DMatrix::zeros(n, n + g.ncols());
                side.view_mut((0, 0), (n, n)).copy_from(&shifted);
                side.view_mut((0, n), (n, g.ncols())).copy_from(&to_complex(g));
                margin = margin.min(sigma_min(side));
            }
        }
        margin
    }

    /// A random system `(A, C, G, V)` with `W = G Gᵀ`: a random (possibly
    /// unstable) block `A_s` with `k ≤ 2` output integrators `y+ = y + C_s x`
    /// appended (eigenvalues exactly 1, as in the rate-based models), observed
    /// either through a random `C` or through the integrators only (`C = [0 I]`,
    /// the project's measurement). `G` has `r` random columns (`0 ≤ r ≤ n`, so
    /// `W` is usually singular) plus one column per integrator so every
    /// unit-circle mode is excited. `V` is random positive definite. Nearly
    /// undetectable draws are rejected by the caller with [`pbh_margin`].
    fn random_system() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        (2usize..=8, 1usize..=3, 0usize..=2, any::<bool>())
            .prop_flat_map(|(n, ny, integrators, observe_integrators_only)| {
                let integrators = integrators.min(n - 1);
                let integrators_only = observe_integrators_only && integrators > 0;
                // Independent integrators need at least as many outputs to be observable.
                let ny = if integrators_only { integrators } else { ny.max(integrators) };
                (
                    Just((n, ny, integrators, integrators_only)),
                    0..=n,
                    proptest::collection::vec(-1.0f64..1.0, n * n),
                    0.3f64..1.3,
                    proptest::collection::vec(-1.0f64..1.0, n * ny),
                    proptest::collection::vec(-1.0f64..1.0, n * n),
                    proptest::collection::vec(0.2f64..1.0, integrators),
                    proptest::collection::vec(-1.0f64..1.0, ny * ny),
                    0.01f64..1.0,
                )
            })
            .prop_map(
                |(
                    (n, ny, integrators, integrators_only),
                    rank,
                    a_raw,
                    scale,
                    c_raw,
                    g_raw,
                    integrator_noise,
                    v_raw,
                    v_shift,
                )| {
                    let dynamic = n - integrators;
                    let mut a = DMatrix::from_vec(n, n, a_raw);
                    // Scale the dynamic block to spectral radius ≈ `scale`, then make
                    // the last rows integrators.
                    let block = a.view((0, 0), (dynamic, dynamic)).into_owned();
                    let block = &block * (scale / block.norm().max(1e-3) * (dynamic as f64).sqrt());
                    a.view_mut((0, 0), (dynamic, dynamic)).copy_from(&block);
                    a.view_mut((0, dynamic), (dynamic, integrators)).fill(0.0);
                    a.view_mut((dynamic, dynamic), (integrators, integrators)).fill_with_identity();
                    let c = if integrators_only {
                        let mut c = DMatrix::zeros(ny, n);
                        c.view_mut((0, dynamic), (integrators, integrators)).fill_with_identity();
                        c
                    } else {
                        DMatrix::from_vec(ny, n, c_raw)
                    };
                    let mut g = DMatrix::zeros(n, rank + integrators);
                    g.view_mut((0, 0), (n, rank)).copy_from(&DMatrix::from_vec(n, n, g_raw).columns(0, rank));
                    for (i, sigma) in integrator_noise.iter().enumerate() {
                        g[(dynamic + i, rank + i)] = *sigma;
                    }
                    let v_root = DMatrix::from_vec(ny, ny, v_raw);
                    let v = &v_root * v_root.transpose() + DMatrix::identity(ny, ny) * v_shift;
                    (a, c, g, v)
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn random_detectable_systems_give_accurate_stabilising_gains((a, c, g, v) in random_system()) {
            prop_assume!(pbh_margin(&a, &c, &g) >= 1e-2);
            let w = &g * g.transpose();
            let gain = steady_state_gain(&a, &c, &w, &v).expect("detectable, unit-circle modes excited");
            // Residual recomputed here in the DARE's own form, not read from the struct.
            let p = &gain.p;
            let s = &c * p * c.transpose() + &v;
            let s_inv = s.clone().try_inverse().expect("C P Cᵀ + V is positive definite");
            let rhs = &a * p * a.transpose()
                - &a * p * c.transpose() * &s_inv * &c * p * a.transpose()
                + &w;
            let residual = (p - &rhs).norm() / p.norm().max(f64::MIN_POSITIVE);
            prop_assert!(residual <= 1e-9, "residual {residual}");
            prop_assert!((gain.riccati_residual - residual).abs() <= 1e-9);
            let m = p * c.transpose() * &s_inv;
            prop_assert!((&gain.m - &m).norm() <= 1e-9 * m.norm().max(1.0));
            prop_assert!((&gain.l - &a * &m).norm() <= 1e-9 * (&a * &m).norm().max(1.0));
            // P is a covariance.
            prop_assert!((p - p.transpose()).norm() <= 1e-12 * p.norm());
            let p_min = p.clone().symmetric_eigen().eigenvalues.min();
            prop_assert!(p_min >= -1e-9 * p.norm(), "P has eigenvalue {p_min}");
            // Error dynamics are stable; the radius is cross-checked against
            // Gelfand's formula ρ = lim ‖Fᴺ‖^(1/N) ≥ ρ, with N = 2¹⁰ by repeated
            // normalised squaring (so nothing under- or overflows).
            let f = &a - &gain.l * &c;
            prop_assert!(gain.spectral_radius < 1.0);
            let mut log_norm = 0.0;
            let mut f_power = f.clone();
            for _ in 0..10 {
                f_power = &f_power * &f_power;
                let size = f_power.norm();
                if size == 0.0 {
                    log_norm = f64::NEG_INFINITY;
                    break;
                }
                log_norm = 2.0 * log_norm + size.ln();
                f_power /= size;
            }
            let gelfand = (log_norm / 1024.0).exp();
            prop_assert!(gain.spectral_radius <= gelfand * (1.0 + 1e-9) + 1e-6,
                "Schur {} above Gelfand {gelfand}", gain.spectral_radius);
            prop_assert!(gelfand <= gain.spectral_radius + 0.05,
                "Gelfand {gelfand} vs Schur {}", gain.spectral_radius);
        }

        #[test]
        fn sda_matches_plain_riccati_recursion((a, c, g, v) in random_system()) {
            prop_assume!(pbh_margin(&a, &c, &g) >= 1e-2);
            let w = &g * g.transpose();
            let gain = steady_state_gain(&a, &c, &w, &v).expect("detectable, unit-circle modes excited");
            // From P₀ > 0 the recursion reaches the stabilising solution even when
            // W hides an unstable mode (from P₀ = W it would not).
            let p0 = &w + DMatrix::identity(a.nrows(), a.nrows());
            if let Some(expected) = riccati_recursion_from(&a, &c, &w, &v, p0) {
                prop_assert!((&gain.p - &expected).norm() <= 1e-8 * expected.norm().max(1e-12),
                    "SDA {} vs recursion {}", gain.p, expected);
            } else {
                // Only slow closed loops may fail to converge in 200 000 steps.
                prop_assert!(gain.spectral_radius > 0.999);
            }
        }
    }
}
