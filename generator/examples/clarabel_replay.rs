//! Solves every QP of a dump (`mpcgen simulate --dump-qp`) with Clarabel as
//! the reference controller does (`reference::solve_clarabel`: Clarabel at
//! 1e-10, then the active-set polish) and prints, per QP,
//! "status iterations x_0 … x_{nv−1}". For bench/qp_compare.sh, which counts
//! the instructions of `replay_solve` under callgrind.
//!
//!     cargo run --release -p mpcgen --example clarabel_replay -- <dump.jsonl>

use mpcgen::reference::mpc_qp::QpData;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::io::Write;
use std::process::ExitCode;

fn numbers(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(Value::as_f64).collect()
}

fn matrix(v: &Value, ncols: usize) -> Option<DMatrix<f64>> {
    let rows: Vec<Vec<f64>> = v.as_array()?.iter().map(numbers).collect::<Option<_>>()?;
    rows.iter().all(|r| r.len() == ncols).then(|| DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
}

fn qp_of(qp: &Value) -> Option<QpData> {
    let gradient = DVector::from_vec(numbers(&qp["gradient"])?);
    let nv = gradient.len();
    Some(QpData {
        hessian: matrix(&qp["hessian"], nv)?,
        gradient,
        g: matrix(&qp["g"], nv)?,
        w: DVector::from_vec(numbers(&qp["w"])?),
    })
}

/// One solve, kept out of line so that callgrind can attribute it.
#[inline(never)]
fn replay_solve(qp: &QpData) -> (DVector<f64>, clarabel::solver::SolverStatus, u32) {
    let (x, status, iterations, _) = mpcgen::reference::controller::solve_clarabel(std::hint::black_box(qp));
    (x, status, iterations)
}

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: clarabel_replay <dump.jsonl>");
        return ExitCode::from(2);
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {path}: {e}");
            return ExitCode::from(2);
        }
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (n, line) in text.lines().enumerate().skip(1) {
        let step: Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: {path}:{}: {e}", n + 1);
                return ExitCode::from(2);
            }
        };
        if step["qp"].is_null() {
            continue;
        }
        let Some(qp) = qp_of(&step["qp"]) else {
            eprintln!("error: {path}:{}: the qp object lacks hessian, gradient, g or w of matching sizes", n + 1);
            return ExitCode::from(2);
        };
        let (x, status, iterations) = replay_solve(&qp);
        let xs: Vec<String> = x.iter().map(|v| format!("{v:e}")).collect();
        if writeln!(out, "{status:?} {iterations} {}", xs.join(" ")).is_err() {
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}
