//! Closed loop with the generated Rust and C against the reference controller.

use crate::common;
use common::{Impl, run};

#[test]
fn generated_controllers_track_the_reference_in_closed_loop() {
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        let scenario_names = mpcgen::sim::scenarios::BUILT_IN;
        for sc in scenario_names {
            let mut s = mpcgen::sim::scenarios::built_in(sc).unwrap();
            s.duration_s = s.duration_s.min(40.0);
            let r = run(name, prefix, Impl::Reference, &s);
            for (which, present) in [(Impl::Rust, has_rust), (Impl::C, has_c)] {
                if !present {
                    continue;
                }
                let g = run(name, prefix, which, &s);
                assert_eq!(r.samples.len(), g.samples.len(), "{name} {sc} {which:?}: runs of different length");
                let worst =
                    r.samples.iter().zip(&g.samples).map(|(a, b)| (a.clr_mil - b.clr_mil).abs()).fold(0.0, f64::max);
                let worst_u = r
                    .samples
                    .iter()
                    .zip(&g.samples)
                    .map(|(a, b)| (a.command_mil - b.command_mil).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "{name} {sc} {which:?}: worst clearance difference {worst:.2e} mil, command {worst_u:.2e} mil"
                );
                // the loops are contractive (no chatter riding the limit, see
                // `weights.slack_linear`), so step-level differences of ~1e-9 mil stay small
                assert!(worst <= 0.01, "{name} {sc} {which:?}: clearance differs by {worst} mil");
                // commands too: riding the limit the QP is degenerate (every clearance
                // row sits on it), and with the stiffer slack of the hydraulic flight
                // configs a step-level 1e-12 difference moves the command by up to
                // 0.08 mil of the 100 mil stroke for a sample (measured), while the
                // clearance agrees to 2.4e-3 mil
                assert!(worst_u <= 0.1, "{name} {sc} {which:?}: command differs by {worst_u} mil");
            }
        }
    }
}
