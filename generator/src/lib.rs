//! mpcgen: offline generator of rate-based LPV model predictive tip-clearance
//! controllers (DeCastro 2007).
//!
//! The modules are the pipeline, in the order data flows through it, and a
//! module names only modules declared before it (`generator/tests/integration/layers.rs`
//! fails on an upward import):
//! config → engine → plant → design → reference / emit → sim → analysis → cli.

// `!(x > y)` is used on purpose: it is also true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// What the user wrote: the config schema, its checks and their diagnostics.
pub mod config;
/// The built-in truth engine: physics, no knowledge of configs or controllers.
pub mod engine;
/// The plant a config describes, as the design and the simulation see it.
pub mod plant;
/// Offline design: trim, linearise, discretise, Kalman gains, condensed
/// prediction, the tables — the one hand-off to the reference and the emitters.
pub mod design;
/// The reference controller (estimator, QP, Clarabel) the generated code must equal.
pub mod reference;
/// Tables → template contexts → files.
pub mod emit;
/// Closed loops: scenarios, the truth engine with any controller.
pub mod sim;
/// Studies over the design: worst case, model validation, reports, plots, QP dumps.
pub mod analysis;
/// The command line: one thin file per command.
pub mod cli;

/// The one error type every command returns, with its exit code.
pub use cli::Error;
