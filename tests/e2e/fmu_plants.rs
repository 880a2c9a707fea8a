//! The second plant, a single-spool turbojet FMU (`tests/fmu-plants/turbojet.c`),
//! against truths written here from its documented equations: its variables
//! and start state, its derivatives and outputs off equilibrium, its
//! equilibria in closed form against the project's trim, its Jacobian's
//! eigenvalues against the time constants designed in, FMI 2.0 against 3.0
//! bit for bit, the pinch of a snap acceleration, the 100-state variant, and
//! the example config's roles against the FMU.

use mpcgen::plant::DesignModel;
use mpcgen::plant::fmu::{Causality, Fmu, Instance};
use mpcgen::plant::fmu_model::{FmuDesignModel, Roles};
use mpcgen_e2e::{scratch_dir, skip, turbojet_fmu, workspace_root};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The measured outputs, in the FMU's order.
const OUTPUTS: [&str; 5] = ["egt_k", "clr_mil", "n_rpm", "fuel_kg_s", "act_pos_mil"];

/// The FMUs, built once: `[fmi 2, fmi 3]` of the default 3-casing-node build and of the 100-state one.
struct Fixtures {
    small: [PathBuf; 2],
    large: [PathBuf; 2],
}

/// Casing nodes of the 100-state variant (speed + nodes + disk + actuator = 100).
const LARGE_CASE: usize = 97;

fn fixtures() -> Option<&'static Fixtures> {
    static FIXTURES: OnceLock<Option<Fixtures>> = OnceLock::new();
    FIXTURES
        .get_or_init(|| {
            let dir = scratch_dir("fmu_plants");
            let build = |n| [2, 3].map(|v| turbojet_fmu(&dir, v, n));
            match (build(3), build(LARGE_CASE)) {
                ([Ok(a), Ok(b)], [Ok(c), Ok(d)]) => Some(Fixtures { small: [a, b], large: [c, d] }),
                (mut small, _) => {
                    let why = small.iter_mut().find_map(|r| r.as_ref().err().cloned()).unwrap_or_default();
                    skip(&format!("the turbojet FMU was not checked: {why}"));
                    None
                }
            }
        })
        .as_ref()
}

/// Opens an FMU, unpacked into a fresh directory of its own for the test.
fn open(path: &Path, test: &str) -> Fmu {
    let scratch = scratch_dir(&format!("fmu_plants-{test}"));
    Fmu::open_in(path, &scratch).unwrap()
}

/// The parameters of the FMU, in `turbojet.c`'s order, at their documented defaults.
#[derive(Clone, Copy)]
struct Params {
    cold_clearance_mil: f64,
    act_tau_s: f64,
    centrifugal_growth_mil: f64,
    casing_growth_mil_per_k: f64,
    disk_growth_mil_per_k: f64,
}

const DEFAULTS: Params = Params {
    cold_clearance_mil: 75.0,
    act_tau_s: 3.0,
    centrifugal_growth_mil: 25.0,
    casing_growth_mil_per_k: 0.066,
    disk_growth_mil_per_k: 0.042,
};

const T_AMB_K: f64 = 288.15;
const N_MAX_RPM: f64 = 16000.0;
const N_IDLE_RPM: f64 = 9600.0;

/// The governor's speed demand at a lever position [rpm].
fn demand_rpm(pla_pct: f64) -> f64 {
    let q = (pla_pct - 20.0) / 80.0;
    N_IDLE_RPM + (N_MAX_RPM - N_IDLE_RPM) * q * (1.0 + q) / 2.0
}

/// The governor's and the disk's time constants at a speed [s]: 0.3 + 0.7 r (within 3e-11) and 40 + 40 r².
fn speed_and_disk_tau_s(n_rpm: f64) -> (f64, f64) {
    let r = (N_MAX_RPM - n_rpm) / (N_MAX_RPM - N_IDLE_RPM);
    let z = 80.0 * (0.25 + 0.7 * r);
    let softplus = if z > 0.0 { z + (-z).exp().ln_1p() } else { z.exp().ln_1p() } / 80.0;
    (0.05 + softplus, 40.0 + 40.0 * r * r)
}

/// The casing nodes' time constants [s]: 3 to 8 s along the chain.
fn casing_tau_s(n_case: usize) -> Vec<f64> {
    (0..n_case).map(|i| if n_case == 1 { 5.5 } else { 3.0 + 5.0 * i as f64 / (n_case - 1) as f64 }).collect()
}

