//! Linear models against independent computations, and the paper's
//! Fig. 5–6 comparison of the two models' estimators and predictors.

use mpcgen::config::{Config, ModelKind};
use mpcgen::engine::modelled::{CLR, UACT};
use mpcgen::lpv::{self, DiscreteModel};
use mpcgen::predict;
use mpcgen::tables::ControllerTables;
use mpcgen::validation;
use nalgebra::{DMatrix, DVector};

fn tables(kind: ModelKind) -> ControllerTables {
    ControllerTables::build(&Config::default(), kind).unwrap()
}

#[test]
fn rlpv_discrete_model_reproduces_the_continuous_jacobian_model_under_a_ramp() {
    // Differentiating eq. 2 is exact for a linear system: feeding the R-LPV
    // model a constant rate must give the outputs of the continuous Jacobian
    // model driven by the corresponding ramp (integrated here by fine RK4).
    let t = tables(ModelKind::Rlpv);
    let point = &t.points[4];
    let lp = &point.linear;
    let d = &point.discrete;
    let (du, dv) = (2.0, 5.0); // mil/s, %/s
    let mut xi = DVector::zeros(d.nz());
    xi.rows_mut(t.n, t.ny).copy_from(&lp.y0);
    let mut dx = DVector::zeros(t.n); // deviation of the continuous model
    let h = t.sample_time_s / 200.0;
    let mut time = 0.0;
    for _ in 0..50 {
        for _ in 0..200 {
            let f = |x: &DVector<f64>, s: f64| &lp.a * x + &lp.b1 * (du * s) + &lp.b2 * (dv * s);
            let k1 = f(&dx, time);
            let k2 = f(&(&dx + &k1 * (0.5 * h)), time + 0.5 * h);
            let k3 = f(&(&dx + &k2 * (0.5 * h)), time + 0.5 * h);
            let k4 = f(&(&dx + &k3 * h), time + h);
            dx += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            time += h;
        }
        xi = d.advance(&xi, du, dv);
        let y_cont = &lp.y0 + &lp.c * &dx + &lp.d1 * (du * time) + &lp.d2 * (dv * time);
        let y_rlpv = d.output(&xi, 0.0, 0.0);
        for i in 0..t.ny {
            let scale = (y_cont[i] - lp.y0[i]).abs().max(1e-6);
            assert!(
                (y_rlpv[i] - y_cont[i]).abs() <= 1e-7 * scale.max(1.0),
                "output {i} at {time}: {} vs {}",
                y_rlpv[i],
                y_cont[i]
            );
        }
    }
}

#[test]
fn frozen_tables_equal_forward_simulation_of_the_discrete_model() {
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let t = tables(kind);
        for point in [&t.points[0], &t.points[5]] {
            let d = &point.discrete;
            let f = &point.frozen;
            // an arbitrary state, last input, disturbance and move sequence
            let z0 = DVector::from_fn(t.nz + 1, |i, _| ((i * 37 % 11) as f64 - 5.0) * 0.3);
            let s = 0.7;
            let moves = DVector::from_fn(t.m, |i, _| 0.4 - 0.3 * i as f64);
            let y = &f.psi * &z0 + &f.theta * &moves + &f.phi * DVector::from_element(1, s) + &f.k;
            // simulate: input = last input + accumulated moves, held after m
            let (mut z, mut u) = (z0.rows(0, t.nz).into_owned(), z0[t.nz]);
            for i in 0..t.p {
                if i < t.m {
                    u += moves[i];
                }
                z = d.advance(&z, u, s);
                let out = d.output(&z, u, s);
                let rows = t.predicted_outputs.len();
                for (r, &o) in t.predicted_outputs.iter().enumerate() {
                    let got = y[rows * i + r];
                    assert!(
                        (got - out[o]).abs() <= 1e-10 * out[o].abs().max(1.0),
                        "{kind:?} step {i} output {o}: {got} vs {}",
                        out[o]
                    );
                }
            }
        }
    }
}

#[test]
fn jacobian_model_at_equilibrium_predicts_the_equilibrium() {
    let t = tables(ModelKind::Jacobian);
    let p = &t.points[3];
    let mut z = DVector::zeros(t.nz + 1);
    z.rows_mut(0, t.n).copy_from(&p.linear.x0);
    z[t.nz] = p.linear.u0;
    let y = &p.frozen.psi * &z + &p.frozen.phi * DVector::from_element(1, p.pla_pct) + &p.frozen.k;
    let rows = t.predicted_outputs.len();
    for i in 0..t.p {
        for (r, &o) in t.predicted_outputs.iter().enumerate() {
            assert!((y[rows * i + r] - p.linear.y0[o]).abs() < 1e-9);
        }
    }
}

