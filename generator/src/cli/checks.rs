//! What the commands check before any work: the config, the output paths
//! and the estimated work.

use super::error::{Error, PathError};
use crate::config::{Config, ConfigError};
use crate::plant::{Plant, PlantError};
use std::path::Path;

/// Read and check a config file, and the FMU it names: its file, its
/// interface and every role (a problem is the config field's, located in it).
pub(super) fn load_config(path: &Path) -> Result<Config, Error> {
    load_config_and_plant(path).map(|(cfg, _)| cfg)
}

/// [`load_config`], keeping the plant it loaded.
pub(super) fn load_config_and_plant(path: &Path) -> Result<(Config, Plant), Error> {
    let cfg = Config::load(path)?;
    let (field, message) = match Plant::load(&cfg) {
        Ok(plant) => return Ok((cfg, plant)),
        Err(PlantError::Fmu(e)) => ("plant.path".to_string(), e.to_string()),
        Err(PlantError::Role { field, source }) => (format!("plant.{field}"), source.to_string()),
        Err(e @ PlantError::QuasiSteady(_)) => ("plant.quasi_steady_states".to_string(), e.to_string()),
    };
    Err(ConfigError::at_field(path, &field, message).into())
}

/// Fail early (before any work) if `--out` cannot be written.
pub(super) fn writable_out(out: &Path) -> Result<(), Error> {
    out_dir_problem(out).map_err(Error::Out)
}

/// The first of `path` and its ancestors that is a symbolic link to nothing.
fn dangling_link(path: &Path) -> Option<&Path> {
    path.ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| a.symlink_metadata().is_ok_and(|m| m.file_type().is_symlink()) && !a.exists())
}

/// Why files cannot be written into the directory `dir`, if they cannot.
pub(super) fn out_dir_problem(dir: &Path) -> Result<(), PathError> {
    if let Some(link) = dangling_link(dir) {
        return Err(PathError::DanglingDir { dir: dir.to_path_buf(), link: link.to_path_buf() });
    }
    Ok(crate::emit::files::check_writable(dir)?)
}

/// Why the file `file` cannot be written, if it cannot (checked before any work).
pub(super) fn out_file_problem(file: &Path) -> Result<(), PathError> {
    if file.is_dir() || file.file_name().is_none() {
        return Err(PathError::NotAFile { file: file.to_path_buf() });
    }
    if let Some(link) = dangling_link(file) {
        return Err(PathError::DanglingFile { file: file.to_path_buf(), link: link.to_path_buf() });
    }
    if file.exists() {
        // opening to append changes nothing in the file
        return std::fs::OpenOptions::new()
            .append(true)
            .open(file)
            .map(drop)
            .map_err(|source| PathError::FileNotWritable { file: file.to_path_buf(), source });
    }
    let parent = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    out_dir_problem(parent).map_err(|e| PathError::FileDir { file: file.to_path_buf(), source: Box::new(e) })
}

/// Work bound without `--allow-long`, in truth-engine RK4 steps (a
/// controlled sample counts [`MPC_SAMPLE_STEPS`] more): about a minute.
pub const MAX_WORK_STEPS: f64 = 5e7;
/// What one MPC sample (estimator, QP) costs, in truth-engine steps (measured: roughly 100).
const MPC_SAMPLE_STEPS: f64 = 100.0;

/// Estimated work of simulating `runs` (duration [s], closed by an MPC?) of `cfg`, in steps.
fn work_steps(cfg: &Config, runs: &[(f64, bool)]) -> f64 {
    let t = &cfg.timing;
    runs.iter()
        .map(|&(d, mpc)| {
            (d / t.sample_time_s).round() * (t.engine_substeps as f64 + if mpc { MPC_SAMPLE_STEPS } else { 0.0 })
        })
        .sum()
}

/// Refuse (bad input, naming the config's `timing.engine_substeps`) a run
/// whose estimated work is past [`MAX_WORK_STEPS`], unless `allow_long`;
/// then announce it.
pub(super) fn check_work(config: &Path, cfg: &Config, runs: &[(f64, bool)], allow_long: bool) -> Result<(), Error> {
    let steps = work_steps(cfg, runs);
    if steps <= MAX_WORK_STEPS {
        return Ok(());
    }
    let what = format!(
        "the work is estimated at {steps:.1e} steps ({} run(s) of samples × (engine_substeps = {} + {MPC_SAMPLE_STEPS} \
         per controlled sample), {} s of simulated time at sample_time_s = {})",
        runs.len(),
        cfg.timing.engine_substeps,
        runs.iter().map(|r| r.0).sum::<f64>(),
        cfg.timing.sample_time_s
    );
    if allow_long {
        eprintln!("note: {}: {what}; running it (--allow-long)", config.display());
        return Ok(());
    }
    Err(ConfigError::at_field(
        config,
        "timing.engine_substeps",
        format!(
            "{what}, past the bound of {MAX_WORK_STEPS:.0e} (about a minute); lower engine_substeps, shorten the \
             scenario, or give --allow-long"
        ),
    )
    .into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_past_the_bound_is_refused_unless_allowed() {
        let mut cfg = Config::default();
        // 0.02 s samples: 50 per simulated second
        assert_eq!(work_steps(&cfg, &[(10.0, false), (10.0, true)]), 500.0 * 20.0 + 500.0 * 120.0);
        cfg.timing.engine_substeps = 10_000;
        let long = [(120.0, false)]; // 6000 samples × 10000 = 6e7 steps
        assert!(work_steps(&cfg, &long) > MAX_WORK_STEPS);
        let Err(refused) = check_work(Path::new("c.toml"), &cfg, &long, false) else { panic!("not refused") };
        assert_eq!(refused.exit_code(), 2);
        let message = refused.report();
        assert!(
            message.starts_with("error: c.toml: [timing.engine_substeps] ")
                && message.contains("6.0e7 steps")
                && message.contains("--allow-long"),
            "{message}"
        );
        assert!(check_work(Path::new("c.toml"), &cfg, &long, true).is_ok());
        assert!(check_work(Path::new("c.toml"), &cfg, &[(100.0, false)], false).is_ok(), "5e7 is at the bound");
    }
}
