//! `ControllerTables`: everything the online controller needs, built from a
//! config. The single hand-off from the mathematics to the reference
//! controller and to the emitters.

use crate::config::{Config, ModelKind, PredictionMode};
use crate::design::discretize::DiscretizeError;
use crate::design::fault_policy;
use crate::design::interp::{Grid, GridError};
use crate::design::kalman::{self, RiccatiError};
use crate::design::linearize::{self, LinearPoint};
use crate::design::lpv::{self, DiscreteModel};
use crate::design::moves::MoveResponse;
use crate::design::predict::{self, PredictError};
use crate::design::qp_layout::QpLayout;
use crate::plant::outputs::{Authority, Outputs};
use crate::plant::trim::TrimError;
use crate::plant::truth::TruthError;
use crate::plant::{DesignModel, Plant, PlantError};
use nalgebra::{DMatrix, DVector};
use serde::{Serialize, Serializer};

/// Serialise a matrix as `{"shape": [rows, cols], "rows": [[...], ...]}`.
pub fn ser_matrix<S: Serializer>(m: &DMatrix<f64>, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let rows: Vec<Vec<f64>> = (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect();
    let mut st = s.serialize_struct("Matrix", 2)?;
    st.serialize_field("shape", &[m.nrows(), m.ncols()])?;
    st.serialize_field("rows", &rows)?;
    st.end()
}

/// Serialise a vector as a plain list.
pub fn ser_vector<S: Serializer>(v: &DVector<f64>, s: S) -> Result<S::Ok, S::Error> {
    v.as_slice().serialize(s)
}

/// Steady-state Kalman filter of one grid point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KalmanTable {
    /// Measurement-update gain M = P Cᵀ (C P Cᵀ + V)⁻¹ (nz × ny).
    #[serde(serialize_with = "ser_matrix")]
    pub gain: DMatrix<f64>,
    /// Spectral radius of the error dynamics A(I − M C).
    pub spectral_radius: f64,
    /// Relative residual of the Riccati equation.
    pub riccati_residual: f64,
}

/// Frozen-mode condensed prediction of one grid point (eq. 6–7), outputs
/// restricted to the predicted rows: Y = Ψ z + Θ ΔU + Φ s + K with z the
/// velocity-form state [estimator state; last input].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrozenTable {
    #[serde(serialize_with = "ser_matrix")]
    pub psi: DMatrix<f64>,
    #[serde(serialize_with = "ser_matrix")]
    pub theta: DMatrix<f64>,
    #[serde(serialize_with = "ser_matrix")]
    pub phi: DMatrix<f64>,
    #[serde(serialize_with = "ser_vector")]
    pub k: DVector<f64>,
    /// QP Hessian H = 2(ΘᵀQ̄Θ + R̄) over the moves.
    #[serde(serialize_with = "ser_matrix")]
    pub hessian: DMatrix<f64>,
    /// Gradient maps: f = G_z z + G_s s + g_k + G_r Yr.
    #[serde(serialize_with = "ser_matrix")]
    pub grad_z: DMatrix<f64>,
    #[serde(serialize_with = "ser_matrix")]
    pub grad_s: DMatrix<f64>,
    #[serde(serialize_with = "ser_vector")]
    pub grad_k: DVector<f64>,
    #[serde(serialize_with = "ser_matrix")]
    pub grad_ref: DMatrix<f64>,
}

/// Everything about one linearisation point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridPoint {
    pub pla_pct: f64,
    /// Equilibrium fan speed XN2 [rpm]: the scheduling variable.
    pub rho_rpm: f64,
    /// Continuous Jacobians and equilibrium.
    pub linear: LinearPoint,
    /// Discrete model in the uniform form (see `lpv`).
    pub discrete: DiscreteModel,
    pub kalman: KalmanTable,
    /// Rest-state sensitivities of the linear model, −A⁻¹B1 and −A⁻¹B2: the
    /// Jacobian estimator starts at x0 + S_u (u − u0) + S_v (v − v0).
    #[serde(serialize_with = "ser_vector")]
    pub rest_per_uact: DVector<f64>,
    #[serde(serialize_with = "ser_vector")]
    pub rest_per_pla: DVector<f64>,
    /// Present in every mode: the frozen tables are also the reference for
    /// the scheduled mode's first stage.
    pub frozen: FrozenTable,
}

