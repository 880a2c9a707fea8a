//! End-to-end: `mpcgen export-fmu` writes the built-in truth engine as an FMI
//! 2.0 / 3.0 Model Exchange FMU, and two independent masters run it:
//! - our importer (`plant::fmu`): derivatives and outputs equal
//!   `TruthEngine`'s bitwise, and RK4 with step events equals
//!   `TruthEngine::advance` bitwise over the snap acceleration;
//! - FMPy (PyPI `fmpy`, in a venv under `target/`): `validate_fmu` finds no
//!   problem, and its fixed-step simulation matches `mpcgen simulate`.
//!
//! Exported with `--actuator position` (no actuator states, the position an
//! input), derivatives and outputs equal `TruthEngine`'s at that position.
//!
//! The FMU binary is the workspace's `engine-fmu` cdylib, built once per run
//! with the test profile (`cargo build --profile test -p mpcgen-engine-fmu`).

use mpcgen::config::Config;
use mpcgen::engine::variables::{self, ActuatorExport, VR_INPUTS, VR_OUTPUTS};
use mpcgen::engine::{ACTUATOR, EngineInputs, N_TRUTH, TruthEngine, TruthState};
use mpcgen::plant::fmu::{Fmu, Instance};
use mpcgen::plant::trim;
use mpcgen::sim::rng::Rng;
use mpcgen::sim::scenarios;
use mpcgen_e2e::{mpcgen, scratch_dir, skip, workspace_root};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const HYDRAULIC: &str = "configs/transient-hydraulic.toml";
const THERMAL: &str = "configs/flight-thermal-fast.toml";

/// The engine FMU library, built once per test run.
pub(crate) fn library() -> &'static Path {
    static LIBRARY: OnceLock<PathBuf> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let started = std::time::Instant::now();
        let out = Command::new(cargo)
            .args(["build", "--quiet", "--profile", "test", "-p", "mpcgen-engine-fmu"])
            .current_dir(workspace_root())
            // `--report-time` needs RUSTC_BOOTSTRAP=1 on the test binary; cargo test's own
            // build ran without it, and a changed value would rebuild every dependency
            .env_remove("RUSTC_BOOTSTRAP")
            .output()
            .expect("cargo runs");
        assert!(out.status.success(), "building the engine FMU library: {}", String::from_utf8_lossy(&out.stderr));
        // the test binary is <target>/<profile dir>/deps/e2e-*; the library lands in <profile dir>
        let exe = std::env::current_exe().unwrap();
        let lib = exe.parent().unwrap().parent().unwrap().join("libmpcgen_engine_fmu.so");
        assert!(lib.is_file(), "{} was built", lib.display());
        eprintln!("engine FMU library built in {:.1} s", started.elapsed().as_secs_f64());
        lib
    })
}

/// `mpcgen export-fmu` of a shipped config into `dir`; the .fmu's path.
pub(crate) fn export(config: &str, fmi: u8, dir: &Path) -> PathBuf {
    export_as(config, fmi, None, dir)
}

/// `export`, with `--actuator` when given (the file name then says which).
pub(crate) fn export_as(config: &str, fmi: u8, actuator: Option<&str>, dir: &Path) -> PathBuf {
    let name = Path::new(config).file_stem().unwrap().to_string_lossy().to_string();
    let suffix = actuator.map(|a| format!("-{a}")).unwrap_or_default();
    let out = dir.join(format!("{name}-fmi{fmi}{suffix}.fmu"));
    let config = workspace_root().join(config);
    let fmi = fmi.to_string();
    let mut args = vec!["export-fmu", config.to_str().unwrap(), "--out", out.to_str().unwrap(), "--fmi", &fmi];
    args.extend(["--library", library().to_str().unwrap()]);
    if let Some(a) = actuator {
        args.extend(["--actuator", a]);
    }
    assert_eq!(mpcgen(&args), 0, "export-fmu {} --fmi {fmi} {actuator:?}", config.display());
    out
}

fn engine_of(config: &str) -> TruthEngine {
    mpcgen::plant::truth_engine(&Config::load(&workspace_root().join(config)).unwrap())
}

