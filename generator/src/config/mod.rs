//! `config.toml`: one file describes a whole controller design.
//!
//! Every field has a default except where none is sensible (a thermal
//! actuator's `tau_s`); unknown keys are rejected; every semantic check names
//! the file, line and column of the offending field and what is allowed.
//! `Config::default()` is the paper's transient hydraulic case (Fig. 5–7).
//!
//! The schema structs below hold the defaults (their `Default` impls); each
//! field's range, unit, meaning and condition is in [`FIELDS`], from which
//! the checks, the type-error hints, `mpcgen init` and the README's
//! reference are produced.

mod checks;
mod fields;
#[cfg(test)]
mod fields_tests;

pub use fields::{
    Absent, Bound, FIELDS, Field, Kind, MAX_HORIZON_M, MAX_HORIZON_P, MAX_SAMPLE_TIME_S, MAX_TRUTH_STEP_S, MAX_WEIGHT,
    MIN_SAMPLE_TIME_S, Relation, When, allowed, init_toml, reference_markdown,
};

use checks::Checker;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Engine condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Condition {
    /// A new engine.
    #[default]
    Nominal,
    /// ~6000 cycles of deterioration plus a fuel-flow sensitivity shift.
    Degraded,
}

/// `[engine]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// `nominal` | `degraded`.
    pub condition: Condition,
    /// Degraded only: efficiency loss [% of fuel power] (6000 cycles ≈ 2 %;
    /// absent: [`EngineConfig::DEFAULT_EFFICIENCY_LOSS_PCT`]). Refused on a
    /// nominal engine, as `tau_s` is on a hydraulic actuator.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub efficiency_loss_pct: Option<f64>,
    /// Degraded only: actual/metered fuel (0.95 = the paper's −5 %; absent:
    /// [`EngineConfig::DEFAULT_FUEL_FLOW_SENSITIVITY`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fuel_flow_sensitivity: Option<f64>,
    /// Idle→95 % fan-speed acceleration time of a snap 0→100 % PLA, open
    /// loop [s]: scales the accel fuel schedule and the speed of the
    /// engine's fan-speed loop (the rule: `engine::compensator::FuelControl`).
    pub accel_time_s: f64,
}

impl EngineConfig {
    /// A degraded engine's efficiency loss when the config gives none [%].
    pub const DEFAULT_EFFICIENCY_LOSS_PCT: f64 = 2.0;
    /// A degraded engine's fuel-flow sensitivity when the config gives none.
    pub const DEFAULT_FUEL_FLOW_SENSITIVITY: f64 = 0.95;
    /// Today's engine's acceleration time [s] (measured: 5.013 s).
    pub const DEFAULT_ACCEL_TIME_S: f64 = 5.01;
    /// Fastest acceleration the engine honours [s]: faster needs a fuel
    /// excess whose EGT overshoot passes 1300 K.
    pub const MIN_ACCEL_TIME_S: f64 = 2.0;
    /// Slowest acceleration the engine honours [s]: slower leaves a degraded
    /// engine (the default deterioration) too little surge margin at max power
    /// to trim there.
    pub const MAX_ACCEL_TIME_S: f64 = 8.0;
    /// The efficiency loss in use [%] (degraded engines).
    pub fn efficiency_loss_pct(&self) -> f64 {
        self.efficiency_loss_pct.unwrap_or(Self::DEFAULT_EFFICIENCY_LOSS_PCT)
    }
    /// The fuel-flow sensitivity in use (degraded engines).
    pub fn fuel_flow_sensitivity(&self) -> f64 {
        self.fuel_flow_sensitivity.unwrap_or(Self::DEFAULT_FUEL_FLOW_SENSITIVITY)
    }
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            condition: Condition::Nominal,
            efficiency_loss_pct: None,
            fuel_flow_sensitivity: None,
            accel_time_s: Self::DEFAULT_ACCEL_TIME_S,
        }
    }
}

/// Actuator kinds accepted in `[actuator] kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorChoice {
    #[default]
    Hydraulic,
    Thermal,
}

/// `[actuator]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// `hydraulic` | `thermal`.
    pub kind: ActuatorChoice,
    /// Thermal only (required): time constant [s] (paper: 1.6 fast, 5.3 slow).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_s: Option<f64>,
}

/// Internal model kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Rate-based LPV (paper eq. 3–4).
    #[default]
    Rlpv,
    /// Jacobian LPV without x0-dot correction (paper eq. 2, the baseline).
    Jacobian,
}

/// How the model varies along the prediction horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PredictionMode {
    /// The model at the current fan speed along the whole horizon; condensed
    /// matrices precomputed per grid point ("parsed arrays").
    #[default]
    Frozen,
    /// Quasi-LPV: the model follows the predicted fan speed (eq. 6).
    Scheduled,
}

/// `[model]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// `rlpv` | `jacobian`.
    pub kind: ModelKind,
    /// Number of linearisation points, equispaced in PLA (paper: 9).
    pub grid_points: usize,
    /// Lowest grid PLA [%] (0 = ground idle).
    pub pla_min_pct: f64,
    /// Highest grid PLA [%] (100 = max power).
    pub pla_max_pct: f64,
    /// R-LPV output leak Lambda [1/s] (eq. 4; 0 = pure integrators).
    pub output_leak_per_s: f64,
    /// `frozen` | `scheduled`.
    pub prediction: PredictionMode,
    /// Actuator command at which the models are linearised [mil] (mid stroke
    /// keeps every clamp away from the finite differences).
    pub linearization_uact_mil: f64,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            kind: ModelKind::Rlpv,
            grid_points: 9,
            pla_min_pct: 0.0,
            pla_max_pct: 100.0,
            output_leak_per_s: 0.0,
            prediction: PredictionMode::Frozen,
            linearization_uact_mil: 50.0,
        }
    }
}

/// `[timing]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Controller sample time [s] (paper: 50 Hz).
    pub sample_time_s: f64,
    /// RK4 steps of the truth engine per controller sample.
    pub engine_substeps: usize,
}

impl Default for TimingConfig {
    fn default() -> Self {
        TimingConfig { sample_time_s: 0.02, engine_substeps: 20 }
    }
}

/// `[horizon]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct HorizonConfig {
    /// Prediction horizon [samples].
    pub p: usize,
    /// Control horizon [samples].
    pub m: usize,
}

impl Default for HorizonConfig {
    fn default() -> Self {
        HorizonConfig { p: 20, m: 2 }
    }
}

