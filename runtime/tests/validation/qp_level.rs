//! QP level: the generated controller builds the same QP as the reference
//! (independent code paths) and solves it exactly: its solution is feasible
//! and no worse than Clarabel's on the same data.

use crate::common;
use common::{Impl, run};
use mpcgen::reference::mpc_qp::QpData;
use nalgebra::{DMatrix, DVector};
use runtime::generated::tcc_flight_hydraulic as gen_flight;
use runtime::generated::tcc_transient_hydraulic as gen_transient;

macro_rules! check_module {
    ($m:ident, $name:expr) => {{
        let name = $name;
        let cfg = common::config(name);
        let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let mut s = mpcgen::sim::scenarios::built_in(if cfg.horizon.p == 20 { "snap-accel" } else { "aircraft-stall" }).unwrap();
        s.duration_s = 8.0;
        let rec = run(name, "", Impl::Reference, &s);
        let mut reference = mpcgen::reference::controller::ReferenceController::new(tables, true);
        let mut g = Box::new($m::Controller::new());
        let mut applied = rec.samples[0].command_mil;
        let (mut worst_data, mut worst_obj, mut worst_viol) = (0.0f64, 0.0f64, 0.0f64);
        for smp in &rec.samples {
            let mut y = [0.0; 6];
            y.copy_from_slice(&smp.measured);
            y[5] = applied;
            // the generated controller decides; the reference applies the same
            // command so that both estimators see the same inputs
            let out = g.step(&y, smp.pla_pct, None);
            applied = reference.step_applying(&y, smp.pla_pct, Some(out.command_mil as f64));
            let d = reference.last.as_ref().unwrap();
            let v = g.last_qp();
            let (h, f, rows, w, x) = (v.hessian, v.gradient, v.rows, v.bounds, v.solution);
            let qp = QpData {
                hessian: DMatrix::from_row_slice($m::NV, $m::NV, h),
                gradient: DVector::from_column_slice(f),
                g: DMatrix::from_column_slice($m::NC, $m::NV, rows),
                w: DVector::from_column_slice(w),
            };
            // same QP data as the reference (relative to each block's size)
            for (a, b) in [(&qp.hessian, &d.qp.hessian), (&qp.g, &d.qp.g)] {
                worst_data = worst_data.max((a - b).amax() / b.amax().max(1.0));
            }
            for (a, b) in [(&qp.gradient, &d.qp.gradient), (&qp.w, &d.qp.w)] {
                worst_data = worst_data.max((a - b).amax() / b.amax().max(1.0));
            }
            // exact: feasible and no worse than Clarabel on the same data
            let x = DVector::from_column_slice(x);
            let (xc, _, _, _) = mpcgen::reference::controller::solve_clarabel(&qp);
            let (jg, jc) = (qp.objective(&x), qp.objective(&xc));
            worst_obj = worst_obj.max((jg - jc) / jc.abs().max(1.0));
            worst_viol = worst_viol.max(qp.max_violation(&x));
        }
        eprintln!("{name}: QP data rel. diff {worst_data:.1e}, objective excess over Clarabel {worst_obj:.1e}, max violation {worst_viol:.1e} mil");
        assert!(worst_data <= 1e-9, "{name}: QP data differ by {worst_data}");
        assert!(worst_obj <= 1e-9, "{name}: the generated solution is worse than Clarabel's by {worst_obj}");
        assert!(worst_viol <= 1e-7, "{name}: the generated solution violates a row by {worst_viol}");
    }};
}

#[test]
fn generated_qp_equals_the_reference_qp_and_is_solved_exactly() {
    check_module!(gen_transient, "transient-hydraulic");
    check_module!(gen_flight, "flight-hydraulic");
}
