//! A plant that is not the built-in engine, end to end: the turbojet fixture
//! FMU (tests/fmu-plants/turbojet.c — one spool, a casing chain, a disk, a
//! thermal actuator inside the FMU, a lever of its own range, five outputs
//! in an order of its own) goes through `mpcgen models`, `simulate`,
//! `report` and `build`, and the emitted C is held to the reference
//! controller on a closed-loop record and on random measurement sequences.

use crate::any_config::{compile_driver, feed_line, run_driver};
use mpcgen::config::{Config, ModelKind};
use mpcgen::design::tables::ControllerTables;
use mpcgen::reference::controller::{ReferenceController, StepStatus};
use mpcgen::sim::closed_loop::{self, ControllerKind};
use mpcgen::sim::{Faults, scenarios};
use mpcgen_e2e::{mpcgen, scratch_dir, skip, turbojet_fmu, workspace_root};
use std::path::PathBuf;

/// The example config beside a freshly built turbojet FMU (FMI `fmi`), writing into `out/`.
fn turbojet_case(name: &str, fmi: u8, n_case: usize) -> Option<PathBuf> {
    let dir = scratch_dir(name);
    match turbojet_fmu(&dir, fmi, n_case) {
        Ok(fmu) => std::fs::rename(fmu, dir.join("turbojet.fmu")).unwrap(),
        Err(why) => {
            skip(&format!("{why}: the FMU plant pipeline was not checked"));
            return None;
        }
    }
    let text = std::fs::read_to_string(workspace_root().join("tests/fmu-plants/turbojet.toml")).unwrap();
    let text: String = text
        .lines()
        .map(|l| if l.starts_with("out_dir") { "out_dir = \"out\"" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    let config = dir.join("turbojet.toml");
    std::fs::write(&config, text + "\n").unwrap();
    Some(config)
}

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let j = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
    lines.map(|l| l.split(',').nth(j).unwrap().parse().unwrap()).collect()
}

#[test]
fn the_turbojet_fmu_goes_through_models_simulate_report_and_build() {
    let Some(config) = turbojet_case("fmu-pipeline", 2, 3) else { return };
    let dir = config.parent().unwrap().to_path_buf();
    let c = config.to_str().unwrap();
    let at = |p: &str| dir.join(p).to_str().unwrap().to_string();
    // models: the time constants the fixture was designed with (its doc, not its code):
    // the governor lag 0.3 + 0.7 r s, r = 1 at idle (0 % travel) and 0 at max
    assert_eq!(mpcgen(&["models", c, "--out", &at("models")]), 0);
    let tau = std::fs::read_to_string(dir.join("models/time_constants.csv")).unwrap();
    let spool = tau.lines().find(|l| l.starts_with("spool_speed_rpm,")).expect("the FMU's state names");
    let v: Vec<f64> = spool.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
    assert!((v[0] - 1.0).abs() < 1e-6 && (v[8] - 0.3).abs() < 1e-6, "spool lag {v:?}");
    assert!(
        tau.lines().any(|l| l.starts_with("disk_temp_k,")) && tau.lines().any(|l| l.starts_with("shroud_pos_mil,"))
    );
    // simulate: open loop at the set-point command the snap pinches below the limit; R-LPV MPC holds it
    let cfg = Config::load(&config).unwrap();
    let limit = cfg.constraints.clearance_limit_mil;
    let snap = scenarios::built_in("snap-accel").unwrap();
    let open = closed_loop::run(&cfg, ControllerKind::None, &snap, Faults::NONE).unwrap();
    let open_min = open.samples.iter().map(|s| s.clr_mil).fold(f64::INFINITY, f64::min);
    assert_eq!(mpcgen(&["simulate", c, "--scenario", "snap-accel", "--controller", "rlpv", "--out", &at("sim")]), 0);
    let csv = std::fs::read_to_string(dir.join("sim/trajectory.csv")).unwrap();
    let clr = column(&csv, "clr_mil");
    assert_eq!(column(&csv, "n_rpm").len(), clr.len(), "the FMU's outputs are the CSV's columns");
    let closed_min = clr.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!("turbojet snap-accel: min clearance open loop {open_min:.3} mil, R-LPV MPC {closed_min:.3} mil");
    assert!(
        open_min < limit - 0.5 && closed_min >= limit - 0.05,
        "{open_min}, {closed_min} against the {limit} mil limit"
    );
    // report and build
    assert_eq!(mpcgen(&["report", c, "--out", &at("report")]), 0);
    assert!(dir.join("report/report.md").exists());
    assert_eq!(mpcgen(&["build", c]), 0);
    let manifest = std::fs::read_to_string(dir.join("out/manifest.json")).unwrap();
    assert!(manifest.contains("\"ny\": 6"), "five FMU outputs and the appended command read-back");
    assert_eq!(mpcgen(&["build", c, "--check"]), 0, "a rebuild is byte-identical");
}

/// A small deterministic generator for the random sequences.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[test]
fn the_turbojets_generated_c_equals_the_reference_controller() {
    let Some(config) = turbojet_case("fmu-generated", 3, 3) else { return };
    let dir = config.parent().unwrap();
    assert_eq!(mpcgen(&["build", config.to_str().unwrap()]), 0);
    let cfg = Config::load(&config).unwrap();
    let exe = compile_driver(&dir.join("out"), &cfg.codegen.prefix);
    let tables = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
    let (echo, clr) = (tables.command_echo, tables.clearance);
    // 1. a closed-loop record (takeoff), replayed: the reference decides, both see its command
    let mut scenario = scenarios::built_in("takeoff").unwrap();
    scenario.duration_s = 12.0;
    let kind = ControllerKind::Mpc { model: ModelKind::Rlpv, constrained: true };
    let rec = closed_loop::run(&cfg, kind, &scenario, Faults::NONE).unwrap();
    let mut reference = ReferenceController::new(tables.clone(), true);
    let (mut input, mut expected) = (String::new(), vec![]);
    let mut applied = rec.samples[0].command_mil;
    for s in &rec.samples {
        let mut y = s.measured.clone();
        y[echo] = applied;
        input.push_str(&feed_line(&y, s.pla_pct));
        applied = reference.step(&y, s.pla_pct);
        expected.push((applied, reference.last.as_ref().map_or(0.0, |d| d.estimate[clr])));
    }
    // 2. random sequences around the trims: steps on every channel and the lever
    let mut rng = Lcg(0x5eed);
    let base = &rec.samples[0].measured;
    for _ in 0..40 {
        reference.reset();
        input.push_str(&format!("{}\n", ["nan"; 7].join(" "))); // the driver resets on a NaN line
        expected.push((f64::NAN, f64::NAN));
        let (mut pla, mut applied) = (50.0 + 50.0 * rng.next(), 50.0);
        let mut y = base.clone();
        for _ in 0..60 {
            for (i, v) in y.iter_mut().enumerate() {
                *v += 0.002 * base[i].abs().max(1.0) * rng.next();
            }
            pla = (pla + 5.0 * rng.next()).clamp(0.0, 100.0);
            y[echo] = applied;
            input.push_str(&feed_line(&y, pla));
            applied = reference.step(&y, pla);
            let est = reference.last.as_ref().map_or(0.0, |d| d.estimate[clr]);
            assert_ne!(reference.last_status, StepStatus::SolverFailed);
            expected.push((applied, est));
        }
    }
    let lines = run_driver(&exe, &input);
    assert_eq!(lines.len(), expected.len());
    let mut worst = 0.0f64;
    for (k, (l, e)) in lines.iter().zip(&expected).enumerate() {
        if e.0.is_nan() {
            continue;
        }
        let d = (l[0] - e.0).abs().max((l[3] - e.1).abs());
        assert!(d <= 1e-6, "step {k}: C {:?} vs reference {e:?}", l);
        worst = worst.max(d);
    }
    eprintln!(
        "turbojet: generated C vs reference, worst command/estimate difference {worst:.2e} mil over {} steps",
        lines.len()
    );
}

#[test]
fn a_100_state_fmu_plant_builds() {
    // the turbojet with 97 casing nodes: 100 states, p = 50 (the speed of this
    // build is measured, not asserted: docs/bring-your-own-engine.md)
    let Some(config) = turbojet_case("fmu-100-states", 2, 97) else { return };
    let started = std::time::Instant::now();
    assert_eq!(mpcgen(&["build", config.to_str().unwrap()]), 0);
    eprintln!("100-state FMU plant: mpcgen build in {:.1} s (test profile)", started.elapsed().as_secs_f64());
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(config.parent().unwrap().join("out/manifest.json")).unwrap())
            .unwrap();
    let d = &manifest["dimensions"];
    // 100 states, 6 output disturbances
    assert_eq!((d["nz"].as_u64(), d["p"].as_u64()), (Some(106), Some(50)), "{manifest}");
}

