//! The field table: each config field's key, kind, range, unit, meaning and
//! condition, written once. The range checks and the cross-field relations
//! of [`Config::check`](super::Config), the "allowed:" hints of type errors
//! ([`allowed`]), `mpcgen init`'s commented file ([`init_toml`]) and the
//! config reference page docs/config-reference.md ([`reference_markdown`]) are all produced from it.
//!
//! Defaults are not in the table: they are the schema structs' `Default`
//! impls, and the table reads them from `Config::default()` (through its TOML
//! form, by dotted key) wherever it shows one. The defaults are typed values
//! — enums, a list of languages, a path, per-output structs — that the
//! compiler checks against the schema; written in the table they would need a
//! second, untyped spelling of each, and `Default` impls generated from that.
//! An optional field has no default value; its [`Absent`] says what the
//! design uses when it is not given.

use super::{Config, EngineConfig, MAX_PREFIX_LEN, PerOutput, readable};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Largest prediction horizon p [samples]: the emitted tables are indexed
/// with 16 bits and the worst-case QP is sized for it.
pub const MAX_HORIZON_P: usize = 200;
/// Largest control horizon m [samples]: the QP is dense in m.
pub const MAX_HORIZON_M: usize = 10;
/// Shortest accepted controller sample time [s]: below 1 ms (1 kHz) the
/// discrete models approach the identity and the Riccati iteration fails.
pub const MIN_SAMPLE_TIME_S: f64 = 1e-3;
/// Longest accepted controller sample time [s].
pub const MAX_SAMPLE_TIME_S: f64 = 1.0;
/// Longest truth-engine RK4 step [s] (the servovalve's dynamics need it).
pub const MAX_TRUTH_STEP_S: f64 = 2e-3;
/// Largest accepted cost weight: beyond it the squares in the condensed
/// Hessian lose the accuracy the solver needs.
pub const MAX_WEIGHT: f64 = 1e12;
/// Largest accepted run length of the fault screens [samples].
const MAX_SAMPLES: f64 = 1e6;
/// Largest accepted emitted-QP iteration cap and truth substep count.
const MAX_COUNT: f64 = 1e4;
/// Largest accepted falsification budget [QP solves].
const MAX_FALSIFICATION_SOLVES: f64 = 1e5;

/// One end of a range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// No bound on that side (the value must still be finite).
    None,
    /// The end itself is excluded.
    Open(f64),
    /// The end itself is included.
    Closed(f64),
}

/// What a field holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A finite number.
    Number,
    /// An integer.
    Integer,
    /// One of these strings.
    Choice(&'static [&'static str]),
    /// A non-empty array of these strings, each at most once.
    Set(&'static [&'static str]),
    /// The symbol prefix (see [`prefix_problem`](super::prefix_problem)).
    Identifier,
    /// A path string.
    Path,
    /// A table with one number (an integer if `integer`) per measured output
    /// ([`PerOutput::NAMES`]), all six of them if `all_six`; the range and
    /// the relations apply to each.
    Outputs { integer: bool, all_six: bool },
}

