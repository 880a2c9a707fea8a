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
//! Then a falsification search (`analysis::falsify`, `codegen.falsification_budget`
//! QP solves) maximises the count over the box of *physically reachable*
//! inputs: per component, the least and largest estimator state, last input
//! and measured disturbance that the closed loops (1) and rest states (3)
//! reached — not the perturbed states of (2) —, the fan speed over the grid,
//! the set point over [limit, 100] mil (as `set_setpoint` clamps it) and the
//! command over the stroke; and over warm starts (row sets of at most nv
//! rows; the empty set is a cold start). It starts from the `SEEDS` worst
//! sampled cases with their warm starts.
//!
//! The estimate is the largest count seen by either, with no cap (10 000).
//! The f32 controllers run the same algorithm in f32: their counts can differ
//! by a few near ties.

use crate::analysis::falsify::{self, Candidate, Space};
use crate::config::{Config, ModelKind, PredictionMode};
use crate::design::tables::ControllerTables;
use crate::emit::files::{Falsified, WorstCase};
use crate::reference::controller::{prediction_at, scheduled_prediction_with};
use crate::reference::estimator::Estimator;
use crate::reference::mpc_qp::{self, QpData, QpInputs};
use crate::sim;
use crate::sim::rng::Rng;
use nalgebra::DVector;

/// The solver's `Real`.
pub type Real = f64;
/// Largest QP of a valid config: m ≤ 10 moves + the slack.
pub const NV: usize = 11;
/// Largest row count: p ≤ MAX_HORIZON_P clearance rows, at most m stroke stages with two rows
/// each, 2m rate rows, the slack row (≤ 256, which the routine's scan needs).
pub const NC: usize = crate::config::MAX_HORIZON_P + 4 * crate::config::MAX_HORIZON_M + 1;
/// The routine solves QPs of every size up to NV × NC here.
const QP_EXACT_SIZE: bool = false;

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

/// A sampled case the search may start from: the input's coordinates (see
/// [`QpInput::coordinates`]), the warm start (empty: cold) and its count.
#[derive(Clone, Debug)]
struct Seed {
    iterations: u32,
    at: Candidate,
}

/// Worst sampled cases kept as seeds of the falsification search.
const SEEDS: usize = 8;

/// The random stream of the falsification search (fixed: builds are reproducible).
const FALSIFY_RNG_SEED: u64 = 0x6661_6c73;

struct Tally {
    worst: u32,
    samples: usize,
    /// The [`SEEDS`] worst cases, worst first (the earliest among equals).
    seeds: Vec<Seed>,
    /// Per-coordinate least and largest input reached by the closed loops and rest states.
    reached: Option<(Vec<f64>, Vec<f64>)>,
}

impl Tally {
    fn new() -> Tally {
        Tally { worst: 0, samples: 0, seeds: vec![], reached: None }
    }

    /// Solve `input`'s QP cold and from `warm`: the warm solution and its iteration count.
    fn solve(
        &mut self,
        t: &ControllerTables,
        input: &QpInput,
        warm: &mut qp::QpActiveSet,
        ws: &mut qp::QpWorkspace,
    ) -> (Vec<f64>, u32) {
        let qp = input.qp(t);
        let rows = warm.idx[..warm.n].to_vec();
        let mut cold = qp::QpActiveSet::new();
        let (c, _) = solve(&qp, &mut cold, ws, UNCAPPED);
        let (o, z) = solve(&qp, warm, ws, UNCAPPED);
        self.worst = self.worst.max(o.iterations).max(c.iterations);
        self.samples += 2;
        self.keep(t, input, vec![], c.iterations);
        self.keep(t, input, rows, o.iterations);
        (z, o.iterations)
    }

