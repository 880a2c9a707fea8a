//! The full reference MPC (f64): at each sample it differentiates PLA,
//! updates the Kalman estimate on interpolated tables, forms the QP of
//! `mpc_qp` online — `frozen` (interpolated per-point condensed tables) or
//! `scheduled` (condensed along the predicted fan speed) — and solves it
//! with Clarabel. It integrates its rate to the actuator command (R-LPV,
//! paper Fig. 4) and exposes the QP and its solution of every step.

use crate::config::{ModelKind, PredictionMode};
use crate::design::fault_policy::{
    FAULT_CHANNEL_BITS, FAULT_PLA, FAULT_REINITIALISED, FAULT_RHO_OUTSIDE_GRID, InputMonitor,
};
use crate::design::predict;
use crate::design::tables::{ControllerTables, FrozenTable};
use crate::reference::estimator::Estimator;
use crate::reference::mpc_qp::{self, QpData, QpInputs};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// How a reference step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum StepStatus {
    /// Clarabel solved the QP.
    Optimal,
    /// Clarabel solved it to reduced accuracy (the solution is used).
    ReducedAccuracy,
    /// Clarabel failed; the previous rate (R-LPV) or command (Jacobian) is held.
    SolverFailed,
    /// An input was rejected (`fault_policy`): the estimator coasted or PLA was held.
    BadMeasurement,
    /// Too many consecutive bad samples: the command ramps to the safe position.
    SafeMode,
}

/// Everything about one step, for validation and dumps.
#[derive(Clone, Debug, Serialize)]
pub struct StepData {
    pub qp: QpData,
    /// QP solution [ΔU; ε/σ] (see `QpLayout::slack_scale`).
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub solution: DVector<f64>,
    pub status: StepStatus,
    pub iterations: u32,
    /// Active constraint rows (multiplier > 1e-7 · scale).
    pub active_set: Vec<usize>,
    /// KKT multipliers of the rows of G (H x + f + Gᵀλ = 0, λ ≥ 0).
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub multipliers: DVector<f64>,
    /// Predicted clearance over the horizon with the optimal moves [mil].
    pub predicted_clr_mil: Vec<f64>,
    /// Estimated outputs ŷ_k|k.
    #[serde(serialize_with = "crate::design::tables::ser_vector")]
    pub estimate: DVector<f64>,
    /// Command applied from this sample [mil].
    pub command_mil: f64,
    /// The command this controller decided [mil] (differs from
    /// `command_mil` only under `step_applying`).
    pub own_command_mil: f64,
}

/// The reference controller.
pub struct ReferenceController {
    tables: ControllerTables,
    clearance_constraint: bool,
    estimator: Option<Estimator>,
    /// Command applied over the last sample u_{k−1} [mil].
    command_mil: f64,
    /// Rate applied over the last sample u'_{k−1} [mil/s] (R-LPV).
    rate_mil_s: f64,
    setpoint_mil: f64,
    monitor: InputMonitor,
    /// The last step's data (`None` when no QP ran).
    pub last: Option<StepData>,
    /// The last step's status and fault bits (`fault_policy`).
    pub last_status: StepStatus,
    pub last_faults: u32,
}

/// The condensed prediction of the configured mode at a fan speed, from
/// the velocity-form state `z` and the measured disturbance `s`.
pub fn prediction_at(t: &ControllerTables, rho_rpm: f64, z: &DVector<f64>, s: f64) -> FrozenTable {
    match t.prediction {
        PredictionMode::Frozen => interpolate_frozen(t, rho_rpm),
        PredictionMode::Scheduled => scheduled_prediction(t, rho_rpm, z, s),
    }
}

