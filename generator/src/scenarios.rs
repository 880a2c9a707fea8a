//! Scenarios: PLA profiles and flight-load clearance disturbances.
//!
//! Built-in events follow the paper (Fig. 5–10, Table 2: flight loads up to
//! 0.02 in with ~1 Hz bandwidth, i.e. rise times of 0.4–1 s) and the engine
//! notes (PROPOSAL magnitudes from NASA CR-165573 flight data: takeoff
//! rotation 3–5 mil, thrust reverse 2–4 mil, aircraft stall 3–6 mil).
//! Scenario files are TOML:
//!
//! ```toml
//! duration_s = 30.0
//! pla = [[0.0, 0.0], [1.0, 0.0], [1.5, 100.0]]     # [t_s, pla_pct], piecewise linear
//! flight_load = [[0.0, 0.0], [8.0, 0.0], [10.5, 4.0]]  # [t_s, mil], optional
//! ```

use serde::Deserialize;
use std::path::Path;

/// A piecewise-linear signal, held constant before the first and after the last point.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    points: Vec<(f64, f64)>,
}

impl Profile {
    /// Build from (t_s, value) points with non-decreasing times.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Profile, String> {
        if points.is_empty() {
            return Err("needs at least one [t_s, value] point".into());
        }
        for (k, &(t, v)) in points.iter().enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(format!("point {k} = [{t}, {v}] is not finite"));
            }
            if k > 0 && t < points[k - 1].0 {
                return Err(format!(
                    "times must not decrease: point {k} has t_s = {t} after t_s = {}",
                    points[k - 1].0
                ));
            }
        }
        Ok(Profile { points })
    }

    /// A constant signal.
    pub fn constant(value: f64) -> Profile {
        Profile { points: vec![(0.0, value)] }
    }

    /// Value at time `t_s`.
    pub fn at(&self, t_s: f64) -> f64 {
        let p = &self.points;
        if t_s <= p[0].0 {
            return p[0].1;
        }
        for w in p.windows(2) {
            let ((t0, v0), (t1, v1)) = (w[0], w[1]);
            if t_s <= t1 {
                return if t1 > t0 { v0 + (v1 - v0) * (t_s - t0) / (t1 - t0) } else { v1 };
            }
        }
        p[p.len() - 1].1
    }

    /// The breakpoints.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

/// A complete scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name (built-in name or file stem).
    pub name: String,
    /// Length of the run [s].
    pub duration_s: f64,
    /// PLA [%] against time.
    pub pla_pct: Profile,
    /// Flight-load clearance closure [mil] against time.
    pub flight_load_mil: Profile,
}

/// Names of the built-in scenarios.
pub const BUILT_IN: [&str; 5] = ["snap-accel", "takeoff", "thrust-reverse", "aircraft-stall", "reburst"];

fn built(name: &str, duration_s: f64, pla: &[(f64, f64)], load: &[(f64, f64)]) -> Scenario {
    Scenario {
        name: name.to_string(),
        duration_s,
        pla_pct: Profile::new(pla.to_vec()).expect("built-in PLA profile is valid"),
        flight_load_mil: Profile::new(load.to_vec()).expect("built-in load profile is valid"),
    }
}

