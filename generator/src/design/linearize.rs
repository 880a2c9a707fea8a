//! Jacobian linearisation of the design model at an equilibrium (paper eq. 2):
//! A = ∂f/∂x, B1 = ∂f/∂u, B2 = ∂f/∂v, C = ∂g/∂x, D1 = ∂g/∂u, D2 = ∂g/∂v by
//! central differences, each variable stepped by 1e-6 of its magnitude (or
//! of its natural scale when it is near zero).

use crate::plant::{DesignModel, Equilibrium};
use nalgebra::{DMatrix, DVector};

/// A linearisation point and its Jacobians.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LinearPoint {
    /// PLA of the trim [%] (= v0).
    pub pla_pct: f64,
    /// Equilibrium state x0, input u0 = UACT [mil], outputs y0.
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub x0: DVector<f64>,
    pub u0: f64,
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub y0: DVector<f64>,
    /// Jacobians (n×n, n×1, n×1, ny×n, ny×1, ny×1).
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub a: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub b1: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub b2: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub c: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub d1: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub d2: DMatrix<f64>,
    /// Scaled residual of the trim [1/s].
    pub trim_residual: f64,
}

/// Jacobians with a relative step `rel` (1e-6 for the tables; other values
/// are used to estimate the truncation error).
pub fn jacobians(model: &dyn DesignModel, x0: &[f64], u0: f64, v0: f64, rel: f64) -> [DMatrix<f64>; 6] {
    let n = x0.len();
    let ny = model.outputs(x0, u0, v0).len();
    let scales = model.state_scales();
    let step = |value: f64, scale: f64| rel * value.abs().max(1e-3 * scale);
    let fx = |x: &[f64], u: f64, v: f64| (model.derivatives(x, u, v), model.outputs(x, u, v));
    let column = |dx: &dyn Fn(f64) -> (Vec<f64>, Vec<f64>), h: f64| {
        let ((fp, gp), (fm, gm)) = (dx(h), dx(-h));
        let df: Vec<f64> = fp.iter().zip(&fm).map(|(p, m)| (p - m) / (2.0 * h)).collect();
        let dg: Vec<f64> = gp.iter().zip(&gm).map(|(p, m)| (p - m) / (2.0 * h)).collect();
        (df, dg)
    };
    let mut a = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(ny, n);
    for j in 0..n {
        let h = step(x0[j], scales[j]);
        let (df, dg) = column(
            &|h| {
                let mut x = x0.to_vec();
                x[j] += h;
                fx(&x, u0, v0)
            },
            h,
        );
        a.set_column(j, &DVector::from_vec(df));
        c.set_column(j, &DVector::from_vec(dg));
    }
    let (df, dg) = column(&|h| fx(x0, u0 + h, v0), step(u0, 100.0));
    let (b1, d1) = (DMatrix::from_vec(n, 1, df), DMatrix::from_vec(ny, 1, dg));
    let (df, dg) = column(&|h| fx(x0, u0, v0 + h), step(v0, 100.0));
    let (b2, d2) = (DMatrix::from_vec(n, 1, df), DMatrix::from_vec(ny, 1, dg));
    [a, b1, b2, c, d1, d2]
}

