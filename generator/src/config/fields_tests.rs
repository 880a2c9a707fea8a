//! The field table against the schema, the README and `mpcgen init`.

use super::fields::{FIELDS, Kind, field, lookup};
use super::*;

/// Every leaf (dotted path of a non-table value) of a TOML table.
fn leaves(table: &toml::Table, at: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let path = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
        match v {
            toml::Value::Table(t) => leaves(t, &path, out),
            _ => out.push(path),
        }
    }
}

#[test]
fn the_table_names_every_field_of_the_schema_once_and_nothing_else() {
    let full = toml::Table::try_from(full_example()).unwrap();
    let mut schema = vec![];
    leaves(&full, "", &mut schema);
    // a leaf is a field of the table or one output of a per-output field
    let covered = |leaf: &str| {
        field(leaf).is_some()
            || leaf.rsplit_once('.').is_some_and(|(t, o)| {
                field(t).is_some_and(|f| matches!(f.kind, Kind::Outputs { .. })) && PerOutput::NAMES.contains(&o)
            })
    };
    let missing: Vec<_> = schema.iter().filter(|l| !covered(l)).collect();
    assert!(missing.is_empty(), "not in FIELDS: {missing:?}");
    for f in FIELDS {
        assert!(lookup(&full, f.key).is_some(), "{} is in FIELDS but not in the schema", f.key);
        assert_eq!(FIELDS.iter().filter(|g| g.key == f.key).count(), 1, "{} twice", f.key);
        let outputs = matches!(f.kind, Kind::Outputs { .. });
        assert_eq!(lookup(&full, f.key).unwrap().is_table(), outputs, "{}: kind", f.key);
        // optional fields, and only they, are absent from the default
        let optional = f.absent.is_some() || f.when.is_some_and(|w| w.required);
        let default = toml::Table::try_from(Config::default()).unwrap();
        assert_eq!(lookup(&default, f.key).is_none(), optional, "{}: absent from the default iff optional", f.key);
    }
}

#[test]
fn every_range_is_checked_at_its_key_and_its_ends_are_as_the_table_says() {
    // a value just beyond each end of each number's range is refused, naming
    // the field (or the output); one just inside is not refused for its range
    for f in FIELDS.iter().filter(|f| f.when.is_none()) {
        let (is_outputs, integer) = match f.kind {
            Kind::Number => (false, false),
            Kind::Integer => (false, true),
            Kind::Outputs { integer, .. } => (true, integer),
            _ => continue,
        };
        let key = if is_outputs { format!("{}.clr_mil", f.key) } else { f.key.to_string() };
        let step = |x: f64, up: bool| {
            let d = if integer { 1.0 } else { x.abs().max(1.0) * 1e-9 };
            if up { x + d } else { x - d }
        };
        let mut probes = vec![];
        for (bound, up) in [(f.lo, false), (f.hi, true)] {
            match bound {
                Bound::None => probes.push((if up { f64::INFINITY } else { f64::NEG_INFINITY }, false)),
                Bound::Closed(a) => probes.extend([(a, true), (step(a, up), false)]),
                Bound::Open(a) => probes.extend([(a, false), (step(a, !up), true)]),
            }
        }
        for (x, accepted) in probes {
            // 0 is outside the range of a field where it means "off", and accepted
            let accepted = accepted || (f.zero_is_off && x == 0.0);
            if integer && !x.is_finite() {
                continue;
            }
            let mut c = full_example();
            c.engine.condition = Condition::Nominal;
            c.engine.efficiency_loss_pct = None;
            c.engine.fuel_flow_sensitivity = None;
            c.actuator = ActuatorConfig::default();
            let mut t = toml::Table::try_from(&c).unwrap();
            let (parent, leaf) = key.rsplit_once('.').unwrap();
            let value = if integer { toml::Value::Integer(x as i64) } else { toml::Value::Float(x) };
            let mut at = &mut t;
            for part in parent.split('.') {
                at = at.get_mut(part).and_then(toml::Value::as_table_mut).unwrap();
            }
            at.insert(leaf.into(), value);
            let text = toml::to_string(&t).unwrap();
            let refused = match Config::parse(&text, Path::new("c.toml")) {
                Ok(_) => false,
                Err(e) => {
                    let range = format!("must be {}", f.range_text());
                    e.iter().any(|e| e.field.as_deref() == Some(&key) && e.message.contains(&range))
                }
            };
            assert_eq!(refused, !accepted, "{key} = {x}: {}", f.range_text());
        }
    }
}