/// The truth-state indices of the FMU's states.
fn state_indices(engine: &TruthEngine) -> Vec<usize> {
    variables::states(engine.actuator, ActuatorExport::Model).iter().map(|s| s.index).collect()
}

fn set_inputs(instance: &mut Instance, u: &EngineInputs) {
    instance
        .set_reals(&[(VR_INPUTS, u.pla_pct), (VR_INPUTS + 1, u.uact_mil), (VR_INPUTS + 2, u.flight_load_mil)])
        .unwrap();
}

fn fmu_state(x: &TruthState, idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|i| x[*i]).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// An initialised instance, its start state checked: the equilibrium at
/// pla_start_pct = 0 with the actuator holding 50 mil (its FMU states `idx`).
fn started<'f>(fmu: &'f Fmu, engine: &TruthEngine, idx: &[usize]) -> Instance<'f> {
    let mut instance = fmu.instantiate("bitwise").unwrap();
    instance.initialize(0.0).unwrap();
    let core = trim::trim_core(0.0, &engine.degradation, &engine.fuel_control).unwrap();
    let x0 = engine.assemble_equilibrium(&core.state, 50.0);
    assert_eq!(bits(&instance.get_continuous_states().unwrap()), bits(&fmu_state(&x0, idx)), "start state");
    instance
}

/// A state spread around an equilibrium somewhere in the power range (the FMU's
/// states `idx`, the actuator position moved), and any inputs.
fn random_point(engine: &TruthEngine, idx: &[usize], rng: &mut Rng) -> (TruthState, EngineInputs) {
    let pla = 100.0 * rng.uniform();
    let core = trim::trim_core(pla, &engine.degradation, &engine.fuel_control).unwrap();
    let mut x = engine.assemble_equilibrium(&core.state, 100.0 * rng.uniform());
    for i in idx {
        x[*i] *= 1.0 + 0.2 * (rng.uniform() - 0.5);
    }
    x[ACTUATOR] += 10.0 * (rng.uniform() - 0.5);
    let u = EngineInputs {
        pla_pct: 110.0 * rng.uniform() - 5.0,
        uact_mil: 120.0 * rng.uniform() - 10.0,
        flight_load_mil: 5.0 * rng.uniform(),
    };
    (x, u)
}

#[test]
fn the_exported_engine_evaluates_bitwise_like_the_truth_engine() {
    let dir = scratch_dir("export-fmu-bitwise");
    let output_vrs: Vec<u32> = (0..variables::N_OUTPUTS as u32).map(|i| VR_OUTPUTS + i).collect();
    for config in [HYDRAULIC, THERMAL] {
        let engine = engine_of(config);
        let idx = state_indices(&engine);
        for fmi in [2, 3] {
            let fmu = Fmu::open_in(export(config, fmi, &dir), &dir).unwrap();
            // the description names the states and outputs as engine::variables does, with units
            let names: Vec<&str> = fmu.states().map(|v| v.name.as_str()).collect();
            let want: Vec<String> =
                variables::states(engine.actuator, ActuatorExport::Model).into_iter().map(|s| s.name).collect();
            assert_eq!(names, want, "{config} FMI {fmi}");
            assert!(fmu.states().all(|v| v.unit.is_some()), "{config} FMI {fmi}: every state has a unit");
            let outputs: Vec<&str> =
                fmu.description().outputs.iter().map(|i| fmu.description().variables[*i].name.as_str()).collect();
            assert_eq!(outputs, variables::OUTPUTS.map(|o| o.0), "{config} FMI {fmi}");
            let mut instance = started(&fmu, &engine, &idx);
            let mut rng = Rng::new(15);
            for k in 0..200 {
                let (x, u) = random_point(&engine, &idx, &mut rng);
                set_inputs(&mut instance, &u);
                instance.set_continuous_states(&fmu_state(&x, &idx)).unwrap();
                let dx = engine.derivatives(&x, &u);
                assert_eq!(
                    bits(&instance.derivatives().unwrap()),
                    bits(&fmu_state(&dx, &idx)),
                    "{config} FMI {fmi} #{k}"
                );
                let y = variables::output_values(&engine.outputs(&x, &u));
                assert_eq!(bits(&instance.get_reals(&output_vrs).unwrap()), bits(&y), "{config} FMI {fmi} #{k}");
            }
        }
    }
}

