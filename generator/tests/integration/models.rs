//! Linear models against independent computations, and the paper's
//! Fig. 5–6 comparison of the two models' estimators and predictors.

use mpcgen::analysis::model_validation;
use mpcgen::config::{Config, ModelKind};
use mpcgen::design::lpv::{self, DiscreteModel};
use mpcgen::design::predict;
use mpcgen::design::tables::ControllerTables;
use mpcgen::engine::modelled::{CLR, UACT};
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
        let stages =
            lpv::scheduled_stages(&|r| t.model_at(r), t.schedule, point.rho_rpm, &z, s, t.p, &t.predicted_outputs);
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
    let stages = lpv::scheduled_stages(&|r| t.model_at(r), t.schedule, p.rho_rpm, &z, 0.0, t.p, &[CLR, UACT]);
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

/// R-LPV / Jacobian ratios on a snap acceleration of a config's engine (paper
/// Fig. 5–6: same design parameters for both, estimators in the loop,
/// measured disturbance held over the horizon): estimator residual XN2 and
/// CLR, fan-acceleration estimate, CLR p-step prediction.
fn rlpv_over_jacobian_on_a_snap(c: &Config) -> [f64; 4] {
    rlpv_and_jacobian_on_a_snap(c).0
}

/// The ratios of [`rlpv_over_jacobian_on_a_snap`] and the R-LPV model's own
/// errors: estimator residual XN2 [rpm], CLR [mil], CLR p-step prediction [mil].
fn rlpv_and_jacobian_on_a_snap(c: &Config) -> ([f64; 4], [f64; 3]) {
    let mut s = mpcgen::sim::scenarios::built_in("snap-accel").unwrap();
    s.duration_s = 8.0;
    let timing = mpcgen::sim::closed_loop::timing(c);
    let truth = model_validation::truth_run(&mpcgen::plant::Plant::load(c).unwrap(), &s, timing, 50.0).unwrap();
    let run =
        |kind| model_validation::validate(&ControllerTables::build(c, kind).unwrap(), &truth, 50.0, (1.0, 6.0), 0);
    let (r, j) = (run(ModelKind::Rlpv), run(ModelKind::Jacobian));
    let ratios = [
        r.residual_rms.schedule / j.residual_rms.schedule,
        r.residual_rms.clr_mil / j.residual_rms.clr_mil,
        r.estimation_rms.schedule_rate_per_s / j.estimation_rms.schedule_rate_per_s,
        r.prediction_rms.clr_mil / j.prediction_rms.clr_mil,
    ];
    (ratios, [r.residual_rms.schedule, r.residual_rms.clr_mil, r.prediction_rms.clr_mil])
}

#[test]
fn rlpv_estimator_and_predictor_beat_the_jacobian_ones_on_a_snap_acceleration() {
    let [res_xn2, res_clr, rate, pred_clr] = rlpv_over_jacobian_on_a_snap(&Config::default());
    eprintln!(
        "R-LPV/Jacobian: residual XN2 {res_xn2:.2}, residual CLR {res_clr:.2}, dXN2/dt estimate {rate:.2}, CLR p-step prediction {pred_clr:.2}"
    );
    assert!(res_xn2 < 0.75, "fan-speed estimator residual ratio {res_xn2}");
    assert!(res_clr < 0.5, "clearance estimator residual ratio {res_clr}");
    assert!(rate < 0.75, "fan acceleration estimate ratio {rate}");
    assert!(pred_clr < 0.75, "clearance prediction ratio {pred_clr}");
}

/// Eigenvalues of the design model's linearisation at a PLA [rad/s], sorted by real part.
fn poles(c: &Config, pla_pct: f64) -> Vec<nalgebra::Complex<f64>> {
    let plant = mpcgen::plant::Plant::load(c).unwrap();
    let model = plant.design_model().unwrap();
    let u0 = c.model.linearization_uact_mil;
    let eq = model.equilibrium(pla_pct, u0).unwrap();
    let lp = mpcgen::design::linearize::linearize(model.as_ref(), &eq, pla_pct, u0);
    let mut e: Vec<_> = lp.a.complex_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    e
}

