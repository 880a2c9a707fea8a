//! From a config to the controller tables: trim and linearise the plant at
//! equispaced PLAs, form the LPV models, discretise, solve for Kalman gains,
//! condense the prediction, lay out the QP, and screen inputs. `tables`
//! holds the result: the one hand-off to the reference and the emitters.

pub mod discretize;
pub mod fault_policy;
pub mod interp;
pub mod kalman;
pub mod linearize;
pub mod lpv;
pub mod moves;
pub mod predict;
pub mod qp_layout;
pub mod tables;
