//! End-to-end: `mpcgen models` writes the tables and the model report the
//! README documents, for every shipped config.

use mpcgen_e2e::{mpcgen, scratch_dir, shipped_configs};

#[test]
fn models_writes_tables_and_report_with_the_documented_keys() {
    for cfg in shipped_configs() {
        let name = cfg.file_stem().unwrap().to_string_lossy().to_string();
        let out = scratch_dir(&format!("models-{name}"));
        assert_eq!(mpcgen(&["models", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]), 0, "{name}");
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("model_report.json")).unwrap()).unwrap();
        for key in [
            "grid_pla_pct",
            "grid_rho",
            "rlpv_states",
            "jacobian_states",
            "kalman_spectral_radius_max",
            "riccati_residual_max",
        ] {
            assert!(report.get(key).is_some(), "{name}: model_report.json lacks {key}");
        }
        assert_eq!(report["grid_pla_pct"].as_array().unwrap().len(), 9);
        let n_states = report["rlpv_states"].as_array().unwrap().len();
        let hydraulic = name.contains("hydraulic");
        // paper: 15 + 6 estimator states with the hydraulic actuator (plus u' in velocity form),
        // plus the clearance-rate state where the config asks for it
        let rate_state = mpcgen::config::Config::load(&cfg).unwrap().estimator.has_clearance_rate_state();
        assert_eq!(n_states, if hydraulic { 21 } else { 19 } + usize::from(rate_state), "{name}");
        for kind in ["rlpv", "jacobian"] {
            assert!(report["riccati_residual_max"][kind].as_f64().unwrap() <= 1e-9, "{name} {kind}");
            assert!(report["kalman_spectral_radius_max"][kind].as_f64().unwrap() < 1.0, "{name} {kind}");
            for q in ["schedule", "schedule_rate_per_s", "clr_mil"] {
                let v = report[kind]["validation"]["prediction_rms"][q].as_f64().unwrap();
                assert!(v.is_finite() && v > 0.0, "{name} {kind} {q}");
            }
        }
        let tables: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("tables.json")).unwrap()).unwrap();
        for kind in ["rlpv", "jacobian"] {
            let point = &tables[kind]["points"][0];
            let a = &point["discrete"]["a"];
            assert_eq!(a["shape"][0].as_u64(), Some(n_states as u64));
            assert_eq!(a["rows"].as_array().unwrap().len(), n_states);
            assert!(point["linear"]["a"]["shape"].is_array() && point["kalman"]["gain"]["shape"].is_array());
            assert!(point["frozen"]["theta"]["shape"].is_array() && point["frozen"]["hessian"]["shape"].is_array());
        }
        for svg in ["estimators.svg", "predictions.svg"] {
            assert!(std::fs::read_to_string(out.join(svg)).unwrap().starts_with("<svg"), "{name} {svg}");
        }
        // time constants per state and grid point: the thermal actuator's state is the config's
        // own first-order lag, whose time constant is tau_s at every grid point
        let csv = std::fs::read_to_string(out.join("time_constants.csv")).unwrap();
        let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
        assert_eq!(rows[0].len(), 1 + 9 + 2, "{name}: state, 9 grid points, fastest, slowest");
        assert!(rows[0][1].starts_with("tau_s_at_pla_"), "{name}: {:?}", rows[0]);
        assert_eq!(rows.len() - 1, if hydraulic { 15 } else { 13 }, "{name}: one row per model state");
        let config = mpcgen::config::Config::load(&cfg).unwrap();
        if let Some(tau) = config.actuator.tau_s {
            let xact = rows.iter().find(|r| r[0] == "xact_mil").expect("the actuator state");
            for v in &xact[1..10] {
                let t: f64 = v.parse().unwrap();
                assert!((t - tau).abs() <= 1e-6 * tau, "{name}: xact_mil time constant {t} s, actuator tau_s {tau}");
            }
        }
    }
}
