//! mpcgen: offline generator of rate-based LPV model predictive tip-clearance
//! controllers (DeCastro 2007). Data flows one way:
//! config -> engine -> trims -> models -> tables -> files.

// `!(x > y)` is used on purpose: it is also true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod closed_loop;
pub mod codegen;
pub mod config;
pub mod discretize;
pub mod engine;
pub mod estimator;
pub mod fault_policy;
pub mod interp;
pub mod kalman;
pub mod linearize;
pub mod lpv;
pub mod model_report;
pub mod mpc_qp;
pub mod output;
pub mod predict;
pub mod qp_dump;
pub mod reference;
pub mod report;
pub mod rng;
pub mod scenarios;
pub mod sim;
pub mod study;
pub mod tables;
pub mod trim;
pub mod validation;
pub mod worst_case;
