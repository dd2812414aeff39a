//! modelDescription.xml of an FMI 2.0 or FMI 3.0 FMU (the latter in
//! [`crate::model_description3`]), read with quick-xml. Every error names the element
//! or attribute and its line.

use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};
use std::collections::HashMap;

/// The variable type, causality and variability: the project's one enum each.
pub use fmi_boundary::model::{Causality, Variability, VariableType};

#[derive(Debug, Clone)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<String>,
    pub kind: VariableType,
    pub start: Option<String>,
    pub unit: Option<String>,
    /// the declared min and max of the type element, where given
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: Option<String>,
    pub line: usize,
}

#[derive(Debug, Clone, Default)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub can_handle_variable_communication_step_size: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub can_interpolate_inputs: bool,
    pub provides_directional_derivative: bool,
    pub can_be_instantiated_only_once_per_process: bool,
}

#[derive(Debug, Clone, Default)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step_size: Option<f64>,
}

/// An output in ModelStructure/Outputs: its variable (0-based) and the variables it
/// depends on directly (None: the attribute is absent, so it depends on all inputs).
#[derive(Debug, Clone)]
pub struct OutputDependencies {
    pub variable: usize,
    pub dependencies: Option<Vec<usize>>,
}

#[derive(Debug, Clone)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub description: Option<String>,
    pub generation_tool: Option<String>,
    pub co_simulation: CoSimulation,
    pub default_experiment: DefaultExperiment,
    pub variables: Vec<ScalarVariable>,
    pub outputs: Vec<OutputDependencies>,
    /// FMI 3.0: each variable's value reference, type and array element
    pub fmi3: Option<crate::model_description3::Fmi3Layout>,
}

impl ModelDescription {
    /// An FMI 3.0 FMU.
    pub fn is_fmi3(&self) -> bool {
        self.fmi3.is_some()
    }

    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The inputs (variable indices) each output depends on directly.
    pub fn feedthrough(&self) -> Vec<(usize, Vec<usize>)> {
        let inputs: Vec<usize> = (0..self.variables.len())
            .filter(|i| self.variables[*i].causality == Causality::Input)
            .collect();
        self.outputs
            .iter()
            .map(|o| {
                let deps = match &o.dependencies {
                    Some(list) => list
                        .iter()
                        .copied()
                        .filter(|d| inputs.contains(d))
                        .collect(),
                    None => inputs.clone(),
                };
                (o.variable, deps)
            })
            .collect()
    }
}

/// A problem with modelDescription.xml.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptionError {
    pub line: usize,
    pub message: String,
}

impl std::fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "modelDescription.xml, line {}: {}",
            self.line, self.message
        )
    }
}

/// The deepest element nesting accepted (a modelDescription needs five).
pub(crate) const MAX_DEPTH: usize = 64;

fn line_of(text: &str, position: u64) -> usize {
    crate::system::line_of(text, position as usize)
}

pub(crate) fn attributes(
    element: &BytesStart,
    line: usize,
) -> Result<HashMap<String, String>, DescriptionError> {
    let mut map = HashMap::new();
    let tag = element.name().as_ref().to_string();
    for attribute in element.attributes() {
        let attribute = attribute.map_err(|e| DescriptionError {
            line,
            message: format!("malformed attribute in <{tag}>: {e}"),
        })?;
        let key = attribute.key.as_ref().to_string();
        let value = attribute
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| DescriptionError {
                line,
                message: format!("<{tag}> attribute {key}: {e}"),
            })?;
        map.insert(key, value.into_owned());
    }
    Ok(map)
}

pub(crate) fn flag(map: &HashMap<String, String>, name: &str) -> bool {
    map.get(name).is_some_and(|v| v == "true" || v == "1")
}

pub(crate) fn number(
    map: &HashMap<String, String>,
    name: &str,
    tag: &str,
    line: usize,
) -> Result<Option<f64>, DescriptionError> {
    map.get(name)
        .map(|v| {
            v.trim().parse::<f64>().map_err(|_| DescriptionError {
                line,
                message: format!("<{tag}> attribute {name}=\"{v}\" is not a number"),
            })
        })
        .transpose()
}

/// The fmiVersion attribute of the root element, if the text starts with one.
fn root_version(text: &str) -> Option<String> {
    let mut reader = quick_xml::Reader::from_str(text);
    loop {
        match reader.read_event().ok()? {
            Event::Start(e) | Event::Empty(e) => {
                return attributes(&e, 1).ok()?.get("fmiVersion").cloned();
            }
            Event::Eof => return None,
            _ => {}
        }
    }
}