    /// Keep a case among the seeds if it is worse than one of them.
    fn keep(&mut self, t: &ControllerTables, input: &QpInput, rows: Vec<usize>, iterations: u32) {
        if self.seeds.len() == SEEDS && self.seeds.last().is_some_and(|s| s.iterations >= iterations) {
            return;
        }
        let k = self.seeds.iter().position(|s| s.iterations < iterations).unwrap_or(self.seeds.len());
        self.seeds.insert(k, Seed { iterations, at: Candidate { x: input.coordinates(t), rows } });
        self.seeds.truncate(SEEDS);
    }

    /// Widen the reachable box to a state the closed loop or a rest state reached.
    fn reach(&mut self, t: &ControllerTables, input: &QpInput) {
        let x = input.coordinates(t);
        let (lo, hi) = self.reached.get_or_insert_with(|| (x.clone(), x.clone()));
        for (i, v) in x.iter().enumerate() {
            lo[i] = lo[i].min(*v);
            hi[i] = hi[i].max(*v);
        }
    }
}

/// Components of z the search moves: the estimator states, and the last
/// input for R-LPV (the Jacobian's last input *is* the command).
fn searched_z(t: &ControllerTables) -> usize {
    if t.model_kind == ModelKind::Rlpv { t.nz + 1 } else { t.nz }
}

/// Name of the measured disturbance input s, its unit in it.
fn pla_input_name(t: &ControllerTables) -> &'static str {
    if t.model_kind == ModelKind::Rlpv { "pla_rate_pct_s" } else { "pla_pct" }
}

/// What one sample's QP is built from.
#[derive(Clone, Debug)]
pub struct QpInput {
    /// Velocity-form state: the estimator state, then the last input.
    pub z: DVector<f64>,
    /// Measured disturbance held over the horizon (PLA rate for R-LPV, PLA for Jacobian).
    pub s: f64,
    pub rho_rpm: f64,
    /// Command applied over the last sample.
    pub command_mil: f64,
    pub setpoint_mil: f64,
}

impl QpInput {
    /// The search coordinates: z's [`searched_z`] components, s, rho, command, set point.
    fn coordinates(&self, t: &ControllerTables) -> Vec<f64> {
        let last = searched_z(t);
        let mut x: Vec<f64> = self.z.rows(0, last).iter().copied().collect();
        x.extend([self.s, self.rho_rpm, self.command_mil, self.setpoint_mil]);
        x
    }

    /// The input at search coordinates `x` (the inverse of `coordinates`).
    fn at(t: &ControllerTables, x: &[f64]) -> QpInput {
        let last = searched_z(t);
        let [s, rho_rpm, command_mil, setpoint_mil] = [x[last], x[last + 1], x[last + 2], x[last + 3]];
        let mut z = DVector::from_element(t.nz + 1, command_mil);
        z.rows_mut(0, last).copy_from_slice(&x[..last]);
        QpInput { z, s, rho_rpm, command_mil, setpoint_mil }
    }

    /// The QP of this input.
    pub fn qp(&self, t: &ControllerTables) -> QpData {
        qp_at(t, &self.z, self.s, self.rho_rpm, self.command_mil, self.setpoint_mil)
    }

    /// Names of s, rho, command and set point, units in the names.
    fn scalar_names(t: &ControllerTables) -> [&'static str; 4] {
        [pla_input_name(t), "rho_rpm", "command_mil", "setpoint_mil"]
    }

    /// Name and value of every input: the estimator states, the last input,
    /// then s, rho, command and set point.
    pub fn named(&self, t: &ControllerTables) -> Vec<(String, f64)> {
        let names = t.estimator_state_names.iter().map(String::as_str).chain([t.last_input_name.as_str()]);
        let scalars = [self.s, self.rho_rpm, self.command_mil, self.setpoint_mil];
        let values = self.z.iter().copied().chain(scalars);
        names.chain(Self::scalar_names(t)).map(str::to_string).zip(values).collect()
    }

