//! The structure of every sample's QP, fixed by the config: its variables,
//! its row blocks in order, the command map of each stroke-bounded stage,
//! the slack's scale and the move cost. Built once with the tables; the
//! reference controller assembles its QPs from it and the emitters print
//! it, so the two cannot hold different versions of it.
//!
//! Variables x = [ΔU (m moves); ε̃ = ε / σ]; rows, in this order: the
//! clearance lower bound at steps 1..p (constrained controllers only), the
//! stroke lower then upper bound at the stages I, the rate-limit pairs
//! (when configured), ε ≥ 0. See `reference::mpc_qp` for the QP itself.
//!
//! The stroke bounds the *command* c_i applied over stage i. R-LPV
//! integrates the rate, c_i = c_{−1} + Ts Σ_{l≤i} u'_l with
//! u'_l = u'_{−1} + Σ_{j≤min(l,m−1)} Δ_j, so that
//! c_i = c_{−1} + Ts (i+1) u'_{−1} + Σ_{j≤min(i,m−1)} Ts (i+1−j) Δ_j; Jacobian LPV steps it,
//! c_i = c_{−1} + Σ_{j≤min(i,m−1)} Δ_j. Beyond the control horizon the
//! command is affine in i (R-LPV, from i = m−2 on) or constant (Jacobian,
//! from i = m−1 on), so over i = 0..p−1 its extremes are at the end points
//! of that range: the rows at I = {0 .. m−2} ∪ {p−1} (R-LPV) or
//! I = {0 .. m−1} (Jacobian) bound the command at every step of the horizon
//! with the same slack, and the feasible set is that of all p steps.

use crate::config::ModelKind;
use crate::design::predict::QpMaps;
use crate::design::tables::ser_vector;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The command over one stroke-bounded stage i:
/// c_i = c_{−1} + `rate` u'_{−1} + Σ_j `moves[j]` Δ_j.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrokeStage {
    pub stage: usize,
    /// Coefficient of each move (m).
    pub moves: Vec<f64>,
    /// Coefficient of the last rate u'_{−1} (zero for Jacobian LPV, which has none).
    pub rate: f64,
}

/// The QP structure of a design.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QpLayout {
    pub model_kind: ModelKind,
    /// Prediction and control horizons.
    pub p: usize,
    pub m: usize,
    /// The stages I the stroke rows bound, with their command maps.
    pub stroke: Vec<StrokeStage>,
    /// Whether the rate-limit row pairs are present.
    pub rate_limited: bool,
    /// Scale σ of the slack variable: ε [mil] = σ ε̃, σ = 1/√(2 ρ_q), so that the slack's
    /// Hessian entry is 1 instead of ~1e4, which keeps the QP well conditioned in f32.
    pub slack_scale: f64,
    /// Weights R on the moves in the condensed QP maps (see `move_weights`).
    #[serde(serialize_with = "ser_vector")]
    pub move_weights: DVector<f64>,
    /// Sample time [s] and move weight R of the command-step cost.
    pub sample_time_s: f64,
    pub r_move: f64,
}

/// The stages I whose command the stroke rows bound (see the module doc).
fn stroke_stages(kind: ModelKind, p: usize, m: usize) -> Vec<usize> {
    let mut stages: Vec<usize> = match kind {
        ModelKind::Rlpv => (0..=m.saturating_sub(2)).chain([p - 1]).collect(),
        ModelKind::Jacobian => (0..m).collect(),
    };
    stages.dedup();
    stages
}

/// Weights on the decision moves ΔU. Jacobian LPV: the moves are command
/// steps, weighted by R. R-LPV: the moves change the command *rate*, and the
/// command steps Ts·u' are weighted through `add_command_step_cost`; a
/// vanishing weight (1e-6 R) on the rate changes themselves keeps the maps
/// well defined.
fn move_weights(kind: ModelKind, m: usize, r: f64) -> DVector<f64> {
    match kind {
        ModelKind::Jacobian => DVector::from_element(m, r),
        ModelKind::Rlpv => DVector::from_element(m, 1e-6 * r),
    }
}

