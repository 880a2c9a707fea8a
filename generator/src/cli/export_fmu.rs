//! `mpcgen export-fmu`: the built-in truth engine of a config as an FMI 2.0
//! or 3.0 Model Exchange FMU. The binary is the workspace's `engine-fmu`
//! library (found beside `mpcgen` or given with `--library`); this command
//! writes `modelDescription.xml` from `engine::variables`, puts the config in
//! `resources/config.toml` and zips the three deterministically (fixed
//! order, timestamps and permissions: the same inputs give the same bytes).

use super::checks::{load_config, out_file_problem};
use super::error::Error;
use crate::emit::files::WriteError;
use crate::engine::variables::{self, FmuVariable, MODEL_IDENTIFIER, Role};
use crate::plant::fmu::{FmiVersion, platform_binary};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The library's file name on this platform (`libmpcgen_engine_fmu.so` on Linux).
fn library_file_name() -> String {
    format!("{}{MODEL_IDENTIFIER}{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)
}

/// The library to zip: `--library`, else the one beside the running executable.
fn find_library(given: Option<&Path>) -> Result<PathBuf, Error> {
    if let Some(path) = given {
        return if path.is_file() {
            Ok(path.to_path_buf())
        } else {
            Err(Error::FmuLibrary { tried: path.to_path_buf(), given: true })
        };
    }
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|dir| dir.join(library_file_name())))
        .unwrap_or_else(|| PathBuf::from(library_file_name()));
    if beside.is_file() { Ok(beside) } else { Err(Error::FmuLibrary { tried: beside, given: false }) }
}

pub(super) fn run(config: &Path, out: &Path, fmi: u8, library: Option<&Path>) -> Result<(), Error> {
    let cfg = load_config(config)?;
    out_file_problem(out).map_err(Error::Out)?;
    let library = find_library(library)?;
    let version = if fmi == 3 { FmiVersion::Fmi3 } else { FmiVersion::Fmi2 };
    let read = |path: &Path| {
        std::fs::read(path).map_err(|source| Error::Write(WriteError::Write { path: path.to_path_buf(), source }))
    };
    let (config_text, library_bytes) = (read(config)?, read(&library)?);
    let engine = crate::plant::truth_engine(&cfg);
    let token = variables::token(&config_text, &library_bytes);
    let description = model_description(version, &variables::variables(engine.actuator), &token);
    let (folder, ext) = platform_binary(version).expect("export-fmu runs on a platform FMI names");
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".into(), description.as_bytes(), 0o644),
        ("resources/config.toml".into(), &config_text, 0o644),
        (format!("binaries/{folder}/{MODEL_IDENTIFIER}.{ext}"), &library_bytes, 0o755),
    ];
    let bytes = zip(&entries).map_err(|source| Error::Write(WriteError::Write { path: out.to_path_buf(), source }))?;
    write_replacing(out, &bytes)?;
    println!(
        "{}: wrote {} ({version} Model Exchange, {} states, library {})",
        config.display(),
        out.display(),
        variables::states(engine.actuator).len(),
        library.display()
    );
    Ok(())
}

/// The archive: every entry deflated, dated 1980-01-01 00:00, in the order given.
fn zip(entries: &[(String, &[u8], u32)]) -> std::io::Result<Vec<u8>> {
    let mut writer = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, bytes, mode) in entries {
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(*mode);
        writer.start_file(name.as_str(), options).map_err(std::io::Error::other)?;
        writer.write_all(bytes)?;
    }
    Ok(writer.finish().map_err(std::io::Error::other)?.into_inner())
}

/// Writes `bytes` to a temporary file beside `out`, then renames it over `out`.
fn write_replacing(out: &Path, bytes: &[u8]) -> Result<(), Error> {
    let name = out.file_name().map_or_else(|| "out.fmu".into(), |n| n.to_string_lossy().into_owned());
    let tmp = out.with_file_name(format!(".{name}.mpcgen-tmp"));
    if let Err(source) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::Write(WriteError::Write { path: tmp, source }));
    }
    std::fs::rename(&tmp, out).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        Error::Write(WriteError::Move { path: tmp.clone(), source })
    })
}

