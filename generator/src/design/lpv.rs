//! Discrete LPV models at the grid points: Jacobian LPV (paper eq. 2, the
//! baseline) and rate-based LPV (eq. 3–4), in one uniform affine form
//!
//!   z+ = A z + B_u u + B_v v + e,     y = C z + D_u u + D_v v + f
//!
//! so that the estimator and the predictor treat both alike.
//!
//! **R-LPV** — estimator state ξ = [ẋ (n); y + d (ny)]; inputs u = u' (rate of
//! UACT, mil/s) and v = v' (rate of PLA, %/s); continuous
//! ξ̇ = [[A, 0], [C, Λ]] ξ + [B1; D1] u' + [B2; D2] v' + [0; I] w_p,
//! y = [0 I] ξ (eq. 4: the output integrators double as the disturbance
//! states), discretised by zero-order hold; e = 0, D = 0, f = 0.
//!
//! **Jacobian LPV** — estimator state [x (n); d (ny)] in absolute
//! coordinates with one integrating output disturbance per output; inputs
//! u = UACT (mil), v = PLA (%); x+ = x0 + Ad(x − x0) + Bd1(u − u0) + Bd2(v − v0),
//! d+ = d, y = y0 + C(x − x0) + D1(u − u0) + D2(v − v0) + d. The equilibrium
//! state derivative is taken as zero (the paper's baseline).
//!
//! Measurement timing: y_k is measured before the new command, so the input
//! in the output equation is the command applied over the previous sample.
//! Prediction adds the last applied input (u'_{k−1} or u_{k−1}) as a state
//! ("velocity form"), so the decision variables are its increments and what
//! is held beyond the control horizon is the rate (R-LPV) or the command
//! (Jacobian), as in the paper's Fig. 7.

use crate::config::ModelKind;
use crate::design::discretize::{self, DiscretizeError};
use crate::design::interp::Grid;
use crate::design::linearize::LinearPoint;
use crate::design::predict::Stage;
use crate::plant::outputs::Outputs;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// A discrete model at one grid point (or interpolated between them).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiscreteModel {
    pub kind: ModelKind,
    /// Scheduling variable: equilibrium fan speed XN2 [rpm].
    pub rho_rpm: f64,
    /// Number of engine-model states n (the estimator has n + ny).
    pub n: usize,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub a: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub b_u: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub b_v: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub e: DVector<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub c: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub d_u: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_matrix")]
    pub d_v: DMatrix<f64>,
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub f: DVector<f64>,
}

fn block(rows: &[&[&DMatrix<f64>]]) -> DMatrix<f64> {
    let nr: usize = rows.iter().map(|r| r[0].nrows()).sum();
    let nc: usize = rows[0].iter().map(|m| m.ncols()).sum();
    let mut out = DMatrix::zeros(nr, nc);
    let mut r0 = 0;
    for row in rows {
        let mut c0 = 0;
        for m in row.iter() {
            out.view_mut((r0, c0), (m.nrows(), m.ncols())).copy_from(m);
            c0 += m.ncols();
        }
        r0 += row[0].nrows();
    }
    out
}

/// Continuous R-LPV matrices (eq. 4): (Ā, [B̄1 B̄2]).
pub fn rlpv_continuous(lp: &LinearPoint, leak_per_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, ny) = (lp.a.nrows(), lp.c.nrows());
    let lambda = DMatrix::from_diagonal_element(ny, ny, -leak_per_s);
    let a = block(&[&[&lp.a, &DMatrix::zeros(n, ny)], &[&lp.c, &lambda]]);
    let b = block(&[&[&lp.b1, &lp.b2], &[&lp.d1, &lp.d2]]);
    (a, b)
}

