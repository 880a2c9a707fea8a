//! The full reference controller: estimator, the QP of each sample and its
//! solution by Clarabel. The generated controllers are proven equal to it.

pub mod controller;
pub mod estimator;
pub mod mpc_qp;