/// The documented model: derivatives and outputs at a state, lever, command and load.
fn model(x: &[f64], pla_pct: f64, cmd_mil: f64, load_mil: f64, p: Params) -> (Vec<f64>, [f64; 5]) {
    let n_case = x.len() - 3;
    let n = x[0];
    let (tau_n, tau_d) = speed_and_disk_tau_s(n);
    let n_dot = (demand_rpm(pla_pct) - n) / tau_n;
    let s = n / N_MAX_RPM;
    let g = (n_dot / 20000.0).exp();
    let egt = T_AMB_K + 620.0 * s * s + 100.0 * (g - 1.0);
    let mut dx = vec![n_dot];
    let mut upstream = T_AMB_K + 0.8 * (egt - T_AMB_K);
    for (t, tau) in x[1..=n_case].iter().zip(casing_tau_s(n_case)) {
        dx.push((upstream - t) / tau);
        upstream = *t;
    }
    let weights: Vec<f64> = (0..n_case).map(|i| 0.5f64.powi(i as i32)).collect();
    let casing =
        x[1..=n_case].iter().zip(&weights).map(|(t, w)| w * (t - T_AMB_K)).sum::<f64>() / weights.iter().sum::<f64>();
    let (disk, act) = (x[n_case + 1], x[n_case + 2]);
    dx.push((T_AMB_K + 300.0 * s * s - disk) / tau_d);
    dx.push((cmd_mil - act) / p.act_tau_s);
    let clr = p.cold_clearance_mil + p.casing_growth_mil_per_k * casing
        - p.disk_growth_mil_per_k * (disk - T_AMB_K)
        - p.centrifugal_growth_mil * s * s
        - act
        - load_mil;
    (dx, [egt, clr, n, 0.55 * s * s * s * g, act])
}

/// The equilibrium in closed form: speed at demand, metals at their targets, actuator at its command.
fn equilibrium(n_case: usize, pla_pct: f64, cmd_mil: f64) -> Vec<f64> {
    let n = demand_rpm(pla_pct);
    let s2 = (n / N_MAX_RPM).powi(2);
    let mut x = vec![n];
    x.extend(std::iter::repeat_n(T_AMB_K + 0.8 * 620.0 * s2, n_case));
    x.extend([T_AMB_K + 300.0 * s2, cmd_mil]);
    x
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs().max(1.0)
}

/// Roles for the design model: the lever (driven in the FMU's own unit), the
/// actuator command and the measured outputs.
fn roles() -> Roles<'static> {
    static NAMES: OnceLock<Vec<String>> = OnceLock::new();
    Roles {
        command: "act_cmd_mil",
        lever: "pla_pct",
        lever_range: (0.0, 100.0),
        flight_load: None,
        outputs: NAMES.get_or_init(|| OUTPUTS.iter().map(|s| s.to_string()).collect()),
        append_command: false,
        parameters: &[],
        actuator: None,
    }
}

/// An instance in Continuous-Time Mode at its defaults.
fn running(fmu: &Fmu) -> Instance<'_> {
    let mut instance = fmu.instantiate("test").unwrap();
    instance.initialize(0.0).unwrap();
    instance
}

/// Derivatives and outputs through the importer.
fn evaluate(instance: &mut Instance, fmu: &Fmu, x: &[f64], inputs: [f64; 3]) -> (Vec<f64>, Vec<f64>) {
    instance.set_continuous_states(x).unwrap();
    for (name, value) in ["pla_pct", "act_cmd_mil", "load_mil"].into_iter().zip(inputs) {
        instance.set_input(name, value).unwrap();
    }
    let vrs: Vec<u32> =
        fmu.description().outputs.iter().map(|&i| fmu.description().variables[i].value_reference).collect();
    (instance.derivatives().unwrap(), instance.get_reals(&vrs).unwrap())
}

/// `check(fmi, model)` on the design model of the 3-node FMU of each FMI version.
fn for_each_design_model(test: &str, check: impl Fn(u8, &FmuDesignModel)) {
    let Some(fx) = fixtures() else { return };
    for (fmi, path) in [2, 3].into_iter().zip(&fx.small) {
        let fmu = open(path, &format!("{test}{fmi}"));
        check(fmi, &FmuDesignModel::new(&fmu, &roles()).unwrap());
    }
}

