//! Every generated C controller under AddressSanitizer and
//! UndefinedBehaviorSanitizer: a small driver, compiled with gcc and the
//! product's strict flags plus `-fsanitize=address,undefined
//! -fno-sanitize-recover=all`, runs a fault feed (a 24 s closed-loop record with
//! NaN, ±inf, ±1e30, stale values, off-grid fan speeds, long dropouts into
//! safe mode and pseudo-random bit patterns in every channel and PLA). The
//! run must be clean, every command finite and inside the stroke, and each
//! output bitwise equal to the generated Rust controller's on the same feed.
//! Skipped (with a message) where gcc or the sanitizer runtimes are missing.

use crate::common;
use common::{Impl, run_faulted};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const FLAGS: [&str; 10] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-ffp-contract=off",
    "-O1",
    "-g",
    "-fsanitize=address,undefined",
    "-fno-sanitize-recover=all",
];

fn scratch() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_sanitizers");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whether gcc can build and run a sanitized program here.
fn sanitizers_available() -> Result<(), String> {
    let dir = scratch();
    let src = dir.join("probe.c");
    std::fs::write(&src, "int main(void) { return 0; }\n").unwrap();
    let exe = dir.join("probe");
    let out = Command::new("gcc")
        .args(FLAGS)
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .map_err(|e| format!("gcc not runnable: {e}"))?;
    if !out.status.success() {
        return Err(format!("gcc cannot link libasan/libubsan: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    let run = Command::new(&exe).output().map_err(|e| format!("sanitized probe does not run: {e}"))?;
    if !run.status.success() {
        return Err(format!("sanitized probe fails: {}", String::from_utf8_lossy(&run.stderr).trim()));
    }
    Ok(())
}

/// The driver: reads `y0..y5 pla` per line, prints `command status iterations faults clr_estimate` per line.
fn driver(prefix: &str) -> String {
    format!(
        r#"#include <stdio.h>
#include <stdlib.h>
#include "{prefix}.h"
int main(void)
{{
    {prefix}_state s;
    char line[1024];
    {prefix}_init(&s);
    while (fgets(line, sizeof line, stdin)) {{
        {prefix}_real y[6];
        double v[7];
        char *p = line, *end;
        int k;
        {prefix}_output o;
        for (k = 0; k < 7; k++) {{
            v[k] = strtod(p, &end);
            p = end;
        }}
        for (k = 0; k < 6; k++) {{
            y[k] = ({prefix}_real)v[k];
        }}
        o = {prefix}_step(&s, y, ({prefix}_real)v[6], NULL);
        printf("%a %d %d %u %a\n", (double)o.command_mil, (int)o.status, o.qp_iterations, o.faults, (double)o.clr_estimate_mil);
    }}
    return 0;
}}
"#
    )
}

/// A deterministic fault feed over a closed-loop record: (y, PLA) per sample.
fn fault_feed(name: &str, prefix: &str) -> Vec<[f64; 7]> {
    let mut s = mpcgen::sim::scenarios::built_in("snap-accel").unwrap();
    s.duration_s = 24.0;
    let (t, _) = run_faulted(name, prefix, Impl::Rust, &s, mpcgen::sim::Faults::NONE, |_| {});
    let kinds = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e30, -1e30, 1e5];
    let mut lcg: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rows = vec![];
    let mut injected = std::collections::BTreeSet::new();
    for (k, smp) in t.samples.iter().enumerate() {
        let o = &smp.measured;
        let mut v = [o[0], o[1], o[2], o[3], o[4], o[5], smp.pla_pct];
        let block = k / 20;
        match k {
            // every channel and PLA in turn, each fault kind, 10 samples each
            0..=839 if k % 20 < 10 => {
                let (channel, kind) = (block % 7, (block / 7) % kinds.len());
                v[channel] = kinds[kind];
                injected.insert((channel, kind));
            }
            // stale: the whole vector frozen for 1 s
            840..=889 => v = rows[839],
            // a long dropout of every channel: safe mode, then recovery
            920..=999 => v = [f64::NAN; 7],
            // pseudo-random bit patterns in one channel at a time
            1000..=1079 => {
                lcg = lcg.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                v[k % 7] = f64::from_bits(lcg);
            }
            _ => {}
        }
        rows.push(v);
    }
    assert!(rows.len() > 1100, "the feed covers every window: {} samples", rows.len());
    assert_eq!(injected.len(), 7 * kinds.len(), "every channel and PLA got every fault kind");
    rows
}

fn format_value(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:e}")
    }
}