    /// The input named as [`QpInput::named`] gives it (`None` if one is missing).
    pub fn from_named(t: &ControllerTables, named: &[(String, f64)]) -> Option<QpInput> {
        let get = |n: &str| named.iter().find(|(k, _)| k == n).map(|(_, v)| *v);
        let names = t.estimator_state_names.iter().chain([&t.last_input_name]);
        let z: Option<Vec<f64>> = names.map(|n| get(n)).collect();
        let [s, rho_rpm, command_mil, setpoint_mil] = Self::scalar_names(t).map(get);
        Some(QpInput {
            z: DVector::from_vec(z?),
            s: s?,
            rho_rpm: rho_rpm?,
            command_mil: command_mil?,
            setpoint_mil: setpoint_mil?,
        })
    }
}

/// Iterations of the emitted routine (uncapped) on `input`'s QP from the warm start `rows`.
pub fn iterations(t: &ControllerTables, input: &QpInput, rows: &[usize], ws: &mut qp::QpWorkspace) -> u32 {
    iterations_on(&input.qp(t), rows, ws)
}

/// Iterations of the emitted routine (uncapped) on `qp` from the warm start `rows`.
fn iterations_on(qp: &QpData, rows: &[usize], ws: &mut qp::QpWorkspace) -> u32 {
    let mut warm = qp::QpActiveSet::new();
    for (slot, &r) in warm.idx.iter_mut().zip(rows) {
        *slot = r;
    }
    warm.n = rows.len().min(NV);
    solve(qp, &mut warm, ws, UNCAPPED).0.iterations
}

/// The QP at a state; `command_mil` is the command applied over the last sample.
fn qp_at(t: &ControllerTables, z: &DVector<f64>, s: f64, rho: f64, command_mil: f64, setpoint_mil: f64) -> QpData {
    // a fixed Θ (`design::moves`) is every grid point's frozen Θ: the emitted controller forms
    // it once, and so does this model of it (the free response alone is followed per state)
    let prediction = match t.prediction {
        PredictionMode::Scheduled if t.move_response.theta_fixed => {
            scheduled_prediction_with(t, rho, z, s, Some(&t.points[0].frozen.theta))
        }
        _ => prediction_at(t, rho, z, s),
    };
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
        let input =
            QpInput { z, s, rho_rpm: rho, command_mil: self.command_mil, setpoint_mil: t.clearance_setpoint_mil };
        self.tally.reach(t, &input);
        let (x, warm_iterations) = self.tally.solve(t, &input, &mut self.warm, &mut self.ws);
        self.closed_loop_worst = self.closed_loop_worst.max(warm_iterations);
        if self.step % 4 == 0 {
            let mut zp = input.z.clone();
            zp[t.n + t.clearance] += 8.0 * (2.0 * self.rng.uniform() - 1.0);
            zp[t.nz] += if t.model_kind == ModelKind::Rlpv { 200.0 * (2.0 * self.rng.uniform() - 1.0) } else { 0.0 };
            let sp = t.clearance_setpoint_mil + 5.0 * self.rng.uniform();
            let sp_s = s + 100.0 * (2.0 * self.rng.uniform() - 1.0);
            let cmd =
                (self.command_mil + 20.0 * (2.0 * self.rng.uniform() - 1.0)).clamp(t.stroke_min_mil, t.stroke_max_mil);
            let perturbed = QpInput { z: zp, s: sp_s, rho_rpm: rho, command_mil: cmd, setpoint_mil: sp };
            let mut warm = self.warm;
            self.tally.solve(t, &perturbed, &mut warm, &mut self.ws);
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
    let mut tally = Tally::new();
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
                    let input = QpInput {
                        z,
                        s,
                        rho_rpm: y[t.schedule],
                        command_mil: uact,
                        setpoint_mil: t.clearance_setpoint_mil,
                    };
                    tally.reach(t, &input);
                    tally.solve(t, &input, &mut qp::QpActiveSet::new(), &mut ws);
                }
            }
        }
    }
    let falsified = falsify_worst(t, &tally, config.codegen.falsification_budget, &mut ws);
    WorstCase {
        iterations: falsified.as_ref().map_or(tally.worst, |f| f.iterations.max(tally.worst)),
        sampled_iterations: tally.worst,
        closed_loop_iterations: closed_loop_worst,
        samples: tally.samples,
        falsified,
        method: "sampled (not certified): closed loops of the built-in scenarios warm and cold, perturbed \
                 closed-loop states, rest states at grid points and midpoints; then falsified: a local search \
                 from the worst samples over warm starts and the box of physically reachable inputs (estimator \
                 states, last input and PLA input as the closed loops and rest states reached them, fan speed \
                 over the grid, set point in [limit, 100] mil, command in the stroke); iterations = the larger \
                 of the two; same QP routine in f64"
            .into(),
    }
}

