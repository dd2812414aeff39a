//! modelDescription.xml of an FMI 2.0 FMU, read with quick-xml into a
//! [`ModelDescription`]. Every error names the element or attribute and its line.

use super::model_description::{
    Causality, CoSimulation, DefaultExperiment, DescriptionError, ModelDescription,
    OutputDependencies, ScalarVariable, Variability, VariableType,
};
use super::xml::{flag, number, walk};
use std::collections::HashMap;

/// Parse and check an FMI 2.0 modelDescription.xml.
pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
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
    // both versions, as a description is read
    use crate::description::parse;

    #[test]
    fn reads_our_plant_description() {
        let text = include_str!("../../../modelDescription/FesPlant.xml");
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
        let d = parse(include_str!("../../../modelDescription/FesController.xml")).unwrap();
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
