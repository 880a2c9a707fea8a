//! End-to-end: `mpcgen simulate` on every shipped config writes the files the
//! README documents, with numbers that agree with each other.

use mpcgen_e2e::{mpcgen, scratch_dir, shipped_configs};

#[test]
fn every_shipped_config_simulates_open_loop_and_writes_csv_summary_and_plot() {
    let configs = shipped_configs();
    assert_eq!(configs.len(), 5, "the paper's five cases are shipped: {configs:?}");
    for cfg in configs {
        let name = cfg.file_stem().unwrap().to_string_lossy().to_string();
        let out = scratch_dir(&format!("simulate-{name}"));
        let code = mpcgen(&[
            "simulate",
            cfg.to_str().unwrap(),
            "--scenario",
            "aircraft-stall",
            "--controller",
            "none",
            "--uact",
            "30",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{name}");
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(
            header.starts_with(
                "t_s,pla_pct,xn2_rpm,xn2_rate_rpm_s,wf_kg_s,t5_k,clr_mil,clr_unactuated_mil,xact_mil,uact_mil"
            ),
            "{header}"
        );
        let col = |n: &str| header.split(',').position(|h| h == n).unwrap();
        let rows: Vec<Vec<f64>> =
            csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 20 * 50 + 1, "20 s at 50 Hz");
        // the summary's minimum is the CSV's minimum, and the limit is the config's
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let min_csv = rows.iter().map(|r| r[col("clr_mil")]).fold(f64::INFINITY, f64::min);
        let min_json = summary["min_clearance_mil"].as_f64().unwrap();
        assert!((min_csv - min_json).abs() < 1e-4, "{min_csv} vs {min_json}");
        assert_eq!(summary["clearance_limit_mil"].as_f64(), Some(15.0));
        let violation = summary["max_violation_mil"].as_f64().unwrap();
        assert!((violation - (15.0 - min_json).max(0.0)).abs() < 1e-9);
        // open loop: the command is held, and CLR = unactuated − XACT
        for r in &rows {
            assert_eq!(r[col("uact_mil")], 30.0);
            assert!((r[col("clr_mil")] - (r[col("clr_unactuated_mil")] - r[col("xact_mil")])).abs() < 2e-4);
        }
        let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("clearance [mil]"));
    }
}

#[test]
fn a_scenario_file_drives_the_simulation() {
    let out = scratch_dir("scenario-file");
    let file = out.join("step.toml");
    std::fs::write(
        &file,
        "duration_s = 2.0\npla = [[0.0, 40.0], [0.5, 40.0], [1.0, 60.0]]\nflight_load = [[0.0, 0.0], [1.0, 2.0]]\n",
    )
    .unwrap();
    let cfg = mpcgen_e2e::workspace_root().join("configs/flight-thermal-fast.toml");
    let code = mpcgen(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--scenario",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let load = csv.lines().next().unwrap().split(',').position(|h| h == "flight_load_mil").unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!((last[0], last[1], last[load]), (2.0, 60.0, 2.0));
}

#[test]
fn bad_inputs_exit_2_and_name_the_problem() {
    let out = scratch_dir("bad-inputs");
    let bad = out.join("bad.toml");
    std::fs::write(&bad, "[horizon]\np = 20\nm = 30\n").unwrap();
    assert_eq!(
        mpcgen(&["simulate", bad.to_str().unwrap(), "--scenario", "takeoff", "--out", out.to_str().unwrap()]),
        2
    );
    let cfg = mpcgen_e2e::workspace_root().join("configs/transient-hydraulic.toml");
    assert_eq!(
        mpcgen(&["simulate", cfg.to_str().unwrap(), "--scenario", "no-such-thing", "--out", out.to_str().unwrap()]),
        2
    );
    assert_eq!(mpcgen(&["simulate", cfg.to_str().unwrap()]), 2, "missing --scenario is a usage error");
    assert!(!out.join("trajectory.csv").exists(), "nothing written on failure");
    assert_eq!(mpcgen(&["--version"]), 0);
}

#[test]
fn init_writes_the_default_config_and_refuses_to_overwrite() {
    let out = scratch_dir("init");
    let file = out.join("config.toml");
    assert_eq!(mpcgen(&["init", file.to_str().unwrap()]), 0);
    let cfg = mpcgen::config::Config::load(&file).unwrap();
    assert_eq!(cfg, mpcgen::config::Config::default());
    assert_eq!(mpcgen(&["init", file.to_str().unwrap()]), 2);
}