/// Interpolate the frozen tables at a fan speed.
pub fn interpolate_frozen(t: &ControllerTables, rho_rpm: f64) -> FrozenTable {
    let s = t.grid().locate(rho_rpm);
    let (a, b) = (&t.points[s.index].frozen, &t.points[(s.index + 1).min(t.points.len() - 1)].frozen);
    let w = s.weight;
    let m = |x: &DMatrix<f64>, y: &DMatrix<f64>| x * (1.0 - w) + y * w;
    let v = |x: &DVector<f64>, y: &DVector<f64>| x * (1.0 - w) + y * w;
    FrozenTable {
        psi: m(&a.psi, &b.psi),
        theta: m(&a.theta, &b.theta),
        phi: m(&a.phi, &b.phi),
        k: v(&a.k, &b.k),
        hessian: m(&a.hessian, &b.hessian),
        grad_z: m(&a.grad_z, &b.grad_z),
        grad_s: m(&a.grad_s, &b.grad_s),
        grad_k: v(&a.grad_k, &b.grad_k),
        grad_ref: m(&a.grad_ref, &b.grad_ref),
    }
}

/// Condense online along the predicted fan speed (the `scheduled` mode),
/// evaluated at the state. Each stage uses the discrete model interpolated
/// at the fan speed the previous stage predicts, with the moves taken as zero
/// for the schedule (as `lpv::scheduled_stages`). The schedule depends on z,
/// so the prediction is needed at this z only: the free response
/// ζ_i+1 = A_i ζ_i + E_i s + c_i from ζ_0 = z, and each move's response
/// μ_i+1 = A_i μ_i (+ B_i at the move's stage), give the free outputs and Θ
/// that `predict::condense` of those stages gives as Ψ z + Φ s + k and Θ, with
/// one vector per move instead of a map over z (1 + m matrix-vector products
/// a stage instead of a (nz + 1) × (nz + m + 3) product). The table holds them
/// evaluated: Ψ = 0, Φ = 0 and k the free outputs at (z, s).
pub fn scheduled_prediction(t: &ControllerTables, rho_rpm: f64, z: &DVector<f64>, s: f64) -> FrozenTable {
    scheduled_prediction_with(t, rho_rpm, z, s, None)
}