#[test]
fn the_design_model_follows_the_accel_time_and_still_validates_at_both_ends() {
    let with = |accel_time_s: f64| {
        let mut c = Config::default();
        c.engine.accel_time_s = accel_time_s;
        c
    };
    // the fan-speed loop (spools + compensator) is the model's fastest
    // dynamics but for the actuator's; with a thermal actuator of 100 s (its
    // pole at −0.01 rad/s) and the metals slower than 0.5 rad/s, the poles
    // faster than 0.5 rad/s are the loop's and its slowest is the dominant one
    let loop_poles = |accel_time_s: f64| {
        let mut c = with(accel_time_s);
        c.actuator.kind = mpcgen::config::ActuatorChoice::Thermal;
        c.actuator.tau_s = Some(100.0);
        poles(&c, 50.0).into_iter().filter(|z| z.re < -0.5).collect::<Vec<_>>()
    };
    let (fast, today, slow) = (loop_poles(2.0), loop_poles(5.01), loop_poles(8.0));
    eprintln!("loop poles at PLA 50 %:\n  2 s {fast:.3?}\n  5.01 s {today:.3?}\n  8 s {slow:.3?}");
    let dominant = |p: &[nalgebra::Complex<f64>]| p.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(
        dominant(&fast) < dominant(&today) - 0.2 && dominant(&today) < dominant(&slow) - 0.1,
        "the faster engine's fan-speed loop is faster"
    );
    for accel_time_s in [2.0, 8.0] {
        let ([res_xn2, res_clr, rate, pred_clr], own) = rlpv_and_jacobian_on_a_snap(&with(accel_time_s));
        eprintln!(
            "accel_time_s {accel_time_s}: R-LPV/Jacobian residual XN2 {res_xn2:.2}, CLR {res_clr:.2}, dXN2/dt {rate:.2}, CLR prediction {pred_clr:.2}; R-LPV {own:.3?}"
        );
        // the R-LPV models still estimate and predict better than the Jacobian
        // ones everywhere (the margin shrinks on the fast engine, whose
        // acceleration is nearer a step), and predict the clearance to well
        // under a mil over the horizon
        assert!([res_xn2, res_clr, rate, pred_clr].iter().all(|&r| r < 0.9), "{accel_time_s} s");
        assert!(own[2] < 1.0, "{accel_time_s} s: R-LPV CLR p-step prediction RMS {} mil", own[2]);
    }
}

/// flight-hydraulic with the clearance-rate state at `std_mil_s` (0 = off).
fn with_rate_state(std_mil_s: f64) -> Config {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/flight-hydraulic.toml");
    let mut cfg = Config::load(&path).unwrap();
    cfg.estimator.clearance_rate_std_mil_s = std_mil_s;
    cfg
}

#[test]
fn clearance_rate_state_integrates_into_the_clearance_disturbance() {
    // analytic: a held rate r adds exactly Ts·r per sample to d_CLR (Jacobian,
    // discrete by construction) and, through the ZOH of ḋ = r, to y_CLR (R-LPV)
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let t = ControllerTables::build(&with_rate_state(30.0), kind).unwrap();
        assert_eq!(t.nz, t.n + t.ny + 1, "{kind:?}");
        assert_eq!(t.estimator_state_names.last().unwrap(), mpcgen::design::tables::CLEARANCE_RATE_STATE_NAME);
        let ts = t.sample_time_s;
        for p in &t.points {
            let a = &p.discrete.a;
            let r = t.nz - 1;
            assert!((a[(t.n + CLR, r)] - ts).abs() < 1e-15, "{kind:?}: {}", a[(t.n + CLR, r)]);
            assert_eq!(a[(r, r)], 1.0);
            for i in (0..t.nz).filter(|&i| i != t.n + CLR && i != r) {
                assert_eq!(a[(i, r)], 0.0, "{kind:?}: only the clearance sees the rate");
                assert_eq!(a[(r, i)], 0.0, "{kind:?}: the rate is driven by nothing");
            }
            assert_eq!(p.discrete.c.column(r).amax(), 0.0, "the rate is not measured directly");
        }
    }
}

