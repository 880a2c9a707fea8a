//! The `scheduled` prediction mode end to end: `mpcgen build` of the paper's
//! transient case with the quasi-LPV prediction (eq. 6) → the generated C and
//! Rust, fed the same takeoff, print their QP (H, f, G, w) every step → the
//! two agree bitwise, and their QP is the reference controller's, which
//! condenses the interpolated models along the predicted schedule by its own
//! code (`reference::controller::scheduled_prediction`, checked against
//! `predict::condense` in `models.rs`), not by the emitted stage kernels.

use crate::any_config::feed_line;
use mpcgen::config::Config;
use mpcgen::engine::modelled::UACT;
use mpcgen_e2e::{mpcgen, scratch_dir, workspace_root};
use std::path::Path;
use std::process::Command;

/// Prints, per step: command, status, iterations, then H, f, G, w, every
/// value as the hex of its IEEE 754 bits (f64), so equal lines are bitwise equal.
const C_DRIVER: &str = r#"
#include <stdio.h>
#include <string.h>
#include "PREFIX.h"
static void put(double x)
{
    unsigned long long b;
    memcpy(&b, &x, sizeof b);
    printf(" %016llx", b);
}
int main(void)
{
    static PREFIX_state s;
    double v[7];
    PREFIX_init(&s);
    while (scanf("%lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6]) == 7) {
        PREFIX_output o;
        int k;
        o = PREFIX_step(&s, v, v[6], NULL);
        printf("%d %d", (int)o.status, (int)o.qp_iterations);
        put(o.command_mil);
        for (k = 0; k < UPPER_NV * UPPER_NV; k++) put(s.hessian[k]);
        for (k = 0; k < UPPER_NV; k++) put(s.gradient[k]);
        for (k = 0; k < UPPER_NC * UPPER_NV; k++) put(s.rows[k]);
        for (k = 0; k < UPPER_NC; k++) put(s.bounds[k]);
        printf("\n");
    }
    return 0;
}
"#;

/// The same for the generated Rust module (`ctl.rs` next to it).
const RUST_DRIVER: &str = r#"
#[allow(dead_code, clippy::all)]
mod ctl;
use std::io::BufRead;
fn main() {
    let mut c = Box::new(ctl::Controller::new());
    for line in std::io::stdin().lock().lines() {
        let v: Vec<f64> = line.unwrap().split_whitespace().map(|t| t.parse().unwrap()).collect();
        let y: [f64; 6] = std::array::from_fn(|k| v[k]);
        let o = c.step(&y, v[6], None);
        let mut l = format!("{} {} {:016x}", o.status as i32, o.qp_iterations, o.command_mil.to_bits());
        let qp = c.last_qp();
        for x in qp.hessian.iter().chain(qp.gradient.iter()).chain(qp.rows.iter()).chain(qp.bounds.iter()) {
            l.push_str(&format!(" {:016x}", x.to_bits()));
        }
        println!("{l}");
    }
}
"#;

/// Run `exe` on the feed file: its output lines.
fn run(exe: &Path, feed: &Path) -> Vec<String> {
    let out = Command::new(exe).stdin(std::fs::File::open(feed).unwrap()).output().unwrap();
    assert!(out.status.success(), "{}", exe.display());
    String::from_utf8_lossy(&out.stdout).lines().map(str::to_string).collect()
}

/// Compile a driver, panicking with the compiler's message.
fn compile(mut cmd: Command) {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn scheduled_c_and_rust_agree_bitwise_and_their_qp_is_the_references() {
    let dir = scratch_dir("scheduled-paper-case");
    let text = std::fs::read_to_string(workspace_root().join("configs/transient-hydraulic.toml"))
        .unwrap()
        .replace("grid_points = 9", "grid_points = 9\nprediction = \"scheduled\"")
        .replace("prefix = \"tcc_transient_hydraulic\"", "prefix = \"ecu_sched\"")
        .replace("out_dir = \"../generated/transient-hydraulic\"", "out_dir = \"out\"");
    assert!(text.contains("prediction = \"scheduled\"") && text.contains("out_dir = \"out\""));
    let cfg_path = dir.join("config.toml");
    std::fs::write(&cfg_path, &text).unwrap();
    assert_eq!(mpcgen(&["build", cfg_path.to_str().unwrap()]), 0);
    let cfg = Config::load(&cfg_path).unwrap();
    let out = dir.join("out");
    let prefix = &cfg.codegen.prefix;
    let c_exe = out.join("driver_c");
    std::fs::write(out.join("driver.c"), C_DRIVER.replace("PREFIX", prefix).replace("UPPER", &prefix.to_uppercase()))
        .unwrap();
    let mut gcc = Command::new("gcc");
    gcc.args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-I"])
        .arg(&out)
        .arg(out.join("driver.c"))
        .arg(out.join(format!("{prefix}.c")))
        .arg("-o")
        .arg(&c_exe);
    compile(gcc);
    let rust_dir = out.join("rust");
    std::fs::create_dir_all(&rust_dir).unwrap();
    std::fs::copy(out.join(format!("{prefix}.rs")), rust_dir.join("ctl.rs")).unwrap();
    std::fs::write(rust_dir.join("main.rs"), RUST_DRIVER).unwrap();
    let rust_exe = rust_dir.join("driver");
    let mut rustc = Command::new("rustc");
    rustc.args(["--edition", "2024", "-C", "opt-level=3", "-o"]).arg(&rust_exe).arg(rust_dir.join("main.rs"));
    compile(rustc);

    // a takeoff in closed loop with the reference; replayed, the reference decides
    let mut sc = mpcgen::sim::scenarios::built_in("takeoff").unwrap();
    sc.duration_s = 12.0;
    let kind = mpcgen::sim::closed_loop::ControllerKind::Mpc { model: cfg.model.kind, constrained: true };
    let rec = mpcgen::sim::closed_loop::run(&cfg, kind, &sc, mpcgen::sim::Faults::NONE).unwrap();
    let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
    let mut reference = mpcgen::reference::controller::ReferenceController::new(tables, true);
    let (mut input, mut expected) = (String::new(), vec![]);
    let mut applied = rec.samples[0].command_mil;
    for s in &rec.samples {
        let mut o = s.measured.clone();
        o[UACT] = applied;
        input.push_str(&feed_line(&o, s.pla_pct));
        applied = reference.step(&o, s.pla_pct);
        expected.push(reference.last.as_ref().map(|d| d.qp.clone()));
    }
    let feed = out.join("feed.txt");
    std::fs::write(&feed, &input).unwrap();
    let (c_lines, rust_lines) = (run(&c_exe, &feed), run(&rust_exe, &feed));
    assert_eq!(c_lines.len(), rec.samples.len());
    assert_eq!(rust_lines.len(), rec.samples.len());
    for (k, (c, r)) in c_lines.iter().zip(&rust_lines).enumerate() {
        assert_eq!(c, r, "C and Rust differ at step {k}");
    }

    // the QP against the reference's (same sizes; the slack row is last in both)
    let (nv, nc) = (cfg.horizon.m + 1, expected.iter().flatten().next().unwrap().g.nrows());
    let (mut worst, mut compared) = (0.0f64, 0);
    for (k, (line, qp)) in c_lines.iter().zip(&expected).enumerate() {
        let Some(qp) = qp else { continue };
        let v: Vec<f64> =
            line.split_whitespace().skip(3).map(|h| f64::from_bits(u64::from_str_radix(h, 16).unwrap())).collect();
        let scale = |x: f64| 1.0 + x.abs();
        let mut d = 0.0f64;
        for i in 0..nv {
            for j in 0..nv {
                d = d.max((v[i * nv + j] - qp.hessian[(i, j)]).abs() / scale(qp.hessian[(i, j)]));
            }
            d = d.max((v[nv * nv + i] - qp.gradient[i]).abs() / scale(qp.gradient[i]));
        }
        let (g, w) = (&v[nv * nv + nv..], &v[nv * nv + nv + nc * nv..]);
        for r in 0..nc {
            for j in 0..nv {
                d = d.max((g[j * nc + r] - qp.g[(r, j)]).abs() / scale(qp.g[(r, j)])); // G by column
            }
            d = d.max((w[r] - qp.w[r]).abs() / scale(qp.w[r]));
        }
        assert!(d <= 1e-9, "step {k}: generated QP data differ from the reference's by {d:e}");
        worst = worst.max(d);
        compared += 1;
    }
    eprintln!(
        "scheduled paper case: {compared} steps, C = Rust bitwise, worst relative QP-data difference from the reference {worst:.1e}"
    );
    assert!(compared > rec.samples.len() / 2, "too few QP steps: {compared}");
}