#[test]
fn exported_without_actuator_the_engine_evaluates_bitwise_like_the_truth_engine_at_the_input_position() {
    let dir = scratch_dir("export-fmu-position");
    // every output but the command read-back uact_mil, at its value reference
    let outputs: Vec<usize> = (0..variables::N_OUTPUTS).filter(|i| *i != variables::UACT_OUTPUT).collect();
    let output_vrs: Vec<u32> = outputs.iter().map(|i| VR_OUTPUTS + *i as u32).collect();
    for config in [HYDRAULIC, THERMAL] {
        let engine = engine_of(config);
        // the core and the deflections, nothing of the actuator
        let idx: Vec<usize> = (0..ACTUATOR).collect();
        for fmi in [2, 3] {
            let what = format!("{config} FMI {fmi}");
            let fmu = Fmu::open_in(export_as(config, fmi, Some("position"), &dir), &dir).unwrap();
            let names: Vec<&str> = fmu.states().map(|v| v.name.as_str()).collect();
            assert_eq!(names.len(), ACTUATOR, "{what}: {names:?}");
            assert!(names.iter().all(|n| n.starts_with("core.") || n.starts_with("deflection.")), "{what}: {names:?}");
            let described: Vec<&str> =
                fmu.description().outputs.iter().map(|i| fmu.description().variables[*i].name.as_str()).collect();
            assert_eq!(described, outputs.iter().map(|i| variables::OUTPUTS[*i].0).collect::<Vec<_>>(), "{what}");
            assert!(fmu.variable_by_name("xact_in_mil", mpcgen::plant::fmu::Causality::Input).is_ok(), "{what}");
            let mut instance = started(&fmu, &engine, &idx);
            let mut rng = Rng::new(16);
            for k in 0..100 {
                // the actuator's slots hold something the FMU must not read: its position is the input
                let (x, u) = random_point(&engine, &idx, &mut rng);
                set_inputs(&mut instance, &u);
                instance.set_continuous_states(&fmu_state(&x, &idx)).unwrap();
                let dx = engine.derivatives(&x, &u);
                assert_eq!(bits(&instance.derivatives().unwrap()), bits(&fmu_state(&dx, &idx)), "{what} #{k}");
                let y = variables::output_values(&engine.outputs_at(&x, &u, u.uact_mil));
                let want: Vec<f64> = outputs.iter().map(|i| y[*i]).collect();
                assert_eq!(bits(&instance.get_reals(&output_vrs).unwrap()), bits(&want), "{what} #{k}");
            }
        }
    }
    // the marker is covered by the token: without it the FMU refuses and says why
    let fmu = Fmu::open_in(export_as(HYDRAULIC, 2, Some("position"), &dir), &dir).unwrap();
    std::fs::remove_file(fmu.unpacked_dir().join("resources/actuator.txt")).unwrap();
    let text = fmu.instantiate("unmarked").err().expect("instantiation fails").to_string();
    assert!(text.contains("fmi2Instantiate") && text.contains("resources/actuator.txt"), "{text}");
}

/// dx/dt from the FMU at a state, time and inputs.
fn fmu_derivatives(instance: &mut Instance, x: &[f64], t: f64, u: &EngineInputs) -> Vec<f64> {
    instance.set_time(t).unwrap();
    set_inputs(instance, u);
    instance.set_continuous_states(x).unwrap();
    instance.derivatives().unwrap()
}

/// What a replay met: events that changed the state, and those that clamped the actuator position.
#[derive(Debug, Default)]
struct Events {
    changed: usize,
    position_clamped: usize,
}

