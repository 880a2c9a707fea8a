//! Open-loop model validation in the manner of the paper's Fig. 5–6: the
//! truth engine runs a scenario with the actuator held, and in parallel
//! each model's estimator is fed the measured outputs and makes p-step
//! predictions with the measured disturbance held over the horizon (the
//! Jacobian model holds PLA, the R-LPV model holds its rate) and the
//! command held. Errors are RMS over the transient window.

use crate::config::ModelKind;
use crate::design::tables::ControllerTables;
use crate::plant::Plant;
use crate::plant::outputs::Authority;
use crate::reference::estimator::Estimator;
use crate::sim::closed_loop::RunError;
use crate::sim::scenarios::Scenario;
use crate::sim::{self, Timing};
use nalgebra::DVector;
use serde::Serialize;

/// RMS errors of one quantity set; the scheduling output's in its own unit
/// (the report's `schedule`: the built-in engine's fan speed XN2 [rpm]).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Errors {
    /// The scheduling output.
    pub schedule: f64,
    /// Its rate, per second (the built-in engine's fan acceleration dXN2/dt [rpm/s]).
    pub schedule_rate_per_s: f64,
    /// Clearance CLR [mil].
    pub clr_mil: f64,
    /// Unactuated clearance [mil] (Fig. 5's "unactuated clearance"; null for a
    /// plant without an actuator position).
    pub clr_unactuated_mil: f64,
}

/// The validation of one model kind.
#[derive(Clone, Debug, Serialize)]
pub struct ModelValidation {
    pub kind: ModelKind,
    /// RMS estimation errors (posterior estimate vs truth) in the window.
    pub estimation_rms: Errors,
    /// RMS estimator residuals: one-step prediction ŷ_k|k−1 vs the measurement
    /// (the paper's Fig. 5 "residual errors"); the rate entry is unused (0).
    pub residual_rms: Errors,
    /// RMS p-step prediction errors over all horizon steps, for predictions started in the window.
    pub prediction_rms: Errors,
    /// Time series for plots: t, estimated XN2, estimated dXN2/dt, estimated unactuated clearance.
    #[serde(skip)]
    pub traces: Vec<[f64; 4]>,
    /// Prediction snapshots of dXN2/dt: (start time, [(t, rate)]).
    #[serde(skip)]
    pub rate_snapshots: Vec<(f64, Vec<(f64, f64)>)>,
}

/// Truth time series used by the comparison: t, XN2, dXN2/dt, CLR, unactuated CLR.
pub type TruthTrace = Vec<[f64; 5]>;

struct Accumulator {
    sums: [f64; 4],
    count: f64,
}

impl Accumulator {
    fn new() -> Self {
        Accumulator { sums: [0.0; 4], count: 0.0 }
    }
    fn add(&mut self, e: [f64; 4]) {
        for (s, v) in self.sums.iter_mut().zip(e) {
            *s += v * v;
        }
        self.count += 1.0;
    }
    fn rms(&self) -> Errors {
        let r = |s: f64| if self.count > 0.0 { (s / self.count).sqrt() } else { 0.0 };
        Errors {
            schedule: r(self.sums[0]),
            schedule_rate_per_s: r(self.sums[1]),
            clr_mil: r(self.sums[2]),
            clr_unactuated_mil: r(self.sums[3]),
        }
    }
}

/// What the estimators see of an open-loop truth run, and the truth itself.
pub struct TruthRun {
    /// Measured outputs per sample (the plant's output order).
    pub measured: Vec<DVector<f64>>,
    /// PLA per sample [%].
    pub pla_pct: Vec<f64>,
    /// Truth trace for the comparison.
    pub trace: TruthTrace,
    /// The scheduling output and the clearance, and the actuator position
    /// (unactuated clearance = CLR + position) when the plant has one.
    schedule: usize,
    clearance: usize,
    position: Option<usize>,
    /// Whether the design model's first state is the scheduling output (its
    /// rate is then an R-LPV state, read directly rather than differenced).
    rate_is_state: bool,
}

/// Run the truth open loop and record what the estimators see. The
/// scheduling output's rate is the truth's own when it records one
/// (`<name>_rate_<unit>_s`), else a central difference of the samples.
pub fn truth_run(plant: &Plant, scenario: &Scenario, timing: Timing, uact_mil: f64) -> Result<TruthRun, RunError> {
    let mut truth_plant = plant.truth()?;
    let x0 = truth_plant.equilibrium(scenario.pla_pct.at(0.0), uact_mil)?;
    let o = &plant.outputs;
    let mut open_loop = sim::OpenLoop { uact_mil };
    let traj = sim::run_with_faults(
        truth_plant.as_mut(),
        o,
        scenario,
        timing,
        x0,
        uact_mil,
        &mut open_loop,
        sim::Faults::NONE,
    )?;
    let position = match o.authority {
        Authority::BuiltIn { position } => Some(position),
        Authority::StrokeEndTrims => None,
    };
    let schedule = &o.channels[o.schedule];
    let rate_name = format!("{}_rate_{}_s", schedule.short_name(), schedule.unit_suffix());
    let y: Vec<f64> = traj.samples.iter().map(|s| s.measured[o.schedule]).collect();
    let rates = traj.series(&rate_name).unwrap_or_else(|| central_rate(&y, timing.sample_time_s));
    let unactuated = traj.series("clr_unactuated_mil");
    let trace = traj
        .samples
        .iter()
        .enumerate()
        .map(|(k, s)| [s.t_s, y[k], rates[k], s.clr_mil, unactuated.as_ref().map_or(f64::NAN, |u| u[k])])
        .collect();
    Ok(TruthRun {
        measured: traj.samples.iter().map(|s| DVector::from_row_slice(&s.measured)).collect(),
        pla_pct: traj.samples.iter().map(|s| s.pla_pct).collect(),
        trace,
        schedule: o.schedule,
        clearance: o.clearance,
        position,
        rate_is_state: position.is_some(),
    })
}

