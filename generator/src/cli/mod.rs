//! The `mpcgen` command line, as a library function so that end-to-end tests
//! can drive exactly what the binary runs. Exit codes: 0 success, 1 failure
//! while running, 2 bad input (config, scenario, arguments, an output
//! directory that cannot be written, or a design the generator cannot
//! realise: a trim, model or Riccati equation that fails at a grid point).

use crate::analysis::plots;
use crate::config::{Config, ConfigError, Precision};
use crate::sim::{self, scenarios};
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
    /// Run even when the estimated work (samples × engine substeps × runs) is past the bound
    /// (5e7 steps, about a minute) of the commands that simulate (simulate, models, report, build).
    #[arg(long, global = true)]
    allow_long: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerChoice {
    /// Open loop: the actuator holds `--uact`.
    None,
    /// Reference MPC on the rate-based LPV model.
    Rlpv,
    /// Reference MPC on the Jacobian LPV model.
    Jacobian,
}

/// `mpcgen build --precision`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PrecisionChoice {
    F32,
    F64,
}

impl PrecisionChoice {
    fn precision(self) -> Precision {
        match self {
            PrecisionChoice::F32 => Precision::F32,
            PrecisionChoice::F64 => Precision::F64,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario on the truth engine described by a config.
    Simulate {
        /// Controller design (config.toml).
        config: PathBuf,
        #[arg(long, help = scenarios::help())]
        scenario: String,
        /// Which controller closes the loop.
        #[arg(long, value_enum, default_value = "none")]
        controller: ControllerChoice,
        /// Open-loop actuator command [mil] (controller `none` only).
        #[arg(long, default_value_t = 0.0)]
        uact: f64,
        /// Remove the clearance constraint (the LQG-like controller).
        #[arg(long)]
        unconstrained: bool,
        /// Corrupt the PLA the controller sees: `gain:1.05` (sensitivity) or
        /// `noise:0.06` (white noise of variance 0.06 × (100 % full scale)², i.e. σ ≈ 24.5 % PLA).
        #[arg(long)]
        pla_fault: Option<String>,
        /// Add sensor noise with the config's `estimator.measurement_std`.
        #[arg(long)]
        sensor_noise: bool,
        /// A sensor fault `<channel>:<nan|inf|-inf|stale|value>@<start_s>+<duration_s>`
        /// (channels xn2, wf, t5, clr, xact, uact, pla), e.g. `clr:nan@2.0+0.5`; up to 4.
        #[arg(long)]
        sensor_fault: Vec<String>,
        /// Seed of every noise source.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory for trajectory.csv, predictions.csv, summary.json and plots.
        #[arg(long)]
        out: PathBuf,
        /// Also write every step's QP as the reference controller saw it, one JSON object a line
        /// (header line first; see README "Performance").
        #[arg(long, value_name = "FILE.jsonl")]
        dump_qp: Option<PathBuf>,
    },
    /// Trim, linearise and build both model kinds' tables; validate them on snap-accel.
    Models {
        /// Controller design (config.toml).
        config: PathBuf,
        /// Output directory for tables.json, model_report.json and plots.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the paper's closed-loop study on configs and write report.md (Table 3, Fig. 7, Fig. 10 analogues).
    Report {
        /// Controller designs (config.toml), e.g. configs/*.toml.
        #[arg(required = true)]
        configs: Vec<PathBuf>,
        /// Output directory for report.md, report.json and figures.
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Generate the Rust and C controllers (and manifest.json) for a config.
    Build {
        /// Controller design (config.toml); without one, the built-in default (the paper's transient hydraulic case).
        config: Option<PathBuf>,
        /// Output directory (default: the config's codegen.out_dir, relative to the config file).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write nothing; exit 1 and name the files on disk that differ from what would be generated.
        #[arg(long)]
        check: bool,
        /// Build in this precision instead of codegen.precision. A variant that differs from the
        /// config's gets `_<precision>` after codegen.prefix and `-<precision>` after the default
        /// out_dir, so it can sit, and be compiled, next to the original.
        #[arg(long, value_enum)]
        precision: Option<PrecisionChoice>,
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

/// Fail early (exit 2, before any work) if `--out` cannot be written.
fn writable_out(out: &Path) -> Result<(), Failure> {
    out_dir_problem(out).map_err(|e| bad_input(format!("error: --out: {e}")))
}

/// The first of `path` and its ancestors that is a symbolic link to nothing.
fn dangling_link(path: &Path) -> Option<&Path> {
    path.ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| a.symlink_metadata().is_ok_and(|m| m.file_type().is_symlink()) && !a.exists())
}

/// Why files cannot be written into the directory `dir`, if they cannot.
fn out_dir_problem(dir: &Path) -> Result<(), String> {
    if let Some(link) = dangling_link(dir) {
        return Err(format!(
            "output directory {} cannot be created: {} is a symbolic link to nothing (give a directory path)",
            dir.display(),
            link.display()
        ));
    }
    crate::emit::files::check_writable(dir)
}

/// Why the file `file` cannot be written, if it cannot (checked before any work).
fn out_file_problem(file: &Path) -> Result<(), String> {
    if file.is_dir() || file.file_name().is_none() {
        return Err(format!("{} is a directory, not a file (give a file path)", file.display()));
    }
    if let Some(link) = dangling_link(file) {
        return Err(format!(
            "{} cannot be written: {} is a symbolic link to nothing (give a file path)",
            file.display(),
            link.display()
        ));
    }
    if file.exists() {
        // opening to append changes nothing in the file
        return std::fs::OpenOptions::new()
            .append(true)
            .open(file)
            .map(drop)
            .map_err(|e| format!("{} is not writable: {e} (give a writable file)", file.display()));
    }
    let parent = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    out_dir_problem(parent).map_err(|e| format!("{} cannot be written: {e}", file.display()))
}

/// Work bound without `--allow-long`, in truth-engine RK4 steps (a
/// controlled sample counts [`MPC_SAMPLE_STEPS`] more): about a minute.
pub const MAX_WORK_STEPS: f64 = 5e7;
/// What one MPC sample (estimator, QP) costs, in truth-engine steps (measured: roughly 100).
const MPC_SAMPLE_STEPS: f64 = 100.0;

/// Estimated work of simulating `runs` (duration [s], closed by an MPC?) of `cfg`, in steps.
fn work_steps(cfg: &Config, runs: &[(f64, bool)]) -> f64 {
    let t = &cfg.timing;
    runs.iter()
        .map(|&(d, mpc)| {
            (d / t.sample_time_s).round() * (t.engine_substeps as f64 + if mpc { MPC_SAMPLE_STEPS } else { 0.0 })
        })
        .sum()
}

/// Refuse (exit 2, naming the config's `timing.engine_substeps`) a run
/// whose estimated work is past [`MAX_WORK_STEPS`], unless `allow_long`;
/// then announce it.
fn check_work(config: &Path, cfg: &Config, runs: &[(f64, bool)], allow_long: bool) -> Result<(), Failure> {
    let steps = work_steps(cfg, runs);
    if steps <= MAX_WORK_STEPS {
        return Ok(());
    }
    let what = format!(
        "the work is estimated at {steps:.1e} steps ({} run(s) of samples × (engine_substeps = {} + {MPC_SAMPLE_STEPS} \
         per controlled sample), {} s of simulated time at sample_time_s = {})",
        runs.len(),
        cfg.timing.engine_substeps,
        runs.iter().map(|r| r.0).sum::<f64>(),
        cfg.timing.sample_time_s
    );
    if allow_long {
        eprintln!("note: {}: {what}; running it (--allow-long)", config.display());
        return Ok(());
    }
    let e = ConfigError::at_field(
        config,
        "timing.engine_substeps",
        format!(
            "{what}, past the bound of {MAX_WORK_STEPS:.0e} (about a minute); lower engine_substeps, shorten the \
             scenario, or give --allow-long"
        ),
    );
    Err(bad_input(format!("error: {e}")))
}

/// Largest `--threads`.
const MAX_THREADS: usize = 1024;

fn load_config(path: &Path) -> Result<Config, Failure> {
    Config::load(path)
        .map_err(|errs| bad_input(errs.iter().map(|e| format!("error: {e}")).collect::<Vec<_>>().join("\n")))
}

#[allow(clippy::too_many_arguments)]
fn simulate(
    config: &Path,
    scenario: &str,
    controller: ControllerChoice,
    uact: f64,
    unconstrained: bool,
    pla_fault: Option<&str>,
    sensor_noise: bool,
    sensor_fault: &[String],
    seed: u64,
    out: &Path,
    dump_qp: Option<&Path>,
    allow_long: bool,
) -> Result<(), Failure> {
    use crate::config::ModelKind;
    use crate::sim::closed_loop::{self, ControllerKind};
    let cfg = load_config(config)?;
    let scenario = scenarios::load(scenario).map_err(|e| bad_input(format!("error: {e}")))?;
    writable_out(out)?;
    if let Some(path) = dump_qp {
        out_file_problem(path).map_err(|e| bad_input(format!("error: --dump-qp: {e}")))?;
    }
    let stroke = (cfg.constraints.stroke_min_mil, cfg.constraints.stroke_max_mil);
    if !(uact.is_finite() && (stroke.0..=stroke.1).contains(&uact)) {
        return Err(bad_input(format!(
            "error: --uact {} must be a command in the config's stroke [{}, {}] mil",
            crate::config::readable(uact),
            stroke.0,
            stroke.1
        )));
    }
    let (pla_gain, pla_noise_std_pct) = match pla_fault {
        Some(f) => sim::parse_pla_fault(f).map_err(|e| bad_input(format!("error: {e}")))?,
        None => (1.0, 0.0),
    };
    if sensor_fault.len() > sim::MAX_SENSOR_FAULTS {
        return Err(bad_input(format!("error: at most {} --sensor-fault options", sim::MAX_SENSOR_FAULTS)));
    }
    let mut sensor_faults = [None; sim::MAX_SENSOR_FAULTS];
    for (slot, text) in sensor_faults.iter_mut().zip(sensor_fault) {
        *slot = Some(sim::parse_sensor_fault(text).map_err(|e| bad_input(format!("error: {e}")))?);
    }
    let faults = sim::Faults {
        sensor_faults,
        pla_gain,
        pla_noise_std_pct,
        sensor_noise_std: sensor_noise.then(|| {
            let m = cfg.estimator.measurement_std.to_array();
            [m[0], m[1], m[2], m[3], m[4]]
        }),
        seed,
    };
    if dump_qp.is_some() && controller == ControllerChoice::None {
        return Err(bad_input("error: --dump-qp needs a controller that solves QPs (--controller rlpv or jacobian)"));
    }
    let kind = match controller {
        ControllerChoice::None => ControllerKind::None,
        ControllerChoice::Rlpv => ControllerKind::Mpc { model: ModelKind::Rlpv, constrained: !unconstrained },
        ControllerChoice::Jacobian => ControllerKind::Mpc { model: ModelKind::Jacobian, constrained: !unconstrained },
    };
    check_work(config, &cfg, &[(scenario.duration_s, kind != ControllerKind::None)], allow_long)?;
    let timing = crate::sim::closed_loop::timing(&cfg);
    let mut dump = None;
    let traj = match kind {
        ControllerKind::Mpc { model, constrained } if dump_qp.is_some() => {
            let tables = crate::design::tables::ControllerTables::build(&cfg, model)
                .map_err(|e| failed(format!("error: {}: {e}", config.display())))?;
            let mut recorder = crate::analysis::qp_dump::QpRecorder::new(
                crate::reference::controller::ReferenceController::new(tables, constrained),
                constrained,
            );
            let traj = closed_loop::run_with_controller(&cfg, &scenario, faults, &mut recorder)
                .map_err(|e| failed(format!("error: {}: {e}", config.display())))?;
            dump = Some(recorder.to_jsonl(&config.display().to_string(), &scenario.name));
            traj
        }
        ControllerKind::None => {
            let engine = crate::plant::truth_engine(&cfg);
            let x0 = sim::initial_state(&engine, &scenario, uact).map_err(|e| failed(format!("error: {e}")))?;
            sim::run_with_faults(&engine, &scenario, timing, x0, &mut sim::OpenLoop { uact_mil: uact }, faults)
        }
        _ => closed_loop::run(&cfg, kind, &scenario, faults)
            .map_err(|e| bad_input(format!("error: {}: {e}", config.display())))?,
    };
    let limit = cfg.constraints.clearance_limit_mil;
    let summary = crate::sim::RunSummary::new(&traj, limit, timing.sample_time_s, &kind, pla_fault, seed);
    let every = (0.2 / timing.sample_time_s).round().max(1.0) as usize;
    let snapshots = plots::prediction_snapshots(&traj, timing.sample_time_s, every);
    let title = match kind {
        ControllerKind::None => format!("{} — open loop, UACT = {uact} mil", scenario.name),
        ControllerKind::Mpc { model, constrained } => format!(
            "{} — {} MPC{}",
            scenario.name,
            if model == ModelKind::Rlpv { "R-LPV" } else { "Jacobian LPV" },
            if constrained { "" } else { " without clearance constraint" }
        ),
    };
    let svg =
        plots::trajectory_svg(&traj, limit, &title, &snapshots).map_err(|e| failed(format!("error: plotting: {e}")))?;
    plots::write_file(&out.join("trajectory.csv"), &plots::trajectory_csv(&traj)).map_err(failed)?;
    if kind != ControllerKind::None {
        plots::write_file(&out.join("predictions.csv"), &plots::predictions_csv(&traj, timing.sample_time_s, every))
            .map_err(failed)?;
    }
    plots::write_file(&out.join("summary.json"), &pretty_json(&summary)).map_err(failed)?;
    plots::write_file(&out.join("trajectory.svg"), &svg).map_err(failed)?;
    if let (Some(path), Some(text)) = (dump_qp, &dump) {
        plots::write_file(path, text).map_err(failed)?;
    }
    let s = &summary.summary;
    println!(
        "{}: min clearance {:.3} mil at {:.2} s (limit {:.1} mil, max violation {:.3} mil); wrote {}",
        scenario.name,
        s.min_clearance_mil,
        s.t_min_clearance_s,
        limit,
        s.max_violation_mil,
        out.display()
    );
    Ok(())
}

fn models(config: &Path, out: &Path, allow_long: bool) -> Result<(), Failure> {
    let cfg = load_config(config)?;
    writable_out(out)?;
    // the models are validated on the first 8 s of snap-accel, open loop
    check_work(config, &cfg, &[(8.0, false)], allow_long)?;
    let built = crate::analysis::model_report::build(&cfg)
        .map_err(|e| bad_input(format!("error: {}: {e}", config.display())))?;
    let tables = serde_json::json!({ "rlpv": built.rlpv, "jacobian": built.jacobian });
    let est =
        crate::analysis::model_report::estimator_svg(&built).map_err(|e| failed(format!("error: plotting: {e}")))?;
    let pred =
        crate::analysis::model_report::predictions_svg(&built).map_err(|e| failed(format!("error: plotting: {e}")))?;
    plots::write_file(&out.join("tables.json"), &pretty_json(&tables)).map_err(failed)?;
    plots::write_file(&out.join("model_report.json"), &pretty_json(&built.report)).map_err(failed)?;
    plots::write_file(&out.join("estimators.svg"), &est).map_err(failed)?;
    plots::write_file(&out.join("predictions.svg"), &pred).map_err(failed)?;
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

/// Pretty JSON with a final newline.
fn pretty_json<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string_pretty(value).expect("tables, reports and summaries serialise") + "\n"
}

fn report_cmd(configs: &[PathBuf], out: &Path, threads: Option<usize>, allow_long: bool) -> Result<(), Failure> {
    use crate::analysis::study;
    let mut cases = vec![];
    for c in configs {
        let name = c.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| c.display().to_string());
        cases.push((name, load_config(c)?));
    }
    writable_out(out)?;
    if let Some(n) = threads.filter(|n| !(1..=MAX_THREADS).contains(n)) {
        return Err(bad_input(format!("error: --threads {n} must be in 1..={MAX_THREADS}")));
    }
    for (path, (case, cfg)) in configs.iter().zip(&cases) {
        // at most each built-in scenario's full length, closed loop
        let runs: Vec<(f64, bool)> = study::jobs(&[(case.clone(), cfg.clone())])
            .iter()
            .map(|j| (scenarios::built_in(&j.scenario).map_or(0.0, |s| s.duration_s), true))
            .collect();
        check_work(path, cfg, &runs, allow_long)?;
    }
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total = study::jobs(&cases).len() as u64;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} runs")
            .expect("static template")
            .progress_chars("=> "),
    );
    let result = study::run(&cases, threads, &|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let st = result.map_err(|e| bad_input(format!("error: {e}")))?;
    let md = st.markdown(&cases);
    plots::write_file(&out.join("report.md"), &md).map_err(failed)?;
    plots::write_file(&out.join("report.json"), &pretty_json(&st)).map_err(failed)?;
    for (case, cfg) in &cases {
        let limit = cfg.constraints.clearance_limit_mil;
        let runs: Vec<&study::Outcome> = st
            .outcomes
            .iter()
            .filter(|o| &o.case == case && o.fault.is_none() && study::Study::is_paper_run(o))
            .collect();
        let mut panels = vec![];
        for o in runs {
            let label = format!(
                "{} {}{}",
                o.scenario,
                if o.model == crate::config::ModelKind::Rlpv { "R-LPV" } else { "Jacobian" },
                if o.constrained { "" } else { " unconstr." }
            );
            panels.push(plots::Panel {
                y_label: format!("{label} [mil]"),
                series: vec![
                    plots::Series {
                        name: "CLR".into(),
                        points: o.trajectory.samples.iter().map(|s| (s.t_s, s.outputs.clr_mil)).collect(),
                        reference: false,
                    },
                    plots::Series {
                        name: "UACT/10".into(),
                        points: o
                            .trajectory
                            .samples
                            .iter()
                            .map(|s| (s.t_s, limit + s.outputs.uact_mil / 10.0))
                            .collect(),
                        reference: false,
                    },
                    plots::Series {
                        name: "limit".into(),
                        points: vec![(0.0, limit), (o.trajectory.samples.last().map_or(1.0, |s| s.t_s), limit)],
                        reference: true,
                    },
                ],
            });
        }
        let svg = plots::panels_svg(
            &format!("{case}: closed loop (clearance; actuator command offset to the limit, /10)"),
            "time [s]",
            &panels,
        )
        .map_err(|e| failed(format!("error: plotting: {e}")))?;
        plots::write_file(&out.join(format!("{case}.svg")), &svg).map_err(failed)?;
    }
    println!("{}", md);
    println!(
        "{} runs on {} threads in {:.1} s; wrote {}",
        st.outcomes.len(),
        st.threads,
        st.wall_time_s,
        out.display()
    );
    Ok(())
}

fn build(
    config: Option<&Path>,
    out: Option<&Path>,
    check: bool,
    precision: Option<Precision>,
    allow_long: bool,
) -> Result<(), Failure> {
    let (mut cfg, base) = match config {
        Some(p) => (load_config(p)?, p.parent().map(Path::to_path_buf).unwrap_or_default()),
        None => (Config::default(), PathBuf::new()),
    };
    if let Some(p) = precision {
        cfg = cfg.precision_variant(p).map_err(|e| bad_input(format!("error: --precision: {e}")))?;
    }
    let dir = match out {
        Some(o) => o.to_path_buf(),
        None => base.join(&cfg.codegen.out_dir),
    };
    if !check {
        out_dir_problem(&dir).map_err(|e| match (out, config) {
            (None, Some(p)) => bad_input(format!("error: {}", ConfigError::at_field(p, "codegen.out_dir", e))),
            _ => bad_input(format!("error: --out: {e}")),
        })?;
    }
    if let Some(p) = config {
        // the worst-case estimate closes the loop on its scenarios
        let runs: Vec<(f64, bool)> =
            crate::analysis::worst_case::scenarios().iter().map(|s| (s.duration_s, true)).collect();
        check_work(p, &cfg, &runs, allow_long)?;
    }
    let name = config.map_or("the built-in default".to_string(), |p| p.display().to_string());
    let tables = crate::design::tables::ControllerTables::build(&cfg, cfg.model.kind)
        .map_err(|e| bad_input(format!("error: {name}: {e}")))?;
    let emitted =
        crate::emit::context::emit(&cfg, &tables).map_err(|e| failed(format!("error: {name}: rendering: {e}")))?;
    let worst_case = crate::analysis::worst_case::estimate(&cfg, &tables);
    if (cfg.codegen.max_iterations as u64) < u64::from(worst_case.iterations) {
        eprintln!(
            "warning: {name}: codegen.max_iterations = {} is below the estimated worst case of {} QP iterations \
             (manifest.json worst_case); capped steps return IterationLimit",
            cfg.codegen.max_iterations, worst_case.iterations
        );
    }
    let source = config.and_then(Path::file_name).map(|f| f.to_string_lossy().into_owned());
    let files = crate::emit::files::files_with_manifest(&cfg, source.as_deref(), &tables, &emitted, &worst_case);
    if check {
        let stale = crate::emit::files::stale(&dir, &files);
        if stale.is_empty() {
            println!("{}: up to date ({} files)", dir.display(), files.len());
            return Ok(());
        }
        for s in &stale {
            eprintln!("stale: {s}");
        }
        return Err(Failure {
            code: 1,
            message: format!(
                "error: {} differs from what mpcgen would generate; run mpcgen build {}",
                dir.display(),
                config.map_or(String::new(), |p| p.display().to_string())
            ),
        });
    }
    crate::emit::files::write_all(&dir, &files).map_err(|e| failed(format!("error: {e}")))?;
    println!(
        "{}: wrote {} to {} (tables {} bytes, state {} bytes)",
        name,
        files.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", "),
        dir.display(),
        emitted.footprint.table_bytes,
        emitted.footprint.state_bytes
    );
    Ok(())
}

fn init(file: &Path) -> Result<(), Failure> {
    // a symbolic link, dangling or not, is not followed
    if file.symlink_metadata().is_ok() {
        return Err(bad_input(format!("error: {} exists; not overwriting it", file.display())));
    }
    out_file_problem(file).map_err(|e| bad_input(format!("error: {e}")))?;
    let text = crate::config::init_toml();
    plots::write_file(file, &text).map_err(bad_input)?;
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
        Command::Simulate {
            config,
            scenario,
            controller,
            uact,
            unconstrained,
            pla_fault,
            sensor_noise,
            sensor_fault,
            seed,
            out,
            dump_qp,
        } => simulate(
            config,
            scenario,
            *controller,
            *uact,
            *unconstrained,
            pla_fault.as_deref(),
            *sensor_noise,
            sensor_fault,
            *seed,
            out,
            dump_qp.as_deref(),
            cli.allow_long,
        ),
        Command::Models { config, out } => models(config, out, cli.allow_long),
        Command::Report { configs, out, threads } => report_cmd(configs, out, *threads, cli.allow_long),
        Command::Build { config, out, check, precision } => {
            build(config.as_deref(), out.as_deref(), *check, precision.map(PrecisionChoice::precision), cli.allow_long)
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_past_the_bound_is_refused_unless_allowed() {
        let mut cfg = Config::default();
        // 0.02 s samples: 50 per simulated second
        assert_eq!(work_steps(&cfg, &[(10.0, false), (10.0, true)]), 500.0 * 20.0 + 500.0 * 120.0);
        cfg.timing.engine_substeps = 10_000;
        let long = [(120.0, false)]; // 6000 samples × 10000 = 6e7 steps
        assert!(work_steps(&cfg, &long) > MAX_WORK_STEPS);
        let Err(refused) = check_work(Path::new("c.toml"), &cfg, &long, false) else { panic!("not refused") };
        assert_eq!(refused.code, 2);
        assert!(
            refused.message.contains("6.0e7 steps") && refused.message.contains("--allow-long"),
            "{}",
            refused.message
        );
        assert!(check_work(Path::new("c.toml"), &cfg, &long, true).is_ok());
        assert!(check_work(Path::new("c.toml"), &cfg, &[(100.0, false)], false).is_ok(), "5e7 is at the bound");
    }
}
