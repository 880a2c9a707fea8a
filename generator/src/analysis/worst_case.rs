//! Offline estimate of the worst-case QP iteration count over the operating
//! envelope, written to `manifest.json` (`mpcgen build` warns when the
//! configured cap is below it).
//!
//! The QPs are solved by the *same* routine the emitted code runs: the
//! template `templates/qp_core.rs` compiled here with `Real = f64` (and the
//! largest sizes a valid config can have), not a re-implementation. The QPs
//! are the reference controller's (`mpc_qp::assemble` on the interpolated or
//! scheduled tables), which the runtime tests prove equal to the emitted
//! controller's. Sampled, not certified:
//!
//! 1. closed loops of every built-in scenario (≤ 40 s, as the runtime tests
//!    run them) with this solver warm-started from the previous active set,
//!    as the emitted controller is; each step is also solved cold;
//! 2. every fourth closed-loop step again with a random perturbation of the
//!    estimate (clearance ±8 mil, command rate, PLA rate) and the set point,
//!    warm from the step's active set and cold;
//! 3. rest states at every grid point and midpoint for clearances from 10 mil
//!    below to 30 mil above the limit, three PLA rates, three command rates.
//!
//! The estimate is the largest count seen, with no cap (10 000). The f32
//! controllers run the same algorithm in f32: their counts can differ by a
//! few near ties.

use crate::config::{Config, ModelKind};
use crate::design::tables::ControllerTables;
use crate::emit::files::WorstCase;
use crate::reference::controller::prediction_at;
use crate::reference::estimator::Estimator;
use crate::reference::mpc_qp::{self, QpData, QpInputs};
use crate::sim;
use crate::sim::rng::Rng;
use nalgebra::DVector;

/// The solver's `Real`.
pub type Real = f64;
/// Largest QP of a valid config: m ≤ 10 moves + the slack.
pub const NV: usize = 11;
/// Largest row count: p ≤ MAX_HORIZON_P (clearance and both stroke rows), 2m rate rows, the slack row.
pub const NC: usize = 3 * crate::config::MAX_HORIZON_P + 2 * crate::config::MAX_HORIZON_M + 1;

/// The emitted QP routine, compiled for the generator (`rustfmt::skip`: the
/// template is formatted as it is emitted, not by this crate's `cargo fmt`).
#[rustfmt::skip]
#[path = "../../../templates/qp_core.rs"]
#[allow(clippy::all, dead_code, missing_docs)]
pub mod qp;

/// No cap while estimating.
const UNCAPPED: u32 = 10_000;

/// Solve a QP with the emitted routine from `warm` (updated to the final working set).
pub fn solve(qp: &QpData, warm: &mut qp::QpActiveSet, ws: &mut qp::QpWorkspace, cap: u32) -> (qp::QpOutcome, Vec<f64>) {
    let (nv, nc) = (qp.hessian.nrows(), qp.g.nrows());
    let h: Vec<f64> = (0..nv * nv).map(|k| qp.hessian[(k / nv, k % nv)]).collect();
    // the routine takes G by column
    let g: Vec<f64> = (0..nc * nv).map(|k| qp.g[(k % nc, k / nc)]).collect();
    let problem = qp::QpProblem {
        nv,
        nc,
        h: &h,
        f: qp.gradient.as_slice(),
        g: &g,
        w: qp.w.as_slice(),
        matrices_finite: false,
        h_factored: false,
        factor_kept: false,
    };
    let mut settings = qp::QpSettings::new();
    settings.max_iter = cap;
    let mut z = vec![0.0; nv];
    let outcome = qp::qp_solve(&problem, &settings, ws, warm, &mut z);
    (outcome, z)
}

struct Tally {
    worst: u32,
    samples: usize,
}

impl Tally {
    /// Solve cold and from `warm`: the warm solution and its iteration count.
    fn solve(&mut self, qp: &QpData, warm: &mut qp::QpActiveSet, ws: &mut qp::QpWorkspace) -> (Vec<f64>, u32) {
        let mut cold = qp::QpActiveSet::new();
        let (c, _) = solve(qp, &mut cold, ws, UNCAPPED);
        let (o, z) = solve(qp, warm, ws, UNCAPPED);
        self.worst = self.worst.max(o.iterations).max(c.iterations);
        self.samples += 2;
        (z, o.iterations)
    }
}

/// The QP at a state; `command_mil` is the command applied over the last sample.
fn qp_at(t: &ControllerTables, z: &DVector<f64>, s: f64, rho: f64, command_mil: f64, setpoint_mil: f64) -> QpData {
    let prediction = prediction_at(t, rho, z, s);
    mpc_qp::assemble(
        t,
        &QpInputs { prediction: &prediction, z, s, command_mil, setpoint_mil, clearance_constraint: true },
    )
}

/// A closed-loop controller that solves with the emitted routine and tallies.
struct Sampler<'a> {
    t: &'a ControllerTables,
    est: Option<Estimator>,
    command_mil: f64,
    rate_mil_s: f64,
    warm: qp::QpActiveSet,
    ws: Box<qp::QpWorkspace>,
    tally: Tally,
    closed_loop_worst: u32,
    rng: Rng,
    step: usize,
}