/// Text for an XML attribute value.
fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `modelDescription.xml` of the engine's variables for `version`.
pub(crate) fn model_description(version: FmiVersion, vars: &[FmuVariable], token: &str) -> String {
    let mut x = String::new();
    let v2 = version == FmiVersion::Fmi2;
    let (fmi_version, token_attr) = if v2 { ("2.0", "guid") } else { ("3.0", "instantiationToken") };
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="{fmi_version}" modelName="mpcgen_engine" {token_attr}="{}" description="mpcgen built-in truth engine: two-spool turbofan with an active HPT tip-clearance actuator" generationTool="mpcgen {}" variableNamingConvention="structured"{}>"#,
        xml_escape(token),
        env!("CARGO_PKG_VERSION"),
        if v2 { r#" numberOfEventIndicators="0""# } else { "" }
    );
    if v2 {
        let _ = writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{MODEL_IDENTIFIER}" completedIntegratorStepNotNeeded="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
        );
    } else {
        let _ = writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{MODEL_IDENTIFIER}" needsCompletedIntegratorStep="true" providesEvaluateDiscreteStates="false" canGetAndSetFMUState="false" canSerializeFMUState="false" providesDirectionalDerivatives="false" providesAdjointDerivatives="false"/>"#
        );
    }
    let mut units: Vec<&str> = vars.iter().map(|v| v.unit.as_str()).collect();
    units.sort_unstable();
    units.dedup();
    let _ = writeln!(x, "  <UnitDefinitions>");
    for unit in units {
        let _ = writeln!(x, r#"    <Unit name="{}"/>"#, xml_escape(unit));
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <ModelVariables>");
    // FMI 2 refers to variables by their 1-based position, FMI 3 by value reference
    let index_of_state =
        |truth_index: usize| vars.iter().position(|v| v.role == Role::State(truth_index)).map_or(0, |p| p + 1);
    let vr_of_state =
        |truth_index: usize| vars.iter().find(|v| v.role == Role::State(truth_index)).map_or(0, |v| v.value_reference);
    for v in vars {
        let (causality, variability, initial) = match v.role {
            Role::Time => ("independent", "continuous", None),
            Role::Input(_) => ("input", "continuous", None),
            Role::Parameter(_) => ("parameter", "fixed", Some("exact")),
            Role::Output(_) => ("output", "continuous", Some("calculated")),
            Role::State(_) | Role::Derivative(_) => ("local", "continuous", Some("calculated")),
        };
        let mut attrs = format!(
            r#"name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}""#,
            xml_escape(&v.name),
            v.value_reference,
            xml_escape(&v.description)
        );
        if let Some(initial) = initial {
            let _ = write!(attrs, r#" initial="{initial}""#);
        }
        let mut real = format!(r#"unit="{}""#, xml_escape(&v.unit));
        if let Some(start) = v.start {
            let _ = write!(real, r#" start="{start:?}""#);
        }
        if let Some(nominal) = v.nominal {
            let _ = write!(real, r#" nominal="{nominal:?}""#);
        }
        if let Role::Derivative(i) = v.role {
            let target = if v2 { index_of_state(i) as u32 } else { vr_of_state(i) };
            let _ = write!(real, r#" derivative="{target}""#);
        }
        if v2 {
            let _ = writeln!(x, "    <ScalarVariable {attrs}>\n      <Real {real}/>\n    </ScalarVariable>");
        } else {
            let _ = writeln!(x, "    <Float64 {attrs} {real}/>");
        }
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let with_role = |keep: fn(Role) -> bool| -> Vec<(usize, u32)> {
        vars.iter().enumerate().filter(|(_, v)| keep(v.role)).map(|(i, v)| (i + 1, v.value_reference)).collect()
    };
    let outputs = with_role(|r| matches!(r, Role::Output(_)));
    let derivatives = with_role(|r| matches!(r, Role::Derivative(_)));
    // the start state and everything computed from it are known only after initialisation
    let initial = with_role(|r| matches!(r, Role::Output(_) | Role::State(_) | Role::Derivative(_)));
    if v2 {
        for (list, entries) in [("Outputs", &outputs), ("Derivatives", &derivatives), ("InitialUnknowns", &initial)] {
            let _ = writeln!(x, "    <{list}>");
            for (index, _) in entries {
                let _ = writeln!(x, r#"      <Unknown index="{index}"/>"#);
            }
            let _ = writeln!(x, "    </{list}>");
        }
    } else {
        for (element, entries) in
            [("Output", &outputs), ("ContinuousStateDerivative", &derivatives), ("InitialUnknown", &initial)]
        {
            for (_, vr) in entries {
                let _ = writeln!(x, r#"    <{element} valueReference="{vr}"/>"#);
            }
        }
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_is_named_with_how_to_build_it() {
        let missing = Path::new("/nonexistent/libmpcgen_engine_fmu.so");
        let e = find_library(Some(missing)).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let text = e.to_string();
        assert!(text.starts_with("/nonexistent/libmpcgen_engine_fmu.so: no such file"), "{text}");
        assert!(text.contains("--library") && text.contains("cargo build --release -p mpcgen-engine-fmu"), "{text}");
    }

    #[test]
    fn the_description_links_each_derivative_to_its_state() {
        let vars = variables::variables(crate::engine::ActuatorKind::Hydraulic);
        let two = model_description(FmiVersion::Fmi2, &vars, "t");
        let three = model_description(FmiVersion::Fmi3, &vars, "t");
        // FMI 2 by 1-based position (time, 3 inputs, 2 parameters, 11 outputs come first), FMI 3 by value reference
        let first_state = 1 + 3 + 2 + variables::N_OUTPUTS + 1;
        assert!(two.contains(&format!(r#"<Real unit="rpm/s" derivative="{first_state}"/>"#)), "{two}");
        assert!(three.contains(r#"name="der(core.xn2_rpm)" valueReference="300""#), "{three}");
        assert!(three.contains(r#"unit="rpm/s" derivative="200"/>"#), "{three}");
        assert!(two.contains(r#"completedIntegratorStepNotNeeded="false""#));
        assert!(three.contains(r#"needsCompletedIntegratorStep="true""#));
        assert!(xml_escape(r#"a<b&"c">"#) == "a&lt;b&amp;&quot;c&quot;&gt;");
    }
}