/// The controller tables.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerTables {
    pub model_kind: ModelKind,
    pub prediction: PredictionMode,
    pub sample_time_s: f64,
    pub p: usize,
    pub m: usize,
    /// Engine-model states n, estimator states nz = n + ny, outputs ny, inputs nu = 1.
    pub n: usize,
    pub nz: usize,
    pub ny: usize,
    pub state_names: Vec<String>,
    pub estimator_state_names: Vec<String>,
    /// The extra velocity-form state of the prediction.
    pub last_input_name: String,
    pub output_names: Vec<String>,
    /// Their units (`rpm`, `kg/s`), in the same order.
    pub output_units: Vec<String>,
    /// The measured outputs that are the constrained clearance, the scheduling
    /// variable and the applied command's read-back.
    pub clearance: usize,
    pub schedule: usize,
    pub command_echo: usize,
    /// Output indices the prediction keeps (CLR: the only weighted or constrained output).
    pub predicted_outputs: Vec<usize>,
    /// Output weights of the predicted rows per step, and the move weight.
    pub q_predicted: Vec<f64>,
    pub r_move: f64,
    pub slack_quadratic: f64,
    pub slack_linear: f64,
    pub clearance_limit_mil: f64,
    /// Weight of a new PLA sample in the first-order PLA filter,
    /// Ts / (tau + Ts) (1 = raw PLA); see `filter_pla`.
    pub pla_filter_alpha: f64,
    pub clearance_setpoint_mil: f64,
    pub stroke_min_mil: f64,
    pub stroke_max_mil: f64,
    pub rate_limit_mil_s: Option<f64>,
    pub grid_pla_pct: Vec<f64>,
    pub grid_rho_rpm: Vec<f64>,
    /// Process and measurement covariances of the estimator.
    #[serde(serialize_with = "ser_matrix")]
    pub process_covariance: DMatrix<f64>,
    #[serde(serialize_with = "ser_matrix")]
    pub measurement_covariance: DMatrix<f64>,
    pub points: Vec<GridPoint>,
    /// Worst spectral radius of the estimator error dynamics over the grid
    /// points and the midpoints between them (interpolated tables).
    pub kalman_spectral_radius_max: f64,
    pub riccati_residual_max: f64,
    /// The input-fault policy (see `fault_policy`).
    pub faults: crate::design::fault_policy::FaultPolicy,
    /// The structure of every sample's QP.
    pub layout: QpLayout,
    /// What a move's response meets over the grid (`scheduled` mode: Θ fixed or not).
    pub move_response: MoveResponse,
}

/// Why tables could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TablesError {
    #[error(transparent)]
    Trim(#[from] TrimError),
    #[error(transparent)]
    Plant(Box<PlantError>),
    /// The open-loop lever snaps that the derived plausible ranges span.
    #[error("open-loop lever snap for the plausible ranges: {0}")]
    Snap(Box<TruthError>),
    /// `cause`: the plant's own reason ("; the plant: …"), if it gave one.
    #[error("grid point {index} (PLA {pla_pct} %): {source}{cause}")]
    GridTrim { index: usize, pla_pct: f64, source: TrimError, cause: String },
    #[error("the scheduling variable (its equilibrium value) must increase strictly along the PLA grid: {0}")]
    Grid(#[from] GridError),
    #[error("grid point {index} (PLA {pla_pct} %, {schedule}): discretisation failed: {source}")]
    Discretize { index: usize, pla_pct: f64, schedule: String, source: DiscretizeError },
    #[error("grid point {index} (PLA {pla_pct} %, {schedule}): no stabilising Kalman gain: {source}")]
    Riccati { index: usize, pla_pct: f64, schedule: String, source: RiccatiError },
    #[error("grid point {index} (PLA {pla_pct} %): condensed prediction failed: {source}")]
    Predict { index: usize, pla_pct: f64, source: PredictError },
    #[error(
        "grid point {index} (PLA {pla_pct} %, {schedule}): the linear model is singular (A has an eigenvalue at 0), so it has no rest state"
    )]
    SingularModel { index: usize, pla_pct: f64, schedule: String },
    #[error("the interpolated estimator between grid points {index} and {} is unstable (spectral radius {spectral_radius})", index + 1)]
    InterpolatedEstimator { index: usize, spectral_radius: f64 },
}

