//! The plant's measured outputs as the controller sees them, and the parts
//! some of them play: which one is the constrained clearance, which one
//! schedules the model, which one echoes the applied command. Everything
//! above `plant/` reads outputs through this description, never through the
//! built-in engine's output order.

use crate::config::Config;
use crate::engine::modelled::{CLR, N_OUTPUTS, OUTPUT_NAMES, XACT, XN2};

/// The built-in engine's command read-back (UACT), which an FMU plant without one borrows.
pub use crate::engine::modelled::UACT;

/// One measured output channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Name with its unit suffix (`xn2_rpm`, `egt_k`): the emitted tables' and CSVs' name.
    pub name: String,
    /// Unit (`rpm`, `K`, `mil`).
    pub unit: String,
    /// Natural scale: the Riccati equation is solved with every output
    /// divided by it (absent: the largest magnitude of its trims).
    pub scale: Option<f64>,
    /// Sensor noise standard deviation, in the unit.
    pub measurement_std: f64,
    /// Per-sample random walk of the output disturbance, in the unit.
    pub disturbance_std: f64,
    /// Plausible range given by the user (absent: derived from the trims).
    pub plausible: Option<(f64, f64)>,
    /// Stale-detection run length [samples] (0 = off).
    pub stale_samples: u32,
}

impl Channel {
    /// The unit as a name suffix (`kg/s` → `kg_s`, `K` → `k`).
    pub fn unit_suffix(&self) -> String {
        self.unit.to_lowercase().replace('/', "_")
    }

    /// The name without its unit suffix (`clr_mil` → `clr`, `wf_kg_s` → `wf`).
    pub fn short_name(&self) -> &str {
        let suffix = format!("_{}", self.unit_suffix());
        self.name.strip_suffix(&suffix).filter(|s| !s.is_empty()).unwrap_or(&self.name)
    }
}

/// How the derived plausible ranges account for the actuator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Authority {
    /// The built-in engine: CLR = unactuated − XACT, XACT and UACT span the stroke.
    BuiltIn { position: usize },
    /// Any other plant: the envelope of its trims at both stroke ends as well.
    StrokeEndTrims,
}

/// The measured outputs in the order the controller reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct Outputs {
    pub channels: Vec<Channel>,
    /// The constrained clearance [mil].
    pub clearance: usize,
    /// The scheduling variable.
    pub schedule: usize,
    /// The output that reads back the applied actuator command [mil]: the
    /// controller starts from it and screens it against its own command.
    pub command_echo: usize,
    pub authority: Authority,
}

impl Outputs {
    /// Number of measured outputs.
    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// Whether there are none (never, for a checked config).
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// Names with units, in order.
    pub fn names(&self) -> Vec<String> {
        self.channels.iter().map(|c| c.name.clone()).collect()
    }

    /// The built-in engine's six outputs (paper Table 1) with the config's
    /// noise, disturbance and screening values.
    pub fn built_in(config: &Config) -> Outputs {
        /// Natural scales: XN2 rpm, WF kg/s, T5 K, CLR, XACT, UACT mil.
        const SCALES: [f64; N_OUTPUTS] = [3750.0, 2.27, 1000.0, 100.0, 100.0, 100.0];
        const UNITS: [&str; N_OUTPUTS] = ["rpm", "kg/s", "K", "mil", "mil", "mil"];
        let (est, f) = (&config.estimator, &config.faults);
        let (noise, walk) = (est.measurement_std.to_array(), est.disturbance_std.to_array());
        let stale = f.stale_samples.to_array();
        let plausible = match (&f.plausible_min, &f.plausible_max) {
            (Some(lo), Some(hi)) => Some((lo.to_array(), hi.to_array())),
            _ => None,
        };
        let channels = (0..N_OUTPUTS)
            .map(|i| Channel {
                name: OUTPUT_NAMES[i].to_string(),
                unit: UNITS[i].to_string(),
                scale: Some(SCALES[i]),
                measurement_std: noise[i],
                disturbance_std: walk[i],
                plausible: plausible.map(|(lo, hi)| (lo[i], hi[i])),
                stale_samples: stale[i],
            })
            .collect();
        Outputs {
            channels,
            clearance: CLR,
            schedule: XN2,
            command_echo: UACT,
            authority: Authority::BuiltIn { position: XACT },
        }
    }
}
