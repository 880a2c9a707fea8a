//! `modelDescription.xml`, FMI 2.0 and 3.0: what the importer needs of it,
//! read with `roxmltree` so that every complaint carries a line and column.

use super::Reason;
use roxmltree::{Document, Node};
use std::collections::HashMap;
use std::fmt;

/// The FMI major version an FMU implements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0 (`fmiVersion="2.0"`).
    Fmi2,
    /// FMI 3.0 (`fmiVersion="3.0"`, or a 3.0.x revision).
    Fmi3,
}

impl fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FmiVersion::Fmi2 => "FMI 2.0",
            FmiVersion::Fmi3 => "FMI 3.0",
        })
    }
}

/// A variable's causality (FMI 2.0 §2.2.7, FMI 3.0 §2.4.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    StructuralParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// A variable's variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// A variable's type: only reals are used numerically, the others are named.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ValueType {
    /// FMI 2.0 `<Real>`, FMI 3.0 scalar `<Float64>`.
    Real,
    /// Any other type, by its element name (`Integer`, `Float32`, `Float64 array`, …).
    Other(String),
}

const CAUSALITIES: [(&str, Causality); 7] = [
    ("parameter", Causality::Parameter),
    ("calculatedParameter", Causality::CalculatedParameter),
    ("structuralParameter", Causality::StructuralParameter),
    ("input", Causality::Input),
    ("output", Causality::Output),
    ("local", Causality::Local),
    ("independent", Causality::Independent),
];

const VARIABILITIES: [(&str, Variability); 5] = [
    ("constant", Variability::Constant),
    ("fixed", Variability::Fixed),
    ("tunable", Variability::Tunable),
    ("discrete", Variability::Discrete),
    ("continuous", Variability::Continuous),
];

/// The XML word of a value from a table of words.
fn word<T: PartialEq + Copy>(table: &[(&'static str, T)], value: T) -> &'static str {
    table.iter().find(|(_, v)| *v == value).map_or("?", |(w, _)| w)
}

impl fmt::Display for Causality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(word(&CAUSALITIES, *self))
    }
}

impl fmt::Display for Variability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(word(&VARIABILITIES, *self))
    }
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ValueType::Real => f.write_str("Real/Float64"),
            ValueType::Other(name) => f.write_str(name),
        }
    }
}

/// One model variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub value_type: ValueType,
    /// The declared unit's name (the variable's own `unit`, else its declared type's).
    pub unit: Option<String>,
    /// The start value, for reals that declare one.
    pub start: Option<f64>,
    /// The nominal value (the variable's natural magnitude), for reals that declare one.
    pub nominal: Option<f64>,
    pub description: Option<String>,
}

/// A continuous state and its derivative, as indices into
/// [`ModelDescription::variables`]; the states' order is the state vector's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct State {
    pub state: usize,
    pub derivative: usize,
}

/// What the importer reads of `modelDescription.xml`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    pub fmi_version: FmiVersion,
    pub model_name: String,
    /// The Model Exchange interface's `modelIdentifier` (the binary's file stem).
    pub model_identifier: String,
    /// FMI 2.0 `guid`, FMI 3.0 `instantiationToken`.
    pub token: String,
    pub variables: Vec<Variable>,
    /// `<ModelStructure>`'s derivatives, in state-vector order.
    pub states: Vec<State>,
    /// `<ModelStructure>`'s outputs, as indices into `variables`.
    pub outputs: Vec<usize>,
}

impl ModelDescription {
    /// The number of continuous states.
    pub fn number_of_continuous_states(&self) -> usize {
        self.states.len()
    }
}

/// Where a node starts, as `Reason::Malformed`.
fn malformed(doc: &Document, node: Node, what: String) -> Reason {
    let pos = doc.text_pos_at(node.range().start);
    Reason::Malformed { line: pos.row, column: pos.col, what }
}

/// A required attribute.
fn required<'a>(doc: &Document, node: Node<'a, '_>, attr: &str, accepts: &str) -> Result<&'a str, Reason> {
    node.attribute(attr).ok_or_else(|| {
        malformed(doc, node, format!("<{}> has no {attr} (accepted: {accepts})", node.tag_name().name()))
    })
}

