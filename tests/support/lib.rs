//! Helpers shared by the workspace end-to-end tests in `tests/`.

use std::path::{Path, PathBuf};

/// The workspace root (where `configs/` and `generated/` live).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// A fresh, empty scratch directory under the target directory, unique per test name.
pub fn scratch_dir(test_name: &str) -> PathBuf {
    let dir = workspace_root().join("target").join("e2e-scratch").join(test_name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory can be created");
    dir
}

/// Run the `mpcgen` command line in-process with the given arguments and
/// return its exit code.
pub fn mpcgen<S: AsRef<str>>(args: &[S]) -> u8 {
    let argv = std::iter::once("mpcgen".to_string()).chain(args.iter().map(|a| a.as_ref().to_string()));
    mpcgen::cli::run(argv)
}

/// Paths of the shipped configs, sorted.
pub fn shipped_configs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(workspace_root().join("configs"))
        .expect("configs/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// A check that cannot run here: a visible SKIP line on a developer's
/// laptop; under `CI=true` the test fails instead, so a green CI means every
/// check ran (`.ci/run` installs the tools).
pub fn skip(why: &str) {
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI=true, but {why} (.ci/run installs every tool the tests use)"
    );
    // straight to the process's stderr: the test harness captures `eprintln!`
    // of passing tests, and a skip must be seen
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "SKIP: {why}");
}

/// Whether an external tool answers `--version`; if not, [`skip`] `what`.
pub fn tool_or_skip(tool: &str, what: &str) -> bool {
    let found = std::process::Command::new(tool).arg("--version").output().is_ok_and(|o| o.status.success());
    if !found {
        skip(&format!("{tool} is not installed: {what} was not checked"));
    }
    found
}

/// The second plant's fixture FMU (`tests/fmu-plants/turbojet.c`, a
/// single-spool turbojet with a thermal clearance actuator) with `n_case`
/// casing nodes (`n_case + 3` states), as an FMI `fmi_version` (2 or 3) Model
/// Exchange FMU at `dir/turbojet<fmi_version>-<n_case>.fmu`.
///
/// The library is compiled (`cc -O2 -shared -fPIC -DN_CASE=n_case`) into
/// `dir` unless it is there already and newer than the source; one library
/// carries both versions' functions, so the two FMUs of a state count share it.
/// `Err` says why the FMU cannot be built here (no C compiler, no FMI binaries
/// folder for this platform): the caller [`skip`]s. A source that does not
/// compile or a file that cannot be written panics: that is a broken fixture.
pub fn turbojet_fmu(dir: &Path, fmi_version: u8, n_case: usize) -> Result<PathBuf, String> {
    assert!(matches!(fmi_version, 2 | 3), "FMI version {fmi_version}: 2 or 3");
    assert!((1..=900).contains(&n_case), "{n_case} casing nodes: 1..=900 (turbojet.c)");
    let (folder, ext) = fmi_platform(fmi_version)
        .ok_or_else(|| format!("FMI {fmi_version} has no binaries folder for {}", std::env::consts::ARCH))?;
    let source = workspace_root().join("tests/fmu-plants/turbojet.c");
    let library = dir.join(format!("turbojet-{n_case}.{ext}"));
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    if modified(&library).is_none_or(|built| modified(&source).is_none_or(|s| s > built)) {
        let out = std::process::Command::new("cc")
            .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC"])
            .arg(format!("-DN_CASE={n_case}"))
            .arg("-o")
            .arg(&library)
            .arg(&source)
            .arg("-lm")
            .output()
            .map_err(|e| format!("no C compiler (cc: {e}) to build the turbojet FMU"))?;
        assert!(out.status.success(), "turbojet.c compiles: {}", String::from_utf8_lossy(&out.stderr));
    }
    let fmu = dir.join(format!("turbojet{fmi_version}-{n_case}.fmu"));
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).expect("the FMU can be created"));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let entries = [
        ("modelDescription.xml".to_string(), turbojet_description(fmi_version, n_case).into_bytes()),
        (format!("binaries/{folder}/turbojet.{ext}"), std::fs::read(&library).expect("the library was built")),
    ];
    for (name, bytes) in entries {
        use std::io::Write as _;
        zip.start_file(name, options).and_then(|()| Ok(zip.write_all(&bytes)?)).expect("the FMU can be written");
    }
    zip.finish().expect("the FMU can be written");
    Ok(fmu)
}

