//! QP dumps (`mpcgen simulate --dump-qp <file.jsonl>`): every step's QP as
//! the reference controller saw it, one JSON object a line, so that any
//! solver can be run on exactly the same problems.
//!
//! The first line is a header (`"kind": "mpcgen-qp-dump"`) stating the
//! conventions; each further line is one controller step:
//!
//!   minimise ½ xᵀ H x + fᵀ x   subject to   G x ≤ w
//!
//! with `x = [Δu_0 … Δu_{m−1}; ε/σ]` and the rows of `mpc_qp` (clearance,
//! stroke low, stroke high, optional rate, slack ≥ 0), matrices as lists of
//! rows (row-major), f64 printed with round-trip precision. `solution` is the
//! reference's (Clarabel, polished), `active_set` the rows it holds active
//! and `multipliers` the KKT multipliers λ ≥ 0 of all rows (Clarabel's duals,
//! exact after the polish): H x + f + Gᵀ λ = 0. `measured` and `pla_pct` are the inputs
//! of the step, so the same sequence can be replayed through a generated
//! controller.

use crate::config::ModelKind;
use crate::reference::controller::{ReferenceController, StepData};
use crate::sim::{ControlRecord, Controller};
use nalgebra::DMatrix;
use serde::Serialize;

/// The first line of a dump: what the numbers mean.
#[derive(Clone, Debug, Serialize)]
pub struct DumpHeader {
    /// Always `mpcgen-qp-dump`.
    pub kind: &'static str,
    /// Format version of the step lines.
    pub format_version: u32,
    pub config: String,
    pub scenario: String,
    /// `rlpv` or `jacobian`.
    pub model_kind: String,
    pub clearance_constraint: bool,
    /// Number of step lines that follow.
    pub steps: usize,
    pub sample_time_s: f64,
    /// Problem statement the step lines instantiate.
    pub problem: &'static str,
    /// Names and units of the entries of x.
    pub variables: Vec<String>,
    /// ε [mil] = σ · x[m].
    pub slack_scale_mil: f64,
    /// Row blocks of G, in order: (name, count).
    pub row_blocks: Vec<(String, usize)>,
    /// Layout of the matrices.
    pub layout: &'static str,
}

/// One step line of a dump.
#[derive(Clone, Debug, Serialize)]
pub struct DumpStep {
    pub step: usize,
    pub t_s: f64,
    /// The measured outputs the controller read (the header's output order).
    pub measured: Vec<f64>,
    /// PLA the controller saw [%].
    pub pla_pct: f64,
    /// Reference status (`Optimal`, `ReducedAccuracy`, `SolverFailed`, `BadMeasurement`, `SafeMode`).
    pub status: String,
    /// Solver iterations (Clarabel's interior-point iterations).
    pub iterations: u32,
    /// Command the reference applied [mil].
    pub command_mil: f64,
    /// The QP; absent when the step had no QP (bad measurement).
    pub qp: Option<DumpQp>,
}

/// A QP with its solution, in plain lists.
#[derive(Clone, Debug, Serialize)]
pub struct DumpQp {
    pub hessian: Vec<Vec<f64>>,
    pub gradient: Vec<f64>,
    pub g: Vec<Vec<f64>>,
    pub w: Vec<f64>,
    pub solution: Vec<f64>,
    pub active_set: Vec<usize>,
    pub multipliers: Vec<f64>,
}

fn rows_of(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

impl DumpQp {
    fn of(d: &StepData) -> DumpQp {
        DumpQp {
            hessian: rows_of(&d.qp.hessian),
            gradient: d.qp.gradient.iter().copied().collect(),
            g: rows_of(&d.qp.g),
            w: d.qp.w.iter().copied().collect(),
            solution: d.solution.iter().copied().collect(),
            active_set: d.active_set.clone(),
            multipliers: d.multipliers.iter().copied().collect(),
        }
    }
}

/// The reference controller, recording every step for a dump.
pub struct QpRecorder {
    pub controller: ReferenceController,
    /// Whether the controller imposes the clearance rows (it was built so).
    pub clearance_constraint: bool,
    pub steps: Vec<DumpStep>,
}

impl QpRecorder {
    /// Record the steps of `controller`, built with `clearance_constraint`.
    pub fn new(controller: ReferenceController, clearance_constraint: bool) -> QpRecorder {
        QpRecorder { controller, clearance_constraint, steps: vec![] }
    }

    /// The dump: header line and one line per recorded step, newline-terminated.
    pub fn to_jsonl(&self, config: &str, scenario: &str) -> String {
        let t = self.controller.tables();
        let constrained = self.clearance_constraint;
        let mut blocks = vec![];
        if constrained {
            blocks.push(("clearance_lower: -(CLR_i) - eps <= -CLR_min, i = 1..p".to_string(), t.p));
        }
        let stages: Vec<usize> = t.layout.stroke.iter().map(|s| s.stage).collect();
        let listed = stages.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", ");
        blocks.push((
            format!("stroke_lower: -(c_i) - eps <= -stroke_min, command c_i over stage i = {listed}"),
            stages.len(),
        ));
        blocks.push((
            format!("stroke_upper: c_i - eps <= stroke_max, command c_i over stage i = {listed}"),
            stages.len(),
        ));
        if t.rate_limit_mil_s.is_some() {
            blocks.push(("rate: +rate_j <= r, -rate_j <= r, j = 0..m-1 (pairs)".to_string(), 2 * t.m));
        }
        blocks.push(("slack: -eps <= 0".to_string(), 1));
        let move_unit = match t.model_kind {
            ModelKind::Rlpv => "change of the actuator rate [mil/s]",
            ModelKind::Jacobian => "actuator command step [mil]",
        };
        let mut variables: Vec<String> = (0..t.m).map(|j| format!("du_{j}: {move_unit}")).collect();
        variables.push("eps_scaled: slack / slack_scale_mil [1]".into());
        let header = DumpHeader {
            kind: "mpcgen-qp-dump",
            format_version: 1,
            config: config.to_string(),
            scenario: scenario.to_string(),
            model_kind: format!("{:?}", t.model_kind).to_lowercase(),
            clearance_constraint: constrained,
            steps: self.steps.len(),
            sample_time_s: t.sample_time_s,
            problem: "minimise 0.5 x'Hx + f'x subject to G x <= w; H = hessian, f = gradient",
            variables,
            slack_scale_mil: t.layout.slack_scale,
            row_blocks: blocks,
            layout: "matrices are lists of rows; multipliers has one entry per row of G",
        };
        let mut out = serde_json::to_string(&header).expect("the header serialises") + "\n";
        for s in &self.steps {
            out += &(serde_json::to_string(s).expect("finite QP data serialises") + "\n");
        }
        out
    }
}

impl Controller for QpRecorder {
    fn command_mil(&mut self, t_s: f64, measured: &[f64], pla_pct: f64) -> f64 {
        let command_mil = self.controller.step(measured, pla_pct);
        let last = self.controller.last.as_ref();
        self.steps.push(DumpStep {
            step: self.steps.len(),
            t_s,
            measured: measured.to_vec(),
            pla_pct,
            status: format!("{:?}", self.controller.last_status),
            iterations: last.map_or(0, |d| d.iterations),
            command_mil,
            qp: last.map(DumpQp::of),
        });
        command_mil
    }

    fn record(&self) -> Option<ControlRecord> {
        self.controller.record()
    }
}
