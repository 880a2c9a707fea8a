//! The FMU importer against two FMUs written here in C (FMI 2.0 and 3.0
//! Model Exchange, `tests/fmu-fixtures/spring.c`) of a model whose
//! derivatives and outputs are known in closed form, and against every kind
//! of bad FMU it must refuse.

use mpcgen::plant::fmu::{Causality, FmiVersion, Fmu, FmuError, Instance, Reason, ValueType, Variability};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The analytic model of `spring.c`: derivatives and outputs.
fn model(x: [f64; 2], u: f64, tau_s: f64, gain: f64) -> ([f64; 2], [f64; 2]) {
    let dx = [x[1], (gain * u - x[0] - tau_s * x[1]) / (tau_s * tau_s)];
    (dx, [x[0], x[0] + tau_s * x[1]])
}

/// The compiled fixtures: per FMI version, the full library and one without its derivatives function.
struct Libraries {
    dir: PathBuf,
}

impl Libraries {
    fn get(&self, version: u8, omit_derivatives: bool) -> PathBuf {
        self.dir.join(format!("spring{version}{}.so", if omit_derivatives { "-omit" } else { "" }))
    }
}

/// Compiles the fixtures once; `None` (after `SKIP:`) without a C compiler, a panic on CI.
fn libraries() -> Option<&'static Libraries> {
    static LIBS: OnceLock<Option<Libraries>> = OnceLock::new();
    LIBS.get_or_init(|| {
        if Command::new("cc").arg("--version").output().is_err() {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI must have a C compiler (cc) for the FMU fixtures"
            );
            eprintln!("SKIP: no C compiler (cc) to build the FMU fixtures");
            return None;
        }
        let dir = super::scratch("fmu_import", "libraries");
        let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu-fixtures/spring.c");
        for version in [2u8, 3] {
            for omit in [false, true] {
                let libs = Libraries { dir: dir.clone() };
                let mut cc = Command::new("cc");
                cc.args(["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-shared", "-fPIC", "-O1"])
                    .arg(format!("-DFMI_VERSION={version}"));
                if omit {
                    cc.arg("-DOMIT_DERIVATIVES");
                }
                let out = cc.arg("-o").arg(libs.get(version, omit)).arg(&source).arg("-lm").output().expect("cc runs");
                assert!(out.status.success(), "the fixture compiles: {}", String::from_utf8_lossy(&out.stderr));
            }
        }
        Some(Libraries { dir })
    })
    .as_ref()
}

/// What to change in a fixture's model description.
#[derive(Clone, Copy, Default)]
struct Xml<'a> {
    version: Option<&'a str>,
    co_simulation_only: bool,
    truncated: bool,
}

