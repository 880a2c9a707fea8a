//! Workspace end-to-end tests, one binary (each module links the whole generator once): CLI → files → compile → compare.

mod any_config;
mod build_cli;
mod controller_fmu;
mod determinism;
mod dump_qp_cli;
mod export_fmu;
mod figures;
mod fmu_pipeline;
mod fmu_plants;
mod fmu_round_trip;
mod misra;
mod scheduled;
mod sil_fmpy;
mod models_cli;
mod simulate_cli;
mod tables_audit;
