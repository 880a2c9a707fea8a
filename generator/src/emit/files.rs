//! Writing and checking the generated files: all of them are rendered in
//! memory first, then each is written to a temporary file and renamed into
//! place, so a failure never leaves a half-written controller behind.

use crate::config::Config;
use crate::design::tables::ControllerTables;
use crate::emit::context::{DataBytes, Emitted};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Why files cannot be written into an output directory, found before any work.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// The nearest existing ancestor of the directory is a file.
    #[error(
        "output directory {} cannot be created: {} is a file, not a directory (give a directory path)",
        dir.display(),
        existing.display()
    )]
    NotADirectory { dir: PathBuf, existing: PathBuf },
    /// No entry can be created in the nearest existing ancestor.
    #[error(
        "output directory {} is not writable: cannot create entries in {}: {source} (give a writable directory)",
        dir.display(),
        existing.display()
    )]
    NotWritable { dir: PathBuf, existing: PathBuf, source: std::io::Error },
}

/// A write that failed; the message names the path.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A directory could not be created.
    #[error("cannot create {}: {source}", dir.display())]
    CreateDir { dir: PathBuf, source: std::io::Error },
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    /// A written temporary file could not be renamed into place.
    #[error("cannot move {} into place: {source}", path.display())]
    Move { path: PathBuf, source: std::io::Error },
}

/// One file in the manifest.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FileEntry {
    pub name: String,
    pub bytes: usize,
    /// FNV-1a 64-bit hash of the contents (hex).
    pub fnv1a64: String,
}

/// `manifest.json`: what a generated folder came from and what it holds.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Manifest {
    pub note: String,
    pub generator: String,
    pub version: String,
    pub config_hash: String,
    /// File name of the config it was built from (none: the built-in default).
    pub config_file: Option<String>,
    pub prefix: String,
    pub model_kind: String,
    pub prediction: String,
    pub precision: String,
    pub dimensions: serde_json::Value,
    /// Table and state bytes in the configured precision.
    pub table_bytes: usize,
    pub state_bytes: usize,
    /// Table (flash data) and state (RAM) bytes in each precision.
    pub footprint: Footprint,
    pub max_iterations: usize,
    /// Worst-case QP iterations found over the envelope: the larger of the
    /// sampled and the falsified count (`worst_case`).
    pub worst_case_iterations: u32,
    pub worst_case: WorstCase,
    pub files: Vec<FileEntry>,
}

/// Data sizes per precision (code size depends on the compiler and is not here).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Footprint {
    pub f32: DataBytes,
    pub f64: DataBytes,
}

/// The worst-case QP iterations as the manifest records them (estimated by
/// `analysis::worst_case`, which sits above the emitter).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorstCase {
    /// Largest QP iteration count found: the larger of the sampled and the
    /// falsified one (the manifest's `worst_case_iterations`).
    pub iterations: u32,
    /// Largest count over the samples.
    pub sampled_iterations: u32,
    /// Largest count in the closed loops alone (warm-started, as online).
    pub closed_loop_iterations: u32,
    /// QPs solved by the sampling.
    pub samples: usize,
    /// The falsification search's worst (absent when `codegen.falsification_budget` = 0).
    pub falsified: Option<Falsified>,
    /// How it was estimated.
    pub method: String,
}

/// The worst input the falsification search found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Falsified {
    /// Its iteration count.
    pub iterations: u32,
    /// The largest count of the search's starting points (the worst samples).
    pub seed_iterations: u32,
    /// QP solves allowed (`codegen.falsification_budget`) and spent.
    pub budget_solves: usize,
    pub solves: usize,
    /// The input, by name: estimator states, last input, PLA input, fan
    /// speed, command and set point, units in the names.
    #[serde(serialize_with = "in_order")]
    pub input: Vec<(String, f64)>,
    /// The warm-start working set (QP row indices, in order; empty: cold start).
    pub warm_rows: Vec<usize>,
}

/// Pairs as a JSON object, in their order.
fn in_order<S: serde::Serializer>(pairs: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(pairs.iter().map(|(k, v)| (k, v)))
}

/// FNV-1a 64-bit hash of a text, in hex (stable across platforms and versions).
pub fn fnv1a64(text: &str) -> String {
    fnv1a64_bytes(text.as_bytes())
}

