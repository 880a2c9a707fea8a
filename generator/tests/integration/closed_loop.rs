//! Closed-loop evidence (paper Fig. 7–10, Table 3) with the reference MPC,
//! and the reference controller's QP against independent checks.

use mpcgen::analysis::study;
use mpcgen::config::{Config, ModelKind, PredictionMode};
use mpcgen::design::tables::ControllerTables;
use mpcgen::reference::controller::{self, ReferenceController};
use mpcgen::sim::closed_loop::{self, ControllerKind};
use mpcgen::sim::scenarios;
use mpcgen::sim::{self, Faults};
use nalgebra::DVector;
use std::path::Path;

fn config(name: &str) -> Config {
    Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(format!("{name}.toml"))).unwrap()
}

fn min_rel(cfg: &Config, kind: ControllerKind, scenario: &str, faults: Faults) -> f64 {
    let mut s = scenarios::built_in(scenario).unwrap();
    if scenario == "snap-accel" {
        s.duration_s = 15.0;
    }
    let t = closed_loop::run(cfg, kind, &s, faults).unwrap();
    t.summary(cfg.constraints.clearance_limit_mil, cfg.timing.sample_time_s).min_clearance_mil
        - cfg.constraints.clearance_limit_mil
}

#[test]
fn snap_accel_jacobian_mpc_goes_below_the_limit_and_rlpv_mpc_does_not() {
    // paper Fig. 7: hydraulic actuator, p = 20, m = 2
    let cfg = config("transient-hydraulic");
    let run =
        |model, constrained| min_rel(&cfg, ControllerKind::Mpc { model, constrained }, "snap-accel", Faults::NONE);
    let (jc, rc) = (run(ModelKind::Jacobian, true), run(ModelKind::Rlpv, true));
    let (ju, ru) = (run(ModelKind::Jacobian, false), run(ModelKind::Rlpv, false));
    eprintln!(
        "snap-accel min clearance rel. limit: Jacobian {jc:+.3} (unconstrained {ju:+.3}), R-LPV {rc:+.3} (unconstrained {ru:+.3})"
    );
    assert!(rc > -0.05, "R-LPV MPC holds the limit: {rc}");
    assert!(jc < -0.1, "Jacobian MPC goes below it: {jc}");
    assert!(
        ju < -0.5 && ru > 0.5 * ju,
        "without the constraint the gap is the paper's ~1 mil: Jacobian {ju}, R-LPV {ru}"
    );
}

#[test]
fn table_3_shape_constrained_holds_the_limit_and_the_slow_actuator_loses_authority() {
    let cases: Vec<(String, Config)> =
        ["flight-thermal-fast", "flight-hydraulic", "flight-hydraulic-degraded", "flight-thermal-slow"]
            .iter()
            .map(|n| (n.to_string(), config(n)))
            .collect();
    let st = study::run(&cases, 2, &|_, _| {}).unwrap();
    for (case, cfg) in &cases {
        for event in study::EVENTS {
            let u = st.find(case, cfg.model.kind, false, event, None).unwrap().min_clearance_rel_mil;
            let c = st.find(case, cfg.model.kind, true, event, None).unwrap().min_clearance_rel_mil;
            eprintln!("{case:28} {event:15} unconstrained {u:+.3} constrained {c:+.3}");
            assert!(c > u + 0.1, "{case} {event}: the constraint must buy clearance ({c} vs {u})");
            if case == "flight-thermal-slow" {
                // paper Fig. 9: loss of authority, both violate, the constrained one
                // less, and clearly outside the band the full-authority actuators hold
                assert!(c < -0.2 && u < c, "{case} {event}: {c} {u}");
            } else {
                // the bound: within 0.1 mil of the limit, every event
                assert!(c > -0.1, "{case} {event}: constrained {c} mil");
                if event != "takeoff" {
                    // clearly: outside that band, and by several times what the constrained one gives up
                    assert!(
                        u < -0.15 && u < 3.0 * c,
                        "{case} {event}: the unconstrained one violates clearly ({u}, {c})"
                    );
                }
            }
        }
    }
    // Loads that ramp linearly in 0.5 s close the gap at full rate from the
    // first sample: the fast thermal actuator, whose model is exact, then
    // violates only by what the load closes within the one sample before its
    // onset can be seen, which no causal controller beats without a margin.
    let ts = cases[0].1.timing.sample_time_s;
    for event in study::RAMP_EVENTS {
        let name = format!("{event}-ramp");
        let c = st.find_sensitivity("flight-thermal-fast", &name, false).unwrap().min_clearance_rel_mil;
        let s = scenarios::built_in(&name).unwrap();
        let n = (s.duration_s / ts).round() as usize;
        let unseen = (0..n)
            .map(|k| s.flight_load_mil.at((k + 1) as f64 * ts) - s.flight_load_mil.at(k as f64 * ts))
            .fold(0.0, f64::max);
        eprintln!("fast thermal {name}: constrained {c:+.3} mil, load closure in one sample {unseen:.3} mil");
        assert!(c > -unseen - 0.01, "fast thermal {name}: {c} vs one sample of load {unseen}");
        // and the smooth load of the same size is held far better
        let smooth = st.find("flight-thermal-fast", ModelKind::Rlpv, true, event, None).unwrap().min_clearance_rel_mil;
        assert!(smooth > c + 0.05, "{event}: smooth {smooth} vs ramp {c}");
    }
    // the clearance-rate state earns its place: the paper's step model,
    // same loads, same slack, violates by more in every event
    for (case, _) in cases.iter().filter(|(n, _)| n != "flight-thermal-slow") {
        for event in study::EVENTS {
            let ramp_model = st.find_sensitivity(case, event, false).unwrap().min_clearance_rel_mil;
            let step_model = st.find_sensitivity(case, event, true).unwrap().min_clearance_rel_mil;
            assert!(ramp_model > step_model + 0.02, "{case} {event}: ramp model {ramp_model}, step model {step_model}");
        }
    }
}