#[test]
fn init_writes_every_field_with_its_comment_and_parses_back_to_the_default() {
    let text = init_toml();
    assert_eq!(Config::parse(&text, Path::new("init.toml")).unwrap(), Config::default());
    let lines: Vec<&str> = text.lines().collect();
    for f in FIELDS {
        let name = f.key.rsplit_once('.').unwrap().1;
        let meaning = lines.iter().position(|l| l.starts_with(&format!("# {}", f.meaning)));
        let meaning = meaning.unwrap_or_else(|| panic!("{}: meaning missing from init", f.key));
        assert_eq!(lines[meaning + 1], format!("# Accepts {}.", f.accepts()), "{}", f.key);
        let unit = if f.unit.is_empty() { String::new() } else { format!(" [{}]", f.unit) };
        assert!(lines[meaning].ends_with(&format!("{unit}.")), "{}: {}", f.key, lines[meaning]);
        let own = lines[meaning + 2];
        let optional = f.absent.is_some() || f.when.is_some_and(|w| w.required);
        if optional {
            let how = if f.absent.is_some() { "(optional; absent: " } else { "(required with " };
            assert!(own.starts_with(&format!("# {name} = <value>  {how}")), "{}: {own}", f.key);
        } else {
            assert!(own.starts_with(&format!("{name} = ")), "{}: {own}", f.key);
        }
    }
    // a commented-out optional field, uncommented with a valid value, parses
    let with_tau = text.replace("kind = \"hydraulic\"", "kind = \"thermal\"\ntau_s = 1.6");
    assert!(Config::parse(&with_tau, Path::new("init.toml")).is_ok());
}

/// The reference page's `<!-- config-reference -->` section, as (before, inside, after).
fn readme_section(readme: &str) -> (&str, &str, &str) {
    let (open, close) = ("<!-- config-reference -->\n", "<!-- /config-reference -->");
    let start = readme.find(open).expect("README marks its config reference") + open.len();
    let end = start + readme[start..].find(close).expect("the config reference is closed");
    (&readme[..start], &readme[start..end], &readme[end..])
}

#[test]
fn the_config_reference_page_is_the_rendered_table() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/config-reference.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (before, inside, after) = readme_section(&readme);
    let rendered = reference_markdown();
    if inside != rendered && std::env::var("MPCGEN_UPDATE_DOCS").as_deref() == Ok("1") {
        std::fs::write(&path, format!("{before}{rendered}{after}")).unwrap();
        return;
    }
    assert!(
        inside == rendered,
        "docs/config-reference.md differs from reference_markdown() (MPCGEN_UPDATE_DOCS=1 rewrites it):\n{rendered}"
    );
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
    assert!(readme.lines().count() <= 300, "README has {} lines", readme.lines().count());
}

#[test]
fn the_rendered_reference_has_one_row_per_field_or_pair_and_every_field() {
    let md = reference_markdown();
    let rows: Vec<&str> = md.lines().skip(2).collect();
    assert_eq!(rows.len(), FIELDS.iter().filter(|f| !f.joins_previous).count());
    for row in &rows {
        assert_eq!(row.matches(" | ").count(), 3, "four cells: {row}");
    }
    for f in FIELDS {
        assert!(md.contains(&format!("`{}", f.key)), "{} not in the reference", f.key);
        assert!(md.contains(&f.accepts()), "{}: accepts not shown", f.key);
    }
    // defaults are read from Config::default(), absences from the table
    let row = |key: &str| *rows.iter().find(|r| r.starts_with(&format!("| `{key}"))).unwrap();
    assert!(row("horizon.p").starts_with("| `horizon.p`, `horizon.m` | `20`, `2` |"), "{}", row("horizon.p"));
    assert!(row("engine.efficiency_loss_pct").contains("| `2.0` |"));
    assert!(row("actuator.tau_s").contains("| — |"));
    assert!(row("estimator.measurement_std").contains("| `1.0, 0.001, 0.5, 0.05, 0.05, 0.01` |"));
}

#[test]
fn the_horizon_bound_is_the_one_checked() {
    let text = format!("[horizon]\np = {}\nm = 2\n", MAX_HORIZON_P);
    assert_eq!(Config::parse(&text, Path::new("c.toml")).unwrap().horizon.p, 200);
    let e = Config::parse(&format!("[horizon]\np = {}\n", MAX_HORIZON_P + 1), Path::new("c.toml")).unwrap_err();
    assert_eq!(e[0].message, "horizon.p = 201 must be an integer in 1..=200 samples");
}

#[test]
fn every_relation_and_condition_names_a_field_of_the_table() {
    for f in FIELDS {
        for r in f.relations {
            let (Relation::AtMost(o)
            | Relation::AtLeast(o)
            | Relation::Exceeds(o)
            | Relation::RatioAtMost { over: o, .. }) = *r;
            assert!(field(o).is_some(), "{}: relation to unknown {o}", f.key);
        }
        if let Some(w) = f.when {
            let decider = field(w.key).unwrap_or_else(|| panic!("{}: condition on unknown {}", f.key, w.key));
            assert!(matches!(decider.kind, Kind::Choice(v) if v.contains(&w.value)), "{}", f.key);
        }
    }
}