/// The snap acceleration through the importer with the command held at
/// `uact_mil` from the equilibrium holding it, the piston given
/// `kick_mil_s` of velocity: classical RK4 at the config's
/// substeps, `completed_integrator_step` after each step and the event
/// update when it asks for one; every sample's state against
/// `TruthEngine::advance`, bitwise.
fn replay_snap_accel(
    instance: &mut Instance,
    engine: &TruthEngine,
    cfg: &Config,
    (uact_mil, kick_mil_s): (f64, f64),
    what: &str,
) -> Events {
    let idx = state_indices(engine);
    let position = idx.iter().position(|i| *i == ACTUATOR + if idx.len() == N_TRUTH { 2 } else { 0 }).unwrap();
    let scenario = scenarios::built_in("snap-accel").unwrap();
    let inputs_at = |t: f64| EngineInputs {
        pla_pct: scenario.pla_pct.at(t),
        uact_mil,
        flight_load_mil: scenario.flight_load_mil.at(t),
    };
    let (ts, substeps) = (cfg.timing.sample_time_s, cfg.timing.engine_substeps);
    let core = trim::trim_core(scenario.pla_pct.at(0.0), &engine.degradation, &engine.fuel_control).unwrap();
    let mut want = engine.assemble_equilibrium(&core.state, uact_mil);
    assert_eq!(bits(&instance.get_continuous_states().unwrap()), bits(&fmu_state(&want, &idx)), "{what}: start state");
    if kick_mil_s != 0.0 {
        want[ACTUATOR + 3] = kick_mil_s; // hydraulic piston velocity
        instance.set_continuous_states(&fmu_state(&want, &idx)).unwrap();
    }
    let mut x = fmu_state(&want, &idx);
    let n = x.len();
    let mut events = Events::default();
    let samples = (scenario.duration_s / ts).round() as usize;
    for j in 0..samples {
        let t0 = j as f64 * ts;
        engine.advance(&mut want, t0, ts, substeps, inputs_at);
        // advance's arithmetic, with the FMU's derivatives and its step events
        let h = ts / substeps as f64;
        for k in 0..substeps {
            let t = t0 + k as f64 * h;
            let axpy = |x: &[f64], a: f64, d: &[f64]| -> Vec<f64> { (0..n).map(|i| x[i] + a * d[i]).collect() };
            let k1 = fmu_derivatives(instance, &x, t, &inputs_at(t));
            let k2 = fmu_derivatives(instance, &axpy(&x, 0.5 * h, &k1), t + 0.5 * h, &inputs_at(t + 0.5 * h));
            let k3 = fmu_derivatives(instance, &axpy(&x, 0.5 * h, &k2), t + 0.5 * h, &inputs_at(t + 0.5 * h));
            let k4 = fmu_derivatives(instance, &axpy(&x, h, &k3), t + h, &inputs_at(t + h));
            for i in 0..n {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            instance.set_time(t + h).unwrap();
            set_inputs(instance, &inputs_at(t + h));
            instance.set_continuous_states(&x).unwrap();
            if instance.completed_integrator_step().unwrap() {
                assert!(instance.event_update().unwrap(), "{what}: a step event that changes nothing at t = {}", t + h);
                let projected = instance.get_continuous_states().unwrap();
                events.changed += 1;
                if projected[position].to_bits() != x[position].to_bits() {
                    events.position_clamped += 1;
                }
                x = projected;
            }
        }
        assert_eq!(bits(&x), bits(&fmu_state(&want, &idx)), "{what}: state at t = {}", t0 + ts);
    }
    events
}

#[test]
fn rk4_with_step_events_through_the_importer_equals_advance_on_the_snap_acceleration() {
    let dir = scratch_dir("export-fmu-advance");
    // (config, FMI version, held command [mil], piston kick [mil/s], whether the hard stop is hit)
    let cases = [
        (HYDRAULIC, 2, 50.0, 0.0, false),
        (HYDRAULIC, 3, 50.0, 0.0, false),
        (HYDRAULIC, 2, 99.0, 3000.0, true),
        (HYDRAULIC, 3, 1.0, -3000.0, true),
        (THERMAL, 2, 50.0, 0.0, false),
        (THERMAL, 3, 50.0, 0.0, false),
    ];
    for (config, fmi, uact_mil, kick_mil_s, clamps) in cases {
        let cfg = Config::load(&workspace_root().join(config)).unwrap();
        let engine = mpcgen::plant::truth_engine(&cfg);
        let fmu = Fmu::open_in(export(config, fmi, &dir), &dir).unwrap();
        let mut instance = fmu.instantiate("advance").unwrap();
        instance.set_parameter("uact_start_mil", uact_mil).unwrap();
        instance.initialize(0.0).unwrap();
        let what = format!("{config} FMI {fmi}, command {uact_mil} mil, kick {kick_mil_s} mil/s");
        let events = replay_snap_accel(&mut instance, &engine, &cfg, (uact_mil, kick_mil_s), &what);
        eprintln!("{what}: {events:?}");
        // the snap runs into the fuel-ratio accel limit: step events happen and change the state
        assert!(events.changed > 0, "{what}: {events:?}");
        assert_eq!(
            events.position_clamped > 0,
            clamps,
            "{what}: the actuator hits its hard stop iff expected: {events:?}"
        );
    }
}

#[test]
fn a_rebuild_is_byte_identical_and_the_library_is_found_beside_the_executable() {
    let dir = scratch_dir("export-fmu-rebuild");
    for fmi in [2, 3] {
        let first = std::fs::read(export(HYDRAULIC, fmi, &dir)).unwrap();
        let again = std::fs::read(export(HYDRAULIC, fmi, &dir)).unwrap();
        assert!(first == again, "FMI {fmi}: a rebuild gives the same bytes");
        // without --library: the one beside the running executable (this test binary's
        // directory holds a copy of the library cargo built)
        let exe_dir = std::env::current_exe().unwrap().parent().unwrap().to_path_buf();
        assert!(exe_dir.join("libmpcgen_engine_fmu.so").is_file(), "cargo keeps a copy in {}", exe_dir.display());
        let out = dir.join(format!("beside-{fmi}.fmu"));
        let config = workspace_root().join(HYDRAULIC);
        let code = mpcgen(&[
            "export-fmu",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--fmi",
            &fmi.to_string(),
        ]);
        assert_eq!(code, 0);
        assert!(out.is_file());
    }
    // the FMI 2 and 3 archives differ (description) but carry the same library and config
    let (two, three) = (dir.join("transient-hydraulic-fmi2.fmu"), dir.join("transient-hydraulic-fmi3.fmu"));
    assert_ne!(std::fs::read(two).unwrap(), std::fs::read(three).unwrap());
}

#[test]
fn bad_uses_exit_2_and_write_nothing() {
    let dir = scratch_dir("export-fmu-bad");
    let config = workspace_root().join(HYDRAULIC);
    let out = dir.join("engine.fmu");
    let missing = dir.join("no-such-lib.so");
    let args = |config: &Path, library: &Path| {
        vec![
            "export-fmu".to_string(),
            config.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--library".into(),
            library.display().to_string(),
        ]
    };
    assert_eq!(mpcgen(&args(&config, &missing)), 2, "a missing library");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[horizon]\np = 20\nm = 30\n").unwrap();
    assert_eq!(mpcgen(&args(&bad, library())), 2, "a bad config");
    let mut fmi4 = args(&config, library());
    fmi4.extend(["--fmi".into(), "4".into()]);
    assert_eq!(mpcgen(&fmi4), 2, "FMI 4");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("bad.toml")], "nothing written");
}

