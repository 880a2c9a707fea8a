//! End-to-end: every config in `tests/bad-configs/` is rejected by the real
//! `mpcgen` binary with exit code 2 and a message that names the file, the
//! line and column, the field and what the field accepts — and nothing is
//! written. Each corpus file says in its first comment lines what is wrong
//! (`# wrong:`), which field the message must name (`# field:`, `none` for a
//! TOML syntax error that has no field), the message fragments it must
//! contain (`# expect: a | b`), and optionally which subcommand to run
//! (`# command: models | simulate`, default `build`; `scenario` runs
//! `simulate` on a good config with the file as its `--scenario`) and whether
//! the output directory comes from the config (`# out: config`) instead of `--out`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/bad-configs").canonicalize().expect("tests/bad-configs exists")
}

/// A fresh empty directory for one case.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-configs").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory can be created");
    dir
}

fn mpcgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mpcgen")).args(args).output().expect("the mpcgen binary runs")
}

fn listing(dir: &Path) -> Vec<(String, u64)> {
    let mut v: Vec<(String, u64)> = std::fs::read_dir(dir)
        .expect("directory is readable")
        .filter_map(|e| e.ok())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.metadata().map_or(0, |m| m.len())))
        .collect();
    v.sort();
    v
}

/// The directives of a corpus file.
struct Case {
    path: PathBuf,
    wrong: String,
    field: Option<String>,
    expect: Vec<String>,
    command: String,
    out_from_config: bool,
}

fn read_case(path: &Path) -> Case {
    let text = std::fs::read_to_string(path).expect("corpus file is readable");
    let directive = |key: &str| {
        text.lines()
            .take_while(|l| l.starts_with('#'))
            .find_map(|l| l.strip_prefix(&format!("# {key}: ")).map(|v| v.trim().to_string()))
    };
    let name = path.display();
    Case {
        path: path.to_path_buf(),
        wrong: directive("wrong").unwrap_or_else(|| panic!("{name}: no `# wrong:` line")),
        field: directive("field").filter(|f| f != "none"),
        expect: directive("expect")
            .unwrap_or_else(|| panic!("{name}: no `# expect:` line"))
            .split(" | ")
            .map(str::to_string)
            .collect(),
        command: directive("command").unwrap_or_else(|| "build".into()),
        out_from_config: directive("out").is_some_and(|o| o == "config"),
    }
}

/// The `file:line:col: ` prefix of the first error line about `file`, as (line, col).
fn located(stderr: &str, file: &str) -> Option<(usize, usize)> {
    stderr.lines().find_map(|l| {
        let rest = l.strip_prefix("error: ")?.strip_prefix(file)?.strip_prefix(':')?;
        let mut parts = rest.splitn(3, ':');
        let line = parts.next()?.parse().ok()?;
        let col = parts.next()?.parse().ok()?;
        parts.next()?.starts_with(' ').then_some((line, col))
    })
}

/// Run one case; `Err` says what was wrong with the response.
fn check(case: &Case) -> Result<(), String> {
    let cfg = case.path.to_str().expect("utf-8 path");
    let stem = case.path.file_stem().expect("file name").to_string_lossy().into_owned();
    let dir = scratch(&stem);
    let out = dir.join("out");
    let out_s = out.to_str().expect("utf-8 path");
    let corpus_before = listing(&corpus_dir());
    let output = match (case.command.as_str(), case.out_from_config) {
        ("build", true) => mpcgen(&["build", cfg]),
        ("build", false) => mpcgen(&["build", cfg, "--out", out_s]),
        ("models", _) => mpcgen(&["models", cfg, "--out", out_s]),
        ("simulate", _) => mpcgen(&["simulate", cfg, "--scenario", "snap-accel", "--out", out_s]),
        ("scenario", _) => {
            let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/transient-hydraulic.toml");
            mpcgen(&["simulate", good.to_str().expect("utf-8 path"), "--scenario", cfg, "--out", out_s])
        }
        (other, _) => return Err(format!("unknown command {other}")),
    };
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut problems = vec![];
    if output.status.code() != Some(2) {
        problems.push(format!("exit code {:?}, expected 2", output.status.code()));
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        problems.push("panic text on stderr".into());
    }
    if located(&stderr, cfg).is_none() {
        problems.push(format!("no `error: {cfg}:line:col: ` line"));
    }
    if let Some(field) = &case.field {
        if !stderr.contains(&format!("[{field}]")) {
            problems.push(format!("field [{field}] not named"));
        }
    }
    for fragment in &case.expect {
        if !stderr.contains(fragment.as_str()) {
            problems.push(format!("message lacks {fragment:?}"));
        }
    }
    if out.exists() {
        problems.push(format!("{} was created", out.display()));
    }
    if !listing(&dir).is_empty() {
        problems.push(format!("scratch directory not empty: {:?}", listing(&dir)));
    }
    if listing(&corpus_dir()) != corpus_before {
        problems.push("the corpus directory changed".into());
    }
    if problems.is_empty() { Ok(()) } else { Err(format!("{}\n  stderr: {stderr}", problems.join("; "))) }
}

#[test]
fn every_bad_config_exits_2_naming_file_location_field_and_what_is_allowed_and_writes_nothing() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("corpus is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 30, "the corpus has only {} configs", files.len());
    let mut failures = vec![];
    for path in &files {
        let case = read_case(path);
        let verdict = check(&case);
        let name = path.file_name().expect("file name").to_string_lossy().into_owned();
        println!("{} {name}: {} ({})", if verdict.is_ok() { "rejected" } else { "FAILED" }, case.wrong, case.command);
        if let Err(e) = verdict {
            failures.push(format!("{name}: {e}"));
        }
    }
    println!("{} of {} bad configs rejected cleanly", files.len() - failures.len(), files.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn an_unwritable_out_argument_exits_2_before_any_work_and_names_out() {
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/transient-hydraulic.toml");
    let cfg = cfg.to_str().expect("utf-8 path");
    let dir = scratch("unwritable-out");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a directory\n").expect("scratch file");
    let under_file = file.join("out");
    for out in ["/proc/mpcgen-unwritable/out", under_file.to_str().expect("utf-8 path")] {
        for args in [
            vec!["build", cfg, "--out", out],
            vec!["models", cfg, "--out", out],
            vec!["simulate", cfg, "--scenario", "snap-accel", "--out", out],
            vec!["report", cfg, "--out", out],
        ] {
            let o = mpcgen(&args);
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(stderr.contains("error: --out: output directory"), "{args:?}: {stderr}");
            assert!(stderr.contains(out), "{args:?} names the directory: {stderr}");
            assert!(stderr.contains("give a"), "{args:?} says what is needed: {stderr}");
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        }
    }
    assert_eq!(std::fs::read_to_string(&file).expect("still there"), "not a directory\n");
    assert_eq!(listing(&dir), vec![("a-file".to_string(), 16)]);
}