/// Linearise the design model at its equilibrium at `pla_pct`, with the actuator held at `u0` [mil].
pub fn linearize(model: &dyn DesignModel, equilibrium: &Equilibrium, pla_pct: f64, u0: f64) -> LinearPoint {
    let x0 = equilibrium.state.clone();
    let y0 = model.outputs(&x0, u0, pla_pct);
    let [a, b1, b2, c, d1, d2] = jacobians(model, &x0, u0, pla_pct, 1e-6);
    LinearPoint {
        pla_pct,
        x0: DVector::from_vec(x0),
        u0,
        y0: DVector::from_row_slice(&y0),
        a,
        b1,
        b2,
        c,
        d1,
        d2,
        trim_residual: equilibrium.residual,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::plant::Plant;

    #[test]
    fn jacobians_agree_across_step_sizes() {
        // Richardson-style check: halving the step changes nothing beyond round-off
        let plant = Plant::load(&Config::default()).unwrap();
        let m = plant.design_model().unwrap();
        let m = m.as_ref();
        for pla in [0.0, 50.0, 100.0] {
            let x0 = DesignModel::equilibrium(&m, pla, 50.0).unwrap().state;
            let j1 = jacobians(&m, &x0, 50.0, pla, 1e-5);
            let j2 = jacobians(&m, &x0, 50.0, pla, 1e-6);
            for (p, q) in j1.iter().zip(&j2) {
                let scale = q.amax().max(1e-12);
                assert!((p - q).amax() <= 1e-5 * scale, "PLA {pla}: {} vs scale {scale}", (p - q).amax());
            }
        }
    }

    #[test]
    fn actuator_block_is_the_paper_reduced_model() {
        let plant = Plant::load(&Config::default()).unwrap();
        let m = plant.design_model().unwrap();
        let m = m.as_ref();
        let lp = linearize(&m, &DesignModel::equilibrium(&m, 50.0, 50.0).unwrap(), 50.0, 50.0);
        let n = lp.a.nrows();
        let act = lp.a.view((n - 3, n - 3), (3, 3)).clone_owned();
        // characteristic polynomial of the actuator block: poles 1.424, 4.035, 223.2
        let eig = act.eigenvalues().unwrap();
        let mut e: Vec<f64> = eig.iter().map(|v| -v).collect();
        e.sort_by(f64::total_cmp);
        for (got, want) in e.iter().zip([1.424, 4.035, 223.2]) {
            assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        }
        // XACT and UACT outputs: XACT reads the last state, UACT is the input
        assert!((lp.c[(4, n - 1)] - 1.0).abs() < 1e-9 && (lp.d1[(5, 0)] - 1.0).abs() < 1e-9);
        // CLR falls one-for-one with XACT
        assert!((lp.c[(3, n - 1)] + 1.0).abs() < 1e-9);
    }

    #[test]
    fn linear_model_predicts_a_small_step_of_the_nonlinear_model() {
        // independent check: integrate the nonlinear modelled engine for a
        // small PLA step and compare with the linear model's response
        let plant = Plant::load(&Config::default()).unwrap();
        let m = plant.design_model().unwrap();
        let m = m.as_ref();
        let lp = linearize(&m, &DesignModel::equilibrium(&m, 50.0, 50.0).unwrap(), 50.0, 50.0);
        let dv = 0.05; // % PLA
        let (h, steps) = (1e-3, 2000);
        let mut x = lp.x0.as_slice().to_vec();
        let mut dx = DVector::zeros(x.len());
        for _ in 0..steps {
            // RK4 on both
            let f = |x: &[f64]| DVector::from_vec(m.derivatives(x, 50.0, 50.0 + dv));
            let k1 = f(&x);
            let add = |x: &[f64], k: &DVector<f64>, s: f64| {
                x.iter().zip(k.iter()).map(|(a, b)| a + s * b).collect::<Vec<_>>()
            };
            let k2 = f(&add(&x, &k1, 0.5 * h));
            let k3 = f(&add(&x, &k2, 0.5 * h));
            let k4 = f(&add(&x, &k3, h));
            x = add(&x, &((k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0), h);
            let g = |d: &DVector<f64>| &lp.a * d + &lp.b2 * dv;
            let l1 = g(&dx);
            let l2 = g(&(&dx + &l1 * (0.5 * h)));
            let l3 = g(&(&dx + &l2 * (0.5 * h)));
            let l4 = g(&(&dx + &l3 * h));
            dx += (l1 + 2.0 * l2 + 2.0 * l3 + l4) * (h / 6.0);
        }
        let y_nl = m.outputs(&x, 50.0, 50.0 + dv);
        let y_lin = &lp.y0 + &lp.c * &dx + &lp.d2 * dv;
        for i in [0, 1, 2, 3] {
            let change = y_nl[i] - lp.y0[i];
            assert!(change.abs() > 0.0);
            assert!(
                (y_lin[i] - y_nl[i]).abs() <= 0.01 * change.abs(),
                "output {i}: linear {} vs nonlinear {}",
                y_lin[i],
                y_nl[i]
            );
        }
    }
}