/// A real variable of the fixture: name, value reference, causality, variability, unit, start, the state it is the derivative of.
type Row = (&'static str, u32, &'static str, &'static str, &'static str, Option<&'static str>, Option<u32>);

/// The fixture's `modelDescription.xml`.
fn description(fmi: u8, xml: Xml) -> String {
    let version = xml.version.unwrap_or(if fmi == 2 { "2.0" } else { "3.0" });
    let interface = if xml.co_simulation_only {
        format!(r#"<CoSimulation modelIdentifier="spring{fmi}"/>"#)
    } else {
        format!(r#"<ModelExchange modelIdentifier="spring{fmi}"/>"#)
    };
    let reals: [Row; 9] = [
        ("x_pos_mm", 0, "local", "continuous", "mm", Some("0"), None),
        ("x_vel_mm_per_s", 1, "local", "continuous", "mm/s", Some("0"), None),
        ("der(x_pos_mm)", 2, "local", "continuous", "mm/s", None, Some(0)),
        ("der(x_vel_mm_per_s)", 3, "local", "continuous", "mm/s2", None, Some(1)),
        ("tau_s", 4, "parameter", "fixed", "s", Some("0.5"), None),
        ("gain", 5, "parameter", "fixed", "", Some("2"), None),
        ("u_cmd_mm", 6, "input", "continuous", "mm", Some("0"), None),
        ("y_pos_mm", 7, "output", "continuous", "mm", None, None),
        ("y_lead_mm", 8, "output", "continuous", "mm", None, None),
    ];
    let mut body = String::new();
    for (name, vr, causality, variability, unit, start, derivative) in reals {
        let unit = if unit.is_empty() { String::new() } else { format!(r#" unit="{unit}""#) };
        let start = start.map(|s| format!(r#" start="{s}""#)).unwrap_or_default();
        body += &if fmi == 2 {
            // FMI 2: `derivative` is the state's 1-based index, the states are variables 1 and 2
            let derivative = derivative.map(|d| format!(r#" derivative="{}""#, d + 1)).unwrap_or_default();
            format!(
                "    <ScalarVariable name=\"{name}\" valueReference=\"{vr}\" causality=\"{causality}\" variability=\"{variability}\">\n      <Real{unit}{start}{derivative}/>\n    </ScalarVariable>\n"
            )
        } else {
            // FMI 3: `derivative` is the state's value reference
            let derivative = derivative.map(|d| format!(r#" derivative="{d}""#)).unwrap_or_default();
            format!(
                "    <Float64 name=\"{name}\" valueReference=\"{vr}\" causality=\"{causality}\" variability=\"{variability}\"{unit}{start}{derivative}/>\n"
            )
        };
    }
    body += &if fmi == 2 {
        "    <ScalarVariable name=\"mode\" valueReference=\"9\" causality=\"input\" variability=\"discrete\"><Integer start=\"1\"/></ScalarVariable>\n".to_string()
    } else {
        "    <Int32 name=\"mode\" valueReference=\"9\" causality=\"input\" variability=\"discrete\" start=\"1\"/>\n"
            .to_string()
    };
    let (token, structure) = if fmi == 2 {
        (
            r#"guid="{spring-fmi2}""#,
            "    <Outputs><Unknown index=\"8\"/><Unknown index=\"9\"/></Outputs>\n    <Derivatives><Unknown index=\"3\"/><Unknown index=\"4\"/></Derivatives>\n",
        )
    } else {
        (
            r#"instantiationToken="{spring-fmi3}""#,
            "    <Output valueReference=\"7\"/>\n    <Output valueReference=\"8\"/>\n    <ContinuousStateDerivative valueReference=\"2\"/>\n    <ContinuousStateDerivative valueReference=\"3\"/>\n",
        )
    };
    let text = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"{version}\" modelName=\"Spring\" {token}>\n  {interface}\n  <ModelVariables>\n{body}  </ModelVariables>\n  <ModelStructure>\n{structure}  </ModelStructure>\n</fmiModelDescription>\n"
    );
    if xml.truncated { text[..text.len() / 2].to_string() } else { text }
}

/// The binaries folder of this platform for a version (the tests run on x86-64 Linux CI).
fn platform_folder(fmi: u8) -> &'static str {
    if fmi == 2 { "linux64" } else { "x86_64-linux" }
}

/// Writes a zip (deflated) with the given entries.
fn zip(path: &Path, entries: &[(String, Vec<u8>)]) {
    let mut writer = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        writer.start_file(name.as_str(), options).unwrap();
        writer.write_all(bytes).unwrap();
    }
    writer.finish().unwrap();
}

/// A well-formed fixture FMU of version `fmi` at `dir/name.fmu`.
fn good_fmu(libs: &Libraries, dir: &Path, fmi: u8) -> PathBuf {
    let path = dir.join(format!("spring{fmi}.fmu"));
    let binary = format!("binaries/{}/spring{fmi}.so", platform_folder(fmi));
    zip(
        &path,
        &[
            ("modelDescription.xml".into(), description(fmi, Xml::default()).into_bytes()),
            (binary, std::fs::read(libs.get(fmi, false)).unwrap()),
        ],
    );
    path
}

/// A fresh test directory with an empty `scratch/` for the unpacked FMUs.
fn test_dir(name: &str) -> (PathBuf, PathBuf) {
    let dir = super::scratch("fmu_import", name);
    let scratch = dir.join("scratch");
    std::fs::create_dir(&scratch).unwrap();
    (dir, scratch)
}

fn is_empty(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().next().is_none()
}

#[test]
fn variables_states_and_units_parse_for_both_versions() {
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("parse{fmi}"));
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        let d = fmu.description();
        assert_eq!(d.fmi_version, if fmi == 2 { FmiVersion::Fmi2 } else { FmiVersion::Fmi3 });
        assert_eq!(d.model_name, "Spring");
        assert_eq!(d.model_identifier, format!("spring{fmi}"));
        assert_eq!(d.token, format!("{{spring-fmi{fmi}}}"));
        assert_eq!(d.variables.len(), 10);
        assert_eq!(d.number_of_continuous_states(), 2);
        let pairs: Vec<(&str, &str)> = d
            .states
            .iter()
            .map(|s| (d.variables[s.state].name.as_str(), d.variables[s.derivative].name.as_str()))
            .collect();
        assert_eq!(pairs, [("x_pos_mm", "der(x_pos_mm)"), ("x_vel_mm_per_s", "der(x_vel_mm_per_s)")]);
        let outputs: Vec<&str> = d.outputs.iter().map(|&i| d.variables[i].name.as_str()).collect();
        assert_eq!(outputs, ["y_pos_mm", "y_lead_mm"]);
        let tau = fmu.variable_by_name("tau_s", Causality::Parameter).unwrap();
        assert_eq!(
            (tau.value_reference, tau.unit.as_deref(), tau.start, tau.variability),
            (4, Some("s"), Some(0.5), Variability::Fixed)
        );
        let gain = fmu.variable_by_name("gain", Causality::Parameter).unwrap();
        assert_eq!((gain.unit.as_deref(), gain.start), (None, Some(2.0)));
        let u = fmu.variable_by_name("u_cmd_mm", Causality::Input).unwrap();
        assert_eq!((u.value_reference, u.unit.as_deref(), u.value_type.clone()), (6, Some("mm"), ValueType::Real));
        let units: Vec<Option<&str>> = fmu.states().map(|v| v.unit.as_deref()).collect();
        assert_eq!(units, [Some("mm"), Some("mm/s")]);
        assert_eq!(fmu.variable_by_reference(3).unwrap().unit.as_deref(), Some("mm/s2"));
        let mode = fmu.variable_by_reference(9).unwrap();
        assert_eq!(mode.value_type, ValueType::Other(if fmi == 2 { "Integer" } else { "Int32" }.into()));
        // the unpacked FMU goes with the Fmu
        let unpacked = fmu.unpacked_dir().to_path_buf();
        assert!(unpacked.join("modelDescription.xml").is_file());
        drop(fmu);
        assert!(!unpacked.exists() && is_empty(&scratch), "the unpacked FMU is removed on drop");
    }
}

/// An initialised instance in Continuous-Time Mode with the parameters set.
fn running<'a>(fmu: &'a Fmu, tau_s: f64, gain: f64) -> Instance<'a> {
    let mut instance = fmu.instantiate("test").unwrap();
    instance.set_parameter("tau_s", tau_s).unwrap();
    instance.set_parameter("gain", gain).unwrap();
    instance.initialize(0.0).unwrap();
    instance
}

/// Derivatives and outputs through the importer at a state and input.
fn evaluate(instance: &mut Instance, t_s: f64, x: [f64; 2], u: f64) -> ([f64; 2], [f64; 2]) {
    instance.set_time(t_s).unwrap();
    instance.set_continuous_states(&x).unwrap();
    instance.set_input("u_cmd_mm", u).unwrap();
    let dx = instance.derivatives().unwrap();
    let y = instance.get_reals(&[7, 8]).unwrap();
    ([dx[0], dx[1]], [y[0], y[1]])
}

#[test]
fn derivatives_and_outputs_equal_the_analytic_model() {
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("eval{fmi}"));
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        let mut checked = 0;
        for (tau_s, gain) in [(0.5, 2.0), (0.13, -1.7), (3.0, 0.25)] {
            let mut instance = running(&fmu, tau_s, gain);
            for x in [[0.0, 0.0], [1.25, -0.5], [-3.7, 12.0], [1e-3, 4e2]] {
                for u in [0.0, 0.8, -2.5] {
                    let got = evaluate(&mut instance, 0.1 * checked as f64, x, u);
                    let want = model(x, u, tau_s, gain);
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs().max(1.0);
                    assert!(
                        (0..2).all(|i| close(got.0[i], want.0[i]) && close(got.1[i], want.1[i])),
                        "FMI {fmi} at x {x:?}, u {u}, tau {tau_s}, gain {gain}: {got:?} vs {want:?}"
                    );
                    checked += 1;
                }
            }
            assert_eq!(instance.get_continuous_states().unwrap(), [1e-3, 4e2], "the states read back as set");
        }
        assert_eq!(checked, 36);
    }
}

/// One classical RK4 step of `f` from `x` at `t` over `h`.
fn rk4(mut f: impl FnMut(f64, [f64; 2]) -> [f64; 2], t: f64, x: [f64; 2], h: f64) -> [f64; 2] {
    let add = |x: [f64; 2], k: [f64; 2], s: f64| [x[0] + s * k[0], x[1] + s * k[1]];
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, add(x, k1, h / 2.0));
    let k3 = f(t + h / 2.0, add(x, k2, h / 2.0));
    let k4 = f(t + h, add(x, k3, h));
    [0, 1].map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[test]
fn rk4_through_the_importer_equals_rk4_on_the_analytic_model() {
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("rk4_{fmi}"));
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        let (tau_s, gain, h) = (0.4, 1.5, 0.01);
        let mut instance = running(&fmu, tau_s, gain);
        let (mut x_fmu, mut x_ref) = ([0.2, -0.1], [0.2, -0.1]);
        for step in 0..200 {
            let t = step as f64 * h;
            let u = if t < 1.0 { 1.0 } else { -0.5 };
            x_fmu = rk4(|t, x| evaluate(&mut instance, t, x, u).0, t, x_fmu, h);
            x_ref = rk4(|_, x| model(x, u, tau_s, gain).0, t, x_ref, h);
        }
        let worst = (0..2).map(|i| (x_fmu[i] - x_ref[i]).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-15, "FMI {fmi}: after 200 steps {x_fmu:?} vs {x_ref:?}");
        assert!((x_ref[0] - 0.2).abs() > 0.1, "the trajectory moved: {x_ref:?}");
    }
}