#[test]
fn an_fmu_whose_config_was_swapped_refuses_to_instantiate_and_says_why() {
    let dir = scratch_dir("export-fmu-token");
    let fmu = Fmu::open_in(export(HYDRAULIC, 3, &dir), &dir).unwrap();
    // another shipped config where the exported one was: the token no longer matches
    let resources = fmu.unpacked_dir().join("resources/config.toml");
    std::fs::copy(workspace_root().join(THERMAL), &resources).unwrap();
    let err = fmu.instantiate("swapped").err().expect("instantiation fails");
    let text = err.to_string();
    assert!(
        text.contains("fmi3InstantiateModelExchange")
            && text.contains("resources/config.toml is not the config it was exported with"),
        "{text}"
    );
}

/// A Python venv with FMPy, cached under target/ across runs; None (after a
/// SKIP, which fails under CI=true) when python3, venv or the network is missing.
/// The tests that need it run on parallel threads: the first makes the venv
/// while the others wait (two `python3 -m venv` on one folder race: one
/// recreates it under the other's `pip`).
pub(crate) fn fmpy_python() -> Option<PathBuf> {
    static VENV: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match VENV.get_or_init(fmpy_venv) {
        Ok(python) => Some(python.clone()),
        Err(why) => {
            skip(why);
            None
        }
    }
}