/// [`scheduled_prediction`] with the response to the moves `theta` given (`None`: condensed
/// here). With `t.move_response.theta_fixed` it is the same along every schedule, and a caller
/// that predicts at many states condenses it once and passes it, as the emitted controller does.
pub fn scheduled_prediction_with(
    t: &ControllerTables,
    rho_rpm: f64,
    z: &DVector<f64>,
    s: f64,
    theta_given: Option<&DMatrix<f64>>,
) -> FrozenTable {
    let (p, nz) = (t.p, t.nz);
    // the moves whose response is condensed here (none when Θ is given)
    let condensed_moves = if theta_given.is_some() { 0 } else { t.m };
    let rows = &t.predicted_outputs;
    let ny = rows.len();
    let u_prev = z[nz];
    let mut free = z.rows(0, nz).into_owned();
    // move j's response [state; held input] (zero before its stage)
    let mut moves: Vec<(DVector<f64>, f64)> = vec![(DVector::zeros(nz), 0.0); condensed_moves];
    let mut k = DVector::zeros(p * ny);
    let mut theta = DMatrix::zeros(p * ny, condensed_moves);
    let mut rho = rho_rpm;
    // each stage blends the two grid points' time updates, (1 − w) M_s x + w M_s+1 x (the mix
    // of `DiscreteModel::between` applied to x), the outputs only at the rows the prediction
    // reads and the schedule. No allocation in the loop and no work for the zero entries of x
    // (a move's response is zero outside the states its input reaches): this runs for every
    // sampled step of `mpcgen build` (worst-case estimate, falsification) of a scheduled config.
    let (grid, last) = (t.grid(), t.points.len() - 1);
    let mut next = DVector::zeros(nz);
    for i in 0..p {
        let at = grid.locate(rho);
        let (a, b, w) = (&t.points[at.index].discrete, &t.points[(at.index + 1).min(last)].discrete, at.weight);
        let points = [(a, 1.0 - w), (b, w)];
        // next = A x + B_u u (+ B_v s + e, the affine part, for the free response) at this stage (A by column: a slice per x_j)
        let advance = |next: &mut DVector<f64>, x: &DVector<f64>, u: f64, affine: bool| {
            let out = next.as_mut_slice();
            out.fill(0.0);
            let mut add = |col: &[f64], k: f64| out.iter_mut().zip(col).for_each(|(o, c)| *o += k * c);
            for &(d, wd) in points.iter().filter(|p| p.1 != 0.0) {
                for (j, &xj) in x.iter().enumerate().filter(|(_, xj)| **xj != 0.0) {
                    add(&d.a.as_slice()[j * nz..(j + 1) * nz], wd * xj);
                }
                add(d.b_u.as_slice(), wd * u);
                if affine {
                    add(d.b_v.as_slice(), wd * s);
                    add(d.e.as_slice(), wd);
                }
            }
        };
        // output row r of [C D_u (D_v f)] for state x, held input u (C by column: row r strided)
        let output = |r: usize, x: &DVector<f64>, u: f64, affine: bool| -> f64 {
            points
                .iter()
                .map(|&(d, wd)| {
                    let c = d.c.as_slice();
                    let cx: f64 = x.iter().zip(c[r..].iter().step_by(d.c.nrows())).map(|(xj, cj)| xj * cj).sum();
                    let v_f = if affine { d.d_v[(r, 0)] * s + d.f[r] } else { 0.0 };
                    wd * (cx + d.d_u[(r, 0)] * u + v_f)
                })
                .sum()
        };
        advance(&mut next, &free, u_prev, true);
        std::mem::swap(&mut free, &mut next);
        for (r, &row) in rows.iter().enumerate() {
            k[i * ny + r] = output(row, &free, u_prev, true);
        }
        rho = output(t.schedule, &free, u_prev, true);
        for (j, (state, held)) in moves.iter_mut().enumerate() {
            if j == i {
                *held = 1.0;
            }
            if j <= i {
                advance(&mut next, state, *held, false);
                std::mem::swap(state, &mut next);
                for (r, &row) in rows.iter().enumerate() {
                    theta[(i * ny + r, j)] = output(row, state, *held, false);
                }
            }
        }
    }
    let c = predict::Condensed {
        p,
        m: t.m,
        ny,
        nz: nz + 1,
        nu: 1,
        ns: 1,
        psi: DMatrix::zeros(p * ny, nz + 1),
        phi: DMatrix::zeros(p * ny, 1),
        theta: theta_given.map_or(theta, DMatrix::clone),
        k,
    };
    let q = DVector::from_iterator(t.p * t.q_predicted.len(), (0..t.p).flat_map(|_| t.q_predicted.iter().copied()));
    let mut qp = predict::qp_maps(&c, &q, &t.layout.move_weights).expect("weights come from a validated config");
    t.layout.add_command_step_cost(&mut qp);
    FrozenTable {
        psi: c.psi,
        theta: c.theta,
        phi: c.phi,
        k: c.k,
        hessian: qp.hessian,
        grad_z: qp.grad_z,
        grad_s: qp.grad_s,
        grad_k: qp.grad_k,
        grad_ref: qp.grad_ref,
    }
}

