//! Sensor faults in the emitted controllers (policy: `mpcgen::design::fault_policy`).
//!
//! - A clearance-probe dropout (NaN for 0.5 s) centred on the takeoff pinch:
//!   the clearance stays within 0.5 mil of the limit (of the fault-free run's
//!   minimum where that is already lower: the slow thermal actuator) and the
//!   controller is back to `Optimal` when the probe returns; Rust and C bitwise equal.
//! - proptest over fault patterns per channel (NaN, ±inf, ±1e30, stale, fan
//!   speed far off the grid, PLA faults) injected into a closed-loop feed:
//!   every command finite and inside the stroke, statuses and fault bits as
//!   documented, Rust = C bitwise, the reference (the specification) = the
//!   generated code (same statuses and bits, commands to 1e-2 mil as in
//!   `properties.rs`), QP iterations never above the cap.
//!
//! MPCGEN_FAULT_CASES=N per config (default 8) and MPCGEN_PROPTEST_SEED=S override.

use crate::common;
use common::{Impl, run_faulted};
use mpcgen::design::fault_policy::{FAULT_CHANNEL_BITS, FAULT_PLA};
use mpcgen::design::tables::ControllerTables;
use mpcgen::reference::controller::ReferenceController;
use mpcgen::sim::{self, FaultChannel, FaultReading, SensorFault};
use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, RngSeed, TestRunner};
use runtime::StepReport;

const OPTIMAL: u8 = 0;
const QP_FAILED: u8 = 2;
const BAD_INPUT: u8 = 3;
const SAFE_MODE: u8 = 4;

fn same_bits(a: &StepReport, b: &StepReport) -> bool {
    a.command_mil.to_bits() == b.command_mil.to_bits()
        && (a.status, a.iterations, a.faults) == (b.status, b.iterations, b.faults)
        && a.slack_mil.to_bits() == b.slack_mil.to_bits()
}

#[test]
fn a_clearance_probe_dropout_during_takeoff_stays_near_the_limit_and_recovers() {
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        assert!(has_rust && has_c, "{name}: both languages are shipped");
        let cfg = common::config(name);
        let limit = cfg.constraints.clearance_limit_mil;
        let ts = cfg.timing.sample_time_s;
        let mut s = mpcgen::sim::scenarios::built_in("takeoff").unwrap();
        s.duration_s = s.duration_s.min(30.0);
        // the dropout is centred on the pinch of the fault-free run: the worst place to lose the probe
        let (clean, _) = run_faulted(name, prefix, Impl::Rust, &s, sim::Faults::NONE, |_| {});
        let pinch = clean.samples.iter().min_by(|a, b| a.clr_mil.total_cmp(&b.clr_mil)).unwrap();
        // on the sample grid (a start between two samples would leave the count of
        // 25 samples to the rounding of the pinch time)
        let start_s = ((pinch.t_s - 0.25) / ts).round().max(0.0) * ts;
        let dropout = SensorFault {
            channel: FaultChannel::Output(3),
            reading: FaultReading::Value(f64::NAN),
            start_s,
            duration_s: 0.5,
        };
        let faults = sim::Faults { sensor_faults: [Some(dropout), None, None, None], ..sim::Faults::NONE };
        let (rust, rr) = run_faulted(name, prefix, Impl::Rust, &s, faults, |_| {});
        let (_, cr) = run_faulted(name, prefix, Impl::C, &s, faults, |_| {});
        assert!(rr.iter().zip(&cr).all(|(a, b)| same_bits(a, b)), "{name}: Rust and C differ under the dropout");
        let worst = rust.samples.iter().map(|x| x.clr_mil).fold(f64::INFINITY, f64::min);
        let in_window: Vec<usize> = (0..rr.len()).filter(|&k| dropout.active(rust.samples[k].t_s, ts)).collect();
        assert_eq!(in_window.len(), 25, "{name}: 0.5 s at 50 Hz");
        for &k in &in_window {
            assert_eq!((rr[k].status, rr[k].faults & FAULT_CHANNEL_BITS), (BAD_INPUT, 1 << 3), "{name} sample {k}");
        }
        let after = in_window[in_window.len() - 1] + 1;
        let rejected = rr[after].faults & (FAULT_CHANNEL_BITS | FAULT_PLA);
        assert_eq!((rr[after].status, rejected), (OPTIMAL, 0), "{name}: recovers at the first good sample");
        assert!(rr[after..].iter().all(|r| r.status == OPTIMAL), "{name}: stays Optimal after the dropout");
        eprintln!(
            "{name}: takeoff, CLR probe NaN for 0.5 s from t = {start_s:.2} s: worst clearance {worst:.3} mil \
             (fault-free {:.3} mil, limit {limit} mil)",
            pinch.clr_mil
        );
        // the slow thermal actuator cannot hold the limit even without faults (paper,
        // Fig. 9): there the dropout must not cost more than 0.5 mil over the fault-free run
        let floor = (limit - 0.5).min(pinch.clr_mil - 0.5);
        assert!(worst >= floor, "{name}: clearance {worst} mil below {floor} mil (limit {limit})");
    }
}

