//! End-to-end for configs the project does not ship: other horizons, grid
//! sizes, precisions, actuators, model kinds and prediction modes →
//! `mpcgen build` → compile the C with a small driver → replay a closed-loop
//! record through it and through the reference controller → same commands.

use mpcgen::config::Config;
use mpcgen::engine::modelled::{CLR, UACT};
use mpcgen_e2e::{mpcgen, scratch_dir};
use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

/// (name, config text, command tolerance [mil]: f64 1e-3, f32 1e-2). The short horizon has
/// 7 QP rows: fewer than the scan's chunk of eight, so its C scans them one at a time.
const CASES: [(&str, &str, f64); 4] = [
    (
        "jacobian-scheduled-thermal",
        "[actuator]\nkind = \"thermal\"\ntau_s = 2.0\n[model]\nkind = \"jacobian\"\nprediction = \"scheduled\"\ngrid_points = 5\n[horizon]\np = 15\nm = 3\n[constraints]\nrate_limit_mil_s = 40.0\n[codegen]\nprefix = \"ecu_a\"\nout_dir = \"out\"\n",
        1e-3,
    ),
    (
        "rlpv-scheduled-hydraulic-f32",
        "[model]\nprediction = \"scheduled\"\ngrid_points = 4\n[horizon]\np = 10\nm = 1\n[codegen]\nprecision = \"f32\"\nprefix = \"ecu_b\"\nout_dir = \"out\"\n",
        1e-2,
    ),
    (
        "rlpv-frozen-thermal-degraded",
        "[engine]\ncondition = \"degraded\"\n[actuator]\nkind = \"thermal\"\ntau_s = 1.6\n[model]\ngrid_points = 7\n[horizon]\np = 30\nm = 4\n[constraints]\nrate_limit_mil_s = 60.0\nclearance_limit_mil = 14.0\nclearance_setpoint_mil = 15.0\n[codegen]\nprefix = \"ecu_c\"\nout_dir = \"out\"\n",
        1e-3,
    ),
    ("rlpv-frozen-short-horizon", "[horizon]\np = 2\nm = 1\n[codegen]\nprefix = \"ecu_d\"\nout_dir = \"out\"\n", 1e-3),
];

const DRIVER: &str = r#"
#include <stdio.h>
#include "PREFIX.h"
int main(void)
{
    static PREFIX_state s;
    double v[7];
    PREFIX_init(&s);
    while (scanf("%lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6]) == 7) {
        PREFIX_real y[6];
        PREFIX_output o;
        int k;
        if (v[6] != v[6]) { /* a NaN lever: start again, as after power-up */
            PREFIX_init(&s);
            printf("nan 0 0 nan\n");
            continue;
        }
        for (k = 0; k < 6; k++) y[k] = (PREFIX_real)v[k];
        o = PREFIX_step(&s, y, (PREFIX_real)v[6], NULL);
        printf("%.17g %d %u %.17g\n", (double)o.command_mil, (int)o.status, o.faults, (double)o.clr_estimate_mil);
    }
    return 0;
}
"#;

pub(crate) fn compile_driver(dir: &Path, prefix: &str) -> std::path::PathBuf {
    let driver = dir.join("driver.c");
    std::fs::write(&driver, DRIVER.replace("PREFIX", prefix)).unwrap();
    let exe = dir.join("driver");
    let out = Command::new("gcc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off", "-I"])
        .arg(dir)
        .arg(&driver)
        .arg(dir.join(format!("{prefix}.c")))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    exe
}

/// Write `text` as a config under a scratch directory, build it, compile the
/// C driver: (config, driver executable).
fn build_case(dir_name: &str, text: &str) -> (Config, std::path::PathBuf) {
    let dir = scratch_dir(dir_name);
    let cfg_path = dir.join("config.toml");
    std::fs::write(&cfg_path, text).unwrap();
    assert_eq!(mpcgen(&["build", cfg_path.to_str().unwrap()]), 0, "{dir_name}");
    let cfg = Config::load(&cfg_path).unwrap();
    let out = dir.join("out");
    let prefix = &cfg.codegen.prefix;
    assert!(out.join(format!("{prefix}.rs")).exists());
    let exe = compile_driver(&out, prefix);
    (cfg, exe)
}

/// A 12 s takeoff in closed loop with the reference controller.
fn takeoff_record(cfg: &Config) -> mpcgen::sim::Trajectory {
    let mut sc = mpcgen::sim::scenarios::built_in("takeoff").unwrap();
    sc.duration_s = 12.0;
    let kind = mpcgen::sim::closed_loop::ControllerKind::Mpc { model: cfg.model.kind, constrained: true };
    mpcgen::sim::closed_loop::run(cfg, kind, &sc, mpcgen::sim::Faults::NONE).unwrap()
}

/// One driver input line: the six measurements and PLA.
pub(crate) fn feed_line(y: &[f64], pla_pct: f64) -> String {
    let mut line: String = y.iter().map(|v| format!("{v:.17e} ")).collect();
    line.push_str(&format!("{pla_pct:.17e}\n"));
    line
}

