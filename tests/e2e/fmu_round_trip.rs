//! Round trip: the built-in engine exported as an FMU (`mpcgen export-fmu`)
//! and read back as `plant.kind = "fmu"` designs the controller the built-in
//! config designs, and closes the same loops. The FMU config states the same
//! design through the plant interface: the roles, the deflection states
//! residualised (the built-in design model's quasi-steady deflections), each
//! output's noise and scale. With the FMU's own actuator the screening ranges
//! are not stated: the FMU plant derives them from its trims at the stroke
//! ends, and for this engine (CLR = unactuated − XACT, XACT resting at the
//! command) that must give the built-in closed form, which the emitted
//! PLAUSIBLE_* and MAX_STEP tables check.
//!
//! Thermal configs: the FMU carries the actuator (`plant.actuator = "fmu"`),
//! its output `uact_mil` the command read-back. Hydraulic configs: the
//! built-in design models the servo by the reduced eq. 8 model, its truth by
//! the nonlinear servo, so the FMU is exported without actuator
//! (`--actuator position`) and read back with `plant.actuator = "config"`:
//! mpcgen wraps the config's hydraulic actuator around the position input,
//! and appends the applied command as the measured `command_mil`.

use crate::export_fmu::{export, export_as, library};
use mpcgen::config::{Config, ModelKind};
use mpcgen::design::tables::ControllerTables;
use mpcgen::engine::variables::{self, ActuatorExport};
use mpcgen::plant::outputs::Outputs;
use mpcgen::plant::{Plant, actuator_kind};
use mpcgen::reference::controller::ReferenceController;
use mpcgen::sim::closed_loop;
use mpcgen::sim::{self, Faults, scenarios};
use mpcgen_e2e::{mpcgen, scratch_dir, workspace_root};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

/// The FMU config equivalent to a shipped built-in config, beside `fmu` in
/// `dir`; `wrapped`: the FMU has no actuator and the config's is wrapped around it.
fn fmu_config(shipped: &str, fmu: &Path, dir: &Path, wrapped: bool) -> PathBuf {
    let builtin = Config::load(&workspace_root().join(shipped)).unwrap();
    let mut t: toml::Table = toml::from_str(&builtin.to_toml()).unwrap();
    t.remove("engine");
    if !wrapped {
        t.remove("actuator");
    }
    for (section, key) in [
        ("estimator", "measurement_std"),
        ("estimator", "disturbance_std"),
        ("faults", "plausible_min"),
        ("faults", "plausible_max"),
        ("faults", "stale_samples"),
    ] {
        t[section].as_table_mut().unwrap().remove(key);
    }
    t["codegen"].as_table_mut().unwrap().insert("out_dir".into(), "out".into());
    let channels = Outputs::built_in(&builtin).channels;
    // Wrapped, the design's actuator is the reduced eq. 8 model, whose DC gain
    // (1.0004) rests XACT a little off the command: the stroke-end trims then
    // bound XACT and CLR 0.04 % of the stroke wider than the built-in closed
    // form, so that config states the built-in ranges. With the FMU's own
    // actuator the ranges are derived, and the emitted tables check them.
    let policy = wrapped.then(|| ControllerTables::build(&builtin, builtin.model.kind).unwrap().faults);
    // wrapped, the last (the command read-back) is the appended command_mil
    let outputs: Vec<toml::Value> = channels[..channels.len() - usize::from(wrapped)]
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut o = toml::toml! {
                name = (c.name.clone())
                unit = (c.unit.clone())
                measurement_std = (c.measurement_std)
                disturbance_std = (c.disturbance_std)
                scale = (c.scale.unwrap())
                stale_samples = (i64::from(c.stale_samples))
            };
            if let Some(p) = &policy {
                o.insert("plausible_min".into(), p.plausible_min[i].into());
                o.insert("plausible_max".into(), p.plausible_max[i].into());
            }
            toml::Value::Table(o)
        })
        .collect();
    let mut plant = toml::toml! {
        kind = "fmu"
        path = (fmu.file_name().unwrap().to_str().unwrap())
        command = "uact_cmd_mil"
        lever = "pla_pct"
        flight_load = "flight_load_mil"
        clearance = "clr_mil"
        schedule = "xn2_rpm"
        command_echo = "uact_mil"
        quasi_steady_states = ["deflection.blade_growth_mil", "deflection.disk_growth_mil", "deflection.case_growth_mil"]
        outputs = (outputs)
    };
    if wrapped {
        plant.remove("command_echo");
        plant.insert("command".into(), "xact_in_mil".into());
        plant.insert("actuator".into(), "config".into());
    }
    t.insert("plant".into(), toml::Value::Table(plant));
    let path = dir.join("engine.toml");
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
    path
}