/// `[weights]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct WeightsConfig {
    /// Q on the clearance tracking error [1/mil²].
    pub clearance: f64,
    /// R on the actuator command steps [1/mil²] (both model kinds). The
    /// paper's R/Q = 0.001 is in its units — clearance in inches, command
    /// normalised to the 0.1 in stroke — which is (1e-4 / 1e-6) · 0.001 = 0.1
    /// per mil² here.
    pub moves: f64,
    /// Quadratic penalty on the constraint slack [1/mil²].
    pub slack_quadratic: f64,
    /// Linear penalty on the constraint slack [1/mil]. A large one makes the
    /// softening exact (no violation while one can be avoided), but then the
    /// controller chases tiny violations in the first samples of the horizon,
    /// where the actuator has almost no authority, with large moves: the
    /// command chatters while riding the limit.
    pub slack_linear: f64,
}

impl Default for WeightsConfig {
    fn default() -> Self {
        WeightsConfig { clearance: 1.0, moves: 0.1, slack_quadratic: 1.0e4, slack_linear: 0.0 }
    }
}

/// `[constraints]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintsConfig {
    /// Minimum clearance (blade-rub limit) [mil].
    pub clearance_limit_mil: f64,
    /// Clearance set point [mil] (paper: equal to the limit).
    pub clearance_setpoint_mil: f64,
    /// Actuator stroke lower limit [mil].
    pub stroke_min_mil: f64,
    /// Actuator stroke upper limit [mil].
    pub stroke_max_mil: f64,
    /// Optional actuator command rate limit [mil/s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_limit_mil_s: Option<f64>,
}

impl Default for ConstraintsConfig {
    fn default() -> Self {
        ConstraintsConfig {
            clearance_limit_mil: 15.0,
            clearance_setpoint_mil: 15.0,
            stroke_min_mil: 0.0,
            stroke_max_mil: 100.0,
            rate_limit_mil_s: None,
        }
    }
}

/// One value per measured output, in output units (paper Table 1 order).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PerOutput {
    pub xn2_rpm: f64,
    pub wf_kg_s: f64,
    pub t5_k: f64,
    pub clr_mil: f64,
    pub xact_mil: f64,
    pub uact_mil: f64,
}

impl PerOutput {
    /// Values in output order.
    pub fn to_array(&self) -> [f64; 6] {
        [self.xn2_rpm, self.wf_kg_s, self.t5_k, self.clr_mil, self.xact_mil, self.uact_mil]
    }
    /// Field names in output order.
    pub const NAMES: [&'static str; 6] = ["xn2_rpm", "wf_kg_s", "t5_k", "clr_mil", "xact_mil", "uact_mil"];
}

/// `[estimator]`: Kalman filter covariances as standard deviations.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Sensor noise standard deviation per output.
    pub measurement_std: PerOutput,
    /// Per-sample random walk of the output disturbances; large
    /// against `measurement_std` makes the estimator near-deadbeat, as tuned
    /// in the paper.
    pub disturbance_std: PerOutput,
    /// Process noise on the engine-model states, as a fraction of their
    /// natural scale per sample.
    pub state_std_frac: f64,
    /// Time constant of the first-order filter on PLA before the controller
    /// uses it [s] (0 = raw PLA, as in the paper). R-LPV differentiates PLA:
    /// raw, PLA-sensor noise of the paper's Fig. 10 size makes the command
    /// erratic; 0.5 s removes that and costs the feedforward almost nothing,
    /// because the engine takes ~5 s to follow the lever.
    pub pla_filter_tau_s: f64,
    /// Per-sample random walk of the clearance disturbance's rate [mil/s].
    /// 0 = no such state (a step disturbance model, the paper's);
    /// a positive value adds one estimator state, a ramp disturbance model,
    /// so that an unmeasured flight load still closing the gap is predicted
    /// to go on closing it over the horizon.
    pub clearance_rate_std_mil_s: f64,
}

impl EstimatorConfig {
    /// Whether the estimator carries the clearance-rate (ramp disturbance) state.
    pub fn has_clearance_rate_state(&self) -> bool {
        self.clearance_rate_std_mil_s > 0.0
    }
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            measurement_std: PerOutput {
                xn2_rpm: 1.0,
                wf_kg_s: 1e-3,
                t5_k: 0.5,
                clr_mil: 0.05,
                xact_mil: 0.05,
                uact_mil: 0.01,
            },
            disturbance_std: PerOutput {
                xn2_rpm: 20.0,
                wf_kg_s: 2e-2,
                t5_k: 10.0,
                clr_mil: 1.0,
                xact_mil: 1.0,
                uact_mil: 0.2,
            },
            state_std_frac: 0.03,
            pla_filter_tau_s: 0.5,
            clearance_rate_std_mil_s: 0.0,
        }
    }
}

/// `[faults]`: how the emitted controller screens its inputs and what it
/// does when they are bad (the policy is documented in the generated module
/// and the README; `design/fault_policy.rs` is its specification).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultsConfig {
    /// Plausible lower bound per measured channel, in its unit. Absent: the
    /// envelope of the grid trims and of open-loop idle↔max lever snaps
    /// (`fault_policy::snap_envelope`), widened by the actuator's authority
    /// (CLR, XACT, UACT) and by `envelope_margin_frac` of its span.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plausible_min: Option<PerOutput>,
    /// Plausible upper bound per measured channel (absent: derived as above).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plausible_max: Option<PerOutput>,
    /// Widening of the derived plausible ranges, as a fraction of their span on each side.
    pub envelope_margin_frac: f64,
    /// Largest accepted change of a channel from its last accepted value per
    /// elapsed sample, as a fraction of its plausible range.
    pub max_step_frac: f64,
    /// Stale detection: a channel whose value is bit-identical for this many
    /// consecutive samples is rejected (0 = off). Only for channels whose
    /// noise guarantees change; XACT and UACT sit exactly at a hard stop or
    /// an unchanged command, so leave them 0.
    pub stale_samples: StaleSamples,
    /// Plausible PLA range [%].
    pub pla_min_pct: f64,
    pub pla_max_pct: f64,
    /// Largest accepted PLA change per elapsed sample [%].
    pub pla_max_step_pct: f64,
    /// Consecutive samples with a rejected input after which the command
    /// ramps to `safe_position_mil` (status `SafeMode`); the estimator is
    /// re-initialised from the measurements when they return.
    pub safe_after_samples: u32,
    /// The safe command [mil] (absent: the stroke end that opens the
    /// clearance, `stroke_min_mil`, since CLR = unactuated clearance − XACT).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safe_position_mil: Option<f64>,
    /// Rate at which the command approaches the safe position [mil/s].
    pub safe_rate_mil_s: f64,
    /// While the clearance probe is rejected the estimate is made pessimistic:
    /// the estimated clearance is lowered at this rate [mil/s] (an unmeasured
    /// flight load closing the gap; takeoff rotation: 3–5 mil in about 1 s).
    pub coast_clearance_closure_mil_s: f64,
}