/// Discretise one linearisation point into the uniform form. With
/// `clearance_rate_state` the estimator gets one more state r, the rate of
/// the clearance disturbance [mil/s], held constant by the model (ṙ = 0) and
/// driving the clearance disturbance (ḋ_CLR = r): a ramp disturbance model,
/// so that an unmeasured load that keeps closing the gap is predicted to
/// keep closing it over the horizon instead of stopping where it is now.
pub fn discretize_point(
    kind: ModelKind,
    lp: &LinearPoint,
    outputs: &Outputs,
    ts_s: f64,
    leak_per_s: f64,
    clearance_rate_state: bool,
) -> Result<DiscreteModel, DiscretizeError> {
    let (n, ny) = (lp.a.nrows(), outputs.len());
    let nr = usize::from(clearance_rate_state);
    let nz = n + ny + nr;
    let rho_rpm = lp.y0[outputs.schedule];
    // the disturbance-rate column: r drives the clearance (disturbance) state
    let rate_column = |a: &mut DMatrix<f64>, gain: f64| {
        if nr == 1 {
            a[(n + outputs.clearance, n + ny)] = gain;
        }
    };
    match kind {
        ModelKind::Rlpv => {
            let (ac, bc) = rlpv_continuous(lp, leak_per_s);
            let mut ac = ac.resize(nz, nz, 0.0);
            rate_column(&mut ac, 1.0);
            let bc = bc.resize(nz, 2, 0.0);
            let (ad, bd) = discretize::zoh(&ac, &bc, ts_s)?;
            let c = block(&[&[&DMatrix::zeros(ny, n), &DMatrix::identity(ny, ny), &DMatrix::zeros(ny, nr)]]);
            Ok(DiscreteModel {
                kind,
                rho_rpm,
                n,
                a: ad,
                b_u: bd.columns(0, 1).into_owned(),
                b_v: bd.columns(1, 1).into_owned(),
                e: DVector::zeros(nz),
                c,
                d_u: DMatrix::zeros(ny, 1),
                d_v: DMatrix::zeros(ny, 1),
                f: DVector::zeros(ny),
            })
        }
        ModelKind::Jacobian => {
            let b = block(&[&[&lp.b1, &lp.b2]]);
            let (ad, bd) = discretize::zoh(&lp.a, &b, ts_s)?;
            let (bd1, bd2) = (bd.columns(0, 1).into_owned(), bd.columns(1, 1).into_owned());
            let a = block(&[&[&ad, &DMatrix::zeros(n, ny)], &[&DMatrix::zeros(ny, n), &DMatrix::identity(ny, ny)]]);
            // the rate state holds itself and integrates into d_CLR over the sample
            let mut a = a.resize(nz, nz, 0.0);
            if nr == 1 {
                a[(nz - 1, nz - 1)] = 1.0;
            }
            rate_column(&mut a, ts_s);
            let v0 = lp.pla_pct;
            let ex = (DMatrix::identity(n, n) - &ad) * &lp.x0 - &bd1 * lp.u0 - &bd2 * v0;
            let mut e = DVector::zeros(nz);
            e.rows_mut(0, n).copy_from(&ex);
            let c = block(&[&[&lp.c, &DMatrix::identity(ny, ny), &DMatrix::zeros(ny, nr)]]);
            let f = &lp.y0 - &lp.c * &lp.x0 - &lp.d1 * lp.u0 - &lp.d2 * v0;
            Ok(DiscreteModel {
                kind,
                rho_rpm,
                n,
                a,
                b_u: block(&[&[&bd1], &[&DMatrix::zeros(ny + nr, 1)]]),
                b_v: block(&[&[&bd2], &[&DMatrix::zeros(ny + nr, 1)]]),
                e,
                c,
                d_u: lp.d1.clone(),
                d_v: lp.d2.clone(),
                f,
            })
        }
    }
}

impl DiscreteModel {
    /// Estimator state dimension n + ny (+ 1 with the clearance-rate state).
    pub fn nz(&self) -> usize {
        self.a.nrows()
    }

    /// Linear interpolation of every matrix in rho (clamped outside the grid).
    pub fn interpolate(grid: &Grid, points: &[DiscreteModel], rho_rpm: f64) -> DiscreteModel {
        let s = grid.locate(rho_rpm);
        DiscreteModel::between(&points[s.index], &points[(s.index + 1).min(points.len() - 1)], s.weight)
    }