/// [`fnv1a64`] of bytes.
pub fn fnv1a64_bytes(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// A file to write: name and contents.
pub type File = (String, Vec<u8>);

/// All files of a build: the emitted text files, then `archives` (the FMU),
/// the manifest last.
pub fn files_with_manifest(
    config: &Config,
    config_file: Option<&str>,
    tables: &ControllerTables,
    emitted: &Emitted,
    worst_case: &WorstCase,
    archives: Vec<File>,
) -> Vec<File> {
    let mut files: Vec<File> = emitted.files.iter().map(|(n, t)| (n.clone(), t.clone().into_bytes())).collect();
    files.extend(archives);
    let manifest = Manifest {
        note: "auto-generated by mpcgen build; do not edit".into(),
        generator: "mpcgen".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        config_hash: crate::emit::context::config_hash(config),
        config_file: config_file.map(str::to_string),
        prefix: config.codegen.prefix.clone(),
        model_kind: format!("{:?}", tables.model_kind).to_lowercase(),
        prediction: format!("{:?}", tables.prediction).to_lowercase(),
        precision: format!("{:?}", config.codegen.precision).to_lowercase(),
        dimensions: emitted.context_summary.clone(),
        table_bytes: emitted.footprint.table_bytes,
        state_bytes: emitted.footprint.state_bytes,
        footprint: Footprint { f32: emitted.footprint.f32, f64: emitted.footprint.f64 },
        max_iterations: config.codegen.max_iterations,
        worst_case_iterations: worst_case.iterations,
        worst_case: worst_case.clone(),
        files: files
            .iter()
            .map(|(n, c)| FileEntry { name: n.clone(), bytes: c.len(), fnv1a64: fnv1a64_bytes(c) })
            .collect(),
    };
    let json = serde_json::to_string_pretty(&manifest).expect("manifest serialises") + "\n";
    files.push(("manifest.json".into(), json.into_bytes()));
    files
}

/// The directories `create_dir_all(dir)` would create, outermost first.
fn missing_dirs(dir: &Path) -> Vec<PathBuf> {
    let mut missing: Vec<PathBuf> = dir
        .ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .take_while(|a| std::fs::symlink_metadata(a).is_err())
        .map(Path::to_path_buf)
        .collect();
    missing.reverse();
    missing
}

/// Check, before any work is done, that files can be written into `dir`:
/// its nearest existing ancestor must be a directory in which an entry can
/// be created (probed with a directory that is removed at once, so nothing
/// is left behind). The message says what is wrong and what is needed.
pub fn check_writable(dir: &Path) -> Result<(), OutDirError> {
    let existing = dir.ancestors().find(|a| a.as_os_str().is_empty() || a.exists()).unwrap_or(Path::new(""));
    let existing = if existing.as_os_str().is_empty() { Path::new(".") } else { existing };
    if !existing.is_dir() {
        return Err(OutDirError::NotADirectory { dir: dir.to_path_buf(), existing: existing.to_path_buf() });
    }
    // unique per process and call: builds may run concurrently (threads of one test binary)
    static PROBES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let probe = existing.join(format!(".mpcgen-probe-{}-{n}", std::process::id()));
    match std::fs::create_dir(&probe) {
        Ok(()) => {
            let _ = std::fs::remove_dir(&probe);
            Ok(())
        }
        Err(source) => {
            Err(OutDirError::NotWritable { dir: dir.to_path_buf(), existing: existing.to_path_buf(), source })
        }
    }
}

/// Remove what a failed [`write_all`] staged: its temporary files, then the
/// directories it created (innermost first; only if empty).
fn discard(staged: &[PathBuf], created: &[PathBuf]) {
    for t in staged {
        let _ = std::fs::remove_file(t);
    }
    for d in created.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
}

/// Write the files into `dir` (created if needed), each via a temporary file
/// and a rename. If any write fails, the temporary files and the directories
/// this call created are removed again.
pub fn write_all(dir: &Path, files: &[File]) -> Result<(), WriteError> {
    let created = missing_dirs(dir);
    if let Err(source) = std::fs::create_dir_all(dir) {
        discard(&[], &created);
        return Err(WriteError::CreateDir { dir: dir.to_path_buf(), source });
    }
    let mut staged = vec![];
    for (name, text) in files {
        let tmp = dir.join(format!(".{name}.mpcgen-tmp"));
        staged.push(tmp.clone());
        if let Err(source) = std::fs::write(&tmp, text) {
            discard(&staged, &created);
            return Err(WriteError::Write { path: tmp, source });
        }
    }
    for ((name, _), tmp) in files.iter().zip(&staged) {
        std::fs::rename(tmp, dir.join(name)).map_err(|source| WriteError::Move { path: tmp.clone(), source })?;
    }
    Ok(())
}

/// Names of the files in `dir` that differ from `files` (or are missing).
pub fn stale(dir: &Path, files: &[File]) -> Vec<String> {
    files
        .iter()
        .filter(|(name, bytes)| std::fs::read(dir.join(name)).map_or(true, |disk| &disk != bytes))
        .map(|(name, _)| dir.join(name).display().to_string())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("mpcgen-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_failed_write_removes_its_temp_files_and_the_directories_it_created() {
        let root = scratch("failed-write");
        let dir = root.join("new").join("deeper");
        // the second name points into a directory that does not exist, so its write fails
        let files = vec![("a.txt".to_string(), b"a\n".to_vec()), ("missing/b.txt".to_string(), b"b\n".to_vec())];
        let e = write_all(&dir, &files).unwrap_err();
        assert!(matches!(e, WriteError::Write { .. }) && e.to_string().contains("cannot write"), "{e}");
        assert_eq!(
            std::fs::read_dir(&root).unwrap().count(),
            0,
            "left behind: {:?}",
            std::fs::read_dir(&root).unwrap().collect::<Vec<_>>()
        );
        // and a good write puts every file in place, with no temporary files
        write_all(&dir, &files[..1]).unwrap();
        let names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, vec!["a.txt"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn writability_is_checked_without_leaving_anything_behind() {
        let root = scratch("writable");
        check_writable(&root.join("a").join("b")).unwrap();
        check_writable(&root).unwrap();
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 0, "the probe was not removed");
        let file = root.join("f");
        std::fs::write(&file, "").unwrap();
        let text = |dir: &Path| check_writable(dir).unwrap_err().to_string();
        assert!(text(&file.join("out")).contains("is a file, not a directory"));
        assert!(text(&file).contains("is a file, not a directory"));
        assert!(text(Path::new("/proc/mpcgen-no/out")).contains("is not writable"));
        let _ = std::fs::remove_dir_all(&root);
    }
}