/// Steady-state Kalman gain solved in scaled coordinates (each output by its
/// channel's natural scale, where every variable is of order one) z = S z̃, y = S_y ỹ
/// (the engine mixes rpm, K and mil; unscaled, the doubling iteration loses
/// accuracy), returned in physical units: M = S M̃ S_y⁻¹.
pub fn scaled_kalman_gain(
    d: &DiscreteModel,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
    state_scale: &DVector<f64>,
    output_scale: &DVector<f64>,
) -> Result<kalman::KalmanGain, RiccatiError> {
    let s = DMatrix::from_diagonal(state_scale);
    let (s_inv, sy_inv) =
        (DMatrix::from_diagonal(&state_scale.map(|x| 1.0 / x)), DMatrix::from_diagonal(&output_scale.map(|x| 1.0 / x)));
    let a = &s_inv * &d.a * &s;
    let c = &sy_inv * &d.c * &s;
    let w = &s_inv * w * &s_inv;
    let v = &sy_inv * v * &sy_inv;
    let g = kalman::steady_state_gain(&a, &c, &w, &v)?;
    Ok(kalman::KalmanGain { p: &s * &g.p * &s, m: &s * &g.m * &sy_inv, l: &s * &g.l * &sy_inv, ..g })
}

impl From<PlantError> for TablesError {
    fn from(e: PlantError) -> Self {
        TablesError::Plant(Box::new(e))
    }
}

/// The grid's lever positions, equispaced over the config's PLA range [%].
pub fn grid_plas(config: &Config) -> Vec<f64> {
    let mc = &config.model;
    (0..mc.grid_points)
        .map(|i| mc.pla_min_pct + (mc.pla_max_pct - mc.pla_min_pct) * i as f64 / (mc.grid_points - 1) as f64)
        .collect()
}

/// A value to six significant digits, for messages.
pub fn significant(v: f64) -> String {
    let digits = if v == 0.0 || !v.is_finite() { 0 } else { (5 - v.abs().log10().floor() as i32).max(0) as usize };
    format!("{v:.digits$}")
}

/// A channel's natural scale: its own, else the largest magnitude of its trims (1 if all are 0).
fn output_scale(outputs: &Outputs, y0: &[Vec<f64>], i: usize) -> f64 {
    outputs.channels[i].scale.unwrap_or_else(|| {
        let m = y0.iter().map(|y| y[i].abs()).fold(0.0, f64::max);
        if m > 0.0 { m } else { 1.0 }
    })
}

/// Estimator covariances W (nz × nz) and V (ny × ny) from the config.
pub fn covariances(config: &Config, outputs: &Outputs, model: &dyn DesignModel) -> (DMatrix<f64>, DMatrix<f64>) {
    let est = &config.estimator;
    let scales = model.state_scales();
    let (n, ny) = (scales.len(), outputs.len());
    let nr = usize::from(est.has_clearance_rate_state());
    let mut w = DMatrix::zeros(n + ny + nr, n + ny + nr);
    for (i, s) in scales.iter().enumerate() {
        // engine-model states (or their rates, per second) scaled to their size
        w[(i, i)] = (est.state_std_frac * s).powi(2);
    }
    for (i, c) in outputs.channels.iter().enumerate() {
        w[(n + i, n + i)] = c.disturbance_std * c.disturbance_std;
    }
    if nr == 1 {
        w[(n + ny, n + ny)] = est.clearance_rate_std_mil_s.powi(2);
    }
    let v = DMatrix::from_diagonal(&DVector::from_iterator(
        ny,
        outputs.channels.iter().map(|c| c.measurement_std * c.measurement_std),
    ));
    (w, v)
}

