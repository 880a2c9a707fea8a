//! Degenerate QPs through the emitted QP routine (`templates/qp_core.rs`,
//! compiled in `mpcgen::analysis::worst_case` with Real = f64): duplicate and parallel
//! rows, zero rows (w ≥ 0: ignored; w < 0: infeasible, flagged), bounds
//! exactly active at the unconstrained optimum and degenerate vertices. Each
//! is solved to Clarabel's optimum or flagged, and the iteration cap is
//! never exceeded (no cycling), including with a cap of 1.

use mpcgen::analysis::worst_case::{qp, solve};
use mpcgen::reference::controller::solve_clarabel;
use mpcgen::reference::mpc_qp::QpData;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn qp_of(h: &[f64], f: &[f64], g: &[&[f64]], w: &[f64]) -> QpData {
    let nv = f.len();
    QpData {
        hessian: DMatrix::from_row_slice(nv, nv, h),
        gradient: DVector::from_column_slice(f),
        g: DMatrix::from_row_slice(g.len(), nv, &g.concat()),
        w: DVector::from_column_slice(w),
    }
}

fn run(q: &QpData, cap: u32) -> (qp::QpOutcome, DVector<f64>) {
    let mut ws = Box::new(qp::QpWorkspace::new());
    let (o, z) = solve(q, &mut qp::QpActiveSet::new(), &mut ws, cap);
    (o, DVector::from_vec(z))
}

/// Solved exactly: optimal, feasible and as good as Clarabel.
fn assert_solved(what: &str, q: &QpData) {
    let (o, z) = run(q, 50);
    assert_eq!(o.status, qp::QpStatus::Optimal, "{what}");
    let (xc, _, _, _) = solve_clarabel(q);
    let (j, jc) = (q.objective(&z), q.objective(&xc));
    assert!(q.max_violation(&z) <= 1e-9, "{what}: violation {}", q.max_violation(&z));
    assert!(j <= jc + 1e-8 * jc.abs().max(1.0), "{what}: objective {j} vs Clarabel {jc}");
    assert!((&z - &xc).amax() <= 1e-5, "{what}: {z} vs Clarabel {xc}");
    for cap in [1, 2] {
        let (o, _) = run(q, cap);
        assert!(o.iterations <= cap, "{what}: {} iterations above the cap {cap}", o.iterations);
    }
}

const H: [f64; 9] = [4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0];
const F: [f64; 3] = [-8.0, -6.0, -4.0];

#[test]
fn duplicate_rows_are_solved() {
    let r: &[f64] = &[1.0, 1.0, 1.0];
    assert_solved("duplicate", &qp_of(&H, &F, &[r, r, r], &[1.0, 1.0, 1.0]));
    let e: &[f64] = &[1.0, 0.0, 0.0];
    assert_solved("duplicates of two rows", &qp_of(&H, &F, &[r, e, r, e], &[1.0, 0.2, 1.0, 0.2]));
}

#[test]
fn parallel_rows_are_solved() {
    let r: &[f64] = &[1.0, 1.0, 1.0];
    let r2: &[f64] = &[2.0, 2.0, 2.0];
    let r3: &[f64] = &[1e-3, 1e-3, 1e-3];
    // the same half-space scaled, a looser and a tighter parallel one
    assert_solved("scaled", &qp_of(&H, &F, &[r, r2, r3], &[1.0, 2.0, 1e-3]));
    assert_solved("looser and tighter", &qp_of(&H, &F, &[r, r2, r3], &[1.0, 3.0, 0.5e-3]));
    // opposite parallel rows: an equality 1 ≤ r·z ≤ 1
    let neg: &[f64] = &[-1.0, -1.0, -1.0];
    assert_solved("opposite pair (equality)", &qp_of(&H, &F, &[r, neg], &[1.0, -1.0]));
}

