//! Zero-order-hold discretisation of a continuous linear model.
//!
//! The controller samples every `ts_s` seconds and holds its command constant in
//! between (a zero-order hold), so the exact discrete model of
//! `ẋ = A x + B u` over one sample is
//!
//! ```text
//! x[k+1] = Ad x[k] + Bd u[k],   Ad = exp(A·Ts),   Bd = ∫₀^Ts exp(A·τ) dτ · B.
//! ```
//!
//! Both come out of one matrix exponential of the augmented matrix (Van Loan's
//! block identity)
//!
//! ```text
//! exp([[A, B], [0, 0]]·Ts) = [[Ad, Bd], [0, I]],
//! ```
//!
//! which, unlike the textbook `Bd = A⁻¹(Ad − I)B`, needs no inverse of `A`, so it
//! is exact for singular `A` (the rate-based models carry output integrators).

use nalgebra::DMatrix;

/// Largest accepted induced 1-norm of the augmented matrix `[[A, B], [0, 0]]·Ts`.
///
/// The scaling-and-squaring exponential takes `≈ log2(norm)` squarings and
/// forms powers up to the 10th of the matrix to choose that count; far beyond this
/// bound those powers overflow and the step count becomes meaningless. A norm of
/// 1e6 already means the sample time is a million times the fastest time constant,
/// which no sampled-data controller uses.
pub const MAX_STEP_NORM: f64 = 1.0e6;

/// Why a zero-order-hold discretisation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscretizeError {
    /// `A` has no rows: a model needs at least one state.
    #[error("zero-order hold: A has no states")]
    EmptyState,
    /// `A` is not square.
    #[error("zero-order hold: A must be square, got {rows}x{cols}")]
    NotSquare {
        /// Rows of `A`.
        rows: usize,
        /// Columns of `A`.
        cols: usize,
    },
    /// `B` does not have one row per state.
    #[error("zero-order hold: B must have one row per state ({states}), got {b_rows} rows")]
    InputRowMismatch {
        /// Number of states (rows of `A`).
        states: usize,
        /// Rows of `B`.
        b_rows: usize,
    },
    /// An entry of `A` or `B` is NaN or infinite.
    #[error("zero-order hold: {matrix}[{row},{col}] = {value} is not finite")]
    NonFiniteEntry {
        /// `"A"` or `"B"`.
        matrix: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// The sample time is not a finite positive number of seconds.
    #[error("zero-order hold: sample time must be finite and > 0 s, got {ts_s} s")]
    InvalidSampleTime {
        /// The sample time that was given, in seconds.
        ts_s: f64,
    },
    /// `‖[[A, B], [0, 0]]·Ts‖₁` exceeds [`MAX_STEP_NORM`].
    #[error(
        "zero-order hold: ‖[A B; 0 0]·Ts‖₁ = {norm:e} exceeds {limit:e}; \
         the sample time is far longer than the model's fastest dynamics"
    )]
    StepTooLarge {
        /// The induced 1-norm of the scaled augmented matrix.
        norm: f64,
        /// The accepted maximum.
        limit: f64,
    },
    /// The exponential overflowed (an unstable mode grows past `f64::MAX` in one sample).
    #[error("zero-order hold: exp(A·Ts) overflowed (a mode grows beyond f64 range in one sample)")]
    NonFiniteResult,
}

/// Returns `(Ad, Bd)`, the zero-order-hold discretisation of `ẋ = A x + B u` with sample time `ts_s` seconds.
///
/// `B` may have zero columns (then `Bd` has zero columns too).
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, ts_s: f64) -> Result<(DMatrix<f64>, DMatrix<f64>), DiscretizeError> {
    let n = a.nrows();
    if n == 0 {
        return Err(DiscretizeError::EmptyState);
    }
    if a.ncols() != n {
        return Err(DiscretizeError::NotSquare { rows: n, cols: a.ncols() });
    }
    if b.nrows() != n {
        return Err(DiscretizeError::InputRowMismatch { states: n, b_rows: b.nrows() });
    }
    check_finite("A", a)?;
    check_finite("B", b)?;
    if !(ts_s.is_finite() && ts_s > 0.0) {
        return Err(DiscretizeError::InvalidSampleTime { ts_s });
    }

    let nu = b.ncols();
    let mut augmented = DMatrix::<f64>::zeros(n + nu, n + nu);
    augmented.view_mut((0, 0), (n, n)).copy_from(&(a * ts_s));
    augmented.view_mut((0, n), (n, nu)).copy_from(&(b * ts_s));

    let norm = augmented.one_norm();
    if !norm.is_finite() || norm > MAX_STEP_NORM {
        return Err(DiscretizeError::StepTooLarge { norm, limit: MAX_STEP_NORM });
    }

    let exponential = augmented.exp();
    if exponential.iter().any(|x| !x.is_finite()) {
        return Err(DiscretizeError::NonFiniteResult);
    }
    let ad = exponential.view((0, 0), (n, n)).into_owned();
    let bd = exponential.view((0, n), (n, nu)).into_owned();
    Ok((ad, bd))
}