/// Stale-detection run lengths per measured channel [samples] (0 = off).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct StaleSamples {
    pub xn2_rpm: u32,
    pub wf_kg_s: u32,
    pub t5_k: u32,
    pub clr_mil: u32,
    pub xact_mil: u32,
    pub uact_mil: u32,
}

impl StaleSamples {
    /// Values in output order.
    pub fn to_array(&self) -> [u32; 6] {
        [self.xn2_rpm, self.wf_kg_s, self.t5_k, self.clr_mil, self.xact_mil, self.uact_mil]
    }
}

impl Default for FaultsConfig {
    fn default() -> Self {
        FaultsConfig {
            plausible_min: None,
            plausible_max: None,
            envelope_margin_frac: 0.5,
            max_step_frac: 0.25,
            stale_samples: StaleSamples::default(),
            // wide enough for the paper's PLA-noise study (σ ≈ 24.5 %, Table 3): only
            // readings no lever can give are rejected
            pla_min_pct: -100.0,
            pla_max_pct: 200.0,
            pla_max_step_pct: 150.0,
            safe_after_samples: 50,
            safe_position_mil: None,
            safe_rate_mil_s: 50.0,
            coast_clearance_closure_mil_s: 5.0,
        }
    }
}

/// Emitted languages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Language {
    Rust,
    C,
    /// The C module inside a Co-Simulation FMU (`<prefix>.fmu`).
    Fmu,
}

/// Floating-point precision of the emitted code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    #[default]
    F64,
}

/// `[codegen]`
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CodegenConfig {
    /// Languages to emit.
    pub languages: Vec<Language>,
    /// `f32` | `f64`.
    pub precision: Precision,
    /// Symbol prefix: file names, C identifiers, Rust module name.
    pub prefix: String,
    /// Output directory, relative to the config file's directory.
    pub out_dir: PathBuf,
    /// Iteration cap of the emitted QP routine.
    pub max_iterations: usize,
    /// QP solves of the worst-case falsification search (0: sampling only).
    pub falsification_budget: usize,
    /// FMI version of the controller FMU: 2 or 3.
    pub fmi_version: u8,
}

impl Default for CodegenConfig {
    fn default() -> Self {
        CodegenConfig {
            languages: vec![Language::Rust, Language::C],
            precision: Precision::F64,
            prefix: "tcc".into(),
            out_dir: PathBuf::from("out"),
            max_iterations: 50,
            falsification_budget: 10_000,
            fmi_version: 2,
        }
    }
}

/// Most measured outputs a plant may have: the controller's fault word
/// gives each one a bit below the PLA, set-point, grid and re-initialisation bits.
pub const MAX_CHANNELS: usize = 6;

/// Where the plant comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// The built-in turbofan (`[engine]`, `[actuator]`).
    #[default]
    Builtin,
    /// An FMI 2.0 / 3.0 Model Exchange FMU (`plant.path` and its roles).
    Fmu,
}

/// Which model of the clearance actuator an FMU plant uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorSource {
    /// The FMU's own states model the actuator; `plant.command` is its command input.
    #[default]
    Fmu,
    /// `plant.command` is the actuator position the FMU takes; the config's
    /// `[actuator]` model is wrapped around it (truth and design model).
    Config,
}

/// One measured output of an FMU plant (`[[plant.outputs]]`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantOutput {
    /// The FMU output variable.
    pub name: String,
    /// Its unit (`rpm`, `K`, `mil`, `kg/s`).
    pub unit: String,
    /// Sensor noise standard deviation, in the unit.
    pub measurement_std: f64,
    /// Per-sample random walk of the output disturbance, in the unit.
    pub disturbance_std: f64,
    /// Natural scale (absent: the largest magnitude of its trims).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Plausible range (absent, both: derived from the trims at the grid and both stroke ends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plausible_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plausible_max: Option<f64>,
    /// Stale-detection run length [samples] (0 = off).
    #[serde(default)]
    pub stale_samples: u32,
}

/// `[plant]`: the built-in engine, or an FMU and what its variables are.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    pub kind: PlantKind,
    /// The `.fmu`, relative to the config file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    pub actuator: ActuatorSource,
    /// FMU input: the actuator command [mil] (or position, with `actuator = "config"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command: Option<String>,
    /// FMU input (or parameter): the lever.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lever: Option<String>,
    /// The lever variable's values at 0 % and 100 % of its travel: every PLA
    /// mpcgen handles (grid, scenarios, the emitted controller's input) is
    /// a percentage of the travel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lever_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lever_max: Option<f64>,
    /// FMU input: the flight-load clearance closure [mil] (optional).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flight_load: Option<String>,
    /// The measured output that is the constrained clearance [mil].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance: Option<String>,
    /// The measured output that schedules the LPV model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub schedule: Option<String>,
    /// The measured output that reads back the applied command [mil]
    /// (absent: the applied command itself is appended as `command_mil`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_echo: Option<String>,
    /// FMU states residualised (quasi-steady) in the design model.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub quasi_steady_states: Vec<String>,
    /// FMU parameters to set before initialisation.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub parameters: std::collections::BTreeMap<String, f64>,
    /// The measured outputs in the order the controller reads them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<PlantOutput>,
    /// The config file's directory, which `path` is relative to (set when the file is read).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

impl PlantConfig {
    /// Whether this is the built-in engine (then `[plant]` is not written out).
    pub fn is_builtin(&self) -> bool {
        self.kind == PlantKind::Builtin
    }

    /// The FMU file, resolved against the config's directory.
    pub fn fmu_path(&self) -> Option<PathBuf> {
        self.path.as_ref().map(|p| self.base_dir.join(p))
    }
}

/// The whole design.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    #[serde(skip_serializing_if = "PlantConfig::is_builtin")]
    pub plant: PlantConfig,
    pub engine: EngineConfig,
    pub actuator: ActuatorConfig,
    pub model: ModelConfig,
    pub timing: TimingConfig,
    pub horizon: HorizonConfig,
    pub weights: WeightsConfig,
    pub constraints: ConstraintsConfig,
    pub estimator: EstimatorConfig,
    pub codegen: CodegenConfig,
    pub faults: FaultsConfig,
}