/// Solve a QP with Clarabel: (solution, status, iterations, multipliers).
pub fn solve_clarabel(qp: &QpData) -> (DVector<f64>, SolverStatus, u32, DVector<f64>) {
    let nv = qp.hessian.nrows();
    let nc = qp.g.nrows();
    let upper: Vec<Vec<f64>> =
        (0..nv).map(|i| (0..nv).map(|j| if j >= i { qp.hessian[(i, j)] } else { 0.0 }).collect()).collect();
    let g_rows: Vec<Vec<f64>> = (0..nc).map(|i| qp.g.row(i).iter().copied().collect()).collect();
    let p = CscMatrix::from(&upper);
    let a = CscMatrix::from(&g_rows);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .max_iter(200)
        .build()
        .expect("static settings are valid");
    let cones = [SupportedConeT::NonnegativeConeT(nc)];
    match DefaultSolver::new(&p, qp.gradient.as_slice(), &a, qp.w.as_slice(), &cones, settings) {
        Ok(mut solver) => {
            solver.solve();
            let s = &solver.solution;
            let x = DVector::from_column_slice(&s.x);
            let z = DVector::from_column_slice(&s.z);
            let slack = DVector::from_column_slice(&s.s);
            // a stalled interior point is still a usable answer if it is feasible
            let usable = matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                || (matches!(s.status, SolverStatus::InsufficientProgress | SolverStatus::MaxIterations)
                    && x.iter().all(|v| v.is_finite())
                    && qp.max_violation(&x) <= 1e-7 * (1.0 + qp.w.amax()));
            let status = if usable && s.status != SolverStatus::Solved { SolverStatus::AlmostSolved } else { s.status };
            match polish(qp, &x, &z, &slack) {
                Some((xp, zp)) if usable => (xp, status, s.iterations, zp),
                _ => (x, status, s.iterations, z),
            }
        }
        Err(_) => (DVector::zeros(nv), SolverStatus::NumericalError, 0, DVector::zeros(nc)),
    }
}

/// Polish an interior-point solution to the exact optimum. Interior-point
/// solutions stop at a duality gap; where the QP is nearly flat (at rest the
/// clearance rows sit exactly on the limit with zero multipliers) that leaves
/// the point measurably off the optimum. The QP is strictly convex, so any
/// working set whose equality-constrained solution is primal feasible with
/// non-negative multipliers gives *the* optimum: try the rows Clarabel leaves
/// nearly active, most binding first, as working sets of 0, 1, …, nv rows.
fn polish(qp: &QpData, x: &DVector<f64>, z: &DVector<f64>, s: &DVector<f64>) -> Option<(DVector<f64>, DVector<f64>)> {
    let nv = qp.hessian.nrows();
    let scale = 1.0 + qp.w.amax();
    let mut near: Vec<usize> = (0..qp.g.nrows()).filter(|&i| s[i] < 1e-6 * scale).collect();
    near.sort_by(|&a, &b| z[b].total_cmp(&z[a]));
    (0..=near.len().min(nv)).find_map(|k| solve_on_working_set(qp, x, &near[..k], scale))
}

/// The equality-constrained QP on `rows`, if its solution satisfies the KKT
/// conditions of the whole QP (and is no worse than `x`).
fn solve_on_working_set(
    qp: &QpData,
    x: &DVector<f64>,
    rows: &[usize],
    scale: f64,
) -> Option<(DVector<f64>, DVector<f64>)> {
    let nv = qp.hessian.nrows();
    let na = rows.len();
    let mut kkt = DMatrix::zeros(nv + na, nv + na);
    kkt.view_mut((0, 0), (nv, nv)).copy_from(&qp.hessian);
    let mut rhs = DVector::zeros(nv + na);
    rhs.rows_mut(0, nv).copy_from(&(-&qp.gradient));
    for (k, &i) in rows.iter().enumerate() {
        for j in 0..nv {
            kkt[(nv + k, j)] = qp.g[(i, j)];
            kkt[(j, nv + k)] = qp.g[(i, j)];
        }
        rhs[nv + k] = qp.w[i];
    }
    let sol = kkt.clone().lu().solve(&rhs)?;
    if !sol.iter().all(|v| v.is_finite()) || (&kkt * &sol - &rhs).amax() > 1e-9 * scale {
        return None;
    }
    let xp = sol.rows(0, nv).into_owned();
    let lambda = sol.rows(nv, na).into_owned();
    if lambda.iter().any(|l| *l < -1e-9 * scale)
        || qp.max_violation(&xp) > 1e-9 * scale
        || !(qp.objective(&xp) <= qp.objective(x) + 1e-9 * qp.objective(x).abs().max(1.0))
    {
        return None;
    }
    let mut zp = DVector::zeros(qp.g.nrows());
    for (k, &i) in rows.iter().enumerate() {
        zp[i] = lambda[k].max(0.0);
    }
    Some((xp, zp))
}