/// An optional attribute parsed with `parse`; a value it refuses is an error.
fn parsed<T>(
    doc: &Document,
    node: Node,
    attr: &str,
    accepts: &str,
    parse: impl Fn(&str) -> Option<T>,
) -> Result<Option<T>, Reason> {
    match node.attribute(attr) {
        None => Ok(None),
        Some(text) => parse(text.trim()).map(Some).ok_or_else(|| {
            malformed(
                doc,
                node,
                format!("<{}> {attr}=\"{text}\" is not valid (accepted: {accepts})", node.tag_name().name()),
            )
        }),
    }
}

fn lookup<T: Copy>(table: &'static [(&'static str, T)]) -> impl Fn(&str) -> Option<T> {
    move |text| table.iter().find(|(w, _)| *w == text).map(|(_, v)| *v)
}

fn words<T>(table: &[(&str, T)]) -> String {
    table.iter().map(|(w, _)| *w).collect::<Vec<_>>().join(", ")
}

fn elements<'a, 'i>(node: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children().filter(Node::is_element)
}

fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    elements(node).find(|n| n.tag_name().name() == name)
}

const REFERENCE: &str = "an unsigned 32-bit integer";

/// Parses a model description. Errors: malformed XML or a missing or invalid
/// attribute (with position), an FMI version other than 2.0/3.0, no Model Exchange.
pub(super) fn parse(xml: &str) -> Result<ModelDescription, Reason> {
    let doc = Document::parse(xml).map_err(|e| {
        let (line, column) = match e {
            // roxmltree places these at 1:1; where the text stops is more use
            roxmltree::Error::UnexpectedEndOfStream | roxmltree::Error::UnclosedRootNode => end_of(xml),
            _ => (e.pos().row, e.pos().col),
        };
        Reason::Malformed { line, column, what: format!("not well-formed XML: {e}") }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "fmiModelDescription" {
        return Err(malformed(
            &doc,
            root,
            format!("the root element is <{}>; expected <fmiModelDescription>", root.tag_name().name()),
        ));
    }
    let version_text = required(&doc, root, "fmiVersion", "2.0 or 3.0")?;
    let fmi_version = match version_text.trim() {
        "2.0" => FmiVersion::Fmi2,
        v if v == "3.0" || v.starts_with("3.0.") => FmiVersion::Fmi3,
        found => {
            let pos = doc.text_pos_at(root.range().start);
            return Err(Reason::Version { line: pos.row, column: pos.col, found: found.to_string() });
        }
    };
    let token_attr = if fmi_version == FmiVersion::Fmi2 { "guid" } else { "instantiationToken" };
    let token = required(&doc, root, token_attr, "any string")?.to_string();
    let model_name = required(&doc, root, "modelName", "any string")?.to_string();
    let Some(me) = child(root, "ModelExchange") else {
        let interfaces: Vec<String> = elements(root)
            .map(|n| n.tag_name().name())
            .filter(|n| matches!(*n, "CoSimulation" | "ScheduledExecution"))
            .map(str::to_string)
            .collect();
        return Err(Reason::NoModelExchange { interfaces });
    };
    let model_identifier =
        required(&doc, me, "modelIdentifier", "the binary's file name without extension")?.to_string();
    let units = declared_units(root, fmi_version);
    let variables_node =
        child(root, "ModelVariables").ok_or_else(|| malformed(&doc, root, "has no <ModelVariables>".into()))?;
    let mut variables = vec![];
    // the `derivative` attribute: FMI 2 the state's 1-based index, FMI 3 its value reference
    let mut derivative_of: Vec<Option<u32>> = vec![];
    let mut nodes = vec![];
    for node in elements(variables_node) {
        let (variable, derivative) = match fmi_version {
            FmiVersion::Fmi2 => variable2(&doc, node, &units)?,
            FmiVersion::Fmi3 => variable3(&doc, node, &units)?,
        };
        variables.push(variable);
        derivative_of.push(derivative);
        nodes.push(node);
    }
    let structure =
        child(root, "ModelStructure").ok_or_else(|| malformed(&doc, root, "has no <ModelStructure>".into()))?;
    let reference_index: HashMap<u32, usize> =
        variables.iter().enumerate().map(|(i, v)| (v.value_reference, i)).collect();
    // a ModelStructure entry → index into `variables`
    let resolve = |entry: Node| -> Result<usize, Reason> {
        match fmi_version {
            FmiVersion::Fmi2 => {
                let index = required(&doc, entry, "index", "the 1-based index of a ScalarVariable")?;
                index
                    .trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|i| (1..=variables.len()).contains(i))
                    .map(|i| i - 1)
                    .ok_or_else(|| {
                        malformed(
                            &doc,
                            entry,
                            format!("<Unknown> index=\"{index}\" is not between 1 and {}", variables.len()),
                        )
                    })
            }
            FmiVersion::Fmi3 => {
                let vr = required(&doc, entry, "valueReference", REFERENCE)?;
                vr.trim().parse::<u32>().ok().and_then(|r| reference_index.get(&r).copied()).ok_or_else(|| {
                    malformed(
                        &doc,
                        entry,
                        format!("<{}> valueReference=\"{vr}\" names no variable", entry.tag_name().name()),
                    )
                })
            }
        }
    };
    let (derivative_entries, output_entries): (Vec<Node>, Vec<Node>) = match fmi_version {
        FmiVersion::Fmi2 => {
            let unknowns = |list: &str| child(structure, list).map(|l| elements(l).collect()).unwrap_or_default();
            (unknowns("Derivatives"), unknowns("Outputs"))
        }
        FmiVersion::Fmi3 => {
            let entries = |tag: &str| elements(structure).filter(|n| n.tag_name().name() == tag).collect();
            (entries("ContinuousStateDerivative"), entries("Output"))
        }
    };
    let mut states = vec![];
    for entry in derivative_entries {
        let derivative = resolve(entry)?;
        let state = derivative_of[derivative]
            .and_then(|d| match fmi_version {
                FmiVersion::Fmi2 => (d as usize).checked_sub(1).filter(|i| *i < variables.len()),
                FmiVersion::Fmi3 => reference_index.get(&d).copied(),
            })
            .ok_or_else(|| {
                malformed(
                    &doc,
                    nodes[derivative],
                    format!("variable \"{}\" is listed as a state derivative but its derivative attribute names no variable", variables[derivative].name),
                )
            })?;
        states.push(State { state, derivative });
    }
    let outputs = output_entries.into_iter().map(resolve).collect::<Result<_, _>>()?;
    Ok(ModelDescription { fmi_version, model_name, model_identifier, token, variables, states, outputs })
}

/// The line and column just after the last character of a text.
fn end_of(text: &str) -> (u32, u32) {
    let last = text.rsplit('\n').next().unwrap_or("");
    let line = text.matches('\n').count() + 1;
    (u32::try_from(line).unwrap_or(u32::MAX), u32::try_from(last.chars().count() + 1).unwrap_or(u32::MAX))
}

/// Declared types' units: FMI 2 `<SimpleType name><Real unit/>`, FMI 3 `<Float64Type name unit/>`.
fn declared_units(root: Node, version: FmiVersion) -> HashMap<String, String> {
    let mut units = HashMap::new();
    let Some(types) = child(root, "TypeDefinitions") else { return units };
    for node in elements(types) {
        let unit = match version {
            FmiVersion::Fmi2 => child(node, "Real").and_then(|r| r.attribute("unit")),
            FmiVersion::Fmi3 => node.attribute("unit"),
        };
        if let (Some(name), Some(unit)) = (node.attribute("name"), unit) {
            units.insert(name.to_string(), unit.to_string());
        }
    }
    units
}

/// The attributes FMI 2 and 3 share on a variable's element.
struct Common {
    name: String,
    value_reference: u32,
    causality: Causality,
    variability: Option<Variability>,
    description: Option<String>,
}

fn common(doc: &Document, node: Node) -> Result<Common, Reason> {
    let name = required(doc, node, "name", "any string")?.to_string();
    let vr = required(doc, node, "valueReference", REFERENCE)?;
    let value_reference = vr.trim().parse::<u32>().map_err(|_| {
        malformed(
            doc,
            node,
            format!(
                "<{}> \"{name}\" valueReference=\"{vr}\" is not valid (accepted: {REFERENCE})",
                node.tag_name().name()
            ),
        )
    })?;
    let causality =
        parsed(doc, node, "causality", &words(&CAUSALITIES), lookup(&CAUSALITIES))?.unwrap_or(Causality::Local);
    let variability = parsed(doc, node, "variability", &words(&VARIABILITIES), lookup(&VARIABILITIES))?;
    Ok(Common {
        name,
        value_reference,
        causality,
        variability,
        description: node.attribute("description").map(str::to_string),
    })
}

fn real(text: &str) -> Option<f64> {
    text.parse::<f64>().ok()
}

/// The unit of a real: its own, else its declared type's.
fn unit_of(node: Node, units: &HashMap<String, String>) -> Option<String> {
    node.attribute("unit")
        .map(str::to_string)
        .or_else(|| node.attribute("declaredType").and_then(|t| units.get(t).cloned()))
}

/// An FMI 2 `<ScalarVariable>` with its `derivative` attribute.
fn variable2(doc: &Document, node: Node, units: &HashMap<String, String>) -> Result<(Variable, Option<u32>), Reason> {
    let c = common(doc, node)?;
    let kind = elements(node)
        .find(|n| matches!(n.tag_name().name(), "Real" | "Integer" | "Boolean" | "String" | "Enumeration"))
        .ok_or_else(|| {
            let what = format!(
                "<ScalarVariable> \"{}\" has no type element (accepted: Real, Integer, Boolean, String, Enumeration)",
                c.name
            );
            malformed(doc, node, what)
        })?;
    let tag = kind.tag_name().name();
    let value_type = if tag == "Real" { ValueType::Real } else { ValueType::Other(tag.to_string()) };
    let float = tag == "Real";
    typed(
        doc,
        c,
        Typed { holder: kind, value_type, float, derivative_accepts: "the 1-based index of the state" },
        units,
    )
}

/// An FMI 3 typed variable element (`<Float64>`, `<Int32>`, …) with its `derivative` attribute.
fn variable3(doc: &Document, node: Node, units: &HashMap<String, String>) -> Result<(Variable, Option<u32>), Reason> {
    let c = common(doc, node)?;
    let tag = node.tag_name().name();
    let array = child(node, "Dimension").is_some();
    let value_type = match (tag, array) {
        ("Float64", false) => ValueType::Real,
        (_, true) => ValueType::Other(format!("{tag} array")),
        _ => ValueType::Other(tag.to_string()),
    };
    let float = tag == "Float64" || tag == "Float32";
    typed(
        doc,
        c,
        Typed { holder: node, value_type, float, derivative_accepts: "the value reference of the state" },
        units,
    )
}

/// What differs between the versions' variable elements.
struct Typed<'a, 'i> {
    /// The element with `start`, `unit`, `derivative` (FMI 2: the type child; FMI 3: the variable).
    holder: Node<'a, 'i>,
    value_type: ValueType,
    /// A floating-point type: has a unit, variability continuous by default.
    float: bool,
    derivative_accepts: &'static str,
}

fn typed(
    doc: &Document,
    c: Common,
    t: Typed,
    units: &HashMap<String, String>,
) -> Result<(Variable, Option<u32>), Reason> {
    let (start, nominal, derivative) = if t.value_type == ValueType::Real {
        let derivative = parsed(doc, t.holder, "derivative", t.derivative_accepts, |x| x.parse::<u32>().ok())?;
        let positive = |x: &str| real(x).filter(|v| *v > 0.0);
        let nominal = parsed(doc, t.holder, "nominal", "a positive real number", positive)?;
        (parsed(doc, t.holder, "start", "a real number", real)?, nominal, derivative)
    } else {
        (None, None, None)
    };
    let variable = Variable {
        name: c.name,
        value_reference: c.value_reference,
        causality: c.causality,
        variability: c.variability.unwrap_or(if t.float { Variability::Continuous } else { Variability::Discrete }),
        value_type: t.value_type,
        unit: if t.float { unit_of(t.holder, units) } else { None },
        start,
        nominal,
        description: c.description,
    };
    Ok((variable, derivative))
}