/// The binaries folder and library extension of FMI `fmi_version` on this platform.
fn fmi_platform(fmi_version: u8) -> Option<(&'static str, &'static str)> {
    use std::env::consts::{ARCH, OS};
    let ext = if OS == "macos" { "dylib" } else { "so" };
    let folder = match (fmi_version, OS, ARCH) {
        (2, "linux", "x86_64") => "linux64",
        (2, "macos", _) => "darwin64",
        (3, "linux", "x86_64") => "x86_64-linux",
        (3, "linux", "aarch64") => "aarch64-linux",
        (3, "macos", "x86_64") => "x86_64-darwin",
        (3, "macos", "aarch64") => "aarch64-darwin",
        _ => return None,
    };
    Some((folder, ext))
}

/// One real variable of the turbojet FMU (value reference = its position in the list).
struct FmuVariable {
    name: String,
    causality: &'static str,
    variability: &'static str,
    unit: &'static str,
    start: Option<f64>,
    /// (min, max), declared for the inputs
    range: Option<(f64, f64)>,
    /// the state (its position) this is the derivative of
    derivative_of: Option<usize>,
    description: &'static str,
}

/// The turbojet's variables in `turbojet.c`'s value-reference order:
/// parameters, inputs, outputs, states, state derivatives, time.
fn turbojet_variables(n_case: usize) -> Vec<FmuVariable> {
    let var = |name: &str, causality, variability, unit, start, description| FmuVariable {
        name: name.to_string(),
        causality,
        variability,
        unit,
        start,
        range: None,
        derivative_of: None,
        description,
    };
    let parameter = |name, unit, start, description| var(name, "parameter", "fixed", unit, Some(start), description);
    let input = |name, unit, start, range, description| FmuVariable {
        range: Some(range),
        ..var(name, "input", "continuous", unit, Some(start), description)
    };
    let output = |name, unit, description| var(name, "output", "continuous", unit, None, description);
    let mut v = vec![
        parameter("cold_clearance_mil", "mil", 75.0, "tip clearance of the cold engine with the shroud retracted"),
        parameter("act_tau_s", "s", 3.0, "thermal actuator time constant"),
        parameter("centrifugal_growth_mil", "mil", 25.0, "blade and disk stretch at maximum speed"),
        parameter("casing_growth_mil_per_k", "mil/K", 0.066, "casing radial growth per kelvin"),
        parameter("disk_growth_mil_per_k", "mil/K", 0.042, "disk radial growth per kelvin"),
        input("pla_pct", "%", 20.0, (20.0, 100.0), "power lever angle"),
        input("act_cmd_mil", "mil", 50.0, (0.0, 100.0), "clearance actuator command"),
        input("load_mil", "mil", 0.0, (-50.0, 50.0), "flight load on the gap, positive closes it"),
        output("egt_k", "K", "exhaust gas temperature"),
        output("clr_mil", "mil", "blade tip clearance"),
        output("n_rpm", "rpm", "rotor speed"),
        output("fuel_kg_s", "kg/s", "fuel flow"),
        output("act_pos_mil", "mil", "clearance actuator position"),
    ];
    let state = |name: String, unit, start, description| FmuVariable {
        name,
        ..var("", "local", "continuous", unit, Some(start), description)
    };
    let mut states = vec![state("spool_speed_rpm".into(), "rpm", 9600.0, "rotor speed")];
    for i in 1..=n_case {
        states.push(state(format!("casing{i}_temp_k"), "K", 466.71, "casing metal node temperature, inner to outer"));
    }
    states.push(state("disk_temp_k".into(), "K", 396.15, "rotor disk metal temperature"));
    states.push(state("shroud_pos_mil".into(), "mil", 50.0, "thermal actuator position"));
    let rate_unit = |unit| match unit {
        "rpm" => "rpm/s",
        "K" => "K/s",
        _ => "mil/s",
    };
    let derivatives: Vec<FmuVariable> = states
        .iter()
        .enumerate()
        .map(|(i, s)| FmuVariable {
            derivative_of: Some(v.len() + i),
            ..var(&format!("der({})", s.name), "local", "continuous", rate_unit(s.unit), None, "state derivative")
        })
        .collect();
    v.extend(states);
    v.extend(derivatives);
    v.push(var("time", "independent", "continuous", "s", None, "simulation time"));
    v
}