/// Names of the estimator states of a model kind (and the clearance
/// disturbance's rate, when the config asks for that state).
pub fn estimator_state_names(
    kind: ModelKind,
    state_names: &[String],
    output_names: &[String],
    clearance_rate_state: bool,
) -> Vec<String> {
    let rate = clearance_rate_state.then(|| CLEARANCE_RATE_STATE_NAME.to_string());
    let names: Vec<String> = match kind {
        ModelKind::Rlpv => state_names
            .iter()
            .map(|s| format!("rate_{s}_per_s"))
            .chain(output_names.iter().map(|y| format!("{y}_plus_disturbance")))
            .collect(),
        ModelKind::Jacobian => {
            state_names.iter().cloned().chain(output_names.iter().map(|y| format!("disturbance_{y}"))).collect()
        }
    };
    names.into_iter().chain(rate).collect()
}

/// Name of the optional estimator state: the clearance disturbance's rate.
pub const CLEARANCE_RATE_STATE_NAME: &str = "clr_disturbance_rate_mil_per_s";

/// Scale of the clearance-rate state for the Riccati solve [mil/s].
const CLEARANCE_RATE_SCALE_MIL_S: f64 = 10.0;

impl ControllerTables {
    /// The estimator state that *is* measured output `output` at every grid
    /// point (its row of the output map a unit vector on that state, no feed-through,
    /// no offset): the R-LPV output-plus-disturbance states. The emitted
    /// controller then reports that output's estimate without a product.
    pub fn output_state(&self, output: usize) -> Option<usize> {
        let mut state = None;
        for g in &self.points {
            let d = &g.discrete;
            let row = d.c.row(output);
            let j = row.iter().position(|&v| v != 0.0)?;
            let unit = row[j] == 1.0 && row.iter().filter(|&&v| v != 0.0).count() == 1;
            let feedthrough = d.d_u[(output, 0)] != 0.0 || d.d_v[(output, 0)] != 0.0 || d.f[output] != 0.0;
            if !unit || feedthrough || state.is_some_and(|s| s != j) {
                return None;
            }
            state = Some(j);
        }
        state
    }

    /// Build the tables of `kind` for a config (the config's own model kind
    /// is `config.model.kind`; `mpcgen models` builds both).
    pub fn build(config: &Config, kind: ModelKind) -> Result<ControllerTables, TablesError> {
        ControllerTables::build_for(config, &Plant::load(config)?, kind)
    }