/// A rule between a field and another one (dotted key), checked when both
/// values are finite (a ratio: when the field's own range holds too).
/// Between two [`Kind::Outputs`] fields it holds output by output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Relation {
    /// The value is at most the other's.
    AtMost(&'static str),
    /// The value is at least the other's.
    AtLeast(&'static str),
    /// The value is larger than the other's.
    Exceeds(&'static str),
    /// `over` divided by the value is at most `max` (in `over`'s unit); `why` says why.
    RatioAtMost { over: &'static str, max: f64, why: &'static str },
}

/// A field that belongs to one value of another field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct When {
    /// The deciding field (dotted, same section).
    pub key: &'static str,
    /// Its value for which this field applies.
    pub value: &'static str,
    /// Whether this field must then be given.
    pub required: bool,
    /// Why it does not apply otherwise.
    pub otherwise: &'static str,
}

/// What the design uses when an optional field is not given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Absent {
    /// This value (a named constant of the schema).
    Value(f64),
    /// What the words say (derived from other fields, or nothing).
    Means(&'static str),
}

/// A condition on a number beyond its range, as (test, wording).
pub type Extra = (fn(f64) -> bool, &'static str);

/// One field of `config.toml`.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    /// Dotted key (`horizon.p`).
    pub key: &'static str,
    pub kind: Kind,
    /// Range of a number or integer (of each value of [`Kind::Outputs`]).
    pub lo: Bound,
    pub hi: Bound,
    /// 0 is accepted too, outside the range, and means "off".
    pub zero_is_off: bool,
    /// Unit as written after a number ("" for a pure number).
    pub unit: &'static str,
    /// What the field means.
    pub meaning: &'static str,
    /// Why the range is what it is, for its violation ("" if evident).
    pub why: &'static str,
    /// A further test each number must pass.
    pub extra: Option<Extra>,
    pub relations: &'static [Relation],
    pub when: Option<When>,
    /// `Some` for an optional field (no default value).
    pub absent: Option<Absent>,
    /// Shares the README row of the field before it (pairs such as min/max).
    pub joins_previous: bool,
}

impl Field {
    const fn new(key: &'static str, kind: Kind, unit: &'static str, meaning: &'static str) -> Field {
        Field {
            key,
            kind,
            lo: Bound::None,
            hi: Bound::None,
            zero_is_off: false,
            unit,
            meaning,
            why: "",
            extra: None,
            relations: &[],
            when: None,
            absent: None,
            joins_previous: false,
        }
    }
    const fn range(mut self, lo: Bound, hi: Bound) -> Field {
        self.lo = lo;
        self.hi = hi;
        self
    }
    const fn why(mut self, why: &'static str) -> Field {
        self.why = why;
        self
    }
    const fn extra(mut self, extra: Extra) -> Field {
        self.extra = Some(extra);
        self
    }
    const fn relations(mut self, relations: &'static [Relation]) -> Field {
        self.relations = relations;
        self
    }
    const fn when(mut self, when: When) -> Field {
        self.when = Some(when);
        self
    }
    const fn absent(mut self, absent: Absent) -> Field {
        self.absent = Some(absent);
        self
    }
    const fn off(mut self) -> Field {
        self.zero_is_off = true;
        self
    }
    const fn joins(mut self) -> Field {
        self.joins_previous = true;
        self
    }

    /// The key within its section (`p` of `horizon.p`).
    pub fn name(&self) -> &'static str {
        self.key.rsplit_once('.').map_or(self.key, |(_, k)| k)
    }

    /// Whether `x` is in the range (or is the "off" 0).
    pub fn in_range(&self, x: f64) -> bool {
        let lo = match self.lo {
            Bound::None => true,
            Bound::Open(a) => x > a,
            Bound::Closed(a) => x >= a,
        };
        let hi = match self.hi {
            Bound::None => true,
            Bound::Open(b) => x < b,
            Bound::Closed(b) => x <= b,
        };
        (self.zero_is_off && x == 0.0) || (x.is_finite() && lo && hi)
    }

    fn integer(&self) -> bool {
        matches!(self.kind, Kind::Integer | Kind::Outputs { integer: true, .. })
    }

    /// A bound or value as written in this field's kind.
    pub fn shown(&self, x: f64) -> String {
        if self.integer() && x.fract() == 0.0 && x.abs() < 1e15 { format!("{}", x as i64) } else { readable(x) }
    }

    /// What one number of this field may be: its range, unit and extra test, no relation
    /// (`a number in [0, 20) %`, `0 (off) or an integer in 2..=1000000 samples`).
    pub fn range_text(&self) -> String {
        let (what, integer) = if self.integer() { ("an integer", true) } else { ("a number", false) };
        let s = |x| self.shown(x);
        let end = |b: Bound, open: char, closed: char| match b {
            Bound::None => None,
            Bound::Open(x) => Some((open, x)),
            Bound::Closed(x) => Some((closed, x)),
        };
        let mut t = match (end(self.lo, '(', '['), end(self.hi, ')', ']')) {
            (Some(('[', a)), Some((']', b))) if integer => format!("{what} in {}..={}", s(a), s(b)),
            (Some((open, a)), Some((close, b))) => format!("{what} in {open}{}, {}{close}", s(a), s(b)),
            (None, None) if !self.unit.is_empty() => return format!("a finite {} of {}", &what[2..], self.unit),
            (None, None) => format!("a finite {}", &what[2..]),
            (Some((open, a)), None) => format!("{what} {} {}", if open == '(' { '>' } else { '≥' }, s(a)),
            (None, Some((close, b))) => format!("{what} {} {}", if close == ')' { '<' } else { '≤' }, s(b)),
        };
        if self.zero_is_off {
            t = format!("0 (off) or {t}");
        }
        if !self.unit.is_empty() {
            t = format!("{t} {}", self.unit);
        }
        if let Some((_, says)) = self.extra {
            t = format!("{t} {says}");
        }
        t
    }

    /// The relations and the condition, as appended to [`Field::range_text`].
    fn rules_text(&self, output: Option<&str>) -> String {
        let other = |o: &str| match output {
            Some(name) if field(o).is_some_and(|f| matches!(f.kind, Kind::Outputs { .. })) => format!("{o}.{name}"),
            _ => o.to_string(),
        };
        let mut t = String::new();
        for r in self.relations {
            let _ = match r {
                Relation::AtMost(o) => write!(t, ", at most {}", other(o)),
                Relation::AtLeast(o) => write!(t, ", at least {}", other(o)),
                Relation::Exceeds(o) => write!(t, ", more than {}", other(o)),
                Relation::RatioAtMost { over, max, .. } => {
                    let unit = field(over).map_or("", |f| f.unit);
                    write!(t, ", with {over} / {} ≤ {} {unit}", self.key, readable(*max))
                }
            };
        }
        if let Some(w) = self.when {
            let required = if w.required { ", and then required" } else { "" };
            let _ = write!(t, " (only with {} = \"{}\"{required})", short(w.key), w.value);
        }
        t
    }

    /// What the field accepts, in full: the "allowed:" hint of a type error,
    /// the init comment and the README's "accepts" column.
    pub fn accepts(&self) -> String {
        let quoted = |v: &[&str]| v.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ");
        let rules = self.rules_text(None);
        match self.kind {
            Kind::Number | Kind::Integer => format!("{}{rules}", self.range_text()),
            Kind::Choice(v) => format!("one of {}{rules}", quoted(v)),
            Kind::Set(v) => format!("a non-empty array of {}, each at most once{rules}", quoted(v)),
            Kind::Identifier => format!(
                "a lower-case identifier [a-z][a-z0-9_]* of at most {MAX_PREFIX_LEN} characters, no \"__\", \
                 not a C or Rust keyword{rules}"
            ),
            Kind::Path => format!("a non-empty path string without NUL, relative to the config file{rules}"),
            Kind::Outputs { all_six, .. } => {
                let which = if all_six { "all six outputs" } else { "values per output" };
                let each = self.output_accepts("<output>");
                format!("a table of {which} ({}), each {each}", PerOutput::NAMES.join(", "))
            }
        }
    }

    /// What one output's value of a [`Kind::Outputs`] field accepts.
    pub fn output_accepts(&self, output: &str) -> String {
        format!("{}{}", self.range_text(), self.rules_text(Some(output)))
    }
}