/// One element of a modelDescription as [`walk`] hands it over.
pub(crate) struct Element<'a> {
    pub(crate) tag: &'a str,
    pub(crate) map: HashMap<String, String>,
    pub(crate) parent: Option<&'a str>,
    pub(crate) grandparent: Option<&'a str>,
    pub(crate) line: usize,
}

/// Every start or empty element of `text`, in order, with its attributes, its parent's
/// and grandparent's tags and its line (counted as the reader advances: linear in the
/// text); nesting deeper than [`MAX_DEPTH`] and malformed XML are errors with their line.
pub(crate) fn walk(
    text: &str,
    mut visit: impl FnMut(&Element) -> Result<(), DescriptionError>,
) -> Result<(), DescriptionError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<String> = Vec::new();
    let (mut counted_to, mut line) = (0usize, 1usize);
    loop {
        let position = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| DescriptionError {
            line: line_of(text, reader.error_position()),
            message: format!("malformed XML: {e}"),
        })?;
        let upto = position.min(text.len());
        if upto > counted_to {
            line += text.as_bytes()[counted_to..upto]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            counted_to = upto;
        }
        let (element, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                stack.pop();
                continue;
            }
            Event::Eof => return Ok(()),
            _ => continue,
        };
        let tag = element.name().as_ref().to_string();
        if stack.len() >= MAX_DEPTH {
            return Err(DescriptionError {
                line,
                message: format!("<{tag}> is nested deeper than {MAX_DEPTH} elements"),
            });
        }
        let map = attributes(element, line)?;
        let n = stack.len();
        visit(&Element {
            tag: &tag,
            map,
            parent: n.checked_sub(1).map(|i| stack[i].as_str()),
            grandparent: n.checked_sub(2).map(|i| stack[i].as_str()),
            line,
        })?;
        if !empty {
            stack.push(tag);
        }
    }
}

/// Parse and check modelDescription.xml text, of FMI 2.0 or 3.0.
pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
    match root_version(text) {
        Some(v) if v.starts_with("3.") => crate::model_description3::parse(text),
        _ => parse2(text),
    }
}