impl ReferenceController {
    /// A controller on `tables`; `clearance_constraint = false` is the
    /// unconstrained (LQG-like) variant. It initialises at the first sample.
    pub fn new(tables: ControllerTables, clearance_constraint: bool) -> ReferenceController {
        let setpoint_mil = tables.clearance_setpoint_mil;
        let command_mil = tables.faults.safe_position_mil;
        let ny = tables.ny;
        ReferenceController {
            tables,
            clearance_constraint,
            estimator: None,
            command_mil,
            rate_mil_s: 0.0,
            setpoint_mil,
            monitor: InputMonitor::new(ny),
            last: None,
            last_status: StepStatus::BadMeasurement,
            last_faults: 0,
        }
    }

    /// Forget everything: the next step initialises at rest again.
    pub fn reset(&mut self) {
        self.estimator = None;
        self.command_mil = self.tables.faults.safe_position_mil;
        self.rate_mil_s = 0.0;
        self.monitor = InputMonitor::new(self.tables.ny);
        self.last = None;
    }

    /// The tables the controller runs on.
    pub fn tables(&self) -> &ControllerTables {
        &self.tables
    }

    /// Change the clearance set point [mil] (≥ the limit is the caller's business).
    pub fn set_setpoint(&mut self, setpoint_mil: f64) {
        self.setpoint_mil = setpoint_mil;
    }

    /// One sample: measured outputs and PLA in, command [mil] out.
    pub fn step(&mut self, measured: &[f64], pla_pct: f64) -> f64 {
        self.step_applying(measured, pla_pct, None)
    }