/// How a faulty reading looks.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Value(f64),
    Stale,
    /// Fan speed this far above the top of the grid [rpm] (only on XN2).
    OffGrid(f64),
}

#[derive(Clone, Debug)]
struct Injection {
    /// 0..6 measured channels, 6 PLA.
    channel: usize,
    kind: Kind,
    start: usize,
    len: usize,
}

fn injection() -> impl Strategy<Value = Injection> {
    let kind = prop_oneof![
        Just(Kind::Value(f64::NAN)),
        Just(Kind::Value(f64::INFINITY)),
        Just(Kind::Value(f64::NEG_INFINITY)),
        Just(Kind::Value(1e30)),
        Just(Kind::Value(-1e30)),
        Just(Kind::Stale),
        prop_oneof![Just(1e5), 100.0f64..3000.0].prop_map(Kind::OffGrid),
    ];
    (0usize..7, kind, 0usize..160, 1usize..90).prop_map(|(channel, kind, start, len)| Injection {
        channel,
        kind,
        start,
        len,
    })
}

fn cases_per_config() -> u32 {
    std::env::var("MPCGEN_FAULT_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(8)
}

/// Non-finite or ±1e30: no plausibility test can accept it.
fn absurd(v: f64) -> bool {
    !v.is_finite() || v.abs() >= 1e29
}

#[test]
fn fault_patterns_give_commands_in_the_stroke_documented_statuses_and_equal_implementations() {
    let seed = std::env::var("MPCGEN_PROPTEST_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(0x6661_756c_7473);
    let mut total_steps = 0usize;
    for &(name, prefix, _, _) in runtime::generated::GENERATED {
        let cfg = common::config(name);
        let tables = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let policy = tables.faults.clone();
        let (lo, hi) = (cfg.constraints.stroke_min_mil, cfg.constraints.stroke_max_mil);
        let ts = cfg.timing.sample_time_s;
        let grid_top = *tables.grid_rho_rpm.last().unwrap();
        let cap = cfg.codegen.max_iterations as u32;
        // a fault-free closed-loop feed through the snap acceleration
        let mut s = mpcgen::sim::scenarios::built_in("snap-accel").unwrap();
        s.duration_s = 5.0;
        let (feed, _) = run_faulted(name, prefix, Impl::Rust, &s, sim::Faults::NONE, |_| {});
        let reference = std::cell::RefCell::new(ReferenceController::new(tables, true));
        let steps = std::cell::Cell::new(0usize);
        let mut runner = TestRunner::new(PtConfig {
            cases: cases_per_config(),
            failure_persistence: None,
            rng_seed: RngSeed::Fixed(seed),
            ..PtConfig::default()
        });
        let result = runner.run(&proptest::collection::vec(injection(), 1..4), |injections| {
            let mut reference = reference.borrow_mut();
            reference.reset();
            let mut rust = common::controller(name, prefix, Impl::Rust);
            let mut c = common::controller(name, prefix, Impl::C);
            let mut applied = feed.samples[0].command_mil;
            let mut frozen = [None::<f64>; 7];
            let mut bad_run = 0u32;
            let mut prev_command = policy.safe_position_mil;
            for (k, smp) in feed.samples.iter().enumerate() {
                let o = &smp.measured;
                let mut v = [o[0], o[1], o[2], o[3], o[4], applied, smp.pla_pct];
                let mut absurd_in = [false; 7];
                for inj in &injections {
                    let on = k >= inj.start && k < inj.start + inj.len;
                    if !on {
                        frozen[inj.channel] = None;
                        continue;
                    }
                    let x = &mut v[inj.channel];
                    *x = match inj.kind {
                        Kind::Value(b) => b,
                        Kind::Stale => *frozen[inj.channel].get_or_insert(*x),
                        Kind::OffGrid(d) if inj.channel == 0 => grid_top + d,
                        Kind::OffGrid(_) => *x,
                    };
                    absurd_in[inj.channel] |= absurd(*x);
                }
                let y: [f64; 6] = [v[0], v[1], v[2], v[3], v[4], v[5]];
                let pla = v[6];
                let gr = rust.step(&y, pla, None);
                let gc = c.step(&y, pla, None);
                prop_assert!(same_bits(&gr, &gc), "sample {}: Rust {:?} vs C {:?}", k, gr, gc);
                prop_assert!(
                    gr.command_mil.is_finite() && gr.command_mil >= lo && gr.command_mil <= hi,
                    "command {}",
                    gr.command_mil
                );
                prop_assert!(gr.iterations <= cap, "{} QP iterations above the cap {}", gr.iterations, cap);
                // documented statuses and bits
                for (i, &a) in absurd_in.iter().enumerate() {
                    let bit = if i < 6 { 1 << i } else { FAULT_PLA };
                    prop_assert!(
                        !a || gr.faults & bit != 0,
                        "sample {}: absurd input {} not flagged ({:#x})",
                        k,
                        i,
                        gr.faults
                    );
                }
                let bad = gr.faults & (FAULT_CHANNEL_BITS | FAULT_PLA) != 0;
                bad_run = if bad { bad_run + 1 } else { 0 };
                let expect_safe = bad_run >= policy.safe_after_samples;
                prop_assert_eq!(
                    gr.status == SAFE_MODE,
                    expect_safe,
                    "sample {}: status {} after {} bad samples",
                    k,
                    gr.status,
                    bad_run
                );
                if bad && !expect_safe {
                    prop_assert!(
                        gr.status == BAD_INPUT || gr.status == QP_FAILED,
                        "sample {}: status {}",
                        k,
                        gr.status
                    );
                }
                if expect_safe {
                    let ramp = policy.safe_ramp(prev_command, ts).clamp(lo, hi);
                    prop_assert_eq!(gr.command_mil.to_bits(), ramp.to_bits(), "sample {}: safe-mode ramp", k);
                }
                // the reference runs the same policy
                let _ = reference.step_applying(&y, pla, Some(gr.command_mil));
                let rs = runtime::status_code(reference.last_status);
                prop_assert_eq!(reference.last_faults, gr.faults, "sample {}: fault bits vs the reference", k);
                if [OPTIMAL, BAD_INPUT, SAFE_MODE].contains(&gr.status) && rs != QP_FAILED {
                    prop_assert_eq!(rs, gr.status, "sample {}: status vs the reference", k);
                }
                if let Some(d) = reference
                    .last
                    .as_ref()
                    .filter(|d| d.status != mpcgen::reference::controller::StepStatus::SolverFailed)
                {
                    let dcmd = (gr.command_mil - d.own_command_mil).abs();
                    prop_assert!(dcmd <= 1e-2, "sample {}: command differs from the reference by {} mil", k, dcmd);
                }
                prev_command = gr.command_mil;
                applied = gr.command_mil;
                steps.set(steps.get() + 1);
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("{name}: {e}");
        }
        eprintln!("{name}: {} fault-pattern cases, {} steps", cases_per_config(), steps.get());
        total_steps += steps.get();
    }
    assert!(total_steps > 0);
}