#[test]
fn an_fmu_without_step_event_functions_loads_and_says_so_when_a_master_needs_them() {
    // the fixture exports what a trim needs but not fmi*CompletedIntegratorStep / fmi*EnterEventMode
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("step_events_{fmi}"));
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        let mut instance = running(&fmu, 0.4, 1.5);
        for r in [reason(instance.completed_integrator_step()), reason(instance.event_update())] {
            match r {
                Reason::MissingSymbol { library, symbol } => {
                    assert!(library.starts_with("binaries/"), "{library}");
                    assert!(symbol.starts_with(&format!("fmi{fmi}")), "{symbol}");
                }
                other => panic!("FMI {fmi}: {other:?}"),
            }
        }
    }
}

/// The reason of an error that must be there.
fn reason<T>(result: Result<T, FmuError>) -> Reason {
    match result {
        Ok(_) => panic!("an error was expected"),
        Err(e) => e.reason,
    }
}

/// The error of opening `path`, after checking nothing is left in `scratch`.
fn open_error(path: &Path, scratch: &Path) -> FmuError {
    let result = Fmu::open_in(path, scratch);
    assert!(is_empty(scratch), "nothing is left unpacked after a failed open");
    match result {
        Ok(_) => panic!("{} opened", path.display()),
        Err(e) => {
            assert_eq!(e.fmu, path, "the error names the FMU");
            assert!(e.to_string().starts_with(&path.display().to_string()), "the message starts with the file: {e}");
            e
        }
    }
}

