//! Steady-state Kalman estimator on interpolated tables, for either model
//! kind (current-estimator form, see `kalman`):
//!
//!   measurement update  ẑ_k|k   = ẑ_k|k−1 + M(ρ) (y_k − C ẑ_k|k−1 − D_u u_{k−1} − D_v v_k − f)
//!   time update         ẑ_k+1|k = A ẑ_k|k + B_u u_k + B_v v_k + e
//!
//! all matrices interpolated at the measured fan speed ρ. For R-LPV the
//! inputs are rates: u = u' (the controller's own command rate) and
//! v = v' = (PLA_k − PLA_k−1)/Ts (Fig. 4); for Jacobian LPV they are UACT and PLA.

use crate::config::ModelKind;
use crate::design::lpv::DiscreteModel;
use crate::design::tables::ControllerTables;
use nalgebra::{DMatrix, DVector};

/// Estimator state between samples.
#[derive(Clone, Debug)]
pub struct Estimator {
    pub kind: ModelKind,
    /// Prior estimate ẑ_k|k−1.
    pub prior: DVector<f64>,
    /// The model input applied over the last sample (u'_{k−1} or u_{k−1}).
    pub last_input: f64,
    /// PLA of the last sample [%] (for v').
    pub last_pla_pct: f64,
    sample_time_s: f64,
}

/// What one measurement update produced.
#[derive(Clone, Debug)]
pub struct Update {
    /// Posterior estimate ẑ_k|k.
    pub posterior: DVector<f64>,
    /// The model interpolated at the measured fan speed.
    pub model: DiscreteModel,
    /// Measured disturbance input of this sample (v' or v).
    pub disturbance_input: f64,
    /// Estimated outputs ŷ_k|k.
    pub outputs: DVector<f64>,
}

impl Estimator {
    /// Start at rest at a measured output vector: R-LPV ξ = [0; y];
    /// Jacobian [x0(ρ); d] with d absorbing the model's bias at y.
    pub fn new(tables: &ControllerTables, y: &DVector<f64>, uact_mil: f64, pla_pct: f64) -> Estimator {
        let n = tables.n;
        let mut z = DVector::zeros(tables.nz);
        match tables.model_kind {
            ModelKind::Rlpv => z.rows_mut(n, tables.ny).copy_from(y),
            ModelKind::Jacobian => {
                // at rest for the held command and PLA: x = x0 + S_u (u − u0) + S_v (v − v0),
                // every map interpolated at the measured fan speed; d takes up the rest
                let grid = tables.grid();
                let rho = y[tables.schedule];
                let vec_of = |f: &dyn Fn(&crate::design::tables::GridPoint) -> DVector<f64>| {
                    grid.interp_vector(&tables.points.iter().map(f).collect::<Vec<_>>(), rho)
                };
                let scalar_of = |f: &dyn Fn(&crate::design::tables::GridPoint) -> f64| {
                    grid.interp_scalar(&tables.points.iter().map(f).collect::<Vec<_>>(), rho)
                };
                let x0 = vec_of(&|p| p.linear.x0.clone());
                let su = vec_of(&|p| p.rest_per_uact.clone());
                let sv = vec_of(&|p| p.rest_per_pla.clone());
                let (u0, v0) = (scalar_of(&|p| p.linear.u0), scalar_of(&|p| p.pla_pct));
                z.rows_mut(0, n).copy_from(&(x0 + su * (uact_mil - u0) + sv * (pla_pct - v0)));
                let m = tables.model_at(y[tables.schedule]);
                let bias = y - m.output(&z, uact_mil, pla_pct);
                z.rows_mut(n, tables.ny).copy_from(&bias);
            }
        }
        let last_input = if tables.model_kind == ModelKind::Rlpv { 0.0 } else { uact_mil };
        Estimator {
            kind: tables.model_kind,
            prior: z,
            last_input,
            last_pla_pct: pla_pct,
            sample_time_s: tables.sample_time_s,
        }
    }

    /// Measurement update with outputs `y` and PLA [%] at sample k.
    pub fn update(&self, tables: &ControllerTables, y: &DVector<f64>, pla_pct: f64) -> Update {
        let model = tables.model_at(y[tables.schedule]);
        let gain: DMatrix<f64> = tables.kalman_gain(y[tables.schedule]);
        let disturbance_input = match self.kind {
            ModelKind::Rlpv => (pla_pct - self.last_pla_pct) / self.sample_time_s,
            ModelKind::Jacobian => pla_pct,
        };
        let predicted = model.output(&self.prior, self.last_input, disturbance_input);
        let posterior = &self.prior + gain * (y - predicted);
        let outputs = model.output(&posterior, self.last_input, disturbance_input);
        Update { posterior, model, disturbance_input, outputs }
    }

    /// No measurement update (a measurement was rejected): the estimate is
    /// the prediction, the model is taken at the fan speed `rho_rpm`.
    pub fn coast(&self, tables: &ControllerTables, rho_rpm: f64, pla_pct: f64) -> Update {
        let model = tables.model_at(rho_rpm);
        let disturbance_input = match self.kind {
            ModelKind::Rlpv => (pla_pct - self.last_pla_pct) / self.sample_time_s,
            ModelKind::Jacobian => pla_pct,
        };
        let posterior = self.prior.clone();
        let outputs = model.output(&posterior, self.last_input, disturbance_input);
        Update { posterior, model, disturbance_input, outputs }
    }

    /// Time update with the model input applied over the next sample.
    pub fn advance(&mut self, update: &Update, input: f64, pla_pct: f64) {
        self.prior = update.model.advance(&update.posterior, input, update.disturbance_input);
        self.last_input = input;
        self.last_pla_pct = pla_pct;
    }
}