/// A config problem, located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file, as given.
    pub file: PathBuf,
    /// 1-based line and column, where known.
    pub location: Option<(usize, usize)>,
    /// Dotted field name, where known (`horizon.m`).
    pub field: Option<String>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.location {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "[{field}] ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    /// An error about `field` (dotted) of the config file at `path`, found
    /// after loading (e.g. its output directory is not writable): located
    /// in the file's text where the text spells the field out.
    pub fn at_field(path: &Path, field: &str, message: impl Into<String>) -> ConfigError {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        ConfigError {
            file: path.to_path_buf(),
            location: locate(&text, field),
            field: Some(field.to_string()),
            message: message.into(),
        }
    }
}

/// 1-based line and column of a byte offset in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.chars().count(), |i| before[i + 1..].chars().count()) + 1;
    (line, col)
}

/// The dotted key path (`horizon.p`) of the deepest key or value in the
/// document whose span contains `offset`, if the text parses as TOML.
fn field_at(text: &str, offset: usize) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    fn walk(table: &DeTable, offset: usize, path: &mut Vec<String>, best: &mut Option<String>) {
        for (key, value) in table.iter() {
            path.push(key.get_ref().to_string());
            if key.span().contains(&offset) || value.span().contains(&offset) {
                *best = Some(path.join("."));
            }
            if let DeValue::Table(t) = value.get_ref() {
                walk(t, offset, path, best);
            }
            path.pop();
        }
    }
    let doc = DeTable::parse(text).ok()?;
    let mut best = None;
    walk(doc.get_ref(), offset, &mut vec![], &mut best);
    best
}

/// A TOML parse or type error as a located [`ConfigError`] that names the
/// field and, where the field is known, what it accepts.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> ConfigError {
    located_toml_error(path, text, e, allowed)
}

/// A TOML parse or type error in any file (a scenario too) as a located
/// [`ConfigError`]: `file:line:col: [field] message`, with `allowed` saying
/// what the field accepts.
pub fn located_toml_error(
    path: &Path,
    text: &str,
    e: &toml::de::Error,
    allowed: fn(&str) -> Option<&'static str>,
) -> ConfigError {
    let start = e.span().map(|s| s.start);
    let field = start.and_then(|s| field_at(text, s));
    let mut message = clip_quoted(e.message().trim());
    if let Some(hint) = field.as_deref().and_then(allowed) {
        message = format!("{message}; allowed: {hint}");
    }
    ConfigError { file: path.to_path_buf(), location: start.map(|s| line_col(text, s)), field, message }
}

/// The default config with every optional field given: its TOML form has
/// every table and key of the schema.
pub fn full_example() -> Config {
    let mut c = Config::default();
    c.engine.condition = Condition::Degraded;
    c.engine.efficiency_loss_pct = Some(EngineConfig::DEFAULT_EFFICIENCY_LOSS_PCT);
    c.engine.fuel_flow_sensitivity = Some(EngineConfig::DEFAULT_FUEL_FLOW_SENSITIVITY);
    c.actuator = ActuatorConfig { kind: ActuatorChoice::Thermal, tau_s: Some(1.6) };
    c.constraints.rate_limit_mil_s = Some(100.0);
    c.faults.plausible_min =
        Some(PerOutput { xn2_rpm: 0.0, wf_kg_s: 0.0, t5_k: 0.0, clr_mil: 0.0, xact_mil: 0.0, uact_mil: 0.0 });
    c.faults.plausible_max = Some(PerOutput {
        xn2_rpm: 20_000.0,
        wf_kg_s: 5.0,
        t5_k: 2000.0,
        clr_mil: 100.0,
        xact_mil: 100.0,
        uact_mil: 100.0,
    });
    c.faults.safe_position_mil = Some(0.0);
    c
}

/// What a TOML value is, for messages.
fn toml_kind(v: &toml::de::DeValue) -> &'static str {
    use toml::de::DeValue;
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) | DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

/// A value given where the schema has a table (`horizon = [20, 2]`,
/// `[[codegen]]`, `faults.stale_samples = []`): serde would read a struct
/// from a sequence by position, so every section and map of the schema
/// ([`full_example`]) is checked to be a table here, once, before deserialising.
fn shape_errors(text: &str, path: &Path) -> Vec<ConfigError> {
    use toml::de::{DeTable, DeValue};
    fn walk(doc: &DeTable, schema: &toml::Table, at: &str, found: &mut Vec<(usize, String, String, &'static str)>) {
        for (key, value) in doc.iter() {
            let Some(toml::Value::Table(sub)) = schema.get(key.get_ref().as_ref()) else { continue };
            let field = if at.is_empty() { key.get_ref().to_string() } else { format!("{at}.{}", key.get_ref()) };
            match value.get_ref() {
                DeValue::Table(t) => walk(t, sub, &field, found),
                other => {
                    let keys = sub.keys().map(String::as_str).collect::<Vec<_>>().join(", ");
                    found.push((value.span().start, field, keys, toml_kind(other)));
                }
            }
        }
    }
    let (Ok(doc), Ok(schema)) = (DeTable::parse(text), toml::Table::try_from(full_example())) else { return vec![] };
    let mut found = vec![];
    walk(doc.get_ref(), &schema, "", &mut found);
    found.sort_by_key(|f| f.0);
    found
        .into_iter()
        .map(|(offset, field, keys, kind)| ConfigError {
            file: path.to_path_buf(),
            location: Some(line_col(text, offset)),
            message: format!(
                "{field} must be a table (a [{field}] section or an inline {{ … }}) with the keys {keys}, found {kind}"
            ),
            field: Some(field),
        })
        .collect()
}

/// Byte span of the value at a dotted key path, if the text spells it out.
fn value_span(text: &str, path: &[&str]) -> Option<std::ops::Range<usize>> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut span = None;
    for (k, key) in path.iter().enumerate() {
        let v = table.get(*key)?;
        span = Some(v.span());
        if k + 1 < path.len() {
            match v.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return span,
            }
        }
    }
    span
}

/// Line and column of a dotted field: of its value if the text spells it
/// out, else of its table, else none.
pub(crate) fn locate(text: &str, field: &str) -> Option<(usize, usize)> {
    let parts: Vec<&str> = field.split('.').collect();
    let span = value_span(text, &parts).or_else(|| value_span(text, &parts[..1]));
    span.map(|s| line_col(text, s.start))
}

/// A number as written in a config: plain, or in exponent form when tiny or huge.
pub(crate) fn readable(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e9).contains(&x.abs()) { format!("{x}") } else { format!("{x:e}") }
}