impl sim::Controller for Sampler<'_> {
    fn command_mil(&mut self, _t_s: f64, m: &[f64], pla_pct: f64) -> f64 {
        let t = self.t;
        let y = DVector::from_row_slice(m);
        if self.est.is_none() {
            // start at rest, holding the command found there
            self.command_mil = m[t.command_echo];
        }
        let est = self.est.get_or_insert_with(|| Estimator::new(t, &y, m[t.command_echo], pla_pct));
        let pla_pct = t.filter_pla(est.last_pla_pct, pla_pct);
        let update = est.update(t, &y, pla_pct);
        let last_input = if t.model_kind == ModelKind::Rlpv { self.rate_mil_s } else { self.command_mil };
        let mut z = DVector::zeros(t.nz + 1);
        z.rows_mut(0, t.nz).copy_from(&update.posterior);
        z[t.nz] = last_input;
        let (s, rho) = (update.disturbance_input, m[t.schedule]);
        let qp = qp_at(t, &z, s, rho, self.command_mil, t.clearance_setpoint_mil);
        let (x, warm_iterations) = self.tally.solve(&qp, &mut self.warm, &mut self.ws);
        self.closed_loop_worst = self.closed_loop_worst.max(warm_iterations);
        if self.step % 4 == 0 {
            let mut zp = z.clone();
            zp[t.n + t.clearance] += 8.0 * (2.0 * self.rng.uniform() - 1.0);
            zp[t.nz] += if t.model_kind == ModelKind::Rlpv { 200.0 * (2.0 * self.rng.uniform() - 1.0) } else { 0.0 };
            let sp = t.clearance_setpoint_mil + 5.0 * self.rng.uniform();
            let sp_s = s + 100.0 * (2.0 * self.rng.uniform() - 1.0);
            let cmd =
                (self.command_mil + 20.0 * (2.0 * self.rng.uniform() - 1.0)).clamp(t.stroke_min_mil, t.stroke_max_mil);
            let qp = qp_at(t, &zp, sp_s, rho, cmd, sp);
            let mut warm = self.warm;
            self.tally.solve(&qp, &mut warm, &mut self.ws);
        }
        self.step += 1;
        // the command as the emitted controller computes it
        let first = if x[0].is_finite() { x[0] } else { 0.0 };
        let (lo, hi) = (t.stroke_min_mil, t.stroke_max_mil);
        let (command, input) = match t.model_kind {
            ModelKind::Rlpv => {
                let c = (self.command_mil + t.sample_time_s * (self.rate_mil_s + first)).clamp(lo, hi);
                (c, (c - self.command_mil) / t.sample_time_s)
            }
            ModelKind::Jacobian => {
                let c = (self.command_mil + first).clamp(lo, hi);
                (c, c)
            }
        };
        est.advance(&update, input, pla_pct);
        self.rate_mil_s = if t.model_kind == ModelKind::Rlpv { input } else { 0.0 };
        self.command_mil = command;
        command
    }
}

/// The closed loops the estimate runs: every built-in scenario, cut to 40 s.
pub fn scenarios() -> Vec<crate::sim::scenarios::Scenario> {
    crate::sim::scenarios::BUILT_IN
        .iter()
        .filter_map(|name| crate::sim::scenarios::built_in(name))
        .map(|mut s| {
            s.duration_s = s.duration_s.min(40.0);
            s
        })
        .collect()
}

/// Estimate the worst-case iteration count of a config's QP (deterministic: fixed seeds).
pub fn estimate(config: &Config, t: &ControllerTables) -> WorstCase {
    let mut tally = Tally { worst: 0, samples: 0 };
    let mut ws = Box::new(qp::QpWorkspace::new());
    let mut closed_loop_worst = 0;
    for (k, scenario) in scenarios().into_iter().enumerate() {
        let mut sampler = Sampler {
            t,
            est: None,
            command_mil: 0.0,
            rate_mil_s: 0.0,
            warm: qp::QpActiveSet::new(),
            ws,
            tally,
            closed_loop_worst: 0,
            rng: Rng::new(0x7763_0000 + k as u64),
            step: 0,
        };
        // a scenario whose start cannot be trimmed is skipped
        let _ = crate::sim::closed_loop::run_with_controller(config, &scenario, sim::Faults::NONE, &mut sampler);
        closed_loop_worst = closed_loop_worst.max(sampler.closed_loop_worst);
        (ws, tally) = (sampler.ws, sampler.tally);
    }
    // rest states over the envelope: grid points and midpoints
    let ng = t.points.len();
    let limit = t.clearance_limit_mil;
    for k in 0..2 * ng - 1 {
        let (a, b) = (&t.points[k / 2], &t.points[k.div_ceil(2).min(ng - 1)]);
        let y0 = (&a.linear.y0 + &b.linear.y0) * 0.5;
        let pla = 0.5 * (a.pla_pct + b.pla_pct);
        let uact = y0[t.command_echo];
        for clr_offset_mil in [-10.0, -3.0, 0.0, 3.0, 10.0, 30.0] {
            let mut y = y0.clone();
            y[t.clearance] = limit + clr_offset_mil;
            let est = Estimator::new(t, &y, uact, pla);
            for s in [-200.0, 0.0, 200.0] {
                for rate in [-500.0, 0.0, 500.0] {
                    let mut z = DVector::zeros(t.nz + 1);
                    z.rows_mut(0, t.nz).copy_from(&est.prior);
                    z[t.nz] = if t.model_kind == ModelKind::Rlpv { rate } else { uact };
                    let qp = qp_at(t, &z, s, y[t.schedule], uact, t.clearance_setpoint_mil);
                    tally.solve(&qp, &mut qp::QpActiveSet::new(), &mut ws);
                }
            }
        }
    }
    WorstCase {
        iterations: tally.worst,
        closed_loop_iterations: closed_loop_worst,
        samples: tally.samples,
        method: "sampled (not certified): closed loops of the built-in scenarios warm and cold, perturbed \
                 closed-loop states, rest states at grid points and midpoints; same QP routine in f64"
            .into(),
    }
}