/// The last part of a dotted key.
pub fn short(key: &str) -> &str {
    key.rsplit_once('.').map_or(key, |(_, k)| k)
}

use Bound::{Closed, Open};

fn square_is_normal(x: f64) -> bool {
    (x * x).is_normal()
}

fn square_is_finite(x: f64) -> bool {
    (x * x).is_finite()
}

const DEGRADED: When = When {
    key: "engine.condition",
    value: "degraded",
    required: false,
    otherwise: "a nominal engine has no deterioration",
};
const OUTPUTS_ALL: Kind = Kind::Outputs { integer: false, all_six: true };

/// Every field of `config.toml`, in the schema's order.
pub static FIELDS: &[Field] = &[
    Field::new("engine.condition", Kind::Choice(&["nominal", "degraded"]), "", "a new engine, or ~6000 cycles of deterioration plus a fuel-flow sensitivity shift"),
    Field::new("engine.efficiency_loss_pct", Kind::Number, "%", "efficiency loss as a share of fuel power (6000 cycles ≈ 2 %)")
        .range(Closed(0.0), Open(20.0))
        .when(DEGRADED)
        .absent(Absent::Value(EngineConfig::DEFAULT_EFFICIENCY_LOSS_PCT)),
    Field::new("engine.fuel_flow_sensitivity", Kind::Number, "", "actual / metered fuel (0.95 = the paper's −5 %)")
        .range(Closed(0.5), Closed(1.5))
        .when(DEGRADED)
        .absent(Absent::Value(EngineConfig::DEFAULT_FUEL_FLOW_SENSITIVITY)),
    Field::new("engine.accel_time_s", Kind::Number, "s", "built-in engine: idle→95 % fan-speed time of an open-loop 0→100 % PLA snap; scales the accel fuel schedule and the fan-speed loop with it (default: today's engine)")
        .range(Closed(EngineConfig::MIN_ACCEL_TIME_S), Closed(EngineConfig::MAX_ACCEL_TIME_S))
        .why("(what the engine honours: faster needs an EGT overshoot above 1300 K, slower leaves a degraded engine too little surge margin to reach max power)"),
    Field::new("actuator.kind", Kind::Choice(&["hydraulic", "thermal"]), "", "hydraulic (nonlinear truth, eq. 8 reduced model) or thermal (first order)"),
    Field::new("actuator.tau_s", Kind::Number, "s", "thermal actuator time constant (paper: 1.6 fast, 5.3 slow)")
        .range(Open(0.0), Bound::None)
        .when(When {
            key: "actuator.kind",
            value: "thermal",
            required: true,
            otherwise: "the hydraulic actuator's dynamics are fixed (paper eq. 8)",
        }),
    Field::new("model.kind", Kind::Choice(&["rlpv", "jacobian"]), "", "internal model: rate-based LPV (eq. 3–4) or Jacobian LPV (eq. 2, the baseline)"),
    Field::new("model.grid_points", Kind::Integer, "", "linearisation points, equispaced in PLA (paper: 9)")
        .range(Closed(2.0), Closed(64.0))
        .why("(a grid needs two points)"),
    Field::new("model.pla_min_pct", Kind::Number, "%", "lowest grid PLA (0 = ground idle)").range(Closed(0.0), Closed(100.0)),
    Field::new("model.pla_max_pct", Kind::Number, "%", "highest grid PLA (100 = max power)")
        .range(Closed(0.0), Closed(100.0))
        .relations(&[Relation::Exceeds("model.pla_min_pct")])
        .joins(),
    Field::new("model.output_leak_per_s", Kind::Number, "1/s", "R-LPV output leak Λ (eq. 4; 0 = pure integrators)").range(Closed(0.0), Bound::None),
    Field::new("model.prediction", Kind::Choice(&["frozen", "scheduled"]), "", "the model along the horizon: frozen at the current fan speed (per-point condensed tables) or scheduled on the predicted one (quasi-LPV, eq. 6)"),
    Field::new("model.linearization_uact_mil", Kind::Number, "mil", "actuator command at the trims (mid stroke keeps every clamp away from the finite differences)")
        .range(Closed(0.0), Closed(100.0))
        .why("(the stroke)"),
    Field::new("timing.sample_time_s", Kind::Number, "s", "controller sample time (paper: 0.02 s, 50 Hz)")
        .range(Closed(MIN_SAMPLE_TIME_S), Closed(MAX_SAMPLE_TIME_S))
        .why("(1 kHz .. 1 Hz; the paper and the shipped configs use 0.02)"),
    Field::new("timing.engine_substeps", Kind::Integer, "", "RK4 steps of the truth engine per controller sample")
        .range(Closed(1.0), Closed(MAX_COUNT))
        .relations(&[Relation::RatioAtMost { over: "timing.sample_time_s", max: MAX_TRUTH_STEP_S, why: "the truth step; the servovalve needs it" }]),
    Field::new("horizon.p", Kind::Integer, "samples", "prediction horizon").range(Closed(1.0), Closed(MAX_HORIZON_P as f64)),
    Field::new("horizon.m", Kind::Integer, "samples", "control horizon")
        .range(Closed(1.0), Closed(MAX_HORIZON_M as f64))
        .relations(&[Relation::AtMost("horizon.p")])
        .why("(the QP is dense in m)")
        .joins(),
    Field::new("weights.clearance", Kind::Number, "1/mil²", "Q on the clearance tracking error")
        .range(Open(0.0), Closed(MAX_WEIGHT))
        .why("(Q must be positive definite)"),
    Field::new("weights.moves", Kind::Number, "1/mil²", "R on the actuator command steps; the paper's R/Q = 0.001 (clearance in inches, command normalised to the stroke) is 0.1 here")
        .range(Open(0.0), Closed(MAX_WEIGHT))
        .why("(it keeps the QP Hessian positive definite)"),
    Field::new("weights.slack_quadratic", Kind::Number, "1/mil²", "quadratic penalty on the constraint slack").range(Open(0.0), Closed(MAX_WEIGHT)),
    Field::new("weights.slack_linear", Kind::Number, "1/mil", "linear penalty on the slack; a large one makes the softening exact but the command chatters riding the limit (docs/paper-comparison.md, \"Riding the limit\")")
        .range(Closed(0.0), Closed(MAX_WEIGHT))
        .joins(),
    Field::new("constraints.clearance_limit_mil", Kind::Number, "mil", "minimum clearance, the blade-rub limit").range(Closed(0.0), Closed(100.0)),
    Field::new("constraints.clearance_setpoint_mil", Kind::Number, "mil", "clearance set point (paper: equal to the limit)")
        .range(Closed(0.0), Closed(100.0))
        .relations(&[Relation::AtLeast("constraints.clearance_limit_mil")]),
    Field::new("constraints.stroke_min_mil", Kind::Number, "mil", "actuator stroke lower limit")
        .range(Closed(0.0), Closed(100.0))
        .why("(the actuator's hard stops)"),
    Field::new("constraints.stroke_max_mil", Kind::Number, "mil", "actuator stroke upper limit")
        .range(Closed(0.0), Closed(100.0))
        .relations(&[Relation::Exceeds("constraints.stroke_min_mil")])
        .why("(the actuator's hard stops)")
        .joins(),
    Field::new("constraints.rate_limit_mil_s", Kind::Number, "mil/s", "actuator command rate limit")
        .range(Open(0.0), Bound::None)
        .absent(Absent::Means("none")),
    Field::new("estimator.measurement_std", OUTPUTS_ALL, "", "sensor noise standard deviation per output, in its unit")
        .range(Open(0.0), Bound::None)
        .extra((square_is_normal, "with a finite, nonzero square"))
        .why("(V = diag(std²) must be positive definite)"),
    Field::new("estimator.disturbance_std", OUTPUTS_ALL, "", "per-sample random walk of the output disturbances, in the output's unit; large against measurement_std makes the estimator near-deadbeat, as tuned in the paper")
        .range(Closed(0.0), Bound::None)
        .extra((square_is_finite, "with a finite square"))
        .why("(W = diag(std²) must be positive semidefinite)"),
    Field::new("estimator.state_std_frac", Kind::Number, "", "process noise on the engine-model states, a fraction of their natural scale per sample").range(Closed(0.0), Closed(1000.0)),
    Field::new("estimator.pla_filter_tau_s", Kind::Number, "s", "first-order filter on PLA before the controller uses it; 0 = raw PLA, the paper's (R-LPV differentiates PLA: 0.5 s removes Fig. 10's sensor noise)")
        .range(Closed(0.0), Closed(10.0)),
    Field::new("estimator.clearance_rate_std_mil_s", Kind::Number, "mil/s", "per-sample random walk of the clearance disturbance's rate; > 0 adds one estimator state (a ramp disturbance model), 0 = the paper's step model; the flight configs use 300–1000")
        .range(Closed(0.0), Closed(1000.0)),
    Field::new("codegen.languages", Kind::Set(&["rust", "c", "fmu"]), "", "languages to emit; \"fmu\" also writes `<prefix>.fmu`, the C controller as a Co-Simulation FMU (docs/controller-fmu.md)"),
    Field::new("codegen.fmi_version", Kind::Integer, "", "FMI version of the controller FMU (2 = FMI 2.0, 3 = FMI 3.0)").range(Closed(2.0), Closed(3.0)),
    Field::new("codegen.precision", Kind::Choice(&["f32", "f64"]), "", "floating-point precision of the emitted code"),
    Field::new("codegen.prefix", Kind::Identifier, "", "symbol prefix: file names, C identifiers, Rust module name"),
    Field::new("codegen.out_dir", Kind::Path, "", "output directory, relative to the config file's directory"),
    Field::new("codegen.max_iterations", Kind::Integer, "", "iteration cap of the emitted QP routine (`mpcgen build` warns when it is below the worst case found, or within 2x of it)")
        .range(Closed(1.0), Closed(MAX_COUNT)),
    Field::new("codegen.falsification_budget", Kind::Integer, "QP solves", "QP solves of `mpcgen build`'s search for the worst-case iteration count beyond the sampled one (a local search over warm starts and the physically reachable inputs, manifest.json worst_case.falsified)")
        .range(Closed(1.0), Closed(MAX_FALSIFICATION_SOLVES))
        .off()
        .why("(a few seconds of search at the bound)"),
    Field::new("faults.plausible_min", OUTPUTS_ALL, "", "plausible lower bound per measured channel, in its unit; absent: the envelope of the grid trims and of open-loop idle↔max lever snaps, CLR widened by the actuator's authority, XACT/UACT the stroke, each widened by envelope_margin_frac of its span")
        .absent(Absent::Means("derived")),
    Field::new("faults.plausible_max", OUTPUTS_ALL, "", "plausible upper bound per measured channel (absent: derived likewise; give both or neither)")
        .relations(&[Relation::Exceeds("faults.plausible_min")])
        .absent(Absent::Means("derived"))
        .joins(),
    Field::new("faults.envelope_margin_frac", Kind::Number, "", "widening of the derived plausible ranges, a fraction of their span on each side").range(Closed(0.0), Closed(10.0)),
    Field::new("faults.max_step_frac", Kind::Number, "", "largest accepted change of a channel per elapsed sample, a fraction of its plausible range").range(Open(0.0), Closed(1.0)),
    Field::new("faults.stale_samples", Kind::Outputs { integer: true, all_six: false }, "samples", "reject a channel bit-identical for this many consecutive samples; only for channels whose noise guarantees change (not XACT, UACT)")
        .range(Closed(2.0), Closed(MAX_SAMPLES))
        .off(),
    Field::new("faults.pla_min_pct", Kind::Number, "%", "plausible PLA lower bound (wide enough for the paper's PLA-noise study)")
        .range(Bound::None, Closed(0.0))
        .why("(ground idle must be plausible)"),
    Field::new("faults.pla_max_pct", Kind::Number, "%", "plausible PLA upper bound")
        .range(Closed(100.0), Bound::None)
        .why("(max power must be plausible)")
        .joins(),
    Field::new("faults.pla_max_step_pct", Kind::Number, "% per sample", "largest accepted PLA change per elapsed sample").range(Open(0.0), Bound::None).joins(),
    Field::new("faults.safe_after_samples", Kind::Integer, "samples", "consecutive samples with a rejected input before the command ramps to the safe position (status SafeMode)")
        .range(Closed(1.0), Closed(MAX_SAMPLES)),
    Field::new("faults.safe_position_mil", Kind::Number, "mil", "the safe command (CLR = unactuated clearance − XACT: the bottom of the stroke opens the gap)")
        .relations(&[Relation::AtLeast("constraints.stroke_min_mil"), Relation::AtMost("constraints.stroke_max_mil")])
        .absent(Absent::Means("stroke_min_mil")),
    Field::new("faults.safe_rate_mil_s", Kind::Number, "mil/s", "rate at which the command approaches the safe position").range(Open(0.0), Bound::None),
    Field::new("faults.coast_clearance_closure_mil_s", Kind::Number, "mil/s", "while the clearance probe is rejected the estimated clearance is lowered at this rate (an unmeasured flight load closing the gap)")
        .range(Closed(0.0), Closed(1000.0)),
];

