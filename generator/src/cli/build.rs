//! `mpcgen build`: the Rust and C controllers and manifest.json of a config.

use super::checks::{check_work, load_config, out_dir_problem};
use super::error::Error;
use crate::config::{Config, ConfigError, Precision};
use std::path::{Path, PathBuf};

pub(super) fn run(
    config: Option<&Path>,
    out: Option<&Path>,
    check: bool,
    precision: Option<Precision>,
    allow_long: bool,
) -> Result<(), Error> {
    let (mut cfg, base) = match config {
        Some(p) => (load_config(p)?, p.parent().map(Path::to_path_buf).unwrap_or_default()),
        None => (Config::default(), PathBuf::new()),
    };
    if let Some(p) = precision {
        cfg = cfg.precision_variant(p).map_err(Error::Precision)?;
    }
    let dir = match out {
        Some(o) => o.to_path_buf(),
        None => base.join(&cfg.codegen.out_dir),
    };
    if !check {
        out_dir_problem(&dir).map_err(|e| match (out, config) {
            (None, Some(p)) => ConfigError::at_field(p, "codegen.out_dir", e.to_string()).into(),
            _ => Error::Out(e),
        })?;
    }
    if let Some(p) = config {
        // the worst-case estimate closes the loop on its scenarios
        let runs: Vec<(f64, bool)> =
            crate::analysis::worst_case::scenarios().iter().map(|s| (s.duration_s, true)).collect();
        check_work(p, &cfg, &runs, allow_long)?;
    }
    let name = config.map_or("the built-in default".to_string(), |p| p.display().to_string());
    let tables = crate::design::tables::ControllerTables::build(&cfg, cfg.model.kind)
        .map_err(|source| Error::Design { name: name.clone(), source })?;
    let emitted =
        crate::emit::context::emit(&cfg, &tables).map_err(|source| Error::Render { name: name.clone(), source })?;
    let worst_case = crate::analysis::worst_case::estimate(&cfg, &tables);
    let (cap, worst) = (cfg.codegen.max_iterations as u64, u64::from(worst_case.iterations));
    if cap < worst {
        eprintln!(
            "warning: {name}: codegen.max_iterations = {cap} is below the estimated worst case of {worst} QP iterations \
             (manifest.json worst_case); capped steps return IterationLimit"
        );
    } else if cap < 2 * worst {
        // the worst is sampled and searched, not certified: a cap this close leaves little margin
        eprintln!(
            "warning: {name}: codegen.max_iterations = {cap} is within 2x of the estimated worst case of {worst} QP \
             iterations (manifest.json worst_case; sampled {}, falsified {}): inputs the search missed may reach the cap",
            worst_case.sampled_iterations,
            worst_case.falsified.as_ref().map_or("off".to_string(), |f| f.iterations.to_string())
        );
    }
    let source = config.and_then(Path::file_name).map(|f| f.to_string_lossy().into_owned());
    let mut archives = vec![];
    let mut binary_note = None;
    if let Some(fmu) = &emitted.fmu {
        let binary = super::archive::compile(fmu, &cfg.codegen.prefix);
        let fmu_name = format!("{}.fmu", cfg.codegen.prefix);
        let bytes = super::archive::controller_fmu(fmu, &binary).map_err(|source| {
            Error::Write(crate::emit::files::WriteError::Write { path: dir.join(&fmu_name), source })
        })?;
        binary_note = Some(match binary {
            super::archive::Binary::Built { entry, command, .. } => {
                format!("{fmu_name}: {} with {entry} ({command})", fmu.version)
            }
            super::archive::Binary::SourceOnly(why) => {
                eprintln!("warning: {name}: {fmu_name} is a source-only {} FMU (no binary): {why}", fmu.version);
                format!("{fmu_name}: {} with sources only", fmu.version)
            }
        });
        archives.push((fmu_name, bytes));
    }
    let files =
        crate::emit::files::files_with_manifest(&cfg, source.as_deref(), &tables, &emitted, &worst_case, archives);
    if check {
        let stale = crate::emit::files::stale(&dir, &files);
        if stale.is_empty() {
            say!("{}: up to date ({} files)", dir.display(), files.len());
            return Ok(());
        }
        let config = config.map_or(String::new(), |p| p.display().to_string());
        return Err(Error::Stale { dir, config, files: stale });
    }
    crate::emit::files::write_all(&dir, &files)?;
    say!(
        "{}: wrote {} to {} (tables {} bytes, state {} bytes)",
        name,
        files.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", "),
        dir.display(),
        emitted.footprint.table_bytes,
        emitted.footprint.state_bytes
    );
    if let Some(note) = binary_note {
        say!("{note}");
    }
    Ok(())
}