impl QpLayout {
    /// The layout of a design: model kind, horizons, sample time [s], move weight R,
    /// quadratic slack penalty ρ_q [1/mil²] and whether a rate limit is configured.
    pub fn new(
        model_kind: ModelKind,
        (p, m): (usize, usize),
        sample_time_s: f64,
        r_move: f64,
        slack_quadratic: f64,
        rate_limited: bool,
    ) -> QpLayout {
        let ts = sample_time_s;
        let stroke = stroke_stages(model_kind, p, m)
            .into_iter()
            .map(|i| StrokeStage {
                stage: i,
                moves: (0..m)
                    .map(|j| match model_kind {
                        _ if j > i => 0.0,
                        ModelKind::Rlpv => ts * (i + 1 - j) as f64,
                        ModelKind::Jacobian => 1.0,
                    })
                    .collect(),
                rate: if model_kind == ModelKind::Rlpv { ts * (i + 1) as f64 } else { 0.0 },
            })
            .collect();
        QpLayout {
            model_kind,
            p,
            m,
            stroke,
            rate_limited,
            slack_scale: 1.0 / (2.0 * slack_quadratic).sqrt(),
            move_weights: move_weights(model_kind, m, r_move),
            sample_time_s,
            r_move,
        }
    }

    /// The part of the QP the config alone fixes (what the scheduled mode adds
    /// to its online condensing): the Hessian 2R plus the R-LPV command-step
    /// cost (m × m), and the gradient per unit last rate u'_{−1} (m; zero for
    /// Jacobian LPV).
    pub fn move_cost(&self) -> (DMatrix<f64>, DVector<f64>) {
        let m = self.m;
        let mut cost = QpMaps {
            hessian: DMatrix::from_diagonal(&(&self.move_weights * 2.0)),
            grad_z: DMatrix::zeros(m, 1),
            grad_s: DMatrix::zeros(m, 1),
            grad_k: DVector::zeros(m),
            grad_ref: DMatrix::zeros(m, 1),
        };
        self.add_command_step_cost(&mut cost);
        (cost.hessian, cost.grad_z.column(0).into_owned())
    }

    /// QP variables: the m moves and the scaled slack.
    pub fn variables(&self) -> usize {
        self.m + 1
    }

    /// QP rows, with or without the clearance bound.
    pub fn rows(&self, clearance_constraint: bool) -> usize {
        let clearance = if clearance_constraint { self.p } else { 0 };
        clearance + 2 * self.stroke.len() + if self.rate_limited { 2 * self.m } else { 0 } + 1
    }