#[test]
fn with_the_rate_state_the_estimator_learns_a_ramp_and_predicts_it_over_the_horizon() {
    // the engine sits at a grid point's equilibrium when the measured
    // clearance starts to close at 5 mil/s (an unmeasured load). A fast ramp
    // model learns the slope within a few samples and extrapolates it over
    // the horizon; the step model (the paper's) first predicts the clearance
    // to stay where it is, wrong by up to slope·p·Ts, until the engine-model
    // states slowly take up the ramp.
    let slope_mil_s = -5.0;
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let mut rows = vec![];
        for std in [0.0, 30.0, 1000.0] {
            let t = ControllerTables::build(&with_rate_state(std), kind).unwrap();
            let point = &t.points[4];
            let (y0, u0, pla) = (point.linear.y0.clone(), point.linear.u0, point.pla_pct);
            let (input, ts, p) = (if kind == ModelKind::Rlpv { 0.0 } else { u0 }, t.sample_time_s, t.p);
            let y_at = |k: usize| {
                let mut y = y0.clone();
                y[CLR] += slope_mil_s * k as f64 * ts;
                y
            };
            let mut est = mpcgen::reference::estimator::Estimator::new(&t, &y_at(0), u0, pla);
            // (samples since the onset, learnt rate, p-step clearance prediction error)
            let mut row = vec![];
            for k in 0..=1500 {
                let update = est.update(&t, &y_at(k), pla);
                if [10, 25, 1500].contains(&k) {
                    let mut z = update.posterior.clone();
                    for _ in 0..p {
                        z = update.model.advance(&z, input, update.disturbance_input);
                    }
                    let predicted = update.model.output(&z, input, update.disturbance_input)[CLR];
                    let rate = if std > 0.0 { update.posterior[t.nz - 1] } else { 0.0 };
                    row.push((k, rate, predicted - y_at(k + p)[CLR]));
                }
                est.advance(&update, input, pla);
            }
            eprintln!("{kind:?} rate std {std}: (samples, learnt rate mil/s, p-step error mil) {row:?}");
            rows.push((std, row));
        }
        let lag = -slope_mil_s * 50.0 * 0.02;
        let (_, step) = &rows[0];
        assert!(step[0].2 > 0.2 * lag, "{kind:?}: the step model lags 10 samples in: {:?}", step[0]);
        let early: Vec<f64> = rows.iter().map(|(_, row)| row[0].2.abs()).collect();
        assert!(early[0] > early[1] && early[1] > early[2], "{kind:?}: more rate noise, faster learning: {early:?}");
        assert!(early[2] < 1e-3, "{kind:?}: near-deadbeat rate state 10 samples in: {early:?}");
        for (std, row) in &rows[1..] {
            assert!(row[2].2.abs() < 0.001 * lag, "{kind:?} std {std}: ramp model at steady state: {:?}", row[2]);
            assert!((row[2].1 - slope_mil_s).abs() < 0.02 * slope_mil_s.abs(), "{kind:?} std {std}: {:?}", row[2]);
        }
    }
}