#[test]
fn every_bad_fmu_is_refused_with_its_reason() {
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("bad{fmi}"));
        let xml = |x: Xml| ("modelDescription.xml".to_string(), description(fmi, x).into_bytes());
        let binary = || {
            (format!("binaries/{}/spring{fmi}.so", platform_folder(fmi)), std::fs::read(libs.get(fmi, false)).unwrap())
        };
        let write = |name: &str, entries: &[(String, Vec<u8>)]| {
            let path = dir.join(format!("{name}.fmu"));
            zip(&path, entries);
            path
        };

        let missing = dir.join("missing.fmu");
        assert!(matches!(open_error(&missing, &scratch).reason, Reason::Unreadable(_)));

        let not_zip = dir.join("text.fmu");
        std::fs::write(&not_zip, "this is not a zip").unwrap();
        let e = open_error(&not_zip, &scratch);
        assert!(matches!(e.reason, Reason::NotZip(_)) && e.to_string().contains("not a zip archive"), "{e}");

        let e = open_error(&write("no_xml", &[binary()]), &scratch);
        assert!(matches!(e.reason, Reason::NoDescription), "{e}");

        // cut short: the position is where the text stops
        let cut = description(fmi, Xml { truncated: true, ..Xml::default() });
        let e = open_error(&write("truncated", &[xml(Xml { truncated: true, ..Xml::default() }), binary()]), &scratch);
        let end = (cut.lines().count() as u32, cut.lines().last().unwrap().chars().count() as u32 + 1);
        assert!(
            matches!(e.reason, Reason::Malformed { line, column, .. } if (line, column) == end),
            "{e}, expected {end:?}"
        );
        assert!(e.to_string().contains(&format!("modelDescription.xml:{}:{}", end.0, end.1)), "{e}");
        // a mismatched end tag: the line of the tag
        let good = description(fmi, Xml::default());
        let broken = good.replace("</ModelVariables>", "</ModelVariable>");
        let line = good.lines().position(|l| l.contains("</ModelVariables>")).unwrap() as u32 + 1;
        let e = open_error(
            &write("mismatched", &[("modelDescription.xml".into(), broken.into_bytes()), binary()]),
            &scratch,
        );
        assert!(matches!(e.reason, Reason::Malformed { line: l, .. } if l == line), "{e}, expected line {line}");
        // a state derivative whose state does not exist
        let orphan = if fmi == 2 {
            good.replace(r#"derivative="2""#, r#"derivative="42""#)
        } else {
            good.replace(r#"derivative="1""#, r#"derivative="42""#)
        };
        let e =
            open_error(&write("orphan", &[("modelDescription.xml".into(), orphan.into_bytes()), binary()]), &scratch);
        assert!(matches!(&e.reason, Reason::Malformed { what, .. } if what.contains("der(x_vel_mm_per_s)")), "{e}");
        // a value reference that is not a number, with the field named
        let bad_vr = good.replace(r#"valueReference="4""#, r#"valueReference="four""#);
        let e =
            open_error(&write("bad_vr", &[("modelDescription.xml".into(), bad_vr.into_bytes()), binary()]), &scratch);
        assert!(e.to_string().contains(r#""tau_s" valueReference="four" is not valid"#), "{e}");

        let e = open_error(&write("v1", &[xml(Xml { version: Some("1.0"), ..Xml::default() }), binary()]), &scratch);
        assert!(matches!(&e.reason, Reason::Version { line: 2, found, .. } if found == "1.0"), "{e}");
        assert!(e.to_string().contains("accepted: 2.0 or 3.0"), "{e}");

        let e =
            open_error(&write("cs", &[xml(Xml { co_simulation_only: true, ..Xml::default() }), binary()]), &scratch);
        assert!(matches!(&e.reason, Reason::NoModelExchange { interfaces } if interfaces == &["CoSimulation"]), "{e}");
        assert!(e.to_string().contains("derivatives"), "the message says why: {e}");

        let windows =
            (format!("binaries/{}/spring{fmi}.dll", if fmi == 2 { "win64" } else { "x86_64-windows" }), b"MZ".to_vec());
        let e = open_error(&write("no_binary", &[xml(Xml::default()), windows.clone()]), &scratch);
        let expected = format!("binaries/{}/spring{fmi}.so", platform_folder(fmi));
        assert!(
            matches!(&e.reason, Reason::NoBinary { expected: x, available } if *x == expected && available == std::slice::from_ref(&windows.0)),
            "{e}"
        );

        let omitted = (binary().0, std::fs::read(libs.get(fmi, true)).unwrap());
        let e = open_error(&write("no_symbol", &[xml(Xml::default()), omitted]), &scratch);
        let symbol = if fmi == 2 { "fmi2GetDerivatives" } else { "fmi3GetContinuousStateDerivatives" };
        assert!(matches!(e.reason, Reason::MissingSymbol { symbol: s, .. } if s == symbol), "{e}");
        assert!(e.to_string().contains(symbol), "{e}");

        // variables that do not exist or are not what a role needs
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        assert!(
            matches!(reason(fmu.variable_by_name("N2_rpm", Causality::Input)), Reason::UnknownVariable { name, .. } if name == "N2_rpm")
        );
        assert!(matches!(
            reason(fmu.variable_by_name("y_pos_mm", Causality::Input)),
            Reason::WrongCausality { found: Causality::Output, expected: Causality::Input, .. }
        ));
        assert!(matches!(reason(fmu.variable_by_name("mode", Causality::Input)), Reason::WrongType { .. }));
        assert!(matches!(reason(fmu.variable_by_reference(99)), Reason::UnknownReference(99)));
        let mut instance = running(&fmu, 0.5, 2.0);
        assert!(matches!(reason(instance.set_parameter("u_cmd_mm", 1.0)), Reason::WrongCausality { .. }));
        assert!(matches!(
            reason(instance.set_continuous_states(&[1.0])),
            Reason::WrongLength { expected: 2, got: 1, .. }
        ));

        // a non-finite derivative names the call, the time and the state
        instance.set_time(1.5).unwrap();
        instance.set_continuous_states(&[2e6, 0.0]).unwrap();
        let e = instance.derivatives().unwrap_err();
        let call = if fmi == 2 { "fmi2GetDerivatives" } else { "fmi3GetContinuousStateDerivatives" };
        assert!(
            matches!(&e.reason, Reason::NonFinite { call: c, state, time_s, value, .. }
            if *c == call && state == "x_vel_mm_per_s" && *time_s == 1.5 && value.is_nan()),
            "{e}"
        );
        assert!(e.to_string().contains("x_vel_mm_per_s") && e.to_string().contains("t = 1.5 s"), "{e}");

        // an error status names the call and the time, with what the FMU logged
        instance.set_continuous_states(&[0.0, 0.0]).unwrap();
        instance.set_time(2.25).unwrap();
        instance.set_input("u_cmd_mm", 2e6).unwrap();
        let e = instance.derivatives().unwrap_err();
        assert!(
            matches!(&e.reason, Reason::Status { call: c, status: "Error", time_s, .. } if *c == call && *time_s == 2.25),
            "{e}"
        );
        assert!(e.to_string().contains("u_cmd_mm out of range"), "the FMU's log message is in the error: {e}");
        // setting a variable the FMU refuses (an output) is an error status too
        let e = instance.set_reals(&[(7, 1.0)]).unwrap_err();
        assert!(matches!(e.reason, Reason::Status { status: "Error", .. }), "{e}");
        drop(instance);
        drop(fmu);
        assert!(is_empty(&scratch));
    }
}

#[test]
fn a_wrong_token_fails_instantiation_with_the_fmus_log() {
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("token{fmi}"));
        let path = dir.join("token.fmu");
        let xml = description(fmi, Xml::default()).replace("{spring-fmi", "{other-fmi");
        let binary = format!("binaries/{}/spring{fmi}.so", platform_folder(fmi));
        zip(
            &path,
            &[
                ("modelDescription.xml".into(), xml.into_bytes()),
                (binary, std::fs::read(libs.get(fmi, false)).unwrap()),
            ],
        );
        let fmu = Fmu::open_in(&path, &scratch).unwrap();
        let e = fmu.instantiate("x").map(|_| ()).unwrap_err();
        assert!(e.to_string().contains("Instantiate") && e.to_string().contains("wrong"), "{e}");
    }
}

#[test]
fn the_fmu_as_a_design_model_trims_and_linearises_to_the_analytic_model() {
    use mpcgen::plant::DesignModel;
    use mpcgen::plant::fmu_model::{FmuDesignModel, Roles};
    let Some(libs) = libraries() else { return };
    for fmi in [2u8, 3] {
        let (dir, scratch) = test_dir(&format!("design{fmi}"));
        let fmu = Fmu::open_in(good_fmu(libs, &dir, fmi), &scratch).unwrap();
        // the spring's gain parameter stands in for the lever (it has one input)
        let outputs = ["y_pos_mm".to_string(), "y_lead_mm".to_string()];
        let roles = Roles {
            command: "u_cmd_mm",
            lever: "gain",
            lever_range: (0.0, 100.0),
            flight_load: None,
            outputs: &outputs,
            append_command: false,
            parameters: &[],
            actuator: None,
        };
        let model = FmuDesignModel::new(&fmu, &roles).unwrap();
        assert_eq!(model.state_names(), ["x_pos_mm", "x_vel_mm_per_s"]);
        let (tau, u0) = (0.5, 1.5);
        for gain in [2.0, -0.7] {
            // equilibrium: x_vel = 0, x_pos = gain u
            let eq = model.equilibrium(gain, u0).unwrap();
            assert!(
                (eq.state[0] - gain * u0).abs() <= 1e-12 && eq.state[1].abs() <= 1e-12,
                "FMI {fmi}: {:?}",
                eq.state
            );
            let [a, b1, b2, c, d1, d2] = mpcgen::design::linearize::jacobians(&model, &eq.state, u0, gain, 1e-6);
            let want_a = [[0.0, 1.0], [-1.0 / (tau * tau), -1.0 / tau]];
            let want_b1 = [0.0, gain / (tau * tau)];
            let want_b2 = [0.0, u0 / (tau * tau)];
            let want_c = [[1.0, 0.0], [1.0, tau]];
            let close = |got: f64, want: f64| (got - want).abs() <= 1e-7 * want.abs().max(1.0);
            for i in 0..2 {
                assert!(close(b1[(i, 0)], want_b1[i]) && close(b2[(i, 0)], want_b2[i]), "FMI {fmi} B row {i}");
                assert!(close(d1[(i, 0)], 0.0) && close(d2[(i, 0)], 0.0), "FMI {fmi} D row {i}");
                for j in 0..2 {
                    assert!(close(a[(i, j)], want_a[i][j]), "FMI {fmi} A[{i}][{j}] = {}", a[(i, j)]);
                    assert!(close(c[(i, j)], want_c[i][j]), "FMI {fmi} C[{i}][{j}] = {}", c[(i, j)]);
                }
            }
        }
        assert!(model.take_error().is_none());
        // a failing FMU call surfaces as NaN and is kept for the report (u > 1e6 makes it return Error)
        assert!(model.derivatives(&[0.0, 0.0], 2e6, 2.0).iter().all(|v| v.is_nan()));
        assert!(model.take_error().is_some_and(|e| e.to_string().contains("erivatives")), "FMI {fmi}");
    }
}

/// A config of the spring FMU as a plant: its gain parameter is the lever,
/// `y_pos_mm` the "clearance" and `y_lead_mm` the schedule; `extra` adds or
/// replaces lines. Returns the config's path.
fn spring_config(dir: &Path, fmu: &str, plant_extra: &str, extra: &str) -> PathBuf {
    let outputs = "[[plant.outputs]]\nname = \"y_pos_mm\"\nunit = \"mm\"\nmeasurement_std = 0.01\ndisturbance_std = 0.1\n\
                   [[plant.outputs]]\nname = \"y_lead_mm\"\nunit = \"mm\"\nmeasurement_std = 0.01\ndisturbance_std = 0.1\n";
    let text = format!(
        "[plant]\nkind = \"fmu\"\npath = \"{fmu}\"\ncommand = \"u_cmd_mm\"\nlever = \"gain\"\nclearance = \"y_pos_mm\"\n\
         schedule = \"y_lead_mm\"\n{plant_extra}{outputs}[codegen]\nout_dir = \"out\"\n{extra}"
    );
    let path = dir.join("spring.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_bad_fmu_or_role_in_a_config_exits_2_at_its_field_before_any_work() {
    let Some(libs) = libraries() else { return };
    let (dir, _) = test_dir("bad-configs");
    good_fmu(libs, &dir, 2);
    let cs = dir.join("cs.fmu");
    let binary = format!("binaries/{}/spring2.so", platform_folder(2));
    let cs_xml = description(2, Xml { co_simulation_only: true, ..Xml::default() });
    zip(
        &cs,
        &[("modelDescription.xml".into(), cs_xml.into_bytes()), (binary, std::fs::read(libs.get(2, false)).unwrap())],
    );
    // (config file, plant lines, other lines, field, words in the message)
    let cases: [(&str, &str, &str, &str, &[&str]); 9] = [
        ("missing.fmu", "", "", "plant.path", &["missing.fmu", "cannot read"]),
        ("cs.fmu", "", "", "plant.path", &["no Model Exchange interface"]),
        ("spring2.fmu", "parameters = { nope = 1.0 }\n", "", "plant.parameters", &["no variable named \"nope\""]),
        ("spring2.fmu", "flight_load = \"y_pos_mm\"\n", "", "plant.flight_load", &["y_pos_mm", "input"]),
        (
            "spring2.fmu",
            "quasi_steady_states = [\"x_speed\"]\n",
            "",
            "plant.quasi_steady_states",
            &["x_speed", "x_pos_mm"],
        ),
        (
            "spring2.fmu",
            "",
            "[estimator.measurement_std]\nxn2_rpm = 1.0\nwf_kg_s = 1e-3\nt5_k = 0.5\nclr_mil = 0.05\nxact_mil = 0.05\nuact_mil = 0.01\n",
            "estimator.measurement_std",
            &["[[plant.outputs]]"],
        ),
        ("spring2.fmu", "command_echo = \"u_cmd_mm\"\n", "", "plant.command_echo", &["one of the [[plant.outputs]]"]),
        ("spring2.fmu", "lever_min = 5.0\nlever_max = 5.0\n", "", "plant.lever_max", &["more than plant.lever_min"]),
        (
            "spring2.fmu",
            "actuator = \"fmu\"\n",
            "[actuator]\nkind = \"thermal\"\ntau_s = 1.0\n",
            "actuator",
            &["plant.actuator = \"config\""],
        ),
    ];
    for (fmu, plant, extra, field, words) in cases {
        let config = spring_config(&dir, fmu, plant, extra);
        let out = crate::mpcgen(&["build", config.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{field}: {err}");
        assert!(err.contains("spring.toml:") && err.contains(&format!("[{field}]")), "{field}: {err}");
        for w in words {
            assert!(err.contains(w), "{field}: '{w}' in {err}");
        }
        assert!(!dir.join("out").exists(), "{field}: nothing written");
    }
    // a role naming a variable that is not there, and one of the wrong causality, name the role
    let config = spring_config(&dir, "spring2.fmu", "", "");
    let text = std::fs::read_to_string(&config).unwrap();
    for (from, to, field) in [
        ("command = \"u_cmd_mm\"", "command = \"u_cmd\"", "plant.command"),
        ("name = \"y_lead_mm\"", "name = \"tau_s\"", "plant.outputs"),
    ] {
        std::fs::write(&config, text.replace(from, to)).unwrap();
        let out = crate::mpcgen(&["models", config.to_str().unwrap(), "--out", dir.join("m").to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("[{field}]")), "{field}: {err}");
        assert!(!dir.join("m").exists());
    }
    // the built-in engine takes no FMU roles
    std::fs::write(&config, "[plant]\ncommand = \"u\"\n").unwrap();
    let out = crate::mpcgen(&["build", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("[plant.command] plant.command applies to plant.kind = \"fmu\" only"), "{err}");
}

/// The spring fixture built with `define` (`FAIL_ABOVE_GAIN=50`, `CRASH_ABOVE_GAIN=50`) as `dir/spring2.fmu`.
fn faulty_spring(dir: &Path, define: &str) -> Option<()> {
    libraries()?;
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu-fixtures/spring.c");
    let library = dir.join("faulty.so");
    let out = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-shared", "-fPIC", "-O1", "-DFMI_VERSION=2"])
        .arg(format!("-D{define}"))
        .arg("-o")
        .arg(&library)
        .arg(&source)
        .arg("-lm")
        .output()
        .expect("cc runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let binary = format!("binaries/{}/spring2.so", platform_folder(2));
    zip(
        &dir.join("spring2.fmu"),
        &[
            ("modelDescription.xml".into(), description(2, Xml::default()).into_bytes()),
            (binary, std::fs::read(library).unwrap()),
        ],
    );
    Some(())
}

#[test]
fn an_fmu_that_fails_or_crashes_during_the_design_is_reported_and_nothing_is_written() {
    // the grid runs the lever (the spring's gain) over 0..100: above 50 the FMU
    // returns Error from its derivatives, or crashes
    for (define, words) in [
        ("FAIL_ABOVE_GAIN=50", &["grid point", "the plant:", "fmi2GetDerivatives", "Error"][..]),
        ("CRASH_ABOVE_GAIN=50", &["the FMU plant crashed the run", "signal 11", "nothing of this run was written"][..]),
    ] {
        let (dir, _) = test_dir(&format!("faulty-{}", define.split('=').next().unwrap()));
        if faulty_spring(&dir, define).is_none() {
            return;
        }
        let config = spring_config(&dir, "spring2.fmu", "", "");
        let out = crate::mpcgen(&["build", config.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{define}: {err}");
        for w in words {
            assert!(err.contains(w), "{define}: '{w}' in {err}");
        }
        assert!(!dir.join("out").exists(), "{define}: nothing written");
    }
}