    /// R-LPV: add the cost of the command steps Σ_{i<p} R (Ts u'_{k+i})² to
    /// condensed QP maps, with u'_{k+i} = u'_{k−1} + Σ_{j≤min(i,m−1)} Δ_j (the
    /// rate is held beyond the control horizon, so a ramp left running is paid
    /// for at every step). This is eq. 5's control penalty for the rate-based
    /// input, and the same R on the same command steps as the Jacobian
    /// controller: both models are tuned alike. u'_{k−1} is the last entry of
    /// the velocity-form state, the last column of `grad_z`.
    pub fn add_command_step_cost(&self, qp: &mut QpMaps) {
        if self.model_kind != ModelKind::Rlpv {
            return;
        }
        let w = 2.0 * self.r_move * self.sample_time_s * self.sample_time_s;
        let last = qp.grad_z.ncols() - 1;
        for i in 0..self.p {
            let k = i.min(self.m - 1);
            // S_i = [1 … 1 (k+1 ones), 0 …]
            for a in 0..=k {
                for b in 0..=k {
                    qp.hessian[(a, b)] += w;
                }
                qp.grad_z[(a, last)] += w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The commands c_0 … c_{p−1} by running the actuator logic step by step.
    fn simulate_commands(kind: ModelKind, ts_s: f64, p: usize, moves: &[f64], rate_prev: f64, c_prev: f64) -> Vec<f64> {
        let (mut rate, mut command) = (rate_prev, c_prev);
        (0..p)
            .map(|i| {
                let step = moves.get(i).copied().unwrap_or(0.0);
                match kind {
                    ModelKind::Rlpv => {
                        rate += step;
                        command += ts_s * rate;
                    }
                    ModelKind::Jacobian => command += step,
                }
                command
            })
            .collect()
    }

    #[test]
    fn stroke_maps_are_the_integrated_rate_or_the_summed_steps() {
        // R-LPV, Ts = 0.5, m = 3, stage 4: c_4 = c + 2.5 u' + 0.5 (5 Δ0 + 4 Δ1 + 3 Δ2)
        let r = QpLayout::new(ModelKind::Rlpv, (5, 3), 0.5, 0.1, 1e4, false);
        let s = r.stroke.iter().find(|s| s.stage == 4).unwrap();
        assert_eq!((s.moves.clone(), s.rate), (vec![2.5, 2.0, 1.5], 2.5));
        // stage 0 feels only the first move, once
        assert_eq!((r.stroke[0].moves.clone(), r.stroke[0].rate), (vec![0.5, 0.0, 0.0], 0.5));
        // Jacobian: c_1 = c + Δ0 + Δ1, no rate
        let j = QpLayout::new(ModelKind::Jacobian, (5, 3), 0.5, 0.1, 1e4, false);
        assert_eq!((j.stroke[1].moves.clone(), j.stroke[1].rate), (vec![1.0, 1.0, 0.0], 0.0));
    }

    #[test]
    fn stroke_stages_of_the_paper_cases() {
        assert_eq!(stroke_stages(ModelKind::Rlpv, 20, 2), vec![0, 19]);
        assert_eq!(stroke_stages(ModelKind::Rlpv, 50, 5), vec![0, 1, 2, 3, 49]);
        assert_eq!(stroke_stages(ModelKind::Rlpv, 10, 1), vec![0, 9]);
        assert_eq!(stroke_stages(ModelKind::Rlpv, 1, 1), vec![0]);
        assert_eq!(stroke_stages(ModelKind::Jacobian, 15, 3), vec![0, 1, 2]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// The stroke rows at the stages I see the highest and the lowest
        /// command of the whole horizon, whatever the moves: bounding them
        /// bounds every step (the feasible set is that of all p rows); and
        /// each row's closed-form map is the simulated command.
        #[test]
        fn stroke_stages_hold_the_extremes_of_the_command_over_the_horizon(
            rate_based in any::<bool>(),
            p in 1usize..40,
            m_frac in 0.0f64..1.0,
            ts_s in 0.005f64..0.2,
            moves in proptest::collection::vec(-50.0f64..50.0, 40),
            rate_prev in -100.0f64..100.0,
            c_prev in 0.0f64..100.0,
        ) {
            let kind = if rate_based { ModelKind::Rlpv } else { ModelKind::Jacobian };
            let m = 1 + ((p - 1) as f64 * m_frac) as usize;
            let moves = &moves[..m];
            let all = simulate_commands(kind, ts_s, p, moves, rate_prev, c_prev);
            let scale = 1.0 + all.iter().fold(0.0f64, |a, c| a.max(c.abs()));
            let layout = QpLayout::new(kind, (p, m), ts_s, 0.1, 1e4, false);
            let mut seen = vec![];
            for s in &layout.stroke {
                let c = c_prev + s.rate * rate_prev + s.moves.iter().zip(moves).map(|(g, d)| g * d).sum::<f64>();
                prop_assert!((c - all[s.stage]).abs() <= 1e-12 * scale, "stage {}: map {c}, simulated {}", s.stage, all[s.stage]);
                seen.push(all[s.stage]);
            }
            let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
            prop_assert!(max(&seen) >= max(&all) - 1e-12 * scale, "highest command {} missed", max(&all));
            prop_assert!(min(&seen) <= min(&all) + 1e-12 * scale, "lowest command {} missed", min(&all));
        }
    }

    #[test]
    fn the_move_cost_is_2r_plus_the_command_step_cost() {
        // R-LPV, p = 3, m = 2: S_0 = [1 0], S_1 = S_2 = [1 1]; cost Σ R Ts² (S_i Δ + u')²
        let (r, ts) = (0.1, 0.02);
        let layout = QpLayout::new(ModelKind::Rlpv, (3, 2), ts, r, 1e4, false);
        let w = 2.0 * r * ts * ts;
        let (h, rate) = layout.move_cost();
        let expected = [[2e-6 * r + 3.0 * w, 2.0 * w], [2.0 * w, 2e-6 * r + 2.0 * w]];
        for (a, row) in expected.iter().enumerate() {
            for (b, v) in row.iter().enumerate() {
                assert!((h[(a, b)] - v).abs() <= 1e-15, "H[{a}][{b}] = {} vs {v}", h[(a, b)]);
            }
        }
        assert!((rate[0] - 3.0 * w).abs() <= 1e-15);
        assert!((rate[1] - 2.0 * w).abs() <= 1e-15);
        // Jacobian: the moves are the command steps, 2R alone
        let j = QpLayout::new(ModelKind::Jacobian, (3, 2), ts, r, 1e4, false);
        assert_eq!(j.move_cost(), (DMatrix::from_diagonal(&DVector::from_element(2, 2.0 * r)), DVector::zeros(2)));
        assert_eq!(layout.rows(true), 3 + 2 * 2 + 1);
        assert_eq!(QpLayout::new(ModelKind::Jacobian, (3, 2), ts, r, 1e4, true).rows(false), 2 * 2 + 4 + 1);
    }
}