/// The field of a dotted key (`faults.plausible_min`; not its outputs).
pub fn field(key: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.key == key)
}

/// The sections of the config, in order.
pub fn sections() -> Vec<&'static str> {
    let mut v: Vec<&str> = vec![];
    for f in FIELDS {
        let s = f.key.split('.').next().unwrap_or("");
        if v.last() != Some(&s) {
            v.push(s);
        }
    }
    v
}

/// What a field accepts, for messages about values of the wrong type or
/// kind: every section, field and per-output value of [`FIELDS`].
pub fn allowed(key: &str) -> Option<&'static str> {
    static HINTS: std::sync::OnceLock<BTreeMap<String, String>> = std::sync::OnceLock::new();
    let hints = HINTS.get_or_init(|| {
        let mut m: BTreeMap<String, String> = sections().into_iter().map(|s| (s.into(), "a table".into())).collect();
        for f in FIELDS {
            m.insert(f.key.into(), f.accepts());
            if let Kind::Outputs { .. } = f.kind {
                for name in PerOutput::NAMES {
                    m.insert(format!("{}.{name}", f.key), f.output_accepts(name));
                }
            }
        }
        m
    });
    hints.get(key).map(String::as_str)
}

/// The value at a dotted key of a TOML table.
pub fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let (first, rest) = key.split_once('.').map_or((key, None), |(a, b)| (a, Some(b)));
    let v = table.get(first)?;
    match rest {
        None => Some(v),
        Some(r) => lookup(v.as_table()?, r),
    }
}