#[test]
fn the_reference_scheduled_prediction_is_the_condensation_of_its_stages_at_the_state() {
    // the evaluated prediction (one vector per move) against the full maps of
    // `predict::condense` over the same scheduled stages, applied to (z, s)
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let t = tables(kind);
        let p = &t.points[2];
        let mut z = DVector::zeros(t.nz + 1);
        let s = match kind {
            ModelKind::Rlpv => {
                z.rows_mut(t.n, t.ny).copy_from(&p.linear.y0);
                z[0] = 800.0; // rpm/s fan acceleration: the schedule moves up the grid
                z[t.nz] = 30.0; // a held command rate
                15.0
            }
            ModelKind::Jacobian => {
                z.rows_mut(0, t.n).copy_from(&p.linear.x0);
                z[0] += 300.0;
                z[t.nz] = p.linear.u0;
                p.pla_pct + 5.0
            }
        };
        let stages = lpv::scheduled_stages(&|r| t.model_at(r), t.schedule, p.rho_rpm, &z, s, t.p, &t.predicted_outputs);
        let c = predict::condense(&stages, t.m).unwrap();
        let free_maps = &c.psi * &z + &c.phi * s + &c.k;
        let e = mpcgen::reference::controller::scheduled_prediction(&t, p.rho_rpm, &z, s);
        let free = &e.psi * &z + &e.phi * s + &e.k;
        let scale = free_maps.amax().max(1.0);
        assert!((&free - &free_maps).amax() <= 1e-9 * scale, "{kind:?}: free response");
        assert!((&e.theta - &c.theta).amax() <= 1e-9 * c.theta.amax(), "{kind:?}: theta");
        // the QP gradient at (z, s, set point) from the maps of the full condensation
        let q = DVector::from_iterator(t.p, std::iter::repeat_n(t.q_predicted[0], t.p));
        let mut qp = predict::qp_maps(&c, &q, &t.layout.move_weights).unwrap();
        t.layout.add_command_step_cost(&mut qp);
        let y_ref = DVector::from_element(t.p, t.clearance_setpoint_mil);
        let g_maps = &qp.grad_z * &z + &qp.grad_s * s + &qp.grad_k + &qp.grad_ref * &y_ref;
        let g = &e.grad_z * &z + &e.grad_s * s + &e.grad_k + &e.grad_ref * &y_ref;
        assert!((&g - &g_maps).amax() <= 1e-9 * g_maps.amax().max(1.0), "{kind:?}: gradient");
        assert!((&e.hessian - &qp.hessian).amax() <= 1e-12 * qp.hessian.amax(), "{kind:?}: hessian");
    }
}

#[test]
fn a_fixed_move_response_is_every_grid_points_frozen_theta_along_any_schedule() {
    // the proof of `design::moves` against the full condensation: where it finds Θ fixed, the
    // scheduled Θ at states that sweep the schedule over the grid is each point's frozen Θ, and
    // the prediction given that Θ (what `mpcgen build` models) is the full one
    for kind in [ModelKind::Rlpv, ModelKind::Jacobian] {
        let t = tables(kind);
        assert!(
            t.move_response.skips_varying && t.move_response.theta_fixed,
            "{kind:?}: the actuator drives no engine state"
        );
        for (g, point) in t.points.iter().enumerate() {
            let mut z = DVector::zeros(t.nz + 1);
            let s = match kind {
                ModelKind::Rlpv => {
                    z.rows_mut(t.n, t.ny).copy_from(&point.linear.y0);
                    z[0] = if g % 2 == 0 { 800.0 } else { -800.0 }; // rpm/s: up or down the grid
                    z[t.nz] = 30.0;
                    15.0
                }
                ModelKind::Jacobian => {
                    z.rows_mut(0, t.n).copy_from(&point.linear.x0);
                    z[t.nz] = point.linear.u0;
                    point.pla_pct
                }
            };
            let full = mpcgen::reference::controller::scheduled_prediction(&t, point.rho_rpm, &z, s);
            for other in &t.points {
                let d = (&full.theta - &other.frozen.theta).amax();
                assert!(
                    d <= 1e-12 * full.theta.amax(),
                    "{kind:?} at point {g}: theta differs from a frozen one by {d:e}"
                );
            }
            let given = mpcgen::reference::controller::scheduled_prediction_with(
                &t,
                point.rho_rpm,
                &z,
                s,
                Some(&t.points[0].frozen.theta),
            );
            assert_eq!(given.k, full.k, "{kind:?} at point {g}: the free response is the same computation");
            assert!((&given.hessian - &full.hessian).amax() <= 1e-12 * full.hessian.amax(), "{kind:?}: hessian");
            assert!((&given.grad_z - &full.grad_z).amax() <= 1e-12 * full.grad_z.amax().max(1.0), "{kind:?}: gradient");
        }
    }
}
