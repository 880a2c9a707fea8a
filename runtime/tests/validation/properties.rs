//! Property tests (proptest): random operating points in and beyond the
//! grid, random measurement histories (so random estimator states and
//! warm-start active sets), random set points. For every shipped config:
//! - QP level: the generated controller's QP equals the reference's QP and
//!   its solution is feasible and no worse than Clarabel's on it;
//! - step level: the same commands (to Clarabel's accuracy) and statuses;
//! - Rust vs C: bitwise the same command, status and iteration count.
//!
//! Cases: 10 000 in total by default; MPCGEN_PROPTEST_CASES=N per config and
//! MPCGEN_PROPTEST_SEED=S (default fixed, for reproducible CI) override.

use crate::common;
use mpcgen::design::tables::ControllerTables;
use mpcgen::reference::controller::ReferenceController;
use mpcgen::reference::mpc_qp::QpData;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, RngSeed, TestRunner};
use runtime::{CController, OnlineController};

/// One random case: operating point, measurement offsets per step, set point.
#[derive(Clone, Debug)]
struct Case {
    pla_pct: f64,
    /// fan speed offset [rpm] to push the schedule beyond the grid too
    xn2_offset_rpm: f64,
    /// per step: (clearance offset mil, XN2 offset rpm, T5 offset K, PLA step %)
    steps: Vec<(f64, f64, f64, f64)>,
    setpoint_mil: Option<f64>,
}

fn case_strategy() -> impl Strategy<Value = Case> {
    (
        -5.0f64..105.0,
        prop_oneof![Just(0.0), -600.0f64..600.0],
        proptest::collection::vec((-3.0f64..3.0, -50.0f64..50.0, -10.0f64..10.0, -4.0f64..4.0), 1..6),
        proptest::option::of(15.0f64..25.0),
    )
        .prop_map(|(pla_pct, xn2_offset_rpm, steps, setpoint_mil)| Case {
            pla_pct,
            xn2_offset_rpm,
            steps,
            setpoint_mil,
        })
}

struct Worst {
    qp_data: f64,
    objective: f64,
    violation: f64,
    command: f64,
    cases: u32,
    /// steps where Clarabel did not reach full accuracy (or failed)
    reference_failures: u32,
    /// steps whose generated solution a KKT certificate proved optimal where
    /// Clarabel's point could not be trusted
    certified_instead: u32,
}

