//! The `mpcgen` command line, as a library function so that end-to-end tests
//! can drive exactly what the binary runs. Exit codes: 0 success, 1 failure
//! while running, 2 bad input (config, scenario, arguments).

use crate::config::Config;
use crate::{report, scenarios, sim};
use clap::{Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "mpcgen",
    version,
    about = "Rate-based LPV MPC generator for turbofan tip-clearance control (DeCastro 2007)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerChoice {
    /// Open loop: the actuator holds `--uact`.
    None,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario on the truth engine described by a config.
    Simulate {
        /// Controller design (config.toml).
        config: PathBuf,
        /// Built-in scenario (snap-accel, takeoff, thrust-reverse, aircraft-stall, reburst) or a scenario TOML file.
        #[arg(long)]
        scenario: String,
        /// Which controller closes the loop.
        #[arg(long, value_enum, default_value = "none")]
        controller: ControllerChoice,
        /// Open-loop actuator command [mil].
        #[arg(long, default_value_t = 0.0)]
        uact: f64,
        /// Output directory for trajectory.csv, summary.json and plots.
        #[arg(long)]
        out: PathBuf,
    },
    /// Trim, linearise and build both model kinds' tables; validate them on snap-accel.
    Models {
        /// Controller design (config.toml).
        config: PathBuf,
        /// Output directory for tables.json, model_report.json and plots.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the built-in default config (the paper's transient hydraulic case) to a file.
    Init {
        /// File to create (refuses to overwrite).
        file: PathBuf,
    },
}

/// A failure and the exit code it maps to.
struct Failure {
    code: u8,
    message: String,
}

fn bad_input(message: impl Into<String>) -> Failure {
    Failure { code: 2, message: message.into() }
}

fn failed(message: impl Into<String>) -> Failure {
    Failure { code: 1, message: message.into() }
}

fn load_config(path: &Path) -> Result<Config, Failure> {
    Config::load(path)
        .map_err(|errs| bad_input(errs.iter().map(|e| format!("error: {e}")).collect::<Vec<_>>().join("\n")))
}

fn simulate(
    config: &Path,
    scenario: &str,
    _controller: ControllerChoice,
    uact: f64,
    out: &Path,
) -> Result<(), Failure> {
    let cfg = load_config(config)?;
    let scenario = scenarios::load(scenario).map_err(|e| bad_input(format!("error: {e}")))?;
    if !uact.is_finite() {
        return Err(bad_input(format!("error: --uact {uact} must be a finite command in mil")));
    }
    let engine = cfg.truth_engine();
    let x0 = sim::initial_state(&engine, &scenario, uact).map_err(|e| failed(format!("error: {e}")))?;
    let timing = sim::Timing { sample_time_s: cfg.timing.sample_time_s, substeps: cfg.timing.engine_substeps };
    let traj = sim::run(&engine, &scenario, timing, x0, &mut sim::OpenLoop { uact_mil: uact });
    let limit = cfg.constraints.clearance_limit_mil;
    let summary = traj.summary(limit, timing.sample_time_s);
    let svg = report::trajectory_svg(&traj, limit, &format!("{} — open loop, UACT = {uact} mil", scenario.name))
        .map_err(|e| failed(format!("error: plotting: {e}")))?;
    report::write_file(&out.join("trajectory.csv"), &report::trajectory_csv(&traj)).map_err(failed)?;
    report::write_file(&out.join("summary.json"), &report::summary_json(&summary)).map_err(failed)?;
    report::write_file(&out.join("trajectory.svg"), &svg).map_err(failed)?;
    println!(
        "{}: min clearance {:.3} mil at {:.2} s (limit {:.1} mil, max violation {:.3} mil); wrote {}",
        scenario.name,
        summary.min_clearance_mil,
        summary.t_min_clearance_s,
        limit,
        summary.max_violation_mil,
        out.display()
    );
    Ok(())
}

fn models(config: &Path, out: &Path) -> Result<(), Failure> {
    let cfg = load_config(config)?;
    let built = crate::model_report::build(&cfg).map_err(|e| failed(format!("error: {}: {e}", config.display())))?;
    let tables = serde_json::json!({ "rlpv": built.rlpv, "jacobian": built.jacobian });
    let est = crate::model_report::estimator_svg(&built).map_err(|e| failed(format!("error: plotting: {e}")))?;
    let pred = crate::model_report::predictions_svg(&built).map_err(|e| failed(format!("error: plotting: {e}")))?;
    let json = |v: &dyn erased::Json| v.pretty();
    report::write_file(&out.join("tables.json"), &json(&tables)).map_err(failed)?;
    report::write_file(&out.join("model_report.json"), &json(&built.report)).map_err(failed)?;
    report::write_file(&out.join("estimators.svg"), &est).map_err(failed)?;
    report::write_file(&out.join("predictions.svg"), &pred).map_err(failed)?;
    let r = &built.report.ratios;
    println!(
        "models: {} grid points, R-LPV/Jacobian residual XN2 {:.2}, CLR {:.2}; CLR p-step prediction {:.2}; wrote {}",
        built.report.grid_pla_pct.len(),
        r.residual_xn2,
        r.residual_clr,
        r.prediction_clr,
        out.display()
    );
    Ok(())
}

/// Pretty JSON of anything serialisable, without a generic at the call site.
mod erased {
    pub trait Json {
        fn pretty(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn pretty(&self) -> String {
            serde_json::to_string_pretty(self).expect("tables and reports serialise") + "\n"
        }
    }
}

fn init(file: &Path) -> Result<(), Failure> {
    if file.exists() {
        return Err(bad_input(format!("error: {} exists; not overwriting it", file.display())));
    }
    let text = format!(
        "# mpcgen controller design: the paper's transient hydraulic case (DeCastro 2007, Fig. 5-7).\n\
         # Every field below is the default; delete any you do not want to change.\n\n{}",
        Config::default().to_toml()
    );
    report::write_file(file, &text).map_err(bad_input)?;
    println!("wrote {}", file.display());
    Ok(())
}

/// Run the command line with `args` (the first is the program name) and
/// return the process exit code.
pub fn run<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            // --help and --version are successes; usage errors are bad input
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match &cli.command {
        Command::Simulate { config, scenario, controller, uact, out } => {
            simulate(config, scenario, *controller, *uact, out)
        }
        Command::Models { config, out } => models(config, out),
        Command::Init { file } => init(file),
    };
    match result {
        Ok(()) => 0,
        Err(f) => {
            eprintln!("{}", f.message);
            f.code
        }
    }
}