#[test]
fn zero_rows_are_ignored_when_satisfied_and_flagged_when_not() {
    let zero: &[f64] = &[0.0, 0.0, 0.0];
    let r: &[f64] = &[1.0, 1.0, 1.0];
    assert_solved("zero row, w > 0", &qp_of(&H, &F, &[zero, r], &[1.0, 1.0]));
    assert_solved("zero row, w = 0", &qp_of(&H, &F, &[zero, r, zero], &[0.0, 1.0, 0.0]));
    let q = qp_of(&H, &F, &[r, zero], &[1.0, -1.0]);
    for cap in [1, 50] {
        let (o, z) = run(&q, cap);
        assert_ne!(o.status, qp::QpStatus::Optimal, "0 ≤ −1 cannot be met");
        assert!(o.iterations <= cap);
        assert!(z.iter().all(|v| v.is_finite()));
    }
    let (_, status, _, _) = solve_clarabel(&q);
    assert!(!matches!(status, clarabel::solver::SolverStatus::Solved), "Clarabel agrees: {status:?}");
}

#[test]
fn bounds_exactly_active_and_degenerate_vertices_are_solved() {
    // the unconstrained optimum z_u = −H⁻¹f lies exactly on the rows
    let hm = DMatrix::from_row_slice(3, 3, &H);
    let zu = -hm.clone().lu().solve(&DVector::from_column_slice(&F)).unwrap();
    let e0: &[f64] = &[1.0, 0.0, 0.0];
    let e1: &[f64] = &[0.0, 1.0, 0.0];
    let e2: &[f64] = &[0.0, 0.0, 1.0];
    let s: &[f64] = &[1.0, 1.0, 1.0];
    assert_solved("bound active at z_u", &qp_of(&H, &F, &[e0], &[zu[0]]));
    assert_solved("three bounds active at z_u", &qp_of(&H, &F, &[e0, e1, e2], &[zu[0], zu[1], zu[2]]));
    // a vertex with more active rows than variables (degenerate), away from z_u
    let sum = 0.3;
    assert_solved("degenerate vertex", &qp_of(&H, &F, &[e0, e1, e2, s], &[0.1, 0.1, 0.1, sum]));
    // and the same with the redundant row first
    assert_solved("degenerate vertex, reordered", &qp_of(&H, &F, &[s, e2, e1, e0], &[sum, 0.1, 0.1, 0.1]));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random strictly convex QPs with feasible random rows plus duplicated,
    /// parallel and zero rows (w ≥ 0): solved to Clarabel's optimum, the cap respected.
    #[test]
    fn random_degenerate_qps_are_solved_like_clarabel(
        a in proptest::collection::vec(-1.0f64..1.0, 9),
        f in proptest::collection::vec(-5.0f64..5.0, 3),
        rows in proptest::collection::vec((proptest::collection::vec(-1.0f64..1.0, 3), 0.0f64..1.0), 1..6),
        z0 in proptest::collection::vec(-1.0f64..1.0, 3),
        dup in 0usize..6,
        scale in 0.1f64..10.0,
    ) {
        let am = DMatrix::from_row_slice(3, 3, &a);
        let h = &am * am.transpose() + DMatrix::identity(3, 3) * 0.5;
        let z0 = DVector::from_vec(z0);
        let mut g: Vec<Vec<f64>> = vec![];
        let mut w = vec![];
        for (r, slack) in &rows {
            let rv = DVector::from_column_slice(r);
            g.push(r.clone());
            w.push(rv.dot(&z0) + slack);
        }
        // a duplicate, a scaled parallel copy and a zero row
        let k = dup % rows.len();
        g.push(g[k].clone());
        w.push(w[k]);
        g.push(g[k].iter().map(|x| x * scale).collect());
        w.push(w[k] * scale);
        g.push(vec![0.0; 3]);
        w.push(0.0);
        let refs: Vec<&[f64]> = g.iter().map(|r| r.as_slice()).collect();
        let q = qp_of(h.as_slice(), &f, &refs, &w);
        let (o, z) = run(&q, 50);
        prop_assert_eq!(o.status, qp::QpStatus::Optimal);
        prop_assert!(o.iterations <= 50);
        let (xc, _, _, _) = solve_clarabel(&q);
        let (j, jc) = (q.objective(&z), q.objective(&xc));
        prop_assert!(q.max_violation(&z) <= 1e-8, "violation {}", q.max_violation(&z));
        prop_assert!(j <= jc + 1e-7 * jc.abs().max(1.0), "objective {} vs Clarabel {}", j, jc);
        let (o1, _) = run(&q, 1);
        prop_assert!(o1.iterations <= 1);
    }
}