/// Parse C's `%a` hexadecimal float.
fn parse_hex_float(s: &str) -> f64 {
    let (neg, s) = s.strip_prefix('-').map_or((false, s), |r| (true, r));
    if s == "inf" {
        return if neg { f64::NEG_INFINITY } else { f64::INFINITY };
    }
    if s == "nan" {
        return f64::NAN;
    }
    let s = s.strip_prefix("0x").expect("%a starts with 0x");
    let (mant, exp) = s.split_once('p').expect("%a has an exponent");
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let mut m = u64::from_str_radix(int, 16).unwrap() as f64;
    let mut scale = 1.0 / 16.0;
    for c in frac.chars() {
        m += c.to_digit(16).unwrap() as f64 * scale;
        scale /= 16.0;
    }
    let v = m * 2f64.powi(exp.parse().unwrap());
    if neg { -v } else { v }
}

#[test]
fn every_generated_c_controller_runs_a_fault_feed_clean_under_asan_and_ubsan() {
    if let Err(why) = sanitizers_available() {
        mpcgen_e2e::skip(&format!("the C sanitizer test cannot run: {why}"));
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated");
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        if !has_c {
            continue;
        }
        let cfg = common::config(name);
        let (lo, hi) = (cfg.constraints.stroke_min_mil, cfg.constraints.stroke_max_mil);
        let dir = scratch();
        let drv = dir.join(format!("{prefix}_driver.c"));
        std::fs::write(&drv, driver(prefix)).unwrap();
        let exe = dir.join(format!("{prefix}_driver"));
        let gen_dir = root.join(name);
        let build = Command::new("gcc")
            .args(FLAGS)
            .arg("-I")
            .arg(&gen_dir)
            .arg(&drv)
            .arg(gen_dir.join(format!("{prefix}.c")))
            .arg("-o")
            .arg(&exe)
            .output()
            .unwrap();
        assert!(build.status.success(), "{name}: {}", String::from_utf8_lossy(&build.stderr));
        let feed = fault_feed(name, prefix);
        let input: String =
            feed.iter().map(|v| v.iter().map(|x| format_value(*x)).collect::<Vec<_>>().join(" ") + "\n").collect();
        let mut child = Command::new(&exe)
            .env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
            .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        {
            use std::io::Write;
            child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
        }
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && stderr.trim().is_empty(), "{name}: sanitized run failed: {stderr}");
        let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
        assert_eq!(lines.len(), feed.len(), "{name}: one output line per sample");
        let mut rust = has_rust.then(|| common::controller(name, prefix, Impl::Rust));
        let mut statuses = [0usize; 5];
        for (k, (line, v)) in lines.iter().zip(&feed).enumerate() {
            let f: Vec<&str> = line.split(' ').collect();
            let command = parse_hex_float(f[0]);
            let status: u8 = f[1].parse().unwrap();
            let iterations: u32 = f[2].parse().unwrap();
            let faults: u32 = f[3].parse().unwrap();
            let estimate = parse_hex_float(f[4]);
            assert!(command.is_finite() && command >= lo && command <= hi, "{name} sample {k}: command {command}");
            statuses[status as usize] += 1;
            if let Some(r) = rust.as_mut() {
                let g = r.step(&[v[0], v[1], v[2], v[3], v[4], v[5]], v[6], None);
                assert_eq!(
                    (g.command_mil.to_bits(), g.status, g.iterations, g.faults, g.clr_estimate_mil.to_bits()),
                    (command.to_bits(), status, iterations, faults, estimate.to_bits()),
                    "{name} sample {k}: Rust vs sanitized C"
                );
            }
        }
        eprintln!(
            "{name}: {} samples clean under ASan+UBSan; statuses optimal/iteration-limit/qp-failed/bad-input/safe-mode = {statuses:?}",
            feed.len()
        );
        assert!(statuses[3] > 0 && statuses[4] > 0, "{name}: the feed exercises the fault paths");
    }
}