/// The venv's python with FMPy, made if need be, or why it cannot be.
fn fmpy_venv() -> Result<PathBuf, String> {
    let venv = workspace_root().join("target").join("fmpy-venv");
    let python = venv.join("bin").join("python");
    let has_fmpy = |p: &Path| {
        Command::new(p)
            .args(["-c", "import fmpy, numpy; assert fmpy.__version__ == '0.3.32'"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if has_fmpy(&python) {
        return Ok(python);
    }
    let made = Command::new("python3").args(["-m", "venv"]).arg(&venv).output();
    if !made.as_ref().is_ok_and(|o| o.status.success()) {
        return Err(
            "python3 -m venv failed (apt-get install -y python3-venv): FMPy did not check the exported FMU".into()
        );
    }
    let pip = Command::new(venv.join("bin").join("pip")).args(["install", "-q", "fmpy==0.3.32"]).output();
    if !pip.as_ref().is_ok_and(|o| o.status.success()) || !has_fmpy(&python) {
        let why = pip.map(|o| String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("").to_string());
        return Err(format!("pip install fmpy==0.3.32 failed ({why:?}): FMPy did not check the exported FMU"));
    }
    Ok(python)
}

#[test]
fn fmpy_validates_both_versions_and_its_euler_run_matches_mpcgen_simulate() {
    let Some(python) = fmpy_python() else { return };
    let dir = scratch_dir("export-fmu-fmpy");
    let (two, three) = (export(HYDRAULIC, 2, &dir), export(HYDRAULIC, 3, &dir));
    let sim = dir.join("simulate");
    let config = workspace_root().join(HYDRAULIC);
    let code = mpcgen(&[
        "simulate",
        config.to_str().unwrap(),
        "--scenario",
        "snap-accel",
        "--controller",
        "none",
        "--uact",
        "50",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let script = workspace_root().join("tests/e2e/fmpy_check.py");
    let out = Command::new(&python)
        .arg(&script)
        .args([&two, &three, &sim.join("trajectory.csv")])
        .arg(EULER_STEP_S.to_string())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    eprintln!("FMPy: {report}");
    assert_eq!(report["validate_fmi2"], serde_json::json!([]), "fmpy.validation.validate_fmu, FMI 2");
    assert_eq!(report["validate_fmi3"], serde_json::json!([]), "fmpy.validation.validate_fmu, FMI 3");
    assert_eq!(report["samples"], 3001, "60 s at the 50 Hz of the trajectory");
    for (column, tolerance, range) in TOLERANCES {
        let err = report["max_abs_error"][column].as_f64().unwrap();
        let span = report["span"][column].as_f64().unwrap();
        assert!(err <= tolerance, "{column}: FMPy Euler vs mpcgen simulate differ by {err} > {tolerance}");
        // the run is the snap acceleration: the signal moves far more than the tolerance
        assert!(span >= range, "{column}: span {span} < {range}");
    }
}

/// FMPy's only fixed-step solver is explicit Euler, one step per output
/// interval; 0.5 ms (120 000 steps, ~6 s of Python).
const EULER_STEP_S: f64 = 5e-4;

/// `(column, max |FMPy − mpcgen simulate|, least span of the column)` over the
/// snap acceleration. The difference is the two integrators' own error:
/// Euler at 0.5 ms is first order, and RK4 at the config's 1 ms is too in the
/// 4 s the fuel ratio rides its accel limit (the projection and the
/// anti-windup switch make the right-hand side non-smooth there): mpcgen at
/// 1 ms and at 0.1 ms differ by 1.13 rpm, 0.13 K and 0.0078 mil. Measured
/// FMPy − mpcgen: 1.59 rpm, 0.285 K, 0.0113 mil (CSV rounding 5e-5..5e-6).
const TOLERANCES: [(&str, f64, f64); 3] = [("xn2_rpm", 2.5, 1500.0), ("t5_k", 0.5, 200.0), ("clr_mil", 0.02, 5.0)];
