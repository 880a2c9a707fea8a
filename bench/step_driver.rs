//! Replays a measurement feed through one generated Rust controller, one
//! `bench_step` call per line, for instruction counting under callgrind
//! (`--toggle-collect=bench_step --dump-after=bench_step`).
//!
//! `bench/instructions.sh` puts this file next to the generated module,
//! named `ctl.rs`, and builds it with `rustc --edition 2024 -C opt-level=3`.
//! Feed (stdin), one step a line: XN2_rpm WF_kg_s T5_K CLR_mil XACT_mil UACT_mil PLA_pct.

#[allow(dead_code, clippy::all)]
mod ctl;

use std::io::BufRead;

/// One controller step, kept out of line so that callgrind can attribute it.
#[unsafe(no_mangle)]
#[inline(never)]
pub fn bench_step(c: &mut ctl::Controller, y: &[ctl::Real; 6], pla_pct: ctl::Real) -> ctl::Output {
    c.step(y, pla_pct, None)
}

fn main() {
    let mut controller = Box::new(ctl::Controller::new());
    let (mut steps, mut checksum) = (0u64, 0.0f64);
    for line in std::io::stdin().lock().lines() {
        let line = line.expect("the feed is readable text");
        let v: Vec<f64> = line.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        if v.len() != 7 {
            continue;
        }
        let y: [ctl::Real; 6] = std::array::from_fn(|k| v[k] as ctl::Real);
        let out = bench_step(&mut controller, std::hint::black_box(&y), v[6] as ctl::Real);
        checksum += out.command_mil as f64 + out.qp_iterations as f64;
        steps += 1;
    }
    println!("{steps} steps, checksum {checksum:.6}");
}