/// Returns the first non-finite entry of `m` as an error.
fn check_finite(name: &'static str, m: &DMatrix<f64>) -> Result<(), DiscretizeError> {
    for col in 0..m.ncols() {
        for row in 0..m.nrows() {
            let value = m[(row, col)];
            if !value.is_finite() {
                return Err(DiscretizeError::NonFiniteEntry { matrix: name, row, col, value });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::DVector;
    use proptest::prelude::*;

    /// Integrates `ẋ = A x + B u` (constant `u`) from `x0` over `ts_s` with `steps` classical RK4 steps.
    fn rk4(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        x0: &DVector<f64>,
        u: &DVector<f64>,
        ts_s: f64,
        steps: usize,
    ) -> DVector<f64> {
        let h = ts_s / steps as f64;
        let bu = b * u;
        let f = |x: &DVector<f64>| a * x + &bu;
        let mut x = x0.clone();
        for _ in 0..steps {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    fn relative_error(found: &DMatrix<f64>, expected: &DMatrix<f64>) -> f64 {
        (found - expected).norm() / expected.norm().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn first_order_lag_matches_closed_form() {
        for &(tau_s, b, ts_s) in &[(0.5, 2.0, 0.02), (3.0, -1.5, 0.1), (0.01, 1.0, 0.05)] {
            let (ad, bd) = zoh(&DMatrix::from_element(1, 1, -1.0 / tau_s), &DMatrix::from_element(1, 1, b), ts_s)
                .expect("valid first-order model");
            let decay = (-ts_s / tau_s).exp();
            assert_relative_eq!(ad[(0, 0)], decay, max_relative = 1e-13);
            assert_relative_eq!(bd[(0, 0)], tau_s * (1.0 - decay) * b, max_relative = 1e-12);
        }
    }

    #[test]
    fn double_integrator_is_exact_although_a_is_singular() {
        let ts_s = 0.3;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, ts_s).expect("valid double integrator");
        let ad_expected = DMatrix::from_row_slice(2, 2, &[1.0, ts_s, 0.0, 1.0]);
        let bd_expected = DMatrix::from_row_slice(2, 1, &[ts_s * ts_s / 2.0, ts_s]);
        assert_relative_eq!(ad, ad_expected, epsilon = 1e-15);
        assert_relative_eq!(bd, bd_expected, epsilon = 1e-15);
    }

    #[test]
    fn no_inputs_gives_empty_bd() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
        let (ad, bd) = zoh(&a, &DMatrix::zeros(2, 0), 0.5).expect("valid model");
        assert_eq!(bd.shape(), (2, 0));
        assert_relative_eq!(ad[(0, 0)], (-0.5f64).exp(), max_relative = 1e-14);
        assert_relative_eq!(ad[(1, 1)], (-1.0f64).exp(), max_relative = 1e-14);
    }

    #[test]
    fn rejects_bad_inputs() {
        let a = DMatrix::from_element(2, 2, -1.0);
        let b = DMatrix::from_element(2, 1, 1.0);
        assert_eq!(zoh(&DMatrix::zeros(0, 0), &DMatrix::zeros(0, 1), 0.1), Err(DiscretizeError::EmptyState));
        assert_eq!(zoh(&DMatrix::zeros(2, 3), &b, 0.1), Err(DiscretizeError::NotSquare { rows: 2, cols: 3 }));
        assert_eq!(
            zoh(&a, &DMatrix::zeros(3, 1), 0.1),
            Err(DiscretizeError::InputRowMismatch { states: 2, b_rows: 3 })
        );
        for ts_s in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(zoh(&a, &b, ts_s), Err(DiscretizeError::InvalidSampleTime { .. })));
        }
        let mut a_nan = a.clone();
        a_nan[(1, 0)] = f64::NAN;
        assert!(matches!(
            zoh(&a_nan, &b, 0.1),
            Err(DiscretizeError::NonFiniteEntry { matrix: "A", row: 1, col: 0, .. })
        ));
        let mut b_inf = b.clone();
        b_inf[(1, 0)] = f64::NEG_INFINITY;
        assert!(matches!(
            zoh(&a, &b_inf, 0.1),
            Err(DiscretizeError::NonFiniteEntry { matrix: "B", row: 1, col: 0, .. })
        ));
        // Huge norms would make the exponential's squaring count run away.
        assert!(matches!(zoh(&(a.clone() * 1e300), &b, 1.0), Err(DiscretizeError::StepTooLarge { .. })));
        // A mode growing like e^800 in one sample overflows f64.
        assert_eq!(
            zoh(&DMatrix::from_element(1, 1, 800.0), &DMatrix::zeros(1, 0), 1.0),
            Err(DiscretizeError::NonFiniteResult)
        );
    }

    #[test]
    fn errors_display_their_numbers() {
        let text = DiscretizeError::InvalidSampleTime { ts_s: -0.5 }.to_string();
        assert!(text.contains("-0.5"), "{text}");
    }

    /// A random stable `A` (negative-definite symmetric part plus a skew part, so
    /// non-normal in general), optionally followed by output integrators
    /// `ẏ = C x` that make `A` singular, and a random `B`, `Ts`.
    fn stable_model() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, f64)> {
        (2usize..=6, 1usize..=3)
            .prop_flat_map(|(n, nu)| {
                (
                    Just(n),
                    Just(nu),
                    0..=(n - 1).min(2),
                    proptest::collection::vec(-1.0f64..1.0, n * n),
                    proptest::collection::vec(-2.0f64..2.0, n * n),
                    proptest::collection::vec(-1.0f64..1.0, n * n),
                    proptest::collection::vec(-2.0f64..2.0, n * nu),
                    0.05f64..0.5,
                    0.005f64..1.0,
                )
            })
            .prop_map(|(n, nu, integrators, s, k, c, b, shift, ts_s)| {
                let dynamic = n - integrators;
                let s = DMatrix::from_vec(dynamic, dynamic, s[..dynamic * dynamic].to_vec());
                let k = DMatrix::from_vec(dynamic, dynamic, k[..dynamic * dynamic].to_vec());
                let stable = -(&s * s.transpose()) - DMatrix::identity(dynamic, dynamic) * shift + (&k - k.transpose());
                let mut a = DMatrix::zeros(n, n);
                a.view_mut((0, 0), (dynamic, dynamic)).copy_from(&stable);
                for i in 0..integrators {
                    for j in 0..dynamic {
                        a[(dynamic + i, j)] = c[i * n + j];
                    }
                }
                (a, DMatrix::from_vec(n, nu, b), ts_s)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn matches_rk4_integration((a, b, ts_s) in stable_model()) {
            let (ad, bd) = zoh(&a, &b, ts_s).expect("stable model discretises");
            let n = a.nrows();
            let nu = b.ncols();
            // RK4 error per step ~ (h‖A‖)^5: keep h‖A‖ ≤ 2e-3 so 1e-9 is met with room.
            let steps = ((ts_s * a.norm() / 2e-3).ceil() as usize).max(200);
            let mut ad_rk4 = DMatrix::zeros(n, n);
            for j in 0..n {
                let x0 = DVector::from_fn(n, |i, _| if i == j { 1.0 } else { 0.0 });
                ad_rk4.set_column(j, &rk4(&a, &b, &x0, &DVector::zeros(nu), ts_s, steps));
            }
            let mut bd_rk4 = DMatrix::zeros(n, nu);
            for j in 0..nu {
                let u = DVector::from_fn(nu, |i, _| if i == j { 1.0 } else { 0.0 });
                bd_rk4.set_column(j, &rk4(&a, &b, &DVector::zeros(n), &u, ts_s, steps));
            }
            prop_assert!(relative_error(&ad, &ad_rk4) <= 1e-9, "Ad error {}", relative_error(&ad, &ad_rk4));
            prop_assert!(relative_error(&bd, &bd_rk4) <= 1e-9, "Bd error {}", relative_error(&bd, &bd_rk4));
        }
    }
}