/// The rate of a sampled signal: central differences, one-sided at the ends.
fn central_rate(y: &[f64], ts: f64) -> Vec<f64> {
    let last = y.len().saturating_sub(1);
    (0..y.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
            if b > a { (y[b] - y[a]) / (ts * (b - a) as f64) } else { 0.0 }
        })
        .collect()
}

/// Validate one model against a recorded truth run, errors over `window_s`.
pub fn validate(
    tables: &ControllerTables,
    run: &TruthRun,
    uact_mil: f64,
    window_s: (f64, f64),
    snapshot_every: usize,
) -> ModelValidation {
    let (ys, plas, truth) = (&run.measured, &run.pla_pct, &run.trace);
    let (sched, clr) = (run.schedule, run.clearance);
    let unactuated = |y: &DVector<f64>| run.position.map_or(f64::NAN, |x| y[clr] + y[x]);
    let ts = tables.sample_time_s;
    let p = tables.p;
    let mut est = Estimator::new(tables, &ys[0], uact_mil, plas[0]);
    let (mut e_acc, mut p_acc, mut r_acc) = (Accumulator::new(), Accumulator::new(), Accumulator::new());
    let mut traces = Vec::with_capacity(ys.len());
    let mut rate_snapshots = vec![];
    let input = match tables.model_kind {
        ModelKind::Rlpv => 0.0,
        ModelKind::Jacobian => uact_mil,
    };
    // rate of the scheduling output: a state for R-LPV (when it is the first
    // state's output); else the model's step
    let rate_of = |kind: ModelKind, z: &DVector<f64>, next: &DVector<f64>| match kind {
        ModelKind::Rlpv if run.rate_is_state => z[0],
        ModelKind::Jacobian if run.rate_is_state => (next[0] - z[0]) / ts,
        _ => {
            let (m, s) = (tables.model_at(z[tables.n + sched]), 0.0);
            (m.output(next, input, s)[sched] - m.output(z, input, s)[sched]) / ts
        }
    };
    for k in 0..ys.len() {
        let up = est.update(tables, &ys[k], plas[k]);
        let prior = up.model.output(&est.prior, est.last_input, up.disturbance_input);
        let next = up.model.advance(&up.posterior, input, up.disturbance_input);
        let y_hat = &up.outputs;
        let est_rate = rate_of(tables.model_kind, &up.posterior, &next);
        let unact_hat = unactuated(y_hat);
        let t = truth[k][0];
        traces.push([t, y_hat[sched], est_rate, unact_hat]);
        let in_window = t >= window_s.0 && t <= window_s.1;
        if in_window {
            let r = &prior - &ys[k];
            r_acc.add([r[sched], 0.0, r[clr], unactuated(&r)]);
            e_acc.add([
                y_hat[sched] - truth[k][1],
                est_rate - truth[k][2],
                y_hat[clr] - truth[k][3],
                unact_hat - truth[k][4],
            ]);
        }
        // p-step prediction, frozen model, inputs held
        if in_window && k + p < ys.len() {
            let mut z = up.posterior.clone();
            let mut snap = vec![];
            for i in 1..=p {
                let z_next = up.model.advance(&z, input, up.disturbance_input);
                let z_after = up.model.advance(&z_next, input, up.disturbance_input);
                let y = up.model.output(&z_next, input, up.disturbance_input);
                let rate = rate_of(tables.model_kind, &z_next, &z_after);
                let tr = truth[k + i];
                p_acc.add([y[sched] - tr[1], rate - tr[2], y[clr] - tr[3], unactuated(&y) - tr[4]]);
                snap.push((tr[0], rate));
                z = z_next;
            }
            if snapshot_every > 0 && k % snapshot_every == 0 {
                rate_snapshots.push((t, snap));
            }
        }
        est.advance(&up, input, plas[k]);
    }
    ModelValidation {
        kind: tables.model_kind,
        estimation_rms: e_acc.rms(),
        residual_rms: r_acc.rms(),
        prediction_rms: p_acc.rms(),
        traces,
        rate_snapshots,
    }
}