fn parse2(text: &str) -> Result<ModelDescription, DescriptionError> {
    let mut root: Option<HashMap<String, String>> = None;
    let mut co_simulation: Option<CoSimulation> = None;
    let mut experiment = DefaultExperiment::default();
    let mut variables: Vec<ScalarVariable> = Vec::new();
    let mut outputs = Vec::new();
    let mut output_lines = Vec::new();
    let mut names = std::collections::HashSet::new();
    walk(text, |element| {
        let (tag, map, parent, line) = (element.tag, &element.map, element.parent, element.line);
        match (tag, parent) {
            ("fmiModelDescription", None) => root = Some(map.clone()),
            ("CoSimulation", Some("fmiModelDescription")) => {
                let model_identifier =
                    map.get("modelIdentifier")
                        .cloned()
                        .ok_or_else(|| DescriptionError {
                            line,
                            message: "<CoSimulation> has no modelIdentifier attribute".into(),
                        })?;
                co_simulation = Some(CoSimulation {
                    model_identifier,
                    can_handle_variable_communication_step_size: flag(
                        &map,
                        "canHandleVariableCommunicationStepSize",
                    ),
                    can_get_and_set_fmu_state: flag(&map, "canGetAndSetFMUstate"),
                    can_serialize_fmu_state: flag(&map, "canSerializeFMUstate"),
                    can_interpolate_inputs: flag(&map, "canInterpolateInputs"),
                    provides_directional_derivative: flag(&map, "providesDirectionalDerivative"),
                    can_be_instantiated_only_once_per_process: flag(
                        &map,
                        "canBeInstantiatedOnlyOncePerProcess",
                    ),
                });
            }
            ("DefaultExperiment", Some("fmiModelDescription")) => {
                experiment = DefaultExperiment {
                    start_time: number(&map, "startTime", &tag, line)?,
                    stop_time: number(&map, "stopTime", &tag, line)?,
                    step_size: number(&map, "stepSize", &tag, line)?,
                };
            }
            ("ScalarVariable", Some("ModelVariables")) => {
                let name = map.get("name").cloned().ok_or_else(|| DescriptionError {
                    line,
                    message: "<ScalarVariable> has no name attribute".into(),
                })?;
                let value_reference = map
                    .get("valueReference")
                    .ok_or_else(|| DescriptionError {
                        line,
                        message: format!("<ScalarVariable name=\"{name}\"> has no valueReference attribute"),
                    })?
                    .trim()
                    .parse::<u32>()
                    .map_err(|_| DescriptionError {
                        line,
                        message: format!("<ScalarVariable name=\"{name}\"> attribute valueReference is not an unsigned integer"),
                    })?;
                if !names.insert(name.clone()) {
                    return Err(DescriptionError {
                        line,
                        message: format!("variable name {name} is used twice"),
                    });
                }
                let causality = match map.get("causality") {
                        None => Causality::Local,
                        Some(c) => Causality::parse(c).ok_or_else(|| DescriptionError {
                            line,
                            message: format!(
                                "<ScalarVariable name=\"{name}\"> causality=\"{c}\" is not an FMI 2.0 causality"
                            ),
                        })?,
                    };
                let variability = match map.get("variability") {
                        None => Variability::Continuous,
                        Some(v) => Variability::parse(v).ok_or_else(|| DescriptionError {
                            line,
                            message: format!(
                                "<ScalarVariable name=\"{name}\"> variability=\"{v}\" is not an FMI 2.0 variability"
                            ),
                        })?,
                    };
                variables.push(ScalarVariable {
                    name,
                    value_reference,
                    causality,
                    variability,
                    initial: map.get("initial").cloned(),
                    kind: VariableType::Real,
                    start: None,
                    unit: None,
                    min: None,
                    max: None,
                    description: map.get("description").cloned(),
                    line,
                });
                // the type element is required; mark as missing until seen
                if let Some(v) = variables.last_mut() {
                    v.start = Some("\u{0}missing".into());
                }
            }
            ("ScalarVariable", _) => {
                return Err(DescriptionError {
                    line,
                    message: "<ScalarVariable> outside <ModelVariables>".into(),
                });
            }
            ("Real" | "Integer" | "Boolean" | "String" | "Enumeration", Some("ScalarVariable")) => {
                let Some(variable) = variables.last_mut() else {
                    return Err(DescriptionError {
                        line,
                        message: format!("<{tag}> outside a <ScalarVariable> of <ModelVariables>"),
                    });
                };
                variable.kind = match tag {
                    "Real" => VariableType::Real,
                    "Integer" => VariableType::Integer,
                    "Boolean" => VariableType::Boolean,
                    "String" => VariableType::String,
                    _ => VariableType::Enumeration,
                };
                variable.start = map.get("start").cloned();
                variable.unit = map.get("unit").cloned();
                variable.min = number(&map, "min", &tag, line)?;
                variable.max = number(&map, "max", &tag, line)?;
            }
            ("Unknown", Some("Outputs")) => {
                let index = map
                    .get("index")
                    .and_then(|v| v.trim().parse::<usize>().ok())
                    .ok_or_else(|| DescriptionError {
                        line,
                        message: "<Unknown> in <Outputs> needs an integer index attribute".into(),
                    })?;
                let dependencies = match map.get("dependencies") {
                    None => None,
                    Some(list) => Some(
                        list.split_whitespace()
                            .map(|d| d.parse::<usize>().ok().filter(|d| *d >= 1).map(|d| d - 1))
                            .collect::<Option<Vec<usize>>>()
                            .ok_or_else(|| DescriptionError {
                                line,
                                message: format!("<Unknown index=\"{index}\"> attribute dependencies=\"{list}\" is not a list of indices"),
                            })?,
                    ),
                };
                if index == 0 {
                    return Err(DescriptionError {
                        line,
                        message: "<Unknown> index must be >= 1".into(),
                    });
                }
                outputs.push(OutputDependencies {
                    variable: index - 1,
                    dependencies,
                });
                output_lines.push(line);
            }
            _ => {}
        }
        Ok(())
    })?;
    let root = root.ok_or(DescriptionError {
        line: 1,
        message: "no <fmiModelDescription> root element".into(),
    })?;
    let fmi_version = root.get("fmiVersion").cloned().unwrap_or_default();
    if fmi_version != "2.0" {
        return Err(DescriptionError {
            line: 1,
            message: format!(
                "fmiVersion=\"{fmi_version}\": only FMI 2.0 and FMI 3.0 are supported"
            ),
        });
    }
    let guid = root.get("guid").cloned().ok_or(DescriptionError {
        line: 1,
        message: "<fmiModelDescription> has no guid attribute".into(),
    })?;
    let co_simulation = co_simulation.ok_or(DescriptionError {
        line: 1,
        message: "no <CoSimulation> element: the FMU does not support co-simulation".into(),
    })?;
    for v in &variables {
        if v.start.as_deref() == Some("\u{0}missing") {
            return Err(DescriptionError {
                line: v.line,
                message: format!(
                    "<ScalarVariable name=\"{}\"> has no type element (Real, Integer, ...)",
                    v.name
                ),
            });
        }
    }
    for (o, line) in outputs.iter().zip(output_lines) {
        let bad = o.variable >= variables.len()
            || o.dependencies
                .as_ref()
                .is_some_and(|d| d.iter().any(|i| *i >= variables.len()));
        if bad {
            return Err(DescriptionError {
                line,
                message: "<Unknown> refers to a variable index that does not exist".into(),
            });
        }
    }
    Ok(ModelDescription {
        fmi_version,
        model_name: root.get("modelName").cloned().unwrap_or_default(),
        guid,
        description: root.get("description").cloned(),
        generation_tool: root.get("generationTool").cloned(),
        co_simulation,
        default_experiment: experiment,
        variables,
        outputs,
        fmi3: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_our_plant_description() {
        let text = include_str!("../../modelDescription/FesPlant.xml");
        let d = parse(text).unwrap();
        assert_eq!(d.co_simulation.model_identifier, "FesPlant");
        let position = d.variable("position").unwrap();
        assert_eq!(position.causality, Causality::Output);
        assert_eq!(position.unit.as_deref(), Some("m"));
        assert_eq!(d.default_experiment.step_size, Some(0.05));
        // no output of the plant depends on an input
        assert!(d.feedthrough().iter().all(|(_, deps)| deps.is_empty()));
    }

    #[test]
    fn controller_stimulation_depends_on_the_measurement() {
        let d = parse(include_str!("../../modelDescription/FesController.xml")).unwrap();
        let stimulation = d
            .variables
            .iter()
            .position(|v| v.name == "stimulation")
            .unwrap();
        let position = d
            .variables
            .iter()
            .position(|v| v.name == "position")
            .unwrap();
        let velocity = d
            .variables
            .iter()
            .position(|v| v.name == "velocity")
            .unwrap();
        let f = d.feedthrough();
        let (_, deps) = f.iter().find(|(o, _)| *o == stimulation).unwrap();
        // position through the lead/PD, velocity through the linearisation's F_ma
        assert_eq!(deps, &vec![position, velocity]);
    }

    #[test]
    fn scalar_variables_outside_model_variables_and_deep_nesting_are_errors() {
        let e = parse("<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<ScalarVariable name=\"x\" valueReference=\"1\"><Real/></ScalarVariable>\n</fmiModelDescription>").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(
            e.message
                .contains("<ScalarVariable> outside <ModelVariables>"),
            "{}",
            e.message
        );
        let deep = format!(
            "<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">{}{}</fmiModelDescription>",
            "<a>".repeat(100),
            "</a>".repeat(100)
        );
        let e = parse(&deep).unwrap_err();
        assert!(e.message.contains("nested deeper than 64"), "{}", e.message);
    }

    #[test]
    fn a_hundred_thousand_variables_parse_in_linear_time() {
        let mut text = String::from(
            "<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<CoSimulation modelIdentifier=\"m\"/>\n<ModelVariables>\n",
        );
        for i in 0..100_000 {
            text.push_str(&format!("<ScalarVariable name=\"x{i}\" valueReference=\"{i}\" causality=\"local\"><Real/></ScalarVariable>\n"));
        }
        text.push_str("</ModelVariables>\n<ModelStructure/>\n</fmiModelDescription>\n");
        // not a timing assertion: the parse must finish and find the right lines; the
        // time is printed (well under a second in release builds on the CI machine)
        let started = std::time::Instant::now();
        let d = parse(&text).unwrap();
        eprintln!(
            "100,000 variables parsed in {:.3} s",
            started.elapsed().as_secs_f64()
        );
        assert_eq!(d.variables.len(), 100_000);
        assert_eq!(d.variables[99_999].line, 100_003);
    }

    #[test]
    fn errors_name_the_line() {
        let e =
            parse("<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"1.0\" guid=\"x\"/>")
                .unwrap_err();
        assert!(e.message.contains("only FMI 2.0 and FMI 3.0"), "{e}");
        let e = parse("<fmiModelDescription fmiVersion=\"3.0\" guid=\"x\"/>").unwrap_err();
        assert!(e.message.contains("instantiationToken"), "{e}");
        let e = parse("<fmiModelDescription fmiVersion=\"2.0\" guid=\"x\">\n<ModelVariables>\n<ScalarVariable name=\"a\"/>\n</ModelVariables></fmiModelDescription>").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.message.contains("valueReference"), "{e}");
        let e = parse("<fmiModelDescription fmiVersion=\"2.0\" guid=\"x\">\n<ModelVariables>\n</fmiModelDescription>").unwrap_err();
        assert!(e.message.contains("malformed XML"), "{e}");
        let e = parse("<fmiModelDescription fmiVersion=\"2.0\" guid=\"x\"><ModelExchange modelIdentifier=\"m\"/></fmiModelDescription>").unwrap_err();
        assert!(e.message.contains("no <CoSimulation>"), "{e}");
    }
}
