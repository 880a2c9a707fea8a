//! The real binary: exit codes and messages as a shell sees them.

use std::process::Command;

fn mpcgen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mpcgen")).args(args).output().expect("mpcgen runs")
}

#[test]
fn bad_config_exits_2_with_file_line_column_and_field() {
    let dir = std::env::temp_dir().join(format!("mpcgen-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[horizon]\np = 20\nm = 30\n").unwrap();
    let out =
        mpcgen(&["simulate", bad.to_str().unwrap(), "--scenario", "takeoff", "--out", dir.join("o").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:3:5") && err.contains("horizon.m = 30 must not exceed horizon.p = 20"), "{err}");
    assert!(!dir.join("o").exists());
}

#[test]
fn help_and_version_succeed() {
    assert!(mpcgen(&["--help"]).status.success());
    assert!(mpcgen(&["simulate", "--help"]).status.success());
    let v = mpcgen(&["--version"]);
    assert!(v.status.success() && String::from_utf8_lossy(&v.stdout).contains(env!("CARGO_PKG_VERSION")));
}