#[test]
fn the_turbojet_declares_its_own_states_inputs_and_outputs() {
    let Some(fx) = fixtures() else { return };
    for (fmi, path) in [2, 3].into_iter().zip(&fx.small) {
        let fmu = open(path, &format!("declares{fmi}"));
        let d = fmu.description();
        let names: Vec<&str> = fmu.states().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            ["spool_speed_rpm", "casing1_temp_k", "casing2_temp_k", "casing3_temp_k", "disk_temp_k", "shroud_pos_mil"],
            "FMI {fmi}"
        );
        let units: Vec<&str> = fmu.states().map(|v| v.unit.as_deref().unwrap()).collect();
        assert_eq!(units, ["rpm", "K", "K", "K", "K", "mil"]);
        let derivatives: Vec<&str> = d.states.iter().map(|s| d.variables[s.derivative].name.as_str()).collect();
        assert_eq!(derivatives[0], "der(spool_speed_rpm)");
        assert_eq!(derivatives[5], "der(shroud_pos_mil)");
        let outputs: Vec<(&str, &str)> = d
            .outputs
            .iter()
            .map(|&i| (d.variables[i].name.as_str(), d.variables[i].unit.as_deref().unwrap()))
            .collect();
        assert_eq!(
            outputs,
            [("egt_k", "K"), ("clr_mil", "mil"), ("n_rpm", "rpm"), ("fuel_kg_s", "kg/s"), ("act_pos_mil", "mil")]
        );
        for (name, start) in [("pla_pct", 20.0), ("act_cmd_mil", 50.0), ("load_mil", 0.0)] {
            assert_eq!(fmu.variable_by_name(name, Causality::Input).unwrap().start, Some(start), "{name}");
        }
        let cold = fmu.variable_by_name("cold_clearance_mil", Causality::Parameter).unwrap();
        assert_eq!(cold.start, Some(DEFAULTS.cold_clearance_mil));
        // nothing named as the built-in engine names its variables
        for builtin in ["xn2_rpm", "wf_kg_s", "t5_k", "xact_mil", "uact_mil", "pla"] {
            assert!(d.variables.iter().all(|v| v.name != builtin), "{builtin}");
        }
        // the start state, as declared and as the instance holds it, is the closed-form idle equilibrium
        let idle = equilibrium(3, 20.0, 50.0);
        let declared: Vec<f64> = fmu.states().map(|v| v.start.unwrap()).collect();
        assert_eq!(running(&fmu).get_continuous_states().unwrap(), declared);
        assert!(declared.iter().zip(&idle).all(|(a, b)| close(*a, *b, 1e-12)), "{declared:?} vs {idle:?}");
    }
}