fn is_c_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// Longest accepted `codegen.prefix`.
pub const MAX_PREFIX_LEN: usize = 40;

/// Keywords of C99 and C11 (the `_X` ones cannot be a prefix anyway: it starts with a letter).
const C_KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    "_Alignas",
    "_Alignof",
    "_Atomic",
    "_Generic",
    "_Noreturn",
    "_Static_assert",
    "_Thread_local",
];

/// Rust keywords: strict, reserved, and those of the 2018–2024 editions
/// (`self`, `Self`, `crate`, `super` are strict), plus the standard crates
/// a module of that name would shadow at the crate root.
const RUST_RESERVED: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for", "if", "impl", "in",
    "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "self", "Self", "static", "struct", "super",
    "trait", "true", "type", "unsafe", "use", "where", "while", "async", "await", "dyn", "abstract", "become", "box",
    "do", "final", "macro", "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen", "union", "core",
    "std", "alloc",
];

/// C99/C11 standard headers: `<prefix>.h` must not shadow one of them.
const C_HEADERS: &[&str] = &[
    "assert",
    "complex",
    "ctype",
    "errno",
    "fenv",
    "float",
    "inttypes",
    "iso646",
    "limits",
    "locale",
    "math",
    "setjmp",
    "signal",
    "stdalign",
    "stdarg",
    "stdatomic",
    "stdbool",
    "stddef",
    "stdint",
    "stdio",
    "stdlib",
    "stdnoreturn",
    "string",
    "tgmath",
    "threads",
    "time",
    "uchar",
    "wchar",
    "wctype",
];

/// A reserved name start and the class of character that must follow it.
type ReservedStart = (&'static str, fn(char) -> bool);

/// Beginnings of names that C99 §7.26 and C11 §7.31 reserve for the
/// standard library and whose standard names carry an underscore where the
/// emitted ones do (`<prefix>_…` functions, `<PREFIX>_…` macros), as (name
/// start, the class of character that must follow for the name to be
/// reserved). Not rejected, by decision: the families reserved without an
/// underscore (`E…` errno macros, `is…`, `to…`, `str…`, `mem…`, `wcs…`,
/// `PRI…`, `SCN…`, `SIG…`): their standard and POSIX names (`EDOM`,
/// `isalpha`, `strtod`, `SIGINT`) contain no `_`, every emitted name does,
/// and they would refuse natural prefixes such as `ecu` or `torque`.
const C_RESERVED_STARTS: &[ReservedStart] = &[
    ("atomic_", |c| c.is_ascii_lowercase()),       // <stdatomic.h> (C11)
    ("memory_order_", |c| c.is_ascii_lowercase()), // <stdatomic.h> (C11)
    ("cnd_", |c| c.is_ascii_lowercase()),          // <threads.h> (C11)
    ("mtx_", |c| c.is_ascii_lowercase()),          // <threads.h> (C11)
    ("thrd_", |c| c.is_ascii_lowercase()),         // <threads.h> (C11)
    ("tss_", |c| c.is_ascii_lowercase()),          // <threads.h> (C11)
    ("LC_", |c| c.is_ascii_uppercase()),           // <locale.h>
    ("SIG_", |c| c.is_ascii_uppercase()),          // <signal.h>
    ("FE_", |c| c.is_ascii_uppercase()),           // <fenv.h>
    ("TIME_", |c| c.is_ascii_uppercase()),         // <time.h> (C11)
    ("ATOMIC_", |c| c.is_ascii_uppercase()),       // <stdatomic.h> (C11)
    ("INT", |_| true),  // <stdint.h>: INT…_MAX; the emitted macros include <PREFIX>_QP_NV_MAX
    ("UINT", |_| true), // <stdint.h>
];

/// The templates the emitted files are rendered from.
const TEMPLATES: &[&str] = &[
    include_str!("../../../templates/controller.c"),
    include_str!("../../../templates/controller.h"),
    include_str!("../../../templates/controller.rs"),
    include_str!("../../../templates/qp_core.c"),
    include_str!("../../../templates/qp_core.rs"),
    include_str!("../../../templates/qp_types.h"),
    include_str!("../../../templates/fmu.c"),
];

/// The identifier that starts `s`, if any.
fn leading_identifier(s: &str) -> &str {
    let end = s.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(s.len());
    &s[..end]
}

/// The names the templates form with the prefix, as (suffix after
/// `<prefix>` in lower case, suffix after `<PREFIX>` in upper case), and
/// every identifier the templates spell out themselves (macros such as
/// `X_U`, helpers, standard functions, locals).
fn template_names() -> &'static TemplateNames {
    static NAMES: std::sync::OnceLock<TemplateNames> = std::sync::OnceLock::new();
    NAMES.get_or_init(scan_templates)
}

type TemplateNames = (Vec<String>, Vec<String>, std::collections::BTreeSet<String>);