/// `Config::default()` as a TOML table: where the table reads defaults.
fn defaults() -> toml::Table {
    toml::Table::try_from(Config::default()).expect("a Config always serialises")
}

/// A field's default as TOML (`20`, `"nominal"`, `["rust", "c"]`), or what its absence means.
fn default_text(f: &Field, defaults: &toml::Table) -> (String, bool) {
    match (lookup(defaults, f.key), f.absent) {
        (Some(v), _) => (v.to_string(), true),
        (None, Some(Absent::Value(x))) => (toml::Value::Float(x).to_string(), true),
        (None, Some(Absent::Means(m))) => (m.to_string(), false),
        (None, None) => ("—".into(), false),
    }
}

/// The values of a per-output table, in output order.
fn in_output_order(t: &toml::Table) -> impl Iterator<Item = (&'static str, &toml::Value)> {
    PerOutput::NAMES.into_iter().filter_map(|n| Some((n, t.get(n)?)))
}

/// The file `mpcgen init` writes: every field, each under a comment with its
/// meaning, unit and what it accepts; optional fields commented out. It
/// parses back to `Config::default()`.
pub fn init_toml() -> String {
    let d = defaults();
    let mut out = String::from(
        "# mpcgen controller design: the paper's transient hydraulic case (DeCastro 2007, Fig. 5-7).\n\
         # Every field below is the default; delete any you do not want to change.\n",
    );
    let mut section = "";
    for f in FIELDS {
        let (s, name) = f.key.split_once('.').unwrap_or(("", f.key));
        if s != section {
            let _ = write!(out, "\n[{s}]\n");
            section = s;
        }
        let unit = if f.unit.is_empty() { String::new() } else { format!(" [{}]", f.unit) };
        let _ = writeln!(out, "# {}{unit}.", f.meaning);
        let _ = writeln!(out, "# Accepts {}.", f.accepts());
        match (lookup(&d, f.key), f.when) {
            (Some(toml::Value::Table(t)), _) => {
                let values: Vec<String> = in_output_order(t).map(|(n, v)| format!("{n} = {v}")).collect();
                let _ = writeln!(out, "{name} = {{ {} }}", values.join(", "));
            }
            (Some(v), _) => {
                let _ = writeln!(out, "{name} = {v}");
            }
            (None, Some(w)) if w.required => {
                let _ = writeln!(out, "# {name} = <value>  (required with {} = \"{}\")", short(w.key), w.value);
            }
            (None, _) => {
                let _ = writeln!(out, "# {name} = <value>  (optional; absent: {})", default_text(f, &d).0);
            }
        }
    }
    out
}