#[test]
fn a_corrupted_pla_does_not_degrade_the_constrained_controller() {
    // paper Fig. 10: sensitivity ±5 % and white noise on the measured PLA
    let cfg = config("flight-hydraulic");
    let kind = ControllerKind::Mpc { model: ModelKind::Rlpv, constrained: true };
    let nominal = min_rel(&cfg, kind, "thrust-reverse", Faults::NONE);
    for (gain, noise) in [(1.05, 0.0), (0.95, 0.0), (1.0, (0.06f64 * 1e4).sqrt())] {
        let f = Faults { pla_gain: gain, pla_noise_std_pct: noise, sensor_noise_std: None, seed: 3, ..Faults::NONE };
        let got = min_rel(&cfg, kind, "thrust-reverse", f);
        eprintln!("thrust reverse, PLA gain {gain} noise σ {noise:.1} %: {got:+.3} mil (clean PLA {nominal:+.3})");
        assert!(got > nominal - 0.1, "gain {gain} noise {noise}: {got} vs nominal {nominal}");
        // the bound: the constraint still held within 0.1 mil
        assert!(got > -0.1, "gain {gain} noise {noise}: {got} mil below the limit");
    }
}

#[test]
fn the_same_seed_gives_the_same_run_and_threads_do_not_change_the_study() {
    let cfg = config("flight-thermal-fast");
    let kind = ControllerKind::Mpc { model: ModelKind::Rlpv, constrained: true };
    let f = Faults {
        pla_gain: 1.0,
        pla_noise_std_pct: 2.0,
        sensor_noise_std: Some([1.0, 1e-3, 0.5, 0.05, 0.05, 0.0]),
        seed: 11,
        ..Faults::NONE
    };
    let s = scenarios::built_in("aircraft-stall").unwrap();
    let a = closed_loop::run(&cfg, kind, &s, f).unwrap();
    let b = closed_loop::run(&cfg, kind, &s, f).unwrap();
    assert!(a.samples.iter().zip(&b.samples).all(|(x, y)| x.recorded == y.recorded && x.control == y.control));
    let c = closed_loop::run(&cfg, kind, &s, Faults { seed: 12, ..f }).unwrap();
    assert!(a.samples.iter().zip(&c.samples).any(|(x, y)| x.recorded != y.recorded), "another seed, another run");
    let cases = vec![("transient".to_string(), config("transient-hydraulic"))];
    let one = study::run(&cases, 1, &|_, _| {}).unwrap();
    let two = study::run(&cases, 2, &|_, _| {}).unwrap();
    for (x, y) in one.outcomes.iter().zip(&two.outcomes) {
        assert_eq!(x.min_clearance_rel_mil.to_bits(), y.min_clearance_rel_mil.to_bits());
    }
}