#[test]
fn derivatives_and_outputs_equal_the_documented_equations_off_equilibrium() {
    let Some(fx) = fixtures() else { return };
    let fmu = open(&fx.small[0], "equations");
    let mut checked = 0;
    for params in [DEFAULTS, Params { cold_clearance_mil: 60.0, act_tau_s: 2.2, ..DEFAULTS }] {
        let mut instance = fmu.instantiate("test").unwrap();
        for (name, value) in [("cold_clearance_mil", params.cold_clearance_mil), ("act_tau_s", params.act_tau_s)] {
            instance.set_parameter(name, value).unwrap();
        }
        instance.initialize(0.0).unwrap();
        let states = [
            [9600.0, 466.71, 466.71, 466.71, 396.15, 50.0],
            [12500.0, 700.0, 520.0, 410.0, 350.0, 12.5],
            [15800.0, 300.0, 650.0, 800.0, 600.0, 95.0],
        ];
        for x in states {
            for inputs in [[20.0, 50.0, 0.0], [63.0, 0.0, 4.5], [100.0, 100.0, -3.0]] {
                let (dx, y) = evaluate(&mut instance, &fmu, &x, inputs);
                let (want_dx, want_y) = model(&x, inputs[0], inputs[1], inputs[2], params);
                assert!(
                    dx.iter().zip(&want_dx).all(|(a, b)| close(*a, *b, 1e-13)),
                    "x {x:?} {inputs:?}: {dx:?} vs {want_dx:?}"
                );
                assert!(
                    y.iter().zip(&want_y).all(|(a, b)| close(*a, *b, 1e-13)),
                    "x {x:?} {inputs:?}: {y:?} vs {want_y:?}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 18);
}

#[test]
fn both_fmi_versions_give_bitwise_equal_derivatives_and_outputs() {
    let Some(fx) = fixtures() else { return };
    for (paths, n_case) in [(&fx.small, 3), (&fx.large, LARGE_CASE)] {
        let [f2, f3] = [0, 1].map(|i| open(&paths[i], &format!("bitwise{i}-{n_case}")));
        let (mut i2, mut i3) = (running(&f2), running(&f3));
        for (k, pla) in [20.0, 47.5, 100.0].into_iter().enumerate() {
            // a state off equilibrium: every casing node its own temperature
            let mut x = equilibrium(n_case, pla, 40.0);
            x[0] *= 0.97;
            for (i, t) in x[1..=n_case].iter_mut().enumerate() {
                *t += 3.0 * i as f64 - 10.0 * k as f64;
            }
            let inputs = [pla, 60.0, 1.5];
            let (a, b) = (evaluate(&mut i2, &f2, &x, inputs), evaluate(&mut i3, &f3, &x, inputs));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&a.0), bits(&a.1)), (bits(&b.0), bits(&b.1)), "{n_case} casing nodes, PLA {pla}");
            assert_eq!(a.0.len(), n_case + 3);
        }
    }
}

#[test]
fn the_trim_equals_the_closed_form_equilibrium_across_the_lever_range() {
    for_each_design_model("trim", |fmi, model| {
        let start = equilibrium(3, 20.0, 50.0);
        for pla in [20.0, 33.0, 50.0, 62.5, 80.0, 100.0] {
            for cmd in [10.0, 50.0, 85.0] {
                let want = equilibrium(3, pla, cmd);
                for eq in [
                    model.equilibrium(pla, cmd).unwrap(),
                    mpcgen::plant::trim::equilibrium_newton(model, pla, cmd, &start).unwrap(),
                ] {
                    assert!(
                        eq.state.iter().zip(&want).all(|(a, b)| close(*a, *b, 1e-9)),
                        "FMI {fmi} PLA {pla} cmd {cmd}: {:?} vs {want:?}",
                        eq.state
                    );
                    assert!(eq.residual <= 1e-9);
                }
                // the outputs there: the steady clearance in closed form
                let s2 = (demand_rpm(pla) / N_MAX_RPM).powi(2);
                let p = DEFAULTS;
                let clr = p.cold_clearance_mil
                    + (p.casing_growth_mil_per_k * 496.0 - p.disk_growth_mil_per_k * 300.0) * s2
                    - p.centrifugal_growth_mil * s2
                    - cmd;
                let y = model.outputs(&want, cmd, pla);
                assert!(close(y[1], clr, 1e-12) && close(y[0], T_AMB_K + 620.0 * s2, 1e-12), "{y:?}");
            }
        }
        assert!(model.take_error().is_none());
    });
}

/// Eigenvalues of a square matrix, real parts sorted (and the largest imaginary part).
fn eigenvalues(a: &nalgebra::DMatrix<f64>) -> (Vec<f64>, f64) {
    let lambda = a.clone().complex_eigenvalues();
    let mut re: Vec<f64> = lambda.iter().map(|l| l.re).collect();
    re.sort_by(f64::total_cmp);
    (re, lambda.iter().map(|l| l.im.abs()).fold(0.0, f64::max))
}

#[test]
fn the_jacobian_has_the_designed_time_constants_and_lever_gain() {
    for_each_design_model("jacobian", |fmi, model| {
        let mut lever_gains = vec![];
        // by hand: n = demand(PLA), r = (16000 - n)/6400, tau_n = 0.3 + 0.7 r, tau_d = 40 + 40 r²
        for (pla, tau_n, tau_d) in [(20.0, 1.0, 80.0), (60.0, 0.7375, 55.625), (100.0, 0.3, 40.0)] {
            let eq = model.equilibrium(pla, 50.0).unwrap();
            let [a, b1, b2, c, ..] = mpcgen::design::linearize::jacobians(model, &eq.state, 50.0, pla, 1e-6);
            let (got, imag) = eigenvalues(&a);
            let mut want: Vec<f64> =
                [tau_n, 3.0, 5.5, 8.0, tau_d, DEFAULTS.act_tau_s].iter().map(|t| -1.0 / t).collect();
            want.sort_by(f64::total_cmp);
            assert!(imag <= 1e-9, "FMI {fmi} PLA {pla}: real modes, {imag}");
            assert!(
                got.iter().zip(&want).all(|(g, w)| (g - w).abs() <= 1e-6 * w.abs()),
                "FMI {fmi} PLA {pla}: {got:?} vs {want:?}"
            );
            // the command moves only the actuator, 1/tau per mil; the clearance falls 1 mil per mil of shroud
            assert!(close(b1[(5, 0)], 1.0 / 3.0, 1e-7) && (0..5).all(|i| b1[(i, 0)] == 0.0), "{b1}");
            assert!(close(c[(1, 5)], -1.0, 1e-7), "{c}");
            // the lever gain on speed: d demand / d PLA / tau_n = 80 (0.5 + q) / tau_n rpm/s per %
            let q = (pla - 20.0) / 80.0;
            assert!(close(b2[(0, 0)], 80.0 * (0.5 + q) / tau_n, 1e-6), "PLA {pla}: {}", b2[(0, 0)]);
            lever_gains.push(b2[(0, 0)]);
        }
        assert!(
            lever_gains[2] > 9.0 * lever_gains[0],
            "the linearisation varies over the lever range: {lever_gains:?}"
        );
    });
}

/// One classical RK4 step of `f` over `h`.
fn rk4(f: &mut dyn FnMut(&[f64]) -> Vec<f64>, x: &[f64], h: f64) -> Vec<f64> {
    let at = |x: &[f64], k: &[f64], s: f64| x.iter().zip(k).map(|(x, k)| x + s * k).collect::<Vec<_>>();
    let k1 = f(x);
    let k2 = f(&at(x, &k1, h / 2.0));
    let k3 = f(&at(x, &k2, h / 2.0));
    let k4 = f(&at(x, &k3, h));
    (0..x.len()).map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect()
}

/// The clearance after a snap acceleration from idle with the command held at 50 mil: (time [s], clr [mil]) every 10 ms.
fn snap_acceleration(fmu: &Fmu, n_case: usize, duration_s: f64) -> Vec<(f64, f64)> {
    let mut instance = running(fmu);
    let inputs = [100.0, 50.0, 0.0];
    let (h, mut x) = (0.01, equilibrium(n_case, 20.0, 50.0));
    let mut out = vec![(0.0, evaluate(&mut instance, fmu, &x, [20.0, 50.0, 0.0]).1[1])];
    for step in 1..=(duration_s / h).round() as usize {
        x = rk4(&mut |x| evaluate(&mut instance, fmu, x, inputs).0, &x, h);
        out.push((step as f64 * h, evaluate(&mut instance, fmu, &x, inputs).1[1]));
    }
    out
}

#[test]
fn a_snap_acceleration_pinches_the_clearance_then_the_casing_opens_it() {
    let Some(fx) = fixtures() else { return };
    for (paths, n_case) in [(&fx.small, 3), (&fx.large, LARGE_CASE)] {
        let fmu = open(&paths[1], &format!("pinch{n_case}"));
        let run = snap_acceleration(&fmu, n_case, 60.0);
        let idle = run[0].1;
        let steady = model(&equilibrium(n_case, 100.0, 50.0), 100.0, 50.0, 0.0, DEFAULTS).1[1];
        let at_least = |a: (f64, f64), b: &(f64, f64)| if b.1 < a.1 { *b } else { a };
        let pinch = run.iter().fold((0.0, f64::INFINITY), at_least);
        let peak = run.iter().fold((0.0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { *b } else { a });
        let report = format!(
            "{n_case} nodes: idle {idle:.2} mil, pinch {:.2} mil at {:.2} s, peak {:.2} mil at {:.1} s, steady {steady:.2} mil",
            pinch.1, pinch.0, peak.1, peak.0
        );
        eprintln!("{report}");
        // the blades close the gap within ~1 s, by more than 10 mil, below the 15 mil limit at the 50 mil command
        assert!(pinch.0 > 0.5 && pinch.0 < 2.5 && idle - pinch.1 > 10.0 && pinch.1 < 15.0, "{report}");
        // the casing then opens it past where the disk brings it back
        assert!(peak.0 > 10.0 && peak.0 < 40.0 && peak.1 > steady + 2.0, "{report}");
        assert!(run.last().unwrap().1 < peak.1 - 1.0, "the disk closes it again: {report}");
    }
}

#[test]
fn the_100_state_variant_opens_with_100_states_trims_and_keeps_its_time_constants() {
    let Some(fx) = fixtures() else { return };
    for (fmi, path) in [2, 3].into_iter().zip(&fx.large) {
        let fmu = open(path, &format!("large{fmi}"));
        assert_eq!(fmu.description().number_of_continuous_states(), 100);
        let names: Vec<&str> = fmu.states().map(|v| v.name.as_str()).collect();
        assert_eq!(
            (names[0], names[1], names[97], names[98], names[99]),
            ("spool_speed_rpm", "casing1_temp_k", "casing97_temp_k", "disk_temp_k", "shroud_pos_mil")
        );
        let model = FmuDesignModel::new(&fmu, &roles()).unwrap();
        let (pla, cmd) = (62.5, 35.0);
        let eq = model.equilibrium(pla, cmd).unwrap();
        let want = equilibrium(LARGE_CASE, pla, cmd);
        assert!(eq.state.iter().zip(&want).all(|(a, b)| close(*a, *b, 1e-9)), "FMI {fmi}: {:?}", eq.state);
        // the Jacobian is lower triangular (speed drives the metals, each node the next), so its eigenvalues are
        // its diagonal: a chain of 97 close eigenvalues is too non-normal to check any other way
        let [a, ..] = mpcgen::design::linearize::jacobians(&model, &eq.state, cmd, pla, 1e-6);
        let (tau_n, tau_d) = speed_and_disk_tau_s(demand_rpm(pla));
        let mut taus = vec![tau_n];
        taus.extend(casing_tau_s(LARGE_CASE));
        taus.extend([tau_d, DEFAULTS.act_tau_s]);
        for i in 0..100 {
            assert!((a[(i, i)] + 1.0 / taus[i]).abs() <= 1e-6 / taus[i], "FMI {fmi}: A[{i}][{i}] = {}", a[(i, i)]);
            assert!((i + 1..100).all(|j| a[(i, j)] == 0.0), "FMI {fmi}: row {i} above the diagonal");
        }
    }
}

#[test]
fn the_example_config_names_variables_the_fmu_has() {
    let Some(fx) = fixtures() else { return };
    let path = workspace_root().join("tests/fmu-plants/turbojet.toml");
    let config: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    let plant = config["plant"].as_table().unwrap();
    let fmu = open(&fx.small[0], "config");
    assert_eq!(plant["path"].as_str(), Some("turbojet.fmu"));
    for role in ["command", "lever", "flight_load"] {
        fmu.variable_by_name(plant[role].as_str().unwrap(), Causality::Input).unwrap();
    }
    for role in ["clearance", "schedule"] {
        fmu.variable_by_name(plant[role].as_str().unwrap(), Causality::Output).unwrap();
    }
    for (name, _) in plant["parameters"].as_table().unwrap() {
        fmu.variable_by_name(name, Causality::Parameter).unwrap();
    }
    let outputs: Vec<(&str, &str)> = plant["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["name"].as_str().unwrap(), o["unit"].as_str().unwrap()))
        .collect();
    for (name, unit) in &outputs {
        assert_eq!(fmu.variable_by_name(name, Causality::Output).unwrap().unit.as_deref(), Some(*unit), "{name}");
    }
    assert_eq!(outputs.iter().map(|o| o.0).collect::<Vec<_>>(), OUTPUTS);
    assert_eq!((plant["lever_min"].as_float(), plant["lever_max"].as_float()), (Some(20.0), Some(100.0)));
    // the pinch at the config's cold clearance and the 50 mil command crosses its limit from above its set point
    let constraints = config["constraints"].as_table().unwrap();
    let (limit, setpoint) = (
        constraints["clearance_limit_mil"].as_float().unwrap(),
        constraints["clearance_setpoint_mil"].as_float().unwrap(),
    );
    let cold = plant["parameters"]["cold_clearance_mil"].as_float().unwrap();
    let shift = cold - DEFAULTS.cold_clearance_mil;
    let run = snap_acceleration(&open(&fx.small[1], "config-pinch"), 3, 5.0);
    let pinch = run.iter().map(|r| r.1).fold(f64::INFINITY, f64::min) + shift;
    assert!(
        run[0].1 + shift > setpoint && setpoint >= limit && pinch < limit,
        "idle {}, pinch {pinch}",
        run[0].1 + shift
    );
}