fn scan_templates() -> TemplateNames {
    let (mut lower, mut upper, mut plain) = (vec![], vec![], std::collections::BTreeSet::new());
    for t in TEMPLATES {
        for (k, piece) in t.split("{{").enumerate() {
            // piece = "<expr> }}<text>" except the first
            let (expr, text) = if k == 0 { ("", piece) } else { piece.split_once("}}").unwrap_or(("", piece)) };
            let suffix = leading_identifier(text);
            match expr.trim() {
                "c.prefix" if suffix.len() > 1 => lower.push(suffix.to_string()),
                "c.prefix_upper" if suffix.len() > 1 => upper.push(suffix.to_string()),
                _ => {}
            }
            let rest = if matches!(expr.trim(), "c.prefix" | "c.prefix_upper") { &text[suffix.len()..] } else { text };
            plain.extend(
                rest.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                    .filter(|w| w.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_'))
                    .map(str::to_string),
            );
        }
    }
    (lower, upper, plain)
}

/// Why `prefix` cannot name the emitted C and Rust code, if it cannot.
/// Rejected: anything but `[a-z][a-z0-9_]*` of at most 40 characters;
/// `__` anywhere or a trailing `_` (the emitted `<prefix>_state` would
/// contain `__`); C and Rust keywords and `core`/`std`/`alloc`; a C standard
/// header's name (`<prefix>.h`); a start that C reserves for the standard
/// library in the names formed with it (`INT…`, `LC_…`, `SIG_…`, `FE_…`,
/// `atomic_…`, `thrd_…`, …, see `C_RESERVED_STARTS`); and a
/// prefix that makes a formed name equal one the templates spell out.
pub fn prefix_problem(prefix: &str) -> Option<String> {
    let shown = clip(prefix);
    if !(is_c_identifier(prefix) && prefix.len() <= MAX_PREFIX_LEN) {
        return Some(format!(
            "prefix = \"{shown}\" must be a lower-case C identifier of at most {MAX_PREFIX_LEN} characters that \
             starts with a letter ([a-z][a-z0-9_]*)"
        ));
    }
    if prefix.contains("__") || prefix.ends_with('_') {
        return Some(format!(
            "prefix = \"{shown}\" must not contain \"__\" or end in \"_\": the emitted names \
             ({shown}_state, …) would contain \"__\", which C and C++ reserve"
        ));
    }
    if C_KEYWORDS.contains(&prefix) || RUST_RESERVED.contains(&prefix) {
        return Some(format!(
            "prefix = \"{shown}\" is a C or Rust keyword or a standard crate (the Rust module is named after it)"
        ));
    }
    if C_HEADERS.contains(&prefix) {
        return Some(format!(
            "prefix = \"{shown}\" is a C standard header's name ({shown}.h would shadow <{shown}.h>)"
        ));
    }
    let (lower, upper) = (format!("{prefix}_"), format!("{}_", prefix.to_uppercase()));
    for (start, next) in C_RESERVED_STARTS {
        let name = if start.starts_with(|c: char| c.is_ascii_uppercase()) { &upper } else { &lower };
        if name.strip_prefix(start).and_then(|r| r.chars().next()).is_some_and(next) {
            return Some(format!(
                "prefix = \"{shown}\" forms names that start with \"{start}\" ({}…), which the C standard reserves \
                 for its library",
                name.trim_end_matches('_')
            ));
        }
    }
    let (lower_suffixes, upper_suffixes, plain) = template_names();
    let upper_prefix = prefix.to_uppercase();
    let formed = lower_suffixes
        .iter()
        .map(|s| format!("{prefix}{s}"))
        .chain(upper_suffixes.iter().map(|s| format!("{upper_prefix}{s}")));
    for name in formed {
        if plain.contains(&name) {
            return Some(format!(
                "prefix = \"{shown}\" forms the name {name}, which the generated code already uses for something else"
            ));
        }
    }
    None
}

/// Largest config or scenario file read [bytes].
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Read an input file of at most [`MAX_INPUT_BYTES`]; the error says why not.
pub fn read_input(path: &Path) -> Result<String, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut text = String::new();
    let read = file.take(MAX_INPUT_BYTES + 1).read_to_string(&mut text).map_err(|e| format!("cannot read: {e}"))?;
    if read as u64 > MAX_INPUT_BYTES {
        return Err(format!("is larger than {MAX_INPUT_BYTES} bytes (1 MiB), the largest input file read"));
    }
    Ok(text)
}

/// [`read_input`], its error located at the file's start.
pub fn read_located(path: &Path) -> Result<String, ConfigError> {
    read_input(path).map_err(|message| ConfigError {
        file: path.to_path_buf(),
        location: Some((1, 1)),
        field: None,
        message,
    })
}

/// Longest value echoed in a message [characters].
const MAX_ECHO_CHARS: usize = 40;

/// `value` as echoed in a message: its first 40 characters and "..." if longer.
pub fn clip(value: &str) -> String {
    match value.char_indices().nth(MAX_ECHO_CHARS) {
        Some((i, _)) => format!("{}...", &value[..i]),
        None => value.to_string(),
    }
}

/// A message with every quoted part (`"…"` or `` `…` ``) clipped to 40 characters.
fn clip_quoted(message: &str) -> String {
    let mut out = String::new();
    let mut rest = message;
    while let Some(open) = rest.find(['"', '`']) {
        let quote = rest[open..].chars().next().unwrap_or('"');
        out.push_str(&rest[..=open]);
        rest = &rest[open + 1..];
        let close = rest.find(quote).unwrap_or(rest.len());
        out.push_str(&clip(&rest[..close]));
        rest = &rest[close..];
        if let Some(q) = rest.strip_prefix(quote) {
            out.push(quote);
            rest = q;
        }
    }
    out.push_str(rest);
    out
}

impl Config {
    /// Read and validate a config file.
    pub fn load(path: &Path) -> Result<Config, Vec<ConfigError>> {
        let text = read_input(path).map_err(|message| {
            vec![ConfigError { file: path.to_path_buf(), location: Some((1, 1)), field: None, message }]
        })?;
        Config::parse(&text, path)
    }