#[test]
fn the_configs_actuator_model_wraps_an_fmus_command_input() {
    // plant.actuator = "config": the turbojet's command input takes the position of
    // the config's hydraulic actuator; the design adds the reduced eq. 8 model,
    // whose poles are its time constants exactly (a cascade of first-order lags)
    let Some(config) = turbojet_case("fmu-wrapped-actuator", 2, 3) else { return };
    let text = std::fs::read_to_string(&config).unwrap();
    let text = text.replace("actuator = \"fmu\"", "actuator = \"config\"") + "\n[actuator]\nkind = \"hydraulic\"\n";
    std::fs::write(&config, text).unwrap();
    let dir = config.parent().unwrap();
    let c = config.to_str().unwrap();
    assert_eq!(mpcgen(&["models", c, "--out", dir.join("models").to_str().unwrap()]), 0);
    let tau = std::fs::read_to_string(dir.join("models/time_constants.csv")).unwrap();
    for (state, pole_rad_s) in [("act_lag1_mil", 1.424), ("act_lag2_mil", 4.035), ("xact_mil", 223.2)] {
        let row = tau.lines().find(|l| l.starts_with(&format!("{state},"))).unwrap_or_else(|| panic!("{state}: {tau}"));
        for v in row.split(',').skip(1).map(|x| x.parse::<f64>().unwrap()) {
            assert!((v * pole_rad_s - 1.0).abs() < 1e-6, "{state}: {v} s against 1/{pole_rad_s}");
        }
    }
    // the truth runs the 5-state servo around the FMU; the closed loop holds the limit
    let cfg = Config::load(&config).unwrap();
    let snap = scenarios::built_in("snap-accel").unwrap();
    let kind = ControllerKind::Mpc { model: ModelKind::Rlpv, constrained: true };
    let run = closed_loop::run(&cfg, kind, &snap, Faults::NONE).unwrap();
    let min = run.samples.iter().map(|s| s.clr_mil).fold(f64::INFINITY, f64::min);
    assert!(run.columns.iter().any(|c| c.name == "command_mil"), "the applied command is recorded");
    assert!(min >= cfg.constraints.clearance_limit_mil - 0.1, "min clearance {min} mil");
    assert_eq!(mpcgen(&["build", c]), 0);
}