#[test]
fn scheduled_stages_at_a_steady_grid_point_reduce_to_the_frozen_tables() {
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let t = tables(kind);
        let point = &t.points[6];
        let mut z = DVector::zeros(t.nz + 1);
        let s = match kind {
            ModelKind::Rlpv => {
                z.rows_mut(t.n, t.ny).copy_from(&point.linear.y0);
                0.0
            }
            ModelKind::Jacobian => {
                z.rows_mut(0, t.n).copy_from(&point.linear.x0);
                z[t.nz] = point.linear.u0;
                point.pla_pct
            }
        };
        let stages = lpv::scheduled_stages(&|r| t.model_at(r), point.rho_rpm, &z, s, t.p, &t.predicted_outputs);
        let c = predict::condense(&stages, t.m).unwrap();
        let scale = point.frozen.theta.amax();
        assert!((&c.theta - &point.frozen.theta).amax() <= 1e-9 * scale, "{kind:?}");
        assert!((&c.psi - &point.frozen.psi).amax() <= 1e-9 * point.frozen.psi.amax().max(1.0));
    }
}

#[test]
fn scheduled_stages_follow_the_predicted_fan_speed() {
    // an R-LPV state accelerating the fan: later stages must use models
    // interpolated further up the grid than the first one
    let t = tables(ModelKind::Rlpv);
    let p = &t.points[2];
    let mut z = DVector::zeros(t.nz + 1);
    z.rows_mut(t.n, t.ny).copy_from(&p.linear.y0);
    z[0] = 800.0; // rpm/s fan acceleration
    let stages = lpv::scheduled_stages(&|r| t.model_at(r), p.rho_rpm, &z, 0.0, t.p, &[CLR, UACT]);
    let models = t.discrete_models();
    let at = |rho: f64| DiscreteModel::interpolate(&t.grid(), &models, rho).stage(&[CLR, UACT]).a;
    let first: &DMatrix<f64> = &stages[0].a;
    assert!((first - at(p.rho_rpm)).amax() < 1e-12);
    let last = &stages[t.p - 1].a;
    assert!((last - at(p.rho_rpm)).amax() > 1e-9, "the schedule moved");
    // the last stage is the model at some higher fan speed: find it by scanning
    let (best_rho, best) = (0..=400)
        .map(|k| p.rho_rpm + k as f64)
        .map(|rho| (rho, (last - at(rho)).amax()))
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    assert!(best_rho > p.rho_rpm + 20.0 && best < 1e-3 * last.amax(), "last stage at {best_rho} rpm (distance {best})");
}

#[test]
fn rlpv_estimator_and_predictor_beat_the_jacobian_ones_on_a_snap_acceleration() {
    // paper Fig. 5–6: same design parameters for both, estimators in the
    // loop, measured disturbance held over the horizon
    let c = Config::default();
    let mut s = mpcgen::scenarios::built_in("snap-accel").unwrap();
    s.duration_s = 8.0;
    let timing = mpcgen::closed_loop::timing(&c);
    let truth = validation::truth_run(&c.truth_engine(), &s, timing, 50.0).unwrap();
    let run = |kind| validation::validate(&tables(kind), &truth, 50.0, (1.0, 6.0), 0);
    let (r, j) = (run(ModelKind::Rlpv), run(ModelKind::Jacobian));
    let ratio = |a: f64, b: f64| a / b;
    let res_xn2 = ratio(r.residual_rms.xn2_rpm, j.residual_rms.xn2_rpm);
    let res_clr = ratio(r.residual_rms.clr_mil, j.residual_rms.clr_mil);
    let rate = ratio(r.estimation_rms.xn2_rate_rpm_s, j.estimation_rms.xn2_rate_rpm_s);
    let pred_clr = ratio(r.prediction_rms.clr_mil, j.prediction_rms.clr_mil);
    eprintln!(
        "R-LPV/Jacobian: residual XN2 {res_xn2:.2}, residual CLR {res_clr:.2}, dXN2/dt estimate {rate:.2}, CLR p-step prediction {pred_clr:.2}"
    );
    assert!(res_xn2 < 0.75, "fan-speed estimator residual ratio {res_xn2}");
    assert!(res_clr < 0.5, "clearance estimator residual ratio {res_clr}");
    assert!(rate < 0.75, "fan acceleration estimate ratio {rate}");
    assert!(pred_clr < 0.75, "clearance prediction ratio {pred_clr}");
}