/// max |a − b| / max |b| (0 for two zero matrices).
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    let scale = b.amax();
    if scale == 0.0 { (a - b).amax() } else { (a - b).amax() / scale }
}

/// Every number of a JSON value, in order.
fn numbers(v: &serde_json::Value, out: &mut Vec<f64>) {
    match v {
        serde_json::Value::Number(x) => out.push(x.as_f64().unwrap()),
        serde_json::Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        serde_json::Value::Object(o) => o.values().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

/// Each emitted table of two `tables.json` documents: max |a − b| / max |b|; the worst, and its table.
fn tables_rel(a: &serde_json::Value, b: &serde_json::Value) -> (f64, String) {
    let (ta, tb) = (a["tables"].as_array().unwrap(), b["tables"].as_array().unwrap());
    assert_eq!(ta.len(), tb.len());
    let mut worst = (0.0, String::new());
    for (x, y) in ta.iter().zip(tb) {
        assert_eq!(x["name"], y["name"]);
        let (mut u, mut v) = (vec![], vec![]);
        numbers(&x["per_point"], &mut u);
        numbers(&y["per_point"], &mut v);
        assert_eq!(u.len(), v.len(), "{}", y["name"]);
        let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let d = u.iter().zip(&v).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        let r = if scale > 0.0 { d / scale } else { d };
        if r > worst.0 {
            worst = (r, y["name"].as_str().unwrap_or_default().to_string());
        }
    }
    worst
}

#[test]
fn the_exported_engine_read_back_as_an_fmu_plant_designs_and_flies_like_the_built_in_one() {
    let _ = library();
    for (shipped, wrapped) in [
        ("configs/flight-thermal-fast.toml", false),
        ("configs/flight-thermal-slow.toml", false),
        ("configs/transient-hydraulic.toml", true),
        ("configs/flight-hydraulic.toml", true),
    ] {
        let started = std::time::Instant::now();
        let name = Path::new(shipped).file_stem().unwrap().to_string_lossy().to_string();
        let dir = scratch_dir(&format!("round-trip-{name}"));
        let fmu = if wrapped { export_as(shipped, 2, Some("position"), &dir) } else { export(shipped, 2, &dir) };
        let config = fmu_config(shipped, &fmu, &dir, wrapped);
        let (builtin, via) = (Config::load(&workspace_root().join(shipped)).unwrap(), Config::load(&config).unwrap());
        let (a, b) = (
            ControllerTables::build(&via, ModelKind::Rlpv).unwrap(),
            ControllerTables::build(&builtin, ModelKind::Rlpv).unwrap(),
        );
        // trims, linear models, Kalman gains, condensed prediction
        let (mut trim, mut lin, mut gain, mut pred) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (p, q) in a.points.iter().zip(&b.points) {
            trim = trim.max((p.rho_rpm - q.rho_rpm).abs() / q.rho_rpm);
            let (x, y) = (&p.linear, &q.linear);
            for (s, t) in x.x0.iter().zip(&y.x0) {
                trim = trim.max((s - t).abs() / t.abs().max(1.0));
            }
            for (m, n) in [(&x.a, &y.a), (&x.b1, &y.b1), (&x.b2, &y.b2), (&x.c, &y.c), (&x.d1, &y.d1), (&x.d2, &y.d2)] {
                lin = lin.max(rel(m, n));
            }
            gain = gain.max(rel(&p.kalman.gain, &q.kalman.gain));
            for (m, n) in [
                (&p.frozen.psi, &q.frozen.psi),
                (&p.frozen.theta, &q.frozen.theta),
                (&p.frozen.hessian, &q.frozen.hessian),
            ] {
                pred = pred.max(rel(m, n));
            }
        }
        // the emitted controllers: every table of tables.json
        assert_eq!(mpcgen(&["build", config.to_str().unwrap()]), 0);
        let read =
            |p: PathBuf| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
        let prefix = &builtin.codegen.prefix;
        let emitted_via = read(dir.join(format!("out/{prefix}.tables.json")));
        let emitted = read(workspace_root().join(format!("generated/{name}/{prefix}.tables.json")));
        let (tables, worst_table) = tables_rel(&emitted_via, &emitted);
        // closed loops of every built-in scenario: each design on its own plant; the built-in
        // design on both plants (the truths alone, without the designs' differences); and that
        // from the built-in truth's start state (the truths' arithmetic alone, without their trims)
        let run = |c: &Config, t: &ControllerTables, s: &scenarios::Scenario| {
            closed_loop::run_with_tables(c, Some(t), true, s, Faults::NONE).unwrap()
        };
        let (builtin_plant, via_plant) = (Plant::load(&builtin).unwrap(), Plant::load(&via).unwrap());
        let from_start = |s: &scenarios::Scenario| {
            let (mut truth, mut via_truth) = (builtin_plant.truth().unwrap(), via_plant.truth().unwrap());
            let (x0, uact) = closed_loop::initial_state_at_setpoint(&builtin, truth.as_mut(), s).unwrap();
            // the FMU truth's state is the built-in one's (thermal: without the unused hydraulic slots)
            let n = if wrapped {
                x0.len()
            } else {
                variables::states(actuator_kind(&builtin), ActuatorExport::Model).len()
            };
            // how far the FMU truth's own start is from it
            let (y0, u0) = closed_loop::initial_state_at_setpoint(&via, via_truth.as_mut(), s).unwrap();
            let apart = y0.iter().zip(&x0).map(|(y, x)| (y - x).abs() / x.abs().max(1.0)).fold(0.0, f64::max);
            let mut controller = ReferenceController::new(b.clone(), true);
            let (outputs, t) = (&via_plant.outputs, closed_loop::timing(&via));
            let x0 = x0[..n].to_vec();
            let run = sim::run_with_faults(via_truth.as_mut(), outputs, s, t, x0, uact, &mut controller, Faults::NONE);
            (run.unwrap(), apart.max((u0 - uact).abs()))
        };
        let (mut own, mut same, mut start) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64), (0.0f64, 0.0f64));
        let mut starts_apart = 0.0f64;
        for s in scenarios::BUILT_IN {
            let sc = scenarios::built_in(s).unwrap();
            let reference = run(&builtin, &b, &sc);
            let (from_one_start, apart) = from_start(&sc);
            starts_apart = starts_apart.max(apart);
            for (gap, x) in
                [(&mut own, run(&via, &a, &sc)), (&mut same, run(&via, &b, &sc)), (&mut start, from_one_start)]
            {
                assert_eq!(x.samples.len(), reference.samples.len());
                for (p, q) in x.samples.iter().zip(&reference.samples) {
                    *gap = (gap.0.max((p.clr_mil - q.clr_mil).abs()), gap.1.max((p.command_mil - q.command_mil).abs()));
                }
            }
        }
        let (closed, command) = own;
        eprintln!(
            "{name} round trip: trims {trim:.1e}, linear models {lin:.1e}, Kalman gains {gain:.1e}, \
             prediction {pred:.1e}, emitted tables {tables:.1e} ({worst_table}) (relative); closed loops \
             {closed:.1e} mil, commands {command:.1e} mil; the built-in design on both plants: {:.1e} mil, \
             commands {:.1e} mil, from one start state: {:.1e} mil, commands {:.1e} mil; the start states \
             {starts_apart:.1e} apart (relative, and the commands in mil) ({:.0} s)",
            same.0,
            same.1,
            start.0,
            start.1,
            started.elapsed().as_secs_f64()
        );
        assert!(trim <= 1e-9, "{name}: trims {trim:e}");
        assert!(
            lin <= 1e-7 && gain <= 1e-7 && pred <= 1e-7 && tables <= 1e-7,
            "{name}: {lin:e} {gain:e} {pred:e} {tables:e}"
        );
        // the truths' arithmetic is the built-in engine's, to the bit
        assert_eq!(start, (0.0, 0.0), "{name}: from one start state");
        // flight-hydraulic's loops amplify the start states' last-bit differences (the trims
        // are different algorithms: Newton on every FMU state, the built-in core trim and
        // closed-form deflections) to 1.3e-5 mil of clearance, 2.4e-3 mil of command, the
        // same with either design; the others stay below 1.1e-7 mil
        let bound = if name == "flight-hydraulic" { 1e-4 } else { 1e-6 };
        assert!(closed <= bound && same.0 <= bound, "{name}: closed loops {closed:e}, {:e} mil", same.0);
    }
}
