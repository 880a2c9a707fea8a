//! The real binary: exit codes and messages as a shell sees them.

#[test]
fn bad_config_exits_2_with_file_line_column_and_field() {
    let dir = std::env::temp_dir().join(format!("mpcgen-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[horizon]\np = 20\nm = 30\n").unwrap();
    let out = crate::mpcgen(&[
        "simulate",
        bad.to_str().unwrap(),
        "--scenario",
        "takeoff",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:3:5") && err.contains("horizon.m = 30 must not exceed horizon.p = 20"), "{err}");
    assert!(!dir.join("o").exists());
}

#[test]
fn help_and_version_succeed() {
    assert!(crate::mpcgen(&["--help"]).status.success());
    assert!(crate::mpcgen(&["simulate", "--help"]).status.success());
    let v = crate::mpcgen(&["--version"]);
    assert!(v.status.success() && String::from_utf8_lossy(&v.stdout).contains(env!("CARGO_PKG_VERSION")));
}

#[test]
fn build_warns_when_the_iteration_cap_is_below_the_worst_case_estimate() {
    let dir = std::env::temp_dir().join(format!("mpcgen-cap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("cap.toml");
    std::fs::write(&cfg, "[codegen]\nmax_iterations = 1\nlanguages = [\"c\"]\n").unwrap();
    let out = crate::mpcgen(&["build", cfg.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/manifest.json")).unwrap()).unwrap();
    let worst = manifest["worst_case_iterations"].as_u64().unwrap();
    assert!(worst > 1, "the default design needs more than one iteration somewhere: {worst}");
    assert!(err.contains("warning") && err.contains(&format!("worst case of {worst} QP iterations")), "{err}");
    assert!(!err.contains("within 2x"), "one warning, the stronger: {err}");
    // a cap at the worst case, or below twice it: warned as too close
    let build = |cap: Option<u64>, sub: &str| {
        let line = cap.map_or(String::new(), |c| format!("max_iterations = {c}\n"));
        std::fs::write(&cfg, format!("[codegen]\n{line}languages = [\"c\"]\n")).unwrap();
        let out = crate::mpcgen(&["build", cfg.to_str().unwrap(), "--out", dir.join(sub).to_str().unwrap()]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    for (cap, sub) in [(worst, "w"), (2 * worst - 1, "v")] {
        let err = build(Some(cap), sub);
        let expect = format!("max_iterations = {cap} is within 2x of the estimated worst case of {worst} QP");
        assert!(err.contains(&expect) && !err.contains("is below"), "{err}");
    }
    // from twice the worst case on, and at the default cap, there is nothing to warn about
    assert!(!build(Some(2 * worst), "x").contains("warning"));
    assert!(!build(None, "p").contains("warning"));
}

/// The manifest's falsified worst case, re-solved from scratch by the
/// emitted routine from nothing but the manifest's numbers: the same count.
#[test]
fn the_falsified_worst_case_reproduces_from_the_manifest_and_is_at_least_the_seeds() {
    use mpcgen::analysis::worst_case::{self, QpInput, qp};
    let dir = crate::scratch("cli-process", "falsified");
    let out = crate::mpcgen(&["build", "--out", dir.join("o").to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/manifest.json")).unwrap()).unwrap();
    let wc = &manifest["worst_case"];
    let f = &wc["falsified"];
    let count = |v: &serde_json::Value| v.as_u64().unwrap_or_else(|| panic!("a count: {wc}"));
    let named: Vec<(String, f64)> =
        f["input"].as_object().expect("input by name").iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())).collect();
    let rows: Vec<usize> = f["warm_rows"].as_array().unwrap().iter().map(|r| r.as_u64().unwrap() as usize).collect();
    let cfg = mpcgen::config::Config::default();
    let t = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
    let input = QpInput::from_named(&t, &named).expect("every input named");
    assert_eq!(named.len(), t.nz + 5, "estimator states, last input, PLA input, rho, command, set point");
    let again = worst_case::iterations(&t, &input, &rows, &mut qp::QpWorkspace::new());
    assert_eq!(u64::from(again), count(&f["iterations"]), "{f}");
    assert!(input.setpoint_mil >= t.clearance_limit_mil && input.setpoint_mil <= 100.0, "{f}");
    assert!(input.command_mil >= t.stroke_min_mil && input.command_mil <= t.stroke_max_mil, "{f}");
    // the search only keeps what does not lose against where it started, and
    // here it starts from the sampled worst (inside the box)
    assert!(count(&f["iterations"]) >= count(&f["seed_iterations"]), "{wc}");
    assert!(count(&f["iterations"]) >= count(&wc["sampled_iterations"]), "{wc}");
    assert!(count(&f["solves"]) <= count(&f["budget_solves"]) && count(&f["budget_solves"]) > 0, "{wc}");
    let worst = count(&f["iterations"]).max(count(&wc["sampled_iterations"]));
    assert_eq!(count(&manifest["worst_case_iterations"]), worst, "the manifest's figure is the larger of the two");
}

#[test]
fn simulate_takes_sensor_faults_and_rejects_bad_ones_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("mpcgen-sf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "").unwrap();
    let out = crate::mpcgen(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--scenario",
        "takeoff",
        "--sensor-fault",
        "clr:nan@2.0+oops",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("clr:nan@2.0+oops"));
    assert!(!dir.join("o").exists());
}

#[test]
fn without_a_c_compiler_build_writes_a_source_only_fmu_and_says_so() {
    let dir = crate::scratch("cli-process", "source-only-fmu");
    let cfg = dir.join("fmu.toml");
    std::fs::write(&cfg, "[codegen]\nlanguages = [\"fmu\"]\nprefix = \"ecu\"\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mpcgen"))
        .args(["build", cfg.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap()])
        .env("CC", dir.join("no-such-compiler"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning") && err.contains("source-only FMI 2.0 FMU") && err.contains("no C compiler"),
        "{err}"
    );
    let fmu = std::fs::read(dir.join("o/ecu.fmu")).unwrap();
    // the zip's names are plain text in its directory
    let has = |name: &str| fmu.windows(name.len()).any(|w| w == name.as_bytes());
    for entry in ["modelDescription.xml", "sources/ecu.c", "sources/ecu.h", "sources/ecu_fmi2.c"] {
        assert!(has(entry), "{entry} is in the source-only FMU");
    }
    assert!(!has("binaries/"), "a source-only FMU has no binaries/");
    // "fmu" alone writes no C pair beside it: the FMU carries it
    assert!(!dir.join("o/ecu.c").exists() && dir.join("o/manifest.json").is_file());
}

#[test]
fn a_closed_stdout_does_not_make_a_command_panic() {
    // `mpcgen simulate … | head -0`: the reader is gone before the summary line is printed
    let dir = crate::scratch("cli-process", "closed-stdout");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mpcgen"))
        .args([
            "simulate",
            "../configs/transient-hydraulic.toml",
            "--scenario",
            "snap-accel",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("panicked"), "{:?}: {err}", out.status);
    assert!(dir.join("trajectory.csv").is_file(), "the files are written all the same");
}