    /// (1 − w)·p + w·q for every matrix.
    pub fn between(p: &DiscreteModel, q: &DiscreteModel, w: f64) -> DiscreteModel {
        let mix_m = |a: &DMatrix<f64>, b: &DMatrix<f64>| a * (1.0 - w) + b * w;
        let mix_v = |a: &DVector<f64>, b: &DVector<f64>| a * (1.0 - w) + b * w;
        DiscreteModel {
            kind: p.kind,
            rho_rpm: (1.0 - w) * p.rho_rpm + w * q.rho_rpm,
            n: p.n,
            a: mix_m(&p.a, &q.a),
            b_u: mix_m(&p.b_u, &q.b_u),
            b_v: mix_m(&p.b_v, &q.b_v),
            e: mix_v(&p.e, &q.e),
            c: mix_m(&p.c, &q.c),
            d_u: mix_m(&p.d_u, &q.d_u),
            d_v: mix_m(&p.d_v, &q.d_v),
            f: mix_v(&p.f, &q.f),
        }
    }

    /// One prediction stage in velocity form, z = [estimator state; last input],
    /// with the outputs restricted to `rows` (e.g. CLR and UACT).
    pub fn stage(&self, rows: &[usize]) -> Stage {
        let nz = self.nz();
        let one = DMatrix::from_element(1, 1, 1.0);
        let a = block(&[&[&self.a, &self.b_u], &[&DMatrix::zeros(1, nz), &one]]);
        let b = block(&[&[&self.b_u], &[&one]]);
        let e = block(&[&[&self.b_v], &[&DMatrix::zeros(1, 1)]]);
        let mut c_aff = DVector::zeros(nz + 1);
        c_aff.rows_mut(0, nz).copy_from(&self.e);
        let c_full = block(&[&[&self.c, &self.d_u]]);
        let pick = |m: &DMatrix<f64>| DMatrix::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)]);
        Stage {
            a,
            b,
            e,
            c_aff,
            c_out: pick(&c_full),
            d_out: pick(&self.d_v),
            g_out: DVector::from_fn(rows.len(), |i, _| self.f[rows[i]]),
        }
    }

    /// Predicted outputs y for an estimator state, the input applied over
    /// the last sample and the measured disturbance.
    pub fn output(&self, z: &DVector<f64>, u_prev: f64, v: f64) -> DVector<f64> {
        &self.c * z + &self.d_u * u_prev + &self.d_v * v + &self.f
    }

    /// Time update z+ = A z + B_u u + B_v v + e.
    pub fn advance(&self, z: &DVector<f64>, u: f64, v: f64) -> DVector<f64> {
        &self.a * z + &self.b_u * u + &self.b_v * v + &self.e
    }
}

/// The stage sequence of the `scheduled` (quasi-LPV) mode: each stage uses
/// the model (`model_at`, interpolated in rho) at the fan speed the previous stage predicts, with
/// the moves beyond the current one taken as zero for the schedule (the
/// clearance actuator hardly moves the fan, which keeps the QP convex — paper
/// p. 7). `z0` is the velocity-form state [estimator state; last input] and
/// `rho0_rpm` the measured scheduling output (index `schedule`) of the first stage.
pub fn scheduled_stages(
    model_at: &dyn Fn(f64) -> DiscreteModel,
    schedule: usize,
    rho0_rpm: f64,
    z0: &DVector<f64>,
    s: f64,
    p: usize,
    rows: &[usize],
) -> Vec<Stage> {
    let nz = z0.len() - 1;
    let mut z = z0.rows(0, nz).into_owned();
    let u_prev = z0[nz];
    let mut rho = rho0_rpm;
    let mut stages = Vec::with_capacity(p);
    for _ in 0..p {
        let model = model_at(rho);
        stages.push(model.stage(rows));
        z = model.advance(&z, u_prev, s);
        rho = model.output(&z, u_prev, s)[schedule];
    }
    stages
}