/// The box of physically reachable inputs (see the module doc), over the
/// search coordinates of [`QpInput`], and the warm-start rows.
fn search_space(t: &ControllerTables, reached: &(Vec<f64>, Vec<f64>)) -> Space {
    let (mut lo, mut hi) = reached.clone();
    let k = lo.len() - 4;
    let rho = t.grid_rho_rpm.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    let limit = t.clearance_limit_mil;
    for (i, (a, b)) in [rho, (t.stroke_min_mil, t.stroke_max_mil), (limit, limit.max(100.0))].into_iter().enumerate() {
        (lo[k + 1 + i], hi[k + 1 + i]) = (a, b);
    }
    Space { lo, hi, rows: t.layout.rows(true), max_rows: t.m + 1 }
}

/// Inputs whose QP the falsification search keeps.
const RECENT_QPS: usize = 4;

/// The falsification search with `budget` QP solves (`None`: budget 0 or no samples).
fn falsify_worst(t: &ControllerTables, tally: &Tally, budget: usize, ws: &mut qp::QpWorkspace) -> Option<Falsified> {
    let space = search_space(t, tally.reached.as_ref()?);
    let seeds: Vec<Candidate> = tally.seeds.iter().map(|s| s.at.clone()).collect();
    // the QPs of the last few inputs: a third of the moves change the warm rows alone, and the
    // QP (its prediction most of all, in `scheduled` mode) depends on the input only
    let mut recent: Vec<(Vec<f64>, QpData)> = Vec::with_capacity(RECENT_QPS);
    let found = falsify::maximise(&space, &seeds, budget, FALSIFY_RNG_SEED, |c| {
        let k = match recent.iter().position(|(x, _)| *x == c.x) {
            Some(k) => k,
            None => {
                if recent.len() == RECENT_QPS {
                    recent.remove(0);
                }
                recent.push((c.x.clone(), QpInput::at(t, &c.x).qp(t)));
                recent.len() - 1
            }
        };
        iterations_on(&recent[k].1, &c.rows, ws)
    })?;
    Some(Falsified {
        iterations: found.value,
        seed_iterations: found.seed_value,
        budget_solves: budget,
        solves: found.evaluations,
        input: QpInput::at(t, &found.at.x).named(t),
        warm_rows: found.at.rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{MAX_HORIZON_M, MAX_HORIZON_P};
    use crate::design::qp_layout::QpLayout;

    /// The routine here is compiled for NC rows (and its scan holds one bit per block of
    /// eight rows in a u32, which the template asserts at compile time): every layout a
    /// valid config can have fits, and the largest one has exactly NC.
    #[test]
    fn every_valid_layout_fits_the_routines_rows() {
        let mut largest = 0;
        for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
            for m in 1..=MAX_HORIZON_M {
                for p in [m, m + 1, 50, MAX_HORIZON_P] {
                    for rate_limited in [false, true] {
                        let rows = QpLayout::new(kind, (p, m), 0.02, 0.1, 1e4, rate_limited).rows(true);
                        assert!(rows <= NC, "{kind:?} p = {p}, m = {m}: {rows} rows");
                        largest = largest.max(rows);
                    }
                }
            }
        }
        assert_eq!(largest, NC);
    }
}