/// `modelDescription.xml` of the turbojet FMU for FMI 2.0 or 3.0 and `n_case` casing nodes.
fn turbojet_description(fmi_version: u8, n_case: usize) -> String {
    let vars = turbojet_variables(n_case);
    let mut units: Vec<&str> = vars.iter().map(|v| v.unit).collect();
    units.sort_unstable();
    units.dedup();
    let units: String = units.iter().map(|u| format!("    <Unit name=\"{u}\"/>\n")).collect();
    let mut body = String::new();
    for (vr, v) in vars.iter().enumerate() {
        let start = v.start.map(|s| format!(" start=\"{s}\"")).unwrap_or_default();
        let range = v.range.map(|(lo, hi)| format!(" min=\"{lo}\" max=\"{hi}\"")).unwrap_or_default();
        // a state and a parameter start exactly at their start value; outputs and derivatives are calculated
        let initial = match (v.causality, v.start) {
            ("local", Some(_)) => " initial=\"exact\"",
            ("local" | "output", None) => " initial=\"calculated\"",
            _ => "",
        };
        let head = format!(
            "name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"{initial}",
            v.name, v.description, v.causality, v.variability
        );
        body += &if fmi_version == 2 {
            // FMI 2: `derivative` is the state's 1-based position in the list
            let derivative = v.derivative_of.map(|s| format!(" derivative=\"{}\"", s + 1)).unwrap_or_default();
            format!(
                "    <ScalarVariable {head}>\n      <Real unit=\"{}\"{start}{range}{derivative}/>\n    </ScalarVariable>\n",
                v.unit
            )
        } else {
            // FMI 3: `derivative` is the state's value reference
            let derivative = v.derivative_of.map(|s| format!(" derivative=\"{s}\"")).unwrap_or_default();
            format!("    <Float64 {head} unit=\"{}\"{start}{range}{derivative}/>\n", v.unit)
        };
    }
    let positions = |pick: fn(&FmuVariable) -> bool| -> Vec<usize> {
        vars.iter().enumerate().filter(|(_, v)| pick(v)).map(|(i, _)| i).collect()
    };
    let outputs = positions(|v| v.causality == "output");
    let derivatives = positions(|v| v.derivative_of.is_some());
    let initial_unknowns: Vec<usize> = outputs.iter().chain(&derivatives).copied().collect();
    let structure: String = if fmi_version == 2 {
        // FMI 2 lists unknowns by their 1-based position
        let unknowns = |tag: &str, list: &[usize]| {
            let rows: String = list.iter().map(|i| format!("      <Unknown index=\"{}\"/>\n", i + 1)).collect();
            format!("    <{tag}>\n{rows}    </{tag}>\n")
        };
        unknowns("Outputs", &outputs)
            + &unknowns("Derivatives", &derivatives)
            + &unknowns("InitialUnknowns", &initial_unknowns)
    } else {
        // FMI 3 by value reference
        let unknowns = |tag: &str, list: &[usize]| -> String {
            list.iter().map(|vr| format!("    <{tag} valueReference=\"{vr}\"/>\n")).collect()
        };
        unknowns("Output", &outputs)
            + &unknowns("ContinuousStateDerivative", &derivatives)
            + &unknowns("InitialUnknown", &initial_unknowns)
    };
    let (version, token) = if fmi_version == 2 {
        // FMI 3 has no event-indicator count in the description (fmi3GetNumberOfEventIndicators says 0)
        ("2.0", r#"guid="{turbojet-fmi2}" numberOfEventIndicators="0""#)
    } else {
        ("3.0", r#"instantiationToken="{turbojet-fmi3}""#)
    };
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <fmiModelDescription fmiVersion=\"{version}\" modelName=\"Turbojet\" {token} \
         description=\"single-spool turbojet, {n_case} casing nodes, thermal clearance actuator\" \
         generationTool=\"mpcgen tests (tests/support/lib.rs)\">\n\
         \x20 <ModelExchange modelIdentifier=\"turbojet\"/>\n\
         \x20 <UnitDefinitions>\n{units}  </UnitDefinitions>\n\
         \x20 <DefaultExperiment startTime=\"0\" stopTime=\"300\"/>\n\
         \x20 <ModelVariables>\n{body}  </ModelVariables>\n\
         \x20 <ModelStructure>\n{structure}  </ModelStructure>\n\
         </fmiModelDescription>\n"
    )
}