    /// Build the tables of `kind` for a config's plant, already loaded.
    pub fn build_for(config: &Config, plant: &Plant, kind: ModelKind) -> Result<ControllerTables, TablesError> {
        let design = plant.design_model()?;
        let model = design.as_ref();
        let outputs = &plant.outputs;
        let ny = outputs.len();
        let mc = &config.model;
        let ts = config.timing.sample_time_s;
        let (p, m) = (config.horizon.p, config.horizon.m);
        let plas = grid_plas(config);
        let trim_at = |index: usize, pla_pct: f64, u0: f64| {
            model.equilibrium(pla_pct, u0).map_err(|source| {
                let cause = model.failure().map_or(String::new(), |e| format!("; the plant: {e}"));
                TablesError::GridTrim { index, pla_pct, source, cause }
            })
        };
        let u0 = mc.linearization_uact_mil;
        let linear: Vec<LinearPoint> = plas
            .iter()
            .enumerate()
            .map(|(index, &pla_pct)| Ok(linearize::linearize(model, &trim_at(index, pla_pct, u0)?, pla_pct, u0)))
            .collect::<Result<_, TablesError>>()?;
        let rho: Vec<f64> = linear.iter().map(|lp| lp.y0[outputs.schedule]).collect();
        let grid = Grid::new(rho.clone())?;
        let y0: Vec<Vec<f64>> = linear.iter().map(|lp| lp.y0.iter().copied().collect()).collect();
        let output_scale = DVector::from_iterator(ny, (0..ny).map(|i| output_scale(outputs, &y0, i)));
        let mut envelope = y0;
        if outputs.authority == Authority::StrokeEndTrims {
            // the trims at both stroke ends bound what the actuator can do to each output
            let k = &config.constraints;
            for (index, &pla_pct) in plas.iter().enumerate() {
                for u in [k.stroke_min_mil, k.stroke_max_mil] {
                    envelope.push(model.outputs(&trim_at(index, pla_pct, u)?.state, u, pla_pct));
                }
            }
        }
        if outputs.channels.iter().any(|c| c.plausible.is_none()) {
            // genuine transients reach beyond the trims: the open-loop lever snaps
            let commands = match outputs.authority {
                Authority::StrokeEndTrims => vec![config.constraints.stroke_min_mil, config.constraints.stroke_max_mil],
                // the actuator adds to CLR only, and the policy widens CLR by its authority
                Authority::BuiltIn { .. } => vec![u0],
            };
            let mut truth = plant.truth().map_err(|e| TablesError::Plant(Box::new(e)))?;
            let lever = (plas[0], plas[plas.len() - 1]);
            let substeps = config.timing.engine_substeps;
            let snaps = fault_policy::snap_envelope(truth.as_mut(), lever, &commands, ts, substeps);
            envelope.extend(snaps.map_err(|e| TablesError::Snap(Box::new(e)))?);
        }
        let (w, v) = covariances(config, outputs, model);
        let n_states = model.state_names().len();
        let rate_state = config.estimator.has_clearance_rate_state();
        let state_scale = DVector::from_iterator(
            n_states + ny + usize::from(rate_state),
            model
                .state_scales()
                .into_iter()
                .chain(output_scale.iter().copied())
                .chain(rate_state.then_some(CLEARANCE_RATE_SCALE_MIL_S)),
        );
        // only the clearance is weighted or constrained; the stroke rows bound
        // the command itself (see `mpc_qp`), so the actuator output is not predicted
        let predicted_outputs = vec![outputs.clearance];
        let q_step = [config.weights.clearance];
        let q_diag = DVector::from_iterator(p, (0..p).flat_map(|_| q_step));
        let (weights, rate_limited) = (&config.weights, config.constraints.rate_limit_mil_s.is_some());
        let layout = QpLayout::new(kind, (p, m), ts, weights.moves, weights.slack_quadratic, rate_limited);
        let mut points = Vec::with_capacity(linear.len());
        let schedule_name = &outputs.channels[outputs.schedule].name;
        for (index, lp) in linear.into_iter().enumerate() {
            let (pla_pct, schedule) = (lp.pla_pct, format!("{schedule_name} {}", significant(rho[index])));
            let discrete = lpv::discretize_point(kind, &lp, outputs, ts, mc.output_leak_per_s, rate_state)
                .map_err(|source| TablesError::Discretize { index, pla_pct, schedule: schedule.clone(), source })?;
            let gain = scaled_kalman_gain(&discrete, &w, &v, &state_scale, &output_scale)
                .map_err(|source| TablesError::Riccati { index, pla_pct, schedule: schedule.clone(), source })?;
            let stage = discrete.stage(&predicted_outputs);
            let cond = predict::condense(&vec![stage; p], m).map_err(|source| TablesError::Predict {
                index,
                pla_pct,
                source,
            })?;
            let mut qp = predict::qp_maps(&cond, &q_diag, &layout.move_weights)
                .map_err(|source| TablesError::Predict { index, pla_pct, source })?;
            layout.add_command_step_cost(&mut qp);
            let lu = lp.a.clone().lu();
            let rest = |b: &DMatrix<f64>| lu.solve(&(-b)).map(|m| m.column(0).into_owned());
            let (rest_per_uact, rest_per_pla) = match (rest(&lp.b1), rest(&lp.b2)) {
                (Some(su), Some(sv)) => (su, sv),
                _ => return Err(TablesError::SingularModel { index, pla_pct, schedule }),
            };
            points.push(GridPoint {
                pla_pct,
                rho_rpm: discrete.rho_rpm,
                rest_per_uact,
                rest_per_pla,
                linear: lp,
                kalman: KalmanTable {
                    gain: gain.m,
                    spectral_radius: gain.spectral_radius,
                    riccati_residual: gain.riccati_residual,
                },
                frozen: FrozenTable {
                    psi: cond.psi,
                    theta: cond.theta,
                    phi: cond.phi,
                    k: cond.k,
                    hessian: qp.hessian,
                    grad_z: qp.grad_z,
                    grad_s: qp.grad_s,
                    grad_k: qp.grad_k,
                    grad_ref: qp.grad_ref,
                },
                discrete,
            });
        }
        // the estimator runs on interpolated tables: check between the points too
        let mut rho_max = points.iter().map(|p| p.kalman.spectral_radius).fold(0.0, f64::max);
        for index in 0..points.len() - 1 {
            let r = interpolated_estimator_radius(&grid, &points, 0.5 * (rho[index] + rho[index + 1]));
            if !(r < 1.0) {
                return Err(TablesError::InterpolatedEstimator { index, spectral_radius: r });
            }
            rho_max = rho_max.max(r);
        }
        let state_names = model.state_names();
        let k = &config.constraints;
        let move_response =
            MoveResponse::of(&points.iter().map(|g| &g.discrete).collect::<Vec<_>>(), &predicted_outputs);
        Ok(ControllerTables {
            model_kind: kind,
            prediction: mc.prediction,
            sample_time_s: ts,
            p,
            m,
            n: n_states,
            nz: n_states + ny + usize::from(rate_state),
            ny,
            estimator_state_names: estimator_state_names(kind, &state_names, &outputs.names(), rate_state),
            state_names,
            last_input_name: match kind {
                ModelKind::Rlpv => "uact_rate_prev_mil_s".into(),
                ModelKind::Jacobian => "uact_prev_mil".into(),
            },
            output_names: outputs.names(),
            output_units: outputs.channels.iter().map(|c| c.unit.clone()).collect(),
            clearance: outputs.clearance,
            schedule: outputs.schedule,
            command_echo: outputs.command_echo,
            predicted_outputs,
            q_predicted: q_step.to_vec(),
            r_move: config.weights.moves,
            slack_quadratic: config.weights.slack_quadratic,
            slack_linear: config.weights.slack_linear,
            clearance_limit_mil: k.clearance_limit_mil,
            pla_filter_alpha: ts / (config.estimator.pla_filter_tau_s + ts),
            clearance_setpoint_mil: k.clearance_setpoint_mil,
            stroke_min_mil: k.stroke_min_mil,
            stroke_max_mil: k.stroke_max_mil,
            rate_limit_mil_s: k.rate_limit_mil_s,
            grid_pla_pct: plas,
            grid_rho_rpm: rho,
            process_covariance: w,
            measurement_covariance: v,
            riccati_residual_max: points.iter().map(|p| p.kalman.riccati_residual).fold(0.0, f64::max),
            kalman_spectral_radius_max: rho_max,
            move_response,
            points,
            faults: fault_policy::FaultPolicy::resolve(config, outputs, &envelope),
            layout,
        })
    }