    /// Parse and validate config text; `path` names the file in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Config, Vec<ConfigError>> {
        let shapes = shape_errors(text, path);
        if !shapes.is_empty() {
            return Err(shapes);
        }
        let mut config: Config = toml::from_str(text).map_err(|e| vec![toml_error(path, text, &e)])?;
        if !config.plant.is_builtin() {
            config.plant.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        }
        let mut c = Checker { file: path, text, errors: vec![] };
        config.check(&mut c);
        if c.errors.is_empty() { Ok(config) } else { Err(c.errors) }
    }

    /// The same design in `precision` (`mpcgen build --precision`): where
    /// that differs from the config's, the prefix gets `_<precision>` and the
    /// out_dir `-<precision>`, so the variant can sit, and be compiled, next
    /// to the original. The longer prefix is checked like any other.
    pub fn precision_variant(&self, precision: Precision) -> Result<Config, String> {
        let mut v = self.clone();
        if precision == self.codegen.precision {
            return Ok(v);
        }
        let name = format!("{precision:?}").to_lowercase();
        v.codegen.precision = precision;
        v.codegen.prefix = format!("{}_{name}", self.codegen.prefix);
        let out_dir = &self.codegen.out_dir;
        let mut leaf = out_dir.file_name().unwrap_or_default().to_os_string();
        leaf.push(format!("-{name}"));
        v.codegen.out_dir = out_dir.parent().unwrap_or(Path::new("")).join(leaf);
        match prefix_problem(&v.codegen.prefix) {
            Some(why) => Err(format!("codegen.prefix of the {name} variant: {why}")),
            None => Ok(v),
        }
    }

    /// The config as TOML text (every field spelled out).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a Config always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_precision_variant_renames_prefix_and_out_dir_and_checks_the_new_prefix() {
        let c = Config::default();
        assert_eq!(c.precision_variant(Precision::F64).unwrap(), c);
        let v = c.precision_variant(Precision::F32).unwrap();
        assert_eq!((v.codegen.precision, v.codegen.prefix.as_str()), (Precision::F32, "tcc_f32"));
        assert_eq!(v.codegen.out_dir, Path::new("out-f32"));
        let mut long = c.clone();
        long.codegen.prefix = "a".repeat(MAX_PREFIX_LEN);
        assert!(long.precision_variant(Precision::F32).unwrap_err().contains("at most 40"));
    }

    fn errors(text: &str) -> Vec<ConfigError> {
        Config::parse(text, Path::new("c.toml")).unwrap_err()
    }

    #[test]
    fn empty_file_is_the_paper_transient_hydraulic_case() {
        let c = Config::parse("", Path::new("c.toml")).unwrap();
        assert_eq!(c, Config::default());
        assert_eq!((c.horizon.p, c.horizon.m, c.model.grid_points), (20, 2, 9));
        assert_eq!(c.actuator.kind, ActuatorChoice::Hydraulic);
    }

    #[test]
    fn default_round_trips_through_toml() {
        let c = Config::default();
        assert_eq!(Config::parse(&c.to_toml(), Path::new("c.toml")).unwrap(), c);
    }

    #[test]
    fn m_greater_than_p_names_line_column_and_field() {
        let e = errors("[horizon]\np = 5\nm = 8\n");
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].location, Some((3, 5)));
        assert_eq!(e[0].to_string(), "c.toml:3:5: [horizon.m] horizon.m = 8 must not exceed horizon.p = 5");
    }

    #[test]
    fn unknown_key_is_rejected_with_its_location() {
        let e = errors("[horizon]\np = 20\nmm = 3\n");
        assert_eq!(e[0].location.map(|l| l.0), Some(3));
        assert!(e[0].message.contains("mm"), "{}", e[0]);
    }

    #[test]
    fn wrong_type_and_unknown_variant_are_located() {
        let e = errors("[horizon]\np = \"twenty\"\n");
        assert_eq!(e[0].location.map(|l| l.0), Some(2));
        let e = errors("[actuator]\nkind = \"pneumatic\"\n");
        assert_eq!(e[0].location.map(|l| l.0), Some(2));
        assert!(e[0].message.contains("hydraulic"), "{}", e[0]);
    }

    #[test]
    fn thermal_actuator_requires_tau_and_hydraulic_refuses_it() {
        let e = errors("[actuator]\nkind = \"thermal\"\n");
        assert!(e[0].message.contains("tau_s"));
        assert_eq!(e[0].location.map(|l| l.0), Some(1));
        let e = errors("[actuator]\nkind = \"hydraulic\"\ntau_s = 1.6\n");
        assert_eq!(e[0].location, Some((3, 9)));
        let e = errors("[actuator]\nkind = \"thermal\"\ntau_s = -1.0\n");
        assert!(e[0].message.contains("must be a number > 0 s"), "{}", e[0]);
    }

    #[test]
    fn all_semantic_errors_are_reported_together() {
        let e =
            errors("[model]\ngrid_points = 1\npla_min_pct = 80.0\npla_max_pct = 20.0\n[timing]\nsample_time_s = 0.0\n");
        let fields: Vec<_> = e.iter().filter_map(|e| e.field.clone()).collect();
        for f in ["model.grid_points", "model.pla_max_pct", "timing.sample_time_s"] {
            assert!(fields.iter().any(|x| x == f), "{f} missing from {fields:?}");
        }
    }

    #[test]
    fn type_errors_name_the_field_and_what_it_accepts() {
        let e = errors("[horizon]\nm = 2\np = \"twenty\"\n");
        assert_eq!(e[0].field.as_deref(), Some("horizon.p"));
        assert_eq!(e[0].location, Some((3, 5)));
        assert!(e[0].message.ends_with("; allowed: an integer in 1..=200 samples"), "{}", e[0]);
        let e = errors("[estimator.measurement_std]\nxn2_rpm = 1.0\n");
        assert_eq!(e[0].field.as_deref(), Some("estimator.measurement_std"));
        assert!(e[0].message.contains("all six outputs"), "{}", e[0]);
        // a syntax error has a location but no field
        let e = errors("[horizon\n");
        assert_eq!((e[0].field.as_deref(), e[0].location.is_some()), (None, true));
    }

    #[test]
    fn covariances_whose_squares_underflow_or_overflow_are_rejected() {
        let e = errors(
            "[estimator.measurement_std]\nxn2_rpm = 1.0\nwf_kg_s = 1e-200\nt5_k = 0.5\nclr_mil = 0.05\nxact_mil = 0.05\nuact_mil = 0.01\n",
        );
        assert_eq!(e[0].field.as_deref(), Some("estimator.measurement_std.wf_kg_s"));
        assert!(e[0].message.contains("1e-200"), "{}", e[0]);
        let e = errors(
            "[estimator.disturbance_std]\nxn2_rpm = 1e200\nwf_kg_s = 2e-2\nt5_k = 10.0\nclr_mil = 1.0\nxact_mil = 1.0\nuact_mil = 0.2\n",
        );
        assert_eq!(e[0].field.as_deref(), Some("estimator.disturbance_std.xn2_rpm"));
    }

    #[test]
    fn fault_policy_errors_name_their_field_and_location() {
        let e = errors("[faults]\nsafe_after_samples = 0\nsafe_position_mil = 150.0\n");
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!(
            e[0].to_string(),
            "c.toml:2:22: [faults.safe_after_samples] faults.safe_after_samples = 0 must be an integer in 1..=1000000 samples"
        );
        assert_eq!(e[1].location, Some((3, 21)));
        let e = errors("[faults.stale_samples]\nclr_mil = 1\n");
        assert_eq!(e[0].field.as_deref(), Some("faults.stale_samples.clr_mil"));
        assert_eq!(e[0].location, Some((2, 11)));
        let text = "[faults.plausible_min]\nxn2_rpm = 0.0\nwf_kg_s = 0.0\nt5_k = 0.0\nclr_mil = 0.0\nxact_mil = 0.0\nuact_mil = 0.0\n";
        assert_eq!(errors(text)[0].field.as_deref(), Some("faults.plausible_min"));
        let both = format!(
            "{text}[faults.plausible_max]\nxn2_rpm = 5000.0\nwf_kg_s = 5.0\nt5_k = 2000.0\nclr_mil = 0.0\nxact_mil = 120.0\nuact_mil = 120.0\n"
        );
        let e = errors(&both);
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].field.as_deref(), Some("faults.plausible_max.clr_mil"));
        assert!(Config::parse("[faults]\nsafe_position_mil = 0.0\n", Path::new("c.toml")).is_ok());
    }

    /// Every dotted path of a TOML table, as (path, is a table).
    fn paths(table: &toml::Table, at: &str, out: &mut Vec<(String, bool)>) {
        for (k, v) in table {
            let path = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
            out.push((path.clone(), v.is_table()));
            if let toml::Value::Table(t) = v {
                paths(t, &path, out);
            }
        }
    }

    #[test]
    fn every_field_of_the_schema_has_an_allowed_entry() {
        let default: toml::Table = toml::from_str(&Config::default().to_toml()).unwrap();
        let full = toml::Table::try_from(full_example()).unwrap();
        let mut all = vec![];
        paths(&default, "", &mut all);
        paths(&full, "", &mut all);
        // the walk reaches the [faults] fields, optional ones included
        for f in ["faults.stale_samples.clr_mil", "faults.plausible_min.xn2_rpm", "faults.safe_position_mil"] {
            assert!(all.iter().any(|(p, _)| p == f), "{f} not walked");
        }
        let missing: Vec<_> = all.iter().filter(|(p, _)| allowed(p).is_none()).map(|(p, _)| p.clone()).collect();
        assert!(missing.is_empty(), "no allowed() entry for {missing:?}");
        // and a wrong-typed [faults] value gets its hint
        let e = errors("[faults]\nsafe_rate_mil_s = \"fast\"\n");
        assert!(e[0].message.ends_with("; allowed: a number > 0 mil/s"), "{}", e[0]);
    }

    #[test]
    fn every_table_of_the_schema_given_as_something_else_is_refused_with_its_keys() {
        let full = toml::Table::try_from(full_example()).unwrap();
        let mut all = vec![];
        paths(&full, "", &mut all);
        let tables: Vec<_> = all.iter().filter(|(_, t)| *t).map(|(p, _)| p.clone()).collect();
        // ten sections, two per-output tables of the estimator, three maps of [faults]
        assert_eq!(tables.len(), 15, "{tables:?}");
        for table in &tables {
            for value in ["[]", "[1, 2]", "[{}]", "3", "\"x\""] {
                let e = errors(&format!("{table} = {value}\n"));
                assert_eq!(e[0].field.as_deref(), Some(table.as_str()), "{table} = {value}: {e:?}");
                assert!(e[0].message.contains("must be a table"), "{}", e[0]);
                assert_eq!(e[0].location.map(|l| l.0), Some(1));
            }
        }
        let e = errors("horizon = [20, 2]\n");
        assert_eq!(
            e[0].to_string(),
            "c.toml:1:11: [horizon] horizon must be a table (a [horizon] section or an inline { … }) with the keys m, p, found an array"
        );
        // the same tables written as tables are read
        assert!(Config::parse("horizon = { p = 20, m = 2 }\n[faults.stale_samples]\n", Path::new("c.toml")).is_ok());
    }

    #[test]
    fn degradation_fields_belong_to_a_degraded_engine() {
        let e = errors("[engine]\nefficiency_loss_pct = 3.0\nfuel_flow_sensitivity = 0.9\n");
        let fields: Vec<_> = e.iter().filter_map(|e| e.field.as_deref()).collect();
        assert_eq!(fields, ["engine.efficiency_loss_pct", "engine.fuel_flow_sensitivity"]);
        assert_eq!(e[0].location, Some((2, 23)));
        let c = Config::parse("[engine]\ncondition = \"degraded\"\n", Path::new("c.toml")).unwrap();
        assert_eq!((c.engine.efficiency_loss_pct(), c.engine.fuel_flow_sensitivity()), (2.0, 0.95));
        let c = Config::parse("[engine]\ncondition = \"degraded\"\nefficiency_loss_pct = 1.0\n", Path::new("c.toml"));
        assert_eq!(c.unwrap().engine.efficiency_loss_pct(), 1.0);
        let e = errors("[engine]\ncondition = \"degraded\"\nfuel_flow_sensitivity = 2.0\n");
        assert_eq!(e[0].field.as_deref(), Some("engine.fuel_flow_sensitivity"));
    }

    #[test]
    fn prefixes_that_are_keywords_reserved_or_colliding_are_refused_and_ordinary_ones_kept() {
        for (prefix, why) in [
            ("_", "starts with a letter"),
            ("_tcc", "starts with a letter"),
            ("Tcc", "lower-case"),
            ("tc__c", "\"__\""),
            ("tcc_", "end in \"_\""),
            ("int", "keyword"),
            ("static", "keyword"),
            ("restrict", "keyword"),
            ("fn", "keyword"),
            ("async", "keyword"),
            ("gen", "keyword"),
            ("crate", "keyword"),
            ("std", "standard crate"),
            ("stdio", "<stdio.h>"),
            ("uint_x", "\"UINT\""),
            ("fe_clr", "\"FE_\""),
            ("thrd_a", "\"thrd_\""),
            ("qp", "forms the name qp_status"),
        ] {
            let e = prefix_problem(prefix).unwrap_or_else(|| panic!("{prefix} accepted"));
            assert!(e.contains(why), "{prefix}: {e}");
        }
        for ok in ["tcc", "tcc_2", "ecu_a", "torque", "x", "tcc_flight_hydraulic_degraded", &"a".repeat(40)] {
            assert_eq!(prefix_problem(ok), None, "{ok}");
        }
        assert!(prefix_problem(&"a".repeat(41)).is_some());
        // the templates do use the names the collision check looks for
        let (lower, upper, plain) = template_names();
        assert!(lower.iter().any(|s| s == "_state") && upper.iter().any(|s| s == "_NZ"), "{lower:?} {upper:?}");
        assert!(plain.contains("qp_status") && plain.contains("X_ONE"), "the templates spell out qp_status and X_ONE");
        assert!(prefix_problem("x").is_none() && !plain.contains("x_state"));
    }

    #[test]
    fn echoed_values_are_clipped_to_40_characters() {
        assert_eq!(clip("short"), "short");
        assert_eq!(clip(&"é".repeat(41)), format!("{}...", "é".repeat(40)));
        let long = "z".repeat(1000);
        let e = errors(&format!("[actuator]\nkind = \"{long}\"\n"));
        assert!(e[0].message.len() < 300 && e[0].message.contains(&format!("`{}...`", "z".repeat(40))), "{}", e[0]);
    }

    #[test]
    fn prefix_must_be_a_c_identifier() {
        assert!(errors("[codegen]\nprefix = \"9tcc\"\n")[0].message.contains("C identifier"));
        assert!(errors("[codegen]\nprefix = \"tc-c\"\n")[0].message.contains("C identifier"));
        assert!(Config::parse("[codegen]\nprefix = \"tcc_2\"\n", Path::new("c.toml")).is_ok());
    }
}
