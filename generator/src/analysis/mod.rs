//! What is computed about a design rather than for it: the worst-case QP
//! iterations and the falsification search for them, model validation, the
//! model and study reports, the states' time constants, plots, QP dumps and
//! sweeps (`mpcgen sweep`).

pub mod falsify;
pub mod model_report;
pub mod model_validation;
pub mod plots;
pub mod qp_dump;
pub mod study;
pub mod sweep;
pub mod time_constants;
pub mod worst_case;