    /// The PLA the controller uses [%]: first-order filtered from the last
    /// one it used (exactly the raw PLA when the filter is off).
    pub fn filter_pla(&self, last_pla_pct: f64, pla_pct: f64) -> f64 {
        if self.pla_filter_alpha < 1.0 {
            last_pla_pct + self.pla_filter_alpha * (pla_pct - last_pla_pct)
        } else {
            pla_pct
        }
    }

    /// The interpolation grid.
    pub fn grid(&self) -> Grid {
        Grid::new(self.grid_rho_rpm.clone()).expect("validated when the tables were built")
    }

    /// The discrete models of the grid points.
    pub fn discrete_models(&self) -> Vec<DiscreteModel> {
        self.points.iter().map(|p| p.discrete.clone()).collect()
    }

    /// The two grid points around a fan speed and the weight of the second.
    fn segment(&self, rho_rpm: f64) -> (&GridPoint, &GridPoint, f64) {
        let s = self.grid().locate(rho_rpm);
        (&self.points[s.index], &self.points[(s.index + 1).min(self.points.len() - 1)], s.weight)
    }

    /// The discrete model interpolated at a fan speed [rpm].
    pub fn model_at(&self, rho_rpm: f64) -> DiscreteModel {
        let (p, q, w) = self.segment(rho_rpm);
        DiscreteModel::between(&p.discrete, &q.discrete, w)
    }

    /// Interpolated Kalman gain at a fan speed [rpm].
    pub fn kalman_gain(&self, rho_rpm: f64) -> DMatrix<f64> {
        let (p, q, w) = self.segment(rho_rpm);
        &p.kalman.gain * (1.0 - w) + &q.kalman.gain * w
    }
}

