//! QP limits of the emitted controllers:
//! - the offline worst-case estimate in `manifest.json` is at least every
//!   iteration count the generated controllers show in closed loop (every
//!   built-in scenario, ≤ 40 s, as `closed_loop_generated.rs` runs them), and
//!   the cap is never exceeded;
//! - any run-time cap k (1..6) bounds every step's count (property over a feed);
//! - with a cap of 1 the loop stays safe: commands finite and inside the
//!   stroke, the clearance sane (the worst clearance is printed).

use crate::common;
use common::{Impl, run_faulted};
use mpcgen::sim;

fn manifest_worst_case(name: &str) -> u32 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated").join(name).join("manifest.json");
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    m["worst_case_iterations"].as_u64().expect("manifest.json has worst_case_iterations") as u32
}

#[test]
fn the_offline_worst_case_covers_every_closed_loop_count_and_the_cap_is_never_exceeded() {
    for &(name, prefix, _, _) in runtime::generated::GENERATED {
        let cfg = common::config(name);
        let cap = cfg.codegen.max_iterations as u32;
        let estimate = manifest_worst_case(name);
        let mut observed = 0;
        for sc in mpcgen::sim::scenarios::BUILT_IN {
            let mut s = mpcgen::sim::scenarios::built_in(sc).unwrap();
            s.duration_s = s.duration_s.min(40.0);
            let (_, reports) = run_faulted(name, prefix, Impl::Rust, &s, sim::Faults::NONE, |_| {});
            for r in &reports {
                assert!(r.iterations <= cap, "{name} {sc}: {} iterations above the cap {cap}", r.iterations);
                observed = observed.max(r.iterations);
            }
        }
        eprintln!(
            "{name}: worst QP iterations observed in closed loop {observed}, offline estimate {estimate}, cap {cap}"
        );
        assert!(estimate >= observed, "{name}: estimate {estimate} below the observed {observed}");
        assert!(estimate <= cap, "{name}: the shipped cap {cap} is below the estimate {estimate}");
    }
}

#[test]
fn a_run_time_cap_bounds_every_step() {
    let name = "flight-hydraulic";
    let cfg = common::config(name);
    let prefix = cfg.codegen.prefix.clone();
    let mut s = mpcgen::sim::scenarios::built_in("takeoff").unwrap();
    s.duration_s = 12.0;
    let (feed, _) = run_faulted(name, &prefix, Impl::Rust, &s, sim::Faults::NONE, |_| {});
    let (lo, hi) = (cfg.constraints.stroke_min_mil, cfg.constraints.stroke_max_mil);
    // every cap from 1 to 6 (a random draw of six could miss some)
    for cap in 1u32..=6 {
        let mut c = common::controller(name, &prefix, Impl::Rust);
        c.set_max_iterations(cap);
        let mut applied = feed.samples[0].command_mil;
        for smp in &feed.samples {
            let o = &smp.measured;
            let r = c.step(&[o[0], o[1], o[2], o[3], o[4], applied], smp.pla_pct, None);
            assert!(r.iterations <= cap, "{} iterations above the run-time cap {}", r.iterations, cap);
            assert!(r.command_mil.is_finite() && r.command_mil >= lo && r.command_mil <= hi, "cap {cap}: stroke");
            applied = r.command_mil;
        }
    }
}

#[test]
fn a_cap_of_one_iteration_keeps_the_loop_safe() {
    for &(name, prefix, _, _) in runtime::generated::GENERATED {
        let cfg = common::config(name);
        let (lo, hi) = (cfg.constraints.stroke_min_mil, cfg.constraints.stroke_max_mil);
        let limit = cfg.constraints.clearance_limit_mil;
        for sc in ["takeoff", "snap-accel"] {
            let mut s = mpcgen::sim::scenarios::built_in(sc).unwrap();
            s.duration_s = s.duration_s.min(30.0);
            let (free, _) = run_faulted(name, prefix, Impl::Rust, &s, sim::Faults::NONE, |_| {});
            let (t, reports) =
                run_faulted(name, prefix, Impl::Rust, &s, sim::Faults::NONE, |c| c.set_max_iterations(1));
            let capped = reports.iter().filter(|r| r.status == 1).count();
            assert!(reports.iter().all(|r| r.iterations <= 1 && r.command_mil.is_finite()));
            assert!(reports.iter().all(|r| r.command_mil >= lo && r.command_mil <= hi), "{name} {sc}: stroke");
            let worst = |t: &mpcgen::sim::Trajectory| t.samples.iter().map(|x| x.clr_mil).fold(f64::INFINITY, f64::min);
            let (w1, w) = (worst(&t), worst(&free));
            eprintln!(
                "{name} {sc}: cap 1: worst clearance {w1:.3} mil (uncapped {w:.3}, limit {limit}), {capped} of {} steps at the cap",
                reports.len()
            );
            assert!(capped > 0, "{name} {sc}: the cap is exercised");
            // one active-set change per sample, warm-started: the working set
            // catches up within a few samples; the clearance stays near the limit
            assert!(w1.is_finite() && w1 >= w.min(limit) - 2.0, "{name} {sc}: clearance {w1} with a cap of 1");
        }
    }
}