fn cases_per_config() -> u32 {
    std::env::var("MPCGEN_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000)
}

macro_rules! property_for {
    ($m:ident, $name:expr) => {{
        use runtime::generated::$m as g;
        let name: &str = $name;
        let cfg = common::config(name);
        let tables = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let engine = mpcgen::plant::truth_engine(&cfg);
        let reference = std::cell::RefCell::new(ReferenceController::new(tables, true));
        let prefix = cfg.codegen.prefix.clone();
        let worst =
            std::cell::RefCell::new(Worst { qp_data: 0.0, objective: 0.0, violation: 0.0, command: 0.0, cases: 0, reference_failures: 0, certified_instead: 0 });
        // a fixed seed keeps CI reproducible; MPCGEN_PROPTEST_SEED explores others
        let seed = std::env::var("MPCGEN_PROPTEST_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(0x6d70_6367_656e);
        let mut runner = TestRunner::new(PtConfig {
            cases: cases_per_config(),
            failure_persistence: None,
            rng_seed: RngSeed::Fixed(seed),
            ..PtConfig::default()
        });
        let result = runner.run(&case_strategy(), |case| {
            // the equilibrium at the case's PLA is the base of every measurement
            let pla0 = case.pla_pct.clamp(0.0, 100.0);
            let core =
                mpcgen::plant::trim::trim_core(pla0, &engine.degradation, &engine.fuel_control).map_err(|e| TestCaseError::reject(e.to_string()))?;
            let x = engine.assemble_equilibrium(&core.state, 40.0);
            let base = engine
                .outputs(&x, &mpcgen::engine::EngineInputs { pla_pct: pla0, uact_mil: 40.0, flight_load_mil: 0.0 })
                .measured();
            let mut reference = reference.borrow_mut();
            let mut worst = worst.borrow_mut();
            reference.reset();
            let mut rust = Box::new(g::Controller::new());
            let mut c = CController::new(&prefix).expect("generated C");
            let mut applied = 40.0;
            let mut pla = case.pla_pct;
            for &(dclr, dxn2, dt5, dpla) in &case.steps {
                pla += dpla;
                let y = [base[0] + case.xn2_offset_rpm + dxn2, base[1], base[2] + dt5, base[3] + dclr, base[4], applied];
                let yr: [g::Real; 6] = y.map(|v| v as g::Real);
                let gr = rust.step(&yr, pla as g::Real, case.setpoint_mil.map(|s| s as g::Real));
                let gc = c.step(&y, pla, case.setpoint_mil);
                prop_assert_eq!((gr.command_mil as f64).to_bits(), gc.command_mil.to_bits(), "Rust vs C command");
                prop_assert_eq!(gr.qp_iterations, gc.iterations, "Rust vs C iterations");
                prop_assert!(matches!(gr.status, g::Status::Optimal), "status {:?}", gr.status);
                if let Some(sp) = case.setpoint_mil {
                    reference.set_setpoint(sp.clamp(cfg.constraints.clearance_limit_mil, 100.0));
                } else {
                    reference.set_setpoint(cfg.constraints.clearance_setpoint_mil);
                }
                let _ = reference.step_applying(&y, pla, Some(gr.command_mil as f64));
                let d = reference.last.as_ref().unwrap();
                let v = rust.last_qp();
                let qp = QpData {
                    hessian: DMatrix::from_row_slice(g::NV, g::NV, v.hessian),
                    gradient: DVector::from_column_slice(v.gradient),
                    g: DMatrix::from_column_slice(g::NC, g::NV, v.rows),
                    w: DVector::from_column_slice(v.bounds),
                };
                let rel = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).amax() / b.amax().max(1.0);
                let relv = |a: &DVector<f64>, b: &DVector<f64>| (a - b).amax() / b.amax().max(1.0);
                let data = rel(&qp.hessian, &d.qp.hessian)
                    .max(rel(&qp.g, &d.qp.g))
                    .max(relv(&qp.gradient, &d.qp.gradient))
                    .max(relv(&qp.w, &d.qp.w));
                let x = DVector::from_column_slice(v.solution);
                let (xc, clarabel_status, _, _) = mpcgen::reference::controller::solve_clarabel(&qp);
                let (jg, jc) = (qp.objective(&x), qp.objective(&xc));
                // far-out states (a 2 mil clearance jump read by a near-deadbeat
                // clearance-rate state as 100 mil/s) give QPs where Clarabel stalls
                // and its point is neither feasible nor optimal: then the generated
                // point must carry a KKT certificate of its own
                let clarabel_trusted = matches!(clarabel_status, clarabel::solver::SolverStatus::Solved)
                    && qp.max_violation(&xc) <= 1e-7 * (1.0 + qp.w.amax());
                let certificate = qp.optimality_certificate(&x, 1e-9);
                let excess = if clarabel_trusted { (jg - jc) / jc.abs().max(1.0) } else { 0.0 };
                worst.certified_instead += u32::from(!clarabel_trusted);
                let viol = qp.max_violation(&x);
                // Clarabel failed, or stopped at reduced accuracy (far-out states give
                // objectives of ~1e6 where it can stall): its point is not the optimum
                let reference_failed = d.status != mpcgen::reference::controller::StepStatus::Optimal;
                worst.reference_failures += u32::from(reference_failed);
                // when Clarabel fails the reference falls back to holding its rate:
                // only the objective comparison above is meaningful then
                let dcmd = if reference_failed { 0.0 } else { (gr.command_mil as f64 - d.own_command_mil).abs() };
                worst.qp_data = worst.qp_data.max(data);
                worst.objective = worst.objective.max(excess);
                worst.violation = worst.violation.max(viol);
                worst.command = worst.command.max(dcmd);
                prop_assert!(data <= 1e-9, "QP data differ by {}", data);
                prop_assert!(excess <= 1e-8, "generated objective exceeds Clarabel's by {}", excess);
                prop_assert!(certificate.is_some(), "no KKT certificate for the generated point (Clarabel trusted: {}, J gen {:e}, J clarabel {:e})", clarabel_trusted, jg, jc);
                prop_assert!(viol <= 1e-7 * (1.0 + qp.w.amax()), "row violation {}", viol);
                prop_assert!(dcmd <= 1e-2, "command differs by {} (reference {:?}, J gen {:e}, J clarabel {:e}, J ref own {:e})", dcmd, d.status, jg, jc, d.qp.objective(&d.solution));
                applied = gr.command_mil as f64;
            }
            worst.cases += 1;
            Ok(())
        });
        let worst = worst.into_inner();
        eprintln!(
            "{name}: {} cases, worst QP data {:.1e}, objective excess {:.1e}, violation {:.1e} mil, command {:.1e} mil; Clarabel not fully accurate on {} steps, untrusted (generated point KKT-certified instead) on {}",
            worst.cases, worst.qp_data, worst.objective, worst.violation, worst.command, worst.reference_failures, worst.certified_instead
        );
        if let Err(e) = result {
            panic!("{name}: {e}");
        }
        worst.cases
    }};
}

#[test]
fn generated_equals_reference_on_random_states_schedules_setpoints_and_warm_starts() {
    let mut total = 0;
    total += property_for!(tcc_transient_hydraulic, "transient-hydraulic");
    total += property_for!(tcc_flight_hydraulic, "flight-hydraulic");
    total += property_for!(tcc_flight_hydraulic_degraded, "flight-hydraulic-degraded");
    total += property_for!(tcc_flight_thermal_fast, "flight-thermal-fast");
    total += property_for!(tcc_flight_thermal_slow, "flight-thermal-slow");
    eprintln!("property cases run: {total}");
    assert!(total >= 5 * cases_per_config().min(2000) * 9 / 10, "too many rejected cases: {total}");
}
