//! What a move's response meets over the grid, proven from the models' nonzero pattern. In
//! `scheduled` mode the stage models follow the predicted fan speed; when a move's response
//! (the clearance actuator's states) never meets an entry that varies over the grid, its stages
//! need only the fixed entries, and when its predicted outputs do not either, the response to the
//! moves Θ, and so H, is the same along every schedule. The emitters then form Θ and H once; the
//! worst-case analysis, which models the emitted controller, condenses Θ once too.

use crate::design::lpv::DiscreteModel;
use nalgebra::DMatrix;
use serde::Serialize;

/// The proof's two findings (both false when there is no grid point).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MoveResponse {
    /// Every entry of [A B_u] a move's response meets is the same at every grid point.
    pub skips_varying: bool,
    /// And so is every entry of [C D_u] of the predicted outputs it meets: Θ is fixed.
    pub theta_fixed: bool,
}

impl MoveResponse {
    /// The proof on the grid points' discrete models; `predicted` are the output rows of Θ.
    pub fn of(models: &[&DiscreteModel], predicted: &[usize]) -> MoveResponse {
        let Some(first) = models.first() else { return MoveResponse::default() };
        let nz = first.a.nrows();
        let stack = |f: fn(&DiscreteModel) -> (&DMatrix<f64>, &DMatrix<f64>)| -> Vec<DMatrix<f64>> {
            models
                .iter()
                .map(|d| {
                    let (x, u) = f(d);
                    let mut m = DMatrix::zeros(x.nrows(), nz + 1);
                    m.columns_mut(0, nz).copy_from(x);
                    m.set_column(nz, &u.column(0));
                    m
                })
                .collect()
        };
        let advance = stack(|d| (&d.a, &d.b_u));
        let output = stack(|d| (&d.c, &d.d_u));
        let reached = move_columns(&advance, nz);
        let skips_varying = constant_over_grid(&advance, &(0..nz).collect::<Vec<_>>(), &reached);
        let theta_fixed = skips_varying && constant_over_grid(&output, predicted, &reached);
        MoveResponse { skips_varying, theta_fixed }
    }
}

/// The columns a move's response can be nonzero in: the input column `x_u` of a time update
/// [A B_u] (one matrix per grid point) and the states it reaches, the closure of B_u's nonzero
/// rows under A's nonzero pattern at any point. Outside them a move's response is exactly zero.
pub fn move_columns(per_point: &[DMatrix<f64>], x_u: usize) -> Vec<usize> {
    let Some(first) = per_point.first() else { return vec![x_u] };
    let nonzero = |i: usize, j: usize| per_point.iter().any(|p| p[(i, j)] != 0.0);
    let mut reached = vec![x_u];
    loop {
        let more: Vec<usize> =
            (0..first.nrows()).filter(|i| !reached.contains(i) && reached.iter().any(|&j| nonzero(*i, j))).collect();
        if more.is_empty() {
            return reached;
        }
        reached.extend(more);
    }
}

/// Whether every entry of `rows` × `cols` is the same at every grid point.
pub fn constant_over_grid(per_point: &[DMatrix<f64>], rows: &[usize], cols: &[usize]) -> bool {
    let Some(first) = per_point.first() else { return true };
    rows.iter().all(|&i| cols.iter().all(|&j| per_point.iter().all(|p| p[(i, j)] == first[(i, j)])))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3-state time update [A B_u] at two grid points: state 0 (the
    /// "engine") varies over the grid, states 1, 2 (the "actuator") do not.
    fn two_points(actuator_drives_engine: bool) -> Vec<DMatrix<f64>> {
        (0..2)
            .map(|g| {
                let mut m = DMatrix::zeros(3, 4);
                m[(0, 0)] = 0.9 - 0.1 * g as f64; // varies
                m[(1, 1)] = 0.5;
                m[(2, 1)] = 0.2;
                m[(2, 2)] = 1.0;
                m[(1, 3)] = 1.0; // B_u drives state 1
                if actuator_drives_engine {
                    m[(0, 2)] = 0.3;
                }
                m
            })
            .collect()
    }

    #[test]
    fn a_moves_reach_is_the_closure_of_the_input_column_under_the_nonzero_pattern() {
        let mut reach = move_columns(&two_points(false), 3);
        reach.sort_unstable();
        assert_eq!(reach, vec![1, 2, 3], "B_u reaches state 1, which reaches state 2; nothing reaches state 0");
        let advance = two_points(false);
        assert!(constant_over_grid(&advance, &[0, 1, 2], &reach), "the move never meets the varying entry");
        // once the actuator drives the engine state, the move meets the entry that varies
        let coupled = two_points(true);
        let mut reach = move_columns(&coupled, 3);
        reach.sort_unstable();
        assert_eq!(reach, vec![0, 1, 2, 3]);
        assert!(!constant_over_grid(&coupled, &[0, 1, 2], &reach));
    }
}