#[test]
fn reference_qp_solutions_are_feasible_and_locally_optimal_in_both_modes() {
    // run a stretch of a takeoff, then check the last step's QP independently
    for prediction in [PredictionMode::Frozen, PredictionMode::Scheduled] {
        for model in [ModelKind::Rlpv, ModelKind::Jacobian] {
            let mut cfg = config("transient-hydraulic");
            cfg.model.prediction = prediction;
            let tables = ControllerTables::build(&cfg, model).unwrap();
            let mut c = ReferenceController::new(tables.clone(), true);
            let mut s = scenarios::built_in("takeoff").unwrap();
            s.duration_s = 9.0;
            let plant = mpcgen::plant::Plant::load(&cfg).unwrap();
            let _ = closed_loop::run_on(&cfg, &plant, &s, sim::Faults::NONE, &mut c).unwrap();
            let d = c.last.as_ref().unwrap();
            let qp = &d.qp;
            let x = &d.solution;
            // primal feasibility, and optimality checked directly: no feasible
            // coordinate step decreases the objective
            assert!(qp.max_violation(x) < 1e-7, "{model:?} {prediction:?}");
            let f0 = qp.objective(x);
            for k in 0..x.len() {
                for step in [1e-4, -1e-4] {
                    let mut y = x.clone();
                    y[k] += step;
                    if qp.max_violation(&y) <= 1e-9 {
                        assert!(
                            qp.objective(&y) >= f0 - 1e-8 * f0.abs().max(1.0),
                            "{model:?} {prediction:?}: descent along {k}"
                        );
                    }
                }
            }
            assert!(x[tables.m] >= -1e-9, "slack is non-negative");
        }
    }
}

#[test]
fn clarabel_wrapper_solves_a_qp_with_a_known_solution() {
    // min ½(x1² + x2²) − x1 − x2 s.t. x1 + x2 ≤ 1  →  x = (½, ½)
    let qp = mpcgen::reference::mpc_qp::QpData {
        hessian: nalgebra::DMatrix::identity(2, 2),
        gradient: DVector::from_row_slice(&[-1.0, -1.0]),
        g: nalgebra::DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        w: DVector::from_row_slice(&[1.0]),
    };
    let (x, status, _, duals) = controller::solve_clarabel(&qp);
    assert_eq!(status, clarabel::solver::SolverStatus::Solved);
    assert!((x[0] - 0.5).abs() < 1e-8 && (x[1] - 0.5).abs() < 1e-8);
    assert!((duals[0] - 0.5).abs() < 1e-7, "multiplier {}", duals[0]);
}

#[test]
fn riding_the_limit_the_closed_loop_is_contractive() {
    // a 1e-9 mil change of the set point must stay small: with an exact slack
    // penalty the command chattered and such a change grew to 1e-2 mil of
    // clearance, which made implementations impossible to compare in closed loop
    for (name, event) in [
        ("transient-hydraulic", "snap-accel"),
        ("flight-thermal-fast", "thrust-reverse"),
        ("flight-hydraulic", "takeoff"),
    ] {
        let cfg = config(name);
        let t = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let mut nudged = t.clone();
        nudged.clearance_setpoint_mil += 1e-9;
        let mut s = scenarios::built_in(event).unwrap();
        s.duration_s = s.duration_s.min(20.0);
        let a = closed_loop::run_with_tables(&cfg, Some(&t), true, &s, Faults::NONE).unwrap();
        let b = closed_loop::run_with_tables(&cfg, Some(&nudged), true, &s, Faults::NONE).unwrap();
        let grown = a.samples.iter().zip(&b.samples).map(|(x, y)| (x.clr_mil - y.clr_mil).abs()).fold(0.0, f64::max);
        let variation: f64 = a.samples.windows(2).map(|w| (w[1].command_mil - w[0].command_mil).abs()).sum();
        eprintln!(
            "{name} {event}: 1e-9 mil set-point change grows to {grown:.1e} mil; command total variation {variation:.0} mil"
        );
        assert!(grown < 1e-5, "{name} {event}: {grown}");
    }
}