/// Spectral radius of A(I − M C) with A, C and M interpolated at rho.
pub fn interpolated_estimator_radius(grid: &Grid, points: &[GridPoint], rho_rpm: f64) -> f64 {
    let models: Vec<DiscreteModel> = points.iter().map(|p| p.discrete.clone()).collect();
    let d = DiscreteModel::interpolate(grid, &models, rho_rpm);
    let gains: Vec<DMatrix<f64>> = points.iter().map(|p| p.kalman.gain.clone()).collect();
    let mg = grid.interp_matrix(&gains, rho_rpm);
    let nz = d.nz();
    kalman::spectral_radius(&(&d.a * (DMatrix::identity(nz, nz) - mg * &d.c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pla_filter_is_the_first_order_lag_and_off_at_tau_zero() {
        let mut c = Config::default();
        c.estimator.pla_filter_tau_s = 0.0;
        let t = ControllerTables::build(&c, ModelKind::Rlpv).unwrap();
        assert_eq!(t.pla_filter_alpha, 1.0);
        for (last, raw) in [(0.0, 100.0), (37.25, 0.1), (99.0, 98.999_999)] {
            assert_eq!(t.filter_pla(last, raw).to_bits(), raw.to_bits(), "raw PLA, bit for bit");
        }
        // tau = 0.5 s: the weight follows from the config, and a unit step
        // reaches 1 − (1 − α)^k, about 1 − 1/e after tau
        c.estimator.pla_filter_tau_s = 0.5;
        let t = ControllerTables::build(&c, ModelKind::Rlpv).unwrap();
        let ts = c.timing.sample_time_s;
        assert_eq!(t.pla_filter_alpha, ts / (0.5 + ts));
        let mut y = 0.0;
        for k in 1..=100 {
            y = t.filter_pla(y, 1.0);
            let exact = 1.0 - (1.0 - ts / (0.5 + ts)).powi(k);
            assert!((y - exact).abs() < 1e-12, "step {k}: {y} vs {exact}");
            if k == (0.5 / ts).round() as i32 {
                assert!((y - (1.0 - (-1.0f64).exp())).abs() < 0.01, "after tau: {y}");
            }
        }
    }

    #[test]
    fn tables_of_the_default_config_are_consistent_for_both_kinds() {
        let c = Config::default();
        for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
            let t = ControllerTables::build(&c, kind).unwrap();
            // paper: n + ny + nu = 15 + 6 + 1 = 22 velocity-form states with the hydraulic actuator
            assert_eq!((t.n, t.nz, t.nz + 1), (15, 21, 22));
            assert_eq!(t.points.len(), 9);
            assert!(t.grid_rho_rpm.windows(2).all(|w| w[1] > w[0]));
            assert!(t.riccati_residual_max <= 1e-9, "{kind:?}: {}", t.riccati_residual_max);
            assert!(t.kalman_spectral_radius_max < 1.0);
            for p in &t.points {
                assert_eq!(p.frozen.theta.shape(), (c.horizon.p, c.horizon.m));
                assert_eq!(p.frozen.psi.shape(), (c.horizon.p, t.nz + 1));
                // H symmetric positive definite
                let h = &p.frozen.hessian;
                assert!((h - h.transpose()).amax() <= 1e-12 * h.amax());
                assert!(h.clone().cholesky().is_some());
            }
        }
    }

    #[test]
    fn interpolated_estimators_are_stable_everywhere_between_the_points() {
        let c = Config::default();
        for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
            let t = ControllerTables::build(&c, kind).unwrap();
            let grid = t.grid();
            let (lo, hi) = (t.grid_rho_rpm[0], t.grid_rho_rpm[8]);
            for k in 0..=64 {
                let rho = lo + (hi - lo) * k as f64 / 64.0;
                let r = interpolated_estimator_radius(&grid, &t.points, rho);
                assert!(r < 1.0, "{kind:?} at {rho} rpm: {r}");
            }
        }
    }

    #[test]
    fn a_non_monotone_schedule_is_reported_clearly() {
        // the real grid, one point swapped: Grid::new must refuse it and the
        // tables error must say what and where
        let t = ControllerTables::build(&Config::default(), ModelKind::Rlpv).unwrap();
        let mut rho = t.grid_rho_rpm.clone();
        rho.swap(3, 4);
        let e = TablesError::from(Grid::new(rho).unwrap_err());
        let text = e.to_string();
        assert!(text.contains("must increase strictly") && text.contains('4'), "{text}");
    }
}
