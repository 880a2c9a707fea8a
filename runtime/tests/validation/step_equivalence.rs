//! Step level: the generated Rust and C and the reference controller, fed
//! the same measurements, compute the same commands (to 1e-4 mil) and the
//! same clearance estimate (to 1e-9 mil: the estimator has no QP in it);
//! Rust and C agree bitwise.

use crate::common;
use common::{Impl, run};

#[test]
fn same_measurements_give_the_same_commands() {
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        let cfg = common::config(name);
        let sc = if cfg.horizon.p == 20 { "snap-accel" } else { "aircraft-stall" };
        let mut s = mpcgen::sim::scenarios::built_in(sc).unwrap();
        s.duration_s = 8.0;
        // a closed-loop record of measurements, replayed into every implementation
        let rec = run(name, prefix, Impl::Reference, &s);
        let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let mut reference = mpcgen::reference::controller::ReferenceController::new(tables, true);
        let mut rust = has_rust.then(|| common::controller(name, prefix, Impl::Rust));
        let mut c = has_c.then(|| common::controller(name, prefix, Impl::C));
        let mut applied = rec.samples[0].command_mil;
        let (mut worst_ref, mut worst_rc, mut worst_estimate) = (0.0f64, 0.0f64, 0.0f64);
        for smp in &rec.samples {
            let mut y = [0.0; 6];
            y.copy_from_slice(&smp.measured);
            y[5] = applied;
            let g = rust.as_mut().map(|x| x.step(&y, smp.pla_pct, None));
            let h = c.as_mut().map(|x| x.step(&y, smp.pla_pct, None));
            let decided = g.or(h).expect("a generated implementation").command_mil;
            // the reference applies the generated command, so all estimators see the
            // same inputs; compare the decisions taken from the same state
            let _ = reference.step_applying(&y, smp.pla_pct, Some(decided));
            let own = reference.last.as_ref().unwrap().own_command_mil;
            let estimate = reference.last.as_ref().unwrap().estimate[mpcgen::engine::modelled::CLR];
            for x in [g, h].into_iter().flatten() {
                worst_ref = worst_ref.max((x.command_mil - own).abs());
                worst_estimate = worst_estimate.max((x.clr_estimate_mil - estimate).abs());
                assert_eq!(x.status, 0, "{name}: QP status at t = {}", smp.t_s);
            }
            if let (Some(g), Some(h)) = (g, h) {
                worst_rc = worst_rc.max((g.command_mil - h.command_mil).abs());
                assert_eq!(g.clr_estimate_mil.to_bits(), h.clr_estimate_mil.to_bits(), "{name} at t = {}", smp.t_s);
                assert_eq!((g.status, g.iterations), (h.status, h.iterations), "{name} at t = {}", smp.t_s);
            }
            applied = decided;
        }
        eprintln!(
            "{name}: worst |generated − reference| command {worst_ref:.2e} mil, clearance estimate {worst_estimate:.2e} mil, |Rust − C| {worst_rc:.2e} mil"
        );
        assert!(worst_estimate <= 1e-9, "{name}: clearance estimate {worst_estimate} mil from the reference's");
        // Clarabel's interior point, polished on its active set, against the
        // exact active-set solution
        assert!(worst_ref <= 1e-4, "{name}: {worst_ref}");
        assert!(worst_rc <= 1e-9, "{name}: Rust and C disagree by {worst_rc}");
    }
}