/// The README's "config.toml reference" table, one row per field (pairs
/// marked [`Field::joins_previous`] share one).
pub fn reference_markdown() -> String {
    let d = defaults();
    let mut rows: Vec<Vec<&Field>> = vec![];
    for f in FIELDS {
        match rows.last_mut() {
            Some(row) if f.joins_previous => row.push(f),
            _ => rows.push(vec![f]),
        }
    }
    let mut out = String::from("| field | default | accepts | meaning |\n|---|---|---|---|\n");
    for row in rows {
        let mut cells: [Vec<String>; 4] = Default::default();
        for f in &row {
            let outputs = matches!(f.kind, Kind::Outputs { .. });
            let key = if outputs { format!("`{}.<output>`", f.key) } else { format!("`{}`", f.key) };
            let default = match lookup(&d, f.key) {
                Some(toml::Value::Table(t)) => {
                    let v: Vec<String> = in_output_order(t).map(|(_, v)| v.to_string()).collect();
                    format!("`{}`", v.join(", "))
                }
                _ => match default_text(f, &d) {
                    (t, true) => format!("`{t}`"),
                    (t, false) => t,
                },
            };
            let (accepts, meaning) = (f.accepts(), f.meaning.to_string());
            let tag = |s: String| if row.len() > 1 { format!("{}: {s}", f.name()) } else { s };
            for (cell, text) in cells.iter_mut().zip([key, default, tag(accepts), tag(meaning)]) {
                cell.push(text);
            }
        }
        let joined: Vec<String> =
            cells.iter().enumerate().map(|(k, c)| c.join(if k < 2 { ", " } else { "; " })).collect();
        let _ = writeln!(out, "| {} |", joined.join(" | "));
    }
    out
}
