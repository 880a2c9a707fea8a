//! The semantic checks of a parsed config: one loop over [`FIELDS`] for
//! each field's range, condition and relations, then the rules no single
//! field states (plausible ranges given together and around the clearance
//! limits), which take their wording from the table too.

use super::fields::{FIELDS, Field, Kind, Relation, field, lookup, short};
use super::{Config, ConfigError, PerOutput, locate, prefix_problem};
use std::path::Path;

/// Collects semantic errors with their locations.
pub(super) struct Checker<'a> {
    pub file: &'a Path,
    pub text: &'a str,
    pub errors: Vec<ConfigError>,
}

impl Checker<'_> {
    fn require(&mut self, ok: bool, field: &str, message: impl FnOnce() -> String) {
        if ok {
            return;
        }
        self.errors.push(ConfigError {
            file: self.file.to_path_buf(),
            location: locate(self.text, field),
            field: Some(field.to_string()),
            message: message(),
        });
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    }
}

impl Config {
    /// Every check, in the table's order, then the rules between fields.
    pub(super) fn check(&self, c: &mut Checker) {
        let values = toml::Table::try_from(self).expect("a Config always serialises");
        for f in FIELDS {
            check_field(f, &values, c);
        }
        self.check_plausible_ranges(c);
    }

    fn check_plausible_ranges(&self, c: &mut Checker) {
        let f = &self.faults;
        let (min, max) = ("faults.plausible_min", "faults.plausible_max");
        let Some((lo, hi)) = f.plausible_min.as_ref().zip(f.plausible_max.as_ref()) else {
            c.require(f.plausible_min.is_none() && f.plausible_max.is_none(), min, || {
                format!("give both {} and {}, or neither (derived from the trim envelope)", short(min), short(max))
            });
            return;
        };
        // a probe reading at the limit or the set point must not be screened out as implausible
        let k = &self.constraints;
        let ordered = lo.clr_mil < hi.clr_mil;
        let shown = |key: &str, x: f64| format!("{key} = {}", super::readable(x));
        let (low, high) = (format!("{min}.clr_mil"), format!("{max}.clr_mil"));
        c.require(!ordered || lo.clr_mil <= k.clearance_limit_mil, &low, || {
            format!(
                "{} must be ≤ {} (the limit must be a plausible reading)",
                shown(&low, lo.clr_mil),
                shown("constraints.clearance_limit_mil", k.clearance_limit_mil)
            )
        });
        c.require(!ordered || hi.clr_mil >= k.clearance_setpoint_mil, &high, || {
            format!(
                "{} must be ≥ {} (the set point must be a plausible reading)",
                shown(&high, hi.clr_mil),
                shown("constraints.clearance_setpoint_mil", k.clearance_setpoint_mil)
            )
        });
    }
}

/// A field's condition, then its value (each output's for a per-output table).
fn check_field(f: &Field, values: &toml::Table, c: &mut Checker) {
    let value = lookup(values, f.key);
    if let Some(w) = f.when {
        let applies = lookup(values, w.key).and_then(toml::Value::as_str) == Some(w.value);
        let deciding = format!("{} = \"{}\"", short(w.key), w.value);
        if !applies && value.is_some() {
            c.require(false, f.key, || format!("{} applies to {deciding} only; {}", f.key, w.otherwise));
            return;
        }
        if applies && w.required && value.is_none() {
            c.require(false, f.key, || format!("{deciding} requires {} = <{}>: {}", f.key, f.range_text(), f.meaning));
            return;
        }
    }
    let Some(value) = value else { return };
    match f.kind {
        Kind::Number | Kind::Integer => check_number(f, f.key, value, None, values, c),
        Kind::Outputs { .. } => {
            for name in PerOutput::NAMES {
                if let Some(v) = value.get(name) {
                    check_number(f, &format!("{}.{name}", f.key), v, Some(name), values, c);
                }
            }
        }
        Kind::Set(choices) => {
            let given: Vec<&str> = value.as_array().into_iter().flatten().filter_map(toml::Value::as_str).collect();
            let quoted = choices.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ");
            c.require(!given.is_empty(), f.key, || format!("{} must name at least one of {quoted}", f.key));
            for (k, v) in given.iter().enumerate() {
                c.require(!given[..k].contains(v), f.key, || {
                    format!("{} names \"{v}\" twice; give each of {quoted} at most once", f.key)
                });
            }
        }
        Kind::Identifier => {
            if let Some(why) = value.as_str().and_then(prefix_problem) {
                c.require(false, f.key, || why);
            }
        }
        Kind::Path => {
            let path = value.as_str().unwrap_or_default();
            c.require(!path.is_empty(), f.key, || format!("{} must not be empty", f.key));
            c.require(!path.contains('\0'), f.key, || {
                format!("{} must not contain a NUL character (no file system accepts one in a path)", f.key)
            });
        }
        Kind::Choice(_) => {} // serde refuses any other string
    }
}

/// One number of field `f` at `key` (`output` of a per-output table): its
/// range and extra test, then, if it is finite, its relations.
fn check_number(f: &Field, key: &str, v: &toml::Value, output: Option<&str>, values: &toml::Table, c: &mut Checker) {
    let Some(x) = number(v) else { return };
    let valid = f.in_range(x) && f.extra.is_none_or(|(test, _)| test(x));
    let why = if f.why.is_empty() { String::new() } else { format!(" {}", f.why) };
    c.require(valid, key, || format!("{key} = {} must be {}{why}", f.shown(x), f.range_text()));
    if !x.is_finite() {
        return;
    }
    for r in f.relations {
        let (Relation::AtMost(o) | Relation::AtLeast(o) | Relation::Exceeds(o) | Relation::RatioAtMost { over: o, .. }) =
            *r;
        let other = field(o).expect("a relation names a field of the table");
        let other_key = match output {
            Some(name) if matches!(other.kind, Kind::Outputs { .. }) => format!("{o}.{name}"),
            _ => o.to_string(),
        };
        // an absent or non-finite other value has its own error, or none to relate to
        let Some(y) = lookup(values, &other_key).and_then(number).filter(|y| y.is_finite()) else { continue };
        let them = format!("{other_key} = {}", other.shown(y));
        let (holds, says) = match *r {
            Relation::AtMost(_) => (x <= y, format!("must not exceed {them}")),
            Relation::AtLeast(_) => (x >= y, format!("must be at least {them}")),
            Relation::Exceeds(_) => (x > y, format!("must exceed {them}")),
            Relation::RatioAtMost { .. } if !valid => continue, // a ratio to an invalid divisor says nothing
            Relation::RatioAtMost { max, why, .. } => {
                let ratio = y / x;
                (
                    ratio <= max,
                    format!(
                        "gives {o} / {key} = {ratio:.4} {unit}; {why} ≤ {} {unit}",
                        super::readable(max),
                        unit = other.unit
                    ),
                )
            }
        };
        c.require(holds, key, || format!("{key} = {} {says}", f.shown(x)));
    }
}