/// Run the driver on `input`: one row (command, status, fault bits, clearance estimate) per step.
pub(crate) fn run_driver(exe: &Path, input: &str) -> Vec<Vec<f64>> {
    let mut child = Command::new(exe).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    // fed from another thread: the driver answers line by line, and a long feed
    // would fill its output pipe while this thread is still writing
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_string();
    let feeder = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let result = child.wait_with_output().unwrap();
    feeder.join().unwrap().unwrap();
    String::from_utf8_lossy(&result.stdout)
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn freshly_written_configs_generate_code_that_matches_the_reference() {
    for (name, text, tolerance_mil) in CASES {
        let (cfg, exe) = build_case(&format!("any-{name}"), text);
        let rec = takeoff_record(&cfg);
        // replay: the reference decides, both see its applied command
        let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let mut reference = mpcgen::reference::controller::ReferenceController::new(tables, true);
        let mut input = String::new();
        let mut expected = vec![];
        let mut applied = rec.samples[0].command_mil;
        for s in &rec.samples {
            let mut o = s.measured.clone();
            o[UACT] = applied;
            input.push_str(&feed_line(&o, s.pla_pct));
            applied = reference.step(&o, s.pla_pct);
            expected.push((applied, reference.last.as_ref().unwrap().estimate[CLR]));
        }
        let lines = run_driver(&exe, &input);
        assert_eq!(lines.len(), expected.len(), "{name}");
        let worst = lines.iter().zip(&expected).map(|(l, e)| (l[0] - e.0).abs()).fold(0.0, f64::max);
        // the clearance estimate: the output state (R-LPV) or the output map (Jacobian) applied to it
        let worst_estimate = lines.iter().zip(&expected).map(|(l, e)| (l[3] - e.1).abs()).fold(0.0, f64::max);
        assert!(
            worst_estimate <= tolerance_mil,
            "{name}: clearance estimate {worst_estimate} mil from the reference's"
        );
        let statuses_ok = lines.iter().all(|l| l[1] == 0.0 || l[1] == 1.0);
        eprintln!("{name}: worst command difference C vs reference {worst:.2e} mil over {} steps", lines.len());
        assert!(statuses_ok, "{name}: a QP failed");
        assert!(worst <= tolerance_mil, "{name}: {worst} mil");
    }
}

#[test]
fn stale_detection_in_the_generated_c_matches_the_reference() {
    // No shipped config turns stale detection on (the noise-free truth sits
    // bit-identical at equilibrium), so the emitted path is exercised here: a
    // noisy clearance probe that freezes for 1 s during a takeoff.
    let text = "[faults.stale_samples]\nxn2_rpm = 0\nwf_kg_s = 0\nt5_k = 0\nclr_mil = 10\nxact_mil = 0\nuact_mil = 0\n[codegen]\nprefix = \"ecu_stale\"\nout_dir = \"out\"\n";
    let (cfg, exe) = build_case("any-stale", text);
    let rec = takeoff_record(&cfg);
    let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
    let mut reference = mpcgen::reference::controller::ReferenceController::new(tables, true);
    let (frozen_from, frozen_to) = (400, 450);
    let clr_bit = 1u32 << CLR;
    let mut input = String::new();
    let mut expected = vec![];
    let mut applied = rec.samples[0].command_mil;
    let mut frozen_clr = 0.0;
    for (k, s) in rec.samples.iter().enumerate() {
        let mut o = s.measured.clone();
        o[UACT] = applied;
        // a probe with a few µin of deterministic noise, frozen for 50 samples
        o[CLR] += 0.002 * ((k as f64) * 1.7).sin();
        if k == frozen_from {
            frozen_clr = o[CLR];
        }
        if (frozen_from..frozen_to).contains(&k) {
            o[CLR] = frozen_clr;
        }
        input.push_str(&feed_line(&o, s.pla_pct));
        applied = reference.step(&o, s.pla_pct);
        let bad = reference.last_status == mpcgen::reference::controller::StepStatus::BadMeasurement;
        expected.push((applied, bad, reference.last_faults));
    }
    let lines = run_driver(&exe, &input);
    assert_eq!(lines.len(), expected.len());
    let mut flagged = vec![];
    let mut worst = 0.0f64;
    for (k, (l, (command, bad, faults))) in lines.iter().zip(&expected).enumerate() {
        assert_eq!(l[2] as u32, *faults, "fault bits at sample {k}");
        assert_eq!(l[1] == 3.0, *bad, "BadInput status at sample {k}");
        worst = worst.max((l[0] - command).abs());
        if faults & clr_bit != 0 {
            flagged.push(k);
        }
    }
    eprintln!(
        "stale clearance probe: flagged samples {:?}..{:?}, worst command difference {worst:.2e} mil",
        flagged.first(),
        flagged.last()
    );
    // flagged once the value has repeated stale_samples times, until it moves again
    assert_eq!(flagged.first(), Some(&(frozen_from + 9)), "{flagged:?}");
    assert_eq!(flagged.last(), Some(&(frozen_to - 1)), "{flagged:?}");
    assert_eq!(flagged.len(), frozen_to - frozen_from - 9);
    assert!(worst <= 1e-3, "{worst} mil");
}