    /// One sample in which, if `applied_mil` is given, that command is
    /// applied instead of the controller's own (clamped to the stroke), and
    /// the estimator is told so. Used to keep the reference's state in step
    /// with another implementation while comparing their QPs.
    pub fn step_applying(&mut self, measured: &[f64], pla_pct: f64, applied_mil: Option<f64>) -> f64 {
        let y = DVector::from_row_slice(measured);
        let policy = &self.tables.faults;
        let last_pla = self.estimator.as_ref().map(|e| e.last_pla_pct);
        let sc = self.monitor.screen(policy, measured, pla_pct, last_pla, self.command_mil);
        let mut faults = sc.faults;
        let all_ok = sc.measured_ok && sc.pla_ok;
        let safe_mode = sc.bad_samples >= policy.safe_after_samples;
        let t = &self.tables;
        let (lo, hi) = (t.stroke_min_mil, t.stroke_max_mil);
        if self.estimator.is_none() && !all_ok {
            self.last = None;
            self.last_status = if safe_mode { StepStatus::SafeMode } else { StepStatus::BadMeasurement };
            self.last_faults = faults;
            return self.command_mil;
        }
        if self.estimator.is_none() || (all_ok && sc.coasted_samples >= policy.safe_after_samples) {
            if self.estimator.is_some() {
                faults |= FAULT_REINITIALISED;
            }
            // start at rest, holding the command found there
            let echo = measured[t.command_echo];
            self.command_mil = echo.clamp(lo, hi);
            self.rate_mil_s = 0.0;
            self.estimator = Some(Estimator::new(t, &y, echo, pla_pct));
        }
        let Some(est) = self.estimator.as_mut() else { return self.command_mil };
        // schedule on the last accepted fan speed, hold a rejected PLA
        let rho = self.monitor.last_good[t.schedule];
        if !(rho >= t.grid_rho_rpm[0] && rho <= t.grid_rho_rpm[t.grid_rho_rpm.len() - 1]) {
            faults |= FAULT_RHO_OUTSIDE_GRID;
        }
        self.last_faults = faults;
        let pla_pct = if sc.pla_ok { pla_pct } else { est.last_pla_pct };
        let pla_pct = t.filter_pla(est.last_pla_pct, pla_pct);
        let mut update = if sc.measured_ok { est.update(t, &y, pla_pct) } else { est.coast(t, rho, pla_pct) };
        if faults & (1 << t.clearance) != 0 {
            // pessimistic coast: the unmeasured clearance is assumed to close
            let i = t.n + t.clearance;
            update.posterior[i] -= t.faults.coast_clearance_closure_mil_s * t.sample_time_s;
        }
        if safe_mode {
            // no QP: ramp to the safe position, the estimator coasts with what is applied
            let own = t.faults.safe_ramp(self.command_mil, t.sample_time_s).clamp(lo, hi);
            let command = applied_mil.unwrap_or(own).clamp(lo, hi);
            let input = match t.model_kind {
                ModelKind::Rlpv => (command - self.command_mil) / t.sample_time_s,
                ModelKind::Jacobian => command,
            };
            est.advance(&update, input, pla_pct);
            self.rate_mil_s = if t.model_kind == ModelKind::Rlpv { input } else { 0.0 };
            self.command_mil = command;
            self.last = None;
            self.last_status = StepStatus::SafeMode;
            return command;
        }
        let last_input = match t.model_kind {
            ModelKind::Rlpv => self.rate_mil_s,
            ModelKind::Jacobian => self.command_mil,
        };
        let mut z = DVector::zeros(t.nz + 1);
        z.rows_mut(0, t.nz).copy_from(&update.posterior);
        z[t.nz] = last_input;
        let s = update.disturbance_input;
        let prediction = prediction_at(t, rho, &z, s);
        let qp = mpc_qp::assemble(
            t,
            &QpInputs {
                prediction: &prediction,
                z: &z,
                s,
                command_mil: self.command_mil,
                setpoint_mil: self.setpoint_mil,
                clearance_constraint: self.clearance_constraint,
            },
        );
        let (x, solver_status, iterations, duals) = solve_clarabel(&qp);
        let status = match solver_status {
            SolverStatus::Solved => StepStatus::Optimal,
            SolverStatus::AlmostSolved => StepStatus::ReducedAccuracy,
            _ => StepStatus::SolverFailed,
        };
        let status = if faults & (FAULT_CHANNEL_BITS | FAULT_PLA) != 0 && status != StepStatus::SolverFailed {
            StepStatus::BadMeasurement
        } else {
            status
        };
        self.last_status = status;
        let first_move = if status == StepStatus::SolverFailed { 0.0 } else { x[0] };
        // integrate the rate (R-LPV, Fig. 4) or step the command (Jacobian); the
        // actuator saturates at the stroke, and the estimator is told what was applied
        let own_command;
        let (command, input) = match t.model_kind {
            ModelKind::Rlpv => {
                let rate = self.rate_mil_s + first_move;
                let own = self.command_mil + t.sample_time_s * rate;
                own_command = own.clamp(lo, hi);
                let command = applied_mil.unwrap_or(own).clamp(lo, hi);
                (command, (command - self.command_mil) / t.sample_time_s)
            }
            ModelKind::Jacobian => {
                own_command = (self.command_mil + first_move).clamp(lo, hi);
                let command = applied_mil.unwrap_or(self.command_mil + first_move).clamp(lo, hi);
                (command, command)
            }
        };
        let moves = x.rows(0, t.m).into_owned();
        let y_pred = mpc_qp::free_response(&prediction, &z, s) + &prediction.theta * &moves;
        let scale = duals.amax().max(1.0);
        self.last = Some(StepData {
            active_set: duals.iter().enumerate().filter(|(_, d)| **d > 1e-7 * scale).map(|(i, _)| i).collect(),
            multipliers: duals,
            predicted_clr_mil: y_pred.iter().copied().collect(),
            estimate: update.outputs.clone(),
            qp,
            solution: x,
            status,
            iterations,
            command_mil: command,
            own_command_mil: own_command,
        });
        est.advance(&update, input, pla_pct);
        self.rate_mil_s = if t.model_kind == ModelKind::Rlpv { input } else { 0.0 };
        self.command_mil = command;
        command
    }
}