/// A built-in scenario by name.
pub fn built_in(name: &str) -> Option<Scenario> {
    Some(match name {
        // the paper's large PLA transient (Fig. 5–7): ground idle to max in 0.5 s
        "snap-accel" => built(name, 60.0, &[(0.0, 0.0), (1.0, 0.0), (1.5, 100.0)], &[(0.0, 0.0)]),
        // idle-soaked engine to takeoff power; rotation load rises in 1 s,
        // held through the climb-out, then eases
        "takeoff" => built(
            name,
            40.0,
            &[(0.0, 0.0), (1.0, 0.0), (2.5, 100.0)],
            &[(0.0, 0.0), (8.0, 0.0), (9.0, 5.0), (22.0, 5.0), (27.0, 1.0)],
        ),
        // landing roll: approach power, reverse thrust near max with reverser
        // loads, then back to idle
        "thrust-reverse" => built(
            name,
            35.0,
            &[(0.0, 15.0), (1.0, 15.0), (2.5, 85.0), (18.0, 85.0), (20.0, 0.0)],
            &[(0.0, 0.0), (2.0, 0.0), (2.5, 4.0), (18.0, 4.0), (21.0, 0.0)],
        ),
        // purely exogenous: constant power, stall buffet/manoeuvre load
        "aircraft-stall" => {
            built(name, 20.0, &[(0.0, 70.0)], &[(0.0, 0.0), (2.0, 0.0), (2.5, 5.0), (8.0, 5.0), (10.0, 0.0)])
        }
        // max-power soaked engine: chop to idle, dwell 90 s, re-accelerate
        "reburst" => {
            built(name, 130.0, &[(0.0, 100.0), (1.0, 100.0), (2.0, 0.0), (92.0, 0.0), (93.0, 100.0)], &[(0.0, 0.0)])
        }
        _ => return None,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    duration_s: f64,
    pla: Vec<[f64; 2]>,
    #[serde(default)]
    flight_load: Vec<[f64; 2]>,
}

/// Longest scenario a file may ask for [s] (the longest built-in is 130 s).
pub const MAX_DURATION_S: f64 = 3600.0;

/// Load a scenario: a built-in name, or a path to a TOML scenario file.
pub fn load(name_or_path: &str) -> Result<Scenario, String> {
    if let Some(s) = built_in(name_or_path) {
        return Ok(s);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        return Err(format!(
            "scenario '{name_or_path}' is neither a built-in ({}) nor an existing file",
            BUILT_IN.join(", ")
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(&text, path)
}

/// Parse scenario TOML text (`path` is used for names and messages).
pub fn parse(text: &str, path: &Path) -> Result<Scenario, String> {
    let file: ScenarioFile = toml::from_str(text).map_err(|e| crate::config::describe_toml_error(path, text, &e))?;
    // `file:line:col: [field]`, pointing at the field where the text spells it out
    let at = |field: &str| match crate::config::locate(text, field) {
        Some((l, c)) => format!("{}:{l}:{c}: [{field}]", path.display()),
        None => format!("{}: [{field}]", path.display()),
    };
    if !(file.duration_s.is_finite() && file.duration_s > 0.0 && file.duration_s <= MAX_DURATION_S) {
        return Err(format!(
            "{} duration_s = {} must be a number of seconds in (0, {MAX_DURATION_S}]",
            at("duration_s"),
            crate::config::readable(file.duration_s)
        ));
    }
    let pla =
        Profile::new(file.pla.iter().map(|p| (p[0], p[1])).collect()).map_err(|e| format!("{} pla {e}", at("pla")))?;
    if let Some(&(t, v)) = pla.points().iter().find(|(_, v)| !(-10.0..=110.0).contains(v)) {
        return Err(format!(
            "{} pla point [{t}, {v}] is outside the lever range: values must be in -10..110 %",
            at("pla")
        ));
    }
    let load = if file.flight_load.is_empty() {
        vec![(0.0, 0.0)]
    } else {
        file.flight_load.iter().map(|p| (p[0], p[1])).collect()
    };
    let flight_load_mil = Profile::new(load).map_err(|e| format!("{} flight_load {e}", at("flight_load")))?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into());
    Ok(Scenario { name, duration_s: file.duration_s, pla_pct: pla, flight_load_mil })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_interpolates_and_holds_at_the_ends() {
        let p = Profile::new(vec![(1.0, 0.0), (3.0, 10.0), (3.0, 20.0)]).unwrap();
        assert_eq!(p.at(0.0), 0.0);
        assert_eq!(p.at(2.0), 5.0);
        assert_eq!(p.at(3.5), 20.0);
    }

    #[test]
    fn decreasing_times_are_rejected_with_the_point() {
        let e = Profile::new(vec![(1.0, 0.0), (0.5, 1.0)]).unwrap_err();
        assert!(e.contains("point 1"), "{e}");
    }

    #[test]
    fn every_built_in_loads() {
        for name in BUILT_IN {
            let s = load(name).unwrap();
            assert!(s.duration_s > 0.0);
        }
    }

    #[test]
    fn scenario_file_parses_and_unknown_keys_are_rejected() {
        let ok = parse("duration_s = 5.0\npla = [[0.0, 10.0], [1.0, 50.0]]\n", Path::new("x.toml")).unwrap();
        assert_eq!(ok.pla_pct.at(0.5), 30.0);
        assert_eq!(ok.flight_load_mil.at(3.0), 0.0);
        let e = parse("duration_s = 5.0\npla = [[0.0, 10.0]]\nplaa = 1\n", Path::new("x.toml")).unwrap_err();
        assert!(e.contains("plaa"), "{e}");
    }
}
